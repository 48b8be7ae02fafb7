//! Boundary-corrected heat kernels for open scans: the mixed Neumann/Dirichlet spectrum.
//!
//! The cotangent Laplacian of an open mesh carries Neumann (insulating) conditions at the
//! scan boundary: heat is reflected, so near the boundary `h_t(x, x)` is too large (twice
//! the free-surface value right at a straight edge). Dirichlet (absorbing) conditions,
//! `L` restricted to the interior vertices, make it too small by the same image term. For
//! a straight boundary the method of images gives
//!
//! ```text
//! h_N(x, y) = G_t(x - y) + G_t(x - y*),   h_D(x, y) = G_t(x - y) - G_t(x - y*)
//! ```
//!
//! (`y*` the mirror image of `y`), so the mean `(h_N + h_D) / 2` is the heat kernel of the
//! surface as if it went on beyond the cut, on and off the diagonal. On a curved, ragged
//! scan boundary the cancellation is no longer exact but the leading term still goes.
//! Measured by the real-data test `hks_boundary_distortion` (the CGAL man against his
//! partial view from the front, k = 100): mean |ln(hks_part / hks_full)| by distance to the
//! boundary in units of `sqrt(t)`, over t / A = 0.002 .. 0.01:
//!
//! | distance | Neumann | mixed |
//! |---|---|---|
//! | 0 - 0.5 | 0.96 - 1.06 | 0.32 - 0.39 |
//! | 0.5 - 1 | 0.62 - 0.64 | 0.10 - 0.14 |
//! | 1 - 1.5 | 0.22 - 0.34 | 0.03 - 0.07 |
//!
//! so features can come as close as `~0.5 sqrt(t)` to the boundary instead of `1.5 sqrt(t)`,
//! which on a capture (half its vertices within 0.011 sqrt(A) of the silhouette) is the
//! difference between a dozen features and a usable set.
//!
//! The mixed spectrum is handed to the features as one [`NormalSpectrum`] whose rows are
//! `[phi_N / sqrt 2, phi_D / sqrt 2]` with eigenvalues `[lambda_N, lambda_D]`: every sum
//! `sum_l w(lambda_l) phi_l(x) phi_l(y)` (HKS, heat kernels, diffusion distances) is then
//! the mean of the two without any change to the code that evaluates it. The Neumann
//! part comes first, so its low eigenfunctions (the hierarchy's clustering) are where
//! they always were.
//!
//! A tracker has the previous frame's Dirichlet spectrum and this frame's `L`, `M` (built
//! for the Neumann solve): [`solve_dirichlet_with`] takes both. From the previous
//! Dirichlet basis the warm first fill verified at 2.75 nev on most daemon_bench frames at
//! `tol` 1e-4 (336 solves, against 400 cold); at `tol` 1e-8 it needs a restart and costs
//! more than cold (440 solves), so the daemon starts it warm only at loose tolerances.
//!
//! ```
//! use hkt_track::features::boundary::solve_dirichlet;
//! use hkt_track::mesh::shapes;
//! use hkt_track::spectrum::EigenParams;
//! let grid = shapes::grid(30, 30); // open: boundary on all four sides
//! let p = EigenParams { k: 6, ..Default::default() };
//! let (d, report) = solve_dirichlet(&grid, &p).unwrap().expect("the grid is open");
//! assert!(report.max_rel_residual <= p.tol);
//! // Dirichlet: no zero eigenvalue; boundary rows are zero.
//! assert!(d.eigenvalues[0] > 1e-3);
//! assert_eq!(d.eigenvectors[(0, 0)], 0.0);
//! ```

use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::Mat;

use super::{FeatureParams, NormalSpectrum};
use crate::mesh::Mesh;
use crate::operators::{self, Operators};
use crate::spectrum::solver::{solve_pencil, SolverTuning};
use crate::spectrum::{EigenParams, SolveReport, Spectrum, SpectrumError, WarmStart};

/// Interior vertices needed per wanted pair before a Dirichlet spectrum is attempted.
const MIN_INTERIOR_PER_PAIR: usize = 4;

