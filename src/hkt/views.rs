//! A complete shape against a partial scan, through virtual scans of the complete shape.
//!
//! Heat diffusion on a complete surface reaches parts that a single-view scan never saw,
//! so the HKS and the diffusion distances of a complete body and of its partial scan
//! differ, however the scan boundary is corrected: matching them directly finds a
//! handful of matches (5 on the body against its depth capture). Two partial scans of
//! the same kind, seen from directions 35 degrees apart, match well (42 matches, all
//! within 5 %). So when one shape is closed and the other open, the closed one is
//! *scanned* by the simulator's depth camera ([`crate::simulate::capture()`]) from a ring
//! of directions about its longest axis; each virtual scan is matched to the partial
//! scan, the directions whose matches rank highest are refined by halving the azimuth
//! step (around the two best ring directions first, `refine_first`, then around the best
//! one), and the best is then tried a little above and below. Directions rank by their
//! matches' summed score over `1 + distortion / distortion_scale` (default 0.05;
//! [`rank`]; the distortion is how far the
//! straight-line distances between the matches' ends disagree between the two shapes,
//! [`super::agree::distortion`]): near the true direction several scans score within a
//! few percent of each other, and the highest may be one whose matches are shifted or
//! partly mirrored (on twelve complete-vs-capture pairs at two seeds, 2026-12-24:
//! correct matches 1,202 -> 1,224 (of 1,222 -> 1,235), hallucinated 4 -> 2, `partial` at
//! seed 7 P@5 0.72 -> 1.00, the elephant 25 -> 32 matches at 1.00; man-partial's Eq. 8
//! rose, 0.67 -> 0.87 and 0.52 -> 0.78, and the elephant at seed 7 fell from 37 matches
//! at 1.00 to 28 at 0.93; the scale 0.1 gave the same on 22 of the 24). The best virtual scan's matches are
//! mapped to the complete shape's vertices (every virtual vertex knows the surface point
//! it was captured from). The virtual scans are sampled at the partial scan's vertex
//! density (vertices per area, so scale does not matter). Last, those matches are
//! polished on the complete shape itself ([`super::polish`], `polish_radius` mean edge
//! lengths): on the body pairs Eq. 8 0.79 -> 0.40 and 1.09 -> 0.70, on the nine CGAL
//! captures 0.28-0.97 -> 0.22-0.64 (2026-12-15).
//!
//! Each virtual scan is matched with `seeds` seeds of the triangle sampling and keeps its
//! best-scoring match: one direction's match varies from seed to seed (on `partial-pose`,
//! 243.8 degrees scored 6.1 between 27.0 at 240 and 26.9 at 247.5), and matching costs a
//! tenth of the scan's eigensolves. Measured with `examples/diag_views` and `eval`
//! (2026-12-15) on nine closed CGAL meshes against depth captures (`capture:MESH`): with
//! one seed armadillo failed (9 matches, none right) and elephant gave 29 at P@5 0.66;
//! with 3 seeds 8 of the 9 reach >= 38 matches at P@5 >= 0.98 (elephant 32 at 0.59).
//! A ring of 12 directions with 3 seeds searched more and was worse: more tries, more
//! chances for a mirror-like wrong view to score highest (hand, bull, man failed).
//!
//! Last, the direction the best matches face is scanned too (against their mean outward
//! normal on the complete shape: the camera that saw them looked that way), and kept when
//! it ranks higher (`from_matches`; on twelve complete-vs-capture pairs, 2026-12-24, it
//! won on 4 of them at the default seed and 2 at seed 7: homer 40 -> 45 matches, bull
//! 47 -> 56, the man's Eq. 8 0.82 -> 0.65 at seed 7; man-partial, a vertex subset rather
//! than a range scan, fell from P@5 0.96 to 0.89). Then the best matches are checked against each
//! other and completed from the other directions ([`super::agree`]), polished, and each
//! complete-shape end moved to where the partial scan's surface around its other end fits
//! ([`super::surface_fit`], then polished once more; [`ViewParams::surface_fit`]): on
//! man-partial, whose best direction is 15 degrees off, the matches' shared shift went
//! (Eq. 8 0.87 -> 0.18), and over twelve complete-vs-capture pairs at two seeds the summed
//! mean geodesic error fell 0.285 -> 0.180 with the same matches (2026-12-24).
//!
//! The cost is one eigensolve pair (Neumann and Dirichlet) and `seeds` matches per
//! direction tried: at most `ring + 2 refine_first + 2 (refine_steps - 1) + 2`, and the
//! facing one, of them (at most 17 by default, fewer when two neighbouring ring
//! directions share the one between them or the facing one was tried: 16-17 on twelve
//! complete-vs-capture pairs at two seeds, 15 before 2026-12-24; about a second each at
//! 10k vertices; the first halving
//! looks around the two best ring directions since 2026-12-24: on the armadillo's
//! capture at seed 7 the true one lay between 315 degrees, second, and 270, and 225
//! degrees, with none of its matches right, won). The directions of a stage are scanned in parallel: 5-20 s per
//! pair on the 2-core machine (20 s: a 20k-vertex capture).
//!
//! ```
//! use hkt_track::hkt::views::{ViewMode, ViewParams};
//! let p = ViewParams::default();
//! assert_eq!(p.mode, ViewMode::Auto);
//! assert_eq!(p.ring + 2 * p.refine_first + 2 * (p.refine_steps - 1) + 2, 16);
//! ```

use std::time::Instant;

