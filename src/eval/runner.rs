//! Run the matcher on pairs with ground truth and tabulate the scores (the paper's Table 1).
//!
//! Each pair is matched by every configured method (HKT two-level, HKT one-level, HKS
//! nearest neighbour by default). Eigensolves are cached per mesh within a run (the
//! shapes of several pairs are the same complete body), prepared shapes per mesh and
//! method, geodesic solvers per target. Times reported per pair are those of the
//! pipeline stages the paper times: "HKS" = [`hkt::prepare_shape`] of both shapes
//! (descriptors and features), "HKT" = [`hkt::match_shapes`]; the eigensolve is reported
//! apart, as the paper does. A closed shape against an open scan is also matched through
//! virtual scans ([`hkt::views::match_pair`]); their time (eigensolves included) is
//! reported apart as well, in [`ViewsUsed`].

use std::collections::HashMap;
use std::fmt::Write as _;
use std::time::Instant;

use super::geodesic::GeodesicSolver;
use super::metrics::{score_matching, MatchScore};
use super::pairs::Pair;
use super::EvalError;
use crate::hkt::{self, MatchParams, Method, Shape};
use crate::spectrum::{self, EigenParams, Spectrum};

/// One matcher configuration to evaluate.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MethodSpec {
    /// Column label (`hkt`, `hkt-1level`, `hks-nn`).
    pub label: String,
    /// Matcher parameters.
    pub params: MatchParams,
}

impl MethodSpec {
    /// HKT with the two-level hierarchy, HKT one-level, and the HKS nearest-neighbour
    /// baseline, all from `base`.
    pub fn standard(base: &MatchParams) -> Vec<MethodSpec> {
        vec![
            MethodSpec {
                label: "hkt".into(),
                params: MatchParams {
                    method: Method::Hkt,
                    one_level: false,
                    ..base.clone()
                },
            },
            MethodSpec {
                label: "hkt-1level".into(),
                params: MatchParams {
                    method: Method::Hkt,
                    one_level: true,
                    ..base.clone()
                },
            },
            MethodSpec {
                label: "hks-nn".into(),
                params: MatchParams {
                    method: Method::HksNn,
                    ..base.clone()
                },
            },
        ]
    }
}

/// Parameters of an evaluation run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EvalParams {
    /// Eigensolver parameters (k eigenpairs per mesh).
    pub eigen: EigenParams,
    /// Methods to run on each pair.
    pub methods: Vec<MethodSpec>,
}

impl Default for EvalParams {
    fn default() -> Self {
        Self {
            eigen: EigenParams::default(),
            methods: MethodSpec::standard(&MatchParams::default()),
        }
    }
}

impl EvalParams {
    /// The default matcher (`hkt`) beside one variant labelled `label`, for an A/B of
    /// one setting on the same pairs.
    pub fn hkt_against(label: &str, variant: MatchParams) -> Self {
        Self {
            methods: vec![
                MethodSpec {
                    label: "hkt".into(),
                    params: MatchParams::default(),
                },
                MethodSpec {
                    label: label.into(),
                    params: variant,
                },
            ],
            ..Self::default()
        }
    }
}

/// One method's result on one pair.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MethodResult {
    /// Method label.
    pub method: String,
    /// Features detected on A and B.
    pub features: [usize; 2],
    /// Milliseconds to prepare both shapes (HKS + features; measured once per mesh).
    pub hks_ms: f64,
    /// Milliseconds to match.
    pub hkt_ms: f64,
    /// Scores against ground truth.
    pub score: MatchScore,
    /// Why the method failed on this pair, if it did (then `score` is empty).
    pub error: Option<String>,
    /// Set when the matches came through virtual scans of the complete shape
    /// ([`hkt::views`]): the best direction, how many were tried, and their total time
    /// (eigensolves included; not part of `hkt_ms`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub views: Option<ViewsUsed>,
}

