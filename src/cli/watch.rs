//! `hkt-track watch` and `hkt-track run`: the streaming tracker.
//!
//! Both read the configuration (`--config FILE`, defaults otherwise), apply the flags on
//! top, install a SIGINT/SIGTERM handler that asks the daemon to stop (it finishes the
//! frame being committed, writes `summary.json` and exits 0), and run
//! [`crate::daemon::run`] with the real HKT pipeline.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;

use crate::config::Config;
use crate::daemon::{self, processor::HktProcessor, DaemonOptions, Mode, StopToken};

/// Options shared by `watch` and `run`.
#[derive(Debug, clap::Args)]
pub struct CommonArgs {
    /// The capture folder with the frames (never written to).
    pub dir: PathBuf,
    /// Output folder (frames/, failed/, tracks.csv, summary.json, state/).
    #[arg(long)]
    pub out: PathBuf,
    /// Configuration file (TOML; see config/hkt-track.toml). Flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Reference mesh that anchors track identity (default: the first good frame).
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Also write OUT/ply/STEM.ply coloured by track id (config: export.ply).
    #[arg(long)]
    pub export_ply: bool,
    /// Frame file-name pattern, repeatable (config: frames.patterns).
    #[arg(long = "pattern")]
    pub patterns: Vec<String>,
    /// Eigenpairs per frame (config: eigen.k).
    #[arg(long)]
    pub k: Option<usize>,
    /// A track unseen for more than this many good frames ends (config: tracks.max_gap).
    #[arg(long)]
    pub max_gap: Option<u32>,
    /// Queue capacity between pipeline stages (config: pipeline.queue_depth).
    #[arg(long)]
    pub queue_depth: Option<usize>,
    /// Do not print the per-frame lines and the summary on stdout.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Arguments of `watch`.
#[derive(Debug, clap::Args)]
pub struct WatchArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Settle time in ms (config: frames.settle_ms).
    #[arg(long)]
    pub settle_ms: Option<u64>,
    /// Rescan interval in ms (config: frames.rescan_ms).
    #[arg(long)]
    pub rescan_ms: Option<u64>,
}

/// Arguments of `run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub common: CommonArgs,
}

fn config_of(
    c: &CommonArgs,
    settle_ms: Option<u64>,
    rescan_ms: Option<u64>,
) -> anyhow::Result<Config> {
    let mut cfg = match &c.config {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
    if c.export_ply {
        cfg.export.ply = true;
    }
    if !c.patterns.is_empty() {
        cfg.frames.patterns = c.patterns.clone();
    }
    if let Some(k) = c.k {
        cfg.eigen.k = k;
    }
    if let Some(g) = c.max_gap {
        cfg.tracks.max_gap = g;
    }
    if let Some(q) = c.queue_depth {
        cfg.pipeline.queue_depth = q;
    }
    if let Some(s) = settle_ms {
        cfg.frames.settle_ms = s;
    }
    if let Some(r) = rescan_ms {
        cfg.frames.rescan_ms = r;
    }
    // Flags go through the same checks as the file.
    cfg.validate("command line")?;
    Ok(cfg)
}

fn go(c: &CommonArgs, cfg: Config, mode: Mode) -> anyhow::Result<()> {
    let stop = StopToken::new();
    let s2 = stop.clone();
    // A second handler in one process (tests calling `cli::run` twice) is refused by
    // ctrlc; the first one keeps working, so ignore that.
    let _ = ctrlc::set_handler(move || {
        tracing::info!("stop requested; finishing the current frame");
        s2.stop();
    });
    let proc = Arc::new(HktProcessor::from_config(&cfg));
    let opts = DaemonOptions {
        input: c.dir.clone(),
        out: c.out.clone(),
        config: cfg,
        reference: c.reference.clone(),
        mode,
        print: !c.quiet,
    };
    daemon::run(&opts, proc, stop).with_context(|| format!("tracking {}", c.dir.display()))?;
    Ok(())
}

/// Run `watch`.
pub fn run_watch(args: &WatchArgs) -> anyhow::Result<()> {
    let cfg = config_of(&args.common, args.settle_ms, args.rescan_ms)?;
    go(&args.common, cfg, Mode::Watch)
}

/// Run `run`.
pub fn run_batch(args: &RunArgs) -> anyhow::Result<()> {
    let cfg = config_of(&args.common, None, None)?;
    go(&args.common, cfg, Mode::Batch)
}
