//! STL, binary and ASCII. STL stores a triangle soup (every triangle has its own three
//! corners), so corners with bit-identical coordinates are welded into one vertex
//! (`-0.0` and `0.0` count as the same). The welded vertices are numbered in order of
//! first appearance, and [`Mesh::source_index`](crate::mesh::Mesh::source_index) of a
//! welded vertex is the soup index `3 * triangle + corner` of its first occurrence.
//!
//! A file is binary when its size is exactly `84 + 50 * count`; otherwise it is ASCII if
//! it starts with `solid` and mentions `facet` early, and binary again if not (so a
//! truncated binary file whose header happens to start with `solid` still gets a
//! binary-format error).

use super::text::{parse_f64, show, strip_comment, tokens, Lines};
use super::{Ctx, MeshError, Place, RawMesh};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Whether the bytes are a binary STL of consistent size.
pub(crate) fn looks_binary(bytes: &[u8]) -> bool {
    bytes.len() >= 84 && {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        84 + 50 * n == bytes.len() as u64
    }
}

pub(crate) fn looks_ascii(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(1024)];
    let i = head
        .iter()
        .position(|c| !c.is_ascii_whitespace())
        .unwrap_or(head.len());
    head[i..].starts_with(b"solid") && head.windows(5).any(|w| w == b"facet")
}

pub(crate) fn parse(bytes: &[u8], ctx: &Ctx) -> Result<RawMesh, MeshError> {
    if looks_binary(bytes) || !looks_ascii(bytes) {
        parse_binary(bytes, ctx)
    } else {
        parse_ascii(bytes, ctx)
    }
}

/// A multiply-xorshift hasher: the welding keys are already well-mixed float bits, and
/// SipHash would cost more than the whole parse.
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    #[inline]
    fn write_u32(&mut self, v: u32) {
        self.write_u64(v as u64);
    }
    #[inline]
    fn write_u64(&mut self, v: u64) {
        let x = (self.0.rotate_left(5) ^ v).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = x ^ (x >> 29);
    }
}

/// Welds soup corners with identical coordinates.
struct Welder {
    map: HashMap<[u32; 3], u32, BuildHasherDefault<KeyHasher>>,
    raw: RawMesh,
    corners: usize,
}

impl Welder {
    fn new(triangles: usize) -> Self {
        let guess = triangles / 2 + 16;
        let mut map = HashMap::default();
        map.reserve(guess);
        Self {
            map,
            raw: RawMesh {
                positions: Vec::with_capacity(guess),
                faces: Vec::with_capacity(triangles),
                source_index: Some(Vec::with_capacity(guess)),
                ..RawMesh::default()
            },
            corners: 0,
        }
    }

    /// The welded vertex for a corner (checked finite by the caller).
    #[inline]
    fn vertex(&mut self, p: [f32; 3], ctx: &Ctx, place: Place) -> Result<u32, MeshError> {
        // +0.0 for -0.0 so that both weld.
        let key = p.map(|c| (c + 0.0).to_bits());
        let soup = self.corners;
        self.corners += 1;
        let next = self.raw.positions.len() as u32;
        let v = *self.map.entry(key).or_insert(next);
        if v == next {
            if self.raw.positions.len() >= ctx.opts.max_vertices {
                return Err(MeshError::TooLarge {
                    path: ctx.p(),
                    place,
                    what: "vertices",
                    count: next as u64 + 1,
                    limit: ctx.opts.max_vertices as u64,
                });
            }
            self.raw.positions.push(p.map(|c| c as f64));
            if let Some(s) = self.raw.source_index.as_mut() {
                s.push(soup as u32);
            }
        }
        Ok(v)
    }

    fn finish(mut self, triangles: usize) -> RawMesh {
        self.raw.file_vertices = self.corners;
        self.raw.file_faces = triangles;
        self.raw.welded_vertices = self.corners - self.raw.positions.len();
        self.raw
    }
}

