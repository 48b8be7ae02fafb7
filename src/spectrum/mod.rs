//! Lowest eigenpairs of the pencil (L, M), verified and warm-startable.
//!
//! [`solve`] computes the lowest `k` eigenpairs of `L phi = lambda M phi` (`L` the PSD
//! cotangent stiffness, `M` the lumped mass, see [`crate::operators`]) by shift-invert:
//! `C = L + s M` is factorised once with faer's sparse Cholesky (fill-reducing ordering;
//! the symbolic analysis is cached and reused while the connectivity stays the same), and
//! a block Krylov–Schur method ([`krylov`]) finds the largest eigenvalues
//! `theta = 1/(lambda + s)` of `C^{-1} M`, working in the M-inner product (the block
//! solves with a simplicial factor go through [`trisolve`], which keeps a row's
//! right-hand sides together; supernodal factors through faer). The null space
//! (constants on each connected component whose rows of `L` sum to zero, one zero
//! eigenvalue each) is known exactly and deflated before the iteration, so its huge
//! `theta = 1/s` cannot pollute close pairs; a component where `|L 1|` is not at rounding
//! level (e.g. Dirichlet conditions: `L` restricted to interior vertices, positive
//! definite) keeps its constant in the iteration and has no zero eigenvalue.
//!
//! At loose tolerances (`tol >= 1e-6`: the tracker and the virtual scans run at 1e-4) the
//! shift goes inside the wanted spectrum instead, `C = L - sigma M` with `sigma` about a
//! third of the way up to lambda_k, factorised LDL^T (indefinite), and the wanted pairs
//! are the largest `|theta|`: up to a fifth fewer solves (warm Neumann -14 %, warm
//! Dirichlet -10 %, cold Dirichlet -20 %, cold Neumann the same; see
//! `solver::factorise_interior`; `HKT_EIGS_INTERIOR=0` turns it off).
//!
//! Every solve checks itself before it returns ([`verify`]):
//!
//! * residual: `max_i ||L phi_i - lambda_i M phi_i|| / (max(|lambda_i|, lambda_floor) ||M phi_i||)`
//!   (Euclidean norms) must be `<= tol`. `lambda_floor = 1e-3 * lambda_{k+g}` (the top of the guard
//!   band) stands in for `|lambda|` at the zero eigenvalues of the components, where a
//!   relative residual is undefined; it makes the test scale-invariant;
//! * M-orthonormality: `max |Phi^T M Phi - I| <= 1e-8`;
//! * guard band: `g` extra pairs beyond `k` are computed and must converge too (to
//!   `sqrt(tol)`), so the `k`-th eigenvalue is known not to be followed by a missed lower
//!   one within the Krylov space, and degenerate clusters that straddle `k` are complete;
//! * nothing doubled: eigenvalues ascending, vectors orthonormal (a repeated pair would
//!   show as orthogonality error 1);
//! * nothing missed: the eigenvalues of the pencil below a shift in the widest gap above
//!   the k-th pair are counted (Sylvester's law of inertia on an LDL^T of `L - sigma M`,
//!   [`inertia`]) and must equal the pairs computed there; a warm attempt that fails this
//!   falls back to a cold one, a cold one to the retry.
//!
//! A failed check triggers a retry with a larger basis and another seed, then (small
//! meshes) a dense solve; if all fail, [`SpectrumError::NotConverged`] is returned.
//!
//! Warm start ([`WarmStart`]): the previous frame's eigenvectors become the start block
//! (same faces: directly; other connectivity: transferred by nearest vertex with a
//! kd-tree), M-orthonormalised on the new mesh; if that does not converge within a small
//! budget the solve falls back to a cold start and says so in [`SolveReport`]. The warm
//! attempt's first fill (3 nev) is also checked from 2.5 nev on, every 0.25 nev
//! ([`solver::SolverTuning`]); a check that fails there does not restart but fills on
//! from the same basis, so it costs one Rayleigh–Ritz, never the basis.
//!
//! Tolerance: the guard band (`sqrt(tol)`) converges last and sets the cost. On the
//! daemon_bench captures (9.8k vertices, k = 100) `tol = 1e-4` (guard 1e-2) gave tracks
//! identical to `1e-8` (same features, matches, accuracy and switches) with 296 instead of
//! 352 solves for the warm Neumann solve; the wanted pairs then sit near 1e-6. Operators
//! built once can serve several solves ([`solver::solve_with_operators`]; the Dirichlet
//! solve of [`crate::features::boundary`] restricts the same `L`, `M`).
//!
//! Threads: a solve's heavy kernels run in two halves, on two cores where there are two
//! and nothing else claims them ([`split`]; `HKT_EIGS_THREADS=1` keeps a solve on its own
//! thread). The halves are the same with one thread or two, so the spectrum is the same
//! bits either way; [`SolveReport::kernel_threads`] says which it was.
//!
//! ```
//! use hkt_track::mesh::shapes;
//! use hkt_track::spectrum::{solve, EigenParams};
//! let sphere = shapes::icosphere(3);
//! let params = EigenParams { k: 9, ..Default::default() };
//! let (spec, report) = solve(&sphere, &params, None).unwrap();
//! assert!(spec.eigenvalues[0].abs() < 1e-8);
//! // l = 1 has multiplicity 3 and eigenvalue ~ l (l + 1) = 2 on the unit sphere
//! for l in &spec.eigenvalues[1..4] {
//!     assert!((l - 2.0).abs() < 0.05);
//! }
//! assert!(report.max_rel_residual <= params.tol);
//! ```

