//! How far a tracker change really moves the track scores. Prints JSON.
//!
//! One simulated dance tracked once is not a measurement: the tracker carries every
//! frame's errors on, so the matcher's seed alone moved a 100-frame dance's mean accuracy
//! over 85.0-90.8 % and its share of frames at >= 80 % correct over 68.7-100 % (three
//! seeds; docs/measurements.md, Tracker, session 11). This runs the tracker over several dances x
//! several matcher seeds, for one configuration or two, and prints every run's scores,
//! each configuration's median and range and in how many runs each tracking target
//! (`eval::score::Targets`) is met, and with `--config-b` the paired differences
//! B - A with their mean and standard error, so a change can be told from the spread.
//!
//! ```text
//! # two configurations over four dances x two seeds (16 runs of ~1 min each at 10k vertices)
//! cargo run --release --example track_spread -- --dances 30:4,30:3,10:0,10:5 \
//!     --seeds 24301,0 --config-a base.toml --config-b change.toml
//! # the options and their defaults
//! cargo run --release --example track_spread -- --help
//! ```
//!
//! Each dance is simulated once (`simulate --fast --noise 0.01`: single-view capture, depth
//! noise 1 % of an edge, plus DEPTH_NOISE x depth), into a temp folder; `daemon::run`
//! tracks it in batch mode with `[match] seed` set to each seed; [`score_run`] scores the
//! tracks against the simulator's truth, as `hkt-track score` does.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use hkt_track::config::Config;
use hkt_track::daemon::{self, processor::HktProcessor, DaemonOptions, Mode, StopToken};
use hkt_track::eval::metrics::median;
use hkt_track::eval::score::{score_run, ScoreParams, Targets, TrackScore};
use hkt_track::simulate::{self, CaptureParams, Motion, SimParams};

/// One simulated dance.
#[derive(Clone, Copy, Debug)]
struct Dance {
    fps: f64,
    seed: u64,
    depth_noise: f64,
}

impl Dance {
    fn parse(s: &str) -> anyhow::Result<Dance> {
        let p: Vec<&str> = s.split(':').collect();
        anyhow::ensure!(
            (2..=3).contains(&p.len()),
            "dance {s:?}: expected FPS:SEED or FPS:SEED:DEPTH_NOISE"
        );
        Ok(Dance {
            fps: p[0].parse()?,
            seed: p[1].parse()?,
            depth_noise: p.get(2).map_or(Ok(0.0), |x| x.parse())?,
        })
    }
    fn name(&self) -> String {
        format!("{}fps-s{}-dn{}", self.fps, self.seed, self.depth_noise)
    }
}

/// The scores compared.
const METRICS: [&str; 5] = [
    "mean_accuracy",
    "frames_at_80",
    "switches_per_100",
    "drift",
    "track_jumps_per_100",
];

fn metrics(s: &TrackScore) -> [f64; 5] {
    [
        100.0 * s.mean_accuracy,
        100.0 * s.frames_at_80,
        s.switches_per_100_frames,
        s.drift.points,
        s.track_jumps.per_100_track_frames,
    ]
}

/// Median, min and max of each metric over runs, and in how many runs each of the
/// tracking targets ([`Targets`]) is met.
fn summary(runs: &[[f64; 5]]) -> serde_json::Value {
    let mut out = serde_json::Map::new();
    let judged: Vec<Targets> = runs
        .iter()
        .map(|r| Targets::judge(r[1] / 100.0, r[4], r[3]))
        .collect();
    let count = |f: fn(&Targets) -> bool| judged.iter().filter(|t| f(t)).count();
    out.insert(
        "targets_met_in".into(),
        serde_json::json!({
            "frames": count(|t| t.frames), "jumps": count(|t| t.jumps),
            "drift": count(|t| t.drift), "all": count(|t| t.all),
        }),
    );
    for (i, name) in METRICS.iter().enumerate() {
        let v: Vec<f64> = runs.iter().map(|r| r[i]).collect();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        out.insert(
            (*name).into(),
            serde_json::json!({"median": median(&v), "min": lo, "max": hi}),
        );
    }
    out.into()
}

fn track(input: &Path, out: &Path, config: &Config) -> anyhow::Result<TrackScore> {
    let proc = Arc::new(HktProcessor::from_config(config));
    let opts = DaemonOptions {
        input: input.to_path_buf(),
        out: out.to_path_buf(),
        config: config.clone(),
        reference: None,
        mode: Mode::Batch,
        print: false,
    };
    daemon::run(&opts, proc, StopToken::new())?;
    Ok(score_run(out, input, &ScoreParams::default())?)
}

