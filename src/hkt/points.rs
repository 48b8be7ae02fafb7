//! Point sets on one shape (features or cluster centres) with everything the tensor needs:
//! HKS descriptors, positions and normals (for orientation), heat-kernel distances.
//!
//! The diffusion distance used for triangle angles is the Varadhan form
//! `d_t(x, y) = sqrt(-4 tau ln(4 pi tau h(x, y)))` in area units (`tau = t / A`, `h`
//! the area-normalised kernel, see [`crate::features`]); it tends to the geodesic
//! distance over `sqrt(A)` for small `tau`. Pairs whose normalised kernel
//! `4 pi tau h(x, y)` is below `eps_h` are "too far to trust" (the truncated
//! eigen-expansion is dominated by its error there) and are marked invalid (NaN).

use crate::features::NormalSpectrum;
use crate::mesh::{cross, dot, norm, sub};

/// Points of one shape and their pairwise diffusion distances.
#[derive(Clone, Debug, Default)]
pub struct PointSet {
    /// Vertex of each point (internal index of the shape's mesh).
    pub vertices: Vec<usize>,
    /// Row-major `len x nt`: `ln hks` at the shape's (extended) HKS times.
    pub desc: Vec<f64>,
    /// Number of HKS times per row.
    pub nt: usize,
    /// The core times within a row (the rest are margins for log-time shifts).
    pub core: std::ops::Range<usize>,
    /// Per point: HKS times `0..limit` are far enough from the scan boundary to trust
    /// (`boundary_margin * sqrt(t) <= distance to boundary`); later ones are ignored in
    /// descriptor comparisons.
    pub limit: Vec<usize>,
    /// Descriptor comparisons of points cut short by `limit` slide down into the
    /// small-time margin (see [`shifted_sqdist`]); set with
    /// [`crate::features::FeatureParams::trusted_maxima`], whose features lie near the boundary.
    pub slide: bool,
    /// Row-major `len x k`: area-normalised eigenvector rows (for heat kernels).
    pub phi: Vec<f64>,
    /// Area-normalised eigenvalues.
    pub lambda: Vec<f64>,
    /// Positions in units of `sqrt(A)` (only orientations are taken from them).
    pub pos: Vec<[f64; 3]>,
    /// Unit outward vertex normals.
    pub normals: Vec<[f64; 3]>,
    /// Row-major `len x len` diffusion distances at `tau`; NaN where invalid.
    pub dist: Vec<f64>,
    /// Time of `dist` (`t / A`).
    pub tau: f64,
}

