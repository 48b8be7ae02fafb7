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

/// Which version of the tracker's algorithms wrote an output folder. Bumped whenever a
/// change makes the same frames and configuration give other tracks (an algorithm change,
/// not a refactor or a fix elsewhere): the daemon refuses to resume a folder started by
/// another revision, so that one folder never mixes two versions' tracks. The config's
/// fingerprint cannot see such a change, since the configuration stays the same.
///
/// Revision 1 is the first recorded (session 32's simplification in passes); folders
/// from before it carry none and read as revision 0.
pub const OUTPUT_REVISION: u32 = 1;

/// `hkt-track VERSION (output revision N)`: what every output file names as its maker.
///
/// ```
/// assert!(hkt_track::producer().starts_with("hkt-track "));
/// assert!(hkt_track::producer().ends_with(&format!("revision {})", hkt_track::OUTPUT_REVISION)));
/// ```
pub fn producer() -> String {
    format!(
        "hkt-track {} (output revision {OUTPUT_REVISION})",
        env!("CARGO_PKG_VERSION")
    )
}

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
