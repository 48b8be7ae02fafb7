//! Chaining per-frame matches into tracks that keep identity over long sequences.
//!
//! A *track* is one physical surface point followed through the sequence. Every good
//! frame brings its feature vertices and two sets of matches: to the *reference* shape
//! and to the *previous* good frame. [`TrackState::update`] turns them into one track id
//! per feature:
//!
//! * a match to reference feature `r` proposes the track anchored at `r` (identity is tied
//!   to the reference, so it does not drift however long the sequence is);
//! * a match to previous-frame vertex `p` proposes the track `p` carried (this keeps tracks
//!   alive through frames where the reference match fails, e.g. under large deformation);
//! * when positions are given, a feature and a live track's last seen position that are
//!   each other's nearest, clearly nearer than the runner-up (ratio test), propose that
//!   track too. On the simulated single-view dance this carries most features that
//!   neither match covers: the matcher leaves about a third of the features unmatched,
//!   and at 10 frames/s the nearest previous feature is the same surface point for ~92 %
//!   of them;
//! * each feature's proposals are *votes*: weight x score per source (`ref_weight`,
//!   `prev_weight`, `position_weight`), summed where sources name the same track. When
//!   the reference disagrees with what the previous frame carries, that counts as a
//!   *disagreement* (a quality figure) and the larger vote wins. The defaults let two
//!   agreeing carried sources outvote a lone reference match: measured on the simulated
//!   dance, previous-frame matches were 97 % right and reference matches 71 %;
//! * proposals are granted greedily by vote, each track to at most one feature per
//!   frame; a feature that gets nothing starts a new track;
//! * a track not seen (no feature given to it, no confident location noted with
//!   [`TrackState::note_located`]) for more than `max_gap` good frames ends. If its
//!   reference feature is matched again later, the track resumes under its old id: a
//!   reference feature is one surface point, and a body part that turns out of view and
//!   back is the same part (on two simulated dances, with locations keeping tracks alive,
//!   mean accuracy 74.1 / 78.1 -> 75.0 / 79.4 %, switches 21.2 / 14.6 -> 20.9 / 10.8 per
//!   100 object-frames; about neutral on the demo's dance, 76.2 -> 75.1 %, while the
//!   objects' own tracks cover them in 24 instead of 19 % of the frames).
//!
//! Everything here is deterministic (ordered maps, ties broken by vertex index) and
//! serialisable, so the daemon can save the state after each frame and resume exactly.
//!
//! ```
//! use hkt_track::hkt::Match;
//! use hkt_track::tracks::{FrameInput, TrackParams, TrackState};
//! let mut st = TrackState::new(TrackParams { max_gap: 2, ..TrackParams::default() });
//! // The reference frame: its features 10, 20 start two anchored tracks.
//! let first = st.update(&FrameInput::reference(0, &[10, 20]));
//! // Next frame: feature 7 matches reference 20 and previous 20; feature 8 matches nothing.
//! let ref_m = [Match { a: 7, b: 20, score: 0.9 }];
//! let prev_m = [Match { a: 7, b: 20, score: 0.8 }];
//! let out = st.update(&FrameInput { frame: 1, features: &[7, 8], ref_matches: &ref_m,
//!                                   prev_matches: &prev_m, is_reference: false,
//!                                   positions: &[], predicted: &[] });
//! assert_eq!(out.assignments[0].track, first.assignments[1].track);
//! assert_eq!(out.stats.new_tracks, 1);
//! ```

pub mod carry;
pub mod quality;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::hkt::Match;

/// Knobs of the chaining.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackParams {
    /// A track not seen for more than this many good frames ends.
    pub max_gap: u32,
    /// Matches below this score are ignored.
    pub min_confidence: f64,
    /// Weight of a previous-frame match's score in a feature's vote for a track.
    #[serde(default = "default_prev_weight")]
    pub prev_weight: f64,
    /// Weight of a reference match's score in the vote.
    #[serde(default = "default_ref_weight")]
    pub ref_weight: f64,
    /// Weight of the position evidence (a feature and a track's last position are each
    /// other's nearest, clearly nearer than the runner-up); 0 turns it off.
    #[serde(default = "default_position_weight")]
    pub position_weight: f64,
    /// Position evidence needs the nearest track within this share of the distance to
    /// the second nearest (a ratio test, so it needs no length scale).
    #[serde(default = "default_position_ratio")]
    pub position_ratio: f64,
    /// Report live tracks that no feature continued at their located point
    /// ([`Source::Located`]), where the caller located them.
    #[serde(default = "default_report_located")]
    pub report_located: bool,
    /// A frame's reference matches are used only when there are at least this share of
    /// the smaller feature set (the frame's or the reference's); fewer are dropped for
    /// that frame ([`TrackParams::reference_usable`]).
    #[serde(default = "default_ref_min_share")]
    pub ref_min_share: f64,
    /// Weight of a track's previous point, carried to this frame by the motion of the
    /// nearest previous-frame matches, against the point found for it on this frame: the
    /// exported point is their weighted mean (on the surface); 0 exports the point found.
    #[serde(default = "default_smooth_weight")]
    pub smooth_weight: f64,
    /// The carried point is used only when it lies within this share of `sqrt(area)` of
    /// the point found (farther, the found point is taken as a correction).
    #[serde(default = "default_smooth_gate")]
    pub smooth_gate: f64,
    /// Previous-frame matches nearest to the point whose mean motion carries it.
    #[serde(default = "default_smooth_neighbours")]
    pub smooth_neighbours: usize,
    /// The previous point is carried by aligning the previous frame's surface within
    /// this share of `sqrt(area)` around it to this frame ([`carry::LocalAlign`],
    /// started from the matches' mean motion); 0 = by the matches' mean motion alone.
    #[serde(default = "default_carry_radius")]
    pub carry_radius: f64,
    /// At most this many vertices of that surface are aligned.
    #[serde(default = "default_carry_points")]
    pub carry_points: usize,
    /// Alignment (ICP) iterations.
    #[serde(default = "default_carry_iterations")]
    pub carry_iterations: usize,
    /// Where a track's reference point is located on a new frame: within this share of
    /// `sqrt(area)` of its previous feature carried to the frame by the surface around it,
    /// as the smoothing carries its point (with `carry_radius = 0`: of where that feature
    /// was). Measured in
    /// docs/measurements.md (Tracker, session 27): 0.08 around where it was (before) -> 0.05 around the carried
    /// point, over 10 dances paired: accuracy +0.7 points, track jumps -0.08 per 100
    /// track-frames, frames at >= 80 % +3.2, switches +0.47 per 100 object-frames (0.06:
    /// +0.5, -0.05, +0.5, +0.15; 0.04: +0.4, -0.04, switches +0.75).
    #[serde(default = "default_predict_radius")]
    pub predict_radius: f64,
    /// Before the smoothing, each exported point may move to the vertex within this many
    /// mean edge lengths whose straight-line distances to the neighbouring tracks' points
    /// agree best with their reference points' ([`crate::hkt::polish::polish_one_side`]);
    /// 0 = off.
    #[serde(default = "default_polish_radius")]
    pub polish_radius: f64,
    /// The exported (polished, smoothed) point becomes the track's last position, which
    /// the next frame's position evidence compares features with; off, the point found
    /// on the frame (matched feature or located point) stays the last position.
    #[serde(default = "default_position_from_export")]
    pub position_from_export: bool,
}

