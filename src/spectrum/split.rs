//! Two-way splits of the eigensolver's heavy kernels, run on two cores when there are two.
//!
//! Nearly all of a solve is five kernels over the n rows of tall matrices: the sparse
//! triangular solves (8 right-hand sides), the Gram–Schmidt coefficients `V^T M W` and
//! update `W -= V C`, the Ritz vectors `V S`, and the residual check's `L Phi`. Each
//! splits into two independent halves: rows `[0, h)` and `[h, n)` for the dense ones,
//! the two halves of the block's columns for the solves and the sparse product.
//!
//! Who runs the second half: a solve started on an ordinary thread (the `eigs` command,
//! `eval`, tests) makes a [`Team`], a partner thread that spins for work until the solve
//! ends ([`Team`] says why spinning: a sleeping thread took ~0.3 ms to wake on the 2-core
//! virtual machine, as long as a half-kernel). A solve on a rayon worker (the view
//! search scans several directions at once) uses `rayon::join`, and the tracker, which
//! already runs two solves side by side, turns partners off ([`without_partner`]).
//! faer's own parallel kernels (`Par::rayon`, `HKT_EIGS_FAER_THREADS`) split finer and
//! meet at a barrier inside every product: they made the solve slower (11.6k vertices,
//! `HKT_EIGS_THREADS=1`, `bench_eigs one cow.off --subdiv 1 --runs 5`: 629 against 609 ms
//! in session 12; 416 / 461 against 363 / 358 ms in two rounds on 2026-12-20).
//!
//! **The split does not depend on the thread count**: [`halves`] is a function of n only,
//! and with one thread the two halves run one after the other, summed in the same order.
//! A spectrum is the same bits with `HKT_EIGS_THREADS=1` and with two threads.
//!
//! ```
//! use hkt_track::spectrum::split::{halves, join};
//! assert_eq!(halves(100), None); // too small to be worth a second thread
//! let h = halves(10_000).unwrap();
//! assert!(h > 4_000 && h < 6_000);
//! let (mut a, mut b) = (0, 0);
//! join(|| a = 1, || b = 2);
//! assert_eq!((a, b), (1, 2));
//! ```

use faer::linalg::matmul::matmul;
use faer::prelude::*;
use faer::sparse::linalg::matmul::sparse_dense_matmul;
use faer::sparse::SparseColMatRef;
use faer::{Accum, MatMut, MatRef};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

/// Rows below which a product is not split (a join costs microseconds; a kernel over
/// 4096 rows of a 200-column basis about a hundred).
pub const MIN_SPLIT_ROWS: usize = 4096;

/// The split row of an n-row kernel: `Some(h)` with `h` near `n / 2` (a multiple of 8),
/// or `None` below [`MIN_SPLIT_ROWS`].
pub fn halves(n: usize) -> Option<usize> {
    (n >= MIN_SPLIT_ROWS).then_some((n / 2) & !7)
}

/// Threads for the eigensolver's split kernels: `HKT_EIGS_THREADS`, by default the
/// machine's cores (read once). Only 1 or more than 1 matters: the kernels split in two.
pub fn threads() -> usize {
    static T: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *T.get_or_init(|| {
        std::env::var("HKT_EIGS_THREADS")
            .ok()
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
            .max(1)
    })
}

/// Run `a` and `b`: on two threads when [`threads`] allows, else one after the other.
///
/// * Inside a [`Team`] on this thread (a solve on the caller's own thread): `b` goes to
///   the team's partner thread, which spins for work while the team lives; if the partner
///   has not picked `b` up by the time `a` is done, this thread runs `b` itself.
/// * On a rayon worker (e.g. one of the view search's parallel scans): rayon's own join.
/// * Otherwise, and with one thread: `a`, then `b`.
pub fn join<A, B>(a: A, b: B)
where
    A: FnOnce() + Send,
    B: FnOnce() + Send,
{
    if threads() > 1 {
        if let Some(shared) = TEAM.with(|t| t.borrow().clone()) {
            return shared.join(a, b);
        }
        if rayon::current_thread_index().is_some() {
            rayon::join(a, b);
            return;
        }
    }
    a();
    b();
}

/// Whether [`join`] on this thread would run its two closures on two threads (a kernel
/// that is as cheap whole as in halves may then skip the split).
pub fn joins_in_parallel() -> bool {
    threads() > 1
        && (TEAM.with(|t| t.borrow().is_some()) || rayon::current_thread_index().is_some())
}

