//! The long-running shell around the library: watch a folder, run the per-frame pipeline.
//!
//! [`run`] processes the frames of a capture folder in natural order (`frame_2` before
//! `frame_10`), in one of two [`Mode`]s: `Batch` takes the frames present and returns;
//! `Watch` then keeps taking frames as they land until the [`StopToken`] is set
//! (SIGINT/SIGTERM in the CLI).
//!
//! ## Pipeline
//!
//! ```text
//! feeder --jobs--> loader --loaded--> analyser --analysed--> committer (this thread)
//! (scan, events,   (read, clean,      (spectrum warm-started    (match prev + ref, tracks,
//!  settle)          checks)            from the last good        Eq. 8, export, state
//!                                      frame, features)          commit, log)
//! ```
//!
//! Each arrow is a bounded crossbeam channel of `pipeline.queue_depth` items: loading
//! frame i+2 and solving frame i+1 overlap matching and exporting frame i, and a slow
//! stage stalls the one before it instead of piling frames up in memory. With
//! `pipeline.loaders = n > 1`, a dispatcher thread hands frame j to loader `j mod n`
//! (one waiting job each), each loader has a queue of `ceil(queue_depth / n)` loaded
//! frames, and the analyser takes their results in the same turn, so frames stay in
//! order.
//!
//! ## Reliability
//!
//! * After every frame the state is committed atomically (see [`state`]); a restart
//!   after `kill -9` at any moment resumes where the last commit left off and its
//!   outputs equal those of an uninterrupted run (timings aside).
//! * On stop, the frame being committed is finished, frames still in the queues are
//!   abandoned (they were not committed, so the next run takes them), `summary.json` is
//!   written and [`run`] returns `Ok`.
//! * A bad frame (unreadable, truncated, empty, NaN, zero area, over the size limits,
//!   failed eigensolve) goes to `OUT/failed/<stem>.error.json`, a WARN line is logged and
//!   the run goes on; the next good frame matches against the last good one.
//! * The input folder is only ever read.
//!
//! ## Known problems (file watching)
//!
//! File-system notification is an optimisation here, never the only source of truth:
//!
//! * inotify drops events when its queue overflows (many files at once) and has
//!   per-user watch limits; notify then asks for a rescan, and in any case the folder is
//!   rescanned every `frames.rescan_ms`.
//! * Network file systems (NFS, SMB) and some container mounts deliver no events for
//!   writes made on other machines: frames are then found by the periodic rescan and
//!   judged complete by the settle time (`frames.settle_ms` of unchanged size and mtime).
//!   A writer that pauses longer than the settle time in the middle of a file defeats
//!   this; such writers should write to a temporary name and rename.
//! * Editors and some capture tools save by writing `name.tmp`/`.name.swp` and renaming,
//!   or by truncating and rewriting in place (two close events). Temporary and hidden
//!   names are ignored; a close event only counts after `frames.close_grace_ms` without
//!   further change; a rename into the folder counts at once.
//! * A frame is processed once. If it is rewritten after it was processed, the new
//!   content is ignored (and a failed frame is not retried); remove `OUT` to reprocess.
//! * Outputs are named by file stem: `a.ply` and `a.obj` in one folder would write the
//!   same `OUT/frames/a.tracks.json`.
//! * Two trackers must not share one `OUT`.

pub mod frames;
mod placement;
pub mod processor;
pub mod state;

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crossbeam_channel::{bounded, Receiver, Sender};

use crate::config::Config;
use crate::export::{
    self, CsvTracks, EigenRecord, ExportError, ExportFrame, FailedEntry, FailedFrames,
    FailedRecord, FeatureRecord, FrameRecord, FrameStatsRecord, JsonFrames, PlyFrames, Sink,
    StageStats, Summary, Timings,
};
use crate::hkt::Match;
use crate::mesh::Mesh;
use crate::tracks::quality::{eq8_error, Geodesics};
use crate::tracks::{FrameInput, TrackState};

use frames::{natural_cmp, FrameFilter, SettleParams, Settler, Stamp};
use processor::{AnalyseReport, FrameError, FrameProcessor, LoadedFrame, Stage};
use state::{ShapeRef, State, StateError, StateStore, STATE_SCHEMA};

/// Batch or watch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Process the frames present, then return.
    Batch,
    /// Keep processing new frames until stopped.
    Watch,
}

/// What to run on.
#[derive(Clone, Debug)]
pub struct DaemonOptions {
    /// The capture folder (read only).
    pub input: PathBuf,
    /// The output folder.
    pub out: PathBuf,
    /// Configuration (already validated).
    pub config: Config,
    /// An explicit reference mesh; otherwise the first good frame.
    pub reference: Option<PathBuf>,
    /// Batch or watch.
    pub mode: Mode,
    /// Print one line per frame and the summary on stdout.
    pub print: bool,
}

/// Shared stop flag (set from a signal handler).
#[derive(Clone, Debug, Default)]
pub struct StopToken(Arc<AtomicBool>);

