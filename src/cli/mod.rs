//! Command-line interface: one file per subcommand, each with its `Args` and `run`.
//!
//! The binary (`src/main.rs`) only parses, sets up logging and calls [`run`]; every
//! subcommand is a thin layer over library functions so the same work is scriptable
//! from Rust.

use clap::{Parser, Subcommand};

use crate::logging::LogFormat;

pub mod demo;
pub mod eigs;
pub mod eval;
pub mod matching;
pub mod render;
pub mod score;
pub mod simulate;
pub mod watch;

/// Track features across deforming partial 3D scans (heat kernel tensor matching).
///
/// Typical use: `hkt-track watch CAPTURE_DIR --out TRACKS_DIR` on the capture machine;
/// `hkt-track demo` to see it work on a simulated dancing body.
#[derive(Debug, Parser)]
#[command(name = "hkt-track", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// More log output (-v debug, -vv trace). RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Log format on stderr.
    #[arg(long, value_enum, default_value_t = LogFormat::Text, global = true)]
    pub log_format: LogFormat,
    #[command(subcommand)]
    pub command: Command,
}

impl Cli {
    /// Whether this command's stdout already narrates every step for a person, so that
    /// the log's `info` lines would repeat it (`demo`): then only warnings are logged
    /// unless `-v` asks for more.
    pub fn narrates(&self) -> bool {
        matches!(self.command, Command::Demo(_))
    }
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Lowest eigenpairs of a mesh's Laplace–Beltrami operator, verified.
    Eigs(eigs::Args),
    /// Match two scans with HKT (or the HKS nearest-neighbour baseline).
    Match(matching::Args),
    /// Score the matcher on pairs with ground truth built from real meshes.
    Eval(eval::Args),
    /// Watch a capture folder and track features frame by frame until stopped.
    Watch(watch::WatchArgs),
    /// Process the frames present in a folder, then exit.
    Run(watch::RunArgs),
    /// Simulate a deforming body seen by a single-view depth camera.
    Simulate(simulate::Args),
    /// One-command demo: simulate a dance, track it, print a table, draw pictures.
    Demo(demo::Args),
    /// Score a tracker output folder against simulator ground truth.
    Score(score::Args),
    /// Draw a frame's tracks (or a run's timeline) to PNG.
    Render(render::Args),
}

/// Exit status for an error that restarting cannot fix until someone acts: a bad
/// configuration, or an output folder that another configuration or build started
/// (sysexits' EX_CONFIG; the systemd units do not restart on it).
pub const EXIT_CONFIG: u8 = 78;

/// The exit status for `e`: [`EXIT_CONFIG`] where any cause is a configuration error or
/// a permanent daemon error ([`crate::daemon::DaemonError::is_permanent`]), else 1.
pub fn exit_status(e: &anyhow::Error) -> u8 {
    let permanent = e.chain().any(|c| {
        c.downcast_ref::<crate::config::ConfigError>().is_some()
            || c.downcast_ref::<crate::daemon::DaemonError>()
                .is_some_and(|d| d.is_permanent())
    });
    if permanent {
        EXIT_CONFIG
    } else {
        1
    }
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Eigs(a) => eigs::run(&a),
        Command::Match(a) => matching::run(&a),
        Command::Eval(a) => eval::run(&a),
        Command::Watch(a) => watch::run_watch(&a),
        Command::Run(a) => watch::run_batch(&a),
        Command::Simulate(a) => simulate::run(&a),
        Command::Demo(a) => demo::run(&a),
        Command::Score(a) => score::run(&a),
        Command::Render(a) => render::run(&a),
    }
}
