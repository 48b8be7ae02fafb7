//! Match ends on a complete shape moved to where the partial scan's surface around them fits.
//!
//! Polishing ([`super::polish`]) pins an end down by its straight-line distances to the
//! neighbouring matches. Distances do not change when every end moves the same way, so a
//! shift that all the matches of a region share stays: on `man-partial` (the CGAL man
//! against the vertices of it that face a camera) the final matches' partial-scan ends sat
//! a mean 1.9 mean edge lengths from their complete-shape ends in one common direction,
//! besides 2.1 edges of scatter. The surface itself has no such freedom. For each match,
//! the patch of the partial scan within `radius` mean edge lengths of its end is placed on
//! the complete shape by the similarity transform that best fits the `neighbours` nearest
//! matches (Horn's quaternion method; the unit ratio from them too), shifted so that the
//! partial end lands on the current complete end, and then aligned to the complete surface
//! by a damped point-to-plane ICP (nearest vertices, their normals; a pair whose normals
//! differ by more than 60 degrees is left out, so a thin part's back side does not pull).
//! The complete end moves to the complete vertex nearest where the partial end lands,
//! when the fit is good (root-mean-square residual at most `max_rms` mean edge lengths,
//! at least half of the patch paired), the move is at most `max_move` mean edge lengths
//! and no other match ends there. Damping keeps the directions the patch cannot pin (along
//! a cylinder's axis) near where the neighbours put it.
//!
//! The residual gate refuses a patch that is not the complete shape's surface at all (a
//! rough one, in the tests), not a smooth patch of another smooth surface: any two gently
//! curved patches fit somewhere within a few edges (on a test sheet with other bumps, 35
//! of 49 ends moved). The fit refines matches that are right to within `max_move`; it
//! does not check them.
//!
//! ```
//! use hkt_track::hkt::surface_fit::{fit_ends, SurfaceFitParams};
//! use hkt_track::hkt::Match;
//! use hkt_track::mesh::shapes::grid;
//! // A bumpy sheet, and the same sheet as the partial scan. Every complete end is one
//! // vertex off in the same direction, a shift the matches' distances cannot see.
//! let mut sheet = grid(24, 24);
//! for p in &mut sheet.positions {
//!     p[2] = 2.0 * (0.5 * p[0]).sin() * (0.4 * p[1]).cos();
//! }
//! let id = |i: usize, j: usize| j * 25 + i;
//! let mut m: Vec<Match> = Vec::new();
//! for j in (4..20).step_by(4) {
//!     for i in (4..20).step_by(4) {
//!         m.push(Match { a: id(i + 1, j), b: id(i, j), score: 1.0 });
//!     }
//! }
//! let p = SurfaceFitParams { radius: 4.0, ..SurfaceFitParams::default() };
//! fit_ends(&sheet, &sheet, &mut m, &p);
//! assert!(m.iter().filter(|x| x.a == x.b).count() >= 12);
//! ```

use std::collections::{HashSet, VecDeque};

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use super::Match;
use crate::mesh::mat3::{apply, axis_angle, mul, Mat3, IDENTITY};
use crate::mesh::{add, cross, dist, dot, norm, scale, sub, topology, Mesh};

/// Parameters of [`fit_ends`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurfaceFitParams {
    /// Patch radius on the partial scan, its mean edge lengths; 0 turns the fit off.
    pub radius: f64,
    /// Nearest other matches the starting transform is fitted to (below 3 no rotation is
    /// fixed, and nothing moves).
    pub neighbours: usize,
    /// ICP iterations at most (0: the starting pose is only checked).
    pub iterations: usize,
    /// Damping of the ICP step, a share of the normal matrix's mean diagonal.
    pub damping: f64,
    /// Largest accepted root-mean-square point-to-plane residual, mean edge lengths of the
    /// complete shape.
    pub max_rms: f64,
    /// Largest accepted move of an end, mean edge lengths of the complete shape.
    pub max_move: f64,
}

impl Default for SurfaceFitParams {
    fn default() -> Self {
        Self {
            radius: 24.0,
            neighbours: 8,
            iterations: 15,
            damping: 0.05,
            max_rms: 0.5,
            max_move: 12.0,
        }
    }
}

/// A similarity transform `x -> s R (x - from) + to`.
#[derive(Clone, Copy, Debug)]
struct Similarity {
    s: f64,
    r: Mat3,
    from: [f64; 3],
    to: [f64; 3],
}

