//! Robustness: mutated real files never make the loader panic, hang or allocate
//! absurdly; every outcome is either a valid mesh or a `MeshError` naming the file.
//!
//! Property tests mutate the shipped meshes (hand.off, james_piece.obj) and PLY/STL
//! files written from them by byte flips, truncation, inserted junk, deletions and
//! header-count changes; what loads is also simplified and checked. `PROPTEST_CASES`
//! sets the number of cases per property (default 1500), `HKT_FUZZ_SEED` the seed (a
//! fixed one by default, so that `cargo test` gives the same cases every run; `random`
//! for a fresh one, printed, to search further by hand). A case found that way is kept
//! as a named test below. Exhaustive tests also try every prefix and many byte flips of
//! small files in every format.

use crate::mesh_util::*;
use hkt_track::mesh::clean::{clean, CleanOptions};
use hkt_track::mesh::io::{load_bytes, LoadOptions, Place};
use hkt_track::mesh::simplify::{simplify, SimplifyParams};
use hkt_track::mesh::{shapes, topology, Mesh};
use proptest::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// Checks the outcome of loading `bytes` as `name`; panics (failing the property) on
/// any broken promise.
fn check(bytes: &[u8], name: &str) {
    let path = Path::new(name);
    // Tight limits keep cases fast and exercise the limit checks.
    let opts = LoadOptions {
        max_vertices: 200_000,
        max_faces: 400_000,
        ..LoadOptions::default()
    };
    let result = load_bytes(bytes, path, &opts);
    if std::env::var_os("HKT_FUZZ_STATS").is_some() {
        // Outcome histogram for judging how deep the mutations reach.
        let kind = match &result {
            Ok(_) => "ok".to_string(),
            Err(e) => format!("{e:?}")
                .split([' ', '{'])
                .next()
                .unwrap_or("")
                .to_string(),
        };
        eprintln!("OUTCOME {name} {kind}");
    }
    match result {
        Ok(m) => {
            let n = m.mesh.vertex_count();
            assert!(m.mesh.face_count() > 0);
            assert_eq!(m.mesh.source_index.len(), n);
            for f in &m.mesh.faces {
                assert!(f.iter().all(|&v| (v as usize) < n), "face index in range");
                assert!(
                    f[0] != f[1] && f[1] != f[2] && f[0] != f[2],
                    "no degenerate face left"
                );
            }
            assert!(m.mesh.positions.iter().flatten().all(|c| c.is_finite()));
            let mut seen = vec![false; m.file_vertices];
            for &s in &m.mesh.source_index {
                assert!(
                    (s as usize) < m.file_vertices,
                    "source index within the file"
                );
                assert!(!seen[s as usize], "source index unique");
                seen[s as usize] = true;
            }
            assert_eq!(m.report.output_vertices, n);
            check_simplified(&m.mesh);
        }
        Err(e) => {
            assert_eq!(e.path(), path);
            let msg = e.to_string();
            assert!(msg.starts_with(name), "message names the file: {msg}");
            match e.place() {
                Some(Place::Byte(b)) => assert!(b as usize <= bytes.len(), "{msg}"),
                Some(Place::Line(l)) => {
                    let lines = bytes.iter().filter(|&&c| c == b'\n' || c == b'\r').count() + 1;
                    assert!(l >= 1 && l <= lines + 1, "{msg}");
                }
                _ => {}
            }
        }
    }
}

/// Whatever a mutated file loads as, simplifying it to half its vertices keeps the
/// promises of `mesh::simplify`: a subset of the vertices at their positions and file
/// numbers, valid faces (none degenerate, none twice), the same components and holes, no
/// new non-manifold element. Mutations make tangled, non-manifold meshes, the hard case
/// for the passes' bookkeeping of which fans are stale.
fn check_simplified(mesh: &Mesh) {
    let n = mesh.vertex_count();
    if n < 200 {
        return;
    }
    let params = SimplifyParams {
        target_vertices: n / 2,
        ..SimplifyParams::default()
    };
    let out = simplify(mesh, &params);
    let m = &out.mesh;
    assert_eq!(out.collapses, n - m.vertex_count());
    assert!(
        out.kept.windows(2).all(|w| w[0] < w[1]),
        "kept in input order"
    );
    for (v, &k) in out.kept.iter().enumerate() {
        assert_eq!(m.positions[v], mesh.positions[k as usize]);
        assert_eq!(m.source_index[v], mesh.source_index[k as usize]);
    }
    // Nothing for the loader's clean-up to drop: no face lost a corner or came twice,
    // no vertex lost all its faces.
    let (_, r) = clean(
        m.positions.clone(),
        m.faces.clone(),
        &CleanOptions::default(),
    );
    assert_eq!(
        (
            r.degenerate_faces_dropped,
            r.duplicate_faces_dropped,
            r.unreferenced_vertices_dropped
        ),
        (0, 0, 0)
    );
    assert_eq!(topology::components(m).0, topology::components(mesh).0);
    assert_eq!(
        topology::boundary_loops(m).len(),
        topology::boundary_loops(mesh).len()
    );
    assert!(topology::non_manifold_edges(m).len() <= topology::non_manifold_edges(mesh).len());
    assert!(
        topology::non_manifold_vertices(m).len() <= topology::non_manifold_vertices(mesh).len()
    );
}

