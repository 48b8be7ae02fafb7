//! Heat kernel tensor matching: tensor over feature triangles, power iteration, discretisation.
//!
//! Pipeline of [`match_shapes`] for [`Method::Hkt`]:
//!
//! 1. (two-level only) cluster centres at the extrema of the first two non-trivial
//!    eigenfunctions ([`hierarchy`]), an HKT on the centres at time `tau_upper`, and for
//!    every first-shape centre the second-shape centres scoring `>= relax * best`
//!    (the paper's 80 % rule). Features belong to the centre with the largest heat kernel.
//!    With fewer than three centres on either scan (open scans: the first eigenfunctions
//!    peak on the cut boundary, where no centre may sit) there is no upper level and
//!    the rest is one-level matching, at the one-level time `tau_one`.
//! 2. Candidate matches: for every feature of A the `candidates` nearest features of B
//!    in log-HKS space, restricted (two-level) to features of B in clusters allowed for
//!    the feature's cluster. One tensor is built over all these restricted candidates, so
//!    triangles may span cluster pairs (this is the per-cluster-pair HKT of the paper with
//!    the cross-cluster triangles kept: stronger constraints for the same search space).
//! 3. The tensor ([`tensor`]), power iteration, greedy one-to-one discretisation of the
//!    assignment scores `>= min_assignment` (Eq. 3).
//! 4. Outlier rejection the paper leaves open: every match must be geometrically
//!    consistent with the others, i.e. its mean affinity over the triangles it forms with
//!    pairs of other matches must be `>= min_support`; the least consistent match is
//!    dropped until all pass. That mean affinity (in [0, 1]) is the match's `score`.
//! 5. Beyond the paper, growth from landmarks ([`grow`]): when enough matches survive
//!    (`grow_min_seeds`, `grow_min_seed_share`), they serve as landmarks and every feature
//!    of A is compared with every feature of B through its diffusion distances to them at
//!    `grow_tau`; mutual best pairs that most landmarks agree with and whose triangles
//!    with the landmarks pass the orientation-aware affinity test join, and the whole set
//!    is pruned by pairwise distance agreement. After a growth round the `score` of every
//!    match is its share of agreeing matches (in [0, 1]); without one it stays the
//!    triangle support of step 4.
//!
//! 6. Relocation ([`locate`]): with enough matches, every unmatched feature of A is
//!    located on B's vertices from them (`relocate`).
//! 7. Refinement: every match's B end may move within `refine_radius` to the vertex
//!    whose landmark distances agree clearly better with its A end's (`refine_*`). On the
//!    eval pairs (2026-12-15) it lowered Eq. 8 on every pair (partial-partial 1.35 ->
//!    0.87, james 0.43 -> 0.21 mean edge lengths) and the mean geodesic error. Last, a
//!    match whose nearest other matches still disagree with its end is dropped
//!    (partial-partial: its two worst matches, Eq. 8 0.87 -> 0.70; james, pose: none).
//! 8. Polishing ([`polish`]): both ends of every match may move a vertex or so, to where
//!    their straight-line distances to the nearest other matches agree best (local
//!    geometry pins an end down more finely than descriptors). On the eval pairs it
//!    lowered Eq. 8 on every pair (partial-partial 0.70 -> 0.42, holes 0.75 -> 0.65,
//!    noise 0.57 -> 0.48, james 0.21 -> 0.17, pose 0.60 -> 0.59 mean edge lengths).
//!
//! Times are relative to the scan's own area, `tau = t / A`: the defaults
//! `tau_two = 0.006` and `tau_one = 0.01` play the role of the paper's t = 20 and t = 60
//! (the paper does not say what its t is relative to). All quantities are
//! area-normalised, so a uniform scale change of either scan changes nothing.
//!
//! Orientation: the angles of a triangle equal those of its mirror image, so each
//! triangle also carries `o = ((p2 - p1) x (p3 - p1)) . n / |..|`, its orientation against
//! the mean outward normal of its corners, and the tensor's distance is
//! `|theta_1 - theta_2|^2 + orientation_weight * (o_1 - o_2)^2`: a left-right swap
//! (which reverses every triangle's orientation) pays `4 o^2` on every triangle.
//!
//! ```
//! use hkt_track::hkt::MatchParams;
//! let p = MatchParams::default();
//! assert!(p.tau_two < p.tau_one && p.relax == 0.8);
//! ```

pub mod agree;
pub mod grow;
pub mod hierarchy;
pub mod locate;
pub mod points;
pub mod polish;
pub mod surface_fit;
pub mod tensor;
pub mod views;

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::features::{self, Feature, FeatureParams, Graph, NormalSpectrum};
use crate::mesh::Mesh;
use crate::spectrum::Spectrum;
use points::PointSet;
use tensor::{Candidates, TensorParams, Verifier};

/// Matching method.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Heat kernel tensor (the paper).
    #[default]
    Hkt,
    /// Nearest neighbour in HKS descriptor space (the paper's foil).
    HksNn,
}

