//! Configuration file (`config/hkt-track.toml`): every knob with its default.
//!
//! The file is TOML with one table per stage. Every key is optional; a missing key takes
//! the default documented in `config/hkt-track.toml` (which is checked against
//! [`Config::default`] by a test, so the two cannot drift apart). Unknown keys and bad
//! values are rejected when the file is loaded, naming the key, so that a typo does not
//! silently fall back to a default on a capture machine.
//!
//! Other commands can reuse single sections: [`EigenSection::params`] gives the
//! [`EigenParams`] of `[eigen]`, [`MatchSection::params`] the matcher's own
//! [`MatchParams`] of `[match]`.
//!
//! ```
//! use hkt_track::config::Config;
//! let cfg = Config::from_toml_str("[eigen]\nk = 30\n[tracks]\nmax_gap = 3\n", "inline").unwrap();
//! assert_eq!(cfg.eigen.k, 30);
//! assert_eq!(cfg.tracks.max_gap, 3);
//! // Typos are errors that name the key.
//! let err = Config::from_toml_str("[tracks]\nmax_gapp = 3\n", "inline").unwrap_err();
//! assert!(err.to_string().contains("max_gapp"));
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::hkt::{MatchError, MatchParams};
use crate::mesh::simplify::SimplifyParams;
use crate::mesh::smooth::SmoothParams;
use crate::spectrum::{EigenParams, MassKind, OperatorKind};

/// Why a configuration could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not valid TOML or has unknown keys / wrong types (the message names the key).
    #[error("config file {path}: {message}")]
    Parse {
        /// The file (or a label for inline text).
        path: PathBuf,
        /// The TOML parser's message: names the key and the line.
        message: String,
    },
    /// A value is out of range.
    #[error("config {origin}: bad value for `{key}`: {message}")]
    Invalid {
        /// Where the config came from (file name or "command line").
        origin: String,
        /// Dotted key, e.g. `eigen.k`.
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// The whole configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Which files are frames and when they count as complete.
    pub frames: FramesSection,
    /// Denoising of each frame's geometry before its spectrum.
    pub mesh: MeshSection,
    /// Eigensolver.
    pub eigen: EigenSection,
    /// Matcher: the matcher's own [`MatchParams`] (it owns their meaning and defaults;
    /// `[match.features]` is its feature detection).
    #[serde(rename = "match")]
    pub matching: MatchSection,
    /// Track chaining.
    pub tracks: TracksSection,
    /// Threads and queues.
    pub pipeline: PipelineSection,
    /// Optional outputs.
    pub export: ExportSection,
}

/// `[frames]`: which files are frames, when they count as complete, size limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FramesSection {
    /// Glob patterns on the file name (`*` and `?`), case-insensitive.
    pub patterns: Vec<String>,
    /// A file whose size and mtime have not changed for this long counts as complete
    /// (fallback when no close-after-write event arrives, e.g. NFS or non-Linux).
    pub settle_ms: u64,
    /// After a close-after-write event, wait this long for further writes before reading.
    pub close_grace_ms: u64,
    /// Full rescan of the folder this often, so that dropped events lose nothing.
    pub rescan_ms: u64,
    /// Frames larger than this (bytes) are rejected without being read.
    pub max_file_bytes: u64,
    /// Frames with more vertices than this are rejected.
    pub max_vertices: usize,
}

impl Default for FramesSection {
    fn default() -> Self {
        Self {
            patterns: ["*.ply", "*.obj", "*.off", "*.stl"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            settle_ms: 1000,
            close_grace_ms: 100,
            rescan_ms: 2000,
            max_file_bytes: 512 * 1024 * 1024,
            max_vertices: 2_000_000,
        }
    }
}

/// `[mesh]`: what is done to each frame's geometry before its spectrum.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeshSection {
    /// `[mesh.smooth]`: denoising of the positions ([`crate::mesh::smooth`]), on by
    /// default (range scans are noisy, and the noise makes HKS maxima at its scale);
    /// connectivity and vertex numbering are kept, outputs give the file's positions.
    pub smooth: SmoothParams,
    /// `[mesh.simplify]`: dense frames brought down to a vertex count by quadric
    /// half-edge collapses ([`crate::mesh::simplify`]), off by default; the kept
    /// vertices are the file's, so outputs still name file vertices.
    pub simplify: SimplifyParams,
}

