//! Where tracks are on a frame: the daemon locates each track's point on the reference
//! on the new frame ([`FrameProcessor::locate`], diffusion distances to matched
//! landmarks), before the track update (where the position evidence looks for a track,
//! and where a track no feature continues is reported) and after it (the point each
//! track is exported at; reference points for tracks born on this frame). The exported
//! points are then polished against their neighbours ([`polish_points`]) and smoothed
//! over time ([`smooth_points`]): each frame's point errs by about the scoring radius
//! afresh, and the previous frame's point carried by the local motion is a second,
//! independent estimate.

use std::collections::BTreeMap;

use super::processor::FrameProcessor;
use crate::hkt::Match;
use crate::tracks::carry::{LocalAlign, LocalAlignParams};
use crate::tracks::{FrameTracks, Prediction, Source, TrackState};

/// Where a track's reference point is looked for: within this share of `sqrt(area)` of
/// the feature the track was given (a little beyond the scoring's correctness radius).
const REFINE_RADIUS: f64 = 0.06;
/// A new track's feature is looked for on the reference within its distance to the
/// nearest landmark plus this share of `sqrt(area)` around that landmark's reference vertex.
const BIRTH_MARGIN: f64 = 0.05;

/// Tracks of the previous frame located on this frame: track -> (vertex of `shape`,
/// share of landmarks agreeing).
pub(super) type LocatedTracks = BTreeMap<u64, (usize, f64)>;

/// Where the tracks of the previous frame are now: each one's point on the reference
/// located on this frame, near where the track's previous feature is carried to
/// ([`crate::tracks::TrackParams::predict_radius`]), from the reference matches and the
/// previous-frame matches carried to the reference (previous feature -> its track ->
/// the track's reference point). This is where the position evidence looks for the
/// track, the point it is exported at (a detected feature sits a few per cent from it:
/// local HKS maxima move as the body deforms; a location from the reference does not
/// drift the way one chained frame to frame does), and where a track no feature
/// continues is reported. `p` is the previous good frame, `r` the reference, `carry` the
/// surface carry from `p` to `shape` ([`local_align`]; `None` when off).
#[allow(clippy::too_many_arguments)]
pub(super) fn locate_previous_tracks<P: FrameProcessor>(
    proc: &P,
    shape: &P::Shape,
    p: &P::Shape,
    r: &P::Shape,
    state: &TrackState,
    ref_matches: &[Match],
    prev_matches: &[Match],
    carry: Option<&LocalAlign>,
) -> (LocatedTracks, Vec<Prediction>) {
    let mesh = proc.mesh(shape);
    let unit = mesh.total_area().sqrt();
    let mut ref_located = LocatedTracks::new();
    let mut predicted: Vec<Prediction> = Vec::new();
    let carried = &state.previous;
    let tracks = &state.tracks;
    let ref_point = |t: &u64| tracks.get(t).and_then(|x| x.ref_point);
    let mut landmarks: Vec<Match> = ref_matches.to_vec();
    for m in prev_matches {
        if let Some(rp) = carried.get(&m.b).and_then(ref_point) {
            if !landmarks.iter().any(|x| x.b == rp || x.a == m.a) {
                landmarks.push(Match {
                    a: m.a,
                    b: rp,
                    score: m.score,
                });
            }
        }
    }
    let pm = proc.mesh(p);
    let params = &state.params;
    // Where to look: the previous feature carried by the surface around it. The
    // location's errors drift with the pose (diffusion distances on a partial view are
    // not quite the reference's), and a prior centred on where the surface took the
    // point, rather than a wide one around where it was, keeps them from building up.
    let mut buf = Vec::with_capacity(prev_matches.len());
    let (mut queries, mut near, mut ids) = (Vec::new(), Vec::new(), Vec::new());
    for (&pv, t) in carried {
        if let Some(rp) = ref_point(t) {
            queries.push(rp);
            let was = pm.positions[pv];
            let centre = match carry {
                Some(a) => {
                    let k = params.smooth_neighbours;
                    a.carry(was, mean_motion(mesh, pm, prev_matches, was, k, &mut buf))
                }
                None => was,
            };
            near.push((centre, params.predict_radius * unit));
            ids.push(*t);
        }
    }
    let found = proc.locate(shape, r, &landmarks, &queries, &near);
    for (&t, m) in ids.iter().zip(found) {
        if let Some(m) = m {
            ref_located.insert(t, (m.a, m.score));
            predicted.push(Prediction {
                track: t,
                vertex: m.a,
                position: mesh.positions[m.a],
            });
        }
    }
    (ref_located, predicted)
}

