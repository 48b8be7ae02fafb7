//! Heat kernel tensor matching: tensor over feature triangles, power iteration, discretisation.
//!
//! (Interface fixed early so that the tracker can build against it; the matcher behind
//! [`prepare_shape`] and [`match_shapes`] is filled in by the matcher work.)

use crate::mesh::Mesh;
use crate::spectrum::Spectrum;

/// Matching method.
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
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Heat kernel tensor (the paper).
    #[default]
    Hkt,
    /// Nearest neighbour in HKS descriptor space (the paper's foil).
    HksNn,
}

/// Matcher parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MatchParams {
    /// Method.
    pub method: Method,
    /// Skip the upper (cluster) level of the hierarchy.
    pub one_level: bool,
    /// Seed for triangle sampling.
    pub seed: u64,
}

impl Default for MatchParams {
    fn default() -> Self {
        Self {
            method: Method::Hkt,
            one_level: false,
            seed: 0x5eed,
        }
    }
}

/// A mesh with everything the matcher needs precomputed (spectrum, HKS, features).
#[derive(Clone, Debug)]
pub struct Shape {
    /// The mesh (internal numbering; `mesh.source_index` maps to the file).
    pub mesh: Mesh,
    /// Its spectrum.
    pub spectrum: Spectrum,
    /// Feature vertices (internal indices).
    pub features: Vec<usize>,
}

/// One correspondence between feature vertices (internal indices of each shape's mesh).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Match {
    /// Vertex in shape A.
    pub a: usize,
    /// Vertex in shape B.
    pub b: usize,
    /// Confidence in [0, 1].
    pub score: f64,
}

/// Result of matching two shapes.
#[derive(Clone, Debug, Default)]
pub struct Matching {
    /// One-to-one matches; outliers are absent.
    pub matches: Vec<Match>,
}

/// Why matching failed.
#[derive(Debug, thiserror::Error)]
pub enum MatchError {
    /// Not built yet.
    #[error("matcher not built yet")]
    NotBuilt,
}

/// Compute features (and whatever else matching needs) for one mesh and its spectrum.
pub fn prepare_shape(
    mesh: Mesh,
    spectrum: Spectrum,
    _params: &MatchParams,
) -> Result<Shape, MatchError> {
    Ok(Shape {
        mesh,
        spectrum,
        features: Vec::new(),
    })
}

/// Match shape `a` to shape `b`.
pub fn match_shapes(_a: &Shape, _b: &Shape, _params: &MatchParams) -> Result<Matching, MatchError> {
    Err(MatchError::NotBuilt)
}
