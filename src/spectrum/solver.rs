//! The solve pipeline: operators -> shifted Cholesky (cached symbolic) -> Krylov–Schur
//! -> verification -> retry / fallback. [`solve_pencil`] runs it on given matrices (used by
//! the benchmark on exported Matrix Market files and by tests).

// Numerical code: `!(x > 0.0)` is deliberate (it is also true for NaN), and index
// loops over several parallel arrays read better than zipped iterators.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use super::krylov::{krylov_schur, ortho_skip_for, KrylovParams, Verdict};
use super::pool;
use super::trisolve::{self, SimplicialFactor};
use super::verify::{self, Residuals};
use super::{split, EigenParams, SolveReport, Spectrum, SpectrumError, WarmStart};
use crate::mesh::Mesh;
use crate::operators;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::prelude::*;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::SparseColMat;
use faer::{Mat, MatMut, MatRef, Side};
use rand::Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::cell::RefCell;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Guard-band size for k wanted pairs: enough to complete a degenerate cluster that
/// straddles k (sphere multiplicities 2l+1 ~ 2 sqrt(k)) and to see the next gap.
pub fn guard_band(k: usize) -> usize {
    (k / 10).max(2 * ((k as f64).sqrt() as usize)).max(6)
}

/// Tunables of the block method (defaults chosen by measurement, see the benchmark).
#[derive(Clone, Debug)]
pub struct SolverTuning {
    /// Cold block width.
    pub block: usize,
    /// Basis size as a multiple of nev.
    pub basis_factor: f64,
    /// Restart budget (cold).
    pub max_restarts: usize,
    /// Restart budget of a warm attempt before falling back to cold.
    pub warm_restarts: usize,
    /// Fraction of the basis beyond nev kept on restart (Krylov–Schur "thickness").
    pub keep_fraction: f64,
    /// Force the supernodal Cholesky (else faer picks by flop ratio).
    pub supernodal: bool,
    /// Warm start: block width (random mixes of the previous basis).
    pub warm_block: usize,
    /// Warm start: basis size as a multiple of nev.
    pub warm_basis_factor: f64,
    /// Warm start: size of the first fill as a multiple of nev (later cycles restart at
    /// `warm_basis_factor`). From a previous frame's basis the first Rayleigh–Ritz at
    /// 3 nev verified in every case measured (352 solves, one Rayleigh–Ritz, vs 376–392
    /// solves and three for cold; 2.75 nev missed, 3.5 nev cost more dense work), while
    /// a cold start does not converge there (504 solves at a 3 nev basis).
    pub warm_first_basis_factor: f64,
    /// Warm start: the first fill is also checked at this size (a multiple of nev), then
    /// every `warm_check_step_factor` nev up to `warm_first_basis_factor`, filling on
    /// from the same basis when a check fails ([`KrylovParams::first_check`]); 0 = only
    /// at the end of the fill.
    pub warm_first_check_factor: f64,
    /// Warm start: spacing of those checks, a multiple of nev.
    pub warm_check_step_factor: f64,
    /// Shift inside the spectrum at loose tolerances ([`solve_pencil`]); off with
    /// `HKT_EIGS_INTERIOR=0` (for comparisons).
    pub interior_shift: bool,
    /// `warm_first_check_factor` with an interior shift, which converges in a smaller
    /// basis (the smaller of the two is used).
    pub interior_first_check_factor: f64,
}

impl SolverTuning {
    /// [`SolverTuning::from_env`], then `HKT_EIGS_TUNE_DIRICHLET` (same format) for the
    /// Dirichlet solves of [`crate::features::boundary`] (a benchmark knob).
    pub fn dirichlet_from_env() -> Self {
        match std::env::var("HKT_EIGS_TUNE_DIRICHLET") {
            Ok(s) => Self::parse(&s),
            Err(_) => Self {
                // A previous frame's Dirichlet basis is a weaker start than its Neumann
                // basis (the scan boundary, where its vectors vanish, moves): on the
                // daemon_bench captures at tol 1e-4 the check at 2.5 nev failed on most
                // frames and the one at 2.75 nev passed (median 336 solves; CPU 293 ms
                // against 319 ms when checking from 2.5 nev).
                warm_first_check_factor: 2.75,
                // With an interior shift the check at 2.5 nev passed (304 solves); from
                // 2.0 two more checks failed first.
                interior_first_check_factor: 2.5,
                ..Self::from_env()
            },
        }
    }

    /// Defaults, overridden by `HKT_EIGS_TUNE="block,basis_factor,keep_fraction,supernodal,
    /// warm_block,warm_basis_factor,warm_first_basis_factor,warm_first_check_factor,
    /// warm_check_step_factor"` (a knob for the benchmark's
    /// parameter sweeps; trailing entries may be left out).
    pub fn from_env() -> Self {
        match std::env::var("HKT_EIGS_TUNE") {
            Ok(s) => Self::parse(&s),
            Err(_) => Self::default(),
        }
    }

    /// The defaults with the entries of a `HKT_EIGS_TUNE` string applied.
    fn parse(s: &str) -> Self {
        let mut t = Self::default();
        {
            let v: Vec<f64> = s.split(',').filter_map(|x| x.trim().parse().ok()).collect();
            if let Some(b) = v.first() {
                t.block = (*b as usize).max(1);
            }
            if let Some(f) = v.get(1) {
                t.basis_factor = f.max(1.1);
            }
            if let Some(k) = v.get(2) {
                t.keep_fraction = k.clamp(0.0, 0.9);
            }
            if let Some(s) = v.get(3) {
                t.supernodal = *s != 0.0;
            }
            if let Some(b) = v.get(4) {
                t.warm_block = (*b as usize).max(1);
            }
            if let Some(f) = v.get(5) {
                t.warm_basis_factor = f.max(1.1);
            }
            if let Some(f) = v.get(6) {
                t.warm_first_basis_factor = f.max(1.1);
            }
            if let Some(f) = v.get(7) {
                t.warm_first_check_factor = f.max(0.0);
            }
            if let Some(f) = v.get(8) {
                t.warm_check_step_factor = f.max(0.01);
            }
        }
        t
    }
}

impl Default for SolverTuning {
    fn default() -> Self {
        Self {
            block: 8,
            basis_factor: 2.0,
            max_restarts: 60,
            warm_restarts: 6,
            keep_fraction: 1.0 / 3.0,
            supernodal: false,
            warm_block: 8,
            warm_basis_factor: 2.0,
            warm_first_basis_factor: 3.0,
            warm_first_check_factor: 2.5,
            warm_check_step_factor: 0.25,
            interior_shift: !std::env::var("HKT_EIGS_INTERIOR").is_ok_and(|v| v.trim() == "0"),
            interior_first_check_factor: 2.0,
        }
    }
}

