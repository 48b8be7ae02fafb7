//! The heat kernel tensor over candidate matches, its power iteration and the
//! one-to-one discretisation with outlier rejection.
//!
//! * Variables are candidate matches `(a, b)`: for every point `a` of the first shape a
//!   bounded list of points `b` of the second ([`Candidates`]).
//! * `triangles_per_feature * N1` triangles are sampled on the first shape (seeded),
//!   only among pairs whose heat kernel is large enough and that satisfy the triangle
//!   inequality. For each, every candidate triangle on the second shape (the product of
//!   the three candidate lists, distinct points, valid, triangle inequality) is compared
//!   in angle space plus orientation, `d^2 = |theta_1 - theta_2|^2 + w_o (o_1 - o_2)^2`,
//!   and the `keep` nearest are entries of the tensor. The candidate product is small
//!   (`c^3`, c = 6 by default), so this is an exact nearest-neighbour search in angle space
//!   restricted to candidate-consistent tuples, which is what the kd-tree of Duchenne et al.
//!   approximates for unrestricted tuples.
//! * `tau = exp(-d^2 / sigma)` with `sigma = mean(d)` over the entries (Eq. 4-5); tuples
//!   with conflicts (a point used twice) are never generated, i.e. have zero affinity.
//! * Power iteration on the symmetric tensor (each entry updates all three of its
//!   variables) with the candidate lists of each first-shape point l1-normalised
//!   (Duchenne et al., Alg. 2): O(nnz) per iteration.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::points::{point_sqdist, PointSet};

/// Candidate lists in CSR form: variable `v` in `offsets[a]..offsets[a + 1]` is the match
/// `(a, targets[v])`.
#[derive(Clone, Debug, Default)]
pub struct Candidates {
    /// Row offsets, length `N1 + 1`.
    pub offsets: Vec<usize>,
    /// Second-shape point of each variable.
    pub targets: Vec<usize>,
    /// First-shape point of each variable.
    pub sources: Vec<usize>,
}

impl Candidates {
    /// From per-point lists.
    pub fn from_lists(lists: &[Vec<usize>]) -> Self {
        let mut offsets = Vec::with_capacity(lists.len() + 1);
        let mut targets = Vec::new();
        let mut sources = Vec::new();
        offsets.push(0);
        for (a, l) in lists.iter().enumerate() {
            targets.extend_from_slice(l);
            sources.extend(std::iter::repeat_n(a, l.len()));
            offsets.push(targets.len());
        }
        Self {
            offsets,
            targets,
            sources,
        }
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.targets.len()
    }

    /// No variables.
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }
}

/// For every point of `a`, the `k` nearest points of `b` in descriptor space (squared
/// Euclidean distance of log-HKS rows, B shifted by `half` half-steps of log-time, see
/// [`super::points::shifted_sqdist`]), each restricted by `allowed(a, b)`.
pub fn nearest_candidates(
    a: &PointSet,
    b: &PointSet,
    k: usize,
    half: i32,
    allowed: impl Fn(usize, usize) -> bool,
) -> Vec<Vec<usize>> {
    let mut buf: Vec<(f64, usize)> = Vec::with_capacity(b.len());
    (0..a.len())
        .map(|i| {
            buf.clear();
            for j in 0..b.len() {
                if allowed(i, j) {
                    let d = point_sqdist(a, i, b, j, half);
                    if d.is_finite() {
                        buf.push((d, j));
                    }
                }
            }
            buf.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            buf.iter().take(k).map(|x| x.1).collect()
        })
        .collect()
}

/// The log-time shift (in half-steps, within `+-2 * margin`) that best aligns the
/// descriptors of `b` with those of `a`: the median over `a`'s points of the distance to
/// the nearest point of `b` is smallest. It absorbs the difference in area between a
/// partial scan and a fuller one (area normalisation puts their physical times apart by
/// `ln(A1 / A2)`); ties go to the smaller shift.
pub fn estimate_shift(a: &PointSet, b: &PointSet) -> (i32, f64) {
    let margin = a.core.start.min(a.nt - a.core.end) as i32;
    let mut best = (0i32, f64::INFINITY);
    let mut mins = vec![0.0; a.len()];
    let mut order: Vec<i32> = (-2 * margin..=2 * margin).collect();
    order.sort_by_key(|h| (h.abs(), *h));
    for h in order {
        for (i, m) in mins.iter_mut().enumerate() {
            *m = (0..b.len())
                .map(|j| point_sqdist(a, i, b, j, h))
                .fold(f64::INFINITY, f64::min);
        }
        mins.sort_by(|x, y| x.total_cmp(y));
        let med = mins.get(mins.len() / 2).copied().unwrap_or(f64::INFINITY);
        if med < best.1 * (1.0 - 1e-9) {
            best = (h, med);
        }
    }
    best
}

