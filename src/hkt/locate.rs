//! Locating given points of one scan on another, from landmark correspondences.
//!
//! Matching pairs *detected features* of two scans. A tracker wants more: where a point
//! it already follows (a reference feature, or where a track was in the previous frame)
//! lies on the new frame, whether or not the new frame detected a feature there.
//! Re-detection slides: the local HKS maximum moves a few vertices from frame to frame,
//! and a track that follows re-detected features drifts off its surface point.
//!
//! Given landmark pairs `(s_l, d_l)` (verified matches between the scans), a point `q`
//! of the source scan lies at the vertex `v` of the destination whose diffusion
//! distances to the landmarks agree with those of `q`:
//!
//! ```text
//! votes(q, v) = sum over landmarks l seen from both: exp(-(D_src(q, s_l) - D_dst(v, d_l))^2 / (2 sigma^2))
//! ```
//!
//! (the same agreement the matcher's growth step uses, [`super::grow`], but over every
//! vertex of the destination rather than its features). `v` is the best vertex; it is
//! accepted when at least `min_anchors` landmarks are seen from both and the votes are at
//! least `min_fraction` of them, and its score is that share. A point that left the
//! destination's view has no vertex that most landmarks agree with and is not located.
//! Refinements, each a parameter:
//!
//! * `locality`: nearer landmarks weigh more (`exp(-(D / locality)^2 / 2)`), since a
//!   deformation that is not quite isometric changes long distances more than short ones;
//! * `max_spread`: a vote peak spread over separate places (two fingertips the landmarks
//!   cannot tell apart at this time) is no location;
//! * a point is not its own landmark: a landmark whose source vertex is the query is
//!   left out for that query;
//! * [`locate_near`]: a prior (position and radius on the destination) limits the scan, and
//!   the destination's distances are computed for the candidate vertices only.
//!
//! Distances are the Varadhan form of the (boundary-corrected, where the shapes carry a
//! Dirichlet spectrum) heat kernel, at physical time `t = tau * A_src` on the source and
//! `time_ratio * t` on the destination (1 for frames of one capture, whose visible areas
//! differ, so area-normalised times would not be the same time; the matcher passes its
//! estimated time shift). Source distances are scaled by the median ratio of the
//! landmarks' own distances on the two scans, which absorbs a change of length unit.
//! Distances to landmarks are mirror-blind, but the landmarks themselves came through the
//! orientation-aware tensor, so a set of landmarks spread over the body tells left from
//! right.
//!
//! Cost: one dense product (destination rows x eigenpairs x landmarks; eigenpairs whose
//! heat weight is below 1e-10 are skipped) for the destination's kernels, then for each
//! query a scan over the candidate vertices that first checks the `gate` landmarks nearest
//! to the query and stops at the first that disagrees by more than `3 sigma`. Within a
//! prior's radius that gate rarely stops anything (3 sigma is about the radius), so the
//! scan also stops a vertex as soon as its votes so far plus the most the remaining
//! landmarks could add fall below `PEAK` (0.9) times the best votes seen: such a vertex is
//! neither the best nor in the peak, so the result is the same, to the bit, as scoring
//! every landmark (`locate_near_exhaustive`, tested). The vertex nearest to the prior's
//! centre is scored first to start that bound. Kernels become distances (a logarithm and
//! a square root each) only when the scan asks for them. On the daemon_bench captures
//! (10k vertices, 57 points, 32 landmarks, radius 8 %) a scan scores 11k candidates but
//! sums 135k votes instead of 350k, and converts 103k kernels instead of 350k.
//!
//! ```
//! use hkt_track::hkt::locate::LocateParams;
//! let p = LocateParams::default();
//! assert!(p.min_fraction > 0.0 && p.min_fraction <= 1.0);
//! ```

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef};

use super::Shape;