/// Size of the random part of a warm start block, relative to its mixes of the previous
/// basis (see [`solve_pencil`]).
const WARM_NOISE: f64 = 0.3;

/// Tightest tolerance at which a warm start's first fill is checked before it ends.
const EARLY_CHECK_MIN_TOL: f64 = 1e-6;

/// The shift-inverted operator `x <- (L + sM)^{-1} M x` (self-adjoint in the M-inner
/// product).
pub struct ShiftInvert {
    symbolic: Arc<SymbolicCholesky<usize>>,
    values: Vec<f64>,
    mass: Vec<f64>,
    /// Solve workspaces (one per half of a block, see [`ShiftInvert::apply`]), sized for
    /// the widest part seen so far.
    scratch: RefCell<(usize, MemBuffer, MemBuffer)>,
    /// Buffers of the interleaved simplicial solves ([`crate::spectrum::trisolve`]), one
    /// per half.
    interleaved: RefCell<(Vec<f64>, Vec<f64>)>,
    /// The shift s of `L + s M` (negative: `sigma = -s` inside the spectrum, and the
    /// factor is LDL^T).
    pub shift: f64,
}

impl ShiftInvert {
    /// Apply in place to every column of `x`. Blocks of two or more columns on meshes of
    /// [`split::MIN_SPLIT_ROWS`] vertices or more are solved as two halves of their
    /// columns, on two threads when the solve has a partner ([`split`]), else one after
    /// the other. In halves also on one thread when faer solves (a supernodal factor, or
    /// `HKT_TRISOLVE=faer`): its supernodal solves round a column differently in a block
    /// of 8 than in a block of 4 (a 10k-vertex sphere's eigenvalues moved in the 15th
    /// digit), and a spectrum should not depend on the thread count. The interleaved
    /// simplicial solve ([`crate::spectrum::trisolve`]) rounds a column the same at any
    /// width, so on one thread it takes the block whole (the factor read once, not twice:
    /// 11.6k vertices, 8 columns, 0.66 against 0.97 ms in halves).
    pub fn apply(&self, mut x: MatMut<'_, f64>) {
        let par = crate::spectrum::par();
        let b = x.ncols();
        let indefinite = self.shift < 0.0;
        let simplicial = match (self.symbolic.raw(), interleaved_solves()) {
            (SymbolicCholeskyRaw::Simplicial(s), true) => {
                let f = SimplicialFactor::new(
                    s.col_ptr(),
                    s.row_idx(),
                    &self.values,
                    self.symbolic.perm().map(|p| p.arrays()),
                );
                Some(if indefinite { f.ldlt() } else { f })
            }
            _ => None,
        };
        let simplicial = simplicial.as_ref();
        // The interleaved solve rounds every column the same whatever the block's width,
        // so on one thread it takes the block whole (the factor read once, not twice).
        let whole = simplicial.is_some() && b <= trisolve::MAX_WIDTH && !split::joins_in_parallel();
        let halves = !whole && b >= 2 && split::halves(x.nrows()).is_some();
        // faer's workspace, for the widest part solved at once (the right half when b is
        // odd), in case faer takes over.
        let widest = if halves { b - b / 2 } else { b };
        let mut sc = self.scratch.borrow_mut();
        if sc.0 < widest {
            let req = self.symbolic.solve_in_place_scratch::<f64>(widest, par);
            *sc = (widest, MemBuffer::new(req), MemBuffer::new(req));
        }
        let (_, s0, s1) = &mut *sc;
        let mut ib = self.interleaved.borrow_mut();
        let (i0, i1) = &mut *ib;
        let llt = LltRef::new(&self.symbolic, &self.values);
        let ldlt = LdltRef::new(&self.symbolic, &self.values);
        let mass = &self.mass[..];
        let solve = move |mut x: MatMut<'_, f64>, buf: &mut MemBuffer, ibuf: &mut Vec<f64>| {
            if let Some(f) = simplicial {
                if f.solve_scaled(mass, x.rb_mut(), ibuf) {
                    return;
                }
            }
            scale_rows(x.rb_mut(), mass);
            if indefinite {
                ldlt.solve_in_place_with_conj(faer::Conj::No, x, par, MemStack::new(buf));
            } else {
                llt.solve_in_place_with_conj(faer::Conj::No, x, par, MemStack::new(buf));
            }
            // faer's kernels leave the upper register state dirty (see crate::vzero).
            crate::vzero::clear();
        };
        if halves {
            let (left, right) = x.rb_mut().split_at_col_mut(b / 2);
            split::join(|| solve(left, s0, i0), || solve(right, s1, i1));
        } else {
            solve(x, s0, i0);
        }
    }

    /// Non-zeros of the Cholesky factor (fill).
    pub fn factor_nnz(&self) -> usize {
        self.values.len()
    }

    /// The symbolic analysis of `L + sM` (also that of `L - sigma M`, same pattern; see
    /// [`super::inertia::count_below`]).
    pub fn symbolic(&self) -> &Arc<SymbolicCholesky<usize>> {
        &self.symbolic
    }
}

/// Whether simplicial factors are solved by [`crate::spectrum::trisolve`] (the default)
/// rather than faer's own solve (`HKT_TRISOLVE=faer`, for comparisons).
fn interleaved_solves() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| !std::env::var("HKT_TRISOLVE").is_ok_and(|v| v.trim() == "faer"))
}

/// Multiply row i of `x` by `d[i]`.
pub fn scale_rows(mut x: MatMut<'_, f64>, d: &[f64]) {
    for j in 0..x.ncols() {
        let c = x
            .rb_mut()
            .col_mut(j)
            .try_as_col_major_mut()
            .expect("contiguous column");
        for (v, s) in c.as_slice_mut().iter_mut().zip(d) {
            *v *= s;
        }
    }
}

struct CachedSymbolic {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    supernodal: bool,
    symbolic: Arc<SymbolicCholesky<usize>>,
}

/// One cached symbolic analysis: the tracker solves frame after frame, often with the
/// same connectivity; the fill-reducing ordering and elimination tree do not change.
static SYMBOLIC_CACHE: Mutex<Option<Arc<CachedSymbolic>>> = Mutex::new(None);

