//! Stage-by-stage diagnosis of the matcher on evaluation pairs: the tensor's verified
//! matches, after growth, after relocation, for two-level and one-level, each scored
//! against ground truth; plus, per A feature with a true partner among B's features,
//! whether the upper level allows its cluster pair.
//!
//! ```text
//! cargo run --release --example diag_match -- [PAIR ...]
//! ```

use hkt_track::eval::geodesic::GeodesicSolver;
use hkt_track::eval::metrics::score_matching;
use hkt_track::eval::pairs::{build_pair, Library, PairParams};
use hkt_track::eval::SurfacePoint;
use hkt_track::features::boundary::spectra_for;
use hkt_track::hkt::{self, MatchParams, Shape};
use hkt_track::spectrum::EigenParams;

fn main() -> anyhow::Result<()> {
    let names: Vec<String> = std::env::args().skip(1).collect();
    let names = if names.is_empty() {
        vec!["partial-partial".to_string(), "james".to_string()]
    } else {
        names
    };
    let mut lib = Library::new(std::path::Path::new("/work/shared/data"));
    let ep = EigenParams::default();
    for name in names {
        let pair = build_pair(&name, &mut lib, &PairParams::default())?;
        let base = MatchParams::default();
        let (sa, da) = spectra_for(&pair.a, &ep, &base.features)?;
        let (sb, db) = spectra_for(&pair.b, &ep, &base.features)?;
        let solver = GeodesicSolver::new(&pair.target.mesh)?;
        let sqrt_area = pair.target.mesh.total_area().sqrt();
        for one_level in [false, true] {
            let p = MatchParams {
                one_level,
                ..base.clone()
            };
            let a = hkt::prepare_shape_mixed(pair.a.clone(), sa.clone(), da.clone(), &p)?;
            let b = hkt::prepare_shape_mixed(pair.b.clone(), sb.clone(), db.clone(), &p)?;
            let src = |s: &Shape, v: usize| s.mesh.source_index[v] as usize;
            let score = |m: &hkt::Matching| {
                let mm: Vec<(usize, usize)> = m
                    .matches
                    .iter()
                    .map(|x| (src(&a, x.a), src(&b, x.b)))
                    .collect();
                score_matching(
                    &mm,
                    &pair.truth_a,
                    &pair.truth_b,
                    &pair.present_a,
                    &pair.target.mesh,
                    &solver,
                )
            };
            let stages = [
                (
                    "tensor",
                    MatchParams {
                        grow_rounds: 0,
                        relocate: false,
                        ..p.clone()
                    },
                ),
                (
                    "grow",
                    MatchParams {
                        relocate: false,
                        ..p.clone()
                    },
                ),
                (
                    "relocate",
                    MatchParams {
                        refine_radius: 0.0,
                        ..p.clone()
                    },
                ),
                ("refine", p.clone()),
            ];
            let mut before: std::collections::HashMap<usize, (usize, f64)> = Default::default();
            println!(
                "== {name} {} features {}/{}",
                if one_level { "1level" } else { "2level" },
                a.features.len(),
                b.features.len()
            );
            println!(
                "  centres {}/{} clusters {}/{}",
                a.centres.len(),
                b.centres.len(),
                a.cluster.len(),
                b.cluster.len()
            );
            for (label, sp) in &stages {
                let m = hkt::match_shapes(&a, &b, sp)?;
                let s = score(&m);
                println!(
                    "  {label:<9} matches {:>3} correct5 {:>3} P@5 {:.2} halluc {} eq8 {:.2} | disc {} grown {} reloc {} two_level {} centres {:?} relocate_ms {:.1} refine_ms {:.1} refined {}",
                    s.matches,
                    s.correct_5,
                    s.precision_5,
                    s.hallucinated,
                    s.eq8_mean,
                    m.stats.discretised,
                    m.stats.grown,
                    m.stats.relocated,
                    m.stats.two_level,
                    m.stats.centres,
                    m.stats.relocate_ms,
                    m.stats.refine_ms,
                    m.stats.refined
                );
                let e_bar = solver.mean_edge_length();
                let edges: Vec<f64> = s
                    .per_match_error
                    .iter()
                    .map(|e| e * sqrt_area / e_bar)
                    .collect();
                let mut sorted = edges.clone();
                sorted.sort_by(|x, y| x.total_cmp(y));
                let fb: std::collections::HashSet<usize> = b.features.iter().copied().collect();
                let (mut nf, mut sf, mut nv, mut sv) = (0, 0.0, 0, 0.0);
                for (x, e) in m.matches.iter().zip(&edges) {
                    if fb.contains(&x.b) {
                        nf += 1;
                        sf += e;
                    } else {
                        nv += 1;
                        sv += e;
                    }
                }
                println!(
                    "    error in edges: mean {:.2} median {:.2} p90 {:.2}; at B features {} mean {:.2}, elsewhere {} mean {:.2}; 5 % = {:.1} edges",
                    edges.iter().sum::<f64>() / edges.len().max(1) as f64,
                    sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN),
                    sorted.get(sorted.len() * 9 / 10).copied().unwrap_or(f64::NAN),
                    nf,
                    sf / nf.max(1) as f64,
                    nv,
                    sv / nv.max(1) as f64,
                    0.05 * sqrt_area / e_bar
                );
                if *label == "refine" || *label == "relocate" {
                    for sig in [p.locate_sigma, p.refine_sigma] {
                        let lp = hkt::locate::LocateParams {
                            tau: p.locate_tau,
                            sigma: sig,
                            min_fraction: 0.0,
                            eps_h: p.eps_h,
                            time_ratio: m.stats.log_time_shift.exp() * b.area / a.area,
                            locality: p.locate_locality,
                            max_spread: 0.0,
                            ..hkt::locate::LocateParams::default()
                        };
                        let lm: Vec<(usize, usize)> =
                            m.matches.iter().map(|x| (x.a, x.b)).collect();
                        let q: Vec<usize> = m.matches.iter().map(|x| x.a).collect();
                        let at: Vec<usize> = m.matches.iter().map(|x| x.b).collect();
                        let sh = hkt::locate::score_at(&a, &b, &lm, &q, &at, &lp);
                        let mut rows: Vec<(f64, f64)> = sh
                            .iter()
                            .zip(&edges)
                            .map(|(s, &e)| (s.unwrap_or(-1.0), e))
                            .collect();
                        rows.sort_by(|x, y| x.0.total_cmp(&y.0));
                        let txt: Vec<String> = rows
                            .iter()
                            .take(12)
                            .map(|r| format!("{:.2}/{:.1}", r.0, r.1))
                            .collect();
                        println!(
                            "    share@sigma {sig} (share/error edges, lowest 12): {}",
                            txt.join(" ")
                        );
                    }
                }
                if *label == "relocate" {
                    before = m
                        .matches
                        .iter()
                        .zip(&s.per_match_error)
                        .map(|(x, &e)| (x.a, (x.b, e)))
                        .collect();
                }
                if *label == "refine" {
                    for (x, &e) in m.matches.iter().zip(&s.per_match_error) {
                        if let Some(&(b0, e0)) = before.get(&x.a) {
                            if b0 != x.b {
                                println!(
                                    "    moved a{} b{} -> b{}: error {:.2} -> {:.2} edges",
                                    src(&a, x.a),
                                    src(&b, b0),
                                    src(&b, x.b),
                                    e0 * sqrt_area / e_bar,
                                    e * sqrt_area / e_bar
                                );
                            }
                        }
                    }
                }
                if *label == "relocate" || *label == "refine" {
                    // Eq. 8 per match, as metrics.rs computes it.
                    let pa: Vec<SurfacePoint> = m
                        .matches
                        .iter()
                        .map(|x| pair.truth_a[src(&a, x.a)])
                        .collect();
                    let pb: Vec<SurfacePoint> = m
                        .matches
                        .iter()
                        .map(|x| pair.truth_b[src(&b, x.b)])
                        .collect();
                    let dda = solver.distances_from_points(&pa);
                    let ddb = solver.distances_from_points(&pb);
                    let mut rows = Vec::new();
                    for i in 0..pa.len() {
                        let j = (0..pa.len())
                            .filter(|&j| j != i)
                            .min_by(|&x, &y| {
                                pa[x]
                                    .interpolate(|v| dda[i][v])
                                    .total_cmp(&pa[y].interpolate(|v| dda[i][v]))
                            })
                            .unwrap();
                        let d1 = pa[j].interpolate(|v| dda[i][v]);
                        let d2 = pb[j].interpolate(|v| ddb[i][v]);
                        rows.push(((d1 - d2).abs() / e_bar, i, j, d1 / e_bar, d2 / e_bar));
                    }
                    rows.sort_by(|x, y| y.0.total_cmp(&x.0));
                    let tot: f64 = rows.iter().map(|r| r.0).sum();
                    println!(
                        "    eq8 sum {:.2} over {}, top-6 share {:.2}",
                        tot,
                        rows.len(),
                        rows.iter().take(6).map(|r| r.0).sum::<f64>() / tot
                    );
                    for r in rows.iter().take(6) {
                        let (i, j) = (r.1, r.2);
                        println!("    eq8 {:.2} i{} j{} dA {:.2} dB {:.2} ei {:.2} ej {:.2} | a {} {} b {} {} | ta {:?} {:?} tb {:?} {:?} | dA(j->i) {:.2} dB(j->i) {:.2}", r.0, i, j, r.3, r.4, edges[i], edges[j],
                            src(&a, m.matches[i].a), src(&a, m.matches[j].a), src(&b, m.matches[i].b), src(&b, m.matches[j].b),
                            pa[i].verts, pa[j].verts, pb[i].verts, pb[j].verts,
                            pa[i].interpolate(|v| dda[j][v]) / e_bar, pb[i].interpolate(|v| ddb[j][v]) / e_bar);
                    }
                }
                if *label == "relocate" || *label == "tensor" {
                    let wrong: Vec<String> = m
                        .matches
                        .iter()
                        .zip(&s.per_match_error)
                        .filter(|(_, &e)| e > 0.05)
                        .map(|(x, e)| {
                            format!(
                                "a{}->b{} e={:.3} s={:.2}",
                                src(&a, x.a),
                                src(&b, x.b),
                                e,
                                x.score
                            )
                        })
                        .collect();
                    println!("    wrong: {}", wrong.join(", "));
                }
            }
            // Features of A with a true partner among B's features (within 5 %).
            let srcs: Vec<SurfacePoint> = a
                .features
                .iter()
                .map(|&v| pair.truth_a[src(&a, v)])
                .collect();
            let d = solver.distances_from_points(&srcs);
            let mut with_partner = 0;
            let mut present = 0;
            for (i, &v) in a.features.iter().enumerate() {
                if pair.present_a[src(&a, v)] {
                    present += 1;
                }
                let best = b
                    .features
                    .iter()
                    .map(|&w| pair.truth_b[src(&b, w)].interpolate(|u| d[i][u]) / sqrt_area)
                    .fold(f64::INFINITY, f64::min);
                if best <= 0.05 {
                    with_partner += 1;
                }
            }
            println!(
                "  A features present in B {present}, with a B feature within 5 %: {with_partner}"
            );
        }
    }
    Ok(())
}