/// Parameters of one tensor matching.
#[derive(Clone, Debug)]
pub struct TensorParams {
    /// Triangles sampled per first-shape point (the paper: 64).
    pub triangles_per_point: usize,
    /// Nearest candidate triangles kept per sampled triangle.
    pub keep: usize,
    /// Weight of the orientation term (0 disables orientation awareness).
    pub orientation_weight: f64,
    /// Power iterations at most.
    pub iterations: usize,
    /// Stop when the l1 change of the assignment vector is below this.
    pub tol: f64,
}

/// Largest `keep` supported (fixed-size per-triangle buffers keep the hot loop
/// allocation-free).
pub const MAX_KEEP: usize = 16;

/// The nearest candidate triangles of one sampled triangle: `(variables, d^2)` sorted,
/// and how many are filled.
type Nearest = ([([u32; 3], f64); MAX_KEEP], usize);

/// The sparse symmetric third-order tensor: one entry per unordered variable triple.
#[derive(Clone, Debug, Default)]
pub struct Tensor {
    /// Variable triples.
    pub idx: Vec<[u32; 3]>,
    /// Affinities `tau` in (0, 1].
    pub val: Vec<f64>,
    /// `sigma = mean(d_theta)` used for the affinities.
    pub sigma: f64,
    /// Triangles sampled on the first shape.
    pub sampled: usize,
}

/// Sample up to `per_point * N1` distinct valid triangles on `a` (points with no
/// candidates are skipped): for each point, pairs of its valid neighbours.
pub fn sample_triangles(
    a: &PointSet,
    active: &[bool],
    per_point: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<[usize; 3]> {
    let n = a.len();
    let nbrs: Vec<Vec<usize>> = (0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| j != i && active[j] && a.d(i, j).is_finite())
                .collect()
        })
        .collect();
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for i in 0..n {
        if !active[i] || nbrs[i].len() < 2 {
            continue;
        }
        let nb = &nbrs[i];
        // All pairs when there are few, random pairs otherwise.
        let pairs = nb.len() * (nb.len() - 1) / 2;
        let mut got = 0;
        if pairs <= per_point * 2 {
            for x in 0..nb.len() {
                for y in x + 1..nb.len() {
                    if got >= per_point {
                        break;
                    }
                    if try_add(a, i, nb[x], nb[y], &mut seen, &mut out) {
                        got += 1;
                    }
                }
            }
        } else {
            let mut tries = 0;
            while got < per_point && tries < per_point * 4 {
                tries += 1;
                let x = nb[rng.gen_range(0..nb.len())];
                let y = nb[rng.gen_range(0..nb.len())];
                if x != y && try_add(a, i, x, y, &mut seen, &mut out) {
                    got += 1;
                }
            }
        }
    }
    out
}

fn try_add(
    a: &PointSet,
    i: usize,
    j: usize,
    k: usize,
    seen: &mut std::collections::HashSet<[usize; 3]>,
    out: &mut Vec<[usize; 3]>,
) -> bool {
    let mut key = [i, j, k];
    key.sort_unstable();
    if seen.contains(&key) || a.triangle(i, j, k).is_none() {
        return false;
    }
    seen.insert(key);
    out.push([i, j, k]);
    true
}