/// The lower triangle of `L + shift M`, with an explicit diagonal for every vertex: the
/// matrix [`factorise`] factors, and (with a negative shift) the one
/// [`super::inertia::count_below`] counts on, so both share one symbolic analysis.
pub(crate) fn lower_shifted(
    l: &SparseColMat<usize, f64>,
    mass: &[f64],
    shift: f64,
) -> Result<SparseColMat<usize, f64>, SpectrumError> {
    let n = l.nrows();
    // The lower triangle of C = L + sM, with an explicit diagonal for every vertex (L may
    // lack one for isolated vertices), column by column from L's sorted columns (faer's
    // triplet constructor sorted them all again: a few ms at 11.6k vertices; the sums
    // are of two terms, so the same bits).
    let rows = l.symbolic().row_idx();
    let vals = l.val();
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::with_capacity(vals.len() / 2 + n);
    let mut values = Vec::with_capacity(vals.len() / 2 + n);
    col_ptr.push(0);
    for j in 0..n {
        let mut diag = shift * mass[j];
        let start = row_idx.len();
        row_idx.push(j);
        values.push(0.0);
        let mut prev = j;
        for p in l.as_ref().col_range(j) {
            let r = rows[p];
            if r == j {
                diag += vals[p];
            } else if r > j {
                if r <= prev {
                    return Err(SpectrumError::Factorisation(format!(
                        "column {j} of L is not sorted"
                    )));
                }
                prev = r;
                row_idx.push(r);
                values.push(vals[p]);
            }
        }
        values[start] = diag;
        col_ptr.push(row_idx.len());
    }
    Ok(SparseColMat::<usize, f64>::new(
        faer::sparse::SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx),
        values,
    ))
}

/// Factorise `C = L + s M`, reusing the cached symbolic analysis when the pattern matches.
/// `supernodal` forces the supernodal (BLAS-3, faster multi-column solves) variant;
/// `false` lets faer choose. Returns the operator, symbolic ms, numeric ms, reused flag.
pub fn factorise(
    l: &SparseColMat<usize, f64>,
    mass: &[f64],
    shift: f64,
    supernodal: bool,
) -> Result<(ShiftInvert, f64, f64, bool), SpectrumError> {
    let c = lower_shifted(l, mass, shift)?;
    let t = Instant::now();
    let cached = SYMBOLIC_CACHE.lock().map(|g| g.clone()).unwrap_or(None);
    let (symbolic, reused) = match cached {
        Some(cs)
            if cs.supernodal == supernodal
                && cs.col_ptr.as_slice() == c.symbolic().col_ptr()
                && cs.row_idx.as_slice() == c.symbolic().row_idx() =>
        {
            (cs.symbolic.clone(), true)
        }
        _ => {
            let params = CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: if supernodal {
                    SupernodalThreshold::FORCE_SUPERNODAL
                } else {
                    SupernodalThreshold::AUTO
                },
                ..Default::default()
            };
            let s = Arc::new(
                factorize_symbolic_cholesky(
                    c.symbolic(),
                    Side::Lower,
                    SymmetricOrdering::Amd,
                    params,
                )
                .map_err(|e| SpectrumError::Factorisation(format!("symbolic: {e:?}")))?,
            );
            if let Ok(mut g) = SYMBOLIC_CACHE.lock() {
                *g = Some(Arc::new(CachedSymbolic {
                    col_ptr: c.symbolic().col_ptr().to_vec(),
                    row_idx: c.symbolic().row_idx().to_vec(),
                    supernodal,
                    symbolic: s.clone(),
                }));
            }
            (s, false)
        }
    };
    let symbolic_ms = ms(t);
    let t = Instant::now();
    let par = crate::spectrum::par();
    let values = if shift < 0.0 {
        // Indefinite (a shift inside the spectrum, see factorise_interior).
        super::inertia::numeric_ldlt(&symbolic, &c, par)?
    } else {
        let mut values = vec![0.0; symbolic.len_val()];
        let mut buf =
            MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()));
        symbolic
            .factorize_numeric_llt::<f64>(
                &mut values,
                c.as_ref(),
                Side::Lower,
                LltRegularization::default(),
                par,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .map_err(|e| SpectrumError::Factorisation(format!("{e:?}")))?;
        values
    };
    crate::vzero::clear();
    let numeric_ms = ms(t);
    Ok((
        ShiftInvert {
            symbolic,
            values,
            mass: mass.to_vec(),
            scratch: RefCell::new((
                0,
                MemBuffer::new(faer::dyn_stack::StackReq::EMPTY),
                MemBuffer::new(faer::dyn_stack::StackReq::EMPTY),
            )),
            interleaved: RefCell::new((Vec::new(), Vec::new())),
            shift,
        },
        symbolic_ms,
        numeric_ms,
        reused,
    ))
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Tightest tolerance at which [`solve_pencil`] shifts inside the spectrum.
pub const INTERIOR_MIN_TOL: f64 = 1e-6;

/// First guess of an interior shift, as a fraction of Weyl's estimate of lambda_k,
/// `4 pi k / area` (on the ~10k-vertex captures, k = 100: 51-53 of nev = 120 Neumann
/// eigenvalues below it, 12-13 Dirichlet ones; 0.25, and 0.35 retried at half of it,
/// cost 272 warm Neumann solves, 0.3 240).
const INTERIOR_FRACTION: f64 = 0.3;

/// Most eigenvalues an interior shift may have below it, as a fraction of nev: the
/// wanted pairs are the largest `|theta|` only while `sigma` is below about half of
/// lambda_nev, which a count under nev / 2 ensures where the count grows no faster
/// than linearly (Weyl's law with a Neumann boundary: concave).
const INTERIOR_MAX_BELOW: f64 = 0.45;

/// Where a shift with too many eigenvalues below it aims next, a fraction of nev.
const INTERIOR_RETRY_BELOW: f64 = 0.35;

