//! Eigensolver benchmark, printing JSON (one object per line; the summary last).
//!
//! ```text
//! cargo run --release --example bench_eigs -- one MESH [--subdiv S] [--k K] [--runs R] [--scipy]
//! cargo run --release --example bench_eigs -- table [--runs R] [--scipy]
//! cargo run --release --example bench_eigs -- warm [--runs R]
//! cargo run --release --example bench_eigs -- seq [--runs R] [--k K] [--fps F] [--frame I]
//! cargo run --release --example bench_eigs -- probe [--k K] [--p P] [--dt S]
//! cargo run --release --example bench_eigs -- frame [--frame I] [--frames N] [--resolution N] [--tol T] [--k K] [--warm-only]
//! cargo run --release --example bench_eigs -- apply MESH [--subdiv S] [--b B] [--reps R]
//! ```
//!
//! * `one`: cold solves of one mesh (Loop-subdivided S times), medians of R runs, peak
//!   resident memory of the process (VmHWM) and, with `--scipy`, scipy's
//!   `eigsh(L, k, M, sigma=-1e-8)` on the very same matrices (exported as Matrix Market
//!   and run by `examples/peer_scipy.py` in the same run, side by side).
//! * `table`: `one` for vertices ~2.9k, 11.6k, 46k, 104k (cow.off, subdivided; armadillo
//!   subdivided once) and k = 50, 100, 200, each in its own process so memory is per
//!   configuration.
//! * `warm`: a deforming sequence (man.off bent a little more each frame): cold vs warm on
//!   the next frame with the same connectivity, and with different connectivity (the next
//!   frame cropped like a partial scan).
//! * `seq`: cold vs warm on consecutive frames I, I+1 of the simulated dance at F fps
//!   (default 30): the full posed MakeHuman body (same faces) and the single-view
//!   captures of it (own vertices and components each frame, nearest-vertex transfer);
//!   wall and CPU medians, solves and Rayleigh–Ritz passes of both.
//! * `probe`: how close a previous frame's basis is to the next frame's eigenspace
//!   (posed body, frames dt apart): max / median relative residual of the k lowest Ritz
//!   pairs after Rayleigh–Ritz of (L, M) on the previous P-vector basis, on the span of
//!   the two previous bases, after steps on [Y, T Y] (T the shift-inverted operator),
//!   and with Krylov blocks grown from a sketch of the residuals. This is the evidence
//!   that the previous frame is worth only one or two of the eight decades a solve needs.
//! * `frame`: the daemon's eigen stage on simulated captures I+1 .. I+N (the daemon_bench
//!   frames: default resolution 328, ~9.8k vertices, daemon defaults k = 100,
//!   barycentric mass), each warm-started from the one before as the daemon does:
//!   operator assembly, the warm Neumann solve, and the Dirichlet solve warm (from the
//!   previous Dirichlet spectrum) and cold, one after the other; per frame the breakdown
//!   of each warm solve (symbolic / numeric factorisation, sparse solves,
//!   orthogonalisation, Rayleigh–Ritz, checks), then CPU-time and solve-count medians
//!   and how far warm and cold Dirichlet eigenvalues lie apart. `--tol` sets the
//!   relative residual target of all solves.
//! * `apply`: the shift-inverted operator alone (`ShiftInvert::apply`, the solver's
//!   sparse solves) on blocks of B columns (default 8), median of R (default 51) calls,
//!   with the factor's kind and size; compare `HKT_TRISOLVE=faer` (faer's own simplicial
//!   solve) and `HKT_EIGS_THREADS=1`.
//!
//! Data: /work/shared/data/cgal (override with HKT_DATA).

use hkt_track::mesh::{io, Mesh};
use hkt_track::operators::{self, matrix_market, MassKind, OperatorKind};
use hkt_track::spectrum::{solve, EigenParams, SolveReport, Spectrum, WarmStart};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn data_dir() -> PathBuf {
    std::env::var_os("HKT_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/work/shared/data/cgal"))
}

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn flag(args: &[String], name: &str) -> bool {
    args.iter().any(|a| a == name)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// CPU time of this process (all threads) in ms, from /proc/self/schedstat: under load
/// from other processes wall time inflates, CPU time much less.
fn cpu_ms() -> f64 {
    std::fs::read_to_string("/proc/self/schedstat")
        .ok()
        .and_then(|s| {
            s.split_whitespace()
                .next()
                .and_then(|t| t.parse::<f64>().ok())
        })
        .map(|ns| ns / 1e6)
        .unwrap_or(f64::NAN)
}

fn peak_rss_mib() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    for line in s.lines() {
        if let Some(rest) = line.strip_prefix("VmHWM:") {
            let kb: f64 = rest
                .trim()
                .trim_end_matches("kB")
                .trim()
                .parse()
                .unwrap_or(0.0);
            return kb / 1024.0;
        }
    }
    f64::NAN
}

