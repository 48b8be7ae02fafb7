//! Track scoring on hand-made sequences over a sphere template: a perfect tracker, one
//! that restarts every track every frame, an identity swap, and slow degradation.

use hkt_track::eval::geodesic::GeodesicSolver;
use hkt_track::eval::score::{score_tracks, ObservedFeature, ObservedFrame, ScoreParams, Targets};
use hkt_track::eval::SurfacePoint;
use hkt_track::mesh::shapes;

/// Well separated vertices of icosphere(3) (the 12 icosahedron corners).
const OBJ: [u32; 6] = [0, 1, 2, 3, 4, 5];

fn frame(i: u64, feats: &[(u64, u32)]) -> ObservedFrame {
    ObservedFrame {
        frame: i,
        is_reference: i == 0,
        features: feats
            .iter()
            .map(|&(track, v)| ObservedFeature {
                track,
                truth: SurfacePoint::vertex(v),
                ref_truth: if i == 0 {
                    None
                } else {
                    Some(SurfacePoint::vertex(v))
                },
                located: false,
            })
            .collect(),
    }
}

fn setup() -> (hkt_track::mesh::Mesh, GeodesicSolver) {
    let m = shapes::icosphere(3);
    let s = GeodesicSolver::new(&m).unwrap();
    (m, s)
}

#[test]
fn perfect_tracker_scores_full_marks() {
    let (m, s) = setup();
    let frames: Vec<ObservedFrame> = (0..20)
        .map(|i| {
            frame(
                i,
                &OBJ.iter().map(|&v| (v as u64 + 100, v)).collect::<Vec<_>>(),
            )
        })
        .collect();
    let sc = score_tracks(&frames, &m, &s, &ScoreParams::default());
    assert_eq!(sc.scored_frames, 19);
    assert_eq!(sc.mean_accuracy, 1.0);
    assert_eq!(sc.frames_at_80, 1.0);
    assert_eq!(sc.identity_switches, 0);
    assert_eq!(sc.objects, 6);
    assert_eq!(sc.track_length.tracks, 6);
    assert_eq!(sc.track_length.min, 20);
    assert_eq!(sc.drift.window, 2);
    assert_eq!(sc.drift.points, 0.0);
    assert_eq!(sc.ref_match_accuracy, 1.0);
    assert!(sc.frames[0].is_reference && sc.frames[0].new == 6);
    assert!(sc.targets.all, "{:?}", sc.targets);
}

#[test]
fn restarting_every_track_scores_zero() {
    let (m, s) = setup();
    let frames: Vec<ObservedFrame> = (0..10)
        .map(|i| {
            frame(
                i,
                &OBJ.iter()
                    .map(|&v| (i * 1000 + v as u64, v))
                    .collect::<Vec<_>>(),
            )
        })
        .collect();
    let sc = score_tracks(&frames, &m, &s, &ScoreParams::default());
    assert_eq!(sc.mean_accuracy, 0.0);
    assert_eq!(sc.track_length.max, 1);
    assert_eq!(sc.track_length.histogram[0], ("1".to_string(), 60));
    // Every object gets a new track id in every later frame.
    assert_eq!(sc.identity_switches, 6 * 8);
    // Each new feature's point was already covered by an older track: all of the loss
    // is "new where an older track covered the point", none is "wrong".
    for f in sc.frames.iter().skip(1) {
        assert_eq!((f.new, f.new_covered, f.wrong_covered), (6, 6, 0));
    }
}