use super::agree::{add_agreed, distortion, drop_inconsistent};
use super::polish::{polish, PolishParams};
use super::surface_fit::{fit_ends, SurfaceFitParams};
use super::{
    match_shapes, prepare_shape_mixed, Match, MatchError, MatchParams, MatchStats, Matching,
    Method, Shape,
};
use crate::features::boundary::spectra_for;
use crate::mesh::{add, cross, dot, norm, scale, Mesh};
use crate::render::raster::Camera;
use crate::simulate::{capture, CaptureParams};
use crate::spectrum::EigenParams;
use crate::spectrum::Spectrum;

/// When to match through virtual scans.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ViewMode {
    /// When one shape is closed and the other open (see [`ViewParams::closed_boundary`]),
    /// and the virtual scans' matches score higher than the direct match's.
    Auto,
    /// Never.
    Never,
}

/// How virtual scans are searched.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewParams {
    /// When.
    pub mode: ViewMode,
    /// Directions in the first ring about the longest bounding-box axis.
    pub ring: usize,
    /// Times the azimuth step is halved around the best directions (the first time
    /// around `refine_first` of them, then around the best one).
    pub refine_steps: usize,
    /// Directions rank by their summed score over `1 + distortion / distortion_scale`
    /// ([`rank`]); 0 ranks by score alone.
    pub distortion_scale: f64,
    /// Ring directions (the best-ranking ones) the first halving looks around; later
    /// halvings look around the best direction only. 0 counts as 1.
    pub refine_first: usize,
    /// Elevation tried above and below the best direction, degrees (0 = none).
    pub elevation_deg: f64,
    /// Seeds of the triangle sampling tried on each virtual scan (the best-scoring match
    /// is its result): one direction's match varies from seed to seed, and matching costs
    /// a tenth of the scan's eigensolves. 0 counts as 1.
    pub seeds: usize,
    /// Vertical field of view of the virtual camera, degrees.
    pub fov_deg: f64,
    /// A shape is closed when its boundary is shorter than this times `sqrt(area)`.
    pub closed_boundary: f64,
    /// ... and open when its boundary is longer than this times `sqrt(area)` (a
    /// single-view capture of the body: 17-19; the body with six punched holes: 1.5).
    pub open_boundary: f64,
    /// Polishing radius ([`PolishParams::radius`], mean edge lengths) of the best view's
    /// matches on the complete shape; the rest of [`MatchParams::polish`] applies.
    pub polish_radius: f64,
    /// Tolerance of the virtual scans' eigensolves: the run's [`EigenParams::tol`] or this,
    /// whichever is looser. The scans only rank directions and are matched at the
    /// features' scale; at 1e-4 instead of 1e-8 six complete-vs-capture pairs gave the
    /// same matches and scores with ~20 % less eigensolve time per scan.
    pub eigen_tol: f64,
    /// The best direction's matches whose straight-line distances to all the others
    /// disagree with the other side's by a median relative difference above this are
    /// dropped, worst first ([`super::agree::drop_inconsistent`]); 0 turns it off.
    pub consistency: f64,
    /// After the search, also scan from the direction the best matches face (against
    /// their mean outward normal on the complete shape), kept when it ranks higher.
    pub from_matches: bool,
    /// Directions scoring at least this share of the best one's may add the matches that
    /// two of them agree on and the best lacks ([`super::agree`]); above 1, none do.
    pub agree_share: f64,
    /// ... when the match's straight-line distances to the 6 nearest best matches agree
    /// with the other side's within this median relative difference.
    pub agree_gate: f64,
    /// Last, the complete-shape ends move to where the partial scan's surface around
    /// them fits ([`super::surface_fit`]); `radius` 0 turns it off.
    pub surface_fit: SurfaceFitParams,
}

impl Default for ViewParams {
    fn default() -> Self {
        Self {
            mode: ViewMode::Auto,
            ring: 8,
            refine_steps: 2,
            refine_first: 2,
            distortion_scale: 0.05,
            elevation_deg: 20.0,
            seeds: 3,
            fov_deg: 30.0,
            closed_boundary: 0.5,
            open_boundary: 3.0,
            polish_radius: 3.0,
            eigen_tol: 1e-4,
            consistency: 0.12,
            from_matches: true,
            agree_share: 0.7,
            agree_gate: 0.1,
            surface_fit: SurfaceFitParams::default(),
        }
    }
}

/// Which shape is the complete one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Complete {
    /// The first.
    A,
    /// The second.
    B,
}

/// Boundary length of `mesh` over `sqrt(area)`.
pub fn boundary_ratio(mesh: &Mesh) -> f64 {
    let len: f64 = crate::features::boundary_loops(mesh)
        .iter()
        .map(|(_, l)| l)
        .sum();
    len / mesh.total_area().max(f64::MIN_POSITIVE).sqrt()
}

/// Whether (and on which side) virtual scans apply to the pair `a`, `b`.
pub fn complete_side(a: &Mesh, b: &Mesh, p: &ViewParams) -> Option<Complete> {
    if p.mode == ViewMode::Never || p.ring == 0 {
        return None;
    }
    let (ra, rb) = (boundary_ratio(a), boundary_ratio(b));
    if ra < p.closed_boundary && rb > p.open_boundary {
        Some(Complete::A)
    } else if rb < p.closed_boundary && ra > p.open_boundary {
        Some(Complete::B)
    } else {
        None
    }
}