/// How [`hkt::views`] matched a pair.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ViewsUsed {
    /// The best direction.
    pub best: hkt::views::ViewTry,
    /// Directions tried.
    pub tried: usize,
    /// The best direction's matches dropped as inconsistent with the others.
    pub dropped: usize,
    /// Matches other directions agreed on, added to the best one's.
    pub added: usize,
    /// Milliseconds for all of them.
    pub ms: f64,
    /// Summed scores of the direct match it replaced.
    pub direct_score: f64,
    /// Of `ms`, summed over the directions: virtual captures and their eigensolves ...
    pub eigen_ms: f64,
    /// ... and their HKS, features and matching (the part comparable with `hks_ms +
    /// hkt_ms`).
    pub match_ms: f64,
    /// Directions whose spectra an earlier method's search had computed (their
    /// `eigen_ms` is the capture and the look-up only).
    pub cached: usize,
}

/// All methods on one pair.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PairResult {
    /// Pair name.
    pub pair: String,
    /// How it was made.
    pub description: String,
    /// Vertices of A and B.
    pub vertices: [usize; 2],
    /// Share of A's vertices present in B.
    pub overlap: f64,
    /// Milliseconds of the eigensolves of A and B (0 when taken from the cache).
    pub eigen_ms: [f64; 2],
    /// Per method.
    pub results: Vec<MethodResult>,
    /// Why the pair could not be evaluated at all (eigensolve or geodesic failure).
    pub error: Option<String>,
}

/// One cached eigensolve.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EigenEntry {
    /// Mesh key.
    pub mesh: String,
    /// Vertices.
    pub vertices: usize,
    /// Milliseconds.
    pub ms: f64,
    /// Max relative residual reported by the solver.
    pub max_rel_residual: f64,
}

/// Everything an evaluation run measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EvalReport {
    /// Parameters used.
    pub params: EvalParams,
    /// Per pair.
    pub pairs: Vec<PairResult>,
    /// Eigensolves done.
    pub eigensolves: Vec<EigenEntry>,
    /// Wall-clock milliseconds of the whole run.
    pub total_ms: f64,
}

/// Caches that live for one evaluation run.
#[derive(Default)]
pub struct Evaluator {
    spectra: HashMap<String, Spectrum>,
    /// Dirichlet spectra (boundary correction) by mesh key and number of pairs.
    dirichlet: HashMap<(String, usize), Option<Spectrum>>,
    shapes: HashMap<(String, String), (Shape, f64)>,
    geodesics: HashMap<String, GeodesicSolver>,
    eigensolves: Vec<EigenEntry>,
}

