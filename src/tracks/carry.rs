//! Carrying a track's point from the previous frame to this one by the surface around it.
//!
//! The tracker has two estimates of where a track's point is on a new frame: the point
//! found afresh (located from the reference, or the detected feature), and the point it
//! was exported at on the previous frame, carried by the motion between the frames. The
//! motion used to be the mean motion of the few previous-frame matches nearest to the
//! point; those are feature-to-feature matches, and a detected feature (a local HKS
//! maximum) wanders a few vertices from frame to frame, so the carried point wandered
//! with them. [`LocalAlign`] instead aligns the previous frame's surface within a radius
//! of the point to this frame's surface, rigidly, by point-to-plane ICP started from that
//! mean motion, and carries the point with the aligned patch. Between two frames of a
//! capture a patch of a body moves nearly rigidly, and the shape of the patch (not a
//! detector's peak) pins the motion down.
//!
//! What each step does, and why:
//!
//! * the patch is every previous-frame vertex within `radius` of the point, thinned to at
//!   most `points` vertices by a fixed stride over their vertex numbers (deterministic);
//! * each iteration pairs every patch point, moved by the current motion, with its
//!   nearest vertex of this frame, and drops pairs more than 3 mean edge lengths apart
//!   (surface the new frame does not show: occlusion, the scan's edge);
//! * the update minimises the point-to-plane residuals (the new frame's vertex normals)
//!   of a small rotation and translation, damped towards no change
//!   ([`LocalAlignParams::damping`]): on a patch whose shape leaves a direction free (a
//!   nearly cylindrical limb slides along its axis) the update keeps the motion it
//!   started from rather than drifting along it;
//! * fewer than 12 pairs (a point near the edge of what either frame saw) leave the
//!   starting motion as it is.
//!
//! Cost at ~10k-vertex frames: two kd-trees and the vertex normals per frame, then per
//! point `iterations x points` nearest-vertex queries.
//!
//! ```
//! use hkt_track::mesh::shapes;
//! use hkt_track::tracks::carry::{LocalAlign, LocalAlignParams};
//!
//! // A bumpy sheet moved by a small translation: the carried point follows the surface.
//! let mut prev = shapes::grid(40, 40);
//! for p in &mut prev.positions {
//!     let (x, y) = (p[0] / 40.0, p[1] / 40.0);
//!     *p = [x, y, 0.1 * (6.0 * x).sin() * (5.0 * y).cos()];
//! }
//! let shift = [0.01, -0.02, 0.0];
//! let cur = shapes::translated(&prev, shift);
//! let params = LocalAlignParams {
//!     radius: 0.3,
//!     iterations: 8,
//!     ..Default::default()
//! };
//! let align = LocalAlign::new(&prev, &cur, &params);
//! let was = prev.positions[840];
//! let carried = align.carry(was, [0.0; 3]);
//! let want = cur.positions[840];
//! // Started from no motion (0.022 off), 8 iterations carry it to within 0.005.
//! assert!(hkt_track::mesh::dist(was, want) > 0.02);
//! assert!(hkt_track::mesh::dist(carried, want) < 0.005);
//! ```

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::mesh::mat3::{apply, axis_angle, mul, Mat3, IDENTITY};
use crate::mesh::{add, cross, dot, sub, Mesh};

/// Knobs of [`LocalAlign`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalAlignParams {
    /// Patch radius, in the meshes' length unit.
    pub radius: f64,
    /// At most this many patch vertices.
    pub points: usize,
    /// ICP iterations.
    pub iterations: usize,
    /// Damping of each update, per pair: `damping x pairs` on the translation (length²)
    /// and `damping x pairs x radius²` on the rotation.
    pub damping: f64,
}

impl Default for LocalAlignParams {
    fn default() -> Self {
        Self {
            radius: 1.0,
            points: 64,
            iterations: 4,
            damping: 0.05,
        }
    }
}

/// Fewer pairs than this: keep the starting motion.
const MIN_PAIRS: usize = 12;

/// The previous and the current frame, ready to carry points from one to the other.
pub struct LocalAlign<'a> {
    prev: &'a Mesh,
    prev_tree: ImmutableKdTree<f64, 3>,
    cur: &'a Mesh,
    cur_tree: ImmutableKdTree<f64, 3>,
    normals: Vec<[f64; 3]>,
    /// Pairs farther apart than this (squared) are dropped.
    reject2: f64,
    params: LocalAlignParams,
}

