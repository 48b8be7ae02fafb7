//! Tall-skinny products for block Gram–Schmidt: the coefficients `V^T X` and the update
//! `W <- W - V C`.
//!
//! The Krylov basis `V` is n x c (c up to ~3.6 nev, 10k x 360 doubles = 29 MB at the
//! tracker's size, 104k x 240 = 200 MB at 100k vertices) and each new block `X` is n x b
//! (b = 8). Both products read `V` once and do 2 b flops per element of it, so they are
//! bound by memory bandwidth, not by flops. faer's general matrix product packs `V^T`
//! into panels first, which costs a second pass over `V`: measured on the project's
//! AVX-512 Xeon (n = 10k, b = 8, one thread, medians of 31, `examples/gs_probe`) faer
//! took 3.76 ms at c = 300 (6.4 GB/s of `V`), the streaming kernel below 2.41 ms
//! (9.9 GB/s); 1.72 against 1.25 ms at c = 200, 0.61 against 0.55 ms at c = 100, where
//! `V` still fits in cache.
//!
//! The coefficient kernel streams a few columns of `V` against four of `X` at a time
//! (four with AVX-512, sixteen accumulators; three with AVX2, twelve of its sixteen
//! registers), so each element of `V` is loaded from memory once per group of four `X`
//! columns and the second group reads it from cache. Four columns of `V` rather than two
//! (session 14, AMD Zen 5, `examples/gs_probe`, one thread, three rounds): 0.32-0.37
//! against 0.40-0.52 ms at 11.6k x 100, 5.3 against 7.6 ms at 104k x 100, 11.2 against
//! 15.4 ms at 104k x 200; two against eight `X` columns was no faster than two against
//! four, six against four no faster than four; with AVX2, three columns of `V` 0.43-0.51
//! against 0.58-0.77 ms at 11.6k x 100.
//!
//! The coefficient kernel works through the rows in chunks of `CHUNK`: without them every pair of `V`'s
//! columns streamed all of `X` again, which stays in cache at 10k rows (640 KB) but not
//! at 104k (6.6 MB), and the kernel fell to 2.7 GB/s there, below faer (6.2 GB/s). With
//! them, at n = 104k, c = 200: 23 ms against 62 ms before and faer's 27 ms (medians of 5,
//! a helper's build running). The update kernel works the same way (chunks of
//! `UPDATE_CHUNK` rows, two columns of `V` against four of `W`, `W`'s chunk in the
//! first-level cache): 34 against faer's 59 ms at c = 200, 41 against 78 ms at c = 300.
//! Both need AVX2 and FMA (or AVX-512F, used where present: the same code with 8 lanes,
//! [`Isa`]) at run time and unit row stride; anything else goes to faer's product.
//! Results agree with faer's to rounding (the sums are associated differently).
//!
//! 2026-12-20, on an AMD Zen 5 core (full-width AVX-512), faer's product was the faster
//! update (2x at both sizes), so [`subtract_products`] now uses it by default; the
//! coefficients stay with the kernel, whose AVX-512 form cut a whole solve's
//! orthogonalisation by ~10 % against the AVX2 form there.
//!
//! ```
//! use faer::Mat;
//! use hkt_track::spectrum::tsgemm::inner_products;
//! let v = Mat::<f64>::from_fn(1000, 7, |i, j| ((i + 3 * j) % 11) as f64);
//! let x = Mat::<f64>::from_fn(1000, 3, |i, j| ((2 * i + j) % 5) as f64);
//! let mut out = Mat::<f64>::zeros(7, 3);
//! inner_products(out.as_mut(), v.as_ref(), x.as_ref());
//! let direct: f64 = (0..1000).map(|t| v[(t, 4)] * x[(t, 2)]).sum();
//! assert!((out[(4, 2)] - direct).abs() <= 1e-9 * direct.abs());
//! ```

use crate::spectrum::split;
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef};

