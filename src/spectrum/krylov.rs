//! Block Krylov–Schur (thick-restart block Lanczos) for the largest eigenvalues of an
//! operator `T` self-adjoint in the inner product `<x, y> = x^T M y` (M diagonal, the
//! `weight`), here the shift-inverted pencil `T = (L + s M)^{-1} M`, whose largest
//! eigenvalues `theta = 1/(lambda + s)` are the lowest `lambda` of `L phi = lambda M phi`.
//! The Ritz values kept are the largest in magnitude, in the order of `1/theta`: with a
//! shift inside the spectrum (`s < 0`) the pairs below it have negative `theta`.
//!
//! Why this method: shift-invert makes the wanted end of the spectrum well separated, and
//! a Krylov space reaches it with a few solves per wanted pair (subspace iteration would
//! need tens). Orthogonalisation is block classical Gram–Schmidt with dense
//! matrix–matrix products (BLAS-3 via faer's gemm): a first pass against the columns
//! the Lanczos recurrence couples (last two blocks, the kept Ritz vectors after a
//! restart), then one full pass against the whole basis (a third only if the norms drop
//! by half: "twice is enough"; its subtraction skipped, or limited to the columns that need
//! it, when the coefficients are at rounding level, see [`KrylovParams::ortho_skip`]), then
//! Cholesky-QR twice inside the block. The
//! coefficients `V^T M W` come from a streaming kernel ([`crate::spectrum::tsgemm`]). The projected
//! matrix `H = V^T M T V` comes for free from the Gram–Schmidt coefficients. Restarts keep
//! the best Ritz vectors (Krylov–Schur), so memory stays at `max_basis` columns.
//!
//! Why the M-inner product rather than the symmetrised `M^{1/2} C^{-1} M^{1/2}`: on real
//! scans with tiny triangles the latter's rounding errors are amplified by
//! `1/sqrt(m_i)` when mapped back to `phi`, which stalled residuals at ~1e-8 on man.off;
//! working with `phi` directly keeps errors relative to `phi` (as ARPACK does).
//!
//! The start block may be random (cold) or a previous frame's basis (warm); for a warm
//! start the block width is the number of warm vectors, so one expansion improves all of
//! them at once.

// Numerical code: `!(x > 0.0)` is deliberate (it is also true for NaN), and index
// loops over several parallel arrays read better than zipped iterators.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use crate::spectrum::pool;
use crate::spectrum::split;
use crate::spectrum::tsgemm::{inner_products, subtract_products};
use faer::linalg::matmul::matmul;
use faer::prelude::*;
use faer::{Accum, Mat, MatMut, MatRef};
use rand::Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// Parameters of one Krylov–Schur run.
#[derive(Clone, Debug)]
pub struct KrylovParams {
    /// Ritz pairs to return (wanted + guard band).
    pub nev: usize,
    /// Block width for a random (cold) start.
    pub block: usize,
    /// Largest basis size before a restart.
    pub max_basis: usize,
    /// Basis size of the first fill (before the first Rayleigh–Ritz); `0` or less than
    /// `max_basis` means `max_basis`. A warm start fills further once (see
    /// `SolverTuning::warm_first_basis_factor`), later cycles restart at `max_basis`.
    pub first_basis: usize,
    /// First fill only: also check at this basis size (`0`: only at the end of the fill),
    /// then every `check_step` columns. A failed check there does not restart: the fill
    /// goes on from the same basis, so an early check costs one Rayleigh–Ritz and the
    /// check, never the basis built so far.
    pub first_check: usize,
    /// Columns between the early checks of the first fill (at least one block).
    pub check_step: usize,
    /// Ritz vectors kept on restart (>= nev).
    pub keep: usize,
    /// Restart budget.
    pub max_restarts: usize,
    /// Seed for random start/replacement vectors.
    pub seed: u64,
    /// Largest M-inner product, relative to the M-norm of the block's shortest column,
    /// that the full Gram–Schmidt pass may leave in place instead of subtracting (0:
    /// always subtract). After the local pass (the columns the recurrence couples), what
    /// the full pass finds is rounding that the recurrence spread into the older columns:
    /// on the daemon_bench captures at tol 1e-4 (431 blocks, two warm frames) every
    /// coefficient was 1e-17 to 1e-13 of the column norm. Computing them is one read of
    /// the basis, subtracting them a second, so skipping the second halves the pass; where
    /// some pass the threshold, only the runs of columns holding them are subtracted
    /// (nearly always a few of the first columns, the converged Ritz directions). The
    /// coefficients are still computed for every block, so a loss of orthogonality that
    /// grows is removed once it exceeds this. What is left in stays in the Ritz vectors,
    /// amplified in their relative residuals by the spread of the eigenvalues: at 1e-10
    /// the tol-1e-8 solve of a 9.6k capture stalled at 3e-7, so the solver sets
    /// [`ortho_skip_for`] (tol / 1e6) and its retry 0.
    pub ortho_skip: f64,
}

