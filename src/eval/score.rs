//! Scoring feature tracks against ground truth on a template surface.
//!
//! Input: per frame, the features the tracker reported, each with its track id and the
//! template point it truly lies on (from the simulator's truth), plus, when the tracker
//! matched it to the reference frame, the true point of that reference vertex.
//! Definitions (`r` = `radius_rel * sqrt(template area)`, distances geodesic on the rest
//! template by the heat method):
//!
//! * a track's **reference point** is the true point of its first observation (for tracks
//!   anchored at the reference frame, the reference feature's point);
//! * in a frame, a feature **carries a correct track** when its track was born in an
//!   earlier frame and the track's reference point lies within `r` of the feature's true
//!   point. Features on tracks born in this frame are *new* and count as not correct (so
//!   restarting every track every frame scores zero). The reference frame itself (every
//!   feature new by construction) is left out of the accuracy figures;
//! * **identity switches** (as in multi-object tracking): the *objects* are the reference
//!   features' true points; in each later frame an object is covered by the track that
//!   covered it last while that track's point is still within `r` of it (the CLEAR MOT
//!   rule: a valid correspondence is kept), otherwise by the reported point nearest to it
//!   within `r`; a switch is counted when the covering track id differs from the last
//!   track that covered the object. The rate is switches per 100 object-frames of
//!   coverage. [`SwitchCauses`] says why they happened and how many more a plain
//!   nearest-point rule would count;
//! * **track jumps** (the same question asked of the tracks, [`TrackJumps`]): a track
//!   *leaves its point* on an observation whose true point lies beyond `r` from the
//!   track's reference point when its previous observation (or its birth) lay within it;
//!   the rate is jumps per 100 judged track-frames (observations after the first). Where
//!   many tracks crowd one spot, the object-side count above grows with their number
//!   (another track takes over an object whenever the last one flickers), while this one
//!   counts each track's own failures once;
//! * **track length**: frames in which a track was observed;
//! * **drift**: mean accuracy over the last tenth of the scored frames minus that over the
//!   first tenth, in percentage points;
//! * **reference-match accuracy**: share of features matched to the reference whose matched
//!   reference vertex lies within `r` of their true point (the matcher alone, without
//!   chaining).

use std::collections::{BTreeMap, HashMap};

use super::geodesic::GeodesicSolver;
use super::metrics::median;
use super::SurfacePoint;
use crate::mesh::Mesh;

/// One feature of one frame, with its truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObservedFeature {
    /// Track id the tracker gave it.
    pub track: u64,
    /// Template point the feature's vertex truly lies on.
    pub truth: SurfacePoint,
    /// Template point of the reference vertex it was matched to, if any.
    pub ref_truth: Option<SurfacePoint>,
    /// Not a detected feature but a track's located point (`"source": "located"`).
    pub located: bool,
}

/// One frame of tracker output with truth.
#[derive(Clone, Debug, PartialEq)]
pub struct ObservedFrame {
    /// Frame index (frames are scored in this order).
    pub frame: u64,
    /// This frame is the tracker's reference.
    pub is_reference: bool,
    /// Its features.
    pub features: Vec<ObservedFeature>,
}

/// Knobs of the scoring.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScoreParams {
    /// Correctness radius as a share of sqrt(template area) (issue: 0.05).
    pub radius_rel: f64,
    /// Share of the sequence compared at each end for drift (0.1 = tenths).
    pub drift_share: f64,
}

impl Default for ScoreParams {
    fn default() -> Self {
        Self {
            radius_rel: 0.05,
            drift_share: 0.1,
        }
    }
}

