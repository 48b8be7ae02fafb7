//! `hkt-track eval`: build pairs with ground truth from real meshes, run the matcher
//! (HKT two-level, HKT one-level, HKS nearest neighbour) on each, print a table like the
//! paper's Table 1 and optionally write every number as JSON.

use std::path::PathBuf;

use anyhow::Context;

use crate::eval::pairs::{self, Library, PairParams};
use crate::eval::runner::{self, EvalParams, MethodSpec};
use crate::hkt::MatchParams;
use crate::spectrum::EigenParams;

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder with the real meshes (makehuman/, cgal/, scans/).
    #[arg(long, default_value = "../shared/data")]
    pub data: PathBuf,
    /// Comma-separated pair names (default: all but man-partial). Known: pose, partial,
    /// partial-pose, partial-partial, noise, holes, scale-0.5, scale-2, shuffle, james,
    /// man-partial, and for any mesh file (relative to --data, or absolute) `partial:MESH`
    /// (against the part of it a camera along its shortest axis sees) and `capture:MESH`
    /// (against a noisy depth capture of it from 17 degrees beside that axis).
    #[arg(long, value_delimiter = ',')]
    pub pairs: Option<Vec<String>>,
    /// Write all numbers to this JSON file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Eigenpairs per mesh.
    #[arg(long, default_value_t = EigenParams::default().k)]
    pub k: usize,
    /// Eigensolver tolerance (max relative residual) for every spectrum of the run.
    #[arg(long, default_value_t = EigenParams::default().tol)]
    pub tol: f64,
    /// Seed for noise, holes, shuffles and the matcher's sampling.
    #[arg(long, default_value_t = 0x5eed)]
    pub seed: u64,
    /// Matcher parameters from this config file's `[match]` section (the seed flag wins).
    #[arg(long)]
    pub config: Option<std::path::PathBuf>,
}

/// Run the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    if !(args.tol > 0.0 && args.tol < 1.0) {
        anyhow::bail!("--tol {} is not in (0, 1)", args.tol);
    }
    let names: Vec<String> = match &args.pairs {
        Some(v) => v.clone(),
        None => pairs::DEFAULT_PAIRS.iter().map(|s| s.to_string()).collect(),
    };
    let mut lib = Library::new(&args.data);
    let pparams = PairParams {
        seed: args.seed,
        ..PairParams::default()
    };
    let mut built = Vec::with_capacity(names.len());
    for n in &names {
        let p = pairs::build_pair(n, &mut lib, &pparams)
            .with_context(|| format!("building pair {n} from {}", args.data.display()))?;
        tracing::info!(
            pair = n,
            a = p.a.vertex_count(),
            b = p.b.vertex_count(),
            "pair built"
        );
        built.push(p);
    }
    let mut matching = match args.config.as_deref() {
        Some(path) => crate::config::Config::load(path)?.matching.params(),
        None => MatchParams::default(),
    };
    matching.seed = args.seed;
    matching.features.set_pair_floor();
    let params = EvalParams {
        eigen: EigenParams {
            k: args.k,
            tol: args.tol,
            ..EigenParams::default()
        },
        methods: MethodSpec::standard(&matching),
    };
    let report = runner::evaluate_all(&built, &params);
    print!("{}", runner::format_table(&report));
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