/// `[eigen]`: the eigensolve of every frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EigenSection {
    /// Number of eigenpairs.
    pub k: usize,
    /// Target relative residual.
    pub tol: f64,
    /// Iteration budget per solve.
    pub max_iters: usize,
    /// Stiffness operator: "cotan" or "robust".
    pub operator: OperatorKind,
    /// Mass matrix: "barycentric" or "voronoi".
    pub mass: MassKind,
    /// Seed of random start vectors.
    pub seed: u64,
    /// Warm-start each frame from the previous good frame's basis.
    pub warm_start: bool,
}

impl Default for EigenSection {
    fn default() -> Self {
        Self {
            k: 100,
            // The tracker's eigenbases feed heat kernels at diffusion times where 1e-4
            // relative residual changes nothing: on the daemon_bench captures the features,
            // matches and tracks were identical at 1e-4, 1e-5, 1e-6 and 1e-8, and the
            // eigen stage 15 % cheaper. Every solve is still verified against it (`eigs`
            // keeps 1e-8 for users who want the eigenpairs themselves).
            tol: 1e-4,
            max_iters: 200,
            operator: OperatorKind::Cotan,
            mass: MassKind::Barycentric,
            seed: 0x5eed,
            warm_start: true,
        }
    }
}

impl EigenSection {
    /// The solver parameters of this section (fields the section does not know keep
    /// the solver's own defaults).
    // The struct update keeps this compiling when the solver gains fields.
    #[allow(clippy::needless_update)]
    pub fn params(&self) -> EigenParams {
        EigenParams {
            k: self.k,
            tol: self.tol,
            max_iters: self.max_iters,
            operator: self.operator,
            mass: self.mass,
            seed: self.seed,
            ..EigenParams::default()
        }
    }
}

/// `[match]`: exactly the matcher's [`MatchParams`] (the matcher owns their meaning,
/// defaults and unknown-key rejection); derefs to them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct MatchSection(pub MatchParams);

impl MatchSection {
    /// The matcher parameters of this section.
    pub fn params(&self) -> MatchParams {
        self.0.clone()
    }
}

impl std::ops::Deref for MatchSection {
    type Target = MatchParams;
    fn deref(&self) -> &MatchParams {
        &self.0
    }
}

impl std::ops::DerefMut for MatchSection {
    fn deref_mut(&mut self) -> &mut MatchParams {
        &mut self.0
    }
}

/// `[tracks]`: chaining matches into tracks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TracksSection {
    /// A track not seen for more than this many good frames ends.
    pub max_gap: u32,
    /// Matches with a score below this are ignored.
    pub min_confidence: f64,
    /// Weight of a previous-frame match's score in a feature's vote for a track.
    pub prev_weight: f64,
    /// Weight of a reference match's score in the vote.
    pub ref_weight: f64,
    /// Weight of the position evidence (0 = off).
    pub position_weight: f64,
    /// Ratio test of the position evidence, in (0, 1].
    pub position_ratio: f64,
    /// Locate track points on each frame (predicted positions, points located from the
    /// reference); false follows detected features only, ~110 ms a frame cheaper.
    pub locate: bool,
    /// Also report live tracks no feature continued, at their located point.
    pub report_located: bool,
    /// Reference matches fewer than this share of the smaller feature set are not used.
    pub ref_min_share: f64,
    /// Weight of a track's previous point carried by the motion of nearby matches
    /// against the point found on this frame (0 = export the point found).
    pub smooth_weight: f64,
    /// The carried point counts only within this share of `sqrt(area)` of the found one.
    pub smooth_gate: f64,
    /// Previous-frame matches whose motion carries a point.
    pub smooth_neighbours: usize,
    /// Radius (share of `sqrt(area)`) of the surface aligned to carry a point (0 = the
    /// matches' mean motion alone).
    pub carry_radius: f64,
    /// At most this many vertices of it are aligned.
    pub carry_points: usize,
    /// Alignment iterations.
    pub carry_iterations: usize,
    /// Radius (share of `sqrt(area)`) around a track's carried previous feature within
    /// which its reference point is located on a new frame.
    pub predict_radius: f64,
    /// Polishing radius of the exported points, mean edge lengths (0 = off).
    pub polish_radius: f64,
    /// The exported point becomes the track's last position for the next frame's
    /// position evidence.
    pub position_from_export: bool,
}

