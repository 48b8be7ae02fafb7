//! Intrinsic Delaunay triangulation by edge flips (Bobenko & Springborn 2007; Fisher et
//! al. 2006; Sharp & Crane 2020), used by [`OperatorKind::Robust`](super::OperatorKind).
//!
//! The surface's metric (edge lengths) is kept; only the *connectivity* of an intrinsic
//! triangulation over the same vertices changes. An interior edge whose two opposite
//! angles sum to more than pi (negative cotangent weight) is flipped: the two triangles
//! are laid out in the plane and the new edge's length is the distance between the two
//! opposite corners. Repeating until no such edge is left gives the intrinsic Delaunay
//! triangulation, on which every cotangent weight is non-negative, so the operator obeys
//! the maximum principle and heat stays positive.
//!
//! Untidy input is handled conservatively: boundary edges, non-manifold edges (three or
//! more faces), edges between inconsistently oriented faces and edges with a repeated
//! endpoint are never flipped; their weights are left as they are (they may stay
//! negative, which [`IntrinsicTriangulation::negative_weights`] reports).

// Numerical code: `!(x > 0.0)` is deliberate (it is also true for NaN), and index
// loops over several parallel arrays read better than zipped iterators.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use super::{half_cotangents, FaceLengths};
use crate::mesh::Mesh;
use std::collections::HashMap;

/// Sentinel for "no face" in an edge record.
const NONE: usize = usize::MAX;

/// An intrinsic triangulation: faces over the input vertices with their own lengths.
#[derive(Clone, Debug)]
pub struct IntrinsicTriangulation {
    /// Faces (vertex indices), after flips.
    pub faces: Vec<[u32; 3]>,
    /// Edge lengths per face, `lengths[f][c]` opposite corner `c`.
    pub lengths: Vec<FaceLengths>,
    /// Number of flips done.
    pub flips: usize,
    /// Interior edges that stayed non-Delaunay because they could not be flipped.
    pub negative_weights: usize,
}

#[derive(Clone, Copy)]
struct Edge {
    len: f64,
    /// (face, corner opposite the edge) for up to two faces.
    side: [(usize, usize); 2],
    flippable: bool,
}

