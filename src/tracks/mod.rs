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
//! * when both propose the same track the evidence is combined (`1 - (1-s_r)(1-s_p)`);
//!   when they disagree that counts as a *disagreement* (a quality figure) and the more
//!   confident proposal wins;
//! * proposals are granted greedily by confidence, each track to at most one feature per
//!   frame; a feature that gets nothing starts a new track;
//! * a track not seen for more than `max_gap` good frames ends. If its reference feature
//!   is matched again later, that starts a new track anchored at the same feature.
//!
//! Everything here is deterministic (ordered maps, ties broken by vertex index) and
//! serialisable, so the daemon can save the state after each frame and resume exactly.
//!
//! ```
//! use hkt_track::hkt::Match;
//! use hkt_track::tracks::{FrameInput, TrackParams, TrackState};
//! let mut st = TrackState::new(TrackParams { max_gap: 2, min_confidence: 0.0 });
//! // The reference frame: its features 10, 20 start two anchored tracks.
//! let first = st.update(&FrameInput::reference(0, &[10, 20]));
//! // Next frame: feature 7 matches reference 20 and previous 20; feature 8 matches nothing.
//! let ref_m = [Match { a: 7, b: 20, score: 0.9 }];
//! let prev_m = [Match { a: 7, b: 20, score: 0.8 }];
//! let out = st.update(&FrameInput { frame: 1, features: &[7, 8], ref_matches: &ref_m,
//!                                   prev_matches: &prev_m, is_reference: false });
//! assert_eq!(out.assignments[0].track, first.assignments[1].track);
//! assert_eq!(out.stats.new_tracks, 1);
//! ```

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
}

impl Default for TrackParams {
    fn default() -> Self {
        Self {
            max_gap: 5,
            min_confidence: 0.0,
        }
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
        }
    }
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
    confidence: f64,
    source: Source,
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
        }
    }

    /// Live tracks.
    pub fn live(&self) -> usize {
        self.tracks.len()
    }

    /// Give every feature of a good frame its track, then end tracks past the gap.
    pub fn update(&mut self, input: &FrameInput<'_>) -> FrameTracks {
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

        let mut stats = FrameStats::default();
        let mut proposals: Vec<Proposal> = Vec::with_capacity(2 * input.features.len());
        let mut raw: Vec<(Option<usize>, Option<usize>)> = Vec::with_capacity(input.features.len());
        for (fi, &v) in input.features.iter().enumerate() {
            if input.is_reference {
                raw.push((Some(v), None));
                proposals.push(Proposal {
                    feature: fi,
                    key: Key::NewAnchor(v),
                    confidence: 1.0,
                    source: Source::Reference,
                });
                continue;
            }
            let r = ref_of.get(&v).copied();
            let p = prev_of.get(&v).copied();
            raw.push((r.map(|x| x.0), p.map(|x| x.0)));
            let rk = r.map(|(rv, s)| {
                let key = match self.anchors.get(&rv) {
                    Some(&t) => Key::Track(t),
                    None => Key::NewAnchor(rv),
                };
                (key, s)
            });
            let pk = p.and_then(|(pv, s)| self.previous.get(&pv).map(|&t| (Key::Track(t), s)));
            match (rk, pk) {
                (Some((kr, sr)), Some((kp, sp))) => {
                    stats.both_proposed += 1;
                    if kr == kp {
                        proposals.push(Proposal {
                            feature: fi,
                            key: kr,
                            confidence: 1.0 - (1.0 - sr) * (1.0 - sp),
                            source: Source::Both,
                        });
                    } else {
                        stats.disagreements += 1;
                        proposals.push(Proposal {
                            feature: fi,
                            key: kr,
                            confidence: sr,
                            source: Source::Reference,
                        });
                        proposals.push(Proposal {
                            feature: fi,
                            key: kp,
                            confidence: sp,
                            source: Source::Previous,
                        });
                    }
                }
                (Some((k, s)), None) => proposals.push(Proposal {
                    feature: fi,
                    key: k,
                    confidence: s,
                    source: Source::Reference,
                }),
                (None, Some((k, s))) => proposals.push(Proposal {
                    feature: fi,
                    key: k,
                    confidence: s,
                    source: Source::Previous,
                }),
                (None, None) => {}
            }
        }

        // Greedy by confidence; ties by feature order then key, so the result is
        // independent of map iteration order and of float noise in equal scores.
        proposals.sort_by(|x, y| {
            y.confidence
                .total_cmp(&x.confidence)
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

        self.good_frames += 1;
        let now = self.good_frames;
        let mut assignments = Vec::with_capacity(input.features.len());
        let mut previous = BTreeMap::new();
        for (fi, &v) in input.features.iter().enumerate() {
            let (track, confidence, source) = match granted[fi] {
                Some((Key::Track(t), c, s)) => {
                    stats.continued += 1;
                    (t, c, s)
                }
                Some((Key::NewAnchor(r), c, s)) => {
                    let t = self.start_track(input.frame, Some(r));
                    stats.new_tracks += 1;
                    (t, c, s)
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
                }
            }
            self.totals.ended += 1;
            self.totals.ended_observations += info.observations;
        }
        // A track carried only by the previous frame that was not seen now can never be
        // proposed again through `previous`; it stays live (reference may bring it back)
        // until the gap ends it.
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
        }
    }

    fn params(max_gap: u32) -> TrackParams {
        TrackParams {
            max_gap,
            min_confidence: 0.0,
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
    fn unseen_tracks_end_after_max_gap_and_anchor_restarts() {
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
        // Anchor 0 seen again: a new track anchored at 0.
        let out = st.update(&input(4, &[7, 1], &[m(7, 0, 0.9), m(1, 1, 0.9)], &[]));
        assert_eq!(out.assignments[0].track, 2, "ids are never reused");
        assert_eq!(st.anchors.get(&0), Some(&2));
        assert_eq!(st.totals.ended, 1);
    }

    #[test]
    fn min_confidence_drops_weak_matches() {
        let mut st = TrackState::new(TrackParams {
            max_gap: 5,
            min_confidence: 0.5,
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
}