/// Scores of one frame.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct FrameScore {
    /// Frame index.
    pub frame: u64,
    /// The tracker's reference frame (not in the accuracy figures).
    pub is_reference: bool,
    /// Features reported.
    pub features: usize,
    /// Features on tracks born in this frame.
    pub new: usize,
    /// Features carrying a correct track.
    pub correct: usize,
    /// `correct / features` (0 without features).
    pub accuracy: f64,
    /// Of the features, track points reported where no feature was detected.
    pub located: usize,
    /// Of those, correct.
    pub located_correct: usize,
    /// Features matched to the reference.
    pub ref_matched: usize,
    /// Of those, matched to a reference vertex within the radius.
    pub ref_correct: usize,
    /// Of the `new` features, those whose true point an older track's reference point
    /// already covers (within the radius, straight-line on the template): a track was
    /// available but not continued.
    pub new_covered: usize,
    /// Of the features on older tracks that are not correct, those that another older
    /// track would have covered (a wrong association rather than a slid point).
    pub wrong_covered: usize,
    /// Identity switches counted in this frame.
    pub switches: usize,
    /// Distinct tracks seen in this frame.
    pub live_tracks: usize,
}

/// Distribution of track lengths (frames observed).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct LengthStats {
    /// Number of tracks.
    pub tracks: usize,
    /// Shortest.
    pub min: usize,
    /// Median.
    pub median: f64,
    /// Mean.
    pub mean: f64,
    /// Longest.
    pub max: usize,
    /// Counts in buckets `1`, `2-4`, `5-9`, `10-24`, `25-49`, `50-99`, `100+`.
    pub histogram: Vec<(String, usize)>,
}

/// Accuracy at both ends of the sequence.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Drift {
    /// Frames in each end window.
    pub window: usize,
    /// Mean accuracy over the first window.
    pub first: f64,
    /// Mean accuracy over the last window.
    pub last: f64,
    /// `100 * (last - first)` percentage points (negative = getting worse).
    pub points: f64,
}

/// Everything [`score_tracks`] measured.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct TrackScore {
    /// Parameters.
    pub params: ScoreParams,
    /// Correctness radius in template units.
    pub radius: f64,
    /// Per frame, in frame order.
    pub frames: Vec<FrameScore>,
    /// Frames scored (excluding the reference frame).
    pub scored_frames: usize,
    /// Mean per-frame accuracy over the scored frames.
    pub mean_accuracy: f64,
    /// The same over detected features only (located track points left out).
    pub detected_mean_accuracy: f64,
    /// Median per-frame accuracy.
    pub median_accuracy: f64,
    /// Share of scored frames with accuracy >= 0.8 (the target asks >= 0.9).
    pub frames_at_80: f64,
    /// Share of reference matches within the radius, over all scored frames.
    pub ref_match_accuracy: f64,
    /// Identity switches in all.
    pub identity_switches: usize,
    /// Switches per 100 object-frames of coverage.
    pub switches_per_100_frames: f64,
    /// Reference objects (reference features) followed for switches.
    pub objects: usize,
    /// Why the switches happened.
    pub switch_causes: SwitchCauses,
    /// How often tracks left their own point.
    pub track_jumps: TrackJumps,
    /// Track lengths.
    pub track_length: LengthStats,
    /// Drift.
    pub drift: Drift,
    /// Which of the tracking targets these scores meet.
    pub targets: Targets,
}

/// The tracking goals a simulated 100-frame dance is held to (issue 5): at least
/// [`Targets::MIN_FRAMES_AT_80`] of the frames with >= 80 % of their features on a correct
/// track, at most [`Targets::MAX_JUMPS`] track jumps per 100 track-frames (the per-track
/// reading of "one identity switch per track per 100 frames"), and drift within
/// [`Targets::MAX_DRIFT`] points. The object-side switch count is reported beside them and
/// not judged here: where several tracks crowd one spot it counts every hand-over.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Targets {
    /// `frames_at_80 >= MIN_FRAMES_AT_80`.
    pub frames: bool,
    /// `track_jumps.per_100_track_frames <= MAX_JUMPS`.
    pub jumps: bool,
    /// `|drift.points| <= MAX_DRIFT`.
    pub drift: bool,
    /// All three.
    pub all: bool,
}

