//! A pinhole camera and a software z-buffer rasteriser over triangles.
//!
//! The capture simulator uses it as a depth camera (per pixel: depth, the triangle seen and
//! the perspective-correct barycentric coordinates of the ray's hit on it); the picture code
//! uses the same buffer for shading. Pixel `(x, y)` has its centre at `(x + 0.5, y + 0.5)`,
//! `y` grows downward.

use crate::mesh::{add, cross, dot, norm, scale, sub, Mesh};

/// A pinhole camera looking from `eye` at `target`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Camera {
    /// Centre of projection.
    pub eye: [f64; 3],
    /// Point the optical axis passes through.
    pub target: [f64; 3],
    /// Approximate up direction (made orthogonal to the view direction).
    pub up: [f64; 3],
    /// Vertical field of view, degrees.
    pub fov_y_deg: f64,
}

/// A camera's orthonormal frame and intrinsics for one image size.
#[derive(Clone, Copy, Debug)]
pub struct Projection {
    /// Centre of projection.
    pub eye: [f64; 3],
    /// Unit right, up, forward (view direction).
    pub right: [f64; 3],
    /// Unit up.
    pub up: [f64; 3],
    /// Unit forward.
    pub forward: [f64; 3],
    /// Focal length in pixels.
    pub focal: f64,
    /// Principal point.
    pub cx: f64,
    /// Principal point.
    pub cy: f64,
}

impl Camera {
    /// A camera on a circle around `center` at `distance`, `azimuth_deg` turned about the
    /// vertical (Y) axis from +Z, raised by `height`, looking at `center`.
    pub fn orbit(
        center: [f64; 3],
        distance: f64,
        height: f64,
        azimuth_deg: f64,
        fov_y_deg: f64,
    ) -> Self {
        let a = azimuth_deg.to_radians();
        Camera {
            eye: add(center, [distance * a.sin(), height, distance * a.cos()]),
            target: center,
            up: [0.0, 1.0, 0.0],
            fov_y_deg,
        }
    }

