//! Shared helpers of the matcher tests: pairs with ground truth (partial views, shuffles,
//! scalings, bends), a spectrum (the crate's solver, or a dense solve for small meshes
//! while the solver is not there), and precision figures.
#![allow(dead_code)]

use hkt_track::hkt::{self, MatchParams, Matching, Shape};
use hkt_track::mesh::{cross, dot, norm, sub, Mesh};
use hkt_track::spectrum::{self, EigenParams, Spectrum};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Lowest `k` eigenpairs, cached under `$HKT_SPECTRUM_CACHE` when that is set (the
/// real-data runs solve the same meshes again and again).
pub fn spectrum_of(mesh: &Mesh, k: usize) -> Spectrum {
    let Ok(dir) = std::env::var("HKT_SPECTRUM_CACHE") else {
        return spectrum_uncached(mesh, k);
    };
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |x: u64| {
        h ^= x;
        h = h.wrapping_mul(0x100000001b3);
    };
    eat(k as u64);
    for p in &mesh.positions {
        for c in p {
            eat(c.to_bits());
        }
    }
    for f in &mesh.faces {
        for c in f {
            eat(*c as u64);
        }
    }
    let path = std::path::Path::new(&dir).join(format!("{h:016x}.bin"));
    let n = mesh.vertex_count();
    if let Ok(bytes) = std::fs::read(&path) {
        let v: Vec<f64> = bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        if v.len() == k + n * k + n {
            return Spectrum {
                eigenvalues: v[..k].to_vec(),
                eigenvectors: faer::Mat::from_fn(n, k, |i, j| v[k + j * n + i]),
                mass: v[k + n * k..].to_vec(),
            };
        }
    }
    let s = spectrum_uncached(mesh, k);
    let mut out = Vec::with_capacity(8 * (k + n * k + n));
    for &x in &s.eigenvalues {
        out.extend_from_slice(&x.to_le_bytes());
    }
    for j in 0..k {
        for i in 0..n {
            out.extend_from_slice(&s.eigenvectors[(i, j)].to_le_bytes());
        }
    }
    for &x in &s.mass {
        out.extend_from_slice(&x.to_le_bytes());
    }
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(&path, out);
    s
}

/// Lowest `k` eigenpairs: the crate's solver; a dense solve (n <= 4000) if it is not built.
pub fn spectrum_uncached(mesh: &Mesh, k: usize) -> Spectrum {
    let p = EigenParams {
        k,
        ..EigenParams::default()
    };
    match spectrum::solve(mesh, &p, None) {
        Ok((s, _)) => s,
        Err(spectrum::SpectrumError::NotBuilt) => dense_spectrum(mesh, k),
        Err(e) => panic!("eigensolve failed: {e}"),
    }
}

/// Dense generalised eigensolve of (L, M) via `M^-1/2 L M^-1/2` (small meshes only).
pub fn dense_spectrum(mesh: &Mesh, k: usize) -> Spectrum {
    use hkt_track::spectrum::{MassKind, OperatorKind};
    let n = mesh.vertex_count();
    assert!(
        n <= 4000,
        "dense fallback is for small meshes ({n} vertices)"
    );
    let ops = hkt_track::operators::build(mesh, OperatorKind::Cotan, MassKind::Barycentric);
    let l = ops.stiffness.to_dense();
    let m = ops.mass.clone();
    let s: Vec<f64> = m.iter().map(|x| 1.0 / x.sqrt()).collect();
    let a = faer::Mat::<f64>::from_fn(n, n, |i, j| l[(i, j)] * s[i] * s[j]);
    let evd = a.self_adjoint_eigen(faer::Side::Lower).expect("dense eig");
    let u = evd.U();
    let vals: Vec<f64> = (0..k).map(|i| evd.S()[i]).collect();
    let vecs = faer::Mat::<f64>::from_fn(n, k, |i, j| u[(i, j)] * s[i]);
    Spectrum {
        eigenvalues: vals,
        eigenvectors: vecs,
        mass: m,
    }
}

/// Load a mesh file with the crate's loader.
pub fn load(path: &str) -> Mesh {
    hkt_track::mesh::io::load(std::path::Path::new(path))
        .unwrap_or_else(|e| panic!("{path}: {e}"))
        .mesh
}

/// Keep the faces listed, drop unused vertices; `source_index` of the result = the
/// index of the vertex in `m` (i.e. in `m`'s own numbering).
pub fn submesh(m: &Mesh, keep_face: &[bool]) -> Mesh {
    let mut map = vec![u32::MAX; m.vertex_count()];
    let mut pos = Vec::new();
    let mut src = Vec::new();
    let mut faces = Vec::new();
    for (f, &k) in m.faces.iter().zip(keep_face) {
        if !k {
            continue;
        }
        let mut nf = [0u32; 3];
        for c in 0..3 {
            let v = f[c] as usize;
            if map[v] == u32::MAX {
                map[v] = pos.len() as u32;
                pos.push(m.positions[v]);
                src.push(v as u32);
            }
            nf[c] = map[v];
        }
        faces.push(nf);
    }
    Mesh {
        positions: pos,
        faces,
        source_index: src,
    }
}

/// Largest connected component (by faces sharing vertices).
pub fn largest_component(m: &Mesh) -> Mesh {
    let (count, label) = hkt_track::mesh::topology::components(m);
    let mut size = vec![0usize; count];
    for &l in &label {
        size[l as usize] += 1;
    }
    let big = (0..count).max_by_key(|&c| size[c]).unwrap();
    let keep: Vec<bool> = m
        .faces
        .iter()
        .map(|f| label[f[0] as usize] as usize == big)
        .collect();
    compose_sources(m, submesh(m, &keep))
}

/// `sub`'s source indices point into `m`; make them point into `m`'s own source.
fn compose_sources(m: &Mesh, sub: Mesh) -> Mesh {
    Mesh {
        source_index: sub
            .source_index
            .iter()
            .map(|&s| m.source_index[s as usize])
            .collect(),
        ..sub
    }
}

/// A single-view scan of `m` seen along `view` (the evaluation's z-buffer depth camera,
/// `hkt_track::eval::perturb::visible_part`), components under 2 % dropped; `source_index` refers to
/// `m`'s numbering.
pub fn single_view(m: &Mesh, view: [f64; 3]) -> Mesh {
    let vp = hkt_track::eval::perturb::ViewParams {
        direction: Some(view),
        ..Default::default()
    };
    let (part, old) = hkt_track::eval::perturb::visible_part(m, &vp);
    let part = Mesh {
        source_index: old.iter().map(|&o| m.source_index[o as usize]).collect(),
        ..part
    };
    drop_small_components(&part, 0.02)
}

/// Drop connected components with fewer than `min_frac` of the vertices.
pub fn drop_small_components(m: &Mesh, min_frac: f64) -> Mesh {
    let n = m.vertex_count();
    let (count, label) = hkt_track::mesh::topology::components(m);
    let mut size = vec![0usize; count];
    for &l in &label {
        size[l as usize] += 1;
    }
    let keep: Vec<bool> = m
        .faces
        .iter()
        .map(|f| size[label[f[0] as usize] as usize] as f64 >= min_frac * n as f64)
        .collect();
    compose_sources(m, submesh(m, &keep))
}

/// A single-view scan of `m` seen along `view` (orthographic depth camera with a
/// z-buffer of `res x res` pixels over the bounding square): the faces that face the
/// camera and are not hidden. `source_index` refers to `m`'s numbering.
pub fn single_view_faces(m: &Mesh, view: [f64; 3], res: usize) -> Mesh {
    let vd = {
        let l = norm(view);
        [view[0] / l, view[1] / l, view[2] / l]
    };
    // Camera frame: depth along vd, image axes u, w.
    let up = if vd[1].abs() < 0.9 {
        [0.0, 1.0, 0.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let u = {
        let c = cross(up, vd);
        let l = norm(c);
        [c[0] / l, c[1] / l, c[2] / l]
    };
    let w = cross(vd, u);
    let proj: Vec<[f64; 3]> = m
        .positions
        .iter()
        .map(|&p| [dot(p, u), dot(p, w), dot(p, vd)])
        .collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &proj {
        for i in 0..2 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    let ext = (hi[0] - lo[0]).max(hi[1] - lo[1]) * 1.0001;
    let px = |x: f64, i: usize| (x - lo[i]) / ext * res as f64;
    let mut depth = vec![f64::INFINITY; res * res];
    // The camera looks along +vd from -infinity: smaller depth = closer.
    let raster = |f: &[u32; 3], mut cb: Box<dyn FnMut(usize, f64) + '_>| {
        let p: Vec<[f64; 3]> = f.iter().map(|&v| proj[v as usize]).collect();
        let q: Vec<[f64; 2]> = p.iter().map(|x| [px(x[0], 0), px(x[1], 1)]).collect();
        let x0 = q
            .iter()
            .map(|x| x[0])
            .fold(f64::INFINITY, f64::min)
            .floor()
            .max(0.0) as usize;
        let x1 = (q
            .iter()
            .map(|x| x[0])
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil() as usize)
            .min(res - 1);
        let y0 = q
            .iter()
            .map(|x| x[1])
            .fold(f64::INFINITY, f64::min)
            .floor()
            .max(0.0) as usize;
        let y1 = (q
            .iter()
            .map(|x| x[1])
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil() as usize)
            .min(res - 1);
        let den =
            (q[1][1] - q[2][1]) * (q[0][0] - q[2][0]) + (q[2][0] - q[1][0]) * (q[0][1] - q[2][1]);
        if den.abs() < 1e-14 {
            return;
        }
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (sx, sy) = (x as f64 + 0.5, y as f64 + 0.5);
                let l0 = ((q[1][1] - q[2][1]) * (sx - q[2][0])
                    + (q[2][0] - q[1][0]) * (sy - q[2][1]))
                    / den;
                let l1 = ((q[2][1] - q[0][1]) * (sx - q[2][0])
                    + (q[0][0] - q[2][0]) * (sy - q[2][1]))
                    / den;
                let l2 = 1.0 - l0 - l1;
                if l0 >= 0.0 && l1 >= 0.0 && l2 >= 0.0 {
                    cb(y * res + x, l0 * p[0][2] + l1 * p[1][2] + l2 * p[2][2]);
                }
            }
        }
    };
    let facing: Vec<bool> = (0..m.face_count())
        .map(|f| dot(m.face_normal_scaled(f), vd) < 0.0)
        .collect();
    for (fi, f) in m.faces.iter().enumerate() {
        if facing[fi] {
            raster(
                f,
                Box::new(|i, z| {
                    if z < depth[i] {
                        depth[i] = z;
                    }
                }),
            );
        }
    }
    let tol = 1.5 * m.mean_edge_length();
    let keep: Vec<bool> = m
        .faces
        .iter()
        .enumerate()
        .map(|(fi, f)| {
            if !facing[fi] {
                return false;
            }
            // Visible if its centroid is not behind the z-buffer.
            let c: Vec<f64> = (0..3)
                .map(|i| f.iter().map(|&v| proj[v as usize][i]).sum::<f64>() / 3.0)
                .collect();
            let (x, y) = (px(c[0], 0) as usize, px(c[1], 1) as usize);
            let (x, y) = (x.min(res - 1), y.min(res - 1));
            c[2] <= depth[y * res + x] + tol
        })
        .collect();
    let sub_m = submesh(m, &keep);
    let sub_m = Mesh {
        source_index: sub_m
            .source_index
            .iter()
            .map(|&s| m.source_index[s as usize])
            .collect(),
        ..sub_m
    };
    drop_small_components(&sub_m, 0.02)
}

/// Shuffle the vertex order (seeded), keeping `source_index` attached to its vertex.
pub fn shuffled(m: &Mesh, seed: u64) -> Mesh {
    let n = m.vertex_count();
    let mut perm: Vec<usize> = (0..n).collect();
    perm.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    // perm[new] = old
    let mut inv = vec![0u32; n];
    for (new, &old) in perm.iter().enumerate() {
        inv[old] = new as u32;
    }
    Mesh {
        positions: perm.iter().map(|&o| m.positions[o]).collect(),
        source_index: perm.iter().map(|&o| m.source_index[o]).collect(),
        faces: m
            .faces
            .iter()
            .map(|f| [inv[f[0] as usize], inv[f[1] as usize], inv[f[2] as usize]])
            .collect(),
    }
}

/// Uniform scale about the origin.
pub fn scaled(m: &Mesh, s: f64) -> Mesh {
    Mesh {
        positions: m
            .positions
            .iter()
            .map(|p| [p[0] * s, p[1] * s, p[2] * s])
            .collect(),
        ..m.clone()
    }
}

/// Mirror image (x -> -x) with faces re-wound so normals stay outward.
pub fn mirrored(m: &Mesh) -> Mesh {
    Mesh {
        positions: m.positions.iter().map(|p| [-p[0], p[1], p[2]]).collect(),
        faces: m.faces.iter().map(|f| [f[0], f[2], f[1]]).collect(),
        source_index: m.source_index.clone(),
    }
}

/// A smooth isometric-ish bend: rotate about the z axis by an angle growing with y
/// (a bend of the upper part by up to `angle` radians).
pub fn bent(m: &Mesh, angle: f64) -> Mesh {
    let (lo, hi) = m.bounding_box().unwrap();
    let mid = 0.5 * (lo[1] + hi[1]);
    let h = hi[1] - lo[1];
    Mesh {
        positions: m
            .positions
            .iter()
            .map(|p| {
                let s = ((p[1] - mid) / (0.5 * h)).clamp(0.0, 1.0);
                let a = angle * s * s;
                let (c, sn) = (a.cos(), a.sin());
                let (x, y) = (p[0], p[1] - mid);
                [c * x - sn * y, sn * x + c * y + mid, p[2]]
            })
            .collect(),
        ..m.clone()
    }
}

/// Precision figures of a matching of `a` and `b` whose `source_index` both refer to the
/// vertices of `full`; errors are Euclidean distances on `full` over `sqrt(area(full))`.
#[derive(Debug, Clone, Copy)]
pub struct Score {
    pub matches: usize,
    pub correct5: usize,
    pub precision5: f64,
    pub precision10: f64,
    pub hallucinated: f64,
    pub mean_error: f64,
}

pub fn score(full: &Mesh, a: &Shape, b: &Shape, m: &Matching) -> Score {
    let unit = full.total_area().sqrt();
    let mut in_b = vec![false; full.vertex_count()];
    for &s in &b.mesh.source_index {
        in_b[s as usize] = true;
    }
    let (mut c5, mut c10, mut hall, mut err) = (0, 0, 0, 0.0);
    for x in &m.matches {
        let sa = a.mesh.source_index[x.a] as usize;
        let sb = b.mesh.source_index[x.b] as usize;
        let e = hkt_track::mesh::dist(full.positions[sa], full.positions[sb]) / unit;
        err += e;
        if e <= 0.05 {
            c5 += 1;
        }
        if e <= 0.10 {
            c10 += 1;
        }
        if !in_b[sa] {
            hall += 1;
        }
    }
    let n = m.matches.len().max(1) as f64;
    Score {
        matches: m.matches.len(),
        correct5: c5,
        precision5: c5 as f64 / n,
        precision10: c10 as f64 / n,
        hallucinated: hall as f64 / n,
        mean_error: err / n,
    }
}

/// Spectrum (k pairs), the Dirichlet spectrum the parameters ask for, features.
pub fn prepare(m: &Mesh, k: usize, p: &MatchParams) -> Shape {
    let eigen = hkt_track::spectrum::EigenParams {
        k,
        ..Default::default()
    };
    let d = hkt_track::features::boundary::dirichlet_for(m, &eigen, &p.features)
        .unwrap()
        .map(|x| x.0);
    hkt::prepare_shape_mixed(m.clone(), spectrum_of(m, k), d, p).unwrap()
}

/// Prepare both shapes and match them.
pub fn run_pair(a: &Mesh, b: &Mesh, k: usize, p: &MatchParams) -> (Shape, Shape, Matching) {
    let sa = prepare(a, k, p);
    let sb = prepare(b, k, p);
    let m = hkt::match_shapes(&sa, &sb, p).unwrap();
    (sa, sb, m)
}

/// Mean vector of the mesh (for cuts).
pub fn centroid(m: &Mesh) -> [f64; 3] {
    let n = m.vertex_count() as f64;
    let mut c = [0.0; 3];
    for p in &m.positions {
        for i in 0..3 {
            c[i] += p[i] / n;
        }
    }
    c
}

/// Keep faces whose centroid has `dot(p - c, dir) >= offset` (a half-space cut).
pub fn half_space(m: &Mesh, dir: [f64; 3], offset: f64) -> Mesh {
    let c = centroid(m);
    let keep: Vec<bool> = (0..m.face_count())
        .map(|f| {
            let k = m.corners(f);
            let fc = [
                (k[0][0] + k[1][0] + k[2][0]) / 3.0,
                (k[0][1] + k[1][1] + k[2][1]) / 3.0,
                (k[0][2] + k[1][2] + k[2][2]) / 3.0,
            ];
            dot(sub(fc, c), dir) >= offset
        })
        .collect();
    let s = submesh(m, &keep);
    let s = Mesh {
        source_index: s
            .source_index
            .iter()
            .map(|&x| m.source_index[x as usize])
            .collect(),
        ..s
    };
    largest_component(&s)
}
