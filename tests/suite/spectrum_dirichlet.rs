//! Pencils whose rows do not all sum to zero: `L` restricted to the interior vertices of a
//! surface with boundary (homogeneous Dirichlet conditions) is positive definite and has
//! no zero eigenvalue, so the solver must not deflate that component's constant. Checked
//! against the dense EVD of the same pencil, alone and next to a free component (whose
//! constant is a true null vector and must still be found). The tracker's path (operators
//! shared with the Neumann solve, warm start from the previous frame's Dirichlet
//! spectrum) must give the cold spectrum.

#![allow(clippy::needless_range_loop)] // index loops over parallel arrays read best here

use faer::sparse::{SparseColMat, Triplet};
use hkt_track::features::boundary::{solve_dirichlet, solve_dirichlet_with};
use hkt_track::mesh::{shapes, topology, Mesh};
use hkt_track::operators::{self, MassKind, OperatorKind};
use hkt_track::spectrum::solver::{solve_pencil, SolverTuning};
use hkt_track::spectrum::{verify, EigenParams, WarmStart};

/// A gently curved rectangular grid (no exact symmetry between the axes).
fn curved_grid(nx: usize, ny: usize) -> Mesh {
    let mut m = shapes::grid(nx, ny);
    for p in &mut m.positions {
        p[2] = 0.2 * (p[0] / nx as f64 * 3.0).sin() * (p[1] / ny as f64 * 2.0).cos() * nx as f64;
    }
    m
}

/// Triplets of `L` and the mass of `mesh`, keeping only vertices where `keep` is true,
/// renumbered from `offset`.
fn restricted(
    mesh: &Mesh,
    keep: &[bool],
    offset: usize,
) -> (Vec<Triplet<usize, usize, f64>>, Vec<f64>) {
    let ops = operators::build(mesh, OperatorKind::Cotan, MassKind::Barycentric);
    let mut map = vec![usize::MAX; mesh.vertex_count()];
    let mut mass = Vec::new();
    for v in 0..mesh.vertex_count() {
        if keep[v] {
            map[v] = offset + mass.len();
            mass.push(ops.mass[v]);
        }
    }
    let l = &ops.stiffness;
    let rows = l.symbolic().row_idx();
    let mut trip = Vec::new();
    for j in 0..l.ncols() {
        for p in l.as_ref().col_range(j) {
            let i = rows[p];
            if map[i] != usize::MAX && map[j] != usize::MAX {
                trip.push(Triplet::new(map[i], map[j], l.val()[p]));
            }
        }
    }
    (trip, mass)
}

fn pencil(parts: &[(Mesh, bool)]) -> (SparseColMat<usize, f64>, Vec<f64>) {
    let mut trip = Vec::new();
    let mut mass = Vec::new();
    for (mesh, dirichlet) in parts {
        let keep: Vec<bool> = if *dirichlet {
            topology::boundary_vertices(mesh)
                .iter()
                .map(|b| !b)
                .collect()
        } else {
            vec![true; mesh.vertex_count()]
        };
        let (t, m) = restricted(mesh, &keep, mass.len());
        trip.extend(t);
        mass.extend(m);
    }
    let n = mass.len();
    (
        SparseColMat::try_new_from_triplets(n, n, &trip).unwrap(),
        mass,
    )
}

/// Solve with the sparse path and compare every eigenvalue with the dense EVD.
fn check(l: &SparseColMat<usize, f64>, mass: &[f64], k: usize, expect_zero: usize) {
    let p = EigenParams {
        k,
        ..Default::default()
    };
    let (spec, rep) = solve_pencil(l, mass, &p, None, &SolverTuning::default()).expect("solve");
    assert!(
        rep.strategy.starts_with("krylov"),
        "sparse path expected: {rep:?}"
    );
    assert!(rep.max_rel_residual <= p.tol, "{rep:?}");
    assert!(verify::m_orthogonality_error(spec.eigenvectors.as_ref(), mass) <= 1e-8);
    let (dense, _) = verify::dense_pencil(l, mass, k + 1).unwrap();
    let scale = dense[k];
    for i in 0..k {
        assert!(
            (spec.eigenvalues[i] - dense[i]).abs() <= 1e-8 * scale,
            "pair {i}: sparse {} dense {}",
            spec.eigenvalues[i],
            dense[i]
        );
    }
    let zeros = dense[..k]
        .iter()
        .filter(|d| d.abs() <= 1e-10 * scale)
        .count();
    assert_eq!(zeros, expect_zero, "dense reference zero count");
    assert_eq!(rep.zero_eigenvalues, expect_zero, "{rep:?}");
}

