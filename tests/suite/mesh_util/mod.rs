//! Helpers for the mesh tests: the shipped test meshes and writers that produce every
//! format variant from one mesh, so that each variant is checked against the same data.
#![allow(dead_code)]

use std::fmt::Write as _;
use std::path::PathBuf;

pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

pub fn read(name: &str) -> Vec<u8> {
    std::fs::read(data(name)).unwrap()
}

/// A plain mesh as raw arrays.
#[derive(Clone, Debug)]
pub struct Soup {
    pub pos: Vec<[f64; 3]>,
    pub faces: Vec<Vec<u32>>,
}

/// hand.off parsed by a deliberately naive reader, independent of the library.
pub fn hand() -> Soup {
    let text = String::from_utf8(read("hand.off")).unwrap();
    let mut it = text.split_whitespace();
    assert_eq!(it.next(), Some("OFF"));
    let nv: usize = it.next().unwrap().parse().unwrap();
    let nf: usize = it.next().unwrap().parse().unwrap();
    let _ne = it.next();
    let mut pos = Vec::new();
    for _ in 0..nv {
        let p: Vec<f64> = (0..3)
            .map(|_| it.next().unwrap().parse().unwrap())
            .collect();
        pos.push([p[0], p[1], p[2]]);
    }
    let mut faces = Vec::new();
    for _ in 0..nf {
        let k: usize = it.next().unwrap().parse().unwrap();
        faces.push(
            (0..k)
                .map(|_| it.next().unwrap().parse().unwrap())
                .collect(),
        );
    }
    Soup { pos, faces }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlyEnc {
    Ascii,
    Le,
    Be,
}

/// PLY writer with a choice of encoding, coordinate type (`float`/`double`), list count
/// type (`uchar`/`int`/`uint`) and index type, plus distracting extra elements and
/// properties (a camera element before the vertices, normals and colours, a trailing
/// edge element).
pub fn ply(s: &Soup, enc: PlyEnc, coord: &str, count: &str, index: &str) -> Vec<u8> {
    let mut h = String::new();
    let fmt = match enc {
        PlyEnc::Ascii => "ascii",
        PlyEnc::Le => "binary_little_endian",
        PlyEnc::Be => "binary_big_endian",
    };
    writeln!(
        h,
        "ply\nformat {fmt} 1.0\ncomment made by the hkt-track tests"
    )
    .unwrap();
    writeln!(h, "obj_info nothing").unwrap();
    writeln!(h, "element camera 1\nproperty float view_px\nproperty float view_py\nproperty list uchar float extras").unwrap();
    writeln!(h, "element vertex {}", s.pos.len()).unwrap();
    writeln!(
        h,
        "property {coord} x\nproperty {coord} y\nproperty {coord} z"
    )
    .unwrap();
    writeln!(
        h,
        "property float nx\nproperty uchar red\nproperty short confidence"
    )
    .unwrap();
    writeln!(h, "element face {}", s.faces.len()).unwrap();
    writeln!(h, "property uchar flags\nproperty list {count} {index} vertex_indices\nproperty list uchar float texcoord").unwrap();
    writeln!(
        h,
        "element edge 2\nproperty int vertex1\nproperty int vertex2"
    )
    .unwrap();
    writeln!(h, "end_header").unwrap();
    let mut out = h.into_bytes();
    let big = enc == PlyEnc::Be;
    let put = |out: &mut Vec<u8>, ty: &str, v: f64| {
        if enc == PlyEnc::Ascii {
            let s = match ty {
                "float" | "float32" => format!("{:?} ", v as f32),
                "double" | "float64" => format!("{v:?} "),
                _ => format!("{} ", v as i64),
            };
            out.extend_from_slice(s.as_bytes());
            return;
        }
        let mut b: Vec<u8> = match ty {
            "float" | "float32" => (v as f32).to_le_bytes().to_vec(),
            "double" | "float64" => v.to_le_bytes().to_vec(),
            "uchar" | "uint8" => vec![v as u8],
            "char" | "int8" => vec![v as i8 as u8],
            "short" | "int16" => (v as i16).to_le_bytes().to_vec(),
            "ushort" | "uint16" => (v as u16).to_le_bytes().to_vec(),
            "int" | "int32" => (v as i32).to_le_bytes().to_vec(),
            "uint" | "uint32" => (v as u32).to_le_bytes().to_vec(),
            _ => panic!("type {ty}"),
        };
        if big {
            b.reverse();
        }
        out.extend_from_slice(&b);
    };
    let nl = |out: &mut Vec<u8>| {
        if enc == PlyEnc::Ascii {
            out.push(b'\n');
        }
    };
    // camera
    put(&mut out, "float", 1.5);
    put(&mut out, "float", -2.0);
    put(&mut out, "uchar", 2.0);
    put(&mut out, "float", 7.0);
    put(&mut out, "float", 8.0);
    nl(&mut out);
    for p in &s.pos {
        for &c in p {
            put(&mut out, coord, c);
        }
        put(&mut out, "float", 0.25);
        put(&mut out, "uchar", 200.0);
        put(&mut out, "short", -3.0);
        nl(&mut out);
    }
    for f in &s.faces {
        put(&mut out, "uchar", 1.0);
        put(&mut out, count, f.len() as f64);
        for &i in f {
            put(&mut out, index, i as f64);
        }
        put(&mut out, "uchar", 1.0);
        put(&mut out, "float", 0.5);
        nl(&mut out);
    }
    for _ in 0..2 {
        put(&mut out, "int", 0.0);
        put(&mut out, "int", 1.0);
        nl(&mut out);
    }
    out
}

/// Triangles of a soup (fanned), as a binary STL with a header that starts with "solid"
/// (a known trap for format detection).
pub fn stl_binary(s: &Soup) -> Vec<u8> {
    let tris = fan(s);
    let mut out = vec![0u8; 80];
    out[..16].copy_from_slice(b"solid but binary");
    out.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in &tris {
        out.extend_from_slice(&[0u8; 12]);
        for &v in t {
            for c in s.pos[v as usize] {
                out.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0u8; 2]);
    }
    out
}

pub fn stl_ascii(s: &Soup) -> Vec<u8> {
    let mut o = String::from("solid test\n");
    for t in fan(s) {
        o.push_str("  facet normal 0 0 0\n    outer loop\n");
        for v in t {
            let p = s.pos[v as usize];
            writeln!(
                o,
                "      vertex {:e} {:e} {:e}",
                p[0] as f32, p[1] as f32, p[2] as f32
            )
            .unwrap();
        }
        o.push_str("    endloop\n  endfacet\n");
    }
    o.push_str("endsolid test\n");
    o.into_bytes()
}

pub fn fan(s: &Soup) -> Vec<[u32; 3]> {
    let mut t = Vec::new();
    for f in &s.faces {
        for k in 1..f.len().saturating_sub(1) {
            t.push([f[0], f[k], f[k + 1]]);
        }
    }
    t
}