#[test]
fn identity_swap_is_counted_and_loses_accuracy() {
    let (m, s) = setup();
    // Tracks 1 and 2 follow vertices 0 and 1 until frame 5, then swap.
    let frames: Vec<ObservedFrame> = (0..10)
        .map(|i| {
            if i < 5 {
                frame(i, &[(1, 0), (2, 1), (3, 2)])
            } else {
                frame(i, &[(2, 0), (1, 1), (3, 2)])
            }
        })
        .collect();
    let sc = score_tracks(&frames, &m, &s, &ScoreParams::default());
    assert_eq!(sc.identity_switches, 2);
    assert_eq!(sc.frames[5].switches, 2);
    assert!((sc.frames[4].accuracy - 1.0).abs() < 1e-12);
    assert!((sc.frames[5].accuracy - 1.0 / 3.0).abs() < 1e-12);
    // The two swapped features are wrong, and each other's track would have been right.
    assert_eq!((sc.frames[5].new, sc.frames[5].wrong_covered), (0, 2));
    // Seen from the tracks: 1 and 2 each leave their point once and stay off it; 3
    // never does. Judged: frames 1..=9, three tracks each.
    let j = sc.track_jumps;
    assert_eq!(
        (j.jumps, j.returns, j.track_frames, j.tracks),
        (2, 0, 27, 3)
    );
    assert!((j.never_left - 1.0 / 3.0).abs() < 1e-12);
    assert!((j.per_100_track_frames - 200.0 / 27.0).abs() < 1e-12);
    // Reference matches are untouched by the chaining error.
    assert_eq!(sc.ref_match_accuracy, 1.0);
    assert!(sc.drift.points < -50.0);
}

#[test]
fn small_offsets_stay_correct_large_ones_do_not() {
    let (m, s) = setup();
    // Track 7 moves to a neighbouring vertex (one edge, ~0.08 << 0.05 * sqrt(4 pi) = 0.18);
    // track 8 moves to the antipode region.
    let nb = m.faces.iter().find(|f| f.contains(&0)).unwrap();
    let neighbour = *nb.iter().find(|&&v| v != 0).unwrap();
    let far = (0..m.vertex_count() as u32)
        .max_by(|&a, &b| {
            let pa = m.positions[a as usize];
            let pb = m.positions[b as usize];
            let p1 = m.positions[1];
            hkt_track::mesh::dist(pa, p1).total_cmp(&hkt_track::mesh::dist(pb, p1))
        })
        .unwrap();
    let frames = vec![
        frame(0, &[(7, 0), (8, 1)]),
        frame(1, &[(7, neighbour), (8, far)]),
    ];
    let sc = score_tracks(&frames, &m, &s, &ScoreParams::default());
    assert_eq!(sc.frames[1].correct, 1);
    assert_eq!(sc.frames[1].ref_correct, 2);
}

#[test]
fn located_track_points_are_counted_apart() {
    let (m, s) = setup();
    // Every frame after the reference: objects 0..5 detected, object 5 reported as a
    // located track point on its own track (correct), object 4 located on track 100 (the
    // track of object 0: wrong).
    let frames: Vec<ObservedFrame> = (0..10)
        .map(|i| {
            let mut f = frame(
                i,
                &OBJ.iter().map(|&v| (v as u64 + 100, v)).collect::<Vec<_>>(),
            );
            if i > 0 {
                f.features[5].located = true;
                f.features[4].located = true;
                f.features[4].track = 100;
            }
            f
        })
        .collect();
    let sc = score_tracks(&frames, &m, &s, &ScoreParams::default());
    for f in sc.frames.iter().skip(1) {
        assert_eq!((f.located, f.located_correct, f.correct), (2, 1, 5));
    }
    assert!((sc.mean_accuracy - 5.0 / 6.0).abs() < 1e-12);
    assert_eq!(sc.detected_mean_accuracy, 1.0);
}

