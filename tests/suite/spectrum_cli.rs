//! The `hkt-track eigs` contract: one JSON object on stdout with the documented keys,
//! `--warm-from` reporting both solves, `--export-matrices` round-tripping L and M, and a
//! one-line error with a non-zero exit on bad input.

use hkt_track::mesh::{shapes, Mesh};
use hkt_track::operators::{self, matrix_market, MassKind, OperatorKind};
use std::io::Write;
use std::path::Path;
use std::process::Command;

fn write_off(path: &Path, m: &Mesh) {
    let mut f = std::fs::File::create(path).unwrap();
    writeln!(f, "OFF\n{} {} 0", m.vertex_count(), m.face_count()).unwrap();
    for p in &m.positions {
        writeln!(f, "{:.17} {:.17} {:.17}", p[0], p[1], p[2]).unwrap();
    }
    for t in &m.faces {
        writeln!(f, "3 {} {} {}", t[0], t[1], t[2]).unwrap();
    }
}

fn two_spheres() -> Mesh {
    shapes::union(&[
        shapes::icosphere(3),
        shapes::translated(&shapes::icosphere(3), [3.0, 0.0, 0.0]),
    ])
}

/// `a.off`, an icosphere, and `b.off`, the same faces stretched along `axis` by `factor`
/// (a previous frame and the next one, for warm starts).
fn sphere_and_stretched(
    dir: &Path,
    level: u32,
    axis: usize,
    factor: f64,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let (a, b) = (dir.join("a.off"), dir.join("b.off"));
    let m = shapes::icosphere(level);
    write_off(&a, &m);
    let mut m2 = m.clone();
    for p in &mut m2.positions {
        p[axis] *= factor;
    }
    write_off(&b, &m2);
    (a, b)
}

fn eigs(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hkt-track"))
        .arg("eigs")
        .args(args)
        .output()
        .expect("run hkt-track")
}

fn eigs_json_with_threads(mesh: &Path, threads: &str) -> serde_json::Value {
    let mesh = mesh.to_str().unwrap();
    eigs_json_with_env(&[mesh, "--k", "30"], ("HKT_EIGS_THREADS", threads))
}

/// `eigs ARGS --json` with one environment variable set; the parsed output.
fn eigs_json_with_env(args: &[&str], (key, value): (&str, &str)) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_hkt-track"))
        .arg("eigs")
        .args(args)
        .arg("--json")
        .env(key, value)
        .output()
        .expect("run hkt-track");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The split kernels (spectrum::split) take the same two halves on one thread and on two,
/// so the spectrum is the same bits either way. 10,242 vertices: above the split size.
#[test]
fn one_and_two_kernel_threads_give_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = dir.path().join("sphere5.off");
    write_off(&mesh, &shapes::icosphere(5));
    let one = eigs_json_with_threads(&mesh, "1");
    let two = eigs_json_with_threads(&mesh, "2");
    assert_eq!(one["solve"]["kernel_threads"], 1);
    // A partner thread is made whenever two threads are asked for (whatever the cores).
    assert_eq!(two["solve"]["kernel_threads"], 2);
    assert_eq!(one["eigenvalues"], two["eigenvalues"]);
    assert_eq!(one["max_rel_residual"], two["max_rel_residual"]);
    assert_eq!(one["orthogonality_error"], two["orthogonality_error"]);
    assert!(one["max_rel_residual"].as_f64().unwrap() <= 1e-8);
}

/// The solver's reused workspaces (spectrum::pool) have other column strides than fresh
/// matrices; the spectrum must not depend on that. Three solves in one process (the
/// previous frame, then this one cold and warm), so the later ones run on pooled buffers
/// (at 10k vertices and k = 60 the basis and the Ritz vectors are above the pool's 8 MB).
#[test]
fn pooled_workspaces_give_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = sphere_and_stretched(dir.path(), 5, 0, 1.1);
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    let run = |pool: &str| {
        eigs_json_with_env(&[b, "--k", "60", "--warm-from", a], ("HKT_EIGS_POOL", pool))
    };
    let fresh = run("0");
    let pooled = run("1");
    assert_eq!(fresh["eigenvalues"], pooled["eigenvalues"]);
    assert_eq!(fresh["max_rel_residual"], pooled["max_rel_residual"]);
    assert_eq!(fresh["orthogonality_error"], pooled["orthogonality_error"]);
    assert_eq!(
        fresh["warm"]["warm_iterations"],
        pooled["warm"]["warm_iterations"]
    );
    assert!(pooled["max_rel_residual"].as_f64().unwrap() <= 1e-8);
}

