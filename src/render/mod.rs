//! PNG pictures without a display: shaded meshes with track dots, timelines, timing plots.
//!
//! Everything draws into an [`RgbImage`] with a software rasteriser ([`raster`]) and is
//! written with [`save_png`]. The functions take small, plain inputs so any stage can use
//! them: a mesh and a camera, `(vertex, track id)` pairs, tracks per frame, stage timings
//! per frame.
//!
//! ```
//! use hkt_track::mesh::shapes;
//! use hkt_track::render::{self, Camera};
//! let sphere = shapes::icosphere(2);
//! let cam = Camera::framing(&sphere, [0.0, 0.0, -1.0], 40.0);
//! let img = render::shaded(&sphere, None, &cam, 64, 64);
//! assert_eq!((img.width, img.height), (64, 64));
//! // The sphere fills the middle of the picture, not the corner.
//! assert_ne!(img.get(32, 32), img.get(0, 0));
//! ```

pub mod files;
pub mod font;
pub mod plots;
pub mod raster;

pub use plots::{stacked_timings, timeline, StageTimings};
pub use raster::{rasterize, Camera, DepthBuffer, Projection};

use crate::mesh::{dot, Mesh};
use std::path::Path;

/// Errors writing pictures.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The PNG could not be written.
    #[error("cannot write {path}: {detail}")]
    Write {
        /// File.
        path: std::path::PathBuf,
        /// What went wrong.
        detail: String,
    },
    /// Input that cannot be drawn.
    #[error("cannot draw: {0}")]
    Input(String),
}

/// An 8-bit RGB image, row-major, top row first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` pixels.
    pub pixels: Vec<[u8; 3]>,
}

impl RgbImage {
    /// An image filled with `color`.
    pub fn new(width: usize, height: usize, color: [u8; 3]) -> Self {
        Self {
            width,
            height,
            pixels: vec![color; width * height],
        }
    }

    /// Pixel at `(x, y)`.
    pub fn get(&self, x: usize, y: usize) -> [u8; 3] {
        self.pixels[y * self.width + x]
    }

    /// Set pixel `(x, y)` if it lies inside.
    #[inline]
    pub fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            self.pixels[y as usize * self.width + x as usize] = c;
        }
    }

    /// Blend `c` over pixel `(x, y)` with opacity `a` in [0, 1].
    #[inline]
    pub fn blend(&mut self, x: i64, y: i64, c: [u8; 3], a: f64) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let p = &mut self.pixels[y as usize * self.width + x as usize];
            for k in 0..3 {
                p[k] = (p[k] as f64 * (1.0 - a) + c[k] as f64 * a).round() as u8;
            }
        }
    }

    /// Filled axis-aligned rectangle.
    pub fn fill_rect(&mut self, x0: i64, y0: i64, w: i64, h: i64, c: [u8; 3]) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                self.put(x, y, c);
            }
        }
    }

    /// Filled disc with a dark outline, so dots read on any background.
    pub fn dot(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
        let ro = r + 1.2;
        for y in (cy - ro).floor() as i64..=(cy + ro).ceil() as i64 {
            for x in (cx - ro).floor() as i64..=(cx + ro).ceil() as i64 {
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                if d <= r {
                    self.put(x, y, c);
                } else if d <= ro {
                    self.put(x, y, [20, 20, 20]);
                }
            }
        }
    }

    /// Anti-aliased-ish line (sampled densely, blended).
    pub fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: [u8; 3], alpha: f64) {
        let len = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
        let steps = (len * 1.5).ceil().max(1.0) as usize;
        let mut last = (i64::MIN, i64::MIN);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y) = (
                (x0 + t * (x1 - x0)).floor() as i64,
                (y0 + t * (y1 - y0)).floor() as i64,
            );
            if (x, y) != last {
                self.blend(x, y, c, alpha);
                last = (x, y);
            }
        }
    }

    /// Paste `other` with its top-left corner at `(x0, y0)`.
    pub fn paste(&mut self, other: &RgbImage, x0: usize, y0: usize) {
        for y in 0..other.height {
            for x in 0..other.width {
                self.put((x0 + x) as i64, (y0 + y) as i64, other.get(x, y));
            }
        }
    }

    /// Text in the built-in bitmap font, `scale` pixels per font pixel.
    pub fn text(&mut self, x: i64, y: i64, s: &str, scale: i64, c: [u8; 3]) {
        font::draw(self, x, y, s, scale, c);
    }
}

