//! Denoising a range scan's geometry before its spectrum: along the sensor's rays, or by
//! Taubin's λ|μ smoothing.
//!
//! Depth noise perturbs every triangle's shape and area, so the lumped mass and the
//! cotangent weights fluctuate from vertex to vertex, the eigenvectors (M-normalised)
//! inherit the fluctuation, and the heat kernel signature grows local maxima at the
//! scale of the noise: on a simulated capture with depth noise of 1 mm per metre
//! frame 0 had 108 features instead of 47. Only positions move; connectivity and vertex
//! numbering stay, so every output still names the file's vertices (and gives their
//! positions in the file).
//!
//! **Along rays** ([`SmoothMethod::Rays`], the default). A range sensor's noise runs along
//! its rays, so each vertex's offset from its neighbours' centroid points along its ray
//! whenever the noise exceeds the surface's curvature over an edge. [`fit_camera`] finds
//! the point those offsets meet at (the sensor's centre; on the simulated captures
//! checked, within 0.4 % of the true 3 m), or one direction for all of them where the rays
//! are nearly parallel, and measures the noise: its standard deviation along the rays
//! over the lateral vertex spacing, which depth noise leaves alone (0.42 at 1 mm per
//! metre, 4.0 at 1 % of depth, at 10k vertices a frame). [`along_rays`] then moves every
//! vertex only along its ray, `ceil(10 noise)` plain umbrella steps: a vertex keeps its
//! place in the depth image, so the outline and limb widths stay where the sensor saw
//! them and the smoothing can be strong. Taubin's pass band is the wrong tool at high
//! noise: it removes only noise a few edges long and leaves the rest, and at 1 % of depth
//! tracking failed with it (30 λ|μ pairs along the rays: 65.0 % mean accuracy; 40 plain
//! steps: 88.6 %). Measured with the tracker on five simulated 100-frame dances at two
//! matcher seeds (README, Noisy scans): at 1 % of depth mean accuracy rose from 39-52 % to
//! 79-92 % and switches fell from 56-65 to 3-11 per 100 object-frames; at 1 mm per metre
//! it gained 1-4 points and switches fell in all four runs. Where the offsets line up
//! with no sensor (median |cosine| below `min_alignment`: noise that is not a range
//! sensor's, or a mesh processed since), the mesh gets Taubin smoothing instead.
//!
//! **Taubin** ([`SmoothMethod::Taubin`]): a shrinking step `λ` then an inflating step `μ`,
//! with `|μ| > λ`, on the interior vertices; it removes the high-frequency part of the
//! positions without shrinking the shape. Boundary vertices stay where they are: smoothing
//! them along the boundary was measured and dropped (on a simulated 100-frame dance at 10
//! frames/s *without* noise it cut the tracker's mean accuracy from 83.3 to 74.0 %), and
//! so was projecting each step on the vertex normal (better on a noisy 10 frames/s dance,
//! worse on a noisy 30 frames/s one). At 1 mm per metre, no smoothing -> 3 iterations
//! (-> 10), 30 frames/s, 10k vertices: mean accuracy 79.5 -> 85.5 (86.5) %, features on
//! frame 0 108 -> 58 (45; 47 without noise); at 10 frames/s and 6k vertices 79.0 -> 78.4
//! (75.4) %, where the noise matters less and the smoothing costs detail (measured in
//! session 10, with the tracker of then).
//!
//! [`denoise`] smooths only a mesh that looks noisy ([`roughness`]), so clean scans are
//! left exactly as they are, whatever the method.
//!
//! ```
//! use hkt_track::mesh::{shapes, smooth::{denoise, roughness, SmoothParams}, Mesh};
//! let mut m = shapes::icosphere(4);
//! // Radial noise of up to 2 % of the radius (about a third of an edge).
//! let mut state = 1u64;
//! for p in m.positions.iter_mut() {
//!     state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
//!     let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
//!     *p = p.map(|c| c * (1.0 + 0.04 * u));
//! }
//! let before = roughness(&m);
//! let out = denoise(&m, &SmoothParams { iterations: 3, ..SmoothParams::default() });
//! assert_eq!(out.roughness, before);
//! let after = roughness(&Mesh::new(out.positions.expect("rough enough"), m.faces.clone()));
//! assert!(after < 0.5 * before, "{after} vs {before}");
//! ```

use super::topology::edges;
use super::Mesh;