fn default_prev_weight() -> f64 {
    TrackParams::default().prev_weight
}
fn default_ref_weight() -> f64 {
    TrackParams::default().ref_weight
}
fn default_position_weight() -> f64 {
    TrackParams::default().position_weight
}
fn default_position_ratio() -> f64 {
    TrackParams::default().position_ratio
}
fn default_report_located() -> bool {
    TrackParams::default().report_located
}
fn default_ref_min_share() -> f64 {
    TrackParams::default().ref_min_share
}
fn default_smooth_weight() -> f64 {
    TrackParams::default().smooth_weight
}
fn default_smooth_gate() -> f64 {
    TrackParams::default().smooth_gate
}
fn default_smooth_neighbours() -> usize {
    TrackParams::default().smooth_neighbours
}
fn default_carry_radius() -> f64 {
    TrackParams::default().carry_radius
}
fn default_carry_points() -> usize {
    TrackParams::default().carry_points
}
fn default_carry_iterations() -> usize {
    TrackParams::default().carry_iterations
}
fn default_predict_radius() -> f64 {
    TrackParams::default().predict_radius
}
fn default_polish_radius() -> f64 {
    TrackParams::default().polish_radius
}
fn default_position_from_export() -> bool {
    TrackParams::default().position_from_export
}

impl Default for TrackParams {
    fn default() -> Self {
        Self {
            max_gap: 5,
            min_confidence: 0.0,
            prev_weight: 1.0,
            ref_weight: 1.0,
            // Measured on three simulated 24-30 frame dances at 10k vertices (the tracker
            // replayed over the same cached features and matches, matcher of 98e9902):
            // weight 1 / 2 / 5 gave mean accuracy 68.1 / 74.1 / 77.6 % at ratio 0.6 and
            // 0.9; ratio 0.5 / 0.75 / 0.9 / 1.0 gave 68.4 / 76.3 / 76.6 / 76.5 % at
            // weight 2 (0 = off: 55.5 %).
            position_weight: 2.0,
            position_ratio: 0.9,
            report_located: true,
            // The matcher grows a reference match set from its tensor seeds only when
            // they are at least 6 and a fifth of the smaller feature set
            // (MatchParams::grow_min_seed_share), which is presumably why the counts
            // split: on the 40-frame simulated dance (seed 0) frames had 24-35 reference
            // matches, 93 % within the 5 % radius (285 of 306), or 4-9 (arms up or
            // folded, far from the reference pose), 51 % within it (88 of 173). Those few
            // steered tracks and located points wrong; dropping them (share 0.2; 12, 16
            // and 22 matches gave the same tracks, 8 did not): accuracy 75.0 -> 80.0 % and
            // 79.4 -> 81.9 %, switches 20.9 -> 10.0 and 10.8 -> 8.1 per 100 object-frames,
            // drift -4.6 -> -6.9 and +1.2 -> -3.0 points (40 / 30 frames, seeds 0 / 1).
            ref_min_share: 0.2,
            // Weight 6 with the exported point as the last position (below), against 3
            // without (session 18, docs/measurements.md, Tracker; track_spread): six 100-frame dances at
            // 30 frames/s mean accuracy median 89.8 -> 92.2 % (89.8 from session 17's runs
            // of the same dances and seeds), frames at >= 80 % >= 90 % in 6 of 6 runs (4 of
            // 6), drift within 5 points in 6 of 6 (3 of 6); four at 10 frames/s, paired,
            // +1.0 accuracy (SE 0.3, better in 4 of 4). Weight 9 was worse at 10 frames/s
            // (-1.2, worse in 4 of 4).
            smooth_weight: 6.0,
            smooth_gate: 0.15,
            smooth_neighbours: 4,
            // Against the matches' mean motion alone (0), six 100-frame dances paired
            // (docs/measurements.md, Tracker, session 26): track jumps -0.65 per 100 track-frames (SE
            // 0.15, fewer in 6 of 6), switches -0.92 per 100 object-frames (SE 0.41),
            // mean accuracy +0.66 points (SE 0.87). Radii 0.05-0.2 jumped more.
            carry_radius: 0.3,
            carry_points: 64,
            carry_iterations: 4,
            predict_radius: 0.05,
            polish_radius: 3.0,
            // Alone (weight 3): +0.9 points of mean accuracy at 30 frames/s (six runs,
            // SE 0.45), +0.0 at 10 frames/s (four runs, SE 0.17); on top of weight 6:
            // +1.1 (SE 0.5) at 30 and +0.5 (SE 0.4) at 10 frames/s, drift +2.1 points at
            // 30 frames/s (SE 0.3, better in 6 of 6).
            position_from_export: true,
        }
    }
}

impl TrackParams {
    /// Whether `matches` reference matches between scans of `features_a` and
    /// `features_b` features are enough to use ([`TrackParams::ref_min_share`]).
    pub fn reference_usable(&self, matches: usize, features_a: usize, features_b: usize) -> bool {
        matches as f64 >= self.ref_min_share * features_a.min(features_b) as f64
    }
}

/// What one frame brings to the chaining. Vertex numbers are internal indices of the
/// respective meshes (the exporter maps them to file indices).
#[derive(Clone, Copy, Debug)]
pub struct FrameInput<'a> {
    /// Frame index (for bookkeeping in track records).
    pub frame: u64,
    /// This frame's feature vertices.
    pub features: &'a [usize],
    /// Matches `a` = this frame's vertex, `b` = reference vertex.
    pub ref_matches: &'a [Match],
    /// Matches `a` = this frame's vertex, `b` = previous good frame's vertex.
    pub prev_matches: &'a [Match],
    /// This frame *is* the reference: every feature anchors a new track at itself.
    pub is_reference: bool,
    /// Positions of the features (same order as `features`), or empty when unknown
    /// (then there is no position evidence).
    pub positions: &'a [[f64; 3]],
    /// Where live tracks are predicted to be in this frame, e.g. their previous-frame
    /// points located on this frame ([`crate::hkt::locate`]). A prediction replaces the
    /// track's last seen position in the position evidence (tracks without one keep their
    /// last position), and a predicted track that no feature continues keeps its predicted
    /// vertex as its point for the next frame's prediction.
    pub predicted: &'a [Prediction],
}

