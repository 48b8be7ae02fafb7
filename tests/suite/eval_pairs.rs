//! The pair builders' ground truth is consistent: every shape vertex maps to the target
//! vertex it was made from, `present_a` says exactly which A points survive in B, and the
//! virtual camera sees about half of a convex body and hides what is occluded.

use std::sync::Arc;

use hkt_track::eval::pairs::{PairKind, PairParams, Target};
use hkt_track::eval::perturb::{self, ViewParams};
use hkt_track::mesh::{dist, dot, shapes, Mesh};

fn target() -> Arc<Target> {
    // An ellipsoid-ish blob, longer along y so that the bend and view axes are defined.
    let mut m = shapes::icosphere(4);
    for p in &mut m.positions {
        p[1] *= 2.0;
    }
    Arc::new(Target {
        name: "blob".into(),
        mesh: m,
    })
}

fn pos_of(t: &Target, sp: &hkt_track::eval::SurfacePoint) -> [f64; 3] {
    sp.position(&t.mesh)
}

#[test]
fn partial_truth_points_at_the_same_positions() {
    let t = target();
    let pair = PairKind::Partial
        .build("partial", t.clone(), None, &PairParams::default())
        .unwrap();
    pair.check().unwrap();
    assert_eq!(pair.a.vertex_count(), t.mesh.vertex_count());
    let frac = pair.b.vertex_count() as f64 / t.mesh.vertex_count() as f64;
    assert!((0.40..0.60).contains(&frac), "visible share {frac}");
    for (j, sp) in pair.truth_b.iter().enumerate() {
        assert!(dist(pair.b.positions[j], pos_of(&t, sp)) < 1e-12);
    }
    // present_a is exactly "some B vertex maps to this target vertex".
    let mut hit = vec![false; t.mesh.vertex_count()];
    for sp in &pair.truth_b {
        hit[sp.verts[0] as usize] = true;
    }
    assert_eq!(hit, pair.present_a);
    assert!((pair.overlap() - frac).abs() < 1e-12);
    // Everything seen faces the camera (which looks along -z).
    let normals = t.mesh.vertex_normals();
    for sp in &pair.truth_b {
        assert!(dot(normals[sp.verts[0] as usize], [0.0, 0.0, -1.0]) < 0.0);
    }
}

#[test]
fn partial_of_deformed_maps_to_rest_vertices() {
    let t = target();
    let params = PairParams::default();
    let bent = perturb::bend(&t.mesh, &params.bend);
    let pair = PairKind::PartialDeformed
        .build("partial-pose", t.clone(), Some((&bent, "bent")), &params)
        .unwrap();
    for (j, sp) in pair.truth_b.iter().enumerate() {
        let v = sp.verts[0] as usize;
        assert!(dist(pair.b.positions[j], bent.positions[v]) < 1e-12);
    }
    // The bend really moved the upper part.
    let moved = (0..t.mesh.vertex_count())
        .filter(|&v| dist(bent.positions[v], t.mesh.positions[v]) > 0.1)
        .count();
    assert!(
        moved > t.mesh.vertex_count() / 5,
        "only {moved} vertices moved"
    );
}

#[test]
fn partial_partial_overlap_is_partial() {
    let t = target();
    let pair = PairKind::PartialPartial
        .build("partial-partial", t.clone(), None, &PairParams::default())
        .unwrap();
    pair.check().unwrap();
    let ov = pair.overlap();
    assert!(ov > 0.5 && ov < 0.99, "overlap {ov}");
    // A present A vertex's target vertex appears among B's truth, an absent one does not.
    let in_b: std::collections::HashSet<u32> = pair.truth_b.iter().map(|s| s.verts[0]).collect();
    for (i, sp) in pair.truth_a.iter().enumerate() {
        assert_eq!(in_b.contains(&sp.verts[0]), pair.present_a[i]);
    }
}

#[test]
fn occluded_vertices_are_not_seen() {
    // Two spheres one behind the other along the view direction: the rear one is mostly
    // hidden behind the front one.
    let front = shapes::icosphere(3);
    let back = shapes::translated(&front, [0.0, 0.0, -3.0]);
    let both: Mesh = shapes::union(&[front.clone(), back]);
    let view = ViewParams {
        direction: Some([0.0, 0.0, -1.0]),
        ..ViewParams::default()
    };
    let vis = perturb::visible_vertices(&both, &view);
    let n = front.vertex_count();
    let front_seen = vis[..n].iter().filter(|&&v| v).count();
    let back_seen = vis[n..].iter().filter(|&&v| v).count();
    assert!(front_seen > n * 2 / 5, "front {front_seen} of {n}");
    // The rear sphere's front-facing cap is the same size, but it sits in the shadow.
    assert!(back_seen < n / 20, "rear sphere shows {back_seen} of {n}");
}