pub mod inertia;
pub mod krylov;
pub mod pool;
pub mod solver;
pub mod split;
pub mod trisolve;
pub mod tsgemm;
pub mod verify;
pub mod warm;

use crate::mesh::Mesh;

/// Parallelism handed to faer's own kernels inside the eigensolver:
/// `HKT_EIGS_FAER_THREADS` (default 1, a benchmark knob). The solver's heavy kernels
/// split in two themselves ([`split`], `HKT_EIGS_THREADS`); faer's finer-grained
/// parallel products were slower on the 2-core machine (11.6k vertices, k = 100, one
/// kernel thread: 629 against 609 ms on a quiet machine, 416 / 461 against 363 / 358 ms
/// on 2026-12-20; at 104k under load 57 s against 10.3 s): its
/// workers spin at barriers when their cores are taken.
pub fn par() -> faer::Par {
    static PAR: std::sync::OnceLock<faer::Par> = std::sync::OnceLock::new();
    *PAR.get_or_init(|| {
        let t: usize = std::env::var("HKT_EIGS_FAER_THREADS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1);
        if t <= 1 {
            faer::Par::Seq
        } else {
            faer::Par::rayon(t)
        }
    })
}

/// Which stiffness operator to build.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum OperatorKind {
    /// Plain cotangent weights (libigl `cotmatrix`).
    #[default]
    Cotan,
    /// Robust variant for non-manifold or badly shaped input.
    Robust,
}

/// Which lumped mass matrix to build.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum MassKind {
    /// One third of the area of each incident triangle (libigl `MASSMATRIX_TYPE_BARYCENTRIC`).
    #[default]
    Barycentric,
    /// Mixed Voronoi areas (libigl `MASSMATRIX_TYPE_VORONOI`).
    Voronoi,
}

/// Parameters of one eigensolve.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EigenParams {
    /// Number of eigenpairs wanted (lowest first).
    pub k: usize,
    /// Target max relative residual.
    pub tol: f64,
    /// Iteration budget for one solve.
    pub max_iters: usize,
    /// Stiffness operator.
    pub operator: OperatorKind,
    /// Mass matrix.
    pub mass: MassKind,
    /// Seed for random start vectors.
    pub seed: u64,
}

impl Default for EigenParams {
    fn default() -> Self {
        Self {
            k: 100,
            tol: 1e-8,
            max_iters: 200,
            operator: OperatorKind::Cotan,
            mass: MassKind::Barycentric,
            seed: 0x5eed,
        }
    }
}

/// Eigenpairs of L phi = lambda M phi for one mesh.
#[derive(Clone, Debug)]
pub struct Spectrum {
    /// Ascending eigenvalues, length k.
    pub eigenvalues: Vec<f64>,
    /// n x k, M-orthonormal columns.
    pub eigenvectors: faer::Mat<f64>,
    /// Lumped mass (diagonal of M), length n.
    pub mass: Vec<f64>,
}