/// One direction tried.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ViewTry {
    /// Azimuth about the long axis, degrees.
    pub azimuth_deg: f64,
    /// Elevation towards the long axis, degrees.
    pub elevation_deg: f64,
    /// Vertices of the virtual scan.
    pub vertices: usize,
    /// Its matches to the partial scan.
    pub matches: usize,
    /// Their summed scores.
    pub score: f64,
    /// How far the straight-line distances between their ends disagree between the
    /// complete shape and the partial scan ([`super::agree::distortion`]); none with
    /// fewer than 3 matches. Directions rank by both ([`rank`]).
    pub distortion: Option<f64>,
    /// Milliseconds: capture and both eigensolves of the virtual scan (with `cached`, the
    /// capture and the look-up only).
    pub eigen_ms: f64,
    /// The spectra came from a [`ViewCache`] (an earlier search looked this way).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub cached: bool,
    /// Milliseconds: its HKS, features and matching.
    pub match_ms: f64,
    /// Why this direction gave nothing (too few vertices, a failed solve).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Spectra of virtual scans, kept for another search over the same complete shape and
/// partial scan: the evaluation runs the search once per method (two-level and one-level
/// prepare their shapes differently, but they look in the same directions at the same
/// scans, whose eigensolves are most of the search's time). A cache holds the scans of one
/// (complete shape, partial scan's density, eigen and feature parameters); used with
/// another, it empties itself first. Hits give the very spectra a solve would (the scans
/// and the solver are deterministic), so results do not depend on it.
#[derive(Debug, Default)]
pub struct ViewCache {
    inner: std::sync::Mutex<(u64, CacheMap)>,
}

/// The Neumann and (where the scan has a boundary) Dirichlet spectra of one scan.
type CachedSpectra = std::sync::Arc<(Spectrum, Option<Spectrum>)>;
/// Scans by the bits of their azimuth and elevation.
type CacheMap = std::collections::BTreeMap<(u64, u64), CachedSpectra>;

impl ViewCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// Directions held.
    pub fn len(&self) -> usize {
        self.inner.lock().map_or(0, |g| g.1.len())
    }

    /// Whether it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn get(&self, key: u64, az: f64, el: f64) -> Option<CachedSpectra> {
        let g = self.inner.lock().ok()?;
        if g.0 != key {
            return None;
        }
        g.1.get(&(az.to_bits(), el.to_bits())).cloned()
    }

    fn put(&self, key: u64, az: f64, el: f64, s: CachedSpectra) {
        if let Ok(mut g) = self.inner.lock() {
            if g.0 != key {
                g.0 = key;
                g.1.clear();
            }
            g.1.insert((az.to_bits(), el.to_bits()), s);
        }
    }
}

/// What a virtual scan's spectra depend on besides its direction.
fn cache_key(complete: &Mesh, density: f64, eigen: &EigenParams, params: &MatchParams) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for p in &complete.positions {
        p.map(f64::to_bits).hash(&mut h);
    }
    complete.faces.hash(&mut h);
    density.to_bits().hash(&mut h);
    format!("{eigen:?} {:?} {:?}", params.features, params.views).hash(&mut h);
    h.finish()
}

/// The result of [`match_through_views`].
#[derive(Clone, Debug)]
pub struct ViewMatching {
    /// Which shape of the pair was the complete one.
    pub side: Complete,
    /// Matches, `a` and `b` internal vertices of the two shapes as passed (the complete
    /// one's vertices through its virtual scan's truth).
    pub matches: Vec<Match>,
    /// Features of the complete shape (its vertices nearest the best virtual scan's
    /// features), ascending.
    pub complete_features: Vec<usize>,
    /// The matcher's statistics on the best virtual scan.
    pub stats: MatchStats,
    /// The best direction (an entry of `tried`).
    pub best: ViewTry,
    /// The best direction's matches dropped as inconsistent with the others
    /// ([`super::agree::drop_inconsistent`]).
    pub dropped: usize,
    /// Matches other directions agreed on, added to the best one's ([`super::agree`]).
    pub added: usize,
    /// Every direction tried, in order.
    pub tried: Vec<ViewTry>,
    /// The matches of every direction tried (same order, empty where it failed, before
    /// the polishing), for diagnosis.
    pub tried_matches: Vec<Vec<Match>>,
    /// Milliseconds in all (virtual scans, their eigensolves, matching).
    pub ms: f64,
}

/// Summed match scores (the ranking of directions and against the direct match).
pub fn score_sum(matches: &[Match]) -> f64 {
    matches.iter().map(|m| m.score).sum()
}

/// What [`match_pair`] did.
#[derive(Clone, Debug)]
pub struct PairMatching {
    /// The matches (`a -> b`, internal vertices): the virtual scans' when `used_views`,
    /// else the direct match's.
    pub matching: Matching,
    /// The view search, when it ran (a closed shape against an open scan).
    pub views: Option<ViewMatching>,
    /// Its matches replaced the direct ones (they scored higher).
    pub used_views: bool,
    /// Summed scores of the direct match.
    pub direct_score: f64,
}

impl PairMatching {
    /// Milliseconds of the view search (0 when it did not run): kept apart from the
    /// matching time, since it holds eigensolves.
    pub fn views_ms(&self) -> f64 {
        self.views.as_ref().map_or(0.0, |v| v.ms)
    }

    /// The view search whose matches were kept, if any.
    pub fn used(&self) -> Option<&ViewMatching> {
        self.views.as_ref().filter(|_| self.used_views)
    }
}

