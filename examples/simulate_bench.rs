//! Simulator benchmark: times posing and capturing frames (release build), prints JSON.
//! `cargo run --release --example simulate_bench [-- --pictures DIR]` also writes pictures
//! of posed bodies and captured frames into DIR for a look.

use hkt_track::render::{self, Camera};
use hkt_track::simulate::{self, Body, CaptureParams, Motion, SimParams, Simulator};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let pictures = args
        .iter()
        .position(|a| a == "--pictures")
        .and_then(|i| args.get(i + 1))
        .map(std::path::PathBuf::from);
    let body = Body::default_body();
    if let Some(dir) = &pictures {
        std::fs::create_dir_all(dir)?;
        let views = [("front", [0.0, 0.0, -1.0]), ("side", [-1.0, 0.0, 0.0])];
        for (name, motion, times) in [
            ("rest", Motion::Rest, vec![0.0]),
            (
                "walk",
                Motion::Walk,
                vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4],
            ),
            (
                "dance",
                Motion::Dance { seed: 0 },
                vec![0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5],
            ),
        ] {
            for (vname, dir_v) in views {
                let w = 240;
                let mut strip = render::RgbImage::new(w * times.len(), 400, render::BACKGROUND);
                for (k, &t) in times.iter().enumerate() {
                    let posed = body.pose(&motion, t);
                    let cam = Camera {
                        eye: [-dir_v[0] * 4.0, 0.0, -dir_v[2] * 4.0],
                        target: [0.0, 0.0, 0.0],
                        up: [0.0, 1.0, 0.0],
                        fov_y_deg: 30.0,
                    };
                    let img = render::shaded(&posed, None, &cam, w, 400);
                    strip.paste(&img, k * w, 0);
                    strip.text(
                        k as i64 * w as i64 + 6,
                        6,
                        &format!("T={t:.1}S"),
                        2,
                        [60, 60, 60],
                    );
                }
                render::save_png(&strip, &dir.join(format!("pose_{name}_{vname}.png")))?;
            }
        }
        let sim = Simulator::new(SimParams {
            motion: Motion::Dance { seed: 0 },
            ..Default::default()
        })?;
        for i in [0usize, 20, 40] {
            let f = sim.frame(i);
            let m = &f.capture.mesh;
            for (vname, d) in [("camera", [0.0, -0.1, -1.0]), ("side", [-1.0, 0.0, -0.3])] {
                let cam = render::Camera::framing(m, d, 35.0);
                let img = render::shaded(m, None, &cam, 500, 500);
                render::save_png(&img, &dir.join(format!("capture_{i:02}_{vname}.png")))?;
            }
        }
    }
    // Timing: release build, frames of the default dance capture.
    let mut out = Vec::new();
    for (name, motion) in [("dance", Motion::Dance { seed: 0 }), ("walk", Motion::Walk)] {
        let sim = Simulator::new(SimParams {
            motion,
            capture: CaptureParams::default(),
            ..Default::default()
        })?;
        let (mut pose_s, mut cap_s, mut verts, mut edge) = (vec![], vec![], vec![], vec![]);
        for i in 0..15 {
            let t0 = Instant::now();
            let posed = sim.body.pose(&sim.params.motion, sim.params.time_of(i));
            let t1 = Instant::now();
            let c = simulate::capture(&posed, &sim.params.camera(i), &sim.params.capture, i as u64);
            let t2 = Instant::now();
            pose_s.push((t1 - t0).as_secs_f64());
            cap_s.push((t2 - t1).as_secs_f64());
            verts.push(c.mesh.vertex_count() as f64);
            edge.push(c.mesh.mean_edge_length());
        }
        out.push(serde_json::json!({
            "motion": name, "frames": 15, "resolution": sim.params.capture.resolution,
            "median_pose_ms": 1e3 * median(pose_s), "median_capture_ms": 1e3 * median(cap_s),
            "median_mean_edge_mm": 1e3 * median(edge),
            "vertices_min": verts.iter().cloned().fold(f64::INFINITY, f64::min),
            "vertices_max": verts.iter().cloned().fold(0.0, f64::max),
        }));
    }
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