fn small_soup() -> Soup {
    let m: Mesh = shapes::icosphere(1);
    Soup {
        pos: m.positions.clone(),
        faces: m.faces.iter().map(|f| f.to_vec()).collect(),
    }
}

/// The base files: (bytes, file name).
fn bases() -> &'static Vec<(Vec<u8>, &'static str)> {
    static B: OnceLock<Vec<(Vec<u8>, &'static str)>> = OnceLock::new();
    B.get_or_init(|| {
        let h = hand();
        let s = small_soup();
        vec![
            (read("hand.off"), "hand.off"),
            (read("james_piece.obj"), "james_piece.obj"),
            (
                ply(&h, PlyEnc::Ascii, "float", "uchar", "int"),
                "hand_ascii.ply",
            ),
            (ply(&h, PlyEnc::Le, "double", "int", "uint"), "hand_le.ply"),
            (
                ply(&s, PlyEnc::Be, "float", "uchar", "int"),
                "sphere_be.ply",
            ),
            (stl_binary(&s), "sphere_bin.stl"),
            (stl_ascii(&s), "sphere_ascii.stl"),
        ]
    })
}

#[derive(Clone, Debug)]
enum Mutation {
    Flip(usize, u8),
    Truncate(usize),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
    /// Replace the k-th number in the first 1 KB (the header) by a chosen count.
    Count(usize, String),
}

fn junk() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        proptest::collection::vec(any::<u8>(), 1..16),
        proptest::sample::select(vec![
            b"\n".to_vec(),
            b" nan ".to_vec(),
            b" -inf".to_vec(),
            b"\nf 1 2 99999999\n".to_vec(),
            b"\nv 1e999 0 0\n".to_vec(),
            b" 4294967296 ".to_vec(),
            b"\r".to_vec(),
            b"\nelement vertex 99999999999\n".to_vec(),
            b"property list uint uint vertex_indices\n".to_vec(),
            b"end_header\n".to_vec(),
            b"#".to_vec(),
            b"/".to_vec(),
            b"-".to_vec(),
            vec![0xFF; 8],
            vec![0; 8],
        ]),
    ]
}

fn counts() -> impl Strategy<Value = String> {
    prop_oneof![
        proptest::sample::select(vec![
            "0",
            "1",
            "2",
            "3",
            "-1",
            "255",
            "65536",
            "2147483647",
            "2147483648",
            "4294967295",
            "4294967296",
            "1000000000000",
            "9223372036854775807",
            "99999999999999999999",
        ])
        .prop_map(String::from),
        (0u64..5000).prop_map(|n| n.to_string()),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Mutation::Flip(p, b)),
        1 => any::<usize>().prop_map(Mutation::Truncate),
        2 => (any::<usize>(), junk()).prop_map(|(p, j)| Mutation::Insert(p, j)),
        1 => (any::<usize>(), 1usize..64).prop_map(|(p, n)| Mutation::Delete(p, n)),
        3 => (0usize..12, counts()).prop_map(|(k, c)| Mutation::Count(k, c)),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let len = bytes.len().max(1);
    match m {
        Mutation::Flip(p, b) => {
            if !bytes.is_empty() {
                let i = p % len;
                bytes[i] ^= b | 1;
            }
        }
        Mutation::Truncate(p) => bytes.truncate(p % len),
        Mutation::Insert(p, j) => {
            let i = p % (bytes.len() + 1);
            bytes.splice(i..i, j.iter().copied());
        }
        Mutation::Delete(p, n) => {
            if !bytes.is_empty() {
                let i = p % len;
                let e = (i + n).min(bytes.len());
                bytes.drain(i..e);
            }
        }
        Mutation::Count(k, c) => {
            let head = bytes.len().min(1024);
            let mut spans = Vec::new();
            let mut i = 0;
            while i < head {
                if bytes[i].is_ascii_digit()
                    && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric() && bytes[i - 1] != b'.')
                {
                    let s = i;
                    while i < head && bytes[i].is_ascii_digit() {
                        i += 1;
                    }
                    spans.push((s, i));
                } else {
                    i += 1;
                }
            }
            if !spans.is_empty() {
                let (s, e) = spans[k % spans.len()];
                bytes.splice(s..e, c.bytes());
            }
        }
    }
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1500)
}

