//! The sparse eigensolver against faer's dense self-adjoint EVD of the same pencil
//! (`M^{-1/2} L M^{-1/2}`): every eigenvalue of the lowest k must match, none missed,
//! none doubled, and the vectors must span the same eigenspaces.

#![allow(clippy::needless_range_loop)] // index loops over parallel arrays read best here

use faer::Mat;
use hkt_track::mesh::{shapes, Mesh};
use hkt_track::operators::{self, MassKind, OperatorKind};
use hkt_track::spectrum::{solve, verify, EigenParams};

fn bumpy_sphere(s: u32) -> Mesh {
    // Break the sphere's symmetry (no exact multiplicities) with a smooth bump.
    let mut m = shapes::icosphere(s);
    for p in &mut m.positions {
        let f = 1.0 + 0.15 * (3.0 * p[0]).sin() * (2.0 * p[1]).cos() + 0.1 * p[2] * p[2];
        for c in p.iter_mut() {
            *c *= f;
        }
    }
    m
}

fn compare(mesh: &Mesh, k: usize, op: OperatorKind, mass: MassKind) {
    let params = EigenParams {
        k,
        operator: op,
        mass,
        ..Default::default()
    };
    let (spec, report) = solve(mesh, &params, None).expect("solve");
    assert_eq!(spec.eigenvalues.len(), k);
    assert!(report.max_rel_residual <= params.tol, "{report:?}");
    assert!(report.orthogonality_error <= 1e-8, "{report:?}");
    let ops = operators::build(mesh, op, mass);
    let (dense, dvecs) =
        verify::dense_pencil(&ops.stiffness, &ops.mass, mesh.vertex_count()).unwrap();
    let scale = dense[k];
    for i in 0..k {
        assert!(
            (spec.eigenvalues[i] - dense[i]).abs() <= 1e-7 * scale,
            "pair {i}: sparse {} dense {} (strategy {})",
            spec.eigenvalues[i],
            dense[i],
            report.strategy
        );
    }
    // Same eigenspaces: the projection of each sparse vector onto the dense vectors of
    // (numerically) equal eigenvalue has norm 1 in the M inner product.
    let n = mesh.vertex_count();
    for i in 0..k {
        let mut proj = 0.0;
        for j in 0..dense.len() {
            if (dense[j] - spec.eigenvalues[i]).abs() <= 1e-6 * scale {
                let mut d = 0.0;
                for v in 0..n {
                    d += dvecs[(v, j)] * ops.mass[v] * spec.eigenvectors[(v, i)];
                }
                proj += d * d;
            }
        }
        assert!((proj - 1.0).abs() < 1e-6, "vector {i}: projection {proj}");
    }
}

#[test]
fn bumpy_sphere_matches_dense_cotan_barycentric() {
    let m = bumpy_sphere(3); // 642 vertices: large enough for the Krylov path
    compare(&m, 40, OperatorKind::Cotan, MassKind::Barycentric);
}

#[test]
fn bumpy_sphere_matches_dense_voronoi_robust() {
    let m = bumpy_sphere(3);
    compare(&m, 30, OperatorKind::Robust, MassKind::Voronoi);
}

#[test]
fn open_grid_with_exact_multiplicities_matches_dense() {
    // A square grid has exactly repeated eigenvalues (symmetry): nothing may be doubled
    // or dropped inside a cluster.
    let m = shapes::grid(24, 24);
    compare(&m, 50, OperatorKind::Cotan, MassKind::Barycentric);
}

#[test]
fn sphere_multiplets_are_complete() {
    let m = shapes::icosphere(3);
    compare(&m, 36, OperatorKind::Cotan, MassKind::Voronoi);
}

#[test]
fn warm_start_gives_the_cold_eigenvalues() {
    let a = bumpy_sphere(4);
    let mut b = a.clone();
    for p in &mut b.positions {
        p[2] *= 1.03; // small smooth deformation, same connectivity
    }
    let params = EigenParams {
        k: 30,
        ..Default::default()
    };
    let (sa, _) = solve(&a, &params, None).unwrap();
    let (cold, _) = solve(&b, &params, None).unwrap();
    let (warm, rep) = solve(
        &b,
        &params,
        Some(hkt_track::spectrum::WarmStart {
            mesh: &a,
            spectrum: &sa,
        }),
    )
    .unwrap();
    assert!(rep.same_connectivity);
    for i in 0..30 {
        assert!(
            (cold.eigenvalues[i] - warm.eigenvalues[i]).abs() <= 1e-8 * cold.eigenvalues[29],
            "{i}: cold {} warm {}",
            cold.eigenvalues[i],
            warm.eigenvalues[i]
        );
    }
    let _ = Mat::<f64>::zeros(0, 0);
}

/// The shift-inverted operator on blocks of every width up to 9, with a simplicial and a
/// supernodal factor (the latter through faer's solve, in halves of unequal width for odd
/// blocks): each column equals the same column applied alone, and satisfies
/// `C y = M x` to rounding.
#[test]
fn shift_invert_blocks_of_any_width_solve_every_column() {
    use hkt_track::spectrum::solver;
    let mesh = shapes::icosphere(5); // 10,242 vertices: blocks are split in halves
    let ops = operators::build(&mesh, OperatorKind::Cotan, MassKind::Barycentric);
    let (l, m) = (&ops.stiffness, &ops.mass);
    let n = l.nrows();
    let shift = solver::default_shift(l, m);
    for supernodal in [false, true] {
        let (op, _, _, _) = solver::factorise(l, m, shift, supernodal).unwrap();
        for b in 1..=9usize {
            let x0 =
                Mat::<f64>::from_fn(n, b, |i, j| (((i * 7 + j * 13) % 29) as f64 - 14.0) / 9.0);
            let mut y = x0.clone();
            op.apply(y.as_mut());
            for j in 0..b {
                // C y_j = M x_j with C = L + s M
                let yj = y.as_ref().subcols(j, 1);
                let ly = l * yj;
                let mut worst: f64 = 0.0;
                let mut scale: f64 = 0.0;
                for i in 0..n {
                    let r = ly[(i, 0)] + shift * m[i] * yj[(i, 0)] - m[i] * x0[(i, j)];
                    worst = worst.max(r.abs());
                    scale = scale.max((m[i] * x0[(i, j)]).abs());
                }
                assert!(
                    worst <= 1e-9 * scale,
                    "supernodal {supernodal}, width {b}, column {j}: residual {worst:.2e} of {scale:.2e}"
                );
            }
        }
    }
}