/// [`match_shapes`], and for a closed shape against an open scan also
/// [`match_through_views`]; the virtual scans' matches replace the direct ones when their
/// summed scores are higher.
pub fn match_pair(
    a: &Shape,
    b: &Shape,
    eigen: &EigenParams,
    params: &MatchParams,
) -> Result<PairMatching, MatchError> {
    match_pair_cached(a, b, eigen, params, None)
}

/// [`match_pair`] with a [`ViewCache`] for the virtual scans' spectra.
pub fn match_pair_cached(
    a: &Shape,
    b: &Shape,
    eigen: &EigenParams,
    params: &MatchParams,
    cache: Option<&ViewCache>,
) -> Result<PairMatching, MatchError> {
    let direct = match_shapes(a, b, params)?;
    let direct_score = score_sum(&direct.matches);
    let side = match params.method {
        Method::Hkt => complete_side(&a.mesh, &b.mesh, &params.views),
        _ => None,
    };
    let Some(side) = side else {
        return Ok(PairMatching {
            matching: direct,
            views: None,
            used_views: false,
            direct_score,
        });
    };
    let (complete, partial) = match side {
        Complete::A => (a, b),
        Complete::B => (b, a),
    };
    let v = match_through_views_cached(&complete.mesh, partial, side, eigen, params, cache)?;
    tracing::info!(
        direct = direct_score,
        views = score_sum(&v.matches),
        azimuth = v.best.azimuth_deg,
        elevation = v.best.elevation_deg,
        tried = v.tried.len(),
        ms = v.ms,
        "closed shape against an open scan: virtual scans"
    );
    let used_views = score_sum(&v.matches) > direct_score;
    let matching = if used_views {
        Matching {
            matches: v.matches.clone(),
            stats: v.stats.clone(),
        }
    } else {
        direct
    };
    Ok(PairMatching {
        matching,
        views: Some(v),
        used_views,
        direct_score,
    })
}

struct Scanned {
    tried: ViewTry,
    result: Option<(Vec<Match>, Vec<usize>, MatchStats)>,
}

/// Match the closed mesh `complete` to the prepared partial scan `partial` through
/// virtual scans (module docs). `side` says which of the pair `complete` is, so matches
/// come out as `a -> b` of the pair. `eigen` is the eigensolver for the virtual scans,
/// `params` the matcher's (the partial shape must have been prepared with them).
pub fn match_through_views(
    complete: &Mesh,
    partial: &Shape,
    side: Complete,
    eigen: &EigenParams,
    params: &MatchParams,
) -> Result<ViewMatching, MatchError> {
    match_through_views_cached(complete, partial, side, eigen, params, None)
}