/// Parameters of [`locate`].
#[derive(Clone, Debug, PartialEq)]
pub struct LocateParams {
    /// Diffusion time as a share of the *source* scan's area (`t = tau * A_src`).
    pub tau: f64,
    /// Agreement width of a landmark distance, units of the destination's `sqrt(area)`.
    pub sigma: f64,
    /// Landmarks seen from both scans needed to locate a point.
    pub min_anchors: usize,
    /// Share of those landmarks that must agree (sum of votes / landmarks seen).
    pub min_fraction: f64,
    /// Kernel floor: pairs with a normalised kernel `4 pi t h` below this are not used.
    pub eps_h: f64,
    /// Landmarks nearest to the query checked first (an early exit per vertex).
    pub gate: usize,
    /// Physical time on the destination over that on the source (1 for frames of one
    /// capture; the matcher passes its estimated time shift).
    pub time_ratio: f64,
    /// Landmarks at distance `d` from the query weigh `exp(-(d / locality)^2 / 2)`
    /// (units of the source's `sqrt(area)`); 0 weighs all alike.
    pub locality: f64,
    /// A point whose vote peak (vertices within 90 % of the best votes) spreads further
    /// than this from the best vertex (units of the destination's `sqrt(area)`) is
    /// ambiguous and not located; 0 = no limit.
    pub max_spread: f64,
}

impl Default for LocateParams {
    fn default() -> Self {
        Self {
            tau: 0.02,
            sigma: 0.03,
            min_anchors: 4,
            min_fraction: 0.5,
            eps_h: 1e-6,
            gate: 3,
            time_ratio: 1.0,
            locality: 0.0,
            max_spread: 0.0,
        }
    }
}

/// Where one query point lies on the destination.
#[derive(Clone, Debug, PartialEq)]
pub struct Located {
    /// Destination vertex (internal index).
    pub vertex: usize,
    /// Share of the landmarks seen from both that agree, in [0, 1].
    pub score: f64,
    /// Landmarks seen from both.
    pub seen: usize,
    /// The peak of the votes around `vertex`: vertices with weights summing to one whose
    /// blend is a sub-vertex estimate of the point (a query for the next frame that
    /// does not round to the nearest vertex every time).
    pub peak: Vec<(usize, f64)>,
    /// With a prior ([`locate_near`]): the share of the landmarks that agree at the
    /// vertex nearest to the prior's centre (the score [`score_at`] gives it); `None`
    /// without a prior or where the landmarks nearest to the point disagree there.
    pub at_prior: Option<f64>,
}

/// Vertices whose votes exceed this share of the best form the peak.
const PEAK: f64 = 0.9;

/// Varadhan distance in physical length units from a normalised kernel value `h4 =
/// 4 pi t h` at physical time `t`; NaN when the kernel is below `eps_h` (or not a kernel).
#[inline]
fn varadhan(h4: f64, t: f64, eps_h: f64) -> f64 {
    if h4.is_finite() && h4 >= eps_h {
        // h4 >= 1 happens at (and very near) the landmark itself: distance 0.
        (-4.0 * t * h4.min(1.0).ln()).sqrt()
    } else {
        f64::NAN
    }
}