impl StopToken {
    /// Not stopped.
    pub fn new() -> Self {
        Self::default()
    }
    /// Ask the daemon to stop.
    pub fn stop(&self) {
        self.0.store(true, Ordering::SeqCst);
    }
    /// Has a stop been asked for?
    pub fn is_stopped(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

/// Why the daemon could not start or had to give up.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    /// The input folder is unusable.
    #[error("input folder {path}: {message}")]
    Input {
        /// The folder.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// `--out` is the input folder.
    #[error("output folder {path}: the output folder must not be the input folder (DIR is never written)")]
    OutIsInput {
        /// The folder.
        path: PathBuf,
    },
    /// The state of `OUT` cannot be used.
    #[error(transparent)]
    State(#[from] StateError),
    /// An output could not be written (disk full, permissions): not a frame's fault.
    #[error(transparent)]
    Export(#[from] ExportError),
    /// The reference mesh is unusable.
    #[error("reference {path}: {error}")]
    Reference {
        /// The file.
        path: PathBuf,
        /// Why.
        error: FrameError,
    },
    /// A pipeline thread stopped with a panic (a bug): the frames after the last
    /// committed one were not processed; a restart takes them.
    #[error(
        "pipeline thread {thread} failed ({message}); frames after the last committed one \
         were not processed, a restart takes them"
    )]
    Stage {
        /// The thread's name.
        thread: String,
        /// Its panic message.
        message: String,
    },
    /// A saved shape could not be restored.
    #[error("restoring {what} from the tracker state: {error}")]
    Restore {
        /// Which shape.
        what: &'static str,
        /// Why.
        error: FrameError,
    },
}

impl DaemonError {
    /// Whether restarting cannot help until someone acts: the output folder was started
    /// by another configuration or build ([`StateError::Refused`]), or it is the input
    /// folder. The binary exits with status 78 (EX_CONFIG) for these, so that a service
    /// manager does not restart it in a loop (the systemd units say
    /// `RestartPreventExitStatus=78`).
    pub fn is_permanent(&self) -> bool {
        matches!(
            self,
            DaemonError::State(StateError::Refused { .. }) | DaemonError::OutIsInput { .. }
        )
    }
}

/// One unit of work travelling down the pipeline.
#[derive(Debug)]
struct Job {
    index: u64,
    name: String,
    path: PathBuf,
    started: Instant,
}

struct Loaded {
    job: Job,
    result: Result<LoadedFrame, FrameError>,
    load_ms: f64,
}

struct Analysed<S> {
    job: Job,
    load_ms: f64,
    file_vertices: usize,
    clean: Option<export::CleanRecord>,
    result: Result<(Arc<S>, AnalyseReport), FrameError>,
}

/// File stem used for output names.
pub fn stem_of(name: &str) -> String {
    match name.rfind('.') {
        Some(i) if i > 0 => name[..i].to_string(),
        _ => name.to_string(),
    }
}

/// Checks a loaded mesh must pass before analysis.
pub fn check_mesh(mesh: &Mesh, path: &Path, max_vertices: usize) -> Result<(), FrameError> {
    let p = path.display();
    if mesh.vertex_count() == 0 || mesh.face_count() == 0 {
        return Err(FrameError::new(
            Stage::Check,
            format!(
                "{p}: empty mesh ({} vertices, {} faces)",
                mesh.vertex_count(),
                mesh.face_count()
            ),
        ));
    }
    if mesh.vertex_count() > max_vertices {
        return Err(FrameError::new(
            Stage::Check,
            format!(
                "{p}: {} vertices exceed frames.max_vertices = {max_vertices}",
                mesh.vertex_count()
            ),
        ));
    }
    if let Some(v) = mesh
        .positions
        .iter()
        .position(|q| q.iter().any(|c| !c.is_finite()))
    {
        return Err(FrameError::new(
            Stage::Check,
            format!(
                "{p}: vertex {} has a non-finite coordinate",
                mesh.source_index[v]
            ),
        ));
    }
    let area = mesh.total_area();
    if !(area > 0.0 && area.is_finite()) {
        return Err(FrameError::new(
            Stage::Check,
            format!("{p}: total surface area is {area} (degenerate mesh)"),
        ));
    }
    Ok(())
}

fn load_job<P: FrameProcessor>(
    proc: &P,
    cfg: &Config,
    path: &Path,
) -> Result<LoadedFrame, FrameError> {
    let size = std::fs::metadata(path)
        .map_err(|e| FrameError::new(Stage::Load, format!("{}: {e}", path.display())))?
        .len();
    if size > cfg.frames.max_file_bytes {
        return Err(FrameError::new(
            Stage::Check,
            format!(
                "{}: {size} bytes exceed frames.max_file_bytes = {}",
                path.display(),
                cfg.frames.max_file_bytes
            ),
        ));
    }
    let frame = proc.load(path, cfg.frames.max_vertices)?;
    check_mesh(&frame.mesh, path, cfg.frames.max_vertices)?;
    Ok(frame)
}

/// List the frame names in `dir` (natural order).
pub fn list_frames(dir: &Path, filter: &FrameFilter) -> std::io::Result<Vec<String>> {
    let mut names: Vec<String> = std::fs::read_dir(dir)?
        .flatten()
        .filter(|e| {
            e.file_type()
                .map(|t| t.is_file() || t.is_symlink())
                .unwrap_or(false)
        })
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|n| filter.accepts(n))
        .collect();
    names.sort_by(|a, b| natural_cmp(a, b));
    Ok(names)
}

/// Send, giving up when stopped or when the receiver is gone. True when sent.
fn send_or_stop<T>(tx: &Sender<T>, mut item: T, stop: &StopToken) -> bool {
    loop {
        match tx.send_timeout(item, Duration::from_millis(50)) {
            Ok(()) => return true,
            Err(crossbeam_channel::SendTimeoutError::Timeout(back)) => {
                if stop.is_stopped() {
                    return false;
                }
                item = back;
            }
            Err(crossbeam_channel::SendTimeoutError::Disconnected(_)) => return false,
        }
    }
}

struct Feeder {
    dir: PathBuf,
    filter: FrameFilter,
    done: HashSet<String>,
    next_index: u64,
    tx: Sender<Job>,
    stop: StopToken,
}

impl Feeder {
    fn send(&mut self, name: String) -> bool {
        if !self.done.insert(name.clone()) {
            return true;
        }
        let job = Job {
            index: self.next_index,
            path: self.dir.join(&name),
            name,
            started: Instant::now(),
        };
        self.next_index += 1;
        send_or_stop(&self.tx, job, &self.stop)
    }

    fn batch(mut self) {
        match list_frames(&self.dir, &self.filter) {
            Ok(names) => {
                for n in names {
                    if self.stop.is_stopped() || !self.send(n) {
                        return;
                    }
                }
            }
            Err(e) => {
                tracing::error!(dir = %self.dir.display(), "cannot list the input folder: {e}")
            }
        }
    }