impl Default for TracksSection {
    fn default() -> Self {
        let t = crate::tracks::TrackParams::default();
        Self {
            max_gap: t.max_gap,
            min_confidence: t.min_confidence,
            prev_weight: t.prev_weight,
            ref_weight: t.ref_weight,
            position_weight: t.position_weight,
            position_ratio: t.position_ratio,
            locate: true,
            report_located: t.report_located,
            ref_min_share: t.ref_min_share,
            smooth_weight: t.smooth_weight,
            smooth_gate: t.smooth_gate,
            smooth_neighbours: t.smooth_neighbours,
            carry_radius: t.carry_radius,
            carry_points: t.carry_points,
            carry_iterations: t.carry_iterations,
            predict_radius: t.predict_radius,
            polish_radius: t.polish_radius,
            position_from_export: t.position_from_export,
        }
    }
}

impl TracksSection {
    /// The tracker's parameters.
    pub fn params(&self) -> crate::tracks::TrackParams {
        crate::tracks::TrackParams {
            max_gap: self.max_gap,
            min_confidence: self.min_confidence,
            prev_weight: self.prev_weight,
            ref_weight: self.ref_weight,
            position_weight: self.position_weight,
            position_ratio: self.position_ratio,
            report_located: self.report_located,
            ref_min_share: self.ref_min_share,
            smooth_weight: self.smooth_weight,
            smooth_gate: self.smooth_gate,
            smooth_neighbours: self.smooth_neighbours,
            carry_radius: self.carry_radius,
            carry_points: self.carry_points,
            carry_iterations: self.carry_iterations,
            predict_radius: self.predict_radius,
            polish_radius: self.polish_radius,
            position_from_export: self.position_from_export,
        }
    }
}

/// `[pipeline]`: threads and queues.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PipelineSection {
    /// Capacity of each queue between stages (back-pressure: a full queue stalls the
    /// stage before it instead of buffering frames in memory).
    pub queue_depth: usize,
    /// Threads loading frames (read, clean, simplify) side by side, frames still handed
    /// on in order: more than one pays where loading is the slowest stage (very dense
    /// frames simplified on loading).
    pub loaders: usize,
}

impl Default for PipelineSection {
    fn default() -> Self {
        Self {
            queue_depth: 2,
            loaders: 1,
        }
    }
}

/// `[export]`: optional outputs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExportSection {
    /// Also write `OUT/ply/<stem>.ply` with per-vertex colours by track id.
    pub ply: bool,
}