/// The lowest `params.k` Dirichlet eigenpairs of `mesh` (`L` and `M` restricted to the
/// vertices off the boundary), as a spectrum over all vertices (zero rows on the
/// boundary). `None` when the mesh has no boundary (nothing to correct) or too few interior
/// vertices. Verified like every solve ([`crate::spectrum`]).
pub fn solve_dirichlet(
    mesh: &Mesh,
    params: &EigenParams,
) -> Result<Option<(Spectrum, SolveReport)>, SpectrumError> {
    solve_dirichlet_with(mesh, params, None, None)
}

/// [`solve_dirichlet`] with what a tracker already has: `ops`, the operators of `mesh`
/// built with `params.operator` / `params.mass` (built here when `None`), and `warm`, the
/// previous frame's mesh with its *Dirichlet* spectrum (rows over all its vertices, zero
/// on its boundary). The previous eigenvectors, carried to this mesh like a Neumann warm
/// start ([`crate::spectrum::warm`]) and restricted to the interior, seed the Krylov space;
/// the answer is verified as always, and a start that does not converge in its budget
/// falls back to a cold solve (said in the report).
pub fn solve_dirichlet_with(
    mesh: &Mesh,
    params: &EigenParams,
    ops: Option<&Operators>,
    warm: Option<WarmStart<'_>>,
) -> Result<Option<(Spectrum, SolveReport)>, SpectrumError> {
    let n = mesh.vertex_count();
    let on_boundary = crate::mesh::topology::boundary_vertices(mesh);
    if !on_boundary.iter().any(|&b| b) {
        return Ok(None);
    }
    // New index of each interior vertex.
    let mut inner = vec![usize::MAX; n];
    let mut interior = Vec::new();
    for v in 0..n {
        if !on_boundary[v] {
            inner[v] = interior.len();
            interior.push(v);
        }
    }
    let m = interior.len();
    if params.k == 0 || m < MIN_INTERIOR_PER_PAIR * params.k {
        return Ok(None);
    }
    let t = std::time::Instant::now();
    let built;
    let ops = match ops {
        Some(o) => {
            if o.mass.len() != n || o.stiffness.nrows() != n {
                return Err(SpectrumError::InvalidInput(format!(
                    "operators are for {} vertices, the mesh has {n}",
                    o.mass.len()
                )));
            }
            o
        }
        None => {
            built = operators::build(mesh, params.operator, params.mass);
            &built
        }
    };
    let l = &ops.stiffness;
    let rows = l.symbolic().row_idx();
    let vals = l.val();
    // The restricted matrix keeps L's column order, so its columns are sorted already:
    // build the CSC arrays directly (no triplet sort).
    let mut col_ptr = Vec::with_capacity(m + 1);
    let mut row_idx = Vec::with_capacity(vals.len());
    let mut values = Vec::with_capacity(vals.len());
    col_ptr.push(0);
    for &j in &interior {
        let start = row_idx.len();
        for p in l.as_ref().col_range(j) {
            let i = inner[rows[p]];
            if i != usize::MAX {
                row_idx.push(i);
                values.push(vals[p]);
            }
        }
        // faer wants sorted, duplicate-free rows per column; L's are (operators build it
        // from triplets), and the renumbering keeps their order. Checked, not assumed.
        if !row_idx[start..].windows(2).all(|w| w[0] < w[1]) {
            return Err(SpectrumError::InvalidInput(
                "interior operator: unsorted column in L".into(),
            ));
        }
        col_ptr.push(row_idx.len());
    }
    let li = SparseColMat::<usize, f64>::new(
        SymbolicSparseColMat::new_checked(m, m, col_ptr, None, row_idx),
        values,
    );
    let mass: Vec<f64> = interior.iter().map(|&v| ops.mass[v]).collect();
    let operator_ms = t.elapsed().as_secs_f64() * 1e3;
    // Warm block: the previous Dirichlet vectors on this mesh, interior rows only.
    let t = std::time::Instant::now();
    let mut same_connectivity = false;
    let start = warm
        .filter(|w| w.spectrum.eigenvectors.nrows() == w.mesh.vertex_count())
        .map(|w| {
            same_connectivity = w.mesh.faces == mesh.faces && w.mesh.vertex_count() == n;
            let full = if same_connectivity {
                w.spectrum.eigenvectors.clone()
            } else {
                crate::spectrum::warm::transfer_nearest(w.mesh, &w.spectrum.eigenvectors, mesh)
            };
            Mat::<f64>::from_fn(m, full.ncols(), |r, j| full[(interior[r], j)])
        });
    let transfer_ms = if start.is_some() {
        t.elapsed().as_secs_f64() * 1e3
    } else {
        0.0
    };
    let (inner_spec, mut report) = solve_pencil(
        &li,
        &mass,
        params,
        start.as_ref().map(|s| s.as_ref()),
        &SolverTuning::dirichlet_from_env(),
    )?;
    report.operator_ms = operator_ms;
    report.transfer_ms = transfer_ms;
    report.same_connectivity = same_connectivity;
    let k = inner_spec.eigenvectors.ncols();
    let mut vecs = Mat::<f64>::zeros(n, k);
    for j in 0..k {
        let src = inner_spec.eigenvectors.col_as_slice(j);
        let dst = vecs.col_as_slice_mut(j);
        for (r, &v) in interior.iter().enumerate() {
            dst[v] = src[r];
        }
    }
    Ok(Some((
        Spectrum {
            eigenvalues: inner_spec.eigenvalues,
            eigenvectors: vecs,
            mass: ops.mass.clone(),
        },
        report,
    )))
}