/// Track several simulated dances with several matcher seeds, for one configuration or
/// two, and print the scores' spread and the paired differences as JSON.
#[derive(clap::Parser)]
struct Args {
    /// Frames per dance.
    #[arg(long, default_value_t = 100)]
    frames: usize,
    /// Depth image width = height (328 gives about 10k vertices a frame).
    #[arg(long, default_value_t = 328)]
    resolution: usize,
    /// Dances, FPS:SEED[:DEPTH_NOISE] (depth noise as a fraction of depth).
    #[arg(long, value_delimiter = ',', default_value = "30:4,10:0", value_parser = Dance::parse)]
    dances: Vec<Dance>,
    /// Matcher seeds (`[match] seed`) each dance is tracked with (24301 is the default
    /// configuration's).
    #[arg(long, value_delimiter = ',', default_value = "24301,0")]
    seeds: Vec<u64>,
    /// Configuration A (TOML like config/hkt-track.toml; default: the built-in defaults).
    #[arg(long)]
    config_a: Option<PathBuf>,
    /// Configuration B, compared with A run by run.
    #[arg(long)]
    config_b: Option<PathBuf>,
}

fn main() -> anyhow::Result<()> {
    let Args {
        frames,
        resolution,
        dances,
        seeds,
        config_a,
        config_b,
    } = clap::Parser::parse();
    let load = |p: &Option<PathBuf>| -> anyhow::Result<Option<(String, Config)>> {
        Ok(match p {
            Some(p) => Some((p.display().to_string(), Config::load(p)?)),
            None => None,
        })
    };
    let mut configs = vec![load(&config_a)?.unwrap_or(("default".into(), Config::default()))];
    configs.extend(load(&config_b)?);
    anyhow::ensure!(
        !dances.is_empty() && !seeds.is_empty(),
        "need a dance and a seed"
    );

    let tmp = tempfile::tempdir()?;
    let start = Instant::now();
    // runs[c][d * seeds + s]
    let mut runs: Vec<Vec<[f64; 5]>> = vec![Vec::new(); configs.len()];
    let mut rows = Vec::new();
    for d in &dances {
        let input = tmp.path().join(d.name());
        let sim = SimParams {
            frames,
            fps: d.fps,
            realtime: false,
            motion: Motion::Dance { seed: d.seed },
            capture: CaptureParams {
                resolution,
                noise_edge: 0.01,
                noise_depth: d.depth_noise,
                ..CaptureParams::default()
            },
            seed: d.seed,
            ..SimParams::default()
        };
        simulate::write_sequence(&input, &sim)?;
        for &seed in &seeds {
            for (c, (name, config)) in configs.iter().enumerate() {
                let mut config = config.clone();
                config.matching.seed = seed;
                config.validate(name)?;
                let out = tmp.path().join(format!("out-{}-{seed}-{c}", d.name()));
                let t = Instant::now();
                let score = track(&input, &out, &config)?;
                let m = metrics(&score);
                std::fs::remove_dir_all(&out).ok();
                let mut row = serde_json::json!({
                    "dance": d.name(), "matcher_seed": seed, "config": name,
                    "wall_s": t.elapsed().as_secs_f64(), "targets": score.targets,
                });
                for (key, value) in METRICS.iter().zip(m) {
                    row[*key] = value.into();
                }
                eprintln!("{row}");
                rows.push(row);
                runs[c].push(m);
            }
        }
    }
    let mut report = serde_json::json!({
        "frames": frames,
        "resolution": resolution,
        "dances": dances.iter().map(Dance::name).collect::<Vec<_>>(),
        "matcher_seeds": seeds,
        "runs": rows,
        "summary": configs.iter().zip(&runs).map(|((n, _), r)| {
            serde_json::json!({"config": n, "runs": r.len(), "scores": summary(r)})
        }).collect::<Vec<_>>(),
        "wall_s": start.elapsed().as_secs_f64(),
    });
    if runs.len() == 2 {
        // Paired by dance and seed: the spread between runs cancels.
        let mut diff = serde_json::Map::new();
        for (i, name) in METRICS.iter().enumerate() {
            let d: Vec<f64> = runs[0]
                .iter()
                .zip(&runs[1])
                .map(|(a, b)| b[i] - a[i])
                .collect();
            let n = d.len() as f64;
            let mean = d.iter().sum::<f64>() / n;
            let sd = if d.len() > 1 {
                (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
            } else {
                f64::NAN
            };
            // Better: more accuracy, fewer switches and jumps, drift nearer zero.
            let better = runs[0]
                .iter()
                .zip(&runs[1])
                .filter(|(a, b)| match i {
                    2 | 4 => b[i] < a[i],
                    3 => b[i].abs() < a[i].abs(),
                    _ => b[i] > a[i],
                })
                .count();
            diff.insert(
                (*name).into(),
                serde_json::json!({"mean": mean, "sd": sd, "standard_error": sd / n.sqrt(),
                                   "b_better_in": better}),
            );
        }
        report["b_minus_a"] = diff.into();
    }
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
