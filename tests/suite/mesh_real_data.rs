//! Real-data suite for mesh loading: every mesh in `../shared/data` (the folder next to
//! the repository, or `$HKT_SHARED_DATA`) loads, with the counts its README states.
//! The tests are `#[ignore]`d because the data is not part of the repository; run them
//! with `cargo test --release mesh_real_data:: -- --ignored`. A missing data folder
//! is a failure, not a skip.

use hkt_track::mesh::io::{load, LoadedMesh};
use hkt_track::mesh::topology;
use std::path::PathBuf;

fn data_dir() -> PathBuf {
    if let Ok(d) = std::env::var("HKT_SHARED_DATA") {
        return PathBuf::from(d);
    }
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let candidates = [
        here.join("../shared/data"),
        PathBuf::from("/work/shared/data"),
    ];
    candidates
        .iter()
        .find(|p| p.is_dir())
        .cloned()
        .unwrap_or_else(|| {
            panic!("real-data suite: no data folder (tried {candidates:?}; set HKT_SHARED_DATA)")
        })
}

fn get(rel: &str) -> LoadedMesh {
    let p = data_dir().join(rel);
    match load(&p) {
        Ok(m) => m,
        Err(e) => panic!("{rel}: {e}"),
    }
}

/// The source map is a valid injection into the file's vertex numbering.
fn check_source_map(m: &LoadedMesh) {
    let mut seen = vec![false; m.file_vertices];
    for &s in &m.mesh.source_index {
        assert!((s as usize) < m.file_vertices);
        assert!(!seen[s as usize], "source index {s} used twice");
        seen[s as usize] = true;
    }
    assert_eq!(m.mesh.source_index.len(), m.mesh.vertex_count());
}

#[test]
#[ignore = "real-data suite: needs ../shared/data"]
fn cgal_off_files_load_with_readme_counts() {
    // (file, vertices, faces, closed?)
    let table: &[(&str, usize, Option<usize>, bool)] = &[
        ("cgal/man.off", 17495, Some(34986), true),
        ("cgal/hand.off", 1197, Some(2390), true),
        ("cgal/armadillo.off", 26002, Some(52000), true),
        ("cgal/elephant.off", 2775, None, false),
        ("cgal/elephant-with-holes.off", 2798, None, false),
        ("cgal/lion.off", 7529, Some(14859), false),
        ("cgal/homer.off", 4930, None, true),
        ("cgal/dino.off", 3916, None, true),
        ("cgal/diplodocus.off", 23982, None, true),
        ("cgal/bull.off", 6200, None, true),
        ("cgal/cow.off", 2904, None, true),
    ];
    for &(rel, v, f, closed) in table {
        let m = get(rel);
        eprintln!("{rel}: {}", serde_json::to_string(&m.report).unwrap());
        assert_eq!(m.file_vertices, v, "{rel}");
        if let Some(f) = f {
            assert_eq!(m.file_faces, f, "{rel}");
        }
        check_source_map(&m);
        if closed {
            assert_eq!(m.report.boundary_edges, 0, "{rel} should be closed");
        }
    }
    let holes = get("cgal/elephant-with-holes.off");
    assert!(holes.report.boundary_loops > 0);
}

#[test]
#[ignore = "real-data suite: needs ../shared/data"]
fn makehuman_quads_are_triangulated() {
    let m = get("makehuman/notoes.obj");
    assert_eq!(m.file_vertices, 12272);
    assert_eq!(m.file_faces, 12290);
    assert_eq!(m.report.polygons_triangulated, 12250);
    assert_eq!(m.report.input_faces, 2 * 12250 + 40);
    assert_eq!(m.report.boundary_edges, 0, "README: closed");
    // Closed genus 0: Euler characteristic 2.
    let e = topology::edges(&m.mesh).edges.len() as i64;
    let chi = m.mesh.vertex_count() as i64 - e + m.mesh.face_count() as i64;
    assert_eq!(chi, 2, "{}", serde_json::to_string(&m.report).unwrap());
    check_source_map(&m);
    let legacy = get("makehuman/legacy_default.obj");
    assert_eq!(legacy.file_vertices, 19158);
}