fn parse_binary(bytes: &[u8], ctx: &Ctx) -> Result<RawMesh, MeshError> {
    if bytes.len() < 84 {
        return Err(ctx.truncated(
            Place::File,
            format!(
                "{} bytes is shorter than the 84-byte binary STL header",
                bytes.len()
            ),
        ));
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    let left = bytes.len() as u64 - 84;
    if n > ctx.opts.max_faces as u64 {
        return Err(MeshError::TooLarge {
            path: ctx.p(),
            place: Place::Byte(80),
            what: "triangles",
            count: n,
            limit: ctx.opts.max_faces as u64,
        });
    }
    if n * 50 > left {
        return Err(if n * 50 > 2 * left + 1000 {
            MeshError::AbsurdCount {
                path: ctx.p(),
                place: Place::Byte(80),
                element: "triangles".into(),
                count: n,
                why: format!("needing {} bytes, but only {left} follow", n * 50),
            }
        } else {
            ctx.truncated(
                Place::Byte(bytes.len() as u64),
                format!(
                    "the header promises {n} triangles, the file holds {}",
                    left / 50
                ),
            )
        });
    }
    if n * 50 < left {
        tracing::warn!(
            path = %ctx.path.display(),
            "binary STL has {} bytes after its {n} triangles; ignored",
            left - n * 50
        );
    }
    let n = n as usize;
    let mut w = Welder::new(n);
    for t in 0..n {
        let base = 84 + 50 * t;
        let rec = &bytes[base..base + 50];
        let mut tri = [0u32; 3];
        for (c, slot) in tri.iter_mut().enumerate() {
            let mut p = [0f32; 3];
            for (k, x) in p.iter_mut().enumerate() {
                let o = 12 + 12 * c + 4 * k;
                *x = f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]);
                if !x.is_finite() {
                    return Err(ctx.non_finite(
                        Place::Byte((base + o) as u64),
                        3 * t + c,
                        *x as f64,
                    ));
                }
            }
            *slot = w.vertex(p, ctx, Place::Byte(base as u64))?;
        }
        w.raw.faces.push(tri);
    }
    Ok(w.finish(n))
}

fn parse_ascii(bytes: &[u8], ctx: &Ctx) -> Result<RawMesh, MeshError> {
    let mut w = Welder::new((bytes.len() / 250).min(ctx.opts.max_faces));
    let mut poly: Vec<u32> = Vec::with_capacity(8);
    let mut in_loop = false;
    let mut facets = 0usize;
    let mut lines = Lines::new(bytes);
    for line in lines.by_ref() {
        let place = Place::Line(line.number);
        let mut t = tokens(strip_comment(line.bytes));
        match t.next() {
            Some(b"outer") => {
                in_loop = true;
                poly.clear();
            }
            Some(b"vertex") => {
                if !in_loop {
                    return Err(ctx.malformed(place, "'vertex' outside 'outer loop'"));
                }
                let mut p = [0f32; 3];
                for x in &mut p {
                    let tok = t
                        .next()
                        .ok_or_else(|| ctx.malformed(place, "vertex needs three coordinates"))?;
                    let v = parse_f64(tok).ok_or_else(|| {
                        ctx.malformed(place, format!("'{}' is not a number", show(tok)))
                    })?;
                    // ASCII STL is single precision by definition; rounding to f32 makes
                    // welding agree with what a binary export of the same model gives.
                    *x = v as f32;
                    if !x.is_finite() {
                        return Err(ctx.non_finite(place, w.corners, v));
                    }
                }
                let v = w.vertex(p, ctx, place)?;
                poly.push(v);
            }
            Some(b"endloop") => {
                in_loop = false;
                let mut raw = std::mem::take(&mut w.raw);
                let r = ctx.push_polygon(&mut raw, &poly, place);
                w.raw = raw;
                r?;
                facets += 1;
            }
            _ => {}
        }
    }
    if in_loop {
        return Err(ctx.truncated(
            Place::Line(lines.number()),
            "inside a facet ('outer loop' without 'endloop')",
        ));
    }
    Ok(w.finish(facets))
}