    fn watch(mut self, cfg: &Config) {
        use notify::event::{AccessKind, AccessMode, EventKind, ModifyKind, RenameMode};
        use notify::Watcher;
        let (etx, erx) = crossbeam_channel::unbounded::<notify::Result<notify::Event>>();
        let watcher = notify::recommended_watcher(move |ev| {
            let _ = etx.send(ev);
        })
        .and_then(|mut w| {
            w.watch(&self.dir, notify::RecursiveMode::NonRecursive)
                .map(|_| w)
        });
        let _watcher = match watcher {
            Ok(w) => Some(w),
            Err(e) => {
                tracing::warn!(dir = %self.dir.display(), "file events unavailable ({e}); relying on rescans every {} ms", cfg.frames.rescan_ms);
                None
            }
        };
        let mut settler = Settler::new(SettleParams {
            settle: Duration::from_millis(cfg.frames.settle_ms),
            close_grace: Duration::from_millis(cfg.frames.close_grace_ms),
        });
        let rescan_every = Duration::from_millis(cfg.frames.rescan_ms);
        let poll_every = Duration::from_millis((cfg.frames.settle_ms / 4).clamp(10, 250));
        let mut last_rescan: Option<Instant> = None;
        let mut last_poll = Instant::now();
        let mut first = true;
        while !self.stop.is_stopped() {
            let now = Instant::now();
            if last_rescan.is_none_or(|t| now - t >= rescan_every) {
                self.rescan(&mut settler, first);
                first = false;
                last_rescan = Some(now);
            }
            // Events: wait a little for the next one, then drain what has arrived.
            let mut rescan_now = false;
            if let Ok(ev) = erx.recv_timeout(Duration::from_millis(25)) {
                for ev in std::iter::once(ev).chain(erx.try_iter()) {
                    let ev = match ev {
                        Ok(ev) => ev,
                        Err(e) => {
                            tracing::warn!("file event error ({e}); rescanning");
                            rescan_now = true;
                            continue;
                        }
                    };
                    if ev.need_rescan() {
                        rescan_now = true;
                    }
                    let now = Instant::now();
                    let to_index = match ev.kind {
                        EventKind::Modify(ModifyKind::Name(RenameMode::Both)) => 1,
                        _ => 0,
                    };
                    for (i, path) in ev.paths.iter().enumerate() {
                        let Some(name) = self.candidate(path) else {
                            continue;
                        };
                        let stamp = Stamp::of(path);
                        match (ev.kind, stamp) {
                            (EventKind::Remove(_), _) | (_, None) => settler.forget(&name),
                            (EventKind::Modify(ModifyKind::Name(RenameMode::From)), _) => {
                                settler.forget(&name)
                            }
                            (EventKind::Modify(ModifyKind::Name(RenameMode::Both)), Some(_))
                                if i != to_index =>
                            {
                                settler.forget(&name)
                            }
                            (EventKind::Modify(ModifyKind::Name(_)), Some(s)) => {
                                settler.renamed(&name, s, now)
                            }
                            (EventKind::Access(AccessKind::Close(AccessMode::Write)), Some(s)) => {
                                settler.closed(&name, s, now)
                            }
                            (EventKind::Access(_), _) => {}
                            (_, Some(s)) => settler.observe(&name, s, now),
                        }
                    }
                }
            }
            if rescan_now {
                self.rescan(&mut settler, false);
                last_rescan = Some(Instant::now());
            }
            let now = Instant::now();
            if now - last_poll >= poll_every {
                last_poll = now;
                let names: Vec<String> = settler_names(&settler);
                for name in names {
                    match Stamp::of(&self.dir.join(&name)) {
                        Some(s) => settler.observe(&name, s, now),
                        None => settler.forget(&name),
                    }
                }
            }
            for name in settler.take_ready(Instant::now()) {
                if !self.send(name) {
                    return;
                }
            }
        }
    }

    /// The file name of `path` when it is a frame in our folder not yet taken.
    fn candidate(&self, path: &Path) -> Option<String> {
        if path.parent()? != self.dir {
            return None;
        }
        let name = path.file_name()?.to_str()?.to_string();
        (self.filter.accepts(&name) && !self.done.contains(&name)).then_some(name)
    }

