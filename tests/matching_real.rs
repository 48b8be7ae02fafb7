//! Real-data suite of the matcher (needs /work/shared/data; run with
//! `cargo test --release --test matching_real -- --ignored --nocapture`).

mod matching_util;
use hkt_track::hkt::{MatchParams, Method};
use matching_util::*;

const DATA: &str = "/work/shared/data";

fn report(
    name: &str,
    full: &hkt_track::mesh::Mesh,
    a: &hkt_track::mesh::Mesh,
    b: &hkt_track::mesh::Mesh,
    k: usize,
    p: &MatchParams,
) -> Score {
    let (sa, sb, m) = run_pair(a, b, k, p);
    let s = score(full, &sa, &sb, &m);
    println!(
        "{name}: V {} / {}, F {} / {}, matches {}, correct5 {}, p5 {:.3}, p10 {:.3}, hall {:.3}, err {:.4} | shift {:.2} feats {:?} var {} tri {} nnz {} disc {} two {} ms {:.1}/{:.1}/{:.1}/{:.1}",
        a.vertex_count(), b.vertex_count(), sa.features.len(), sb.features.len(),
        s.matches, s.correct5, s.precision5, s.precision10, s.hallucinated, s.mean_error, m.stats.log_time_shift, m.stats.features, m.stats.variables, m.stats.triangles, m.stats.nnz, m.stats.discretised, m.stats.two_level, m.stats.upper_ms, m.stats.tensor_ms, m.stats.power_ms, m.stats.discretise_ms
    );
    s
}

#[test]
#[ignore]
fn explore() {
    let name = std::env::var("MESH").unwrap_or("cgal/hand.off".into());
    let k: usize = std::env::var("K")
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(100);
    let full = load(&format!("{DATA}/{name}"));
    let view: Vec<f64> = std::env::var("VIEW")
        .unwrap_or("0,1,0".into())
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let part = make_part(&full, [view[0], view[1], view[2]]);
    println!(
        "visible {:.3}",
        part.vertex_count() as f64 / full.vertex_count() as f64
    );
    for (lbl, method, one) in [
        ("hkt2", Method::Hkt, false),
        ("hkt1", Method::Hkt, true),
        ("nn", Method::HksNn, true),
    ] {
        let base: MatchParams =
            serde_json::from_str(&std::env::var("PARAMS").unwrap_or("{}".into())).unwrap();
        let p = MatchParams {
            method,
            one_level: one,
            ..base
        };
        report(&format!("{lbl} full->part"), &full, &full, &part, k, &p);
        report(&format!("{lbl} part->full"), &full, &part, &full, k, &p);
        report(
            &format!("{lbl} full->full"),
            &full,
            &full,
            &shuffled(&full, 3),
            k,
            &p,
        );
    }
}

/// Diagnostics: how many A features have a true counterpart among B's features, and the
/// rank of that counterpart in A's HKS candidate list.
fn oracle(
    full: &hkt_track::mesh::Mesh,
    sa: &hkt_track::hkt::Shape,
    sb: &hkt_track::hkt::Shape,
    shift: f64,
) {
    let unit = full.total_area().sqrt();
    let step = (sa.taus[1] / sa.taus[0]).ln();
    let half = (shift / (0.5 * step)).round() as i32;
    let lists = hkt_track::hkt::tensor::nearest_candidates(
        &sa.points,
        &sb.points,
        sb.points.len(),
        half,
        |_, _| true,
    );
    let mut ranks = Vec::new();
    for (i, &va) in sa.features.iter().enumerate() {
        let pa = full.positions[sa.mesh.source_index[va] as usize];
        let best = sb
            .features
            .iter()
            .enumerate()
            .map(|(j, &vb)| {
                (
                    hkt_track::mesh::dist(pa, full.positions[sb.mesh.source_index[vb] as usize])
                        / unit,
                    j,
                )
            })
            .min_by(|x, y| x.0.total_cmp(&y.0));
        if let Some((d, j)) = best {
            if d <= 0.05 {
                ranks.push(lists[i].iter().position(|&x| x == j).unwrap_or(999));
            }
        }
    }
    ranks.sort();
    let within = |k: usize| ranks.iter().filter(|&&r| r < k).count();
    println!("  oracle: {} of {} A-features have a B counterpart; rank<1: {}, <3: {}, <6: {}, <10: {}, <20: {}",
        ranks.len(), sa.features.len(), within(1), within(3), within(6), within(10), within(20));
}