/// Factorise `L - sigma M` (LDL^T, indefinite) with `sigma` inside the wanted part of the
/// spectrum: about a third to a half of the way up to lambda_k, where at most
/// [`INTERIOR_MAX_BELOW`] nev eigenvalues lie below it (counted from the factor's
/// pivots, Sylvester's law; lowered until so, at most three factorisations).
/// `Interior::op` is `None` when none is found or a factorisation fails; the caller then
/// shifts below the spectrum.
///
/// Why: with `sigma` near zero, `theta = 1/(lambda - sigma)` crowds the pairs near
/// lambda_k against the unwanted ones above (`lambda_k / lambda_{k+g}`); with `sigma`
/// inside, their separation is `(lambda_k - sigma) / (lambda_{k+g} - sigma)`, and the
/// Krylov space converges in fewer solves. The wanted pairs are then the largest
/// `|theta|` (the ones below `sigma` have negative theta, all larger in magnitude than
/// the unwanted ones while `sigma` < lambda_{k+g} / 2, which the count bounds; the count
/// check after the solve catches a pair missed anyway). Measured at the tracker's tol
/// 1e-4 (`bench_eigs frame --frames 6 --tol 1e-4`, ~10k-vertex captures, k = 100,
/// medians over the frames, `HKT_EIGS_INTERIOR=0` for the shift below): warm Neumann
/// 296 -> 256 solves (CPU 443-475 -> 374-376 ms), warm Dirichlet 336 -> 304 (459-462 ->
/// 355 ms, its first check at 2.5 nev), cold Dirichlet 400 -> 320 (583-585 -> 386-389
/// ms), cold Neumann 304 both; `daemon_bench --frames 20` (three runs each, interleaved)
/// eigen stage 796-890 -> 716-750 ms with the same tracks and score. Cold at tol 1e-8
/// on cow.off subdivided: 392 -> 312 solves, two Rayleigh–Ritz passes instead of three;
/// but why only at loose tolerances: the rounding floor of the lowest pairs' relative
/// residuals grows by about `sigma / delta` (delta: the distance from `sigma` to the
/// nearest eigenvalue), there 2e-11 -> 2e-10 - 2e-9, and with `sigma` near an
/// eigenvalue (0.2 of Weyl's lambda_k) the pair next to zero stalled at 2e-8 and the
/// solve did not converge.
fn factorise_interior(
    l: &SparseColMat<usize, f64>,
    mass: &[f64],
    k: usize,
    nev: usize,
    supernodal: bool,
) -> Interior {
    let area: f64 = mass.iter().sum();
    let mut sigma = INTERIOR_FRACTION * 4.0 * std::f64::consts::PI * k as f64 / area;
    let mut out = Interior::default();
    for _ in 0..3 {
        if !(sigma.is_finite() && sigma > 0.0) {
            return out;
        }
        let Ok((op, s_ms, n_ms, reused)) = factorise(l, mass, -sigma, supernodal) else {
            return out;
        };
        out.symbolic_ms += s_ms;
        out.numeric_ms += n_ms;
        // whether this solve found the symbolic analysis cached (the first try's answer)
        out.reused.get_or_insert(reused);
        let Ok(below) = super::inertia::negative_pivots(&op.symbolic, &op.values) else {
            return out;
        };
        if std::env::var_os("HKT_EIGS_DEBUG").is_some() {
            eprintln!("interior shift {sigma:.4e}: {below} eigenvalues below (nev {nev})");
        }
        if below as f64 <= INTERIOR_MAX_BELOW * nev as f64 {
            out.op = Some(op);
            return out;
        }
        // Too many below (a long scan boundary lowers the Neumann eigenvalues): aim at
        // INTERIOR_RETRY_BELOW nev, as if the count grew linearly (it grows faster
        // near zero there, so this lands below the aim).
        sigma *= (INTERIOR_RETRY_BELOW * nev as f64 / below as f64).min(0.9);
    }
    out
}

/// What [`factorise_interior`] found, and what it spent looking.
#[derive(Default)]
struct Interior {
    /// The factorised operator, `None` when no interior shift was found.
    op: Option<ShiftInvert>,
    symbolic_ms: f64,
    numeric_ms: f64,
    /// Whether the first factorisation found the symbolic analysis cached.
    reused: Option<bool>,
}

/// A shift well below the first non-zero eigenvalue but large enough to keep `L + sM`
/// well conditioned: `1e-3 * trace(L) / (n * trace(M))`, about `3e-3 / area` on a
/// regular mesh, while `lambda_1` of any reasonable shape is `O(10 / area)`.
pub fn default_shift(l: &SparseColMat<usize, f64>, mass: &[f64]) -> f64 {
    let n = l.nrows();
    let rows = l.symbolic().row_idx();
    let mut tr = 0.0;
    for j in 0..n {
        for p in l.as_ref().col_range(j) {
            if rows[p] == j {
                tr += l.val()[p];
            }
        }
    }
    let tm: f64 = mass.iter().sum();
    let s = 1e-3 * tr / (n as f64 * tm);
    if s.is_finite() && s > 0.0 {
        s
    } else {
        1e-8
    }
}

/// k within 1..=n and every coordinate finite (before any operator is built on them).
fn check_input(mesh: &Mesh, params: &EigenParams) -> Result<(), SpectrumError> {
    let n = mesh.vertex_count();
    if params.k == 0 {
        return Err(SpectrumError::InvalidInput("k must be at least 1".into()));
    }
    if params.k > n {
        return Err(SpectrumError::TooSmall {
            vertices: n,
            k: params.k,
        });
    }
    if let Some(i) = mesh
        .positions
        .iter()
        .position(|p| p.iter().any(|c| !c.is_finite()))
    {
        return Err(SpectrumError::InvalidInput(format!(
            "vertex {} (file index {}) has a non-finite coordinate",
            i,
            mesh.source_index.get(i).copied().unwrap_or(i as u32)
        )));
    }
    Ok(())
}

/// Solve the pencil for a mesh (see [`super::solve`]).
pub fn solve(
    mesh: &Mesh,
    params: &EigenParams,
    warm: Option<WarmStart<'_>>,
) -> Result<(Spectrum, SolveReport), SpectrumError> {
    check_input(mesh, params)?;
    let t = Instant::now();
    let ops = operators::build(mesh, params.operator, params.mass);
    let operator_ms = ms(t);
    let (spec, mut report) = solve_with_operators(mesh, &ops, params, warm)?;
    report.operator_ms = operator_ms;
    Ok((spec, report))
}

/// [`solve`] on operators already built for `mesh` with `params.operator` /
/// `params.mass` (the daemon builds them once per frame for its Neumann and Dirichlet
/// solves). `report.operator_ms` is left 0: the caller timed the assembly.
pub fn solve_with_operators(
    mesh: &Mesh,
    ops: &operators::Operators,
    params: &EigenParams,
    warm: Option<WarmStart<'_>>,
) -> Result<(Spectrum, SolveReport), SpectrumError> {
    check_input(mesh, params)?;
    let n = mesh.vertex_count();
    if ops.mass.len() != n || ops.stiffness.nrows() != n {
        return Err(SpectrumError::InvalidInput(format!(
            "operators are for {} vertices, the mesh has {n}",
            ops.mass.len()
        )));
    }
    if let Some(i) = ops.mass.iter().position(|m| !(*m > 0.0)) {
        return Err(SpectrumError::InvalidInput(format!(
            "vertex {} (file index {}) has zero area (no non-degenerate face); clean the mesh first",
            i,
            mesh.source_index.get(i).copied().unwrap_or(i as u32)
        )));
    }
    // Warm start block: previous eigenvectors on this mesh's vertices.
    let mut transfer_ms = 0.0;
    let mut same_connectivity = false;
    let start = warm.map(|w| {
        let t = Instant::now();
        same_connectivity = w.mesh.faces == mesh.faces && w.mesh.vertex_count() == n;
        let block = if same_connectivity {
            w.spectrum.eigenvectors.clone()
        } else {
            super::warm::transfer_nearest(w.mesh, &w.spectrum.eigenvectors, mesh)
        };
        transfer_ms = ms(t);
        block
    });
    let (spec, mut report) = solve_pencil(
        &ops.stiffness,
        &ops.mass,
        params,
        start.as_ref().map(|s| s.as_ref()),
        &SolverTuning::from_env(),
    )?;
    report.transfer_ms = transfer_ms;
    report.same_connectivity = same_connectivity;
    Ok((spec, report))
}

