//! Matcher tests that run everywhere (no /work/shared needed): the CC0 CGAL hand in
//! `tests/data/hand.off` against partial, shuffled, rescaled and mirrored copies of
//! itself, ground truth by `source_index`; plus a planted-solution test of the tensor
//! machinery on synthetic points. Seeded and deterministic.

use crate::matching_util::*;
use hkt_track::hkt::{self, points::PointSet, tensor, MatchParams, Method};
use hkt_track::mesh::Mesh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const K: usize = 100;

fn hand() -> Mesh {
    load(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/hand.off"))
}

/// ~57 % of the hand's area: a half-space cut, shuffled and scaled by 1.7.
fn hand_partial(full: &Mesh) -> Mesh {
    let (lo, hi) = full.bounding_box().unwrap();
    let ext = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
    shuffled(
        &scaled(&half_space(full, [0.0, 0.0, 1.0], -0.1 * ext), 1.7),
        7,
    )
}

#[test]
fn full_to_full_shuffled_and_scaled_is_exact() {
    let full = hand();
    let b = shuffled(&scaled(&full, 2.0), 11);
    let (sa, sb, m) = run_pair(&full, &b, K, &MatchParams::default());
    let s = score(&full, &sa, &sb, &m);
    assert!(s.matches >= 20, "{s:?}");
    assert!(s.precision5 >= 0.97, "{s:?}");
    assert!(m.matches.iter().all(|x| (0.0..=1.0).contains(&x.score)));
}

#[test]
fn partial_pair_precision_and_baseline() {
    let full = hand();
    let part = hand_partial(&full);
    let vis = part.total_area() / (1.7f64.powi(2) * full.total_area());
    assert!((0.5..0.65).contains(&vis), "visible area share {vis}");
    let (sa, sb, m) = run_pair(&full, &part, K, &MatchParams::default());
    let s = score(&full, &sa, &sb, &m);
    let nn = MatchParams {
        method: Method::HksNn,
        ..MatchParams::default()
    };
    let mn = hkt::match_shapes(&sa, &sb, &nn).unwrap();
    let sn = score(&full, &sa, &sb, &mn);
    println!("hkt {s:?}\nhks-nn {sn:?}");
    // Regression guard on a small real partial pair: HKT is precise, leaves the
    // unmatched half of the complete hand out, and beats the HKS baseline clearly.
    assert!(s.matches >= 12, "{s:?}");
    assert!(s.precision5 >= 0.9, "{s:?}");
    assert!(s.hallucinated <= 0.05, "{s:?}");
    assert!(sn.precision5 < s.precision5 - 0.3, "hkt {s:?} vs nn {sn:?}");
}

#[test]
fn deterministic_and_symmetric() {
    let full = hand();
    let part = hand_partial(&full);
    let p = MatchParams::default();
    let (sa, sb, m1) = run_pair(&full, &part, K, &p);
    let m2 = hkt::match_shapes(&sa, &sb, &p).unwrap();
    assert_eq!(m1.matches, m2.matches);
    // Feature to feature the matcher is symmetric (relocation, the last step, locates A's
    // features on B and is directed by design).
    let f1 = hkt::match_features(&sa, &sb, &p).unwrap();
    let back = hkt::match_features(&sb, &sa, &p).unwrap();
    let mut fwd: Vec<(usize, usize)> = f1.matches.iter().map(|x| (x.a, x.b)).collect();
    let mut rev: Vec<(usize, usize)> = back.matches.iter().map(|x| (x.b, x.a)).collect();
    fwd.sort_unstable();
    rev.sort_unstable();
    assert_eq!(fwd, rev);
}

/// A uniform scale of either scan by 0.5x .. 2x changes nothing: every quantity is
/// area-normalised. (Compares file-numbered matches, so it also covers the shuffle.)
#[test]
fn scale_invariance() {
    let full = hand();
    let part = hand_partial(&full);
    let p = MatchParams::default();
    let key = |a: &Mesh, b: &Mesh| {
        let (sa, sb, m) = run_pair(a, b, K, &p);
        let mut v: Vec<(u32, u32)> = m
            .matches
            .iter()
            .map(|x| (sa.mesh.source_index[x.a], sb.mesh.source_index[x.b]))
            .collect();
        v.sort_unstable();
        v
    };
    let base = key(&full, &part);
    assert!(base.len() >= 12);
    for (sa, sb) in [(0.5, 1.0), (2.0, 1.0), (1.0, 0.5), (1.0, 2.0)] {
        let got = key(&scaled(&full, sa), &scaled(&part, sb));
        let same = got.iter().filter(|x| base.contains(x)).count();
        assert!(
            same as f64 >= 0.9 * base.len() as f64 && got.len() <= base.len() + 2,
            "scale {sa} / {sb}: {same} of {} kept, {} matches",
            base.len(),
            got.len()
        );
    }
}

/// The angles of a triangle equal those of its mirror image, so plain HKT accepts the
/// mirror image of a shape as the shape itself (a left-right flip on a body). The
/// orientation-aware tensor must reject it, while still matching the true copy.
#[test]
fn mirror_images_are_rejected_with_orientation() {
    let full = hand();
    let mirror = shuffled(&mirrored(&full), 5);
    let copy = shuffled(&full, 5);
    let plain = MatchParams {
        orientation_weight: 0.0,
        ..MatchParams::default()
    };
    let aware = MatchParams::default();
    let (sa, sb, m_plain) = run_pair(&full, &mirror, K, &plain);
    let s_plain = score(&full, &sa, &sb, &m_plain);
    let (sa, sb, m_aware) = run_pair(&full, &mirror, K, &aware);
    let s_aware = score(&full, &sa, &sb, &m_aware);
    let (sa, sb, m_copy) = run_pair(&full, &copy, K, &aware);
    let s_copy = score(&full, &sa, &sb, &m_copy);
    println!(
        "plain on mirror {s_plain:?}\naware on mirror {s_aware:?} {:?}\naware on copy {s_copy:?}",
        m_aware.stats
    );
    // Plain HKT matches the mirror image as if it were the shape (a flip).
    assert!(
        s_plain.matches >= 20 && s_plain.precision5 >= 0.9,
        "{s_plain:?}"
    );
    // Orientation-aware HKT keeps few matches on the mirror image, and few of those
    // follow the mirror correspondence (the flip is gone; what is left are small
    // near-symmetric pieces of the fist)...
    assert!(
        (s_aware.matches as f64) <= 0.2 * s_plain.matches as f64,
        "{s_aware:?}"
    );
    assert!(
        (s_aware.correct5 as f64) <= 0.15 * s_plain.correct5 as f64,
        "{s_aware:?}"
    );
    // ... and everything on the true copy.
    assert!(
        s_copy.matches >= 20 && s_copy.precision5 >= 0.97,
        "{s_copy:?}"
    );
}

#[test]
fn bad_spectrum_is_a_typed_error() {
    let full = hand();
    let s = spectrum_of(&hkt_track::mesh::shapes::icosphere(2), 10);
    let err = hkt::prepare_shape(full, s, &MatchParams::default()).unwrap_err();
    assert!(matches!(err, hkt::MatchError::BadSpectrum(_)), "{err}");
}

/// Planted solution: 40 points in the plane with descriptors; B is a rotated, scaled
/// copy of 30 of them plus 10 unrelated points. The tensor, power iteration,
/// discretisation and pruning must recover the 30 and leave A's 10 extra points out.
#[test]
fn planted_matching_is_recovered() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = 40;
    let pts: Vec<[f64; 3]> = (0..n)
        .map(|_| [rng.gen_range(0.0..1.0), rng.gen_range(0.0..1.0), 0.0])
        .collect();
    let desc: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..8).map(|_| rng.gen_range(0.0..1.0)).collect())
        .collect();
    let (c, s) = (0.6f64.cos(), 0.6f64.sin());
    let mut b_pts = Vec::new();
    let mut b_desc = Vec::new();
    for i in 0..30 {
        let p = pts[i];
        b_pts.push([
            1.3 * (c * p[0] - s * p[1]),
            1.3 * (s * p[0] + c * p[1]),
            0.0,
        ]);
        b_desc.push(
            desc[i]
                .iter()
                .map(|x| x + rng.gen_range(-0.05..0.05))
                .collect(),
        );
    }
    for _ in 0..10 {
        b_pts.push([rng.gen_range(0.0..1.3), rng.gen_range(0.0..1.3), 0.0]);
        b_desc.push((0..8).map(|_| rng.gen_range(0.0..1.0)).collect());
    }
    let make = |p: &[[f64; 3]], d: &[Vec<f64>]| {
        let m = p.len();
        let mut dist = vec![0.0; m * m];
        for i in 0..m {
            for j in 0..m {
                dist[i * m + j] = hkt_track::mesh::dist(p[i], p[j]);
            }
        }
        PointSet {
            vertices: (0..m).collect(),
            desc: d.concat(),
            nt: 8,
            core: 0..8,
            limit: vec![8; m],
            slide: false,
            phi: Vec::new(),
            lambda: Vec::new(),
            pos: p.to_vec(),
            normals: vec![[0.0, 0.0, 1.0]; m],
            dist,
            tau: 1.0,
        }
    };
    let a = make(&pts, &desc);
    let b = make(&b_pts, &b_desc);
    let lists = tensor::nearest_candidates(&a, &b, 6, 0, |_, _| true);
    let cand = tensor::Candidates::from_lists(&lists);
    let tp = tensor::TensorParams {
        triangles_per_point: 64,
        keep: 4,
        orientation_weight: 1.0,
        iterations: 50,
        tol: 1e-7,
    };
    let tris = tensor::sample_triangles(&a, &vec![true; n], 64, &mut rng);
    let t = tensor::build(&a, &b, &cand, &tris, &tp);
    let (v, _) = tensor::power_iteration(&t, &cand, &tp);
    let disc = tensor::discretise(&v, &cand, 0.2);
    let ver = tensor::Verifier::new(&a, &b, t.sigma, 1.0);
    let kept = ver.prune(&disc, 0.5, 3);
    let correct = kept.iter().filter(|m| m.0 < 30 && m.0 == m.1).count();
    assert!(correct >= 27, "{correct} correct of {}", kept.len());
    assert!(kept.len() - correct <= 1, "{kept:?}");
}