impl<'a> FrameInput<'a> {
    /// The input for the reference frame itself.
    pub fn reference(frame: u64, features: &'a [usize]) -> Self {
        Self {
            frame,
            features,
            ref_matches: &[],
            prev_matches: &[],
            is_reference: true,
            positions: &[],
            predicted: &[],
        }
    }

    /// The same input with feature positions (same order as `features`).
    pub fn with_positions(self, positions: &'a [[f64; 3]]) -> Self {
        Self { positions, ..self }
    }

    /// The same input with predicted track positions.
    pub fn with_predictions(self, predicted: &'a [Prediction]) -> Self {
        Self { predicted, ..self }
    }
}

/// Where a live track is expected in the current frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// The track.
    pub track: u64,
    /// Vertex of the current frame (internal index).
    pub vertex: usize,
    /// Its position.
    pub position: [f64; 3],
}

/// Which evidence gave a feature its track.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// The reference match (previous frame had no opinion or lost).
    Reference,
    /// The previous-frame match (reference had no opinion or lost).
    Previous,
    /// Both agreed.
    Both,
    /// Neither: a new track.
    New,
    /// Not a detected feature: a live track's point located on the frame (see
    /// [`TrackState::note_located`]).
    Located,
}

/// The track given to one feature.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Assignment {
    /// The feature vertex (internal index of this frame's mesh).
    pub vertex: usize,
    /// Track id.
    pub track: u64,
    /// Confidence of the assignment in [0, 1] (0 for a new track that is not the reference).
    pub confidence: f64,
    /// Which evidence won.
    pub source: Source,
    /// The raw reference match of this feature (reference's internal vertex), if any.
    pub ref_vertex: Option<usize>,
    /// The raw previous-frame match (previous frame's internal vertex), if any.
    pub prev_vertex: Option<usize>,
}

/// Per-frame counts of the chaining.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameStats {
    /// Features with both a reference and a previous proposal.
    pub both_proposed: usize,
    /// Of those, how many proposed different tracks.
    pub disagreements: usize,
    /// `disagreements / both_proposed` (0 when nothing was proposed twice).
    pub disagreement_rate: f64,
    /// Features given an existing track.
    pub continued: usize,
    /// New tracks started.
    pub new_tracks: usize,
    /// Ended tracks resumed by a match to their reference feature.
    #[serde(default)]
    pub resumed_tracks: usize,
    /// Tracks that ended after this frame.
    pub ended_tracks: usize,
    /// Tracks alive after this frame.
    pub live_tracks: usize,
}

/// The result of [`TrackState::update`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameTracks {
    /// One per feature, in the order of `FrameInput::features`.
    pub assignments: Vec<Assignment>,
    /// Counts.
    pub stats: FrameStats,
}

/// One live track.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackInfo {
    /// Frame index where it started.
    pub first_frame: u64,
    /// Frame index where it was last seen.
    pub last_frame: u64,
    /// Good-frame counter when it was last seen (gaps count good frames only).
    pub last_good: u64,
    /// Frames it was seen in.
    pub observations: u64,
    /// The reference feature it is anchored at, if any.
    pub anchor: Option<usize>,
    /// Where it was last seen (`f64::to_bits` of x, y, z, so that the saved state restores
    /// bit-exactly), if positions were given.
    #[serde(default)]
    pub position: Option<[u64; 3]>,
    /// Its point on the reference frame (a reference vertex): the anchor for tracks
    /// anchored at a reference feature, or where the caller located the point of a track
    /// born later ([`TrackState::set_reference_point`]).
    #[serde(default)]
    pub ref_point: Option<usize>,
    /// Where it was last exported (`f64::to_bits` of x, y, z) and the good-frame counter
    /// then ([`TrackState::note_exported`]).
    #[serde(default)]
    pub exported: Option<([u64; 3], u64)>,
}

impl TrackInfo {
    /// Where it was last seen, if known.
    pub fn last_position(&self) -> Option<[f64; 3]> {
        self.position.map(|b| b.map(f64::from_bits))
    }
}

/// Totals over the run, kept small (ended tracks are folded in, not stored).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackTotals {
    /// Tracks ever started.
    pub created: u64,
    /// Tracks ended.
    pub ended: u64,
    /// Sum of observations of ended tracks.
    pub ended_observations: u64,
    /// Most observations of any track so far.
    pub longest: u64,
    /// Features that had both proposals, over the run.
    pub both_proposed: u64,
    /// Disagreements over the run.
    pub disagreements: u64,
}

/// The chaining state; serialisable so that a restart resumes exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackState {
    /// Knobs.
    pub params: TrackParams,
    /// Next track id to hand out.
    pub next_id: u64,
    /// Good frames seen so far.
    pub good_frames: u64,
    /// Live tracks by id.
    pub tracks: BTreeMap<u64, TrackInfo>,
    /// Reference feature vertex -> its live track.
    pub anchors: BTreeMap<usize, u64>,
    /// Previous good frame's feature vertex -> its track.
    pub previous: BTreeMap<usize, u64>,
    /// Run totals.
    pub totals: TrackTotals,
    /// Ended tracks anchored at a reference feature, by that reference vertex: a later
    /// match to the feature resumes the track under its id (one surface point, one id).
    /// At most one entry per reference feature.
    #[serde(default)]
    pub resumable: BTreeMap<usize, (u64, TrackInfo)>,
}

/// What a proposal asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Key {
    /// An existing live track.
    Track(u64),
    /// A new track anchored at this reference vertex (its old track ended or never was).
    NewAnchor(usize),
}

#[derive(Clone, Copy, Debug)]
struct Proposal {
    feature: usize,
    key: Key,
    /// Weighted evidence for the key (what the greedy grant sorts by).
    vote: f64,
    /// Combined confidence `1 - prod(1 - s)` of the evidence (what is reported).
    confidence: f64,
    source: Source,
}

/// Position evidence between `feats` (feature index, position) and `tracks` (id, last
/// position): pairs that are each other's nearest and pass the ratio test (nearest
/// distance <= `ratio` x second nearest), with strength `1 - d1 / d2` in [0, 1]. Scale-free:
/// no length threshold, only relative distances. Ties go to the earlier entry.
fn mutual_nearest(
    feats: &[(usize, [f64; 3])],
    tracks: &[(u64, [f64; 3])],
    ratio: f64,
) -> Vec<(usize, u64, f64)> {
    let d2 = |a: &[f64; 3], b: &[f64; 3]| {
        let d = crate::mesh::sub(*a, *b);
        crate::mesh::dot(d, d)
    };
    let mut out = Vec::new();
    if tracks.is_empty() {
        return out;
    }
    // Nearest feature of every track.
    let mut nearest_feature = vec![(usize::MAX, f64::INFINITY); tracks.len()];
    for (k, (_, x)) in feats.iter().enumerate() {
        for (ci, (_, p)) in tracks.iter().enumerate() {
            let d = d2(x, p);
            if d < nearest_feature[ci].1 {
                nearest_feature[ci] = (k, d);
            }
        }
    }
    let ratio2 = ratio * ratio;
    for (k, &(fi, x)) in feats.iter().enumerate() {
        let (mut best, mut b1, mut b2) = (usize::MAX, f64::INFINITY, f64::INFINITY);
        for (ci, (_, p)) in tracks.iter().enumerate() {
            let d = d2(&x, p);
            if d < b1 {
                b2 = b1;
                b1 = d;
                best = ci;
            } else if d < b2 {
                b2 = d;
            }
        }
        if best == usize::MAX || !b1.is_finite() || nearest_feature[best].0 != k {
            continue;
        }
        if b1 > ratio2 * b2 {
            continue;
        }
        let strength = if b2.is_finite() && b2 > 0.0 {
            (1.0 - (b1 / b2).sqrt()).clamp(0.0, 1.0)
        } else {
            1.0
        };
        out.push((fi, tracks[best].0, strength));
    }
    out
}