/// Matcher parameters. Times are `t / A`, lengths are in units of `sqrt(A)` (A = the
/// scan's surface area), so none of them depends on the scan's scale.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MatchParams {
    /// Method.
    pub method: Method,
    /// Skip the upper (cluster) level of the hierarchy.
    pub one_level: bool,
    /// Seed for triangle sampling.
    pub seed: u64,
    /// Estimate the log-time shift between the scans from their descriptors (for scans
    /// of very different area, e.g. partial vs complete); off = trust the area
    /// normalisation alone.
    pub align_time: bool,
    /// HKS and feature detection.
    pub features: FeatureParams,
    /// Candidate matches per feature (nearest in HKS space, asked both ways).
    pub candidates: usize,
    /// At most this many candidates per feature after merging both ways.
    pub max_candidates: usize,
    /// Diffusion time of the triangle distances, one-level matching.
    pub tau_one: f64,
    /// Diffusion time of the triangle distances, lower level of two-level matching.
    pub tau_two: f64,
    /// Diffusion time of the centre level.
    pub tau_upper: f64,
    /// Pairs with a normalised heat kernel `4 pi tau h(x, y)` below this are not used.
    pub eps_h: f64,
    /// Triangles sampled per feature of the first scan (the paper: 64).
    pub triangles_per_feature: usize,
    /// Nearest candidate triangles kept per sampled triangle.
    pub triangle_neighbours: usize,
    /// Weight of the orientation term (0 = plain, mirror-blind HKT).
    pub orientation_weight: f64,
    /// Power iterations at most.
    pub iterations: usize,
    /// Discretisation keeps assignment scores at least this (row-normalised, in [0, 1]).
    pub min_assignment: f64,
    /// A match needs a mean triangle affinity with the other matches of at least this.
    pub min_support: f64,
    /// ... over at least this many triangles.
    pub min_support_triangles: usize,
    /// Local-extremum radius of cluster centres (units of `sqrt(A)`).
    pub centre_radius: f64,
    /// Centres closer than this are duplicates (units of `sqrt(A)`).
    pub centre_separation: f64,
    /// Centre candidates scoring at least `relax * best` stay allowed (the paper: 0.8).
    pub relax: f64,
    /// Rounds of growing the verified matches from landmark distances ([`grow`]); 0 = off.
    pub grow_rounds: usize,
    /// Diffusion time of the landmark distances.
    pub grow_tau: f64,
    /// Verified tensor matches needed before growing (a handful of matches may all be
    /// wrong together; growing from them would only multiply the error).
    pub grow_min_seeds: usize,
    /// ... and at least this share of the smaller scan's features (a handful of seeds
    /// on scans with many features is more likely a consistent mistake, such as pieces of
    /// a mirror image, than a small overlap).
    pub grow_min_seed_share: f64,
    /// Agreement width of a landmark distance (units of `sqrt(A)` of the second scan).
    pub grow_sigma: f64,
    /// Landmarks seen from both scans needed to propose a match.
    pub grow_min_anchors: usize,
    /// Share of those landmarks that must agree.
    pub grow_min_fraction: f64,
    /// A proposal's mean triangle affinity with pairs of landmarks (orientation
    /// included) must be at least this.
    pub grow_min_support: f64,
    /// Locate every feature of A on B's vertices from the verified matches ([`locate`]):
    /// matches then end at the best-agreeing vertex of B, not only at B's features.
    pub relocate: bool,
    /// Verified matches needed before relocating (and at least `grow_min_seed_share` of
    /// the smaller scan's features, as for growth).
    pub relocate_min_landmarks: usize,
    /// Rounds of relocation (each round's located points are landmarks for the next).
    pub relocate_rounds: usize,
    /// Diffusion time of the landmark distances when relocating (`t / A` of A).
    pub locate_tau: f64,
    /// Agreement width when relocating (units of B's `sqrt(area)`).
    pub locate_sigma: f64,
    /// Share of the landmarks that must agree with a located point.
    pub locate_min_fraction: f64,
    /// Landmarks weigh less with distance from the point, on this length scale (units of
    /// `sqrt(A)`; 0 = all alike).
    pub locate_locality: f64,
    /// A located point whose vote peak spreads further than this (units of `sqrt(A)`
    /// of B) is ambiguous and dropped; 0 = no limit.
    pub locate_max_spread: f64,
    /// After relocation, every match's B end moves to the vertex within this distance
    /// (units of B's `sqrt(area)`, physical distance) whose landmark distances agree best
    /// with those of its A end, the other matches being the landmarks; 0 = off.
    pub refine_radius: f64,
    /// ... when its agreement share there exceeds that at its current B end by this.
    pub refine_margin: f64,
    /// Agreement width when refining (units of B's `sqrt(area)`).
    pub refine_sigma: f64,
    /// Rounds of refinement (each round's ends are the next round's landmarks).
    pub refine_rounds: usize,
    /// Step 8: both ends of every match move to the vertex nearby whose straight-line
    /// distances to the nearest other matches agree best ([`polish`]).
    pub polish: polish::PolishParams,
    /// A closed shape against an open scan: match through virtual scans of the closed
    /// one ([`views`]).
    pub views: views::ViewParams,
}

impl Default for MatchParams {
    fn default() -> Self {
        Self {
            method: Method::Hkt,
            one_level: false,
            seed: 0x5eed,
            align_time: true,
            features: FeatureParams::default(),
            candidates: 6,
            max_candidates: 8,
            tau_one: 0.01,
            tau_two: 0.006,
            tau_upper: 0.02,
            eps_h: 1e-6,
            triangles_per_feature: 64,
            triangle_neighbours: 4,
            orientation_weight: 1.0,
            iterations: 50,
            min_assignment: 0.2,
            min_support: 0.4,
            min_support_triangles: 3,
            centre_radius: 0.15,
            centre_separation: 0.15,
            relax: 0.8,
            grow_rounds: 3,
            grow_tau: 0.02,
            grow_min_seeds: 6,
            grow_min_seed_share: 0.2,
            grow_sigma: 0.03,
            grow_min_anchors: 3,
            grow_min_fraction: 0.5,
            grow_min_support: 0.2,
            relocate: true,
            relocate_min_landmarks: 6,
            relocate_rounds: 1,
            locate_tau: 0.01,
            locate_sigma: 0.03,
            locate_min_fraction: 0.7,
            locate_locality: 0.3,
            locate_max_spread: 0.05,
            refine_radius: 0.03,
            refine_margin: 0.05,
            refine_sigma: 0.02,
            refine_rounds: 3,
            polish: polish::PolishParams::default(),
            views: views::ViewParams::default(),
        }
    }
}