impl std::fmt::Debug for Evaluator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Evaluator")
            .field("spectra", &self.spectra.len())
            .field("shapes", &self.shapes.len())
            .field("geodesics", &self.geodesics.len())
            .finish()
    }
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl Evaluator {
    /// Fresh caches.
    pub fn new() -> Self {
        Self::default()
    }

    /// Drop cached spectra and shapes of meshes not in `keep` (bounds memory over a run).
    pub fn retain(&mut self, keep: &std::collections::HashSet<String>) {
        self.spectra.retain(|k, _| keep.contains(k));
        self.dirichlet.retain(|(k, _), _| keep.contains(k));
        self.shapes.retain(|(k, _), _| keep.contains(k));
    }

    /// The eigensolves done so far.
    pub fn eigensolves(&self) -> &[EigenEntry] {
        &self.eigensolves
    }

    fn spectrum(
        &mut self,
        key: &str,
        mesh: &crate::mesh::Mesh,
        eigen: &EigenParams,
    ) -> Result<(Spectrum, f64), EvalError> {
        if let Some(s) = self.spectra.get(key) {
            return Ok((s.clone(), 0.0));
        }
        let t0 = Instant::now();
        let (s, rep) = spectrum::solve(mesh, eigen, None).map_err(|e| EvalError::Pair {
            pair: key.into(),
            reason: format!("eigensolve: {e}"),
        })?;
        let ms = ms_since(t0);
        tracing::info!(mesh = key, vertices = mesh.vertex_count(), ms, "eigensolve");
        self.eigensolves.push(EigenEntry {
            mesh: key.into(),
            vertices: mesh.vertex_count(),
            ms,
            max_rel_residual: rep.max_rel_residual,
        });
        self.spectra.insert(key.into(), s.clone());
        Ok((s, ms))
    }

    /// Prepare (or fetch) the shape of mesh `key` for `method`; returns a clone of the
    /// prepared shape's cache slot index and the preparation time.
    fn shape(
        &mut self,
        key: &str,
        mesh: &crate::mesh::Mesh,
        spectrum: Spectrum,
        eigen: &EigenParams,
        method: &MethodSpec,
    ) -> Result<f64, EvalError> {
        let ck = (key.to_string(), method.label.clone());
        if let Some((_, ms)) = self.shapes.get(&ck) {
            return Ok(*ms);
        }
        let dk = (key.to_string(), method.params.features.dirichlet_pairs);
        if !self.dirichlet.contains_key(&dk) {
            let t0 = Instant::now();
            // The run's eigensolver settings (operator, mass, tolerance) for the
            // Dirichlet pencil too; its pair count comes from the feature parameters.
            let d = crate::features::boundary::dirichlet_for(mesh, eigen, &method.params.features)
                .map_err(|e| EvalError::Pair {
                    pair: key.into(),
                    reason: format!("Dirichlet eigensolve: {e}"),
                })?;
            if let Some((_, rep)) = &d {
                let ms = ms_since(t0);
                tracing::info!(mesh = key, ms, "Dirichlet eigensolve");
                self.eigensolves.push(EigenEntry {
                    mesh: format!("{key}/dirichlet"),
                    vertices: mesh.vertex_count(),
                    ms,
                    max_rel_residual: rep.max_rel_residual,
                });
            }
            self.dirichlet.insert(dk.clone(), d.map(|x| x.0));
        }
        let dirichlet = self.dirichlet.get(&dk).cloned().flatten();
        let t0 = Instant::now();
        let shape = hkt::prepare_shape_mixed(mesh.clone(), spectrum, dirichlet, &method.params)
            .map_err(|e| EvalError::Pair {
                pair: key.into(),
                reason: format!("prepare ({}): {e}", method.label),
            })?;
        let ms = ms_since(t0);
        self.shapes.insert(ck, (shape, ms));
        Ok(ms)
    }

    /// Run every method of `params` on `pair` and score the matches.
    pub fn evaluate(&mut self, pair: &Pair, params: &EvalParams) -> Result<PairResult, EvalError> {
        let (sa, ea) = self.spectrum(&pair.a_key, &pair.a, &params.eigen)?;
        let (sb, eb) = self.spectrum(&pair.b_key, &pair.b, &params.eigen)?;
        if !self.geodesics.contains_key(&pair.target.name) {
            let t0 = Instant::now();
            let g = GeodesicSolver::new(&pair.target.mesh)?;
            tracing::info!(
                target = pair.target.name,
                ms = ms_since(t0),
                "geodesic solver"
            );
            self.geodesics.insert(pair.target.name.clone(), g);
        }
        let mut results = Vec::with_capacity(params.methods.len());
        // The methods look at the same virtual scans (when the pair is complete against
        // partial): their eigensolves are done once.
        let views = hkt::views::ViewCache::new();
        for m in &params.methods {
            results.push(self.run_method(pair, m, &params.eigen, &sa, &sb, &views));
        }
        Ok(PairResult {
            pair: pair.name.clone(),
            description: pair.description.clone(),
            vertices: [pair.a.vertex_count(), pair.b.vertex_count()],
            overlap: pair.overlap(),
            eigen_ms: [ea, eb],
            results,
            error: None,
        })
    }

    fn run_method(
        &mut self,
        pair: &Pair,
        m: &MethodSpec,
        eigen: &EigenParams,
        sa: &Spectrum,
        sb: &Spectrum,
        views_cache: &hkt::views::ViewCache,
    ) -> MethodResult {
        let fail = |e: String| MethodResult {
            method: m.label.clone(),
            features: [0, 0],
            hks_ms: 0.0,
            hkt_ms: 0.0,
            score: MatchScore::default(),
            error: Some(e),
            views: None,
        };
        let pa = match self.shape(&pair.a_key, &pair.a, sa.clone(), eigen, m) {
            Ok(ms) => ms,
            Err(e) => return fail(e.to_string()),
        };
        let pb = match self.shape(&pair.b_key, &pair.b, sb.clone(), eigen, m) {
            Ok(ms) => ms,
            Err(e) => return fail(e.to_string()),
        };
        let a = &self.shapes[&(pair.a_key.clone(), m.label.clone())].0;
        let b = &self.shapes[&(pair.b_key.clone(), m.label.clone())].0;
        let t0 = Instant::now();
        let pm = match hkt::views::match_pair_cached(a, b, eigen, &m.params, Some(views_cache)) {
            Ok(x) => x,
            Err(e) => return fail(format!("match: {e}")),
        };
        // Not part of the HKT time (the view search holds eigensolves).
        let hkt_ms = ms_since(t0) - pm.views_ms();
        let mut features = [a.features.len(), b.features.len()];
        let views = pm.used().map(|v| {
            let complete = match v.side {
                hkt::views::Complete::A => 0,
                hkt::views::Complete::B => 1,
            };
            features[complete] = v.complete_features.len();
            ViewsUsed {
                best: v.best.clone(),
                tried: v.tried.len(),
                dropped: v.dropped,
                added: v.added,
                ms: v.ms,
                direct_score: pm.direct_score,
                eigen_ms: v.tried.iter().map(|t| t.eigen_ms).sum(),
                match_ms: v.tried.iter().map(|t| t.match_ms).sum(),
                cached: v.tried.iter().filter(|t| t.cached).count(),
            }
        });
        let matching = pm.matching;
        // Matches name internal vertices of the prepared meshes; their source_index is the
        // pair mesh's numbering (identity there), which the truth arrays use.
        let to_pair = |s: &Shape, v: usize| {
            s.mesh
                .source_index
                .get(v)
                .map_or(usize::MAX, |&x| x as usize)
        };
        let matches: Vec<(usize, usize)> = matching
            .matches
            .iter()
            .map(|mm| (to_pair(a, mm.a), to_pair(b, mm.b)))
            .collect();
        let solver = &self.geodesics[&pair.target.name];
        let score = score_matching(
            &matches,
            &pair.truth_a,
            &pair.truth_b,
            &pair.present_a,
            &pair.target.mesh,
            solver,
        );
        MethodResult {
            method: m.label.clone(),
            features,
            hks_ms: pa + pb,
            hkt_ms,
            score,
            error: None,
            views,
        }
    }
}

