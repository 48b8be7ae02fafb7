//! Mesh perturbations that keep track of where every vertex came from.
//!
//! Each function returns the new mesh and, where vertices are dropped or reordered, the
//! map `new vertex -> old vertex`. All randomness is seeded (ChaCha8).
//!
//! * [`bend`]: a smooth bend of the upper part of a shape about a joint band (a stand-in
//!   for a pose change where no rig exists, and the "deformed copy" of a real scan).
//! * [`gaussian_noise`]: isotropic Gaussian noise, sigma relative to the mean edge length.
//! * [`punch_holes`]: remove the faces inside a few balls (a topology change).
//! * [`scaled`], [`shuffled`]: uniform scale and a random vertex order.
//! * [`visible_part`]: what an orthographic depth camera sees: vertices facing the camera
//!   and not occluded in a z-buffer.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::mesh::{cross, dot, norm, scale, sub, Mesh};

/// Keep only `faces`, drop vertices no face uses; returns the mesh and `new -> old`.
pub fn compact(mesh: &Mesh, faces: &[[u32; 3]]) -> (Mesh, Vec<u32>) {
    let mut new_of_old = vec![u32::MAX; mesh.vertex_count()];
    let mut old_of_new = Vec::new();
    let mut out_faces = Vec::with_capacity(faces.len());
    // Keep the original relative order of the vertices (first pass marks, second numbers).
    let mut used = vec![false; mesh.vertex_count()];
    for f in faces {
        for &v in f {
            used[v as usize] = true;
        }
    }
    for (v, &u) in used.iter().enumerate() {
        if u {
            new_of_old[v] = old_of_new.len() as u32;
            old_of_new.push(v as u32);
        }
    }
    for f in faces {
        out_faces.push([
            new_of_old[f[0] as usize],
            new_of_old[f[1] as usize],
            new_of_old[f[2] as usize],
        ]);
    }
    let positions = old_of_new
        .iter()
        .map(|&o| mesh.positions[o as usize])
        .collect();
    (Mesh::new(positions, out_faces), old_of_new)
}

/// Parameters of [`bend`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BendParams {
    /// Axis along which the shape is long (0 = x, 1 = y, 2 = z); `None` = the bounding box's longest.
    pub along: Option<usize>,
    /// Axis towards which it bends; `None` = the bounding box's shortest.
    pub towards: Option<usize>,
    /// Start of the bending band, as a share of the extent along `along`.
    pub band_start: f64,
    /// End of the bending band (above it the shape moves rigidly).
    pub band_end: f64,
    /// Total bend angle in degrees.
    pub angle_deg: f64,
}

impl Default for BendParams {
    fn default() -> Self {
        Self {
            along: None,
            towards: None,
            band_start: 0.45,
            band_end: 0.65,
            angle_deg: 40.0,
        }
    }
}

/// Bend the part of `mesh` beyond `band_start` by `angle_deg`, the bend spread over the
/// band like a joint, rigid beyond it. Isometric along the band's centre line, with
/// stretch `(R - z) / R` off it; connectivity and vertex order unchanged.
pub fn bend(mesh: &Mesh, p: &BendParams) -> Mesh {
    let Some((lo, hi)) = mesh.bounding_box() else {
        return mesh.clone();
    };
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| ext[b].total_cmp(&ext[a]));
    let ay = p.along.unwrap_or(order[0]);
    let az = p
        .towards
        .unwrap_or(if order[2] != ay { order[2] } else { order[1] });
    let y0 = lo[ay] + p.band_start * ext[ay];
    let y1 = lo[ay] + p.band_end * ext[ay];
    let zc = 0.5 * (lo[az] + hi[az]);
    let theta = p.angle_deg.to_radians();
    let band = (y1 - y0).max(f64::MIN_POSITIVE);
    let mut out = mesh.clone();
    if theta == 0.0 {
        return out;
    }
    let r = band / theta;
    for q in &mut out.positions {
        let y = q[ay];
        if y <= y0 {
            continue;
        }
        let z = q[az] - zc;
        let s = (y - y0).min(band);
        let phi = s / r;
        let mut ny = y0 + (r - z) * phi.sin();
        let mut nz = r - (r - z) * phi.cos();
        if y > y1 {
            // Beyond the band: continue rigidly along the rotated direction.
            ny += (y - y1) * phi.cos();
            nz += (y - y1) * phi.sin();
        }
        q[ay] = ny;
        q[az] = nz + zc;
    }
    out
}

/// Add isotropic Gaussian noise with standard deviation `sigma_rel` times the mean edge
/// length to every coordinate.
pub fn gaussian_noise(mesh: &Mesh, sigma_rel: f64, seed: u64) -> Mesh {
    let sigma = sigma_rel * mesh.mean_edge_length();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = mesh.clone();
    for q in &mut out.positions {
        for c in q.iter_mut() {
            *c += sigma * standard_normal(&mut rng);
        }
    }
    out
}