/// Connected components of the sparsity pattern of `L` (union-find over its entries):
/// `(count, label per row)`, labels in order of each component's lowest row.
pub fn pattern_components(l: &SparseColMat<usize, f64>) -> (usize, Vec<usize>) {
    let n = l.nrows();
    let mut uf = crate::mesh::topology::UnionFind::new(n);
    let rows = l.symbolic().row_idx();
    for j in 0..n {
        for p in l.as_ref().col_range(j) {
            uf.union(rows[p] as u32, j as u32);
        }
    }
    let (count, label) = uf.labels();
    (count, label.into_iter().map(|l| l as usize).collect())
}

/// Which components of `L`'s pattern have the constant as an exact null vector:
/// `max |(L 1)_i| <= 1e-10 * max L_ii` over the component (cotangent rows sum to zero up
/// to rounding, ~1e-16 of the diagonal; a row with a Dirichlet neighbour removed misses a
/// whole off-diagonal weight, O(1) of the diagonal).
pub fn null_components(l: &SparseColMat<usize, f64>, ncomp: usize, labels: &[usize]) -> Vec<bool> {
    let n = l.nrows();
    let rows = l.symbolic().row_idx();
    let vals = l.val();
    // L is symmetric: column sums equal row sums.
    let mut rowsum = vec![0.0f64; n];
    let mut diag = vec![0.0f64; n];
    for j in 0..n {
        for p in l.as_ref().col_range(j) {
            rowsum[j] += vals[p];
            if rows[p] == j {
                diag[j] += vals[p];
            }
        }
    }
    let mut worst = vec![0.0f64; ncomp];
    let mut scale = vec![0.0f64; ncomp];
    for i in 0..n {
        let c = labels[i];
        worst[c] = worst[c].max(rowsum[i].abs());
        scale[c] = scale[c].max(diag[i].abs());
    }
    (0..ncomp)
        .map(|c| worst[c] <= 1e-10 * scale[c] || scale[c] == 0.0)
        .collect()
}

/// Outcome of one strategy.
struct Attempt {
    /// Eigenvalues of the last checked pairs (ascending).
    lam: Vec<f64>,
    vectors: pool::Workspace,
    iterations: usize,
    applications: usize,
    converged: bool,
    last: Option<Residuals>,
    times: [f64; 4],
}

/// Lowest `params.k` eigenpairs of `L phi = lambda M phi` for given matrices.
/// `start` (n x p) is a warm block in the original (not M^{1/2}-scaled) coordinates.
///
/// At loose tolerances (`tol` >= [`INTERIOR_MIN_TOL`], the tracker's and the virtual
/// scans' 1e-4) the shift goes inside the wanted part of the spectrum (see
/// `factorise_interior`); if that solve fails, the whole solve is done again with the
/// shift below the spectrum, and the report says why.
pub fn solve_pencil(
    l: &SparseColMat<usize, f64>,
    mass: &[f64],
    params: &EigenParams,
    start: Option<MatRef<'_, f64>>,
    tuning: &SolverTuning,
) -> Result<(Spectrum, SolveReport), SpectrumError> {
    let interior = tuning.interior_shift && params.tol >= INTERIOR_MIN_TOL;
    let mut used = false;
    let t = Instant::now();
    match solve_pencil_at(l, mass, params, start, tuning, interior, &mut used) {
        Err(SpectrumError::NotConverged(why)) if used => {
            let spent = ms(t);
            let (spec, mut report) =
                solve_pencil_at(l, mass, params, start, tuning, false, &mut used)?;
            report
                .rejected
                .insert(0, format!("interior shift ({spent:.0} ms): {why}"));
            report.solve_ms += spent;
            Ok((spec, report))
        }
        r => r,
    }
}