/// [`KrylovParams::ortho_skip`] for a residual target `tol`: `tol * 1e-6`, at most
/// 1e-10 (stall ~3000 x the threshold measured, so a margin of 300 below `tol`).
pub fn ortho_skip_for(tol: f64) -> f64 {
    (tol * 1e-6).min(1e-10)
}

/// What the callback says about the current Ritz pairs.
pub enum Verdict {
    /// Accept: stop and return these pairs.
    Converged,
    /// Keep iterating.
    Continue,
}

/// Output of a run.
pub struct KrylovOutput {
    /// Ritz values largest in magnitude, in the order of `1/theta` (descending where all
    /// are positive), length nev.
    pub theta: Vec<f64>,
    /// Orthonormal Ritz vectors, n x nev.
    pub vectors: Mat<f64>,
    /// Restarts (Rayleigh–Ritz passes) done.
    pub iterations: usize,
    /// Columns passed through the operator.
    pub applications: usize,
    /// Whether the callback accepted the result.
    pub converged: bool,
    /// Milliseconds in the operator (solves), orthogonalisation, Rayleigh–Ritz and
    /// restarts, and the callback.
    pub apply_ms: f64,
    /// See `apply_ms`.
    pub orthogonalise_ms: f64,
    /// See `apply_ms`.
    pub rayleigh_ritz_ms: f64,
    /// See `apply_ms`.
    pub check_ms: f64,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Matrix–matrix product into `dst` (no allocation).
#[inline]
fn gemm(dst: MatMut<'_, f64>, accum: Accum, a: MatRef<'_, f64>, b: MatRef<'_, f64>, alpha: f64) {
    matmul(dst, accum, a, b, alpha, crate::spectrum::par());
    // faer's kernels leave the upper register state dirty (see crate::vzero).
    crate::vzero::clear();
}

/// M-norm of column j.
fn col_norm(x: MatRef<'_, f64>, j: usize, m: &[f64]) -> f64 {
    let c = x.col(j);
    let mut s = 0.0;
    for (i, mi) in m.iter().enumerate().take(c.nrows()) {
        s += c[i] * c[i] * mi;
    }
    s.sqrt()
}

/// M-inner product of columns i and j of `w`.
fn col_dot(w: MatRef<'_, f64>, i: usize, j: usize, m: &[f64]) -> f64 {
    let a = w.col(i);
    let b = w.col(j);
    let mut d = 0.0;
    for (t, mt) in m.iter().enumerate().take(a.nrows()) {
        d += a[t] * mt * b[t];
    }
    d
}

/// `mw <- diag(m) w`.
fn weigh(mut mw: MatMut<'_, f64>, w: MatRef<'_, f64>, m: &[f64]) {
    for j in 0..w.ncols() {
        let src = w.col(j);
        let mut dst = mw.rb_mut().col_mut(j);
        for (i, mi) in m.iter().enumerate() {
            dst[i] = mi * src[i];
        }
    }
}

/// Runs `(first, len)` of the rows of `coef` that hold a coefficient of magnitude
/// `bound` or more, into `runs` (cleared first). Runs less than [`RUN_GAP`] rows apart
/// are merged: subtracting a few small coefficients costs less than another product.
fn runs_above(coef: MatRef<'_, f64>, bound: f64, runs: &mut Vec<(usize, usize)>) {
    runs.clear();
    for i in 0..coef.nrows() {
        if !(0..coef.ncols()).any(|j| !(coef[(i, j)].abs() < bound)) {
            continue;
        }
        match runs.last_mut() {
            Some((s0, len)) if i < *s0 + *len + RUN_GAP => *len = i + 1 - *s0,
            _ => runs.push((i, 1)),
        }
    }
}

/// See [`runs_above`]: rows of small coefficients that may sit inside one run.
const RUN_GAP: usize = 4;

/// Scratch for [`orthonormalise`].
struct OrthoScratch<'a> {
    /// Runs of columns the full pass subtracts (see [`runs_above`]).
    runs: &'a mut Vec<(usize, usize)>,
    coef: MatMut<'a, f64>,
    tmp: MatMut<'a, f64>,
    r: MatMut<'a, f64>,
    mw: MatMut<'a, f64>,
}