impl<'a> LocalAlign<'a> {
    /// Index both frames.
    pub fn new(prev: &'a Mesh, cur: &'a Mesh, params: &LocalAlignParams) -> Self {
        let reject = 3.0 * cur.mean_edge_length();
        Self {
            prev,
            prev_tree: ImmutableKdTree::new_from_slice(&prev.positions),
            cur,
            cur_tree: ImmutableKdTree::new_from_slice(&cur.positions),
            normals: cur.vertex_normals(),
            reject2: reject * reject,
            params: *params,
        }
    }

    /// `was` (a point on the previous frame's surface) carried to this frame: the patch
    /// around it aligned to this frame, starting from the translation `init`. Returns
    /// `was + init` where the patch is too small or the frames do not overlap there.
    pub fn carry(&self, was: [f64; 3], init: [f64; 3]) -> [f64; 3] {
        let p = &self.params;
        if self.prev.vertex_count() == 0 || self.cur.vertex_count() == 0 || p.points == 0 {
            return add(was, init);
        }
        let mut near: Vec<u64> = self
            .prev_tree
            .within_unsorted::<SquaredEuclidean>(&was, p.radius * p.radius)
            .into_iter()
            .map(|n| n.item)
            .collect();
        if near.len() < MIN_PAIRS {
            return add(was, init);
        }
        near.sort_unstable();
        let stride = near.len().div_ceil(p.points);
        // Patch points relative to `was`, so that the rotation turns about the point.
        let patch: Vec<[f64; 3]> = near
            .iter()
            .step_by(stride)
            .map(|&i| sub(self.prev.positions[i as usize], was))
            .collect();
        let mut rot = IDENTITY;
        let mut t = init;
        for _ in 0..p.iterations {
            let mut ata = [[0.0f64; 6]; 6];
            let mut atb = [0.0f64; 6];
            let mut pairs = 0usize;
            for &x0 in &patch {
                let x = add(apply(&rot, x0), t);
                let xw = add(x, was);
                let nn = self.cur_tree.nearest_one::<SquaredEuclidean>(&xw);
                if nn.distance > self.reject2 {
                    continue;
                }
                let n = self.normals[nn.item as usize];
                let r = dot(n, sub(xw, self.cur.positions[nn.item as usize]));
                // d(residual) = (x cross n) . w + n . delta for x -> x + w cross x + delta.
                let j = cross(x, n);
                let row = [j[0], j[1], j[2], n[0], n[1], n[2]];
                for a in 0..6 {
                    for b in 0..6 {
                        ata[a][b] += row[a] * row[b];
                    }
                    atb[a] -= row[a] * r;
                }
                pairs += 1;
            }
            if pairs < MIN_PAIRS {
                break;
            }
            let damp = p.damping * pairs as f64;
            for a in 0..3 {
                ata[a][a] += damp * p.radius * p.radius;
                ata[a + 3][a + 3] += damp;
            }
            let Some(step) = solve6(ata, atb) else { break };
            let dr = rotation([step[0], step[1], step[2]]);
            rot = mul(&dr, &rot);
            t = add(apply(&dr, t), [step[3], step[4], step[5]]);
        }
        // `was` is the patch's origin: it moves to `was + t`.
        add(was, t)
    }
}

/// The rotation by the vector `w` (axis times angle).
fn rotation(w: [f64; 3]) -> Mat3 {
    let th = dot(w, w).sqrt();
    if th < 1e-15 {
        return IDENTITY;
    }
    axis_angle([w[0] / th, w[1] / th, w[2] / th], th)
}

