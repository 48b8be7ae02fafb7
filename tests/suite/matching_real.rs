//! Real-data suite of the matcher (needs /work/shared/data; run with
//! `cargo test --release matching_real:: -- --ignored --nocapture`).

use crate::matching_util::*;
use hkt_track::hkt::{MatchParams, Method};

const DATA: &str = "/work/shared/data";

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

/// The mesh (`MESH`, default cgal/man.off), k (`K`, 100) and view direction (`VIEW`,
/// "0,1,0") the hand-run diagnostics use.
fn diagnostic_setup() -> (hkt_track::mesh::Mesh, usize, Vec<f64>) {
    let name = std::env::var("MESH").unwrap_or("cgal/man.off".into());
    let k: usize = std::env::var("K")
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(100);
    let view: Vec<f64> = std::env::var("VIEW")
        .unwrap_or("0,1,0".into())
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    (load(&format!("{DATA}/{name}")), k, view)
}

#[test]
#[ignore]
fn diagnose() {
    let (full, k, view) = diagnostic_setup();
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
            assert!(
                s.matches == 0 || s.precision5 >= sn.precision5,
                "hkt {s:?} nn {sn:?}"
            );
        }
    }
}

/// Measures how the scan boundary distorts the HKS: partial vs full at the same physical
/// time, by distance to the boundary in units of sqrt(t).
#[test]
#[ignore]
fn hks_boundary_distortion() {
    let (full, k, view) = diagnostic_setup();
    let part = single_view(&full, [view[0], view[1], view[2]]);
    let nf = hkt_track::features::NormalSpectrum::new(&full, &spectrum_of(&full, k));
    let sp = spectrum_of(&part, k);
    let np = hkt_track::features::NormalSpectrum::new(&part, &sp);
    // The boundary-corrected (mixed Neumann/Dirichlet) HKS, features::boundary.
    let (dp, _) = hkt_track::features::boundary::solve_dirichlet(
        &part,
        &hkt_track::spectrum::EigenParams {
            k,
            ..Default::default()
        },
    )
    .unwrap()
    .expect("a partial scan has a boundary");
    let nm = hkt_track::features::NormalSpectrum::mixed(&part, &sp, &dp);
    let ratio = full.total_area() / part.total_area();
    let taus = [0.001, 0.002, 0.005, 0.01];
    let hf = hkt_track::features::hks(&nf, &taus);
    let taus_p: Vec<f64> = taus.iter().map(|t| t * ratio).collect();
    let hp = hkt_track::features::hks(&np, &taus_p);
    let hm = hkt_track::features::hks(&nm, &taus_p);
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
        let mut buckets = [(0.0, 0usize); 8];
        let mut mixed = [(0.0, 0usize); 8];
        for v in 0..part.vertex_count() {
            let r = bd[v] / st;
            let b = ((r / 0.5) as usize).min(7);
            let full = hf[part.source_index[v] as usize * 4 + i];
            buckets[b].0 += (hp[v * 4 + i] / full).ln().abs();
            buckets[b].1 += 1;
            mixed[b].0 += (hm[v * 4 + i].max(1e-300) / full).ln().abs();
            mixed[b].1 += 1;
        }
        let mean_of = |t: &[(f64, usize); 8], b: usize| t[b].0 / t[b].1.max(1) as f64;
        println!(
            "tau {tau}: mixed (Neumann + Dirichlet) by boundary distance / sqrt(t): {:?}",
            (0..8)
                .map(|b| (b as f64 * 0.5, (mean_of(&mixed, b) * 1e3).round() / 1e3))
                .collect::<Vec<_>>()
        );
        // The correction (features::boundary) must cut the distortion near the boundary,
        // where features now may sit: measured on a body capture 0.52-0.79 -> 0.09-0.13
        // at 0.5-1 sqrt(t).
        if tau == 0.002 {
            for b in [1, 2] {
                assert!(
                    mean_of(&mixed, b) < 0.5 * mean_of(&buckets, b),
                    "bucket {b}: mixed {} vs Neumann {}",
                    mean_of(&mixed, b),
                    mean_of(&buckets, b)
                );
            }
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
        // At tau = 0.002 (resolved by k = 300): right at the boundary the HKS is off by a
        // factor of about e (measured |ln| 0.96 on man.off seen from above), and the
        // distortion falls with the distance: 0.62 at 0.5 sqrt(t), 0.32 at 1, 0.16 at 1.5,
        // 0.10 at 2 -- hence the feature margin of 1.5 sqrt(t). (An earlier claim of "a few
        // percent at 1.5 sqrt(t)" did not hold on this view: it is about 15 %.)
        if tau == 0.002 {
            let mean = |b: usize| buckets[b].0 / buckets[b].1.max(1) as f64;
            let near = mean(0);
            assert!(buckets[3].1 > 0 && near > 0.3, "{s:?}");
            assert!(mean(3) < near / 5.0 && mean(3) < 0.2, "{s:?}");
            // Monotone decay over the populated buckets out to 2 sqrt(t).
            assert!(
                (0..4).all(|b| mean(b + 1) < mean(b)),
                "distortion does not fall with boundary distance: {s:?}"
            );
        }
    }
}