/// M-orthonormalise the columns of `w` (n x b) against `v` (n x c, M-orthonormal) and
/// among themselves. Returns the number of columns replaced by random vectors (rank
/// deficiency: an invariant subspace was found, e.g. the constants of a component).
/// `coef` gets `V^T M W` (c x b, accumulated over all passes); `r` (b x b) gets the
/// in-block factor.
fn orthonormalise(
    v: MatRef<'_, f64>,
    local: &[(usize, usize)],
    mut w: MatMut<'_, f64>,
    sc: &mut OrthoScratch<'_>,
    m: &[f64],
    skip: f64,
    rng: &mut ChaCha8Rng,
) -> usize {
    let c = v.ncols();
    let b = w.ncols();
    let n = w.nrows();
    let mut coef = sc.coef.rb_mut().subrows_mut(0, c);
    let mut tmp = sc.tmp.rb_mut().subrows_mut(0, c);
    let mut r = sc.r.rb_mut();
    let mut mw = sc.mw.rb_mut();
    let runs = &mut *sc.runs;
    coef.fill(0.0);
    if c > 0 {
        // Pass 1 against the columns that carry T's large couplings (in exact arithmetic
        // the only ones: the kept Ritz vectors and the last two blocks), or against all
        // columns when no such set is given.
        let full = [(0usize, c)];
        let first: &[(usize, usize)] = if local.is_empty() { &full } else { local };
        for &(s0, len) in first {
            if len == 0 {
                continue;
            }
            let vs = v.subcols(s0, len);
            let mut t = tmp.rb_mut().subrows_mut(s0, len);
            weigh(mw.rb_mut(), w.rb(), m);
            inner_products(t.rb_mut(), vs, mw.rb());
            subtract_products(w.rb_mut(), vs, t.rb());
            for j in 0..b {
                for i in 0..len {
                    coef[(s0 + i, j)] += t[(i, j)];
                }
            }
        }
        // Pass 2 (and 3 if the norms dropped a lot: "twice is enough" only when the
        // first full pass did not cancel most of the vector) against every column.
        let mut passes = 0;
        loop {
            let before: f64 = (0..b)
                .map(|j| col_norm(w.rb(), j, m))
                .fold(f64::INFINITY, f64::min);
            weigh(mw.rb_mut(), w.rb(), m);
            inner_products(tmp.rb_mut(), v, mw.rb());
            if skip > 0.0 && !local.is_empty() && passes == 0 {
                // What the first pass left above rounding sits in a few columns, nearly
                // all among the first (the converged Ritz directions, where Lanczos loses
                // orthogonality): subtract only the runs of columns holding a coefficient
                // above the threshold (KrylovParams::ortho_skip); below it, the rest is
                // left in as it would be if every coefficient were that small.
                runs_above(tmp.rb(), before * skip, runs);
                if runs.is_empty() {
                    break;
                }
                for &(s0, len) in runs.iter() {
                    subtract_products(w.rb_mut(), v.subcols(s0, len), tmp.rb().subrows(s0, len));
                    for j in 0..b {
                        for i in s0..s0 + len {
                            coef[(i, j)] += tmp[(i, j)];
                        }
                    }
                }
            } else {
                subtract_products(w.rb_mut(), v, tmp.rb());
                for j in 0..b {
                    for i in 0..c {
                        coef[(i, j)] += tmp[(i, j)];
                    }
                }
            }
            passes += 1;
            let after: f64 = (0..b)
                .map(|j| col_norm(w.rb(), j, m))
                .fold(f64::INFINITY, f64::min);
            let need_more = local.is_empty() && passes < 2 || after < 0.5 * before;
            if !need_more || passes >= 3 {
                break;
            }
        }
    }
    r.fill(0.0);
    if cholqr2(w.rb_mut(), r.rb_mut(), mw.rb_mut(), m) {
        return 0;
    }
    r.fill(0.0);
    let mut replaced = 0;
    for j in 0..b {
        let before = col_norm(w.rb(), j, m);
        // twice against the earlier columns of this block
        for _pass in 0..2 {
            for i in 0..j {
                let d = col_dot(w.rb(), i, j, m);
                r[(i, j)] += d;
                for t in 0..n {
                    let wi = w[(t, i)];
                    w[(t, j)] -= d * wi;
                }
            }
        }
        let mut nrm = col_norm(w.rb(), j, m);
        if !(nrm > 1e-10 * before.max(f64::MIN_POSITIVE)) || !nrm.is_finite() {
            // Rank deficiency: the Krylov space is invariant in this direction. Continue
            // with a random direction orthogonal to everything (its coupling is zero).
            replaced += 1;
            for i in 0..j {
                r[(i, j)] = 0.0;
            }
            for t in 0..n {
                w[(t, j)] = rng.gen_range(-1.0..1.0);
            }
            for _pass in 0..2 {
                if c > 0 {
                    weigh(mw.rb_mut().subcols_mut(0, 1), w.rb().subcols(j, 1), m);
                    let mut cj = tmp.rb_mut().subcols_mut(0, 1);
                    inner_products(cj.rb_mut(), v, mw.rb().subcols(0, 1));
                    gemm(w.rb_mut().subcols_mut(j, 1), Accum::Add, v, cj.rb(), -1.0);
                }
                for i in 0..j {
                    let d = col_dot(w.rb(), i, j, m);
                    for t in 0..n {
                        let wi = w[(t, i)];
                        w[(t, j)] -= d * wi;
                    }
                }
            }
            nrm = col_norm(w.rb(), j, m);
            r[(j, j)] = 0.0;
        } else {
            r[(j, j)] = nrm;
        }
        let inv = 1.0 / nrm;
        for t in 0..n {
            w[(t, j)] *= inv;
        }
    }
    replaced
}

