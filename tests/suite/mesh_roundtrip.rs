//! save_ply / save_obj write files that load back to the same mesh.

use hkt_track::mesh::io::{load, save_obj, save_ply, MeshError};
use hkt_track::mesh::{shapes, Mesh};

fn check_same(a: &Mesh, b: &Mesh) {
    assert_eq!(a.faces, b.faces);
    let bad = (0..a.vertex_count()).find(|&i| a.positions[i] != b.positions[i]);
    assert_eq!(bad, None, "bit-identical positions");
    assert_eq!(a.vertex_count(), b.vertex_count());
}

#[test]
fn ply_and_obj_round_trip_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let hand = load(&crate::mesh_util::data("hand.off")).unwrap().mesh;
    // Awkward values too: tiny, huge, negative zero, many digits.
    let mut odd = shapes::icosphere(1);
    odd.positions[0][0] = 0.1 + 0.2;
    odd.positions[1][2] = 1.0 / 3.0;
    odd.positions[2][1] = -0.0;
    let tiny = Mesh::new(
        odd.positions
            .iter()
            .map(|p| p.map(|c| c * 1e-150))
            .collect(),
        odd.faces.clone(),
    );
    let huge = Mesh::new(
        odd.positions.iter().map(|p| p.map(|c| c * 1e200)).collect(),
        odd.faces.clone(),
    );
    for (name, mesh) in [
        ("hand", &hand),
        ("odd", &odd),
        ("tiny", &tiny),
        ("huge", &huge),
    ] {
        let colors: Vec<[u8; 3]> = (0..mesh.vertex_count())
            .map(|i| [i as u8, 255 - i as u8, 7])
            .collect();
        for c in [None, Some(colors.as_slice())] {
            let p = dir.path().join(format!("{name}.ply"));
            save_ply(&p, mesh, c).unwrap();
            check_same(mesh, &load(&p).unwrap().mesh);
            let o = dir.path().join(format!("{name}.obj"));
            save_obj(&o, mesh, c).unwrap();
            check_same(mesh, &load(&o).unwrap().mesh);
        }
    }
    // Only the two outputs remain: the temporary files were renamed away.
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names.len(), 8, "{names:?}");
    assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
}

#[test]
fn ply_colors_are_written_as_given() {
    let dir = tempfile::tempdir().unwrap();
    let m = shapes::grid(1, 1);
    let colors = [[1, 2, 3], [4, 5, 6], [7, 8, 9], [250, 251, 252]];
    let p = dir.path().join("c.ply");
    save_ply(&p, &m, Some(&colors)).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let body = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    // Vertex 3: three doubles then its colour.
    let v3 = body + 3 * 27;
    assert_eq!(&bytes[v3 + 24..v3 + 27], &[250, 251, 252]);
    assert_eq!(bytes.len(), body + 4 * 27 + 2 * 13);
}

#[test]
fn writers_reject_inconsistent_input_and_bad_paths() {
    let dir = tempfile::tempdir().unwrap();
    let m = shapes::grid(1, 1);
    let p = dir.path().join("x.ply");
    let e = save_ply(&p, &m, Some(&[[0, 0, 0]])).unwrap_err();
    assert!(matches!(e, MeshError::InvalidArgument { .. }), "{e}");
    let mut broken = m.clone();
    broken.faces[0][0] = 99;
    let e = save_obj(&dir.path().join("x.obj"), &broken, None).unwrap_err();
    assert!(matches!(e, MeshError::InvalidArgument { .. }), "{e}");
    let e = save_ply(&dir.path().join("no/such/dir/x.ply"), &m, None).unwrap_err();
    assert!(matches!(e, MeshError::Io { .. }), "{e}");
    assert!(e.to_string().contains("x.ply"));
    assert!(!p.exists());
}
