//! Probe of the daemon's per-frame hot spots on the daemon_bench captures: the warm
//! eigensolve (`analyse`), matching to the previous frame and to the reference, and
//! locating the reference features near where they are (`locate_near`). Prints median
//! timings and writes every result (full precision) to `--dump FILE`, so two builds can
//! be compared for identical output with `diff`.
//!
//! `cargo run --release --example lat_probe -- [--frames N] [--resolution PX] [--runs R] [--dump FILE]`

use std::fmt::Write as _;
use std::time::Instant;

use hkt_track::config::Config;
use hkt_track::daemon::processor::{FrameProcessor, HktProcessor};
use hkt_track::simulate::SimParams;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// CPU time of the whole process so far (all threads), ms (10 ms ticks).
fn cpu_ms() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name (which ends with ')'): utime and stime are 14 and 15.
    let rest = s.rsplit_once(')').map_or("", |x| x.1);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| {
        f.get(i)
            .and_then(|x| x.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) * 10.0
}

fn timed<T>(runs: usize, mut f: impl FnMut() -> T) -> (T, f64) {
    let mut ts = Vec::new();
    let mut out = None;
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        out = Some(f());
        ts.push(t.elapsed().as_secs_f64() * 1e3);
    }
    (out.unwrap(), median(ts))
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |n: &str| {
        args.iter()
            .position(|a| a == n)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let frames: usize = arg("--frames").map_or(Ok(6), |s| s.parse())?;
    let resolution: usize = arg("--resolution").map_or(Ok(328), |s| s.parse())?;
    let runs: usize = arg("--runs").map_or(Ok(3), |s| s.parse())?;
    let dump = arg("--dump");
    let mut cfg = Config::default();
    if let Some(t) = arg("--tol") {
        cfg.eigen.tol = t.parse()?;
    }
    if let Some(p) = arg("--dirichlet-pairs") {
        cfg.matching.features.dirichlet_pairs = p.parse()?;
    }
    let proc = HktProcessor::from_config(&cfg);
    let mut sim = SimParams {
        frames,
        ..SimParams::default()
    };
    sim.capture.resolution = resolution;
    let tmp = tempfile::tempdir()?;
    hkt_track::simulate::write_sequence(tmp.path(), &sim)?;
    let mut out = String::new();
    let mut shapes: Vec<hkt_track::hkt::Shape> = Vec::new();
    let mut c_an = Vec::new();
    let (mut t_eig, mut t_prev, mut t_ref, mut t_loc) = (vec![], vec![], vec![], vec![]);
    for i in 0..frames {
        let path = tmp.path().join(hkt_track::simulate::frame_name(i));
        let mesh = proc
            .load(&path, cfg.frames.max_vertices)
            .map_err(|e| anyhow::anyhow!("{e}"))?
            .mesh;
        let t = Instant::now();
        let c0 = cpu_ms();
        let (shape, rep) = proc
            .analyse(mesh, shapes.last())
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let total = t.elapsed().as_secs_f64() * 1e3;
        let cpu = cpu_ms() - c0;
        if i > 0 {
            t_eig.push(rep.eigen_ms);
            c_an.push(cpu);
        }
        eprintln!(
            "frame {i}: {} vertices, analyse {total:.0} ms, cpu {cpu:.0} ms (operator {:.0}, eigen {:.0}, features {:.0}), {} features",
            shape.mesh.positions.len(),
            rep.operator_ms,
            rep.eigen_ms,
            rep.features_ms,
            shape.features.len()
        );
        writeln!(out, "frame {i} features {:?}", shape.features)?;
        if i > 0 {
            let (prev, r) = (&shapes[i - 1], &shapes[0]);
            let (mp, tp) = timed(runs, || proc.match_to(&shape, prev).unwrap());
            let (mr, tr) = timed(runs, || proc.match_to(&shape, r).unwrap());
            t_prev.push(tp);
            t_ref.push(tr);
            for m in mp.iter().chain(&mr) {
                writeln!(out, "m {} {} {:?}", m.a, m.b, m.score)?;
            }
            // Reference features located on this frame, first anywhere, then (timed) near
            // where the full scan put them, as the daemon does for its tracks.
            let q = &r.features;
            let full = proc.locate(&shape, r, &mr, q, &[]);
            let unit = shape.mesh.total_area().sqrt();
            let (qs, near): (Vec<usize>, Vec<([f64; 3], f64)>) = q
                .iter()
                .zip(&full)
                .filter_map(|(&v, l)| {
                    l.as_ref()
                        .map(|l| (v, (shape.mesh.positions[l.a], 0.08 * unit)))
                })
                .unzip();
            let (ln, tl) = timed(runs, || proc.locate(&shape, r, &mr, &qs, &near));
            t_loc.push(tl);
            for l in full.iter().chain(&ln) {
                writeln!(out, "l {:?}", l.as_ref().map(|m| (m.a, m.b, m.score)))?;
            }
            eprintln!(
                "  match_prev {tp:.1} ms ({} matches), match_ref {tr:.1} ms ({}), locate_near {tl:.1} ms ({} queries)",
                mp.len(),
                mr.len(),
                qs.len()
            );
        }
        shapes.push(shape);
    }
    println!(
        "{}",
        serde_json::json!({
            "median_ms": {
                "eigen": median(t_eig),
                "analyse_cpu": median(c_an),
                "match_prev": median(t_prev),
                "match_ref": median(t_ref),
                "locate_near": median(t_loc),
            }
        })
    );
    if let Some(d) = dump {
        std::fs::write(d, out)?;
    }
    Ok(())
}