impl TrackState {
    /// An empty state.
    pub fn new(params: TrackParams) -> Self {
        Self {
            params,
            next_id: 0,
            good_frames: 0,
            tracks: BTreeMap::new(),
            anchors: BTreeMap::new(),
            previous: BTreeMap::new(),
            totals: TrackTotals::default(),
            resumable: BTreeMap::new(),
        }
    }

    /// Live tracks.
    pub fn live(&self) -> usize {
        self.tracks.len()
    }

    /// Live tracks with a predicted or known last position, in id order.
    fn positioned_tracks(&self, predicted: &[Prediction]) -> Vec<(u64, [f64; 3])> {
        let pred: BTreeMap<u64, [f64; 3]> =
            predicted.iter().map(|p| (p.track, p.position)).collect();
        self.tracks
            .iter()
            .filter_map(|(&id, t)| {
                pred.get(&id)
                    .copied()
                    .or(t.last_position())
                    .map(|p| (id, p))
            })
            .collect()
    }

    /// Whether this frame brings position evidence.
    fn uses_positions(&self, input: &FrameInput<'_>) -> bool {
        self.params.position_weight > 0.0
            && !input.is_reference
            && input.positions.len() == input.features.len()
    }
    /// Give every feature of a good frame its track, then end tracks past the gap.
    pub fn update(&mut self, input: &FrameInput<'_>) -> FrameTracks {
        const REF: u8 = 1;
        const PREV: u8 = 2;
        const POS: u8 = 4;
        let min_conf = self.params.min_confidence;
        let lookup = |ms: &[Match]| -> BTreeMap<usize, (usize, f64)> {
            // Keep the best match per vertex (the matcher is one-to-one, but do not rely on it).
            let mut m: BTreeMap<usize, (usize, f64)> = BTreeMap::new();
            for x in ms {
                if x.score.is_nan() || x.score < min_conf {
                    continue;
                }
                let e = m.entry(x.a).or_insert((x.b, x.score));
                if x.score > e.1 {
                    *e = (x.b, x.score);
                }
            }
            m
        };
        let ref_of = lookup(input.ref_matches);
        let prev_of = lookup(input.prev_matches);
        let p = self.params;
        let use_pos = self.uses_positions(input);
        let positioned = if use_pos {
            self.positioned_tracks(input.predicted)
        } else {
            Vec::new()
        };
        let pos_of: BTreeMap<usize, (u64, f64)> = if use_pos {
            let feats: Vec<(usize, [f64; 3])> =
                input.positions.iter().copied().enumerate().collect();
            mutual_nearest(&feats, &positioned, p.position_ratio)
                .into_iter()
                .map(|(fi, t, s)| (fi, (t, s)))
                .collect()
        } else {
            BTreeMap::new()
        };

        let mut stats = FrameStats::default();
        let mut proposals: Vec<Proposal> = Vec::with_capacity(3 * input.features.len());
        let mut raw: Vec<(Option<usize>, Option<usize>)> = Vec::with_capacity(input.features.len());
        // Per feature: (key, vote, 1 - confidence product, sources) of each distinct key.
        let mut votes: Vec<(Key, f64, f64, u8)> = Vec::with_capacity(3);
        for (fi, &v) in input.features.iter().enumerate() {
            if input.is_reference {
                raw.push((Some(v), None));
                proposals.push(Proposal {
                    feature: fi,
                    key: Key::NewAnchor(v),
                    vote: 1.0,
                    confidence: 1.0,
                    source: Source::Reference,
                });
                continue;
            }
            let r = ref_of.get(&v).copied();
            let pm = prev_of.get(&v).copied();
            raw.push((r.map(|x| x.0), pm.map(|x| x.0)));
            let rk = r.map(|(rv, s)| {
                let key = match self.anchors.get(&rv) {
                    Some(&t) => Key::Track(t),
                    None => Key::NewAnchor(rv),
                };
                (key, s)
            });
            let pk = pm.and_then(|(pv, s)| self.previous.get(&pv).map(|&t| (Key::Track(t), s)));
            let gk = pos_of.get(&fi).map(|&(t, s)| (Key::Track(t), s));
            // The quality figure: reference against what the previous frame carries.
            if let (Some((kr, _)), Some((kc, _))) = (rk, pk.or(gk)) {
                stats.both_proposed += 1;
                if kr != kc {
                    stats.disagreements += 1;
                }
            }
            votes.clear();
            for (ev, w, flag) in [
                (rk, p.ref_weight, REF),
                (pk, p.prev_weight, PREV),
                (gk, p.position_weight, POS),
            ] {
                let Some((key, s)) = ev else { continue };
                match votes.iter_mut().find(|x| x.0 == key) {
                    Some(x) => {
                        x.1 += w * s;
                        x.2 *= 1.0 - s.clamp(0.0, 1.0);
                        x.3 |= flag;
                    }
                    None => votes.push((key, w * s, 1.0 - s.clamp(0.0, 1.0), flag)),
                }
            }
            for &(key, vote, miss, flags) in &votes {
                let source = if flags & REF != 0 && flags & (PREV | POS) != 0 {
                    Source::Both
                } else if flags & REF != 0 {
                    Source::Reference
                } else {
                    Source::Previous
                };
                proposals.push(Proposal {
                    feature: fi,
                    key,
                    vote,
                    confidence: 1.0 - miss,
                    source,
                });
            }
        }

        // Greedy by vote; ties by feature order then key, so the result is independent of
        // map iteration order and of float noise in equal scores.
        proposals.sort_by(|x, y| {
            y.vote
                .total_cmp(&x.vote)
                .then(x.feature.cmp(&y.feature))
                .then(x.key.cmp(&y.key))
        });
        let mut granted: Vec<Option<(Key, f64, Source)>> = vec![None; input.features.len()];
        let mut taken: std::collections::BTreeSet<Key> = std::collections::BTreeSet::new();
        for pr in &proposals {
            if granted[pr.feature].is_some() || taken.contains(&pr.key) {
                continue;
            }
            taken.insert(pr.key);
            granted[pr.feature] = Some((pr.key, pr.confidence, pr.source));
        }
        // (A second round that gave features left with nothing their nearest *free*
        // track was tried and dropped: on the simulated dance it cut mean accuracy from
        // 76.6 to 62.6 % — what is left over is mostly surface seen for the first time.)

        self.good_frames += 1;
        let now = self.good_frames;
        let mut assignments = Vec::with_capacity(input.features.len());
        let mut previous = BTreeMap::new();
        let with_pos = input.positions.len() == input.features.len();
        for (fi, &v) in input.features.iter().enumerate() {
            let (track, confidence, source) = match granted[fi] {
                Some((Key::Track(t), c, s)) => {
                    stats.continued += 1;
                    (t, c, s)
                }
                Some((Key::NewAnchor(r), c, s)) => {
                    if let Some((id, info)) = self.resumable.remove(&r) {
                        // No longer an ended track in the totals.
                        self.totals.ended = self.totals.ended.saturating_sub(1);
                        self.totals.ended_observations = self
                            .totals
                            .ended_observations
                            .saturating_sub(info.observations);
                        self.tracks.insert(id, info);
                        self.anchors.insert(r, id);
                        stats.resumed_tracks += 1;
                        (id, c, s)
                    } else {
                        let t = self.start_track(input.frame, Some(r));
                        stats.new_tracks += 1;
                        (t, c, s)
                    }
                }
                None => {
                    let t = self.start_track(input.frame, None);
                    stats.new_tracks += 1;
                    (t, 0.0, Source::New)
                }
            };
            let info = self
                .tracks
                .get_mut(&track)
                .expect("granted tracks are live");
            info.last_frame = input.frame;
            info.last_good = now;
            info.observations += 1;
            if with_pos {
                info.position = Some(input.positions[fi].map(f64::to_bits));
            }
            self.totals.longest = self.totals.longest.max(info.observations);
            previous.insert(v, track);
            assignments.push(Assignment {
                vertex: v,
                track,
                confidence,
                source,
                ref_vertex: raw[fi].0,
                prev_vertex: raw[fi].1,
            });
        }
        // Predicted tracks that no feature continued keep their predicted point, so the
        // next frame can locate them again (a feature that flickers off for a frame is
        // picked up where its track is, not restarted).
        let continued: std::collections::BTreeSet<u64> =
            assignments.iter().map(|a| a.track).collect();
        for pr in input.predicted {
            if self.tracks.contains_key(&pr.track) && !continued.contains(&pr.track) {
                previous.entry(pr.vertex).or_insert(pr.track);
            }
        }
        self.previous = previous;

        // End tracks unseen for more than max_gap good frames.
        let max_gap = u64::from(self.params.max_gap);
        let ended: Vec<u64> = self
            .tracks
            .iter()
            .filter(|(_, t)| now - t.last_good > max_gap)
            .map(|(&id, _)| id)
            .collect();
        for id in &ended {
            let info = self.tracks.remove(id).expect("listed above");
            if let Some(r) = info.anchor {
                if self.anchors.get(&r) == Some(id) {
                    self.anchors.remove(&r);
                    self.resumable.insert(r, (*id, info.clone()));
                }
            }
            self.totals.ended += 1;
            self.totals.ended_observations += info.observations;
        }
        // A track not seen now can no longer be proposed through `previous` (unless it
        // keeps a predicted point there); it stays live (the reference or its last
        // position may bring it back) until the gap ends it.
        if !ended.is_empty() {
            let tracks = &self.tracks;
            self.previous.retain(|_, t| tracks.contains_key(t));
        }
        stats.ended_tracks = ended.len();
        stats.live_tracks = self.tracks.len();
        stats.disagreement_rate = if stats.both_proposed > 0 {
            stats.disagreements as f64 / stats.both_proposed as f64
        } else {
            0.0
        };
        self.totals.both_proposed += stats.both_proposed as u64;
        self.totals.disagreements += stats.disagreements as u64;
        FrameTracks { assignments, stats }
    }

