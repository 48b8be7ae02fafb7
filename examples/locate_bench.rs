//! How well [`hkt::locate`] finds reference points on later frames, against matching
//! detected features: a simulated single-view dance (1 % depth noise), frame 0 as the
//! reference, later frames at several gaps. For each gap it matches the frame to the
//! reference, locates every reference feature on the frame from those matches, and
//! scores both against the simulator's truth (distance on the rest template, units of its
//! sqrt(area); correct within 5 %). Prints one JSON object per gap.
//!
//! `--chain N` instead follows every reference feature frame to frame for N frames (each
//! frame located from its matches to the previous one) and prints how far the chain has
//! drifted; `--reanchor` re-locates the chain from the reference every frame, `--sub`
//! chains sub-vertex blends ([`hkt_track::hkt::locate::Located::peak`]) instead of vertices.
//! Measured (10k vertices, 10 fps, end of session 3): gap 1 locates 55 of 57 reference
//! features within 5 % (median error 0.8 % of sqrt(area)), while the nearest detected
//! feature is a median 1.5 % away (2.9 / 3.1 / 3.6 % at gaps 5 / 10 / 20); a chain drifted
//! to a median 2.4 % after 10 frames and 4-5 % after 30 with or without either option
//! (measured earlier in the session), which is why the tracker locates its points from the
//! reference every frame rather than chaining them.
//!
//! `cargo run --release --example locate_bench [-- --resolution 328 --gaps 1,5,15,30]`
//! (knobs: `--tau --sigma --min-fraction --locality --max-spread`)

