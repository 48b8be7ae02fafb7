//! `hkt-track watch` and `hkt-track run`: the streaming tracker.

/// Arguments of `watch`.
#[derive(Debug, clap::Args)]
pub struct WatchArgs {}

/// Arguments of `run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {}

/// Run `watch`.
pub fn run_watch(_args: &WatchArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not built yet")
}

/// Run `run`.
pub fn run_batch(_args: &RunArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not built yet")
}