/// Knobs of [`taubin`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SmoothParams {
    /// λ|μ step pairs; 0 leaves the positions as they are.
    pub iterations: usize,
    /// Shrinking step (0 < λ < 1).
    pub lambda: f64,
    /// Inflating step (μ < -λ); Taubin's pass-band frequency is `1/λ + 1/μ` (here 0.1).
    pub mu: f64,
    /// [`denoise`] smooths only meshes whose [`roughness`] is at least this (0: every
    /// mesh). Measured (median normal offset over the mean edge length): about 0.03 on
    /// simulated captures without noise, 0.14 (6k vertices) to 0.17 (10k) with depth
    /// noise of 1 mm per metre.
    pub min_roughness: f64,
    /// How a rough mesh is smoothed: along the rays of the camera that the noise points
    /// to ([`fit_camera`], [`along_rays`]), or by Taubin's λ|μ steps (also the fallback
    /// when no camera fits).
    pub method: SmoothMethod,
    /// Smoothing steps along the rays per unit of measured depth noise (its standard
    /// deviation over the lateral vertex spacing, [`RayFit::noise`]), rounded up.
    pub ray_steps_per_noise: f64,
    /// At most this many steps along the rays.
    pub max_ray_steps: usize,
    /// The camera fit is used only when the vertices' umbrella offsets line up with its
    /// rays at least this well (median |cosine|); otherwise Taubin smoothing.
    pub min_alignment: f64,
}

/// How [`denoise`] smooths a rough mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SmoothMethod {
    /// Each vertex moves only along its ray from the camera fitted to the noise
    /// (a range sensor's noise is along its rays): the outline and the lateral sampling
    /// stay, so the smoothing can be strong. Taubin where no camera fits.
    Rays,
    /// Taubin's λ|μ smoothing of the interior vertices.
    Taubin,
}

impl Default for SmoothParams {
    fn default() -> Self {
        Self {
            // The tracker's default (`[mesh.smooth]`); a config table that names some
            // keys takes the rest from here, so this must not be "off" (it was, and a
            // table setting only `min_roughness` turned the smoothing off).
            iterations: 3,
            lambda: 0.5,
            mu: -0.5263,
            min_roughness: 0.08,
            method: SmoothMethod::Rays,
            ray_steps_per_noise: RAY_STEPS_PER_NOISE,
            max_ray_steps: 200,
            min_alignment: 0.95,
        }
    }
}

impl SmoothParams {
    /// What is wrong, if anything: the field and a description.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.lambda > 0.0 && self.lambda < 1.0) {
            return Err(("lambda", format!("must be in (0, 1), got {}", self.lambda)));
        }
        if !(self.mu < -self.lambda && self.mu > -1.0) {
            return Err((
                "mu",
                format!(
                    "must be in (-1, -lambda) = (-1, {}), got {}",
                    -self.lambda, self.mu
                ),
            ));
        }
        if !(self.min_roughness >= 0.0 && self.min_roughness.is_finite()) {
            return Err((
                "min_roughness",
                format!("must be finite and >= 0, got {}", self.min_roughness),
            ));
        }
        if !(self.ray_steps_per_noise > 0.0 && self.ray_steps_per_noise <= 1000.0) {
            return Err((
                "ray_steps_per_noise",
                format!("must be in (0, 1000], got {}", self.ray_steps_per_noise),
            ));
        }
        if !(1..=10_000).contains(&self.max_ray_steps) {
            return Err((
                "max_ray_steps",
                format!("must be in 1..=10000, got {}", self.max_ray_steps),
            ));
        }
        if !(self.min_alignment > 0.0 && self.min_alignment <= 1.0) {
            return Err((
                "min_alignment",
                format!("must be in (0, 1], got {}", self.min_alignment),
            ));
        }
        if self.iterations > 1000 {
            return Err((
                "iterations",
                format!("must be at most 1000, got {}", self.iterations),
            ));
        }
        Ok(())
    }
}

/// Vertices' neighbours along a mesh's edges, in CSR form.
struct Neighbours {
    start: Vec<u32>,
    nbr: Vec<u32>,
}

