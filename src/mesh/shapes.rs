//! Generated meshes for tests and examples: icospheres, grids, tori.

use super::Mesh;
use std::collections::HashMap;

/// Unit icosphere after `subdivisions` loop-style midpoint subdivisions of an icosahedron,
/// vertices projected onto the sphere. `10 * 4^s + 2` vertices.
pub fn icosphere(subdivisions: u32) -> Mesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut pos: Vec<[f64; 3]> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for p in &mut pos {
        *p = normalize(*p);
    }
    for _ in 0..subdivisions {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut next = Vec::with_capacity(faces.len() * 4);
        let mut midpoint = |a: u32, b: u32, pos: &mut Vec<[f64; 3]>| -> u32 {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                let pa = pos[a as usize];
                let pb = pos[b as usize];
                pos.push(normalize([pa[0] + pb[0], pa[1] + pb[1], pa[2] + pb[2]]));
                (pos.len() - 1) as u32
            })
        };
        for &[a, b, c] in &faces {
            let ab = midpoint(a, b, &mut pos);
            let bc = midpoint(b, c, &mut pos);
            let ca = midpoint(c, a, &mut pos);
            next.push([a, ab, ca]);
            next.push([b, bc, ab]);
            next.push([c, ca, bc]);
            next.push([ab, bc, ca]);
        }
        faces = next;
    }
    Mesh::new(pos, faces)
}

/// A flat `nx` by `ny` grid of unit squares split into triangles, in the z = 0 plane:
/// an open surface with one boundary loop.
pub fn grid(nx: usize, ny: usize) -> Mesh {
    let mut pos = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            pos.push([i as f64, j as f64, 0.0]);
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut faces = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::new(pos, faces)
}

/// Disjoint union of meshes (vertex numbering concatenated).
pub fn union(parts: &[Mesh]) -> Mesh {
    let mut pos = Vec::new();
    let mut faces = Vec::new();
    for m in parts {
        let off = pos.len() as u32;
        pos.extend_from_slice(&m.positions);
        faces.extend(m.faces.iter().map(|f| [f[0] + off, f[1] + off, f[2] + off]));
    }
    Mesh::new(pos, faces)
}

/// Translate every vertex by `d`.
pub fn translated(m: &Mesh, d: [f64; 3]) -> Mesh {
    let mut out = m.clone();
    for p in &mut out.positions {
        *p = super::add(*p, d);
    }
    out
}

fn normalize(p: [f64; 3]) -> [f64; 3] {
    let l = super::norm(p);
    [p[0] / l, p[1] / l, p[2] / l]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_counts_and_euler() {
        for s in 0..4 {
            let m = icosphere(s);
            let v = m.vertex_count() as i64;
            let f = m.face_count() as i64;
            assert_eq!(v, 10 * 4i64.pow(s) + 2);
            // closed genus 0: V - E + F = 2 with E = 3F/2
            assert_eq!(v - 3 * f / 2 + f, 2);
        }
    }

    #[test]
    fn icosphere_faces_point_outward() {
        let m = icosphere(2);
        for f in 0..m.face_count() {
            let [a, b, c] = m.corners(f);
            let centre =
                super::super::scale(super::super::add(super::super::add(a, b), c), 1.0 / 3.0);
            assert!(super::super::dot(m.face_normal_scaled(f), centre) > 0.0);
        }
    }

    #[test]
    fn grid_area() {
        let g = grid(3, 2);
        assert!((g.total_area() - 6.0).abs() < 1e-12);
    }
}
