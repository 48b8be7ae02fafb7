//! Denoising cost per frame: median wall time of `mesh::smooth::denoise` (roughness, the
//! sensor fit, the smoothing) along rays and with Taubin, on simulated captures of the
//! shipped body at depth noise of 1 mm per metre and 1 % of the depth, as JSON lines.
//! It runs inside the tracker's operator stage, before the eigensolve.
//!
//! ```text
//! cargo run --release --example denoise_bench [-- --runs 9]
//! ```

use hkt_track::mesh::smooth::{denoise, SmoothMethod, SmoothParams};
use hkt_track::simulate::{self, CaptureParams, SimParams};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs: usize = match args.iter().position(|a| a == "--runs") {
        Some(i) => args.get(i + 1).map(|r| r.parse()).transpose()?.unwrap_or(9),
        None => 9,
    };
    let dir = tempfile::tempdir()?;
    for depth in [0.001, 0.01] {
        let sim = SimParams {
            frames: 1,
            realtime: false,
            capture: CaptureParams {
                noise_depth: depth,
                ..CaptureParams::default()
            },
            ..SimParams::default()
        };
        let out = dir.path().join(format!("d{depth}"));
        simulate::write_sequence(&out, &sim)?;
        let mesh = hkt_track::mesh::io::load(&out.join("frame_0000.ply"))?.mesh;
        for method in [SmoothMethod::Rays, SmoothMethod::Taubin] {
            let p = SmoothParams {
                method,
                ..SmoothParams::default()
            };
            let mut ms = Vec::with_capacity(runs);
            let mut last = None;
            for _ in 0..runs.max(1) {
                let t = Instant::now();
                let d = denoise(&mesh, &p);
                ms.push(t.elapsed().as_secs_f64() * 1e3);
                last = Some(d);
            }
            ms.sort_by(f64::total_cmp);
            let d = last.expect("at least one run");
            println!(
                "{}",
                serde_json::json!({
                    "depth_noise": depth,
                    "vertices": mesh.vertex_count(),
                    "method": method,
                    "applied": d.method,
                    "roughness": d.roughness,
                    "noise": d.rays.map(|r| r.noise),
                    "steps": d.rays.map(|r| r.steps),
                    "runs": ms.len(),
                    "ms_median": ms[ms.len() / 2],
                    "ms_min": ms[0],
                })
            );
        }
    }
    Ok(())
}