impl Targets {
    /// Share of frames that must have >= 80 % of their features correct.
    pub const MIN_FRAMES_AT_80: f64 = 0.9;
    /// Track jumps per 100 track-frames, at most.
    pub const MAX_JUMPS: f64 = 1.0;
    /// Drift (last tenth against the first, percentage points), at most this far from 0.
    pub const MAX_DRIFT: f64 = 5.0;

    /// Judge scores against the targets (a NaN score fails its target).
    pub fn judge(frames_at_80: f64, jumps_per_100: f64, drift_points: f64) -> Targets {
        let frames = frames_at_80 >= Self::MIN_FRAMES_AT_80;
        let jumps = jumps_per_100 <= Self::MAX_JUMPS;
        let drift = drift_points.abs() <= Self::MAX_DRIFT;
        Targets {
            frames,
            jumps,
            drift,
            all: frames && jumps && drift,
        }
    }
}

/// What the identity switches were (each switch counted once, under the first that fits).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SwitchCauses {
    /// Not switches: the track that covered the object before is still within the
    /// radius, but another track's point is nearer (two tracks on one spot). A rule that
    /// always takes the nearest point would count these as switches as well.
    pub crowded: usize,
    /// Switches where the track that covered it before is reported on this frame, but
    /// outside the radius.
    pub moved_away: usize,
    /// Switches where the track that covered it before is not reported on this frame.
    pub absent: usize,
    /// Switches back to the object's own track (the reference feature's).
    pub back_to_own: usize,
    /// Object-frames covered by the object's own track (share of covered object-frames).
    pub own_share: f64,
}

/// How often tracks leave the surface point they were born on (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct TrackJumps {
    /// Observations judged: every observation of a track after its first.
    pub track_frames: usize,
    /// Judged observations beyond the radius whose previous observation (or birth) was
    /// within it.
    pub jumps: usize,
    /// `100 * jumps / track_frames` (0 without judged observations).
    pub per_100_track_frames: f64,
    /// Judged observations back within the radius after one beyond it.
    pub returns: usize,
    /// Tracks with at least one judged observation.
    pub tracks: usize,
    /// Share of those that never left their point.
    pub never_left: f64,
}

/// Exact identity of a surface point for de-duplicating geodesic sources.
fn key(p: &SurfacePoint) -> [u64; 6] {
    [
        p.verts[0] as u64,
        p.verts[1] as u64,
        p.verts[2] as u64,
        p.bary[0].to_bits(),
        p.bary[1].to_bits(),
        p.bary[2].to_bits(),
    ]
}

/// Geodesic distance queries grouped by source, answered in batches so that only a few
/// distance fields are alive at a time.
#[derive(Default)]
struct Queries {
    sources: Vec<SurfacePoint>,
    index: HashMap<[u64; 6], usize>,
    /// Per source: (query point, output slot).
    asks: Vec<Vec<(SurfacePoint, usize)>>,
    slots: usize,
}

impl Queries {
    fn source(&mut self, p: SurfacePoint) -> usize {
        let k = key(&p);
        if let Some(&i) = self.index.get(&k) {
            return i;
        }
        self.sources.push(p);
        self.asks.push(Vec::new());
        self.index.insert(k, self.sources.len() - 1);
        self.sources.len() - 1
    }

    fn ask(&mut self, source: usize, at: SurfacePoint) -> usize {
        self.asks[source].push((at, self.slots));
        self.slots += 1;
        self.slots - 1
    }

    fn answer(&self, solver: &GeodesicSolver) -> Vec<f64> {
        let mut out = vec![f64::INFINITY; self.slots];
        const BATCH: usize = 64;
        for start in (0..self.sources.len()).step_by(BATCH) {
            let end = (start + BATCH).min(self.sources.len());
            let fields = solver.distances_from_points(&self.sources[start..end]);
            for (s, field) in (start..end).zip(&fields) {
                for (p, slot) in &self.asks[s] {
                    out[*slot] = p.interpolate(|v| field[v]);
                }
            }
        }
        out
    }
}

