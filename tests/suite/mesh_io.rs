//! Loading every supported format and variant, and the typed errors for bad input.

use crate::mesh_util::*;
use hkt_track::mesh::io::{load, load_bytes, load_with, Format, LoadOptions, MeshError, Place};
use std::path::Path;

fn opts() -> LoadOptions {
    LoadOptions::default()
}

fn ok(bytes: &[u8], name: &str) -> hkt_track::mesh::io::LoadedMesh {
    load_bytes(bytes, Path::new(name), &opts()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn err(bytes: &[u8], name: &str) -> MeshError {
    match load_bytes(bytes, Path::new(name), &opts()) {
        Ok(m) => panic!(
            "{name}: loaded {} vertices, expected an error",
            m.mesh.vertex_count()
        ),
        Err(e) => {
            assert_eq!(e.path(), Path::new(name), "error must name the file: {e}");
            assert!(e.to_string().starts_with(name), "{e}");
            e
        }
    }
}

#[test]
fn hand_off_loads_closed_and_genus_zero() {
    let m = load(&data("hand.off")).unwrap();
    let want = hand();
    assert_eq!(m.format, Format::Off);
    assert_eq!((m.file_vertices, m.file_faces), (1197, 2390));
    assert_eq!(m.mesh.positions, want.pos, "coordinates parse exactly");
    assert_eq!(m.mesh.faces, fan(&want));
    assert_eq!(m.report.boundary_edges, 0);
    assert_eq!(m.report.components, 1);
    assert!(m.report.is_closed_manifold(), "{:?}", m.report);
    let e = hkt_track::mesh::topology::edges(&m.mesh).edges.len();
    assert_eq!(
        1197 - e as i64 + 2390,
        2,
        "Euler characteristic of a sphere"
    );
}

#[test]
fn james_piece_matches_reference_counts() {
    // Reference from tests/data/reference_stats.py (independent implementation).
    let m = load(&data("james_piece.obj")).unwrap();
    let r = &m.report;
    assert_eq!((m.file_vertices, m.file_faces), (264, 360));
    assert_eq!(r.boundary_edges, 158);
    assert_eq!(r.boundary_loops, 8);
    assert_eq!(r.non_manifold_vertices, 5);
    assert_eq!(r.non_manifold_edges, 0);
    assert_eq!(r.components, 7);
    assert_eq!(r.component_sizes, vec![132, 78, 29, 10, 6, 5, 4]);
    // Dropping components below 20 vertices removes the last four.
    let o = LoadOptions {
        min_component_vertices: 20,
        ..opts()
    };
    let m2 = load_with(&data("james_piece.obj"), &o).unwrap();
    assert_eq!(m2.report.small_components_dropped, 4);
    assert_eq!(m2.report.small_component_vertices_dropped, 10 + 6 + 5 + 4);
    assert_eq!(m2.report.component_sizes, vec![132, 78, 29]);
    // Kept vertices name their file vertex: same coordinates as in the full load.
    for (i, &s) in m2.mesh.source_index.iter().enumerate() {
        assert_eq!(m2.mesh.positions[i], m.mesh.positions[s as usize]);
    }
}

#[test]
fn ply_all_encodings_and_types_agree() {
    let s = hand();
    let f32pos: Vec<[f64; 3]> = s.pos.iter().map(|p| p.map(|c| c as f32 as f64)).collect();
    let ascii_f32: Vec<[f64; 3]> = s
        .pos
        .iter()
        .map(|p| p.map(|c| format!("{:?}", c as f32).parse().unwrap()))
        .collect();
    for enc in [PlyEnc::Ascii, PlyEnc::Le, PlyEnc::Be] {
        for (coord, count, index) in [
            ("float", "uchar", "int"),
            ("double", "int", "uint"),
            ("float32", "uint", "int32"),
            ("double", "uchar", "ushort"),
        ] {
            let bytes = ply(&s, enc, coord, count, index);
            let name = format!("hand-{enc:?}-{coord}-{count}-{index}.ply");
            let m = ok(&bytes, &name);
            assert_eq!(m.format, Format::Ply);
            // Binary floats are f32 values; ASCII floats are the f32's shortest text,
            // read at full precision.
            let want: Vec<[f64; 3]> = match (enc, coord.starts_with("float")) {
                (_, false) => s.pos.clone(),
                (PlyEnc::Ascii, true) => ascii_f32.clone(),
                (_, true) => f32pos.clone(),
            };
            let bad = (0..want.len()).find(|&i| m.mesh.positions[i] != want[i]);
            assert_eq!(bad, None, "{name}: first differing vertex");
            assert!(m.mesh.faces == fan(&s), "{name}: faces differ");
            assert_eq!(m.file_faces, 2390);
        }
    }
}

#[test]
fn ply_polygons_and_strips() {
    let text = b"ply\r\nformat ascii 1.0\r\nelement vertex 5\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\nelement face 1\r\nproperty list uchar int vertex_index\r\nelement tristrips 1\r\nproperty list int int vertex_indices\r\nend_header\r\n0 0 0\r\n1 0 0\r\n1 1 0\r\n0 1 0\r\n0.5 2 0\r\n4 0 1 2 3\r\n4 3 2 4 -1\r\n";
    let m = ok(text, "poly.ply");
    assert_eq!(m.report.polygons_triangulated, 1);
    assert_eq!(m.mesh.faces[..2], [[0, 1, 2], [0, 2, 3]]);
    // strip 3 2 4 -> one triangle (3, 2, 4)
    assert_eq!(m.mesh.faces[2], [3, 2, 4]);
}

#[test]
fn obj_variants() {
    let text = b"# comment\r\nmtllib x.mtl\r\no thing\r\nv 0 0 0\r\nv 1 0 0 1.0\r\nv 1 1 0 0.5 0.5 0.5\r\nvt 0 0\r\nvn 0 0 1\r\nv 0 1 0 # trailing comment\r\ng group\r\nusemtl m\r\ns off\r\nf 1/1/1 2/1/1 3/1/1 4/1/1\r\nf -4//1 -2//1 -1//1\r\nl 1 2\r\np 3\r\nf 5 6 1\r\nv 2 0 0\r\nv 2 1 0.5\r\n";
    let m = ok(text, "variants.obj");
    assert_eq!(m.file_vertices, 6);
    assert_eq!(m.file_faces, 3);
    assert_eq!(m.report.polygons_triangulated, 1);
    // quad fanned, negative indices relative to the 4 vertices known on that line,
    // the last face refers forward to vertices 5 and 6.
    assert_eq!(m.report.input_faces, 4);
    assert_eq!(
        m.report.duplicate_faces_dropped, 1,
        "-4 -2 -1 = 1 3 4 repeats the fan's second triangle"
    );
    assert!(m.mesh.faces.contains(&[4, 5, 0]));
}

#[test]
fn off_variants() {
    let cases: &[(&str, &[u8])] = &[
        ("plain", b"OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n"),
        ("counts on keyword line, comments", b"# c\nOFF 4 2 5 # c\n\n0 0 0 # a\n1 0 0\n# mid\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n"),
        ("glued counts", b"OFF4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n"),
        ("COFF", b"COFF\n4 2 0\n0 0 0 255 0 0 255\n1 0 0 1 2 3 4\n1 1 0 0 0 0 0\n0 1 0 9 9 9 9\n3 0 1 2 0.5 0.5 0.5\n3 0 2 3\n"),
        ("NOFF", b"NOFF\n4 2 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n1 1 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n3 0 2 3\n"),
        ("STCNOFF", b"STCNOFF\n4 2 0\n0 0 0 0 0 1 1 1 1 1 0 0\n1 0 0 0 0 1 1 1 1 1 0 0\n1 1 0 0 0 1 1 1 1 1 0 0\n0 1 0 0 0 1 1 1 1 1 0 0\n3 0 1 2\n3 0 2 3\n"),
        ("4OFF", b"4OFF\n4 2 0\n0 0 0 2\n2 0 0 2\n2 2 0 2\n0 2 0 2\n3 0 1 2\n3 0 2 3\n"),
        ("nOFF", b"nOFF\n3\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n"),
        ("quad", b"OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n"),
        ("crlf", b"OFF\r\n4 2 0\r\n0 0 0\r\n1 0 0\r\n1 1 0\r\n0 1 0\r\n3 0 1 2\r\n3 0 2 3\r\n"),
    ];
    for (what, bytes) in cases {
        let m = ok(bytes, &format!("{what}.off"));
        assert_eq!(
            m.mesh.positions,
            vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]],
            "{what}"
        );
        assert_eq!(m.mesh.faces, vec![[0, 1, 2], [0, 2, 3]], "{what}");
    }
}

