//! Real-data suite for the evaluation (run with `cargo test --release -- --ignored`):
//! needs `../shared/data` (james.obj, cgal/man.off). The body pairs use the MakeHuman body
//! embedded in the binary but are slow (12k-vertex eigensolves), so they live here too.

use std::path::Path;

use hkt_track::eval::geodesic::GeodesicSolver;
use hkt_track::eval::pairs::{build_pair, Library, PairParams};
use hkt_track::eval::runner::{evaluate_all, format_table, EvalParams};
use hkt_track::mesh::dist;

fn data() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data"))
}

#[test]
#[ignore = "real-data suite: needs ../shared/data"]
fn james_pair_has_consistent_truth_and_geodesics() {
    let mut lib = Library::new(data());
    let pair = build_pair("james", &mut lib, &PairParams::default()).unwrap();
    pair.check().unwrap();
    assert_eq!(pair.a.vertex_count(), pair.b.vertex_count());
    // The bend moved the scan but kept its connectivity.
    assert_eq!(pair.a.faces, pair.b.faces);
    let moved = (0..pair.a.vertex_count())
        .filter(|&v| {
            dist(pair.a.positions[v], pair.b.positions[v]) > 2.0 * pair.a.mean_edge_length()
        })
        .count();
    assert!(moved > pair.a.vertex_count() / 5);
    // Geodesics on the open, multi-component scan: symmetric to a few per cent.
    let g = GeodesicSolver::new(&pair.target.mesh).unwrap();
    let comp = g.components().to_vec();
    let (s, t) = (
        0usize,
        (1..comp.len()).rev().find(|&v| comp[v] == comp[0]).unwrap(),
    );
    let dst = g.distances_from(s)[t];
    let dts = g.distances_from(t)[s];
    assert!(dst.is_finite() && dst > 0.0);
    assert!((dst - dts).abs() / dst < 0.05, "{dst} vs {dts}");
}

#[test]
#[ignore = "real-data suite: needs ../shared/data"]
fn man_partial_sees_about_half() {
    let mut lib = Library::new(data());
    let pair = build_pair("man-partial", &mut lib, &PairParams::default()).unwrap();
    pair.check().unwrap();
    let share = pair.b.vertex_count() as f64 / pair.a.vertex_count() as f64;
    assert!((0.35..0.65).contains(&share), "visible share {share}");
    for (j, sp) in pair.truth_b.iter().enumerate() {
        assert!(dist(pair.b.positions[j], sp.position(&pair.target.mesh)) < 1e-12);
    }
}

#[test]
#[ignore = "real-data suite: slow (12k-vertex eigensolves)"]
fn eval_table_runs_and_guards_the_easy_pairs() {
    let mut lib = Library::new(data());
    let p = PairParams::default();
    let pairs: Vec<_> = ["pose", "partial", "scale-2", "shuffle", "james"]
        .iter()
        .map(|n| build_pair(n, &mut lib, &p).unwrap())
        .collect();
    // The partial capture sees roughly half the body (the paper's 10k vs 5.8k setting).
    assert!(
        (0.4..0.7).contains(&pairs[1].overlap()),
        "overlap {}",
        pairs[1].overlap()
    );
    let report = evaluate_all(&pairs, &EvalParams::default());
    println!("{}", format_table(&report));
    for pr in &report.pairs {
        assert!(pr.error.is_none(), "{}: {:?}", pr.pair, pr.error);
        assert_eq!(pr.results.len(), 3);
        for r in &pr.results {
            assert!(r.error.is_none(), "{} {}: {:?}", pr.pair, r.method, r.error);
            let s = &r.score;
            assert!((0.0..=1.0).contains(&s.precision_5));
            assert!(s.precision_10 >= s.precision_5);
            assert!(s.hallucinated <= s.matches);
        }
    }
    let get = |pair: &str, m: &str| {
        report
            .pairs
            .iter()
            .find(|p| p.pair == pair)
            .unwrap()
            .results
            .iter()
            .find(|r| r.method == m)
            .unwrap()
            .score
            .clone()
    };
    // Scale and vertex order must not matter (identical geometry otherwise).
    for pair in ["scale-2", "shuffle"] {
        let s = get(pair, "hkt");
        assert!(s.matches >= 20 && s.precision_5 >= 0.95, "{pair}: {s:?}");
    }
    // A rig pose change: HKT must stay precise and beat the HKS baseline.
    let hkt = get("pose", "hkt");
    let nn = get("pose", "hks-nn");
    assert!(hkt.precision_5 >= 0.8, "pose hkt {hkt:?}");
    assert!(hkt.precision_5 > nn.precision_5);
}