#[test]
#[ignore = "real-data suite: needs ../shared/data"]
fn dog_stl_soup_welds_to_readme_count() {
    let m = get("dog/SKINbody.stl");
    eprintln!("{}", serde_json::to_string(&m.report).unwrap());
    assert_eq!(m.file_faces, 33900);
    assert_eq!(m.file_vertices, 3 * 33900);
    assert_eq!(m.report.input_vertices, 16952);
    assert_eq!(m.report.welded_vertices, 3 * 33900 - 16952);
    assert_eq!(m.report.boundary_edges, 0, "README: closed");
    check_source_map(&m);
}

#[test]
#[ignore = "real-data suite: needs ../shared/data"]
fn james_scan_is_handled() {
    let m = get("scans/james.obj");
    eprintln!("{}", serde_json::to_string(&m.report).unwrap());
    assert_eq!(m.file_vertices, 6393);
    assert_eq!(m.file_faces, 12228);
    assert_eq!(m.report.components, 6);
    assert_eq!(m.report.boundary_edges, 552);
    assert_eq!(m.report.boundary_loops, 8);
    assert_eq!(m.report.non_manifold_vertices, 5);
    check_source_map(&m);
    let nm = topology::non_manifold_vertices(&m.mesh);
    assert_eq!(nm.len(), 5);
    let loops = topology::boundary_loops(&m.mesh);
    assert_eq!(loops.iter().map(|l| l.len()).sum::<usize>(), 552);
}

/// Every real mesh simplified to a third of its vertices keeps its topology (components,
/// holes, Euler characteristic, no new non-manifold element), its area within 2 %, and
/// names its kept vertices as the file does, at the file's positions.
#[test]
#[ignore = "real-data suite: needs ../shared/data"]
fn every_mesh_simplifies_keeping_topology_and_file_vertices() {
    use hkt_track::mesh::simplify::{simplify, SimplifyParams};
    let files = [
        "cgal/man.off",
        "cgal/armadillo.off",
        "cgal/elephant-with-holes.off",
        "cgal/lion.off",
        "cgal/diplodocus.off",
        "makehuman/notoes.obj",
        "dog/SKINbody.stl",
        "scans/james.obj",
    ];
    for rel in files {
        let m = get(rel).mesh;
        let n = m.vertex_count();
        let p = SimplifyParams {
            target_vertices: (n / 3).max(100),
            ..Default::default()
        };
        let t = std::time::Instant::now();
        let out = simplify(&m, &p);
        let s = &out.mesh;
        let euler = |x: &hkt_track::mesh::Mesh| {
            x.vertex_count() as i64 - topology::edges(x).edges.len() as i64 + x.face_count() as i64
        };
        eprintln!(
            "{rel}: {n} -> {} vertices in {:.0} ms",
            s.vertex_count(),
            t.elapsed().as_secs_f64() * 1e3
        );
        // Collapses may be refused near features and holes, but not most of them.
        assert!(
            s.vertex_count() <= p.target_vertices + n / 10,
            "{rel}: {}",
            s.vertex_count()
        );
        assert_eq!(
            topology::components(s).0,
            topology::components(&m).0,
            "{rel}"
        );
        assert_eq!(
            topology::boundary_loops(s).len(),
            topology::boundary_loops(&m).len(),
            "{rel}"
        );
        assert_eq!(euler(s), euler(&m), "{rel}");
        assert!(topology::non_manifold_edges(s).len() <= topology::non_manifold_edges(&m).len());
        assert!(
            topology::non_manifold_vertices(s).len() <= topology::non_manifold_vertices(&m).len()
        );
        let rel_area = (s.total_area() - m.total_area()).abs() / m.total_area();
        assert!(rel_area < 0.02, "{rel}: area changed by {rel_area}");
        for (v, &k) in out.kept.iter().enumerate() {
            assert_eq!(s.positions[v], m.positions[k as usize], "{rel}");
            assert_eq!(s.source_index[v], m.source_index[k as usize], "{rel}");
        }
    }
}
