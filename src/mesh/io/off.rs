//! Object File Format (ASCII): `OFF` and its variants `[ST][C][N][4][n]OFF`.
//!
//! Read line by line as most writers produce it: one vertex or face per line, `#`
//! comments anywhere, blank lines skipped. Per-vertex extras (colours, normals, texture
//! coordinates) and per-face colours after the indices are ignored. `4OFF` vertices are
//! homogeneous (x y z w, divided by w). The counts may sit on the keyword line
//! (`OFF 8 6 0`) or the next one; a few writers glue them on (`OFF8 6 0`), which is
//! accepted too. Binary OFF is not supported.

use super::text::{is_blank, parse_f64, parse_i64, show, strip_comment, tokens, Line, Lines};
use super::{Ctx, MeshError, Place, RawMesh};

/// Whether a token is an OFF keyword: `[ST][C][N][4][n]OFF`, possibly with digits glued on.
pub(crate) fn is_off_keyword(t: &[u8]) -> bool {
    split_keyword(t).is_some()
}

struct Flags {
    homogeneous: bool,
    ndim: bool,
}

/// Splits a keyword token into its flags and any digits glued after it.
fn split_keyword(t: &[u8]) -> Option<(Flags, &[u8])> {
    let pos = t.windows(3).position(|w| w == b"OFF")?;
    let (prefix, rest) = (&t[..pos], &t[pos + 3..]);
    if !rest.iter().all(|b| b.is_ascii_digit()) {
        return None;
    }
    // Prefix letters in order: ST? C? N? 4? n?
    let mut p = prefix;
    for pat in [&b"ST"[..], b"C", b"N", b"4", b"n"] {
        if p.starts_with(pat) {
            p = &p[pat.len()..];
        }
    }
    if !p.is_empty() {
        return None;
    }
    Some((
        Flags {
            homogeneous: prefix.contains(&b'4'),
            ndim: prefix.contains(&b'n'),
        },
        rest,
    ))
}

/// Next line with content after comments are stripped.
fn next_content<'a>(lines: &mut Lines<'a>) -> Option<Line<'a>> {
    for mut l in lines.by_ref() {
        l.bytes = strip_comment(l.bytes);
        if !is_blank(l.bytes) {
            return Some(l);
        }
    }
    None
}

