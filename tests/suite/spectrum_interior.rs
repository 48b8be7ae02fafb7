//! The shift inside the spectrum (`spectrum::solver::factorise_interior`, used at loose
//! tolerances such as the tracker's 1e-4): the same lowest eigenpairs as faer's dense
//! EVD and as the shift below the spectrum, none missed (the count check passes), cold
//! and warm, on a closed surface (no boundary), an open one (Neumann) and a Dirichlet
//! pencil; at tight tolerances the shift stays below the spectrum.

use faer::sparse::SparseColMat;
use hkt_track::mesh::{shapes, Mesh};
use hkt_track::operators::{self, MassKind, OperatorKind};
use hkt_track::spectrum::solver::{solve_pencil, SolverTuning};
use hkt_track::spectrum::{verify, EigenParams, Spectrum};

fn bumpy(mut m: Mesh, amp: f64) -> Mesh {
    // Break symmetries (no exact multiplicities) with a smooth bump.
    for p in &mut m.positions {
        let f = 1.0 + amp * (3.0 * p[0]).sin() * (2.0 * p[1]).cos() + 0.1 * amp * p[2] * p[2];
        for c in p.iter_mut() {
            *c *= f;
        }
    }
    m
}

fn pencil(m: &Mesh) -> (SparseColMat<usize, f64>, Vec<f64>) {
    let ops = operators::build(m, OperatorKind::Cotan, MassKind::Barycentric);
    (ops.stiffness, ops.mass)
}

/// The interior and the below-the-spectrum solve of one pencil, both checked against the
/// dense spectrum; returns the interior solve's spectrum.
fn agree(l: &SparseColMat<usize, f64>, mass: &[f64], k: usize, tol: f64) -> Spectrum {
    let p = EigenParams {
        k,
        tol,
        ..Default::default()
    };
    let interior = SolverTuning {
        interior_shift: true,
        ..SolverTuning::default()
    };
    let below = SolverTuning {
        interior_shift: false,
        ..SolverTuning::default()
    };
    let (si, ri) = solve_pencil(l, mass, &p, None, &interior).expect("interior solve");
    let (sb, rb) = solve_pencil(l, mass, &p, None, &below).expect("solve");
    assert!(ri.shift < 0.0, "shift inside the spectrum expected: {ri:?}");
    assert!(rb.shift > 0.0, "{rb:?}");
    assert!(ri.rejected.is_empty(), "first attempt: {ri:?}");
    assert!(ri.max_rel_residual <= tol, "{ri:?}");
    assert!(ri.orthogonality_error <= 1e-8, "{ri:?}");
    let count = ri.count_check.as_ref().expect("counted");
    assert!(count.ok(), "{count:?}");
    let (dense, _) = verify::dense_pencil(l, mass, k + 1).unwrap();
    let scale = dense[k];
    for (i, d) in dense.iter().enumerate().take(k) {
        // At a relative residual r an eigenvalue is off by about r^2 of its size.
        for (name, s) in [("interior", &si), ("below", &sb)] {
            assert!(
                (s.eigenvalues[i] - d).abs() <= 1e-7 * scale,
                "{name} pair {i}: {} dense {d}",
                s.eigenvalues[i],
            );
        }
    }
    si
}

#[test]
fn closed_surface_gives_the_dense_spectrum() {
    let m = bumpy(shapes::icosphere(4), 0.15);
    let (l, mass) = pencil(&m);
    agree(&l, &mass, 40, 1e-5);
}

#[test]
fn open_surface_gives_the_dense_spectrum() {
    // An open grid, bent: Neumann boundary, where the eigenvalues crowd low (more of them
    // below a shift from Weyl's law than on a closed surface).
    let mut m = shapes::grid(40, 30);
    for p in &mut m.positions {
        p[2] = 0.3 * (2.0 * p[0]).sin() * (1.5 * p[1]).cos();
    }
    let (l, mass) = pencil(&m);
    agree(&l, &mass, 60, 1e-4);
}

#[test]
fn dirichlet_pencil_gives_the_dense_spectrum() {
    // The interior vertices of an open grid (boundary rows and columns removed).
    let m = shapes::grid(36, 36);
    let (l, mass) = pencil(&m);
    let n = l.nrows();
    let mut boundary = vec![false; n];
    for f in &m.faces {
        for e in 0..3 {
            let (a, b) = (f[e] as usize, f[(e + 1) % 3] as usize);
            let shared = m
                .faces
                .iter()
                .filter(|g| g.contains(&(a as u32)) && g.contains(&(b as u32)))
                .count();
            if shared == 1 {
                boundary[a] = true;
                boundary[b] = true;
            }
        }
    }
    let keep: Vec<usize> = (0..n).filter(|&i| !boundary[i]).collect();
    let mut at = vec![usize::MAX; n];
    for (j, &i) in keep.iter().enumerate() {
        at[i] = j;
    }
    let mut t = Vec::new();
    for j in 0..n {
        for (i, v) in l.as_ref().row_idx_of_col(j).zip(l.as_ref().val_of_col(j)) {
            if at[i] != usize::MAX && at[j] != usize::MAX {
                t.push(faer::sparse::Triplet::new(at[i], at[j], *v));
            }
        }
    }
    let li = SparseColMat::try_new_from_triplets(keep.len(), keep.len(), &t).unwrap();
    let mi: Vec<f64> = keep.iter().map(|&i| mass[i]).collect();
    let s = agree(&li, &mi, 40, 1e-4);
    assert!(s.eigenvalues[0] > 0.0, "no zero eigenvalue under Dirichlet");
}

#[test]
fn warm_start_with_an_interior_shift_gives_the_cold_eigenvalues() {
    let a = bumpy(shapes::icosphere(4), 0.15);
    let mut b = a.clone();
    for p in &mut b.positions {
        p[2] *= 1.03; // a small smooth deformation, same connectivity
    }
    let (la, ma) = pencil(&a);
    let (lb, mb) = pencil(&b);
    let p = EigenParams {
        k: 30,
        tol: 1e-4,
        ..Default::default()
    };
    let tuning = SolverTuning {
        interior_shift: true,
        ..SolverTuning::default()
    };
    let (sa, _) = solve_pencil(&la, &ma, &p, None, &tuning).unwrap();
    let (cold, _) = solve_pencil(&lb, &mb, &p, None, &tuning).unwrap();
    let (warm, rep) = solve_pencil(&lb, &mb, &p, Some(sa.eigenvectors.as_ref()), &tuning).unwrap();
    assert!(rep.shift < 0.0 && rep.warm, "{rep:?}");
    for i in 0..30 {
        assert!(
            (cold.eigenvalues[i] - warm.eigenvalues[i]).abs() <= 1e-6 * cold.eigenvalues[29],
            "{i}: cold {} warm {}",
            cold.eigenvalues[i],
            warm.eigenvalues[i]
        );
    }
}

#[test]
fn tight_tolerances_keep_the_shift_below_the_spectrum() {
    // Inside, the rounding floor of the lowest pairs' residuals rises (see
    // factorise_interior), so at 1e-8 the solve shifts below.
    let m = bumpy(shapes::icosphere(4), 0.15);
    let (l, mass) = pencil(&m);
    let p = EigenParams {
        k: 30,
        tol: 1e-8,
        ..Default::default()
    };
    let (_, rep) = solve_pencil(&l, &mass, &p, None, &SolverTuning::default()).unwrap();
    assert!(rep.shift > 0.0, "{rep:?}");
}
