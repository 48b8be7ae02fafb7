//! Analytic checks: the unit sphere's Laplace–Beltrami eigenvalues are l(l+1) with
//! multiplicity 2l+1; several components give one zero eigenvalue each.
//!
//! Measured convergence (cotangent L, barycentric M, icosphere subdivisions 2 -> 3 -> 4,
//! 162 -> 642 -> 2562 vertices): the error of each cluster mean shrinks about 4x per
//! subdivision (edge length halves), i.e. O(h^2). The test asserts a ratio above 3.

use hkt_track::mesh::{shapes, Mesh};
use hkt_track::operators::{MassKind, OperatorKind};
use hkt_track::spectrum::{solve, EigenParams};

/// Cluster means of l = 1..=lmax.
fn cluster_errors(m: &Mesh, lmax: usize, mass: MassKind) -> Vec<f64> {
    let k = (lmax + 1) * (lmax + 1);
    let params = EigenParams {
        k,
        mass,
        operator: OperatorKind::Cotan,
        ..Default::default()
    };
    let (spec, report) = solve(m, &params, None).expect("solve");
    assert!(report.max_rel_residual <= params.tol);
    let ev = &spec.eigenvalues;
    assert!(ev[0].abs() < 1e-8 * ev[k - 1]);
    let mut errs = Vec::new();
    for l in 1..=lmax {
        let lo = l * l;
        let hi = (l + 1) * (l + 1); // exclusive; 2l+1 members
        let exact = (l * (l + 1)) as f64;
        let mean: f64 = ev[lo..hi].iter().sum::<f64>() / (hi - lo) as f64;
        // the cluster is complete and separated: spread well below the gap to l+1
        let spread = ev[hi - 1] - ev[lo];
        let gap = 2.0 * (l + 1) as f64;
        assert!(
            spread < 0.25 * gap,
            "l = {l}: cluster spread {spread} vs gap {gap} (n = {})",
            m.vertex_count()
        );
        if hi < k {
            assert!(
                ev[hi] - ev[hi - 1] > 0.5 * gap,
                "l = {l}: cluster not closed"
            );
        }
        errs.push((mean - exact).abs() / exact);
    }
    errs
}

#[test]
fn icosphere_eigenvalues_converge_quadratically_to_l_l_plus_1() {
    let lmax = 4;
    for mass in [MassKind::Barycentric, MassKind::Voronoi] {
        let e: Vec<Vec<f64>> = (2..=4)
            .map(|s| cluster_errors(&shapes::icosphere(s), lmax, mass))
            .collect();
        for l in 0..lmax {
            let r1 = e[0][l] / e[1][l];
            let r2 = e[1][l] / e[2][l];
            eprintln!(
                "{mass:?} l={}: rel err {:.3e} {:.3e} {:.3e}, ratios {r1:.2} {r2:.2}",
                l + 1,
                e[0][l],
                e[1][l],
                e[2][l]
            );
            assert!(r2 > 3.0, "l = {}: ratio {r2} (errors {:?})", l + 1, e);
            assert!(e[2][l] < 0.01, "l = {}: error {}", l + 1, e[2][l]);
        }
    }
}

#[test]
fn each_component_gets_one_zero_eigenvalue() {
    let parts = vec![
        shapes::icosphere(3),
        shapes::translated(&shapes::icosphere(2), [3.0, 0.0, 0.0]),
        shapes::translated(&shapes::icosphere(3), [0.0, 3.0, 0.0]),
        shapes::translated(&shapes::grid(12, 12), [0.0, 0.0, 5.0]),
    ];
    let m = shapes::union(&parts);
    let params = EigenParams {
        k: 12,
        ..Default::default()
    };
    let (spec, report) = solve(&m, &params, None).expect("solve");
    let ev = &spec.eigenvalues;
    let top = ev[params.k - 1];
    let zeros = ev.iter().filter(|l| l.abs() < 1e-8 * top).count();
    assert_eq!(zeros, 4, "{ev:?}");
    assert_eq!(report.zero_eigenvalues, 4);
    assert!(ev[4] > 1e-3 * top, "{ev:?}");
    // The zero eigenvectors are constant on each component.
    let (nc, label) = hkt_track::mesh::topology::components(&m);
    assert_eq!(nc, 4);
    for j in 0..4 {
        let mut val = vec![None::<f64>; nc];
        for (v, &c) in label.iter().enumerate() {
            let x = spec.eigenvectors[(v, j)];
            match val[c as usize] {
                None => val[c as usize] = Some(x),
                Some(y) => assert!((x - y).abs() < 1e-6 * (1.0 + y.abs()), "vector {j}"),
            }
        }
    }
}

/// No more pairs wanted than there are components: the answer is the components'
/// constant vectors, and its check must not divide by the zero eigenvalues (it once
/// reported a relative residual of 4e297 and failed; a depth capture with 8 pieces at
/// k = 2 or 8 hit it).
#[test]
fn only_zero_eigenvalues_wanted() {
    let parts = vec![
        shapes::icosphere(2),
        shapes::translated(&shapes::icosphere(2), [3.0, 0.0, 0.0]),
        shapes::translated(&shapes::grid(8, 8), [0.0, 0.0, 5.0]),
    ];
    let m = shapes::union(&parts);
    // Ten icosahedra (120 vertices) go to the dense solve, and there the guard band too
    // (k + 6 pairs) holds only zero eigenvalues.
    let many: Vec<_> = (0..10)
        .map(|i| shapes::translated(&shapes::icosphere(0), [3.0 * i as f64, 0.0, 0.0]))
        .collect();
    let many = shapes::union(&many);
    for k in [2, 4] {
        let params = EigenParams {
            k,
            ..Default::default()
        };
        let (spec, report) = solve(&many, &params, None).expect("solve, ten pieces");
        assert!(
            spec.eigenvalues.iter().all(|l| l.abs() < 1e-10),
            "{:?}",
            spec.eigenvalues
        );
        assert!(
            report.max_rel_residual < 1e-10,
            "{}",
            report.max_rel_residual
        );
    }
    for k in [2, 3] {
        let params = EigenParams {
            k,
            ..Default::default()
        };
        let (spec, report) = solve(&m, &params, None).expect("solve");
        assert_eq!(spec.eigenvalues, vec![0.0; k]);
        assert!(
            report.max_rel_residual < 1e-10,
            "{}",
            report.max_rel_residual
        );
    }
}

#[test]
fn too_large_k_is_a_typed_error() {
    let m = shapes::icosphere(0);
    let params = EigenParams {
        k: 100,
        ..Default::default()
    };
    let e = solve(&m, &params, None).unwrap_err();
    assert!(e.to_string().contains("too few"), "{e}");
}
