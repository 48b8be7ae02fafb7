//! The skinned body: rest pose reproduces the template, motions are smooth, periodic and
//! plausible (no torn or twisted limbs), everything deterministic.

use hkt_track::mesh::{dist, Mesh};
use hkt_track::simulate::{Body, Motion};

fn max_dev(a: &Mesh, b: &Mesh) -> f64 {
    a.positions
        .iter()
        .zip(&b.positions)
        .map(|(p, q)| dist(*p, *q))
        .fold(0.0, f64::max)
}

/// Edge length ratios posed / rest: (min, max, share outside [0.4, 2.5]).
fn stretch(rest: &Mesh, posed: &Mesh) -> (f64, f64, f64) {
    let (mut lo, mut hi, mut out, mut n) = (f64::INFINITY, 0.0f64, 0usize, 0usize);
    for f in &rest.faces {
        for k in 0..3 {
            let (a, b) = (f[k] as usize, f[(k + 1) % 3] as usize);
            let r = dist(posed.positions[a], posed.positions[b])
                / dist(rest.positions[a], rest.positions[b]).max(1e-12);
            lo = lo.min(r);
            hi = hi.max(r);
            n += 1;
            if !(0.4..=2.5).contains(&r) {
                out += 1;
            }
        }
    }
    (lo, hi, out as f64 / n as f64)
}

#[test]
fn embedded_body_is_the_makehuman_notoes_mesh() {
    let body = Body::default_body();
    let t = body.template();
    assert_eq!(t.vertex_count(), 12272);
    // 12250 quads and 40 triangles, fanned.
    assert_eq!(t.face_count(), 2 * 12250 + 40);
    let (lo, hi) = t.bounding_box().unwrap();
    assert!(
        (hi[1] - lo[1] - 1.666).abs() < 0.02,
        "height {}",
        hi[1] - lo[1]
    );
}

#[test]
fn rest_pose_reproduces_the_template() {
    let body = Body::default_body();
    let posed = body.pose(&Motion::Rest, 0.0);
    assert_eq!(posed.faces, body.template().faces);
    let d = max_dev(&posed, body.template());
    assert!(d < 1e-9, "rest pose moved a vertex by {d}");
}

#[test]
fn motions_move_the_body_without_tearing_it() {
    let body = Body::default_body();
    let rest = body.template();
    for motion in [Motion::Walk, Motion::Dance { seed: 3 }] {
        let mut moved = 0.0f64;
        for k in 0..12 {
            let t = k as f64 * 0.33;
            let posed = body.pose(&motion, t);
            moved = moved.max(max_dev(&posed, rest));
            // Linear blend skinning pinches armpits a little; a twisted or torn limb would
            // stretch many edges far more.
            let (lo, hi, share) = stretch(rest, &posed);
            assert!(lo > 0.05 && hi < 5.0 && share < 0.002, "{motion:?} at {t}s: edge length ratios {lo:.2}..{hi:.2}, {share} outside [0.4, 2.5]");
            // The body keeps its size: height stays plausible.
            let (a, b) = posed.bounding_box().unwrap();
            assert!(
                b[1] - a[1] > 1.2 && b[1] - a[1] < 2.4,
                "{motion:?}: height {}",
                b[1] - a[1]
            );
        }
        assert!(moved > 0.15, "{motion:?} hardly moves ({moved} m)");
    }
}

#[test]
fn motions_are_periodic_and_smooth() {
    let body = Body::default_body();
    for motion in [Motion::Walk, Motion::Dance { seed: 5 }] {
        let p = motion.period_s().unwrap();
        let a = body.pose(&motion, 0.3);
        let b = body.pose(&motion, 0.3 + p);
        assert!(
            max_dev(&a, &b) < 1e-6,
            "{motion:?} not periodic: {}",
            max_dev(&a, &b)
        );
        // One 30 fps step moves no vertex by more than a few centimetres.
        let c = body.pose(&motion, 0.3 + 1.0 / 30.0);
        let step = max_dev(&a, &c);
        assert!(
            step > 1e-4 && step < 0.08,
            "{motion:?}: step of {step} m in 1/30 s"
        );
    }
}

#[test]
fn walk_alternates_the_feet() {
    let body = Body::default_body();
    // Forward is +Z in the template frame; compare the feet's forward positions.
    let t = body.template();
    let left: Vec<usize> = (0..t.vertex_count())
        .filter(|&v| t.positions[v][1] < -0.75 && t.positions[v][0] > 0.05)
        .collect();
    let right: Vec<usize> = (0..t.vertex_count())
        .filter(|&v| t.positions[v][1] < -0.75 && t.positions[v][0] < -0.05)
        .collect();
    assert!(!left.is_empty() && !right.is_empty());
    let mean_z = |m: &Mesh, vs: &[usize]| {
        vs.iter().map(|&v| m.positions[v][2]).sum::<f64>() / vs.len() as f64
    };
    let period = Motion::Walk.period_s().unwrap();
    let lead: Vec<f64> = (0..8)
        .map(|k| {
            let m = body.pose(&Motion::Walk, k as f64 * period / 8.0);
            mean_z(&m, &left) - mean_z(&m, &right)
        })
        .collect();
    let (lo, hi) = lead
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    assert!(
        lo < -0.15 && hi > 0.15,
        "each foot must lead by a step in turn: {lead:?}"
    );
}

#[test]
fn posing_is_deterministic_and_the_dance_seed_matters() {
    let body = Body::default_body();
    let a = body.pose(&Motion::Dance { seed: 1 }, 1.0);
    let b = body.pose(&Motion::Dance { seed: 1 }, 1.0);
    assert_eq!(a, b);
    let c = body.pose(&Motion::Dance { seed: 2 }, 1.0);
    assert!(max_dev(&a, &c) > 0.05);
}

#[test]
fn template_numbering_matches_the_mesh_loader() {
    // Truth triangles index the template; anyone loading notoes.obj with mesh::io gets the
    // same vertices and the same fan triangles.
    let bytes = include_bytes!("../../data/makehuman/notoes.obj");
    let loaded = hkt_track::mesh::io::load_bytes(
        bytes,
        "notoes.obj".as_ref(),
        &hkt_track::mesh::io::LoadOptions::default(),
    )
    .unwrap();
    let body = Body::default_body();
    assert_eq!(loaded.mesh.faces, body.template().faces);
    assert_eq!(loaded.mesh.source_index, body.template().source_index);
    assert!(max_dev(&loaded.mesh, body.template()) < 1e-12);
}