/// `apply`: time the shift-inverted operator on blocks of `--b` columns.
fn run_apply(args: &[String]) {
    let name = args.get(2).cloned().unwrap_or_else(|| "cow.off".into());
    let subdiv: u32 = arg(args, "--subdiv", 1);
    let b: usize = arg(args, "--b", 8);
    let reps: usize = arg(args, "--reps", 51);
    let mesh = load_mesh(&name, subdiv);
    let ops = operators::build(&mesh, OperatorKind::Cotan, MassKind::Voronoi);
    let (l, m) = (&ops.stiffness, &ops.mass);
    let shift = hkt_track::spectrum::solver::default_shift(l, m);
    let (op, _, _, _) = hkt_track::spectrum::solver::factorise(l, m, shift, false).unwrap();
    let n = l.nrows();
    let x0 = faer::Mat::<f64>::from_fn(n, b, |i, j| (((i * 31 + j * 17) % 23) as f64 - 11.0) / 7.0);
    let mut x = x0.clone();
    let _team = hkt_track::spectrum::split::Team::new(n);
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        x.copy_from(&x0);
        let t = Instant::now();
        op.apply(x.as_mut());
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let checksum: f64 = (0..n).map(|i| x[(i, 0)]).sum();
    println!(
        "{}",
        serde_json::json!({"mode": "apply", "mesh": name, "subdiv": subdiv, "vertices": n,
            "b": b, "reps": reps, "factor_nnz": op.factor_nnz(),
            "median_ms": median(&mut times), "checksum": checksum})
    );
}

/// One Loop subdivision step (Loop 1987 weights; boundary edges/vertices use the cubic
/// B-spline rules), so subdivided meshes stay smooth like real scans.
fn loop_subdivide(m: &Mesh) -> Mesh {
    let n = m.vertex_count();
    let mut edge_id: HashMap<(u32, u32), usize> = HashMap::new();
    let mut edge_opp: Vec<Vec<u32>> = Vec::new();
    let mut edges: Vec<(u32, u32)> = Vec::new();
    for f in &m.faces {
        for c in 0..3 {
            let a = f[(c + 1) % 3];
            let b = f[(c + 2) % 3];
            let key = (a.min(b), a.max(b));
            let id = *edge_id.entry(key).or_insert_with(|| {
                edges.push(key);
                edge_opp.push(Vec::new());
                edges.len() - 1
            });
            edge_opp[id].push(f[c]);
        }
    }
    let mut nbr: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut boundary_nbr: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (e, &(a, b)) in edges.iter().enumerate() {
        nbr[a as usize].push(b);
        nbr[b as usize].push(a);
        if edge_opp[e].len() == 1 {
            boundary_nbr[a as usize].push(b);
            boundary_nbr[b as usize].push(a);
        }
    }
    let p = &m.positions;
    let mut pos = Vec::with_capacity(n + edges.len());
    for v in 0..n {
        let q = p[v];
        let new = if boundary_nbr[v].len() == 2 {
            let a = p[boundary_nbr[v][0] as usize];
            let b = p[boundary_nbr[v][1] as usize];
            [0, 1, 2].map(|i| 0.75 * q[i] + 0.125 * (a[i] + b[i]))
        } else if !boundary_nbr[v].is_empty() || nbr[v].is_empty() {
            q
        } else {
            let k = nbr[v].len() as f64;
            let c = 0.375 + 0.25 * (2.0 * std::f64::consts::PI / k).cos();
            let beta = (0.625 - c * c) / k;
            let mut s = [0.0; 3];
            for &u in &nbr[v] {
                for i in 0..3 {
                    s[i] += p[u as usize][i];
                }
            }
            [
                (1.0 - k * beta) * q[0] + beta * s[0],
                (1.0 - k * beta) * q[1] + beta * s[1],
                (1.0 - k * beta) * q[2] + beta * s[2],
            ]
        };
        pos.push(new);
    }
    for (e, &(a, b)) in edges.iter().enumerate() {
        let pa = p[a as usize];
        let pb = p[b as usize];
        let new = if edge_opp[e].len() == 2 {
            let pc = p[edge_opp[e][0] as usize];
            let pd = p[edge_opp[e][1] as usize];
            [0, 1, 2].map(|i| 0.375 * (pa[i] + pb[i]) + 0.125 * (pc[i] + pd[i]))
        } else {
            [0, 1, 2].map(|i| 0.5 * (pa[i] + pb[i]))
        };
        pos.push(new);
    }
    let mid = |a: u32, b: u32| (n + edge_id[&(a.min(b), a.max(b))]) as u32;
    let mut faces = Vec::with_capacity(4 * m.face_count());
    for &[a, b, c] in &m.faces {
        let ab = mid(a, b);
        let bc = mid(b, c);
        let ca = mid(c, a);
        faces.push([a, ab, ca]);
        faces.push([b, bc, ab]);
        faces.push([c, ca, bc]);
        faces.push([ab, bc, ca]);
    }
    Mesh::new(pos, faces)
}

fn load_mesh(name: &str, subdiv: u32) -> Mesh {
    let path = if Path::new(name).exists() {
        PathBuf::from(name)
    } else {
        data_dir().join(name)
    };
    let mut m = match io::load(&path) {
        Ok(l) => l.mesh,
        Err(e) => {
            // The error names the file.
            eprintln!("bench_eigs: {e}");
            std::process::exit(1)
        }
    };
    for _ in 0..subdiv {
        m = loop_subdivide(&m);
    }
    m
}

