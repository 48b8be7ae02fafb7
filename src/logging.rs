//! `tracing` set-up: text for people, JSON lines for machines.

use std::io::IsTerminal;

use tracing_subscriber::EnvFilter;

/// Output format of log events.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    /// Human-readable lines.
    Text,
    /// One JSON object per line.
    Json,
}

/// Install the global subscriber. `verbosity` counts `-v` flags: 0 = info, 1 = debug,
/// 2+ = trace. `RUST_LOG` overrides it. Logs go to stderr so that stdout stays clean
/// for `--json` output.
pub fn init(verbosity: u8, format: LogFormat) {
    init_quiet(verbosity, format, false)
}

/// [`init`], where `quiet` makes no `-v` mean warnings only (and `-v` info): for
/// commands whose stdout already tells a person what happens, step by step (`demo`).
pub fn init_quiet(verbosity: u8, format: LogFormat, quiet: bool) {
    let level = match (verbosity, quiet) {
        (0, true) => "warn",
        (0, false) | (1, true) => "info",
        (1, false) | (2, true) => "debug",
        _ => "trace",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(level));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        // Colour codes only for a person at a terminal, never into files or the journal.
        .with_ansi(std::io::stderr().is_terminal());
    // A second init (tests calling `cli::run` twice) is harmless: ignore the error.
    let _ = match format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder.json().flatten_event(true).try_init(),
    };
}
