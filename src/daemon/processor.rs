//! The per-frame work behind the daemon, as a trait: the real HKT pipeline
//! ([`HktProcessor`]) and a cheap deterministic double ([`IndexProcessor`]) that lets
//! the plumbing (ordering, state, restart, export) be tested in milliseconds.

use std::io::{self, Read, Write};
use std::path::Path;
use std::time::Instant;

use crate::features::boundary::dirichlet_for_with;
use crate::hkt::{self, Match, MatchParams};
use crate::mesh::io::{load_with, LoadOptions};
use crate::mesh::Mesh;
use crate::operators;
use crate::spectrum::solver::solve_with_operators;
use crate::spectrum::split;
use crate::spectrum::{self, EigenParams, Spectrum, WarmStart};

/// Pipeline stage names used in error records.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Reading and parsing.
    Load,
    /// Size, area, finiteness checks.
    Check,
    /// Eigensolve.
    Spectrum,
    /// Features.
    Features,
    /// Matching.
    Match,
}

impl Stage {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Load => "load",
            Stage::Check => "check",
            Stage::Spectrum => "spectrum",
            Stage::Features => "features",
            Stage::Match => "match",
        }
    }
}

/// Why a frame could not be processed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}: {reason}", stage.name())]
pub struct FrameError {
    /// Where it failed.
    pub stage: Stage,
    /// Why (names the file where it is about the file).
    pub reason: String,
}

impl FrameError {
    /// Shorthand.
    pub fn new(stage: Stage, reason: impl Into<String>) -> Self {
        Self {
            stage,
            reason: reason.into(),
        }
    }
}

/// A loaded, cleaned frame.
#[derive(Clone, Debug)]
pub struct LoadedFrame {
    /// Cleaned mesh (source_index = file numbering).
    pub mesh: Mesh,
    /// Vertices in the file.
    pub file_vertices: usize,
    /// What clean-up found (components, non-manifold and dropped elements).
    pub clean: Option<crate::export::CleanRecord>,
}

/// What the analysis of one frame did.
#[derive(Clone, Debug, Default)]
pub struct AnalyseReport {
    /// Operator assembly and factorisation, ms.
    pub operator_ms: f64,
    /// Eigen iterations and checks, ms.
    pub eigen_ms: f64,
    /// Features, ms.
    pub features_ms: f64,
    /// Warm start used and converged.
    pub warm: bool,
    /// Iterations.
    pub iterations: usize,
    /// Max relative residual.
    pub max_rel_residual: f64,
    /// The file's positions, where the shape's mesh has denoised ones
    /// ([`HktProcessor::smooth`]); outputs report these.
    pub input_positions: Option<Vec<[f64; 3]>>,
    /// What denoising measured and did (`None` when smoothing is off).
    pub denoise: Option<crate::export::DenoiseRecord>,
}

/// The per-frame work. Implementations must be deterministic: the same inputs give the
/// same outputs, which is what makes a restarted run equal an uninterrupted one.
pub trait FrameProcessor: Send + Sync + 'static {
    /// Everything matching needs about one frame.
    type Shape: Send + Sync + 'static;
    /// Read and clean a frame file (limits are checked by the caller too).
    fn load(&self, path: &Path, max_vertices: usize) -> Result<LoadedFrame, FrameError>;
    /// Spectrum and features; `warm` is the previous good frame.
    fn analyse(
        &self,
        mesh: Mesh,
        warm: Option<&Self::Shape>,
    ) -> Result<(Self::Shape, AnalyseReport), FrameError>;
    /// The shape's mesh.
    fn mesh<'a>(&self, shape: &'a Self::Shape) -> &'a Mesh;
    /// The shape's feature vertices (internal indices).
    fn features<'a>(&self, shape: &'a Self::Shape) -> &'a [usize];
    /// Matches `a` = vertex of `current`, `b` = vertex of `other`.
    fn match_to(
        &self,
        current: &Self::Shape,
        other: &Self::Shape,
    ) -> Result<Vec<Match>, FrameError>;
    /// Where the points `queries` (vertices of `other`) lie on `current`, located from
    /// `landmarks` (matches `a` = vertex of `current`, `b` = vertex of `other`): one entry
    /// per query, a match `a` = located vertex of `current`, `b` = the query, or `None`.
    /// `near` is empty, or one prior per query: look only within this distance of this
    /// position of `current`. The default locates nothing (a processor without geometry).
    fn locate(
        &self,
        current: &Self::Shape,
        other: &Self::Shape,
        landmarks: &[Match],
        queries: &[usize],
        near: &[([f64; 3], f64)],
    ) -> Vec<Option<Match>> {
        let _ = (current, other, landmarks, near);
        vec![None; queries.len()]
    }
    /// Serialise a shape for the restart state.
    fn save(&self, shape: &Self::Shape, w: &mut dyn Write) -> io::Result<()>;
    /// Rebuild a shape saved by [`FrameProcessor::save`] (bit-identical behaviour).
    fn restore(&self, r: &mut dyn Read) -> Result<Self::Shape, FrameError>;
}

