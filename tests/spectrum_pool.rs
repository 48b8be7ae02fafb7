//! The solver's workspace pool (spectrum::pool): memory comes back zeroed and is reused.
//! Its own test binary, so no solve running beside it takes the pooled matrices.

use hkt_track::spectrum::pool;

#[test]
fn a_dropped_workspace_is_reused_zeroed_and_large_ones_are_not_kept() {
    let mut a = pool::zeros(5000, 40);
    for j in 0..40 {
        for i in 0..5000 {
            a[(i, j)] = 1.0 + i as f64;
        }
    }
    let ptr = a.as_ptr();
    drop(a);
    // Smaller, and a little larger (room for frames that grow a few per cent): the same memory.
    for (rows, cols) in [(4000, 40), (5200, 30)] {
        let b = pool::zeros(rows, cols);
        assert_eq!(b.as_ptr(), ptr, "{rows} x {cols} not taken from the pool");
        assert_eq!((b.nrows(), b.ncols()), (rows, cols));
        assert!(b.as_ref().col_iter().all(|c| c.iter().all(|&x| x == 0.0)));
        drop(b);
    }
    // Beyond its room: a new matrix.
    let c = pool::zeros(6000, 40);
    assert_ne!(c.as_ptr(), ptr);
    drop(c);
    // Two at once get two matrices; small ones do not take the large ones.
    let (d, e) = (pool::zeros(100, 4), pool::zeros(100, 4));
    assert_ne!(d.as_ptr(), e.as_ptr());
    assert!(d.as_ptr() != ptr && e.as_ptr() != ptr);
    drop((d, e));
    let (count, bytes) = pool::pooled();
    assert_eq!(count, 4, "5000 x 40, 6000 x 40 and the two 100 x 4");
    // Over MAX_ONE_BYTES: freed on drop, not kept.
    let big = pool::zeros(pool::MAX_ONE_BYTES / 8 / 2 + 1, 2);
    drop(big);
    assert_eq!(pool::pooled(), (count, bytes));
    // The limits hold however many are returned.
    let many: Vec<_> = (0..pool::MAX_POOLED + 5)
        .map(|_| pool::zeros(64, 64))
        .collect();
    drop(many);
    let (count, bytes) = pool::pooled();
    assert!(count <= pool::MAX_POOLED && bytes <= pool::MAX_POOLED_BYTES);
}
