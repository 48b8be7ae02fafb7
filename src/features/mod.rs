//! Heat kernel signature (HKS) and multi-scale feature points.
//!
//! # Normalisation (why results do not depend on scale or resolution)
//!
//! Everything here is expressed in units of the scan's own surface area `A`:
//! eigenvalues become `lambda~ = lambda * A`, M-orthonormal eigenvectors become
//! `phi~ = phi * sqrt(A)` (so `sum_x M_x phi~(x)^2 = A`, i.e. unit mean square), and
//! time is given as `tau = t / A`. The HKS is reported in its Weyl-normalised form
//!
//! ```text
//! hks(x, tau) = 4 pi tau * sum_l exp(-lambda~_l tau) phi~_l(x)^2      (= 4 pi t h_t(x, x))
//! ```
//!
//! which tends to 1 for small `tau` on any smooth surface, is dimensionless, and is
//! exactly invariant under a uniform scale change of the scan (cotangent weights are
//! scale-free, the mass matrix scales with `s^2`, so `lambda A` and `phi sqrt(A)` are
//! unchanged). Resolution enters only through the discretisation error of the operator.
//! A partial scan has a smaller `A` than the full body; for the HKS this amounts to a
//! shift of `ln(A1/A2)` in log-time, which the log-spaced descriptor tolerates (and the
//! matcher measures descriptor distances in log-HKS space).
//!
//! # Features
//!
//! Local maxima of `hks(., tau_i)` at every time `tau_i` over a geodesic ball of radius
//! `radius * sqrt(tau_i)` (in units of `sqrt(A)`, at least the 2-ring), with strength
//! `ln(hks(x) / mean_ball(hks))` (how much the point stands out at its own scale). The
//! scales are merged greedily by strength with a minimum geodesic separation, which
//! shrinks on a shape where too few would survive it (`min_features`; not in the
//! tracker, whose frames keep one spacing).
//!
//! On partial scans the Neumann boundary reflects heat, so the HKS near the scan
//! boundary is inflated: at distance `d` from the boundary the distortion decays roughly
//! like `exp(-d^2 / (4 t))` (the real-data test `hks_boundary_distortion` measures it).
//! Features whose distance to the boundary is below `boundary_margin * sqrt(t)` at their
//! detection scale are therefore rejected.
//!
//! ```
//! use hkt_track::features::{log_times, Graph};
//! use hkt_track::mesh::shapes;
//! let taus = log_times(0.01, 0.1, 3);
//! assert!((taus[1] - 0.01f64.sqrt() * 0.1f64.sqrt()).abs() < 1e-12);
//! let g = Graph::new(&shapes::icosphere(1));
//! assert_eq!(g.vertex_count(), 42);
//! ```

pub mod boundary;

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::mesh::{dist, Mesh};
use crate::spectrum::Spectrum;

