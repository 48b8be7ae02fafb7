//! The best virtual scan's matches, checked against each other and completed from the
//! other scans.
//!
//! The view search ([`super::views`]) keeps the matches of the best-scoring virtual scan.
//! Two steps on them, both on straight-line distances between match ends (for the
//! polishing's reason, [`super::polish`]: they are the same on the complete shape and on
//! the partial scan, where diffusion distances are not, and change little under
//! articulated motion):
//!
//! 1. [`drop_inconsistent`]: a match whose distances to all the other matches disagree
//!    with the other side's is dropped, worst first. On the elephant's capture the best
//!    direction's 32 matches held 13 from legs of the capture to legs of the other side
//!    (x mirrored); at the default 0.12, 12 of them go and no right one (then 5 are
//!    added: 25 matches, P@5 0.59 -> 0.96). At 0.1 a right match of `man-partial` went
//!    too; at 0.15 two more wrong ones stayed on the elephant.
//! 2. [`add_agreed`]: a neighbouring direction sees part of the surface the best one saw
//!    badly or not at all, and its matches there are mostly right. On twelve
//!    complete-vs-capture pairs (`hkt-track eval`, 2026-12-24), of the matches that two
//!    other directions scoring at least 70 % of the best agreed on and the best direction
//!    lacked, 208 of 219 were within 5 % of `sqrt(area)` and all within 6.7 %; the gate
//!    below at 0.1 kept 25 of them over the twelve pairs, 24 within 5 % (measured before
//!    the facing direction and the consistency step were added). A match is added
//!    when
//!    * its partial-scan end is farther than [`PARTIAL_RADIUS`] `sqrt(area)` from every
//!      kept match's, and its complete-shape end farther than [`COMPLETE_TAKEN`]
//!      `sqrt(area)` from every kept match's (one match per place);
//!    * another of the agreeing directions has a match within [`PARTIAL_RADIUS`] on the
//!      partial scan and [`COMPLETE_RADIUS`] on the complete shape (two directions found
//!      it independently);
//!    * its straight-line distances to the 6 nearest best-scan matches agree with the
//!      other side's: the median relative difference, after the median length ratio of
//!      the best scan's nearest-neighbour pairs, is at most `gate`.
//!
//! ```
//! use hkt_track::hkt::agree::add_agreed;
//! use hkt_track::hkt::Match;
//! use hkt_track::mesh::shapes::grid;
//! // An 8 x 8 grid stands for both shapes; the best scan matched six border vertices
//! // to themselves, two other scans agree on the centre vertex.
//! let g = grid(8, 8);
//! let corner = [0, 8, 72, 80, 36 - 18, 36 + 18];
//! let best: Vec<Match> = corner.iter().map(|&v| Match { a: v, b: v, score: 1.0 }).collect();
//! let other = vec![Match { a: 40, b: 40, score: 0.8 }];
//! let added = add_agreed(&g, &g, &best, &[&other[..], &other[..]], 0.3);
//! assert_eq!(added, other);
//! ```

use super::Match;
use crate::mesh::{dist, Mesh};

/// Two matches name the same place of the partial scan within this share of its
/// `sqrt(area)`.
pub const PARTIAL_RADIUS: f64 = 0.03;
/// Two directions agree when their complete-shape ends are within this share of its
/// `sqrt(area)` (the evaluation's correct radius).
pub const COMPLETE_RADIUS: f64 = 0.05;
/// A complete-shape end within this share of `sqrt(area)` of a kept one is taken.
pub const COMPLETE_TAKEN: f64 = 0.03;
/// Best-scan matches whose distances gate an addition.
const GATE_NEIGHBOURS: usize = 6;