/// The Dirichlet spectrum the feature parameters ask for ([`FeatureParams::dirichlet_pairs`]
/// pairs, the other settings from `eigen`), or `None` when they ask for none or the mesh is
/// closed.
pub fn dirichlet_for(
    mesh: &Mesh,
    eigen: &EigenParams,
    features: &FeatureParams,
) -> Result<Option<(Spectrum, SolveReport)>, SpectrumError> {
    dirichlet_for_with(mesh, eigen, features, None, None)
}

/// Both spectra [`crate::hkt::prepare_shape_mixed`] takes for `mesh`: the (Neumann)
/// spectrum at `eigen` and the Dirichlet one the feature parameters ask for ([`dirichlet_for`]).
pub fn spectra_for(
    mesh: &Mesh,
    eigen: &EigenParams,
    features: &FeatureParams,
) -> Result<(Spectrum, Option<Spectrum>), SpectrumError> {
    let (neumann, _) = crate::spectrum::solve(mesh, eigen, None)?;
    let dirichlet = dirichlet_for(mesh, eigen, features)?.map(|d| d.0);
    Ok((neumann, dirichlet))
}

/// [`dirichlet_for`] with prebuilt operators and a warm start (see [`solve_dirichlet_with`]).
pub fn dirichlet_for_with(
    mesh: &Mesh,
    eigen: &EigenParams,
    features: &FeatureParams,
    ops: Option<&Operators>,
    warm: Option<WarmStart<'_>>,
) -> Result<Option<(Spectrum, SolveReport)>, SpectrumError> {
    if features.dirichlet_pairs == 0 {
        return Ok(None);
    }
    let p = EigenParams {
        k: features.dirichlet_pairs,
        ..eigen.clone()
    };
    solve_dirichlet_with(mesh, &p, ops, warm)
}

impl NormalSpectrum {
    /// The mixed Neumann/Dirichlet spectrum (see the module docs): rows
    /// `[phi_N / sqrt 2, phi_D / sqrt 2]`, eigenvalues `[lambda_N, lambda_D]`.
    pub fn mixed(mesh: &Mesh, neumann: &Spectrum, dirichlet: &Spectrum) -> Self {
        NormalSpectrum::side_by_side(
            mesh,
            &[neumann, dirichlet],
            Some(std::f64::consts::FRAC_1_SQRT_2),
        )
    }
}
