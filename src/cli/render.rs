//! `hkt-track render`: pictures of tracker output (a thin layer over [`crate::render`]).
//!
//! * `hkt-track render OUT/frames/frame_0007.tracks.json --out f.png [--with-previous]`
//! * `hkt-track render --timeline OUT --out timeline.png`
//! * `hkt-track render --timings OUT --out timings.png`

use std::path::PathBuf;

use anyhow::Context;

use crate::render;

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A frame's tracks file (`OUT/frames/<stem>.tracks.json`).
    #[arg(required_unless_present_any = ["timeline", "timings"])]
    pub tracks: Option<PathBuf>,
    /// Output PNG.
    #[arg(long)]
    pub out: PathBuf,
    /// Put the previous frame beside it, with a line for each match.
    #[arg(long)]
    pub with_previous: bool,
    /// Draw the track timeline of a run folder instead.
    #[arg(long, conflicts_with_all = ["tracks", "timings"])]
    pub timeline: Option<PathBuf>,
    /// Draw the stacked per-stage timings of a run folder instead.
    #[arg(long, conflicts_with_all = ["tracks", "timeline"])]
    pub timings: Option<PathBuf>,
    /// Picture width (per panel) in pixels.
    #[arg(long, default_value_t = 800)]
    pub width: usize,
    /// Picture height in pixels.
    #[arg(long, default_value_t = 800)]
    pub height: usize,
}

/// Run the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let img = if let Some(dir) = &args.timeline {
        render::files::run_timeline(dir, args.width.max(300), args.height.max(200))
    } else if let Some(dir) = &args.timings {
        render::files::run_timings(dir, args.width.max(300), args.height.max(200))
    } else {
        let tracks = args.tracks.as_ref().context("a tracks file is needed")?;
        render::files::tracks_picture(
            tracks,
            args.with_previous,
            args.width.max(64),
            args.height.max(64),
        )
    }?;
    render::save_png(&img, &args.out)?;
    println!("wrote {}", args.out.display());
    Ok(())
}
