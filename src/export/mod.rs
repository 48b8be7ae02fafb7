//! Per-frame track files, CSV and summaries, written atomically through a [`Sink`].
//!
//! The tracker hands every finished frame to its sinks (ripgrep-style: the producer
//! does not know about file formats). The file sinks of `OUT` are:
//!
//! * [`JsonFrames`]: `OUT/frames/<stem>.tracks.json` ([`FrameRecord`]), written to a temp
//!   file, fsynced and renamed, so a reader never sees half a file and a replayed frame
//!   simply overwrites the same bytes;
//! * [`CsvTracks`]: `OUT/tracks.csv` (`track,frame,vertex,x,y,z,confidence`), appended per
//!   frame. Appends are made idempotent by the daemon: the committed length is kept in
//!   its state and [`CsvTracks::open`] truncates anything beyond it (rows of a frame
//!   that was interrupted before its commit);
//! * [`FailedFrames`]: `OUT/failed/<stem>.error.json` ([`FailedRecord`]);
//! * [`PlyFrames`] (optional): `OUT/ply/<stem>.ply`, the cleaned frame with per-vertex
//!   colours by track id (each vertex takes the colour of its nearest feature along the
//!   surface), to open in MeshLab;
//! * `OUT/summary.json` ([`Summary`]) at the end of a run, via [`write_atomic`].
//!
//! Vertex numbers in every record are indices into the frame's *file* (through
//! `Mesh::source_index`). The PLY sink writes the cleaned mesh, whose numbering is the
//! internal one; its `source_index` is written as a per-vertex property so that the
//! two can be related.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::mesh::Mesh;
use crate::tracks::Source;

/// Schema tag of [`FrameRecord`].
pub const FRAME_SCHEMA: &str = "hkt-track/frame-tracks/1";
/// Schema tag of [`FailedRecord`].
pub const FAILED_SCHEMA: &str = "hkt-track/frame-error/1";
/// Schema tag of [`Summary`].
pub const SUMMARY_SCHEMA: &str = "hkt-track/summary/1";
/// Header line of `tracks.csv`.
pub const CSV_HEADER: &str = "track,frame,vertex,x,y,z,confidence\n";

/// Why an output could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {source}")]
pub struct ExportError {
    /// The file.
    pub path: PathBuf,
    /// The cause.
    pub source: io::Error,
}

fn err(path: &Path) -> impl FnOnce(io::Error) -> ExportError + '_ {
    move |source| ExportError {
        path: path.to_path_buf(),
        source,
    }
}

/// One feature of a frame and its track.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeatureRecord {
    /// Track id.
    pub track: u64,
    /// Vertex index in the frame's file: where the track's point is on this frame. For a
    /// track with a point on the reference, that point located on this frame from the
    /// reference (see the README); otherwise the detected feature.
    pub vertex: u32,
    /// Position of that vertex.
    pub position: [f64; 3],
    /// The detected feature (vertex index in the frame's file) the track was given by its
    /// evidence; equals `vertex` unless the track's point was located elsewhere.
    #[serde(default)]
    pub feature_vertex: Option<u32>,
    /// Confidence of the track assignment in [0, 1] (0 for a newly started track).
    pub confidence: f64,
    /// Which evidence gave the track: "reference", "previous", "both" or "new".
    pub source: Source,
    /// The reference vertex (index in the reference's file) this feature matched, if any.
    pub ref_vertex: Option<u32>,
    /// The previous good frame's vertex (index in that frame's file) it matched, if any.
    pub prev_vertex: Option<u32>,
}

/// Eigensolve facts of a frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EigenRecord {
    /// The solve started from the previous frame's basis and converged.
    pub warm: bool,
    /// Iterations.
    pub iterations: usize,
    /// Max relative residual of the eigenpairs.
    pub max_rel_residual: f64,
}

/// Denoising facts of a frame ([`crate::mesh::smooth`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DenoiseRecord {
    /// The frame's roughness (median normal offset over the mean edge length).
    pub roughness: f64,
    /// Whether it was rough enough to be smoothed.
    pub smoothed: bool,
    /// How it was smoothed (absent in records written before this field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<crate::mesh::smooth::SmoothMethod>,
    /// The sensor fitted to the frame's noise, and the depth noise it measured (absent
    /// where none was looked for or the fit failed; a fit too poorly aligned to use has
    /// `steps` 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rays: Option<crate::mesh::smooth::RayFit>,
}