/// [`match_through_views`], taking the virtual scans' spectra from `cache` where an
/// earlier search computed them, and leaving its own there.
pub fn match_through_views_cached(
    complete: &Mesh,
    partial: &Shape,
    side: Complete,
    eigen: &EigenParams,
    params: &MatchParams,
    cache: Option<&ViewCache>,
) -> Result<ViewMatching, MatchError> {
    let t0 = Instant::now();
    let vp = &params.views;
    if vp.ring == 0 || !(vp.fov_deg > 1.0 && vp.fov_deg < 170.0) {
        return Err(MatchError::BadParam(
            "views",
            "need ring >= 1 and 1 < fov_deg < 170".into(),
        ));
    }
    let (lo, hi) = complete
        .bounding_box()
        .ok_or_else(|| MatchError::BadMesh("complete shape has no vertices".into()))?;
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let axis = (0..3)
        .max_by(|&x, &y| ext[x].total_cmp(&ext[y]).then(y.cmp(&x)))
        .unwrap_or(1);
    let density = partial.mesh.vertex_count() as f64 / partial.area.max(f64::MIN_POSITIVE);
    let cache = cache.map(|c| (c, cache_key(complete, density, eigen, params)));
    let scan = |az: f64, el: f64| -> Scanned {
        scan_one(
            complete, partial, side, axis, az, el, density, eigen, params, cache,
        )
    };
    // The directions of one stage are scanned in parallel (each scan's eigensolves and
    // matching run mostly on one core); the order of `tried` is fixed, so is the result.
    let stage = |dirs: Vec<(f64, f64)>| -> Vec<Scanned> {
        use rayon::prelude::*;
        dirs.into_par_iter().map(|(az, el)| scan(az, el)).collect()
    };
    let step0 = 360.0 / vp.ring as f64;
    let mut tried = stage((0..vp.ring).map(|k| (k as f64 * step0, 0.0)).collect());
    let mut best = best_index(&tried, 0, vp.distortion_scale);
    let mut step = step0;
    for level in 0..vp.refine_steps {
        step *= 0.5;
        // The first halving looks around the `refine_first` best ring directions: the
        // true direction may fall between two of them, each scoring less than a wrong
        // one (the armadillo's capture at seed 7: 315 degrees 22.8, 225 degrees 28.1
        // with none right, 292.5 degrees 43.5 once looked at).
        let around = if level == 0 {
            top_indices(&tried, vp.refine_first.max(1), vp.distortion_scale)
        } else {
            vec![best]
        };
        let mut dirs: Vec<(f64, f64)> = Vec::with_capacity(2 * around.len());
        for i in around {
            let (az, el) = (tried[i].tried.azimuth_deg, tried[i].tried.elevation_deg);
            for d in [
                ((az - step).rem_euclid(360.0), el),
                ((az + step).rem_euclid(360.0), el),
            ] {
                // Two neighbouring ring directions share the one between them.
                let seen = |&(a, e): &(f64, f64)| same_direction(a, e, d.0, d.1, 1e-6);
                if !dirs.iter().any(seen)
                    && !tried
                        .iter()
                        .any(|t| seen(&(t.tried.azimuth_deg, t.tried.elevation_deg)))
                {
                    dirs.push(d);
                }
            }
        }
        tried.extend(stage(dirs));
        best = best_index(&tried, best, vp.distortion_scale);
    }
    if vp.elevation_deg > 0.0 {
        let az = tried[best].tried.azimuth_deg;
        tried.extend(stage(vec![(az, -vp.elevation_deg), (az, vp.elevation_deg)]));
        best = best_index(&tried, best, vp.distortion_scale);
    }
    // Last, the direction the best matches face: the camera that saw them looked
    // against their mean outward normal on the complete shape.
    if vp.from_matches {
        if let Some((az, el)) = tried[best]
            .result
            .as_ref()
            .and_then(|r| facing_direction(complete, side, &r.0, axis))
        {
            let near = tried
                .iter()
                .any(|t| same_direction(t.tried.azimuth_deg, t.tried.elevation_deg, az, el, 2.0));
            if !near {
                tried.extend(stage(vec![(az, el)]));
                best = best_index(&tried, best, vp.distortion_scale);
            }
        }
    }
    let best_try = tried[best].tried.clone();
    let tried_matches = tried
        .iter()
        .map(|s| s.result.as_ref().map(|r| r.0.clone()).unwrap_or_default())
        .collect();
    let (mut matches, complete_features, mut stats) = tried[best].result.take().unwrap_or_default();
    // The two steps below take `a` on the complete shape: turn the matches that way once
    // (an involution, so the same call turns them back).
    let mut kept = complete_first(side, &matches);
    // Matches that disagree with the rest of the best direction's go first.
    let dropped = drop_inconsistent(complete, &partial.mesh, &mut kept, vp.consistency);
    // Matches two other well-scoring directions agree on, where the best one has none
    // (the best one's result was taken above).
    let floor = vp.agree_share * best_try.score;
    let others: Vec<Vec<Match>> = tried
        .iter()
        .filter(|s| s.tried.score >= floor)
        .filter_map(|s| s.result.as_ref().map(|r| complete_first(side, &r.0)))
        .collect();
    let others: Vec<&[Match]> = others.iter().map(|o| &o[..]).collect();
    let agreed = add_agreed(complete, &partial.mesh, &kept, &others, vp.agree_gate);
    let added = agreed.len();
    kept.extend(agreed);
    matches = complete_first(side, &kept);
    // The best direction's matches are polished on the complete shape itself, from
    // farther (the nearest-vertex map adds up to half an edge of the complete shape to
    // each end's error). The view matches are not (their scores, which rank the
    // directions, do not change with it).
    let pp = PolishParams {
        radius: if params.polish.radius > 0.0 {
            params.views.polish_radius
        } else {
            0.0
        },
        ..params.polish.clone()
    };
    // The matches are `a -> b` of the pair, so the meshes go in the pair's order.
    let polish_ends = |m: &mut [Match]| match side {
        Complete::A => polish(complete, &partial.mesh, m, &pp),
        Complete::B => polish(&partial.mesh, complete, m, &pp),
    };
    let tp = Instant::now();
    stats.polished = polish_ends(&mut matches);
    stats.polish_ms = ms_since(tp);
    // Then each complete end moves to where the partial scan's surface around its other
    // end fits (polishing cannot remove a shift that neighbouring ends share). The ends
    // move one by one, so the polishing runs once more to bring neighbours back into
    // agreement (without it, on the twelve complete-vs-capture pairs, Eq. 8 rose on
    // partial-pose from 0.68 to 1.02 while the mean error fell).
    let tf = Instant::now();
    let mut fitted = complete_first(side, &matches);
    stats.surface_fitted = fit_ends(complete, &partial.mesh, &mut fitted, &vp.surface_fit);
    matches = complete_first(side, &fitted);
    if stats.surface_fitted > 0 {
        stats.polished += polish_ends(&mut matches);
    }
    stats.surface_fit_ms = ms_since(tf);
    matches.sort_by_key(|x| (x.a, x.b));
    Ok(ViewMatching {
        side,
        matches,
        complete_features,
        stats,
        best: best_try,
        dropped,
        added,
        tried: tried.into_iter().map(|s| s.tried).collect(),
        tried_matches,
        ms: t0.elapsed().as_secs_f64() * 1e3,
    })
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// `matches` (`a -> b` of the pair) turned so that `a` is on the complete shape (`side`);
/// its own inverse.
fn complete_first(side: Complete, matches: &[Match]) -> Vec<Match> {
    match side {
        Complete::A => matches.to_vec(),
        Complete::B => matches.iter().map(|m| m.swapped()).collect(),
    }
}

/// Whether azimuths `a1`, `a2` (degrees, any turn) and elevations `e1`, `e2` are each
/// within `tol` degrees.
fn same_direction(a1: f64, e1: f64, a2: f64, e2: f64, tol: f64) -> bool {
    let daz = (a1 - a2).rem_euclid(360.0);
    daz.min(360.0 - daz) < tol && (e1 - e2).abs() < tol
}

/// What directions are ranked by: the summed score over `1 + distortion / scale` (a
/// direction with fewer than 3 matches has no distortion and counts as 1); `scale` 0
/// ranks by score alone.
pub fn rank(t: &ViewTry, scale: f64) -> f64 {
    if scale > 0.0 {
        t.score / (1.0 + t.distortion.unwrap_or(1.0) / scale)
    } else {
        t.score
    }
}

/// Indices of the `n` highest-ranking entries of `tried` ([`rank`]), best first (ties:
/// the earlier).
fn top_indices(tried: &[Scanned], n: usize, scale: f64) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..tried.len()).collect();
    idx.sort_by(|&x, &y| {
        rank(&tried[y].tried, scale)
            .total_cmp(&rank(&tried[x].tried, scale))
            .then(x.cmp(&y))
    });
    idx.truncate(n);
    idx
}

