//! Diagnosis of matching a complete shape to a partial scan through virtual scans
//! (`hkt::views`): for every evaluation pair named, the boundary ratios that decide
//! whether virtual scans apply, every direction tried (vertices, matches, summed score,
//! the distortion of its matches and the rank the search orders directions by),
//! and the best one's matches scored against the ground truth, next to the direct match.
//! `show-matches` prints every final match (both ends' positions, score, error in mean
//! edge lengths); `until=tensor` stops each match after the tensor's verified matches,
//! `until=growth` after growth (no relocation), to see which stage a wrong match
//! comes from. `seed=N` sets the pair's seed (capture noise) and the matcher's, as
//! `hkt-track eval --seed N` does. `fit=R` / `fit_move=M` set the surface fit's patch
//! radius and largest move (`[match.views.surface_fit]`, `fit=0` turns it off); the last
//! line says how many ends it moved and how long it took.
//!
//! ```text
//! cargo run --release --example diag_views -- partial partial-pose man-partial [ring=12 refine=3 seeds=2 seed=7] [fit=24 fit_move=12] [show-matches] [until=tensor|growth]
//! ```

use hkt_track::eval::geodesic::GeodesicSolver;
use hkt_track::eval::metrics::score_matching;
use hkt_track::eval::pairs::{build_pair, Library, PairParams};
use hkt_track::features::boundary::spectra_for;
use hkt_track::hkt::views::{self, Complete};
use hkt_track::hkt::{self, Match, MatchParams, Shape};
use hkt_track::spectrum::EigenParams;