impl From<&crate::mesh::smooth::Denoised> for DenoiseRecord {
    fn from(d: &crate::mesh::smooth::Denoised) -> Self {
        Self {
            roughness: d.roughness,
            smoothed: d.positions.is_some(),
            method: d.method,
            rays: d.rays,
        }
    }
}

/// What loading and clean-up found in a frame's file ([`crate::mesh::clean::CleanReport`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CleanRecord {
    /// Connected components of the cleaned mesh.
    pub components: usize,
    /// Boundary loops (holes and the scan's outline).
    pub boundary_loops: usize,
    /// Non-manifold edges (kept as is).
    pub non_manifold_edges: usize,
    /// Non-manifold vertices (kept as is).
    pub non_manifold_vertices: usize,
    /// Faces dropped (degenerate, zero-area, duplicate, in small components).
    pub faces_dropped: usize,
    /// Vertices dropped (unreferenced, in small components); the outputs never name them.
    pub vertices_dropped: usize,
    /// Vertices removed by simplifying a dense frame (`[mesh.simplify]`); the outputs
    /// never name them either.
    #[serde(default)]
    pub vertices_simplified: usize,
}

impl CleanRecord {
    /// The record of a clean-up report.
    pub fn of(r: &crate::mesh::clean::CleanReport) -> Self {
        Self {
            components: r.components,
            boundary_loops: r.boundary_loops,
            non_manifold_edges: r.non_manifold_edges,
            non_manifold_vertices: r.non_manifold_vertices,
            faces_dropped: r.faces_dropped(),
            vertices_dropped: r.vertices_dropped(),
            vertices_simplified: 0,
        }
    }
}

/// Per-frame counts and quality figures.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameStatsRecord {
    /// Feature vertices.
    pub features: usize,
    /// Matches to the reference (used for tracking).
    pub matches_ref: usize,
    /// Matches to the reference found but not used: too few to trust
    /// (`tracks.ref_min_share`).
    #[serde(default)]
    pub matches_ref_dropped: usize,
    /// Matches to the previous good frame.
    pub matches_prev: usize,
    /// Features that continued an existing track.
    pub continued: usize,
    /// Tracks started in this frame.
    pub new_tracks: usize,
    /// Ended tracks resumed in this frame (their reference feature matched again).
    #[serde(default)]
    pub resumed_tracks: usize,
    /// Tracks that ended after this frame.
    pub ended_tracks: usize,
    /// Tracks alive after this frame.
    pub live_tracks: usize,
    /// Share of features where reference and previous frame proposed different tracks.
    pub disagreement_rate: f64,
    /// Eq. 8 mean error (in mean edge lengths) of the matches to the previous frame.
    pub quality_prev: Option<f64>,
    /// Eq. 8 mean error of the matches to the reference.
    pub quality_ref: Option<f64>,
    /// Why a match could not be computed (the frame is still good; that source is empty).
    pub match_errors: Vec<String>,
}

/// Per-stage wall-clock times of a frame in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Read + parse + clean-up + checks.
    pub load: f64,
    /// Operator assembly (and factorisation).
    pub operator: f64,
    /// Eigensolve.
    pub eigen: f64,
    /// HKS and feature extraction.
    pub features: f64,
    /// HKT matching against the previous good frame.
    pub match_prev: f64,
    /// HKT matching against the reference.
    pub match_ref: f64,
    /// Track update and quality figures.
    pub tracks: f64,
    /// Writing the PLY and CSV rows (the JSON file is written after this is measured).
    pub export: f64,
    /// Work on this frame: the sum of the stages above (what a frame costs).
    pub total: f64,
    /// Wall-clock time from the start of loading to the end of export, including waits
    /// in queues between stages (grows when frames arrive faster than they are done).
    pub latency: f64,
}

/// `OUT/frames/<stem>.tracks.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// [`FRAME_SCHEMA`].
    pub schema: String,
    /// The build that wrote it, [`crate::producer`] (empty in records from before it).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub producer: String,
    /// Frame index: position in processing order, counting failed frames too.
    pub frame: u64,
    /// Path of the frame file as given (DIR joined with the file name).
    pub source: String,
    /// Vertices in the file.
    pub vertex_count: usize,
    /// Vertices after clean-up (what the spectrum was computed on).
    pub mesh_vertex_count: usize,
    /// The reference's path.
    pub reference: String,
    /// The previous good frame's path (None for the first good frame).
    pub previous: Option<String>,
    /// Denoising facts (absent when smoothing is off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub denoise: Option<DenoiseRecord>,
    /// What clean-up found in the file (absent where the processor does not load
    /// meshes from files, and in records written before this field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clean: Option<CleanRecord>,
    /// Eigensolve facts.
    pub eigen: EigenRecord,
    /// Counts and quality.
    pub stats: FrameStatsRecord,
    /// One entry per feature vertex.
    pub features: Vec<FeatureRecord>,
    /// Per-stage times (differ between runs; everything else is deterministic).
    pub timings_ms: Timings,
}