/// One Cholesky-QR pass in the M-inner product: `W <- W R^{-1}` with
/// `R^T R = W^T M W`. Fails (returns None) when the block is numerically rank deficient
/// (then the caller falls back to Gram–Schmidt with replacement).
fn cholqr(mut w: MatMut<'_, f64>, mut mw: MatMut<'_, f64>, m: &[f64]) -> Option<Mat<f64>> {
    let b = w.ncols();
    let mut g = Mat::<f64>::zeros(b, b);
    weigh(mw.rb_mut(), w.rb(), m);
    inner_products(g.as_mut(), w.rb(), mw.rb());
    let llt = g.as_ref().llt(faer::Side::Lower).ok()?;
    let l = llt.L();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for i in 0..b {
        lo = lo.min(l[(i, i)]);
        hi = hi.max(l[(i, i)]);
    }
    // cond(W) ~ hi / lo; squaring in W^T W loses digits beyond 1e-6
    if !(lo > 1e-6 * hi) || !hi.is_finite() {
        return None;
    }
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        l,
        w.rb_mut().transpose_mut(),
        crate::spectrum::par(),
    );
    // The dense Cholesky and triangular solve run faer's kernels too (see crate::vzero).
    crate::vzero::clear();
    Some(l.transpose().to_owned())
}