impl Similarity {
    fn apply(&self, x: [f64; 3]) -> [f64; 3] {
        add(scale(apply(&self.r, sub(x, self.from)), self.s), self.to)
    }
    fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        apply(&self.r, v)
    }
}

/// Move the complete-shape ends (`a`) of `matches` (`a` on `complete`, `b` on `partial`)
/// to where the partial scan's surface around the `b` end fits (module docs). No two
/// matches share a complete end afterwards if none did before. Returns the number of
/// ends moved.
pub fn fit_ends(
    complete: &Mesh,
    partial: &Mesh,
    matches: &mut [Match],
    p: &SurfaceFitParams,
) -> usize {
    if p.radius <= 0.0 || matches.len() < 4 || complete.vertex_count() == 0 {
        return 0;
    }
    let e_complete = complete.mean_edge_length();
    let e_partial = partial.mean_edge_length();
    if !(positive(e_complete) && positive(e_partial)) {
        return 0;
    }
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&complete.positions);
    let n_complete = complete.vertex_normals();
    let n_partial = partial.vertex_normals();
    let adj = topology::vertex_neighbors(partial);
    let radius = p.radius * e_partial;
    let surfaces = Surfaces {
        tree: &tree,
        complete,
        n_complete: &n_complete,
        partial,
        n_partial: &n_partial,
        e_complete,
        radius,
    };
    let ends: Vec<(usize, usize)> = matches.iter().map(|m| (m.a, m.b)).collect();
    // Where each match's partial end lands on the complete shape when its patch is fitted.
    // Independent per match, so in parallel (collected in order: the same result on
    // any number of threads).
    let landed: Vec<Option<[f64; 3]>> = (0..ends.len())
        .into_par_iter()
        .map(|i| {
            let start = start_transform(complete, partial, &ends, i, p.neighbours)?;
            let patch = patch_around(partial, &adj, ends[i].1, radius);
            let t = surfaces.icp(&patch, start, p)?;
            Some(t.apply(partial.positions[ends[i].1]))
        })
        .collect();
    let mut taken: HashSet<usize> = matches.iter().map(|m| m.a).collect();
    let mut moved = 0;
    for (i, m) in matches.iter_mut().enumerate() {
        let Some(at) = landed[i] else { continue };
        let v = tree.nearest_one::<SquaredEuclidean>(&at).item as usize;
        if v == m.a || taken.contains(&v) {
            continue;
        }
        if dist(complete.positions[v], complete.positions[m.a]) > p.max_move * e_complete {
            continue;
        }
        taken.remove(&m.a);
        taken.insert(v);
        m.a = v;
        moved += 1;
    }
    moved
}

/// The similarity that best maps the partial ends of match `i`'s nearest matches (by
/// partial position, `i` included) onto their complete ends, shifted so that `i`'s
/// partial end lands on its complete end. `None` when the neighbours do not fix a
/// rotation (fewer than 3, or collinear).
fn start_transform(
    complete: &Mesh,
    partial: &Mesh,
    ends: &[(usize, usize)],
    i: usize,
    neighbours: usize,
) -> Option<Similarity> {
    let pb = partial.positions[ends[i].1];
    let mut order: Vec<(f64, usize)> = ends
        .iter()
        .enumerate()
        .map(|(j, &(_, b))| (dist(partial.positions[b], pb), j))
        .collect();
    order.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let near: Vec<usize> = order.iter().take(neighbours + 1).map(|&(_, j)| j).collect();
    if near.len() < 4 {
        return None;
    }
    let xs: Vec<[f64; 3]> = near.iter().map(|&j| partial.positions[ends[j].1]).collect();
    let ys: Vec<[f64; 3]> = near
        .iter()
        .map(|&j| complete.positions[ends[j].0])
        .collect();
    let (s, r) = horn(&xs, &ys)?;
    Some(Similarity {
        s,
        r,
        from: pb,
        to: complete.positions[ends[i].0],
    })
}

