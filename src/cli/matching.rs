//! `hkt-track match A B --out FILE.json`: sparse correspondences between two scans.
//!
//! Loads both meshes (any supported format, any vertex order, any scale), solves their
//! spectra, detects features and matches them with the heat kernel tensor (or the HKS
//! nearest-neighbour baseline), and writes one JSON object:
//!
//! ```text
//! {"a": {"path", "vertices" (those matched: fewer than the file's when simplified),
//!        "file_vertices", "area", "features": [file vertex, ...]},
//!  "b": {...},
//!  "matches": [{"a": i, "b": j, "score": s}, ...],   // i, j: vertex numbers of the files
//!  "timings_ms": {"load_a", "load_b", "eigs_a", "eigs_b", "hks_a", "hks_b",
//!                 "features_a", "features_b", "kernels_a", "kernels_b", "hkt", "total",
//!                 "views" (only when virtual scans were searched),
//!                 "simplify_a", "simplify_b" (only for a scan simplified, --simplify)},
//!  "views": null or {"complete": "a"|"b", "used", "best": {...}, "tried": [...] (each
//!                    direction's matches, score and distortion, which rank it),
//!                    "dropped", "added" (the best direction's matches dropped as
//!                    inconsistent, and added from the others), "direct_score"},
//!  "params": {"match": {...}, "eigen": {...}},
//!  "producer": "hkt-track VERSION (output revision N)" (crate::producer),
//!  "stats": {...}, "solve": {"a": {...}, "b": {...}}}
//! ```
//!
//! `score` is the match's confidence in [0, 1]. A match's ends are vertices at or near
//! features: relocation ends A's unmatched features at any vertex of B, and the
//! polishing moves either end a vertex or so ([`crate::hkt::polish`]). A closed shape
//! against an open scan (a complete body against a single-view capture) is matched
//! through virtual scans of the closed one ([`crate::hkt::views`]); then `views` says from which direction and
//! whether its matches were kept (`used`: they scored higher than the direct match), and
//! when they were, the complete shape's `features` are its vertices under that scan's
//! features. `--config FILE` reads the `[match]`, `[eigen]` and `[mesh]` tables of the
//! configuration file (`config/hkt-track.toml`; `[mesh.smooth]` denoises both scans'
//! positions before their spectra, as the tracker does); flags override. Without it
//! nothing is smoothed.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use serde_json::json;

