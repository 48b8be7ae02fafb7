//! Metric definitions on hand-made matchings: a perfect matching has precision 1 and
//! Eq. 8 = 0; a mirrored one scores low; hallucinations and small offsets count as defined.

use hkt_track::eval::geodesic::GeodesicSolver;
use hkt_track::eval::metrics::{median, score_matching};
use hkt_track::eval::SurfacePoint;
use hkt_track::mesh::{dist, shapes, Mesh};

fn setup() -> (Mesh, GeodesicSolver, Vec<SurfacePoint>) {
    let m = shapes::icosphere(4);
    let s = GeodesicSolver::new(&m).unwrap();
    let truth = (0..m.vertex_count() as u32)
        .map(SurfacePoint::vertex)
        .collect();
    (m, s, truth)
}

fn nearest_vertex(m: &Mesh, p: [f64; 3]) -> usize {
    (0..m.vertex_count())
        .min_by(|&a, &b| dist(m.positions[a], p).total_cmp(&dist(m.positions[b], p)))
        .unwrap()
}

fn sample(m: &Mesh, count: usize) -> Vec<usize> {
    (0..count)
        .map(|i| (i * 97 + 5) % m.vertex_count())
        .collect()
}

#[test]
fn perfect_matching_is_perfect() {
    let (m, s, truth) = setup();
    let present = vec![true; m.vertex_count()];
    let matches: Vec<(usize, usize)> = sample(&m, 40).into_iter().map(|v| (v, v)).collect();
    let sc = score_matching(&matches, &truth, &truth, &present, &m, &s);
    assert_eq!(sc.matches, 40);
    assert_eq!(sc.correct_5, 40);
    assert_eq!(sc.precision_5, 1.0);
    assert_eq!(sc.precision_10, 1.0);
    assert_eq!(sc.hallucinated, 0);
    assert!(sc.eq8_mean < 1e-9, "eq8 {}", sc.eq8_mean);
    assert!(sc.geodesic_error_mean < 1e-9);
}

#[test]
fn mirrored_matching_scores_low() {
    let (m, s, truth) = setup();
    let present = vec![true; m.vertex_count()];
    // Mirror through the x = 0 plane, keeping only points well off the plane.
    let matches: Vec<(usize, usize)> = sample(&m, 200)
        .into_iter()
        .filter(|&v| m.positions[v][0].abs() > 0.3)
        .map(|v| {
            let p = m.positions[v];
            (v, nearest_vertex(&m, [-p[0], p[1], p[2]]))
        })
        .collect();
    assert!(matches.len() > 50);
    let sc = score_matching(&matches, &truth, &truth, &present, &m, &s);
    assert_eq!(sc.correct_5, 0);
    assert!(sc.precision_10 < 0.05);
    // sqrt(4 pi) = 3.54; the points are > 0.6 apart by chord, so errors are > 0.17.
    assert!(sc.geodesic_error_median > 0.15);
    // A mirror is an isometry, so Eq. 8 (a pure distortion measure) stays small: the
    // geodesic error is what catches flips.
    assert!(sc.eq8_mean < 1.0, "eq8 {}", sc.eq8_mean);
}

#[test]
fn random_matching_has_large_eq8() {
    let (m, s, truth) = setup();
    let present = vec![true; m.vertex_count()];
    let a = sample(&m, 60);
    let matches: Vec<(usize, usize)> = a
        .iter()
        .enumerate()
        .map(|(i, &v)| (v, a[(i * 17 + 11) % a.len()]))
        .collect();
    let sc = score_matching(&matches, &truth, &truth, &present, &m, &s);
    assert!(sc.precision_5 < 0.1);
    // Neighbours on A land far apart on B: many mean edge lengths of distortion.
    assert!(sc.eq8_mean > 5.0, "eq8 {}", sc.eq8_mean);
}

#[test]
fn one_edge_offsets_are_correct_and_hallucinations_counted() {
    let (m, s, truth) = setup();
    // Each match lands on a neighbour of the true vertex: about one mean edge (0.08 of
    // 3.54) away, under the 5 % radius of 0.177.
    let a = sample(&m, 30);
    let matches: Vec<(usize, usize)> = a
        .iter()
        .map(|&v| {
            let f = m.faces.iter().find(|f| f.contains(&(v as u32))).unwrap();
            let k = f.iter().position(|&x| x as usize == v).unwrap();
            (v, f[(k + 1) % 3] as usize)
        })
        .collect();
    let mut present = vec![true; m.vertex_count()];
    for &(v, _) in matches.iter().take(7) {
        present[v] = false;
    }
    let sc = score_matching(&matches, &truth, &truth, &present, &m, &s);
    assert_eq!(sc.correct_5, 30);
    assert_eq!(sc.hallucinated, 7);
    assert!((sc.hallucinated_share - 7.0 / 30.0).abs() < 1e-12);
    let e = m.mean_edge_length() / m.total_area().sqrt();
    assert!((sc.geodesic_error_median / e - 1.0).abs() < 0.25);
}

#[test]
fn surface_point_truth_and_bad_indices() {
    let (m, s, truth) = setup();
    let present = vec![true; m.vertex_count()];
    // B's truth on face centres: a match to the face containing A's point is within 5 %.
    let truth_b: Vec<SurfacePoint> = (0..m.face_count())
        .map(|f| SurfacePoint::on_face(&m, f, [1.0 / 3.0; 3]))
        .collect();
    let matches: Vec<(usize, usize)> = (0..20)
        .map(|f| (m.faces[f][0] as usize, f))
        .chain([(0, usize::MAX)])
        .collect();
    let sc = score_matching(&matches, &truth, &truth_b, &present, &m, &s);
    assert_eq!(sc.matches, 21);
    assert_eq!(sc.correct_5, 20);
    assert!(sc.per_match_error[20].is_infinite());
    assert_eq!(sc.hallucinated, 1);
}

#[test]
fn no_matches_is_not_a_panic() {
    let (m, s, truth) = setup();
    let sc = score_matching(&[], &truth, &truth, &[], &m, &s);
    assert_eq!(sc.matches, 0);
    assert_eq!(sc.precision_5, 0.0);
    assert!(sc.eq8_mean.is_nan());
    assert!(median(&[]).is_nan());
    assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
}