/// `out <- V^T X` (`out` c x b, `v` n x c, `x` n x b).
pub fn inner_products(out: MatMut<'_, f64>, v: MatRef<'_, f64>, x: MatRef<'_, f64>) {
    assert_eq!(v.nrows(), x.nrows(), "V and X need the same rows");
    assert_eq!(out.nrows(), v.ncols(), "out needs one row per column of V");
    assert_eq!(
        out.ncols(),
        x.ncols(),
        "out needs one column per column of X"
    );
    #[cfg(target_arch = "x86_64")]
    if let (Some(isa), 1, 1, 1) = (simd(), v.row_stride(), x.row_stride(), out.row_stride()) {
        // Two halves of the rows, summed (crate::spectrum::split).
        split::sum_of_row_halves(out, v.nrows(), |out, r0, len| {
            // SAFETY: `simd` checked the instruction set; the kernel reads `v`, `x` and
            // writes `out` only within their shapes, through their strides.
            unsafe { isa.inner_products(out, v.subrows(r0, len), x.subrows(r0, len)) }
        });
        return;
    }
    matmul(
        out,
        Accum::Replace,
        v.transpose(),
        x,
        1.0,
        crate::spectrum::par(),
    );
    crate::vzero::clear();
}

/// `w <- w - V C` (`w` n x b, `v` n x c, `coef` c x b): the Gram–Schmidt update, in the
/// two row halves of [`split`], each by faer's product or, with `HKT_TSGEMM_UPDATE=kernel`,
/// by this module's chunked kernel (which was faster on one machine and slower on
/// another: see `update_kernel`).
pub fn subtract_products(w: MatMut<'_, f64>, v: MatRef<'_, f64>, coef: MatRef<'_, f64>) {
    assert_eq!(v.nrows(), w.nrows(), "V and W need the same rows");
    assert_eq!(coef.nrows(), v.ncols(), "C needs one row per column of V");
    assert_eq!(
        coef.ncols(),
        w.ncols(),
        "C needs one column per column of W"
    );
    #[cfg(target_arch = "x86_64")]
    if let (Some(isa), 1, 1, true) = (simd(), v.row_stride(), w.row_stride(), update_kernel()) {
        // Rows are independent: each half updates its own rows of `w`.
        split::over_row_halves(w, |w, r0, len| {
            // SAFETY: `simd` checked the instruction set; the kernel reads `v`, `coef`
            // and writes `w` only within their shapes, through their strides.
            unsafe { isa.subtract_products(w, v.subrows(r0, len), coef) }
        });
        return;
    }
    // faer's product, in the two row halves of crate::spectrum::split.
    split::matmul_rows(w, Accum::Add, v, coef, -1.0);
}

/// Whether [`subtract_products`] uses this module's streaming kernel instead of faer's
/// product: `HKT_TSGEMM_UPDATE=kernel` (read once). By default faer's: measured
/// 2026-12-20 on an AMD Zen 5 core (AVX-512, `examples/gs_probe`, one thread) faer's
/// update took 0.22 against 0.41-0.46 ms at 5.8k x 200 (a solve's half of 11.6k rows)
/// and 9 against 24 ms at 104k x 200, and in whole solves (`bench_eigs one`, two threads,
/// four interleaved rounds) orthogonalisation / sparse solves fell from 2.13 to 1.40
/// (median ratio) at 11.6k and orthogonalisation from 1.06 to 0.85 s at 104k. On the
/// AVX-512 Xeon of session 6 the kernel was the faster one (34 against 59 ms at 104k x
/// 200): set the variable on such a machine after checking with `gs_probe`.
fn update_kernel() -> bool {
    static K: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *K.get_or_init(|| std::env::var("HKT_TSGEMM_UPDATE").is_ok_and(|v| v.trim() == "kernel"))
}

/// The vector instruction set of the streaming kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// 256-bit AVX2 with FMA.
    Avx2,
    /// 512-bit AVX-512F (a core with full-width units does twice the FMAs per cycle).
    Avx512,
}

/// The instruction set the kernels use, detected once: AVX-512F where present, else
/// AVX2 + FMA, else none (faer's general product). `HKT_TSGEMM_ISA=avx2` or `=none`
/// narrows the choice (for comparisons; an instruction set the CPU lacks is never used).
pub fn simd() -> Option<Isa> {
    static ISA: std::sync::OnceLock<Option<Isa>> = std::sync::OnceLock::new();
    *ISA.get_or_init(
        || match std::env::var("HKT_TSGEMM_ISA").unwrap_or_default().trim() {
            "none" => None,
            "avx2" => Isa::Avx2.available().then_some(Isa::Avx2),
            _ => detect(),
        },
    )
}

fn detect() -> Option<Isa> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Some(Isa::Avx512);
        }
        if has_avx2_fma() {
            return Some(Isa::Avx2);
        }
    }
    None
}

#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

