//! Cotangent Laplace–Beltrami stiffness matrix and lumped mass matrix.
//!
//! Conventions follow libigl so users can compare numbers one to one:
//!
//! * [`stiffness`] returns `L = -igl::cotmatrix(V, F)`: symmetric positive semi-definite,
//!   off-diagonal `L_ij = -1/2 (cot a_ij + cot b_ij)`, diagonal `L_ii = -sum_j L_ij`, stored
//!   in full (both triangles) as a faer CSC matrix. Rows sum to zero, so constants on each
//!   connected component are in the null space: every component gets its own zero
//!   eigenvalue.
//! * [`lumped_mass`] returns the diagonal of `igl::massmatrix(V, F, type)`: barycentric (one
//!   third of each incident triangle) or mixed Voronoi (Meyer et al. 2003, libigl's
//!   `MASSMATRIX_TYPE_VORONOI`, which splits obtuse triangles 1/2, 1/4, 1/4).
//!
//! Both are computed from edge lengths only (as libigl does), which is also what lets the
//! robust variant ([`OperatorKind::Robust`]) reuse the same formulas on an *intrinsic*
//! Delaunay triangulation: see [`intrinsic`]. Plain cotangent weights go negative on
//! obtuse triangles (an edge whose two opposite angles sum to more than pi), which breaks
//! the maximum principle and can give spurious negative "heat"; the intrinsic Delaunay
//! triangulation of the same surface has all weights non-negative.
//!
//! Faces with zero area (or lengths that violate the triangle inequality) contribute
//! nothing: their cotangents are undefined and libigl would produce inf/NaN there.
//!
//! ```
//! use hkt_track::mesh::shapes;
//! use hkt_track::operators::{lumped_mass, stiffness, MassKind, OperatorKind};
//! let m = shapes::icosphere(2);
//! let l = stiffness(&m, OperatorKind::Cotan);
//! let mass = lumped_mass(&m, MassKind::Barycentric);
//! assert_eq!(l.nrows(), m.vertex_count());
//! // total mass equals the surface area
//! let area: f64 = mass.iter().sum();
//! assert!((area - m.total_area()).abs() < 1e-12);
//! ```

// Numerical code: `!(x > 0.0)` is deliberate (it is also true for NaN), and index
// loops over several parallel arrays read better than zipped iterators.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod intrinsic;
pub mod matrix_market;

use crate::mesh::{dist, Mesh};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};

pub use crate::spectrum::{MassKind, OperatorKind};

/// Edge lengths of one triangle, `l[i]` opposite corner `i` (libigl's `edge_lengths` order).
pub type FaceLengths = [f64; 3];

/// Edge lengths of every face of `mesh`, `l[i]` opposite corner `i`.
pub fn edge_lengths(mesh: &Mesh) -> Vec<FaceLengths> {
    (0..mesh.face_count())
        .map(|f| {
            let [a, b, c] = mesh.corners(f);
            [dist(b, c), dist(c, a), dist(a, b)]
        })
        .collect()
}

/// Twice the area of a triangle with side lengths `l`, by Kahan's stable Heron formula
/// (the same one libigl's `doublearea` uses for lengths). Zero if the lengths do not
/// form a triangle.
pub fn double_area_from_lengths(l: FaceLengths) -> f64 {
    let mut s = l;
    // sort descending: a >= b >= c
    s.sort_by(|x, y| y.partial_cmp(x).unwrap_or(std::cmp::Ordering::Equal));
    let [a, b, c] = s;
    let arg = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
    if arg.is_nan() || arg <= 0.0 {
        0.0
    } else {
        0.5 * arg.sqrt()
    }
}