/// Format a report as the paper's Table 1, one row per pair and method.
pub fn format_table(report: &EvalReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<16} {:>6} {:>6} {:>5}  {:<11} {:>9} {:>6} {:>6} {:>6} {:>6} {:>7} {:>6} {:>8}",
        "pair",
        "#V1",
        "#V2",
        "ovl",
        "method",
        "features",
        "HKS s",
        "HKT s",
        "Eq.8",
        "P@5%",
        "P@10%",
        "match",
        "halluc"
    );
    for p in &report.pairs {
        if let Some(e) = &p.error {
            let _ = writeln!(
                s,
                "{:<16} {:>6} {:>6} {:>5.2}  failed: {e}",
                p.pair, p.vertices[0], p.vertices[1], p.overlap
            );
        }
        for (i, r) in p.results.iter().enumerate() {
            let (name, v1, v2, ovl) = if i == 0 {
                (
                    p.pair.clone(),
                    p.vertices[0].to_string(),
                    p.vertices[1].to_string(),
                    format!("{:.2}", p.overlap),
                )
            } else {
                (String::new(), String::new(), String::new(), String::new())
            };
            if let Some(e) = &r.error {
                let _ = writeln!(
                    s,
                    "{name:<16} {v1:>6} {v2:>6} {ovl:>5}  {:<11} failed: {e}",
                    r.method
                );
                continue;
            }
            let sc = &r.score;
            let _ = writeln!(
                s,
                "{name:<16} {v1:>6} {v2:>6} {ovl:>5}  {:<11} {:>9} {:>6.3} {:>6.3} {:>6.2} {:>6.2} {:>7.2} {:>6} {:>8}",
                r.method,
                format!("{}/{}", r.features[0], r.features[1]),
                r.hks_ms / 1e3,
                r.hkt_ms / 1e3,
                sc.eq8_mean,
                sc.precision_5,
                sc.precision_10,
                sc.matches,
                format!("{} ({:.0}%)", sc.hallucinated, 100.0 * sc.hallucinated_share),
            );
            if let Some(v) = &r.views {
                let _ = writeln!(
                    s,
                    "{:<16} {:>6} {:>6} {:>5}  via virtual scans of the complete shape: best at azimuth {:.1}, elevation {:.0} degrees ({} vertices; {} matches dropped, {} added from the others), {} tried in {:.1} s (summed: eigensolves {:.1} s{}, HKS + HKT {:.2} s); direct match scored {:.1}",
                    "", "", "", "",
                    v.best.azimuth_deg,
                    v.best.elevation_deg,
                    v.best.vertices,
                    v.dropped,
                    v.added,
                    v.tried,
                    v.ms / 1e3,
                    v.eigen_ms / 1e3,
                    if v.cached > 0 {
                        format!(", {} of the scans' spectra from the method above", v.cached)
                    } else {
                        String::new()
                    },
                    v.match_ms / 1e3,
                    v.direct_score
                );
            }
        }
    }
    let eig: f64 = report.eigensolves.iter().map(|e| e.ms).sum();
    let _ = writeln!(
        s,
        "\n{} eigensolves, {:.1} s in all (not in HKS/HKT times); run {:.1} s.",
        report.eigensolves.len(),
        eig / 1e3,
        report.total_ms / 1e3
    );
    let _ = writeln!(
        s,
        "ovl = share of A's vertices present in B; P@x% = matches within x% of sqrt(area) \
         (geodesic on the complete target); halluc = matches from A points absent in B; \
         Eq.8 in mean edge lengths, measured on the complete target."
    );
    s
}