/// Build the tensor for `triangles` of `a` against the candidates in `b`.
pub fn build(
    a: &PointSet,
    b: &PointSet,
    cand: &Candidates,
    triangles: &[[usize; 3]],
    p: &TensorParams,
) -> Tensor {
    let keep = p.keep.clamp(1, MAX_KEEP);
    let wo = p.orientation_weight;
    let per_tri: Vec<Nearest> = triangles
        .par_iter()
        .map(|&[i, j, k]| {
            // A rayon worker may come dirty from faer's parallel dense kernels (see
            // crate::vzero); the angles below are scalar SSE code.
            crate::vzero::clear();
            let mut best = [([0u32; 3], f64::INFINITY); MAX_KEEP];
            let mut nb = 0usize;
            let Some((ta, oa)) = a.triangle(i, j, k) else {
                return (best, 0);
            };
            let Some(ca) = super::points::cosines(a.d(j, k), a.d(i, k), a.d(i, j)) else {
                return (best, 0);
            };
            for vi in cand.offsets[i]..cand.offsets[i + 1] {
                let bi = cand.targets[vi];
                for vj in cand.offsets[j]..cand.offsets[j + 1] {
                    let bj = cand.targets[vj];
                    if bj == bi || !b.d(bi, bj).is_finite() {
                        continue;
                    }
                    for vk in cand.offsets[k]..cand.offsets[k + 1] {
                        let bk = cand.targets[vk];
                        if bk == bi || bk == bj {
                            continue;
                        }
                        let Some(cb) =
                            super::points::cosines(b.d(bj, bk), b.d(bi, bk), b.d(bi, bj))
                        else {
                            continue;
                        };
                        // Full buffer: the cosines bound the angle term from below
                        // (|acos x - acos y| >= |x - y|); a candidate whose bound already
                        // loses (with a margin far above the rounding of both sides) is
                        // skipped before its two acos, as the test below would skip it.
                        if nb == keep
                            && (ca[0] - cb[0]).powi(2) + (ca[1] - cb[1]).powi(2)
                                > best[nb - 1].1 + 1e-9
                        {
                            continue;
                        }
                        let tb = super::points::angles_of(cb);
                        let da = (ta[0] - tb[0]).powi(2)
                            + (ta[1] - tb[1]).powi(2)
                            + (ta[2] - tb[2]).powi(2);
                        // The orientation term only adds: skip it when the angles alone
                        // already lose against the worst kept entry.
                        if nb == keep && da >= best[nb - 1].1 {
                            continue;
                        }
                        let d2 = da + wo * (oa - b.orientation(bi, bj, bk)).powi(2);
                        // Insertion into the fixed-size sorted buffer.
                        if nb < keep || d2 < best[nb - 1].1 {
                            let mut pos = if nb < keep { nb } else { nb - 1 };
                            while pos > 0 && best[pos - 1].1 > d2 {
                                best[pos] = best[pos - 1];
                                pos -= 1;
                            }
                            best[pos] = ([vi as u32, vj as u32, vk as u32], d2);
                            if nb < keep {
                                nb += 1;
                            }
                        }
                    }
                }
            }
            (best, nb)
        })
        .collect();
    let mut idx = Vec::new();
    let mut d = Vec::new();
    for (best, nb) in &per_tri {
        for e in &best[..*nb] {
            idx.push(e.0);
            d.push(e.1.sqrt());
        }
    }
    let sigma = if d.is_empty() {
        1.0
    } else {
        (d.iter().sum::<f64>() / d.len() as f64).max(1e-9)
    };
    let val = d.iter().map(|&x| (-x * x / sigma).exp()).collect();
    Tensor {
        idx,
        val,
        sigma,
        sampled: triangles.len(),
    }
}

/// Tensor power iteration with l1-normalised candidate rows. Returns the assignment
/// vector (each row sums to 1, or 0 for rows without support) and the iterations used.
pub fn power_iteration(t: &Tensor, cand: &Candidates, p: &TensorParams) -> (Vec<f64>, usize) {
    let nv = cand.len();
    let rows = cand.offsets.len() - 1;
    let mut v = vec![0.0; nv];
    for a in 0..rows {
        let r = cand.offsets[a]..cand.offsets[a + 1];
        let len = r.len();
        for x in &mut v[r] {
            *x = 1.0 / len as f64;
        }
    }
    let mut u = vec![0.0; nv];
    let mut it = 0;
    while it < p.iterations {
        it += 1;
        u.iter_mut().for_each(|x| *x = 0.0);
        for (e, &[i, j, k]) in t.idx.iter().enumerate() {
            let (i, j, k) = (i as usize, j as usize, k as usize);
            let w = t.val[e];
            u[i] += w * v[j] * v[k];
            u[j] += w * v[i] * v[k];
            u[k] += w * v[i] * v[j];
        }
        for a in 0..rows {
            let r = cand.offsets[a]..cand.offsets[a + 1];
            let s: f64 = u[r.clone()].iter().sum();
            if s > 0.0 {
                for x in &mut u[r] {
                    *x /= s;
                }
            }
        }
        let change: f64 = u.iter().zip(&v).map(|(x, y)| (x - y).abs()).sum();
        std::mem::swap(&mut u, &mut v);
        if change < p.tol * rows.max(1) as f64 {
            break;
        }
    }
    (v, it)
}

/// Greedy one-to-one discretisation (Eq. 3): variables by decreasing score, each point
/// used at most once, stop below `min_score`. Returns `(a, b, score)`.
pub fn discretise(v: &[f64], cand: &Candidates, min_score: f64) -> Vec<(usize, usize, f64)> {
    let mut order: Vec<usize> = (0..v.len()).filter(|&i| v[i] >= min_score).collect();
    order.sort_by(|&x, &y| v[y].total_cmp(&v[x]).then(x.cmp(&y)));
    let rows = cand.offsets.len() - 1;
    let nb = cand.targets.iter().copied().max().map_or(0, |m| m + 1);
    let mut used_a = vec![false; rows];
    let mut used_b = vec![false; nb];
    let mut out = Vec::new();
    for i in order {
        let (a, b) = (cand.sources[i], cand.targets[i]);
        if !used_a[a] && !used_b[b] {
            used_a[a] = true;
            used_b[b] = true;
            out.push((a, b, v[i]));
        }
    }
    out
}