/// One standard normal sample (Box–Muller; rand_distr is not a dependency).
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Remove the faces touching any of `count` balls of radius `radius_rel * sqrt(area)`
/// centred at random vertices; returns the holed mesh and `new -> old`.
pub fn punch_holes(mesh: &Mesh, count: usize, radius_rel: f64, seed: u64) -> (Mesh, Vec<u32>) {
    let n = mesh.vertex_count();
    if n == 0 {
        return (mesh.clone(), Vec::new());
    }
    let r = radius_rel * mesh.total_area().sqrt();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let centres: Vec<[f64; 3]> = (0..count)
        .map(|_| mesh.positions[rng.gen_range(0..n)])
        .collect();
    let inside: Vec<bool> = mesh
        .positions
        .iter()
        .map(|&p| centres.iter().any(|&c| norm(sub(p, c)) < r))
        .collect();
    let faces: Vec<[u32; 3]> = mesh
        .faces
        .iter()
        .filter(|f| !f.iter().any(|&v| inside[v as usize]))
        .copied()
        .collect();
    compact(mesh, &faces)
}

/// Every position multiplied by `s` (about the origin).
pub fn scaled(mesh: &Mesh, s: f64) -> Mesh {
    let mut out = mesh.clone();
    for q in &mut out.positions {
        *q = scale(*q, s);
    }
    out
}

/// The same mesh with its vertices in a random order; returns it and `new -> old`.
pub fn shuffled(mesh: &Mesh, seed: u64) -> (Mesh, Vec<u32>) {
    let n = mesh.vertex_count();
    let mut old_of_new: Vec<u32> = (0..n as u32).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Fisher–Yates.
    for i in (1..n).rev() {
        let j = rng.gen_range(0..=i);
        old_of_new.swap(i, j);
    }
    let mut new_of_old = vec![0u32; n];
    for (new, &old) in old_of_new.iter().enumerate() {
        new_of_old[old as usize] = new as u32;
    }
    let positions = old_of_new
        .iter()
        .map(|&o| mesh.positions[o as usize])
        .collect();
    let faces = mesh
        .faces
        .iter()
        .map(|f| {
            [
                new_of_old[f[0] as usize],
                new_of_old[f[1] as usize],
                new_of_old[f[2] as usize],
            ]
        })
        .collect();
    (Mesh::new(positions, faces), old_of_new)
}

/// Parameters of [`visible_part`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ViewParams {
    /// Direction the camera looks along (need not be unit); `None` = along the mesh's
    /// shortest bounding-box axis (a standing figure is seen from the front or back),
    /// towards negative coordinates.
    pub direction: Option<[f64; 3]>,
    /// Pixel size of the z-buffer as a share of the mean edge length.
    pub pixel_rel: f64,
    /// Occlusion tolerance in mean edge lengths (depth slack for the vertex's own faces).
    pub depth_tol_rel: f64,
    /// A vertex is seen when `-normal . direction > min_cos` (0 = any front-facing vertex).
    pub min_cos: f64,
    /// Connected pieces of the visible part with fewer than this share of its vertices are
    /// dropped (specks behind silhouettes; a scanner's clean-up does the same).
    pub min_component_rel: f64,
}

impl Default for ViewParams {
    fn default() -> Self {
        Self {
            direction: None,
            pixel_rel: 0.5,
            depth_tol_rel: 1.0,
            min_cos: 0.0,
            min_component_rel: 0.01,
        }
    }
}

/// The unit direction a [`ViewParams`] camera looks along for `mesh`.
pub fn view_direction(mesh: &Mesh, p: &ViewParams) -> [f64; 3] {
    let dir = p.direction.unwrap_or_else(|| {
        let (lo, hi) = mesh.bounding_box().unwrap_or(([0.0; 3], [1.0; 3]));
        let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        // Ties go to the later axis (z before y before x), deterministically.
        let mut axis = 2;
        for a in [1, 0] {
            if ext[a] < ext[axis] {
                axis = a;
            }
        }
        let mut d = [0.0; 3];
        d[axis] = -1.0;
        d
    });
    let l = norm(dir);
    scale(dir, 1.0 / l.max(f64::MIN_POSITIVE))
}

