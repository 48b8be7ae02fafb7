//! Denoising a range scan's geometry before its spectrum (Taubin's λ|μ smoothing).
//!
//! Depth noise perturbs every triangle's shape and area, so the lumped mass and the
//! cotangent weights fluctuate from vertex to vertex, the eigenvectors (M-normalised)
//! inherit the fluctuation, and the heat kernel signature grows local maxima at the
//! scale of the noise: on a simulated capture with depth noise of 1 mm per metre
//! frame 0 had 108 features instead of 47. Taubin's
//! smoothing (a low-pass filter: a shrinking step `λ` then an inflating step `μ`, with
//! `|μ| > λ`) removes the high-frequency part of the positions without shrinking the
//! shape, so the spectrum sees the surface rather than the noise. Only positions move;
//! connectivity and vertex numbering stay, so every output still names the file's
//! vertices.
//!
//! Boundary vertices stay where they are. Smoothing them along the boundary (a range
//! scan's silhouette is as noisy as its interior) was measured and dropped: on a
//! simulated 100-frame dance at 10 frames/s *without* noise it cut the tracker's mean
//! accuracy from 83.3 to 74.0 % (frames at >= 80 % correct 76.8 -> 15.2 %), while with
//! the boundary fixed the tracks were byte-identical to no smoothing at all. Projecting
//! each step on the vertex normal (no tangential sliding) was measured too: better on a
//! noisy 10 frames/s dance, worse on a noisy 30 frames/s one, so not kept.
//!
//! [`denoise`] smooths only a mesh that looks noisy ([`roughness`]), so clean scans are
//! left exactly as they are. Measured with the tracker (`hkt-track simulate --frames 100
//! --depth-noise 0.001`, 1 mm per metre; `hkt-track run`, then `score`; README,
//! Tracking), no smoothing -> 3 iterations (-> 10): at 30 frames/s and 10k vertices mean
//! accuracy 79.5 -> 85.5 (86.5) %, frames at >= 80 % correct 50.5 -> 75.8 (79.8) %,
//! features on frame 0 108 -> 58 (45; 47 without noise); at 10 frames/s 75.7 -> 79.4
//! (79.8) %; at 10 frames/s and 6k vertices 79.0 -> 78.4 (75.4) %, where the noise
//! matters less and the smoothing costs detail. At 1 % of depth (about 2.5 edges)
//! tracking fails with or without it.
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
//! let (smoothed, r) = denoise(&m, &SmoothParams { iterations: 3, ..SmoothParams::default() });
//! assert_eq!(r, before);
//! let after = roughness(&Mesh::new(smoothed.expect("rough enough"), m.faces.clone()));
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
        if self.iterations > 1000 {
            return Err((
                "iterations",
                format!("must be at most 1000, got {}", self.iterations),
            ));
        }
        Ok(())
    }
}

/// The interior vertices' neighbours in CSR form (boundary and isolated vertices have
/// none): what both [`roughness`] and [`taubin`] walk, built once by [`denoise`].
struct Interior {
    start: Vec<u32>,
    nbr: Vec<u32>,
}

impl Interior {
    fn new(mesh: &Mesh) -> Self {
        let n = mesh.vertex_count();
        let e = edges(mesh);
        let mut on_boundary = vec![false; n];
        for (ed, &c) in e.edges.iter().zip(&e.face_count) {
            if c == 1 {
                on_boundary[ed[0] as usize] = true;
                on_boundary[ed[1] as usize] = true;
            }
        }
        let mut start = vec![0u32; n + 1];
        for ed in &e.edges {
            for v in *ed {
                if !on_boundary[v as usize] {
                    start[v as usize + 1] += 1;
                }
            }
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut nbr = vec![0u32; start[n] as usize];
        for ed in &e.edges {
            for (v, u) in [(ed[0], ed[1]), (ed[1], ed[0])] {
                if !on_boundary[v as usize] {
                    nbr[fill[v as usize] as usize] = u;
                    fill[v as usize] += 1;
                }
            }
        }
        Self { start, nbr }
    }

    /// Neighbours of `v` (empty for boundary and isolated vertices).
    fn of(&self, v: usize) -> &[u32] {
        &self.nbr[self.start[v] as usize..self.start[v + 1] as usize]
    }

    /// Sum of `v`'s neighbours' positions, and their count.
    fn neighbour_sum(&self, v: usize, pos: &[[f64; 3]]) -> ([f64; 3], usize) {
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
    if off.is_empty() {
        return 0.0;
    }
    let mid = off.len() / 2;
    off.select_nth_unstable_by(mid, f64::total_cmp);
    off[mid] / h
}

/// Denoised positions when the mesh is rough enough to need them
/// (`roughness >= params.min_roughness` and `params.iterations > 0`), with the
/// roughness measured; `None` for the positions means: keep the mesh's.
pub fn denoise(mesh: &Mesh, params: &SmoothParams) -> (Option<Vec<[f64; 3]>>, f64) {
    if params.iterations == 0 {
        return (None, f64::NAN);
    }
    let interior = Interior::new(mesh);
    let r = roughness_with(mesh, &interior);
    let smoothed = (r >= params.min_roughness).then(|| taubin_with(mesh, &interior, params));
    (smoothed, r)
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
        assert!(denoise(&m, &off).0.is_none());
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
        assert!(denoise(&m, &p).0.is_none());
        let (d, r) = denoise(&noisy, &p);
        assert_eq!(r, rough);
        assert!(roughness(&Mesh::new(d.unwrap(), noisy.faces.clone())) < 0.5 * rough);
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

    #[test]
    fn bad_params_are_refused() {
        let ok = SmoothParams::default();
        assert!(ok.check().is_ok());
        assert!(SmoothParams { lambda: 0.0, ..ok }.check().is_err());
        assert_eq!(SmoothParams { mu: -0.4, ..ok }.check().unwrap_err().0, "mu");
    }
}
