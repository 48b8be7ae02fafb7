//! What simplifying a dense frame costs and what it changes in the spectrum.
//!
//! ```text
//! cargo run --release --example simplify_bench -- --target N [--k K] [--runs R] MESH...
//! ```
//!
//! For each mesh: the simplification's time (median of R runs), vertices before and
//! after, the smallest triangle quality and the area change, then (unless K = 0) the lowest K
//! eigenvalues of the original and the simplified mesh (cold solves at tol 1e-8, their
//! times) and the relative difference of each eigenvalue, printed as one JSON line.
//! A dense depth capture to try it on: `hkt-track simulate --out /tmp/dense --frames 1
//! --fps 0 --resolution 1000`.

use std::path::PathBuf;
use std::time::Instant;

use hkt_track::mesh::io::load;
use hkt_track::mesh::simplify::{simplify, SimplifyParams};
use hkt_track::mesh::{cross, norm, sub};
use hkt_track::spectrum::{solve, EigenParams};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut target = 20_000usize;
    let mut k = 50usize;
    let mut runs = 3usize;
    let mut meshes: Vec<PathBuf> = Vec::new();
    const USAGE: &str = "usage: simplify_bench --target N [--k K] [--runs R] MESH...";
    let fail = |msg: String| -> ! {
        eprintln!("simplify_bench: {msg}\n{USAGE}");
        std::process::exit(2)
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut num = |name: &str| -> usize {
            args.next()
                .and_then(|s| s.parse().ok())
                .unwrap_or_else(|| fail(format!("{name} needs a number")))
        };
        match a.as_str() {
            "--target" => target = num("--target"),
            "--k" => k = num("--k"),
            "--runs" => runs = num("--runs").max(1),
            "-h" | "--help" => {
                println!("{USAGE}");
                return;
            }
            flag if flag.starts_with('-') => fail(format!("unknown option {flag}")),
            _ => meshes.push(PathBuf::from(a)),
        }
    }
    if meshes.is_empty() {
        fail("no mesh given".into());
    }
    for path in meshes {
        let mesh = match load(&path) {
            Ok(m) => m.mesh,
            Err(e) => {
                // The error names the file already.
                eprintln!("simplify_bench: {e}");
                std::process::exit(1)
            }
        };
        let params = SimplifyParams {
            target_vertices: target,
            ..Default::default()
        };
        let mut times = Vec::new();
        let mut out = None;
        for _ in 0..runs {
            let t = Instant::now();
            out = Some(simplify(&mesh, &params));
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let out = out.expect("runs >= 1");
        let m = &out.mesh;
        let min_quality = (0..m.face_count())
            .map(|f| {
                let c = m.corners(f);
                let n = cross(sub(c[1], c[0]), sub(c[2], c[0]));
                let l: f64 = (0..3)
                    .map(|i| {
                        let e = sub(c[(i + 1) % 3], c[i]);
                        e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
                    })
                    .sum();
                2.0 * 3f64.sqrt() * norm(n) / l
            })
            .fold(f64::INFINITY, f64::min);
        // FNV-1a over the kept vertices and the faces: equal for equal results, so a
        // change meant to be faster only can be checked to give the same mesh.
        let mut checksum: u64 = 0xcbf2_9ce4_8422_2325;
        for x in out.kept.iter().chain(m.faces.iter().flatten()) {
            for b in x.to_le_bytes() {
                checksum = (checksum ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        }
        let checksum = format!("{checksum:016x}");
        // Vertices left without a face (there should be none).
        let mut used = vec![false; m.vertex_count()];
        for f in &m.faces {
            for &v in f {
                used[v as usize] = true;
            }
        }
        let orphans = used.iter().filter(|&&u| !u).count();
        if k == 0 {
            // Simplification alone (for profiling).
            println!(
                "{}",
                serde_json::json!({"mesh": path.display().to_string(), "vertices": mesh.vertex_count(),
                    "simplified_vertices": m.vertex_count(), "median_simplify_ms": median(times),
                    "checksum": checksum, "orphans": orphans})
            );
            continue;
        }
        let eig = EigenParams {
            k,
            tol: 1e-8,
            ..EigenParams::default()
        };
        let t = Instant::now();
        let (full, _) = solve(&mesh, &eig, None).expect("spectrum of the original");
        let full_ms = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let (simple, _) = solve(m, &eig, None).expect("spectrum of the simplified mesh");
        let simple_ms = t.elapsed().as_secs_f64() * 1e3;
        let rel: Vec<f64> = full
            .eigenvalues
            .iter()
            .zip(&simple.eigenvalues)
            .skip(1)
            .map(|(a, b)| (b - a) / a.abs().max(1e-300))
            .collect();
        let abs_rel: Vec<f64> = rel.iter().map(|r| r.abs()).collect();
        println!(
            "{}",
            serde_json::json!({
                "mesh": path.display().to_string(),
                "vertices": mesh.vertex_count(),
                "simplified_vertices": m.vertex_count(),
                "collapses": out.collapses,
                "checksum": checksum,
                "orphans": orphans,
                "median_simplify_ms": median(times),
                "min_quality": min_quality,
                "area_change": m.total_area() / mesh.total_area() - 1.0,
                "k": k,
                "eigs_ms_original": full_ms,
                "eigs_ms_simplified": simple_ms,
                "eigenvalue_rel_diff_median": median(abs_rel.clone()),
                "eigenvalue_rel_diff_max": abs_rel.iter().cloned().fold(0.0, f64::max),
                "eigenvalue_rel_diff_first10": rel.iter().take(10).collect::<Vec<_>>(),
            })
        );
    }
}