#[test]
fn stl_binary_and_ascii_weld_to_the_hand() {
    let s = hand();
    let f32pos: Vec<[f64; 3]> = s.pos.iter().map(|p| p.map(|c| c as f32 as f64)).collect();
    for (name, bytes) in [
        ("hand_bin.stl", stl_binary(&s)),
        ("hand_ascii.stl", stl_ascii(&s)),
    ] {
        let m = ok(&bytes, name);
        assert_eq!(m.file_faces, 2390, "{name}");
        assert_eq!(m.file_vertices, 3 * 2390);
        assert_eq!(
            m.mesh.vertex_count(),
            1197,
            "{name}: every hand vertex distinct"
        );
        assert_eq!(m.report.welded_vertices, 3 * 2390 - 1197);
        assert!(m.report.is_closed_manifold(), "{name}");
        // source_index = soup index of the first occurrence; the soup corner holds the
        // vertex's coordinates.
        let tris = fan(&s);
        for (v, &si) in m.mesh.source_index.iter().enumerate() {
            let (t, c) = (si as usize / 3, si as usize % 3);
            assert_eq!(f32pos[tris[t][c] as usize], m.mesh.positions[v]);
            let first = tris
                .iter()
                .flatten()
                .position(|&x| f32pos[x as usize] == m.mesh.positions[v])
                .unwrap();
            assert_eq!(first, si as usize, "first occurrence");
        }
    }
}