impl Isa {
    /// Whether this CPU has it.
    pub fn available(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            match self {
                Isa::Avx2 => has_avx2_fma(),
                Isa::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }

    /// `out <- V^T X`, unit row strides.
    ///
    /// # Safety
    /// The CPU has this instruction set ([`Isa::available`]); `out`, `v`, `x` have unit
    /// row stride and the shapes of [`inner_products`].
    pub unsafe fn inner_products(
        self,
        out: MatMut<'_, f64>,
        v: MatRef<'_, f64>,
        x: MatRef<'_, f64>,
    ) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as the caller promised.
        unsafe {
            match self {
                Isa::Avx2 => avx2::inner_products(out, v, x),
                Isa::Avx512 => avx512::inner_products(out, v, x),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (out, v, x);
    }

    /// `w <- w - V C`, unit row strides.
    ///
    /// # Safety
    /// The CPU has this instruction set; `w`, `v` have unit row stride and the shapes of
    /// [`subtract_products`].
    pub unsafe fn subtract_products(
        self,
        w: MatMut<'_, f64>,
        v: MatRef<'_, f64>,
        coef: MatRef<'_, f64>,
    ) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as the caller promised.
        unsafe {
            match self {
                Isa::Avx2 => avx2::subtract_products(w, v, coef),
                Isa::Avx512 => avx512::subtract_products(w, v, coef),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (w, v, coef);
    }
}

/// Rows per chunk of the coefficient kernel: X's chunk (CHUNK x 8 doubles = 64 KiB) stays
/// in the core's cache while V's columns stream past it.
const CHUNK: usize = 1024;

/// Rows per chunk of the update kernel: W's chunk (256 x 8 doubles = 16 KiB) stays in the
/// first-level cache.
const UPDATE_CHUNK: usize = 256;

/// Calls `visit(vc, xc, i, j, r0, r1)` for every tile of a chunked product over `n`
/// rows, `c` columns of V and `b` of the other matrix: rows `r0..r1` in chunks of
/// `chunk`, V's columns `i..i + vc` (`vc` = `vmax`, fewer at the end), the other's columns
/// `j..j + xc` (`xc` = `xmax`, else what is left); `xmax` at most 4.
#[cfg(target_arch = "x86_64")]
#[allow(clippy::too_many_arguments)]
fn walk(
    n: usize,
    c: usize,
    b: usize,
    chunk: usize,
    vmax: usize,
    xmax: usize,
    mut visit: impl FnMut(usize, usize, usize, usize, usize, usize),
) {
    let mut r0 = 0;
    while r0 < n {
        let r1 = (r0 + chunk).min(n);
        let mut i = 0;
        while i < c {
            let vc = (c - i).min(vmax);
            let mut j = 0;
            while j < b {
                let rest = b - j;
                let xc = rest.min(xmax);
                visit(vc, xc, i, j, r0, r1);
                j += xc;
            }
            i += vc;
        }
        r0 = r1;
    }
}

/// `$f::<VC, XC>(args)` for the tile shape that [`walk`] gives (`VC`, `XC` 1-4).
#[cfg(target_arch = "x86_64")]
macro_rules! tile_shape {
    ($f:ident, $vc:expr, $xc:expr, $($arg:expr),*) => {
        match ($vc, $xc) {
            (4, 4) => $f::<4, 4>($($arg),*),
            (4, 3) => $f::<4, 3>($($arg),*),
            (4, 2) => $f::<4, 2>($($arg),*),
            (4, _) => $f::<4, 1>($($arg),*),
            (3, 4) => $f::<3, 4>($($arg),*),
            (3, 3) => $f::<3, 3>($($arg),*),
            (3, 2) => $f::<3, 2>($($arg),*),
            (3, _) => $f::<3, 1>($($arg),*),
            (2, 4) => $f::<2, 4>($($arg),*),
            (2, 3) => $f::<2, 3>($($arg),*),
            (2, 2) => $f::<2, 2>($($arg),*),
            (2, _) => $f::<2, 1>($($arg),*),
            (_, 4) => $f::<1, 4>($($arg),*),
            (_, 3) => $f::<1, 3>($($arg),*),
            (_, 2) => $f::<1, 2>($($arg),*),
            (_, _) => $f::<1, 1>($($arg),*),
        }
    };
}

/// The two kernels for one vector instruction set: `$lanes` doubles per register of type
/// `$v`, the intrinsics named after them. The AVX2 and AVX-512 kernels are the same code
/// (one macro), so they cannot drift apart.
#[cfg(target_arch = "x86_64")]
macro_rules! simd_kernels {
    (
        $module:ident, $feature:literal, $v:ty, $lanes:expr,
        coef_tile = ($vmax:expr, $xmax:expr),
        load = $load:ident, store = $store:ident, zero = $zero:ident, splat = $splat:ident,
        fmadd = $fmadd:ident, fnmadd = $fnmadd:ident, hsum = $hsum:ident
    ) => {
        mod $module {
            use faer::{MatMut, MatRef};
            use std::arch::x86_64::*;

            const LANES: usize = $lanes;

            /// Dot products of `VC` columns of `v` (from `i`) with `XC` columns of `x`
            /// (from `j`) over rows `r0..r1`, added to `out[(i + p, j + q)]`.
            #[inline]
            #[target_feature(enable = $feature)]
            #[allow(clippy::too_many_arguments)]
            unsafe fn tile<const VC: usize, const XC: usize>(
                out: &mut MatMut<'_, f64>,
                v: MatRef<'_, f64>,
                x: MatRef<'_, f64>,
                i: usize,
                j: usize,
                r0: usize,
                r1: usize,
            ) {
                let vp: [*const f64; VC] = std::array::from_fn(|p| v.ptr_at(0, i + p));
                let xp: [*const f64; XC] = std::array::from_fn(|q| x.ptr_at(0, j + q));
                let mut acc = [[$zero(); XC]; VC];
                let mut t = r0;
                while t + LANES <= r1 {
                    let vs: [$v; VC] = std::array::from_fn(|p| $load(vp[p].add(t)));
                    for q in 0..XC {
                        let xq = $load(xp[q].add(t));
                        for p in 0..VC {
                            acc[p][q] = $fmadd(vs[p], xq, acc[p][q]);
                        }
                    }
                    t += LANES;
                }
                for p in 0..VC {
                    for q in 0..XC {
                        let mut s = hsum(acc[p][q]);
                        for r in t..r1 {
                            s += *vp[p].add(r) * *xp[q].add(r);
                        }
                        out[(i + p, j + q)] += s;
                    }
                }
            }

            /// `w[r0..r1, j..j + XC] -= v[r0..r1, i..i + VC] coef[i..i + VC, j..j + XC]`.
            #[inline]
            #[target_feature(enable = $feature)]
            #[allow(clippy::too_many_arguments)]
            unsafe fn update<const VC: usize, const XC: usize>(
                w: &mut MatMut<'_, f64>,
                v: MatRef<'_, f64>,
                coef: MatRef<'_, f64>,
                i: usize,
                j: usize,
                r0: usize,
                r1: usize,
            ) {
                let vp: [*const f64; VC] = std::array::from_fn(|p| v.ptr_at(0, i + p));
                let wp: [*mut f64; XC] = std::array::from_fn(|q| {
                    w.as_ptr_mut()
                        .wrapping_offset((j + q) as isize * w.col_stride())
                });
                let cs: [[f64; XC]; VC] =
                    std::array::from_fn(|p| std::array::from_fn(|q| coef[(i + p, j + q)]));
                let cb: [[$v; XC]; VC] =
                    std::array::from_fn(|p| std::array::from_fn(|q| $splat(cs[p][q])));
                let mut t = r0;
                while t + LANES <= r1 {
                    let vs: [$v; VC] = std::array::from_fn(|p| $load(vp[p].add(t)));
                    for q in 0..XC {
                        let mut x = $load(wp[q].add(t));
                        for p in 0..VC {
                            x = $fnmadd(vs[p], cb[p][q], x);
                        }
                        $store(wp[q].add(t), x);
                    }
                    t += LANES;
                }
                for r in t..r1 {
                    for q in 0..XC {
                        let mut x = *wp[q].add(r);
                        for p in 0..VC {
                            x -= *vp[p].add(r) * cs[p][q];
                        }
                        *wp[q].add(r) = x;
                    }
                }
            }

            /// `w <- w - V C` for unit row strides of `w` and `v`.
            #[target_feature(enable = $feature)]
            pub unsafe fn subtract_products(
                mut w: MatMut<'_, f64>,
                v: MatRef<'_, f64>,
                coef: MatRef<'_, f64>,
            ) {
                // Row chunks small enough that W's chunk (UPDATE_CHUNK x b) stays in the
                // first-level cache while V's columns stream past it.
                super::walk(
                    v.nrows(),
                    v.ncols(),
                    w.ncols(),
                    super::UPDATE_CHUNK,
                    2,
                    4,
                    |vc, xc, i, j, r0, r1| {
                        // SAFETY: the caller checked the instruction set; the tile stays
                        // within the shapes.
                        unsafe { tile_shape!(update, vc, xc, &mut w, v, coef, i, j, r0, r1) }
                    },
                );
            }

            /// `out <- V^T X` for unit row strides.
            #[target_feature(enable = $feature)]
            pub unsafe fn inner_products(
                mut out: MatMut<'_, f64>,
                v: MatRef<'_, f64>,
                x: MatRef<'_, f64>,
            ) {
                out.fill(0.0);
                // Row chunks: the chunk of X (CHUNK x b) stays in cache while every column
                // of V passes over it, so V and X are each read from memory once (see the
                // module docs).
                super::walk(
                    v.nrows(),
                    v.ncols(),
                    x.ncols(),
                    super::CHUNK,
                    $vmax,
                    $xmax,
                    |vc, xc, i, j, r0, r1| {
                        // SAFETY: as above.
                        unsafe { tile_shape!(tile, vc, xc, &mut out, v, x, i, j, r0, r1) }
                    },
                );
            }

            /// Sum of the lanes.
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn hsum(a: $v) -> f64 {
                super::$hsum(a)
            }
        }
    };
}

/// Sum of the four lanes of an AVX register.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn hsum256(a: std::arch::x86_64::__m256d) -> f64 {
    use std::arch::x86_64::*;
    let lo = _mm256_castpd256_pd128(a);
    let hi = _mm256_extractf128_pd(a, 1);
    let s = _mm_add_pd(lo, hi);
    let h = _mm_unpackhi_pd(s, s);
    _mm_cvtsd_f64(_mm_add_sd(s, h))
}

/// Sum of the eight lanes of an AVX-512 register.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn hsum512(a: std::arch::x86_64::__m512d) -> f64 {
    std::arch::x86_64::_mm512_reduce_add_pd(a)
}

#[cfg(target_arch = "x86_64")]
simd_kernels!(
    avx2,
    "avx2,fma",
    __m256d,
    4,
    coef_tile = (3, 4),
    load = _mm256_loadu_pd,
    store = _mm256_storeu_pd,
    zero = _mm256_setzero_pd,
    splat = _mm256_set1_pd,
    fmadd = _mm256_fmadd_pd,
    fnmadd = _mm256_fnmadd_pd,
    hsum = hsum256
);

#[cfg(target_arch = "x86_64")]
simd_kernels!(
    avx512,
    "avx512f",
    __m512d,
    8,
    coef_tile = (4, 4),
    load = _mm512_loadu_pd,
    store = _mm512_storeu_pd,
    zero = _mm512_setzero_pd,
    splat = _mm512_set1_pd,
    fmadd = _mm512_fmadd_pd,
    fnmadd = _mm512_fnmadd_pd,
    hsum = hsum512
);

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn reference(v: MatRef<'_, f64>, x: MatRef<'_, f64>) -> Mat<f64> {
        Mat::from_fn(v.ncols(), x.ncols(), |i, j| {
            (0..v.nrows()).map(|t| v[(t, i)] * x[(t, j)]).sum()
        })
    }