/// Parameters of HKS and feature detection (all lengths in units of `sqrt(area)`, all
/// times in units of `area`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FeatureParams {
    /// Number of log-spaced HKS times.
    pub times: usize,
    /// Smallest HKS time `t / A`.
    pub tau_min: f64,
    /// Largest HKS time `t / A`.
    pub tau_max: f64,
    /// Local-maximum radius at time `tau` is `radius * sqrt(tau)` (units of `sqrt(A)`).
    pub radius: f64,
    /// Minimum geodesic distance between two features (units of `sqrt(A)`).
    pub min_separation: f64,
    /// Reject features closer than `boundary_margin * sqrt(tau)` to the scan boundary.
    pub boundary_margin: f64,
    /// Minimum strength `ln(hks / mean_ball hks)` of a feature.
    pub min_strength: f64,
    /// At most this many features (strongest first).
    pub max_features: usize,
    /// When fewer than this many features survive `min_separation`, the separation
    /// shrinks (steps of 0.8x) towards `min_separation_floor` until this many do: a
    /// small or coarse shape (the CGAL elephant's capture kept 44) then still offers
    /// enough features to match, while shapes with plenty keep their spacing. 0 = off.
    ///
    /// Unset (`None`): [`PAIR_MIN_FEATURES`] when two scans are matched (`match`,
    /// `eval`, the virtual scans), 0 in the tracker (`daemon::processor::HktProcessor`). In a
    /// sequence the frames' counts hover around 50, so the spacing would change from
    /// frame to frame as a count crosses it, and the features with it: on four
    /// simulated dances at two matcher seeds the floor cost the tracker 1.2 points of
    /// mean accuracy (SE 0.4) and 2.4 of drift (SE 0.7).
    pub min_features: Option<usize>,
    /// The smallest separation [`FeatureParams::min_features`] may shrink to (units of
    /// `sqrt(A)`).
    pub min_separation_floor: f64,
    /// HKS times added on each side of `[tau_min, tau_max]` (same log spacing), so the
    /// matcher can compare descriptors of scans whose areas differ (a partial scan and a
    /// full one) under a log-time shift of up to this many steps.
    pub shift_steps: usize,
    /// Local maxima are searched among the vertices whose HKS is trusted at each time
    /// only (farther than `boundary_margin * sqrt(tau)` from the boundary), instead of
    /// among all vertices. Off: inflated values right at the boundary block every point
    /// near it, so a single-view capture (one long ragged silhouette) keeps ~12
    /// features. On: ~60 features on such captures, but some of them sit on the edge of
    /// the trusted region, where the boundary's HKS gradient alone makes a maximum, which
    /// costs precision on clean half-cut scans (hence opt-in).
    ///
    /// Capture profile, measured on a 12-frame simulated dance (`hkt-track simulate
    /// --fast`, then `run` + `score`): `[match.features] trusted_maxima = true,
    /// boundary_margin = 2.0` with `[match] min_support = 0.2, candidates = 12,
    /// max_candidates = 16` gives 57 features per frame, 40 correct, mean accuracy 69.9 %
    /// and 100 % of reference matches within radius, against 13 features, 8 correct and
    /// 63.7 % with the defaults.
    pub trusted_maxima: bool,
    /// `boundary_margin` used instead when the heat kernels are boundary-corrected (a
    /// mixed Neumann/Dirichlet spectrum, [`boundary`]): the corrected HKS is within ~10 %
    /// of the complete surface's from about half a diffusion length off the boundary.
    pub mixed_boundary_margin: f64,
    /// Dirichlet eigenpairs computed for open scans to correct the heat kernels at the
    /// boundary ([`boundary`]); 0 = no correction (Neumann only, one eigensolve per scan).
    pub dirichlet_pairs: usize,
}

impl Default for FeatureParams {
    fn default() -> Self {
        Self {
            times: 12,
            tau_min: 0.002,
            tau_max: 0.05,
            radius: 0.7,
            min_separation: 0.025,
            boundary_margin: 1.5,
            min_strength: 0.002,
            max_features: 160,
            min_features: None,
            min_separation_floor: 0.015,
            shift_steps: 3,
            trusted_maxima: false,
            mixed_boundary_margin: 0.6,
            dirichlet_pairs: 100,
        }
    }
}

/// [`FeatureParams::min_features`] when unset, outside the tracker.
pub const PAIR_MIN_FEATURES: usize = 50;

impl FeatureParams {
    /// Spell out the floor a pairwise match uses when none is set
    /// ([`PAIR_MIN_FEATURES`]), so that reports show it rather than `null`.
    pub fn set_pair_floor(&mut self) {
        self.min_features.get_or_insert(PAIR_MIN_FEATURES);
    }
}