/// The entry ranking highest ([`rank`]); ties keep the earliest (`start` = the current
/// best, so a later stage must beat it strictly).
fn best_index(tried: &[Scanned], start: usize, scale: f64) -> usize {
    let mut best = start;
    for (i, s) in tried.iter().enumerate() {
        // The comparison `top_indices` sorts by, so the two agree on every value.
        if rank(&s.tried, scale)
            .total_cmp(&rank(&tried[best].tried, scale))
            .is_gt()
        {
            best = i;
        }
    }
    best
}

/// Azimuth and elevation (degrees about `axis`, as [`direction`] takes them) of the view
/// against the mean outward normal of `matches`' ends on the complete shape; `None` with
/// fewer than 6 matches or normals too spread to point anywhere (mean length below 0.3).
fn facing_direction(
    complete: &Mesh,
    side: Complete,
    matches: &[Match],
    axis: usize,
) -> Option<(f64, f64)> {
    if matches.len() < 6 {
        return None;
    }
    // Outward: a closed, consistently oriented mesh has positive signed volume.
    let vol: f64 = (0..complete.face_count())
        .map(|f| {
            let [a, b, c] = complete.corners(f);
            dot(a, cross(b, c))
        })
        .sum();
    let sign = if vol < 0.0 { -1.0 } else { 1.0 };
    let normals = complete.vertex_normals();
    let m = matches.iter().fold([0.0f64; 3], |m, x| {
        let v = match side {
            Complete::A => x.a,
            Complete::B => x.b,
        };
        add(m, scale(normals[v], sign))
    });
    let len = norm(m);
    // (NaN normals fail the test too.)
    if len.is_nan() || len <= 0.3 * matches.len() as f64 {
        return None;
    }
    let d = [-m[0] / len, -m[1] / len, -m[2] / len];
    let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
    let el = (-d[axis]).clamp(-1.0, 1.0).asin().to_degrees();
    let az = d[i].atan2(-d[j]).to_degrees().rem_euclid(360.0);
    Some((az, el))
}

/// Unit view direction at `az`, `el` degrees about `axis`.
fn direction(axis: usize, az: f64, el: f64) -> [f64; 3] {
    let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
    let (sa, ca) = az.to_radians().sin_cos();
    let (se, ce) = el.to_radians().sin_cos();
    let mut d = [0.0; 3];
    d[i] = ce * sa;
    d[j] = -ce * ca;
    d[axis] = -se;
    d
}