/// `OUT/failed/<stem>.error.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailedRecord {
    /// [`FAILED_SCHEMA`].
    pub schema: String,
    /// Frame index.
    pub frame: u64,
    /// Path of the frame file.
    pub source: String,
    /// The stage that failed: "load", "check", "spectrum", "features".
    pub stage: String,
    /// Why, in words (names the file and what is wrong).
    pub reason: String,
}

/// One failed frame in the summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailedEntry {
    /// Frame index.
    pub frame: u64,
    /// Frame file.
    pub source: String,
    /// Why.
    pub reason: String,
}

/// Median / mean / max of one stage's time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageStats {
    /// Median ms.
    pub median: f64,
    /// Mean ms.
    pub mean: f64,
    /// 95th percentile ms.
    pub p95: f64,
    /// Max ms.
    pub max: f64,
}

/// `OUT/summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// [`SUMMARY_SCHEMA`].
    pub schema: String,
    /// The build that wrote it, [`crate::producer`] (empty in summaries from before it).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub producer: String,
    /// Frames processed (good + failed), over all restarts.
    pub frames: u64,
    /// Good frames.
    pub good_frames: u64,
    /// Failed frames, with reasons.
    pub failed: Vec<FailedEntry>,
    /// The reference's path.
    pub reference: Option<String>,
    /// Tracks ever started.
    pub tracks_created: u64,
    /// Tracks ended.
    pub tracks_ended: u64,
    /// Tracks alive at the end.
    pub tracks_live: u64,
    /// Most frames any track was seen in.
    pub longest_track: u64,
    /// Disagreement rate over the run.
    pub disagreement_rate: f64,
    /// Mean over good frames of the Eq. 8 error to the previous frame.
    pub mean_quality_prev: Option<f64>,
    /// Mean over good frames of the Eq. 8 error to the reference.
    pub mean_quality_ref: Option<f64>,
    /// Stage times of the frames processed by this process (not persisted over restarts).
    pub timings_ms: std::collections::BTreeMap<String, StageStats>,
    /// Good frames per second of wall-clock time in this process (pipelined throughput).
    pub throughput_fps: f64,
}

/// What a sink is given for a finished good frame.
#[derive(Clone, Copy, Debug)]
pub struct ExportFrame<'a> {
    /// The record (file numbering).
    pub record: &'a FrameRecord,
    /// The cleaned mesh (internal numbering).
    pub mesh: &'a Mesh,
    /// Internal vertex and track of each feature, in record order.
    pub features: &'a [(usize, u64)],
    /// File stem used to name outputs.
    pub stem: &'a str,
}

/// A consumer of tracker output.
pub trait Sink {
    /// A good frame.
    fn frame(&mut self, frame: &ExportFrame<'_>) -> Result<(), ExportError>;
    /// A failed frame.
    fn failed(&mut self, record: &FailedRecord, stem: &str) -> Result<(), ExportError>;
}

/// Write `bytes` to `path` atomically: temp file in the same folder, fsync, rename,
/// fsync the folder. Readers see the old file or the new one, never a mix.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let write = || -> io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)?;
        // The rename is durable only once the folder entry is on disk.
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    };
    write().map_err(|e| {
        let _ = fs::remove_file(&tmp);
        ExportError {
            path: path.to_path_buf(),
            source: e,
        }
    })
}

/// Remove the temporary files that [`write_atomic`] leaves behind when the process is
/// killed between writing and renaming (`.NAME.PID.tmp` in `dir`). Only names of that
/// form are touched; returns how many were removed.
pub fn remove_stale_temp_files(dir: &Path) -> usize {
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        let ours = name.starts_with('.')
            && name
                .strip_suffix(".tmp")
                .and_then(|rest| rest.rsplit_once('.'))
                .is_some_and(|(_, pid)| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()));
        if ours && e.file_type().is_ok_and(|t| t.is_file()) && fs::remove_file(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Serialise to pretty JSON and write atomically.
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<(), ExportError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| ExportError {
        path: path.to_path_buf(),
        source: io::Error::other(e),
    })?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// `OUT/frames/<stem>.tracks.json`.