    /// (n, c, b): odd row counts (tail rows), odd column counts (1-column tiles), b not a
    /// multiple of four, rows across chunk boundaries.
    const SHAPES: [(usize, usize, usize); 6] = [
        (1, 1, 1),
        (517, 7, 6),
        (7, 3, 5),
        (1003, 9, 8),
        (4096, 16, 3),
        (513, 2, 7),
    ];

    /// An n x c basis inside a larger matrix (a sub-view whose column stride exceeds n).
    fn basis(n: usize, c: usize) -> Mat<f64> {
        Mat::<f64>::from_fn(n + 5, c + 2, |i, j| {
            (((i * 31 + j * 17) % 23) as f64 - 11.0) / 7.0
        })
    }

    #[test]
    fn agrees_with_direct_sums_on_ragged_shapes() {
        for &(n, c, b) in &SHAPES {
            let big = basis(n, c);
            let v = big.as_ref().submatrix(2, 1, n, c);
            let x = Mat::<f64>::from_fn(n, b, |i, j| (((i * 13 + j * 5) % 19) as f64 - 9.0) / 3.0);
            let mut out = Mat::<f64>::from_fn(c, b, |_, _| f64::NAN);
            inner_products(out.as_mut(), v, x.as_ref());
            let want = reference(v, x.as_ref());
            for i in 0..c {
                for j in 0..b {
                    let scale = (0..n).map(|t| (v[(t, i)] * x[(t, j)]).abs()).sum::<f64>();
                    let err = (out[(i, j)] - want[(i, j)]).abs();
                    assert!(
                        err <= 1e-13 * scale.max(1.0),
                        "n={n} c={c} b={b} ({i},{j}): {err}"
                    );
                }
            }
        }
    }