/// Per-vertex visibility from an orthographic depth camera: the vertex faces the camera
/// and nothing nearer covers its pixel in the z-buffer.
pub fn visible_vertices(mesh: &Mesh, p: &ViewParams) -> Vec<bool> {
    let n = mesh.vertex_count();
    let d = view_direction(mesh, p);
    // Image basis (u, w) orthogonal to the viewing direction.
    let helper = if d[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = {
        let c = cross(helper, d);
        scale(c, 1.0 / norm(c))
    };
    let w = cross(d, u);
    let proj: Vec<[f64; 3]> = mesh
        .positions
        .iter()
        .map(|&q| [dot(q, u), dot(q, w), dot(q, d)])
        .collect();
    if n == 0 {
        return Vec::new();
    }
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for q in &proj {
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    let h = mesh.mean_edge_length();
    let px = (p.pixel_rel * h).max(f64::MIN_POSITIVE);
    let nx = (((hi[0] - lo[0]) / px).ceil() as usize + 2).min(8192);
    let ny = (((hi[1] - lo[1]) / px).ceil() as usize + 2).min(8192);
    let px = ((hi[0] - lo[0]) / (nx - 2) as f64).max((hi[1] - lo[1]) / (ny - 2) as f64);
    let px = px.max(f64::MIN_POSITIVE);
    let to_pix = |q: &[f64; 3]| ((q[0] - lo[0]) / px, (q[1] - lo[1]) / px);
    let mut zbuf = vec![f64::INFINITY; nx * ny];
    for f in &mesh.faces {
        let a = proj[f[0] as usize];
        let b = proj[f[1] as usize];
        let c = proj[f[2] as usize];
        let (ax, ay) = to_pix(&a);
        let (bx, by) = to_pix(&b);
        let (cx, cy) = to_pix(&c);
        let area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay);
        if area.abs() < 1e-18 {
            continue;
        }
        let x0 = ax.min(bx).min(cx).floor().max(0.0) as usize;
        let x1 = (ax.max(bx).max(cx).ceil() as usize).min(nx - 1);
        let y0 = ay.min(by).min(cy).floor().max(0.0) as usize;
        let y1 = (ay.max(by).max(cy).ceil() as usize).min(ny - 1);
        for iy in y0..=y1 {
            let sy = iy as f64 + 0.5;
            for ix in x0..=x1 {
                let sx = ix as f64 + 0.5;
                let l0 = ((bx - sx) * (cy - sy) - (cx - sx) * (by - sy)) / area;
                let l1 = ((cx - sx) * (ay - sy) - (ax - sx) * (cy - sy)) / area;
                let l2 = 1.0 - l0 - l1;
                if l0 < 0.0 || l1 < 0.0 || l2 < 0.0 {
                    continue;
                }
                let z = l0 * a[2] + l1 * b[2] + l2 * c[2];
                let cell = &mut zbuf[iy * nx + ix];
                if z < *cell {
                    *cell = z;
                }
            }
        }
    }
    let normals = mesh.vertex_normals();
    let tol = p.depth_tol_rel * h;
    (0..n)
        .map(|v| {
            if -dot(normals[v], d) <= p.min_cos {
                return false;
            }
            let (x, y) = to_pix(&proj[v]);
            let ix = (x.floor().max(0.0) as usize).min(nx - 1);
            let iy = (y.floor().max(0.0) as usize).min(ny - 1);
            // The vertex's own pixel; on a silhouette its faces may miss that pixel's
            // centre, then the nearest depth of the neighbouring pixels stands in. (Always
            // taking the neighbours would hide steep front-facing surfaces.)
            let mut zmin = zbuf[iy * nx + ix];
            if zmin.is_infinite() {
                for jy in iy.saturating_sub(1)..=(iy + 1).min(ny - 1) {
                    for jx in ix.saturating_sub(1)..=(ix + 1).min(nx - 1) {
                        zmin = zmin.min(zbuf[jy * nx + jx]);
                    }
                }
            }
            proj[v][2] <= zmin + tol
        })
        .collect()
}

/// The part of `mesh` an orthographic depth camera sees: faces whose three vertices are
/// visible, unused vertices dropped. Returns the partial mesh and `new -> old`.
pub fn visible_part(mesh: &Mesh, p: &ViewParams) -> (Mesh, Vec<u32>) {
    let vis = visible_vertices(mesh, p);
    let faces: Vec<[u32; 3]> = mesh
        .faces
        .iter()
        .filter(|f| f.iter().all(|&v| vis[v as usize]))
        .copied()
        .collect();
    let (part, old) = compact(mesh, &faces);
    let min = (p.min_component_rel * part.vertex_count() as f64).ceil() as usize;
    let (kept, old2) = keep_large_components(&part, min);
    let composed = old2.iter().map(|&i| old[i as usize]).collect();
    (kept, composed)
}

/// Drop connected components (through faces) with fewer than `min_vertices` vertices;
/// returns the mesh and `new -> old`.
pub fn keep_large_components(mesh: &Mesh, min_vertices: usize) -> (Mesh, Vec<u32>) {
    let comp = super::geodesic::components(mesh.vertex_count(), &mesh.faces);
    let ncomp = comp.iter().copied().max().map_or(0, |m| m + 1);
    let mut size = vec![0usize; ncomp];
    for &c in &comp {
        size[c] += 1;
    }
    let faces: Vec<[u32; 3]> = mesh
        .faces
        .iter()
        .filter(|f| size[comp[f[0] as usize]] >= min_vertices)
        .copied()
        .collect();
    compact(mesh, &faces)
}
