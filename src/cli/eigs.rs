//! `hkt-track eigs`: the lowest eigenpairs of a mesh's Laplace–Beltrami operator, verified.
//!
//! Loads and cleans the mesh, builds the cotangent stiffness and lumped mass, solves, and
//! prints either a short summary or (with `--json`) one JSON object on stdout:
//!
//! ```text
//! {"mesh": PATH, "vertices": n, "faces": f, "components": c, "k": k,
//!  "eigenvalues": [...ascending, first ~0...], "max_rel_residual": r,
//!  "orthogonality_error": e, "timings_ms": {"load","operator","factor","solve","total"},
//!  "solve": {full SolveReport, with "count_check": {"sigma", "expected", "counted"}},
//!  "clean": {clean-up report},
//!  "warm": {...}  // only with --warm-from
//! }
//! ```
//!
//! With `--warm-from PREV` the previous mesh is solved first (not timed), then this mesh
//! is solved cold and warm-started from it, and both solves are reported:
//! `warm.cold_solve_ms`, `warm.cold_iterations`, `warm.warm_solve_ms`,
//! `warm.warm_iterations`, `warm.speedup`, `warm.fallback_to_cold`. The eigenvalues
//! printed are the warm solve's.

use crate::mesh::io::{load_with, LoadOptions};
use crate::mesh::topology;
use crate::operators::{self, matrix_market, MassKind, OperatorKind};
use crate::spectrum::{solve, EigenParams, WarmStart};
use anyhow::Context;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Mesh file (PLY, OBJ, OFF, STL).
    pub mesh: PathBuf,
    /// Number of eigenpairs (lowest first).
    #[arg(long, default_value_t = 100)]
    pub k: usize,
    /// Max relative residual accepted.
    #[arg(long, default_value_t = 1e-8)]
    pub tol: f64,
    /// Stiffness operator: plain cotangent or intrinsic-Delaunay (robust).
    #[arg(long, value_enum, default_value_t = OperatorKind::Cotan)]
    pub operator: OperatorKind,
    /// Lumped mass matrix.
    #[arg(long, value_enum, default_value_t = MassKind::Barycentric)]
    pub mass: MassKind,
    /// Previous frame's mesh: also solve warm-started from its basis and report both.
    #[arg(long, value_name = "PREV_MESH")]
    pub warm_from: Option<PathBuf>,
    /// Print one JSON object on stdout instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// Write L.mtx and M.mtx (Matrix Market) into this directory.
    #[arg(long, value_name = "DIR")]
    pub export_matrices: Option<PathBuf>,
    /// Leave out (and report) connected components with fewer vertices than this.
    #[arg(long, default_value_t = 0)]
    pub min_component_vertices: usize,
    /// Seed of the random start block.
    #[arg(long, default_value_t = EigenParams::default().seed)]
    pub seed: u64,
}