    /// A live track no feature continued was located on this frame at `position`: it is
    /// reported there (with [`Source::Located`]), its last position moves and it counts as
    /// seen for the gap (a confident location is evidence that the surface point is in
    /// view; together with resuming ended reference tracks it moved drift on two
    /// simulated dances from -12.8 / -1.2 to -4.6 / +1.2 points, alone to -10.1 / +0.3),
    /// though not as an observation (the track's length counts detected features).
    /// Returns whether the track is live.
    pub fn note_located(&mut self, frame: u64, track: u64, position: [f64; 3]) -> bool {
        match self.tracks.get_mut(&track) {
            Some(t) => {
                t.last_frame = frame;
                t.position = Some(position.map(f64::to_bits));
                t.last_good = self.good_frames;
                true
            }
            None => false,
        }
    }

    /// The track's point was exported at `position` on this good frame (after
    /// [`TrackState::update`]); no effect on tracks that are gone.
    pub fn note_exported(&mut self, track: u64, position: [f64; 3]) {
        if let Some(t) = self.tracks.get_mut(&track) {
            t.exported = Some((position.map(f64::to_bits), self.good_frames));
            if self.params.position_from_export {
                t.position = Some(position.map(f64::to_bits));
            }
        }
    }

    /// Where the track's point was exported on the previous good frame, if it was (called
    /// after this frame's [`TrackState::update`]).
    pub fn exported_on_previous(&self, track: u64) -> Option<[f64; 3]> {
        let (p, g) = self.tracks.get(&track)?.exported?;
        (g + 1 == self.good_frames).then(|| p.map(f64::from_bits))
    }

    /// Record where a live track's point lies on the reference frame (a reference
    /// vertex); no effect on tracks that are gone or already have one.
    pub fn set_reference_point(&mut self, track: u64, vertex: usize) {
        if let Some(t) = self.tracks.get_mut(&track) {
            t.ref_point.get_or_insert(vertex);
        }
    }

    fn start_track(&mut self, frame: u64, anchor: Option<usize>) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        self.totals.created += 1;
        self.tracks.insert(
            id,
            TrackInfo {
                first_frame: frame,
                last_frame: frame,
                last_good: self.good_frames,
                observations: 0,
                anchor,
                position: None,
                ref_point: anchor,
                exported: None,
            },
        );
        if let Some(r) = anchor {
            self.anchors.insert(r, id);
        }
        id
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn reference_matches_below_the_share_of_the_smaller_feature_set_are_unusable() {
        let p = TrackParams::default();
        assert_eq!(p.ref_min_share, 0.2);
        // 55 features here, 57 on the reference: 11 needed (0.2 * 55).
        assert!(p.reference_usable(11, 55, 57));
        assert!(!p.reference_usable(10, 55, 57));
        assert!(!p.reference_usable(10, 80, 55));
        let off = TrackParams {
            ref_min_share: 0.0,
            ..p
        };
        assert!(off.reference_usable(0, 55, 57));
    }
    use super::*;

