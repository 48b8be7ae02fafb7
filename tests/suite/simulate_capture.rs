//! The depth camera: ground truth lies on the posed body, frames are open meshes of the
//! expected size with a boundary, options do what they say, seeds make it repeatable.

use hkt_track::mesh::{dist, norm, sub, topology};
use hkt_track::simulate::{capture, Body, CaptureParams, Motion, SimParams, Simulator};

#[test]
fn each_vertex_lies_on_its_stated_surface_point() {
    let sim = Simulator::new(SimParams {
        motion: Motion::Dance { seed: 4 },
        ..Default::default()
    })
    .unwrap();
    for i in [0, 17] {
        let f = sim.frame(i);
        let m = &f.capture.mesh;
        assert_eq!(f.capture.truth.len(), m.vertex_count());
        let tol = 1e-9;
        let mut worst = 0.0f64;
        for (v, sp) in f.capture.truth.iter().enumerate() {
            assert!((sp.bary.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            assert!(sp.bary.iter().all(|&b| b >= -1e-9));
            worst = worst.max(dist(sp.on(&f.posed), m.positions[v]));
            // The nearest template vertex is one of the triangle's corners.
            assert!(f.posed.faces[sp.triangle as usize].contains(&sp.nearest_vertex));
        }
        assert!(
            worst < tol,
            "frame {i}: a vertex is {worst} m off its truth point"
        );
    }
}

#[test]
fn capture_is_an_open_partial_scan_of_about_ten_thousand_vertices() {
    let sim = Simulator::new(SimParams {
        motion: Motion::Walk,
        ..Default::default()
    })
    .unwrap();
    let f = sim.frame(5);
    let m = &f.capture.mesh;
    let n = m.vertex_count();
    assert!(
        (8_000..=13_000).contains(&n),
        "{n} vertices at the default resolution"
    );
    let boundary = topology::boundary_edges(m).len();
    assert!(
        boundary > 200,
        "an open scan has a long boundary, got {boundary} edges"
    );
    assert!(topology::non_manifold_edges(m).is_empty());
    // A single view sees the front only: the captured points cover under 2/3 of the
    // body's triangles.
    let mut seen = std::collections::HashSet::new();
    for sp in &f.capture.truth {
        seen.insert(sp.triangle);
    }
    assert!(seen.len() < f.posed.face_count() * 2 / 3);
    // Faces wind counter-clockwise as seen from the camera.
    let toward = m
        .faces
        .iter()
        .enumerate()
        .filter(|(k, _)| {
            let c = m.corners(*k);
            let n = m.face_normal_scaled(*k);
            hkt_track::mesh::dot(n, sub(f.camera.eye, c[0])) > 0.0
        })
        .count();
    assert!(toward as f64 > 0.99 * m.face_count() as f64);
}

#[test]
fn seed_makes_noise_and_holes_repeatable() {
    let body = Body::default_body();
    let posed = body.pose(&Motion::Dance { seed: 0 }, 0.7);
    let cam = SimParams::default().camera(0);
    let p = CaptureParams {
        noise_edge: 0.2,
        holes: 6,
        ..Default::default()
    };
    let a = capture(&posed, &cam, &p, 11);
    let b = capture(&posed, &cam, &p, 11);
    assert_eq!(a.mesh, b.mesh);
    assert_eq!(a.truth, b.truth);
    let c = capture(&posed, &cam, &p, 12);
    assert_ne!(a.mesh.positions, c.mesh.positions);
}

#[test]
fn noise_holes_and_scale_do_what_they_say() {
    let body = Body::default_body();
    let posed = body.pose(&Motion::Walk, 0.4);
    let cam = SimParams::default().camera(0);
    let clean = capture(&posed, &cam, &CaptureParams::default(), 1);
    let edge = clean.mesh.mean_edge_length();

    // Noise: same pixels, moved along the view ray by about sigma = 0.3 edge lengths.
    let noisy = capture(
        &posed,
        &cam,
        &CaptureParams {
            noise_edge: 0.3,
            ..Default::default()
        },
        1,
    );
    assert_eq!(noisy.mesh.faces, clean.mesh.faces);
    let mut sq = 0.0;
    for (p, q) in noisy.mesh.positions.iter().zip(&clean.mesh.positions) {
        let d = sub(*p, *q);
        let ray = sub(*q, cam.eye);
        // Along the ray: the displacement is parallel to it.
        let c = hkt_track::mesh::cross(d, ray);
        assert!(norm(c) <= 1e-9 * norm(ray).max(1.0) + 1e-6 * norm(d) * norm(ray));
        sq += hkt_track::mesh::dot(d, d);
    }
    let rms = (sq / noisy.mesh.vertex_count() as f64).sqrt();
    assert!(
        (rms / (0.3 * edge) - 1.0).abs() < 0.1,
        "rms {rms} vs sigma {}",
        0.3 * edge
    );

    // Holes remove vertices and add boundary.
    let holed = capture(
        &posed,
        &cam,
        &CaptureParams {
            holes: 8,
            ..Default::default()
        },
        1,
    );
    assert!(holed.mesh.vertex_count() < clean.mesh.vertex_count() - 100);
    assert!(
        topology::boundary_edges(&holed.mesh).len() > topology::boundary_edges(&clean.mesh).len()
    );

    // Scale multiplies coordinates; truth stays on the unscaled body.
    let big = capture(
        &posed,
        &cam,
        &CaptureParams {
            scale: 10.0,
            ..Default::default()
        },
        1,
    );
    assert_eq!(big.truth, clean.truth);
    for (p, q) in big.mesh.positions.iter().zip(&clean.mesh.positions) {
        assert!(dist(*p, [10.0 * q[0], 10.0 * q[1], 10.0 * q[2]]) < 1e-9);
    }
}

#[test]
fn orbiting_camera_sees_another_side() {
    let sim = Simulator::new(SimParams {
        motion: Motion::Rest,
        orbit_deg_per_frame: 90.0,
        ..Default::default()
    })
    .unwrap();
    let front = sim.frame(0);
    let back = sim.frame(2);
    let fs: std::collections::HashSet<u32> = front
        .capture
        .truth
        .iter()
        .map(|s| s.nearest_vertex)
        .collect();
    let shared = back
        .capture
        .truth
        .iter()
        .filter(|s| fs.contains(&s.nearest_vertex))
        .count();
    assert!(
        (shared as f64) < 0.2 * back.capture.truth.len() as f64,
        "front and back views share {shared} points"
    );
}