/// [`solve_pencil`] with the shift inside the spectrum (`interior`, where
/// [`factorise_interior`] finds one) or below it.
fn solve_pencil_at(
    l: &SparseColMat<usize, f64>,
    mass: &[f64],
    params: &EigenParams,
    start: Option<MatRef<'_, f64>>,
    tuning: &SolverTuning,
    interior: bool,
    used_interior: &mut bool,
) -> Result<(Spectrum, SolveReport), SpectrumError> {
    let n = l.nrows();
    let k = params.k;
    if k == 0 || k > n {
        return Err(SpectrumError::TooSmall { vertices: n, k });
    }
    // A second thread for the split kernels while this solve runs (crate::spectrum::split).
    let team = split::Team::new(n);
    let mut report = SolveReport {
        kernel_threads: if team.has_partner() { 2 } else { 1 },
        ..SolveReport::default()
    };
    let guard = guard_band(k).min(n - k);
    let nev = k + guard;
    report.guard = guard;
    let mut shift = default_shift(l, mass);
    report.shift = shift;

    // Tiny problems (or k close to n): the dense solve is both exact and cheaper.
    if n <= 400 || 3 * nev >= n {
        let t = Instant::now();
        let (vals, vecs) = verify::dense_pencil(l, mass, nev)?;
        let res = verify::residuals(l, mass, &vals, vecs.as_ref(), k, params.tol);
        report.solve_ms = ms(t);
        return finish(vals, vecs.as_ref(), res, mass, params, report, "dense");
    }

    let t = Instant::now();
    let mut tried = if interior {
        factorise_interior(l, mass, k, nev, tuning.supernodal)
    } else {
        Interior::default()
    };
    let (op, symbolic_ms, factor_ms, reused) = match tried.op.take() {
        Some(op) => {
            shift = op.shift;
            report.shift = shift;
            (op, 0.0, 0.0, tried.reused.unwrap_or(false))
        }
        None => {
            let (op, s_ms, n_ms, reused) = factorise(l, mass, shift, tuning.supernodal)?;
            (op, s_ms, n_ms, tried.reused.unwrap_or(reused))
        }
    };
    // Was the shift put inside the spectrum (the caller retries below when this fails)?
    let interior = shift < 0.0;
    *used_interior = interior;
    report.symbolic_ms = symbolic_ms + tried.symbolic_ms;
    report.factor_ms = factor_ms + symbolic_ms + tried.numeric_ms + tried.symbolic_ms;
    report.symbolic_reused = reused;
    report.factor_nnz = op.factor_nnz();
    let _ = t;

    let t_solve = Instant::now();

    // The null space is known where L's rows sum to zero on a whole connected component
    // (a free surface, Neumann or no boundary): its constant is an exact null vector.
    // Deflating it keeps the huge theta = 1/s of those pairs out of the Krylov space,
    // whose rounding (~eps/s in H) would otherwise mix close pairs. Components where
    // that does not hold (Dirichlet rows restricted away, a positive definite block) have
    // no zero eigenvalue and are left to the iteration.
    let (ncomp, labels) = pattern_components(l);
    let null_comp = null_components(l, ncomp, &labels);
    // column of the null basis for each deflated component (in order), else usize::MAX
    let mut zcol = vec![usize::MAX; ncomp];
    let mut ndefl = 0;
    for c in 0..ncomp {
        if null_comp[c] {
            zcol[c] = ndefl;
            ndefl += 1;
        }
    }
    let mut comp_area = vec![0.0; ncomp];
    for (i, &c) in labels.iter().enumerate() {
        comp_area[c] += mass[i];
    }
    let nz = ndefl.min(nev);
    let mut zbasis = Mat::<f64>::zeros(n, nz);
    for (i, &c) in labels.iter().enumerate() {
        if zcol[c] < nz {
            zbasis[(i, zcol[c])] = 1.0 / comp_area[c].sqrt();
        }
    }
    // With a few deflated components (a scan and its islands; 2 on the daemon_bench
    // captures) the projection is `x -= Z (M Z)^T x` with the M-orthonormal indicator
    // basis Z: two thin dense products, vectorised, where the loop over component labels
    // below is scalar (it was ~5 % of a frame's eigen stage). Many components: the loop.
    let thin = ndefl == nz && ndefl <= 8;
    let mz = if thin {
        let mut mz = zbasis.clone();
        scale_rows(mz.as_mut(), mass);
        mz
    } else {
        Mat::<f64>::zeros(0, 0)
    };
    let coef = RefCell::new(Mat::<f64>::zeros(nz, 0));
    let project = |mut x: MatMut<'_, f64>| {
        if ndefl == 0 {
            return;
        }
        if thin {
            let mut c = coef.borrow_mut();
            if c.ncols() < x.ncols() {
                *c = Mat::<f64>::zeros(nz, x.ncols());
            }
            let mut c = c.as_mut().subcols_mut(0, x.ncols());
            let par = crate::spectrum::par();
            faer::linalg::matmul::matmul(
                c.rb_mut(),
                faer::Accum::Replace,
                mz.transpose(),
                x.rb(),
                1.0,
                par,
            );
            faer::linalg::matmul::matmul(
                x.rb_mut(),
                faer::Accum::Add,
                zbasis.as_ref(),
                c.rb(),
                -1.0,
                par,
            );
            crate::vzero::clear();
            return;
        }
        let mut sums = vec![0.0; ncomp];
        for j in 0..x.ncols() {
            sums.iter_mut().for_each(|v| *v = 0.0);
            let col = x
                .rb_mut()
                .col_mut(j)
                .try_as_col_major_mut()
                .expect("contiguous");
            let c = col.as_slice_mut();
            for ((v, &lab), &m) in c.iter().zip(&labels).zip(mass) {
                sums[lab] += m * v;
            }
            for (v, &lab) in c.iter_mut().zip(&labels) {
                if null_comp[lab] {
                    *v -= sums[lab] / comp_area[lab];
                }
            }
        }
    };
    report.zero_eigenvalues = ndefl;
    if nz >= k {
        // Only zero eigenvalues wanted: the indicator vectors are the answer.
        let lam = vec![0.0; nz];
        let res = verify::residuals(l, mass, &lam, zbasis.as_ref(), k, params.tol);
        report.solve_ms = ms(t_solve);
        return finish(
            lam,
            zbasis.as_ref(),
            res,
            mass,
            params,
            report,
            "null-space",
        );
    }
    let nev_k = nev - nz;

    let run = |start_block: Option<MatRef<'_, f64>>,
               kp: &KrylovParams,
               tol: f64,
               solves: &mut usize|
     -> Attempt {
        // n x nev buffers from the pool (see spectrum::pool).
        let mut phi = pool::zeros(n, nz + kp.nev);
        phi.as_mut().subcols_mut(0, nz).copy_from(zbasis.as_ref());
        let mut work = pool::zeros(n, nz + kp.nev);
        let mut phi2 = pool::zeros(0, 0);
        let mut work2 = pool::zeros(0, 0);
        let mut lam_acc: Vec<f64> = Vec::new();
        let mut refined = false;
        let mut last: Option<Residuals> = None;
        let debug = std::env::var_os("HKT_EIGS_DEBUG").is_some();
        // What the pencil refinement below may repair: residuals within four decades of
        // the rounding floor of the shift-invert solves (measured near 1e-12). Tied to
        // that floor, not to `tol`: with a loose `tol` a check that fails is far from it,
        // and refining there (or checking the wanted pairs while the guard band is far
        // off) costs a full extra Rayleigh–Ritz on (L, M) every cycle for nothing.
        let repair = 1e4 * tol.min(1e-8);
        let mut check = |theta: &[f64], y: MatRef<'_, f64>| -> Verdict {
            phi.as_mut().subcols_mut(0, nz).copy_from(zbasis.as_ref());
            phi.as_mut().subcols_mut(nz, y.ncols()).copy_from(y);
            // The random start block (and any random replacement) enters the basis
            // unprojected, so the Ritz vectors keep a trace of the deflated constants, of
            // the order of their residual: invisible at tol 1e-8, but at 1e-5 it showed as
            // an M-orthonormality error of 2e-8 against the null basis. Projecting it out
            // here is exact and changes nothing else measurable.
            project(phi.as_mut().subcols_mut(nz, y.ncols()));
            let mut lam: Vec<f64> = vec![0.0; nz];
            lam.extend(theta.iter().map(|t| 1.0 / t - shift));
            // The guard band converges last (the worst pair was in it in every run
            // logged): check it alone first. Where it fails beyond what the refinement
            // below may repair, the whole check would fail, so the k wanted pairs (5/6 of
            // the check's sparse products) are not needed for this verdict.
            let nev_all = phi.ncols();
            if nev_all > k {
                let pre = verify::residuals_into(
                    l,
                    mass,
                    &lam[k..],
                    phi.as_ref().subcols(k, nev_all - k),
                    work.as_mut().subcols_mut(k, nev_all - k),
                    0,
                    tol,
                );
                let beyond = verify::guard_tol(tol).max(repair);
                if !(pre.guard_max_rel_residual <= beyond) {
                    if debug {
                        eprintln!(
                            "restart: guard {:.2e} (wanted pairs not checked)",
                            pre.guard_max_rel_residual
                        );
                    }
                    lam_acc = lam;
                    last = Some(Residuals {
                        max_rel_residual: f64::NAN,
                        ..pre
                    });
                    return Verdict::Continue;
                }
            }
            let mut r = verify::residuals_into(l, mass, &lam, phi.as_ref(), work.as_mut(), k, tol);
            if debug {
                let worst = r
                    .per_pair
                    .iter()
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(b.1));
                eprintln!(
                    "restart: max {:.2e} guard {:.2e} worst {:?}",
                    r.max_rel_residual, r.guard_max_rel_residual, worst
                );
            }
            // Near the rounding floor of the shift-invert solves: one Rayleigh–Ritz step
            // on (L, M) itself within the converged span (see rayleigh_ritz_pencil).
            if !r.ok && r.max_rel_residual < repair && r.guard_max_rel_residual < repair {
                if phi2.ncols() != phi.ncols() {
                    phi2 = pool::zeros(n, phi.ncols());
                    work2 = pool::zeros(n, phi.ncols());
                }
                if let Some(lam2) = verify::rayleigh_ritz_pencil(
                    phi.as_ref(),
                    work.as_ref(),
                    phi2.as_mut(),
                    work2.as_mut(),
                ) {
                    let r2 =
                        verify::residuals_from(work2.as_ref(), mass, &lam2, phi2.as_ref(), k, tol);
                    if debug {
                        eprintln!(
                            "  refined: max {:.2e} guard {:.2e}",
                            r2.max_rel_residual, r2.guard_max_rel_residual
                        );
                    }
                    if r2.max_rel_residual < r.max_rel_residual {
                        std::mem::swap(&mut phi, &mut phi2);
                        std::mem::swap(&mut work, &mut work2);
                        lam = lam2;
                        r = r2;
                        refined = true;
                    }
                }
            }
            tracing::debug!(
                max_rel_residual = r.max_rel_residual,
                guard_max_rel_residual = r.guard_max_rel_residual,
                "eigensolver restart"
            );
            let ok = r.ok;
            lam_acc = lam;
            last = Some(r);
            if ok {
                Verdict::Converged
            } else {
                Verdict::Continue
            }
        };
        let mut apply = |mut x: MatMut<'_, f64>| {
            project(x.rb_mut());
            op.apply(x.rb_mut());
            project(x);
        };
        let mut start_p = start_block.map(|s| s.to_owned());
        if let Some(sp) = start_p.as_mut() {
            project(sp.as_mut());
        }
        let start_block = start_p.as_ref().map(|s| s.as_ref());
        let out = krylov_schur(n, mass, &mut apply, start_block, kp, &mut check);
        *solves += out.applications;
        let _ = refined;
        Attempt {
            lam: lam_acc,
            vectors: phi,
            iterations: out.iterations,
            applications: out.applications,
            converged: out.converged,
            last,
            times: [
                out.apply_ms,
                out.orthogonalise_ms,
                out.rayleigh_ritz_ms,
                out.check_ms,
            ],
        }
    };

    let cold_params = |factor: f64, seed: u64| -> KrylovParams {
        let block = tuning.block.min(nev_k);
        let m = ((nev_k as f64 * factor) as usize)
            .max(nev_k + 2 * block)
            .min(n - nz);
        KrylovParams {
            nev: nev_k,
            block,
            max_basis: m,
            keep: nev_k + ((m - nev_k) as f64 * tuning.keep_fraction) as usize,
            max_restarts: tuning.max_restarts,
            seed,
            first_basis: 0,
            first_check: 0,
            check_step: 0,
            ortho_skip: ortho_skip_for(params.tol),
        }
    };

    let mut solves = 0;
    let mut attempt: Option<(Attempt, &'static str)> = None;
    // A converged attempt must also have found every eigenvalue below the last wanted
    // pair ([`super::inertia`]): residuals cannot tell a skipped eigenvalue. An attempt
    // that missed one is turned into a failed one, with the count as its reason.
    let symbolic = op.symbolic.clone();
    let counted = |a: &mut Attempt, report: &mut SolveReport| -> Option<String> {
        if !a.converged {
            return None;
        }
        let t = Instant::now();
        let check = super::inertia::check_count(l, mass, &a.lam, k, Some(&symbolic));
        report.count_ms += ms(t);
        match check {
            Some(Ok(c)) => {
                let (sigma, expected, counted) = (c.sigma, c.expected, c.counted);
                let ok = c.ok();
                report.count_check = Some(c);
                if counted < expected {
                    // Fewer eigenvalues counted than verified, M-orthonormal pairs
                    // found: the count (the pivots of the unpivoted LDL^T) is what is
                    // wrong, not the pairs, so it is reported and the answer kept.
                    tracing::warn!(
                        sigma,
                        expected,
                        counted,
                        "eigenvalue count below the verified pairs; residuals checked only"
                    );
                    None
                } else if ok {
                    None
                } else {
                    a.converged = false;
                    Some(format!(
                        "{counted} eigenvalues below {sigma:.6e} (Sylvester count), {expected} pairs found there"
                    ))
                }
            }
            Some(Err(e)) => {
                // The count is a check on top of the residuals; a factorisation that
                // cannot be done (a zero pivot) leaves the residual-checked answer.
                tracing::warn!(error = %e, "eigenvalue count not possible; residuals checked only");
                None
            }
            None => None,
        }
    };

    if let Some(s) = start {
        let tw = Instant::now();
        // The start block: `block` random combinations of the previous eigenvectors
        // (seeded). Every direction the previous basis holds is present in it, the
        // others only at the size of the frame-to-frame change (and of the random part
        // added below), so the Krylov space reaches the invariant subspace in fewer
        // steps than from a random block; a block as wide as the previous basis would
        // instead pay k solves per step.
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed ^ 0x77a7);
        let width = tuning.warm_block.max(1).min(nev_k);
        let mut g = Mat::<f64>::zeros(s.ncols(), width);
        for j in 0..width {
            for i in 0..s.ncols() {
                // uniform weights: every previous direction enters every column
                g[(i, j)] = rng.gen_range(-1.0..1.0);
            }
        }
        let mut sb = Mat::<f64>::zeros(n, width);
        // Plus a random part (WARM_NOISE times the mixes' M-norm): an eigenvector the
        // previous basis lacks (a Dirichlet mode of the newly seen part of a scan) is
        // then in the start block as it is in a cold one, and the Krylov space finds it.
        // Without it the warm Dirichlet solve at k = 150 skipped an eigenvalue on 2 of 6
        // daemon_bench frames (caught by the count, then solved cold); with it none,
        // at the same number of solves (also at k = 100).
        let scale = WARM_NOISE * (s.ncols() as f64 / 3.0).sqrt()
            / mass.iter().sum::<f64>().max(f64::MIN_POSITIVE).sqrt();
        for j in 0..width {
            for i in 0..n {
                // uniform on +-sqrt(3): unit variance
                sb[(i, j)] = scale * 3f64.sqrt() * rng.gen_range(-1.0..1.0);
            }
        }
        faer::linalg::matmul::matmul(
            sb.as_mut(),
            faer::Accum::Add,
            s,
            g.as_ref(),
            1.0,
            crate::spectrum::par(),
        );
        crate::vzero::clear();
        let mut kp = cold_params(tuning.warm_basis_factor, params.seed ^ 0x77a7);
        kp.block = width;
        kp.max_restarts = tuning.warm_restarts;
        kp.first_basis = ((nev_k as f64 * tuning.warm_first_basis_factor) as usize)
            .max(kp.max_basis)
            .min(n - nz);
        // Early checks pay at loose tolerances (where a warm basis is often good enough
        // before the fill ends); at tight ones they fail and each costs a Rayleigh-Ritz
        // pass (seq at 1e-8: warm 0.97x / 0.89x cold with them, body / capture).
        if tuning.warm_first_check_factor > 0.0 && params.tol >= EARLY_CHECK_MIN_TOL {
            // An interior shift converges in a smaller basis (see factorise_interior).
            let factor = if interior {
                tuning
                    .interior_first_check_factor
                    .min(tuning.warm_first_check_factor)
            } else {
                tuning.warm_first_check_factor
            };
            kp.first_check = (nev_k as f64 * factor) as usize;
            kp.check_step = ((nev_k as f64 * tuning.warm_check_step_factor) as usize).max(1);
        }
        let mut a = run(Some(sb.as_ref()), &kp, params.tol, &mut solves);
        let missed = counted(&mut a, &mut report);
        report.warm_iterations = a.iterations;
        report.warm_solve_ms = ms(tw);
        if a.converged {
            report.warm = true;
            attempt = Some((a, "krylov-schur-warm"));
        } else {
            report.fallback_to_cold = true;
            let why = missed.unwrap_or_else(|| describe(&a));
            report.rejected.push(format!("warm start: {why}"));
        }
    }
    if attempt.is_none() {
        let mut a = run(
            None,
            &cold_params(tuning.basis_factor, params.seed),
            params.tol,
            &mut solves,
        );
        let missed = counted(&mut a, &mut report);
        if a.converged {
            attempt = Some((a, "krylov-schur"));
        } else {
            let why = missed.unwrap_or_else(|| describe(&a));
            report.rejected.push(format!("krylov-schur: {why}"));
        }
        // With an interior shift a failed cold run goes straight back to
        // solve_pencil, which solves again with the shift below (a bad factor or the
        // wrong pairs kept would fail the retry too).
        if attempt.is_none() && !interior {
            // The retry also subtracts every Gram–Schmidt coefficient (ortho_skip 0), in
            // case what the first run left in stalled it.
            let retry = KrylovParams {
                ortho_skip: 0.0,
                ..cold_params(
                    tuning.basis_factor * 2.0,
                    params.seed.wrapping_add(0x9e37_79b9),
                )
            };
            let mut a2 = run(None, &retry, params.tol, &mut solves);
            let missed = counted(&mut a2, &mut report);
            if a2.converged {
                attempt = Some((a2, "krylov-schur-retry"));
            } else {
                let why = missed.unwrap_or_else(|| describe(&a2));
                report.rejected.push(format!("krylov-schur-retry: {why}"));
            }
        }
    }
    report.solves = solves;
    match attempt {
        Some((a, name)) => {
            report.iterations = a.iterations;
            [
                report.apply_ms,
                report.orthogonalise_ms,
                report.rayleigh_ritz_ms,
                report.check_ms,
            ] = a.times;
            let lam = a.lam;
            let phi = a.vectors;
            let res = a.last.expect("a converged attempt was checked");
            report.solve_ms = ms(t_solve);
            let _ = a.applications;
            finish(lam, phi.as_ref(), res, mass, params, report, name)
        }
        None => {
            if n <= 3000 {
                let t = Instant::now();
                let (vals, vecs) = verify::dense_pencil(l, mass, nev)?;
                let res = verify::residuals(l, mass, &vals, vecs.as_ref(), k, params.tol);
                report.solve_ms = ms(t_solve) + ms(t);
                finish(
                    vals,
                    vecs.as_ref(),
                    res,
                    mass,
                    params,
                    report,
                    "dense-fallback",
                )
            } else {
                Err(SpectrumError::NotConverged(report.rejected.join("; ")))
            }
        }
    }
}