fn load_mesh(path: &Path, max_vertices: usize) -> Result<LoadedFrame, FrameError> {
    let opts = LoadOptions {
        max_vertices,
        // The frame's record and log line carry the counts; a warning per frame for the
        // few non-manifold corners every range scan has would bury the rest.
        report_log: crate::mesh::io::ReportLog::Stream,
        ..LoadOptions::default()
    };
    let loaded = load_with(path, &opts).map_err(|e| FrameError::new(Stage::Load, e.to_string()))?;
    Ok(LoadedFrame {
        mesh: loaded.mesh,
        file_vertices: loaded.file_vertices,
        clean: Some(crate::export::CleanRecord::of(&loaded.report)),
    })
}

/// Brings a dense frame down to `params.target_vertices` ([`crate::mesh::simplify`]);
/// the kept vertices keep their file numbers, so every output still names file
/// vertices. Counted in the frame's clean-up record and logged.
fn simplify_frame(
    frame: &mut LoadedFrame,
    params: &crate::mesh::simplify::SimplifyParams,
    path: &Path,
) {
    let before = frame.mesh.vertex_count();
    if !params.applies_to(before) {
        return;
    }
    let t = Instant::now();
    let out = crate::mesh::simplify::simplify(&frame.mesh, params);
    let after = out.mesh.vertex_count();
    tracing::info!(
        path = %path.display(),
        before,
        after,
        ms = t.elapsed().as_secs_f64() * 1e3,
        "simplified frame"
    );
    frame.mesh = out.mesh;
    if let Some(c) = frame.clean.as_mut() {
        c.vertices_simplified = before - after;
    }
}

/// Eigensolver tolerances (`EigenParams::tol`) from which from which the Dirichlet solve is
/// warm-started from the previous frame's Dirichlet spectrum (tighter: cold).
const WARM_DIRICHLET_MIN_TOL: f64 = 1e-5;

/// The real pipeline: eigensolve (warm-started), HKS features, HKT matching.
#[derive(Clone, Debug)]
pub struct HktProcessor {
    /// Denoising of the positions before the spectrum (`iterations = 0`: none).
    pub smooth: crate::mesh::smooth::SmoothParams,
    /// Simplification of dense frames when they are loaded (`target_vertices = 0`:
    /// none).
    pub simplify: crate::mesh::simplify::SimplifyParams,
    /// Whether the hint to simplify dense frames was logged (once a run).
    pub dense_hint_given: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// Eigensolver parameters.
    pub eigen: EigenParams,
    /// Warm-start from the previous frame.
    pub warm_start: bool,
    /// Matcher parameters.
    pub matching: MatchParams,
    /// Locating tracked points on a new frame ([`FrameProcessor::locate`]); `None`
    /// locates nothing (the tracker then follows detected features only).
    pub locating: Option<hkt::locate::LocateParams>,
}

