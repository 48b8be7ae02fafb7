//! `hkt-track score OUT --truth DIR`: score a tracker output folder against the
//! simulator's ground truth (per-frame accuracy within 5 % of sqrt(area), identity
//! switches, track lengths, drift), as a table and optionally JSON.

use std::path::PathBuf;

use anyhow::Context;

use crate::eval::score::{self, ScoreParams};

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Tracker output folder (holds frames/*.tracks.json).
    pub out: PathBuf,
    /// Folder with the simulated frames and their .truth files.
    #[arg(long)]
    pub truth: PathBuf,
    /// Write all numbers to this JSON file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Correctness radius as a share of sqrt(template area).
    #[arg(long, default_value_t = ScoreParams::default().radius_rel)]
    pub radius: f64,
}

/// Run the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    if !(args.radius.is_finite() && args.radius > 0.0) {
        anyhow::bail!("--radius must be a positive number, got {}", args.radius);
    }
    let params = ScoreParams {
        radius_rel: args.radius,
        ..ScoreParams::default()
    };
    let s = score::score_run(&args.out, &args.truth, &params).with_context(|| {
        format!(
            "scoring {} against {}",
            args.out.display(),
            args.truth.display()
        )
    })?;
    print!("{}", score::format_score(&s));
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&s)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