/// The properties' seed: `HKT_FUZZ_SEED` (a number, or `random`), else a fixed one.
fn seed() -> proptest::test_runner::RngSeed {
    use proptest::test_runner::RngSeed;
    match std::env::var("HKT_FUZZ_SEED").as_deref() {
        Ok("random") => {
            let s = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64);
            eprintln!("HKT_FUZZ_SEED={s}");
            RngSeed::Fixed(s)
        }
        Ok(v) => RngSeed::Fixed(v.parse().expect("HKT_FUZZ_SEED: a number or `random`")),
        Err(_) => RngSeed::Fixed(24301),
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        rng_seed: seed(),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn mutated_files_never_panic(
        base in 0usize..7,
        muts in proptest::collection::vec(mutation(), 1..6),
        sniff in any::<bool>(),
    ) {
        let (orig, name) = &bases()[base];
        let mut bytes = orig.clone();
        for m in &muts {
            apply(&mut bytes, m);
        }
        // Half the cases hide the extension so that content sniffing is exercised too.
        let name = if sniff { "mutated.dat" } else { name };
        check(&bytes, name);
    }

    #[test]
    fn random_bytes_never_panic(
        bytes in proptest::collection::vec(any::<u8>(), 0..600),
        ext in proptest::sample::select(vec!["ply", "obj", "off", "stl", "bin"]),
        prefix in proptest::sample::select(vec![&b""[..], b"ply\nformat binary_little_endian 1.0\n", b"OFF\n", b"solid x\nfacet", b"v 0 0 0\n"]),
    ) {
        let mut b = prefix.to_vec();
        b.extend_from_slice(&bytes);
        check(&b, &format!("random.{ext}"));
    }
}

/// Small files of every format: every prefix, and every byte set to a few values.
#[test]
fn every_prefix_and_byte_of_small_files() {
    let tet = Soup {
        pos: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        faces: vec![vec![0, 2, 1], vec![0, 1, 3], vec![0, 3, 2], vec![1, 2, 3]],
    };
    let files: Vec<(Vec<u8>, &str)> = vec![
        (ply(&tet, PlyEnc::Le, "float", "uchar", "int"), "tet_le.ply"),
        (ply(&tet, PlyEnc::Be, "double", "uint", "uint"), "tet_be.ply"),
        (ply(&tet, PlyEnc::Ascii, "float", "int", "int"), "tet_ascii.ply"),
        (stl_binary(&tet), "tet.stl"),
        (stl_ascii(&tet), "tet_ascii.stl"),
        (b"OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n".to_vec(), "tet.off"),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1/1 2/1 4/1\nf -4//1 -1//1 -2//1\nf 2 3 4\n".to_vec(), "tet.obj"),
    ];
    let mut n = 0usize;
    for (bytes, name) in &files {
        check(bytes, name);
        for cut in 0..bytes.len() {
            check(&bytes[..cut], name);
            n += 1;
        }
        for i in 0..bytes.len() {
            for v in [0u8, 0xFF, b'9', b'-', b'\n', b' ', 0x80, 0x7F] {
                let mut b = bytes.clone();
                b[i] = v;
                check(&b, name);
                n += 1;
            }
        }
    }
    eprintln!("every_prefix_and_byte_of_small_files: {n} cases clean");
    assert!(n > 10_000);
}

/// Cases the properties above found, each once a failure: (base file, mutation, what went
/// wrong). Every one loads or fails cleanly and what loads simplifies cleanly.
#[test]
fn mutated_files_the_fuzzer_found_load_and_simplify_cleanly() {
    let cases = [
        // CI, session 33: coordinates near the ends of the f64 range made the
        // simplifier's triangle quality NaN, and collapses made faces of zero area.
        (3, Mutation::Delete(5226580753565623047, 12), "hand_le.ply"),
        // Session 33, a random seed: a flipped newline merges two face lines; the
        // simplified mesh counted 8 boundary loops instead of 9 (an open chain's end
        // vertex was left out of its walk).
        (
            1,
            Mutation::Flip(17145526821693635564, 4),
            "james_piece.obj",
        ),
        // Session 34, a random seed: a collapse left a face twice.
        (
            1,
            Mutation::Delete(3186613195033558812, 47),
            "james_piece.obj",
        ),
    ];
    for (base, mutation, want) in cases {
        let (orig, name) = &bases()[base];
        assert_eq!(*name, want);
        let mut bytes = orig.clone();
        apply(&mut bytes, &mutation);
        check(&bytes, name);
    }
}