#[test]
fn noise_scale_shuffle_holes_keep_their_truth() {
    let t = target();
    let params = PairParams::default();
    let h = t.mesh.mean_edge_length();

    let noise = PairKind::Noise
        .build("noise", t.clone(), None, &params)
        .unwrap();
    let mut sq = 0.0;
    for (j, sp) in noise.truth_b.iter().enumerate() {
        sq += dist(noise.b.positions[j], pos_of(&t, sp)).powi(2);
    }
    let rms = (sq / noise.b.vertex_count() as f64).sqrt();
    // 3D isotropic noise of sigma per coordinate: rms displacement sqrt(3) sigma.
    let expect = 3f64.sqrt() * 0.1 * h;
    assert!((rms / expect - 1.0).abs() < 0.1, "rms {rms} vs {expect}");

    let s2 = PairKind::Scale(2.0)
        .build("scale-2", t.clone(), None, &params)
        .unwrap();
    assert!((s2.b.total_area() / t.mesh.total_area() - 4.0).abs() < 1e-9);

    let sh = PairKind::Shuffle
        .build("shuffle", t.clone(), None, &params)
        .unwrap();
    let mut moved = 0;
    for (j, sp) in sh.truth_b.iter().enumerate() {
        assert!(dist(sh.b.positions[j], pos_of(&t, sp)) < 1e-12);
        if sp.verts[0] as usize != j {
            moved += 1;
        }
    }
    assert!(moved > sh.b.vertex_count() * 9 / 10);
    assert!((sh.b.total_area() - t.mesh.total_area()).abs() < 1e-9);

    let holes = PairKind::Holes
        .build("holes", t.clone(), None, &params)
        .unwrap();
    let lost = holes.present_a.iter().filter(|&&p| !p).count();
    assert!(lost > 0 && lost < t.mesh.vertex_count() / 5, "lost {lost}");
    for (j, sp) in holes.truth_b.iter().enumerate() {
        assert!(dist(holes.b.positions[j], pos_of(&t, sp)) < 1e-12);
    }
}

#[test]
fn builders_are_deterministic() {
    let t = target();
    let p = PairParams::default();
    let a = PairKind::Holes.build("holes", t.clone(), None, &p).unwrap();
    let b = PairKind::Holes.build("holes", t.clone(), None, &p).unwrap();
    assert_eq!(a.b, b.b);
    let other = PairParams { seed: 7, ..p };
    let c = PairKind::Holes.build("holes", t, None, &other).unwrap();
    assert_ne!(a.b, c.b);
}

/// `capture:MESH` and `partial:MESH` build pairs from any mesh file: the capture's truth
/// points lie on the target within depth noise, the capture sees less than the whole
/// surface, and `partial:` is the `Partial` kind on that file.
#[test]
fn any_mesh_file_makes_capture_and_partial_pairs() {
    use hkt_track::eval::pairs::{build_pair, Library};
    let dir = std::env::temp_dir().join(format!("hkt-pairs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("blob.obj");
    hkt_track::mesh::io::save_obj(&path, &target().mesh, None).unwrap();
    let mut lib = Library::new(&dir);
    let pair = build_pair("capture:blob.obj", &mut lib, &PairParams::default()).unwrap();
    let edge = pair.b.mean_edge_length();
    assert!(pair.b.vertex_count() > 1000, "{}", pair.b.vertex_count());
    assert!(pair.b.total_area() < 0.7 * pair.a.total_area());
    let worst = (0..pair.b.vertex_count())
        .map(|v| dist(pos_of(&pair.target, &pair.truth_b[v]), pair.b.positions[v]))
        .fold(0.0, f64::max);
    // Noise of 5 % of an edge, 4 sigma at most in practice.
    assert!(worst < 0.5 * edge, "worst {worst}, edge {edge}");
    let part = build_pair("partial:blob.obj", &mut lib, &PairParams::default()).unwrap();
    assert!(part.b.vertex_count() < part.a.vertex_count());
    let err = build_pair("capture:missing.obj", &mut lib, &PairParams::default());
    assert!(err.is_err());
    std::fs::remove_dir_all(&dir).ok();
}