use crate::hkt::{self, MatchParams, Method, Shape};
use crate::mesh::io::load;
use crate::mesh::simplify::{simplify as simplify_mesh, SimplifyParams, DENSE_HINT_VERTICES};
use crate::mesh::smooth::{denoise, SmoothParams};
use crate::spectrum::{self, EigenParams};

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// First scan (PLY, OBJ, OFF, STL).
    pub a: PathBuf,
    /// Second scan.
    pub b: PathBuf,
    /// Output JSON file.
    #[arg(long)]
    pub out: PathBuf,
    /// Configuration file (its match, eigen and mesh tables).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Skip the upper (cluster) level of the matching hierarchy.
    #[arg(long)]
    pub one_level: bool,
    /// Matching method.
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Number of eigenpairs (default: the config's eigen.k, else 200).
    #[arg(long)]
    pub k: Option<usize>,
    /// Seed of the triangle sampling.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Match directly even when one scan is closed and the other open (by default the
    /// closed one is then matched through virtual depth scans of it: `[match.views]`).
    #[arg(long)]
    pub no_views: bool,
    /// Simplify a scan with more vertices than this to this many before matching (quadric
    /// half-edge collapses that keep file vertices, so the matches still name them;
    /// default: the config's mesh.simplify.target_vertices, else never).
    #[arg(long, value_name = "VERTICES")]
    pub simplify: Option<usize>,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Eigenpairs used when neither `--k` nor a config says otherwise: enough to resolve the
/// default smallest HKS time on partial body scans.
pub const DEFAULT_K: usize = 200;

/// Run the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let t_total = Instant::now();
    let (mut mp, mut ep, smooth, mut simplify) = match &args.config {
        Some(path) => {
            let cfg = crate::config::Config::load(path)?;
            (
                cfg.matching.params(),
                cfg.eigen.params(),
                cfg.mesh.smooth,
                cfg.mesh.simplify,
            )
        }
        None => (
            MatchParams::default(),
            EigenParams {
                k: DEFAULT_K,
                ..EigenParams::default()
            },
            // Without a config no smoothing, as before the tracker's defaults moved
            // into `SmoothParams::default()`; `--config` gives the tracker's.
            SmoothParams {
                iterations: 0,
                ..SmoothParams::default()
            },
            SimplifyParams::default(),
        ),
    };
    if let Some(v) = args.simplify {
        simplify.target_vertices = v;
        if let Err((_, message)) = simplify.check() {
            anyhow::bail!("--simplify {message}");
        }
    }
    mp.features.set_pair_floor();
    if args.one_level {
        mp.one_level = true;
    }
    if let Some(m) = args.method {
        mp.method = m;
    }
    if let Some(s) = args.seed {
        mp.seed = s;
    }
    if args.no_views {
        mp.views.mode = hkt::views::ViewMode::Never;
    }
    if let Some(k) = args.k {
        if k < 3 {
            anyhow::bail!("--k must be at least 3, got {k}");
        }
        ep.k = k;
    }

    let mut timings = serde_json::Map::new();
    let mut denoised = serde_json::Map::new();
    let mut prep = |path: &Path, tag: &str| -> anyhow::Result<(Shape, serde_json::Value, usize)> {
        let t = Instant::now();
        let loaded = load(path).with_context(|| format!("loading {}", path.display()))?;
        timings.insert(format!("load_{tag}"), json!(ms(t)));
        let mut mesh = loaded.mesh;
        if simplify.target_vertices == 0 && mesh.vertex_count() > DENSE_HINT_VERTICES {
            tracing::warn!(
                path = %path.display(),
                vertices = mesh.vertex_count(),
                "dense scan: its eigensolve will take long (k = 100 on an 88k-vertex \
                 capture took 15x as long as on the same capture simplified to 10k); \
                 --simplify 20000 matches a subset of its vertices, named as in the file"
            );
        }
        if simplify.applies_to(mesh.vertex_count()) {
            let t = Instant::now();
            mesh = simplify_mesh(&mesh, &simplify).mesh;
            timings.insert(format!("simplify_{tag}"), json!(ms(t)));
        }
        // As the tracker does with the same config: the spectrum of denoised positions.
        let d = denoise(&mesh, &smooth);
        denoised.insert(
            tag.to_string(),
            serde_json::to_value(crate::export::DenoiseRecord::from(&d))?,
        );
        if let Some(p) = d.positions {
            mesh.positions = p;
        }
        let t = Instant::now();
        let (spec, report) = spectrum::solve(&mesh, &ep, None)
            .with_context(|| format!("eigensolve of {}", path.display()))?;
        timings.insert(format!("eigs_{tag}"), json!(ms(t)));
        let t = Instant::now();
        let dirichlet = crate::features::boundary::dirichlet_for(&mesh, &ep, &mp.features)
            .with_context(|| format!("Dirichlet eigensolve of {}", path.display()))?
            .map(|d| d.0);
        timings.insert(format!("eigs_dirichlet_{tag}"), json!(ms(t)));
        let shape = hkt::prepare_shape_mixed(mesh, spec, dirichlet, &mp)
            .with_context(|| format!("features of {}", path.display()))?;
        timings.insert(format!("hks_{tag}"), json!(shape.timings.hks_ms));
        timings.insert(format!("features_{tag}"), json!(shape.timings.features_ms));
        timings.insert(format!("kernels_{tag}"), json!(shape.timings.kernels_ms));
        Ok((shape, serde_json::to_value(&report)?, loaded.file_vertices))
    };
    let (sa, rep_a, fva) = prep(&args.a, "a")?;
    let (sb, rep_b, fvb) = prep(&args.b, "b")?;
    let t = Instant::now();
    let pm = hkt::views::match_pair(&sa, &sb, &ep, &mp).context("matching")?;
    timings.insert("hkt".into(), json!(ms(t) - pm.views_ms()));
    if pm.views.is_some() {
        timings.insert("views".into(), json!(pm.views_ms()));
    }
    let m = &pm.matching;
    timings.insert("total".into(), json!(ms(t_total)));

    // Through virtual scans, the complete shape's features are those of its best scan.
    let complete_features = |which: hkt::views::Complete| {
        pm.used()
            .filter(|v| v.side == which)
            .map(|v| v.complete_features.clone())
    };
    let side = |s: &Shape, path: &Path, fv: usize, which: hkt::views::Complete| {
        let features = complete_features(which).unwrap_or_else(|| s.features.clone());
        let tag = if which == hkt::views::Complete::A {
            "a"
        } else {
            "b"
        };
        json!({
            "path": path.display().to_string(),
            "vertices": s.mesh.vertex_count(),
            "file_vertices": fv,
            "area": s.area,
            "denoise": denoised.get(tag),
            "features": features.iter().map(|&v| s.mesh.source_index[v]).collect::<Vec<_>>(),
        })
    };
    let matches: Vec<serde_json::Value> = m
        .matches
        .iter()
        .map(|x| {
            json!({
                "a": sa.mesh.source_index[x.a],
                "b": sb.mesh.source_index[x.b],
                "score": x.score,
            })
        })
        .collect();
    let views_json = pm.views.as_ref().map(|v| {
        json!({
            "complete": v.side,
            "used": pm.used_views,
            "best": v.best,
            "tried": v.tried,
            "dropped": v.dropped,
            "added": v.added,
            "direct_score": pm.direct_score,
        })
    });
    let out = json!({
        "a": side(&sa, &args.a, fva, hkt::views::Complete::A),
        "b": side(&sb, &args.b, fvb, hkt::views::Complete::B),
        "views": views_json,
        "matches": matches,
        "timings_ms": timings,
        "params": {"match": mp, "eigen": ep},
        "producer": crate::producer(),
        "stats": m.stats,
        "solve": {"a": rep_a, "b": rep_b},
    });
    write_atomic(&args.out, &serde_json::to_vec_pretty(&out)?)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let count = |which, s: &Shape| complete_features(which).map_or(s.features.len(), |f| f.len());
    eprintln!(
        "{} matches between {} features of {} and {} of {} -> {}",
        m.matches.len(),
        count(hkt::views::Complete::A, &sa),
        args.a.display(),
        count(hkt::views::Complete::B, &sb),
        args.b.display(),
        args.out.display()
    );
    if let Some(v) = &pm.views {
        let complete = match v.side {
            hkt::views::Complete::A => args.a.display(),
            hkt::views::Complete::B => args.b.display(),
        };
        if pm.used_views {
            eprintln!(
                "(through virtual scans of the complete {complete}: best of {} directions at azimuth {:.1}, elevation {:.0} degrees; {} of its matches dropped as inconsistent, {} added that other directions agree on)",
                v.tried.len(),
                v.best.azimuth_deg,
                v.best.elevation_deg,
                v.dropped,
                v.added
            );
        } else {
            eprintln!(
                "(virtual scans of the complete {complete} scored lower than the direct match, which is kept)"
            );
        }
    }
    Ok(())
}

/// Write through a temporary file in the same folder, then rename: readers never see a
/// half-written result.
fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out.json".into());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}