impl Neighbours {
    /// The neighbours along `edges` of the vertices `keep` accepts; other vertices get
    /// none.
    fn new(n: usize, edges: &[[u32; 2]], keep: impl Fn(usize) -> bool) -> Self {
        let mut start = vec![0u32; n + 1];
        for ed in edges {
            for v in *ed {
                if keep(v as usize) {
                    start[v as usize + 1] += 1;
                }
            }
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut nbr = vec![0u32; start[n] as usize];
        for ed in edges {
            for (v, u) in [(ed[0], ed[1]), (ed[1], ed[0])] {
                if keep(v as usize) {
                    nbr[fill[v as usize] as usize] = u;
                    fill[v as usize] += 1;
                }
            }
        }
        Self { start, nbr }
    }

    /// Neighbours of `v`.
    fn of(&self, v: usize) -> &[u32] {
        &self.nbr[self.start[v] as usize..self.start[v + 1] as usize]
    }

    /// Sum of `v`'s neighbours' positions, and their count.
    fn sum(&self, v: usize, pos: &[[f64; 3]]) -> ([f64; 3], usize) {
        let s = self.of(v);
        let mut m = [0.0; 3];
        for &u in s {
            let p = pos[u as usize];
            m[0] += p[0];
            m[1] += p[1];
            m[2] += p[2];
        }
        (m, s.len())
    }
}

/// The interior vertices' neighbours (boundary and isolated vertices have none): what
/// [`roughness`], the sensor fit and [`taubin`] walk, built once by [`denoise`].
struct Interior {
    nb: Neighbours,
    /// Every edge of the mesh, boundary ones too (the sensor fit and the smoothing
    /// along rays walk them: built once).
    edges: Vec<[u32; 2]>,
}

impl Interior {
    fn new(mesh: &Mesh) -> Self {
        let e = edges(mesh);
        let mut on_boundary = vec![false; mesh.vertex_count()];
        for (ed, &c) in e.edges.iter().zip(&e.face_count) {
            if c == 1 {
                on_boundary[ed[0] as usize] = true;
                on_boundary[ed[1] as usize] = true;
            }
        }
        let nb = Neighbours::new(mesh.vertex_count(), &e.edges, |v| !on_boundary[v]);
        Self { nb, edges: e.edges }
    }

    /// Neighbours of `v` (empty for boundary and isolated vertices).
    fn of(&self, v: usize) -> &[u32] {
        self.nb.of(v)
    }

    /// Sum of `v`'s neighbours' positions, and their count.
    fn neighbour_sum(&self, v: usize, pos: &[[f64; 3]]) -> ([f64; 3], usize) {
        self.nb.sum(v, pos)
    }
}

/// How noisy the surface looks: the median, over interior vertices, of the distance from
/// a vertex to the centroid of its neighbours along its normal, over the mean edge
/// length. A smooth surface sampled at edge length `h` with curvature radius `R` gives
/// about `h / 2R` (a few per cent on a body); noise of standard deviation `s` along the
/// normal adds about `0.7 s / h`. 0 for a mesh without interior vertices.
pub fn roughness(mesh: &Mesh) -> f64 {
    roughness_with(mesh, &Interior::new(mesh))
}

fn roughness_with(mesh: &Mesh, interior: &Interior) -> f64 {
    let h = mesh.mean_edge_length();
    if h.is_nan() || h <= 0.0 {
        return 0.0;
    }
    let p = &mesh.positions;
    let normal = mesh.vertex_normals();
    let mut off: Vec<f64> = (0..mesh.vertex_count())
        .filter(|&v| !interior.of(v).is_empty() && normal[v] != [0.0; 3])
        .map(|v| {
            let (sum, deg) = interior.neighbour_sum(v, p);
            let c = sum.map(|x| x / deg as f64);
            super::dot(super::sub(p[v], c), normal[v]).abs()
        })
        .collect();
    median(&mut off).map_or(0.0, |m| m / h)
}

/// What [`denoise`] did to a mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Denoised {
    /// The smoothed positions; `None`: keep the mesh's (smooth enough, or off).
    pub positions: Option<Vec<[f64; 3]>>,
    /// The mesh's [`roughness`] (NaN when denoising is off).
    pub roughness: f64,
    /// How it was smoothed, where it was.
    pub method: Option<SmoothMethod>,
    /// The camera fitted to the noise, where [`SmoothMethod::Rays`] looked for one (also
    /// when the fit was too poor to use and Taubin smoothed instead).
    pub rays: Option<RayFit>,
}

