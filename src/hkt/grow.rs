//! Growing a verified match set from anchors (after the tensor, before the final check).
//!
//! The tensor's power iteration is run over a few candidates per feature (nearest in HKS
//! space), and on partial scans the HKS ranks the true partner among the first six for
//! only a quarter to a third of the features that have one (`diagnose` in the real-data
//! suite prints it: 12 of 47 and 17 of 58 on man.off against its partial view). The matches that survive the consistency check are few
//! but right, and each of them is a landmark: a correct pair `(i, j)` has the same
//! diffusion distance to every landmark on both scans (up to the scans' length unit).
//! So every feature `i` of A is compared with every feature `j` of B through the vector
//! of its distances to the landmarks, regardless of HKS candidates:
//!
//! ```text
//! votes(i, j) = sum over landmarks s seen from both: exp(-(r dA(i, s) - dB(j, s))^2 / (2 sigma^2))
//! ```
//!
//! with `r` the median ratio of landmark-to-landmark distances (B's unit over A's; it
//! absorbs a wrong log-time shift and the area normalisation), `sigma` in units of B's
//! `sqrt(area)`. A pair is proposed when `j` is `i`'s best and `i` is `j`'s best, at least
//! `min_anchors` landmarks are seen from both, and at least `min_fraction` of them agree.
//! Landmarks seen from one scan only say nothing (the other scan may simply not show the
//! path). Distances to landmarks are mirror-blind, but the landmarks themselves are not
//! (they came through the orientation-aware tensor), so the vote keeps left and right.
//! The proposals join the landmarks and all go through the same triangle-consistency
//! check as the tensor's matches ([`super::tensor::Verifier`]); the survivors are the next
//! round's landmarks.

use super::points::PointSet;

/// Parameters of [`grow`].
#[derive(Clone, Debug)]
pub struct GrowParams {
    /// Rounds (0 = off).
    pub rounds: usize,
    /// Agreement width of a landmark distance, units of B's `sqrt(area)`.
    pub sigma: f64,
    /// Landmarks seen from both scans needed for a proposal.
    pub min_anchors: usize,
    /// Share of those landmarks that must agree (sum of votes / landmarks seen).
    pub min_fraction: f64,
}

/// Median of `dB / dA` over landmark pairs valid on both scans; `None` with fewer than 3.
pub fn length_ratio(a: &PointSet, b: &PointSet, anchors: &[(usize, usize, f64)]) -> Option<f64> {
    let (ma, mb) = (a.len(), b.len());
    let mut r = Vec::new();
    for (x, &(ia, ja, _)) in anchors.iter().enumerate() {
        for &(ib, jb, _) in &anchors[x + 1..] {
            let da = a.dist[ia * ma + ib];
            let db = b.dist[ja * mb + jb];
            if da.is_finite() && db.is_finite() && da > 0.0 && db > 0.0 {
                r.push(db / da);
            }
        }
    }
    if r.len() < 3 {
        return None;
    }
    r.sort_by(|x, y| x.total_cmp(y));
    Some(r[r.len() / 2])
}