/// Milliseconds spent in [`prepare_shape`].
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ShapeTimings {
    /// HKS at all vertices and times.
    pub hks_ms: f64,
    /// Graph, boundary distance, feature detection.
    pub features_ms: f64,
    /// Heat kernels between features / centres, cluster assignment.
    pub kernels_ms: f64,
}

/// A mesh with everything the matcher needs precomputed (spectrum, HKS, features).
#[derive(Clone, Debug)]
pub struct Shape {
    /// The mesh (internal numbering; `mesh.source_index` maps to the file).
    pub mesh: Mesh,
    /// Its spectrum.
    pub spectrum: Spectrum,
    /// Its Dirichlet spectrum (open scans with boundary correction on), see
    /// [`features::boundary`].
    pub dirichlet: Option<Spectrum>,
    /// Area-normalised rows of the spectrum (mixed Neumann/Dirichlet where `dirichlet`
    /// is set) that the heat kernels use; kept for [`locate`].
    pub spectral: NormalSpectrum,
    /// Feature vertices (internal indices).
    pub features: Vec<usize>,
    /// Detection details of each feature (same order as `features`).
    pub feature_info: Vec<Feature>,
    /// Surface area (the unit of time is `A`, of length `sqrt(A)`).
    pub area: f64,
    /// HKS times `t / A`.
    pub taus: Vec<f64>,
    /// Features with descriptors and pairwise diffusion distances.
    pub points: PointSet,
    /// Cluster centres (two-level only) with their pairwise distances at `tau_upper`.
    pub centres: PointSet,
    /// Cluster (index into `centres`) of every feature; empty for one-level.
    pub cluster: Vec<usize>,
    /// Where the time went.
    pub timings: ShapeTimings,
    /// The parameters the shape was prepared with (both shapes must agree).
    pub params: MatchParams,
}

/// One correspondence between feature vertices (internal indices of each shape's mesh).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Match {
    /// Vertex in shape A.
    pub a: usize,
    /// Vertex in shape B.
    pub b: usize,
    /// Confidence in [0, 1].
    pub score: f64,
}

impl Match {
    /// The same correspondence from B to A.
    pub fn swapped(self) -> Match {
        Match {
            a: self.b,
            b: self.a,
            score: self.score,
        }
    }
}

/// What one matching did.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct MatchStats {
    /// Features of A and B.
    pub features: [usize; 2],
    /// Cluster centres of A and B (0 for one-level).
    pub centres: [usize; 2],
    /// Whether the upper level was used.
    pub two_level: bool,
    /// Estimated `ln(t_B / t_A)` between the scans' area-normalised times.
    pub log_time_shift: f64,
    /// The tensor was built from B's side (B had fewer features).
    pub swapped: bool,
    /// Candidate matches (tensor variables).
    pub variables: usize,
    /// Triangles sampled on A.
    pub triangles: usize,
    /// Non-zero tensor entries.
    pub nnz: usize,
    /// `sigma = mean(d_theta)`.
    pub sigma: f64,
    /// Power iterations run.
    pub iterations: usize,
    /// Matches after discretisation, before the consistency check.
    pub discretised: usize,
    /// Matches added by growing from landmarks ([`grow`]).
    pub grown: usize,
    /// Matches added by locating unmatched features on the other scan ([`locate`]).
    pub relocated: usize,
    /// Moves of matches' B ends by the refinement (step 7), all rounds together.
    pub refined: usize,
    /// Matches dropped at the end of the refinement because the matches nearest to them
    /// disagree with their end (step 7).
    pub unscored: usize,
    /// Moves of match ends by the polishing (step 8), both ends, all rounds.
    pub polished: usize,
    /// Milliseconds: refinement (also counted in `relocate_ms`).
    pub refine_ms: f64,
    /// Milliseconds: polishing.
    pub polish_ms: f64,
    /// Complete-shape ends moved by the surface fit (virtual scans only,
    /// [`surface_fit`]).
    pub surface_fitted: usize,
    /// Milliseconds: the surface fit and the polishing after it.
    pub surface_fit_ms: f64,
    /// Milliseconds: relocation.
    pub relocate_ms: f64,
    /// Milliseconds: upper level.
    pub upper_ms: f64,
    /// Milliseconds: candidates and tensor construction.
    pub tensor_ms: f64,
    /// Milliseconds: power iteration.
    pub power_ms: f64,
    /// Milliseconds: discretisation and consistency check.
    pub discretise_ms: f64,
}

/// Result of matching two shapes.
#[derive(Clone, Debug, Default)]
pub struct Matching {
    /// One-to-one matches; outliers are absent.
    pub matches: Vec<Match>,
    /// What the matcher did and how long it took.
    pub stats: MatchStats,
}