/// Matches (`a` on `complete`, `b` on `partial`) of `others` (the agreeing directions'
/// matches, in a fixed order) to add to `best`: see the module notes. The result holds
/// each added match as its first direction gave it, in the order found.
pub fn add_agreed(
    complete: &Mesh,
    partial: &Mesh,
    best: &[Match],
    others: &[&[Match]],
    gate: f64,
) -> Vec<Match> {
    if best.len() < 2 || others.len() < 2 {
        return Vec::new();
    }
    let rb = PARTIAL_RADIUS * partial.total_area().sqrt();
    let ra = COMPLETE_RADIUS * complete.total_area().sqrt();
    let taken = COMPLETE_TAKEN * complete.total_area().sqrt();
    let (pc, pp) = (&complete.positions, &partial.positions);
    // The nearest pairs' ratio (biased up a little by the ends' noise, see
    // `drop_inconsistent`): the gate's 0.1 was chosen with it.
    let Some(scale) = length_ratio(complete, partial, best) else {
        return Vec::new();
    };
    let mut added: Vec<Match> = Vec::new();
    let mut near: Vec<(f64, usize)> = Vec::with_capacity(best.len());
    let mut dev: Vec<f64> = Vec::with_capacity(GATE_NEIGHBOURS);
    for (i, set) in others.iter().enumerate() {
        for x in set.iter() {
            let free = |ms: &[Match]| {
                ms.iter()
                    .all(|y| dist(pp[y.b], pp[x.b]) > rb && dist(pc[y.a], pc[x.a]) > taken)
            };
            if !free(best) || !free(&added) {
                continue;
            }
            let confirmed = others[i + 1..].iter().any(|o| {
                o.iter()
                    .any(|y| dist(pp[y.b], pp[x.b]) <= rb && dist(pc[y.a], pc[x.a]) <= ra)
            });
            if !confirmed {
                continue;
            }
            near.clear();
            near.extend(
                best.iter()
                    .enumerate()
                    .map(|(j, y)| (dist(pp[y.b], pp[x.b]), j)),
            );
            near.sort_by(|p, q| p.0.total_cmp(&q.0).then(p.1.cmp(&q.1)));
            dev.clear();
            for &(dp, j) in near.iter().take(GATE_NEIGHBOURS) {
                let want = scale * dp;
                if want > 0.0 {
                    dev.push((dist(pc[best[j].a], pc[x.a]) - want).abs() / want);
                }
            }
            if dev.is_empty() {
                continue;
            }
            dev.sort_by(f64::total_cmp);
            if dev[dev.len() / 2] <= gate {
                added.push(*x);
            }
        }
    }
    added
}

/// Drops, one at a time, the match of `matches` (`a` on `complete`, `b` on `partial`)
/// whose straight-line distances to all the others disagree most with the other side's
/// (median relative difference, after the median length ratio of all pairs), while that
/// median is above `tau` and more than 3 matches are left. Returns how many it dropped. The order of the kept
/// matches is unchanged; 0 (or below) turns it off.
///
/// Why all the others and not the nearest: a group of wrong matches that agree among
/// themselves (on the elephant, capture legs matched to the other side's, x mirrored:
/// a mirror keeps the group's own distances) passes a local test, but not its distances
/// to the rest of the shape.
pub fn drop_inconsistent(
    complete: &Mesh,
    partial: &Mesh,
    matches: &mut Vec<Match>,
    tau: f64,
) -> usize {
    if tau <= 0.0 || matches.len() <= 3 {
        return 0;
    }
    let n = matches.len();
    let Some(rel) = pair_disagreement(complete, partial, matches) else {
        return 0;
    };
    let mut keep: Vec<usize> = (0..n).collect();
    let mut row: Vec<f64> = Vec::with_capacity(n);
    while keep.len() > 3 {
        let mut worst: Option<(f64, usize)> = None;
        for (k, &i) in keep.iter().enumerate() {
            row.clear();
            row.extend(keep.iter().filter(|&&j| j != i).map(|&j| rel[i * n + j]));
            row.sort_by(f64::total_cmp);
            let med = row[row.len() / 2];
            // Ties keep the earlier match.
            if worst.is_none_or(|(w, _)| med > w) {
                worst = Some((med, k));
            }
        }
        match worst {
            Some((w, k)) if w > tau => {
                keep.remove(k);
            }
            _ => break,
        }
    }
    let dropped = n - keep.len();
    let kept: Vec<Match> = keep.iter().map(|&i| matches[i]).collect();
    *matches = kept;
    dropped
}

