//! Counting eigenvalues below a shift (Sylvester's law of inertia): the check that no
//! eigenpair was missed.
//!
//! Residuals and M-orthonormality prove that every returned pair is an eigenpair and
//! that none is doubled; they cannot show that the pairs are the *lowest* ones. A Krylov
//! method finds only the directions its start block reaches, and a warm start from the
//! previous frame's basis reaches a new frame's eigenvector only as far as the previous
//! basis held it: on the daemon_bench captures at `k = 150` the warm Dirichlet solve
//! skipped one true eigenvalue (index 128-145 of 150) on 5 of 6 frames, with every
//! residual below 1e-5 (`bench_eigs frame --k 150`, 2026-12-21; the cold solve found it).
//!
//! The count settles it: `L - sigma M = P^T L D L^T P` (an unpivoted sparse LDL^T on the
//! symbolic analysis of `L + sM`, which has the same pattern), and by Sylvester's law the
//! number of negative entries of `D` is the number of eigenvalues of `(L, M)` below
//! `sigma`. [`count_below`] does that; [`check_count`] places `sigma` in the widest
//! relative gap above the wanted pairs and compares. Cost: one numeric factorisation
//! (6-8 ms per solve of 193-369 ms on the ~9.9k-vertex daemon_bench captures at k = 100,
//! `bench_eigs frame`; 68 ms of 2.3 s at 46k vertices).
//!
//! ```
//! use hkt_track::mesh::shapes;
//! use hkt_track::operators::{self, MassKind, OperatorKind};
//! use hkt_track::spectrum::inertia::count_below;
//! let ops = operators::build(&shapes::icosphere(2), OperatorKind::Cotan, MassKind::Barycentric);
//! // unit sphere: 0, then 3 eigenvalues near 2, then 5 near 6
//! assert_eq!(count_below(&ops.stiffness, &ops.mass, 4.0, None).unwrap(), 4);
//! ```

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::SparseColMat;
use faer::Side;

use super::solver::lower_shifted;
use super::SpectrumError;

/// Number of eigenvalues of `L phi = lambda M phi` below `sigma`. `symbolic` may be the
/// analysis of `L + sM` for any `s` (the pattern is the same); `None` analyses anew.
pub fn count_below(
    l: &SparseColMat<usize, f64>,
    mass: &[f64],
    sigma: f64,
    symbolic: Option<&Arc<SymbolicCholesky<usize>>>,
) -> Result<usize, SpectrumError> {
    let c = lower_shifted(l, mass, -sigma)?;
    let fresh;
    let symbolic = match symbolic {
        Some(s) => s.as_ref(),
        None => {
            fresh = factorize_symbolic_cholesky(
                c.symbolic(),
                Side::Lower,
                SymmetricOrdering::Amd,
                CholeskySymbolicParams::default(),
            )
            .map_err(|e| SpectrumError::Factorisation(format!("symbolic: {e:?}")))?;
            &fresh
        }
    };
    let values = numeric_ldlt(symbolic, &c, faer::Par::Seq)?;
    negative_pivots(symbolic, &values)
}

/// The numeric LDL^T (unpivoted) of the lower triangle `c` on `symbolic`, as faer lays
/// it out: `D` where a Cholesky factor keeps its diagonal.
pub(crate) fn numeric_ldlt(
    symbolic: &SymbolicCholesky<usize>,
    c: &SparseColMat<usize, f64>,
    par: faer::Par,
) -> Result<Vec<f64>, SpectrumError> {
    let mut values = vec![0.0; symbolic.len_val()];
    let mut buf =
        MemBuffer::new(symbolic.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()));
    symbolic
        .factorize_numeric_ldlt::<f64>(
            &mut values,
            c.as_ref(),
            Side::Lower,
            LdltRegularization::default(),
            par,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .map_err(|e| SpectrumError::Factorisation(format!("LDL^T of L - sigma M: {e:?}")))?;
    crate::vzero::clear();
    Ok(values)
}

/// Negative entries of `D` in an LDL^T factor of `symbolic`'s layout (`values` as faer's
/// numeric LDL^T writes them): by Sylvester's law, the eigenvalues of the pencil below
/// the shift it factors. An error when a pivot is not finite.
pub(crate) fn negative_pivots(
    symbolic: &SymbolicCholesky<usize>,
    values: &[f64],
) -> Result<usize, SpectrumError> {
    let mut negative = 0;
    let mut visit = |d: f64| -> Result<(), SpectrumError> {
        if !d.is_finite() {
            return Err(SpectrumError::Factorisation(
                "LDL^T of L - sigma M: a pivot is not finite".into(),
            ));
        }
        negative += (d < 0.0) as usize;
        Ok(())
    };
    // D sits on the factor's diagonal: first in each column of a simplicial factor, on
    // the diagonal of each supernode's dense column-major block of a supernodal one.
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            for p in &s.col_ptr()[..s.col_ptr().len() - 1] {
                visit(values[*p])?;
            }
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let val_ptr = s.col_ptr_for_val();
            for (i, (&b, &e)) in s
                .supernode_begin()
                .iter()
                .zip(s.supernode_end())
                .enumerate()
            {
                let ncols = e - b;
                let (v0, v1) = (val_ptr[i], val_ptr[i + 1]);
                let nrows = (v1 - v0) / ncols.max(1);
                for c in 0..ncols {
                    visit(values[v0 + c * nrows + c])?;
                }
            }
        }
    }
    Ok(negative)
}

/// Where [`check_count`] counted, and what it found.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CountCheck {
    /// The shift counted below (the middle of the widest relative gap among the pairs
    /// from the k-th on).
    pub sigma: f64,
    /// Pairs computed below `sigma`.
    pub expected: usize,
    /// Eigenvalues of the pencil below `sigma` (Sylvester).
    pub counted: usize,
}

impl CountCheck {
    /// The computed pairs below `sigma` are all the eigenvalues there.
    pub fn ok(&self) -> bool {
        self.expected == self.counted
    }
}

/// Count the eigenvalues below a shift in the widest relative gap of `lam` (ascending,
/// the computed pairs including the guard band) at or above index `k - 1`, and compare
/// with the computed pairs there. `None` when there is no gap to count in (fewer than
/// `k + 1` pairs, or no positive gap).
pub fn check_count(
    l: &SparseColMat<usize, f64>,
    mass: &[f64],
    lam: &[f64],
    k: usize,
    symbolic: Option<&Arc<SymbolicCholesky<usize>>>,
) -> Option<Result<CountCheck, SpectrumError>> {
    let first = k.max(1) - 1;
    let mut best: Option<(f64, usize)> = None;
    for i in first..lam.len().saturating_sub(1) {
        let (a, b) = (lam[i], lam[i + 1]);
        let gap = (b - a) / b.abs().max(f64::MIN_POSITIVE);
        if gap > 0.0 && best.is_none_or(|(g, _)| gap > g) {
            best = Some((gap, i));
        }
    }
    let (_, i) = best?;
    let sigma = 0.5 * (lam[i] + lam[i + 1]);
    Some(
        count_below(l, mass, sigma, symbolic).map(|counted| CountCheck {
            sigma,
            expected: i + 1,
            counted,
        }),
    )
}