/// Rows of a distance table: blends of vertices (weights summing to one), or plain
/// vertices.
#[derive(Clone, Copy)]
enum Rows<'a> {
    /// Every vertex of the shape.
    All,
    /// Blends of vertices.
    Blends(&'a [Vec<(usize, f64)>]),
    /// Single vertices.
    Vertices(&'a [usize]),
}

/// Normalised kernels `4 pi t h` between the rows `rows` of `shape` and each vertex in
/// `targets` at physical time `t`, as a `targets x rows` matrix (each row's kernels to
/// the targets contiguous in its column).
fn kernels_to(shape: &Shape, rows: Rows<'_>, targets: &[usize], t: f64) -> Mat<f64> {
    let ns = &shape.spectral;
    let (k, m) = (ns.k, targets.len());
    let area = ns.area;
    let tau = t / area;
    // Eigenpairs whose heat weight exp(-lambda~ tau) is below 1e-10 of the first add
    // nothing a distance can see; each block (Neumann, then Dirichlet in a mixed
    // spectrum) is ascending, so what is kept is a prefix of each.
    let keep = |r: std::ops::Range<usize>| -> std::ops::Range<usize> {
        let end = r
            .clone()
            .find(|&c| ns.lambda[c] * tau > 23.0)
            .unwrap_or(r.end);
        r.start..end
    };
    let blocks = [keep(0..ns.neumann_k.min(k)), keep(ns.neumann_k.min(k)..k)];
    let gathered: Vec<f64>;
    let phi = match rows {
        Rows::All => MatRef::from_row_major_slice(&ns.phi, ns.vertex_count(), k),
        Rows::Blends(r) => {
            let mut g = vec![0.0; r.len() * k];
            for (i, mix) in r.iter().enumerate() {
                let dst = &mut g[i * k..(i + 1) * k];
                for &(x, w) in mix {
                    for (d, v) in dst.iter_mut().zip(ns.row(x)) {
                        *d += w * v;
                    }
                }
            }
            gathered = g;
            MatRef::from_row_major_slice(&gathered, r.len(), k)
        }
        Rows::Vertices(r) => {
            let mut g = Vec::with_capacity(r.len() * k);
            for &x in r {
                g.extend_from_slice(ns.row(x));
            }
            gathered = g;
            MatRef::from_row_major_slice(&gathered, r.len(), k)
        }
    };
    let n = phi.nrows();
    // Normalised kernel 4 pi tau sum_c w_c phi~_c(x) phi~_c(y) with phi~ = phi sqrt(A),
    // lambda~ = lambda A: the same number as 4 pi t h(x, y). Computed as targets x rows
    // (column-major, so each row's kernels to the targets are contiguous).
    let mut out = Mat::<f64>::zeros(m, n);
    let mut accum = Accum::Replace;
    for blk in blocks.iter().filter(|b| !b.is_empty()) {
        let kb = blk.len();
        let mut lhs = Mat::<f64>::zeros(m, kb);
        for (j, &y) in targets.iter().enumerate() {
            let row = ns.row(y);
            for (i, c) in blk.clone().enumerate() {
                lhs[(j, i)] = (-ns.lambda[c] * tau).exp() * row[c];
            }
        }
        matmul(
            out.as_mut(),
            accum,
            lhs.as_ref(),
            phi.subcols(blk.start, kb).transpose(),
            4.0 * std::f64::consts::PI * tau,
            faer::Par::Seq,
        );
        accum = Accum::Add;
    }
    // faer's kernels leave the upper register state dirty (see crate::vzero).
    crate::vzero::clear();
    out
}

/// Distances (physical units) from the rows `rows` of `shape` to each vertex in
/// `targets`, row-major `rows x targets.len()`, at physical time `t`.
fn distances_to(shape: &Shape, rows: Rows<'_>, targets: &[usize], t: f64, eps_h: f64) -> Vec<f64> {
    let mut lazy = LazyDistances::new(kernels_to(shape, rows, targets, t), t, eps_h);
    let (n, m) = (lazy.rows(), targets.len());
    let mut d = vec![f64::NAN; n * m];
    for x in 0..n {
        for j in 0..m {
            d[x * m + j] = lazy.get(x, j);
        }
    }
    d
}

/// Distances from a kernel table, each converted (a logarithm and a square root) when
/// first asked for: a scan that rejects most of its candidates after a few landmarks
/// needs few of them.
struct LazyDistances {
    /// `targets x rows` normalised kernels.
    h: Mat<f64>,
    /// Row-major `rows x targets`; `UNSET` where not converted yet.
    d: Vec<f64>,
    t: f64,
    eps_h: f64,
}

/// Marks a distance not converted yet (distances are NaN or >= 0).
const UNSET: f64 = -1.0;

impl LazyDistances {
    fn new(h: Mat<f64>, t: f64, eps_h: f64) -> Self {
        let d = vec![UNSET; h.nrows() * h.ncols()];
        Self { h, d, t, eps_h }
    }

    fn rows(&self) -> usize {
        self.h.ncols()
    }

    /// Distance from row `x` to target `j`.
    #[inline]
    fn get(&mut self, x: usize, j: usize) -> f64 {
        let i = x * self.h.nrows() + j;
        let d = self.d[i];
        if d != UNSET {
            return d;
        }
        let d = varadhan(self.h[(j, x)], self.t, self.eps_h);
        self.d[i] = d;
        d
    }
}

/// Locate each of `queries` (vertices of `src`) on `dst`, given `landmarks` as pairs
/// (`src` vertex, `dst` vertex). One entry per query, `None` where it is not located
/// (see the module docs). Deterministic: ties go to the lower vertex index.
pub fn locate(
    src: &Shape,
    dst: &Shape,
    landmarks: &[(usize, usize)],
    queries: &[usize],
    p: &LocateParams,
) -> Vec<Option<Located>> {
    let q: Vec<Vec<(usize, f64)>> = queries.iter().map(|&v| vec![(v, 1.0)]).collect();
    locate_points(src, dst, landmarks, &q, p)
}

/// [`locate`] for points given as blends of source vertices (weights summing to one,
/// e.g. [`Located::peak`] of an earlier call). A landmark whose source vertex is the
/// query's only vertex is left out for that query: a point is not its own evidence.
pub fn locate_points(
    src: &Shape,
    dst: &Shape,
    landmarks: &[(usize, usize)],
    queries: &[Vec<(usize, f64)>],
    p: &LocateParams,
) -> Vec<Option<Located>> {
    locate_core(src, dst, landmarks, queries, None, p, true)
}

/// [`locate`] with a prior: query `i` is looked for only among the destination's
/// vertices within `near[i].1` (physical length) of the position `near[i].0`. The tracker
/// knows roughly where a point is (where its feature or its track last was), and scanning
/// a few hundred vertices instead of all is what keeps locating cheap per frame.
pub fn locate_near(
    src: &Shape,
    dst: &Shape,
    landmarks: &[(usize, usize)],
    queries: &[usize],
    near: &[([f64; 3], f64)],
    p: &LocateParams,
) -> Vec<Option<Located>> {
    locate_near_with(src, dst, landmarks, queries, near, p, true)
}

/// [`locate_near`] scoring every candidate to the end (no early stop on the votes):
/// the reference the stopping scan must agree with exactly (tests).
#[doc(hidden)]
pub fn locate_near_exhaustive(
    src: &Shape,
    dst: &Shape,
    landmarks: &[(usize, usize)],
    queries: &[usize],
    near: &[([f64; 3], f64)],
    p: &LocateParams,
) -> Vec<Option<Located>> {
    locate_near_with(src, dst, landmarks, queries, near, p, false)
}

fn locate_near_with(
    src: &Shape,
    dst: &Shape,
    landmarks: &[(usize, usize)],
    queries: &[usize],
    near: &[([f64; 3], f64)],
    p: &LocateParams,
    prune: bool,
) -> Vec<Option<Located>> {
    assert_eq!(queries.len(), near.len(), "one prior per query");
    let q: Vec<Vec<(usize, f64)>> = queries.iter().map(|&v| vec![(v, 1.0)]).collect();
    let pos = &dst.mesh.positions;
    // A uniform grid with cells of the largest radius: a query's candidates lie in the
    // 27 cells around its prior.
    let cell = near.iter().map(|x| x.1).fold(0.0, f64::max);
    if !(cell.is_finite() && cell > 0.0) {
        return vec![None; queries.len()];
    }
    let key = |x: &[f64; 3]| {
        [
            (x[0] / cell).floor() as i64,
            (x[1] / cell).floor() as i64,
            (x[2] / cell).floor() as i64,
        ]
    };
    let mut grid: std::collections::HashMap<[i64; 3], Vec<usize>> =
        std::collections::HashMap::new();
    for (v, x) in pos.iter().enumerate() {
        grid.entry(key(x)).or_default().push(v);
    }
    let mut seeds: Vec<Option<usize>> = Vec::with_capacity(near.len());
    let candidates: Vec<Vec<usize>> = near
        .iter()
        .map(|(c, r)| {
            let k = key(c);
            let mut out = Vec::new();
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(vs) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                            out.extend(
                                vs.iter()
                                    .copied()
                                    .filter(|&v| crate::mesh::dist(pos[v], *c) <= *r),
                            );
                        }
                    }
                }
            }
            out.sort_unstable();
            seeds.push(
                out.iter()
                    .map(|&v| (crate::mesh::dist(pos[v], *c), v))
                    .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                    .map(|x| x.1),
            );
            out
        })
        .collect();
    let c = Candidates {
        lists: &candidates,
        seeds: &seeds,
    };
    locate_core(src, dst, landmarks, &q, Some(c), p, prune)
}