/// How far the straight-line distances between `matches`' ends (`a` on `complete`, `b`
/// on `partial`) disagree between the two shapes: the median, over all pairs of matches,
/// of the relative difference after the median length ratio ([`drop_inconsistent`]'s
/// measure, over all pairs at once). `None` with fewer than 3 matches.
///
/// The view search ranks directions by it as well as by score: near the true camera
/// direction several virtual scans score within a few percent of each other, and the
/// matches of the highest may be shifted or partly mirrored (on `partial` at seed 7,
/// 292.5 degrees scored 33.3 at P@5 0.69 and distortion 0.029 against 270 degrees' 32.4 at
/// 0.97 and 0.023; the elephant's best, 32 matches with 13 legs mirrored, 0.139 against
/// 0.045-0.063 for its neighbours at P@5 0.96-1.00).
pub fn distortion(complete: &Mesh, partial: &Mesh, matches: &[Match]) -> Option<f64> {
    let n = matches.len();
    if n < 3 {
        return None;
    }
    let rel = pair_disagreement(complete, partial, matches)?;
    let mut upper: Vec<f64> = (0..n)
        .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
        .map(|(i, j)| rel[i * n + j])
        .collect();
    upper.sort_by(f64::total_cmp);
    Some(upper[upper.len() / 2])
}

/// Relative differences (`n x n`, row-major, symmetric, 0 on the diagonal) of the
/// straight-line distance between every two of `matches`' ends on `complete` against
/// that on `partial` times the shapes' relative scale, the median length ratio of all
/// pairs. `None` when no pair has a length on `partial`.
fn pair_disagreement(complete: &Mesh, partial: &Mesh, matches: &[Match]) -> Option<Vec<f64>> {
    let (pc, pp) = (&complete.positions, &partial.positions);
    let n = matches.len();
    // The shapes' relative scale: the median length ratio over all pairs (nearest pairs
    // alone are biased up by the ends' half-edge noise: on the bull's capture by 20 %).
    let mut lengths: Vec<(f64, f64)> = Vec::with_capacity(n * n.saturating_sub(1) / 2);
    for i in 0..n {
        for j in i + 1..n {
            let want = dist(pp[matches[i].b], pp[matches[j].b]);
            let got = dist(pc[matches[i].a], pc[matches[j].a]);
            lengths.push((want, got));
        }
    }
    let mut ratios: Vec<f64> = lengths
        .iter()
        .filter(|l| l.0 > 0.0)
        .map(|l| l.1 / l.0)
        .collect();
    if ratios.is_empty() {
        return None;
    }
    ratios.sort_by(f64::total_cmp);
    let scale = ratios[ratios.len() / 2];
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    // Relative differences of every pair, once.
    let mut rel = vec![0.0f64; n * n];
    let mut k = 0;
    for i in 0..n {
        for j in i + 1..n {
            let (want, got) = (scale * lengths[k].0, lengths[k].1);
            k += 1;
            let r = if want > 0.0 {
                (got - want).abs() / want
            } else {
                f64::INFINITY
            };
            rel[i * n + j] = r;
            rel[j * n + i] = r;
        }
    }
    Some(rel)
}