/// Complete CGAL meshes against depth captures of them, through virtual scans
/// (`hkt::views`, `hkt::agree`). Measured 2026-12-24 at the default seed: ranked by
/// score alone, the elephant's best direction held 13 matches from legs of the capture
/// to the other side's legs (32 at P@5 0.59; the consistency step dropped 12 of them, 25
/// at 0.96); ranked with the distortion of its matches, 258.8 degrees, 32 at 1.00. On
/// homer the direction the matches face scored higher, and the neighbouring directions
/// agreed on 3 more: 38 -> 45 at 1.00. With the floor of 50 features (session 21) the
/// elephant gets 43 at 1.00 and homer 45 at 1.00 from its best direction alone (none
/// added), so the agreement step is checked on the body pairs
/// (`tests/suite/matching_capture_ci.rs`) and in `hkt::agree`'s unit tests instead.
#[test]
#[ignore = "real-data suite: needs ../shared/data, virtual scans (about 30 s)"]
fn captures_of_cgal_meshes_through_virtual_scans() {
    use hkt_track::eval::runner::MethodSpec;
    use hkt_track::hkt::MatchParams;
    let mut lib = Library::new(data());
    let p = PairParams::default();
    let pairs: Vec<_> = ["capture:cgal/elephant.off", "capture:cgal/homer.off"]
        .iter()
        .map(|n| build_pair(n, &mut lib, &p).unwrap())
        .collect();
    let params = EvalParams {
        methods: vec![MethodSpec {
            label: "hkt".into(),
            params: MatchParams::default(),
        }],
        ..EvalParams::default()
    };
    let report = evaluate_all(&pairs, &params);
    println!("{}", format_table(&report));
    for pr in &report.pairs {
        assert!(pr.error.is_none(), "{}: {:?}", pr.pair, pr.error);
        let r = &pr.results[0];
        assert!(r.error.is_none(), "{}: {:?}", pr.pair, r.error);
        let v = r.views.as_ref().expect("virtual scans used");
        let s = &r.score;
        assert!(s.precision_5 >= 0.9, "{}: {s:?}", pr.pair);
        assert!(s.hallucinated_share <= 0.05, "{}: {s:?}", pr.pair);
        // Issue 3's count. The elephant's capture kept 44 features at the default
        // spacing (32 matches); with the floor of 50 features (`min_features`) it keeps
        // 52 (43 matches). Homer's capture: 43 features became 51 (45 matches).
        assert!(s.matches >= 40, "{v:?} {s:?}");
        if pr.pair.contains("elephant") {
            // Ranked by score alone, a direction with many of its matches on mirrored
            // legs could win (2026-12-24 with the sparser features: 292.5 degrees,
            // distortion 0.139, P@5 0.59); the direction chosen has matches that agree
            // with each other.
            let d = v.best.distortion.expect("a distortion");
            assert!(d < 0.1, "{v:?} {s:?}");
        }
    }
}

/// The CGAL man against the vertices of it that face a camera (`man-partial`), through
/// virtual scans. The search's best direction is 15 degrees off the true one, and its
/// matches carried a shift their neighbours share (a mean 1.9 mean edge lengths in one
/// direction), which polishing by distances cannot see: Eq. 8 0.87 before the surface
/// fit (2026-12-24), 0.18 with it, P@5 0.90 -> 0.98. Issue 3's targets are asserted.
#[test]
#[ignore = "real-data suite: needs ../shared/data, virtual scans (about 20 s)"]
fn man_partial_meets_the_partial_targets_with_the_surface_fit() {
    use hkt_track::hkt::MatchParams;
    let mut lib = Library::new(data());
    let pair = build_pair("man-partial", &mut lib, &PairParams::default()).unwrap();
    let mut off = MatchParams::default();
    off.views.surface_fit.radius = 0.0;
    let params = EvalParams::hkt_against("hkt-no-fit", off);
    let report = evaluate_all(&[pair], &params);
    println!("{}", format_table(&report));
    let pr = &report.pairs[0];
    assert!(pr.error.is_none(), "{:?}", pr.error);
    let (on, off) = (&pr.results[0], &pr.results[1]);
    assert!(on.views.is_some() && off.views.is_some());
    let (s, s0) = (&on.score, &off.score);
    assert!(s.matches >= 40, "{s:?}");
    assert!(s.precision_5 >= 0.9, "{s:?}");
    assert!(s.hallucinated_share <= 0.05, "{s:?}");
    assert!(s.eq8_mean <= 0.7, "{s:?}");
    // The fit moves ends only: the same matches, nearer their true points.
    assert_eq!(s.matches, s0.matches);
    assert!(
        s.geodesic_error_mean < 0.5 * s0.geodesic_error_mean,
        "{s:?} {s0:?}"
    );
}