#[derive(Debug)]
pub struct JsonFrames {
    dir: PathBuf,
}

impl JsonFrames {
    /// Sink writing into `out/frames`, creating it.
    pub fn new(out: &Path) -> Result<Self, ExportError> {
        let dir = out.join("frames");
        fs::create_dir_all(&dir).map_err(err(&dir))?;
        Ok(Self { dir })
    }

    /// Path of a frame's file.
    pub fn path(&self, stem: &str) -> PathBuf {
        self.dir.join(format!("{stem}.tracks.json"))
    }
}

impl Sink for JsonFrames {
    fn frame(&mut self, frame: &ExportFrame<'_>) -> Result<(), ExportError> {
        write_json_atomic(&self.path(frame.stem), frame.record)
    }
    fn failed(&mut self, _record: &FailedRecord, _stem: &str) -> Result<(), ExportError> {
        Ok(())
    }
}

/// `OUT/failed/<stem>.error.json`.
#[derive(Debug)]
pub struct FailedFrames {
    dir: PathBuf,
}

impl FailedFrames {
    /// Sink writing into `out/failed` (created on first use).
    pub fn new(out: &Path) -> Self {
        Self {
            dir: out.join("failed"),
        }
    }
}

impl Sink for FailedFrames {
    fn frame(&mut self, _frame: &ExportFrame<'_>) -> Result<(), ExportError> {
        Ok(())
    }
    fn failed(&mut self, record: &FailedRecord, stem: &str) -> Result<(), ExportError> {
        fs::create_dir_all(&self.dir).map_err(err(&self.dir))?;
        write_json_atomic(&self.dir.join(format!("{stem}.error.json")), record)
    }
}

/// `OUT/tracks.csv`, appended per frame; see the module docs for idempotence.
#[derive(Debug)]
pub struct CsvTracks {
    path: PathBuf,
    file: File,
    len: u64,
    buf: String,
}

impl CsvTracks {
    /// Open `out/tracks.csv` keeping exactly its first `committed_len` bytes (0: start
    /// over with a header). A file shorter than `committed_len` means the outputs and
    /// the state do not belong together: an error.
    pub fn open(out: &Path, committed_len: u64) -> Result<Self, ExportError> {
        let path = out.join("tracks.csv");
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&path)
            .map_err(err(&path))?;
        let actual = file.metadata().map_err(err(&path))?.len();
        if actual < committed_len {
            return Err(ExportError {
                path,
                source: io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!(
                        "file has {actual} bytes but the tracker state records {committed_len}: \
                         outputs and state do not match (remove OUT to start over)"
                    ),
                ),
            });
        }
        // Rows beyond the committed length belong to a frame whose commit never
        // happened; it will be processed again.
        file.set_len(committed_len).map_err(err(&path))?;
        let mut me = Self {
            path,
            file,
            len: committed_len,
            buf: String::new(),
        };
        if committed_len == 0 {
            me.append_raw(CSV_HEADER)?;
        }
        Ok(me)
    }

    /// Bytes written so far (to record in the state at commit).
    pub fn len(&self) -> u64 {
        self.len
    }

    /// True when nothing (not even the header) is written.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn append_raw(&mut self, text: &str) -> Result<(), ExportError> {
        use std::io::{Seek, SeekFrom};
        let path = self.path.clone();
        self.file
            .seek(SeekFrom::Start(self.len))
            .map_err(err(&path))?;
        self.file.write_all(text.as_bytes()).map_err(err(&path))?;
        self.file.sync_data().map_err(err(&path))?;
        self.len += text.len() as u64;
        Ok(())
    }
}

impl Sink for CsvTracks {
    fn frame(&mut self, frame: &ExportFrame<'_>) -> Result<(), ExportError> {
        use std::fmt::Write as _;
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        for f in &frame.record.features {
            let _ = writeln!(
                buf,
                "{},{},{},{},{},{},{}",
                f.track,
                frame.record.frame,
                f.vertex,
                f.position[0],
                f.position[1],
                f.position[2],
                f.confidence
            );
        }
        let r = self.append_raw(&buf);
        self.buf = buf;
        r
    }
    fn failed(&mut self, _record: &FailedRecord, _stem: &str) -> Result<(), ExportError> {
        Ok(())
    }
}