/// The score [`locate`] gives query `queries[i]` at the destination vertex `at[i]`
/// (share of the landmarks seen from both that agree there; `None` with too few seen):
/// how well a given correspondence agrees with the landmarks.
pub fn score_at(
    src: &Shape,
    dst: &Shape,
    landmarks: &[(usize, usize)],
    queries: &[usize],
    at: &[usize],
    p: &LocateParams,
) -> Vec<Option<f64>> {
    assert_eq!(queries.len(), at.len(), "one vertex per query");
    let q: Vec<Vec<(usize, f64)>> = queries.iter().map(|&v| vec![(v, 1.0)]).collect();
    let lists: Vec<Vec<usize>> = at.iter().map(|&v| vec![v]).collect();
    let seeds: Vec<Option<usize>> = at.iter().map(|&v| Some(v)).collect();
    let c = Candidates {
        lists: &lists,
        seeds: &seeds,
    };
    let p = LocateParams {
        min_fraction: 0.0,
        max_spread: 0.0,
        ..p.clone()
    };
    locate_core(src, dst, landmarks, &q, Some(c), &p, false)
        .into_iter()
        .map(|l| l.map(|l| l.score))
        .collect()
}

/// Candidate vertices of a scan with a prior: per query, the destination vertices to
/// consider (ascending) and the one nearest to the prior's centre, whose votes bound the
/// scan from the start (see [`locate_core`]).
struct Candidates<'a> {
    lists: &'a [Vec<usize>],
    seeds: &'a [Option<usize>],
}

