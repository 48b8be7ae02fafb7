//! The solver's workspace pool (spectrum::pool): memory comes back zeroed and is reused.
//! Its own test binary, so no solve running beside it takes the pooled matrices.

use hkt_track::spectrum::pool;

#[test]
fn a_dropped_workspace_is_reused_zeroed_and_limits_hold() {
    // 20,000 x 60 doubles = 9.6 MB, above MIN_POOLED_BYTES.
    let mut a = pool::zeros(20_000, 60);
    for j in 0..60 {
        for i in 0..20_000 {
            a[(i, j)] = 1.0 + i as f64;
        }
    }
    let ptr = a.as_ptr();
    drop(a);
    // Smaller, and a little larger (room for frames that grow a few per cent): the same memory.
    for (rows, cols) in [(18_000, 60), (21_000, 50)] {
        let b = pool::zeros(rows, cols);
        assert_eq!(b.as_ptr(), ptr, "{rows} x {cols} not taken from the pool");
        assert_eq!((b.nrows(), b.ncols()), (rows, cols));
        assert!(b.as_ref().col_iter().all(|c| c.iter().all(|&x| x == 0.0)));
        drop(b);
    }
    // Beyond its room: a new matrix.
    let c = pool::zeros(24_000, 60);
    assert_ne!(c.as_ptr(), ptr);
    drop(c);
    // Two at once get two matrices.
    let (d, e) = (pool::zeros(11_000, 100), pool::zeros(11_000, 100));
    assert_ne!(d.as_ptr(), e.as_ptr());
    assert!(d.as_ptr() != ptr && e.as_ptr() != ptr);
    drop((d, e));
    // A request under half a pooled matrix's size does not take it (it is left for the
    // large request it was made for): only the 40k x 60 holds 30k rows, and 30k x 36 is
    // less than half of it.
    let big = pool::zeros(40_000, 60);
    let big_ptr = big.as_ptr();
    drop(big);
    let g = pool::zeros(30_000, 36);
    assert_ne!(g.as_ptr(), big_ptr);
    drop(g);
    let (count, bytes) = pool::pooled();
    assert_eq!(
        count, 6,
        "20k x 60, 24k x 60, two 11k x 100, 40k x 60, 30k x 36"
    );
    // Small matrices do not enter the pool, nor do huge ones.
    drop(pool::zeros(100, 4));
    drop(pool::zeros(pool::MAX_ONE_BYTES / 8 / 2 + 1, 2));
    assert_eq!(pool::pooled(), (count, bytes));
    // The limits hold however many are returned.
    let many: Vec<_> = (0..pool::MAX_POOLED + 5)
        .map(|_| pool::zeros(1100, 1000))
        .collect();
    drop(many);
    let (count, bytes) = pool::pooled();
    assert!(count <= pool::MAX_POOLED && bytes <= pool::MAX_POOLED_BYTES);
}
