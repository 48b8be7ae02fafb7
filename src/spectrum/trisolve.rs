//! Block solves with a simplicial sparse Cholesky factor, the right-hand sides
//! interleaved: `x <- (L L^T)^{-1} D x` for a few columns at once, or `(L D' L^T)^{-1}`
//! for an LDL^T factor (unit `L`, `D'` on its diagonal: the indefinite `L - sigma M` of an
//! interior shift, see [`crate::spectrum::solver`]).
//!
//! faer's simplicial solve (`LltRef::solve_in_place_with_conj`) takes the columns four at
//! a time, each in its own column of a column-major block, so every non-zero of the
//! factor updates four entries in four different cache lines. The Krylov solver's blocks
//! are 4 columns per half ([`crate::spectrum::split`]): here the B right-hand sides of one
//! row sit next to each other (row-major, `B` doubles), so a non-zero updates one short
//! contiguous vector, and the gather into that layout applies the fill-reducing
//! permutation and the diagonal scaling on the way. Measured (`bench_eigs apply`, cow.off
//! subdivided once: 11.6k vertices, 293k factor non-zeros, a block of 8, AMD Zen 5): one
//! thread 0.63-0.69 ms whole against faer's 1.55-2.55 ms, two threads (4 columns each)
//! 0.47-0.49 against 0.96-1.13 ms, the same results to the bit. Where the factor does not
//! stay in cache (104k vertices, 84 MB) two threads are bound by memory bandwidth and gain
//! nothing; one thread, whole, 46 against 80 ms.
//!
//! ```
//! use faer::Mat;
//! use hkt_track::spectrum::trisolve::SimplicialFactor;
//! // A = [[4, 1], [1, 3]]: L = [[2, 0], [0.5, sqrt(2.75)]], no permutation.
//! let l22 = 2.75f64.sqrt();
//! let values = [2.0, 0.5, l22];
//! let f = SimplicialFactor::new(&[0, 2, 3], &[0, 1, 1], &values, None);
//! let mut x = Mat::from_fn(2, 1, |i, _| [5.0, 4.0][i]);
//! let mut buf = Vec::new();
//! f.solve_scaled(&[1.0, 1.0], x.as_mut(), &mut buf);
//! assert!((x[(0, 0)] - 1.0).abs() < 1e-14 && (x[(1, 0)] - 1.0).abs() < 1e-14);
//! ```

// Index loops over the factor's parallel arrays and the interleaved rows read better
// than zipped iterators.
#![allow(clippy::needless_range_loop)]

use faer::prelude::*;
use faer::MatMut;

/// A simplicial Cholesky factor `P A P^T = L L^T`: `L` column by column with the diagonal
/// first in each column (faer's layout), and the permutation (`fwd[i]`: the row of the
/// original matrix at position i; `inv` its inverse).
pub struct SimplicialFactor<'a> {
    col_ptr: &'a [usize],
    row_idx: &'a [usize],
    values: &'a [f64],
    perm: Option<(&'a [usize], &'a [usize])>,
    /// The factor is LDL^T: unit lower `L`, `D` where `L L^T` keeps its diagonal.
    ldlt: bool,
}

/// Widest block [`SimplicialFactor::solve_scaled`] handles itself.
pub const MAX_WIDTH: usize = 8;

impl<'a> SimplicialFactor<'a> {
    /// From the factor's arrays; `perm` is `(fwd, inv)`.
    pub fn new(
        col_ptr: &'a [usize],
        row_idx: &'a [usize],
        values: &'a [f64],
        perm: Option<(&'a [usize], &'a [usize])>,
    ) -> Self {
        Self {
            col_ptr,
            row_idx,
            values,
            perm,
            ldlt: false,
        }
    }

    /// The same arrays read as faer's simplicial LDL^T factor (`P A P^T = L D L^T`, `D` on
    /// the diagonal of the unit lower `L`).
    pub fn ldlt(mut self) -> Self {
        self.ldlt = true;
        self
    }

    /// Order of the factor.
    pub fn n(&self) -> usize {
        self.col_ptr.len().saturating_sub(1)
    }