impl IntrinsicTriangulation {
    /// Flip `mesh` to its intrinsic Delaunay triangulation.
    pub fn delaunay(mesh: &Mesh) -> Self {
        let mut faces = mesh.faces.clone();
        let nf = faces.len();
        let mut face_edge = vec![[0usize; 3]; nf];
        let mut edges: Vec<Edge> = Vec::with_capacity(nf * 3 / 2 + 8);
        let mut key_to_edge: HashMap<(u32, u32), usize> = HashMap::with_capacity(nf * 2);
        let mut multiplicity: HashMap<(u32, u32), u32> = HashMap::with_capacity(nf * 2);
        for f in &faces {
            for c in 0..3 {
                let (a, b) = (f[(c + 1) % 3], f[(c + 2) % 3]);
                *multiplicity.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        for (fi, f) in faces.iter().enumerate() {
            for c in 0..3 {
                let (a, b) = (f[(c + 1) % 3], f[(c + 2) % 3]);
                let key = (a.min(b), a.max(b));
                let pa = mesh.positions[a as usize];
                let pb = mesh.positions[b as usize];
                let len = crate::mesh::dist(pa, pb);
                let manifold = multiplicity[&key] == 2 && a != b;
                if manifold {
                    if let Some(&e) = key_to_edge.get(&key) {
                        edges[e].side[1] = (fi, c);
                        face_edge[fi][c] = e;
                        continue;
                    }
                    key_to_edge.insert(key, edges.len());
                }
                face_edge[fi][c] = edges.len();
                edges.push(Edge {
                    len,
                    side: [(fi, c), (NONE, 0)],
                    flippable: manifold,
                });
            }
        }
        // Orientation check: a flippable edge must be traversed in opposite directions.
        for e in edges.iter_mut() {
            if !e.flippable {
                continue;
            }
            let (f1, c1) = e.side[0];
            let (f2, c2) = e.side[1];
            let a1 = faces[f1][(c1 + 1) % 3];
            let a2 = faces[f2][(c2 + 1) % 3];
            if f1 == f2 || a1 == a2 {
                e.flippable = false;
            }
        }

        let face_len = |faces_e: &[usize; 3], edges: &[Edge]| -> FaceLengths {
            [
                edges[faces_e[0]].len,
                edges[faces_e[1]].len,
                edges[faces_e[2]].len,
            ]
        };
        let weight = |e: usize, edges: &[Edge], face_edge: &[[usize; 3]]| -> Option<f64> {
            let ed = &edges[e];
            let mut w = 0.0;
            for &(f, c) in &ed.side {
                if f == NONE {
                    continue;
                }
                w += half_cotangents(face_len(&face_edge[f], edges))?[c];
            }
            Some(w)
        };

        let mut stack: Vec<usize> = (0..edges.len()).filter(|&e| edges[e].flippable).collect();
        let mut in_stack = vec![false; edges.len()];
        for &e in &stack {
            in_stack[e] = true;
        }
        let max_flips = 20 * edges.len() + 100;
        let mut flips = 0;
        while let Some(e) = stack.pop() {
            in_stack[e] = false;
            if !edges[e].flippable || flips >= max_flips {
                continue;
            }
            let Some(w) = weight(e, &edges, &face_edge) else {
                continue;
            };
            // Relative tolerance: cospherical quads (w ~ 0) must not flip back and forth.
            if w >= -1e-12 {
                continue;
            }
            let (f1, c1) = edges[e].side[0];
            let (f2, c2) = edges[e].side[1];
            let k = faces[f1][c1];
            let a = faces[f1][(c1 + 1) % 3];
            let b = faces[f1][(c1 + 2) % 3];
            let l = faces[f2][c2];
            debug_assert_eq!(faces[f2][(c2 + 1) % 3], b);
            let e_bk = face_edge[f1][(c1 + 1) % 3]; // opposite a in f1
            let e_ka = face_edge[f1][(c1 + 2) % 3]; // opposite b in f1
            let e_al = face_edge[f2][(c2 + 1) % 3]; // opposite b in f2
            let e_lb = face_edge[f2][(c2 + 2) % 3]; // opposite a in f2
            let outer = [e_bk, e_ka, e_al, e_lb];
            let distinct =
                (0..4).all(|i| outer[i] != e && (i + 1..4).all(|j| outer[i] != outer[j]));
            if !distinct || k == l {
                continue;
            }
            // Lay out: a = (0, 0), b = (len, 0), k above, l below.
            let lab = edges[e].len;
            let place = |la: f64, lb: f64| -> (f64, f64) {
                let x = (lab * lab + la * la - lb * lb) / (2.0 * lab);
                let y = (la * la - x * x).max(0.0).sqrt();
                (x, y)
            };
            let (xk, yk) = place(edges[e_ka].len, edges[e_bk].len);
            let (xl, yl) = place(edges[e_al].len, edges[e_lb].len);
            let new_len = ((xk - xl).powi(2) + (yk + yl).powi(2)).sqrt();
            if !(new_len > 0.0) || !new_len.is_finite() {
                continue;
            }
            // New faces f1 = [k, a, l], f2 = [l, b, k].
            faces[f1] = [k, a, l];
            faces[f2] = [l, b, k];
            face_edge[f1] = [e_al, e, e_ka];
            face_edge[f2] = [e_bk, e, e_lb];
            edges[e].len = new_len;
            edges[e].side = [(f1, 1), (f2, 1)];
            let mut relink = |x: usize, old: (usize, usize), new: (usize, usize)| {
                for s in edges[x].side.iter_mut() {
                    if *s == old {
                        *s = new;
                        return;
                    }
                }
            };
            relink(e_al, (f2, (c2 + 1) % 3), (f1, 0));
            relink(e_ka, (f1, (c1 + 2) % 3), (f1, 2));
            relink(e_bk, (f1, (c1 + 1) % 3), (f2, 0));
            relink(e_lb, (f2, (c2 + 2) % 3), (f2, 2));
            flips += 1;
            for x in outer {
                if edges[x].flippable && !in_stack[x] {
                    in_stack[x] = true;
                    stack.push(x);
                }
            }
        }
        let negative_weights = (0..edges.len())
            .filter(|&e| edges[e].side[1].0 != NONE)
            .filter(|&e| weight(e, &edges, &face_edge).is_some_and(|w| w < -1e-12))
            .count();
        let lengths = face_edge.iter().map(|fe| face_len(fe, &edges)).collect();
        Self {
            faces,
            lengths,
            flips,
            negative_weights,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn flips_a_thin_quad() {
        // Two triangles sharing a long diagonal of a rhombus: both opposite angles obtuse.
        let m = Mesh::new(
            vec![
                [0.0, 0.0, 0.0],
                [4.0, 0.0, 0.0],
                [2.0, 0.5, 0.0],
                [2.0, -0.5, 0.0],
            ],
            vec![[0, 1, 2], [1, 0, 3]],
        );
        let idt = IntrinsicTriangulation::delaunay(&m);
        assert_eq!(idt.flips, 1);
        assert_eq!(idt.negative_weights, 0);
        // new diagonal joins 2 and 3: length 1
        let has_short = idt
            .lengths
            .iter()
            .flatten()
            .any(|l| (l - 1.0).abs() < 1e-12);
        assert!(has_short);
        // area preserved
        let a: f64 = idt
            .lengths
            .iter()
            .map(|l| 0.5 * super::super::double_area_from_lengths(*l))
            .sum();
        assert!((a - m.total_area()).abs() < 1e-12);
    }

    #[test]
    fn delaunay_sphere_is_unchanged() {
        let m = shapes::icosphere(2);
        let idt = IntrinsicTriangulation::delaunay(&m);
        assert_eq!(idt.flips, 0);
    }
}
