//! Self-checks of a computed spectrum (residuals, M-orthonormality) and the dense
//! reference solve used for small problems and as the last fallback.

// Numerical code: `!(x > 0.0)` is deliberate (it is also true for NaN), and index
// loops over several parallel arrays read better than zipped iterators.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use super::SpectrumError;
use faer::prelude::*;
use faer::sparse::SparseColMat;
use faer::{Accum, Mat, MatMut, MatRef, Side};

/// Residual summary of a set of pairs.
#[derive(Clone, Debug)]
pub struct Residuals {
    /// Max relative residual over the first k pairs.
    pub max_rel_residual: f64,
    /// Max relative residual over the guard band (pairs k..).
    pub guard_max_rel_residual: f64,
    /// Relative residual per pair.
    pub per_pair: Vec<f64>,
    /// First k within `tol`, guard within `max(sqrt(tol), tol)`, all finite.
    pub ok: bool,
}

/// The guard band's tolerance: it only needs to locate the eigenvalues beyond k.
pub fn guard_tol(tol: f64) -> f64 {
    tol.sqrt().max(tol)
}

/// Relative residuals `||L phi - lambda M phi|| / (max(|lambda|, floor) ||M phi||)` with
/// `floor = 1e-3 * |lambda_last|` (see the module docs of [`super`]), or `1e-3` of
/// [`spectrum_bound`] when `lambda_last` is zero. `work` (n x nev) receives `L phi`.
pub fn residuals_into(
    l: &SparseColMat<usize, f64>,
    mass: &[f64],
    lam: &[f64],
    phi: MatRef<'_, f64>,
    mut work: MatMut<'_, f64>,
    k: usize,
    tol: f64,
) -> Residuals {
    super::split::sparse_matmul_cols(work.rb_mut(), l.as_ref(), phi);
    // The floor of |lambda| is a thousandth of the last eigenvalue, or of the spectrum's
    // bound where every eigenvalue asked for is zero (to rounding): no more pairs wanted
    // than the mesh has components. Dividing by that zero once gave 4e297 and a failed
    // solve.
    let bound = spectrum_bound(l, mass);
    let last = lam.last().copied().unwrap_or(0.0).abs();
    let scale = if last > 1e-8 * bound { last } else { bound };
    residuals_with_floor(work.rb(), mass, lam, phi, k, tol, 1e-3 * scale)
}

/// [`residuals_into`] with `L phi` already computed, for a last eigenvalue that is not
/// zero (the floor is a thousandth of it; without `L` there is no bound to fall back on:
/// the Krylov check's refinement, which runs only with pairs beyond the null space).
pub fn residuals_from(
    lphi: MatRef<'_, f64>,
    mass: &[f64],
    lam: &[f64],
    phi: MatRef<'_, f64>,
    k: usize,
    tol: f64,
) -> Residuals {
    let nev = phi.ncols();
    let floor = 1e-3 * lam.get(nev.wrapping_sub(1)).copied().unwrap_or(0.0).abs();
    residuals_with_floor(lphi, mass, lam, phi, k, tol, floor)
}

/// An upper bound on the pencil's eigenvalues (Gershgorin: `max_i sum_j |L_ij| / m_i`),
/// the scale that relative residuals are taken against when every eigenvalue is zero.
pub fn spectrum_bound(l: &SparseColMat<usize, f64>, mass: &[f64]) -> f64 {
    let mut bound = 0.0f64;
    // L is symmetric: column sums are row sums.
    for (j, &m) in mass.iter().enumerate() {
        let s: f64 = l.val_of_col(j).iter().map(|v| v.abs()).sum();
        if m > 0.0 {
            bound = bound.max(s / m);
        }
    }
    bound
}

/// [`residuals_from`] with the floor of `|lambda|` given.
fn residuals_with_floor(
    lphi: MatRef<'_, f64>,
    mass: &[f64],
    lam: &[f64],
    phi: MatRef<'_, f64>,
    k: usize,
    tol: f64,
    floor: f64,
) -> Residuals {
    let nev = phi.ncols();
    let mut per_pair = Vec::with_capacity(nev);
    for j in 0..nev {
        let lj = lam[j];
        let p = phi
            .col(j)
            .try_as_col_major()
            .expect("contiguous")
            .as_slice();
        let lp = lphi
            .col(j)
            .try_as_col_major()
            .expect("contiguous")
            .as_slice();
        let mut rr = 0.0;
        let mut mm = 0.0;
        for ((&x, &y), &m) in p.iter().zip(lp).zip(mass) {
            let mp = m * x;
            let r = y - lj * mp;
            rr += r * r;
            mm += mp * mp;
        }
        let denom = lj.abs().max(floor).max(f64::MIN_POSITIVE) * mm.sqrt();
        let rel = rr.sqrt() / denom;
        per_pair.push(if rel.is_finite() { rel } else { f64::INFINITY });
    }
    let kk = k.min(nev);
    let max_rel_residual = per_pair[..kk].iter().cloned().fold(0.0, f64::max);
    let guard_max_rel_residual = per_pair[kk..].iter().cloned().fold(0.0, f64::max);
    let ok = max_rel_residual <= tol && guard_max_rel_residual <= guard_tol(tol);
    Residuals {
        max_rel_residual,
        guard_max_rel_residual,
        per_pair,
        ok,
    }
}

