//! `hkt-track demo`: the one-command tour.
//!
//! Simulates a dancing MakeHuman body seen by a single-view depth camera (the body, rig and
//! skinning weights ship inside the binary), writes the frames into a capture folder in real
//! time while the tracker *watches* that folder in the same process, then scores the tracks
//! against the simulator's ground truth and draws pictures:
//!
//! ```text
//! DIR/capture/   frame_NNNN.ply + frame_NNNN.truth   (what a scanner would write)
//! DIR/tracks/    frames/*.tracks.json, tracks.csv, summary.json   (what the tracker writes)
//! DIR/pictures/  tracks_first.png, tracks_last.png, timeline.png, timings.png
//! DIR/score.json track accuracy against ground truth
//! ```
//!
//! Nothing is downloaded and nothing outside DIR is touched.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;

use crate::config::Config;
use crate::daemon::{self, processor::HktProcessor, DaemonOptions, Mode, StopToken};
use crate::eval::score::{format_score, score_run, ScoreParams};
use crate::render;
use crate::simulate::{self, Motion, SimParams};

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder for the capture, the tracks and the pictures (default: a new folder under the
    /// system's temporary directory, kept and printed at the end).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Frames to simulate.
    #[arg(long, default_value_t = 60)]
    pub frames: usize,
    /// Capture rate of the simulated scanner (frames per second of motion and of writing).
    #[arg(long, default_value_t = 10.0)]
    pub fps: f64,
    /// Seed of the dance, the depth noise and the matcher.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Simulate the walk cycle instead of the dance.
    #[arg(long)]
    pub walk: bool,
    /// Tracker configuration (TOML like config/hkt-track.toml, e.g. config/accurate.toml);
    /// the built-in defaults otherwise. `--seed` still sets the matcher's seed.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Run the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.frames >= 2, "--frames must be at least 2");
    anyhow::ensure!(
        args.fps.is_finite() && args.fps > 0.0,
        "--fps must be positive"
    );
    // The configuration first: a bad file stops the demo before anything is written.
    let mut cfg = match &args.config {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
    cfg.matching.0.seed = args.seed;
    cfg.validate("demo")?;
    let root = match &args.out {
        Some(p) => p.clone(),
        None => std::env::temp_dir().join(format!("hkt-track-demo-{}", std::process::id())),
    };
    let capture = root.join("capture");
    let tracks = root.join("tracks");
    let pictures = root.join("pictures");
    for d in [&capture, &pictures] {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    if tracks.join("state").exists() {
        anyhow::bail!(
            "{} already holds a tracker run; give the demo a fresh --out",
            tracks.display()
        );
    }

    let sim = SimParams {
        frames: args.frames,
        fps: args.fps,
        realtime: true,
        motion: if args.walk {
            Motion::Walk
        } else {
            Motion::Dance { seed: args.seed }
        },
        capture: simulate::CaptureParams {
            // 1 % of the depth-camera's sampling step, like a decent structured-light scanner.
            noise_edge: 0.01,
            ..Default::default()
        },
        seed: args.seed,
        ..SimParams::default()
    };
    println!(
        "hkt-track demo: {} frames of a {} at {} fps, single-view depth camera, into {}",
        sim.frames,
        if args.walk { "walk" } else { "dance" },
        sim.fps,
        root.display()
    );

    // The scanner: a thread that writes frames atomically at the capture rate.
    let sim_done = Arc::new(AtomicBool::new(false));
    let scanner = {
        let capture = capture.clone();
        let sim = sim.clone();
        let done = sim_done.clone();
        std::thread::spawn(move || {
            let r = simulate::write_sequence(&capture, &sim);
            done.store(true, Ordering::SeqCst);
            r
        })
    };

    // The tracker watches the folder; a monitor stops it once every frame is accounted for
    // (or after a generous time-out, so a bug can never hang the demo).
    let stop = StopToken::new();
    let monitor = {
        let stop = stop.clone();
        let tracks = tracks.clone();
        let done = sim_done.clone();
        let want = sim.frames;
        std::thread::spawn(move || {
            let deadline = Instant::now() + Duration::from_secs(600);
            loop {
                std::thread::sleep(Duration::from_millis(100));
                let handled =
                    count_files(&tracks.join("frames")) + count_files(&tracks.join("failed"));
                if (done.load(Ordering::SeqCst) && handled >= want) || Instant::now() > deadline {
                    stop.stop();
                    return;
                }
            }
        })
    };
    {
        let s2 = stop.clone();
        let _ = ctrlc::set_handler(move || s2.stop());
    }

    let proc = Arc::new(HktProcessor::from_config(&cfg));
    let opts = DaemonOptions {
        input: capture.clone(),
        out: tracks.clone(),
        config: cfg,
        reference: None,
        mode: Mode::Watch,
        print: true,
    };
    let started = Instant::now();
    let summary = daemon::run(&opts, proc, stop.clone());
    stop.stop();
    let _ = monitor.join();
    let written = scanner
        .join()
        .map_err(|_| anyhow::anyhow!("the simulator thread panicked"))?
        .context("simulating the capture")?;
    let summary = summary.context("tracking the capture")?;
    let wall = started.elapsed().as_secs_f64();

    // Accuracy against ground truth.
    let score = score_run(&tracks, &capture, &ScoreParams::default())
        .context("scoring the tracks against ground truth")?;
    println!();
    println!("Track accuracy against the simulator's ground truth (5 % of sqrt(area)):");
    print!("{}", format_score(&score));
    let score_path = root.join("score.json");
    std::fs::write(&score_path, serde_json::to_vec_pretty(&score)?)
        .with_context(|| format!("writing {}", score_path.display()))?;

    // Pictures.
    let mut drawn = Vec::new();
    let records = render::files::run_records(&tracks).context("reading the track files")?;
    if let (Some(first), Some(last)) = (records.first(), records.last()) {
        let frames_dir = tracks.join("frames");
        for (name, rec, with_prev) in [
            ("tracks_first.png", first, false),
            ("tracks_last.png", last, true),
        ] {
            let name_of = Path::new(&rec.source)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let file = frames_dir.join(format!("{}.tracks.json", daemon::stem_of(&name_of)));
            let img = render::files::tracks_picture(&file, with_prev, 640, 720)?;
            let p = pictures.join(name);
            render::save_png(&img, &p)?;
            drawn.push(p);
        }
    }
    for (name, img) in [
        (
            "timeline.png",
            render::files::run_timeline(&tracks, 900, 500)?,
        ),
        (
            "timings.png",
            render::files::run_timings(&tracks, 900, 500)?,
        ),
    ] {
        let p = pictures.join(name);
        render::save_png(&img, &p)?;
        drawn.push(p);
    }

    println!();
    println!(
        "{} frames simulated, {} tracked ({} failed) in {:.1} s wall; mean track accuracy {:.1} %, \
         {} identity switches, drift {:+.1} points",
        written.len(),
        summary.good_frames,
        summary.failed.len(),
        wall,
        100.0 * score.mean_accuracy,
        score.identity_switches,
        score.drift.points,
    );
    println!("capture:  {}", capture.display());
    println!("tracks:   {}", tracks.display());
    println!("score:    {}", score_path.display());
    for p in drawn {
        println!("picture:  {}", p.display());
    }
    Ok(())
}

fn count_files(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .map(|it| {
            it.filter_map(|e| e.ok())
                .filter(|e| {
                    let n = e.file_name();
                    let n = n.to_string_lossy();
                    n.ends_with(".json") && !n.starts_with('.')
                })
                .count()
        })
        .unwrap_or(0)
}
