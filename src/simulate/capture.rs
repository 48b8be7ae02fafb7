//! A single-view depth camera: rasterise the posed body into a depth image, back-project
//! the pixels, and triangulate neighbouring pixels, cutting at depth jumps. Every frame thus
//! gets its own connectivity, an open boundary and occlusion holes, like a range scan.
//! Each captured vertex remembers the body surface point it came from.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::truth::SurfacePoint;
use crate::mesh::{add, dist, scale, Mesh};
use crate::render::raster::{rasterize, Camera};

/// How the depth camera captures.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CaptureParams {
    /// Image width = height in pixels; sets the vertex count (~10k at the default).
    pub resolution: usize,
    /// Depth noise along the view ray, standard deviation as a fraction of the captured
    /// mesh's mean edge length (0 = none).
    pub noise_edge: f64,
    /// Depth noise along the view ray, standard deviation as a fraction of the depth.
    pub noise_depth: f64,
    /// Number of holes punched into the depth image (discs at random visible pixels).
    pub holes: usize,
    /// Hole radius range, as a fraction of the image size.
    pub hole_radius: (f64, f64),
    /// Pixels are not joined across a depth difference above this many pixel footprints
    /// (a footprint is the pixel's size at that depth, so the cut is relative to depth).
    pub max_jump_px: f64,
    /// Connected pieces with fewer vertices are dropped (stray specks at silhouettes).
    pub min_component: usize,
    /// Output positions are multiplied by this (units or body size; truth unaffected).
    pub scale: f64,
}

impl Default for CaptureParams {
    fn default() -> Self {
        Self {
            resolution: 328,
            noise_edge: 0.0,
            noise_depth: 0.0,
            holes: 0,
            hole_radius: (0.01, 0.03),
            max_jump_px: 3.5,
            min_component: 30,
            scale: 1.0,
        }
    }
}

/// A captured frame.
#[derive(Clone, Debug)]
pub struct Capture {
    /// The scan: vertices in pixel order (row-major), numbered as they are written.
    pub mesh: Mesh,
    /// Per vertex, the body surface point it came from.
    pub truth: Vec<SurfacePoint>,
    /// Per vertex, its pixel `[x, y]`.
    pub pixels: Vec<[u32; 2]>,
}