#[test]
#[ignore]
fn diagnose() {
    let name = std::env::var("MESH").unwrap_or("cgal/man.off".into());
    let k: usize = std::env::var("K")
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(100);
    let full = load(&format!("{DATA}/{name}"));
    let view: Vec<f64> = std::env::var("VIEW")
        .unwrap_or("0,1,0".into())
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let part = make_part(&full, [view[0], view[1], view[2]]);
    println!(
        "visible {:.3}",
        part.vertex_count() as f64 / full.vertex_count() as f64
    );
    {
        let g = hkt_track::features::Graph::new(&part);
        let bd = hkt_track::features::boundary_distance(&part, &g);
        let u = part.total_area().sqrt();
        let mut q: Vec<f64> = bd.iter().map(|x| x / u).collect();
        q.sort_by(|a, b| a.total_cmp(b));
        let nb = hkt_track::features::boundary_vertices(&part).len();
        println!("  part: {} boundary vertices; bdist/sqrtA quantiles 50% {:.3} 90% {:.3} max {:.3}; area ratio {:.3}",
            nb, q[q.len() / 2], q[q.len() * 9 / 10], q[q.len() - 1], part.total_area() / (1.7f64.powi(2) * full.total_area()));
    }
    let base: MatchParams =
        serde_json::from_str(&std::env::var("PARAMS").unwrap_or("{}".into())).unwrap();
    for one in [true, false] {
        let p = MatchParams {
            one_level: one,
            ..base.clone()
        };
        for (lbl, a, b) in [("full->part", &full, &part), ("part->full", &part, &full)] {
            let (sa, sb, m) = run_pair(a, b, k, &p);
            let s = score(&full, &sa, &sb, &m);
            println!("{lbl} one={one}: feats {}/{}, matches {}, correct5 {}, p5 {:.3}, hall {:.3}, shift {:.2}, disc {}, two {} centres {:?}",
                sa.features.len(), sb.features.len(), s.matches, s.correct5, s.precision5, s.hallucinated, m.stats.log_time_shift, m.stats.discretised, m.stats.two_level, m.stats.centres);
            oracle(&full, &sa, &sb, m.stats.log_time_shift);
            let p_nn = MatchParams {
                method: Method::HksNn,
                ..p.clone()
            };
            let mn = hkt_track::hkt::match_shapes(&sa, &sb, &p_nn).unwrap();
            let sn = score(&full, &sa, &sb, &mn);
            println!(
                "  hks-nn: matches {}, p5 {:.3}, hall {:.3}",
                sn.matches, sn.precision5, sn.hallucinated
            );
        }
    }
}