/// Score tracker output against truth. `template` is the rest body the truth points are
/// on and `solver` a geodesic solver built on it. Frames are sorted by `frame` first.
pub fn score_tracks(
    frames: &[ObservedFrame],
    template: &Mesh,
    solver: &GeodesicSolver,
    params: &ScoreParams,
) -> TrackScore {
    let mut order: Vec<usize> = (0..frames.len()).collect();
    order.sort_by_key(|&i| frames[i].frame);
    let radius = params.radius_rel * template.total_area().sqrt();

    // Births: the first observation of every track (frame position, point).
    let mut birth: BTreeMap<u64, (usize, SurfacePoint)> = BTreeMap::new();
    let mut length: BTreeMap<u64, usize> = BTreeMap::new();
    for (pos, &fi) in order.iter().enumerate() {
        let mut seen_here = std::collections::BTreeSet::new();
        for f in &frames[fi].features {
            birth.entry(f.track).or_insert((pos, f.truth));
            if seen_here.insert(f.track) {
                *length.entry(f.track).or_insert(0) += 1;
            }
        }
    }

    let mut q = Queries::default();
    // Track correctness: distance from the track's birth point to each observation.
    let mut track_slot: Vec<Vec<Option<usize>>> = Vec::with_capacity(order.len());
    for (pos, &fi) in order.iter().enumerate() {
        let mut row = Vec::with_capacity(frames[fi].features.len());
        for f in &frames[fi].features {
            let (bpos, bpt) = birth[&f.track];
            if bpos < pos {
                let s = q.source(bpt);
                row.push(Some(q.ask(s, f.truth)));
            } else {
                row.push(None);
            }
        }
        track_slot.push(row);
    }
    // Reference-match correctness.
    let mut ref_slot: Vec<Vec<Option<usize>>> = Vec::with_capacity(order.len());
    for &fi in &order {
        let row = frames[fi]
            .features
            .iter()
            .map(|f| {
                f.ref_truth.map(|rt| {
                    let s = q.source(rt);
                    q.ask(s, f.truth)
                })
            })
            .collect();
        ref_slot.push(row);
    }
    // Objects for identity switches: the features of the reference frame (or, without
    // one, of the first frame).
    let obj_pos = order
        .iter()
        .position(|&i| frames[i].is_reference)
        .unwrap_or(0);
    let objects: Vec<SurfacePoint> = order
        .get(obj_pos)
        .map(|&i| frames[i].features.iter().map(|f| f.truth).collect())
        .unwrap_or_default();
    // cover_slot[o][pos][j] = slot of distance object o -> feature j of frame at pos.
    let mut cover_slot: Vec<Vec<Vec<usize>>> = Vec::with_capacity(objects.len());
    for o in &objects {
        let s = q.source(*o);
        let mut per_frame = Vec::with_capacity(order.len());
        for (pos, &fi) in order.iter().enumerate() {
            if pos <= obj_pos {
                per_frame.push(Vec::new());
                continue;
            }
            per_frame.push(
                frames[fi]
                    .features
                    .iter()
                    .map(|f| q.ask(s, f.truth))
                    .collect(),
            );
        }
        cover_slot.push(per_frame);
    }

    let d = q.answer(solver);

    // Identity switches per frame.
    let mut switches_at = vec![0usize; order.len()];
    let mut coverage_frames = 0usize;
    let mut total_switches = 0usize;
    let mut causes = SwitchCauses::default();
    let (mut own_frames, mut covered_frames) = (0usize, 0usize);
    for (o, slots) in cover_slot.iter().enumerate() {
        let own = order.get(obj_pos).map(|&i| frames[i].features[o].track);
        let mut last: Option<u64> = None;
        let mut covered = 0usize;
        for (pos, &fi) in order.iter().enumerate() {
            if pos <= obj_pos {
                continue;
            }
            let mut best: Option<(f64, u64)> = None;
            for (j, &slot) in slots[pos].iter().enumerate() {
                let dist = d[slot];
                if dist <= radius && best.is_none_or(|(bd, _)| dist < bd) {
                    best = Some((dist, frames[fi].features[j].track));
                }
            }
            // Where the track that covered the object last is now, if reported.
            let last_dist = last.and_then(|l| {
                slots[pos]
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| frames[fi].features[j].track == l)
                    .map(|(_, &slot)| d[slot])
                    .min_by(f64::total_cmp)
            });
            // CLEAR MOT: a correspondence stays while it is valid (within the radius),
            // even if another track's point came nearer.
            let cover = match (last, last_dist, best) {
                (Some(l), Some(x), Some((_, t))) if x <= radius => {
                    if t != l {
                        causes.crowded += 1;
                    }
                    Some(l)
                }
                (_, _, b) => b.map(|(_, t)| t),
            };
            if let Some(t) = cover {
                covered += 1;
                covered_frames += 1;
                if Some(t) == own {
                    own_frames += 1;
                }
                if let Some(l) = last {
                    if l != t {
                        switches_at[pos] += 1;
                        total_switches += 1;
                        match last_dist {
                            Some(_) => causes.moved_away += 1,
                            None => causes.absent += 1,
                        }
                        if Some(t) == own {
                            causes.back_to_own += 1;
                        }
                    }
                }
                last = Some(t);
            }
        }
        coverage_frames += covered.saturating_sub(1);
    }

    // Track jumps: each track's observations in frame order, judged against its birth point.
    let mut jumps = TrackJumps::default();
    let mut on_point: BTreeMap<u64, bool> = BTreeMap::new();
    let mut left: std::collections::BTreeSet<u64> = std::collections::BTreeSet::new();
    for (pos, &fi) in order.iter().enumerate() {
        for (j, f) in frames[fi].features.iter().enumerate() {
            let Some(slot) = track_slot[pos][j] else {
                continue;
            };
            let now = d[slot] <= radius;
            let before = on_point.insert(f.track, now).unwrap_or(true);
            jumps.track_frames += 1;
            if before && !now {
                jumps.jumps += 1;
                left.insert(f.track);
            } else if !before && now {
                jumps.returns += 1;
            }
        }
    }
    jumps.tracks = on_point.len();
    if jumps.track_frames > 0 {
        jumps.per_100_track_frames = 100.0 * jumps.jumps as f64 / jumps.track_frames as f64;
    }
    if jumps.tracks > 0 {
        jumps.never_left = 1.0 - left.len() as f64 / jumps.tracks as f64;
    }

    let mut out_frames = Vec::with_capacity(order.len());
    let mut ref_m = 0usize;
    let mut ref_c = 0usize;
    for (pos, &fi) in order.iter().enumerate() {
        let fr = &frames[fi];
        let mut fs = FrameScore {
            frame: fr.frame,
            is_reference: fr.is_reference,
            features: fr.features.len(),
            switches: switches_at[pos],
            ..FrameScore::default()
        };
        let mut live = std::collections::BTreeSet::new();
        let older: Vec<[f64; 3]> = birth
            .values()
            .filter(|(b, _)| *b < pos)
            .map(|(_, p)| p.position(template))
            .collect();
        let covered = |f: &ObservedFeature| {
            let x = f.truth.position(template);
            older.iter().any(|p| crate::mesh::dist(*p, x) <= radius)
        };
        for (j, f) in fr.features.iter().enumerate() {
            live.insert(f.track);
            if f.located {
                fs.located += 1;
            }
            match track_slot[pos][j] {
                Some(s) if d[s] <= radius => {
                    fs.correct += 1;
                    if f.located {
                        fs.located_correct += 1;
                    }
                }
                Some(_) => {
                    if covered(f) {
                        fs.wrong_covered += 1;
                    }
                }
                None => {
                    fs.new += 1;
                    if covered(f) {
                        fs.new_covered += 1;
                    }
                }
            }
            if let Some(s) = ref_slot[pos][j] {
                fs.ref_matched += 1;
                if d[s] <= radius {
                    fs.ref_correct += 1;
                }
            }
        }
        fs.live_tracks = live.len();
        fs.accuracy = if fs.features > 0 {
            fs.correct as f64 / fs.features as f64
        } else {
            0.0
        };
        if !fr.is_reference {
            ref_m += fs.ref_matched;
            ref_c += fs.ref_correct;
        }
        out_frames.push(fs);
    }

    let scored: Vec<f64> = out_frames
        .iter()
        .filter(|f| !f.is_reference)
        .map(|f| f.accuracy)
        .collect();
    let detected: Vec<f64> = out_frames
        .iter()
        .filter(|f| !f.is_reference)
        .map(|f| {
            let n = f.features - f.located;
            if n > 0 {
                (f.correct - f.located_correct) as f64 / n as f64
            } else {
                0.0
            }
        })
        .collect();
    let n = scored.len();
    let mean = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let window = if n == 0 {
        0
    } else {
        ((params.drift_share * n as f64).round() as usize).clamp(1, n)
    };
    let first = mean(&scored[..window]);
    let last = mean(&scored[n - window..]);

    let lengths: Vec<usize> = length.values().copied().collect();
    let buckets: [(&str, usize, usize); 7] = [
        ("1", 1, 1),
        ("2-4", 2, 4),
        ("5-9", 5, 9),
        ("10-24", 10, 24),
        ("25-49", 25, 49),
        ("50-99", 50, 99),
        ("100+", 100, usize::MAX),
    ];
    let histogram = buckets
        .iter()
        .map(|&(name, lo, hi)| {
            (
                name.to_string(),
                lengths.iter().filter(|&&l| l >= lo && l <= hi).count(),
            )
        })
        .collect();
    let lf: Vec<f64> = lengths.iter().map(|&l| l as f64).collect();
    let track_length = LengthStats {
        tracks: lengths.len(),
        min: lengths.iter().copied().min().unwrap_or(0),
        median: median(&lf),
        mean: mean(&lf),
        max: lengths.iter().copied().max().unwrap_or(0),
        histogram,
    };

    let mut score = TrackScore {
        params: params.clone(),
        radius,
        scored_frames: n,
        mean_accuracy: mean(&scored),
        detected_mean_accuracy: mean(&detected),
        median_accuracy: median(&scored),
        frames_at_80: if n > 0 {
            scored.iter().filter(|&&a| a >= 0.8).count() as f64 / n as f64
        } else {
            f64::NAN
        },
        ref_match_accuracy: if ref_m > 0 {
            ref_c as f64 / ref_m as f64
        } else {
            f64::NAN
        },
        identity_switches: total_switches,
        switches_per_100_frames: if coverage_frames > 0 {
            100.0 * total_switches as f64 / coverage_frames as f64
        } else {
            0.0
        },
        objects: objects.len(),
        switch_causes: SwitchCauses {
            own_share: if covered_frames > 0 {
                own_frames as f64 / covered_frames as f64
            } else {
                0.0
            },
            ..causes
        },
        track_jumps: jumps,
        track_length,
        drift: Drift {
            window,
            first,
            last,
            points: 100.0 * (last - first),
        },
        frames: out_frames,
        targets: Targets::default(),
    };
    score.targets = Targets::judge(
        score.frames_at_80,
        score.track_jumps.per_100_track_frames,
        score.drift.points,
    );
    score
}