thread_local! {
    /// The team of the solve running on this thread, if any.
    static TEAM: std::cell::RefCell<Option<Arc<Shared>>> = const { std::cell::RefCell::new(None) };
    /// Set by [`without_partner`]: solves on this thread make no partner thread.
    static NO_PARTNER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Run `f` with no [`Team`] partner for the solves it starts on this thread (their
/// kernels then run on this thread alone). For callers that already keep every core busy
/// with solves of their own: the tracker runs a frame's Neumann and Dirichlet solves side
/// by side while the previous frame is matched, and a spinning partner per solve there
/// made the eigen stage slower (`daemon_bench --frames 20 --resolution 328`, 3 runs each,
/// 2 cores: median eigen stage 546-604 ms without, 590-637 ms with).
pub fn without_partner<R>(f: impl FnOnce() -> R) -> R {
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            NO_PARTNER.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(NO_PARTNER.with(|c| c.replace(true)));
    f()
}

/// A second thread for the split kernels of one solve, spinning for work while the team
/// lives (dropped at the end of the solve).
///
/// Why spin: on the 2-core virtual machine a sleeping thread took about 0.3 ms to wake
/// (`rayon::join` after 70 us of other work: 762 us for two halves of 385 us each, against
/// 790 us on one thread), as long as a half of the Gram–Schmidt kernels at 10k vertices, so
/// a pool whose workers sleep between kernels gained nearly nothing. The partner calls
/// `yield_now` between polls, so another thread that needs the core gets it. It is made
/// only for solves started outside rayon's pool and of [`MIN_SPLIT_ROWS`] rows or more.
pub struct Team {
    shared: Option<Arc<Shared>>,
    handle: Option<std::thread::JoinHandle<()>>,
}

/// A lifetime-erased job (see [`Shared::join`] for why that is sound).
type Job = Box<dyn FnOnce() + Send + 'static>;

struct Shared {
    /// The posted job, until someone takes it.
    job: std::sync::Mutex<Option<Job>>,
    /// Jobs posted so far.
    posted: AtomicU64,
    /// Jobs the partner finished.
    finished: AtomicU64,
    /// The partner's panic payload, if its job panicked.
    panic: std::sync::Mutex<Option<Box<dyn std::any::Any + Send>>>,
    stop: AtomicBool,
}

impl Team {
    /// A team for a solve over `rows` rows on this thread: a partner thread when
    /// [`threads`] > 1, the rows are at least [`MIN_SPLIT_ROWS`], this thread is not a
    /// rayon worker and has no team yet; otherwise an empty team (the kernels then run
    /// as [`join`] says). Dropping it stops and joins the partner.
    pub fn new(rows: usize) -> Team {
        let empty = Team {
            shared: None,
            handle: None,
        };
        if threads() < 2
            || NO_PARTNER.with(|c| c.get())
            || halves(rows).is_none()
            || rayon::current_thread_index().is_some()
            || TEAM.with(|t| t.borrow().is_some())
        {
            return empty;
        }
        let shared = Arc::new(Shared {
            job: std::sync::Mutex::new(None),
            posted: AtomicU64::new(0),
            finished: AtomicU64::new(0),
            panic: std::sync::Mutex::new(None),
            stop: AtomicBool::new(false),
        });
        let s2 = shared.clone();
        let handle = std::thread::Builder::new()
            .name("hkt-eigs-partner".into())
            .spawn(move || s2.serve());
        match handle {
            Ok(h) => {
                TEAM.with(|t| *t.borrow_mut() = Some(shared.clone()));
                Team {
                    shared: Some(shared),
                    handle: Some(h),
                }
            }
            Err(_) => empty,
        }
    }

    /// Whether a partner thread is working with this one.
    pub fn has_partner(&self) -> bool {
        self.shared.is_some()
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        if let Some(s) = self.shared.take() {
            TEAM.with(|t| *t.borrow_mut() = None);
            s.stop.store(true, Ordering::Release);
            if let Some(h) = self.handle.take() {
                let _ = h.join();
            }
        }
    }
}

impl Shared {
    /// The partner's loop: run posted jobs until told to stop.
    fn serve(&self) {
        let mut idle = 0u32;
        while !self.stop.load(Ordering::Acquire) {
            let job = if self.posted.load(Ordering::Acquire) > self.finished.load(Ordering::Relaxed)
            {
                self.job.lock().unwrap_or_else(|e| e.into_inner()).take()
            } else {
                None
            };
            match job {
                Some(job) => {
                    idle = 0;
                    // The kernels are faer's and this crate's: clean register state first
                    // (see crate::vzero), and keep a panic for the poster to re-raise.
                    crate::vzero::clear();
                    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
                    if let Err(p) = r {
                        *self.panic.lock().unwrap_or_else(|e| e.into_inner()) = Some(p);
                    }
                    self.finished.fetch_add(1, Ordering::Release);
                }
                None => {
                    idle = idle.saturating_add(1);
                    if idle < 64 {
                        std::hint::spin_loop();
                    } else {
                        std::thread::yield_now();
                    }
                }
            }
        }
    }

    fn join<A, B>(&self, a: A, b: B)
    where
        A: FnOnce() + Send,
        B: FnOnce() + Send,
    {
        // A payload left by a join whose first half panicked as well (that panic won).
        drop(self.panic.lock().unwrap_or_else(|e| e.into_inner()).take());
        let done_before = self.finished.load(Ordering::Acquire);
        let job: Box<dyn FnOnce() + Send + '_> = Box::new(b);
        // SAFETY: the job borrows from the caller's frame. It is either taken back and run
        // here, or run by the partner, and in both cases this function does not return (or
        // unwind: `Wait` waits in its drop) before the job has finished, so no borrow
        // outlives its data. Only the lifetime is changed; the vtable and layout are the
        // same.
        let job: Job = unsafe { std::mem::transmute::<Box<dyn FnOnce() + Send + '_>, Job>(job) };
        // (No code runs while the lock is held, so it is never poisoned; if it were, the
        // data is still consistent.)
        *self.job.lock().unwrap_or_else(|e| e.into_inner()) = Some(job);
        self.posted.fetch_add(1, Ordering::Release);
        /// Waits for the partner's job on drop (also while unwinding from `a`).
        struct Wait<'s>(&'s Shared, u64);
        impl Drop for Wait<'_> {
            fn drop(&mut self) {
                // Take the job back if the partner has not started it.
                let mine = self.0.job.lock().unwrap_or_else(|e| e.into_inner()).take();
                match mine {
                    Some(job) => {
                        // Run here and counted as finished by the poster. A panic is kept
                        // for the poster to re-raise, as the partner does: this drop may
                        // run while `a` unwinds, and a second panic there would abort.
                        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
                        if let Err(p) = r {
                            *self.0.panic.lock().unwrap_or_else(|e| e.into_inner()) = Some(p);
                        }
                        self.0.finished.fetch_add(1, Ordering::Release);
                    }
                    None => {
                        let mut spins = 0u32;
                        while self.0.finished.load(Ordering::Acquire) <= self.1 {
                            spins = spins.saturating_add(1);
                            if spins < 1024 {
                                std::hint::spin_loop();
                            } else {
                                std::thread::yield_now();
                            }
                        }
                    }
                }
            }
        }
        {
            let _wait = Wait(self, done_before);
            a();
        }
        let p = self.panic.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(p) = p {
            std::panic::resume_unwind(p);
        }
    }
}

/// `f(dst_rows, r0, len)` for the two row halves of `dst` ([`halves`] of its rows, one
/// thread each through [`join`]), or once for all rows below the split size. For kernels
/// whose rows are independent: each half writes only its own rows of `dst`.
pub fn over_row_halves<F>(dst: MatMut<'_, f64>, f: F)
where
    F: Fn(MatMut<'_, f64>, usize, usize) + Sync,
{
    let n = dst.nrows();
    match halves(n) {
        Some(h) => {
            let (top, bot) = dst.split_at_row_mut(h);
            let f = &f;
            join(|| f(top, 0, h), || f(bot, h, n - h));
        }
        None => f(dst, 0, n),
    }
}

thread_local! {
    /// The bottom half's result in [`sum_of_row_halves`] (reused).
    static BOTTOM: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// `dst <- f(rows [0, h)) + f(rows [h, n))` for a reduction over `n` rows (a product
/// `A^T B` of two n-row matrices): `f(out, r0, len)` writes its half's result into `out`
/// (the shape of `dst`), the top half into `dst`, the bottom into a scratch, then added,
/// the same sum on one thread or two. Below the split size, `f(dst, 0, n)`.
pub fn sum_of_row_halves<F>(mut dst: MatMut<'_, f64>, n: usize, f: F)
where
    F: Fn(MatMut<'_, f64>, usize, usize) + Sync,
{
    let Some(h) = halves(n) else {
        f(dst, 0, n);
        return;
    };
    let (r, c) = (dst.nrows(), dst.ncols());
    // Taken out of the thread-local, not borrowed across the join: while it waits, this
    // thread may run other work (rayon's) that reduces too.
    let mut buf = BOTTOM.with(|cell| std::mem::take(&mut *cell.borrow_mut()));
    buf.clear();
    buf.resize(r * c, 0.0);
    {
        let bottom = MatMut::from_column_major_slice_mut(&mut buf[..], r, c);
        let f = &f;
        let top = dst.rb_mut();
        join(|| f(top, 0, h), || f(bottom, h, n - h));
    }
    for j in 0..c {
        for i in 0..r {
            dst[(i, j)] += buf[j * r + i];
        }
    }
    BOTTOM.with(|cell| *cell.borrow_mut() = buf);
}

/// `dst <- a b` (`accum` Replace) or `dst <- dst + alpha a b` (Add), `dst` and `a` with
/// n rows: the two row halves of [`halves`] as two faer products ([`over_row_halves`]).
pub fn matmul_rows(
    dst: MatMut<'_, f64>,
    accum: Accum,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    alpha: f64,
) {
    assert_eq!(dst.nrows(), a.nrows(), "dst needs the rows of a");
    over_row_halves(dst, |dst, r0, len| {
        matmul(
            dst,
            accum,
            a.subrows(r0, len),
            b,
            alpha,
            crate::spectrum::par(),
        );
        // faer's kernels leave the upper register state dirty (see crate::vzero).
        crate::vzero::clear();
    });
}

/// `dst <- a^T b` (`a`, `b` with n rows): each row half's product, then their sum
/// ([`sum_of_row_halves`]).
pub fn gram(dst: MatMut<'_, f64>, a: MatRef<'_, f64>, b: MatRef<'_, f64>) {
    sum_of_row_halves(dst, a.nrows(), |dst, r0, len| {
        matmul(
            dst,
            Accum::Replace,
            a.subrows(r0, len).transpose(),
            b.subrows(r0, len),
            1.0,
            crate::spectrum::par(),
        );
        crate::vzero::clear();
    });
}

/// `dst <- l x` for a sparse `l`: the two halves of `x`'s columns as two products (on one
/// thread too, like [`matmul_rows`], so that the thread count changes no bit). Below the
/// split size, or for a single column, one product.
pub fn sparse_matmul_cols(
    dst: MatMut<'_, f64>,
    l: SparseColMatRef<'_, usize, f64>,
    x: MatRef<'_, f64>,
) {
    let one = |dst: MatMut<'_, f64>, x: MatRef<'_, f64>| {
        sparse_dense_matmul(dst, Accum::Replace, l, x, 1.0, crate::spectrum::par());
    };
    let b = x.ncols();
    if b >= 2 && halves(x.nrows()).is_some() {
        let (left, right) = dst.split_at_col_mut(b / 2);
        join(
            || one(left, x.subcols(0, b / 2)),
            || one(right, x.subcols(b / 2, b - b / 2)),
        );
    } else {
        one(dst, x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_team_runs_both_halves_and_passes_a_panic_on() {
        let team = Team::new(1 << 20);
        // Many joins in a row, as a solve makes them: each writes its own results.
        for round in 0..2000u64 {
            let (mut a, mut b) = (0u64, 0u64);
            join(|| a = round * 2, || b = round * 3 + 1);
            assert_eq!((a, b), (round * 2, round * 3 + 1));
        }
        // A panic in the second half reaches the caller, and the team still works after.
        let r = std::panic::catch_unwind(|| join(|| (), || panic!("second half")));
        assert!(r.is_err());
        let r = std::panic::catch_unwind(|| join(|| panic!("first half"), || ()));
        assert!(r.is_err());
        // Both halves panic: one panic reaches the caller, and nothing aborts.
        for _ in 0..50 {
            let r = std::panic::catch_unwind(|| join(|| panic!("one"), || panic!("two")));
            assert!(r.is_err());
        }
        let mut x = 0;
        join(|| (), || x = 7);
        assert_eq!(x, 7);
        // A solve inside a team makes no second team.
        assert!(!Team::new(1 << 20).has_partner());
        drop(team);
        // After the team, and without a partner, join still runs both.
        let (mut a, mut b) = (0, 0);
        without_partner(|| {
            let t = Team::new(1 << 20);
            assert!(!t.has_partner());
            join(|| a = 1, || b = 2);
        });
        assert_eq!((a, b), (1, 2));
    }

    #[test]
    fn halves_cover_the_rows_and_depend_on_n_only() {
        for n in [4096, 4097, 10_001, 104_002] {
            let h = halves(n).unwrap();
            assert!(h > 0 && h < n && h.is_multiple_of(8), "n = {n}: h = {h}");
            assert!(h.abs_diff(n - h) <= 16);
        }
        assert_eq!(halves(MIN_SPLIT_ROWS - 1), None);
    }
}
