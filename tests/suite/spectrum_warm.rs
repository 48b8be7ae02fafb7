//! Warm starts: a previous frame's basis (same or different connectivity) must give the
//! cold eigenvalues, and a garbage start (random, all zero, NaN) must still give a
//! verified answer with the cold eigenvalues (the Krylov start block is re-randomised
//! where it is degenerate); a warm attempt that does not converge within its budget must
//! fall back to the cold solve and say so. Early checks of a warm first fill must not
//! cost the basis built so far, and a loose tolerance must still be checked and reported.

use faer::Mat;
use hkt_track::mesh::{shapes, Mesh};
use hkt_track::operators::{self, MassKind, OperatorKind};
use hkt_track::spectrum::solver::{solve_pencil, SolverTuning};
use hkt_track::spectrum::{solve, verify, EigenParams, WarmStart};
use rand::Rng;
use rand_chacha::rand_core::SeedableRng;

fn bumpy_sphere(s: u32, amp: f64) -> Mesh {
    let mut m = shapes::icosphere(s);
    for p in &mut m.positions {
        let f = 1.0 + amp * (3.0 * p[0]).sin() * (2.0 * p[1]).cos() + 0.1 * p[2] * p[2];
        for c in p.iter_mut() {
            *c *= f;
        }
    }
    m
}

fn params() -> EigenParams {
    EigenParams {
        k: 30,
        ..Default::default()
    }
}

fn assert_same(cold: &[f64], warm: &[f64]) {
    let top = cold[cold.len() - 1];
    for (i, (c, w)) in cold.iter().zip(warm).enumerate() {
        assert!((c - w).abs() <= 1e-8 * top, "{i}: cold {c} warm {w}");
    }
}

#[test]
fn warm_start_across_connectivity_gives_the_cold_eigenvalues() {
    // Previous frame: coarser mesh of a slightly different shape (nearest-vertex transfer).
    let prev = bumpy_sphere(3, 0.14);
    let next = bumpy_sphere(4, 0.15);
    let p = params();
    let (sp, _) = solve(&prev, &p, None).unwrap();
    let (cold, rc) = solve(&next, &p, None).unwrap();
    let (warm, rw) = solve(
        &next,
        &p,
        Some(WarmStart {
            mesh: &prev,
            spectrum: &sp,
        }),
    )
    .unwrap();
    assert!(!rw.same_connectivity);
    assert!(rw.max_rel_residual <= p.tol && rc.max_rel_residual <= p.tol);
    assert!(rw.orthogonality_error <= 1e-8);
    assert_same(&cold.eigenvalues, &warm.eigenvalues);
}

/// Solve `next`'s pencil from a given start block; the answer must verify and match cold.
fn check_garbage_start(start: &Mat<f64>, tuning: &SolverTuning, expect_fallback: bool) {
    let mesh = bumpy_sphere(4, 0.15);
    let ops = operators::build(&mesh, OperatorKind::Cotan, MassKind::Barycentric);
    let p = params();
    let (cold, _) = solve_pencil(&ops.stiffness, &ops.mass, &p, None, tuning).unwrap();
    let (warm, rep) =
        solve_pencil(&ops.stiffness, &ops.mass, &p, Some(start.as_ref()), tuning).unwrap();
    assert!(rep.max_rel_residual <= p.tol, "{rep:?}");
    assert!(verify::m_orthogonality_error(warm.eigenvectors.as_ref(), &ops.mass) <= 1e-8);
    // Either the warm attempt verified on its own or it fell back, and says which.
    assert!(rep.warm != rep.fallback_to_cold, "{rep:?}");
    if expect_fallback {
        assert!(rep.fallback_to_cold, "{rep:?}");
        assert!(!rep.rejected.is_empty());
    }
    assert_same(&cold.eigenvalues, &warm.eigenvalues);
}

#[test]
fn random_start_block_still_gives_the_cold_eigenvalues() {
    check_garbage_start(&random_block(), &SolverTuning::default(), false);
}

fn random_block() -> Mat<f64> {
    let n = bumpy_sphere(4, 0.15).vertex_count();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut s = Mat::<f64>::zeros(n, 30);
    for j in 0..30 {
        for i in 0..n {
            s[(i, j)] = rng.gen_range(-1.0..1.0);
        }
    }
    s
}

#[test]
fn warm_attempt_out_of_budget_falls_back_to_cold() {
    // No restarts allowed for the warm attempt: it cannot verify, so the cold solve runs.
    let tuning = SolverTuning {
        warm_restarts: 0,
        ..SolverTuning::default()
    };
    check_garbage_start(&random_block(), &tuning, true);
}

#[test]
fn nan_start_block_gives_a_verified_answer() {
    let n = bumpy_sphere(4, 0.15).vertex_count();
    let mut s = Mat::<f64>::zeros(n, 30);
    for j in 0..30 {
        for i in 0..n {
            s[(i, j)] = f64::NAN;
        }
    }
    check_garbage_start(&s, &SolverTuning::default(), false);
}

#[test]
fn zero_start_block_gives_a_verified_answer() {
    let n = bumpy_sphere(4, 0.15).vertex_count();
    check_garbage_start(&Mat::<f64>::zeros(n, 30), &SolverTuning::default(), false);
}

