//! Stanford PLY: ASCII, binary little endian and binary big endian.
//!
//! A hand-written parser rather than a generic PLY crate so that every header count is
//! checked against the limits and the bytes actually present before anything is
//! allocated, and every failure names the line (header, ASCII body) or byte offset
//! (binary body). Reads `x y z` of element `vertex` (any scalar type), the index list of
//! element `face` (`vertex_indices` or `vertex_index`, else its first list property;
//! any integer count and index types) and element `tristrips` if present. Every other
//! element (cameras, edges, materials, …) and property (normals, colours, confidence, …)
//! is skipped.

use super::text::{parse_f64, parse_i64, show, tokens, Lines};
use super::{check_colors, write_atomic, Ctx, MeshError, Place, RawMesh};
use crate::mesh::Mesh;
use std::io::Write;
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_name(t: &[u8]) -> Option<Scalar> {
        Some(match t {
            b"char" | b"int8" => Scalar::I8,
            b"uchar" | b"uint8" => Scalar::U8,
            b"short" | b"int16" => Scalar::I16,
            b"ushort" | b"uint16" => Scalar::U16,
            b"int" | b"int32" => Scalar::I32,
            b"uint" | b"uint32" => Scalar::U32,
            b"float" | b"float32" => Scalar::F32,
            b"double" | b"float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_int(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Skip,
    X,
    Y,
    Z,
    Indices,
}

#[derive(Debug)]
struct Prop {
    /// `Some(count type)` for a list property.
    list: Option<Scalar>,
    ty: Scalar,
    name: Vec<u8>,
    role: Role,
}

#[derive(Debug)]
struct Element {
    name: Vec<u8>,
    count: u64,
    props: Vec<Prop>,
    line: usize,
}

impl Element {
    /// Fewest bytes one element can take in the body.
    fn min_bytes(&self, enc: Encoding) -> u64 {
        match enc {
            // Every value is at least one character plus a separator.
            Encoding::Ascii => 2 * self.props.len() as u64,
            Encoding::Le | Encoding::Be => self
                .props
                .iter()
                .map(|p| p.list.unwrap_or(p.ty).size() as u64)
                .sum(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Le,
    Be,
}

struct Header {
    enc: Encoding,
    elements: Vec<Element>,
    body: usize,
    body_line: usize,
}

fn parse_header(bytes: &[u8], ctx: &Ctx) -> Result<Header, MeshError> {
    let mut lines = Lines::new(bytes);
    let first = lines
        .next()
        .ok_or_else(|| ctx.truncated(Place::Line(1), "no PLY header"))?;
    if tokens(first.bytes).next() != Some(b"ply") {
        return Err(ctx.malformed(Place::Line(1), "the file does not start with 'ply'"));
    }
    let mut enc = None;
    let mut elements: Vec<Element> = Vec::new();
    for line in lines.by_ref() {
        let place = Place::Line(line.number);
        let mut t = tokens(line.bytes);
        let Some(kw) = t.next() else { continue };
        match kw {
            b"comment" | b"obj_info" => {}
            b"format" => {
                enc = Some(match t.next() {
                    Some(b"ascii") => Encoding::Ascii,
                    Some(b"binary_little_endian") => Encoding::Le,
                    Some(b"binary_big_endian") => Encoding::Be,
                    other => {
                        return Err(ctx.malformed(
                            place,
                            format!("unknown PLY format '{}'", show(other.unwrap_or(b""))),
                        ))
                    }
                });
            }
            b"element" => {
                let name = t
                    .next()
                    .ok_or_else(|| ctx.malformed(place, "element without a name"))?;
                let ctok = t.next().unwrap_or(b"");
                let count = parse_i64(ctok).filter(|&c| c >= 0).ok_or_else(|| {
                    ctx.malformed(place, format!("'{}' is not an element count", show(ctok)))
                })?;
                elements.push(Element {
                    name: name.to_vec(),
                    count: count as u64,
                    props: Vec::new(),
                    line: line.number,
                });
            }
            b"property" => {
                let el = elements
                    .last_mut()
                    .ok_or_else(|| ctx.malformed(place, "property before any element"))?;
                let bad_type =
                    |t: &[u8]| ctx.malformed(place, format!("unknown property type '{}'", show(t)));
                let first = t.next().unwrap_or(b"");
                let (list, ty) = if first == b"list" {
                    let c = t.next().unwrap_or(b"");
                    let c_ty = Scalar::from_name(c).ok_or_else(|| bad_type(c))?;
                    let i = t.next().unwrap_or(b"");
                    let i_ty = Scalar::from_name(i).ok_or_else(|| bad_type(i))?;
                    if !c_ty.is_int() {
                        return Err(ctx.malformed(place, "list count type must be an integer"));
                    }
                    (Some(c_ty), i_ty)
                } else {
                    (
                        None,
                        Scalar::from_name(first).ok_or_else(|| bad_type(first))?,
                    )
                };
                let name = t
                    .next()
                    .ok_or_else(|| ctx.malformed(place, "property without a name"))?;
                el.props.push(Prop {
                    list,
                    ty,
                    name: name.to_vec(),
                    role: Role::Skip,
                });
            }
            b"end_header" => {
                let enc = enc.ok_or_else(|| ctx.malformed(place, "no 'format' line"))?;
                return Ok(Header {
                    enc,
                    elements,
                    body: lines.position(),
                    body_line: line.number + 1,
                });
            }
            other => {
                return Err(
                    ctx.malformed(place, format!("unknown header keyword '{}'", show(other)))
                )
            }
        }
    }
    Err(ctx.truncated(
        Place::Line(lines.number()),
        "the header has no 'end_header'",
    ))
}

/// Source of scalar values for the body, ASCII or binary.
trait Body {
    fn place(&self) -> Place;
    fn float(&mut self, ty: Scalar, ctx: &Ctx) -> Result<f64, MeshError>;
    fn int(&mut self, ty: Scalar, ctx: &Ctx) -> Result<i64, MeshError>;
    /// Skips one value (or `n` values of a list).
    fn skip(&mut self, ty: Scalar, n: u64, ctx: &Ctx) -> Result<(), MeshError>;
    /// Checks that `n` list items of type `ty` can still be present.
    fn fits(&self, ty: Scalar, n: u64) -> bool;
}

struct Binary<'a> {
    data: &'a [u8],
    pos: usize,
    big: bool,
}

impl Binary<'_> {
    #[inline]
    fn take<const N: usize>(&mut self, ctx: &Ctx) -> Result<[u8; N], MeshError> {
        match self.data.get(self.pos..self.pos + N) {
            Some(s) => {
                self.pos += N;
                let mut a = [0u8; N];
                a.copy_from_slice(s);
                if self.big {
                    a.reverse();
                }
                Ok(a)
            }
            None => Err(ctx.truncated(
                Place::Byte(self.pos as u64),
                format!("a {N}-byte value is cut off"),
            )),
        }
    }
}

impl Body for Binary<'_> {
    fn place(&self) -> Place {
        Place::Byte(self.pos as u64)
    }

    #[inline]
    fn float(&mut self, ty: Scalar, ctx: &Ctx) -> Result<f64, MeshError> {
        Ok(match ty {
            Scalar::F32 => f32::from_le_bytes(self.take(ctx)?) as f64,
            Scalar::F64 => f64::from_le_bytes(self.take(ctx)?),
            _ => self.int(ty, ctx)? as f64,
        })
    }

    #[inline]
    fn int(&mut self, ty: Scalar, ctx: &Ctx) -> Result<i64, MeshError> {
        Ok(match ty {
            Scalar::I8 => i8::from_le_bytes(self.take(ctx)?) as i64,
            Scalar::U8 => u8::from_le_bytes(self.take(ctx)?) as i64,
            Scalar::I16 => i16::from_le_bytes(self.take(ctx)?) as i64,
            Scalar::U16 => u16::from_le_bytes(self.take(ctx)?) as i64,
            Scalar::I32 => i32::from_le_bytes(self.take(ctx)?) as i64,
            Scalar::U32 => u32::from_le_bytes(self.take(ctx)?) as i64,
            Scalar::F32 | Scalar::F64 => {
                let at = self.place();
                let v = self.float(ty, ctx)?;
                return Err(ctx.malformed(at, format!("float {v} where an integer is needed")));
            }
        })
    }

    fn skip(&mut self, ty: Scalar, n: u64, ctx: &Ctx) -> Result<(), MeshError> {
        if !self.fits(ty, n) {
            return Err(ctx.truncated(
                self.place(),
                format!("{n} values of {} bytes do not fit", ty.size()),
            ));
        }
        self.pos += n as usize * ty.size();
        Ok(())
    }

    fn fits(&self, ty: Scalar, n: u64) -> bool {
        (n as u128) * (ty.size() as u128)
            <= (self.data.len() - self.pos.min(self.data.len())) as u128
    }
}

struct Ascii<'a> {
    data: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Ascii<'a> {
    #[inline]
    fn token(&mut self, ctx: &Ctx) -> Result<&'a [u8], MeshError> {
        let d = self.data;
        while self.pos < d.len() && d[self.pos].is_ascii_whitespace() {
            if d[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < d.len() && !d[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return Err(ctx.truncated(
                Place::Line(self.line),
                "the body ends before the header's counts are met",
            ));
        }
        Ok(&d[start..self.pos])
    }
}

impl Body for Ascii<'_> {
    fn place(&self) -> Place {
        Place::Line(self.line)
    }

    #[inline]
    fn float(&mut self, _ty: Scalar, ctx: &Ctx) -> Result<f64, MeshError> {
        let t = self.token(ctx)?;
        parse_f64(t)
            .ok_or_else(|| ctx.malformed(self.place(), format!("'{}' is not a number", show(t))))
    }

    #[inline]
    fn int(&mut self, _ty: Scalar, ctx: &Ctx) -> Result<i64, MeshError> {
        let t = self.token(ctx)?;
        parse_i64(t)
            .ok_or_else(|| ctx.malformed(self.place(), format!("'{}' is not an integer", show(t))))
    }

    fn skip(&mut self, _ty: Scalar, n: u64, ctx: &Ctx) -> Result<(), MeshError> {
        if !self.fits(_ty, n) {
            return Err(ctx.truncated(self.place(), format!("a list of {n} values cannot fit")));
        }
        for _ in 0..n {
            self.token(ctx)?;
        }
        Ok(())
    }

    fn fits(&self, _ty: Scalar, n: u64) -> bool {
        (n as u128) * 2 <= (self.data.len() - self.pos.min(self.data.len())) as u128 + 1
    }
}

pub(crate) fn parse(bytes: &[u8], ctx: &Ctx) -> Result<RawMesh, MeshError> {
    let mut h = parse_header(bytes, ctx)?;
    let body_len = (bytes.len() - h.body) as u64;
    let vi = h
        .elements
        .iter()
        .position(|e| e.name == b"vertex")
        .ok_or_else(|| MeshError::Empty {
            path: ctx.p(),
            what: "the PLY header declares no 'vertex' element".into(),
        })?;
    // Assign roles.
    for axis in [(b"x", Role::X), (b"y", Role::Y), (b"z", Role::Z)] {
        let el = &mut h.elements[vi];
        let line = el.line;
        let p = el
            .props
            .iter_mut()
            .find(|p| p.name == axis.0)
            .ok_or_else(|| {
                ctx.malformed(
                    Place::Line(line),
                    format!("vertex element has no '{}' property", axis.0[0] as char),
                )
            })?;
        if p.list.is_some() {
            return Err(ctx.malformed(Place::Line(line), "vertex coordinate declared as a list"));
        }
        p.role = axis.1;
    }
    for el in &mut h.elements {
        if el.name == b"face" || el.name == b"tristrips" {
            let pick = el
                .props
                .iter()
                .position(|p| {
                    p.list.is_some() && (p.name == b"vertex_indices" || p.name == b"vertex_index")
                })
                .or_else(|| el.props.iter().position(|p| p.list.is_some()));
            if let Some(i) = pick {
                if !el.props[i].ty.is_int() {
                    return Err(
                        ctx.malformed(Place::Line(el.line), "face indices declared as floats")
                    );
                }
                el.props[i].role = Role::Indices;
            }
        }
    }
    // All counts against limits and the bytes present, before allocating.
    let mut need: u128 = 0;
    for el in &h.elements {
        let place = Place::Line(el.line);
        let name = String::from_utf8_lossy(&el.name).into_owned();
        let min = el.min_bytes(h.enc);
        let limit = match el.name.as_slice() {
            b"vertex" => ctx.opts.max_vertices,
            b"face" | b"tristrips" => ctx.opts.max_faces,
            _ => usize::MAX,
        };
        let label = if el.name == b"vertex" {
            "vertices"
        } else {
            name.as_str()
        };
        ctx.check_count(place, label, el.count, limit, min, body_len)?;
        need += el.count as u128 * min as u128;
    }
    if need > body_len as u128 + 1 {
        return Err(MeshError::AbsurdCount {
            path: ctx.p(),
            place: Place::Line(h.body_line - 1),
            element: "elements in all".into(),
            count: h.elements.iter().map(|e| e.count).sum(),
            why: format!("needing at least {need} bytes, but only {body_len} bytes follow"),
        });
    }
    let nv = h.elements[vi].count as usize;
    let mut raw = RawMesh {
        positions: Vec::with_capacity(nv),
        file_vertices: nv,
        ..RawMesh::default()
    };
    match h.enc {
        Encoding::Ascii => {
            let mut b = Ascii {
                data: bytes,
                pos: h.body,
                line: h.body_line,
            };
            read_body(&h.elements, &mut b, &mut raw, ctx)?;
        }
        enc => {
            let mut b = Binary {
                data: bytes,
                pos: h.body,
                big: enc == Encoding::Be,
            };
            read_body(&h.elements, &mut b, &mut raw, ctx)?;
            if b.pos < bytes.len() {
                tracing::warn!(path = %ctx.path.display(), "PLY has {} bytes after its last element; ignored", bytes.len() - b.pos);
            }
        }
    }
    Ok(raw)
}

fn read_body<B: Body>(
    elements: &[Element],
    b: &mut B,
    raw: &mut RawMesh,
    ctx: &Ctx,
) -> Result<(), MeshError> {
    let mut poly: Vec<u32> = Vec::with_capacity(16);
    let nv = elements
        .iter()
        .find(|e| e.name == b"vertex")
        .map_or(0, |e| e.count as usize);
    for el in elements {
        if el.props.is_empty() {
            continue; // nothing to read, however large the count
        }
        let is_vertex = el.name == b"vertex";
        let is_strip = el.name == b"tristrips";
        if el.name == b"face" {
            raw.file_faces += el.count as usize;
            raw.faces.reserve(el.count as usize);
        }
        for index in 0..el.count as usize {
            let mut p = [0.0f64; 3];
            let start = b.place();
            for prop in &el.props {
                match (prop.list, prop.role) {
                    (None, Role::X | Role::Y | Role::Z) => {
                        let k = prop.role as usize - Role::X as usize;
                        p[k] = b.float(prop.ty, ctx)?;
                    }
                    (None, _) => b.skip(prop.ty, 1, ctx)?,
                    (Some(cty), role) => {
                        let at = b.place();
                        let n = b.int(cty, ctx)?;
                        if n < 0 {
                            return Err(ctx.malformed(at, format!("negative list length {n}")));
                        }
                        let n = n as u64;
                        if !b.fits(prop.ty, n) {
                            return Err(ctx.truncated(
                                at,
                                format!(
                                    "a list of {n} values does not fit in the rest of the file"
                                ),
                            ));
                        }
                        if role != Role::Indices {
                            b.skip(prop.ty, n, ctx)?;
                            continue;
                        }
                        poly.clear();
                        for _ in 0..n {
                            let at = b.place();
                            let i = b.int(prop.ty, ctx)?;
                            if is_strip && i == -1 {
                                poly.push(u32::MAX);
                                continue;
                            }
                            if i < 0 || i as u64 >= nv as u64 {
                                return Err(ctx.out_of_range(at, index, i, nv));
                            }
                            poly.push(i as u32);
                        }
                        if is_strip {
                            push_strips(raw, &poly, ctx, at)?;
                        } else {
                            ctx.push_polygon(raw, &poly, at)?;
                        }
                    }
                }
            }
            if is_vertex {
                if let Some(&bad) = p.iter().find(|x| !x.is_finite()) {
                    return Err(ctx.non_finite(start, index, bad));
                }
                raw.positions.push(p);
            }
        }
    }
    Ok(())
}

/// Triangles of triangle strips (`u32::MAX` restarts a strip), orientation alternating.
fn push_strips(raw: &mut RawMesh, strip: &[u32], ctx: &Ctx, at: Place) -> Result<(), MeshError> {
    for run in strip.split(|&i| i == u32::MAX) {
        for (k, w) in run.windows(3).enumerate() {
            let tri = if k % 2 == 0 {
                [w[0], w[1], w[2]]
            } else {
                [w[1], w[0], w[2]]
            };
            ctx.push_polygon(raw, &tri, at)?;
        }
        raw.file_faces += run.len().saturating_sub(2);
    }
    Ok(())
}

/// Writes a mesh as binary little-endian PLY (double coordinates, so a round trip is
/// exact; optional `red green blue` per vertex; `int` indices). Writes a temporary
/// file and renames it into place.
pub fn save_ply(path: &Path, mesh: &Mesh, colors: Option<&[[u8; 3]]>) -> Result<(), MeshError> {
    check_colors(path, mesh, colors)?;
    write_atomic(path, |w: &mut dyn Write| {
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment written by hkt-track\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\n",
            mesh.vertex_count()
        )?;
        if colors.is_some() {
            w.write_all(b"property uchar red\nproperty uchar green\nproperty uchar blue\n")?;
        }
        write!(
            w,
            "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
            mesh.face_count()
        )?;
        let mut buf = [0u8; 27];
        for (i, p) in mesh.positions.iter().enumerate() {
            for k in 0..3 {
                buf[8 * k..8 * k + 8].copy_from_slice(&p[k].to_le_bytes());
            }
            let n = match colors {
                Some(c) => {
                    buf[24..27].copy_from_slice(&c[i]);
                    27
                }
                None => 24,
            };
            w.write_all(&buf[..n])?;
        }
        let mut fb = [0u8; 13];
        fb[0] = 3;
        for f in &mesh.faces {
            for k in 0..3 {
                fb[1 + 4 * k..5 + 4 * k].copy_from_slice(&(f[k] as i32).to_le_bytes());
            }
            w.write_all(&fb)?;
        }
        Ok(())
    })
}