/// The point each track is exported at: its reference point as located before the
/// update; a track that was not carried from the previous frame (revived by a
/// reference match) is located now, near the feature it was given, with the other
/// tracks' features and the reference matches as landmarks. A track born on this frame
/// gets its reference point the other way round (its feature located on the
/// reference), where the reference saw that surface. `r` is the reference, `out` this
/// frame's track update; returns one vertex of `shape` per assignment.
pub(super) fn place_tracks<P: FrameProcessor>(
    proc: &P,
    shape: &P::Shape,
    r: &P::Shape,
    state: &mut TrackState,
    out: &FrameTracks,
    ref_located: &LocatedTracks,
    ref_matches: &[Match],
) -> Vec<usize> {
    let mesh = proc.mesh(shape);
    let unit = mesh.total_area().sqrt();
    let mut point_of: Vec<usize> = out.assignments.iter().map(|a| a.vertex).collect();
    for (k, a) in out.assignments.iter().enumerate() {
        if let Some(&(v, _)) = ref_located.get(&a.track) {
            point_of[k] = v;
        }
    }
    let ref_points: Vec<Option<usize>> = out
        .assignments
        .iter()
        .map(|a| state.tracks.get(&a.track).and_then(|t| t.ref_point))
        .collect();
    // The rest (tracks without a located prediction), near the feature the track was
    // given.
    let todo: Vec<usize> = (0..out.assignments.len())
        .filter(|&k| {
            ref_points[k].is_some() && !ref_located.contains_key(&out.assignments[k].track)
        })
        .collect();
    // Tracks born on this frame: their feature located on the reference, looked for
    // around the nearest landmark's reference vertex (bodies move piecewise rigidly,
    // so the feature lies about as far from that vertex as from the landmark here).
    // (A new track without an anchor is exactly one with source `New`.)
    let born: Vec<usize> = (0..out.assignments.len())
        .filter(|&k| out.assignments[k].source == Source::New)
        .collect();
    // Landmarks for both (only when there is something to locate): the reference
    // matches and the tracks' features with their reference points.
    let mut landmarks: Vec<Match> = Vec::new();
    if !(todo.is_empty() && born.is_empty()) {
        landmarks.extend_from_slice(ref_matches);
        for (a, rp) in out.assignments.iter().zip(&ref_points) {
            if let Some(rv) = rp {
                if !landmarks.iter().any(|m| m.b == *rv || m.a == a.vertex) {
                    landmarks.push(Match {
                        a: a.vertex,
                        b: *rv,
                        score: a.confidence,
                    });
                }
            }
        }
    }
    if !todo.is_empty() {
        let queries: Vec<usize> = todo.iter().filter_map(|&k| ref_points[k]).collect();
        let near: Vec<([f64; 3], f64)> = todo
            .iter()
            .map(|&k| {
                (
                    mesh.positions[out.assignments[k].vertex],
                    REFINE_RADIUS * unit,
                )
            })
            .collect();
        for (&k, m) in todo
            .iter()
            .zip(proc.locate(shape, r, &landmarks, &queries, &near))
        {
            if let Some(m) = m {
                point_of[k] = m.a;
            }
        }
    }
    let ref_pos = &proc.mesh(r).positions;
    if !born.is_empty() {
        let swapped: Vec<Match> = landmarks.iter().map(|m| m.swapped()).collect();
        let q: Vec<usize> = born.iter().map(|&k| out.assignments[k].vertex).collect();
        let near: Vec<([f64; 3], f64)> = q
            .iter()
            .map(|&v| {
                let x = mesh.positions[v];
                landmarks
                    .iter()
                    .map(|m| (crate::mesh::dist(mesh.positions[m.a], x), m.b))
                    .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                    .map_or(([0.0; 3], 0.0), |(d, b)| {
                        (ref_pos[b], d + BIRTH_MARGIN * unit)
                    })
            })
            .collect();
        for (&k, m) in born.iter().zip(proc.locate(r, shape, &swapped, &q, &near)) {
            if let Some(m) = m {
                state.set_reference_point(out.assignments[k].track, m.a);
            }
        }
    }
    point_of
}