#[test]
fn stl_negative_zero_welds_with_zero() {
    let mut out = vec![0u8; 80];
    out.extend_from_slice(&2u32.to_le_bytes());
    let tris = [
        [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        [[-0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, -0.0]],
    ];
    for t in tris {
        out.extend_from_slice(&[0; 12]);
        for p in t {
            for c in p {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0; 2]);
    }
    let m = ok(&out, "zeros.stl");
    assert_eq!(m.mesh.vertex_count(), 4);
}

#[test]
fn format_is_sniffed_without_a_known_extension() {
    let s = hand();
    for (bytes, f) in [
        (read("hand.off"), Format::Off),
        (read("james_piece.obj"), Format::Obj),
        (ply(&s, PlyEnc::Le, "float", "uchar", "int"), Format::Ply),
        (stl_binary(&s), Format::Stl),
        (stl_ascii(&s), Format::Stl),
    ] {
        assert_eq!(ok(&bytes, "frame.dat").format, f);
    }
    let e = err(b"\x00\x01garbage that is no mesh", "frame.xyz");
    assert!(matches!(e, MeshError::Unsupported { .. }), "{e}");
    // A clear signature wins over a wrong extension; OBJ content named .ply does not
    // (OBJ has no signature), so it fails as PLY.
    assert_eq!(
        ok(
            &ply(&s, PlyEnc::Be, "float", "uchar", "int"),
            "really_ply.obj"
        )
        .format,
        Format::Ply
    );
    assert_eq!(ok(&read("hand.off"), "really_off.stl").format, Format::Off);
    assert_eq!(ok(&stl_binary(&s), "really_stl.off").format, Format::Stl);
    let e = err(&read("james_piece.obj"), "really_obj.ply");
    assert!(
        matches!(
            e,
            MeshError::Malformed {
                place: Place::Line(1),
                ..
            }
        ),
        "{e}"
    );
    // An explicit format wins over the extension.
    let o = LoadOptions {
        format: Some(Format::Off),
        ..opts()
    };
    assert!(load_bytes(&read("hand.off"), Path::new("hand.obj"), &o).is_ok());
}

#[test]
fn non_finite_coordinates_name_the_place() {
    let e = err(b"v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n", "nan.obj");
    assert!(
        matches!(
            e,
            MeshError::NonFinite {
                vertex: 1,
                place: Place::Line(2),
                ..
            }
        ),
        "{e}"
    );
    let e = err(b"OFF\n3 1 0\n0 0 0\n1 0 inf\n0 1 0\n3 0 1 2\n", "inf.off");
    assert!(
        matches!(
            e,
            MeshError::NonFinite {
                vertex: 1,
                place: Place::Line(4),
                ..
            }
        ),
        "{e}"
    );
    let e = err(
        b"OFF\n3 1 0\n0 0 0\n1e400 0 0\n0 1 0\n3 0 1 2\n",
        "overflow.off",
    );
    assert!(matches!(e, MeshError::NonFinite { .. }), "{e}");
    // Binary PLY: NaN in vertex 3's y.
    let mut s = hand();
    s.pos[3][1] = f64::NAN;
    let e = err(&ply(&s, PlyEnc::Le, "double", "uchar", "int"), "nan.ply");
    assert!(
        matches!(
            e,
            MeshError::NonFinite {
                vertex: 3,
                place: Place::Byte(_),
                ..
            }
        ),
        "{e}"
    );
    let e = err(&stl_binary(&s), "nan.stl");
    assert!(
        matches!(
            e,
            MeshError::NonFinite {
                place: Place::Byte(_),
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn out_of_range_indices_name_the_face() {
    let e = err(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n", "far.obj");
    assert!(
        matches!(
            e,
            MeshError::IndexOutOfRange {
                face: 1,
                index: 3,
                vertex_count: 3,
                place: Place::Line(5),
                ..
            }
        ),
        "{e}"
    );
    let e = err(b"v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n", "neg.obj");
    assert!(
        matches!(
            e,
            MeshError::IndexOutOfRange {
                face: 0,
                place: Place::Line(3),
                ..
            }
        ),
        "{e}"
    );
    let e = err(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "zero.obj");
    assert!(
        matches!(
            e,
            MeshError::Malformed {
                place: Place::Line(4),
                ..
            }
        ),
        "{e}"
    );
    let e = err(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "far.off");
    assert!(
        matches!(
            e,
            MeshError::IndexOutOfRange {
                face: 0,
                index: 3,
                ..
            }
        ),
        "{e}"
    );
    let e = err(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", "neg.off");
    assert!(
        matches!(e, MeshError::IndexOutOfRange { index: -1, .. }),
        "{e}"
    );
    let mut s = hand();
    s.faces[7][1] = 5000;
    for enc in [PlyEnc::Ascii, PlyEnc::Be] {
        let e = err(&ply(&s, enc, "float", "uchar", "int"), "far.ply");
        assert!(
            matches!(
                e,
                MeshError::IndexOutOfRange {
                    face: 7,
                    index: 5000,
                    vertex_count: 1197,
                    ..
                }
            ),
            "{e}"
        );
    }
}

#[test]
fn truncated_and_empty_files() {
    let e = err(b"", "empty.obj");
    assert!(matches!(e, MeshError::Empty { .. }), "{e}");
    let e = err(b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "points.obj");
    assert!(matches!(e, MeshError::Empty { .. }), "{e}");
    let e = err(b"v 0 0 0\nv 1 0 0\nf 1 2\n", "short.obj");
    assert!(matches!(e, MeshError::Empty { .. }), "{e}");
    let e = err(b"v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", "allzero.obj");
    assert!(matches!(e, MeshError::Empty { .. }), "{e}");
    let off = read("hand.off");
    let e = err(&off[..off.len() / 2], "half.off");
    assert!(
        matches!(e, MeshError::Truncated { .. } | MeshError::Malformed { .. }),
        "{e}"
    );
    let e = err(
        b"OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n",
        "lastface.off",
    );
    assert!(matches!(e, MeshError::Truncated { .. }), "{e}");
    let s = hand();
    for enc in [PlyEnc::Ascii, PlyEnc::Le, PlyEnc::Be] {
        let b = ply(&s, enc, "float", "uchar", "int");
        for cut in [b.len() / 3, b.len() * 2 / 3, b.len() - 30] {
            let e = err(&b[..cut], "cut.ply");
            assert!(
                matches!(
                    e,
                    MeshError::Truncated { .. } | MeshError::AbsurdCount { .. }
                ),
                "{cut}: {e}"
            );
        }
        let hdr_end = b.windows(10).position(|w| w == b"end_header").unwrap();
        let e = err(&b[..hdr_end], "noheaderend.ply");
        assert!(matches!(e, MeshError::Truncated { .. }), "{e}");
    }
    let b = stl_binary(&s);
    let e = err(&b[..b.len() - 10], "cut.stl");
    assert!(
        matches!(
            e,
            MeshError::Truncated {
                place: Place::Byte(_),
                ..
            }
        ),
        "{e}"
    );
    let e = err(&b[..50], "tiny.stl");
    assert!(matches!(e, MeshError::Truncated { .. }), "{e}");
    let a = stl_ascii(&s);
    let e = err(&a[..a.len() / 2], "cut_ascii.stl");
    assert!(matches!(e, MeshError::Truncated { .. }), "{e}");
}

#[test]
fn absurd_header_counts_are_refused_before_allocating() {
    // 10^12 vertices: over the limit.
    let e = err(b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n", "huge.ply");
    assert!(
        matches!(
            e,
            MeshError::TooLarge {
                count: 1_000_000_000_000,
                place: Place::Line(3),
                ..
            }
        ),
        "{e}"
    );
    // Within the limits, but the file cannot hold them.
    let e = err(b"ply\nformat ascii 1.0\nelement vertex 4000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n", "liar.ply");
    assert!(
        matches!(
            e,
            MeshError::AbsurdCount {
                count: 4_000_000,
                ..
            }
        ),
        "{e}"
    );
    // Other elements (cameras) are checked too, even with the limits lifted.
    let e = err(b"ply\nformat binary_big_endian 1.0\nelement camera 99999999999999\nproperty double k\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n", "cams.ply");
    assert!(matches!(e, MeshError::AbsurdCount { .. }), "{e}");
    // A list length that the rest of the file cannot hold.
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n".to_vec();
    b.extend(std::iter::repeat_n(0u8, 36));
    b.extend_from_slice(&u32::MAX.to_le_bytes());
    let e = err(&b, "longlist.ply");
    assert!(matches!(e, MeshError::Truncated { .. }), "{e}");
    let e = err(b"OFF\n1000000000000 1 0\n0 0 0\n", "huge.off");
    assert!(matches!(e, MeshError::TooLarge { .. }), "{e}");
    let e = err(b"OFF\n4000000 1 0\n0 0 0\n", "liar.off");
    assert!(matches!(e, MeshError::AbsurdCount { .. }), "{e}");
    let e = err(b"OFF\n-3 1 0\n0 0 0\n", "negative.off");
    assert!(matches!(e, MeshError::Malformed { .. }), "{e}");
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&4_000_000u32.to_le_bytes());
    stl.extend_from_slice(&[0u8; 100]);
    let e = err(&stl, "liar.stl");
    assert!(
        matches!(
            e,
            MeshError::AbsurdCount {
                count: 4_000_000,
                ..
            }
        ),
        "{e}"
    );
    // Element with no properties and an absurd count: nothing to read, so no hang.
    let e = err(b"ply\nformat ascii 1.0\nelement nothing 1000000000000000000\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n", "noprops.ply");
    assert!(matches!(e, MeshError::Empty { .. }), "{e}");
}

#[test]
fn limits_are_enforced() {
    let o = LoadOptions {
        max_vertices: 1000,
        ..opts()
    };
    let e = load_with(&data("hand.off"), &o).unwrap_err();
    assert!(
        matches!(
            e,
            MeshError::TooLarge {
                count: 1197,
                limit: 1000,
                ..
            }
        ),
        "{e}"
    );
    let e = load_bytes(
        &read("james_piece.obj"),
        Path::new("j.obj"),
        &LoadOptions {
            max_vertices: 100,
            ..opts()
        },
    )
    .unwrap_err();
    assert!(matches!(e, MeshError::TooLarge { .. }), "{e}");
    let e = load_bytes(
        &stl_binary(&hand()),
        Path::new("h.stl"),
        &LoadOptions {
            max_faces: 100,
            ..opts()
        },
    )
    .unwrap_err();
    assert!(matches!(e, MeshError::TooLarge { .. }), "{e}");
    let e = load_bytes(
        b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n",
        Path::new("q.obj"),
        &LoadOptions {
            max_faces: 1,
            ..opts()
        },
    )
    .unwrap_err();
    assert!(
        matches!(e, MeshError::TooLarge { .. }),
        "fanned triangles count against max_faces: {e}"
    );
}

#[test]
fn malformed_syntax_is_reported_with_line() {
    for (name, bytes, line) in [
        ("word.obj", &b"v 0 0 0\nv 1 zero 0\n"[..], 2),
        ("fewcoords.obj", b"v 0 0\n", 1),
        ("badidx.obj", b"v 0 0 0\nf 1 x 3\n", 2),
        ("kw.off", b"FOO\n3 1 0\n", 1),
        (
            "fewcorners.off",
            b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n",
            6,
        ),
        ("fmt.ply", b"ply\nformat weird 1.0\nend_header\n", 2),
        (
            "type.ply",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quaternion x\nend_header\n",
            4,
        ),
        ("kw.ply", b"ply\nformat ascii 1.0\nbanana\nend_header\n", 3),
        ("noply.ply", b"plx\n", 1),
    ] {
        let e = err(bytes, name);
        assert_eq!(e.place(), Some(Place::Line(line)), "{name}: {e}");
    }
    let e = err(b"OFF BINARY\n3 1 0\n", "bin.off");
    assert!(matches!(e, MeshError::Unsupported { .. }), "{e}");
    let e = load(Path::new("/nonexistent/dir/mesh.obj")).unwrap_err();
    assert!(matches!(e, MeshError::Io { .. }), "{e}");
}