impl PointSet {
    /// Build for `vertices`; `hks` is the shape's `n x nt` HKS table. Distances are
    /// filled in by [`Self::set_time`].
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        ns: &NormalSpectrum,
        positions: &[[f64; 3]],
        normals: &[[f64; 3]],
        hks: &[f64],
        nt: usize,
        core: std::ops::Range<usize>,
        vertices: &[usize],
        limit: Vec<usize>,
    ) -> Self {
        let m = vertices.len();
        let inv = 1.0 / ns.area.sqrt();
        let mut desc = Vec::with_capacity(m * nt);
        for &v in vertices {
            for i in 0..nt {
                desc.push(hks[v * nt + i].max(1e-300).ln());
            }
        }
        let pos = vertices
            .iter()
            .map(|&v| {
                let p = positions[v];
                [p[0] * inv, p[1] * inv, p[2] * inv]
            })
            .collect();
        let normals = vertices.iter().map(|&v| normals[v]).collect();
        let mut phi = Vec::with_capacity(m * ns.k);
        for &v in vertices {
            phi.extend_from_slice(ns.row(v));
        }
        Self {
            vertices: vertices.to_vec(),
            desc,
            nt,
            core,
            limit,
            slide: false,
            phi,
            lambda: ns.lambda.clone(),
            pos,
            normals,
            dist: Vec::new(),
            tau: f64::NAN,
        }
    }

    /// Pairwise diffusion distances at time `tau` (see the module docs); `eps_h` bounds
    /// the normalised kernel from below.
    pub fn set_time(&mut self, tau: f64, eps_h: f64) {
        let m = self.vertices.len();
        let k = self.lambda.len();
        let w: Vec<f64> = self.lambda.iter().map(|&l| (-l * tau).exp()).collect();
        let c = 4.0 * std::f64::consts::PI * tau;
        let mut dist = vec![f64::NAN; m * m];
        for i in 0..m {
            dist[i * m + i] = 0.0;
            let x = &self.phi[i * k..(i + 1) * k];
            for j in i + 1..m {
                let y = &self.phi[j * k..(j + 1) * k];
                let mut s = 0.0;
                for l in 0..k {
                    s += w[l] * x[l] * y[l];
                }
                let h = c * s;
                let d = if h.is_finite() && h >= eps_h && h < 1.0 {
                    (-4.0 * tau * h.ln()).sqrt()
                } else {
                    f64::NAN
                };
                dist[i * m + j] = d;
                dist[j * m + i] = d;
            }
        }
        self.dist = dist;
        self.tau = tau;
    }

    /// A copy with distances at `tau`.
    pub fn at_time(&self, tau: f64, eps_h: f64) -> Self {
        let mut s = self.clone();
        s.set_time(tau, eps_h);
        s
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// No points.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// Distance between points `i` and `j` (NaN if invalid).
    #[inline]
    pub fn d(&self, i: usize, j: usize) -> f64 {
        self.dist[i * self.vertices.len() + j]
    }

    /// Descriptor row of point `i`.
    #[inline]
    pub fn descriptor(&self, i: usize) -> &[f64] {
        &self.desc[i * self.nt..(i + 1) * self.nt]
    }

    /// Triangle `(i, j, k)`: its three angles (at i, j, k) and its orientation against the
    /// mean outward normal in [-1, 1], or `None` when a side is invalid or the triangle
    /// inequality fails (degenerate triangles included).
    #[inline]
    pub fn triangle(&self, i: usize, j: usize, k: usize) -> Option<([f64; 3], f64)> {
        let a = self.d(j, k); // opposite i
        let b = self.d(i, k); // opposite j
        let c = self.d(i, j); // opposite k
        let ang = angles(a, b, c)?;
        Some((ang, self.orientation(i, j, k)))
    }

    /// Sign-like orientation of the Euclidean triangle (i, j, k) against the mean normal:
    /// `((pj - pi) x (pk - pi)) . n / (|..| |n|)`, in [-1, 1]. A mirror image flips it.
    #[inline]
    pub fn orientation(&self, i: usize, j: usize, k: usize) -> f64 {
        let c = cross(sub(self.pos[j], self.pos[i]), sub(self.pos[k], self.pos[i]));
        let n = [
            self.normals[i][0] + self.normals[j][0] + self.normals[k][0],
            self.normals[i][1] + self.normals[j][1] + self.normals[k][1],
            self.normals[i][2] + self.normals[j][2] + self.normals[k][2],
        ];
        let l = norm(c) * norm(n);
        if l > 0.0 {
            dot(c, n) / l
        } else {
            0.0
        }
    }
}

/// Squared distance of descriptor row `a` to row `b` shifted by `half` half-steps of
/// log-time (B's time index `t + half / 2`, interpolated linearly in log-HKS for odd
/// `half`), over a window of `core.len()` consecutive times. Only times below both trust
/// limits (`lim_a` on A's index, `lim_b` on B's) count. The window is the core when the
/// limits allow it; for a point near the scan boundary (whose larger times are not
/// trusted) it slides down into the small-time margin of the row, so such points are
/// still compared on as many trusted scales as possible (only with `slide`; without it
/// the window starts at the core and just ends early). The sum is rescaled to the
/// full core length, and fewer than 3 usable times give infinity.
#[inline]
pub fn shifted_sqdist(
    a: &[f64],
    b: &[f64],
    core: &std::ops::Range<usize>,
    half: i32,
    lim_a: usize,
    lim_b: usize,
    slide: bool,
) -> f64 {
    let nt = a.len().min(b.len()) as i64;
    // B's index of A's time t is (2t + half) / 2: t < (2 lim_b - half) / 2 (rounded up)
    // keeps its upper interpolation index below lim_b, t >= -half / 2 keeps the lower
    // one >= 0.
    let h = half as i64;
    let lb = (lim_b as i64).min(nt);
    let end_b = (2 * lb - h).div_euclid(2);
    let end = (core.end as i64).min(lim_a as i64).min(end_b).min(nt);
    let lo_b = (-h + 1).div_euclid(2).max(0); // smallest t with B's lower index >= 0
    let start = if slide {
        (end - core.len() as i64).max(lo_b).max(0)
    } else {
        (core.start as i64).max(lo_b)
    };
    let mut s = 0.0;
    let mut n = 0usize;
    for t in start..end {
        let p2 = 2 * t + h;
        let bv = if p2 % 2 == 0 {
            b[(p2 / 2) as usize]
        } else {
            let lo = ((p2 - 1) / 2) as usize;
            0.5 * (b[lo] + b[lo + 1])
        };
        let d = a[t as usize] - bv;
        s += d * d;
        n += 1;
    }
    if n < 3 {
        f64::INFINITY
    } else {
        s * core.len() as f64 / n as f64
    }
}