/// The exported points' last two steps, on one adjacency of `mesh`: [`polish_points`]
/// against the reference (`None` on the reference frame itself), then [`smooth_points`];
/// last, every exported point is noted in the state for the next frame. The points are
/// the assignments' (`point_of`) and the located tracks' (`located`); `carry` is the
/// surface carry from `prev` to `mesh` ([`local_align`]; `None` when off).
#[allow(clippy::too_many_arguments)]
pub(super) fn polish_and_smooth(
    mesh: &crate::mesh::Mesh,
    reference: Option<&crate::mesh::Mesh>,
    prev: Option<&crate::mesh::Mesh>,
    carry: Option<&LocalAlign>,
    prev_matches: &[Match],
    state: &mut TrackState,
    out: &FrameTracks,
    point_of: &mut [usize],
    located: &mut [(u64, usize, f64)],
) {
    let p = state.params;
    let mut points: Vec<(u64, &mut usize)> = out
        .assignments
        .iter()
        .map(|a| a.track)
        .zip(point_of.iter_mut())
        .chain(located.iter_mut().map(|l| (l.0, &mut l.1)))
        .collect();
    let reference = reference.filter(|_| p.polish_radius > 0.0);
    let prev = prev.filter(|_| p.smooth_weight > 0.0 && !prev_matches.is_empty());
    if reference.is_some() || prev.is_some() {
        let adj = crate::mesh::topology::vertex_neighbors(mesh);
        if let Some(r) = reference {
            polish_points(mesh, &adj, r, state, &mut points);
        }
        if let Some(pm) = prev {
            smooth_points(mesh, &adj, pm, carry, prev_matches, state, &mut points);
        }
    }
    for (track, v) in points {
        state.note_exported(track, mesh.positions[*v]);
    }
}

/// Polish the exported points ([`crate::tracks::TrackParams::polish_radius`]): each
/// track's point on this frame may move to the vertex nearby whose straight-line
/// distances to the points of the tracks nearest it agree best with those of the tracks'
/// reference points on the reference (`reference`), which stay; as the matcher polishes
/// match ends ([`crate::hkt::polish`]), so the same gates (a point its neighbours already
/// agree with stays; a move must cut the disagreement by 30 %). `points`: (track, its
/// vertex of `mesh`).
fn polish_points(
    mesh: &crate::mesh::Mesh,
    adj: &crate::mesh::topology::Adjacency,
    reference: &crate::mesh::Mesh,
    state: &TrackState,
    points: &mut [(u64, &mut usize)],
) {
    let ref_point = |t: u64| state.tracks.get(&t).and_then(|x| x.ref_point);
    let mut ends: Vec<(usize, usize)> = Vec::new();
    let mut slot: Vec<usize> = Vec::new();
    for (k, (track, v)) in points.iter().enumerate() {
        if let Some(rp) = ref_point(*track) {
            ends.push((**v, rp));
            slot.push(k);
        }
    }
    let p = crate::hkt::polish::PolishParams {
        radius: state.params.polish_radius,
        ..Default::default()
    };
    crate::hkt::polish::polish_one_side(mesh, adj, reference, &mut ends, &p);
    for (&(v, _), &k) in ends.iter().zip(&slot) {
        *points[k].1 = v;
    }
}