/// Median of complete over partial straight-line length between each best match and its
/// nearest other (on the partial scan): the two shapes' relative scale.
fn length_ratio(complete: &Mesh, partial: &Mesh, best: &[Match]) -> Option<f64> {
    let (pc, pp) = (&complete.positions, &partial.positions);
    let mut ratios: Vec<f64> = Vec::with_capacity(best.len());
    for (i, m) in best.iter().enumerate() {
        let nearest = best
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(j, y)| (dist(pp[y.b], pp[m.b]), j))
            .min_by(|p, q| p.0.total_cmp(&q.0).then(p.1.cmp(&q.1)));
        if let Some((dp, j)) = nearest {
            if dp > 0.0 {
                ratios.push(dist(pc[best[j].a], pc[m.a]) / dp);
            }
        }
    }
    if ratios.is_empty() {
        return None;
    }
    ratios.sort_by(f64::total_cmp);
    let r = ratios[ratios.len() / 2];
    (r.is_finite() && r > 0.0).then_some(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes::grid;

    fn m(a: usize, b: usize) -> Match {
        Match { a, b, score: 0.7 }
    }

    #[test]
    fn a_match_one_direction_alone_found_is_not_added() {
        let g = grid(8, 8);
        let best = [m(0, 0), m(8, 8), m(72, 72), m(80, 80)];
        let other = [m(40, 40)];
        assert!(add_agreed(&g, &g, &best, &[&other[..], &[]], 0.3).is_empty());
        assert_eq!(
            add_agreed(&g, &g, &best, &[&other[..], &other[..]], 0.3).len(),
            1
        );
    }

    #[test]
    fn a_match_whose_distances_disagree_is_not_added() {
        // Both directions put the centre of the partial grid at a corner of the complete
        // one's (a free vertex beside a corner): its distances to the best matches are wrong.
        let g = grid(8, 8);
        let best = [m(0, 0), m(8, 8), m(72, 72), m(80, 80), m(4, 4), m(76, 76)];
        let wrong = [m(10, 40)];
        assert!(add_agreed(&g, &g, &best, &[&wrong[..], &wrong[..]], 0.3).is_empty());
        // ... and a place already matched is not matched twice, on either side.
        for dup in [m(0, 40), m(40, 4)] {
            assert!(add_agreed(&g, &g, &best, &[&[dup][..], &[dup][..]], 0.3).is_empty());
        }
    }

    #[test]
    fn a_mirrored_group_is_dropped_and_the_rest_kept() {
        // A 12 x 12 grid against itself: 9 right matches spread over it, and 3 from its
        // right-hand edge to the left-hand edge (a mirror: among themselves the three
        // keep their distances).
        let g = grid(12, 12);
        let v = |i: usize, j: usize| j * 13 + i;
        let mut ms: Vec<Match> = Vec::new();
        for (i, j) in [
            (2, 2),
            (6, 2),
            (10, 2),
            (2, 6),
            (6, 6),
            (2, 10),
            (6, 10),
            (4, 4),
            (4, 8),
        ] {
            ms.push(m(v(i, j), v(i, j)));
        }
        for j in [4, 6, 8] {
            ms.push(m(v(0, j), v(12, j)));
        }
        let right = ms[..9].to_vec();
        let mut got = ms.clone();
        assert_eq!(drop_inconsistent(&g, &g, &mut got, 0.1), 3);
        assert_eq!(got, right);
        // Right matches alone lose nothing; tau 0 is off.
        let mut same = right.clone();
        assert_eq!(drop_inconsistent(&g, &g, &mut same, 0.1), 0);
        let mut off = ms.clone();
        assert_eq!(drop_inconsistent(&g, &g, &mut off, 0.0), 0);
    }

    #[test]
    fn scale_between_the_shapes_does_not_matter() {
        let g = grid(8, 8);
        let mut big = g.clone();
        for p in &mut big.positions {
            *p = [p[0] * 2.0, p[1] * 2.0, p[2] * 2.0];
        }
        let best = [m(0, 0), m(8, 8), m(72, 72), m(80, 80), m(4, 4), m(76, 76)];
        let other = [m(40, 40)];
        assert_eq!(
            add_agreed(&big, &g, &best, &[&other[..], &other[..]], 0.3).len(),
            1
        );
    }

    #[test]
    fn distortion_is_zero_for_true_matches_at_any_scale_and_grows_with_wrong_ones() {
        let g = grid(8, 8);
        let mut big = g.clone();
        for p in &mut big.positions {
            *p = [p[0] * 3.0, p[1] * 3.0, p[2] * 3.0];
        }
        let right: Vec<Match> = [0, 8, 40, 72, 80, 20, 60]
            .iter()
            .map(|&v| m(v, v))
            .collect();
        assert_eq!(distortion(&g, &g, &right), Some(0.0));
        let d = distortion(&big, &g, &right).unwrap();
        assert!(d < 1e-12, "{d}");
        // Four of seven complete-shape ends moved elsewhere (not by a symmetry of the
        // grid, which would keep every distance): most pairs now disagree.
        let mut wrong = right.clone();
        wrong[0].a = 5;
        wrong[4].a = 38;
        wrong[5].a = 62;
        wrong[6].a = 27;
        let d = distortion(&g, &g, &wrong).unwrap();
        assert!(d > 0.1, "{d}");
        assert_eq!(distortion(&g, &g, &right[..2]), None);
    }
}