/// Evaluate `pairs` (already built) with fresh caches.
pub fn evaluate_all(pairs: &[Pair], params: &EvalParams) -> EvalReport {
    let t0 = Instant::now();
    let mut ev = Evaluator::new();
    let mut out = Vec::with_capacity(pairs.len());
    for (i, p) in pairs.iter().enumerate() {
        // One pair failing (say an eigensolve that does not verify) is reported in its
        // row; the rest of the table still gets measured.
        let r = ev.evaluate(p, params).unwrap_or_else(|e| {
            tracing::warn!(pair = p.name, error = %e, "pair failed");
            PairResult {
                pair: p.name.clone(),
                description: p.description.clone(),
                vertices: [p.a.vertex_count(), p.b.vertex_count()],
                overlap: p.overlap(),
                eigen_ms: [0.0, 0.0],
                results: Vec::new(),
                error: Some(e.to_string()),
            }
        });
        out.push(r);
        let keep = pairs[i + 1..]
            .iter()
            .flat_map(|q| [q.a_key.clone(), q.b_key.clone()])
            .collect();
        ev.retain(&keep);
    }
    EvalReport {
        params: params.clone(),
        pairs: out,
        eigensolves: ev.eigensolves.clone(),
        total_ms: ms_since(t0),
    }
}