impl HktProcessor {
    /// The processor a configuration asks for.
    pub fn from_config(cfg: &crate::config::Config) -> Self {
        let mut matching = cfg.matching.params();
        // A fixed spacing from frame to frame unless the configuration asks for a floor
        // (see `FeatureParams::min_features`).
        matching.features.min_features.get_or_insert(0);
        Self {
            smooth: cfg.mesh.smooth,
            simplify: cfg.mesh.simplify,
            dense_hint_given: Default::default(),
            eigen: cfg.eigen.params(),
            warm_start: cfg.eigen.warm_start,
            matching,
            locating: cfg.tracks.locate.then(hkt::locate::LocateParams::default),
        }
    }
}

/// Landmarks used to locate points on a frame (the strongest, by score).
const MAX_LANDMARKS: usize = 32;

impl FrameProcessor for HktProcessor {
    type Shape = hkt::Shape;

    fn load(&self, path: &Path, max_vertices: usize) -> Result<LoadedFrame, FrameError> {
        let mut frame = load_mesh(path, max_vertices)?;
        let n = frame.mesh.vertex_count();
        if self.simplify.target_vertices == 0
            && n > crate::mesh::simplify::DENSE_HINT_VERTICES
            && !self
                .dense_hint_given
                .swap(true, std::sync::atomic::Ordering::Relaxed)
        {
            tracing::warn!(
                path = %path.display(),
                vertices = n,
                "dense frame: the eigen stage of 88k-vertex captures took 13x as long as \
                 at 10k vertices (docs/measurements.md, \"Dense frames\"); \
                 [mesh.simplify] target_vertices = 20000 would track a subset of the \
                 frame's vertices, named as in the file (said once a run)"
            );
        }
        simplify_frame(&mut frame, &self.simplify, path);
        Ok(frame)
    }