/// What a solve did and how well it checks out.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SolveReport {
    /// max_i ||L phi_i - lambda_i M phi_i|| / (max(|lambda_i|, 1e-3 lambda_{k+g}) ||M phi_i||)
    /// over the k returned pairs (see the module docs for the floor at zero eigenvalues).
    pub max_rel_residual: f64,
    /// max |Phi^T M Phi - I|.
    pub orthogonality_error: f64,
    /// Iterations of the block method.
    pub iterations: usize,
    /// True when the solve started from a previous frame's basis and converged.
    pub warm: bool,
    /// Milliseconds: operator assembly.
    pub operator_ms: f64,
    /// Milliseconds: sparse factorisation.
    pub factor_ms: f64,
    /// Milliseconds: iterations and checks.
    pub solve_ms: f64,
    /// Milliseconds of the symbolic analysis (0 when reused).
    pub symbolic_ms: f64,
    /// True when a cached symbolic factorisation (same connectivity) was reused.
    pub symbolic_reused: bool,
    /// Stored entries of the Cholesky factor of `L + sM` (its fill; 0 for a dense solve).
    pub factor_nnz: usize,
    /// Columns passed through the shift-inverted operator (sparse triangular solves).
    pub solves: usize,
    /// Threads that ran the solve's heavy kernels: 2 with a partner thread
    /// ([`split::Team`]), else 1.
    pub kernel_threads: usize,
    /// Guard-band pairs computed beyond k.
    pub guard: usize,
    /// Max relative residual over the guard band.
    pub guard_max_rel_residual: f64,
    /// The shift s in C = L + s M (negative where the solve shifted inside the spectrum).
    pub shift: f64,
    /// Eigenvalues below `1e-8 * lambda_{k+g}` (one per connected component).
    pub zero_eigenvalues: usize,
    /// Strategy that produced the answer (e.g. "krylov-schur", "krylov-schur-retry", "dense").
    pub strategy: String,
    /// A warm start was given but did not converge within its budget: solved cold instead.
    pub fallback_to_cold: bool,
    /// Warm start only: iterations of the warm attempt (also when it fell back).
    pub warm_iterations: usize,
    /// Warm start only: milliseconds of the warm attempt.
    pub warm_solve_ms: f64,
    /// Warm start with different connectivity: milliseconds for the nearest-vertex transfer.
    pub transfer_ms: f64,
    /// Warm start: the previous frame had the same faces (no transfer needed).
    pub same_connectivity: bool,
    /// Milliseconds of the accepted attempt in sparse solves (shift-invert applications).
    pub apply_ms: f64,
    /// Milliseconds of the accepted attempt in block Gram–Schmidt / Cholesky-QR.
    pub orthogonalise_ms: f64,
    /// Milliseconds of the accepted attempt in Rayleigh–Ritz and restarts.
    pub rayleigh_ritz_ms: f64,
    /// Milliseconds of the accepted attempt in residual checks.
    pub check_ms: f64,
    /// Strategies tried before the one that succeeded, with why each was rejected.
    pub rejected: Vec<String>,
    /// The count of eigenvalues below a shift above the k-th pair ([`inertia`]): equal to
    /// the pairs computed there, or the attempt was rejected. `None` for dense and
    /// null-space answers, which are complete by construction.
    pub count_check: Option<inertia::CountCheck>,
    /// Milliseconds of the counts (one LDL^T each; also counted in `solve_ms`).
    pub count_ms: f64,
}

/// A previous frame's mesh and basis to start from.
#[derive(Clone, Copy, Debug)]
pub struct WarmStart<'a> {
    /// The previous frame's mesh.
    pub mesh: &'a Mesh,
    /// Its spectrum.
    pub spectrum: &'a Spectrum,
}

/// Why a solve failed.
#[derive(Debug, thiserror::Error)]
pub enum SpectrumError {
    /// The mesh cannot carry k eigenpairs.
    #[error("mesh has {vertices} vertices, too few for k = {k} eigenpairs")]
    TooSmall {
        /// Vertices.
        vertices: usize,
        /// Requested k.
        k: usize,
    },
    /// Factorisation failed (matrix not positive definite after the shift).
    #[error("sparse Cholesky factorisation failed: {0}")]
    Factorisation(String),
    /// The self-check failed on every strategy tried.
    #[error("eigensolve did not verify: {0}")]
    NotConverged(String),
    /// Not built yet (kept for interface compatibility; never returned).
    #[error("eigensolver not built yet")]
    NotBuilt,
    /// The input cannot define the pencil (e.g. vertices without area, NaN coordinates).
    #[error("invalid input for the eigensolver: {0}")]
    InvalidInput(String),
}

/// Lowest `params.k` eigenpairs of `mesh`, optionally warm-started.
///
/// Builds `L` and `M` with `params.operator` / `params.mass`, factorises, iterates and
/// verifies (see the module docs). Eigenvectors are M-orthonormal, eigenvalues
/// ascending.
pub fn solve(
    mesh: &Mesh,
    params: &EigenParams,
    warm: Option<WarmStart<'_>>,
) -> Result<(Spectrum, SolveReport), SpectrumError> {
    solver::solve(mesh, params, warm)
}