/// Rayleigh–Ritz on the original pencil within span(phi): with `phi` M-orthonormal and
/// `lphi = L phi`, diagonalise `G = phi^T L phi` and rotate both. Shift-invert Ritz
/// vectors carry the solve's rounding (relative to `cond(L + sM)`), which mixes close
/// pairs; projecting `L` itself removes that mixing. Returns ascending eigenvalues;
/// `phi_out`, `lphi_out` get the rotated blocks.
pub fn rayleigh_ritz_pencil(
    phi: MatRef<'_, f64>,
    lphi: MatRef<'_, f64>,
    mut phi_out: MatMut<'_, f64>,
    mut lphi_out: MatMut<'_, f64>,
) -> Option<Vec<f64>> {
    let nev = phi.ncols();
    let mut g = Mat::<f64>::zeros(nev, nev);
    super::split::gram(g.as_mut(), phi, lphi);
    for j in 0..nev {
        for i in (j + 1)..nev {
            let v = 0.5 * (g[(i, j)] + g[(j, i)]);
            g[(i, j)] = v;
            g[(j, i)] = v;
        }
    }
    let evd = g.as_ref().self_adjoint_eigen(Side::Lower).ok()?;
    let q = evd.U();
    super::split::matmul_rows(phi_out.rb_mut(), Accum::Replace, phi, q, 1.0);
    super::split::matmul_rows(lphi_out.rb_mut(), Accum::Replace, lphi, q, 1.0);
    let s = evd.S().column_vector();
    Some((0..nev).map(|i| s[i]).collect())
}

/// [`residuals_into`] with its own scratch.
pub fn residuals(
    l: &SparseColMat<usize, f64>,
    mass: &[f64],
    lam: &[f64],
    phi: MatRef<'_, f64>,
    k: usize,
    tol: f64,
) -> Residuals {
    let mut work = super::pool::zeros(phi.nrows(), phi.ncols());
    residuals_into(l, mass, lam, phi, work.as_mut(), k, tol)
}

/// `max |Phi^T M Phi - I|`.
pub fn m_orthogonality_error(phi: MatRef<'_, f64>, mass: &[f64]) -> f64 {
    let n = phi.nrows();
    let k = phi.ncols();
    let mut mphi = super::pool::zeros(n, k);
    for j in 0..k {
        for i in 0..n {
            mphi[(i, j)] = mass[i] * phi[(i, j)];
        }
    }
    let mut g = Mat::<f64>::zeros(k, k);
    super::split::gram(g.as_mut(), phi, mphi.as_ref());
    let mut err: f64 = 0.0;
    for j in 0..k {
        for i in 0..k {
            let target = if i == j { 1.0 } else { 0.0 };
            let e = (g[(i, j)] - target).abs();
            err = if e.is_nan() {
                f64::INFINITY
            } else {
                err.max(e)
            };
        }
    }
    err
}

/// All eigenpairs of the pencil by a dense self-adjoint EVD of `M^{-1/2} L M^{-1/2}`;
/// returns the lowest `nev` (ascending) with M-orthonormal vectors. O(n^3): small n only.
pub fn dense_pencil(
    l: &SparseColMat<usize, f64>,
    mass: &[f64],
    nev: usize,
) -> Result<(Vec<f64>, Mat<f64>), SpectrumError> {
    let n = l.nrows();
    let isq: Vec<f64> = mass.iter().map(|m| 1.0 / m.sqrt()).collect();
    let mut a = Mat::<f64>::zeros(n, n);
    let rows = l.symbolic().row_idx();
    for j in 0..n {
        for p in l.as_ref().col_range(j) {
            let i = rows[p];
            a[(i, j)] += l.val()[p] * isq[i] * isq[j];
        }
    }
    let evd = a
        .as_ref()
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| SpectrumError::NotConverged(format!("dense EVD: {e:?}")))?;
    crate::vzero::clear();
    let s = evd.S().column_vector();
    let u = evd.U();
    let nev = nev.min(n);
    let vals: Vec<f64> = (0..nev).map(|i| s[i]).collect();
    let mut vecs = Mat::<f64>::zeros(n, nev);
    for j in 0..nev {
        for i in 0..n {
            vecs[(i, j)] = u[(i, j)] * isq[i];
        }
    }
    Ok((vals, vecs))
}
