//! Benchmark of the matcher, excluding the eigensolve: HKS + features (`prepare_shape`)
//! and HKT (`match_shapes`), medians of several runs, printed as one JSON object.
//!
//! ```text
//! cargo run --release --example bench_match -- [MESH] [--k K] [--runs R] [--refine-radius X]
//! ```
//!
//! MESH defaults to `/work/shared/data/makehuman/notoes.obj` (12.3k vertices); the second
//! scan is (1) its single-view partial from the evaluation's depth camera
//! (`eval::perturb::visible_part`, looking along -z, ~5.9k vertices) and (2) a clean cut
//! across the height (~9.9k vertices). One JSON line per partial.

use std::time::Instant;

use hkt_track::eval::perturb::{visible_part, ViewParams};
use hkt_track::hkt::{self, MatchParams, Method};
use hkt_track::spectrum::{self, EigenParams};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let mut path = "/work/shared/data/makehuman/notoes.obj".to_string();
    let mut k = 200usize;
    let mut runs = 7usize;
    let mut refine = MatchParams::default().refine_radius;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--k" => k = args.next().unwrap_or_default().parse()?,
            "--runs" => runs = args.next().unwrap_or_default().parse()?,
            "--refine-radius" => refine = args.next().unwrap_or_default().parse()?,
            _ => path = a,
        }
    }
    let full = hkt_track::mesh::io::load(std::path::Path::new(&path))?.mesh;
    let (camera, _) = visible_part(
        &full,
        &ViewParams {
            direction: Some([0.0, 0.0, -1.0]),
            ..Default::default()
        },
    );
    // A clean-boundary partial too: the faces above the middle of the height axis (y),
    // which keeps about half of the vertices and many features.
    let (lo, hi) = full.bounding_box().expect("non-empty mesh");
    let mid = 0.5 * (lo[1] + hi[1]) - 0.1 * (hi[1] - lo[1]);
    let faces: Vec<[u32; 3]> = full
        .faces
        .iter()
        .filter(|f| {
            f.iter()
                .map(|&v| full.positions[v as usize][1])
                .sum::<f64>()
                / 3.0
                >= mid
        })
        .copied()
        .collect();
    let (cut, _) = hkt_track::eval::perturb::compact(&full, &faces);
    for (label, part) in [("camera", camera), ("half_cut", cut)] {
        bench(&path, label, &full, &part, k, runs, refine)?;
    }
    Ok(())
}

fn bench(
    path: &str,
    label: &str,
    full: &hkt_track::mesh::Mesh,
    part: &hkt_track::mesh::Mesh,
    k: usize,
    runs: usize,
    refine_radius: f64,
) -> anyhow::Result<()> {
    let ep = EigenParams {
        k,
        ..EigenParams::default()
    };
    let t = Instant::now();
    let (spec_a, _) = spectrum::solve(full, &ep, None)?;
    let (spec_b, _) = spectrum::solve(part, &ep, None)?;
    let eigs_ms = t.elapsed().as_secs_f64() * 1e3;
    let mut out = serde_json::Map::new();
    for (name, method, one_level) in [
        ("hkt", Method::Hkt, false),
        ("hkt_one_level", Method::Hkt, true),
        ("hks_nn", Method::HksNn, true),
    ] {
        let p = MatchParams {
            method,
            one_level,
            refine_radius,
            ..MatchParams::default()
        };
        let (mut hks, mut hkt_ms, mut total) = (Vec::new(), Vec::new(), Vec::new());
        let (mut hks_only, mut feat_only) = (Vec::new(), Vec::new());
        let mut last = None;
        for _ in 0..runs {
            let sa = hkt::prepare_shape(full.clone(), spec_a.clone(), &p)?;
            let sb = hkt::prepare_shape(part.clone(), spec_b.clone(), &p)?;
            // Clones of mesh and spectrum are not the matcher's work: time only its stages.
            let prep = sa.timings.hks_ms
                + sa.timings.features_ms
                + sa.timings.kernels_ms
                + sb.timings.hks_ms
                + sb.timings.features_ms
                + sb.timings.kernels_ms;
            let t1 = Instant::now();
            let m = hkt::match_shapes(&sa, &sb, &p)?;
            let mt = t1.elapsed().as_secs_f64() * 1e3;
            hks_only.push(sa.timings.hks_ms + sb.timings.hks_ms);
            feat_only.push(
                sa.timings.features_ms
                    + sb.timings.features_ms
                    + sa.timings.kernels_ms
                    + sb.timings.kernels_ms,
            );
            hks.push(prep);
            hkt_ms.push(mt);
            total.push(prep + mt);
            last = Some((sa.features.len(), sb.features.len(), m));
        }
        let (fa, fb, m) = last.expect("runs >= 1");
        out.insert(
            name.into(),
            serde_json::json!({
                "hks_features_ms_median": median(hks),
                "hks_only_ms_median": median(hks_only),
                "features_only_ms_median": median(feat_only),
                "hkt_ms_median": median(hkt_ms),
                "total_ms_median": median(total),
                "features": [fa, fb],
                "matches": m.matches.len(),
                "stats": m.stats,
            }),
        );
    }
    let json = serde_json::json!({
        "mesh": path,
        "partial": label,
        "vertices": [full.vertex_count(), part.vertex_count()],
        "k": k,
        "runs": runs,
        "refine_radius": refine_radius,
        "threads": rayon::current_num_threads(),
        "eigensolve_ms_both_once": eigs_ms,
        "methods": out,
    });
    println!("{}", serde_json::to_string(&json)?);
    Ok(())
}