/// Scale and rotation of the similarity best mapping `xs` onto `ys` (Horn 1987, unit
/// quaternions; the symmetric scale). `None` when degenerate.
fn horn(xs: &[[f64; 3]], ys: &[[f64; 3]]) -> Option<(f64, Mat3)> {
    let n = xs.len() as f64;
    let cx = scale(xs.iter().fold([0.0; 3], |a, &x| add(a, x)), 1.0 / n);
    let cy = scale(ys.iter().fold([0.0; 3], |a, &y| add(a, y)), 1.0 / n);
    let mut s = [[0.0; 3]; 3];
    let (mut sx, mut sy) = (0.0, 0.0);
    for (&x, &y) in xs.iter().zip(ys) {
        let (x, y) = (sub(x, cx), sub(y, cy));
        sx += dot(x, x);
        sy += dot(y, y);
        for a in 0..3 {
            for b in 0..3 {
                s[a][b] += x[a] * y[b];
            }
        }
    }
    if !(positive(sx) && positive(sy)) {
        return None;
    }
    let [[xx, xy, xz], [yx, yy, yz], [zx, zy, zz]] = s;
    let nmat = [
        [xx + yy + zz, yz - zy, zx - xz, xy - yx],
        [yz - zy, xx - yy - zz, xy + yx, zx + xz],
        [zx - xz, xy + yx, -xx + yy - zz, yz + zy],
        [xy - yx, zx + xz, yz + zy, -xx - yy + zz],
    ];
    let (vals, vecs) = jacobi4(nmat);
    let mut order = [0, 1, 2, 3];
    order.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
    // Collinear points leave the top two eigenvalues (nearly) equal: no rotation fixed.
    let spread = vals[order[0]] - vals[order[3]];
    if !positive(spread) || (vals[order[0]] - vals[order[1]]) < 1e-6 * spread {
        return None;
    }
    let q: Vec<f64> = (0..4).map(|k| vecs[k][order[0]]).collect();
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    let r = [
        [
            w * w + x * x - y * y - z * z,
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            w * w - x * x + y * y - z * z,
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            w * w - x * x - y * y + z * z,
        ],
    ];
    Some(((sy / sx).sqrt(), r))
}

/// Eigenvalues and eigenvectors (columns) of a symmetric 4 x 4 matrix, by cyclic Jacobi.
fn jacobi4(mut a: [[f64; 4]; 4]) -> ([f64; 4], [[f64; 4]; 4]) {
    let mut v = [[0.0; 4]; 4];
    for (k, row) in v.iter_mut().enumerate() {
        row[k] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let diag: f64 = (0..4).map(|i| a[i][i] * a[i][i]).sum();
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for p in 0..3 {
            for q in p + 1..4 {
                if a[p][q] == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                let (row_p, row_q) = (a[p], a[q]);
                for (k, (&apk, &aqk)) in row_p.iter().zip(&row_q).enumerate() {
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2], a[3][3]], v)
}

/// The partial scan's vertices within `radius` (straight line) of vertex `v`, reached
/// over edges without leaving that ball (so another limb within reach is not taken).
fn patch_around(mesh: &Mesh, adj: &topology::Adjacency, v: usize, radius: f64) -> Vec<usize> {
    let c = mesh.positions[v];
    let mut seen: HashSet<usize> = HashSet::from([v]);
    let mut queue = VecDeque::from([v]);
    let mut out = Vec::new();
    while let Some(u) = queue.pop_front() {
        out.push(u);
        for &w in adj.of(u) {
            let w = w as usize;
            if dist(mesh.positions[w], c) <= radius && seen.insert(w) {
                queue.push_back(w);
            }
        }
    }
    out.sort_unstable();
    out
}

/// What a patch is fitted against, and at which scale.
struct Surfaces<'a> {
    tree: &'a ImmutableKdTree<f64, 3>,
    complete: &'a Mesh,
    n_complete: &'a [[f64; 3]],
    partial: &'a Mesh,
    n_partial: &'a [[f64; 3]],
    /// Mean edge length of the complete shape.
    e_complete: f64,
    /// Patch radius on the partial scan, its units.
    radius: f64,
}