/// Geometric consistency of one match with a set of others: mean affinity over the
/// triangles it forms with pairs of them that are valid on at least one shape (a
/// triangle valid on one shape only counts as 0).
pub struct Verifier<'s> {
    a: &'s PointSet,
    b: &'s PointSet,
    sigma: f64,
    wo: f64,
}

impl<'s> Verifier<'s> {
    /// Affinity scale `sigma` (from the tensor) and orientation weight.
    pub fn new(a: &'s PointSet, b: &'s PointSet, sigma: f64, orientation_weight: f64) -> Self {
        Self {
            a,
            b,
            sigma,
            wo: orientation_weight,
        }
    }

    /// Affinity of the triple of matches, or `None` if the triangle is invalid on both.
    #[inline]
    pub fn affinity(&self, m: (usize, usize), j: (usize, usize), k: (usize, usize)) -> Option<f64> {
        let ta = self.a.triangle(m.0, j.0, k.0);
        let tb = self.b.triangle(m.1, j.1, k.1);
        match (ta, tb) {
            (Some((x, ox)), Some((y, oy))) => {
                let d2 = (x[0] - y[0]).powi(2)
                    + (x[1] - y[1]).powi(2)
                    + (x[2] - y[2]).powi(2)
                    + self.wo * (ox - oy).powi(2);
                Some((-d2 / self.sigma).exp())
            }
            (None, None) => None,
            _ => Some(0.0),
        }
    }

    /// Iteratively drop the least consistent match until every remaining match has mean
    /// affinity >= `min_support` over at least `min_triangles` triangles. Returns the
    /// kept matches with their support as confidence.
    pub fn prune(
        &self,
        matches: &[(usize, usize, f64)],
        min_support: f64,
        min_triangles: usize,
    ) -> Vec<(usize, usize, f64)> {
        let n = matches.len();
        let mut sum = vec![0.0; n];
        let mut cnt = vec![0usize; n];
        let pair = |i: usize| (matches[i].0, matches[i].1);
        // All triples once: O(n^3 / 6), n is at most a few hundred.
        let rows: Vec<(Vec<f64>, Vec<usize>)> = (0..n)
            .into_par_iter()
            .map(|i| {
                crate::vzero::clear();
                let mut s = vec![0.0; n];
                let mut c = vec![0usize; n];
                for j in i + 1..n {
                    for k in j + 1..n {
                        if let Some(w) = self.affinity(pair(i), pair(j), pair(k)) {
                            s[i] += w;
                            s[j] += w;
                            s[k] += w;
                            c[i] += 1;
                            c[j] += 1;
                            c[k] += 1;
                        }
                    }
                }
                (s, c)
            })
            .collect();
        for (s, c) in &rows {
            for x in 0..n {
                sum[x] += s[x];
                cnt[x] += c[x];
            }
        }
        let mut alive = vec![true; n];
        let support = |x: usize, sum: &[f64], cnt: &[usize]| {
            if cnt[x] >= min_triangles {
                sum[x] / cnt[x] as f64
            } else {
                0.0
            }
        };
        loop {
            let worst = (0..n).filter(|&x| alive[x]).min_by(|&x, &y| {
                support(x, &sum, &cnt)
                    .total_cmp(&support(y, &sum, &cnt))
                    .then(y.cmp(&x))
            });
            let Some(r) = worst else { break };
            if support(r, &sum, &cnt) >= min_support {
                break;
            }
            alive[r] = false;
            // Remove the triangles through r from everyone else's tally.
            for j in 0..n {
                if !alive[j] {
                    continue;
                }
                for k in j + 1..n {
                    if !alive[k] {
                        continue;
                    }
                    if let Some(w) = self.affinity(pair(r), pair(j), pair(k)) {
                        sum[j] -= w;
                        sum[k] -= w;
                        cnt[j] -= 1;
                        cnt[k] -= 1;
                    }
                }
            }
        }
        (0..n)
            .filter(|&x| alive[x])
            .map(|x| {
                (
                    matches[x].0,
                    matches[x].1,
                    support(x, &sum, &cnt).clamp(0.0, 1.0),
                )
            })
            .collect()
    }

    /// Support of a (new) match against a set of accepted ones: `(mean affinity, count)`.
    pub fn support_against(&self, m: (usize, usize), set: &[(usize, usize, f64)]) -> (f64, usize) {
        let mut s = 0.0;
        let mut c = 0;
        for j in 0..set.len() {
            if set[j].0 == m.0 || set[j].1 == m.1 {
                continue;
            }
            for k in j + 1..set.len() {
                if set[k].0 == m.0 || set[k].1 == m.1 {
                    continue;
                }
                if let Some(w) = self.affinity(m, (set[j].0, set[j].1), (set[k].0, set[k].1)) {
                    s += w;
                    c += 1;
                }
            }
        }
        (if c > 0 { s / c as f64 } else { 0.0 }, c)
    }
}
