//! Streaming-tracker benchmark: per-frame latency split by stage, pipelined throughput,
//! and resident memory over a long run. Prints JSON.
//!
//! ```text
//! # latency at ~10k vertices (the target: median whole-frame work <= 0.5 s)
//! cargo run --release --example daemon_bench -- --frames 30 --resolution 328
//! # memory over a long run of small frames (RSS sampled every --sample-s seconds)
//! cargo run --release --example daemon_bench -- --frames 1000 --resolution 96 --k 24
//! # options: --k K, --tol T (eigen.tol), --dirichlet-pairs P (match.dirichlet_pairs), --no-locate
//! # (tracks.locate = false), --queue-depth D, --sample-s S, --out DIR (keep
//! # the tracker's output there instead of a temp folder), --simplify V
//! # (mesh.simplify.target_vertices: dense frames, e.g. --resolution 1000, tracked at V),
//! # --loaders L (pipeline.loaders)
//! ```
//!
//! Frames come from the built-in simulator (dancing body, single-view depth capture),
//! written to a temp folder first; then `daemon::run` processes them in batch mode with
//! the real pipeline. `total_ms` is the work on one frame (sum of stages);
//! `throughput_fps` counts frames per wall-clock second with the stages overlapping.
//! `score` rates the tracks against the simulator's truth ([`score_run`], as the
//! `tracking_ci` test does), so a speed-up that costs tracking accuracy shows here.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hkt_track::config::Config;
use hkt_track::daemon::{self, processor::HktProcessor, DaemonOptions, Mode, StopToken};
use hkt_track::eval::score::{score_run, ScoreParams};
use hkt_track::export::FrameRecord;
use hkt_track::simulate::{self, SimParams};