impl Surfaces<'_> {
    /// Damped point-to-plane ICP of `patch` (vertices of the partial scan) onto the
    /// complete shape, from `start`. `None` when the fit is not good enough (module docs),
    /// judged at the pose returned.
    fn icp(&self, patch: &[usize], start: Similarity, p: &SurfaceFitParams) -> Option<Similarity> {
        if patch.len() < 10 {
            return None;
        }
        // Rotations are scaled by the patch radius on the complete shape, so the six
        // unknowns move points by comparable amounts.
        let arm = (self.radius * start.s).max(self.e_complete);
        let mut t = start;
        for _ in 0..p.iterations {
            let (mut h, g, _, paired) = self.normal_equations(patch, &t, arm);
            if paired < 10 {
                return None;
            }
            let mean_diag = (0..6).map(|a| h[a][a]).sum::<f64>() / 6.0;
            for (a, row) in h.iter_mut().enumerate() {
                row[a] += p.damping * mean_diag;
            }
            let x = solve6(h, g)?;
            let omega = scale([x[0], x[1], x[2]], 1.0 / arm);
            let delta = [x[3], x[4], x[5]];
            // Turn by omega about the match's own end (`t.to`, where the partial end
            // lands), then shift by delta: T(x) = s R (x - from) + to keeps `from`, so
            // R becomes R_inc R and `to` moves by delta.
            t = Similarity {
                r: mul(&rotation_vector(omega), &t.r),
                to: add(t.to, delta),
                ..t
            };
            if norm(delta) < 0.01 * self.e_complete && norm(omega) * arm < 0.01 * self.e_complete {
                break;
            }
        }
        let (_, _, rms, paired) = self.normal_equations(patch, &t, arm);
        if 2 * paired < patch.len() || rms.is_nan() || rms > p.max_rms * self.e_complete {
            return None;
        }
        Some(t)
    }

    /// The point-to-plane normal equations `(H, g)` of `patch` placed by `t` (unknowns:
    /// the rotation vector times `arm`, then the shift), their root-mean-square residual
    /// and the number of points paired. A point pairs with its nearest complete vertex
    /// when that lies within 4 mean edge lengths and the two normals are within 60
    /// degrees (outward normals: a thin part's other side faces away, so it is left out).
    fn normal_equations(
        &self,
        patch: &[usize],
        t: &Similarity,
        arm: f64,
    ) -> ([[f64; 6]; 6], [f64; 6], f64, usize) {
        let gate = 4.0 * self.e_complete;
        let centre = t.to;
        let mut h = [[0.0f64; 6]; 6];
        let mut g = [0.0f64; 6];
        let mut sum_sq = 0.0;
        let mut paired = 0usize;
        for &u in patch {
            let y = t.apply(self.partial.positions[u]);
            let nn = self.tree.nearest_one::<SquaredEuclidean>(&y);
            let q = self.complete.positions[nn.item as usize];
            let nq = self.n_complete[nn.item as usize];
            if nn.distance.sqrt() > gate || dot(nq, t.rotate(self.n_partial[u])) < 0.5 {
                continue;
            }
            let r = dot(nq, sub(q, y));
            // d(n . y) / d omega = (y - centre) x n.
            let jr = scale(cross(sub(y, centre), nq), 1.0 / arm);
            let j = [jr[0], jr[1], jr[2], nq[0], nq[1], nq[2]];
            for (a, row) in h.iter_mut().enumerate() {
                g[a] += j[a] * r;
                for (b, v) in row.iter_mut().enumerate() {
                    *v += j[a] * j[b];
                }
            }
            sum_sq += r * r;
            paired += 1;
        }
        let rms = if paired > 0 {
            (sum_sq / paired as f64).sqrt()
        } else {
            f64::NAN
        };
        (h, g, rms, paired)
    }
}

/// `x > 0`, and false for NaN.
fn positive(x: f64) -> bool {
    x > 0.0
}

/// Rotation matrix of the rotation vector `w` (its length is the angle).
fn rotation_vector(w: [f64; 3]) -> Mat3 {
    let th = norm(w);
    if th < 1e-15 {
        return IDENTITY;
    }
    axis_angle(scale(w, 1.0 / th), th)
}