/// Denoised positions when the mesh is rough enough to need them
/// (`roughness >= params.min_roughness` and `params.iterations > 0`), with what was
/// measured on the way.
pub fn denoise(mesh: &Mesh, params: &SmoothParams) -> Denoised {
    let mut out = Denoised {
        positions: None,
        roughness: f64::NAN,
        method: None,
        rays: None,
    };
    if params.iterations == 0 {
        return out;
    }
    let interior = Interior::new(mesh);
    out.roughness = roughness_with(mesh, &interior);
    if out.roughness < params.min_roughness {
        return out;
    }
    if params.method == SmoothMethod::Rays {
        out.rays = fit_camera_with(mesh, &interior);
        if let Some(fit) = out
            .rays
            .as_mut()
            .filter(|f| f.alignment >= params.min_alignment)
        {
            fit.steps = ((params.ray_steps_per_noise * fit.noise).ceil() as usize)
                .clamp(1, params.max_ray_steps);
            out.positions = Some(along_rays_with(
                mesh,
                &interior.edges,
                &fit.sensor,
                fit.steps,
                params.lambda,
            ));
            out.method = Some(SmoothMethod::Rays);
            return out;
        }
    }
    out.positions = Some(taubin_with(mesh, &interior, params));
    out.method = Some(SmoothMethod::Taubin);
    out
}

/// Steps along the rays per unit of depth noise (over the lateral spacing). Measured on
/// simulated 100-frame dances (README, Noisy scans).
pub const RAY_STEPS_PER_NOISE: f64 = 10.0;

/// Where a range sensor's rays come from.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sensor {
    /// The point the rays meet at (a perspective camera's centre), mesh units.
    Centre([f64; 3]),
    /// One direction for every ray (unit): a camera so far away, or an object so small
    /// in its view, that the rays are parallel within what the noise can tell.
    Direction([f64; 3]),
}

impl Sensor {
    /// The unit ray through `p` (`None` at the centre itself).
    pub fn ray(&self, p: [f64; 3]) -> Option<[f64; 3]> {
        let r = match self {
            Sensor::Centre(c) => super::sub(p, *c),
            Sensor::Direction(d) => *d,
        };
        let l = super::dot(r, r).sqrt();
        (l > 0.0 && l.is_finite()).then(|| r.map(|x| x / l))
    }
}

/// A range scan's sensor fitted to its noise, and what it says about the noise.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RayFit {
    /// The rays' centre, or their one direction, whichever lines up better.
    pub sensor: Sensor,
    /// Median |cosine| between the interior vertices' umbrella offsets and their rays:
    /// near 1 when the noise runs along rays.
    pub alignment: f64,
    /// Depth noise: the robust standard deviation of the offsets along the rays, over
    /// the mean edge length measured across the rays (the lateral spacing, which depth
    /// noise does not change).
    pub noise: f64,
    /// Smoothing steps along the rays, chosen from `noise` by [`denoise`]; 0 where none
    /// were taken (from [`fit_camera`], or a fit too poorly aligned to use).
    pub steps: usize,
}

/// The sensor of a range scan, from its noise (see [`RayFit`]): the rays' centre, or
/// their one direction where that lines up better; `None` for a mesh without interior
/// vertices.
///
/// Depth noise moves each vertex along its ray, so the offset from a vertex to its
/// neighbours' centroid points along that ray whenever the noise is larger than the
/// surface's curvature over an edge. The centre is the point nearest all those lines,
/// by iteratively reweighted least squares on the sine of the angle between each offset
/// and the ray (plain least squares on the lines' distances pulls the point towards the
/// surface, and the few offsets that curvature turns away dominate it: on a simulated
/// capture 3 m away it found 1.8 m; with the weights 2.994 m). Where the rays are nearly
/// parallel the centre is poorly placed along them, and the offsets' principal axis, one
/// direction for all rays, may line up better: the one with the higher median |cosine|
/// is taken.
pub fn fit_camera(mesh: &Mesh) -> Option<RayFit> {
    fit_camera_with(mesh, &Interior::new(mesh))
}