    /// A camera from direction `view_dir` (pointing from the camera to the mesh) that frames
    /// the whole mesh with a small margin.
    pub fn framing(mesh: &Mesh, view_dir: [f64; 3], fov_y_deg: f64) -> Self {
        let (lo, hi) = mesh.bounding_box().unwrap_or(([-1.0; 3], [1.0; 3]));
        let center = scale(add(lo, hi), 0.5);
        let radius = 0.5 * norm(sub(hi, lo)).max(1e-9);
        let d = radius / (0.5 * fov_y_deg.to_radians()).sin() * 1.05;
        let dir = scale(view_dir, 1.0 / norm(view_dir).max(1e-12));
        let up = if dir[1].abs() > 0.95 {
            [0.0, 0.0, -1.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        Camera {
            eye: sub(center, scale(dir, d)),
            target: center,
            up,
            fov_y_deg,
        }
    }

    /// Frame and intrinsics for a `width` x `height` image.
    pub fn projection(&self, width: usize, height: usize) -> Projection {
        let f = sub(self.target, self.eye);
        let forward = scale(f, 1.0 / norm(f).max(1e-300));
        let r = cross(forward, self.up);
        let right = scale(r, 1.0 / norm(r).max(1e-300));
        let up = cross(right, forward);
        let focal = 0.5 * height as f64 / (0.5 * self.fov_y_deg.to_radians()).tan();
        Projection {
            eye: self.eye,
            right,
            up,
            forward,
            focal,
            cx: 0.5 * width as f64,
            cy: 0.5 * height as f64,
        }
    }
}

impl Projection {
    /// Camera coordinates `(x right, y up, z depth)` of a point.
    #[inline]
    pub fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        let d = sub(p, self.eye);
        [dot(d, self.right), dot(d, self.up), dot(d, self.forward)]
    }

    /// Pixel coordinates and depth of a point (depth <= 0: behind the camera).
    #[inline]
    pub fn project(&self, p: [f64; 3]) -> [f64; 3] {
        let c = self.to_camera(p);
        let iz = 1.0 / c[2];
        [
            self.cx + self.focal * c[0] * iz,
            self.cy - self.focal * c[1] * iz,
            c[2],
        ]
    }

    /// The world point at pixel position `(px, py)` (continuous) and depth `z`.
    #[inline]
    pub fn unproject(&self, px: f64, py: f64, z: f64) -> [f64; 3] {
        let x = (px - self.cx) / self.focal * z;
        let y = (self.cy - py) / self.focal * z;
        add(
            self.eye,
            add(
                scale(self.right, x),
                add(scale(self.up, y), scale(self.forward, z)),
            ),
        )
    }
}

/// Per pixel: depth along the optical axis (`f64::INFINITY` where nothing was hit), the
/// triangle hit (`u32::MAX` for none) and the barycentric coordinates of the hit point.
#[derive(Clone, Debug)]
pub struct DepthBuffer {
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Depth per pixel, row-major.
    pub depth: Vec<f64>,
    /// Triangle per pixel.
    pub triangle: Vec<u32>,
    /// Barycentric coordinates (perspective-correct) per pixel.
    pub bary: Vec<[f64; 3]>,
    /// The projection used.
    pub projection: Projection,
}

impl DepthBuffer {
    /// Whether pixel `i` saw a surface.
    #[inline]
    pub fn hit(&self, i: usize) -> bool {
        self.triangle[i] != u32::MAX
    }
}

/// Rasterise `mesh` seen by `camera` into a `width` x `height` depth buffer (nearest
/// surface wins; both faces of a triangle are seen, as a range sensor sees them).
pub fn rasterize(mesh: &Mesh, camera: &Camera, width: usize, height: usize) -> DepthBuffer {
    let proj = camera.projection(width, height);
    let n = width * height;
    let mut depth = vec![f64::INFINITY; n];
    let mut triangle = vec![u32::MAX; n];
    let mut bary = vec![[0.0; 3]; n];
    let screen: Vec<[f64; 3]> = mesh.positions.iter().map(|&p| proj.project(p)).collect();
    let near = 1e-6;
    for (t, f) in mesh.faces.iter().enumerate() {
        let [a, b, c] = [
            screen[f[0] as usize],
            screen[f[1] as usize],
            screen[f[2] as usize],
        ];
        if a[2] <= near || b[2] <= near || c[2] <= near {
            continue; // behind or at the camera: a capture never needs clipping
        }
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area.abs() < 1e-14 {
            continue;
        }
        let x0 = a[0].min(b[0]).min(c[0]).floor().max(0.0) as usize;
        let x1 = (a[0].max(b[0]).max(c[0]).ceil() as isize).min(width as isize - 1);
        let y0 = a[1].min(b[1]).min(c[1]).floor().max(0.0) as usize;
        let y1 = (a[1].max(b[1]).max(c[1]).ceil() as isize).min(height as isize - 1);
        if x1 < 0 || y1 < 0 {
            continue;
        }
        let inv_area = 1.0 / area;
        let (iza, izb, izc) = (1.0 / a[2], 1.0 / b[2], 1.0 / c[2]);
        for y in y0..=y1 as usize {
            let py = y as f64 + 0.5;
            for x in x0..=x1 as usize {
                let px = x as f64 + 0.5;
                // Screen-space barycentrics by edge functions.
                let l0 = ((b[0] - px) * (c[1] - py) - (b[1] - py) * (c[0] - px)) * inv_area;
                let l1 = ((c[0] - px) * (a[1] - py) - (c[1] - py) * (a[0] - px)) * inv_area;
                let l2 = 1.0 - l0 - l1;
                if l0 < 0.0 || l1 < 0.0 || l2 < 0.0 {
                    continue;
                }
                // Perspective-correct: interpolate 1/z.
                let w0 = l0 * iza;
                let w1 = l1 * izb;
                let w2 = l2 * izc;
                let s = w0 + w1 + w2;
                let z = 1.0 / s;
                let i = y * width + x;
                if z < depth[i] {
                    depth[i] = z;
                    triangle[i] = t as u32;
                    bary[i] = [w0 * z, w1 * z, w2 * z];
                }
            }
        }
    }
    DepthBuffer {
        width,
        height,
        depth,
        triangle,
        bary,
        projection: proj,
    }
}