/// Half of the body (cut across the height, 52 % of the area, 9.9k of 12.3k vertices),
/// shuffled and scaled 1.7x, against the complete body: the partial targets.
#[test]
#[ignore]
fn body_half_cut_meets_targets() {
    let full = load(&format!("{DATA}/makehuman/notoes.obj"));
    let (lo, hi) = full.bounding_box().unwrap();
    let ext = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
    let part = shuffled(
        &scaled(&half_space(&full, [0.0, 1.0, 0.0], -0.1 * ext), 1.7),
        7,
    );
    for one_level in [true, false] {
        let p = MatchParams {
            one_level,
            ..MatchParams::default()
        };
        let (sa, sb, m) = run_pair(&full, &part, 200, &p);
        let s = score(&full, &sa, &sb, &m);
        let nn = MatchParams {
            method: Method::HksNn,
            ..p.clone()
        };
        let sn = score(
            &full,
            &sa,
            &sb,
            &hkt_track::hkt::match_shapes(&sa, &sb, &nn).unwrap(),
        );
        println!(
            "one_level {one_level}: hkt {s:?}\n  hks-nn {sn:?}\n  stats {:?}",
            m.stats
        );
        assert!(s.precision5 >= 0.9 && s.hallucinated <= 0.05, "{s:?}");
        assert!(s.matches >= if one_level { 40 } else { 30 }, "{s:?}");
        assert!(sn.precision5 < 0.5, "{sn:?}");
    }
}

/// Complete body against a shuffled, rescaled (0.5x) copy: full-to-full target.
#[test]
#[ignore]
fn body_full_to_full() {
    let full = load(&format!("{DATA}/cgal/man.off"));
    let b = shuffled(&scaled(&full, 0.5), 3);
    let (sa, sb, m) = run_pair(&full, &b, 200, &MatchParams::default());
    let s = score(&full, &sa, &sb, &m);
    println!("{s:?}");
    assert!(s.precision5 >= 0.97 && s.matches >= 40, "{s:?}");
}

/// Left-right flips on a nearly mirror-symmetric body (MakeHuman, symmetric about x = 0):
/// a match is a flip when B's point lies at the mirror image of A's point (and not at
/// A's point). Plain HKT vs the orientation-aware tensor on the half-cut pair.
#[test]
#[ignore]
fn body_left_right_flips_are_gone() {
    let full = load(&format!("{DATA}/makehuman/notoes.obj"));
    let (lo, hi) = full.bounding_box().unwrap();
    let ext = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
    let cx = 0.5 * (lo[0] + hi[0]);
    let part = shuffled(&half_space(&full, [0.0, 1.0, 0.0], -0.1 * ext), 9);
    let unit = full.total_area().sqrt();
    let flips = |ow: f64| {
        let p = MatchParams {
            orientation_weight: ow,
            one_level: true,
            ..MatchParams::default()
        };
        let (sa, sb, m) = run_pair(&full, &part, 200, &p);
        let mut f = 0;
        for x in &m.matches {
            let pa = full.positions[sa.mesh.source_index[x.a] as usize];
            let pb = full.positions[sb.mesh.source_index[x.b] as usize];
            let mirror = [2.0 * cx - pa[0], pa[1], pa[2]];
            if hkt_track::mesh::dist(pb, mirror) / unit < 0.05
                && hkt_track::mesh::dist(pb, pa) / unit > 0.05
            {
                f += 1;
            }
        }
        (f, m.matches.len())
    };
    let (fp, np) = flips(0.0);
    let (fa, na) = flips(MatchParams::default().orientation_weight);
    println!("plain: {fp} flips of {np}; orientation-aware: {fa} flips of {na}");
    assert!(
        fa == 0 || (fa as f64) < 0.5 * fp as f64,
        "aware {fa} / plain {fp}"
    );
    assert!(fa as f64 <= 0.02 * na as f64, "{fa} flips of {na}");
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

/// Where `prepare_shape`'s time goes (prints; asserts only that the pieces ran).
#[test]
#[ignore]
fn prepare_profile() {
    let full = load(&format!("{DATA}/makehuman/notoes.obj"));
    let spec = spectrum_of(&full, 200);
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let ns = hkt_track::features::NormalSpectrum::new(&full, &spec);
        let t1 = t.elapsed().as_secs_f64() * 1e3;
        let (taus, _) = hkt_track::features::extended_times(&Default::default());
        let t = std::time::Instant::now();
        let h = hkt_track::features::hks(&ns, &taus);
        let t2 = t.elapsed().as_secs_f64() * 1e3;
        println!("normalise {t1:.1} ms, hks {t2:.1} ms ({} values)", h.len());
        assert_eq!(h.len(), full.vertex_count() * taus.len());
    }
}