    fn m(a: usize, b: usize, score: f64) -> Match {
        Match { a, b, score }
    }

    fn input<'a>(
        frame: u64,
        features: &'a [usize],
        r: &'a [Match],
        p: &'a [Match],
    ) -> FrameInput<'a> {
        FrameInput {
            frame,
            features,
            ref_matches: r,
            prev_matches: p,
            is_reference: false,
            positions: &[],
            predicted: &[],
        }
    }

    fn params(max_gap: u32) -> TrackParams {
        TrackParams {
            max_gap,
            min_confidence: 0.0,
            ..TrackParams::default()
        }
    }

    #[test]
    fn reference_frame_anchors_every_feature() {
        let mut st = TrackState::new(params(3));
        let out = st.update(&FrameInput::reference(0, &[5, 1, 9]));
        let ids: Vec<u64> = out.assignments.iter().map(|a| a.track).collect();
        assert_eq!(ids, vec![0, 1, 2]);
        assert_eq!(st.anchors.get(&5), Some(&0));
        assert_eq!(st.anchors.get(&9), Some(&2));
        assert_eq!(out.stats.new_tracks, 3);
        assert_eq!(out.stats.live_tracks, 3);
    }

    #[test]
    fn reference_match_anchors_identity_without_drift() {
        // Previous-frame matches are deliberately wrong (shifted by one every frame) and
        // weaker than the reference matches: identity must stay with the anchors for the
        // whole sequence instead of rotating through the tracks.
        let mut st = TrackState::new(params(10));
        st.update(&FrameInput::reference(0, &[0, 1, 2]));
        for f in 1..50u64 {
            let feats = [0usize, 1, 2];
            let r = [m(0, 0, 0.9), m(1, 1, 0.9), m(2, 2, 0.9)];
            // Previous frame's vertex (i+1)%3 claimed for feature i, weakly.
            let p = [m(0, 1, 0.5), m(1, 2, 0.5), m(2, 0, 0.5)];
            let out = st.update(&input(f, &feats, &r, &p));
            let ids: Vec<u64> = out.assignments.iter().map(|a| a.track).collect();
            assert_eq!(ids, vec![0, 1, 2], "frame {f}");
            assert_eq!(out.stats.disagreements, 3);
            assert!((out.stats.disagreement_rate - 1.0).abs() < 1e-12);
        }
        assert_eq!(st.totals.created, 3);
    }

    #[test]
    fn previous_match_carries_track_when_reference_fails() {
        let mut st = TrackState::new(params(2));
        st.update(&FrameInput::reference(0, &[0]));
        // Frame 1: feature 40 matched to reference 0.
        let out = st.update(&input(1, &[40], &[m(40, 0, 0.8)], &[]));
        assert_eq!(out.assignments[0].track, 0);
        // Frame 2: no reference match, previous match 40 -> carries track 0.
        let out = st.update(&input(2, &[41], &[], &[m(41, 40, 0.7)]));
        assert_eq!(out.assignments[0].track, 0);
        assert_eq!(out.assignments[0].source, Source::Previous);
        assert_eq!(out.assignments[0].prev_vertex, Some(40));
        assert_eq!(out.assignments[0].ref_vertex, None);
        // Agreement of both combines confidence.
        let out = st.update(&input(3, &[42], &[m(42, 0, 0.5)], &[m(42, 41, 0.5)]));
        assert_eq!(out.assignments[0].source, Source::Both);
        assert!((out.assignments[0].confidence - 0.75).abs() < 1e-12);
    }

    #[test]
    fn conflicts_resolved_by_confidence_and_each_track_used_once() {
        let mut st = TrackState::new(params(5));
        st.update(&FrameInput::reference(0, &[0, 1]));
        // Features 10 and 11 both claim track 0 (via ref vertex 0 and via prev vertex 0).
        let out = st.update(&input(1, &[10, 11], &[m(10, 0, 0.6)], &[m(11, 0, 0.9)]));
        assert_eq!(out.assignments[1].track, 0, "more confident claim wins");
        assert_eq!(out.assignments[0].source, Source::New);
        assert_eq!(out.assignments[0].track, 2, "loser starts a new track");
        let mut seen = std::collections::BTreeSet::new();
        for a in &out.assignments {
            assert!(seen.insert(a.track), "track {} given twice", a.track);
        }
    }

    #[test]
    fn loser_falls_back_to_its_other_proposal() {
        let mut st = TrackState::new(params(5));
        st.update(&FrameInput::reference(0, &[0, 1]));
        // Feature 10: ref says track 0 (0.9); feature 11: ref says track 0?? impossible
        // (one-to-one), so: feature 11 prev says track 0 (0.95), ref says track 1 (0.4).
        let out = st.update(&input(
            1,
            &[10, 11],
            &[m(10, 0, 0.9), m(11, 1, 0.4)],
            &[m(11, 0, 0.95)],
        ));
        assert_eq!(out.assignments[1].track, 0);
        assert_eq!(
            out.assignments[0].track, 2,
            "10 lost track 0 and had nothing else"
        );
        // Now flip: feature 11's strong claim on 0 is taken, so it falls back to 1.
        let mut st = TrackState::new(params(5));
        st.update(&FrameInput::reference(0, &[0, 1]));
        let out = st.update(&input(
            1,
            &[10, 11],
            &[m(10, 0, 0.99), m(11, 1, 0.4)],
            &[m(11, 0, 0.95)],
        ));
        assert_eq!(out.assignments[0].track, 0);
        assert_eq!(out.assignments[1].track, 1);
        assert_eq!(out.assignments[1].source, Source::Reference);
    }

    #[test]
    fn unseen_tracks_end_after_max_gap_and_anchor_resumes() {
        let mut st = TrackState::new(params(2));
        st.update(&FrameInput::reference(0, &[0, 1]));
        // Feature for anchor 1 keeps being seen; anchor 0 vanishes.
        for f in 1..=2u64 {
            let out = st.update(&input(f, &[1], &[m(1, 1, 0.9)], &[]));
            assert_eq!(out.stats.ended_tracks, 0, "frame {f}");
        }
        let out = st.update(&input(3, &[1], &[m(1, 1, 0.9)], &[]));
        assert_eq!(out.stats.ended_tracks, 1, "gap of 3 > 2 ends track 0");
        assert!(!st.tracks.contains_key(&0));
        assert!(!st.anchors.contains_key(&0));
        assert!(st.resumable.contains_key(&0));
        // Anchor 0 seen again: its track resumes under its id, not a new one.
        let out = st.update(&input(4, &[7, 1], &[m(7, 0, 0.9), m(1, 1, 0.9)], &[]));
        assert_eq!(
            out.assignments[0].track, 0,
            "the reference feature's own id"
        );
        assert_eq!(out.stats.resumed_tracks, 1);
        assert_eq!(out.stats.new_tracks, 0);
        assert_eq!(st.anchors.get(&0), Some(&0));
        assert!(!st.resumable.contains_key(&0));
        assert_eq!(st.tracks[&0].first_frame, 0);
        assert_eq!(
            st.totals.ended, 0,
            "a resumed track is not counted as ended"
        );
        assert_eq!(st.totals.ended_observations, 0);
        assert_eq!(st.totals.created, 2);
        // A new id only for a feature matched to nothing.
        let out = st.update(&input(5, &[9], &[], &[]));
        assert_eq!(out.assignments[0].track, 2, "ids are never reused");
    }

    #[test]
    fn min_confidence_drops_weak_matches() {
        let mut st = TrackState::new(TrackParams {
            max_gap: 5,
            min_confidence: 0.5,
            ..TrackParams::default()
        });
        st.update(&FrameInput::reference(0, &[0]));
        let out = st.update(&input(1, &[3], &[m(3, 0, 0.4)], &[]));
        assert_eq!(out.assignments[0].source, Source::New);
        assert_eq!(out.assignments[0].ref_vertex, None);
    }

    #[test]
    fn state_round_trips_through_json_and_resumes_identically() {
        let mut a = TrackState::new(params(3));
        a.update(&FrameInput::reference(0, &[0, 1, 2]));
        a.update(&input(1, &[5, 6], &[m(5, 0, 0.7)], &[m(6, 1, 0.6)]));
        let text = serde_json::to_string(&a).unwrap();
        let mut b: TrackState = serde_json::from_str(&text).unwrap();
        assert_eq!(a, b);
        let r = [m(8, 2, 0.9)];
        let p = [m(8, 5, 0.3), m(9, 6, 0.8)];
        let oa = a.update(&input(2, &[8, 9], &r, &p));
        let ob = b.update(&input(2, &[8, 9], &r, &p));
        assert_eq!(oa, ob);
        assert_eq!(a, b);
    }

    fn at(x: f64) -> [f64; 3] {
        [x, 0.0, 0.0]
    }

    #[test]
    fn position_carries_a_feature_no_match_covers() {
        let mut st = TrackState::new(params(5));
        let pos0 = [at(0.0), at(1.0), at(2.0)];
        st.update(&FrameInput::reference(0, &[0, 1, 2]).with_positions(&pos0));
        // Next frame: no matches at all; features moved a little and are listed in
        // another order. Each is nearest its own track's last position.
        let pos1 = [at(2.1), at(0.1), at(1.05)];
        let out = st.update(&input(1, &[7, 8, 9], &[], &[]).with_positions(&pos1));
        let ids: Vec<u64> = out.assignments.iter().map(|a| a.track).collect();
        assert_eq!(ids, vec![2, 0, 1]);
        assert!(out.assignments.iter().all(|a| a.source == Source::Previous));
        assert!(out.assignments.iter().all(|a| a.confidence > 0.8));
        assert_eq!(out.stats.new_tracks, 0);
        // Without positions the same frame starts three new tracks.
        let mut st2 = TrackState::new(params(5));
        st2.update(&FrameInput::reference(0, &[0, 1, 2]));
        let out2 = st2.update(&input(1, &[7, 8, 9], &[], &[]));
        assert_eq!(out2.stats.new_tracks, 3);
    }

    #[test]
    fn ambiguous_or_non_mutual_positions_give_no_evidence() {
        let mut st = TrackState::new(params(5));
        st.update(&FrameInput::reference(0, &[0, 1]).with_positions(&[at(0.0), at(1.0)]));
        // Halfway between the two tracks: fails the ratio test.
        let out = st.update(&input(1, &[5], &[], &[]).with_positions(&[at(0.52)]));
        assert_eq!(out.assignments[0].source, Source::New);
        // Two features near track 0's last position: only the nearer gets it (mutual
        // nearest), the other is not pushed onto track 1.
        let mut st = TrackState::new(params(5));
        st.update(&FrameInput::reference(0, &[0, 1]).with_positions(&[at(0.0), at(10.0)]));
        let out = st.update(&input(1, &[5, 6], &[], &[]).with_positions(&[at(0.3), at(0.1)]));
        assert_eq!(out.assignments[1].track, 0);
        assert_eq!(out.assignments[0].source, Source::New);
    }

    #[test]
    fn agreeing_carried_evidence_outvotes_a_lone_reference_match() {
        let mut st = TrackState::new(params(5));
        st.update(&FrameInput::reference(0, &[0, 1]).with_positions(&[at(0.0), at(5.0)]));
        // Feature 10 sits on track 0's position and its previous match says track 0;
        // the reference claims anchor 1 with a higher score than either alone.
        let out = st.update(
            &input(1, &[10], &[m(10, 1, 0.95)], &[m(10, 0, 0.6)]).with_positions(&[at(0.1)]),
        );
        assert_eq!(out.assignments[0].track, 0);
        assert_eq!(out.assignments[0].source, Source::Previous);
        assert_eq!(out.stats.disagreements, 1);
        // A reference match that agrees with the position makes it Both.
        let out = st.update(&input(2, &[11], &[m(11, 0, 0.5)], &[]).with_positions(&[at(0.15)]));
        assert_eq!(out.assignments[0].track, 0);
        assert_eq!(out.assignments[0].source, Source::Both);
    }

    #[test]
    fn unseen_track_is_picked_up_again_at_its_last_position() {
        let mut st = TrackState::new(params(3));
        st.update(&FrameInput::reference(0, &[0, 1]).with_positions(&[at(0.0), at(4.0)]));
        // Frame 1: only track 1's feature is seen.
        st.update(&input(1, &[20], &[], &[]).with_positions(&[at(4.1)]));
        // Frame 2: a feature near where track 0 was last seen (two frames ago).
        let out = st.update(&input(2, &[30, 31], &[], &[]).with_positions(&[at(4.2), at(0.2)]));
        let ids: Vec<u64> = out.assignments.iter().map(|a| a.track).collect();
        assert_eq!(ids, vec![1, 0]);
    }

    #[test]
    fn predictions_replace_last_positions_and_keep_unseen_tracks_locatable() {
        // Reference: tracks t0 at x=0, t1 at x=10, t2 at x=19.
        let three = || {
            let mut st = TrackState::new(TrackParams::default());
            let r = st.update(&FrameInput::reference(0, &[0, 1, 2]).with_positions(&[
                at(0.0),
                at(10.0),
                at(19.0),
            ]));
            (st, r)
        };
        let (mut st, r) = three();
        let (t0, t1, t2) = (
            r.assignments[0].track,
            r.assignments[1].track,
            r.assignments[2].track,
        );
        // Frame 1: t1 is not detected but predicted at vertex 7 (x=20.2); t0 and t2 are
        // seen where they were.
        let pred = [Prediction {
            track: t1,
            vertex: 7,
            position: at(20.2),
        }];
        let out = st.update(
            &input(1, &[3, 4], &[], &[])
                .with_positions(&[at(0.0), at(19.0)])
                .with_predictions(&pred),
        );
        assert_eq!(out.assignments[0].track, t0);
        assert_eq!(out.assignments[1].track, t2);
        // The unseen track keeps its predicted vertex as its point in this frame.
        assert_eq!(st.previous.get(&7), Some(&t1));
        // Frame 2: a feature at x=20.3. By last positions it would be t2's (19 vs 10);
        // t1's prediction (x=20.35) says it is t1 (and t2 is predicted away at x=30).
        let pred = [
            Prediction {
                track: t1,
                vertex: 8,
                position: at(20.35),
            },
            Prediction {
                track: t2,
                vertex: 9,
                position: at(30.0),
            },
        ];
        let out = st.update(
            &input(2, &[5], &[], &[])
                .with_positions(&[at(20.3)])
                .with_predictions(&pred),
        );
        assert_eq!(out.assignments[0].track, t1);
        // Without the predictions the same frame goes to t2.
        let (mut st2, _) = three();
        st2.update(&input(1, &[3, 4], &[], &[]).with_positions(&[at(0.0), at(19.0)]));
        let out = st2.update(&input(2, &[5], &[], &[]).with_positions(&[at(20.3)]));
        assert_eq!(out.assignments[0].track, t2);
    }

    #[test]
    fn a_predicted_track_that_ends_leaves_no_point_behind() {
        let mut st = TrackState::new(TrackParams {
            max_gap: 0,
            ..TrackParams::default()
        });
        let r = st.update(&FrameInput::reference(0, &[0, 1]).with_positions(&[at(0.0), at(9.0)]));
        let t1 = r.assignments[1].track;
        let pred = [Prediction {
            track: t1,
            vertex: 7,
            position: at(9.1),
        }];
        // t1 is predicted but not seen; with max_gap 0 it ends in this very update.
        st.update(
            &input(1, &[5], &[], &[])
                .with_positions(&[at(0.0)])
                .with_predictions(&pred),
        );
        assert!(!st.tracks.contains_key(&t1));
        assert!(!st.previous.contains_key(&7));
        // A previous-frame match to that point proposes nothing (no ended track revived).
        let out = st.update(&input(2, &[6], &[], &[m(6, 7, 0.9)]).with_positions(&[at(9.2)]));
        assert_ne!(out.assignments[0].track, t1);
    }

    #[test]
    fn a_located_track_moves_and_stays_alive_but_is_not_observed() {
        let mut st = TrackState::new(TrackParams {
            max_gap: 1,
            ..TrackParams::default()
        });
        let r = st.update(&FrameInput::reference(0, &[0]).with_positions(&[at(0.0)]));
        let t = r.assignments[0].track;
        // Located on frames 1 and 2 (no feature continued it): alive past max_gap.
        for f in 1..=2u64 {
            st.update(&input(f, &[], &[], &[]));
            assert!(st.note_located(f, t, at(f as f64)), "frame {f}");
        }
        assert_eq!(st.tracks[&t].last_position(), Some(at(2.0)));
        assert_eq!(
            st.tracks[&t].observations, 1,
            "locations are not observations"
        );
        // Neither seen nor located for two frames: it ends.
        st.update(&input(3, &[], &[], &[]));
        assert!(st.tracks.contains_key(&t), "a gap of 1 is allowed");
        st.update(&input(4, &[], &[], &[]));
        assert!(!st.tracks.contains_key(&t));
        assert!(!st.note_located(5, t, at(4.0)));
    }

    #[test]
    fn reference_points_are_the_anchor_or_set_once() {
        let mut st = TrackState::new(TrackParams::default());
        let r = st.update(&FrameInput::reference(0, &[4]));
        let t0 = r.assignments[0].track;
        assert_eq!(st.tracks[&t0].ref_point, Some(4));
        st.set_reference_point(t0, 9);
        assert_eq!(st.tracks[&t0].ref_point, Some(4), "an anchor is kept");
        let out = st.update(&input(1, &[5, 6], &[m(5, 4, 0.9)], &[]));
        let born = out.assignments[1].track;
        assert_eq!(st.tracks[&born].ref_point, None);
        st.set_reference_point(born, 11);
        st.set_reference_point(born, 12);
        assert_eq!(st.tracks[&born].ref_point, Some(11));
    }

    #[test]
    fn positions_round_trip_bit_exactly_through_the_saved_state() {
        let mut a = TrackState::new(params(3));
        let p0 = [[0.1, 0.2, 0.3], [1.0 / 3.0, 2.0f64.sqrt(), -1e-300]];
        a.update(&FrameInput::reference(0, &[0, 1]).with_positions(&p0));
        let text = serde_json::to_string(&a).unwrap();
        let mut b: TrackState = serde_json::from_str(&text).unwrap();
        assert_eq!(a, b);
        for (t, want) in b.tracks.values().zip(&p0) {
            assert_eq!(
                t.last_position().unwrap().map(f64::to_bits),
                want.map(f64::to_bits)
            );
        }
        let p1 = [[0.31, 2.0f64.sqrt() * 0.999, 0.0]];
        let oa = a.update(&input(1, &[9], &[], &[]).with_positions(&p1));
        let ob = b.update(&input(1, &[9], &[], &[]).with_positions(&p1));
        assert_eq!(oa, ob);
        assert_eq!(a, b);
        // A state saved before positions existed still loads (no position, no evidence).
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        for t in v["tracks"].as_object_mut().unwrap().values_mut() {
            t.as_object_mut().unwrap().remove("position");
        }
        let p = v["params"].as_object_mut().unwrap();
        for k in [
            "prev_weight",
            "ref_weight",
            "position_weight",
            "position_ratio",
            "ref_min_share",
        ] {
            p.remove(k);
        }
        let old: TrackState = serde_json::from_value(v).unwrap();
        assert_eq!(old.params, a.params);
        assert!(old.tracks.values().all(|t| t.position.is_none()));
    }

    #[test]
    fn the_exported_point_becomes_the_last_position_only_when_asked() {
        for on in [false, true] {
            let mut st = TrackState::new(TrackParams {
                position_from_export: on,
                ..TrackParams::default()
            });
            let found = [[1.0, 0.0, 0.0]];
            let out = st.update(&FrameInput::reference(0, &[5]).with_positions(&found));
            let t = out.assignments[0].track;
            st.note_exported(t, [1.5, 0.0, 0.0]);
            let want = if on { [1.5, 0.0, 0.0] } else { [1.0, 0.0, 0.0] };
            assert_eq!(st.tracks[&t].last_position(), Some(want), "on = {on}");
            assert_eq!(
                st.tracks[&t].exported.map(|e| e.0[0]),
                Some(1.5f64.to_bits())
            );
        }
    }
}