/// Solve the symmetric positive definite 6 x 6 system `h x = g` (Cholesky); `None` when
/// it is not positive definite.
fn solve6(h: [[f64; 6]; 6], g: [f64; 6]) -> Option<[f64; 6]> {
    let mut l = [[0.0f64; 6]; 6];
    for i in 0..6 {
        for j in 0..=i {
            let s: f64 = h[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if !positive(s) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0; 6];
    for i in 0..6 {
        y[i] = (g[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = [0.0; 6];
    for i in (0..6).rev() {
        x[i] = (y[i] - (i + 1..6).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes::grid;

    /// A bumpy 40 x 40 sheet, z = f(x, y).
    fn sheet() -> Mesh {
        let mut m = grid(40, 40);
        for p in &mut m.positions {
            p[2] = 2.0 * (0.5 * p[0]).sin() * (0.4 * p[1]).cos() + 0.6 * (0.9 * p[1]).sin();
        }
        m
    }

    fn id(i: usize, j: usize) -> usize {
        j * 41 + i
    }

    /// 49 matches over the sheet's interior, the identity but with every complete end
    /// `di`, `dj` vertices off.
    fn shifted_matches(di: usize, dj: usize) -> Vec<Match> {
        let mut m = Vec::new();
        for j in (6..35).step_by(5) {
            for i in (6..35).step_by(5) {
                m.push(Match {
                    a: id(i + di, j + dj),
                    b: id(i, j),
                    score: 1.0,
                });
            }
        }
        m
    }

    /// The partial side turned, scaled by 2 and moved, every complete end shifted by the
    /// same two vertices: the fit puts the ends back, as it must for any pose and unit.
    #[test]
    fn a_common_shift_is_removed_whatever_the_pose_and_scale() {
        let complete = sheet();
        let mut partial = complete.clone();
        let (s, c) = 0.5f64.sin_cos();
        for p in &mut partial.positions {
            *p = [
                2.0 * (c * p[0] - s * p[2]) + 5.0,
                2.0 * p[1] - 3.0,
                2.0 * (s * p[0] + c * p[2]),
            ];
        }
        let mut m = shifted_matches(2, 1);
        let p = SurfaceFitParams {
            radius: 6.0,
            ..SurfaceFitParams::default()
        };
        let moved = fit_ends(&complete, &partial, &mut m, &p);
        let right = m.iter().filter(|x| x.a == x.b).count();
        assert!(
            moved >= right && right * 10 >= 9 * m.len(),
            "{right} of {} right, {moved} moved",
            m.len()
        );
    }

    /// Radius 0 turns the fit off, and with too few matches nothing moves.
    #[test]
    fn off_at_radius_zero_and_with_few_matches() {
        let complete = sheet();
        let mut m = shifted_matches(1, 0);
        let off = SurfaceFitParams {
            radius: 0.0,
            ..SurfaceFitParams::default()
        };
        assert_eq!(fit_ends(&complete, &complete, &mut m, &off), 0);
        let p = SurfaceFitParams {
            radius: 6.0,
            ..SurfaceFitParams::default()
        };
        m.truncate(3);
        let before = m.clone();
        assert_eq!(fit_ends(&complete, &complete, &mut m, &p), 0);
        assert_eq!(m, before);
        // All 49 of the same matches: now the ends move (it was the count that stopped it).
        m = shifted_matches(1, 0);
        assert!(fit_ends(&complete, &complete, &mut m, &p) > 0);
    }

    /// A move longer than `max_move` is not made, and a patch that does not lie on the
    /// complete surface (the sheet made rough) moves nothing: its residual is too large.
    #[test]
    fn long_moves_and_bad_fits_are_refused() {
        let complete = sheet();
        let mut m = shifted_matches(2, 1);
        let short = SurfaceFitParams {
            radius: 6.0,
            max_move: 1.0,
            ..SurfaceFitParams::default()
        };
        assert_eq!(fit_ends(&complete, &complete, &mut m, &short), 0);
        assert_eq!(m, shifted_matches(2, 1));
        // The same sheet, each vertex lifted or lowered by up to 1.5 (a mean edge is 1.14).
        let mut other = complete.clone();
        for (k, p) in other.positions.iter_mut().enumerate() {
            p[2] += 1.5 * ((k as f64 * 12.9898).sin() * 43758.5453).fract();
        }
        let p = SurfaceFitParams {
            radius: 6.0,
            ..SurfaceFitParams::default()
        };
        assert_eq!(fit_ends(&complete, &other, &mut m, &p), 0);
        // It is the residual that refuses them.
        let loose = SurfaceFitParams {
            max_rms: 1e9,
            ..p.clone()
        };
        assert!(fit_ends(&complete, &other, &mut m.clone(), &loose) > 0);
    }

    /// Horn's fit recovers a rotation and a scale exactly.
    #[test]
    fn horn_recovers_a_similarity() {
        let xs = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [0.0, 0.0, 3.0],
            [1.0, 1.0, 1.0],
        ];
        let r = rotation_vector([0.3, -0.2, 0.9]);
        let ys: Vec<[f64; 3]> = xs
            .iter()
            .map(|&x| add(scale(apply(&r, x), 1.7), [4.0, 5.0, 6.0]))
            .collect();
        let (s, rf) = horn(&xs, &ys).unwrap();
        assert!((s - 1.7).abs() < 1e-12);
        for a in 0..3 {
            for b in 0..3 {
                assert!((rf[a][b] - r[a][b]).abs() < 1e-10);
            }
        }
        // Collinear points fix no rotation.
        let line = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
        ];
        assert!(horn(&line, &line).is_none());
    }
}