    fn analyse(
        &self,
        mesh: Mesh,
        warm: Option<&hkt::Shape>,
    ) -> Result<(hkt::Shape, AnalyseReport), FrameError> {
        let (warm, warm_dirichlet) = if self.warm_start {
            (
                warm.map(|s| WarmStart {
                    mesh: &s.mesh,
                    spectrum: &s.spectrum,
                }),
                // The Dirichlet solve starts warm only where that pays: measured on the
                // daemon_bench captures (9.8k vertices, k = 100), from the previous
                // Dirichlet spectrum the first fill verifies the guard band at tol 1e-5 to 1e-3
                // (336 solves, 290 ms CPU against 400 solves, 340 ms cold) but not at 1e-6 (360
                // solves, 350 ms) or
                // 1e-8, where the restart makes it dearer than cold (440 solves, 450 ms).
                warm.filter(|_| self.eigen.tol >= WARM_DIRICHLET_MIN_TOL)
                    .and_then(|s| {
                        s.dirichlet.as_ref().map(|d| WarmStart {
                            mesh: &s.mesh,
                            spectrum: d,
                        })
                    }),
            )
        } else {
            (None, None)
        };
        // L and M once: the Dirichlet pencil is their restriction to the interior.
        let t_ops = Instant::now();
        if let Some(i) = mesh
            .positions
            .iter()
            .position(|p| p.iter().any(|c| !c.is_finite()))
        {
            return Err(FrameError::new(
                Stage::Spectrum,
                format!(
                    "vertex {i} (file index {}) has a non-finite coordinate",
                    mesh.source_index.get(i).copied().unwrap_or(i as u32)
                ),
            ));
        }
        // Denoised positions for everything from here on; the file's are kept for the
        // outputs.
        let mut mesh = mesh;
        let denoised = crate::mesh::smooth::denoise(&mesh, &self.smooth);
        let denoise = denoised
            .roughness
            .is_finite()
            .then(|| crate::export::DenoiseRecord::from(&denoised));
        let input_positions = denoised
            .positions
            .map(|p| std::mem::replace(&mut mesh.positions, p));
        let ops = operators::build(&mesh, self.eigen.operator, self.eigen.mass);
        let assembly_ms = t_ops.elapsed().as_secs_f64() * 1e3;
        // Open frames (every capture) also get their Dirichlet spectrum, which corrects
        // the heat kernels at the scan boundary (features::boundary). The two solves are
        // independent and each single-threaded, so they run side by side; each starts
        // from the previous frame's spectrum of its own kind.
        let t_solves = Instant::now();
        // A scoped thread, not rayon: the rayon pool stays free for the matching stage
        // of the previous frame, which runs at the same time in the pipeline.
        let (neumann, dirichlet) = std::thread::scope(|scope| {
            let features = &self.matching.features;
            let (mesh, ops) = (&mesh, &ops);
            // Two solves already fill the two cores: neither gets a partner thread for
            // its kernels (spectrum::split::without_partner says what that cost).
            let d = scope.spawn(move || {
                split::without_partner(|| {
                    match dirichlet_for_with(mesh, &self.eigen, features, Some(ops), warm_dirichlet)
                    {
                        Ok(x) => Ok(x),
                        // As for the Neumann solve below: a warm path that errs gets a cold
                        // try.
                        Err(_) if warm_dirichlet.is_some() => {
                            dirichlet_for_with(mesh, &self.eigen, features, Some(ops), None)
                        }
                        Err(e) => Err(e),
                    }
                })
            });
            let n = split::without_partner(|| {
                match solve_with_operators(mesh, ops, &self.eigen, warm) {
                    Ok(x) => Ok(x),
                    // The solver falls back to cold by itself; one more cold try costs little
                    // and covers a warm path that errs instead of falling back.
                    Err(_) if warm.is_some() => solve_with_operators(mesh, ops, &self.eigen, None),
                    Err(e) => Err(e),
                }
            });
            let d = d.join().unwrap_or_else(|_| {
                Err(spectrum::SpectrumError::NotConverged(
                    "the Dirichlet solve panicked".into(),
                ))
            });
            (n, d)
        });
        drop(ops);
        let solves_ms = t_solves.elapsed().as_secs_f64() * 1e3;
        let (spec, rep) = neumann.map_err(|e| FrameError::new(Stage::Spectrum, e.to_string()))?;
        let dirichlet =
            dirichlet.map_err(|e| FrameError::new(Stage::Spectrum, format!("Dirichlet: {e}")))?;
        let dir_spec = dirichlet.map(|d| d.0);
        // Reported as wall time: the shared assembly plus the (Neumann) factorisation, and
        // the rest of both solves side by side as the eigen stage.
        let operator_ms = assembly_ms + rep.factor_ms;
        let eigen_ms = (solves_ms - rep.factor_ms).max(rep.solve_ms);
        let t = Instant::now();
        let shape = hkt::prepare_shape_mixed(mesh, spec, dir_spec, &self.matching)
            .map_err(|e| FrameError::new(Stage::Features, e.to_string()))?;
        let features_ms = t.elapsed().as_secs_f64() * 1e3;
        Ok((
            shape,
            AnalyseReport {
                operator_ms,
                eigen_ms,
                features_ms,
                warm: rep.warm,
                iterations: rep.iterations,
                max_rel_residual: rep.max_rel_residual,
                input_positions,
                denoise,
            },
        ))
    }