#[test]
fn a_valid_correspondence_is_kept_while_another_track_comes_nearer() {
    let (m, s) = setup();
    // A neighbour of vertex 0: one edge away, well inside the 5 % radius.
    let n = m
        .faces
        .iter()
        .find(|f| f.contains(&0))
        .map(|f| *f.iter().find(|&&v| v != 0).unwrap())
        .unwrap();
    let radius = 0.05 * m.total_area().sqrt();
    let edge = hkt_track::mesh::dist(m.positions[0], m.positions[n as usize]);
    assert!(edge < 0.8 * radius, "edge {edge} radius {radius}");
    // Object: vertex 0, own track 1. Track 2 sits on the object on frames 2 and 3 while
    // track 1 is one edge away (still valid: no switch under CLEAR MOT); on frame 4 track
    // 1 is gone, so track 2 takes over (a switch, the old track absent).
    let frames = vec![
        frame(0, &[(1, 0)]),
        frame(1, &[(1, 0), (2, n)]),
        frame(2, &[(1, n), (2, 0)]),
        frame(3, &[(1, n), (2, 0)]),
        frame(4, &[(2, 0)]),
    ];
    let sc = score_tracks(&frames, &m, &s, &ScoreParams::default());
    assert_eq!(sc.identity_switches, 1);
    assert_eq!(sc.frames[4].switches, 1);
    let c = sc.switch_causes;
    assert_eq!(
        (c.crowded, c.absent, c.moved_away, c.back_to_own),
        (2, 1, 0, 0)
    );
    // Covered on frames 1..=4, by its own track on 1..=3.
    assert!((c.own_share - 0.75).abs() < 1e-12, "{}", c.own_share);
}

#[test]
fn a_track_that_flickers_off_its_point_jumps_each_time() {
    let (m, s) = setup();
    // Track 1 is born on vertex 0 and reported on vertex 3 (far away) on frames 3 and 5,
    // back on 0 on frames 4 and 6; track 2 stays on vertex 1 throughout; track 9 is born on
    // frame 2 and stays.
    let v = |i: u64| if i == 3 || i == 5 { 3 } else { 0 };
    let frames: Vec<ObservedFrame> = (0..7)
        .map(|i| {
            let mut f = vec![(1, v(i)), (2, 1)];
            if i >= 2 {
                f.push((9, 4));
            }
            frame(i, &f)
        })
        .collect();
    let sc = score_tracks(&frames, &m, &s, &ScoreParams::default());
    let j = sc.track_jumps;
    // Judged: tracks 1 and 2 on frames 1..=6 (12), track 9 on 3..=6 (4).
    assert_eq!(j.track_frames, 16);
    assert_eq!((j.jumps, j.returns), (2, 2));
    assert_eq!(j.tracks, 3);
    assert!((j.never_left - 2.0 / 3.0).abs() < 1e-12);
    // 2 jumps in 16 track-frames is 12.5 per 100: the jump target fails. Frames 2, 3 and
    // 5 have 2 of 3 features correct (track 9's birth, track 1 off its point), so half
    // the scored frames reach 80 %: the frames target fails too. The first and last
    // frames score alike: no drift.
    assert!((j.per_100_track_frames - 12.5).abs() < 1e-12);
    assert_eq!(sc.frames_at_80, 0.5);
    assert_eq!(
        (
            sc.targets.frames,
            sc.targets.jumps,
            sc.targets.drift,
            sc.targets.all
        ),
        (false, false, true, false),
        "{:?}",
        sc.targets
    );
    // A perfect tracker never jumps.
    let still: Vec<ObservedFrame> = (0..5).map(|i| frame(i, &[(1, 0), (2, 1)])).collect();
    let sc = score_tracks(&still, &m, &s, &ScoreParams::default());
    assert_eq!((sc.track_jumps.jumps, sc.track_jumps.never_left), (0, 1.0));
}

#[test]
fn targets_are_judged_at_their_bounds() {
    // On the bounds: met.
    assert!(Targets::judge(0.9, 1.0, -5.0).all);
    assert!(Targets::judge(0.9, 1.0, 5.0).all);
    // Just past each bound: that target alone fails.
    let t = Targets::judge(0.8999, 1.0, 0.0);
    assert_eq!(
        (t.frames, t.jumps, t.drift, t.all),
        (false, true, true, false)
    );
    let t = Targets::judge(1.0, 1.004, 0.0);
    assert_eq!(
        (t.frames, t.jumps, t.drift, t.all),
        (true, false, true, false)
    );
    let t = Targets::judge(1.0, 0.0, -5.01);
    assert_eq!(
        (t.frames, t.jumps, t.drift, t.all),
        (true, true, false, false)
    );
    // A score that could not be measured meets nothing.
    let t = Targets::judge(f64::NAN, f64::NAN, f64::NAN);
    assert_eq!(t, Targets::default());
}
