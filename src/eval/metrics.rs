//! Scores of one matching against ground truth on the complete target.
//!
//! For a match `(a, b)` both ends map to surface points of the target (`truth_a[a]`,
//! `truth_b[b]`). Definitions (all distances geodesic on the target, by the heat method):
//!
//! * **geodesic error** `e = d(truth_a[a], truth_b[b]) / sqrt(area(target))`;
//! * **precision@5 % / @10 %**: share of matches with `e <= 0.05` / `e <= 0.10`;
//!   **correct** = the number with `e <= 0.05`;
//! * **hallucinated**: matches whose A point is absent from B (`present_a[a] == false`: its
//!   true correspondent was not captured in B), whatever B point they chose;
//! * **Eq. 8** (the paper): for match `i`, take the match `j != i` whose A point is
//!   geodesically nearest to `i`'s A point; `error(i) = |d(i1, j1) - d(i2, j2)| / e_bar`,
//!   averaged over matches. Here both distances are measured on the complete, undeformed
//!   target through the truth maps and `e_bar` is the target's mean edge length. That is the
//!   paper's "evaluated before scaling or noise": a 2x scale or a noisy or holed copy does not
//!   inflate the number, and partial scans with several components still have finite
//!   distances. For isometric deformations it equals the on-shape definition.

use super::geodesic::GeodesicSolver;
use super::SurfacePoint;
use crate::mesh::Mesh;

/// Radius (share of sqrt(area)) within which a match counts as correct.
pub const CORRECT_RADIUS: f64 = 0.05;
/// The looser radius reported beside it.
pub const LOOSE_RADIUS: f64 = 0.10;

/// Scores of one matching.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct MatchScore {
    /// Number of matches scored.
    pub matches: usize,
    /// Matches within 5 % of sqrt(area).
    pub correct_5: usize,
    /// Matches within 10 % of sqrt(area).
    pub correct_10: usize,
    /// `correct_5 / matches` (0 when there are no matches).
    pub precision_5: f64,
    /// `correct_10 / matches` (0 when there are no matches).
    pub precision_10: f64,
    /// Matches whose A point has no counterpart in B.
    pub hallucinated: usize,
    /// `hallucinated / matches`.
    pub hallucinated_share: f64,
    /// Mean of the paper's Eq. 8 error (mean edge lengths); NaN with fewer than 2 matches.
    pub eq8_mean: f64,
    /// Mean geodesic error over sqrt(area).
    pub geodesic_error_mean: f64,
    /// Median geodesic error over sqrt(area).
    pub geodesic_error_median: f64,
    /// Per-match geodesic error over sqrt(area), in the order given.
    #[serde(skip)]
    pub per_match_error: Vec<f64>,
}

/// Score `matches` (pairs of vertex indices of shapes A and B) against the truth maps.
///
/// `truth_a[a]` / `truth_b[b]` are the target points of A's / B's vertices, `present_a[a]`
/// says whether A's vertex `a` has a counterpart in B, `solver` is a geodesic solver
/// built on `target`. Indices out of range of the truth arrays are counted as wrong
/// (error = infinity) rather than panicking.
pub fn score_matching(
    matches: &[(usize, usize)],
    truth_a: &[SurfacePoint],
    truth_b: &[SurfacePoint],
    present_a: &[bool],
    target: &Mesh,
    solver: &GeodesicSolver,
) -> MatchScore {
    let n = matches.len();
    if n == 0 {
        return MatchScore {
            eq8_mean: f64::NAN,
            geodesic_error_mean: f64::NAN,
            geodesic_error_median: f64::NAN,
            ..MatchScore::default()
        };
    }
    let sqrt_area = target.total_area().sqrt();
    let e_bar = solver.mean_edge_length();
    let valid: Vec<bool> = matches
        .iter()
        .map(|&(a, b)| a < truth_a.len() && b < truth_b.len())
        .collect();
    let src_a: Vec<SurfacePoint> = matches
        .iter()
        .zip(&valid)
        .map(|(&(a, _), &ok)| {
            if ok {
                truth_a[a]
            } else {
                SurfacePoint::vertex(0)
            }
        })
        .collect();
    let src_b: Vec<SurfacePoint> = matches
        .iter()
        .zip(&valid)
        .map(|(&(_, b), &ok)| {
            if ok {
                truth_b[b]
            } else {
                SurfacePoint::vertex(0)
            }
        })
        .collect();
    let da = solver.distances_from_points(&src_a);

    let mut per_match_error = Vec::with_capacity(n);
    let mut correct_5 = 0;
    let mut correct_10 = 0;
    let mut hallucinated = 0;
    for i in 0..n {
        let e = if valid[i] {
            src_b[i].interpolate(|v| da[i][v]) / sqrt_area
        } else {
            f64::INFINITY
        };
        if e <= CORRECT_RADIUS {
            correct_5 += 1;
        }
        if e <= LOOSE_RADIUS {
            correct_10 += 1;
        }
        let a = matches[i].0;
        if !valid[i] || !present_a.get(a).copied().unwrap_or(false) {
            hallucinated += 1;
        }
        per_match_error.push(e);
    }

    // Eq. 8: nearest other match on the A side, compare with the same pair on the B side.
    let eq8_mean = if n >= 2 {
        let db = solver.distances_from_points(&src_b);
        let mut sum = 0.0;
        let mut count = 0usize;
        for i in 0..n {
            if !valid[i] {
                continue;
            }
            let mut best = (f64::INFINITY, usize::MAX);
            for j in 0..n {
                if j == i || !valid[j] {
                    continue;
                }
                let d = src_a[j].interpolate(|v| da[i][v]);
                if d < best.0 {
                    best = (d, j);
                }
            }
            if best.1 == usize::MAX || !best.0.is_finite() {
                continue;
            }
            let d2 = src_b[best.1].interpolate(|v| db[i][v]);
            if d2.is_finite() {
                sum += (best.0 - d2).abs() / e_bar;
                count += 1;
            }
        }
        if count > 0 {
            sum / count as f64
        } else {
            f64::NAN
        }
    } else {
        f64::NAN
    };

    let mean = per_match_error.iter().sum::<f64>() / n as f64;
    let median = median(&per_match_error);
    MatchScore {
        matches: n,
        correct_5,
        correct_10,
        precision_5: correct_5 as f64 / n as f64,
        precision_10: correct_10 as f64 / n as f64,
        hallucinated,
        hallucinated_share: hallucinated as f64 / n as f64,
        eq8_mean,
        geodesic_error_mean: mean,
        geodesic_error_median: median,
        per_match_error,
    }
}

/// Median of a slice (NaN when empty); infinities sort last.
pub fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}