/// Box–Muller standard normal.
fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Capture `posed` (a body with the template's faces) with `camera`. Deterministic for a
/// given `seed` (noise and holes).
pub fn capture(posed: &Mesh, camera: &Camera, params: &CaptureParams, seed: u64) -> Capture {
    let (w, h) = (params.resolution.max(2), params.resolution.max(2));
    let buf = rasterize(posed, camera, w, h);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut valid: Vec<bool> = (0..w * h).map(|i| buf.hit(i)).collect();

    // Punched holes: discs centred on pixels that see the body.
    if params.holes > 0 {
        let seen: Vec<usize> = (0..w * h).filter(|&i| valid[i]).collect();
        for _ in 0..params.holes {
            if seen.is_empty() {
                break;
            }
            let c = seen[rng.gen_range(0..seen.len())];
            let (lo, hi) = params.hole_radius;
            let r = h as f64 * if hi > lo { rng.gen_range(lo..hi) } else { lo };
            let (cx, cy) = ((c % w) as f64, (c / w) as f64);
            let ri = r.ceil() as i64;
            for dy in -ri..=ri {
                for dx in -ri..=ri {
                    let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                    if x >= 0
                        && y >= 0
                        && (x as usize) < w
                        && (y as usize) < h
                        && ((dx * dx + dy * dy) as f64) <= r * r
                    {
                        valid[y as usize * w + x as usize] = false;
                    }
                }
            }
        }
    }

    // Triangulate 2x2 pixel blocks, winding counter-clockwise as seen from the camera.
    let focal = buf.projection.focal;
    let ok = |tri: [usize; 3]| {
        let z = [buf.depth[tri[0]], buf.depth[tri[1]], buf.depth[tri[2]]];
        let (lo, hi) = (z[0].min(z[1]).min(z[2]), z[0].max(z[1]).max(z[2]));
        hi - lo <= params.max_jump_px * lo / focal
    };
    let mut tris: Vec<[usize; 3]> = Vec::new();
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            let (a, b, c, d) = (
                y * w + x,
                y * w + x + 1,
                (y + 1) * w + x,
                (y + 1) * w + x + 1,
            );
            let v = [valid[a], valid[b], valid[c], valid[d]];
            let mut push = |t: [usize; 3]| {
                if ok(t) {
                    tris.push(t);
                }
            };
            match v {
                [true, true, true, true] => {
                    // Split along the diagonal with the smaller depth difference.
                    if (buf.depth[a] - buf.depth[d]).abs() <= (buf.depth[b] - buf.depth[c]).abs() {
                        push([a, c, d]);
                        push([a, d, b]);
                    } else {
                        push([a, c, b]);
                        push([b, c, d]);
                    }
                }
                [true, true, true, false] => push([a, c, b]),
                [false, true, true, true] => push([b, c, d]),
                [true, false, true, true] => push([a, c, d]),
                [true, true, false, true] => push([a, d, b]),
                _ => {}
            }
        }
    }

    // Keep pixels that are in a large enough connected piece.
    let mut uf = crate::mesh::topology::UnionFind::new(w * h);
    for t in &tris {
        for k in 1..3 {
            uf.union(t[0] as u32, t[k] as u32);
        }
    }
    let mut used = vec![false; w * h];
    for t in &tris {
        for &p in t {
            used[p] = true;
        }
    }
    let mut size = vec![0usize; w * h];
    for (p, &u) in used.iter().enumerate() {
        if u {
            let r = uf.find(p as u32) as usize;
            size[r] += 1;
        }
    }
    let keep: Vec<bool> = (0..w * h)
        .map(|p| used[p] && size[uf.find(p as u32) as usize] >= params.min_component)
        .collect();

    // Number the kept pixels in scan order.
    let mut index = vec![u32::MAX; w * h];
    let mut positions = Vec::new();
    let mut truth = Vec::new();
    let mut pixels = Vec::new();
    for p in 0..w * h {
        if !keep[p] {
            continue;
        }
        index[p] = positions.len() as u32;
        let t = buf.triangle[p] as usize;
        let b = buf.bary[p];
        let f = posed.faces[t];
        let corners = [
            posed.positions[f[0] as usize],
            posed.positions[f[1] as usize],
            posed.positions[f[2] as usize],
        ];
        // The ray's hit: the barycentric point on the posed triangle.
        let q = add(
            add(scale(corners[0], b[0]), scale(corners[1], b[1])),
            scale(corners[2], b[2]),
        );
        let nearest = (0..3)
            .min_by(|&i, &j| dist(q, corners[i]).total_cmp(&dist(q, corners[j])))
            .unwrap_or(0);
        positions.push(q);
        truth.push(SurfacePoint {
            triangle: t as u32,
            bary: b,
            nearest_vertex: f[nearest],
        });
        pixels.push([(p % w) as u32, (p / w) as u32]);
    }
    let faces: Vec<[u32; 3]> = tris
        .iter()
        .filter(|t| keep[t[0]])
        .map(|t| [index[t[0]], index[t[1]], index[t[2]]])
        .collect();
    let mut mesh = Mesh::new(positions, faces);

    // Noise along the view ray (after triangulation: a real sensor's noise does not move
    // pixels sideways).
    if params.noise_edge > 0.0 || params.noise_depth > 0.0 {
        let edge = mesh.mean_edge_length();
        let eye = camera.eye;
        for p in &mut mesh.positions {
            let ray = crate::mesh::sub(*p, eye);
            let depth = crate::mesh::norm(ray);
            let sigma = params.noise_edge * edge + params.noise_depth * depth;
            let n = sigma * gauss(&mut rng);
            *p = add(*p, scale(ray, n / depth.max(1e-300)));
        }
    }
    if params.scale != 1.0 {
        for p in &mut mesh.positions {
            *p = scale(*p, params.scale);
        }
    }
    Capture {
        mesh,
        truth,
        pixels,
    }
}
