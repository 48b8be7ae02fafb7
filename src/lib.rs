//! # hkt-track
//!
//! Track features across deforming, partial 3D scans by heat kernel tensor (HKT)
//! matching. The modules read as the data flow of one frame:
//!
//! ```text
//! mesh (io, clean-up) -> operators (cotan L, lumped M) -> spectrum (lowest k eigenpairs,
//! warm-started) -> features (HKS, local maxima) -> hkt (tensor matching) -> tracks
//! (chaining) -> export (per-frame track files)
//! ```
//!
//! The daemon (`daemon`) is a thin shell that runs this pipeline on every frame that lands
//! in a watched folder. `simulate` makes deforming partial sequences with ground truth,
//! `eval` scores matches against it, `render` draws pictures.

pub mod cli;
pub mod config;
pub mod daemon;
pub mod eval;
pub mod export;
pub mod features;
pub mod hkt;
pub mod logging;
pub mod mesh;
pub mod operators;
pub mod render;
pub mod simulate;
pub mod spectrum;
pub mod tracks;
pub mod vzero;
