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
    /// Row-major `len x nt`: `ln hks` at the shape's HKS times.
    pub desc: Vec<f64>,
    /// Number of HKS times.
    pub nt: usize,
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
    /// Build for `vertices`; `hks` is the shape's `n x nt` HKS table.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        ns: &NormalSpectrum,
        positions: &[[f64; 3]],
        normals: &[[f64; 3]],
        hks: &[f64],
        nt: usize,
        vertices: &[usize],
        tau: f64,
        eps_h: f64,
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
        let w = ns.weights(tau);
        let mut dist = vec![f64::NAN; m * m];
        for i in 0..m {
            dist[i * m + i] = 0.0;
            for j in i + 1..m {
                let h = ns.kernel(&w, tau, ns.row(vertices[i]), ns.row(vertices[j]));
                let d = if h.is_finite() && h >= eps_h && h < 1.0 {
                    (-4.0 * tau * h.ln()).sqrt()
                } else {
                    f64::NAN
                };
                dist[i * m + j] = d;
                dist[j * m + i] = d;
            }
        }
        Self {
            vertices: vertices.to_vec(),
            desc,
            nt,
            pos,
            normals,
            dist,
            tau,
        }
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

/// Angles opposite sides `a`, `b`, `c` (law of cosines); `None` unless all sides are
/// finite and strictly satisfy the triangle inequality.
#[inline]
pub fn angles(a: f64, b: f64, c: f64) -> Option<[f64; 3]> {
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
    let ta = ca.acos();
    let tb = cb.acos();
    Some([ta, tb, std::f64::consts::PI - ta - tb])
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
}