fn describe(a: &Attempt) -> String {
    match &a.last {
        Some(r) if r.max_rel_residual.is_nan() => format!(
            "after {} restarts / {} solves, guard max rel residual {:.2e} (wanted pairs not checked)",
            a.iterations, a.applications, r.guard_max_rel_residual
        ),
        Some(r) => format!(
            "after {} restarts / {} solves, max rel residual {:.2e} (guard {:.2e})",
            a.iterations, a.applications, r.max_rel_residual, r.guard_max_rel_residual
        ),
        None => format!("after {} restarts, no Ritz pairs", a.iterations),
    }
}

/// Final checks on the chosen pairs; cut to k; fill the report.
fn finish(
    lam: Vec<f64>,
    phi: MatRef<'_, f64>,
    res: Residuals,
    mass: &[f64],
    params: &EigenParams,
    mut report: SolveReport,
    strategy: &str,
) -> Result<(Spectrum, SolveReport), SpectrumError> {
    let k = params.k;
    let n = phi.nrows();
    report.strategy = strategy.to_string();
    report.max_rel_residual = res.max_rel_residual;
    report.guard_max_rel_residual = res.guard_max_rel_residual;
    let mut vecs = Mat::<f64>::zeros(n, k);
    vecs.copy_from(phi.as_ref().subcols(0, k));
    let ortho = verify::m_orthogonality_error(vecs.as_ref(), mass);
    report.orthogonality_error = ortho;
    let eigenvalues: Vec<f64> = lam[..k].to_vec();
    let ascending = eigenvalues
        .windows(2)
        .all(|w| w[0] <= w[1] + 1e-12 * w[1].abs().max(1e-300));
    let top = lam.last().copied().unwrap_or(0.0).abs();
    report.zero_eigenvalues = eigenvalues
        .iter()
        .filter(|l| l.abs() <= 1e-8 * top.max(f64::MIN_POSITIVE))
        .count();
    if !res.ok || !(ortho <= 1e-8) || !ascending {
        return Err(SpectrumError::NotConverged(format!(
            "{strategy}: max rel residual {:.2e} (tol {:.1e}), guard {:.2e}, M-orthonormality error {:.2e}, ascending {}{}",
            res.max_rel_residual,
            params.tol,
            res.guard_max_rel_residual,
            ortho,
            ascending,
            if report.rejected.is_empty() {
                String::new()
            } else {
                format!("; earlier: {}", report.rejected.join("; "))
            }
        )));
    }
    Ok((
        Spectrum {
            eigenvalues,
            eigenvectors: vecs,
            mass: mass.to_vec(),
        },
        report,
    ))
}