#[allow(clippy::too_many_arguments)]
fn scan_one(
    complete: &Mesh,
    partial: &Shape,
    side: Complete,
    axis: usize,
    az: f64,
    el: f64,
    density: f64,
    eigen: &EigenParams,
    params: &MatchParams,
    cache: Option<(&ViewCache, u64)>,
) -> Scanned {
    let mut tried = ViewTry {
        azimuth_deg: az,
        elevation_deg: el,
        vertices: 0,
        matches: 0,
        score: 0.0,
        distortion: None,
        eigen_ms: 0.0,
        cached: false,
        match_ms: 0.0,
        error: None,
    };
    let t0 = Instant::now();
    let fail = |mut t: ViewTry, e: String| {
        tracing::debug!(azimuth = az, elevation = el, error = %e, "virtual scan skipped");
        t.error = Some(e);
        Scanned {
            tried: t,
            result: None,
        }
    };
    let camera = Camera::framing(complete, direction(axis, az, el), params.views.fov_deg);
    // A first capture at the default resolution measures the density; the second one
    // matches the partial scan's vertices per area.
    let mut cp = CaptureParams::default();
    let first = capture(complete, &camera, &cp, 0);
    let area = first.mesh.total_area();
    if first.mesh.vertex_count() < 16 || area <= 0.0 {
        return fail(tried, "the virtual scan sees too little".into());
    }
    let have = first.mesh.vertex_count() as f64 / area;
    cp.resolution = ((cp.resolution as f64) * (density / have).sqrt()).round() as usize;
    cp.resolution = cp.resolution.clamp(32, 2048);
    let cap = capture(complete, &camera, &cp, 0);
    let mesh = Mesh::new(cap.mesh.positions.clone(), cap.mesh.faces.clone());
    tried.vertices = mesh.vertex_count();
    let view_eigen = EigenParams {
        tol: eigen.tol.max(params.views.eigen_tol),
        ..eigen.clone()
    };
    let hit = cache.and_then(|(c, key)| c.get(key, az, el));
    tried.cached = hit.is_some();
    let (neumann, dirichlet) = match hit {
        Some(s) => (s.0.clone(), s.1.clone()),
        None => match spectra_for(&mesh, &view_eigen, &params.features) {
            Ok(x) => {
                if let Some((c, key)) = cache {
                    c.put(key, az, el, std::sync::Arc::new(x.clone()));
                }
                x
            }
            Err(e) => return fail(tried, format!("eigensolve: {e}")),
        },
    };
    tried.eigen_ms = ms_since(t0);
    let t1 = Instant::now();
    let view = match prepare_shape_mixed(mesh, neumann, dirichlet, params) {
        Ok(s) => s,
        Err(e) => return fail(tried, format!("prepare: {e}")),
    };
    let mut m: Option<super::Matching> = None;
    for k in 0..params.views.seeds.max(1) as u64 {
        // Seeds after the first: a fixed odd step from the configured one (deterministic).
        let p = MatchParams {
            seed: params
                .seed
                .wrapping_add(k.wrapping_mul(0x9e37_79b9_7f4a_7c15)),
            // The ends are polished once, on the complete shape, after the search.
            polish: PolishParams {
                radius: 0.0,
                ..params.polish.clone()
            },
            ..params.clone()
        };
        let r = match side {
            Complete::A => match_shapes(&view, partial, &p),
            Complete::B => match_shapes(partial, &view, &p),
        };
        match r {
            Ok(r) => {
                if m.as_ref()
                    .is_none_or(|x| score_sum(&r.matches) > score_sum(&x.matches))
                {
                    m = Some(r);
                }
            }
            Err(e) => return fail(tried, format!("match: {e}")),
        }
    }
    let Some(m) = m else {
        return fail(tried, "no match".into());
    };
    // The virtual scan's vertex -> the complete shape's vertex nearest its surface point.
    let to_complete = |v: usize| -> usize {
        let src = view.mesh.source_index[v] as usize;
        cap.truth[src].nearest_vertex as usize
    };
    let mut matches: Vec<Match> = m
        .matches
        .iter()
        .map(|x| match side {
            Complete::A => Match {
                a: to_complete(x.a),
                ..*x
            },
            Complete::B => Match {
                b: to_complete(x.b),
                ..*x
            },
        })
        .collect();
    // Two virtual vertices may share their nearest complete vertex: keep the better match.
    matches.sort_by(|x, y| {
        y.score
            .total_cmp(&x.score)
            .then((x.a, x.b).cmp(&(y.a, y.b)))
    });
    let mut seen = std::collections::BTreeSet::new();
    matches.retain(|x| {
        seen.insert(match side {
            Complete::A => x.a,
            Complete::B => x.b,
        })
    });
    matches.sort_by_key(|x| (x.a, x.b));
    let mut features: Vec<usize> = view.features.iter().map(|&v| to_complete(v)).collect();
    features.sort_unstable();
    features.dedup();
    tried.matches = matches.len();
    tried.score = score_sum(&matches);
    tried.distortion = distortion(complete, &partial.mesh, &complete_first(side, &matches));
    tried.match_ms = ms_since(t1);
    Scanned {
        tried,
        result: Some((matches, features, m.stats)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes::{grid, icosphere};
    use crate::simulate::{capture, CaptureParams};

    #[test]
    fn the_facing_direction_looks_against_the_matched_ends_normals() {
        // Matches on the +x cap of a sphere: a camera that saw them looked along -x.
        let s = icosphere(2);
        let cap: Vec<Match> = (0..s.vertex_count())
            .filter(|&v| s.positions[v][0] > 0.8)
            .map(|v| Match {
                a: v,
                b: 0,
                score: 1.0,
            })
            .collect();
        assert!(cap.len() >= 6);
        // Either orientation of the faces gives the same answer.
        let mut flipped = s.clone();
        for f in &mut flipped.faces {
            f.swap(1, 2);
        }
        for (mesh, side) in [(&s, Complete::A), (&flipped, Complete::A)] {
            for axis in 0..3 {
                let (az, el) = facing_direction(mesh, side, &cap, axis).unwrap();
                let d = direction(axis, az, el);
                assert!(d[0] < -0.99, "axis {axis}: {d:?}");
            }
        }
        let swapped: Vec<Match> = cap.iter().map(|m| m.swapped()).collect();
        let (az, el) = facing_direction(&s, Complete::B, &swapped, 1).unwrap();
        assert!(direction(1, az, el)[0] < -0.99);
        // Matches all round the sphere face nowhere.
        let all: Vec<Match> = (0..s.vertex_count())
            .map(|v| Match {
                a: v,
                b: 0,
                score: 1.0,
            })
            .collect();
        assert!(facing_direction(&s, Complete::A, &all, 1).is_none());
    }

    #[test]
    fn directions_are_unit_and_turn_about_the_axis() {
        for axis in 0..3 {
            for az in [0.0, 45.0, 200.0] {
                let d = direction(axis, az, 0.0);
                let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                assert!((n - 1.0).abs() < 1e-12);
                assert_eq!(d[axis], 0.0);
                let e = direction(axis, az, 30.0);
                assert!((e[axis] + 0.5).abs() < 1e-12, "{e:?}");
            }
            // Opposite azimuths look from opposite sides.
            let (x, y) = (direction(axis, 10.0, 0.0), direction(axis, 190.0, 0.0));
            assert!((0..3).all(|i| (x[i] + y[i]).abs() < 1e-12));
        }
    }

    #[test]
    fn a_negative_or_nan_scale_or_separation_is_a_named_error() {
        assert!(crate::hkt::check_params(&MatchParams::default()).is_ok());
        type Set = fn(&mut MatchParams, f64);
        let setters: [(&str, Set); 3] = [
            ("views.distortion_scale", |p, x| {
                p.views.distortion_scale = x
            }),
            ("features.min_separation", |p, x| {
                p.features.min_separation = x
            }),
            ("features.min_separation_floor", |p, x| {
                p.features.min_separation_floor = x
            }),
        ];
        for (field, set) in setters {
            for bad in [-0.05, f64::NAN] {
                let mut p = MatchParams::default();
                set(&mut p, bad);
                match crate::hkt::check_params(&p) {
                    Err(MatchError::BadParam(name, _)) => assert_eq!(name, field),
                    other => panic!("{field} = {bad}: {other:?}"),
                }
            }
        }
    }

    #[test]
    fn a_direction_scoring_a_little_higher_with_distorted_matches_ranks_lower() {
        let t = |score: f64, distortion: Option<f64>| ViewTry {
            azimuth_deg: 0.0,
            elevation_deg: 0.0,
            vertices: 100,
            matches: 40,
            score,
            distortion,
            eigen_ms: 0.0,
            cached: false,
            match_ms: 0.0,
            error: None,
        };
        // `partial` at seed 7: 292.5 degrees against 270.
        let (shifted, right) = (t(33.3, Some(0.029)), t(32.4, Some(0.023)));
        assert!(rank(&shifted, 0.05) < rank(&right, 0.05));
        // Scale 0: the score alone.
        assert!(rank(&shifted, 0.0) > rank(&right, 0.0));
        // Too few matches for a distortion: counted as 1.
        assert!(rank(&t(5.0, None), 0.05) < rank(&t(1.0, Some(0.05)), 0.05));
    }

    #[test]
    fn a_cached_search_gives_the_same_matches_and_solves_nothing_twice() {
        // A closed, elongated shape and a capture of it from one side.
        let mut complete = icosphere(3);
        for p in &mut complete.positions {
            p[1] *= 1.8;
            p[0] *= 1.0 + 0.3 * p[1].max(0.0);
        }
        let camera = Camera::framing(&complete, direction(1, 30.0, 0.0), 40.0);
        let cp = CaptureParams {
            resolution: 96,
            ..CaptureParams::default()
        };
        let cap = capture(&complete, &camera, &cp, 0).mesh;
        let cap = Mesh::new(cap.positions, cap.faces);
        let eigen = EigenParams {
            k: 24,
            ..EigenParams::default()
        };
        let mut params = MatchParams::default();
        params.views.ring = 4;
        params.views.refine_steps = 1;
        params.views.elevation_deg = 0.0;
        params.views.seeds = 1;
        let (n, d) = spectra_for(&cap, &eigen, &params.features).unwrap();
        let partial = prepare_shape_mixed(cap, n, d, &params).unwrap();
        let run = |cache: Option<&ViewCache>| {
            match_through_views_cached(&complete, &partial, Complete::A, &eigen, &params, cache)
                .unwrap()
        };
        let plain = run(None);
        let cache = ViewCache::new();
        let first = run(Some(&cache));
        let second = run(Some(&cache));
        // 4 on the ring (0, 90, 180, 270), 4 around the two best (3 when they are
        // neighbours: the direction between them once), and the direction the best
        // matches face (none when within 2 degrees of one tried): 7 to 9, none twice.
        assert!((7..=9).contains(&plain.tried.len()), "{:?}", plain.tried);
        for (i, x) in plain.tried.iter().enumerate() {
            assert!(plain.tried[i + 1..].iter().all(|y| !same_direction(
                x.azimuth_deg,
                x.elevation_deg,
                y.azimuth_deg,
                y.elevation_deg,
                1e-6
            )));
        }
        assert!(first.tried.iter().all(|t| !t.cached));
        assert!(second.tried.iter().all(|t| t.cached), "{:?}", second.tried);
        assert_eq!(cache.len(), first.tried.len());
        for v in [&first, &second] {
            assert_eq!(v.matches, plain.matches);
            assert_eq!(v.tried_matches, plain.tried_matches);
            assert_eq!(v.best.azimuth_deg, plain.best.azimuth_deg);
        }
        // Another complete shape empties the cache rather than reusing its spectra.
        let mut other = complete.clone();
        other.positions[0][0] += 1e-3;
        let _ = match_through_views_cached(
            &other,
            &partial,
            Complete::A,
            &eigen,
            &params,
            Some(&cache),
        )
        .unwrap();
        assert_eq!(cache.len(), first.tried.len());
        let again = run(Some(&cache));
        assert!(again.tried.iter().all(|t| !t.cached));
    }

    #[test]
    fn closed_against_open_is_detected_either_way() {
        let p = ViewParams::default();
        let sphere = icosphere(3);
        let sheet = grid(20, 20);
        assert!(boundary_ratio(&sphere) < 1e-12);
        // A square sheet: perimeter 4 sides over sqrt(area) = 4.
        assert!(
            (boundary_ratio(&sheet) - 4.0).abs() < 1e-9,
            "{}",
            boundary_ratio(&sheet)
        );
        assert_eq!(complete_side(&sphere, &sheet, &p), Some(Complete::A));
        assert_eq!(complete_side(&sheet, &sphere, &p), Some(Complete::B));
        assert_eq!(complete_side(&sphere, &sphere, &p), None);
        assert_eq!(complete_side(&sheet, &sheet, &p), None);
        let never = ViewParams {
            mode: ViewMode::Never,
            ..ViewParams::default()
        };
        assert_eq!(complete_side(&sphere, &sheet, &never), None);
    }
}