fn fit_camera_with(mesh: &Mesh, interior: &Interior) -> Option<RayFit> {
    use super::{dot, sub};
    let p = &mesh.positions;
    // (vertex, umbrella offset, its unit direction)
    let offsets: Vec<(usize, [f64; 3], [f64; 3])> = (0..p.len())
        .filter(|&v| !interior.of(v).is_empty())
        .filter_map(|v| {
            let (sum, deg) = interior.neighbour_sum(v, p);
            let d = sub(sum.map(|x| x / deg as f64), p[v]);
            let l = dot(d, d).sqrt();
            (l > 0.0 && l.is_finite()).then(|| (v, d, d.map(|x| x / l)))
        })
        .collect();
    if offsets.len() < 8 {
        return None;
    }
    let mut c: Option<[f64; 3]> = None;
    for _ in 0..IRLS_ROUNDS {
        let mut a = [[0.0f64; 3]; 3];
        let mut b = [0.0f64; 3];
        for &(v, _, u) in &offsets {
            // Weight 1 / (|p - c|^2 (sin^2 + s0^2)): the first turns distances to the
            // line into sines, the second (Cauchy-like) keeps the offsets that curvature
            // turned from their ray from pulling the centre.
            let w = match c {
                Some(c) => {
                    let r = sub(p[v], c);
                    let rr = dot(r, r).max(f64::MIN_POSITIVE);
                    let cs = dot(r, u);
                    let sin2 = (1.0 - cs * cs / rr).max(0.0);
                    1.0 / (rr * (sin2 + 1e-4))
                }
                None => 1.0,
            };
            for i in 0..3 {
                for j in 0..3 {
                    let m = w * (if i == j { 1.0 } else { 0.0 } - u[i] * u[j]);
                    a[i][j] += m;
                    b[i] += m * p[v][j];
                }
            }
        }
        c = super::mat3::solve(&a, b);
        if c.is_none() {
            break;
        }
    }
    // The rays as one direction, the offsets' principal axis: where the rays are
    // nearly parallel (a far camera, a small object in its view) the centre is poorly
    // placed along them (on a sphere 52 radii away the fit came to 5.5) and one
    // direction lines up better.
    let parallel = principal_axis(offsets.iter().map(|o| o.2));
    let alignment_of = |sensor: &Sensor| {
        let mut cos: Vec<f64> = offsets
            .iter()
            .filter_map(|&(v, _, u)| sensor.ray(p[v]).map(|r| dot(u, r).abs()))
            .collect();
        median(&mut cos)
    };
    let (sensor, alignment) = [c.map(Sensor::Centre), parallel.map(Sensor::Direction)]
        .into_iter()
        .flatten()
        .filter_map(|s| alignment_of(&s).map(|a| (s, a)))
        .fold(None, |best: Option<(Sensor, f64)>, x| match best {
            Some(b) if b.1 >= x.1 => Some(b),
            _ => Some(x),
        })?;
    let ray = |v: usize| sensor.ray(p[v]);
    let mut along: Vec<f64> = offsets
        .iter()
        .filter_map(|&(v, d, _)| ray(v).map(|r| dot(d, r).abs()))
        .collect();
    // The offset along the ray is the mean of ~6 neighbours' noise minus the vertex's
    // own: variance (1 + 1/6) sigma^2. 1.4826 * median |x| is sigma for a normal x.
    let sigma = 1.4826 * median(&mut along)? / (7.0f64 / 6.0).sqrt();
    let (mut lateral, mut count) = (0.0, 0usize);
    for ed in &interior.edges {
        let (a, b) = (ed[0] as usize, ed[1] as usize);
        if let Some(r) = ray(a) {
            let d = sub(p[b], p[a]);
            let t = dot(d, r);
            lateral += (dot(d, d) - t * t).max(0.0).sqrt();
            count += 1;
        }
    }
    let lateral = lateral / count.max(1) as f64;
    let noise = sigma / lateral;
    (noise.is_finite() && lateral > 0.0).then_some(RayFit {
        sensor,
        alignment,
        noise,
        steps: 0,
    })
}

/// The unit axis along which the unit vectors `u` (signs ignored) lie: the leading
/// eigenvector of the sum of `u u^T`, by power iteration from their sign-aligned sum.
fn principal_axis(u: impl Iterator<Item = [f64; 3]>) -> Option<[f64; 3]> {
    use super::dot;
    let mut s = [[0.0f64; 3]; 3];
    let mut first: Option<[f64; 3]> = None;
    let mut x = [0.0f64; 3];
    for v in u {
        let f = *first.get_or_insert(v);
        let sign = if dot(v, f) < 0.0 { -1.0 } else { 1.0 };
        for i in 0..3 {
            x[i] += sign * v[i];
            for j in 0..3 {
                s[i][j] += v[i] * v[j];
            }
        }
    }
    for _ in 0..50 {
        let y = super::mat3::apply(&s, x);
        let l = dot(y, y).sqrt();
        if !(l > 0.0 && l.is_finite()) {
            return None;
        }
        x = y.map(|c| c / l);
    }
    Some(x)
}

/// Rounds of reweighting in [`fit_camera`]; on simulated captures it settles to 1e-6 of
/// the distance within about 8.
const IRLS_ROUNDS: usize = 10;