    fn mesh<'a>(&self, shape: &'a hkt::Shape) -> &'a Mesh {
        &shape.mesh
    }

    fn features<'a>(&self, shape: &'a hkt::Shape) -> &'a [usize] {
        &shape.features
    }

    fn match_to(&self, current: &hkt::Shape, other: &hkt::Shape) -> Result<Vec<Match>, FrameError> {
        // Feature to feature: tracks live on the frames' features, so both ends of a
        // match must be features (the matcher's relocation ends matches at any vertex).
        hkt::match_features(current, other, &self.matching)
            .map(|m| m.matches)
            .map_err(|e| FrameError::new(Stage::Match, e.to_string()))
    }

    fn locate(
        &self,
        current: &hkt::Shape,
        other: &hkt::Shape,
        landmarks: &[Match],
        queries: &[usize],
        near: &[([f64; 3], f64)],
    ) -> Vec<Option<Match>> {
        let Some(p) = &self.locating else {
            return vec![None; queries.len()];
        };
        // The strongest landmarks only: the cost is linear in their number, and a few
        // dozen spread over the scan pin a point down as well as all of them.
        let mut best: Vec<&Match> = landmarks.iter().collect();
        best.sort_by(|x, y| {
            y.score
                .total_cmp(&x.score)
                .then((x.a, x.b).cmp(&(y.a, y.b)))
        });
        best.truncate(MAX_LANDMARKS);
        let pairs: Vec<(usize, usize)> = best.iter().map(|m| (m.b, m.a)).collect();
        if near.is_empty() {
            hkt::locate::locate(other, current, &pairs, queries, p)
        } else {
            hkt::locate::locate_near(other, current, &pairs, queries, near, p)
        }
        .into_iter()
        .zip(queries)
        .map(|(l, &q)| {
            l.map(|l| Match {
                a: l.vertex,
                b: q,
                score: l.score,
            })
        })
        .collect()
    }

    fn save(&self, shape: &hkt::Shape, w: &mut dyn Write) -> io::Result<()> {
        write_mesh(w, &shape.mesh)?;
        write_spectrum(w, &shape.spectrum)?;
        match &shape.dirichlet {
            Some(d) => {
                put_u64(w, 1)?;
                write_spectrum(w, d)
            }
            None => put_u64(w, 0),
        }
    }

    fn restore(&self, r: &mut dyn Read) -> Result<hkt::Shape, FrameError> {
        let bad = |e: io::Error| FrameError::new(Stage::Load, format!("saved shape: {e}"));
        let mesh = read_mesh(r).map_err(bad)?;
        let spec = read_spectrum(r).map_err(bad)?;
        let dirichlet = match get_u64(r).map_err(bad)? {
            0 => None,
            1 => Some(read_spectrum(r).map_err(bad)?),
            x => {
                return Err(bad(io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!("bad Dirichlet flag {x}"),
                )))
            }
        };
        hkt::prepare_shape_mixed(mesh, spec, dirichlet, &self.matching)
            .map_err(|e| FrameError::new(Stage::Features, e.to_string()))
    }
}

/// A cheap deterministic double for testing the daemon's plumbing: features are the
/// vertices whose *file* index is a multiple of `stride`, and two frames match where
/// their features have the same file index (score 1). Real loading; no spectrum.
/// Meant for tests of ordering, state, restart and export, never for real tracking.
#[derive(Clone, Debug)]
pub struct IndexProcessor {
    /// Feature stride over file indices.
    pub stride: u32,
    /// Artificial per-frame work in ms (to test pipelining and signals).
    pub delay_ms: u64,
}

/// Shape of [`IndexProcessor`].
#[derive(Clone, Debug)]
pub struct IndexShape {
    /// The mesh.
    pub mesh: Mesh,
    /// Features.
    pub features: Vec<usize>,
}

impl FrameProcessor for IndexProcessor {
    type Shape = IndexShape;

    fn load(&self, path: &Path, max_vertices: usize) -> Result<LoadedFrame, FrameError> {
        load_mesh(path, max_vertices)
    }

    fn analyse(
        &self,
        mesh: Mesh,
        _warm: Option<&IndexShape>,
    ) -> Result<(IndexShape, AnalyseReport), FrameError> {
        if self.delay_ms > 0 {
            std::thread::sleep(std::time::Duration::from_millis(self.delay_ms));
        }
        let features = (0..mesh.vertex_count())
            .filter(|&v| mesh.source_index[v].is_multiple_of(self.stride.max(1)))
            .collect();
        Ok((IndexShape { mesh, features }, AnalyseReport::default()))
    }

