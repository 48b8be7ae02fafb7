//! `hkt-track simulate`: write a simulated depth-camera sequence of the shipped body with
//! ground truth (a thin layer over [`crate::simulate::write_sequence`]).

use std::path::PathBuf;

use anyhow::Context;

use crate::simulate::{self, CaptureParams, Motion, SimParams};

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output folder (created if missing): frame_NNNN.ply, frame_NNNN.truth, sequence.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Number of frames.
    #[arg(long, default_value_t = 60)]
    pub frames: usize,
    /// Frames per second of simulated time; frames are also written at this rate in real
    /// time. 0 writes as fast as possible (simulated time then advances at 30 fps).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Write as fast as possible, whatever --fps says.
    #[arg(long)]
    pub fast: bool,
    /// What the body does.
    #[arg(long, value_parser = ["walk", "dance", "rest"], default_value = "dance")]
    pub motion: String,
    /// Depth noise: standard deviation along the view ray as a fraction of the mean edge
    /// length (e.g. 0.1).
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    /// Depth noise as a fraction of depth (e.g. 0.001 = 1 mm per metre); adds to --noise.
    #[arg(long, default_value_t = 0.0)]
    pub depth_noise: f64,
    /// Number of holes punched into each frame.
    #[arg(long, default_value_t = 0)]
    pub holes: usize,
    /// Camera orbit: degrees turned about the body per frame.
    #[arg(long, default_value_t = 0.0)]
    pub orbit: f64,
    /// Multiply output coordinates by this.
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
    /// Depth image width = height in pixels (328 gives about 10k vertices per frame).
    #[arg(long, default_value_t = 328)]
    pub resolution: usize,
    /// Motion time of the first frame, seconds.
    #[arg(long, default_value_t = 0.0)]
    pub start: f64,
    /// Seed of the dance, noise and holes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

impl Args {
    /// The library parameters these arguments ask for.
    pub fn params(&self) -> anyhow::Result<SimParams> {
        let motion = Motion::from_name(&self.motion, self.seed)
            .with_context(|| format!("unknown motion {}", self.motion))?;
        let realtime = !(self.fast || self.fps == 0.0);
        let fps = if self.fps == 0.0 { 30.0 } else { self.fps };
        Ok(SimParams {
            frames: self.frames,
            fps,
            realtime,
            motion,
            start_s: self.start,
            capture: CaptureParams {
                resolution: self.resolution,
                noise_edge: self.noise,
                noise_depth: self.depth_noise,
                holes: self.holes,
                scale: self.scale,
                ..Default::default()
            },
            orbit_deg_per_frame: self.orbit,
            seed: self.seed,
            ..Default::default()
        })
    }
}

/// Run the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let params = args.params()?;
    let written = simulate::write_sequence_with(&args.out, &params, |f| {
        tracing::info!(
            frame = f.index,
            vertices = f.vertices,
            faces = f.faces,
            simulate_ms = (f.simulate_s * 1e3).round(),
            "wrote {}",
            f.mesh.display()
        );
    })
    .with_context(|| format!("simulating into {}", args.out.display()))?;
    let n = written.len().max(1) as f64;
    let mean_v = written.iter().map(|f| f.vertices as f64).sum::<f64>() / n;
    let mean_ms = written.iter().map(|f| f.simulate_s).sum::<f64>() / n * 1e3;
    println!(
        "wrote {} frames to {} (mean {:.0} vertices, {:.1} ms per frame to simulate)",
        written.len(),
        args.out.display(),
        mean_v,
        mean_ms
    );
    Ok(())
}
