//! `hkt-track` subcommand: Evaluation.

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Run the subcommand.
pub fn run(_args: &Args) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not built yet")
}
