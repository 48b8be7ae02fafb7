//! The eigenvalue count (Sylvester's law of inertia, `spectrum::inertia`) against faer's
//! dense EVD of the same pencil, with simplicial and supernodal factors, and the solver's
//! use of it: a list of pairs that skips an eigenvalue fails the check.

use hkt_track::mesh::{shapes, Mesh};
use hkt_track::operators::{self, MassKind, OperatorKind};
use hkt_track::spectrum::inertia::{check_count, count_below};
use hkt_track::spectrum::{solve, solver, verify, EigenParams};

fn bumpy_sphere(s: u32) -> Mesh {
    let mut m = shapes::icosphere(s);
    for p in &mut m.positions {
        let f = 1.0 + 0.15 * (3.0 * p[0]).sin() * (2.0 * p[1]).cos() + 0.1 * p[2] * p[2];
        for c in p.iter_mut() {
            *c *= f;
        }
    }
    m
}

#[test]
fn counts_match_the_dense_spectrum_with_every_factor_kind() {
    let mesh = bumpy_sphere(3); // 642 vertices, no exact multiplicities
    let ops = operators::build(&mesh, OperatorKind::Cotan, MassKind::Barycentric);
    let (l, m) = (&ops.stiffness, &ops.mass);
    let (dense, _) = verify::dense_pencil(l, m, mesh.vertex_count()).unwrap();
    let shift = solver::default_shift(l, m);
    let (simplicial, _, _, _) = solver::factorise(l, m, shift, false).unwrap();
    let (supernodal, _, _, _) = solver::factorise(l, m, shift, true).unwrap();
    for i in [0usize, 1, 7, 30, 99, 250, 600] {
        let sigma = 0.5 * (dense[i] + dense[i + 1]);
        for (name, sym) in [
            ("fresh", None),
            ("simplicial", Some(simplicial.symbolic())),
            ("supernodal", Some(supernodal.symbolic())),
        ] {
            let n = count_below(l, m, sigma, sym).unwrap();
            assert_eq!(
                n,
                i + 1,
                "{name}: below {sigma} (between pairs {i} and {})",
                i + 1
            );
        }
    }
    // below the zero eigenvalue: none
    assert_eq!(count_below(l, m, -1e-3, None).unwrap(), 0);
}

#[test]
fn a_skipped_eigenvalue_fails_the_check() {
    let mesh = bumpy_sphere(3);
    let ops = operators::build(&mesh, OperatorKind::Cotan, MassKind::Barycentric);
    let (l, m) = (&ops.stiffness, &ops.mass);
    let (dense, _) = verify::dense_pencil(l, m, 60).unwrap();
    let k = 40;
    let all = check_count(l, m, &dense, k, None).unwrap().unwrap();
    assert!(all.ok(), "{all:?}");
    assert!(all.expected >= k);
    // the pairs a Krylov run that missed pair 30 would return: 59 of the lowest 60
    let mut skipped = dense.clone();
    skipped.remove(30);
    let c = check_count(l, m, &skipped, k, None).unwrap().unwrap();
    assert!(!c.ok(), "{c:?}");
    assert_eq!(c.counted, c.expected + 1, "{c:?}");
}

#[test]
fn a_sparse_solve_reports_a_passed_count() {
    let mesh = bumpy_sphere(4); // 2,562 vertices: the Krylov path, not the dense one
    let params = EigenParams {
        k: 60,
        ..Default::default()
    };
    let (spec, report) = solve(&mesh, &params, None).unwrap();
    let c = report.count_check.expect("the Krylov path counts");
    assert!(c.ok(), "{c:?}");
    assert!(c.expected >= params.k);
    assert!(c.sigma > spec.eigenvalues[params.k - 1], "{c:?}");
}