pub(crate) fn parse(bytes: &[u8], ctx: &Ctx) -> Result<RawMesh, MeshError> {
    let mut lines = Lines::new(bytes);
    let first = next_content(&mut lines)
        .ok_or_else(|| ctx.truncated(Place::File, "no OFF header (only blanks or comments)"))?;
    let place = Place::Line(first.number);
    let mut t = tokens(first.bytes);
    let kw = t.next().unwrap_or(b"");
    let (flags, glued) = split_keyword(kw).ok_or_else(|| {
        ctx.malformed(
            place,
            format!("expected an OFF keyword, found '{}'", show(kw)),
        )
    })?;
    // Header numbers: [dimension if nOFF] vertices faces [edges].
    let mut nums: [i64; 4] = [0; 4];
    let mut have = 0usize;
    let want = if flags.ndim { 3 } else { 2 };
    let mut header_place = place;
    let mut take = |tok: &[u8], place: Place, have: &mut usize| -> Result<(), MeshError> {
        if *have < want {
            nums[*have] = parse_i64(tok).ok_or_else(|| {
                ctx.malformed(place, format!("'{}' is not a header count", show(tok)))
            })?;
            *have += 1;
        }
        Ok(())
    };
    if !glued.is_empty() {
        take(glued, place, &mut have)?;
    }
    for tok in t {
        if tok == b"BINARY" {
            return Err(MeshError::Unsupported {
                path: ctx.p(),
                what: "binary OFF".into(),
            });
        }
        take(tok, place, &mut have)?;
    }
    while have < want {
        let l = next_content(&mut lines)
            .ok_or_else(|| ctx.truncated(header_place, "the OFF header lacks its counts"))?;
        header_place = Place::Line(l.number);
        for tok in tokens(l.bytes) {
            take(tok, header_place, &mut have)?;
        }
    }
    let (nv, nf) = if flags.ndim {
        let dim = nums[0];
        if dim != 3 {
            return Err(MeshError::Unsupported {
                path: ctx.p(),
                what: format!("nOFF with dimension {dim} (only 3 is read)"),
            });
        }
        (nums[1], nums[2])
    } else {
        (nums[0], nums[1])
    };
    if nv < 0 || nf < 0 {
        return Err(ctx.malformed(
            header_place,
            format!("negative count ({nv} vertices, {nf} faces)"),
        ));
    }
    let left = (bytes.len() - lines.position().min(bytes.len())) as u64;
    // A vertex line takes at least "0 0 0\n", a face line at least "0\n".
    let nv = ctx.check_count(
        header_place,
        "vertices",
        nv as u64,
        ctx.opts.max_vertices,
        6,
        left,
    )?;
    let nf = ctx.check_count(
        header_place,
        "faces",
        nf as u64,
        ctx.opts.max_faces,
        2,
        left,
    )?;
    if (nv as u128) * 6 + (nf as u128) * 2 > left as u128 + 1 {
        return Err(MeshError::AbsurdCount {
            path: ctx.p(),
            place: header_place,
            element: "vertices and faces".into(),
            count: (nv + nf) as u64,
            why: format!("which cannot fit in the {left} bytes that follow"),
        });
    }

    let mut raw = RawMesh {
        positions: Vec::with_capacity(nv),
        faces: Vec::with_capacity(nf + nf / 4),
        file_vertices: nv,
        file_faces: nf,
        ..RawMesh::default()
    };
    let ncoord = if flags.homogeneous { 4 } else { 3 };
    for vi in 0..nv {
        let l = next_content(&mut lines).ok_or_else(|| {
            ctx.truncated(
                Place::Line(lines.number()),
                format!("the header promises {nv} vertices, found {vi}"),
            )
        })?;
        let place = Place::Line(l.number);
        let mut c = [0.0f64; 4];
        let mut t = tokens(l.bytes);
        for x in c.iter_mut().take(ncoord) {
            let tok = t.next().ok_or_else(|| {
                ctx.malformed(place, format!("vertex {vi} needs {ncoord} coordinates"))
            })?;
            *x = parse_f64(tok).ok_or_else(|| {
                ctx.malformed(
                    place,
                    format!("'{}' is not a number (vertex {vi})", show(tok)),
                )
            })?;
        }
        let mut p = [c[0], c[1], c[2]];
        if flags.homogeneous {
            p = [c[0] / c[3], c[1] / c[3], c[2] / c[3]];
        }
        if let Some(&bad) = p.iter().find(|x| !x.is_finite()) {
            return Err(ctx.non_finite(place, vi, bad));
        }
        raw.positions.push(p);
    }
    let mut poly: Vec<u32> = Vec::with_capacity(16);
    for fi in 0..nf {
        let l = next_content(&mut lines).ok_or_else(|| {
            ctx.truncated(
                Place::Line(lines.number()),
                format!("the header promises {nf} faces, found {fi}"),
            )
        })?;
        let place = Place::Line(l.number);
        let mut t = tokens(l.bytes);
        let k_tok = t.next().unwrap_or(b"");
        let k = parse_i64(k_tok).filter(|&k| k >= 0).ok_or_else(|| {
            ctx.malformed(
                place,
                format!("'{}' is not a corner count (face {fi})", show(k_tok)),
            )
        })?;
        poly.clear();
        for j in 0..k {
            let tok = t.next().ok_or_else(|| {
                ctx.malformed(
                    place,
                    format!("face {fi} declares {k} corners but lists {j}"),
                )
            })?;
            let i = parse_i64(tok).ok_or_else(|| {
                ctx.malformed(
                    place,
                    format!("'{}' is not a vertex index (face {fi})", show(tok)),
                )
            })?;
            if i < 0 || i as u64 >= nv as u64 {
                return Err(ctx.out_of_range(place, fi, i, nv));
            }
            poly.push(i as u32);
        }
        ctx.push_polygon(&mut raw, &poly, place)?;
    }
    Ok(raw)
}
