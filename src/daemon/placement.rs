//! Where tracks are on a frame: the daemon locates each track's point on the reference
//! on the new frame ([`FrameProcessor::locate`], diffusion distances to matched
//! landmarks), before the track update (where the position evidence looks for a track,
//! and where a track no feature continues is reported) and after it (the point each
//! track is exported at; reference points for tracks born on this frame).

use std::collections::BTreeMap;

use super::processor::FrameProcessor;
use crate::hkt::Match;
use crate::tracks::{FrameTracks, Prediction, Source, TrackState};

/// Where a track's point is looked for on the next frame: within this share of
/// `sqrt(area)` of where it was (motion between frames at capture rates is well below).
const PREDICT_RADIUS: f64 = 0.08;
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
/// located on this frame, near where the track was, from the reference matches and the
/// previous-frame matches carried to the reference (previous feature -> its track ->
/// the track's reference point). This is where the position evidence looks for the
/// track, the point it is exported at (a detected feature sits a few per cent from it:
/// local HKS maxima move as the body deforms; a location from the reference does not
/// drift the way one chained frame to frame does), and where a track no feature
/// continues is reported. `p` is the previous good frame, `r` the reference.
pub(super) fn locate_previous_tracks<P: FrameProcessor>(
    proc: &P,
    shape: &P::Shape,
    p: &P::Shape,
    r: &P::Shape,
    state: &TrackState,
    ref_matches: &[Match],
    prev_matches: &[Match],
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
    let (mut queries, mut near, mut ids) = (Vec::new(), Vec::new(), Vec::new());
    for (&pv, t) in carried {
        if let Some(rp) = ref_point(t) {
            queries.push(rp);
            // Between frames a point moves little: look near where it was.
            near.push((pm.positions[pv], PREDICT_RADIUS * unit));
            ids.push(*t);
        }
    }
    for (&t, m) in ids
        .iter()
        .zip(proc.locate(shape, r, &landmarks, &queries, &near))
    {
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
        let swapped: Vec<Match> = landmarks
            .iter()
            .map(|m| Match {
                a: m.b,
                b: m.a,
                score: m.score,
            })
            .collect();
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