/// Half-cotangents of the three corner angles, `[0.5 cot A0, 0.5 cot A1, 0.5 cot A2]`,
/// or `None` for a degenerate triangle. Corner `i`'s half-cotangent is the weight of the
/// edge opposite it (libigl `cotmatrix_entries`).
#[inline]
pub fn half_cotangents(l: FaceLengths) -> Option<[f64; 3]> {
    let dbl_a = double_area_from_lengths(l);
    if !(dbl_a > 0.0) || !dbl_a.is_finite() {
        return None;
    }
    let l2 = [l[0] * l[0], l[1] * l[1], l[2] * l[2]];
    // cot A_i = (l_j^2 + l_k^2 - l_i^2) / (4 area) = (...) / (2 dblA); half of it:
    let d = 4.0 * dbl_a;
    Some([
        (l2[1] + l2[2] - l2[0]) / d,
        (l2[2] + l2[0] - l2[1]) / d,
        (l2[0] + l2[1] - l2[2]) / d,
    ])
}

/// Assemble the PSD stiffness from per-face lengths over `faces` (n vertices).
///
/// Column by column, without a global sort: each vertex collects the weights of its
/// edges (one per face corner, so an interior edge twice), sorts its dozen or so
/// entries, sums duplicates and puts the diagonal (the sum of its edge weights, in face
/// order) in place. faer's triplet constructor did the same through a sort of all 12 F
/// triplets: 6-9 ms of an 11.6k-vertex solve's ~190 ms. Off-diagonal entries are the
/// same bits as before (a sum of two terms does not depend on their order).
pub fn stiffness_from_lengths(
    n: usize,
    faces: &[[u32; 3]],
    lengths: &[FaceLengths],
) -> SparseColMat<usize, f64> {
    // Pass 1: per-vertex count of edge entries (both directions), and the diagonal.
    let mut count = vec![0usize; n + 1];
    let mut diag = vec![0.0f64; n];
    let weights: Vec<Option<[f64; 3]>> = lengths.iter().map(|l| half_cotangents(*l)).collect();
    for (i, j, w) in edge_weights(faces, &weights) {
        count[i] += 1;
        count[j] += 1;
        diag[i] += w;
        diag[j] += w;
    }
    // Offsets of each vertex's edge entries.
    let mut start = vec![0usize; n + 1];
    for v in 0..n {
        start[v + 1] = start[v] + count[v];
    }
    let mut fill = start.clone();
    let mut entries: Vec<(usize, f64)> = vec![(0, 0.0); start[n]];
    for (i, j, w) in edge_weights(faces, &weights) {
        entries[fill[i]] = (j, -w);
        fill[i] += 1;
        entries[fill[j]] = (i, -w);
        fill[j] += 1;
    }
    // Pass 2: each column sorted, duplicates summed, the diagonal inserted.
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::with_capacity(start[n] / 2 + n);
    let mut values = Vec::with_capacity(start[n] / 2 + n);
    col_ptr.push(0);
    for v in 0..n {
        let col = &mut entries[start[v]..start[v + 1]];
        col.sort_unstable_by_key(|e| e.0);
        // A vertex without edges (isolated) has no diagonal entry either.
        let mut diag_done = count[v] == 0;
        let mut k = 0;
        while k < col.len() {
            let (r, mut w) = col[k];
            k += 1;
            while k < col.len() && col[k].0 == r {
                w += col[k].1;
                k += 1;
            }
            if !diag_done && r > v {
                row_idx.push(v);
                values.push(diag[v]);
                diag_done = true;
            }
            row_idx.push(r);
            values.push(w);
        }
        if !diag_done {
            row_idx.push(v);
            values.push(diag[v]);
        }
        col_ptr.push(row_idx.len());
    }
    SparseColMat::new(
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx),
        values,
    )
}

/// The edges of every valid face with their weights, `(i, j, w)` in face and corner order:
/// the edge opposite corner c joins corners c+1 and c+2 and weighs c's half-cotangent.
fn edge_weights<'a>(
    faces: &'a [[u32; 3]],
    weights: &'a [Option<[f64; 3]>],
) -> impl Iterator<Item = (usize, usize, f64)> + 'a {
    faces
        .iter()
        .zip(weights)
        .filter_map(|(f, hc)| hc.map(|hc| (f, hc)))
        .flat_map(|(f, hc)| {
            (0..3).map(move |c| (f[(c + 1) % 3] as usize, f[(c + 2) % 3] as usize, hc[c]))
        })
        .filter(|&(i, j, _)| i != j)
}