#[test]
fn dirichlet_pencil_has_no_zero_eigenvalue_and_matches_dense() {
    let (l, mass) = pencil(&[(curved_grid(40, 30), true)]);
    assert!(mass.len() > 1000);
    check(&l, &mass, 20, 0);
}

#[test]
fn free_and_dirichlet_components_together_match_dense() {
    // One free component (a true zero eigenvalue) next to a Dirichlet one (none).
    let (l, mass) = pencil(&[(curved_grid(20, 15), false), (curved_grid(40, 30), true)]);
    check(&l, &mass, 20, 1);
}

/// A curved grid whose bump grows with `amp` (a deforming open scan).
fn bent_grid(nx: usize, ny: usize, amp: f64) -> Mesh {
    let mut m = shapes::grid(nx, ny);
    for p in &mut m.positions {
        p[2] = amp * (p[0] / nx as f64 * 3.0).sin() * (p[1] / ny as f64 * 2.0).cos() * nx as f64;
    }
    m
}

#[test]
fn dirichlet_warm_start_and_shared_operators_give_the_cold_spectrum() {
    let p = EigenParams {
        k: 20,
        ..Default::default()
    };
    let next = bent_grid(40, 30, 0.21);
    // Operators built by the caller (as the daemon does) or inside: the same numbers.
    let (cold, rc) = solve_dirichlet(&next, &p).unwrap().expect("open grid");
    let ops = operators::build(&next, p.operator, p.mass);
    let (shared, _) = solve_dirichlet_with(&next, &p, Some(&ops), None)
        .unwrap()
        .unwrap();
    assert_eq!(cold.eigenvalues, shared.eigenvalues);
    assert!(rc.max_rel_residual <= p.tol, "{rc:?}");
    let boundary = topology::boundary_vertices(&next);
    // Warm from the previous frame, same faces and other faces (nearest-vertex transfer).
    for prev in [bent_grid(40, 30, 0.2), bent_grid(33, 25, 0.2)] {
        let (ps, _) = solve_dirichlet(&prev, &p).unwrap().unwrap();
        let warm = WarmStart {
            mesh: &prev,
            spectrum: &ps,
        };
        let (w, rw) = solve_dirichlet_with(&next, &p, Some(&ops), Some(warm))
            .unwrap()
            .unwrap();
        assert_eq!(rw.same_connectivity, prev.faces == next.faces);
        assert!(rw.warm != rw.fallback_to_cold, "{rw:?}");
        assert!(rw.max_rel_residual <= p.tol, "{rw:?}");
        assert!(verify::m_orthogonality_error(w.eigenvectors.as_ref(), &w.mass) <= 1e-8);
        let top = cold.eigenvalues[p.k - 1];
        for i in 0..p.k {
            assert!(
                (w.eigenvalues[i] - cold.eigenvalues[i]).abs() <= 1e-8 * top,
                "pair {i}: warm {} cold {}",
                w.eigenvalues[i],
                cold.eigenvalues[i]
            );
        }
        // Dirichlet: zero on the boundary, whatever the start carried there.
        for v in (0..next.vertex_count()).filter(|&v| boundary[v]) {
            for j in 0..p.k {
                assert_eq!(w.eigenvectors[(v, j)], 0.0);
            }
        }
    }
    // Operators for another mesh are refused with a typed error, not a panic.
    let other = operators::build(&bent_grid(20, 20, 0.2), p.operator, p.mass);
    assert!(solve_dirichlet_with(&next, &p, Some(&other), None).is_err());
}
