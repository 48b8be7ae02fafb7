//! Heat-method geodesic benchmark and accuracy check, printed as JSON.
//!
//! `cargo run --release --example eval_table`: on the shipped MakeHuman body (12 272
//! vertices) times the factorisation and per-source solves (single and batched, median of
//! 5 runs), and on a unit icosphere (level 5) reports the error against great circles.
//! For the full Table-1 style evaluation run `hkt-track eval`.

use std::time::Instant;

use hkt_track::eval::geodesic::GeodesicSolver;
use hkt_track::eval::SurfacePoint;
use hkt_track::mesh::{dot, norm, shapes};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let body = hkt_track::simulate::Body::default_body();
    let m = body.template();
    let mut build = Vec::new();
    let mut single = Vec::new();
    let mut batched = Vec::new();
    let mut solver = None;
    for _ in 0..5 {
        let t0 = Instant::now();
        let s = GeodesicSolver::new(m).expect("solver");
        build.push(t0.elapsed().as_secs_f64() * 1e3);
        let t1 = Instant::now();
        let d = s.distances_from(100);
        single.push(t1.elapsed().as_secs_f64() * 1e3);
        assert!(d[100] < 1e-9);
        let srcs: Vec<SurfacePoint> = (0..64).map(|i| SurfacePoint::vertex(i * 150)).collect();
        let t2 = Instant::now();
        let all = s.distances_from_points(&srcs);
        batched.push(t2.elapsed().as_secs_f64() * 1e3 / srcs.len() as f64);
        assert_eq!(all.len(), 64);
        solver = Some(s);
    }
    let residual = solver.map(|s| s.self_check_residual()).unwrap_or(f64::NAN);

    let sphere = shapes::icosphere(5);
    let s = GeodesicSolver::new(&sphere).expect("sphere solver");
    let d = s.distances_from(0);
    let (mut max_err, mut mean_err) = (0.0f64, 0.0);
    for (v, &dv) in d.iter().enumerate() {
        let p = sphere.positions[v];
        let q = sphere.positions[0];
        let exact = (dot(p, q) / (norm(p) * norm(q))).clamp(-1.0, 1.0).acos();
        max_err = max_err.max((dv - exact).abs());
        mean_err += (dv - exact).abs();
    }
    mean_err /= d.len() as f64;
    println!(
        "{}",
        serde_json::json!({
            "body_vertices": m.vertex_count(),
            "factor_ms_median": median(build),
            "single_source_ms_median": median(single),
            "batched_per_source_ms_median": median(batched),
            "self_check_residual": residual,
            "sphere_vertices": sphere.vertex_count(),
            "sphere_max_error_over_pi": max_err / std::f64::consts::PI,
            "sphere_mean_error_over_pi": mean_err / std::f64::consts::PI,
        })
    );
}