/// New pairs `(i, j, votes)` proposed from `anchors` (see the module docs); pairs whose
/// `i` or `j` is already an anchor are not proposed.
pub fn propose(
    a: &PointSet,
    b: &PointSet,
    anchors: &[(usize, usize, f64)],
    p: &GrowParams,
) -> Vec<(usize, usize, f64)> {
    let Some(r) = length_ratio(a, b, anchors) else {
        return Vec::new();
    };
    let (ma, mb) = (a.len(), b.len());
    let mut used_a = vec![false; ma];
    let mut used_b = vec![false; mb];
    for &(i, j, _) in anchors {
        used_a[i] = true;
        used_b[j] = true;
    }
    let inv2s2 = 1.0 / (2.0 * p.sigma * p.sigma);
    // votes[i * mb + j]; negative = not eligible.
    let mut votes = vec![-1.0f64; ma * mb];
    for i in (0..ma).filter(|&i| !used_a[i]) {
        for j in (0..mb).filter(|&j| !used_b[j]) {
            let (v, seen) = votes_for(a, b, (i, j), anchors.iter().map(|m| (m.0, m.1)), r, inv2s2);
            if seen >= p.min_anchors && v >= p.min_fraction * seen as f64 {
                votes[i * mb + j] = v;
            }
        }
    }
    let best_of_row = |i: usize| {
        (0..mb)
            .filter(|&j| votes[i * mb + j] >= 0.0)
            .max_by(|&x, &y| {
                votes[i * mb + x]
                    .total_cmp(&votes[i * mb + y])
                    .then(y.cmp(&x))
            })
    };
    let best_of_col = |j: usize| {
        (0..ma)
            .filter(|&i| votes[i * mb + j] >= 0.0)
            .max_by(|&x, &y| {
                votes[x * mb + j]
                    .total_cmp(&votes[y * mb + j])
                    .then(y.cmp(&x))
            })
    };
    let mut out = Vec::new();
    for i in 0..ma {
        if let Some(j) = best_of_row(i) {
            if best_of_col(j) == Some(i) {
                out.push((i, j, votes[i * mb + j]));
            }
        }
    }
    out
}

/// Share of the other matches whose distance to `x` agrees on both scans (votes over
/// the matches seen from both), and how many were seen from both.
fn consistency(
    a: &PointSet,
    b: &PointSet,
    m: &[(usize, usize, f64)],
    alive: &[bool],
    x: usize,
    r: f64,
    inv2s2: f64,
) -> (f64, usize) {
    let (i, j, _) = m[x];
    let others = m
        .iter()
        .enumerate()
        .filter(|&(y, _)| y != x && alive[y])
        .map(|(_, o)| (o.0, o.1));
    let (v, seen) = votes_for(a, b, (i, j), others, r, inv2s2);
    (if seen > 0 { v / seen as f64 } else { 0.0 }, seen)
}

/// Sum over the landmarks seen from both scans of `exp(-(r dA - dB)^2 / (2 sigma^2))`
/// for the pair `(i, j)`, and how many were seen from both (`inv2s2 = 1 / (2 sigma^2)`).
fn votes_for(
    a: &PointSet,
    b: &PointSet,
    (i, j): (usize, usize),
    landmarks: impl Iterator<Item = (usize, usize)>,
    r: f64,
    inv2s2: f64,
) -> (f64, usize) {
    let (ma, mb) = (a.len(), b.len());
    let mut v = 0.0;
    let mut seen = 0usize;
    for (ia, jb) in landmarks {
        let da = a.dist[i * ma + ia];
        let db = b.dist[j * mb + jb];
        if da.is_finite() && db.is_finite() {
            let e = r * da - db;
            v += (-e * e * inv2s2).exp();
            seen += 1;
        }
    }
    (v, seen)
}

/// Drop the least consistent match (pairwise distance agreement, see `consistency`)
/// until every match agrees with at least `min_fraction` of the `>= min_anchors` others
/// it is seen with. Returns the survivors with their agreement share as score.
pub fn prune_pairwise(
    a: &PointSet,
    b: &PointSet,
    m: &[(usize, usize, f64)],
    p: &GrowParams,
) -> Vec<(usize, usize, f64)> {
    let Some(r) = length_ratio(a, b, m) else {
        return m.to_vec();
    };
    let inv2s2 = 1.0 / (2.0 * p.sigma * p.sigma);
    let mut alive = vec![true; m.len()];
    loop {
        let worst = (0..m.len())
            .filter(|&x| alive[x])
            .map(|x| {
                let (f, seen) = consistency(a, b, m, &alive, x, r, inv2s2);
                (if seen >= p.min_anchors { f } else { 0.0 }, x)
            })
            .min_by(|u, v| u.0.total_cmp(&v.0).then(v.1.cmp(&u.1)));
        match worst {
            Some((f, x)) if f < p.min_fraction => alive[x] = false,
            _ => break,
        }
    }
    (0..m.len())
        .filter(|&x| alive[x])
        .map(|x| {
            let (f, _) = consistency(a, b, m, &alive, x, r, inv2s2);
            (m[x].0, m[x].1, f.clamp(0.0, 1.0))
        })
        .collect()
}