    /// `x <- A^{-1} diag(scale) x` for `x` with `n` rows and 1 to [`MAX_WIDTH`] columns
    /// (returns `false`, leaving `x` alone, for wider blocks or a shape mismatch). `buf`
    /// is reused between calls.
    pub fn solve_scaled(&self, scale: &[f64], x: MatMut<'_, f64>, buf: &mut Vec<f64>) -> bool {
        let n = self.n();
        let consistent = self.col_ptr.last().is_some_and(|&e| {
            e <= self.row_idx.len()
                && e <= self.values.len()
                && self.perm.is_none_or(|(f, i)| f.len() == n && i.len() == n)
        });
        if !consistent || x.nrows() != n || scale.len() != n {
            return false;
        }
        match x.ncols() {
            1 => self.solve_b::<1>(scale, x, buf),
            2 => self.solve_b::<2>(scale, x, buf),
            3 => self.solve_b::<3>(scale, x, buf),
            4 => self.solve_b::<4>(scale, x, buf),
            5 => self.solve_b::<5>(scale, x, buf),
            6 => self.solve_b::<6>(scale, x, buf),
            7 => self.solve_b::<7>(scale, x, buf),
            8 => self.solve_b::<8>(scale, x, buf),
            _ => return false,
        }
        true
    }

    fn solve_b<const B: usize>(&self, scale: &[f64], x: MatMut<'_, f64>, buf: &mut Vec<f64>) {
        #[cfg(target_arch = "x86_64")]
        {
            if wide_vectors() {
                // SAFETY: the CPU has AVX-512F (checked once at run time).
                unsafe { self.solve_b_avx512::<B>(scale, x, buf) };
                return;
            }
        }
        self.solve_b_any::<B>(scale, x, buf);
    }

    /// [`Self::solve_b_any`] compiled for AVX-512: the same operations in the same order
    /// (no fused multiply-add, which Rust never introduces on its own), so the same bits,
    /// in wider registers.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn solve_b_avx512<const B: usize>(
        &self,
        scale: &[f64],
        x: MatMut<'_, f64>,
        buf: &mut Vec<f64>,
    ) {
        self.solve_b_any::<B>(scale, x, buf);
    }

    #[inline(always)]
    fn solve_b_any<const B: usize>(
        &self,
        scale: &[f64],
        mut x: MatMut<'_, f64>,
        buf: &mut Vec<f64>,
    ) {
        let n = self.n();
        buf.clear();
        buf.resize(n * B, 0.0);
        let y: &mut [[f64; B]] = as_rows(buf);
        // Gather, permuted and scaled: y[i] = scale[fwd[i]] * x[fwd[i], ..].
        for c in 0..B {
            let col = x.rb().col(c);
            match self.perm {
                Some((fwd, _)) => {
                    for (i, yi) in y.iter_mut().enumerate() {
                        let r = fwd[i];
                        yi[c] = scale[r] * col[r];
                    }
                }
                None => {
                    for (i, yi) in y.iter_mut().enumerate() {
                        yi[c] = scale[i] * col[i];
                    }
                }
            }
        }
        let (cp, ri, lv) = (self.col_ptr, self.row_idx, self.values);
        let ldlt = self.ldlt;
        // Forward: L z = y, column by column (diagonal first); with LDL^T, z <- D^{-1} z
        // once a column has been spread.
        for j in 0..n {
            let (p0, p1) = (cp[j], cp[j + 1]);
            let d = 1.0 / lv[p0];
            let mut yj = y[j];
            if !ldlt {
                for v in yj.iter_mut() {
                    *v *= d;
                }
                y[j] = yj;
            }
            for p in p0 + 1..p1 {
                let (i, lij) = (ri[p], lv[p]);
                let yi = &mut y[i];
                for c in 0..B {
                    yi[c] -= lij * yj[c];
                }
            }
            if ldlt {
                for v in yj.iter_mut() {
                    *v *= d;
                }
                y[j] = yj;
            }
        }
        // Backward: L^T w = z.
        for j in (0..n).rev() {
            let (p0, p1) = (cp[j], cp[j + 1]);
            let mut acc = y[j];
            for p in p0 + 1..p1 {
                let (i, lij) = (ri[p], lv[p]);
                let yi = &y[i];
                for c in 0..B {
                    acc[c] -= lij * yi[c];
                }
            }
            if !ldlt {
                let d = 1.0 / lv[p0];
                for v in acc.iter_mut() {
                    *v *= d;
                }
            }
            y[j] = acc;
        }
        // Scatter back: x[i, ..] = y[inv[i]].
        for c in 0..B {
            let mut col = x.rb_mut().col_mut(c);
            match self.perm {
                Some((_, inv)) => {
                    for i in 0..n {
                        col[i] = y[inv[i]][c];
                    }
                }
                None => {
                    for i in 0..n {
                        col[i] = y[i][c];
                    }
                }
            }
        }
    }
}

