//! Time-shift and repeatability diagnosis on evaluation pairs: the scans' areas, the
//! estimated log-time shift against the area ratio, and for the true feature pairs
//! (A feature with a B feature within 5 % of sqrt(area) on the target) the HKS rank of
//! the true partner and the agreement of diffusion distances in physical units.
//!
//! ```text
//! cargo run --release --example diag_shift -- [PAIR ...]
//! ```

use hkt_track::eval::geodesic::GeodesicSolver;
use hkt_track::eval::pairs::{build_pair, Library, PairParams};
use hkt_track::eval::SurfacePoint;
use hkt_track::features::boundary::spectra_for;
use hkt_track::hkt::{self, points, tensor, MatchParams, Shape};
use hkt_track::spectrum::EigenParams;

fn main() -> anyhow::Result<()> {
    let names: Vec<String> = std::env::args().skip(1).collect();
    let mut lib = Library::new(std::path::Path::new("/work/shared/data"));
    let ep = EigenParams::default();
    for name in names {
        let pair = build_pair(&name, &mut lib, &PairParams::default())?;
        let p = MatchParams::default();
        let (sa, da) = spectra_for(&pair.a, &ep, &p.features)?;
        let (sb, db) = spectra_for(&pair.b, &ep, &p.features)?;
        let solver = GeodesicSolver::new(&pair.target.mesh)?;
        let sqrt_t = pair.target.mesh.total_area().sqrt();
        let a = hkt::prepare_shape_mixed(pair.a.clone(), sa, da, &p)?;
        let b = hkt::prepare_shape_mixed(pair.b.clone(), sb, db, &p)?;
        let src = |s: &Shape, v: usize| s.mesh.source_index[v] as usize;
        let step = (a.taus[1] / a.taus[0]).ln();
        let ideal = (a.area / b.area).ln();
        let (half, med) = tensor::estimate_shift(&a.points, &b.points);
        println!(
            "== {name}: area A {:.4} B {:.4} (target {:.4}); ideal shift ln(A_A/A_B) = {:.3} = {:.2} half-steps; estimated {} half-steps = {:.3} (median {:.4})",
            a.area,
            b.area,
            sqrt_t * sqrt_t,
            ideal,
            2.0 * ideal / step,
            half,
            0.5 * half as f64 * step,
            med
        );
        // True pairs.
        let srcs: Vec<SurfacePoint> = a
            .features
            .iter()
            .map(|&v| pair.truth_a[src(&a, v)])
            .collect();
        let d = solver.distances_from_points(&srcs);
        let mut truth: Vec<(usize, usize)> = Vec::new();
        for (i, _) in a.features.iter().enumerate() {
            let (j, best) = b
                .features
                .iter()
                .enumerate()
                .map(|(j, &w)| {
                    (
                        j,
                        pair.truth_b[src(&b, w)].interpolate(|u| d[i][u]) / sqrt_t,
                    )
                })
                .fold(
                    (usize::MAX, f64::INFINITY),
                    |x, y| if y.1 < x.1 { y } else { x },
                );
            if best <= 0.05 {
                truth.push((i, j));
            }
        }
        println!("  true pairs {}", truth.len());
        let margin = a.points.core.start.min(a.points.nt - a.points.core.end) as i32;
        for upto in [4usize, 6, 8, 10, 12] {
            let mut pa = a.points.clone();
            let mut pb = b.points.clone();
            let cap = pa.core.start + upto;
            for l in pa.limit.iter_mut().chain(pb.limit.iter_mut()) {
                *l = (*l).min(cap);
            }
            let mut line = String::new();
            for h in [-4, -2, 0, 1, 2, 4, 6] {
                let mut top6 = 0;
                for &(i, j) in &truth {
                    let dj = points::point_sqdist(&pa, i, &pb, j, h);
                    let r = (0..pb.len())
                        .filter(|&k| points::point_sqdist(&pa, i, &pb, k, h) < dj)
                        .count();
                    let rb = (0..pa.len())
                        .filter(|&k| points::point_sqdist(&pa, k, &pb, j, h) < dj)
                        .count();
                    if r < 6 || rb < 6 {
                        top6 += 1;
                    }
                }
                line += &format!(" h{h}:{top6}");
            }
            println!("  times up to core+{upto}: top-6 either way{line}");
        }
        for h in -2 * margin..=2 * margin {
            let mut ranks = Vec::new();
            for &(i, j) in &truth {
                let dj = points::point_sqdist(&a.points, i, &b.points, j, h);
                let r = (0..b.points.len())
                    .filter(|&k| points::point_sqdist(&a.points, i, &b.points, k, h) < dj)
                    .count();
                let rb = (0..a.points.len())
                    .filter(|&k| points::point_sqdist(&a.points, k, &b.points, j, h) < dj)
                    .count();
                ranks.push((r, rb));
            }
            let top6 = ranks.iter().filter(|r| r.0 < 6 || r.1 < 6).count();
            let top1 = ranks.iter().filter(|r| r.0 < 1).count();
            println!(
                "  shift {h:>3} half-steps: true partner top-6 (either way) {top6}, top-1 {top1}"
            );
        }
        // Diffusion distances in physical units for true pairs.
        for &tau in &[0.003, 0.006, 0.01, 0.02] {
            for (label, s) in [
                ("est", 0.5 * half as f64 * step),
                ("ideal", ideal),
                ("zero", 0.0),
            ] {
                let pa = a.points.at_time(tau, p.eps_h);
                let pb = b.points.at_time(tau * s.exp(), p.eps_h);
                let mut ratios = Vec::new();
                let mut geo = Vec::new();
                for x in 0..truth.len() {
                    for y in x + 1..truth.len() {
                        let (i, j) = truth[x];
                        let (k, l) = truth[y];
                        let d_a = pa.d(i, k) * a.area.sqrt();
                        let d_b = pb.d(j, l) * b.area.sqrt();
                        if d_a.is_finite() && d_b.is_finite() {
                            ratios.push(d_b / d_a);
                            let g = srcs[k].interpolate(|u| d[i][u]);
                            geo.push((d_a / g, d_b / g));
                        }
                    }
                }
                ratios.sort_by(|x, y| x.total_cmp(y));
                let q = |f: f64| {
                    ratios
                        .get(((ratios.len() as f64 - 1.0) * f) as usize)
                        .copied()
                        .unwrap_or(f64::NAN)
                };
                let ga: f64 = geo.iter().map(|x| x.0).sum::<f64>() / geo.len().max(1) as f64;
                let gb: f64 = geo.iter().map(|x| x.1).sum::<f64>() / geo.len().max(1) as f64;
                println!(
                    "  tau {tau} shift {label:<5}: pairs {:>4} dB/dA q10 {:.3} q50 {:.3} q90 {:.3}; mean dA/geo {:.3} dB/geo {:.3}",
                    ratios.len(), q(0.1), q(0.5), q(0.9), ga, gb
                );
            }
        }
    }
    Ok(())
}