/// Smooth the exported points over time ([`crate::tracks::TrackParams::smooth_weight`]):
/// a track exported on the previous good frame has a second estimate of its point, the
/// previous point moved by the mean motion of the nearest previous-frame matches
/// (`prev_matches`: `a` = vertex of `mesh`, `b` = vertex of `prev`). The point exported
/// is the vertex nearest the weighted mean of the two, searched over the surface around
/// the point found (so it does not jump a gap to another limb), unless they lie more
/// than the gate apart. Why: the point found each frame (located from the reference, or
/// the detected feature) errs by a few per cent of `sqrt(area)` afresh every frame, the
/// carried one by the motion estimate's error, and the mean of the two errs less; the
/// errors of a track near the 5 % scoring radius then cross it less often.
fn smooth_points(
    mesh: &crate::mesh::Mesh,
    adj: &crate::mesh::topology::Adjacency,
    prev: &crate::mesh::Mesh,
    carry: Option<&LocalAlign>,
    prev_matches: &[Match],
    state: &TrackState,
    points: &mut [(u64, &mut usize)],
) {
    let p = state.params;
    let unit = mesh.total_area().sqrt();
    let d = crate::mesh::dist;
    let mut buf: Vec<(f64, usize)> = Vec::with_capacity(prev_matches.len());
    for (track, v) in points.iter_mut() {
        let Some(was) = state.exported_on_previous(*track) else {
            continue;
        };
        let motion = mean_motion(mesh, prev, prev_matches, was, p.smooth_neighbours, &mut buf);
        let carried = match carry {
            Some(a) => a.carry(was, motion),
            None => crate::mesh::add(was, motion),
        };
        let found = mesh.positions[**v];
        if d(carried, found) <= p.smooth_gate * unit {
            let w = p.smooth_weight;
            let target: [f64; 3] = std::array::from_fn(|c| (found[c] + w * carried[c]) / (1.0 + w));
            // The vertex nearest the mean among those connected to the found one within
            // reach (ties: the lower vertex number).
            let reach = 1.5 * d(target, found);
            **v = std::iter::once(**v)
                .chain(crate::hkt::polish::ball(adj, &mesh.positions, **v, reach))
                .map(|u| (d(mesh.positions[u], target), u))
                .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
                .map_or(**v, |x| x.1);
        }
    }
}

/// The surface carry between `prev` and `mesh` ([`LocalAlign`]) with the tracker's
/// parameters (`unit` = `sqrt(area)` of `mesh`); `None` when it is off. Built once a
/// frame: the prior ([`locate_previous_tracks`]) and the smoothing both carry with it.
pub(super) fn local_align<'a>(
    prev: &'a crate::mesh::Mesh,
    mesh: &'a crate::mesh::Mesh,
    p: &crate::tracks::TrackParams,
    unit: f64,
) -> Option<LocalAlign<'a>> {
    (p.carry_radius > 0.0).then(|| {
        let params = LocalAlignParams {
            radius: p.carry_radius * unit,
            points: p.carry_points,
            iterations: p.carry_iterations,
            ..Default::default()
        };
        LocalAlign::new(prev, mesh, &params)
    })
}