    fn mesh<'a>(&self, shape: &'a IndexShape) -> &'a Mesh {
        &shape.mesh
    }

    fn features<'a>(&self, shape: &'a IndexShape) -> &'a [usize] {
        &shape.features
    }

    fn match_to(&self, current: &IndexShape, other: &IndexShape) -> Result<Vec<Match>, FrameError> {
        let mut by_src = std::collections::BTreeMap::new();
        for &v in &other.features {
            by_src.insert(other.mesh.source_index[v], v);
        }
        Ok(current
            .features
            .iter()
            .filter_map(|&v| {
                by_src.get(&current.mesh.source_index[v]).map(|&b| Match {
                    a: v,
                    b,
                    score: 1.0,
                })
            })
            .collect())
    }

    fn save(&self, shape: &IndexShape, w: &mut dyn Write) -> io::Result<()> {
        write_mesh(w, &shape.mesh)
    }

    fn restore(&self, r: &mut dyn Read) -> Result<IndexShape, FrameError> {
        let mesh =
            read_mesh(r).map_err(|e| FrameError::new(Stage::Load, format!("saved shape: {e}")))?;
        Ok(self.analyse(mesh, None)?.0)
    }
}

// ---- binary save format: little-endian, length-prefixed arrays, magic per block ----

fn put_u64(w: &mut dyn Write, x: u64) -> io::Result<()> {
    w.write_all(&x.to_le_bytes())
}

fn get_u64(r: &mut dyn Read) -> io::Result<u64> {
    let mut b = [0u8; 8];
    r.read_exact(&mut b)?;
    Ok(u64::from_le_bytes(b))
}

fn put_f64s(w: &mut dyn Write, xs: impl Iterator<Item = f64>) -> io::Result<()> {
    // Buffer in chunks: one write per value would be slow on an unbuffered file.
    let mut buf = Vec::with_capacity(8 * 4096);
    for x in xs {
        buf.extend_from_slice(&x.to_le_bytes());
        if buf.len() >= 8 * 4096 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}

fn get_f64s(r: &mut dyn Read, n: usize) -> io::Result<Vec<f64>> {
    let mut bytes = vec![
        0u8;
        n.checked_mul(8)
            .ok_or_else(|| io::Error::other("size overflow"))?
    ];
    r.read_exact(&mut bytes)?;
    Ok(bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect())
}

fn get_len(r: &mut dyn Read, limit: u64) -> io::Result<usize> {
    let n = get_u64(r)?;
    if n > limit {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("length {n} > {limit}"),
        ));
    }
    Ok(n as usize)
}

const MESH_MAGIC: u64 = u64::from_le_bytes(*b"HKTMESH1");
const SPEC_MAGIC: u64 = u64::from_le_bytes(*b"HKTSPEC1");

/// Write a mesh in the state's binary format.
pub fn write_mesh(w: &mut dyn Write, m: &Mesh) -> io::Result<()> {
    put_u64(w, MESH_MAGIC)?;
    put_u64(w, m.positions.len() as u64)?;
    put_f64s(w, m.positions.iter().flat_map(|p| p.iter().copied()))?;
    put_u64(w, m.faces.len() as u64)?;
    let mut buf = Vec::with_capacity(12 * m.faces.len() + 4 * m.source_index.len());
    for f in &m.faces {
        for &i in f {
            buf.extend_from_slice(&i.to_le_bytes());
        }
    }
    for &s in &m.source_index {
        buf.extend_from_slice(&s.to_le_bytes());
    }
    w.write_all(&buf)
}

/// Read a mesh written by [`write_mesh`].
pub fn read_mesh(r: &mut dyn Read) -> io::Result<Mesh> {
    if get_u64(r)? != MESH_MAGIC {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            "not a saved mesh",
        ));
    }
    let n = get_len(r, 1 << 32)?;
    let xs = get_f64s(r, 3 * n)?;
    let positions = xs.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let nf = get_len(r, 1 << 32)?;
    let mut bytes = vec![0u8; 12 * nf + 4 * n];
    r.read_exact(&mut bytes)?;
    let u = |i: usize| u32::from_le_bytes(bytes[4 * i..4 * i + 4].try_into().expect("4 bytes"));
    let faces = (0..nf)
        .map(|f| [u(3 * f), u(3 * f + 1), u(3 * f + 2)])
        .collect();
    let source_index = (0..n).map(|v| u(3 * nf + v)).collect();
    Ok(Mesh {
        positions,
        faces,
        source_index,
    })
}