#[test]
fn warm_first_fill_larger_than_later_cycles_still_verifies() {
    // The warm attempt fills its basis further once (warm_first_basis_factor) and restarts
    // at warm_basis_factor afterwards: from a random block the first Rayleigh–Ritz cannot
    // verify, so the restarts at the smaller basis must take over and still give the cold
    // eigenvalues within the warm budget (no fallback).
    let tuning = SolverTuning {
        warm_first_basis_factor: 2.6,
        warm_basis_factor: 2.0,
        warm_restarts: 60,
        ..SolverTuning::default()
    };
    let mesh = bumpy_sphere(4, 0.15);
    let ops = operators::build(&mesh, OperatorKind::Cotan, MassKind::Barycentric);
    let p = params();
    let (cold, _) = solve_pencil(&ops.stiffness, &ops.mass, &p, None, &tuning).unwrap();
    let start = random_block();
    let (warm, rep) =
        solve_pencil(&ops.stiffness, &ops.mass, &p, Some(start.as_ref()), &tuning).unwrap();
    assert!(rep.warm && !rep.fallback_to_cold, "{rep:?}");
    assert!(
        rep.warm_iterations >= 2,
        "first fill alone verified: {rep:?}"
    );
    assert!(rep.max_rel_residual <= p.tol, "{rep:?}");
    assert!(verify::m_orthogonality_error(warm.eigenvectors.as_ref(), &ops.mass) <= 1e-8);
    assert_same(&cold.eigenvalues, &warm.eigenvalues);
}

/// The previous frame's spectrum of a slightly different shape, on the same faces.
fn previous_frame_start(mesh: &Mesh, p: &EigenParams) -> Mat<f64> {
    let prev = bumpy_sphere(4, 0.14);
    assert_eq!(prev.faces, mesh.faces);
    solve(&prev, p, None).unwrap().0.eigenvectors
}

#[test]
fn early_checks_of_the_first_fill_fill_on_from_the_same_basis() {
    // Checks from 1.2 nev on, every 0.1 nev, of a first fill that ends at 3 nev: the early
    // ones cannot all verify, and a failed one must not restart (the fill goes on from the
    // same basis). So the attempt verifies with the cold eigenvalues, does at least one
    // extra Rayleigh–Ritz, and never needs more solves than the same fill checked only at
    // its end (same seeds, same basis up to where it stops).
    // Early checks run only at loose tolerances (at tight ones they fail and cost a
    // Rayleigh–Ritz pass each), so this runs at 1e-5.
    let mesh = bumpy_sphere(4, 0.15);
    let ops = operators::build(&mesh, OperatorKind::Cotan, MassKind::Barycentric);
    let p = EigenParams {
        tol: 1e-5,
        ..params()
    };
    let start = previous_frame_start(&mesh, &p);
    let end_only = SolverTuning {
        warm_first_basis_factor: 3.0,
        warm_first_check_factor: 0.0,
        ..SolverTuning::default()
    };
    let early = SolverTuning {
        warm_first_check_factor: 1.2,
        warm_check_step_factor: 0.1,
        ..end_only.clone()
    };
    let (cold, _) = solve_pencil(&ops.stiffness, &ops.mass, &p, None, &end_only).unwrap();
    let (a, ra) = solve_pencil(
        &ops.stiffness,
        &ops.mass,
        &p,
        Some(start.as_ref()),
        &end_only,
    )
    .unwrap();
    let (b, rb) =
        solve_pencil(&ops.stiffness, &ops.mass, &p, Some(start.as_ref()), &early).unwrap();
    for (r, s) in [(&ra, &a), (&rb, &b)] {
        assert!(r.warm && !r.fallback_to_cold, "{r:?}");
        assert!(r.max_rel_residual <= p.tol, "{r:?}");
        assert!(verify::m_orthogonality_error(s.eigenvectors.as_ref(), &ops.mass) <= 1e-8);
        assert_same(&cold.eigenvalues, &s.eigenvalues);
    }
    assert!(
        rb.warm_iterations > ra.warm_iterations,
        "no early check ran: {rb:?}"
    );
    assert!(rb.solves <= ra.solves, "early {rb:?}\nend only {ra:?}");
}

#[test]
fn loose_tolerance_still_checks_and_reports() {
    // tol 1e-5 and 1e-4 (guard band 3.2e-3, 1e-2; 1e-4 is what the daemon_bench captures
    // track with, unchanged from 1e-8): the pairs returned must meet it as reported, stay
    // M-orthonormal to 1e-8, and their eigenvalues (errors ~ residual squared) must agree
    // with the tight solve far below what the tolerance alone would promise.
    let mesh = bumpy_sphere(4, 0.15);
    let tight = params();
    let start = previous_frame_start(&mesh, &tight);
    let ops = operators::build(&mesh, OperatorKind::Cotan, MassKind::Barycentric);
    let tuning = SolverTuning::default();
    let (t, _) = solve_pencil(&ops.stiffness, &ops.mass, &tight, None, &tuning).unwrap();
    for (tol, s0) in [1e-5, 1e-4]
        .into_iter()
        .flat_map(|tol| [(tol, None), (tol, Some(start.as_ref()))])
    {
        let loose = EigenParams { tol, ..params() };
        let (l, r) = solve_pencil(&ops.stiffness, &ops.mass, &loose, s0, &tuning).unwrap();
        assert!(r.max_rel_residual <= loose.tol, "{r:?}");
        assert!(
            r.guard_max_rel_residual <= verify::guard_tol(loose.tol),
            "{r:?}"
        );
        assert!(r.orthogonality_error <= 1e-8, "{r:?}");
        let top = t.eigenvalues[t.eigenvalues.len() - 1];
        for (i, (a, b)) in t.eigenvalues.iter().zip(&l.eigenvalues).enumerate() {
            assert!((a - b).abs() <= 1e-7 * top, "{i}: tight {a} loose {b}");
        }
    }
}