/// Measures how the scan boundary distorts the HKS: partial vs full at the same physical
/// time, by distance to the boundary in units of sqrt(t).
#[test]
#[ignore]
fn hks_boundary_distortion() {
    let name = std::env::var("MESH").unwrap_or("cgal/man.off".into());
    let k: usize = std::env::var("K")
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(100);
    let full = load(&format!("{DATA}/{name}"));
    let view: Vec<f64> = std::env::var("VIEW")
        .unwrap_or("0,1,0".into())
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let part = single_view(&full, [view[0], view[1], view[2]]);
    let nf = hkt_track::features::NormalSpectrum::new(&full, &spectrum_of(&full, k));
    let np = hkt_track::features::NormalSpectrum::new(&part, &spectrum_of(&part, k));
    let ratio = full.total_area() / part.total_area();
    let taus = [0.001, 0.002, 0.005, 0.01];
    let hf = hkt_track::features::hks(&nf, &taus);
    let taus_p: Vec<f64> = taus.iter().map(|t| t * ratio).collect();
    let hp = hkt_track::features::hks(&np, &taus_p);
    let g = hkt_track::features::Graph::new(&part);
    let minp: f64 = std::env::var("MINP")
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(0.0);
    let bd =
        hkt_track::features::boundary_distance_min_loop(&part, &g, minp * full.total_area().sqrt());
    let loops = hkt_track::features::boundary_loops(&part);
    let u = full.total_area().sqrt();
    let mut ls: Vec<f64> = loops.iter().map(|l| l.1 / u).collect();
    ls.sort_by(|a, b| b.total_cmp(a));
    println!(
        "{} loops, perimeters/sqrtA: {:?}",
        ls.len(),
        &ls[..ls.len().min(30)]
    );
    let ua = full.total_area();
    for (i, &tau) in taus.iter().enumerate() {
        let st = (tau * ua).sqrt();
        let mut buckets = vec![(0.0, 0usize); 8];
        for v in 0..part.vertex_count() {
            let r = bd[v] / st;
            let b = ((r / 0.5) as usize).min(7);
            let e = (hp[v * 4 + i] / hf[part.source_index[v] as usize * 4 + i])
                .ln()
                .abs();
            buckets[b].0 += e;
            buckets[b].1 += 1;
        }
        let s: Vec<String> = buckets
            .iter()
            .enumerate()
            .map(|(b, (e, c))| {
                format!(
                    "[{:.1}:{:.3} n{}]",
                    b as f64 * 0.5,
                    e / (*c).max(1) as f64,
                    c
                )
            })
            .collect();
        println!(
            "tau {tau}: mean |ln(hks_part/hks_full)| by boundary distance / sqrt(t): {}",
            s.join(" ")
        );
    }
}

#[test]
#[ignore]
fn visibility() {
    let name = std::env::var("MESH").unwrap_or("cgal/man.off".into());
    let full = load(&format!("{DATA}/{name}"));
    let px: f64 = std::env::var("PX")
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(0.5);
    let dt: f64 = std::env::var("DT")
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(1.0);
    for d in [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0]] {
        let vp = hkt_track::eval::perturb::ViewParams {
            direction: d,
            pixel_rel: px,
            depth_tol_rel: dt,
            ..Default::default()
        };
        let vis = hkt_track::eval::perturb::visible_vertices(&full, &vp);
        let (part, _) = hkt_track::eval::perturb::visible_part(&full, &vp);
        let lc = if std::env::var("MINE").is_ok() {
            single_view_faces(&full, d, 300)
        } else {
            drop_small_components(&part, 0.02)
        };
        let nb = hkt_track::features::boundary_vertices(&lc).len();
        println!("{d:?}: boundary vertices of lc {nb}, visible vertices {:.3}, part {:.3}, largest component {:.3}", vis.iter().filter(|&&x| x).count() as f64 / full.vertex_count() as f64,
            part.vertex_count() as f64 / full.vertex_count() as f64, lc.vertex_count() as f64 / full.vertex_count() as f64);
    }
}

/// The partial copy used by the exploratory runs: `CUT=offset` (a half-space cut at
/// `offset * extent` along the view direction) or the single-view camera; shuffled and
/// scaled by 1.7.
fn make_part(full: &hkt_track::mesh::Mesh, view: [f64; 3]) -> hkt_track::mesh::Mesh {
    let p = if let Ok(c) = std::env::var("CUT") {
        let off: f64 = c.parse().unwrap();
        let (lo, hi) = full.bounding_box().unwrap();
        let ext = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
        half_space(full, view, off * ext)
    } else {
        single_view(full, view)
    };
    shuffled(&scaled(&p, 1.7), 7)
}