use hkt_track::config::Config;
use hkt_track::daemon::processor::{FrameProcessor, HktProcessor};
use hkt_track::hkt::locate::{locate, locate_points, LocateParams};
use hkt_track::hkt::{self, Shape};
use hkt_track::mesh::{dist, Mesh};
use hkt_track::simulate::{CaptureParams, Motion, SimParams, Simulator};
use std::time::Instant;

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let resolution: usize = arg(&args, "--resolution").map_or(Ok(328), |s| s.parse())?;
    let gaps: Vec<usize> = arg(&args, "--gaps")
        .unwrap_or_else(|| "1,5,15,30".into())
        .split(',')
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    let lp = LocateParams {
        sigma: arg(&args, "--sigma").map_or(Ok(0.03), |s| s.parse())?,
        tau: arg(&args, "--tau").map_or(Ok(0.02), |s| s.parse())?,
        min_fraction: arg(&args, "--min-fraction").map_or(Ok(0.5), |s| s.parse())?,
        locality: arg(&args, "--locality").map_or(Ok(0.0), |s| s.parse())?,
        max_spread: arg(&args, "--max-spread").map_or(Ok(0.0), |s| s.parse())?,
        ..LocateParams::default()
    };
    let sim = Simulator::new(SimParams {
        frames: gaps.iter().max().copied().unwrap_or(1) + 1,
        fps: 10.0,
        motion: Motion::Dance { seed: 0 },
        capture: CaptureParams {
            resolution,
            noise_edge: 0.01,
            ..CaptureParams::default()
        },
        ..SimParams::default()
    })?;
    let template: &Mesh = sim.body.template();
    let unit = template.total_area().sqrt();
    let cfg = Config::default();
    let proc = HktProcessor::from_config(&cfg);
    let prepare = |i: usize| -> anyhow::Result<(Shape, Vec<[f64; 3]>)> {
        let f = sim.frame(i);
        let truth: Vec<[f64; 3]> = f.capture.truth.iter().map(|p| p.on(template)).collect();
        let (shape, _) = proc
            .analyse(f.capture.mesh.clone(), None)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok((shape, truth))
    };
    // Truth is per vertex of the file; the shape's mesh is cleaned, so go through
    // source_index.
    let truth_of = |s: &Shape, t: &[[f64; 3]], v: usize| t[s.mesh.source_index[v] as usize];
    let (r, rt) = prepare(0)?;
    if let Some(n) = arg(&args, "--chain") {
        let n: usize = n.parse()?;
        let reanchor = args.iter().any(|a| a == "--reanchor");
        // Every reference feature followed frame to frame: located on frame i from the
        // matches of frame i to frame i-1, starting at the reference.
        let sub = args.iter().any(|a| a == "--sub");
        let mut pts: Vec<Option<usize>> = r.features.iter().map(|&v| Some(v)).collect();
        let mut blends: Vec<Vec<(usize, f64)>> =
            r.features.iter().map(|&v| vec![(v, 1.0)]).collect();
        let (mut prev, mut pt) = (r.clone(), rt.clone());
        for i in 1..n {
            let (c, ct) = prepare(i)?;
            let m = hkt::match_shapes(&c, &prev, &proc.matching)?;
            let landmarks: Vec<(usize, usize)> = m.matches.iter().map(|x| (x.b, x.a)).collect();
            let alive: Vec<usize> = (0..pts.len()).filter(|&k| pts[k].is_some()).collect();
            let q: Vec<Vec<(usize, f64)>> = alive
                .iter()
                .map(|&k| {
                    if sub {
                        blends[k].clone()
                    } else {
                        vec![(pts[k].unwrap(), 1.0)]
                    }
                })
                .collect();
            let loc = locate_points(&prev, &c, &landmarks, &q, &lp);
            let mut next: Vec<Option<usize>> = vec![None; pts.len()];
            for (j, &k) in alive.iter().enumerate() {
                next[k] = loc[j].as_ref().map(|l| l.vertex);
                if let Some(l) = &loc[j] {
                    blends[k] = l.peak.clone();
                }
            }
            if reanchor {
                let mr = hkt::match_shapes(&c, &r, &proc.matching)?;
                let mut lm: Vec<(usize, usize)> = mr.matches.iter().map(|x| (x.b, x.a)).collect();
                for (k, x) in next.iter().enumerate() {
                    if let Some(x) = x {
                        lm.push((r.features[k], *x));
                    }
                }
                let loc = locate(&r, &c, &lm, &r.features, &lp);
                for (k, l) in loc.iter().enumerate() {
                    if let Some(l) = l {
                        next[k] = Some(l.vertex);
                    }
                }
            }
            pts = next;
            let errs: Vec<f64> = pts
                .iter()
                .enumerate()
                .filter_map(|(k, x)| {
                    x.map(|v| dist(truth_of(&c, &ct, v), truth_of(&r, &rt, r.features[k])) / unit)
                })
                .collect();
            let ok = errs.iter().filter(|&&e| e <= 0.05).count();
            let mut e2 = errs.clone();
            e2.sort_by(|a, b| a.total_cmp(b));
            println!(
                "frame {i}: matches {} alive {} correct {} median error {:.4}",
                m.matches.len(),
                errs.len(),
                ok,
                e2.get(e2.len() / 2).copied().unwrap_or(f64::NAN)
            );
            prev = c;
            pt = ct;
        }
        let _ = pt;
        return Ok(());
    }
    for &g in &gaps {
        let (c, ct) = prepare(g)?;
        let m = hkt::match_shapes(&c, &r, &proc.matching)?;
        let ok = |cv: usize, rv: usize| {
            dist(truth_of(&c, &ct, cv), truth_of(&r, &rt, rv)) / unit <= 0.05
        };
        let matched_ok = m.matches.iter().filter(|x| ok(x.a, x.b)).count();
        let landmarks: Vec<(usize, usize)> = m.matches.iter().map(|x| (x.b, x.a)).collect();
        let t = Instant::now();
        let loc = locate(&r, &c, &landmarks, &r.features, &lp);
        let locate_ms = t.elapsed().as_secs_f64() * 1e3;
        // A reference feature "is visible" on the frame when some frame vertex lies within
        // 5 % of its true point.
        let visible: Vec<bool> = r
            .features
            .iter()
            .map(|&rv| {
                let p = truth_of(&r, &rt, rv);
                (0..c.mesh.vertex_count()).any(|v| dist(truth_of(&c, &ct, v), p) / unit <= 0.05)
            })
            .collect();
        let mut floor: Vec<f64> = r
            .features
            .iter()
            .map(|&rv| {
                let p = truth_of(&r, &rt, rv);
                (0..c.mesh.vertex_count())
                    .map(|v| dist(truth_of(&c, &ct, v), p) / unit)
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        floor.sort_by(|a, b| a.total_cmp(b));
        // How far the frame's nearest *detected feature* is from each reference feature's
        // true point (what a tracker that follows detected features can do at best).
        let mut nearest_feature: Vec<f64> = r
            .features
            .iter()
            .map(|&rv| {
                let p = truth_of(&r, &rt, rv);
                c.features
                    .iter()
                    .map(|&v| dist(truth_of(&c, &ct, v), p) / unit)
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        nearest_feature.sort_by(|a, b| a.total_cmp(b));
        let mut errs = Vec::new();
        let (mut located, mut correct, mut located_invisible) = (0, 0, 0);
        for (k, l) in loc.iter().enumerate() {
            if let Some(l) = l {
                located += 1;
                let e = dist(
                    truth_of(&c, &ct, l.vertex),
                    truth_of(&r, &rt, r.features[k]),
                ) / unit;
                errs.push(e);
                if e <= 0.05 {
                    correct += 1;
                }
                if !visible[k] {
                    located_invisible += 1;
                }
            }
        }
        errs.sort_by(|a, b| a.total_cmp(b));
        let med = errs.get(errs.len() / 2).copied().unwrap_or(f64::NAN);
        println!(
            "{}",
            serde_json::json!({
                "gap": g,
                "reference_features": r.features.len(),
                "visible": visible.iter().filter(|&&v| v).count(),
                "matches": m.matches.len(),
                "matches_correct": matched_ok,
                "located": located,
                "located_correct": correct,
                "located_not_visible": located_invisible,
                "located_median_error": med,
                "nearest_vertex_median": floor[floor.len() / 2],
                "nearest_feature_median": nearest_feature[nearest_feature.len() / 2],
                "locate_ms": locate_ms,
            })
        );
    }
    Ok(())
}