/// Lumped mass (diagonal) from per-face lengths.
pub fn mass_from_lengths(
    n: usize,
    faces: &[[u32; 3]],
    lengths: &[FaceLengths],
    kind: MassKind,
) -> Vec<f64> {
    let mut m = vec![0.0; n];
    for (f, l) in faces.iter().zip(lengths) {
        let dbl_a = double_area_from_lengths(*l);
        if !(dbl_a > 0.0) || !dbl_a.is_finite() {
            continue;
        }
        let q = match kind {
            MassKind::Barycentric => [dbl_a / 6.0; 3],
            MassKind::Voronoi => voronoi_corner_areas(*l, dbl_a),
        };
        for c in 0..3 {
            m[f[c] as usize] += q[c];
        }
    }
    m
}

/// libigl's mixed Voronoi split of one triangle's area among its corners.
fn voronoi_corner_areas(l: FaceLengths, dbl_a: f64) -> [f64; 3] {
    let l2 = [l[0] * l[0], l[1] * l[1], l[2] * l[2]];
    let cos = [
        (l2[2] + l2[1] - l2[0]) / (l[1] * 2.0 * l[2]),
        (l2[0] + l2[2] - l2[1]) / (l[2] * 2.0 * l[0]),
        (l2[1] + l2[0] - l2[2]) / (l[0] * 2.0 * l[1]),
    ];
    // obtuse corner: it gets half the area, the other two a quarter each
    for c in 0..3 {
        if cos[c] < 0.0 {
            let mut q = [0.125 * dbl_a; 3];
            q[c] = 0.25 * dbl_a;
            return q;
        }
    }
    // circumcentre barycentric coordinates (proportional to cos_i * l_i)
    let mut bary = [cos[0] * l[0], cos[1] * l[1], cos[2] * l[2]];
    let s = bary[0] + bary[1] + bary[2];
    for b in &mut bary {
        *b /= s;
    }
    // partial[i]: area of the sub-triangle (circumcentre, edge opposite i)
    let p = [
        bary[0] * dbl_a * 0.5,
        bary[1] * dbl_a * 0.5,
        bary[2] * dbl_a * 0.5,
    ];
    [
        0.5 * (p[1] + p[2]),
        0.5 * (p[2] + p[0]),
        0.5 * (p[0] + p[1]),
    ]
}

/// Symmetric PSD cotangent stiffness `L = -cotmatrix`, full storage.
///
/// [`OperatorKind::Robust`] builds the same operator on the intrinsic Delaunay
/// triangulation of the mesh (edge flips on intrinsic lengths, see [`intrinsic`]), which
/// makes every off-diagonal entry non-positive.
pub fn stiffness(mesh: &Mesh, kind: OperatorKind) -> SparseColMat<usize, f64> {
    let n = mesh.vertex_count();
    match kind {
        OperatorKind::Cotan => stiffness_from_lengths(n, &mesh.faces, &edge_lengths(mesh)),
        OperatorKind::Robust => {
            let idt = intrinsic::IntrinsicTriangulation::delaunay(mesh);
            stiffness_from_lengths(n, &idt.faces, &idt.lengths)
        }
    }
}

/// Lumped mass: the diagonal of libigl's `massmatrix(V, F, kind)`, length n.
///
/// The mass depends only on the surface's metric, not on the triangulation's choice of
/// diagonals only for barycentric lumping on flat regions; for consistency with libigl
/// it is always computed on the input triangles (the intrinsic Delaunay triangulation
/// has the same total area).
pub fn lumped_mass(mesh: &Mesh, kind: MassKind) -> Vec<f64> {
    mass_from_lengths(mesh.vertex_count(), &mesh.faces, &edge_lengths(mesh), kind)
}