fn main() -> anyhow::Result<()> {
    // Arguments: pair names, and `ring=N` / `refine=N` / `seeds=N` for the search.
    let mut p = MatchParams::default();
    let mut names: Vec<String> = Vec::new();
    let mut show_matches = false;
    for a in std::env::args().skip(1) {
        if a == "show-matches" {
            show_matches = true;
        } else if let Some(v) = a.strip_prefix("until=") {
            match v {
                "tensor" => {
                    p.grow_rounds = 0;
                    p.relocate = false;
                }
                "growth" => p.relocate = false,
                _ => anyhow::bail!("until= takes tensor or growth, not {v:?}"),
            }
        } else if let Some(v) = a.strip_prefix("ring=") {
            p.views.ring = v.parse()?;
        } else if let Some(v) = a.strip_prefix("refine=") {
            p.views.refine_steps = v.parse()?;
        } else if let Some(v) = a.strip_prefix("seed=") {
            p.seed = v.parse()?;
        } else if let Some(v) = a.strip_prefix("fit=") {
            p.views.surface_fit.radius = v.parse()?;
        } else if let Some(v) = a.strip_prefix("fit_move=") {
            p.views.surface_fit.max_move = v.parse()?;
        } else if let Some(v) = a.strip_prefix("seeds=") {
            p.views.seeds = v.parse()?;
        } else {
            names.push(a);
        }
    }
    let mut lib = Library::new(std::path::Path::new("../shared/data"));
    let ep = EigenParams::default();
    for name in names {
        let pair = build_pair(
            &name,
            &mut lib,
            &PairParams {
                seed: p.seed,
                ..PairParams::default()
            },
        )?;
        let solver = GeodesicSolver::new(&pair.target.mesh)?;
        let prep = |m: &hkt_track::mesh::Mesh| -> anyhow::Result<Shape> {
            let (s, d) = spectra_for(m, &ep, &p.features)?;
            Ok(hkt::prepare_shape_mixed(m.clone(), s, d, &p)?)
        };
        let (a, b) = (prep(&pair.a)?, prep(&pair.b)?);
        println!(
            "== {name}: A {} vertices (boundary {:.2} sqrt(area)), B {} ({:.2}); complete side {:?}",
            a.mesh.vertex_count(),
            views::boundary_ratio(&a.mesh),
            b.mesh.vertex_count(),
            views::boundary_ratio(&b.mesh),
            views::complete_side(&a.mesh, &b.mesh, &p.views)
        );
        let score = |ms: &[Match]| {
            let pm: Vec<(usize, usize)> = ms
                .iter()
                .map(|m| {
                    (
                        a.mesh.source_index[m.a] as usize,
                        b.mesh.source_index[m.b] as usize,
                    )
                })
                .collect();
            score_matching(
                &pm,
                &pair.truth_a,
                &pair.truth_b,
                &pair.present_a,
                &pair.target.mesh,
                &solver,
            )
        };
        let direct = hkt::match_shapes(&a, &b, &p)?;
        let s = score(&direct.matches);
        println!(
            "  direct: {} matches, P@5 {:.2}, hallucinated {}, Eq. 8 {:.2}, score {:.1}",
            s.matches,
            s.precision_5,
            s.hallucinated,
            s.eq8_mean,
            views::score_sum(&direct.matches)
        );
        let side = views::complete_side(&a.mesh, &b.mesh, &p.views).unwrap_or(Complete::A);
        let (complete, partial) = match side {
            Complete::A => (&a, &b),
            Complete::B => (&b, &a),
        };
        let v = views::match_through_views(&complete.mesh, partial, side, &ep, &p)?;
        for (t, tm) in v.tried.iter().zip(&v.tried_matches) {
            let st = score(tm);
            println!(
                "  azimuth {:6.1} elevation {:4.0}: {:5} vertices, {:3} matches (P@5 {:.2}, hallucinated {:2}), score {:5.1}, distortion {}, rank {:5.1}, eigen {:4.0} ms, HKS + HKT {:4.0} ms{}",
                t.azimuth_deg,
                t.elevation_deg,
                t.vertices,
                t.matches,
                st.precision_5,
                st.hallucinated,
                t.score,
                t.distortion.map_or("-    ".into(), |d| format!("{d:.3}")),
                views::rank(t, p.views.distortion_scale),
                t.eigen_ms,
                t.match_ms,
                t.error
                    .as_deref()
                    .map(|e| format!(" ({e})"))
                    .unwrap_or_default()
            );
        }
        let s = score(&v.matches);
        // The worst ends, in the target's mean edge lengths (what dominates Eq. 8).
        let edge = pair.target.mesh.mean_edge_length() / pair.target.mesh.total_area().sqrt();
        let mut worst: Vec<f64> = s.per_match_error.iter().map(|e| e / edge).collect();
        worst.sort_by(|x, y| y.total_cmp(x));
        let mean_edges = worst.iter().sum::<f64>() / worst.len().max(1) as f64;
        println!(
            "  errors (mean edge lengths): mean {mean_edges:.2}, worst {:?}",
            worst
                .iter()
                .take(5)
                .map(|e| (e * 10.0).round() / 10.0)
                .collect::<Vec<_>>()
        );
        if show_matches {
            for (m, e) in v.matches.iter().zip(&s.per_match_error) {
                let pa = a.mesh.positions[m.a];
                let pb = b.mesh.positions[m.b];
                println!(
                    "    match a {:5} ({:7.3} {:7.3} {:7.3}) b {:5} ({:7.3} {:7.3} {:7.3}) score {:.3} err {:.1}",
                    m.a, pa[0], pa[1], pa[2], m.b, pb[0], pb[1], pb[2], m.score, e / edge
                );
            }
        }
        println!(
            "  through views: {} matches ({} of the best direction's dropped as inconsistent, {} added that others agree on), P@5 {:.2}, P@10 {:.2}, hallucinated {}, Eq. 8 {:.2}, {:.1} s; surface fit moved {} ends, {:.1} ms with the polishing after it",
            s.matches,
            v.dropped,
            v.added,
            s.precision_5,
            s.precision_10,
            s.hallucinated,
            s.eq8_mean,
            v.ms / 1e3,
            v.stats.surface_fitted,
            v.stats.surface_fit_ms
        );
    }
    Ok(())
}