    #[test]
    fn update_agrees_with_direct_sums_on_ragged_shapes() {
        for &(n, c, b) in &SHAPES {
            let big = basis(n, c);
            let v = big.as_ref().submatrix(2, 1, n, c);
            let coef = Mat::<f64>::from_fn(c, b, |i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
            let w0 = Mat::<f64>::from_fn(n, b, |i, j| (((i * 13 + j * 5) % 19) as f64 - 9.0) / 3.0);
            let mut w = w0.clone();
            subtract_products(w.as_mut(), v, coef.as_ref());
            for t in 0..n {
                for q in 0..b {
                    let want = w0[(t, q)] - (0..c).map(|p| v[(t, p)] * coef[(p, q)]).sum::<f64>();
                    let scale = 1.0
                        + (0..c)
                            .map(|p| (v[(t, p)] * coef[(p, q)]).abs())
                            .sum::<f64>();
                    assert!(
                        (w[(t, q)] - want).abs() <= 1e-13 * scale,
                        "n={n} c={c} b={b} ({t},{q})"
                    );
                }
            }
        }
    }

    #[test]
    fn every_instruction_set_this_cpu_has_agrees_with_direct_sums() {
        // The dispatch picks one; the others must stay right too (another machine picks
        // them). An instruction set this CPU lacks is reported, not silently passed.
        let mut tried = 0;
        for isa in [Isa::Avx2, Isa::Avx512] {
            if !isa.available() {
                eprintln!("{isa:?} not on this CPU: not tested here");
                continue;
            }
            tried += 1;
            for &(n, c, b) in &SHAPES {
                let big = basis(n, c);
                let v = big.as_ref().submatrix(2, 1, n, c);
                let x =
                    Mat::<f64>::from_fn(n, b, |i, j| (((i * 13 + j * 5) % 19) as f64 - 9.0) / 3.0);
                let mut out = Mat::<f64>::from_fn(c, b, |_, _| f64::NAN);
                // SAFETY: available (checked), unit row strides, matching shapes.
                unsafe { isa.inner_products(out.as_mut(), v, x.as_ref()) };
                let want = reference(v, x.as_ref());
                let mut w = x.clone();
                // SAFETY: as above.
                unsafe { isa.subtract_products(w.as_mut(), v, want.as_ref()) };
                for i in 0..c {
                    for j in 0..b {
                        let scale = (0..n).map(|t| (v[(t, i)] * x[(t, j)]).abs()).sum::<f64>();
                        assert!(
                            (out[(i, j)] - want[(i, j)]).abs() <= 1e-13 * scale.max(1.0),
                            "{isa:?} n={n} c={c} b={b} ({i},{j})"
                        );
                    }
                }
                for t in 0..n {
                    for q in 0..b {
                        let direct =
                            x[(t, q)] - (0..c).map(|p| v[(t, p)] * want[(p, q)]).sum::<f64>();
                        let scale = 1.0
                            + (0..c)
                                .map(|p| (v[(t, p)] * want[(p, q)]).abs())
                                .sum::<f64>();
                        assert!(
                            (w[(t, q)] - direct).abs() <= 1e-13 * scale,
                            "{isa:?} update n={n} c={c} b={b} ({t},{q})"
                        );
                    }
                }
            }
        }
        #[cfg(target_arch = "x86_64")]
        assert!(
            tried > 0 || simd().is_none(),
            "the dispatch chose a kernel that was not tested"
        );
        let _ = tried;
    }

    #[test]
    fn strided_rows_take_the_general_product() {
        // A transposed view has non-unit row stride: the faer path must give the same.
        let vt = Mat::<f64>::from_fn(4, 50, |i, j| (i + 2 * j) as f64);
        let v = vt.as_ref().transpose();
        let x = Mat::<f64>::from_fn(50, 2, |i, j| (i * j) as f64 + 1.0);
        let mut out = Mat::<f64>::zeros(4, 2);
        inner_products(out.as_mut(), v, x.as_ref());
        let want = reference(v, x.as_ref());
        for i in 0..4 {
            for j in 0..2 {
                assert!((out[(i, j)] - want[(i, j)]).abs() <= 1e-9 * want[(i, j)].abs().max(1.0));
            }
        }
    }
}
