//! Evaluation against ground truth: geodesic error, precision, the paper's Eq. 8.
//!
//! * [`geodesic`]: geodesic distances by the heat method on faer sparse Cholesky.
//! * [`pairs`]: pairs of meshes with ground truth (pose change, partial view, noise, holes,
//!   scale, shuffled order, a real open scan against a deformed copy of itself).
//! * [`metrics`]: scores of one matching against a pair's truth.
//!
//! Ground truth is expressed on a *complete target* mesh: every vertex of either shape of a
//! pair maps to a [`SurfacePoint`] of the target (a vertex, or a point inside a triangle),
//! and errors are geodesic distances on that target divided by `sqrt(area)`.
//!
//! ```
//! use hkt_track::eval::{geodesic::GeodesicSolver, metrics, SurfacePoint};
//! use hkt_track::mesh::shapes;
//! let target = shapes::icosphere(2);
//! let solver = GeodesicSolver::new(&target).unwrap();
//! // A perfect matching of three vertices onto themselves.
//! let truth: Vec<SurfacePoint> = (0..target.vertex_count() as u32).map(SurfacePoint::vertex).collect();
//! let matches = [(0, 0), (10, 10), (50, 50)];
//! let present = vec![true; target.vertex_count()];
//! let s = metrics::score_matching(&matches, &truth, &truth, &present, &target, &solver);
//! assert_eq!(s.precision_5, 1.0);
//! assert!(s.eq8_mean < 1e-9);
//! ```

pub mod geodesic;
pub mod metrics;
pub mod pairs;
pub mod perturb;
pub mod runner;
pub mod score;

use crate::mesh::Mesh;

/// A point on a mesh's surface: barycentric combination of a triangle's three corners
/// (a vertex is the point with weights `[1, 0, 0]` and all three indices equal).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SurfacePoint {
    /// Corner vertex indices.
    pub verts: [u32; 3],
    /// Barycentric weights (non-negative, summing to one).
    pub bary: [f64; 3],
}

impl SurfacePoint {
    /// The point sitting exactly on vertex `v`.
    pub fn vertex(v: u32) -> Self {
        Self {
            verts: [v, v, v],
            bary: [1.0, 0.0, 0.0],
        }
    }

    /// The point of face `f` of `mesh` with barycentric coordinates `bary`.
    pub fn on_face(mesh: &Mesh, f: usize, bary: [f64; 3]) -> Self {
        Self {
            verts: mesh.faces[f],
            bary,
        }
    }

    /// Interpolate a per-vertex quantity at this point.
    #[inline]
    pub fn interpolate(&self, value: impl Fn(usize) -> f64) -> f64 {
        let mut s = 0.0;
        for k in 0..3 {
            if self.bary[k] != 0.0 {
                s += self.bary[k] * value(self.verts[k] as usize);
            }
        }
        s
    }

    /// Position of this point on `mesh`.
    pub fn position(&self, mesh: &Mesh) -> [f64; 3] {
        let mut p = [0.0; 3];
        for k in 0..3 {
            if self.bary[k] != 0.0 {
                let q = mesh.positions[self.verts[k] as usize];
                for c in 0..3 {
                    p[c] += self.bary[k] * q[c];
                }
            }
        }
        p
    }

    /// The corner with the largest weight (the nearest vertex, for counting purposes).
    pub fn nearest_vertex(&self) -> u32 {
        let mut best = 0;
        for k in 1..3 {
            if self.bary[k] > self.bary[best] {
                best = k;
            }
        }
        self.verts[best]
    }
}

/// Why an evaluation step failed.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The geodesic solver could not be built or did not verify.
    #[error("geodesic solver: {0}")]
    Geodesic(String),
    /// A pair could not be built.
    #[error("pair {pair}: {reason}")]
    Pair {
        /// Pair name.
        pair: String,
        /// What went wrong.
        reason: String,
    },
    /// Input files are missing or malformed.
    #[error("{path}: {reason}")]
    Input {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
}