/// Solve the 6 x 6 system by Gaussian elimination with partial pivoting; `None` when it
/// is singular (or not finite).
fn solve6(mut a: [[f64; 6]; 6], mut b: [f64; 6]) -> Option<[f64; 6]> {
    for c in 0..6 {
        let piv = (c..6).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        let d = a[piv][c].abs();
        if d.is_nan() || d <= 1e-300 {
            return None;
        }
        a.swap(c, piv);
        b.swap(c, piv);
        let pivot_row = a[c];
        for r in c + 1..6 {
            let f = a[r][c] / pivot_row[c];
            for (x, &y) in a[r].iter_mut().zip(&pivot_row).skip(c) {
                *x -= f * y;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 6];
    for c in (0..6).rev() {
        let s: f64 = b[c] - (c + 1..6).map(|k| a[c][k] * x[k]).sum::<f64>();
        x[c] = s / a[c][c];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{dist, shapes};

    /// A sheet with bumps in both directions (so a patch has a shape to align by).
    fn bumpy(n: usize) -> Mesh {
        let mut m = shapes::grid(n, n);
        for p in &mut m.positions {
            let (x, y) = (p[0] / n as f64, p[1] / n as f64);
            *p = [x, y, 0.1 * (6.0 * x).sin() * (5.0 * y).cos()];
        }
        m
    }

    fn moved(m: &Mesh, rot: &Mat3, t: [f64; 3]) -> Mesh {
        let mut out = m.clone();
        for p in &mut out.positions {
            *p = add(apply(rot, *p), t);
        }
        out
    }

    #[test]
    fn a_rigid_motion_is_recovered_from_a_poor_start() {
        let prev = bumpy(50);
        let rot = rotation([0.02, -0.03, 0.05]);
        let t = [0.02, -0.015, 0.01];
        let cur = moved(&prev, &rot, t);
        let params = LocalAlignParams {
            radius: 0.3,
            points: 64,
            iterations: 8,
            damping: 0.05,
        };
        let align = LocalAlign::new(&prev, &cur, &params);
        let mut worst_start: f64 = 0.0;
        let mut worst: f64 = 0.0;
        for v in [1300, 1035, 1565, 1805] {
            let was = prev.positions[v];
            let want = cur.positions[v];
            // The start: the right motion of the point, off by half an edge or so.
            let init = add(sub(want, was), [0.01, 0.008, 0.0]);
            worst_start = worst_start.max(dist(add(was, init), want));
            worst = worst.max(dist(align.carry(was, init), want));
        }
        assert!(worst_start > 0.012, "{worst_start}");
        assert!(worst < 0.004, "carried {worst} off (start {worst_start})");
    }

    #[test]
    fn too_small_a_patch_keeps_the_start() {
        let prev = bumpy(20);
        let cur = moved(&prev, &IDENTITY, [0.05, 0.0, 0.0]);
        let params = LocalAlignParams {
            radius: 1e-6,
            ..Default::default()
        };
        let align = LocalAlign::new(&prev, &cur, &params);
        let was = prev.positions[210];
        assert_eq!(
            align.carry(was, [0.01, 0.0, 0.0]),
            add(was, [0.01, 0.0, 0.0])
        );
    }

    #[test]
    fn frames_that_do_not_overlap_keep_the_start() {
        let prev = bumpy(20);
        let cur = moved(&prev, &IDENTITY, [10.0, 0.0, 0.0]);
        let align = LocalAlign::new(
            &prev,
            &cur,
            &LocalAlignParams {
                radius: 0.3,
                ..Default::default()
            },
        );
        let was = prev.positions[210];
        assert_eq!(align.carry(was, [0.0; 3]), was);
    }

    #[test]
    fn the_six_by_six_solve_is_exact_and_refuses_singular_systems() {
        let mut a = [[0.0; 6]; 6];
        for (i, row) in a.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = if i == j {
                    4.0
                } else {
                    1.0 / (1.0 + (i + j) as f64)
                };
            }
        }
        let x_true = [1.0, -2.0, 0.5, 3.0, -1.0, 0.25];
        let b: [f64; 6] = std::array::from_fn(|i| (0..6).map(|j| a[i][j] * x_true[j]).sum());
        let x = solve6(a, b).expect("regular");
        for (u, v) in x.iter().zip(&x_true) {
            assert!((u - v).abs() < 1e-12);
        }
        assert!(solve6([[0.0; 6]; 6], [1.0; 6]).is_none());
    }

    #[test]
    fn rotation_is_orthonormal() {
        let r = rotation([0.3, -0.2, 0.5]);
        let rt_r = mul(&crate::mesh::mat3::transpose(&r), &r);
        for (i, row) in rt_r.iter().enumerate() {
            for (j, x) in row.iter().enumerate() {
                assert!((x - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }
}