impl Config {
    /// Read, parse and validate a config file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parse and validate TOML text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Config, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: PathBuf::from(origin),
            // One line: the parser's message names the key; the span gives the line.
            message: e.to_string().replace('\n', " ").trim().to_string(),
        })?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    /// Check every value's range; the error names the first bad key.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |key: &str, message: String| ConfigError::Invalid {
            origin: origin.to_string(),
            key: key.to_string(),
            message,
        };
        let f = &self.frames;
        if f.patterns.is_empty() {
            return Err(bad("frames.patterns", "needs at least one pattern".into()));
        }
        for p in &f.patterns {
            if p.is_empty() || p.contains('/') || p.contains('\\') {
                return Err(bad(
                    "frames.patterns",
                    format!("pattern {p:?} must be a non-empty file-name glob without '/'"),
                ));
            }
        }
        if f.settle_ms > 600_000 {
            return Err(bad("frames.settle_ms", format!("{} > 600000", f.settle_ms)));
        }
        if f.close_grace_ms > 60_000 {
            return Err(bad(
                "frames.close_grace_ms",
                format!("{} > 60000", f.close_grace_ms),
            ));
        }
        if !(10..=3_600_000).contains(&f.rescan_ms) {
            return Err(bad(
                "frames.rescan_ms",
                format!("{} is outside 10..=3600000", f.rescan_ms),
            ));
        }
        if f.max_file_bytes == 0 {
            return Err(bad("frames.max_file_bytes", "must be > 0".into()));
        }
        if f.max_vertices < 4 {
            return Err(bad("frames.max_vertices", "must be >= 4".into()));
        }
        let e = &self.eigen;
        if !(2..=2000).contains(&e.k) {
            return Err(bad("eigen.k", format!("{} is outside 2..=2000", e.k)));
        }
        if !(e.tol.is_finite() && e.tol > 0.0 && e.tol < 1.0) {
            return Err(bad("eigen.tol", format!("{} is not in (0, 1)", e.tol)));
        }
        if e.max_iters == 0 {
            return Err(bad("eigen.max_iters", "must be >= 1".into()));
        }
        let t = &self.tracks;
        if !(t.min_confidence.is_finite() && (0.0..=1.0).contains(&t.min_confidence)) {
            return Err(bad(
                "tracks.min_confidence",
                format!("{} is not in [0, 1]", t.min_confidence),
            ));
        }
        for (key, w) in [
            ("tracks.prev_weight", t.prev_weight),
            ("tracks.ref_weight", t.ref_weight),
            ("tracks.position_weight", t.position_weight),
            ("tracks.smooth_weight", t.smooth_weight),
            ("tracks.polish_radius", t.polish_radius),
        ] {
            if !(w.is_finite() && w >= 0.0) {
                return Err(bad(key, format!("{w} must be a finite number >= 0")));
            }
        }
        if !(t.position_ratio > 0.0 && t.position_ratio <= 1.0) {
            return Err(bad(
                "tracks.position_ratio",
                format!("{} is not in (0, 1]", t.position_ratio),
            ));
        }
        if !(0.0..=1.0).contains(&t.ref_min_share) {
            return Err(bad(
                "tracks.ref_min_share",
                format!("{} is not in [0, 1]", t.ref_min_share),
            ));
        }
        if !(t.smooth_gate.is_finite() && t.smooth_gate > 0.0) {
            return Err(bad(
                "tracks.smooth_gate",
                format!("{} must be a finite number > 0", t.smooth_gate),
            ));
        }
        if !(1..=64).contains(&t.smooth_neighbours) {
            return Err(bad(
                "tracks.smooth_neighbours",
                format!("{} is not in 1..=64", t.smooth_neighbours),
            ));
        }
        if !(t.carry_radius.is_finite() && (0.0..=1.0).contains(&t.carry_radius)) {
            return Err(bad(
                "tracks.carry_radius",
                format!("{} is not in [0, 1]", t.carry_radius),
            ));
        }
        if !(1..=4096).contains(&t.carry_points) {
            return Err(bad(
                "tracks.carry_points",
                format!("{} is not in 1..=4096", t.carry_points),
            ));
        }
        if !(t.predict_radius.is_finite() && t.predict_radius > 0.0 && t.predict_radius <= 1.0) {
            return Err(bad(
                "tracks.predict_radius",
                format!("{} is not in (0, 1]", t.predict_radius),
            ));
        }
        if t.carry_iterations > 100 {
            return Err(bad(
                "tracks.carry_iterations",
                format!("{} > 100", t.carry_iterations),
            ));
        }
        if t.max_gap > 1_000_000 {
            return Err(bad("tracks.max_gap", format!("{} > 1000000", t.max_gap)));
        }
        if let Some((key, message)) = match_param_error(&self.matching) {
            return Err(bad(&format!("match.{key}"), message));
        }
        if let Err((key, message)) = self.mesh.smooth.check() {
            return Err(bad(&format!("mesh.smooth.{key}"), message));
        }
        if let Err((key, message)) = self.mesh.simplify.check() {
            return Err(bad(&format!("mesh.simplify.{key}"), message));
        }
        if !(1..=64).contains(&self.pipeline.queue_depth) {
            return Err(bad(
                "pipeline.queue_depth",
                format!("{} is outside 1..=64", self.pipeline.queue_depth),
            ));
        }
        if !(1..=8).contains(&self.pipeline.loaders) {
            return Err(bad(
                "pipeline.loaders",
                format!("{} is outside 1..=8", self.pipeline.loaders),
            ));
        }
        Ok(())
    }

    /// A stable fingerprint of everything that changes the outputs (stored in the
    /// daemon state so that a restart with a different config is noticed).
    pub fn output_fingerprint(&self) -> String {
        // Frame discovery knobs do not change what a frame's outputs are.
        let relevant = (
            &self.eigen,
            &self.matching,
            &self.tracks,
            &self.export,
            &self.mesh,
        );
        let text = serde_json::to_string(&relevant).unwrap_or_default();
        // FNV-1a 64: tiny, dependency-free and stable across Rust versions.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in text.bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        format!("{h:016x}")
    }
}