/// Whether to run the AVX-512 build of the solve (`HKT_TRISOLVE_ISA=none` turns it off).
#[cfg(target_arch = "x86_64")]
fn wide_vectors() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| {
        std::arch::is_x86_feature_detected!("avx512f")
            && !std::env::var("HKT_TRISOLVE_ISA").is_ok_and(|v| v.trim() == "none")
    })
}

/// `buf` (length a multiple of B) as rows of B doubles.
fn as_rows<const B: usize>(buf: &mut [f64]) -> &mut [[f64; B]] {
    let (rows, rest) = buf.as_chunks_mut::<B>();
    debug_assert!(rest.is_empty());
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt::factor::LltRegularization;
    use faer::sparse::linalg::cholesky::{
        factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
        SymbolicCholeskyRaw, SymmetricOrdering,
    };
    use faer::sparse::{SparseColMat, Triplet};
    use faer::{Mat, Par, Side};

    /// A 2-D grid Laplacian plus a shift, lower triangle: SPD, fill under AMD.
    fn grid(side: usize) -> SparseColMat<usize, f64> {
        let n = side * side;
        let mut t = Vec::new();
        for y in 0..side {
            for xx in 0..side {
                let i = y * side + xx;
                t.push(Triplet::new(i, i, 4.1 + (i % 7) as f64 * 0.01));
                if xx + 1 < side {
                    t.push(Triplet::new(i + 1, i, -1.0));
                }
                if y + 1 < side {
                    t.push(Triplet::new(i + side, i, -1.0));
                }
            }
        }
        SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
    }

    /// The symbolic analysis (AMD) and the numeric LL^T or LDL^T factor of `a`.
    fn factor(a: &SparseColMat<usize, f64>, ldlt: bool) -> (SymbolicCholesky<usize>, Vec<f64>) {
        let sym = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .unwrap();
        let mut values = vec![0.0; sym.len_val()];
        if ldlt {
            let mut mem = MemBuffer::new(
                sym.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
            );
            sym.factorize_numeric_ldlt::<f64>(
                &mut values,
                a.as_ref(),
                Side::Lower,
                faer::linalg::cholesky::ldlt::factor::LdltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .unwrap();
        } else {
            let mut mem = MemBuffer::new(
                sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            );
            sym.factorize_numeric_llt::<f64>(
                &mut values,
                a.as_ref(),
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .unwrap();
        }
        (sym, values)
    }

    #[test]
    fn agrees_with_faers_simplicial_solve_for_every_width() {
        let a = grid(23);
        let n = a.nrows();
        let (sym, values) = factor(&a, false);
        let SymbolicCholeskyRaw::Simplicial(s) = sym.raw() else {
            panic!("expected a simplicial factor on a small grid");
        };
        let perm = sym.perm().map(|p| p.arrays());
        let f = SimplicialFactor::new(s.col_ptr(), s.row_idx(), &values, perm);
        let scale: Vec<f64> = (0..n).map(|i| 0.5 + (i % 5) as f64 * 0.1).collect();
        let mut buf = Vec::new();
        for b in 1..=MAX_WIDTH {
            let x0 = Mat::<f64>::from_fn(n, b, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            let mut ours = x0.clone();
            assert!(f.solve_scaled(&scale, ours.as_mut(), &mut buf));
            let mut theirs = Mat::<f64>::from_fn(n, b, |i, j| scale[i] * x0[(i, j)]);
            let llt = LltRef::new(&sym, &values);
            let mut st = MemBuffer::new(sym.solve_in_place_scratch::<f64>(b, Par::Seq));
            llt.solve_in_place_with_conj(
                faer::Conj::No,
                theirs.as_mut(),
                Par::Seq,
                MemStack::new(&mut st),
            );
            let scale_max = (0..n)
                .flat_map(|i| (0..b).map(move |j| (i, j)))
                .map(|(i, j)| theirs[(i, j)].abs())
                .fold(0.0, f64::max);
            for i in 0..n {
                for j in 0..b {
                    assert!(
                        (ours[(i, j)] - theirs[(i, j)]).abs() <= 1e-13 * scale_max,
                        "width {b}, ({i}, {j}): {} vs {}",
                        ours[(i, j)],
                        theirs[(i, j)]
                    );
                }
            }
        }
        // A column's bits do not depend on the block's width (the solver relies on it).
        let x0 = Mat::<f64>::from_fn(n, 8, |i, j| ((i * 5 + j * 13) % 17) as f64 - 8.0);
        let mut whole = x0.clone();
        assert!(f.solve_scaled(&scale, whole.as_mut(), &mut buf));
        for (c0, w) in [(0, 4), (4, 4), (3, 1), (1, 7)] {
            let mut part = x0.subcols(c0, w).to_owned();
            assert!(f.solve_scaled(&scale, part.as_mut(), &mut buf));
            for i in 0..n {
                for j in 0..w {
                    assert_eq!(part[(i, j)].to_bits(), whole[(i, c0 + j)].to_bits());
                }
            }
        }
        let mut wide = Mat::<f64>::zeros(n, MAX_WIDTH + 1);
        assert!(!f.solve_scaled(&scale, wide.as_mut(), &mut buf));
        // Shapes that do not fit are refused, not solved or panicked on.
        let mut one = Mat::<f64>::zeros(n, 1);
        assert!(!f.solve_scaled(&scale[1..], one.as_mut(), &mut buf));
        let empty = SimplicialFactor::new(&[], &[], &[], None);
        assert!(!empty.solve_scaled(&[], Mat::<f64>::zeros(0, 1).as_mut(), &mut buf));
    }

    #[test]
    fn ldlt_of_an_indefinite_matrix_agrees_with_faers_solve() {
        // The grid minus 4.3 on the diagonal: eigenvalues on both sides of zero.
        let a = grid(19);
        let n = a.nrows();
        let mut t = Vec::new();
        for j in 0..n {
            for (i, v) in a.as_ref().row_idx_of_col(j).zip(a.as_ref().val_of_col(j)) {
                t.push(Triplet::new(i, j, if i == j { *v - 4.3 } else { *v }));
            }
        }
        let a = SparseColMat::try_new_from_triplets(n, n, &t).unwrap();
        let (sym, values) = factor(&a, true);
        let SymbolicCholeskyRaw::Simplicial(s) = sym.raw() else {
            panic!("expected a simplicial factor on a small grid");
        };
        let negative = s.col_ptr()[..n]
            .iter()
            .filter(|&&p| values[p] < 0.0)
            .count();
        assert!(
            negative > 0 && negative < n,
            "indefinite: {negative} of {n}"
        );
        let perm = sym.perm().map(|p| p.arrays());
        let f = SimplicialFactor::new(s.col_ptr(), s.row_idx(), &values, perm).ldlt();
        let scale: Vec<f64> = (0..n).map(|i| 0.5 + (i % 5) as f64 * 0.1).collect();
        let mut buf = Vec::new();
        for b in [1, 3, 8] {
            let x0 = Mat::<f64>::from_fn(n, b, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            let mut ours = x0.clone();
            assert!(f.solve_scaled(&scale, ours.as_mut(), &mut buf));
            let mut theirs = Mat::<f64>::from_fn(n, b, |i, j| scale[i] * x0[(i, j)]);
            let ldlt = faer::sparse::linalg::cholesky::LdltRef::new(&sym, &values);
            let mut st = MemBuffer::new(sym.solve_in_place_scratch::<f64>(b, Par::Seq));
            ldlt.solve_in_place_with_conj(
                faer::Conj::No,
                theirs.as_mut(),
                Par::Seq,
                MemStack::new(&mut st),
            );
            // and A x = scale * x0 holds
            let mut ax = Mat::<f64>::zeros(n, b);
            for j in 0..n {
                for (i, v) in a.as_ref().row_idx_of_col(j).zip(a.as_ref().val_of_col(j)) {
                    for c in 0..b {
                        ax[(i, c)] += v * ours[(j, c)];
                        if i != j {
                            ax[(j, c)] += v * ours[(i, c)];
                        }
                    }
                }
            }
            let big = (0..n).map(|i| theirs[(i, 0)].abs()).fold(0.0, f64::max);
            for i in 0..n {
                for c in 0..b {
                    assert!((ours[(i, c)] - theirs[(i, c)]).abs() <= 1e-12 * big);
                    assert!((ax[(i, c)] - scale[i] * x0[(i, c)]).abs() <= 1e-9 * big);
                }
            }
        }
    }
}