fn params(k: usize) -> EigenParams {
    EigenParams {
        k,
        tol: 1e-8,
        operator: OperatorKind::Cotan,
        mass: MassKind::Voronoi,
        ..Default::default()
    }
}

fn run_one(args: &[String]) {
    let name = args.get(2).cloned().unwrap_or_else(|| "cow.off".into());
    let subdiv: u32 = arg(args, "--subdiv", 0);
    let k: usize = arg(args, "--k", 100);
    let runs: usize = arg(args, "--runs", 3);
    let mesh = load_mesh(&name, subdiv);
    let p = params(k);
    let mut total = Vec::new();
    let mut factor = Vec::new();
    let mut solve_t = Vec::new();
    let mut oper = Vec::new();
    let mut last = None;
    let mut cpu = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        let c0 = cpu_ms();
        let (spec, rep) = solve(&mesh, &p, None).expect("solve");
        total.push(t.elapsed().as_secs_f64() * 1e3);
        cpu.push(cpu_ms() - c0);
        factor.push(rep.factor_ms);
        solve_t.push(rep.solve_ms);
        oper.push(rep.operator_ms);
        last = Some((spec, rep));
    }
    let (spec, rep) = last.unwrap();
    let mut out = serde_json::json!({
        "mode": "one",
        "mesh": name,
        "subdiv": subdiv,
        "vertices": mesh.vertex_count(),
        "k": k,
        "runs": runs,
        "median_total_ms": median(&mut total),
        "median_cpu_ms": median(&mut cpu),
        "median_operator_ms": median(&mut oper),
        "median_factor_ms": median(&mut factor),
        "median_solve_ms": median(&mut solve_t),
        "iterations": rep.iterations,
        "breakdown_ms": {"apply": rep.apply_ms, "orthogonalise": rep.orthogonalise_ms,
                         "rayleigh_ritz": rep.rayleigh_ritz_ms, "check": rep.check_ms,
                         "count": rep.count_ms},
        "solves": rep.solves,
        "factor_nnz": rep.factor_nnz,
        "strategy": rep.strategy,
        "max_rel_residual": rep.max_rel_residual,
        "orthogonality_error": rep.orthogonality_error,
        "lambda_k": spec.eigenvalues[k - 1],
        "peak_rss_mib": peak_rss_mib(),
    });
    if flag(args, "--scipy") {
        let dir = std::env::temp_dir().join(format!("hkt_bench_{}_{}", std::process::id(), k));
        std::fs::create_dir_all(&dir).unwrap();
        let ops = operators::build(&mesh, p.operator, p.mass);
        matrix_market::write_sparse(&dir.join("L.mtx"), &ops.stiffness).unwrap();
        matrix_market::write_diagonal(&dir.join("M.mtx"), &ops.mass).unwrap();
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/peer_scipy.py");
        let scipy_runs: usize = arg(args, "--scipy-runs", runs);
        let o = Command::new("python3")
            .arg(&script)
            .arg(&dir)
            .arg(k.to_string())
            .arg(scipy_runs.to_string())
            .output()
            .expect("python3");
        let text = String::from_utf8_lossy(&o.stdout);
        match serde_json::from_str::<serde_json::Value>(text.trim()) {
            Ok(v) => {
                let ours = out["median_total_ms"].as_f64().unwrap();
                let theirs = v["median_eigsh_ms"].as_f64().unwrap_or(f64::NAN);
                // compare eigenvalues
                let mut max_rel_diff: f64 = 0.0;
                if let Some(ev) = v["eigenvalues"].as_array() {
                    for (i, e) in ev.iter().enumerate().take(k) {
                        let e = e.as_f64().unwrap();
                        let d = (e - spec.eigenvalues[i]).abs() / spec.eigenvalues[k - 1];
                        max_rel_diff = max_rel_diff.max(d);
                    }
                }
                out["scipy"] = v;
                out["speedup_vs_scipy_eigsh"] = serde_json::json!(theirs / ours);
                out["max_eigenvalue_diff_vs_scipy_rel_lambda_k"] = serde_json::json!(max_rel_diff);
            }
            Err(_) => {
                out["scipy_error"] =
                    serde_json::json!(format!("{} {}", text, String::from_utf8_lossy(&o.stderr)));
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    println!("{}", serde_json::to_string(&out).unwrap());
}

fn run_table(args: &[String]) {
    let runs: usize = arg(args, "--runs", 3);
    let exe = std::env::current_exe().unwrap();
    let configs = [
        ("cow.off", 0u32),
        ("cow.off", 1),
        ("cow.off", 2),
        ("armadillo.off", 1),
    ];
    let ks: Vec<usize> = arg::<String>(args, "--ks", "50,100,200".into())
        .split(',')
        .filter_map(|s| s.parse().ok())
        .collect();
    let max_v: usize = arg(args, "--max-vertices", usize::MAX);
    let mut rows = Vec::new();
    for (name, s) in configs {
        for &k in &ks {
            let nverts_est = [2904usize, 11610, 46434, 104000]
                [s as usize + if name == "armadillo.off" { 2 } else { 0 }];
            if nverts_est > max_v {
                continue;
            }
            let r = if nverts_est > 60000 {
                1.max(runs / 2)
            } else {
                runs
            };
            let mut cmd = Command::new(&exe);
            cmd.arg("one").arg(name).arg("--subdiv").arg(s.to_string());
            cmd.arg("--k")
                .arg(k.to_string())
                .arg("--runs")
                .arg(r.to_string());
            if flag(args, "--scipy") && k == 100 {
                cmd.arg("--scipy");
                cmd.arg("--scipy-runs")
                    .arg(if nverts_est > 60000 { "1" } else { "3" });
            }
            let o = cmd.output().expect("child");
            let line = String::from_utf8_lossy(&o.stdout).trim().to_string();
            println!("{line}");
            if let Ok(v) = serde_json::from_str::<serde_json::Value>(&line) {
                rows.push(v);
            } else {
                eprintln!("{}", String::from_utf8_lossy(&o.stderr));
            }
        }
    }
    let summary: Vec<serde_json::Value> = rows
        .iter()
        .map(|v| {
            serde_json::json!({
                "vertices": v["vertices"], "k": v["k"],
                "median_total_ms": v["median_total_ms"],
                "peak_rss_mib": v["peak_rss_mib"],
                "scipy_median_ms": v["scipy"]["median_eigsh_ms"],
                "speedup": v["speedup_vs_scipy_eigsh"],
            })
        })
        .collect();
    println!("{}", serde_json::json!({"mode": "table", "rows": summary}));
}

/// Bend a mesh about the y axis: points rotate by an angle growing with height, like a
/// body leaning; `amount` in radians at the top.
fn bend(m: &Mesh, amount: f64) -> Mesh {
    let (lo, hi) = m.bounding_box().unwrap();
    let h = hi[1] - lo[1];
    let cx = 0.5 * (lo[0] + hi[0]);
    let mut out = m.clone();
    for p in &mut out.positions {
        let t = (p[1] - lo[1]) / h; // 0 at the feet, 1 at the top
        let a = amount * t * t;
        let (s, c) = a.sin_cos();
        let x = p[0] - cx;
        let y = p[1] - lo[1];
        p[0] = cx + c * x - s * y;
        p[1] = lo[1] + s * x + c * y;
    }
    out
}

/// Keep faces whose centroid lies on the camera's side (z above a cut), as a partial scan
/// would; re-index the kept vertices.
fn crop(m: &Mesh, frac: f64) -> Mesh {
    let (lo, hi) = m.bounding_box().unwrap();
    let cut = lo[2] + frac * (hi[2] - lo[2]);
    let mut map = vec![u32::MAX; m.vertex_count()];
    let mut pos = Vec::new();
    let mut faces = Vec::new();
    for f in 0..m.face_count() {
        let [a, b, c] = m.corners(f);
        if (a[2] + b[2] + c[2]) / 3.0 < cut {
            continue;
        }
        let mut nf = [0u32; 3];
        for (i, &v) in m.faces[f].iter().enumerate() {
            if map[v as usize] == u32::MAX {
                map[v as usize] = pos.len() as u32;
                pos.push(m.positions[v as usize]);
            }
            nf[i] = map[v as usize];
        }
        faces.push(nf);
    }
    // keep the largest component only (cropping can leave crumbs)
    let cropped = Mesh::new(pos, faces);
    let (nc, label) = hkt_track::mesh::topology::components(&cropped);
    if nc <= 1 {
        return cropped;
    }
    let mut count = vec![0usize; nc];
    for &l in &label {
        count[l as usize] += 1;
    }
    let big = (0..nc).max_by_key(|&c| count[c]).unwrap() as u32;
    let mut map = vec![u32::MAX; cropped.vertex_count()];
    let mut pos = Vec::new();
    for (v, &l) in label.iter().enumerate() {
        if l == big {
            map[v] = pos.len() as u32;
            pos.push(cropped.positions[v]);
        }
    }
    let faces = cropped
        .faces
        .iter()
        .filter(|f| label[f[0] as usize] == big)
        .map(|f| f.map(|v| map[v as usize]))
        .collect();
    Mesh::new(pos, faces)
}

/// Medians of `runs` cold and warm (from `prev`, `prev_spec`) solves of `next`, the
/// largest eigenvalue difference between the two (relative to lambda_k) and the reports of
/// the last run.
struct ComparedSolves {
    cold_solve_ms: f64,
    warm_solve_ms: f64,
    cold_total_ms: f64,
    warm_total_ms: f64,
    cold_cpu_ms: f64,
    warm_cpu_ms: f64,
    max_diff: f64,
    cold: SolveReport,
    warm: SolveReport,
}

fn compare_cold_warm(
    p: &EigenParams,
    prev: &Mesh,
    prev_spec: &Spectrum,
    next: &Mesh,
    runs: usize,
) -> ComparedSolves {
    let k = p.k;
    let (mut cold, mut warm) = (Vec::new(), Vec::new());
    let (mut cold_tot, mut warm_tot) = (Vec::new(), Vec::new());
    let (mut cold_cpu, mut warm_cpu) = (Vec::new(), Vec::new());
    let mut max_diff: f64 = 0.0;
    let mut last = None;
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        let c0 = cpu_ms();
        let (sc, rc) = solve(next, p, None).expect("cold");
        cold_cpu.push(cpu_ms() - c0);
        cold_tot.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let c0 = cpu_ms();
        let warm_start = WarmStart {
            mesh: prev,
            spectrum: prev_spec,
        };
        let (sw, rw) = solve(next, p, Some(warm_start)).expect("warm");
        warm_cpu.push(cpu_ms() - c0);
        warm_tot.push(t.elapsed().as_secs_f64() * 1e3);
        cold.push(rc.solve_ms);
        warm.push(rw.solve_ms);
        for i in 0..k {
            max_diff =
                max_diff.max((sc.eigenvalues[i] - sw.eigenvalues[i]).abs() / sc.eigenvalues[k - 1]);
        }
        last = Some((rc, rw));
    }
    let (cold_report, warm_report) = last.expect("at least one run");
    ComparedSolves {
        cold_solve_ms: median(&mut cold),
        warm_solve_ms: median(&mut warm),
        cold_total_ms: median(&mut cold_tot),
        warm_total_ms: median(&mut warm_tot),
        cold_cpu_ms: median(&mut cold_cpu),
        warm_cpu_ms: median(&mut warm_cpu),
        max_diff,
        cold: cold_report,
        warm: warm_report,
    }
}

fn run_warm(args: &[String]) {
    let runs: usize = arg(args, "--runs", 3);
    let k: usize = arg(args, "--k", 100);
    let name: String = arg(args, "--mesh", "man.off".to_string());
    let step: f64 = arg(args, "--step", 0.03);
    let base = load_mesh(&name, 0);
    let p = params(k);
    let f0 = bend(&base, 0.3);
    let f1 = bend(&base, 0.3 + step);
    let (s0, _) = solve(&f0, &p, None).expect("frame 0");
    let report = |label: &str, next: &Mesh| {
        let ComparedSolves {
            cold_solve_ms: mc,
            warm_solve_ms: mw,
            cold_total_ms: mct,
            warm_total_ms: mwt,
            max_diff,
            cold: rc,
            warm: rw,
            ..
        } = compare_cold_warm(&p, &f0, &s0, next, runs);
        println!(
            "{}",
            serde_json::json!({
                "mode": "warm", "case": label, "mesh": name, "vertices": next.vertex_count(),
                "prev_vertices": f0.vertex_count(), "k": k, "runs": runs, "bend_step_rad": step,
                "cold_solve_ms": mc, "warm_solve_ms": mw, "solve_speedup": mc / mw,
                "cold_total_ms": mct, "warm_total_ms": mwt, "total_speedup": mct / mwt,
                "cold_iterations": rc.iterations, "warm_iterations": rw.iterations,
                "cold_solves": rc.solves, "warm_solves": rw.solves,
                "fallback_to_cold": rw.fallback_to_cold, "transfer_ms": rw.transfer_ms,
                "symbolic_reused": rw.symbolic_reused,
                "max_eigenvalue_diff_rel_lambda_k": max_diff,
                "warm_max_rel_residual": rw.max_rel_residual,
            })
        );
    };
    report("same-connectivity", &f1);
    let partial = crop(&f1, 0.35);
    report("different-connectivity (cropped partial frame)", &partial);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Ok(t) = std::env::var("HKT_THREADS") {
        let t: usize = t.parse().unwrap_or(1);
        faer::set_global_parallelism(if t <= 1 {
            faer::Par::Seq
        } else {
            faer::Par::rayon(t)
        });
    }
    match args.get(1).map(String::as_str) {
        Some("one") => run_one(&args),
        Some("table") => run_table(&args),
        Some("warm") => run_warm(&args),
        Some("probe") => run_probe(&args),
        Some("apply") => run_apply(&args),
        Some("seq") => run_seq(&args),
        Some("frame") => run_frame(&args),
        _ => {
            eprintln!("usage: bench_eigs one MESH [--subdiv S] [--k K] [--runs R] [--scipy] | apply MESH [--subdiv S] [--b B] [--reps R] | table [--runs R] [--scipy] | warm [--runs R] [--k K] | seq [--runs R] [--k K] [--fps F] [--frame I] | probe [--k K] [--p P] [--dt S] | frame [--frame I] [--frames N] [--resolution N] [--tol T] [--k K] [--warm-only]");
            std::process::exit(2);
        }
    }
}

/// M-orthonormalise columns (SVQB twice, dropping directions below 1e-10 of the largest).
fn probe_svqb(v: &faer::Mat<f64>, m: &[f64]) -> faer::Mat<f64> {
    use faer::Mat;
    let mut x = v.clone();
    for j in 0..x.ncols() {
        let nrm: f64 = (0..x.nrows())
            .map(|i| m[i] * x[(i, j)] * x[(i, j)])
            .sum::<f64>()
            .sqrt();
        if nrm > 0.0 {
            for i in 0..x.nrows() {
                x[(i, j)] /= nrm;
            }
        }
    }
    for _ in 0..2 {
        let n = x.nrows();
        let p = x.ncols();
        let mut mx = Mat::<f64>::zeros(n, p);
        for j in 0..p {
            for i in 0..n {
                mx[(i, j)] = m[i] * x[(i, j)];
            }
        }
        let g = x.transpose() * &mx;
        let e = g.self_adjoint_eigen(faer::Side::Lower).unwrap();
        let s = e.S().column_vector();
        let smax = (0..p).map(|i| s[i]).fold(0.0, f64::max);
        let keep: Vec<usize> = (0..p).filter(|&i| s[i] > 1e-10 * smax).collect();
        let mut u = Mat::<f64>::zeros(p, keep.len());
        for (c, &i) in keep.iter().enumerate() {
            for r in 0..p {
                u[(r, c)] = e.U()[(r, i)] / s[i].sqrt();
            }
        }
        x = &x * &u;
    }
    x
}

/// Rayleigh–Ritz of (L, M) on span(v) (v M-orthonormal): ascending values, vectors.
fn probe_rr(
    l: &faer::sparse::SparseColMat<usize, f64>,
    v: &faer::Mat<f64>,
) -> (Vec<f64>, faer::Mat<f64>) {
    let lv = l * v;
    let g = v.transpose() * &lv;
    let e = g.self_adjoint_eigen(faer::Side::Lower).unwrap();
    let s = e.S().column_vector();
    ((0..v.ncols()).map(|i| s[i]).collect(), v * e.U())
}

fn run_probe(args: &[String]) {
    use hkt_track::simulate::{Body, Motion};
    use hkt_track::spectrum::{solver, verify};
    use rand_chacha::rand_core::SeedableRng;
    let k: usize = arg(args, "--k", 100);
    let p_cols: usize = arg(args, "--p", 120);
    let dt: f64 = arg(args, "--dt", 1.0 / 30.0);
    let body = Body::default_body();
    let pose = |t: f64| {
        let m = body.pose(&Motion::Dance { seed: 0 }, t);
        Mesh::new(m.positions, m.faces)
    };
    let f0 = pose(1.0);
    let f1 = pose(1.0 + dt);
    let mut p0 = params(p_cols);
    p0.tol = 1e-8;
    let (s0, _) = solve(&f0, &p0, None).expect("frame 0");
    let ops = operators::build(&f1, OperatorKind::Cotan, MassKind::Voronoi);
    let (l, m) = (&ops.stiffness, &ops.mass);
    let report = |label: &str, lam: &[f64], y: &faer::Mat<f64>| {
        let r = verify::residuals(l, m, lam, y.as_ref(), k, 1e-8);
        let mut v = r.per_pair[..k].to_vec();
        println!(
            "{}",
            serde_json::json!({
                "mode": "probe", "step": label, "vertices": y.nrows(), "columns": y.ncols(),
                "k": k, "dt_s": dt, "max_rel_residual": r.max_rel_residual,
                "median_rel_residual": median(&mut v),
                "guard_max_rel_residual": r.guard_max_rel_residual,
            })
        );
    };
    let y0 = probe_svqb(&s0.eigenvectors, m);
    let (lam, y) = probe_rr(l, &y0);
    report("RR on previous basis", &lam, &y);
    // two previous frames
    let fm1 = pose(1.0 - dt);
    let (sm1, _) = solve(&fm1, &p0, None).expect("frame -1");
    let mut two = faer::Mat::<f64>::zeros(y.nrows(), 2 * p_cols);
    two.as_mut()
        .subcols_mut(0, p_cols)
        .copy_from(&s0.eigenvectors);
    two.as_mut()
        .subcols_mut(p_cols, p_cols)
        .copy_from(&sm1.eigenvectors);
    let v2 = probe_svqb(&two, m);
    let (lam2, y2) = probe_rr(l, &v2);
    report(
        "RR on two previous bases",
        &lam2[..p_cols],
        &y2.subcols(0, p_cols).to_owned(),
    );
    let shift = solver::default_shift(l, m);
    let (op, _, _, _) = solver::factorise(l, m, shift, false).unwrap();
    // Block steps with the whole basis as block: RR on [Y, T Y] (P solves each).
    let mut yy = y.clone();
    for step in 0..3 {
        let mut z = yy.clone();
        op.apply(z.as_mut());
        let mut both = faer::Mat::<f64>::zeros(yy.nrows(), 2 * yy.ncols());
        both.as_mut().subcols_mut(0, yy.ncols()).copy_from(&yy);
        both.as_mut()
            .subcols_mut(yy.ncols(), yy.ncols())
            .copy_from(&z);
        let v = probe_svqb(&both, m);
        let (lv, yv) = probe_rr(l, &v);
        let keep = yy.ncols();
        yy = yv.subcols(0, keep).to_owned();
        report(
            &format!(
                "RR on [Y, T Y], step {} ({} solves)",
                step + 1,
                (step + 1) * keep
            ),
            &lv[..keep],
            &yy,
        );
    }
    let b: usize = arg(args, "--b", 8);
    let total: usize = arg(args, "--cols", 360);
    for (name, base) in [
        ("prev", y.clone()),
        ("two", y2.subcols(0, p_cols).to_owned()),
    ] {
        // Augmented Krylov: V = [Y, K(T, T R Omega)], exact L-RR every 40 columns.
        let lam_y: Vec<f64> = {
            let (l0, _) = probe_rr(l, &base);
            l0
        };
        let mut r = l * &base;
        for j in 0..base.ncols() {
            for i in 0..base.nrows() {
                r[(i, j)] -= lam_y[j] * m[i] * base[(i, j)];
            }
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut om = faer::Mat::<f64>::zeros(base.ncols(), b);
        for j in 0..b {
            for i in 0..base.ncols() {
                om[(i, j)] = rand::Rng::gen_range(&mut rng, -1.0..1.0);
            }
        }
        let mut blk = &r * &om;
        // r is an L-residual: C^{-1} r is the direction (apply divides by M first)
        for j in 0..b {
            for i in 0..blk.nrows() {
                blk[(i, j)] /= m[i];
            }
        }
        let mut v = base.clone();
        let mut solves = 0;
        while v.ncols() < total {
            op.apply(blk.as_mut());
            solves += b;
            for _ in 0..2 {
                let mut mb = blk.clone();
                for j in 0..b {
                    for i in 0..mb.nrows() {
                        mb[(i, j)] *= m[i];
                    }
                }
                let c = v.transpose() * &mb;
                blk = &blk - &v * &c;
            }
            blk = probe_svqb(&blk, m);
            let mut both = faer::Mat::<f64>::zeros(v.nrows(), v.ncols() + blk.ncols());
            both.as_mut().subcols_mut(0, v.ncols()).copy_from(&v);
            both.as_mut()
                .subcols_mut(v.ncols(), blk.ncols())
                .copy_from(&blk);
            v = both;
            if solves % 40 == 0 {
                let (lv, yv) = probe_rr(l, &v);
                report(
                    &format!("{name} + Krylov({b}) {solves} solves"),
                    &lv[..p_cols],
                    &yv.subcols(0, p_cols).to_owned(),
                );
            }
        }
    }
}

fn run_seq(args: &[String]) {
    use hkt_track::simulate::{SimParams, Simulator};
    let runs: usize = arg(args, "--runs", 3);
    let k: usize = arg(args, "--k", 100);
    let fps: f64 = arg(args, "--fps", 30.0);
    let first: usize = arg(args, "--frame", 30);
    let sim = Simulator::new(SimParams {
        fps,
        ..SimParams::default()
    })
    .expect("simulator");
    let a = sim.frame(first);
    let b = sim.frame(first + 1);
    let clean = |m: &Mesh| Mesh::new(m.positions.clone(), m.faces.clone());
    let cases = [
        ("body (same connectivity)", clean(&a.posed), clean(&b.posed)),
        (
            "capture (different connectivity)",
            clean(&a.capture.mesh),
            clean(&b.capture.mesh),
        ),
    ];
    let which: String = arg(args, "--case", "all".to_string());
    let p = params(k);
    for (ci, (label, f0, f1)) in cases.iter().enumerate() {
        if which != "all" && which != ci.to_string() {
            continue;
        }
        let (s0, _) = solve(f0, &p, None).expect("frame 0");
        let ComparedSolves {
            cold_solve_ms: mc,
            warm_solve_ms: mw,
            cold_total_ms: mct,
            warm_total_ms: mwt,
            cold_cpu_ms: mcc,
            warm_cpu_ms: mwc,
            max_diff,
            cold: rc,
            warm: rw,
        } = compare_cold_warm(&p, f0, &s0, f1, runs);
        println!(
            "{}",
            serde_json::json!({
                "mode": "seq", "case": label, "fps": fps, "frames": [first, first + 1],
                "vertices": f1.vertex_count(), "prev_vertices": f0.vertex_count(), "k": k,
                "runs": runs,
                "cold_solve_ms": mc, "warm_solve_ms": mw, "solve_speedup": mc / mw,
                "cold_total_ms": mct, "warm_total_ms": mwt, "total_speedup": mct / mwt,
                "cold_total_cpu_ms": mcc, "warm_total_cpu_ms": mwc, "cpu_speedup": mcc / mwc,
                "cold_iterations": rc.iterations, "warm_iterations": rw.iterations,
                "cold_solves": rc.solves, "warm_solves": rw.solves,
                "cold_breakdown_ms": [rc.apply_ms, rc.orthogonalise_ms, rc.rayleigh_ritz_ms, rc.check_ms],
                "warm_breakdown_ms": [rw.apply_ms, rw.orthogonalise_ms, rw.rayleigh_ritz_ms, rw.check_ms],
                "warm_strategy": rw.strategy,
                "fallback_to_cold": rw.fallback_to_cold, "transfer_ms": rw.transfer_ms,
                "max_eigenvalue_diff_rel_lambda_k": max_diff,
                "cold_max_rel_residual": rc.max_rel_residual,
                "warm_max_rel_residual": rw.max_rel_residual,
            })
        );
    }
}

fn breakdown(r: &SolveReport) -> serde_json::Value {
    serde_json::json!({
        "strategy": r.strategy, "warm": r.warm, "fallback_to_cold": r.fallback_to_cold,
        "operator_ms": r.operator_ms, "transfer_ms": r.transfer_ms,
        "symbolic_ms": r.symbolic_ms, "symbolic_reused": r.symbolic_reused,
        "numeric_factor_ms": r.factor_ms - r.symbolic_ms, "solve_ms": r.solve_ms,
        "apply_ms": r.apply_ms, "orthogonalise_ms": r.orthogonalise_ms,
        "rayleigh_ritz_ms": r.rayleigh_ritz_ms, "check_ms": r.check_ms,
        "iterations": r.iterations, "solves": r.solves, "zero_eigenvalues": r.zero_eigenvalues, "warm_iterations": r.warm_iterations,
        "warm_solve_ms": r.warm_solve_ms, "factor_nnz": r.factor_nnz,
        "max_rel_residual": r.max_rel_residual, "guard_max_rel_residual": r.guard_max_rel_residual,
        "count_check": r.count_check, "count_ms": r.count_ms, "rejected": r.rejected,
    })
}

fn max_rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let top = a.last().copied().unwrap_or(1.0).abs();
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / top)
        .fold(0.0, f64::max)
}