#[test]
fn json_output_has_the_contract_keys() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = dir.path().join("two.off");
    write_off(&mesh, &two_spheres());
    let out = eigs(&[mesh.to_str().unwrap(), "--k", "10", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        text.trim().lines().count(),
        1,
        "one JSON object on one line"
    );
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(v["vertices"], 1284);
    assert_eq!(v["faces"], 2560);
    assert_eq!(v["components"], 2);
    assert_eq!(v["k"], 10);
    let ev: Vec<f64> = v["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(ev.len(), 10);
    assert!(ev.windows(2).all(|w| w[0] <= w[1]));
    assert!(
        ev[0].abs() < 1e-8 && ev[1].abs() < 1e-8 && ev[2] > 1.0,
        "{ev:?}"
    );
    assert!(v["max_rel_residual"].as_f64().unwrap() <= 1e-8);
    assert!(v["orthogonality_error"].as_f64().unwrap() <= 1e-8);
    for key in ["load", "operator", "factor", "solve", "total"] {
        assert!(
            v["timings_ms"][key].as_f64().unwrap() >= 0.0,
            "timings_ms.{key}"
        );
    }
}

#[test]
fn warm_from_reports_cold_and_warm() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = sphere_and_stretched(dir.path(), 4, 2, 1.05);
    let out = eigs(&[
        b.to_str().unwrap(),
        "--k",
        "20",
        "--json",
        "--warm-from",
        a.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "cold_solve_ms",
        "warm_solve_ms",
        "cold_iterations",
        "warm_iterations",
    ] {
        assert!(v["warm"][key].is_number(), "warm.{key} in {}", v["warm"]);
    }
    assert_eq!(v["warm"]["same_connectivity"], true);
}

#[test]
fn exported_matrices_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = dir.path().join("s.off");
    let m = shapes::icosphere(2);
    write_off(&mesh, &m);
    let mdir = dir.path().join("mtx");
    let out = eigs(&[
        mesh.to_str().unwrap(),
        "--k",
        "5",
        "--mass",
        "voronoi",
        "--export-matrices",
        mdir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let l = matrix_market::read_sparse(&mdir.join("L.mtx")).unwrap();
    let mm = matrix_market::read_sparse(&mdir.join("M.mtx")).unwrap();
    let ops = operators::build(&m, OperatorKind::Cotan, MassKind::Voronoi);
    assert_eq!(l.val().len(), ops.stiffness.val().len());
    // same entries (OFF stores 17 digits, so the rebuilt operator agrees closely)
    let rows = l.symbolic().row_idx();
    let rows2 = ops.stiffness.symbolic().row_idx();
    for j in 0..l.ncols() {
        let a: Vec<_> = l
            .as_ref()
            .col_range(j)
            .map(|p| (rows[p], l.val()[p]))
            .collect();
        let b: Vec<_> = ops
            .stiffness
            .as_ref()
            .col_range(j)
            .map(|p| (rows2[p], ops.stiffness.val()[p]))
            .collect();
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.0, y.0);
            assert!((x.1 - y.1).abs() <= 1e-12 * (1.0 + y.1.abs()));
        }
    }
    assert_eq!(mm.val().len(), m.vertex_count());
    for (x, y) in mm.val().iter().zip(&ops.mass) {
        assert!((x - y).abs() <= 1e-14 * y);
    }
}

#[test]
fn bad_input_is_one_line_and_nonzero_exit() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.off");
    let out = eigs(&[missing.to_str().unwrap(), "--k", "5"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let last = err.trim().lines().last().unwrap_or("");
    assert!(last.starts_with("hkt-track: error:"), "{err}");
    assert!(last.contains("missing.off"), "{err}");
    // k larger than the mesh: typed error, not a panic
    let small = dir.path().join("small.off");
    write_off(&small, &shapes::icosphere(0));
    let out = eigs(&[small.to_str().unwrap(), "--k", "50"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("too few"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}
