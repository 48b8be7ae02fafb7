//! Lowest eigenpairs of the pencil (L, M), verified and warm-startable.
//!
//! (Interface fixed early so that other stages can build against it; the solver
//! behind [`solve`] is filled in by the spectral-core work.)

use crate::mesh::Mesh;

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
    /// max_i ||L phi_i - lambda_i M phi_i|| / (max(|lambda_i|, 1) ||M phi_i||)  (see docs).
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
    /// Not built yet.
    #[error("eigensolver not built yet")]
    NotBuilt,
}

/// Lowest `params.k` eigenpairs of `mesh`, optionally warm-started.
pub fn solve(
    _mesh: &Mesh,
    _params: &EigenParams,
    _warm: Option<WarmStart<'_>>,
) -> Result<(Spectrum, SolveReport), SpectrumError> {
    Err(SpectrumError::NotBuilt)
}