/// Why matching failed.
#[derive(Debug, thiserror::Error)]
pub enum MatchError {
    /// Not built yet (kept for interface stability; no longer returned).
    #[error("matcher not built yet")]
    NotBuilt,
    /// The spectrum does not belong to the mesh or is too small.
    #[error("spectrum does not fit the mesh: {0}")]
    BadSpectrum(String),
    /// The mesh cannot be matched (empty, zero area).
    #[error("mesh cannot be matched: {0}")]
    BadMesh(String),
    /// The two shapes were prepared with different parameters.
    #[error("shapes were prepared with different matcher parameters")]
    ParamsMismatch,
    /// A parameter is out of range.
    #[error("bad matcher parameter `{0}`: {1}")]
    BadParam(&'static str, String),
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn check_params(p: &MatchParams) -> Result<(), MatchError> {
    let f = &p.features;
    let pos = |name: &'static str, x: f64| {
        if x.is_finite() && x > 0.0 {
            Ok(())
        } else {
            Err(MatchError::BadParam(name, format!("{x} must be > 0")))
        }
    };
    pos("features.tau_min", f.tau_min)?;
    pos("features.tau_max", f.tau_max)?;
    pos("tau_one", p.tau_one)?;
    pos("tau_two", p.tau_two)?;
    pos("tau_upper", p.tau_upper)?;
    pos("grow_tau", p.grow_tau)?;
    pos("grow_sigma", p.grow_sigma)?;
    pos("eps_h", p.eps_h)?;
    pos("locate_tau", p.locate_tau)?;
    pos("locate_sigma", p.locate_sigma)?;
    pos("refine_sigma", p.refine_sigma)?;
    if !(p.refine_radius.is_finite() && p.refine_radius >= 0.0) {
        return Err(MatchError::BadParam(
            "refine_radius",
            format!("{} must be >= 0", p.refine_radius),
        ));
    }
    if !p.refine_margin.is_finite() {
        return Err(MatchError::BadParam(
            "refine_margin",
            format!("{} must be finite", p.refine_margin),
        ));
    }
    let pl = &p.polish;
    for (name, x) in [
        ("polish.radius", pl.radius),
        ("polish.min_rms", pl.min_rms),
        ("views.polish_radius", p.views.polish_radius),
        ("views.consistency", p.views.consistency),
        ("views.agree_share", p.views.agree_share),
        ("views.agree_gate", p.views.agree_gate),
        ("views.distortion_scale", p.views.distortion_scale),
        ("features.min_separation", f.min_separation),
        ("features.min_separation_floor", f.min_separation_floor),
    ] {
        if !(x.is_finite() && x >= 0.0) {
            return Err(MatchError::BadParam(name, format!("{x} must be >= 0")));
        }
    }
    if !(p.views.eigen_tol > 0.0 && p.views.eigen_tol < 1.0) {
        return Err(MatchError::BadParam(
            "views.eigen_tol",
            format!("{} is not in (0, 1)", p.views.eigen_tol),
        ));
    }
    if !(0.0..1.0).contains(&pl.min_gain) {
        return Err(MatchError::BadParam(
            "polish.min_gain",
            format!("{} must be in [0, 1)", pl.min_gain),
        ));
    }
    if !(0.0..=1.0).contains(&p.locate_min_fraction) {
        return Err(MatchError::BadParam(
            "locate_min_fraction",
            format!("{} must be in [0, 1]", p.locate_min_fraction),
        ));
    }
    if f.times == 0 || f.tau_max < f.tau_min {
        return Err(MatchError::BadParam(
            "features.times",
            "need times >= 1 and tau_max >= tau_min".into(),
        ));
    }
    if p.candidates == 0
        || p.max_candidates < p.candidates
        || p.triangle_neighbours == 0
        || p.triangle_neighbours > tensor::MAX_KEEP
    {
        return Err(MatchError::BadParam(
            "candidates / triangle_neighbours",
            format!(
                "need candidates >= 1 and 1 <= triangle_neighbours <= {}",
                tensor::MAX_KEEP
            ),
        ));
    }
    if !(0.0..=1.0).contains(&p.relax) {
        return Err(MatchError::BadParam("relax", "must be in [0, 1]".into()));
    }
    Ok(())
}

/// Compute features (and whatever else matching needs) for one mesh and its spectrum.
/// Open scans match better with [`prepare_shape_mixed`] (boundary-corrected heat kernels).
pub fn prepare_shape(
    mesh: Mesh,
    spectrum: Spectrum,
    params: &MatchParams,
) -> Result<Shape, MatchError> {
    prepare_shape_mixed(mesh, spectrum, None, params)
}

/// [`prepare_shape`] with the mesh's Dirichlet spectrum for open scans
/// ([`features::boundary::dirichlet_for`] computes the one `params` asks for): HKS, heat kernels and diffusion distances
/// then use the mean of the Neumann and Dirichlet kernels, which cancels the scan
/// boundary's reflection ([`features::boundary`]). `None` (or a closed mesh) = Neumann
/// only, as [`prepare_shape`].
pub fn prepare_shape_mixed(
    mesh: Mesh,
    spectrum: Spectrum,
    dirichlet: Option<Spectrum>,
    params: &MatchParams,
) -> Result<Shape, MatchError> {
    check_params(params)?;
    let n = mesh.vertex_count();
    if n < 4 || mesh.faces.is_empty() {
        return Err(MatchError::BadMesh(format!(
            "{n} vertices, {} faces",
            mesh.face_count()
        )));
    }
    if spectrum.eigenvectors.nrows() != n {
        return Err(MatchError::BadSpectrum(format!(
            "{} eigenvector rows for {n} vertices",
            spectrum.eigenvectors.nrows()
        )));
    }
    let k = spectrum
        .eigenvectors
        .ncols()
        .min(spectrum.eigenvalues.len());
    if k < 3 {
        return Err(MatchError::BadSpectrum(format!(
            "{k} eigenpairs; need at least 3"
        )));
    }
    let area = mesh.total_area();
    if !(area.is_finite() && area > 0.0) {
        return Err(MatchError::BadMesh(format!("surface area {area}")));
    }
    let t0 = Instant::now();
    if let Some(d) = &dirichlet {
        if d.eigenvectors.nrows() != n || d.eigenvalues.len() < d.eigenvectors.ncols() {
            return Err(MatchError::BadSpectrum(format!(
                "Dirichlet spectrum has {} rows for {n} vertices",
                d.eigenvectors.nrows()
            )));
        }
    }
    let ns = match &dirichlet {
        Some(d) => NormalSpectrum::mixed(&mesh, &spectrum, d),
        None => NormalSpectrum::new(&mesh, &spectrum),
    };
    let mixed = dirichlet.is_some();
    let fp_eff = FeatureParams {
        boundary_margin: if mixed {
            params.features.mixed_boundary_margin
        } else {
            params.features.boundary_margin
        },
        ..params.features.clone()
    };
    let fp = &fp_eff;
    let (taus, core) = features::extended_times(fp);
    let trunc = ns.truncation(taus[core.start]);
    if trunc > 1e-2 {
        // Once per process as a warning: the tracker's defaults (k = 100 at 10k vertices)
        // are chosen by measurement with this truncation, and a warning on every frame
        // of a capture says nothing new after the first.
        static WARNED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
        if !WARNED.swap(true, std::sync::atomic::Ordering::Relaxed) {
            tracing::warn!(
                k,
                tau_min = taus[0],
                truncation = trunc,
                "too few eigenpairs to resolve the smallest HKS time; small-scale HKS is \
                 smoothed (said once; later shapes log it at debug level)"
            );
        } else {
            tracing::debug!(
                k,
                tau_min = taus[0],
                truncation = trunc,
                "too few eigenpairs to resolve the smallest HKS time"
            );
        }
    }
    let hks = features::hks(&ns, &taus);
    let hks_ms = ms(t0);

    let t1 = Instant::now();
    let g = Graph::new(&mesh);
    let bdist = features::boundary_distance(&mesh, &g);
    let info = features::detect(&mesh, &g, &hks, &taus, core.clone(), &bdist, fp);
    let feats: Vec<usize> = info.iter().map(|f| f.vertex).collect();
    let features_ms = ms(t1);

    let t2 = Instant::now();
    let normals = mesh.vertex_normals();
    let nt = taus.len();
    // Trust limits: HKS times whose diffusion length reaches the boundary are ignored.
    let len_unit = area.sqrt();
    let limit_of = |v: usize| {
        taus.iter()
            .take_while(|&&t| fp.boundary_margin * (t.sqrt() * len_unit) <= bdist[v])
            .count()
    };
    let mut points = PointSet::new(
        &ns,
        &mesh.positions,
        &normals,
        &hks,
        nt,
        core.clone(),
        &feats,
        feats.iter().map(|&v| limit_of(v)).collect(),
    );
    points.slide = fp.trusted_maxima;
    let (centres, cluster) = if params.one_level || params.method == Method::HksNn {
        (PointSet::default(), Vec::new())
    } else {
        let len_unit = area.sqrt();
        let cv = hierarchy::centres(
            &ns,
            &g,
            &bdist,
            params.centre_radius,
            params.centre_separation,
            len_unit,
        );
        let cl = hierarchy::assign(&ns, &cv, &feats, params.tau_upper);
        let cs = PointSet::new(
            &ns,
            &mesh.positions,
            &normals,
            &hks,
            nt,
            core.clone(),
            &cv,
            vec![nt; cv.len()],
        );
        (cs, cl)
    };
    let kernels_ms = ms(t2);
    Ok(Shape {
        mesh,
        spectrum,
        dirichlet,
        spectral: ns,
        features: feats,
        feature_info: info,
        area,
        taus,
        points,
        centres,
        cluster,
        timings: ShapeTimings {
            hks_ms,
            features_ms,
            kernels_ms,
        },
        params: params.clone(),
    })
}

fn tensor_params(p: &MatchParams) -> TensorParams {
    TensorParams {
        triangles_per_point: p.triangles_per_feature,
        keep: p.triangle_neighbours,
        orientation_weight: p.orientation_weight,
        iterations: p.iterations,
        tol: 1e-7,
    }
}

/// Match shape `a` to shape `b`.
///
/// The tensor samples its triangles on the scan with fewer features (ties: `a`), where
/// a triangle's corners are most likely all present on the other scan; the result is
/// reported as `a -> b` either way, so `match_shapes(a, b)` and `match_shapes(b, a)`
/// give the same correspondences.
pub fn match_shapes(a: &Shape, b: &Shape, params: &MatchParams) -> Result<Matching, MatchError> {
    let mut m = match_features(a, b, params)?;
    if params.method != Method::Hkt {
        return Ok(m);
    }
    if params.relocate {
        let t = Instant::now();
        m = relocate(a, b, m, params);
        m.stats.relocate_ms = ms(t);
    }
    let t = Instant::now();
    m.stats.polished = polish::polish(&a.mesh, &b.mesh, &mut m.matches, &params.polish);
    m.stats.polish_ms = ms(t);
    Ok(m)
}

/// Step 6 of the pipeline: with at least `relocate_min_landmarks` matches, every feature
/// of `a` is located on `b`'s vertices from the others ([`locate`], a point is not its
/// own landmark). A located feature's match becomes (feature, located vertex) with the
/// agreement share as score; a matched feature that cannot be located keeps its match.
/// Features of `a` outside `b`'s view find no vertex most landmarks agree with and stay
/// unmatched.
fn relocate(a: &Shape, b: &Shape, mut m: Matching, params: &MatchParams) -> Matching {
    // As for growth: a handful of matches on scans with many features is more likely a
    // consistent mistake (pieces of a mirror image) than a small overlap, and locating
    // from it would only multiply the mistake.
    let share = (params.grow_min_seed_share * a.features.len().min(b.features.len()) as f64).ceil()
        as usize;
    let gated = m.matches.len() < params.relocate_min_landmarks.max(3).max(share);
    let lp = locate::LocateParams {
        tau: params.locate_tau,
        sigma: params.locate_sigma,
        min_fraction: params.locate_min_fraction,
        eps_h: params.eps_h,
        // Area-normalised times with the estimated shift, in physical time.
        time_ratio: m.stats.log_time_shift.exp() * b.area / a.area,
        locality: params.locate_locality,
        max_spread: params.locate_max_spread,
        ..locate::LocateParams::default()
    };
    if gated {
        // Too few to locate from, but the final check of step 7 still applies: a match
        // its nearest fellows disagree with is no better for being one of few
        // (partial-pose: drops its one hallucinated match, 33 edges off).
        if params.refine_radius > 0.0 {
            m.stats.unscored = drop_unscored(a, b, &mut m.matches, &lp);
        }
        return m;
    }
    // Rounds: what one round locates is a landmark for the next (points far from the
    // first landmarks come within reach of nearer ones).
    let mut added = 0;
    for _ in 0..params.relocate_rounds {
        let matched: std::collections::BTreeSet<usize> = m.matches.iter().map(|x| x.a).collect();
        let queries: Vec<usize> = a
            .features
            .iter()
            .copied()
            .filter(|v| !matched.contains(v))
            .collect();
        if queries.is_empty() {
            break;
        }
        let landmarks: Vec<(usize, usize)> = m.matches.iter().map(|x| (x.a, x.b)).collect();
        let located = locate::locate(a, b, &landmarks, &queries, &lp);
        let before = m.matches.len();
        m.matches
            .extend(queries.iter().zip(&located).filter_map(|(&v, l)| {
                l.as_ref().map(|l| Match {
                    a: v,
                    b: l.vertex,
                    score: l.score,
                })
            }));
        if m.matches.len() == before {
            break;
        }
        added += m.matches.len() - before;
    }
    m.stats.relocated = added;
    let t = Instant::now();
    m.stats.refined = refine(a, b, &mut m.matches, &lp, params);
    if params.refine_radius > 0.0 {
        m.stats.unscored = drop_unscored(a, b, &mut m.matches, &lp);
    }
    m.stats.refine_ms = ms(t);
    m
}

/// The end of step 7: a match whose B end the landmarks nearest to its A end disagree
/// with ([`locate::score_at`] gives no agreement share there: one of the `gate` other
/// matches nearest to it is off by more than 3 `sigma` at the relocation's width, or
/// not seen on B at all) is dropped; the refinement could not bring it
/// into line with its neighbours. Measured on the eval pairs (2026-12-15): on
/// partial-partial it drops the two matches with the largest errors (4.8 and 8.2 mean
/// edge lengths, the only one beyond 5 %): Eq. 8 0.87 -> 0.70, P@5 0.98 -> 1.00, 44 -> 42
/// matches; on holes 3 of 59, all within 5 % (Eq. 8 0.87 -> 0.75, P@5 0.949 -> 0.946);
/// on partial-pose (too few matches to relocate from, checked all the same) its
/// hallucinated match; on james, pose, noise, scale, shuffle and partial nothing.
/// Returns the number dropped.
fn drop_unscored(
    a: &Shape,
    b: &Shape,
    matches: &mut Vec<Match>,
    lp: &locate::LocateParams,
) -> usize {
    // The gate needs others to ask; a match is dropped for disagreement, not for want of
    // evidence (a handful of matches may see fewer than `min_anchors` of each other).
    if matches.len() <= lp.gate {
        return 0;
    }
    let lp = locate::LocateParams {
        min_anchors: 1,
        ..lp.clone()
    };
    let landmarks: Vec<(usize, usize)> = matches.iter().map(|x| (x.a, x.b)).collect();
    let queries: Vec<usize> = matches.iter().map(|x| x.a).collect();
    let at: Vec<usize> = matches.iter().map(|x| x.b).collect();
    let scored = locate::score_at(a, b, &landmarks, &queries, &at, &lp);
    let before = matches.len();
    let mut it = scored.iter();
    matches.retain(|_| it.next().is_some_and(|s| s.is_some()));
    before - matches.len()
}

/// Step 7: every match's B end moves to the vertex within `refine_radius` of it whose
/// landmark distances (the other matches' ends, [`locate`] at `refine_sigma`) agree best
/// with its A end's, when that vertex's agreement share beats the current end's by
/// `refine_margin`; no two matches share an end. Features are detected on each scan
/// alone, so a feature-to-feature match ends where B's detector put its maximum, often a
/// few edges from the true point. Each round's ends are the next round's landmarks; it
/// stops when nothing moves. Returns the number of moves.
fn refine(
    a: &Shape,
    b: &Shape,
    matches: &mut [Match],
    lp: &locate::LocateParams,
    params: &MatchParams,
) -> usize {
    if params.refine_radius <= 0.0 {
        return 0;
    }
    let lp = locate::LocateParams {
        sigma: params.refine_sigma,
        min_fraction: 0.0,
        max_spread: 0.0,
        ..lp.clone()
    };
    let r = params.refine_radius * b.area.sqrt();
    let mut moves = 0;
    for _ in 0..params.refine_rounds {
        let landmarks: Vec<(usize, usize)> = matches.iter().map(|x| (x.a, x.b)).collect();
        let queries: Vec<usize> = matches.iter().map(|x| x.a).collect();
        let at: Vec<usize> = matches.iter().map(|x| x.b).collect();
        let near: Vec<([f64; 3], f64)> = at.iter().map(|&v| (b.mesh.positions[v], r)).collect();
        // The vertex nearest to each prior's centre is the current end itself, so
        // `at_prior` is the current end's agreement share.
        let located = locate::locate_near(a, b, &landmarks, &queries, &near, &lp);
        let mut taken: std::collections::BTreeSet<usize> = at.iter().copied().collect();
        let before = moves;
        for (x, l) in matches.iter_mut().zip(&located) {
            let Some(l) = l else { continue };
            // No score at the current end: the landmarks nearest to it disagree there.
            if l.vertex != x.b
                && l.score >= l.at_prior.unwrap_or(0.0) + params.refine_margin
                && !taken.contains(&l.vertex)
            {
                taken.remove(&x.b);
                taken.insert(l.vertex);
                x.b = l.vertex;
                moves += 1;
            }
        }
        if moves == before {
            break;
        }
    }
    moves
}

/// Steps 1-5: feature-to-feature matches (both ends detected features).
pub fn match_features(a: &Shape, b: &Shape, params: &MatchParams) -> Result<Matching, MatchError> {
    if params.method == Method::Hkt && a.points.len() > b.points.len() {
        let mut m = match_directed(b, a, params)?;
        for x in &mut m.matches {
            std::mem::swap(&mut x.a, &mut x.b);
        }
        m.stats.features.swap(0, 1);
        m.stats.centres.swap(0, 1);
        m.stats.log_time_shift = -m.stats.log_time_shift;
        m.stats.swapped = true;
        return Ok(m);
    }
    match_directed(a, b, params)
}

fn match_directed(a: &Shape, b: &Shape, params: &MatchParams) -> Result<Matching, MatchError> {
    check_params(params)?;
    if a.params.features != b.params.features || a.taus != b.taus {
        return Err(MatchError::ParamsMismatch);
    }
    let mut stats = MatchStats {
        features: [a.points.len(), b.points.len()],
        ..MatchStats::default()
    };
    if a.points.is_empty() || b.points.is_empty() {
        return Ok(Matching {
            matches: Vec::new(),
            stats,
        });
    }
    // Log-time shift between the scans (see `tensor::estimate_shift`): B's times are
    // A's times times exp(shift).
    let half = if params.align_time {
        tensor::estimate_shift(&a.points, &b.points).0
    } else {
        0
    };
    let step = if a.taus.len() > 1 {
        (a.taus[1] / a.taus[0]).ln()
    } else {
        0.0
    };
    let shift = 0.5 * half as f64 * step;
    stats.log_time_shift = shift;
    match params.method {
        Method::HksNn => Ok(hks_nn(a, b, half, stats)),
        Method::Hkt => {
            let t0 = Instant::now();
            let tp = tensor_params(params);
            let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
            // Upper level: which clusters of B each cluster of A may map to.
            let allowed: Option<Vec<Vec<bool>>> = if !params.one_level
                && a.centres.len() >= 3
                && b.centres.len() >= 3
                && a.cluster.len() == a.points.len()
                && b.cluster.len() == b.points.len()
            {
                stats.two_level = true;
                stats.centres = [a.centres.len(), b.centres.len()];
                let ca = a.centres.at_time(params.tau_upper, params.eps_h);
                let cb = b
                    .centres
                    .at_time(params.tau_upper * shift.exp(), params.eps_h);
                Some(upper_level(&ca, &cb, &tp, params, &mut rng))
            } else {
                None
            };
            stats.upper_ms = ms(t0);
            // The lower level's shorter time is for matching within clusters; where the
            // upper level could not be built (fewer than three centres on a scan: on open
            // scans the eigenfunctions peak on the cut boundary, where no centre may sit)
            // this is one-level matching and takes the one-level time. Measured on the
            // capture pair: tau_two without clusters gave 36 matches at 0.97, tau_one 44
            // at 0.93; on james 128 at 0.93 against 129 at 0.98.
            let tau = if allowed.is_some() {
                params.tau_two
            } else {
                params.tau_one
            };
            let pa = a.points.at_time(tau, params.eps_h);
            let pb = b.points.at_time(tau * shift.exp(), params.eps_h);

            let t1 = Instant::now();
            let ok = |i: usize, j: usize| {
                allowed
                    .as_ref()
                    .is_none_or(|al| al[a.cluster[i]][b.cluster[j]])
            };
            let mut lists = tensor::nearest_candidates(&pa, &pb, params.candidates, half, ok);
            // Candidates both ways: B's points pick their nearest A points too, so that a
            // scan with many unmatched features (the complete one) does not crowd the
            // true partner out of a partner's list. Shift -half is the reverse shift.
            let back =
                tensor::nearest_candidates(&pb, &pa, params.candidates, -half, |j, i| ok(i, j));
            for (j, l) in back.iter().enumerate() {
                for &i in l {
                    if !lists[i].contains(&j) {
                        lists[i].push(j);
                    }
                }
            }
            // Bound the lists (the tensor costs c^3 per triangle): nearest first.
            for (i, l) in lists.iter_mut().enumerate() {
                if l.len() > params.max_candidates {
                    l.sort_by(|&x, &y| {
                        points::point_sqdist(&pa, i, &pb, x, half)
                            .total_cmp(&points::point_sqdist(&pa, i, &pb, y, half))
                            .then(x.cmp(&y))
                    });
                    l.truncate(params.max_candidates);
                }
            }
            let cand = Candidates::from_lists(&lists);
            let active: Vec<bool> = lists.iter().map(|l| !l.is_empty()).collect();
            let tris = tensor::sample_triangles(&pa, &active, tp.triangles_per_point, &mut rng);
            let t = tensor::build(&pa, &pb, &cand, &tris, &tp);
            stats.variables = cand.len();
            stats.triangles = tris.len();
            stats.nnz = t.idx.len();
            stats.sigma = t.sigma;
            stats.tensor_ms = ms(t1);

            let t2 = Instant::now();
            let (v, iters) = tensor::power_iteration(&t, &cand, &tp);
            stats.iterations = iters;
            stats.power_ms = ms(t2);

            let t3 = Instant::now();
            let disc = tensor::discretise(&v, &cand, params.min_assignment);
            stats.discretised = disc.len();
            let ver = Verifier::new(&pa, &pb, t.sigma, params.orientation_weight);
            let mut kept = ver.prune(&disc, params.min_support, params.min_support_triangles);
            let min_seeds = params
                .grow_min_seeds
                .max(3)
                .max((params.grow_min_seed_share * pa.len().min(pb.len()) as f64).ceil() as usize);
            if params.grow_rounds > 0 && kept.len() >= min_seeds {
                let gp = grow::GrowParams {
                    rounds: params.grow_rounds,
                    sigma: params.grow_sigma,
                    min_anchors: params.grow_min_anchors,
                    min_fraction: params.grow_min_fraction,
                };
                let ga = a.points.at_time(params.grow_tau, params.eps_h);
                let gb = b
                    .points
                    .at_time(params.grow_tau * shift.exp(), params.eps_h);
                let accept = |m: (usize, usize), anchors: &[(usize, usize, f64)]| {
                    let (s, c) = ver.support_against(m, anchors);
                    s >= params.grow_min_support && c >= params.min_support_triangles
                };
                let (grown, added) = grow::grow(&ga, &gb, &kept, &gp, accept);
                stats.grown = added;
                kept = grown;
            }
            stats.discretise_ms = ms(t3);
            let matches = kept
                .into_iter()
                .map(|(i, j, s)| Match {
                    a: a.points.vertices[i],
                    b: b.points.vertices[j],
                    score: s,
                })
                .collect();
            Ok(Matching { matches, stats })
        }
    }
}

/// HKT on the cluster centres; returns `allowed[ca][cb]` (the paper's 80 % relaxation).
fn upper_level(
    a: &PointSet,
    b: &PointSet,
    tp: &TensorParams,
    params: &MatchParams,
    rng: &mut ChaCha8Rng,
) -> Vec<Vec<bool>> {
    let lists: Vec<Vec<usize>> = (0..a.len()).map(|_| (0..b.len()).collect()).collect();
    let cand = Candidates::from_lists(&lists);
    let active = vec![true; a.len()];
    let tp_up = TensorParams {
        // Centres are few: take all their triangles, and more neighbours per triangle.
        triangles_per_point: a.len() * a.len(),
        keep: tensor::MAX_KEEP,
        ..tp.clone()
    };
    let tris = tensor::sample_triangles(a, &active, tp_up.triangles_per_point, rng);
    let t = tensor::build(a, b, &cand, &tris, &tp_up);
    let (v, _) = tensor::power_iteration(&t, &cand, &tp_up);
    (0..a.len())
        .map(|i| {
            let r = cand.offsets[i]..cand.offsets[i + 1];
            let best = v[r.clone()].iter().cloned().fold(0.0, f64::max);
            if best <= 0.0 {
                // No geometric support at all: no constraint from this level.
                return vec![true; b.len()];
            }
            let mut row = vec![false; b.len()];
            for x in r {
                if v[x] >= params.relax * best {
                    row[cand.targets[x]] = true;
                }
            }
            row
        })
        .collect()
}

/// The baseline: every feature of A to its nearest feature of B in log-HKS space
/// (with the same log-time alignment as HKT, so the comparison is fair);
/// score `exp(-d^2 / median(d^2))`.
fn hks_nn(a: &Shape, b: &Shape, half: i32, stats: MatchStats) -> Matching {
    let lists = tensor::nearest_candidates(&a.points, &b.points, 1, half, |_, _| true);
    let d2: Vec<f64> = lists
        .iter()
        .enumerate()
        .map(|(i, l)| {
            l.first().map_or(f64::INFINITY, |&j| {
                points::point_sqdist(&a.points, i, &b.points, j, half)
            })
        })
        .collect();
    let mut sorted: Vec<f64> = d2.iter().copied().filter(|x| x.is_finite()).collect();
    sorted.sort_by(|x, y| x.total_cmp(y));
    let med = sorted
        .get(sorted.len() / 2)
        .copied()
        .unwrap_or(1.0)
        .max(1e-300);
    let matches = lists
        .iter()
        .enumerate()
        .filter(|(_, l)| !l.is_empty())
        .map(|(i, l)| Match {
            a: a.points.vertices[i],
            b: b.points.vertices[l[0]],
            score: (-d2[i] / med).exp(),
        })
        .collect();
    Matching { matches, stats }
}
