//! Locating points of one scan on another from landmarks ([`hkt::locate`]), on the CC0
//! CGAL hand (`tests/data/hand.off`) against a shuffled copy and a half-space cut, truth by
//! `source_index`. Runs everywhere (no ../shared).

use crate::matching_util::*;
use hkt_track::hkt::locate::{locate, locate_near, score_at, LocateParams};
use hkt_track::hkt::{MatchParams, Shape};
use hkt_track::mesh::{dist, Mesh};

const K: usize = 100;

fn hand() -> Mesh {
    load(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/hand.off"))
}

/// The vertex of `b` that is file vertex `file` of the hand, if present.
fn vertex_of(b: &Shape, file: u32) -> Option<usize> {
    b.mesh.source_index.iter().position(|&s| s == file)
}

/// True landmark pairs for every `step`-th feature of `a` present in `b`.
fn landmarks(a: &Shape, b: &Shape, step: usize) -> Vec<(usize, usize)> {
    a.features
        .iter()
        .step_by(step)
        .filter_map(|&v| vertex_of(b, a.mesh.source_index[v]).map(|w| (v, w)))
        .collect()
}

/// The hand, its faces with centroid z above the centroid minus 10 % of its extent, and true
/// landmarks for every second feature of the hand present in the part.
fn hand_and_cut() -> (Shape, Shape, Vec<(usize, usize)>) {
    let full = hand();
    let (lo, hi) = full.bounding_box().unwrap();
    let ext = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
    let part = half_space(&full, [0.0, 0.0, 1.0], -0.1 * ext);
    let p = MatchParams::default();
    let (a, b) = (prepare(&full, K, &p), prepare(&part, K, &p));
    let lm = landmarks(&a, &b, 2);
    (a, b, lm)
}

#[test]
fn features_are_located_on_a_shuffled_copy_from_true_landmarks() {
    let full = hand();
    let copy = shuffled(&full, 3);
    let p = MatchParams::default();
    let (a, b) = (prepare(&full, K, &p), prepare(&copy, K, &p));
    let lm = landmarks(&a, &b, 3);
    assert!(lm.len() >= 10, "{} landmarks", lm.len());
    let unit = a.area.sqrt();
    let located = locate(&a, &b, &lm, &a.features, &LocateParams::default());
    let mut close = 0;
    for (&q, l) in a.features.iter().zip(&located) {
        let truth = vertex_of(&b, a.mesh.source_index[q]).unwrap();
        if let Some(l) = l {
            let e = dist(b.mesh.positions[l.vertex], b.mesh.positions[truth]) / unit;
            if e <= 0.03 {
                close += 1;
            }
            assert!((0.0..=1.0).contains(&l.score));
            let w: f64 = l.peak.iter().map(|x| x.1).sum();
            assert!((w - 1.0).abs() < 1e-9, "peak weights sum to {w}");
        }
    }
    // Landmarks themselves are located from the others (a point is not its own landmark),
    // so this counts every feature.
    let n = a.features.len();
    eprintln!("{close} of {n} features located within 3 %");
    assert!(
        close as f64 >= 0.9 * n as f64,
        "{close} of {n} features within 3 % of sqrt(area)"
    );
}

#[test]
fn points_outside_the_other_view_are_rarely_located_and_too_few_landmarks_locate_nothing() {
    let (a, b, lm) = hand_and_cut();
    assert!(lm.len() >= 8, "{} landmarks", lm.len());
    let lp = LocateParams {
        locality: 0.3,
        max_spread: 0.05,
        min_fraction: 0.7,
        ..LocateParams::default()
    };
    let absent: Vec<usize> = a
        .features
        .iter()
        .copied()
        .filter(|&v| vertex_of(&b, a.mesh.source_index[v]).is_none())
        .collect();
    assert!(
        absent.len() >= 5,
        "{} features outside the cut",
        absent.len()
    );
    let located = locate(&a, &b, &lm, &absent, &lp);
    let n_loc = located.iter().flatten().count();
    eprintln!("{n_loc} of {} absent features located", absent.len());
    assert!(
        n_loc as f64 <= 0.2 * absent.len() as f64,
        "{n_loc} of {} absent features located",
        absent.len()
    );
    let few = locate(&a, &b, &lm[..2], &a.features, &lp);
    assert!(few.iter().all(|l| l.is_none()));
}

#[test]
fn the_early_stopping_scan_locates_exactly_what_scoring_every_candidate_does() {
    // locate_near stops scoring a candidate once its votes cannot reach the peak of the
    // best seen so far; that must change nothing, to the bit, against the full scan.
    use hkt_track::hkt::locate::{locate_near, locate_near_exhaustive};
    let (a, b, lm) = hand_and_cut();
    let unit = b.mesh.total_area().sqrt();
    // Priors: the true position (radius 8 %), and for every third query one 5 % off it,
    // so the vertex nearest to the prior is not the answer.
    let (mut queries, mut near) = (Vec::new(), Vec::new());
    for (i, &v) in a.features.iter().enumerate() {
        if let Some(w) = vertex_of(&b, a.mesh.source_index[v]) {
            let mut c = b.mesh.positions[w];
            if i % 3 == 0 {
                c[0] += 0.05 * unit;
            }
            queries.push(v);
            near.push((c, 0.08 * unit));
        }
    }
    for lp in [
        LocateParams::default(),
        LocateParams {
            locality: 0.3,
            max_spread: 0.05,
            ..LocateParams::default()
        },
    ] {
        let fast = locate_near(&a, &b, &lm, &queries, &near, &lp);
        let slow = locate_near_exhaustive(&a, &b, &lm, &queries, &near, &lp);
        let n = fast.iter().flatten().count();
        assert!(n * 2 >= queries.len(), "{n} of {} located", queries.len());
        assert_eq!(fast, slow);
    }
}

/// `score_at` scores a given correspondence as `locate_near` scores its best vertex: at the
/// vertex `locate_near` picks the two agree, no other vertex within the radius scores
/// higher, and `at_prior` is the score at the prior's centre (the refinement step of the
/// matcher compares the last two).
#[test]
fn score_at_agrees_with_the_located_vertex_and_bounds_the_others() {
    let (a, b, lm) = hand_and_cut();
    let p = LocateParams {
        min_fraction: 0.0,
        ..LocateParams::default()
    };
    let r = 0.05 * b.area.sqrt();
    let queries: Vec<usize> = lm.iter().map(|x| x.0).collect();
    let near: Vec<([f64; 3], f64)> = lm.iter().map(|x| (b.mesh.positions[x.1], r)).collect();
    let located = locate_near(&a, &b, &lm, &queries, &near, &p);
    let at: Vec<usize> = located
        .iter()
        .zip(&lm)
        .map(|(l, x)| l.as_ref().map_or(x.1, |l| l.vertex))
        .collect();
    let scores = score_at(&a, &b, &lm, &queries, &at, &p);
    let truth = score_at(
        &a,
        &b,
        &lm,
        &queries,
        &lm.iter().map(|x| x.1).collect::<Vec<_>>(),
        &p,
    );
    let mut checked = 0;
    for ((l, s), t) in located.iter().zip(&scores).zip(&truth) {
        if let Some(l) = l {
            let s = s.expect("a located vertex has a score");
            assert!((s - l.score).abs() < 1e-12, "{s} vs {}", l.score);
            // The true vertex lies within the radius, so it scores no higher; it is the
            // prior's centre, whose share the located point carries.
            assert!(t.unwrap_or(0.0) <= l.score + 1e-12);
            assert_eq!(l.at_prior, *t);
            checked += 1;
        }
    }
    assert!(checked * 2 >= lm.len(), "{checked} of {}", lm.len());
}