/// Write an image as PNG (8-bit RGB). Writes a temporary file and renames it into place.
pub fn save_png(img: &RgbImage, path: &Path) -> Result<(), RenderError> {
    let werr = |detail: String| RenderError::Write {
        path: path.to_path_buf(),
        detail,
    };
    let mut name = std::ffi::OsString::from(".");
    name.push(
        path.file_name()
            .ok_or_else(|| werr("no file name".into()))?,
    );
    name.push(".part");
    let tmp = path.with_file_name(name);
    let file = std::fs::File::create(&tmp).map_err(|e| werr(e.to_string()))?;
    let mut enc = png::Encoder::new(
        std::io::BufWriter::new(file),
        img.width as u32,
        img.height as u32,
    );
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(|e| werr(e.to_string()))?;
    let data: Vec<u8> = img.pixels.iter().flat_map(|p| p.iter().copied()).collect();
    w.write_image_data(&data).map_err(|e| werr(e.to_string()))?;
    w.finish().map_err(|e| werr(e.to_string()))?;
    std::fs::rename(&tmp, path).map_err(|e| werr(e.to_string()))
}

/// Background of mesh pictures.
pub const BACKGROUND: [u8; 3] = [250, 250, 252];
const SKIN: [u8; 3] = [205, 190, 175];

/// Shade `mesh` seen by `camera`: Lambert with a head light plus ambient, per-vertex colours
/// if given (else a neutral skin tone); faces seen from behind are drawn darker, so holes
/// and open boundaries of partial scans are visible.
pub fn shaded(
    mesh: &Mesh,
    colors: Option<&[[u8; 3]]>,
    camera: &Camera,
    width: usize,
    height: usize,
) -> RgbImage {
    let buf = rasterize(mesh, camera, width, height);
    let normals = mesh.vertex_normals();
    let mut img = RgbImage::new(width, height, BACKGROUND);
    let light = buf.projection.forward;
    for i in 0..width * height {
        if !buf.hit(i) {
            continue;
        }
        let f = mesh.faces[buf.triangle[i] as usize];
        let b = buf.bary[i];
        let mut n = [0.0; 3];
        let mut col = [0.0; 3];
        for k in 0..3 {
            let v = f[k] as usize;
            for d in 0..3 {
                n[d] += b[k] * normals[v][d];
            }
            let c = colors.map(|c| c[v]).unwrap_or(SKIN);
            for d in 0..3 {
                col[d] += b[k] * c[d] as f64;
            }
        }
        let facing = -dot(n, light) / crate::mesh::norm(n).max(1e-12);
        let shade = if facing >= 0.0 {
            0.25 + 0.75 * facing
        } else {
            0.15 + 0.25 * (-facing)
        };
        img.pixels[i] = [
            (col[0] * shade).min(255.0) as u8,
            (col[1] * shade).min(255.0) as u8,
            (col[2] * shade).min(255.0) as u8,
        ];
    }
    img
}

/// A stable, well-separated colour for a track id (golden-ratio hue steps).
pub fn track_color(id: u64) -> [u8; 3] {
    let h = (id as f64 * 0.618_033_988_749_895).fract();
    let s = 0.75 + 0.2 * ((id / 7) % 2) as f64;
    let v = 0.95 - 0.2 * ((id / 3) % 2) as f64;
    hsv(h, s, v)
}

fn hsv(h: f64, s: f64, v: f64) -> [u8; 3] {
    let i = (h * 6.0).floor();
    let f = h * 6.0 - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - f * s), v * (1.0 - (1.0 - f) * s));
    let (r, g, b) = match i as i64 % 6 {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    };
    [(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8]
}