/// The matcher checks its parameters when it prepares a shape; run that check once on
/// a tiny shape so that a bad `[match]` value is refused at start-up, not per frame.
/// (Only parameter errors count; anything else the tiny shape causes is ignored.)
fn match_param_error(p: &MatchParams) -> Option<(String, String)> {
    let mesh = crate::mesh::shapes::icosphere(0);
    let n = mesh.vertex_count();
    let spectrum = crate::spectrum::Spectrum {
        eigenvalues: vec![0.0, 1.0],
        eigenvectors: faer::Mat::from_fn(
            n,
            2,
            |i, j| if j == 0 { 1.0 } else { i as f64 / n as f64 },
        ),
        mass: vec![1.0 / n as f64; n],
    };
    match crate::hkt::prepare_shape(mesh, spectrum, p) {
        Err(MatchError::BadParam(key, message)) => Some((key.to_string(), message)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/hkt-track.toml")
    }

    /// The shipped file with the commented-out `# key = value` lines of the `[match]`
    /// sections made live (they document the matcher's defaults).
    fn shipped_with_match_uncommented() -> String {
        let text = std::fs::read_to_string(shipped()).unwrap();
        let mut in_match = false;
        let mut out = String::new();
        for line in text.lines() {
            if line.starts_with('[') {
                in_match = line.starts_with("[match");
            }
            let body = line.strip_prefix("# ").unwrap_or("");
            let is_kv = body.split_once(" = ").is_some_and(|(k, _)| {
                !k.is_empty() && k.chars().all(|c| c.is_ascii_lowercase() || c == '_')
            });
            if in_match && is_kv {
                out.push_str(body);
            } else {
                out.push_str(line);
            }
            out.push('\n');
        }
        out
    }

    #[test]
    fn shipped_file_documents_the_defaults() {
        let cfg = Config::load(&shipped()).expect("shipped config loads");
        assert_eq!(cfg, Config::default());
        // The [match] values shown in comments are the matcher's current defaults. When
        // this fails after the matcher changed its defaults, paste the block printed below
        // into config/hkt-track.toml (as comments, keeping the descriptions).
        let live = Config::from_toml_str(&shipped_with_match_uncommented(), "shipped, uncommented")
            .expect("uncommented [match] lines parse");
        assert_eq!(
            live.matching.params(),
            MatchParams::default(),
            "[match] in config/hkt-track.toml documents stale defaults; current ones:\n{}",
            toml::to_string(&MatchParams::default()).unwrap()
        );
    }

    #[test]
    fn accuracy_preset_loads_and_differs_only_in_the_spectrum() {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/accurate.toml");
        let cfg = Config::load(&path).expect("config/accurate.toml loads");
        assert_eq!(cfg.eigen.k, 150);
        assert_eq!(cfg.matching.params().features.dirichlet_pairs, 150);
        // with those two set back, everything else is the default
        let mut back = cfg.clone();
        back.eigen.k = Config::default().eigen.k;
        back.matching.0.features.dirichlet_pairs =
            Config::default().matching.features.dirichlet_pairs;
        assert_eq!(back, Config::default());
    }

    #[test]
    fn shipped_file_mentions_every_key() {
        // Every key of the default config, serialised, must appear in the shipped file
        // (live, or for [match] as a commented default), so it documents every knob.
        // Sub-tables (`[match.features]`) are checked the same way.
        fn check(text: &str, section: &str, table: &toml::value::Table) {
            assert!(
                text.contains(&format!("[{section}]")),
                "section [{section}] missing"
            );
            for (key, v) in table {
                if let Some(t) = v.as_table() {
                    check(text, &format!("{section}.{key}"), t);
                    continue;
                }
                let found = text
                    .lines()
                    .any(|l| l.trim_start().starts_with(&format!("{key} =")));
                assert!(
                    found,
                    "key {section}.{key} not documented in the shipped file"
                );
            }
        }
        let text = shipped_with_match_uncommented();
        let value = toml::Value::try_from(Config::default()).unwrap();
        for (section, table) in value.as_table().unwrap() {
            check(&text, section, table.as_table().unwrap());
        }
    }

    #[test]
    fn a_table_that_names_no_keys_keeps_every_default() {
        // A table present in a file takes its unnamed keys from its struct's `Default`;
        // that must be the section's default (`[mesh.smooth]` once took "off" from
        // there, so a table setting one key turned the smoothing off).
        fn tables(prefix: &str, t: &toml::value::Table, out: &mut Vec<String>) {
            for (key, v) in t {
                if let Some(sub) = v.as_table() {
                    let path = if prefix.is_empty() {
                        key.clone()
                    } else {
                        format!("{prefix}.{key}")
                    };
                    tables(&path, sub, out);
                    out.push(path);
                }
            }
        }
        let value = toml::Value::try_from(Config::default()).unwrap();
        let mut paths = Vec::new();
        tables("", value.as_table().unwrap(), &mut paths);
        assert!(paths.iter().any(|p| p == "mesh.smooth"), "{paths:?}");
        for path in paths {
            let cfg = Config::from_toml_str(&format!("[{path}]\n"), "x.toml")
                .unwrap_or_else(|e| panic!("[{path}]: {e}"));
            assert_eq!(
                cfg,
                Config::default(),
                "an empty [{path}] changed the defaults"
            );
        }
    }

    #[test]
    fn unknown_keys_are_rejected_naming_the_key() {
        for (text, key) in [
            ("[eigen]\nkk = 3\n", "kk"),
            ("[nope]\n", "nope"),
            ("[frames]\nsettle = 3\n", "settle"),
            ("[match]\nmethods = \"hkt\"\n", "methods"),
            ("[match.features]\ntimez = 3\n", "timez"),
            ("[mesh.smooth]\nsteps = 3\n", "steps"),
        ] {
            let err = Config::from_toml_str(text, "x.toml").unwrap_err();
            assert!(matches!(err, ConfigError::Parse { .. }), "{err}");
            assert!(err.to_string().contains(key), "{err} should name {key}");
        }
    }

    #[test]
    fn bad_values_are_rejected_naming_the_key() {
        for (text, key) in [
            ("[eigen]\nk = 1\n", "eigen.k"),
            ("[eigen]\ntol = -1.0\n", "eigen.tol"),
            ("[eigen]\nmax_iters = 0\n", "eigen.max_iters"),
            ("[frames]\npatterns = []\n", "frames.patterns"),
            ("[frames]\npatterns = [\"a/*.ply\"]\n", "frames.patterns"),
            ("[frames]\nrescan_ms = 1\n", "frames.rescan_ms"),
            ("[frames]\nmax_file_bytes = 0\n", "frames.max_file_bytes"),
            ("[tracks]\nmin_confidence = 1.5\n", "tracks.min_confidence"),
            ("[tracks]\nsmooth_weight = -1.0\n", "tracks.smooth_weight"),
            ("[tracks]\nsmooth_gate = 0.0\n", "tracks.smooth_gate"),
            ("[tracks]\npolish_radius = -3.0\n", "tracks.polish_radius"),
            ("[tracks]\npredict_radius = 0.0\n", "tracks.predict_radius"),
            ("[tracks]\ncarry_radius = 2.0\n", "tracks.carry_radius"),
            ("[tracks]\ncarry_points = 0\n", "tracks.carry_points"),
            (
                "[tracks]\nsmooth_neighbours = 0\n",
                "tracks.smooth_neighbours",
            ),
            ("[pipeline]\nqueue_depth = 0\n", "pipeline.queue_depth"),
            ("[match]\ntau_one = -1.0\n", "match.tau_one"),
            ("[match.views]\neigen_tol = 0.0\n", "match.views.eigen_tol"),
            ("[mesh.smooth]\nmu = -0.4\n", "mesh.smooth.mu"),
            ("[mesh.smooth]\nlambda = 1.5\n", "mesh.smooth.lambda"),
            (
                "[mesh.smooth]\nmin_roughness = -1.0\n",
                "mesh.smooth.min_roughness",
            ),
            (
                "[mesh.smooth]\niterations = 5000\n",
                "mesh.smooth.iterations",
            ),
        ] {
            let err = Config::from_toml_str(text, "x.toml").unwrap_err();
            match &err {
                ConfigError::Invalid { key: k, .. } => assert_eq!(k, key, "{err}"),
                other => panic!("expected Invalid for {key}, got {other}"),
            }
            assert!(err.to_string().contains(key));
        }
        // Wrong types are parse errors naming the key.
        let err = Config::from_toml_str("[eigen]\nk = \"many\"\n", "x.toml").unwrap_err();
        assert!(err.to_string().contains('k'), "{err}");
        let err = Config::from_toml_str("[eigen]\noperator = \"fancy\"\n", "x.toml").unwrap_err();
        assert!(err.to_string().contains("fancy"), "{err}");
    }

    #[test]
    fn sections_convert_to_stage_params() {
        let cfg = Config::from_toml_str(
            "[eigen]\nk = 12\ntol = 1e-6\n[match]\nmethod = \"hks-nn\"\none_level = true\n",
            "x",
        )
        .unwrap();
        let e = cfg.eigen.params();
        assert_eq!((e.k, e.tol), (12, 1e-6));
        assert_eq!(cfg.matching.method, crate::hkt::Method::HksNn);
        assert!(cfg.matching.one_level);
        assert_eq!(cfg.matching.candidates, MatchParams::default().candidates);
    }

    #[test]
    fn fingerprint_changes_with_output_relevant_knobs_only() {
        let a = Config::default();
        let mut b = a.clone();
        b.frames.settle_ms += 1;
        assert_eq!(a.output_fingerprint(), b.output_fingerprint());
        b.eigen.k += 1;
        assert_ne!(a.output_fingerprint(), b.output_fingerprint());
    }
}