fn run_frame(args: &[String]) {
    use hkt_track::features::boundary::solve_dirichlet_with;
    use hkt_track::simulate::{SimParams, Simulator};
    use hkt_track::spectrum::solver::solve_with_operators;
    let first: usize = arg(args, "--frame", 10);
    let count: usize = arg(args, "--frames", 4);
    let resolution: usize = arg(args, "--resolution", 328);
    let tol: f64 = arg(args, "--tol", 1e-8);
    let cold_too = !flag(args, "--warm-only");
    let k: usize = arg(args, "--k", hkt_track::config::Config::default().eigen.k);
    let mut sp = SimParams::default();
    sp.capture.resolution = resolution;
    let sim = Simulator::new(sp).expect("simulator");
    let clean = |m: &Mesh| Mesh::new(m.positions.clone(), m.faces.clone());
    // the daemon's eigen settings (config defaults), tolerance from the command line
    let p = EigenParams {
        tol,
        k,
        ..hkt_track::config::Config::default().eigen.params()
    };
    let mut prev = clean(&sim.frame(first).capture.mesh);
    let (mut pn, _) = solve(&prev, &p, None).expect("frame I Neumann");
    let (mut pd, _) = solve_dirichlet_with(&prev, &p, None, None)
        .expect("frame I Dirichlet")
        .expect("capture is open");
    // CPU ms of each solve (sequential, so the process's CPU time is the solve's)
    let (mut neu, mut dc, mut dw) = (vec![], vec![], vec![]);
    let (mut neu_s, mut dc_s, mut dw_s) = (vec![], vec![], vec![]);
    let (mut nc, mut nc_s) = (vec![], vec![]);
    let mut diff: f64 = 0.0;
    let mut ops_ms = vec![];
    for f in first + 1..=first + count {
        let mesh = clean(&sim.frame(f).capture.mesh);
        let t = Instant::now();
        let ops = operators::build(&mesh, p.operator, p.mass);
        ops_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let c = cpu_ms();
        let warm = WarmStart {
            mesh: &prev,
            spectrum: &pn,
        };
        let (sn, rn) = solve_with_operators(&mesh, &ops, &p, Some(warm)).expect("Neumann");
        neu.push(cpu_ms() - c);
        neu_s.push(rn.solves as f64);
        let c = cpu_ms();
        let warm = WarmStart {
            mesh: &prev,
            spectrum: &pd,
        };
        let (sdw, rdw) = solve_dirichlet_with(&mesh, &p, Some(&ops), Some(warm))
            .expect("Dirichlet warm")
            .expect("open");
        dw.push(cpu_ms() - c);
        dw_s.push(rdw.solves as f64);
        if cold_too {
            let c = cpu_ms();
            let (_, rnc) = solve_with_operators(&mesh, &ops, &p, None).expect("Neumann cold");
            nc.push(cpu_ms() - c);
            nc_s.push(rnc.solves as f64);
            let c = cpu_ms();
            let (sdc, rdc) = solve_dirichlet_with(&mesh, &p, Some(&ops), None)
                .expect("Dirichlet cold")
                .expect("open");
            dc.push(cpu_ms() - c);
            dc_s.push(rdc.solves as f64);
            diff = diff.max(max_rel_diff(&sdc.eigenvalues, &sdw.eigenvalues));
        }
        println!(
            "{}",
            serde_json::json!({"frame": f, "vertices": mesh.vertex_count(),
                "neumann_warm": breakdown(&rn), "dirichlet_warm": breakdown(&rdw)})
        );
        prev = mesh;
        pn = sn;
        pd = sdw;
    }
    println!(
        "{}",
        serde_json::json!({
            "mode": "frame", "frames": [first + 1, first + count], "resolution": resolution,
            "k": p.k, "tol": tol, "tune": std::env::var("HKT_EIGS_TUNE").ok(),
            "median_cpu_ms": {
                "operators_wall": median(&mut ops_ms), "neumann_warm": median(&mut neu),
                "neumann_cold": median(&mut nc),
                "dirichlet_warm": median(&mut dw), "dirichlet_cold": median(&mut dc),
            },
            "median_solves": {
                "neumann_warm": median(&mut neu_s), "neumann_cold": median(&mut nc_s),
                "dirichlet_warm": median(&mut dw_s), "dirichlet_cold": median(&mut dc_s),
            },
            "dirichlet_warm_vs_cold_max_eigenvalue_diff_rel_lambda_k": diff,
            // what the solver's workspace pool holds after these solves (spectrum::pool)
            "pool": {"matrices": hkt_track::spectrum::pool::pooled().0,
                     "mb": hkt_track::spectrum::pool::pooled().1 as f64 / 1e6},
        })
    );
}