    fn rescan(&self, settler: &mut Settler, startup: bool) {
        let names = match list_frames(&self.dir, &self.filter) {
            Ok(n) => n,
            Err(e) => {
                tracing::warn!(dir = %self.dir.display(), "rescan failed: {e}");
                return;
            }
        };
        let now = Instant::now();
        for name in names {
            if self.done.contains(&name) {
                continue;
            }
            let Some(stamp) = Stamp::of(&self.dir.join(&name)) else {
                continue;
            };
            if startup {
                settler.observe_old(&name, stamp, now);
            } else {
                settler.observe(&name, stamp, now);
            }
        }
    }
}

fn settler_names(s: &Settler) -> Vec<String> {
    s.names()
}

/// Per-stage timing samples of this process (bounded: the newest 10 000 frames).
#[derive(Default)]
struct TimingLog {
    rows: std::collections::VecDeque<Timings>,
}

impl TimingLog {
    const CAP: usize = 10_000;
    fn push(&mut self, t: Timings) {
        if self.rows.len() == Self::CAP {
            self.rows.pop_front();
        }
        self.rows.push_back(t);
    }
    fn stats(&self) -> BTreeMap<String, StageStats> {
        let mut out = BTreeMap::new();
        type Field = (&'static str, fn(&Timings) -> f64);
        let fields: [Field; 10] = [
            ("load", |t| t.load),
            ("operator", |t| t.operator),
            ("eigen", |t| t.eigen),
            ("features", |t| t.features),
            ("match_prev", |t| t.match_prev),
            ("match_ref", |t| t.match_ref),
            ("tracks", |t| t.tracks),
            ("export", |t| t.export),
            ("total", |t| t.total),
            ("latency", |t| t.latency),
        ];
        if self.rows.is_empty() {
            return out;
        }
        for (name, get) in fields {
            let mut v: Vec<f64> = self.rows.iter().map(get).collect();
            v.sort_by(f64::total_cmp);
            let n = v.len();
            out.insert(
                name.to_string(),
                StageStats {
                    median: if n % 2 == 1 {
                        v[n / 2]
                    } else {
                        0.5 * (v[n / 2 - 1] + v[n / 2])
                    },
                    mean: v.iter().sum::<f64>() / n as f64,
                    p95: v[((n as f64 * 0.95).ceil() as usize).clamp(1, n) - 1],
                    max: v[n - 1],
                },
            );
        }
        out
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn restore_shape<P: FrameProcessor>(
    proc: &P,
    store: &StateStore,
    r: &ShapeRef,
    what: &'static str,
) -> Result<Arc<P::Shape>, DaemonError> {
    let bytes = store.read_blob(&r.blob)?;
    let mut rd: &[u8] = &bytes;
    proc.restore(&mut rd)
        .map(Arc::new)
        .map_err(|error| DaemonError::Restore { what, error })
}

fn save_shape<P: FrameProcessor>(proc: &P, shape: &P::Shape) -> Result<Vec<u8>, std::io::Error> {
    let mut buf = Vec::new();
    proc.save(shape, &mut buf)?;
    Ok(buf)
}

/// Run the tracker until the frames are done (batch) or a stop is asked (watch).
pub fn run<P: FrameProcessor>(
    opts: &DaemonOptions,
    proc: Arc<P>,
    stop: StopToken,
) -> Result<Summary, DaemonError> {
    let cfg = &opts.config;
    let input = opts.input.canonicalize().map_err(|e| DaemonError::Input {
        path: opts.input.clone(),
        message: e.to_string(),
    })?;
    if !input.is_dir() {
        return Err(DaemonError::Input {
            path: opts.input.clone(),
            message: "not a folder".into(),
        });
    }
    std::fs::create_dir_all(&opts.out).map_err(|e| DaemonError::Input {
        path: opts.out.clone(),
        message: format!("cannot create the output folder: {e}"),
    })?;
    let out = opts.out.canonicalize().map_err(|e| DaemonError::Input {
        path: opts.out.clone(),
        message: e.to_string(),
    })?;
    if out == input {
        return Err(DaemonError::OutIsInput {
            path: opts.out.clone(),
        });
    }
    let run_start = Instant::now();

    // A kill -9 between writing and renaming leaves `.NAME.PID.tmp` files: they were never
    // committed, so remove them before anything else looks at the output folder.
    let stale: usize = ["frames", "failed", "ply", "state", "."]
        .iter()
        .map(|sub| crate::export::remove_stale_temp_files(&out.join(sub)))
        .sum();
    if stale > 0 {
        tracing::info!(
            files = stale,
            "removed temporary files of an interrupted run"
        );
    }

    let (mut store, saved, processed) = StateStore::open(&out)?;
    let fingerprint = cfg.output_fingerprint();
    let mut st = match saved {
        Some(s) => {
            s.check_resumable(&fingerprint, &out.join("state/state.json"))?;
            tracing::info!(
                frames = s.next_frame,
                good = s.good_frames,
                "resuming from the saved tracker state"
            );
            s
        }
        None => State {
            schema: STATE_SCHEMA.into(),
            config_fingerprint: fingerprint,
            output_revision: crate::OUTPUT_REVISION,
            producer: crate::producer(),
            next_frame: 0,
            good_frames: 0,
            csv_len: 0,
            processed_len: 0,
            tracks: TrackState::new(cfg.tracks.params()),
            reference: None,
            previous: None,
            failed: Vec::new(),
            quality_prev: (0.0, 0),
            quality_ref: (0.0, 0),
        },
    };

    let mut csv = CsvTracks::open(&out, st.csv_len)?;
    let mut json = JsonFrames::new(&out)?;
    let mut failed_sink = FailedFrames::new(&out);
    let mut ply = if cfg.export.ply {
        Some(PlyFrames::new(&out)?)
    } else {
        None
    };

    // Shapes carried over a restart.
    let mut reference: Option<Arc<P::Shape>> = match &st.reference {
        Some(r) => Some(restore_shape(&*proc, &store, r, "the reference")?),
        None => None,
    };
    let mut previous: Option<Arc<P::Shape>> = match &st.previous {
        Some(r) => Some(restore_shape(&*proc, &store, r, "the previous frame")?),
        None => None,
    };
    if let (Some(path), None) = (&opts.reference, &reference) {
        let t = Instant::now();
        let loaded = load_job(&*proc, cfg, path).map_err(|error| DaemonError::Reference {
            path: path.clone(),
            error,
        })?;
        let (shape, _) =
            proc.analyse(loaded.mesh, None)
                .map_err(|error| DaemonError::Reference {
                    path: path.clone(),
                    error,
                })?;
        let bytes = save_shape(&*proc, &shape).map_err(|e| ExportError {
            path: store.blob_path("reference.bin"),
            source: e,
        })?;
        store.write_blob("reference.bin", &bytes)?;
        st.reference = Some(ShapeRef {
            blob: "reference.bin".into(),
            source: path.display().to_string(),
        });
        reference = Some(Arc::new(shape));
        tracing::info!(reference = %path.display(), ms = ms(t), "reference analysed");
    } else if let (Some(path), Some(r)) = (&opts.reference, &st.reference) {
        if Path::new(&r.source) != path.as_path() {
            tracing::warn!(
                given = %path.display(),
                saved = %r.source,
                "--reference differs from the one this output folder was started with; keeping the saved one"
            );
        }
    }

    let depth = cfg.pipeline.queue_depth;
    let (job_tx, job_rx) = bounded::<Job>(depth);
    let (ana_tx, ana_rx) = bounded::<Analysed<P::Shape>>(depth);

    let feeder = Feeder {
        dir: input.clone(),
        filter: FrameFilter::new(&cfg.frames.patterns),
        done: processed,
        next_index: st.next_frame,
        tx: job_tx,
        stop: stop.clone(),
    };
    let mode = opts.mode;
    let cfg_feed = cfg.clone();
    let feeder_h = std::thread::Builder::new()
        .name("hkt-feeder".into())
        .spawn(move || match mode {
            Mode::Batch => feeder.batch(),
            Mode::Watch => feeder.watch(&cfg_feed),
        })
        .expect("spawn feeder thread");

    let (loader_hs, loaded) = start_loaders(&proc, cfg, &stop, job_rx);

    let (p_ana, stop_ana, warm0) = (proc.clone(), stop.clone(), previous.clone());
    let analyser_h = std::thread::Builder::new()
        .name("hkt-analyser".into())
        .spawn(move || analyser(&*p_ana, loaded, ana_tx, warm0, &stop_ana))
        .expect("spawn analyser thread");

    // ---- committer ----
    let mut timings = TimingLog::default();
    let mut prev_geo: Option<Geodesics> = previous.as_ref().map(|p| Geodesics::new(proc.mesh(p)));
    let mut ref_geo: Option<Geodesics> = reference.as_ref().map(|r| Geodesics::new(proc.mesh(r)));
    let mut outcome: Result<(), DaemonError> = Ok(());
    let mut good_this_run = 0u64;
    for item in ana_rx.iter() {
        if stop.is_stopped() {
            break; // abandon: not committed, the next run takes it
        }
        let Analysed {
            job,
            load_ms,
            file_vertices,
            clean,
            result,
        } = item;
        let stem = stem_of(&job.name);
        let source = job.path.display().to_string();
        let step = match result {
            Err(error) => commit_failed(
                &mut st,
                &mut store,
                &mut failed_sink,
                &job,
                &stem,
                &source,
                &error,
                opts.print,
            ),
            Ok((shape, report)) => {
                good_this_run += 1;
                let r = commit_good(
                    &*proc,
                    GoodFrame {
                        job: &job,
                        stem: &stem,
                        source: &source,
                        load_ms,
                        file_vertices,
                        clean: clean.as_ref(),
                        report: &report,
                    },
                    &shape,
                    &mut Ctx {
                        st: &mut st,
                        store: &mut store,
                        csv: &mut csv,
                        json: &mut json,
                        ply: ply.as_mut(),
                        reference: &mut reference,
                        previous: &previous,
                        prev_geo: &mut prev_geo,
                        ref_geo: &mut ref_geo,
                        timings: &mut timings,
                        print: opts.print,
                    },
                );
                if r.is_ok() {
                    previous = Some(shape);
                }
                r
            }
        };
        if let Err(e) = step {
            outcome = Err(e);
            stop.stop();
            break;
        }
    }
    drop(ana_rx);
    // The queue ends early only when a stage died; in watch mode the feeder would then
    // wait for frames forever, so tell it to stop (after a normal end it has already).
    stop.stop();
    // A stage that panicked ended its queue early: the frames behind it were not
    // processed, which must not look like a finished run.
    let stages = std::iter::once(feeder_h)
        .chain(loader_hs)
        .chain(std::iter::once(analyser_h));
    for h in stages {
        let thread = h.thread().name().unwrap_or("unnamed").to_string();
        if let Err(panic) = h.join() {
            let message = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            if outcome.is_ok() {
                outcome = Err(DaemonError::Stage { thread, message });
            }
        }
    }
    outcome?;

    let wall = run_start.elapsed().as_secs_f64();
    let summary = Summary {
        schema: export::SUMMARY_SCHEMA.into(),
        producer: crate::producer(),
        frames: st.next_frame,
        good_frames: st.good_frames,
        failed: st.failed.clone(),
        reference: st.reference.as_ref().map(|r| r.source.clone()),
        tracks_created: st.tracks.totals.created,
        tracks_ended: st.tracks.totals.ended,
        tracks_live: st.tracks.live() as u64,
        longest_track: st.tracks.totals.longest,
        disagreement_rate: if st.tracks.totals.both_proposed > 0 {
            st.tracks.totals.disagreements as f64 / st.tracks.totals.both_proposed as f64
        } else {
            0.0
        },
        mean_quality_prev: (st.quality_prev.1 > 0)
            .then(|| st.quality_prev.0 / st.quality_prev.1 as f64),
        mean_quality_ref: (st.quality_ref.1 > 0)
            .then(|| st.quality_ref.0 / st.quality_ref.1 as f64),
        timings_ms: timings.stats(),
        throughput_fps: if wall > 0.0 {
            good_this_run as f64 / wall
        } else {
            0.0
        },
    };
    export::write_json_atomic(&out.join("summary.json"), &summary)?;
    if opts.print {
        print_summary(&summary);
    }
    tracing::info!(
        frames = summary.frames,
        good = summary.good_frames,
        failed = summary.failed.len(),
        tracks = summary.tracks_created,
        live = summary.tracks_live,
        disagreement_rate = summary.disagreement_rate,
        throughput_fps = summary.throughput_fps,
        "run finished"
    );
    Ok(summary)
}

fn print_summary(s: &Summary) {
    let med = |k: &str| s.timings_ms.get(k).map_or(f64::NAN, |x| x.median);
    println!(
        "summary: {} frames ({} good, {} failed), {} tracks ({} live, longest {} frames), \
         disagreement {:.1}%, Eq.8 prev {} ref {}, median total {:.0} ms (load {:.0}, operator {:.0}, \
         eigen {:.0}, features {:.0}, match prev {:.0}, match ref {:.0}, export {:.0}), {:.2} frames/s",
        s.frames,
        s.good_frames,
        s.failed.len(),
        s.tracks_created,
        s.tracks_live,
        s.longest_track,
        100.0 * s.disagreement_rate,
        fmt_opt(s.mean_quality_prev),
        fmt_opt(s.mean_quality_ref),
        med("total"),
        med("load"),
        med("operator"),
        med("eigen"),
        med("features"),
        med("match_prev"),
        med("match_ref"),
        med("export"),
        s.throughput_fps
    );
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{v:.2}"))
}

fn loader<P: FrameProcessor>(
    proc: &P,
    cfg: &Config,
    rx: Receiver<Job>,
    tx: Sender<Loaded>,
    stop: &StopToken,
) {
    for mut job in rx.iter() {
        if stop.is_stopped() {
            return;
        }
        job.started = Instant::now();
        let t = Instant::now();
        let result = load_job(proc, cfg, &job.path);
        let item = Loaded {
            job,
            result,
            load_ms: ms(t),
        };
        if !send_or_stop(&tx, item, stop) {
            return;
        }
    }
}

/// Loaded frames in frame order, from one loader or several ([`start_loaders`]): job j
/// went to loader `j mod n`, so taking one result from each loader in turn restores
/// the order without a reordering buffer, and each loader's queue bounds its memory.
struct InOrder {
    queues: Vec<Receiver<Loaded>>,
    turn: usize,
}

impl Iterator for InOrder {
    type Item = Loaded;

    fn next(&mut self) -> Option<Loaded> {
        let item = self.queues[self.turn].recv().ok()?;
        self.turn = (self.turn + 1) % self.queues.len();
        Some(item)
    }
}

type LoaderThreads = Vec<std::thread::JoinHandle<()>>;

/// The loading stage: one thread reading `jobs` (`pipeline.loaders = 1`), or a
/// dispatcher handing job j to loader `j mod n`; each loader has its own queue of
/// `ceil(queue_depth / n)` loaded frames (all of `queue_depth` for one loader).
fn start_loaders<P: FrameProcessor>(
    proc: &Arc<P>,
    cfg: &Config,
    stop: &StopToken,
    jobs: Receiver<Job>,
) -> (LoaderThreads, InOrder) {
    let n = cfg.pipeline.loaders.max(1);
    let depth = cfg.pipeline.queue_depth.div_ceil(n).max(1);
    let spawn = |name: String, rx: Receiver<Job>| {
        let (tx, queue) = bounded::<Loaded>(depth);
        let (p, c, st) = (proc.clone(), cfg.clone(), stop.clone());
        let h = std::thread::Builder::new()
            .name(name)
            .spawn(move || loader(&*p, &c, rx, tx, &st))
            .expect("spawn loader thread");
        (h, queue)
    };
    if n == 1 {
        let (h, queue) = spawn("hkt-loader".into(), jobs);
        let order = InOrder {
            queues: vec![queue],
            turn: 0,
        };
        return (vec![h], order);
    }
    let mut handles = Vec::with_capacity(n + 1);
    let (mut job_txs, mut queues) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for i in 0..n {
        let (jtx, jrx) = bounded::<Job>(1);
        let (h, queue) = spawn(format!("hkt-loader-{i}"), jrx);
        handles.push(h);
        job_txs.push(jtx);
        queues.push(queue);
    }
    let st = stop.clone();
    handles.push(
        std::thread::Builder::new()
            .name("hkt-dispatch".into())
            .spawn(move || {
                for (j, job) in jobs.iter().enumerate() {
                    if st.is_stopped() || !send_or_stop(&job_txs[j % n], job, &st) {
                        return;
                    }
                }
            })
            .expect("spawn dispatch thread"),
    );
    (handles, InOrder { queues, turn: 0 })
}

fn analyser<P: FrameProcessor>(
    proc: &P,
    rx: InOrder,
    tx: Sender<Analysed<P::Shape>>,
    mut warm: Option<Arc<P::Shape>>,
    stop: &StopToken,
) {
    for Loaded {
        job,
        result,
        load_ms,
    } in rx
    {
        if stop.is_stopped() {
            return;
        }
        let (file_vertices, clean, result) = match result {
            Err(e) => (0, None, Err(e)),
            Ok(frame) => {
                let fv = frame.file_vertices;
                let clean = frame.clean;
                let r = proc
                    .analyse(frame.mesh, warm.as_deref())
                    .map(|(s, rep)| (Arc::new(s), rep));
                if let Ok((s, _)) = &r {
                    warm = Some(s.clone());
                }
                (fv, clean, r)
            }
        };
        let item = Analysed {
            job,
            load_ms,
            file_vertices,
            clean,
            result,
        };
        if !send_or_stop(&tx, item, stop) {
            return;
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn commit_failed(
    st: &mut State,
    store: &mut StateStore,
    sink: &mut FailedFrames,
    job: &Job,
    stem: &str,
    source: &str,
    error: &FrameError,
    print: bool,
) -> Result<(), DaemonError> {
    let record = FailedRecord {
        schema: export::FAILED_SCHEMA.into(),
        frame: job.index,
        source: source.to_string(),
        stage: error.stage.name().into(),
        reason: error.reason.clone(),
    };
    sink.failed(&record, stem)?;
    tracing::warn!(frame = job.index, file = %job.name, stage = error.stage.name(), reason = %error.reason, "frame failed; going on");
    st.failed.push(FailedEntry {
        frame: job.index,
        source: source.to_string(),
        reason: format!("{error}"),
    });
    st.next_frame = job.index + 1;
    store.commit(st, &job.name)?;
    if print {
        println!("frame {:>5} {}: FAILED ({error})", job.index, job.name);
    }
    Ok(())
}

struct GoodFrame<'a> {
    job: &'a Job,
    stem: &'a str,
    source: &'a str,
    load_ms: f64,
    file_vertices: usize,
    clean: Option<&'a export::CleanRecord>,
    report: &'a AnalyseReport,
}

struct Ctx<'a, S> {
    st: &'a mut State,
    store: &'a mut StateStore,
    csv: &'a mut CsvTracks,
    json: &'a mut JsonFrames,
    ply: Option<&'a mut PlyFrames>,
    reference: &'a mut Option<Arc<S>>,
    previous: &'a Option<Arc<S>>,
    prev_geo: &'a mut Option<Geodesics>,
    ref_geo: &'a mut Option<Geodesics>,
    timings: &'a mut TimingLog,
    print: bool,
}

fn commit_good<P: FrameProcessor>(
    proc: &P,
    g: GoodFrame<'_>,
    shape: &Arc<P::Shape>,
    c: &mut Ctx<'_, P::Shape>,
) -> Result<(), DaemonError> {
    let job = g.job;
    let mesh = proc.mesh(shape);
    // The file's positions for the outputs (the shape's may be denoised).
    let file_mesh = g.report.input_positions.as_ref().map(|p| Mesh {
        positions: p.clone(),
        faces: mesh.faces.clone(),
        source_index: mesh.source_index.clone(),
    });
    let file_mesh = file_mesh.as_ref().unwrap_or(mesh);
    let file_positions = &file_mesh.positions;
    let feats = proc.features(shape);
    let is_reference = c.reference.is_none();
    let mut match_errors = Vec::new();

    // Matching: previous good frame, then reference.
    let t = Instant::now();
    let prev_matches: Vec<Match> = match c.previous {
        Some(p) => proc.match_to(shape, p).unwrap_or_else(|e| {
            tracing::warn!(frame = job.index, "match to previous frame failed: {e}");
            match_errors.push(format!("previous: {e}"));
            Vec::new()
        }),
        None => Vec::new(),
    };
    let match_prev_ms = ms(t);
    let t = Instant::now();
    let prev_is_ref = match (c.previous, &*c.reference) {
        (Some(p), Some(r)) => Arc::ptr_eq(p, r),
        _ => false,
    };
    let ref_matches: Vec<Match> = match (&*c.reference, is_reference) {
        // The frame after the reference frame: the same pair, the same (deterministic)
        // answer, so match once. (After a restart the two are separate copies and are
        // matched twice, with the same result.)
        (Some(_), false) if prev_is_ref && match_errors.is_empty() => prev_matches.clone(),
        (Some(r), false) => proc.match_to(shape, r).unwrap_or_else(|e| {
            tracing::warn!(frame = job.index, "match to reference failed: {e}");
            match_errors.push(format!("reference: {e}"));
            Vec::new()
        }),
        _ => Vec::new(),
    };
    // A reference match set this small (far from the reference pose) is about half wrong
    // (TrackParams::ref_min_share): this frame tracks by the previous frame alone.
    let ref_features = c.reference.as_ref().map_or(0, |r| proc.features(r).len());
    let usable =
        c.st.tracks
            .params
            .reference_usable(ref_matches.len(), feats.len(), ref_features);
    let ref_matches_dropped = if usable { 0 } else { ref_matches.len() };
    let ref_matches = if usable { ref_matches } else { Vec::new() };
    let match_ref_ms = ms(t);

    // Tracks and quality.
    let t = Instant::now();
    if is_reference {
        let bytes = save_shape(proc, shape).map_err(|e| ExportError {
            path: c.store.blob_path("reference.bin"),
            source: e,
        })?;
        c.store.write_blob("reference.bin", &bytes)?;
        c.st.reference = Some(ShapeRef {
            blob: "reference.bin".into(),
            source: g.source.to_string(),
        });
        *c.reference = Some(shape.clone());
        *c.ref_geo = Some(Geodesics::new(mesh));
    }
    // Feature positions let the tracker carry a feature that neither match covers by
    // where its track was last seen.
    let positions: Vec<[f64; 3]> = feats.iter().map(|&v| mesh.positions[v]).collect();
    // The surface carry from the previous good frame to this one (kd-trees of both,
    // this frame's normals), built once for the prior and the smoothing.
    let carry = match c.previous.as_ref() {
        Some(p) if !is_reference && !prev_matches.is_empty() => placement::local_align(
            proc.mesh(p),
            mesh,
            &c.st.tracks.params,
            mesh.total_area().sqrt(),
        ),
        _ => None,
    };
    let (ref_located, predicted) = match (c.previous, &*c.reference, is_reference) {
        (Some(p), Some(r), false) => placement::locate_previous_tracks(
            proc,
            shape,
            p,
            r,
            &c.st.tracks,
            &ref_matches,
            &prev_matches,
            carry.as_ref(),
        ),
        _ => Default::default(),
    };
    let input = if is_reference {
        FrameInput::reference(job.index, feats)
    } else {
        FrameInput {
            frame: job.index,
            features: feats,
            ref_matches: &ref_matches,
            prev_matches: &prev_matches,
            is_reference: false,
            positions: &[],
            predicted: &[],
        }
    }
    .with_positions(&positions)
    .with_predictions(&predicted);
    let out = c.st.tracks.update(&input);
    let mut geo = Geodesics::new(mesh);
    let pairs = |ms: &[Match]| -> Vec<(usize, usize)> { ms.iter().map(|m| (m.a, m.b)).collect() };
    let quality_prev = c
        .prev_geo
        .as_mut()
        .and_then(|pg| eq8_error(&mut geo, pg, &pairs(&prev_matches)))
        .map(|q| q.mean);
    let quality_ref = if is_reference {
        None
    } else {
        c.ref_geo
            .as_mut()
            .and_then(|rg| eq8_error(&mut geo, rg, &pairs(&ref_matches)))
            .map(|q| q.mean)
    };
    let mut point_of: Vec<usize> = match (&*c.reference, is_reference) {
        (Some(r), false) => placement::place_tracks(
            proc,
            shape,
            r,
            &mut c.st.tracks,
            &out,
            &ref_located,
            &ref_matches,
        ),
        _ => out.assignments.iter().map(|a| a.vertex).collect(),
    };
    // Live tracks no feature continued, at their located point. Every point `locate`
    // returns is reported: it already has half of the landmarks agreeing
    // (`LocateParams::min_fraction`). A second gate of 60 % (before 2026-12-24) left
    // tracks out for a frame; another track nearby then covered their surface point, an
    // identity switch, and the track was back the frame after. Without it, over four
    // simulated dances x two seeds: switches -0.93 per 100 object-frames (SE 0.17, fewer
    // in 8 of 8), mean accuracy +0.03 points (SE 0.27).
    let mut located: Vec<(u64, usize, f64)> = Vec::new();
    if c.st.tracks.params.report_located {
        let seen: std::collections::BTreeSet<u64> =
            out.assignments.iter().map(|a| a.track).collect();
        for (&t, &(v, score)) in &ref_located {
            if !seen.contains(&t) && c.st.tracks.note_located(job.index, t, mesh.positions[v]) {
                located.push((t, v, score));
            }
        }
    }
    placement::polish_and_smooth(
        mesh,
        c.reference
            .as_ref()
            .filter(|_| !is_reference)
            .map(|r| proc.mesh(r)),
        c.previous.as_ref().map(|p| proc.mesh(p)),
        carry.as_ref(),
        if is_reference { &[] } else { &prev_matches },
        &mut c.st.tracks,
        &out,
        &mut point_of,
        &mut located,
    );
    let tracks_ms = ms(t);

    // Records in file numbering.
    let ref_mesh = c.reference.as_ref().map(|r| proc.mesh(r));
    let prev_mesh = c.previous.as_ref().map(|p| proc.mesh(p));
    let features: Vec<FeatureRecord> = out
        .assignments
        .iter()
        .zip(&point_of)
        .map(|(a, &pv)| FeatureRecord {
            track: a.track,
            vertex: mesh.source_index[pv],
            position: file_positions[pv],
            feature_vertex: Some(mesh.source_index[a.vertex]),
            confidence: a.confidence,
            source: a.source,
            ref_vertex: a
                .ref_vertex
                .and_then(|v| ref_mesh.and_then(|m| m.source_index.get(v).copied())),
            prev_vertex: a
                .prev_vertex
                .and_then(|v| prev_mesh.and_then(|m| m.source_index.get(v).copied())),
        })
        .collect();
    // Then the located tracks (above).
    let mut features = features;
    features.extend(located.iter().map(|&(t, v, score)| FeatureRecord {
        track: t,
        vertex: mesh.source_index[v],
        position: file_positions[v],
        feature_vertex: None,
        confidence: score,
        source: crate::tracks::Source::Located,
        ref_vertex: None,
        prev_vertex: None,
    }));
    let s = out.stats;
    let mut record = FrameRecord {
        schema: export::FRAME_SCHEMA.into(),
        producer: crate::producer(),
        frame: job.index,
        source: g.source.to_string(),
        vertex_count: g.file_vertices,
        mesh_vertex_count: mesh.vertex_count(),
        reference: c
            .st
            .reference
            .as_ref()
            .map(|r| r.source.clone())
            .unwrap_or_default(),
        previous: c.st.previous.as_ref().map(|p| p.source.clone()),
        clean: g.clean.cloned(),
        denoise: g.report.denoise.clone(),
        eigen: EigenRecord {
            warm: g.report.warm,
            iterations: g.report.iterations,
            max_rel_residual: g.report.max_rel_residual,
        },
        stats: FrameStatsRecord {
            features: feats.len(),
            matches_ref: ref_matches.len(),
            matches_ref_dropped: ref_matches_dropped,
            matches_prev: prev_matches.len(),
            continued: s.continued,
            new_tracks: s.new_tracks,
            resumed_tracks: s.resumed_tracks,
            ended_tracks: s.ended_tracks,
            live_tracks: s.live_tracks,
            disagreement_rate: s.disagreement_rate,
            quality_prev,
            quality_ref,
            match_errors,
        },
        features,
        timings_ms: Timings {
            load: g.load_ms,
            operator: g.report.operator_ms,
            eigen: g.report.eigen_ms,
            features: g.report.features_ms,
            match_prev: match_prev_ms,
            match_ref: match_ref_ms,
            tracks: tracks_ms,
            export: 0.0,
            total: 0.0,
            latency: 0.0,
        },
    };

    // Export: PLY and CSV rows, then the JSON file (which carries the export time).
    let t = Instant::now();
    let feat_tracks: Vec<(usize, u64)> = out
        .assignments
        .iter()
        .map(|a| (a.vertex, a.track))
        .collect();
    {
        let ef = ExportFrame {
            record: &record,
            mesh: file_mesh,
            features: &feat_tracks,
            stem: g.stem,
        };
        if let Some(p) = c.ply.as_deref_mut() {
            p.frame(&ef)?;
        }
        c.csv.frame(&ef)?;
    }
    record.timings_ms.export = ms(t);
    let t = &mut record.timings_ms;
    t.total = t.load
        + t.operator
        + t.eigen
        + t.features
        + t.match_prev
        + t.match_ref
        + t.tracks
        + t.export;
    t.latency = job.started.elapsed().as_secs_f64() * 1e3;
    c.json.frame(&ExportFrame {
        record: &record,
        mesh: file_mesh,
        features: &feat_tracks,
        stem: g.stem,
    })?;

    // Commit: blob of this frame, then the state. (Timed for the log only: the frame
    // file is already written.)
    let t_commit = Instant::now();
    let blob = format!("prev-{}.bin", job.index);
    let bytes = save_shape(proc, shape).map_err(|e| ExportError {
        path: c.store.blob_path(&blob),
        source: e,
    })?;
    c.store.write_blob(&blob, &bytes)?;
    c.st.previous = Some(ShapeRef {
        blob,
        source: g.source.to_string(),
    });
    c.st.next_frame = job.index + 1;
    c.st.good_frames += 1;
    c.st.csv_len = c.csv.len();
    if let Some(q) = quality_prev {
        c.st.quality_prev.0 += q;
        c.st.quality_prev.1 += 1;
    }
    if let Some(q) = quality_ref {
        c.st.quality_ref.0 += q;
        c.st.quality_ref.1 += 1;
    }
    c.store.commit(c.st, &job.name)?;
    let commit_ms = ms(t_commit);
    *c.prev_geo = Some(geo);
    let tm = record.timings_ms;
    c.timings.push(tm);

    tracing::info!(
        frame = job.index,
        file = %job.name,
        vertices = mesh.vertex_count(),
        components = g.clean.map_or(0, |c| c.components),
        non_manifold_vertices = g.clean.map_or(0, |c| c.non_manifold_vertices),
        faces_dropped = g.clean.map_or(0, |c| c.faces_dropped),
        features = feats.len(),
        matches_ref = ref_matches.len(),
        matches_ref_dropped = ref_matches_dropped,
        matches_prev = prev_matches.len(),
        live_tracks = s.live_tracks,
        new_tracks = s.new_tracks,
        resumed_tracks = s.resumed_tracks,
        ended_tracks = s.ended_tracks,
        disagreement_rate = s.disagreement_rate,
        quality_prev = quality_prev.unwrap_or(f64::NAN),
        quality_ref = quality_ref.unwrap_or(f64::NAN),
        eigen_warm = g.report.warm,
        eigen_iterations = g.report.iterations,
        roughness = g.report.denoise.as_ref().map_or(f64::NAN, |d| d.roughness),
        smoothed = g.report.input_positions.is_some(),
        load_ms = tm.load,
        operator_ms = tm.operator,
        eigen_ms = tm.eigen,
        features_ms = tm.features,
        match_prev_ms = tm.match_prev,
        match_ref_ms = tm.match_ref,
        tracks_ms = tm.tracks,
        export_ms = tm.export,
        total_ms = tm.total,
        commit_ms,
        latency_ms = tm.latency,
        "frame done"
    );
    if c.print {
        println!(
            "frame {:>5} {}: {} v, {} features, {} ref / {} prev matches, {} live tracks (+{} -{}), \
             disagree {:.0}%, Eq.8 prev {} ref {}, eigen {} {} it, {:.0} ms (load {:.0}, op {:.0}, eig {:.0}, \
             feat {:.0}, match {:.0}+{:.0}, export {:.0})",
            job.index,
            job.name,
            mesh.vertex_count(),
            feats.len(),
            ref_matches.len(),
            prev_matches.len(),
            s.live_tracks,
            s.new_tracks,
            s.ended_tracks,
            100.0 * s.disagreement_rate,
            fmt_opt(quality_prev),
            fmt_opt(quality_ref),
            if g.report.warm { "warm" } else { "cold" },
            g.report.iterations,
            tm.total,
            tm.load,
            tm.operator,
            tm.eigen,
            tm.features,
            tm.match_prev,
            tm.match_ref,
            tm.export
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests;