fn median(x: &mut [f64]) -> Option<f64> {
    if x.is_empty() {
        return None;
    }
    let mid = x.len() / 2;
    x.select_nth_unstable_by(mid, f64::total_cmp);
    Some(x[mid])
}

/// The mesh's positions after `steps` umbrella (uniform-weight) smoothing steps of size
/// `lambda`, each vertex moving only along its ray from `sensor`: it takes the part of
/// its offset to the neighbours' centroid that lies along its ray. Every vertex with a
/// neighbour moves, the boundary too: along its ray a vertex keeps its place in the
/// image, so the outline stays where the sensor saw it. Plain steps, not λ|μ pairs: at
/// the noise levels that need many steps Taubin's pass band keeps noise a few edges
/// long (README, Noisy scans).
pub fn along_rays(mesh: &Mesh, sensor: &Sensor, steps: usize, lambda: f64) -> Vec<[f64; 3]> {
    along_rays_with(mesh, &edges(mesh).edges, sensor, steps, lambda)
}

fn along_rays_with(
    mesh: &Mesh,
    edges: &[[u32; 2]],
    sensor: &Sensor,
    steps: usize,
    lambda: f64,
) -> Vec<[f64; 3]> {
    use super::dot;
    let mut pos = mesh.positions.clone();
    if steps == 0 || pos.is_empty() {
        return pos;
    }
    let nb = Neighbours::new(mesh.vertex_count(), edges, |_| true);
    let ray: Vec<[f64; 3]> = pos
        .iter()
        .map(|&q| sensor.ray(q).unwrap_or([0.0; 3]))
        .collect();
    let mut next = pos.clone();
    for _ in 0..steps {
        for v in 0..pos.len() {
            let q = pos[v];
            let (m, deg) = nb.sum(v, &pos);
            next[v] = if deg == 0 {
                q
            } else {
                let k = 1.0 / deg as f64;
                let d = [m[0] * k - q[0], m[1] * k - q[1], m[2] * k - q[2]];
                let t = lambda * dot(d, ray[v]);
                [
                    q[0] + t * ray[v][0],
                    q[1] + t * ray[v][1],
                    q[2] + t * ray[v][2],
                ]
            };
        }
        std::mem::swap(&mut pos, &mut next);
    }
    pos
}

/// The mesh's positions after `params.iterations` λ|μ pairs of umbrella (uniform-weight)
/// smoothing of the interior vertices (each towards the mean of its neighbours);
/// boundary and isolated vertices stay where they are.
pub fn taubin(mesh: &Mesh, params: &SmoothParams) -> Vec<[f64; 3]> {
    if params.iterations == 0 || mesh.vertex_count() == 0 {
        return mesh.positions.clone();
    }
    taubin_with(mesh, &Interior::new(mesh), params)
}