fn rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn main() -> anyhow::Result<()> {
    let mut frames = 30usize;
    let mut resolution = 328usize;
    let mut k: Option<usize> = None;
    let mut depth = 2usize;
    let mut loaders = 1usize;
    let mut sample_s = 5.0f64;
    let mut tol: Option<f64> = None;
    let mut no_locate = false;
    let mut dirichlet_pairs: Option<usize> = None;
    let mut keep_out: Option<std::path::PathBuf> = None;
    let mut simplify: Option<usize> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut val = || {
            args.next()
                .ok_or_else(|| anyhow::anyhow!("{a} needs a value"))
        };
        match a.as_str() {
            "--frames" => frames = val()?.parse()?,
            "--resolution" => resolution = val()?.parse()?,
            "--k" => k = Some(val()?.parse()?),
            "--queue-depth" => depth = val()?.parse()?,
            "--loaders" => loaders = val()?.parse()?,
            "--sample-s" => sample_s = val()?.parse()?,
            "--tol" => tol = Some(val()?.parse()?),
            "--dirichlet-pairs" => dirichlet_pairs = Some(val()?.parse()?),
            "--out" => keep_out = Some(val()?.into()),
            "--no-locate" => no_locate = true,
            "--simplify" => simplify = Some(val()?.parse()?),
            "--help" | "-h" => {
                println!("daemon_bench [--frames N] [--resolution PX] [--k K] [--tol T] [--dirichlet-pairs P] [--no-locate] [--queue-depth D] [--loaders L] [--sample-s S] [--out DIR] [--simplify V]");
                return Ok(());
            }
            other => anyhow::bail!("unknown argument {other}"),
        }
    }
    let tmp = tempfile::tempdir()?;
    let input = tmp.path().join("capture");
    let out = keep_out.unwrap_or_else(|| tmp.path().join("out"));
    let mut sim = SimParams {
        frames,
        ..SimParams::default()
    };
    sim.capture.resolution = resolution;
    let t = Instant::now();
    simulate::write_sequence(&input, &sim)?;
    eprintln!(
        "simulated {frames} frames in {:.1} s",
        t.elapsed().as_secs_f64()
    );

    let mut config = Config::default();
    if let Some(k) = k {
        config.eigen.k = k;
    }
    if let Some(t) = tol {
        config.eigen.tol = t;
    }
    if no_locate {
        config.tracks.locate = false;
    }
    if let Some(p) = dirichlet_pairs {
        config.matching.features.dirichlet_pairs = p;
    }
    if let Some(v) = simplify {
        config.mesh.simplify.target_vertices = v;
    }
    config.pipeline.queue_depth = depth;
    config.pipeline.loaders = loaders;
    config.validate("daemon_bench")?;
    let proc = Arc::new(HktProcessor::from_config(&config));
    let opts = DaemonOptions {
        input: input.clone(),
        out: out.clone(),
        config: config.clone(),
        reference: None,
        mode: Mode::Batch,
        print: false,
    };

    // Memory sampler: RSS and frames committed, every sample_s seconds.
    let done = Arc::new(AtomicBool::new(false));
    let (done2, frames_dir) = (done.clone(), out.join("frames"));
    let start = Instant::now();
    let sampler = std::thread::spawn(move || {
        let mut samples = Vec::new();
        while !done2.load(Ordering::SeqCst) {
            let n = std::fs::read_dir(&frames_dir)
                .map(|d| d.count())
                .unwrap_or(0);
            let s = serde_json::json!({"t_s": start.elapsed().as_secs_f64(), "frames_done": n, "rss_mb": rss_mb()});
            println!("{s}");
            samples.push(s);
            let t = Instant::now();
            while t.elapsed() < Duration::from_secs_f64(sample_s) && !done2.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(50));
            }
        }
        samples
    });
    let summary = daemon::run(&opts, proc, StopToken::new())?;
    done.store(true, Ordering::SeqCst);
    let samples = sampler.join().expect("sampler");
    let wall = start.elapsed().as_secs_f64();

    // Per-frame records.
    let mut recs: Vec<FrameRecord> = Vec::new();
    for e in std::fs::read_dir(out.join("frames"))?.flatten() {
        recs.push(serde_json::from_str(&std::fs::read_to_string(e.path())?)?);
    }
    recs.sort_by_key(|r| r.frame);
    let score = score_run(&out, &input, &ScoreParams::default())?;
    let stage = |f: fn(&FrameRecord) -> f64| median(recs.iter().map(f).collect());
    let rss: Vec<f64> = samples
        .iter()
        .filter_map(|s| s["rss_mb"].as_f64())
        .collect();
    let report = serde_json::json!({
        "frames": frames,
        "good_frames": summary.good_frames,
        "failed": summary.failed.len(),
        "k": config.eigen.k,
        "tol": config.eigen.tol,
        "dirichlet_pairs": config.matching.features.dirichlet_pairs,
        "queue_depth": depth,
        "loaders": loaders,
        "median_vertices": median(recs.iter().map(|r| r.mesh_vertex_count as f64).collect()),
        "median_features": median(recs.iter().map(|r| r.stats.features as f64).collect()),
        "median_matches_prev": median(recs.iter().map(|r| r.stats.matches_prev as f64).collect()),
        "warm_solves": recs.iter().filter(|r| r.eigen.warm).count(),
        "median_ms": {
            "load": stage(|r| r.timings_ms.load),
            "operator": stage(|r| r.timings_ms.operator),
            "eigen": stage(|r| r.timings_ms.eigen),
            "features": stage(|r| r.timings_ms.features),
            "match_prev": stage(|r| r.timings_ms.match_prev),
            "match_ref": stage(|r| r.timings_ms.match_ref),
            "tracks": stage(|r| r.timings_ms.tracks),
            "export": stage(|r| r.timings_ms.export),
            "total": stage(|r| r.timings_ms.total),
        },
        "throughput_fps": summary.throughput_fps,
        "sequential_fps_from_median_total": 1000.0 / stage(|r| r.timings_ms.total),
        "wall_s": wall,
        "rss_mb": {
            "first": rss.first(),
            "last": rss.last(),
            "max": rss.iter().cloned().fold(f64::NAN, f64::max),
            "samples": rss.len(),
        },
        "disagreement_rate": summary.disagreement_rate,
        "mean_quality_prev": summary.mean_quality_prev,
        "mean_quality_ref": summary.mean_quality_ref,
        "score": {
            "mean_accuracy": score.mean_accuracy,
            "median_accuracy": score.median_accuracy,
            "ref_match_accuracy": score.ref_match_accuracy,
            "identity_switches": score.identity_switches,
            "switches_per_100_frames": score.switches_per_100_frames,
            "track_jumps_per_100_track_frames": score.track_jumps.per_100_track_frames,
            "tracks": score.track_length.tracks,
        },
    });
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