/// CholQR2: two Cholesky-QR passes (the second repairs the first's loss of
/// orthogonality); all BLAS-3. `r` gets the combined triangular factor.
fn cholqr2(
    mut w: MatMut<'_, f64>,
    mut r: MatMut<'_, f64>,
    mut mw: MatMut<'_, f64>,
    m: &[f64],
) -> bool {
    let Some(r1) = cholqr(w.rb_mut(), mw.rb_mut(), m) else {
        return false;
    };
    let Some(r2) = cholqr(w.rb_mut(), mw.rb_mut(), m) else {
        return false;
    };
    gemm(r.rb_mut(), Accum::Replace, r2.as_ref(), r1.as_ref(), 1.0);
    true
}

/// Run block Krylov–Schur on `apply` (in place: `x <- T x`), starting from `start`
/// (n x p, any rank; random if `None`), in the inner product weighted by `weight`.
/// `check` is called after every Rayleigh–Ritz with the leading `nev` Ritz values
/// (largest in magnitude, ordered by `1/theta`) and their M-orthonormal Ritz vectors.
pub fn krylov_schur(
    n: usize,
    weight: &[f64],
    apply: &mut dyn FnMut(MatMut<'_, f64>),
    start: Option<MatRef<'_, f64>>,
    params: &KrylovParams,
    check: &mut dyn FnMut(&[f64], MatRef<'_, f64>) -> Verdict,
) -> KrylovOutput {
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let nev = params.nev.min(n);
    let m = params.max_basis.min(n).max(nev + 1);
    // the first fill may go further than later cycles; allocate for the larger
    let m_first = params.first_basis.min(n).max(m);
    // block width: the warm block's width, else the cold block
    let bw = match start {
        Some(s) => s.ncols().max(1),
        None => params.block.max(1),
    }
    .min(m.saturating_sub(nev).max(1))
    .min(n);
    let keep = params.keep.clamp(nev, m.saturating_sub(bw).max(nev));

    // Buffers that grow with n or the basis come from the pool (pages already mapped;
    // it leaves the small ones to the allocator, see spectrum::pool).
    let mut v = pool::zeros(n, m_first);
    let mut w = Mat::<f64>::zeros(n, bw);
    let mut h = pool::zeros(m_first, m_first);
    let mut coef = Mat::<f64>::zeros(m_first, bw);
    let mut tmp = Mat::<f64>::zeros(m_first, bw);
    let mut r = Mat::<f64>::zeros(bw, bw);
    let mut mw = Mat::<f64>::zeros(n, bw);
    let mut ybuf = pool::zeros(n, keep);
    let mut s_sel = pool::zeros(m_first, keep);
    let mut runs: Vec<(usize, usize)> = Vec::with_capacity(m_first);

    // Start block.
    match start {
        Some(s) => {
            let p = s.ncols().min(bw);
            for j in 0..bw {
                for i in 0..n {
                    w[(i, j)] = if j < p {
                        s[(i, j)]
                    } else {
                        rng.gen_range(-1.0..1.0)
                    };
                }
            }
        }
        None => {
            for j in 0..bw {
                for i in 0..n {
                    w[(i, j)] = rng.gen_range(-1.0..1.0);
                }
            }
        }
    }
    orthonormalise(
        v.as_ref().subcols(0, 0),
        &[],
        w.as_mut(),
        &mut OrthoScratch {
            runs: &mut runs,
            coef: coef.as_mut(),
            tmp: tmp.as_mut(),
            r: r.as_mut(),
            mw: mw.as_mut(),
        },
        weight,
        0.0,
        &mut rng,
    );
    v.as_mut().subcols_mut(0, bw).copy_from(w.as_ref());
    let mut cur = bw; // columns in V
    let mut last = 0; // first column of the newest (not yet expanded) block
    let mut applications = 0;
    let mut iterations = 0;
    let mut theta = vec![0.0; nev];
    let mut rows_done = vec![0usize; m_first];
    // basis size that ends the current fill: m_first once, then m
    let mut limit = m_first;
    let (mut apply_ms, mut orthogonalise_ms, mut rayleigh_ritz_ms, mut check_ms) =
        (0.0, 0.0, 0.0, 0.0);
    let mut arrow = 0usize; // kept Ritz vectors after a restart
                            // Early checks of the first fill (see `KrylovParams::first_check`).
    let mut next_check = if params.first_check > 0 && params.first_check < m_first {
        params.first_check
    } else {
        usize::MAX
    };
    let check_step = params.check_step.max(bw);
    // The last check was an early one that failed: go on filling the same basis.
    let mut resume = false;
    let mut early_checks = 0;
    loop {
        if resume {
            v.as_mut().subcols_mut(cur, bw).copy_from(w.as_ref());
            last = cur;
            cur += bw;
            resume = false;
        }
        let mut early = false;
        // Expand until the basis is full (or an early check is due); the last W stays
        // pending.
        loop {
            w.as_mut().copy_from(v.as_ref().subcols(last, bw));
            let t = Instant::now();
            apply(w.as_mut());
            apply_ms += ms(t);
            let t = Instant::now();
            applications += bw;
            // Where T's couplings are in exact arithmetic: the first block after a restart
            // couples to the kept Ritz vectors [0, arrow) (Krylov–Schur's arrow); every
            // later block only to itself and the previous block.
            let local = if last == arrow {
                [(0, cur), (0, 0)]
            } else {
                let recent = last.saturating_sub(bw).max(arrow);
                [(recent, cur - recent), (0, 0)]
            };
            orthonormalise(
                v.as_ref().subcols(0, cur),
                &local,
                w.as_mut(),
                &mut OrthoScratch {
                    runs: &mut runs,
                    coef: coef.as_mut(),
                    tmp: tmp.as_mut(),
                    r: r.as_mut(),
                    mw: mw.as_mut(),
                },
                weight,
                params.ortho_skip,
                &mut rng,
            );
            orthogonalise_ms += ms(t);
            // Column block `last` of H: rows 0..cur are V^T T Q_last.
            for j in 0..bw {
                for i in 0..cur {
                    h[(i, last + j)] = coef[(i, j)];
                }
                rows_done[last + j] = cur;
            }
            if cur + bw > limit {
                break;
            }
            if cur >= next_check {
                next_check = cur + check_step;
                early = true;
                break;
            }
            v.as_mut().subcols_mut(cur, bw).copy_from(w.as_ref());
            last = cur;
            cur += bw;
        }
        // Symmetric projected matrix. Column j of H holds V^T T v_j for rows computed when
        // its block was expanded (rows_done[j]); entries below that are zero in exact
        // arithmetic, except the coupling to the next block, which appears as the
        // transposed entry of the later column. Where both triangles were computed,
        // average them.
        let t_rr = Instant::now();
        let mut hs = Mat::<f64>::zeros(cur, cur);
        for j in 0..cur {
            hs[(j, j)] = h[(j, j)];
            for i in (j + 1)..cur {
                let val = if i < rows_done[j] {
                    0.5 * (h[(i, j)] + h[(j, i)])
                } else {
                    h[(j, i)]
                };
                hs[(i, j)] = val;
                hs[(j, i)] = val;
            }
        }
        let evd = hs.as_ref().self_adjoint_eigen(faer::Side::Lower);
        crate::vzero::clear();
        let evd = match evd {
            Ok(e) => e,
            Err(_) => {
                return KrylovOutput {
                    theta,
                    vectors: Mat::zeros(n, nev),
                    iterations,
                    applications,
                    converged: false,
                    apply_ms,
                    orthogonalise_ms,
                    rayleigh_ritz_ms,
                    check_ms,
                }
            }
        };
        let s = evd.S().column_vector();
        let u = evd.U();
        let kk = keep.min(cur);
        // The kk largest |theta|, ordered by 1/theta ascending (lambda ascending): with a
        // shift below the spectrum every theta is positive and this is descending theta.
        let mut order: Vec<usize> = (0..cur).collect();
        order.sort_by(|&a, &b| s[b].abs().total_cmp(&s[a].abs()));
        order.truncate(kk);
        order.sort_by(|&a, &b| (1.0 / s[a]).total_cmp(&(1.0 / s[b])));
        for (t, &idx) in order.iter().enumerate() {
            for i in 0..cur {
                s_sel[(i, t)] = u[(i, idx)];
            }
        }
        for (t, th) in theta.iter_mut().enumerate().take(nev) {
            *th = s[order[t]];
        }
        // Ritz vectors: the nev the check needs now; the rest of the kept ones only if
        // it asks for a restart (a quarter of this product saved on the last cycle).
        let nv = nev.min(kk);
        split::matmul_rows(
            ybuf.as_mut().subcols_mut(0, nv),
            Accum::Replace,
            v.as_ref().subcols(0, cur),
            s_sel.as_ref().subrows(0, cur).subcols(0, nv),
            1.0,
        );
        iterations += 1;
        rayleigh_ritz_ms += ms(t_rr);
        let t = Instant::now();
        let verdict = check(&theta, ybuf.as_ref().subcols(0, nev));
        check_ms += ms(t);
        if early {
            early_checks += 1;
        }
        if matches!(verdict, Verdict::Converged) || iterations - early_checks >= params.max_restarts
        {
            let conv = matches!(verdict, Verdict::Converged);
            let mut vectors = Mat::<f64>::zeros(n, nev);
            vectors.copy_from(ybuf.as_ref().subcols(0, nev));
            return KrylovOutput {
                theta,
                vectors,
                iterations,
                applications,
                converged: conv,
                apply_ms,
                orthogonalise_ms,
                rayleigh_ritz_ms,
                check_ms,
            };
        }
        if early {
            // V, H and the pending W are untouched by the Rayleigh–Ritz: fill on.
            resume = true;
            continue;
        }
        next_check = usize::MAX;
        limit = m;
        let t_rr = Instant::now();
        if kk > nv {
            split::matmul_rows(
                ybuf.as_mut().subcols_mut(nv, kk - nv),
                Accum::Replace,
                v.as_ref().subcols(0, cur),
                s_sel.as_ref().subrows(0, cur).subcols(nv, kk - nv),
                1.0,
            );
        }
        rayleigh_ritz_ms += ms(t_rr);
        // Thick restart: V <- [Y_keep, W_pending]; H <- diag(theta_keep).
        v.as_mut()
            .subcols_mut(0, kk)
            .copy_from(ybuf.as_ref().subcols(0, kk));
        h.fill(0.0);
        for t in 0..kk {
            h[(t, t)] = s[order[t]];
            rows_done[t] = kk;
        }
        // W is orthogonal to the old V, hence to its Ritz vectors.
        v.as_mut().subcols_mut(kk, bw).copy_from(w.as_ref());
        last = kk;
        cur = kk + bw;
        arrow = kk;
    }
}
