//! Wavefront OBJ: `v` and `f` statements; everything else (`vt`, `vn`, `g`, `o`, `s`,
//! `usemtl`, `mtllib`, `l`, `p`, …) is skipped.
//!
//! Face corners may be written `v`, `v/vt`, `v//vn` or `v/vt/vn`; only the vertex index
//! is used. Negative indices count back from the latest vertex (`-1` = the last one
//! defined so far). Positive indices may point at vertices defined later in the file;
//! they are checked once the whole file is read. Polygons are fanned from their first
//! corner. Line continuation with a trailing backslash is not supported.

use super::text::{parse_f64, parse_i64, show, strip_comment, tokens, Lines};
use super::{check_colors, write_atomic, Ctx, MeshError, Place, RawMesh};
use crate::mesh::Mesh;
use std::io::Write;
use std::path::Path;

pub(crate) fn parse(bytes: &[u8], ctx: &Ctx) -> Result<RawMesh, MeshError> {
    let mut raw = RawMesh::default();
    let mut poly: Vec<u32> = Vec::with_capacity(16);
    // Largest positive index seen, to check forward references at the end.
    let mut max_index: u32 = 0;
    let mut polygons = 0usize;
    for line in Lines::new(bytes) {
        let body = strip_comment(line.bytes);
        let mut t = tokens(body);
        match t.next() {
            Some(b"v") => {
                let place = Place::Line(line.number);
                let vi = raw.positions.len();
                let mut p = [0.0; 3];
                for c in &mut p {
                    let tok = t
                        .next()
                        .ok_or_else(|| ctx.malformed(place, "vertex needs three coordinates"))?;
                    *c = parse_f64(tok).ok_or_else(|| {
                        ctx.malformed(place, format!("'{}' is not a number", show(tok)))
                    })?;
                    if !c.is_finite() {
                        return Err(ctx.non_finite(place, vi, *c));
                    }
                }
                if vi >= ctx.opts.max_vertices {
                    return Err(MeshError::TooLarge {
                        path: ctx.p(),
                        place,
                        what: "vertices",
                        count: vi as u64 + 1,
                        limit: ctx.opts.max_vertices as u64,
                    });
                }
                raw.positions.push(p);
            }
            Some(b"f") | Some(b"fo") => {
                let place = Place::Line(line.number);
                let nv = raw.positions.len() as i64;
                poly.clear();
                for tok in t {
                    let head = match tok.iter().position(|&b| b == b'/') {
                        Some(i) => &tok[..i],
                        None => tok,
                    };
                    let i = parse_i64(head).ok_or_else(|| {
                        ctx.malformed(place, format!("'{}' is not a vertex index", show(tok)))
                    })?;
                    let idx = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        nv + i
                    } else {
                        return Err(ctx.malformed(place, "vertex index 0 (OBJ counts from 1)"));
                    };
                    // Negative indices must land on an existing vertex; positive ones may
                    // point forward but never past the vertex limit.
                    if idx < 0 || (i < 0 && idx >= nv) || idx >= ctx.opts.max_vertices as i64 {
                        return Err(ctx.out_of_range(place, polygons, idx, nv as usize));
                    }
                    let idx = idx as u32;
                    max_index = max_index.max(idx);
                    poly.push(idx);
                }
                ctx.push_polygon(&mut raw, &poly, place)?;
                polygons += 1;
            }
            _ => {}
        }
    }
    raw.file_vertices = raw.positions.len();
    raw.file_faces = polygons;
    if !raw.faces.is_empty() && max_index as usize >= raw.positions.len() {
        return Err(find_bad_reference(bytes, raw.positions.len(), ctx));
    }
    Ok(raw)
}

/// The error for the first face naming a vertex past the end of the file (slow path,
/// only run when such a face exists).
fn find_bad_reference(bytes: &[u8], nv: usize, ctx: &Ctx) -> MeshError {
    let mut face = 0;
    for line in Lines::new(bytes) {
        let mut t = tokens(strip_comment(line.bytes));
        if matches!(t.next(), Some(b"f") | Some(b"fo")) {
            for tok in t {
                let head = tok.split(|&b| b == b'/').next().unwrap_or(tok);
                if let Some(i) = parse_i64(head) {
                    if i > 0 && (i - 1) as usize >= nv {
                        return ctx.out_of_range(Place::Line(line.number), face, i - 1, nv);
                    }
                }
            }
            face += 1;
        }
    }
    ctx.out_of_range(Place::File, face, nv as i64, nv)
}

/// Writes a mesh as OBJ (1-based indices, coordinates in shortest round-trip form),
/// with optional per-vertex colours as the common `v x y z r g b` extension (0..1).
/// Writes a temporary file and renames it into place.
pub fn save_obj(path: &Path, mesh: &Mesh, colors: Option<&[[u8; 3]]>) -> Result<(), MeshError> {
    check_colors(path, mesh, colors)?;
    write_atomic(path, |w: &mut dyn Write| {
        writeln!(
            w,
            "# hkt-track: {} vertices, {} faces",
            mesh.vertex_count(),
            mesh.face_count()
        )?;
        for (i, p) in mesh.positions.iter().enumerate() {
            match colors {
                Some(c) => {
                    let [r, g, b] = c[i];
                    writeln!(
                        w,
                        "v {:?} {:?} {:?} {:?} {:?} {:?}",
                        p[0],
                        p[1],
                        p[2],
                        r as f64 / 255.0,
                        g as f64 / 255.0,
                        b as f64 / 255.0
                    )?
                }
                None => writeln!(w, "v {:?} {:?} {:?}", p[0], p[1], p[2])?,
            }
        }
        for f in &mesh.faces {
            writeln!(w, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
        }
        Ok(())
    })
}