fn taubin_with(mesh: &Mesh, interior: &Interior, params: &SmoothParams) -> Vec<[f64; 3]> {
    let mut pos = mesh.positions.clone();
    let mut next = pos.clone();
    for _ in 0..params.iterations {
        for step in [params.lambda, params.mu] {
            for v in 0..pos.len() {
                let p = pos[v];
                next[v] = if interior.of(v).is_empty() {
                    p
                } else {
                    let (m, deg) = interior.neighbour_sum(v, &pos);
                    let k = 1.0 / deg as f64;
                    [
                        p[0] + step * (m[0] * k - p[0]),
                        p[1] + step * (m[1] * k - p[1]),
                        p[2] + step * (m[2] * k - p[2]),
                    ]
                };
            }
            std::mem::swap(&mut pos, &mut next);
        }
    }
    pos
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn zero_iterations_change_nothing() {
        let m = shapes::icosphere(2);
        let off = SmoothParams {
            iterations: 0,
            ..SmoothParams::default()
        };
        assert_eq!(taubin(&m, &off), m.positions);
        assert!(denoise(&m, &off).positions.is_none());
    }

    #[test]
    fn does_not_shrink_a_sphere() {
        let m = shapes::icosphere(3);
        let p = taubin(
            &m,
            &SmoothParams {
                iterations: 10,
                ..SmoothParams::default()
            },
        );
        for q in &p {
            let r = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
            assert!((r - 1.0).abs() < 0.01, "radius {r}");
        }
    }

    #[test]
    fn roughness_sees_noise_and_gates_the_smoothing() {
        let m = shapes::icosphere(4);
        let smooth = roughness(&m);
        let mut noisy = m.clone();
        // Deterministic noise along the normal (radial), up to 0.3 mean edge lengths.
        let h = {
            let f = m.faces[0].map(|v| m.positions[v as usize]);
            crate::mesh::dist(f[0], f[1])
        };
        let mut state = 12345u64;
        for p in noisy.positions.iter_mut() {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            let s = 1.0 + 0.6 * h * u;
            *p = p.map(|c| c * s);
        }
        let rough = roughness(&noisy);
        assert!(smooth < 0.05, "smooth sphere {smooth}");
        assert!(
            rough > 2.0 * smooth && rough > 0.08,
            "noisy {rough} vs {smooth}"
        );
        let p = SmoothParams {
            iterations: 5,
            ..SmoothParams::default()
        };
        let clean = denoise(&m, &p);
        assert!(clean.positions.is_none() && clean.method.is_none());
        let d = denoise(&noisy, &p);
        assert_eq!(d.roughness, rough);
        assert!(roughness(&Mesh::new(d.positions.unwrap(), noisy.faces.clone())) < 0.5 * rough);
    }

    #[test]
    fn boundary_stays_and_a_bumpy_plane_flattens() {
        let mut m = shapes::grid(20, 20);
        for (i, p) in m.positions.iter_mut().enumerate() {
            p[2] = if (i * 7919) % 5 == 0 { 0.01 } else { 0.0 };
        }
        let b = crate::mesh::topology::boundary_vertices(&m);
        let p = taubin(
            &m,
            &SmoothParams {
                iterations: 10,
                ..SmoothParams::default()
            },
        );
        let max_z = |ps: &[[f64; 3]], bnd: bool| {
            ps.iter()
                .zip(&b)
                .filter(|(_, &x)| x == bnd)
                .map(|(q, _)| q[2].abs())
                .fold(0.0, f64::max)
        };
        for (i, (q, o)) in p.iter().zip(&m.positions).enumerate() {
            if b[i] {
                assert_eq!(q, o, "boundary vertex {i} moved");
            }
        }
        assert!(max_z(&p, false) < 0.3 * max_z(&m.positions, false));
    }

    /// A capture of a unit sphere through a lens of `fov_deg` (the camera stands as far
    /// as framing the sphere needs), without and with depth noise of `depth` (fraction of
    /// the depth; same pixels and connectivity), and its camera.
    fn sphere_capture(depth: f64, fov_deg: f64) -> (Mesh, Mesh, crate::render::raster::Camera) {
        use crate::simulate::{capture, CaptureParams};
        let sphere = shapes::icosphere(5);
        let cam = crate::render::raster::Camera::framing(&sphere, [0.3, -0.2, -1.0], fov_deg);
        let cp = CaptureParams {
            resolution: 160,
            ..CaptureParams::default()
        };
        let clean = capture(&sphere, &cam, &cp, 7).mesh;
        let noisy = capture(
            &sphere,
            &cam,
            &CaptureParams {
                noise_depth: depth,
                ..cp
            },
            7,
        )
        .mesh;
        assert_eq!(clean.faces, noisy.faces);
        (clean, noisy, cam)
    }

    #[test]
    fn the_camera_is_found_from_depth_noise_and_the_noise_measured() {
        use crate::mesh::{dist, dot, sub};
        // A far camera (a narrow lens, 52 radii away): its rays are nearly parallel
        // (within 1.1 degrees of the axis), and whichever model is fitted, every ray lies
        // within 1.5 degrees of the true one (moving 2.6 % of a step sideways at most).
        let (_, noisy, cam) = sphere_capture(0.001, 4.0);
        let fit = fit_camera(&noisy).expect("a sensor fits");
        assert!(fit.alignment > 0.99, "{fit:?}");
        for &q in &noisy.positions {
            let (r, t) = (fit.sensor.ray(q).unwrap(), sub(q, cam.eye));
            let cos = dot(r, t) / dot(t, t).sqrt();
            assert!(cos > 1.5f64.to_radians().cos(), "{fit:?}: ray off by {cos}");
        }
        let (clean, noisy, cam) = sphere_capture(0.01, 40.0);
        let fit = fit_camera(&noisy).expect("a sensor fits");
        let d = dist(cam.eye, cam.target);
        let Sensor::Centre(c) = fit.sensor else {
            panic!("a near camera is a centre: {fit:?}");
        };
        assert!(dist(c, cam.eye) < 0.02 * d, "{fit:?} vs {:?}", cam.eye);
        assert!(fit.alignment > 0.99, "{fit:?}");
        // The noise as simulated: 1 % of each vertex's depth over the lateral spacing.
        let depth: f64 = clean
            .positions
            .iter()
            .map(|&p| dist(p, cam.eye))
            .sum::<f64>()
            / clean.vertex_count() as f64;
        let e = edges(&clean);
        let lateral: f64 = e
            .edges
            .iter()
            .map(|ed| {
                let (a, b) = (
                    clean.positions[ed[0] as usize],
                    clean.positions[ed[1] as usize],
                );
                let r = sub(a, cam.eye);
                let r = r.map(|x| x / dot(r, r).sqrt());
                let d = sub(b, a);
                (dot(d, d) - dot(d, r).powi(2)).sqrt()
            })
            .sum::<f64>()
            / e.edges.len() as f64;
        let truth = 0.01 * depth / lateral;
        assert!(
            (fit.noise / truth - 1.0).abs() < 0.2,
            "{} vs {truth}",
            fit.noise
        );
    }

    #[test]
    fn smoothing_along_rays_keeps_every_vertex_on_its_ray_and_removes_noise() {
        use crate::mesh::{cross, dist, dot, sub};
        let (clean, noisy, _) = sphere_capture(0.01, 40.0);
        let out = denoise(
            &noisy,
            &SmoothParams {
                iterations: 3,
                ..SmoothParams::default()
            },
        );
        assert_eq!(out.method, Some(SmoothMethod::Rays));
        let fit = out.rays.expect("fitted");
        assert!(fit.steps >= 1 && fit.steps == (RAY_STEPS_PER_NOISE * fit.noise).ceil() as usize);
        let smoothed = out.positions.expect("rough enough");
        let err = |ps: &[[f64; 3]]| {
            ps.iter()
                .zip(&clean.positions)
                .map(|(&p, &q)| dist(p, q))
                .sum::<f64>()
                / ps.len() as f64
        };
        let (before, after) = (err(&noisy.positions), err(&smoothed));
        assert!(after < 0.5 * before, "mean error {before} -> {after}");
        for (q, p) in smoothed.iter().zip(&noisy.positions) {
            // Still on the ray from the fitted camera through the file's point.
            let c = match fit.sensor {
                Sensor::Centre(c) => c,
                Sensor::Direction(_) => panic!("a near camera is a centre: {fit:?}"),
            };
            let (r0, r1) = (sub(*p, c), sub(*q, c));
            let c = cross(r0, r1);
            assert!(dot(c, c).sqrt() < 1e-9 * dot(r0, r0), "moved off its ray");
        }
    }

    #[test]
    fn noise_that_is_not_along_rays_gets_taubin_smoothing() {
        // A bumpy plane, every vertex moved in a random direction: no camera lines up.
        let mut m = shapes::grid(40, 40);
        let mut state = 99u64;
        let mut u = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let h = m.mean_edge_length();
        for p in m.positions.iter_mut() {
            *p = [
                p[0] + 0.6 * h * u(),
                p[1] + 0.6 * h * u(),
                p[2] + 0.6 * h * u(),
            ];
        }
        let out = denoise(
            &m,
            &SmoothParams {
                iterations: 3,
                ..SmoothParams::default()
            },
        );
        assert!(out.roughness >= 0.08, "{}", out.roughness);
        let fit = out.rays.expect("a centre is computed");
        assert!(fit.alignment < 0.95 && fit.steps == 0, "{fit:?}");
        assert_eq!(out.method, Some(SmoothMethod::Taubin));
        assert_eq!(
            out.positions.unwrap(),
            taubin(
                &m,
                &SmoothParams {
                    iterations: 3,
                    ..SmoothParams::default()
                }
            )
        );
    }

    #[test]
    fn bad_params_are_refused() {
        let ok = SmoothParams::default();
        assert!(ok.check().is_ok());
        assert!(SmoothParams { lambda: 0.0, ..ok }.check().is_err());
        assert_eq!(SmoothParams { mu: -0.4, ..ok }.check().unwrap_err().0, "mu");
        for (bad, key) in [
            (
                SmoothParams {
                    ray_steps_per_noise: 0.0,
                    ..ok
                },
                "ray_steps_per_noise",
            ),
            (
                SmoothParams {
                    max_ray_steps: 0,
                    ..ok
                },
                "max_ray_steps",
            ),
            (
                SmoothParams {
                    min_alignment: f64::NAN,
                    ..ok
                },
                "min_alignment",
            ),
        ] {
            assert_eq!(bad.check().unwrap_err().0, key);
        }
    }
}