/// Pixel position of a vertex if the camera sees it (not hidden behind other surface).
fn visible_pixel(buf: &DepthBuffer, p: [f64; 3]) -> Option<(f64, f64)> {
    let s = buf.projection.project(p);
    if s[2] <= 0.0 {
        return None;
    }
    let (x, y) = (s[0].floor(), s[1].floor());
    if x < 0.0 || y < 0.0 || x >= buf.width as f64 || y >= buf.height as f64 {
        return None;
    }
    // Hidden if the surface at that pixel is clearly in front (tolerance: a few pixels'
    // footprint, since the vertex itself sits on the surface).
    let mut best = f64::INFINITY;
    for dy in -1i64..=1 {
        for dx in -1i64..=1 {
            let (xx, yy) = (x as i64 + dx, y as i64 + dy);
            if xx >= 0 && yy >= 0 && (xx as usize) < buf.width && (yy as usize) < buf.height {
                best = best.min(buf.depth[yy as usize * buf.width + xx as usize]);
            }
        }
    }
    let tol = 4.0 * s[2] / buf.projection.focal;
    (s[2] <= best + tol).then_some((s[0], s[1]))
}

/// The camera for a frame picture: front view (along -Z) framing the mesh.
pub fn default_camera(mesh: &Mesh) -> Camera {
    Camera::framing(mesh, [0.0, 0.0, -1.0], 35.0)
}

/// A frame's mesh shaded with its features as dots coloured by track id. `features` are
/// `(vertex index into mesh.positions, track id)`; hidden vertices are not drawn.
pub fn frame_with_tracks(
    mesh: &Mesh,
    features: &[(usize, u64)],
    camera: &Camera,
    width: usize,
    height: usize,
) -> Result<RgbImage, RenderError> {
    let mut img = shaded(mesh, None, camera, width, height);
    let buf = rasterize(mesh, camera, width, height);
    let r = (width.min(height) as f64 / 160.0).max(2.5);
    for &(v, id) in features {
        let p = *mesh.positions.get(v).ok_or_else(|| {
            RenderError::Input(format!(
                "feature vertex {v} is beyond the mesh's {} vertices",
                mesh.vertex_count()
            ))
        })?;
        if let Some((x, y)) = visible_pixel(&buf, p) {
            img.dot(x, y, r, track_color(id));
        }
    }
    Ok(img)
}

/// Two frames side by side (`a` left, `b` right), each with its features, and a line for
/// every match `(vertex in a, vertex in b, track id)` in the track's colour.
pub fn pair_with_lines(
    mesh_a: &Mesh,
    mesh_b: &Mesh,
    matches: &[(usize, usize, u64)],
    width: usize,
    height: usize,
) -> Result<RgbImage, RenderError> {
    let cam_a = default_camera(mesh_a);
    let cam_b = default_camera(mesh_b);
    let fa: Vec<(usize, u64)> = matches.iter().map(|&(a, _, id)| (a, id)).collect();
    let fb: Vec<(usize, u64)> = matches.iter().map(|&(_, b, id)| (b, id)).collect();
    let ia = frame_with_tracks(mesh_a, &fa, &cam_a, width, height)?;
    let ib = frame_with_tracks(mesh_b, &fb, &cam_b, width, height)?;
    let mut img = RgbImage::new(2 * width, height, BACKGROUND);
    img.paste(&ia, 0, 0);
    img.paste(&ib, width, 0);
    let ba = rasterize(mesh_a, &cam_a, width, height);
    let bb = rasterize(mesh_b, &cam_b, width, height);
    for &(a, b, id) in matches {
        if let (Some((xa, ya)), Some((xb, yb))) = (
            visible_pixel(&ba, mesh_a.positions[a]),
            visible_pixel(&bb, mesh_b.positions[b]),
        ) {
            img.line(xa, ya, xb + width as f64, yb, track_color(id), 0.55);
        }
    }
    Ok(img)
}