/// [`shifted_sqdist`] between point `i` of `a` and point `j` of `b`.
#[inline]
pub fn point_sqdist(a: &PointSet, i: usize, b: &PointSet, j: usize, half: i32) -> f64 {
    shifted_sqdist(
        a.descriptor(i),
        b.descriptor(j),
        &a.core,
        half,
        a.limit[i],
        b.limit[j],
        a.slide || b.slide,
    )
}

/// Angles opposite sides `a`, `b`, `c` (law of cosines); `None` unless all sides are
/// finite and strictly satisfy the triangle inequality.
#[inline]
pub fn angles(a: f64, b: f64, c: f64) -> Option<[f64; 3]> {
    cosines(a, b, c).map(angles_of)
}

/// The cosines of the first two angles of [`angles`] (opposite `a` and `b`), clamped to
/// [-1, 1], under the same conditions. Since `|acos x - acos y| >= |x - y|`, their
/// differences bound the angles' differences from below without an `acos`.
#[inline]
pub fn cosines(a: f64, b: f64, c: f64) -> Option<[f64; 2]> {
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return None;
    }
    // Relative slack keeps needle-thin triangles (angles dominated by noise) out.
    let slack = 1e-3 * (a + b + c);
    if a + b <= c + slack || a + c <= b + slack || b + c <= a + slack {
        return None;
    }
    let ca = ((b * b + c * c - a * a) / (2.0 * b * c)).clamp(-1.0, 1.0);
    let cb = ((a * a + c * c - b * b) / (2.0 * a * c)).clamp(-1.0, 1.0);
    Some([ca, cb])
}

/// [`angles`] from its [`cosines`].
#[inline]
pub fn angles_of([ca, cb]: [f64; 2]) -> [f64; 3] {
    let ta = ca.acos();
    let tb = cb.acos();
    [ta, tb, std::f64::consts::PI - ta - tb]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilateral_and_right_angles() {
        let a = angles(1.0, 1.0, 1.0).unwrap();
        for x in a {
            assert!((x - std::f64::consts::FRAC_PI_3).abs() < 1e-12);
        }
        let r = angles(3.0, 4.0, 5.0).unwrap();
        assert!((r[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(angles(1.0, 1.0, 2.5).is_none());
        assert!(angles(1.0, f64::NAN, 1.0).is_none());
    }

    #[test]
    fn cosine_differences_bound_angle_differences_from_below() {
        // The tensor build skips a candidate triangle on this bound before its acos.
        let sides = |s: u64| {
            let f = |k: u64| 0.2 + ((s * 2654435761 + k * 40503) % 1000) as f64 / 500.0;
            (f(1), f(2), f(3))
        };
        let mut pairs = 0;
        for s in 0..400u64 {
            let ((a, b, c), (x, y, z)) = (sides(s), sides(s + 1000));
            let (Some(ca), Some(cb)) = (cosines(a, b, c), cosines(x, y, z)) else {
                continue;
            };
            let (ta, tb) = (angles(a, b, c).unwrap(), angles(x, y, z).unwrap());
            assert_eq!(angles_of(ca), ta);
            let da: f64 = (0..3).map(|i| (ta[i] - tb[i]).powi(2)).sum();
            let lb = (ca[0] - cb[0]).powi(2) + (ca[1] - cb[1]).powi(2);
            assert!(lb <= da + 1e-12, "bound {lb} above {da}");
            pairs += 1;
        }
        assert!(pairs > 50, "{pairs} valid pairs");
    }

    #[test]
    fn shifted_window_stays_in_range_and_slides_below_limits() {
        // Rows of 10 times, core 3..7; B = A shifted by one whole step (half = 2).
        let a: Vec<f64> = (0..10).map(|i| (i as f64).sin()).collect();
        let b: Vec<f64> = (0..10).map(|i| ((i as f64) - 1.0).sin()).collect();
        let core = 3..7;
        assert!(shifted_sqdist(&a, &b, &core, 2, 10, 10, true) < 1e-24);
        // Limits cut the core: the window slides down and still matches exactly.
        assert!(shifted_sqdist(&a, &b, &core, 2, 4, 5, true) < 1e-24);
        // A wrong shift is far, every shift in range is finite, too few times is infinite.
        assert!(shifted_sqdist(&a, &b, &core, 0, 10, 10, false) > 0.1);
        for half in -6..=6 {
            assert!(shifted_sqdist(&a, &b, &core, half, 10, 10, false).is_finite());
        }
        assert!(shifted_sqdist(&a, &b, &core, 0, 2, 10, true).is_infinite());
        // Without sliding, a cut core compares only the core times left (here 1).
        assert!(shifted_sqdist(&a, &b, &core, 2, 4, 5, false).is_infinite());
    }
}
