//! Writing a sequence: files land atomically with their truth, read back exactly.

use hkt_track::simulate::{self, truth, CaptureParams, Motion, SimParams, Simulator};

#[test]
fn write_sequence_writes_meshes_truth_and_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let params = SimParams {
        frames: 3,
        motion: Motion::Walk,
        capture: CaptureParams {
            resolution: 120,
            noise_edge: 0.1,
            holes: 2,
            ..Default::default()
        },
        seed: 9,
        ..Default::default()
    };
    let written = simulate::write_sequence(dir.path(), &params).unwrap();
    assert_eq!(written.len(), 3);
    let sim = Simulator::new(params.clone()).unwrap();
    for w in &written {
        let loaded = hkt_track::mesh::io::load(&w.mesh).unwrap();
        assert_eq!(loaded.file_vertices, w.vertices);
        let t = truth::load(&w.truth).unwrap();
        assert_eq!(t.frame as usize, w.index);
        assert_eq!(t.points.len(), w.vertices);
        assert_eq!(t.template_vertices, 12272);
        // Same as simulating the frame again in memory (f32 barycentrics in the file).
        let f = sim.frame(w.index);
        for (a, b) in t.points.iter().zip(&f.capture.truth) {
            assert_eq!(a.triangle, b.triangle);
            assert_eq!(a.nearest_vertex, b.nearest_vertex);
            for k in 0..3 {
                assert!((a.bary[k] - b.bary[k]).abs() < 1e-6);
            }
        }
        assert!((t.time_s - params.time_of(w.index)).abs() < 1e-12);
    }
    assert!(dir.path().join("sequence.json").exists());
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn truth_load_rejects_bad_files_with_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.truth");
    std::fs::write(&p, b"not a truth file at all, clearly").unwrap();
    let e = truth::load(&p).unwrap_err().to_string();
    assert!(e.contains("x.truth") && e.contains("HKTTRUTH"), "{e}");
    // Truncated records.
    let good = truth::FrameTruth {
        frame: 0,
        time_s: 0.0,
        template_vertices: 10,
        template_triangles: 5,
        points: vec![truth::SurfacePoint {
            triangle: 1,
            bary: [0.2, 0.3, 0.5],
            nearest_vertex: 2,
        }],
    };
    truth::save(&p, &good).unwrap();
    assert_eq!(truth::load(&p).unwrap().points[0].triangle, 1);
    let mut bytes = std::fs::read(&p).unwrap();
    bytes.truncate(bytes.len() - 3);
    std::fs::write(&p, &bytes).unwrap();
    assert!(truth::load(&p).is_err());
}

#[test]
fn bad_parameters_are_refused() {
    let p = SimParams {
        fps: 0.0,
        ..Default::default()
    };
    assert!(Simulator::new(p).is_err());
    let p = SimParams {
        capture: CaptureParams {
            resolution: 2,
            ..Default::default()
        },
        ..Default::default()
    };
    assert!(Simulator::new(p).is_err());
}