/// Colour of a track id: well-spread hues from the golden ratio, bright and saturated.
pub fn track_colour(track: u64) -> [u8; 3] {
    let h = (track as f64 * 0.618_033_988_749_895).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    let c = |v: f64| (55.0 + 200.0 * v).round() as u8;
    [c(r), c(g), c(b)]
}

/// Per-vertex colours: every vertex takes the colour of the feature nearest along mesh
/// edges (multi-source Dijkstra); vertices in components without features are grey.
pub fn colour_by_tracks(mesh: &Mesh, features: &[(usize, u64)]) -> Vec<[u8; 3]> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = mesh.vertex_count();
    let mut adj: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    for f in &mesh.faces {
        for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
            let d = crate::mesh::dist(mesh.positions[a as usize], mesh.positions[b as usize]);
            adj[a as usize].push((b, d));
            adj[b as usize].push((a, d));
        }
    }
    let mut dist = vec![f64::INFINITY; n];
    let mut owner = vec![u64::MAX; n];
    // Heap of (distance bits, vertex): distances are >= 0 so their bit patterns order.
    let mut heap = BinaryHeap::new();
    for &(v, t) in features {
        if v < n && dist[v] > 0.0 {
            dist[v] = 0.0;
            owner[v] = t;
            heap.push(Reverse((0u64, v as u32)));
        }
    }
    while let Some(Reverse((db, v))) = heap.pop() {
        let d = f64::from_bits(db);
        let v = v as usize;
        if d > dist[v] {
            continue;
        }
        for &(w, l) in &adj[v] {
            let nd = d + l;
            if nd < dist[w as usize] {
                dist[w as usize] = nd;
                owner[w as usize] = owner[v];
                heap.push(Reverse((nd.to_bits(), w)));
            }
        }
    }
    owner
        .iter()
        .map(|&t| {
            if t == u64::MAX {
                [128, 128, 128]
            } else {
                track_colour(t)
            }
        })
        .collect()
}

/// Write a mesh with per-vertex colours (and source indices) as ASCII PLY, atomically.
pub fn write_coloured_ply(
    path: &Path,
    mesh: &Mesh,
    colours: &[[u8; 3]],
) -> Result<(), ExportError> {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(64 * mesh.vertex_count() + 32 * mesh.face_count());
    let _ = write!(
        s,
        "ply\nformat ascii 1.0\ncomment hkt-track: colours by track id; source_index = vertex in the input file\n\
         element vertex {}\nproperty double x\nproperty double y\nproperty double z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uint source_index\n\
         element face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        mesh.vertex_count(),
        mesh.face_count()
    );
    for (i, p) in mesh.positions.iter().enumerate() {
        let c = colours.get(i).copied().unwrap_or([128, 128, 128]);
        let src = mesh.source_index.get(i).copied().unwrap_or(i as u32);
        let _ = writeln!(
            s,
            "{} {} {} {} {} {} {}",
            p[0], p[1], p[2], c[0], c[1], c[2], src
        );
    }
    for f in &mesh.faces {
        let _ = writeln!(s, "3 {} {} {}", f[0], f[1], f[2]);
    }
    write_atomic(path, s.as_bytes())
}

/// `OUT/ply/<stem>.ply` with colours by track.
#[derive(Debug)]
pub struct PlyFrames {
    dir: PathBuf,
}

impl PlyFrames {
    /// Sink writing into `out/ply`, creating it.
    pub fn new(out: &Path) -> Result<Self, ExportError> {
        let dir = out.join("ply");
        fs::create_dir_all(&dir).map_err(err(&dir))?;
        Ok(Self { dir })
    }
}