/// Run the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let t_total = Instant::now();
    let opts = LoadOptions {
        min_component_vertices: args.min_component_vertices,
        ..Default::default()
    };
    let t = Instant::now();
    let loaded =
        load_with(&args.mesh, &opts).with_context(|| format!("loading {}", args.mesh.display()))?;
    let load_ms = ms(t);
    let mesh = &loaded.mesh;
    if args.k == 0 {
        anyhow::bail!("--k must be at least 1");
    }
    if !(args.tol > 0.0 && args.tol < 1.0) {
        anyhow::bail!("--tol must be in (0, 1), got {}", args.tol);
    }
    let params = EigenParams {
        k: args.k,
        tol: args.tol,
        operator: args.operator,
        mass: args.mass,
        seed: args.seed,
        ..Default::default()
    };
    let (components, _) = topology::components(mesh);

    if let Some(dir) = &args.export_matrices {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let ops = operators::build(mesh, args.operator, args.mass);
        let lp = dir.join("L.mtx");
        let mp = dir.join("M.mtx");
        matrix_market::write_sparse(&lp, &ops.stiffness)
            .with_context(|| format!("writing {}", lp.display()))?;
        matrix_market::write_diagonal(&mp, &ops.mass)
            .with_context(|| format!("writing {}", mp.display()))?;
    }

    let mut warm_json = serde_json::Value::Null;
    let (spec, report) = match &args.warm_from {
        None => solve(mesh, &params, None)
            .with_context(|| format!("eigensolve of {}", args.mesh.display()))?,
        Some(prev_path) => {
            let prev = load_with(prev_path, &opts)
                .with_context(|| format!("loading {}", prev_path.display()))?;
            let (prev_spec, _) = solve(&prev.mesh, &params, None)
                .with_context(|| format!("eigensolve of {}", prev_path.display()))?;
            let (_, cold) = solve(mesh, &params, None)
                .with_context(|| format!("cold eigensolve of {}", args.mesh.display()))?;
            let (spec, warm) = solve(
                mesh,
                &params,
                Some(WarmStart {
                    mesh: &prev.mesh,
                    spectrum: &prev_spec,
                }),
            )
            .with_context(|| format!("warm eigensolve of {}", args.mesh.display()))?;
            warm_json = serde_json::json!({
                "from": prev_path,
                "same_connectivity": warm.same_connectivity,
                "cold_solve_ms": cold.solve_ms,
                "cold_factor_ms": cold.factor_ms,
                "cold_iterations": cold.iterations,
                "cold_solves": cold.solves,
                "warm_solve_ms": warm.solve_ms,
                "warm_factor_ms": warm.factor_ms,
                "warm_iterations": warm.iterations,
                "warm_solves": warm.solves,
                "transfer_ms": warm.transfer_ms,
                "fallback_to_cold": warm.fallback_to_cold,
                "speedup": cold.solve_ms / warm.solve_ms.max(1e-9),
            });
            (spec, warm)
        }
    };
    let total_ms = ms(t_total);
    if args.json {
        let out = serde_json::json!({
            "mesh": args.mesh,
            "vertices": mesh.vertex_count(),
            "faces": mesh.face_count(),
            "components": components,
            "k": args.k,
            "operator": args.operator,
            "mass": args.mass,
            "eigenvalues": spec.eigenvalues,
            "max_rel_residual": report.max_rel_residual,
            "orthogonality_error": report.orthogonality_error,
            "zero_eigenvalues": report.zero_eigenvalues,
            "timings_ms": {
                "load": load_ms,
                "operator": report.operator_ms,
                "factor": report.factor_ms,
                "solve": report.solve_ms,
                "total": total_ms,
            },
            "solve": report,
            "clean": loaded.report,
            "warm": warm_json,
        });
        println!("{}", serde_json::to_string(&out)?);
    } else {
        let ev = &spec.eigenvalues;
        let show: Vec<String> = ev.iter().take(6).map(|v| format!("{v:.6e}")).collect();
        println!(
            "{}: {} vertices, {} faces, {} component(s)",
            args.mesh.display(),
            mesh.vertex_count(),
            mesh.face_count(),
            components
        );
        println!(
            "k = {}: eigenvalues {} ... {:.6e}",
            args.k,
            show.join(" "),
            ev[ev.len() - 1]
        );
        let count = match &report.count_check {
            Some(c) => format!(
                ", {} of {} eigenvalues below {:.4e} found (Sylvester count)",
                c.expected, c.counted, c.sigma
            ),
            None => String::new(),
        };
        println!(
            "verified: max rel residual {:.1e} (tol {:.0e}), M-orthonormality error {:.1e}, {} zero eigenvalue(s){count}, strategy {}",
            report.max_rel_residual, args.tol, report.orthogonality_error, report.zero_eigenvalues, report.strategy
        );
        println!(
            "time: load {:.0} ms, operator {:.0} ms, factor {:.0} ms, solve {:.0} ms ({} iterations, {} solves, {} kernel thread(s)), total {:.0} ms",
            load_ms, report.operator_ms, report.factor_ms, report.solve_ms, report.iterations, report.solves, report.kernel_threads, total_ms
        );
        if !warm_json.is_null() {
            println!(
                "warm start: {:.0} ms ({} iterations) vs cold {:.0} ms ({} iterations): {:.1}x{}",
                warm_json["warm_solve_ms"].as_f64().unwrap_or(0.0),
                warm_json["warm_iterations"],
                warm_json["cold_solve_ms"].as_f64().unwrap_or(0.0),
                warm_json["cold_iterations"],
                warm_json["speedup"].as_f64().unwrap_or(0.0),
                if report.fallback_to_cold {
                    " (warm attempt fell back to cold)"
                } else {
                    ""
                }
            );
        }
    }
    Ok(())
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