/// Rounds of [`propose`] + [`prune_pairwise`] starting from `seeds` (verified matches);
/// `accept(pair, anchors)` vets each proposal first (the matcher checks its triangles with
/// the anchors, orientation included, so a mirror-image partner cannot slip in through
/// the mirror-blind distances).
/// Returns the final matches and how many were added. With fewer than three seeds there
/// is nothing to grow from and the seeds come back unchanged.
pub fn grow(
    a: &PointSet,
    b: &PointSet,
    seeds: &[(usize, usize, f64)],
    p: &GrowParams,
    accept: impl Fn((usize, usize), &[(usize, usize, f64)]) -> bool,
) -> (Vec<(usize, usize, f64)>, usize) {
    if seeds.len() < 3 || p.rounds == 0 {
        return (seeds.to_vec(), 0);
    }
    // Only grow from seeds that also agree pairwise, distances included: a few wrong
    // tensor matches that happen to pass the triangle test (near-symmetric pieces of a
    // mirror image) would otherwise recruit more of their kind.
    let agreed = prune_pairwise(a, b, seeds, p);
    if agreed.len() < seeds.len().div_ceil(2).max(3) {
        return (seeds.to_vec(), 0);
    }
    let mut cur = seeds.to_vec();
    for _ in 0..p.rounds {
        let mut props = propose(a, b, &cur, p);
        props.retain(|x| accept((x.0, x.1), &cur));
        if props.is_empty() {
            break;
        }
        let mut all = cur.clone();
        all.extend(props);
        let next = prune_pairwise(a, b, &all, p);
        let grew = next.len() > cur.len();
        cur = next;
        if !grew {
            break;
        }
    }
    let added = cur
        .iter()
        .filter(|x| !seeds.iter().any(|s| s.0 == x.0 && s.1 == x.1))
        .count();
    (cur, added)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a line in A and the same points (scaled by 2, in another order) in B.
    fn line_sets() -> (PointSet, PointSet, Vec<usize>) {
        let xs = [0.0, 0.1, 0.25, 0.3, 0.42, 0.5, 0.61, 0.77];
        let perm = vec![3, 0, 7, 1, 6, 2, 5, 4]; // b index of a point i
        let m = xs.len();
        let mut a = PointSet::default();
        let mut b = PointSet::default();
        a.vertices = (0..m).collect();
        b.vertices = (0..m).collect();
        a.dist = vec![0.0; m * m];
        b.dist = vec![0.0; m * m];
        for i in 0..m {
            for j in 0..m {
                let d: f64 = xs[i] - xs[j];
                a.dist[i * m + j] = d.abs();
                b.dist[perm[i] * m + perm[j]] = 2.0 * d.abs();
            }
        }
        (a, b, perm)
    }

    #[test]
    fn proposes_the_true_pairs_from_three_anchors() {
        let (a, b, perm) = line_sets();
        let anchors: Vec<(usize, usize, f64)> =
            [0, 4, 7].iter().map(|&i| (i, perm[i], 1.0)).collect();
        assert!((length_ratio(&a, &b, &anchors).unwrap() - 2.0).abs() < 1e-12);
        let p = GrowParams {
            rounds: 1,
            sigma: 0.01,
            min_anchors: 3,
            min_fraction: 0.6,
        };
        let got = propose(&a, &b, &anchors, &p);
        assert_eq!(got.len(), 5, "{got:?}");
        assert!(got.iter().all(|&(i, j, _)| perm[i] == j), "{got:?}");
        // Too few anchors: nothing.
        assert!(propose(&a, &b, &anchors[..2], &p).is_empty());
    }
}