/// The mean motion from `prev` to `mesh` of the `k` previous-frame matches (`a` = vertex
/// of `mesh`, `b` = vertex of `prev`) nearest to `was` on `prev` (ties: the earlier
/// match); no motion without matches. `buf` is scratch space.
fn mean_motion(
    mesh: &crate::mesh::Mesh,
    prev: &crate::mesh::Mesh,
    prev_matches: &[Match],
    was: [f64; 3],
    k: usize,
    buf: &mut Vec<(f64, usize)>,
) -> [f64; 3] {
    buf.clear();
    buf.extend(
        prev_matches
            .iter()
            .enumerate()
            .map(|(i, m)| (crate::mesh::dist(prev.positions[m.b], was), i)),
    );
    buf.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    buf.truncate(k.max(1));
    if buf.is_empty() {
        return [0.0; 3];
    }
    let mut motion = [0.0; 3];
    for &(_, i) in buf.iter() {
        let m = &prev_matches[i];
        for (c, x) in motion.iter_mut().enumerate() {
            *x += mesh.positions[m.a][c] - prev.positions[m.b][c];
        }
    }
    motion.map(|x| x / buf.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::processor::{
        AnalyseReport, FrameError, IndexProcessor, IndexShape, LoadedFrame,
    };
    use crate::mesh::shapes::grid;
    use crate::tracks::{Assignment, FrameInput, TrackParams};

    /// A 20 x 20 grid moved 2 units along x between two frames, every vertex matched to
    /// itself; one track exported at (10, 10) on the first frame and found at (15, 10)
    /// (3 units past where the motion takes it) on the second. Returns the point exported
    /// on the second frame and the state after it.
    fn second_point(params: TrackParams) -> ((f64, f64), TrackState) {
        let prev = grid(20, 20);
        let mut cur = prev.clone();
        for p in &mut cur.positions {
            p[0] += 2.0;
        }
        let id = |i: usize, j: usize| j * 21 + i;
        let mut st = TrackState::new(params);
        let first = st.update(&FrameInput::reference(0, &[id(10, 10)]));
        let track = first.assignments[0].track;
        st.note_exported(track, prev.positions[id(10, 10)]);
        let matches: Vec<Match> = (0..prev.vertex_count())
            .map(|v| Match {
                a: v,
                b: v,
                score: 1.0,
            })
            .collect();
        let found = id(13, 10);
        st.update(&FrameInput {
            frame: 1,
            features: &[found],
            ref_matches: &[],
            prev_matches: &[],
            is_reference: false,
            positions: &[],
            predicted: &[],
        });
        let out = FrameTracks {
            assignments: vec![Assignment {
                vertex: found,
                track,
                confidence: 1.0,
                source: Source::Previous,
                ref_vertex: None,
                prev_vertex: None,
            }],
            stats: Default::default(),
        };
        let mut point_of = vec![found];
        let carry = local_align(&prev, &cur, &st.params, cur.total_area().sqrt());
        polish_and_smooth(
            &cur,
            None,
            Some(&prev),
            carry.as_ref(),
            &matches,
            &mut st,
            &out,
            &mut point_of,
            &mut [],
        );
        let p = cur.positions[point_of[0]];
        ((p[0], p[1]), st)
    }

    /// [`second_point`] with this smoothing weight and gate: (x of the point, state).
    fn smoothed(weight: f64, gate: f64) -> (f64, TrackState) {
        let ((x, y), st) = second_point(TrackParams {
            smooth_weight: weight,
            smooth_gate: gate,
            ..TrackParams::default()
        });
        assert_eq!(y, 10.0);
        (x, st)
    }

    #[test]
    fn the_exported_point_is_the_weighted_mean_of_the_found_and_the_carried_one() {
        // Carried: (10 + 2, 10); found: (15, 10); weight 3: (15 + 3 * 12) / 4 = 12.75,
        // whose nearest vertex is at x = 13.
        let (x, st) = smoothed(3.0, 0.2);
        assert_eq!(x, 13.0);
        // The exported point is what the next frame carries.
        let t = *st.tracks.keys().next().unwrap();
        assert_eq!(
            st.tracks[&t].exported.map(|(p, _)| p.map(f64::from_bits)),
            Some([13.0, 10.0, 0.0])
        );
        // Weight 1: 13.5 (ties go to the lower vertex number, x = 13); a heavy weight
        // follows the motion: 12.
        assert_eq!(smoothed(1.0, 0.2).0, 13.0);
        assert_eq!(smoothed(100.0, 0.2).0, 12.0);
    }

    #[test]
    fn no_smoothing_when_off_or_when_the_two_points_lie_beyond_the_gate() {
        // Off: the found point.
        assert_eq!(smoothed(0.0, 0.2).0, 15.0);
        // 3 units apart; sqrt(area) = 20, so a gate of 0.1 (2 units) keeps the found
        // point (a correction), 0.2 (4 units) smooths.
        assert_eq!(smoothed(3.0, 0.1).0, 15.0);
        assert_eq!(smoothed(3.0, 0.2).0, 13.0);
    }

    /// The index double ([`IndexProcessor`]), recording the priors it is asked to locate
    /// within (and locating nothing).
    struct PriorRecorder {
        inner: IndexProcessor,
        priors: std::sync::Mutex<Vec<([f64; 3], f64)>>,
    }

    impl FrameProcessor for PriorRecorder {
        type Shape = IndexShape;
        fn load(&self, path: &std::path::Path, max: usize) -> Result<LoadedFrame, FrameError> {
            self.inner.load(path, max)
        }
        fn analyse(
            &self,
            mesh: crate::mesh::Mesh,
            warm: Option<&IndexShape>,
        ) -> Result<(IndexShape, AnalyseReport), FrameError> {
            self.inner.analyse(mesh, warm)
        }
        fn mesh<'a>(&self, s: &'a IndexShape) -> &'a crate::mesh::Mesh {
            self.inner.mesh(s)
        }
        fn features<'a>(&self, s: &'a IndexShape) -> &'a [usize] {
            self.inner.features(s)
        }
        fn match_to(&self, a: &IndexShape, b: &IndexShape) -> Result<Vec<Match>, FrameError> {
            self.inner.match_to(a, b)
        }
        fn locate(
            &self,
            _: &IndexShape,
            _: &IndexShape,
            _: &[Match],
            queries: &[usize],
            near: &[([f64; 3], f64)],
        ) -> Vec<Option<Match>> {
            self.priors.lock().unwrap().extend_from_slice(near);
            vec![None; queries.len()]
        }
        fn save(&self, s: &IndexShape, w: &mut dyn std::io::Write) -> std::io::Result<()> {
            self.inner.save(s, w)
        }
        fn restore(&self, r: &mut dyn std::io::Read) -> Result<IndexShape, FrameError> {
            self.inner.restore(r)
        }
    }

    /// The prior a previous track is located within on the next frame, for these
    /// parameters: a bumpy 40 x 40 sheet shifted by `SHIFT`, every vertex matched to
    /// itself, one reference track on vertex 840. Returns (centre, radius, the track's
    /// vertex on the previous frame, sqrt(area)).
    fn prior(params: TrackParams) -> ([f64; 3], f64, [f64; 3], f64) {
        let mut prev = grid(40, 40);
        for p in &mut prev.positions {
            let (x, y) = (p[0] / 40.0, p[1] / 40.0);
            *p = [x, y, 0.1 * (6.0 * x).sin() * (5.0 * y).cos()];
        }
        let cur = crate::mesh::shapes::translated(&prev, SHIFT);
        let shape = |mesh: crate::mesh::Mesh| IndexShape {
            mesh,
            features: Vec::new(),
        };
        let (p, c) = (shape(prev), shape(cur));
        let mut st = TrackState::new(params);
        st.update(&FrameInput::reference(0, &[840]));
        let matches: Vec<Match> = (0..p.mesh.vertex_count())
            .map(|v| Match {
                a: v,
                b: v,
                score: 1.0,
            })
            .collect();
        let rec = PriorRecorder {
            inner: IndexProcessor {
                stride: 1,
                delay_ms: 0,
            },
            priors: Default::default(),
        };
        let carry = local_align(&p.mesh, &c.mesh, &st.params, c.mesh.total_area().sqrt());
        let (located, predicted) =
            locate_previous_tracks(&rec, &c, &p, &p, &st, &[], &matches, carry.as_ref());
        assert!(located.is_empty() && predicted.is_empty());
        let near = rec.priors.into_inner().unwrap();
        assert_eq!(near.len(), 1);
        (
            near[0].0,
            near[0].1,
            p.mesh.positions[840],
            c.mesh.total_area().sqrt(),
        )
    }

    const SHIFT: [f64; 3] = [0.01, -0.02, 0.0];

    #[test]
    fn a_track_is_looked_for_around_where_the_surface_carries_its_previous_feature() {
        let (centre, radius, was, unit) = prior(TrackParams::default());
        let want = crate::mesh::add(was, SHIFT);
        assert!(
            crate::mesh::dist(centre, want) < 1e-9,
            "{centre:?} vs {want:?}"
        );
        assert!((radius - TrackParams::default().predict_radius * unit).abs() < 1e-12);
        // Without the carry: around where the feature was.
        let (centre, radius, was, unit) = prior(TrackParams {
            carry_radius: 0.0,
            predict_radius: 0.08,
            ..TrackParams::default()
        });
        assert_eq!(centre, was);
        assert!((radius - 0.08 * unit).abs() < 1e-12);
    }

    #[test]
    fn mean_motion_is_that_of_the_nearest_matches() {
        let prev = grid(4, 1);
        let mut cur = prev.clone();
        // Vertices 0 and 1 move +1 in x, the rest +3.
        for (i, p) in cur.positions.iter_mut().enumerate() {
            p[0] += if i < 2 { 1.0 } else { 3.0 };
        }
        let m = |v: usize| Match {
            a: v,
            b: v,
            score: 1.0,
        };
        let matches: Vec<Match> = (0..prev.vertex_count()).map(m).collect();
        let mut buf = Vec::new();
        let near0 = mean_motion(&cur, &prev, &matches, prev.positions[0], 2, &mut buf);
        assert_eq!(near0, [1.0, 0.0, 0.0]);
        let all = mean_motion(&cur, &prev, &matches, prev.positions[0], 100, &mut buf);
        let want =
            (2.0 * 1.0 + (prev.vertex_count() - 2) as f64 * 3.0) / prev.vertex_count() as f64;
        assert!((all[0] - want).abs() < 1e-12);
        assert_eq!(
            mean_motion(&cur, &prev, &[], [0.0; 3], 4, &mut buf),
            [0.0; 3]
        );
    }

    #[test]
    fn polishing_puts_a_point_back_where_its_neighbours_agree() {
        // Reference and frame the same 20 x 20 grid; tracks anchored at every third
        // vertex; one track's point 2 vertices off.
        let mesh = grid(20, 20);
        let id = |i: usize, j: usize| j * 21 + i;
        let anchors: Vec<usize> = (1..20)
            .step_by(3)
            .flat_map(|j| (1..20).step_by(3).map(move |i| id(i, j)))
            .collect();
        let run = |radius: f64| -> (usize, Vec<usize>) {
            let mut st = TrackState::new(TrackParams {
                polish_radius: radius,
                smooth_weight: 0.0,
                ..TrackParams::default()
            });
            let out = st.update(&FrameInput::reference(0, &anchors));
            let mut point_of: Vec<usize> = out.assignments.iter().map(|a| a.vertex).collect();
            let k = anchors.iter().position(|&v| v == id(10, 10)).unwrap();
            point_of[k] = id(12, 10);
            polish_and_smooth(
                &mesh,
                Some(&mesh),
                None,
                None,
                &[],
                &mut st,
                &out,
                &mut point_of,
                &mut [],
            );
            (k, point_of)
        };
        let (k, polished) = run(3.0);
        assert_eq!(polished[k], id(10, 10));
        // The others agree already and stay.
        for (i, (&p, &a)) in polished.iter().zip(&anchors).enumerate() {
            if i != k {
                assert_eq!(p, a);
            }
        }
        let (k, off) = run(0.0);
        assert_eq!(off[k], id(12, 10));
    }
}
