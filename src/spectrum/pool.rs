//! Dense workspaces that outlive one solve.
//!
//! A solve's largest buffers are its Krylov basis (n x 3 nev on a warm start's first
//! fill: 41 MB at 9.8k vertices and k = 150), the Ritz vectors and the verification's
//! products. Allocated afresh, each is mapped from the kernel again, so every page of it
//! faults on its first touch (the zero fill): on the daemon_bench captures at k = 150,
//! 90 % of the solver's page faults were in those fills and the process spent 12 % of
//! its time in the kernel. [`zeros`] hands out a matrix from a process-wide pool instead
//! (the smallest pooled one that holds it and is at most twice its size, else a new
//! one with room for frames a few per cent larger) and takes it back when the [`Workspace`] is dropped. The matrix is zeroed
//! either way, so a solve computes exactly what it would with `Mat::zeros`; only the
//! column stride may be larger, which no kernel's arithmetic depends on (tested: the
//! same eigenvalues, residuals and orthogonality error to the bit with and without the
//! pool, `HKT_EIGS_POOL=0`; daemon_bench's tracks score the same).
//!
//! The pool keeps at most [`MAX_POOLED`] matrices and [`MAX_POOLED_BYTES`] in all;
//! matrices under [`MIN_POOLED_BYTES`] are not pooled, and one larger than
//! [`MAX_ONE_BYTES`] is freed on drop, as before (a 743k-vertex
//! basis is 2 GB, which a long-running daemon should not hold between solves).
//!
//! ```
//! use hkt_track::spectrum::pool;
//! let mut a = pool::zeros(20_000, 100); // 16 MB
//! a[(3, 4)] = 1.0;
//! drop(a);
//! // The same memory again, zeroed.
//! let b = pool::zeros(19_000, 100);
//! assert_eq!((b.nrows(), b.ncols()), (19_000, 100));
//! assert!(b.as_ref().col_iter().all(|c| c.iter().all(|&x| x == 0.0)));
//! ```

use std::ops::{Deref, DerefMut};
use std::sync::Mutex;

use faer::Mat;

/// Most matrices kept for reuse (up to six of a solve's are above MIN_POOLED_BYTES at
/// 10k vertices; the tracker runs two solves at once).
pub const MAX_POOLED: usize = 16;
/// Most bytes kept for reuse, all pooled matrices together (after Neumann and Dirichlet
/// solves on ~9.8k-vertex captures it holds 7 matrices, 126 MB at k = 100 and 183 MB at
/// k = 150: `bench_eigs frame` prints it).
pub const MAX_POOLED_BYTES: usize = 512 << 20;
/// A matrix larger than this is not kept.
pub const MAX_ONE_BYTES: usize = 256 << 20;
/// A matrix smaller than this is allocated as before, not pooled: the allocator keeps
/// such sizes on its heap already, and pooling them only held memory (daemon_bench at
/// 2.3k vertices: the same speed, 40 MB more resident).
pub const MIN_POOLED_BYTES: usize = 8 << 20;

/// A pooled matrix and the shape it has room for.
struct Entry {
    mat: Mat<f64>,
    rows: usize,
    cols: usize,
}

static POOL: Mutex<Vec<Entry>> = Mutex::new(Vec::new());

fn enabled() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| !std::env::var("HKT_EIGS_POOL").is_ok_and(|v| v.trim() == "0"))
}

/// Matrices and bytes the pool holds now.
pub fn pooled() -> (usize, usize) {
    let pool = POOL.lock().unwrap_or_else(|e| e.into_inner());
    (pool.len(), pool.iter().map(entry_bytes).sum())
}

fn entry_bytes(e: &Entry) -> usize {
    e.rows * e.cols * std::mem::size_of::<f64>()
}

/// A zeroed `nrows x ncols` matrix, from the pool where one fits.
pub fn zeros(nrows: usize, ncols: usize) -> Workspace {
    // Small ones (an empty placeholder among them) do not touch the pool.
    if !enabled() || nrows * ncols * std::mem::size_of::<f64>() < MIN_POOLED_BYTES {
        return Workspace {
            mat: Mat::zeros(nrows, ncols),
            room: None,
        };
    }
    let taken = {
        let mut pool = POOL.lock().unwrap_or_else(|e| e.into_inner());
        pool.iter()
            .enumerate()
            // Not one more than twice the size: a small buffer must not take the large
            // one that the solve's basis will ask for next.
            .filter(|(_, e)| {
                e.rows >= nrows && e.cols >= ncols && e.rows * e.cols <= 2 * nrows * ncols
            })
            .min_by_key(|(i, e)| (e.rows * e.cols, *i))
            .map(|(i, _)| i)
            .map(|i| pool.swap_remove(i))
    };
    match taken {
        Some(Entry {
            mut mat,
            rows,
            cols,
        }) => {
            // Capacity is kept: truncating and growing again only writes the zeros.
            mat.truncate(0, 0);
            mat.resize_with(nrows, ncols, |_, _| 0.0);
            Workspace {
                mat,
                room: Some((rows, cols)),
            }
        }
        None => {
            // Room for the next frames, whose vertex counts differ by a few per cent.
            let rows = nrows + nrows / 16;
            let mut mat = Mat::zeros(rows, ncols);
            mat.truncate(nrows, ncols);
            Workspace {
                mat,
                room: Some((rows, ncols)),
            }
        }
    }
}

/// A matrix from [`zeros`]; derefs to `Mat<f64>` and goes back to the pool on drop.
pub struct Workspace {
    mat: Mat<f64>,
    /// The shape its memory has room for, when it goes back to the pool.
    room: Option<(usize, usize)>,
}

impl Deref for Workspace {
    type Target = Mat<f64>;
    fn deref(&self) -> &Mat<f64> {
        &self.mat
    }
}

impl DerefMut for Workspace {
    fn deref_mut(&mut self) -> &mut Mat<f64> {
        &mut self.mat
    }
}

impl Drop for Workspace {
    fn drop(&mut self) {
        let Some((rows, cols)) = self.room else {
            return;
        };
        let e = Entry {
            mat: std::mem::replace(&mut self.mat, Mat::new()),
            rows,
            cols,
        };
        if entry_bytes(&e) > MAX_ONE_BYTES {
            return;
        }
        let mut pool = POOL.lock().unwrap_or_else(|p| p.into_inner());
        pool.push(e);
        // Over a limit: the smallest go first (the large ones are the costly ones to map).
        let mut total: usize = pool.iter().map(entry_bytes).sum();
        while pool.len() > MAX_POOLED || total > MAX_POOLED_BYTES {
            let Some(i) = pool
                .iter()
                .enumerate()
                .min_by_key(|(i, e)| (entry_bytes(e), *i))
                .map(|(i, _)| i)
            else {
                break;
            };
            total -= entry_bytes(&pool.swap_remove(i));
        }
    }
}