/// Write a spectrum in the state's binary format.
pub fn write_spectrum(w: &mut dyn Write, s: &Spectrum) -> io::Result<()> {
    put_u64(w, SPEC_MAGIC)?;
    let (n, k) = (s.eigenvectors.nrows(), s.eigenvectors.ncols());
    put_u64(w, n as u64)?;
    put_u64(w, k as u64)?;
    put_f64s(w, s.eigenvalues.iter().copied())?;
    put_f64s(w, s.mass.iter().copied())?;
    put_f64s(
        w,
        (0..k)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .map(|(i, j)| s.eigenvectors[(i, j)]),
    )
}

/// Read a spectrum written by [`write_spectrum`].
pub fn read_spectrum(r: &mut dyn Read) -> io::Result<Spectrum> {
    if get_u64(r)? != SPEC_MAGIC {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            "not a saved spectrum",
        ));
    }
    let n = get_len(r, 1 << 32)?;
    let k = get_len(r, 1 << 16)?;
    let eigenvalues = get_f64s(r, k)?;
    let mass = get_f64s(r, n)?;
    let v = get_f64s(r, n * k)?;
    let eigenvectors = faer::Mat::from_fn(n, k, |i, j| v[j * n + i]);
    Ok(Spectrum {
        eigenvalues,
        eigenvectors,
        mass,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn the_tracker_keeps_a_fixed_feature_spacing_unless_configured() {
        use crate::config::Config;
        let p = HktProcessor::from_config(&Config::default());
        assert_eq!(p.matching.features.min_features, Some(0));
        let text = "[match.features]\nmin_features = 50\n";
        let cfg = Config::from_toml_str(text, "test").unwrap();
        let p = HktProcessor::from_config(&cfg);
        assert_eq!(p.matching.features.min_features, Some(50));
    }

    #[test]
    fn mesh_and_spectrum_round_trip_bit_exactly() {
        let mut m = shapes::icosphere(1);
        m.source_index.iter_mut().for_each(|s| *s += 7);
        let spec = Spectrum {
            eigenvalues: vec![0.0, 1.5, 2.25],
            eigenvectors: faer::Mat::from_fn(m.vertex_count(), 3, |i, j| {
                (i * 3 + j) as f64 * 0.1 - 1.0
            }),
            mass: (0..m.vertex_count())
                .map(|i| 1.0 / (i + 1) as f64)
                .collect(),
        };
        let mut buf = Vec::new();
        write_mesh(&mut buf, &m).unwrap();
        write_spectrum(&mut buf, &spec).unwrap();
        let mut r: &[u8] = &buf;
        assert_eq!(read_mesh(&mut r).unwrap(), m);
        let back = read_spectrum(&mut r).unwrap();
        assert_eq!(back.eigenvalues, spec.eigenvalues);
        assert_eq!(back.mass, spec.mass);
        assert_eq!(back.eigenvectors, spec.eigenvectors);
        assert!(r.is_empty());
        // Truncated data is an error, not a panic.
        let mut short: &[u8] = &buf[..buf.len() / 2];
        assert!(read_mesh(&mut short)
            .and_then(|_| read_spectrum(&mut short))
            .is_err());
    }

    #[test]
    fn index_double_matches_by_file_index() {
        let p = IndexProcessor {
            stride: 3,
            delay_ms: 0,
        };
        let m = shapes::icosphere(1);
        let (a, _) = p.analyse(m.clone(), None).unwrap();
        let mut m2 = m.clone();
        // Drop vertex 0's numbering by shifting: source 0 -> absent.
        m2.source_index.iter_mut().for_each(|s| *s += 1);
        let (b, _) = p.analyse(m2, None).unwrap();
        let matches = p.match_to(&a, &b).unwrap();
        for x in &matches {
            assert_eq!(a.mesh.source_index[x.a], b.mesh.source_index[x.b]);
        }
        assert!(!matches.is_empty() && matches.len() < a.features.len());
    }
}
