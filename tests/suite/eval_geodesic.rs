//! Heat-method geodesics against exact distances: great circles on a sphere, straight
//! lines on a flat grid, and disconnected components.

use hkt_track::eval::geodesic::GeodesicSolver;
use hkt_track::eval::SurfacePoint;
use hkt_track::mesh::{dot, norm, shapes, Mesh};
use std::f64::consts::PI;

fn great_circle(a: [f64; 3], b: [f64; 3]) -> f64 {
    (dot(a, b) / (norm(a) * norm(b))).clamp(-1.0, 1.0).acos()
}

#[test]
fn sphere_matches_great_circle_distances() {
    let sphere = shapes::icosphere(4);
    let solver = GeodesicSolver::new(&sphere).unwrap();
    assert!(solver.self_check_residual() < 1e-8);
    for &src in &[0usize, 17, 1234] {
        let d = solver.distances_from(src);
        let mut max_err: f64 = 0.0;
        let mut mean_err = 0.0;
        for (v, &dv) in d.iter().enumerate() {
            let exact = great_circle(sphere.positions[src], sphere.positions[v]);
            let e = (dv - exact).abs();
            max_err = max_err.max(e);
            mean_err += e;
        }
        mean_err /= d.len() as f64;
        assert!(d[src] < 1e-9, "source not at zero: {}", d[src]);
        assert!(max_err < 0.03 * PI, "max error {max_err} (source {src})");
        assert!(mean_err < 0.01 * PI, "mean error {mean_err} (source {src})");
    }
}

#[test]
fn flat_grid_matches_euclidean_distance() {
    let grid = shapes::grid(40, 40);
    let solver = GeodesicSolver::new(&grid).unwrap();
    let src = 20 * 41 + 20; // centre
    let d = solver.distances_from(src);
    let p0 = grid.positions[src];
    let mut max_rel: f64 = 0.0;
    let mut mean_rel = 0.0;
    let mut count = 0.0;
    for (v, &dv) in d.iter().enumerate() {
        let exact = norm(hkt_track::mesh::sub(grid.positions[v], p0));
        if exact > 3.0 {
            let rel = (dv - exact).abs() / exact;
            max_rel = max_rel.max(rel);
            mean_rel += rel;
            count += 1.0;
        }
    }
    mean_rel /= count;
    // A regular right-triangle grid has zero cotangent weight on its diagonals, so the
    // Laplacian is the anisotropic 5-point stencil: distances along the axes come out a
    // few per cent short (Crane et al. report the same order of error).
    assert!(max_rel < 0.08, "max relative error {max_rel}");
    assert!(mean_rel < 0.03, "mean relative error {mean_rel}");
}

#[test]
fn surface_point_source_interpolates_between_vertices() {
    let grid = shapes::grid(30, 30);
    let solver = GeodesicSolver::new(&grid).unwrap();
    // Midpoint of the edge between (15,15) and (16,15): the first face's corners are
    // (i,j), (i+1,j), (i+1,j+1).
    let f = 2 * (15 * 30 + 15);
    let sp = SurfacePoint::on_face(&grid, f, [0.5, 0.5, 0.0]);
    let d = solver.distances_from_point(&sp);
    let p = sp.position(&grid);
    assert!((p[0] - 15.5).abs() < 1e-12 && (p[1] - 15.0).abs() < 1e-12);
    let far = 5 * 31 + 5;
    let exact = norm(hkt_track::mesh::sub(grid.positions[far], p));
    assert!(
        (d[far] - exact).abs() / exact < 0.05,
        "{} vs {exact}",
        d[far]
    );
}

#[test]
fn other_components_are_unreachable_and_unaffected() {
    let a = shapes::icosphere(3);
    let b = shapes::translated(&a, [5.0, 0.0, 0.0]);
    let both: Mesh = shapes::union(&[a.clone(), b]);
    let solver = GeodesicSolver::new(&both).unwrap();
    let single = GeodesicSolver::new(&a).unwrap().distances_from(3);
    let d = solver.distances_from(3);
    let n = a.vertex_count();
    assert!(d[n..].iter().all(|x| x.is_infinite()));
    let max_diff = d[..n]
        .iter()
        .zip(&single)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(max_diff < 1e-6, "component result differs by {max_diff}");
}

#[test]
fn batched_sources_equal_single_sources() {
    let sphere = shapes::icosphere(3);
    let solver = GeodesicSolver::new(&sphere).unwrap();
    let srcs: Vec<SurfacePoint> = (0..70).map(|v| SurfacePoint::vertex(v * 9)).collect();
    let batch = solver.distances_from_points(&srcs);
    for (s, sp) in srcs.iter().enumerate().step_by(23) {
        let one = solver.distances_from_point(sp);
        let diff = one
            .iter()
            .zip(&batch[s])
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-10);
    }
}

#[test]
fn mesh_without_faces_is_a_typed_error() {
    let m = Mesh::new(vec![[0.0; 3]; 3], vec![]);
    assert!(GeodesicSolver::new(&m).is_err());
}

/// Far from the source the heat at `t = h^2` is rounding noise; on the 12k-vertex body
/// (half its faces obtuse) its gradient directions made distances fall below the
/// straight-line distance (18 % of the pairs below 0.95x) or to zero (one source with
/// 9751 vertices at zero), and d(x, y) differ from d(y, x) by over 10 % on 31 % of
/// the pairs. Longer heat times carry the direction there.
#[test]
fn body_distances_respect_the_euclidean_floor_and_symmetry() {
    let body = hkt_track::simulate::Body::default_body();
    let m = body.template();
    let mesh = Mesh::new(m.positions.clone(), m.faces.clone());
    let solver = GeodesicSolver::new(&mesh).unwrap();
    let n = mesh.vertex_count();
    let src: Vec<usize> = (0..60).map(|i| (i * 7919 + 13) % n).collect();
    let pts: Vec<SurfacePoint> = src
        .iter()
        .map(|&v| SurfacePoint::vertex(v as u32))
        .collect();
    let d = solver.distances_from_points(&pts);
    let (mut below, mut asym, mut total) = (0, 0, 0);
    for x in 0..src.len() {
        // No field collapses: only the source itself sits at zero.
        assert_eq!(
            d[x].iter().filter(|&&v| v == 0.0).count(),
            1,
            "source {}",
            src[x]
        );
        for y in 0..src.len() {
            if x == y {
                continue;
            }
            total += 1;
            let e = norm(hkt_track::mesh::sub(
                mesh.positions[src[x]],
                mesh.positions[src[y]],
            ));
            let (dxy, dyx) = (d[x][src[y]], d[y][src[x]]);
            if dxy < 0.95 * e {
                below += 1;
            }
            if (dxy - dyx).abs() > 0.1 * dxy.max(dyx) {
                asym += 1;
            }
        }
    }
    // Measured (2026-12-15): 17 and 36 of 3540 (before: 640 and 1116).
    assert!(
        below * 100 < total,
        "{below} of {total} below 0.95x Euclidean"
    );
    assert!(asym * 50 < total, "{asym} of {total} asymmetric by > 10 %");
}