impl Sink for PlyFrames {
    fn frame(&mut self, frame: &ExportFrame<'_>) -> Result<(), ExportError> {
        let colours = colour_by_tracks(frame.mesh, frame.features);
        write_coloured_ply(
            &self.dir.join(format!("{}.ply", frame.stem)),
            frame.mesh,
            &colours,
        )
    }
    fn failed(&mut self, _record: &FailedRecord, _stem: &str) -> Result<(), ExportError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn stale_temp_files_of_a_killed_writer_are_removed_and_nothing_else() {
        let d = tempfile::tempdir().unwrap();
        for name in [
            ".frame_0002.tracks.json.10062.tmp", // ours: removed
            "frame_0002.tracks.json",            // committed output: kept
            ".notes.tmp",                        // no pid: not ours, kept
            "x.123.tmp",                         // not hidden: kept
        ] {
            fs::write(d.path().join(name), b"x").unwrap();
        }
        assert_eq!(remove_stale_temp_files(d.path()), 1);
        let mut left: Vec<String> = fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, [".notes.tmp", "frame_0002.tracks.json", "x.123.tmp"]);
        assert_eq!(remove_stale_temp_files(&d.path().join("missing")), 0);
    }

    fn record(frame: u64, n: usize) -> FrameRecord {
        FrameRecord {
            schema: FRAME_SCHEMA.into(),
            producer: crate::producer(),
            frame,
            source: format!("in/f{frame}.ply"),
            vertex_count: 10,
            mesh_vertex_count: 10,
            reference: "in/f0.ply".into(),
            previous: None,
            denoise: None,
            clean: None,
            eigen: EigenRecord::default(),
            stats: FrameStatsRecord::default(),
            features: (0..n)
                .map(|i| FeatureRecord {
                    track: i as u64,
                    vertex: i as u32,
                    position: [i as f64, 0.5, -1.0],
                    feature_vertex: None,
                    confidence: 0.25,
                    source: Source::Both,
                    ref_vertex: Some(i as u32),
                    prev_vertex: None,
                })
                .collect(),
            timings_ms: Timings::default(),
        }
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp_files() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
        // A folder that does not exist is an error naming the file.
        let e = write_atomic(&d.path().join("nope/b.json"), b"x").unwrap_err();
        assert!(e.to_string().contains("nope"));
    }

    #[test]
    fn csv_truncates_uncommitted_rows_on_reopen() {
        let d = tempfile::tempdir().unwrap();
        let mesh = shapes::icosphere(0);
        let feats = [(0usize, 0u64)];
        let r1 = record(1, 2);
        let r2 = record(2, 3);
        let mut csv = CsvTracks::open(d.path(), 0).unwrap();
        csv.frame(&ExportFrame {
            record: &r1,
            mesh: &mesh,
            features: &feats,
            stem: "f1",
        })
        .unwrap();
        let committed = csv.len();
        // Frame 2 appended but "killed" before its commit.
        csv.frame(&ExportFrame {
            record: &r2,
            mesh: &mesh,
            features: &feats,
            stem: "f2",
        })
        .unwrap();
        drop(csv);
        let mut csv = CsvTracks::open(d.path(), committed).unwrap();
        csv.frame(&ExportFrame {
            record: &r2,
            mesh: &mesh,
            features: &feats,
            stem: "f2",
        })
        .unwrap();
        let text = fs::read_to_string(d.path().join("tracks.csv")).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], CSV_HEADER.trim_end());
        assert_eq!(lines.len(), 1 + 2 + 3, "{text}");
        assert_eq!(lines[3], "0,2,0,0,0.5,-1,0.25");
        // A state claiming more than the file has is refused.
        assert!(CsvTracks::open(d.path(), 1 << 20).is_err());
    }

    #[test]
    fn frame_record_round_trips_and_names_files_by_stem() {
        let d = tempfile::tempdir().unwrap();
        let mut sink = JsonFrames::new(d.path()).unwrap();
        let mesh = shapes::icosphere(0);
        let r = record(4, 2);
        sink.frame(&ExportFrame {
            record: &r,
            mesh: &mesh,
            features: &[],
            stem: "frame_004",
        })
        .unwrap();
        let text = fs::read_to_string(d.path().join("frames/frame_004.tracks.json")).unwrap();
        let back: FrameRecord = serde_json::from_str(&text).unwrap();
        assert_eq!(back, r);
        assert!(text.contains("\"prev_vertex\": null"));
    }

    #[test]
    fn coloured_ply_colours_every_vertex_by_nearest_feature() {
        let mesh = shapes::grid(6, 1);
        // Features at both ends of the strip.
        let feats = [(0usize, 3u64), (6usize, 9u64)];
        let c = colour_by_tracks(&mesh, &feats);
        assert_eq!(c[1], track_colour(3));
        assert_eq!(c[5], track_colour(9));
        assert_ne!(track_colour(3), track_colour(9));
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.ply");
        write_coloured_ply(&p, &mesh, &c).unwrap();
        let text = fs::read_to_string(&p).unwrap();
        assert!(text.contains(&format!("element vertex {}", mesh.vertex_count())));
        assert_eq!(
            text.lines().count(),
            14 + mesh.vertex_count() + mesh.face_count()
        );
    }
}