/// `n` log-spaced values from `lo` to `hi` inclusive.
pub fn log_times(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![(lo * hi).sqrt()];
    }
    let (a, b) = (lo.ln(), hi.ln());
    (0..n)
        .map(|i| (a + (b - a) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// Area-normalised spectrum: `lambda~ = lambda A`, rows `phi~(x) = phi(x) sqrt(A)`.
#[derive(Clone, Debug)]
pub struct NormalSpectrum {
    /// Surface area `A` the spectrum is normalised by.
    pub area: f64,
    /// `lambda_l * A`, ascending.
    pub lambda: Vec<f64>,
    /// Number of eigenpairs `k`.
    pub k: usize,
    /// Row-major `n x k`: `phi~_l(x)` at `[x * k + l]`.
    pub phi: Vec<f64>,
    /// Columns `0..neumann_k` are the (Neumann) eigenpairs of the mesh; a mixed spectrum
    /// ([`boundary`]) appends its Dirichlet pairs after them. `== k` otherwise.
    pub neumann_k: usize,
}

impl NormalSpectrum {
    /// Normalise `spectrum` by the area of `mesh` (clamps tiny negative eigenvalues to 0).
    pub fn new(mesh: &Mesh, spectrum: &Spectrum) -> Self {
        Self::side_by_side(mesh, &[spectrum], None)
    }

    /// Several spectra of one mesh side by side: rows `[phi_1(x), phi_2(x), ...] sqrt(A)`,
    /// each times `post` when given, eigenvalues `lambda A` in the same order; `neumann_k`
    /// is the first part's count. See [`boundary`] for the mixed Neumann/Dirichlet one.
    pub(crate) fn side_by_side(mesh: &Mesh, parts: &[&Spectrum], post: Option<f64>) -> Self {
        let area = mesh.total_area();
        let parts: Vec<(&Spectrum, usize)> = parts.iter().map(|&p| (p, pairs_of(p))).collect();
        let phi = scaled_rows(&parts, area.sqrt(), post);
        let lambda: Vec<f64> = parts
            .iter()
            .flat_map(|&(p, k)| normal_eigenvalues(p, k, area))
            .collect();
        Self {
            area,
            k: lambda.len(),
            lambda,
            phi,
            neumann_k: parts.first().map_or(0, |p| p.1),
        }
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.phi.len().checked_div(self.k).unwrap_or(0)
    }

    /// Row `phi~(x)` (length k).
    #[inline]
    pub fn row(&self, x: usize) -> &[f64] {
        &self.phi[x * self.k..(x + 1) * self.k]
    }

    /// Normalised heat kernel `4 pi tau h(x, y)` at time `tau`, given the weights
    /// `w_l = exp(-lambda~_l tau)` from [`Self::weights`] (so the caller reuses them).
    #[inline]
    pub fn kernel(&self, w: &[f64], tau: f64, x: &[f64], y: &[f64]) -> f64 {
        let mut s = 0.0;
        for l in 0..w.len() {
            s += w[l] * x[l] * y[l];
        }
        4.0 * std::f64::consts::PI * tau * s
    }

    /// `exp(-lambda~_l tau)` for all l.
    pub fn weights(&self, tau: f64) -> Vec<f64> {
        self.lambda.iter().map(|&l| (-l * tau).exp()).collect()
    }

    /// Relative truncation of the heat kernel at time `tau`: `exp(-lambda~_k tau)`, the
    /// weight of the first eigenpair left out (small means the k pairs resolve `tau`).
    pub fn truncation(&self, tau: f64) -> f64 {
        // The last pair of each part (Neumann, then Dirichlet if mixed).
        let ends = [
            self.neumann_k.min(self.k).checked_sub(1),
            self.k.checked_sub(1),
        ];
        ends.iter()
            .flatten()
            .map(|&i| (-self.lambda[i] * tau).exp())
            .fold(if self.k == 0 { 1.0 } else { 0.0 }, f64::max)
    }
}

/// Eigenpairs of `spectrum` that have both a vector and a value.
fn pairs_of(spectrum: &Spectrum) -> usize {
    spectrum
        .eigenvectors
        .ncols()
        .min(spectrum.eigenvalues.len())
}

/// `lambda_l A` of the first `k` pairs, tiny negative ones clamped to 0.
fn normal_eigenvalues(spectrum: &Spectrum, k: usize, area: f64) -> Vec<f64> {
    spectrum.eigenvalues[..k]
        .iter()
        .map(|&l| (l * area).max(0.0))
        .collect()
}

/// The first `k` eigenvectors of each part side by side as rows, `(phi_l(x) s) post`:
/// row-major `n x (sum of k)`, `n` the first part's row count. Written in one pass,
/// tile by tile (64 rows x 64 columns keep reads and writes in cache), in parallel over
/// row tiles. The buffer is fresh memory, so the first write of each 4 KiB page faults;
/// building each part and then copying them side by side took 25-32 ms at n = 9.6k,
/// k = 100 + 200 (three buffers faulted in on one thread), against the 8-9 ms of the
/// HKS itself.
fn scaled_rows(parts: &[(&Spectrum, usize)], s: f64, post: Option<f64>) -> Vec<f64> {
    use rayon::prelude::*;
    const T: usize = 64;
    let n = parts.first().map_or(0, |p| p.0.eigenvectors.nrows());
    let kt: usize = parts.iter().map(|p| p.1).sum();
    let mut phi = vec![0.0; n * kt];
    if kt == 0 {
        return phi;
    }
    let cols: Vec<Vec<Option<&[f64]>>> = parts
        .iter()
        .map(|&(p, k)| {
            (0..k)
                .map(|l| {
                    p.eigenvectors
                        .col(l)
                        .try_as_col_major()
                        .map(|c| c.as_slice())
                })
                .collect()
        })
        .collect();
    phi.par_chunks_mut(T * kt)
        .enumerate()
        .for_each(|(tile_index, tile)| {
            // A rayon worker may come dirty from faer (see crate::vzero).
            crate::vzero::clear();
            let x0 = tile_index * T;
            let rows = tile.len() / kt;
            let mut offset = 0;
            for (&(p, k), part_cols) in parts.iter().zip(&cols) {
                for l0 in (0..k).step_by(T) {
                    for (l, col) in part_cols.iter().enumerate().take((l0 + T).min(k)).skip(l0) {
                        for r in 0..rows {
                            let x = x0 + r;
                            let v = match col {
                                Some(c) => c[x],
                                None => p.eigenvectors[(x, l)],
                            } * s;
                            tile[r * kt + offset + l] = post.map_or(v, |h| v * h);
                        }
                    }
                }
                offset += k;
            }
        });
    phi
}

/// HKS of every vertex at the times `taus`: row-major `n x taus.len()`.
pub fn hks(ns: &NormalSpectrum, taus: &[f64]) -> Vec<f64> {
    let n = ns.vertex_count();
    let nt = taus.len();
    use rayon::prelude::*;
    let k = ns.k;
    // w[i * k + l] = 4 pi tau_i exp(-lambda~_l tau_i): one dot product per (vertex, time).
    let four_pi = 4.0 * std::f64::consts::PI;
    let w: Vec<f64> = taus
        .iter()
        .flat_map(|&t| ns.lambda.iter().map(move |&l| four_pi * t * (-l * t).exp()))
        .collect();
    let mut out = vec![0.0; n * nt];
    if nt == 0 || k == 0 {
        return out;
    }
    out.par_chunks_mut(nt)
        .zip(ns.phi.par_chunks(k))
        .with_min_len(256)
        .for_each_init(
            || {
                // A rayon worker may come dirty from faer (see crate::vzero).
                crate::vzero::clear();
                vec![0.0; k]
            },
            |sq, (o, row)| {
                for l in 0..k {
                    sq[l] = row[l] * row[l];
                }
                for (i, oi) in o.iter_mut().enumerate() {
                    *oi = dot4(&w[i * k..(i + 1) * k], sq);
                }
            },
        );
    out
}

/// Dot product with four independent accumulators (lets the compiler vectorise; a plain
/// `sum()` is a serial dependency chain).
#[inline]
pub fn dot4(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Vertex adjacency with edge lengths (CSR), the graph for Dijkstra distances.
#[derive(Clone, Debug)]
pub struct Graph {
    offsets: Vec<usize>,
    targets: Vec<u32>,
    lengths: Vec<f64>,
}

impl Graph {
    /// Edges of `mesh` (each undirected edge once per direction).
    pub fn new(mesh: &Mesh) -> Self {
        let n = mesh.vertex_count();
        let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(mesh.face_count() * 6);
        for f in &mesh.faces {
            for e in 0..3 {
                let (a, b) = (f[e], f[(e + 1) % 3]);
                if a != b && (a as usize) < n && (b as usize) < n {
                    pairs.push((a, b));
                    pairs.push((b, a));
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let mut offsets = vec![0usize; n + 1];
        for &(a, _) in &pairs {
            offsets[a as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let targets: Vec<u32> = pairs.iter().map(|p| p.1).collect();
        let lengths = pairs
            .iter()
            .map(|&(a, b)| dist(mesh.positions[a as usize], mesh.positions[b as usize]))
            .collect();
        Self {
            offsets,
            targets,
            lengths,
        }
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Neighbours of `v` with edge lengths.
    #[inline]
    pub fn neighbors(&self, v: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.offsets[v]..self.offsets[v + 1];
        self.targets[r.clone()]
            .iter()
            .zip(&self.lengths[r])
            .map(|(&t, &l)| (t as usize, l))
    }
}

#[derive(Clone, Copy, PartialEq)]
struct HeapItem(f64, usize);
impl Eq for HeapItem {}
impl PartialOrd for HeapItem {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for HeapItem {
    // Min-heap on distance.
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

/// Reusable Dijkstra state: bounded searches touch only what they reach and reset only
/// that, so many small balls on a big mesh cost nothing per vertex of the mesh.
#[derive(Clone, Debug)]
pub struct Dijkstra {
    dist: Vec<f64>,
    touched: Vec<usize>,
    heap: BinaryHeap<HeapItem>,
}

impl std::fmt::Debug for HeapItem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}, {})", self.0, self.1)
    }
}

impl Dijkstra {
    /// State for graphs of `n` vertices.
    pub fn new(n: usize) -> Self {
        Self {
            dist: vec![f64::INFINITY; n],
            touched: Vec::new(),
            heap: BinaryHeap::new(),
        }
    }

    /// Distances from `sources` up to `radius`; calls `visit(v, d)` for every settled
    /// vertex in order of distance. Returning `false` from `visit` stops the search.
    pub fn run(
        &mut self,
        g: &Graph,
        sources: &[usize],
        radius: f64,
        mut visit: impl FnMut(usize, f64) -> bool,
    ) {
        for &v in &self.touched {
            self.dist[v] = f64::INFINITY;
        }
        self.touched.clear();
        self.heap.clear();
        for &s in sources {
            if self.dist[s] > 0.0 {
                self.dist[s] = 0.0;
                self.touched.push(s);
                self.heap.push(HeapItem(0.0, s));
            }
        }
        while let Some(HeapItem(d, v)) = self.heap.pop() {
            if d > self.dist[v] {
                continue;
            }
            if !visit(v, d) {
                return;
            }
            for (u, l) in g.neighbors(v) {
                let nd = d + l;
                if nd <= radius && nd < self.dist[u] {
                    if self.dist[u].is_infinite() {
                        self.touched.push(u);
                    }
                    self.dist[u] = nd;
                    self.heap.push(HeapItem(nd, u));
                }
            }
        }
    }

    /// Distance of `v` found by the last run (infinite if not reached).
    pub fn distance(&self, v: usize) -> f64 {
        self.dist[v]
    }
}

/// Vertices on an edge used by exactly one face (the scan boundary), ascending; the list
/// form of [`crate::mesh::topology::boundary_vertices`].
pub fn boundary_vertices(mesh: &Mesh) -> Vec<usize> {
    let on = crate::mesh::topology::boundary_vertices(mesh);
    (0..on.len()).filter(|&v| on[v]).collect()
}

/// Boundary loops (connected sets of boundary edges) as `(vertices, perimeter)`.
pub fn boundary_loops(mesh: &Mesh) -> Vec<(Vec<usize>, f64)> {
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(mesh.face_count() * 3);
    for f in &mesh.faces {
        for e in 0..3 {
            let (a, b) = (f[e], f[(e + 1) % 3]);
            edges.push((a.min(b), a.max(b)));
        }
    }
    edges.sort_unstable();
    let mut bedges = Vec::new();
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j] == edges[i] {
            j += 1;
        }
        if j - i == 1 {
            bedges.push(edges[i]);
        }
        i = j;
    }
    let n = mesh.vertex_count();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for &(a, b) in &bedges {
        let (ra, rb) = (find(&mut parent, a as usize), find(&mut parent, b as usize));
        if ra != rb {
            parent[rb] = ra;
        }
    }
    let mut by_root: std::collections::BTreeMap<usize, (Vec<usize>, f64)> = Default::default();
    for &(a, b) in &bedges {
        let r = find(&mut parent, a as usize);
        let e = by_root.entry(r).or_default();
        e.1 += dist(mesh.positions[a as usize], mesh.positions[b as usize]);
        e.0.push(a as usize);
        e.0.push(b as usize);
    }
    by_root
        .into_values()
        .map(|(mut v, l)| {
            v.sort_unstable();
            v.dedup();
            (v, l)
        })
        .collect()
}

/// Geodesic (graph) distance of every vertex to the boundary loops whose perimeter is at
/// least `min_perimeter` (mesh units); infinite where there are none. Small holes (a few
/// missing faces) barely disturb the heat kernel at the scales used for features, so
/// they need not push features away (`hks_boundary_distortion` in the real-data suite).
pub fn boundary_distance_min_loop(mesh: &Mesh, g: &Graph, min_perimeter: f64) -> Vec<f64> {
    let b: Vec<usize> = boundary_loops(mesh)
        .into_iter()
        .filter(|l| l.1 >= min_perimeter)
        .flat_map(|l| l.0)
        .collect();
    distance_from(mesh, g, &b)
}

fn distance_from(mesh: &Mesh, g: &Graph, b: &[usize]) -> Vec<f64> {
    let mut out = vec![f64::INFINITY; mesh.vertex_count()];
    if b.is_empty() {
        return out;
    }
    let mut dj = Dijkstra::new(mesh.vertex_count());
    dj.run(g, b, f64::INFINITY, |v, d| {
        out[v] = d;
        true
    });
    out
}

/// Geodesic (graph) distance of every vertex to the boundary; infinite on closed meshes.
pub fn boundary_distance(mesh: &Mesh, g: &Graph) -> Vec<f64> {
    let b = boundary_vertices(mesh);
    let mut out = vec![f64::INFINITY; mesh.vertex_count()];
    if b.is_empty() {
        return out;
    }
    let mut dj = Dijkstra::new(mesh.vertex_count());
    dj.run(g, &b, f64::INFINITY, |v, d| {
        out[v] = d;
        true
    });
    out
}

/// One detected feature.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Feature {
    /// Vertex (internal index).
    pub vertex: usize,
    /// Index of the HKS time at which it was detected.
    pub scale: usize,
    /// `ln(hks / mean over its ball)` at that time: how much it stands out.
    pub strength: f64,
}

/// The extended HKS times of `p` (see [`FeatureParams::shift_steps`]) and the range of
/// the core times `[tau_min, tau_max]` within them.
pub fn extended_times(p: &FeatureParams) -> (Vec<f64>, std::ops::Range<usize>) {
    let e = p.shift_steps;
    if p.times < 2 {
        return (log_times(p.tau_min, p.tau_max, 1), 0..1);
    }
    let step = (p.tau_max / p.tau_min).ln() / (p.times - 1) as f64;
    let lo = p.tau_min * (-(e as f64) * step).exp();
    let hi = p.tau_max * ((e as f64) * step).exp();
    (log_times(lo, hi, p.times + 2 * e), e..e + p.times)
}

/// Multi-scale HKS maxima (see the module docs). `hks` is from [`hks`] at `taus`;
/// maxima are searched at the times in `core`. `bdist` from [`boundary_distance`] in
/// the mesh's own units.
#[allow(clippy::needless_range_loop)] // v indexes several per-vertex tables
pub fn detect(
    mesh: &Mesh,
    g: &Graph,
    hks: &[f64],
    taus: &[f64],
    core: std::ops::Range<usize>,
    bdist: &[f64],
    p: &FeatureParams,
) -> Vec<Feature> {
    let n = mesh.vertex_count();
    let nt = taus.len();
    let len_unit = mesh.total_area().sqrt();
    let mut dj = Dijkstra::new(n);
    let mut cands: Vec<Feature> = Vec::new();
    for i in core {
        let tau = taus[i];
        let r = (p.radius * tau.sqrt() * len_unit).max(1e-300);
        let margin = p.boundary_margin * tau.sqrt() * len_unit;
        let val = |v: usize| hks[v * nt + i];
        // Only vertices far enough from the boundary at this scale take part: their HKS
        // is trusted. Comparing against the inflated values right at the boundary would
        // stop every point near a long ragged silhouette from ever being a maximum.
        let only = p.trusted_maxima;
        let trusted = |u: usize| !only || bdist[u] >= margin;
        for v in 0..n {
            if bdist[v] < margin {
                continue;
            }
            let hv = val(v);
            // Cheap 1-ring test first; most vertices fail it.
            if g.neighbors(v).any(|(u, _)| trusted(u) && val(u) >= hv)
                || g.neighbors(v).next().is_none()
            {
                continue;
            }
            let mut is_max = true;
            let mut sum = 0.0;
            let mut cnt = 0usize;
            dj.run(g, &[v], r, |u, _| {
                if !trusted(u) {
                    return true;
                }
                if u != v && val(u) >= hv {
                    is_max = false;
                    return false;
                }
                sum += val(u);
                cnt += 1;
                true
            });
            if !is_max {
                continue;
            }
            // The ball must reach at least the 2-ring: extend with a hop-based check.
            if cnt < 8 {
                let mut ok = true;
                'outer: for (u, _) in g.neighbors(v) {
                    for (w, _) in g.neighbors(u) {
                        if !trusted(w) {
                            continue;
                        }
                        if w != v && val(w) >= hv {
                            ok = false;
                            break 'outer;
                        }
                        sum += val(w);
                        cnt += 1;
                    }
                }
                if !ok || cnt < 4 {
                    continue;
                }
            }
            let mean = sum / cnt as f64;
            let strength = (hv / mean).ln();
            if strength >= p.min_strength {
                cands.push(Feature {
                    vertex: v,
                    scale: i,
                    strength,
                });
            }
        }
    }
    // Merge scales: strongest first, suppress within min_separation (geodesic).
    cands.sort_by(|a, b| {
        b.strength
            .total_cmp(&a.strength)
            .then(a.vertex.cmp(&b.vertex))
            .then(a.scale.cmp(&b.scale))
    });
    let wanted = p
        .min_features
        .unwrap_or(PAIR_MIN_FEATURES)
        .min(p.max_features);
    let floor = p.min_separation_floor.min(p.min_separation);
    let mut sep = p.min_separation;
    let mut blocked = vec![false; n];
    let mut steps = 0;
    loop {
        let out = suppress(
            g,
            &cands,
            sep * len_unit,
            p.max_features,
            &mut dj,
            &mut blocked,
        );
        let next = (sep * 0.8).max(floor);
        // Enough survive, every candidate did (a smaller spacing keeps the same), the
        // spacing is at the floor, or (a floor of 0) 8 steps shrank it to a sixth.
        if out.len() >= wanted || out.len() == cands.len() || next >= sep || steps == 8 {
            return out;
        }
        sep = next;
        steps += 1;
    }
}

/// Greedy suppression: each candidate in turn (strongest first) is kept unless a kept
/// one lies within `sep` (graph geodesic); at most `max` are kept. `blocked` is
/// scratch of the vertex count.
fn suppress(
    g: &Graph,
    cands: &[Feature],
    sep: f64,
    max: usize,
    dj: &mut Dijkstra,
    blocked: &mut [bool],
) -> Vec<Feature> {
    blocked.fill(false);
    let mut out = Vec::new();
    for c in cands {
        if out.len() >= max {
            break;
        }
        if blocked[c.vertex] {
            continue;
        }
        out.push(*c);
        dj.run(g, &[c.vertex], sep, |u, _| {
            blocked[u] = true;
            true
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    /// A spectrum with `k` made-up pairs on `n` vertices (entries that tell rows and
    /// columns apart; one negative eigenvalue to clamp).
    fn made_up(n: usize, k: usize, base: f64) -> Spectrum {
        Spectrum {
            eigenvalues: (0..k)
                .map(|l| if l == 0 { -1e-12 } else { l as f64 })
                .collect(),
            eigenvectors: faer::Mat::from_fn(n, k, |x, l| base + x as f64 + 1e-3 * l as f64),
            mass: vec![1.0; n],
        }
    }

    #[test]
    fn normal_spectra_are_the_scaled_rows_side_by_side() {
        let mesh = shapes::icosphere(2);
        let n = mesh.vertex_count();
        assert!(
            !n.is_multiple_of(64),
            "a partial last tile is what this checks"
        );
        let s = mesh.total_area().sqrt();
        let (a, b) = (made_up(n, 70, 0.0), made_up(n, 3, 1e4));
        let one = NormalSpectrum::new(&mesh, &a);
        assert_eq!((one.k, one.neumann_k, one.vertex_count()), (70, 70, n));
        assert_eq!(one.lambda[0], 0.0);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let mixed = NormalSpectrum::mixed(&mesh, &a, &b);
        assert_eq!(
            (mixed.k, mixed.neumann_k, mixed.vertex_count()),
            (73, 70, n)
        );
        assert_eq!(mixed.lambda[71], 1.0 * mesh.total_area());
        for x in [0, 63, 64, n - 1] {
            for l in 0..70 {
                assert_eq!(one.row(x)[l], a.eigenvectors[(x, l)] * s);
                assert_eq!(mixed.row(x)[l], a.eigenvectors[(x, l)] * s * h);
            }
            for l in 0..3 {
                assert_eq!(mixed.row(x)[70 + l], b.eigenvectors[(x, l)] * s * h);
            }
        }
    }

    #[test]
    fn log_times_endpoints() {
        let t = log_times(0.004, 0.25, 12);
        assert_eq!(t.len(), 12);
        assert!((t[0] - 0.004).abs() < 1e-15 && (t[11] - 0.25).abs() < 1e-12);
        assert!(t.windows(2).all(|w| w[1] > w[0]));
        let p = FeatureParams::default();
        let (ext, core) = extended_times(&p);
        assert_eq!(ext.len(), p.times + 2 * p.shift_steps);
        assert!((ext[core.start] - p.tau_min).abs() < 1e-12);
        assert!((ext[core.end - 1] - p.tau_max).abs() < 1e-12);
        let r: Vec<f64> = ext.windows(2).map(|w| w[1] / w[0]).collect();
        assert!(r.iter().all(|x| (x - r[0]).abs() < 1e-9));
    }

    #[test]
    fn dijkstra_on_grid_is_bounded_and_reusable() {
        let m = shapes::grid(10, 10);
        let g = Graph::new(&m);
        let mut dj = Dijkstra::new(m.vertex_count());
        let mut seen = 0;
        dj.run(&g, &[0], 1e9, |_, _| {
            seen += 1;
            true
        });
        assert_eq!(seen, m.vertex_count());
        let mut seen2 = 0;
        dj.run(&g, &[0], 1e-9, |_, _| {
            seen2 += 1;
            true
        });
        assert_eq!(seen2, 1);
    }

    #[test]
    fn boundary_of_grid_and_sphere() {
        let grid = shapes::grid(5, 5);
        let b = boundary_vertices(&grid);
        assert!(!b.is_empty() && b.len() < grid.vertex_count());
        assert!(boundary_vertices(&shapes::icosphere(2)).is_empty());
        let g = Graph::new(&grid);
        let d = boundary_distance(&grid, &g);
        assert!(d.iter().all(|x| x.is_finite()));
        assert!(d.iter().any(|&x| x > 0.0));
    }

    #[test]
    fn trusted_maxima_finds_a_bump_next_to_an_inflated_boundary() {
        // A 40 x 40 grid whose "HKS" rises steeply towards the boundary (like the
        // Neumann inflation) and has one interior bump, 6 cells from the edge.
        let m = shapes::grid(40, 40);
        let g = Graph::new(&m);
        let bd = boundary_distance(&m, &g);
        let bump = [6.0, 20.0, 0.0];
        let hks: Vec<f64> = (0..m.vertex_count())
            .map(|v| {
                let d2 = crate::mesh::dist(m.positions[v], bump).powi(2);
                1.0 + 2.0 * (-bd[v] / 2.0).exp() + 0.3 * (-d2 / 4.0).exp()
            })
            .collect();
        // One time: sqrt(A) = 40 cells, so the margin is 4 cells and the ball 3 cells.
        let len = m.total_area().sqrt();
        let tau = (4.0 / (2.0 * len)).powi(2);
        let base = FeatureParams {
            boundary_margin: 2.0,
            radius: 1.5,
            ..FeatureParams::default()
        };
        let at_bump = |f: &[Feature]| {
            f.iter()
                .any(|x| crate::mesh::dist(m.positions[x.vertex], bump) <= 1.5)
        };
        let off = detect(&m, &g, &hks, &[tau], 0..1, &bd, &base);
        let on_p = FeatureParams {
            trusted_maxima: true,
            ..base.clone()
        };
        let on = detect(&m, &g, &hks, &[tau], 0..1, &bd, &on_p);
        // Off: the inflated values within the ball block the bump. On: it is found,
        // and every feature respects the margin.
        assert!(!at_bump(&off), "{off:?}");
        assert!(at_bump(&on), "{on:?}");
        let margin = 2.0 * tau.sqrt() * len;
        assert!(on.iter().all(|f| bd[f.vertex] >= margin));
    }

    #[test]
    fn separation_shrinks_only_when_too_few_features_survive() {
        // 49 bumps 5 cells apart on a grid of 40 x 40 cells (sqrt(A) = 40 cells): a
        // separation of 0.2 sqrt(A) (8 cells) keeps a fraction of them.
        let m = shapes::grid(40, 40);
        let g = Graph::new(&m);
        let bd = boundary_distance(&m, &g);
        let bumps: Vec<[f64; 3]> = (1..8)
            .flat_map(|i| (1..8).map(move |j| [5.0 * i as f64, 5.0 * j as f64, 0.0]))
            .collect();
        let hks: Vec<f64> = (0..m.vertex_count())
            .map(|v| {
                let p = m.positions[v];
                1.0 + bumps
                    .iter()
                    .enumerate()
                    .map(|(k, b)| (0.5 + 0.01 * k as f64) * (-dist(p, *b).powi(2)).exp())
                    .sum::<f64>()
            })
            .collect();
        let len = m.total_area().sqrt();
        let tau = (2.0 / len).powi(2); // a ball of 2 cells
        let fixed = FeatureParams {
            radius: 1.0,
            min_separation: 0.2,
            min_separation_floor: 0.1,
            min_features: Some(0),
            ..FeatureParams::default()
        };
        let few = detect(&m, &g, &hks, &[tau], 0..1, &bd, &fixed);
        assert!(few.len() < 30, "{}", few.len());
        // Asking for no more than that changes nothing.
        let enough = FeatureParams {
            min_features: Some(few.len()),
            ..fixed.clone()
        };
        assert_eq!(detect(&m, &g, &hks, &[tau], 0..1, &bd, &enough), few);
        // Asking for 40: the separation shrinks (0.16, 0.128, then 0.1024 sqrt(A), 4.1
        // cells < 5) until every bump is kept: the same as that spacing fixed.
        let more = FeatureParams {
            min_features: Some(40),
            ..fixed.clone()
        };
        let many = detect(&m, &g, &hks, &[tau], 0..1, &bd, &more);
        assert_eq!(many.len(), 49);
        let third_step = FeatureParams {
            min_separation: 0.2 * 0.8 * 0.8 * 0.8,
            ..fixed.clone()
        };
        assert_eq!(many, detect(&m, &g, &hks, &[tau], 0..1, &bd, &third_step));
        // A floor above the needed spacing stops the shrinking there.
        let floored = FeatureParams {
            min_features: Some(40),
            min_separation_floor: 0.15,
            ..fixed
        };
        let some = detect(&m, &g, &hks, &[tau], 0..1, &bd, &floored);
        assert!(some.len() > few.len() && some.len() < 49, "{}", some.len());
    }
}
