//! Ground truth per captured frame: for every vertex of the frame's file, the body surface
//! point it was captured from.
//!
//! File `frame_NNNN.truth` (binary, little-endian), written next to `frame_NNNN.ply`:
//!
//! ```text
//! magic        8 bytes  "HKTTRUTH"
//! version      u32      1
//! frame        u32      frame index
//! time_s       f64      motion time of the frame
//! template_v   u32      template vertex count (12272 for the shipped body)
//! template_t   u32      template triangle count (fan triangulation of notoes.obj)
//! n            u32      number of records = vertex count of the frame's PLY
//! n records, one per PLY vertex in file order:
//!   triangle   u32      template triangle index
//!   b1, b2     f32 f32  barycentric weights of corners 1 and 2 (corner 0: 1 - b1 - b2)
//!   nearest    u32      template vertex nearest to the point (one of the triangle's corners)
//! ```
//!
//! The surface point on a posed body is `b0 * p[t0] + b1 * p[t1] + b2 * p[t2]` with
//! `[t0, t1, t2] = template.faces[triangle]`; on the rest template it gives the point's
//! place on the body for geodesic scoring.

use std::io::Write;
use std::path::Path;

use super::SimError;
use crate::mesh::Mesh;

/// Where on the template body a captured vertex lies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// Template triangle index (fan triangulation of `notoes.obj`).
    pub triangle: u32,
    /// Barycentric coordinates on that triangle's corners (sum 1).
    pub bary: [f64; 3],
    /// Template vertex nearest to the point (one of the triangle's corners).
    pub nearest_vertex: u32,
}

impl SurfacePoint {
    /// The point on a mesh with the template's faces (e.g. a posed body, or the template).
    pub fn on(&self, body: &Mesh) -> [f64; 3] {
        let f = body.faces[self.triangle as usize];
        let mut p = [0.0; 3];
        for (&v, &b) in f.iter().zip(&self.bary) {
            let q = body.positions[v as usize];
            for d in 0..3 {
                p[d] += b * q[d];
            }
        }
        p
    }
}

/// A frame's ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTruth {
    /// Frame index.
    pub frame: u32,
    /// Motion time, seconds.
    pub time_s: f64,
    /// Template vertex count.
    pub template_vertices: u32,
    /// Template triangle count.
    pub template_triangles: u32,
    /// One point per vertex of the frame's file.
    pub points: Vec<SurfacePoint>,
}

const MAGIC: &[u8; 8] = b"HKTTRUTH";
const HEADER: usize = 8 + 4 + 4 + 8 + 4 + 4 + 4;

/// Write a truth file atomically (temporary `.NAME.part`, then rename).
pub fn save(path: &Path, truth: &FrameTruth) -> Result<(), SimError> {
    let mut buf = Vec::with_capacity(HEADER + 16 * truth.points.len());
    buf.extend_from_slice(MAGIC);
    buf.extend_from_slice(&1u32.to_le_bytes());
    buf.extend_from_slice(&truth.frame.to_le_bytes());
    buf.extend_from_slice(&truth.time_s.to_le_bytes());
    buf.extend_from_slice(&truth.template_vertices.to_le_bytes());
    buf.extend_from_slice(&truth.template_triangles.to_le_bytes());
    buf.extend_from_slice(&(truth.points.len() as u32).to_le_bytes());
    for p in &truth.points {
        buf.extend_from_slice(&p.triangle.to_le_bytes());
        buf.extend_from_slice(&(p.bary[1] as f32).to_le_bytes());
        buf.extend_from_slice(&(p.bary[2] as f32).to_le_bytes());
        buf.extend_from_slice(&p.nearest_vertex.to_le_bytes());
    }
    write_atomic(path, &buf)
}

/// Write bytes to `path` through a temporary file in the same folder.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    let io = |e: std::io::Error| SimError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let mut name = std::ffi::OsString::from(".");
    name.push(path.file_name().unwrap_or_default());
    name.push(".part");
    let tmp = path.with_file_name(name);
    {
        let mut f = std::fs::File::create(&tmp).map_err(io)?;
        f.write_all(bytes).map_err(io)?;
        f.sync_data().map_err(io)?;
    }
    std::fs::rename(&tmp, path).map_err(io)
}

/// Read a truth file back.
pub fn load(path: &Path) -> Result<FrameTruth, SimError> {
    let bytes = std::fs::read(path).map_err(|e| SimError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let bad = |detail: String| SimError::Truth {
        path: path.to_path_buf(),
        detail,
    };
    if bytes.len() < HEADER || &bytes[0..8] != MAGIC {
        return Err(bad("not a truth file (missing HKTTRUTH header)".into()));
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
    let f32_at = |o: usize| f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as f64;
    if u32_at(8) != 1 {
        return Err(bad(format!("unsupported version {}", u32_at(8))));
    }
    let frame = u32_at(12);
    let time_s = f64::from_le_bytes(bytes[16..24].try_into().unwrap());
    let template_vertices = u32_at(24);
    let template_triangles = u32_at(28);
    let n = u32_at(32) as usize;
    if bytes.len() != HEADER + 16 * n {
        return Err(bad(format!(
            "{} records announced but the file holds {} bytes",
            n,
            bytes.len()
        )));
    }
    let mut points = Vec::with_capacity(n);
    for i in 0..n {
        let o = HEADER + 16 * i;
        let triangle = u32_at(o);
        let (b1, b2) = (f32_at(o + 4), f32_at(o + 8));
        let nearest_vertex = u32_at(o + 12);
        if triangle >= template_triangles || nearest_vertex >= template_vertices {
            return Err(bad(format!(
                "record {i}: triangle {triangle} or vertex {nearest_vertex} out of range"
            )));
        }
        points.push(SurfacePoint {
            triangle,
            bary: [1.0 - b1 - b2, b1, b2],
            nearest_vertex,
        });
    }
    Ok(FrameTruth {
        frame,
        time_s,
        template_vertices,
        template_triangles,
        points,
    })
}
