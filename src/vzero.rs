//! Clearing the upper halves of the vector registers after faer's dense kernels.
//!
//! faer's matrix products run the hand-written AVX-512 assembly of `private-gemm-x86`,
//! which returns without `vzeroupper`. The thread that ran one (the caller, or a rayon
//! worker where faer parallelises by its global setting, as its dense eigensolver does) is
//! left with dirty upper register state. This crate is compiled for baseline x86-64, so
//! its floating point code is legacy SSE, and on such a thread every SSE instruction that
//! writes an xmm register merges with the dirty upper bits: a false dependency on the
//! register's previous value that serialises scalar code. Measured on the daemon_bench
//! captures (10k vertices, 2 cores): locating 57 points near their priors took 48 ms with
//! the state dirty and 11 ms after one `vzeroupper`; matching two frames 190 ms against
//! 45 ms with one at the start of each triangle task of the tensor build.
//!
//! [`clear`] runs `vzeroupper` where the CPU has AVX (nothing elsewhere). Call it after a
//! faer dense call ([`faer::linalg::matmul::matmul`], dense eigen/Cholesky) and at the
//! start of parallel tasks that do scalar math on rayon workers.

/// Zero the upper halves of the vector registers (`vzeroupper`) where the CPU has AVX.
/// Changes no value the program holds: the compiler is told every vector register is
/// clobbered.
#[inline]
pub fn clear() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: AVX is present, so the instruction exists; it only zeroes bits 128 and
        // up of ymm/zmm0-15, and `clobber_abi("C")` marks all vector registers (all
        // caller-saved in the C ABI) clobbered, so no live value is kept in them across it.
        unsafe {
            std::arch::asm!(
                "vzeroupper",
                clobber_abi("C"),
                options(nostack, nomem, preserves_flags)
            );
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn clearing_keeps_values() {
        let x: Vec<f64> = (0..64).map(|i| (i as f64).sqrt()).collect();
        let before: f64 = x.iter().map(|v| v.exp()).sum();
        super::clear();
        let after: f64 = x.iter().map(|v| v.exp()).sum();
        assert_eq!(before.to_bits(), after.to_bits());
    }
}