fn locate_core(
    src: &Shape,
    dst: &Shape,
    landmarks: &[(usize, usize)],
    queries: &[Vec<(usize, f64)>],
    candidates: Option<Candidates<'_>>,
    p: &LocateParams,
    prune: bool,
) -> Vec<Option<Located>> {
    let mut out = vec![None; queries.len()];
    let nl = landmarks.len();
    if nl < p.min_anchors.max(1) || queries.is_empty() {
        return out;
    }
    let t = p.tau * src.spectral.area;
    let t_dst = t * p.time_ratio;
    let src_l: Vec<usize> = landmarks.iter().map(|l| l.0).collect();
    let dst_l: Vec<usize> = landmarks.iter().map(|l| l.1).collect();
    let d_src = distances_to(src, Rows::Blends(queries), &src_l, t, p.eps_h);
    // Destination rows: every vertex, or only the candidates (and the landmarks); their
    // distances converted as the scan asks for them.
    let n = dst.spectral.vertex_count();
    let (mut d_dst, row_of) = match &candidates {
        None => (
            LazyDistances::new(kernels_to(dst, Rows::All, &dst_l, t_dst), t_dst, p.eps_h),
            (0..n).collect::<Vec<usize>>(),
        ),
        Some(c) => {
            let mut row_of = vec![usize::MAX; n];
            let mut rows: Vec<usize> = Vec::new();
            for &v in c.lists.iter().flatten().chain(&dst_l) {
                if row_of[v] == usize::MAX {
                    row_of[v] = rows.len();
                    rows.push(v);
                }
            }
            (
                LazyDistances::new(
                    kernels_to(dst, Rows::Vertices(&rows), &dst_l, t_dst),
                    t_dst,
                    p.eps_h,
                ),
                row_of,
            )
        }
    };
    let all: Vec<usize> = if candidates.is_none() {
        (0..n).collect()
    } else {
        Vec::new()
    };
    // Length ratio dst / src from the landmarks' own distances (1 for frames of one
    // capture; absorbs a scale change and a time shift between scans otherwise).
    let d_ll = distances_to(src, Rows::Vertices(&src_l), &src_l, t, p.eps_h);
    let mut ratios = Vec::new();
    for x in 0..nl {
        for y in x + 1..nl {
            let (ds, dd) = (d_ll[x * nl + y], d_dst.get(row_of[dst_l[x]], y));
            if ds.is_finite() && dd.is_finite() && ds > 0.0 && dd > 0.0 {
                ratios.push(dd / ds);
            }
        }
    }
    ratios.sort_by(|a, b| a.total_cmp(b));
    let r = ratios.get(ratios.len() / 2).copied().unwrap_or(1.0);
    let sigma = p.sigma * dst.spectral.area.sqrt();
    let inv2s2 = 1.0 / (2.0 * sigma * sigma);
    let reject = 3.0 * sigma;
    let mut order: Vec<usize> = Vec::with_capacity(nl);
    let mut votes_of: Vec<(usize, f64)> = Vec::new();
    let mut dq: Vec<f64> = vec![f64::NAN; nl];
    let mut wl: Vec<f64> = vec![1.0; nl];
    let mut rest: Vec<f64> = Vec::with_capacity(nl + 1);
    let locality = p.locality * src.spectral.area.sqrt() * r;
    for (qi, query) in queries.iter().enumerate() {
        for l in 0..nl {
            dq[l] = r * d_src[qi * nl + l];
        }
        if let [(v, _)] = query.as_slice() {
            for l in 0..nl {
                if src_l[l] == *v {
                    dq[l] = f64::NAN;
                }
            }
        }
        order.clear();
        order.extend((0..nl).filter(|&l| dq[l].is_finite()));
        if order.len() < p.min_anchors {
            continue;
        }
        order.sort_by(|&x, &y| dq[x].total_cmp(&dq[y]).then(x.cmp(&y)));
        let gate = &order[..p.gate.min(order.len())];
        // Nearer landmarks weigh more: a deformation that is not quite isometric changes
        // long distances by more than short ones.
        for l in 0..nl {
            wl[l] = if p.locality > 0.0 && dq[l].is_finite() {
                let x = dq[l] / locality;
                (-0.5 * x * x).exp()
            } else {
                1.0
            };
        }
        // rest[i]: the most the landmarks order[i..] can still add to a vertex's votes
        // (each vote is at most its weight).
        rest.clear();
        rest.resize(order.len() + 1, 0.0);
        for i in (0..order.len()).rev() {
            rest[i] = rest[i + 1] + wl[order[i]];
        }
        // Votes, weight and landmarks seen of vertex `v`, `None` where the gate rejects
        // it, fewer than `min_anchors` landmarks see it, or its votes cannot exceed
        // `bound`: checked before each landmark, so a vertex far from the point stops
        // after a few. A vertex that is not stopped sums its votes in the same order as
        // an exhaustive scan, to the same bits.
        let mut score = |v: usize, bound: f64| -> Option<(f64, f64, usize)> {
            let row = row_of[v];
            for &l in gate {
                let d = d_dst.get(row, l);
                if !d.is_finite() || (d - dq[l]).abs() > reject {
                    return None;
                }
            }
            let mut votes = 0.0;
            let mut weight = 0.0;
            let mut seen = 0usize;
            for (i, &l) in order.iter().enumerate() {
                // The margin covers the rounding of the sums (relative 1e-16 per term).
                if (votes + rest[i]) * (1.0 + 1e-9) < bound {
                    return None;
                }
                let d = d_dst.get(row, l);
                if d.is_finite() {
                    let e = d - dq[l];
                    votes += wl[l] * (-e * e * inv2s2).exp();
                    weight += wl[l];
                    seen += 1;
                }
            }
            (seen >= p.min_anchors).then_some((votes, weight, seen))
        };
        // A vertex whose votes stay below PEAK of the best is neither the best nor in the
        // peak, so the scan may stop it as soon as it cannot reach PEAK times the best
        // votes seen so far. The vertex nearest to the prior starts that bound (the point
        // is usually near where it was); it is scored again in its place below.
        let mut best_votes = 0.0f64;
        let mut at_prior = None;
        if let Some(v) = candidates.as_ref().and_then(|c| c.seeds[qi]) {
            if let Some((votes, weight, _)) = score(v, 0.0) {
                at_prior = Some((votes / weight).clamp(0.0, 1.0));
                if prune {
                    best_votes = votes;
                }
            }
        }
        let mut best: Option<(f64, usize, usize, f64)> = None;
        votes_of.clear();
        let scan = candidates
            .as_ref()
            .map_or(all.as_slice(), |c| c.lists[qi].as_slice());
        for &v in scan {
            let bound = if prune { PEAK * best_votes } else { 0.0 };
            let Some((votes, weight, seen)) = score(v, bound) else {
                continue;
            };
            votes_of.push((v, votes));
            if best.is_none_or(|(b, _, _, _)| votes > b) {
                best = Some((votes, v, seen, weight));
            }
            best_votes = best_votes.max(votes);
        }
        if let Some((votes, v, seen, weight)) = best {
            let share = votes / weight;
            if share >= p.min_fraction {
                let floor = PEAK * votes;
                let mut peak: Vec<(usize, f64)> = votes_of
                    .iter()
                    .filter(|x| x.1 > floor)
                    .map(|&(u, x)| (u, x - floor))
                    .collect();
                let total: f64 = peak.iter().map(|x| x.1).sum();
                for x in &mut peak {
                    x.1 /= total;
                }
                // A peak spread over separate places (two fingertips the landmarks
                // cannot tell apart at this diffusion time) is no location.
                let at = dst.mesh.positions[v];
                let spread = peak
                    .iter()
                    .map(|&(u, _)| crate::mesh::dist(dst.mesh.positions[u], at))
                    .fold(0.0, f64::max)
                    / dst.spectral.area.sqrt();
                if p.max_spread > 0.0 && spread > p.max_spread {
                    continue;
                }
                out[qi] = Some(Located {
                    vertex: v,
                    score: share.clamp(0.0, 1.0),
                    seen,
                    peak,
                    at_prior,
                });
            }
        }
    }
    out
}