/// Format a score as a per-frame table and a summary.
pub fn format_score(s: &TrackScore) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{:>6} {:>4} {:>8} {:>5} {:>8} {:>9} {:>9} {:>6}",
        "frame", "ref", "features", "new", "correct", "accuracy", "ref-match", "switch"
    );
    for f in &s.frames {
        let _ = writeln!(
            o,
            "{:>6} {:>4} {:>8} {:>5} {:>8} {:>8.1}% {:>9} {:>6}",
            f.frame,
            if f.is_reference { "*" } else { "" },
            f.features,
            f.new,
            f.correct,
            100.0 * f.accuracy,
            format!("{}/{}", f.ref_correct, f.ref_matched),
            f.switches
        );
    }
    let l = &s.track_length;
    let _ = writeln!(
        o,
        "\nframes scored {} (reference left out); radius {:.4} = {} sqrt(area)",
        s.scored_frames, s.radius, s.params.radius_rel
    );
    let _ = writeln!(
        o,
        "accuracy: mean {:.1}%, median {:.1}%; frames with >= 80% correct: {:.1}%",
        100.0 * s.mean_accuracy,
        100.0 * s.median_accuracy,
        100.0 * s.frames_at_80
    );
    let tot = |f: fn(&FrameScore) -> usize| -> usize {
        s.frames.iter().filter(|x| !x.is_reference).map(f).sum()
    };
    let located = tot(|x| x.located);
    if located > 0 {
        let _ = writeln!(
            o,
            "detected features only: mean {:.1}%; located track points: {} ({:.1}% correct)",
            100.0 * s.detected_mean_accuracy,
            located,
            100.0 * tot(|x| x.located_correct) as f64 / located as f64
        );
    }
    let _ = writeln!(
        o,
        "reference matches within radius: {:.1}%",
        100.0 * s.ref_match_accuracy
    );
    let (feats, new, new_cov, correct, wrong_cov) = (
        tot(|x| x.features),
        tot(|x| x.new),
        tot(|x| x.new_covered),
        tot(|x| x.correct),
        tot(|x| x.wrong_covered),
    );
    let pct = |x: usize| 100.0 * x as f64 / feats.max(1) as f64;
    let _ = writeln!(
        o,
        "losses: new tracks {:.1}% of features ({:.1}% where an older track covered the point), \
         wrong older tracks {:.1}% ({:.1}% where another older track was right)",
        pct(new),
        pct(new_cov),
        pct(feats - new - correct),
        pct(wrong_cov)
    );
    let _ = writeln!(
        o,
        "identity switches: {} over {} reference objects ({:.2} per 100 object-frames)",
        s.identity_switches, s.objects, s.switches_per_100_frames
    );
    let c = &s.switch_causes;
    let _ = writeln!(
        o,
        "switches: {} with the old track moved away, {} with it absent; {} back to the object's \
         own track; own track covers {:.1}% of covered object-frames; {} more by a nearest-point \
         rule (another track nearer while the old one is within the radius)",
        c.moved_away,
        c.absent,
        c.back_to_own,
        100.0 * c.own_share,
        c.crowded
    );
    let j = &s.track_jumps;
    let _ = writeln!(
        o,
        "track jumps (a track leaving the point it was born on): {} in {} judged track-frames \
         ({:.2} per 100), {} back on it; {:.1}% of {} tracks never left it",
        j.jumps,
        j.track_frames,
        j.per_100_track_frames,
        j.returns,
        100.0 * j.never_left,
        j.tracks
    );
    let hist: Vec<String> = l
        .histogram
        .iter()
        .map(|(k, v)| format!("{k}: {v}"))
        .collect();
    let _ = writeln!(
        o,
        "tracks: {} (length min {}, median {}, mean {:.1}, max {}; {})",
        l.tracks,
        l.min,
        l.median,
        l.mean,
        l.max,
        hist.join(", ")
    );
    let _ = writeln!(
        o,
        "drift: first {} frames {:.1}%, last {} frames {:.1}% ({:+.1} points)",
        s.drift.window,
        100.0 * s.drift.first,
        s.drift.window,
        100.0 * s.drift.last,
        s.drift.points
    );
    let t = &s.targets;
    let word = |ok: bool| if ok { "met" } else { "not met" };
    let _ = writeln!(
        o,
        "tracking targets (set for 100-frame dances): >= 80% correct in >= {:.0}% of \
         frames {}; <= {} track jump per 100 track-frames {}; drift within {} points {}",
        100.0 * Targets::MIN_FRAMES_AT_80,
        word(t.frames),
        Targets::MAX_JUMPS,
        word(t.jumps),
        Targets::MAX_DRIFT,
        word(t.drift)
    );
    o
}