/// Both matrices for one mesh, plus counts that explain them.
#[derive(Clone, Debug)]
pub struct Operators {
    /// Stiffness `L` (PSD, full storage).
    pub stiffness: SparseColMat<usize, f64>,
    /// Diagonal of the lumped mass `M`.
    pub mass: Vec<f64>,
    /// Number of faces skipped as degenerate (zero area).
    pub degenerate_faces: usize,
    /// Number of intrinsic edge flips done (robust operator only).
    pub flips: usize,
}

/// Build `L` and `M` together.
pub fn build(mesh: &Mesh, kind: OperatorKind, mass: MassKind) -> Operators {
    let n = mesh.vertex_count();
    let lengths = edge_lengths(mesh);
    let degenerate_faces = lengths
        .iter()
        .filter(|l| half_cotangents(**l).is_none())
        .count();
    let m = mass_from_lengths(n, &mesh.faces, &lengths, mass);
    let (stiffness, flips) = match kind {
        OperatorKind::Cotan => (stiffness_from_lengths(n, &mesh.faces, &lengths), 0),
        OperatorKind::Robust => {
            let idt = intrinsic::IntrinsicTriangulation::delaunay(mesh);
            (
                stiffness_from_lengths(n, &idt.faces, &idt.lengths),
                idt.flips,
            )
        }
    };
    Operators {
        stiffness,
        mass: m,
        degenerate_faces,
        flips,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    fn dense(l: &SparseColMat<usize, f64>) -> Vec<Vec<f64>> {
        let n = l.nrows();
        let mut d = vec![vec![0.0; n]; n];
        for j in 0..n {
            let col = l.as_ref().col_range(j);
            let rows = l.symbolic().row_idx();
            let vals = l.val();
            for p in col {
                d[rows[p]][j] += vals[p];
            }
        }
        d
    }

    #[test]
    fn right_triangle_by_hand() {
        // unit right triangle at the origin: angles 90 (corner 0), 45, 45
        let m = Mesh::new(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            vec![[0, 1, 2]],
        );
        let d = dense(&stiffness(&m, OperatorKind::Cotan));
        // edge (1,2) opposite the right angle: cot 90 = 0
        assert!(d[1][2].abs() < 1e-15);
        // edges (0,1), (0,2) opposite 45-degree corners: -1/2 cot 45 = -0.5
        assert!((d[0][1] + 0.5).abs() < 1e-15);
        assert!((d[0][2] + 0.5).abs() < 1e-15);
        assert!((d[0][0] - 1.0).abs() < 1e-15);
        assert!((d[1][1] - 0.5).abs() < 1e-15);
        let bary = lumped_mass(&m, MassKind::Barycentric);
        for b in &bary {
            assert!((b - 0.5 / 3.0).abs() < 1e-15);
        }
        // right angle is not obtuse: circumcentre is the hypotenuse midpoint
        // corner 0 gets 1/4, corners 1, 2 get 1/8 each
        let v = lumped_mass(&m, MassKind::Voronoi);
        assert!((v[0] - 0.25).abs() < 1e-15, "{v:?}");
        assert!((v[1] - 0.125).abs() < 1e-15);
        assert!((v[2] - 0.125).abs() < 1e-15);
    }

    #[test]
    fn rows_sum_to_zero_and_symmetric() {
        let m = shapes::icosphere(2);
        let d = dense(&stiffness(&m, OperatorKind::Cotan));
        for i in 0..d.len() {
            let s: f64 = d[i].iter().sum();
            assert!(s.abs() < 1e-12);
            for j in 0..d.len() {
                assert!((d[i][j] - d[j][i]).abs() < 1e-14);
            }
        }
        let v: f64 = lumped_mass(&m, MassKind::Voronoi).iter().sum();
        assert!((v - m.total_area()).abs() < 1e-10);
    }

    #[test]
    fn degenerate_face_is_skipped() {
        let m = Mesh::new(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            vec![[0, 1, 2]],
        );
        let ops = build(&m, OperatorKind::Cotan, MassKind::Barycentric);
        assert_eq!(ops.degenerate_faces, 1);
        assert!(ops.stiffness.val().iter().all(|v| *v == 0.0));
        assert!(ops.mass.iter().all(|v| *v == 0.0));
    }
}
