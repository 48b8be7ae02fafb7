//! Carrying a previous frame's basis over to a new mesh with different connectivity.
//!
//! Partial scans of a deforming body have their own vertices each frame. The previous
//! eigenvectors are smooth functions on the surface, so sampling them at the nearest
//! previous vertex (kd-tree, kiddo's immutable tree, which copes with many equal
//! coordinates as in grid-like scans) gives a start block close to the new invariant
//! subspace; the solver M-orthonormalises it on the new mesh. The result is only a start:
//! the solve verifies the final answer as always.

use crate::mesh::Mesh;
use faer::Mat;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// Sample `basis` (rows = vertices of `from`) at the nearest vertex of `from` for every
/// vertex of `to`. Returns a `to.vertex_count() x basis.ncols()` block.
pub fn transfer_nearest(from: &Mesh, basis: &Mat<f64>, to: &Mesh) -> Mat<f64> {
    let k = basis.ncols();
    let mut out = Mat::<f64>::zeros(to.vertex_count(), k);
    if from.vertex_count() == 0 || basis.nrows() != from.vertex_count() {
        return out;
    }
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&from.positions);
    let nearest: Vec<usize> = to
        .positions
        .iter()
        .map(|p| tree.nearest_one::<SquaredEuclidean>(p).item as usize)
        .collect();
    for j in 0..k {
        let src = basis.col_as_slice(j);
        let dst = out.col_as_slice_mut(j);
        for (d, &s) in dst.iter_mut().zip(&nearest) {
            *d = src[s];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn transfer_on_a_flat_grid_picks_the_nearest_vertex() {
        // All z equal and many equal x/y: the degenerate case for kd-tree splitting.
        let a = shapes::grid(20, 20);
        let mut b = shapes::grid(40, 40);
        for p in &mut b.positions {
            p[0] *= 0.5;
            p[1] *= 0.5;
            p[0] += 0.01;
        }
        let mut basis = Mat::<f64>::zeros(a.vertex_count(), 2);
        for (i, p) in a.positions.iter().enumerate() {
            basis[(i, 0)] = p[0];
            basis[(i, 1)] = p[1];
        }
        let t = transfer_nearest(&a, &basis, &b);
        for (i, p) in b.positions.iter().enumerate() {
            assert!((t[(i, 0)] - p[0]).abs() <= 0.5 + 1e-12);
            assert!((t[(i, 1)] - p[1]).abs() <= 0.5 + 1e-12);
        }
    }
}