/// Read a tracker output folder (`OUT/frames/*.tracks.json`, [`crate::export::FrameRecord`])
/// and the simulator's truth files in `truth_dir` (`<frame stem>.truth`), and pair every
/// reported feature with its true point on `template` (the simulator's rest body).
pub fn load_run(
    out_dir: &std::path::Path,
    truth_dir: &std::path::Path,
    template: &Mesh,
) -> Result<Vec<ObservedFrame>, super::EvalError> {
    use super::EvalError;
    use crate::export::FrameRecord;
    use std::path::{Path, PathBuf};

    let input = |path: &Path, reason: String| EvalError::Input {
        path: path.display().to_string(),
        reason,
    };
    let frames_dir = out_dir.join("frames");
    let rd = std::fs::read_dir(&frames_dir)
        .map_err(|e| input(&frames_dir, format!("cannot list tracker frames: {e}")))?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.ends_with(".tracks.json") && !n.starts_with('.'))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(input(&frames_dir, "no *.tracks.json files".into()));
    }
    let mut truth_cache: HashMap<String, Vec<SurfacePoint>> = HashMap::new();
    let mut truth_of = |source: &str| -> Result<Vec<SurfacePoint>, EvalError> {
        let stem = Path::new(source)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("")
            .to_string();
        if let Some(t) = truth_cache.get(&stem) {
            return Ok(t.clone());
        }
        let path = truth_dir.join(format!("{stem}.truth"));
        let ft = crate::simulate::truth::load(&path).map_err(|e| input(&path, e.to_string()))?;
        if ft.template_vertices as usize != template.vertex_count()
            || ft.template_triangles as usize != template.face_count()
        {
            return Err(input(
                &path,
                format!(
                    "truth is on a template of {} vertices / {} triangles, the scoring template has {} / {}",
                    ft.template_vertices,
                    ft.template_triangles,
                    template.vertex_count(),
                    template.face_count()
                ),
            ));
        }
        let pts = super::pairs::from_sim_truth(template, &ft.points);
        truth_cache.insert(stem, pts.clone());
        Ok(pts)
    };
    let mut out = Vec::with_capacity(files.len());
    for f in &files {
        let text = std::fs::read_to_string(f).map_err(|e| input(f, e.to_string()))?;
        let rec: FrameRecord = serde_json::from_str(&text)
            .map_err(|e| input(f, format!("not a frame track record: {e}")))?;
        let truth = truth_of(&rec.source)?;
        let ref_truth = truth_of(&rec.reference)?;
        let same_file = |a: &str, b: &str| Path::new(a).file_name() == Path::new(b).file_name();
        let mut features = Vec::with_capacity(rec.features.len());
        for (k, fr) in rec.features.iter().enumerate() {
            let t = *truth.get(fr.vertex as usize).ok_or_else(|| {
                input(
                    f,
                    format!(
                        "feature {k}: vertex {} beyond the {} truth records of {}",
                        fr.vertex,
                        truth.len(),
                        rec.source
                    ),
                )
            })?;
            let rt = match fr.ref_vertex {
                Some(rv) => Some(*ref_truth.get(rv as usize).ok_or_else(|| {
                    input(
                        f,
                        format!(
                            "feature {k}: reference vertex {rv} beyond {}",
                            rec.reference
                        ),
                    )
                })?),
                None => None,
            };
            features.push(ObservedFeature {
                track: fr.track,
                truth: t,
                ref_truth: rt,
                located: fr.source == crate::tracks::Source::Located,
            });
        }
        out.push(ObservedFrame {
            frame: rec.frame,
            is_reference: same_file(&rec.source, &rec.reference),
            features,
        });
    }
    Ok(out)
}

/// Score a tracker output folder against the simulator's truth in `truth_dir`, on the
/// simulator's shipped body (what `hkt-track score` and the demo call).
pub fn score_run(
    out_dir: &std::path::Path,
    truth_dir: &std::path::Path,
    params: &ScoreParams,
) -> Result<TrackScore, super::EvalError> {
    let body = crate::simulate::Body::default_body();
    let template = body.template();
    let frames = load_run(out_dir, truth_dir, template)?;
    let solver = GeodesicSolver::new(template)?;
    Ok(score_tracks(&frames, template, &solver, params))
}
