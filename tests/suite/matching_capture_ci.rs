//! The matcher on two single-view depth captures (CI; the body ships with the binary, so
//! no ../shared is needed): the rest pose seen from the front against the dance pose seen
//! 35 degrees aside, with ground truth from the simulator. Guards the boundary-corrected
//! heat kernels, the growth from landmarks and the relocation: before them this pair gave 5
//! matches.

use hkt_track::eval::pairs::{build_pair, Library, PairParams};
use hkt_track::eval::runner::{EvalParams, Evaluator, MethodSpec};
use hkt_track::hkt::MatchParams;

#[test]
fn capture_pair_meets_precision_with_enough_matches() {
    let mut lib = Library::new(std::path::Path::new("/nonexistent: the body is embedded"));
    let pair = build_pair("partial-partial", &mut lib, &PairParams::default()).unwrap();
    let mut methods = MethodSpec::standard(&MatchParams::default());
    let unpolished = hkt_track::hkt::polish::PolishParams {
        radius: 0.0,
        ..Default::default()
    };
    methods.push(MethodSpec {
        label: "hkt-unrefined".into(),
        params: MatchParams {
            refine_radius: 0.0,
            polish: unpolished.clone(),
            ..MatchParams::default()
        },
    });
    methods.push(MethodSpec {
        label: "hkt-unpolished".into(),
        params: MatchParams {
            polish: unpolished,
            ..MatchParams::default()
        },
    });
    let params = EvalParams {
        methods,
        ..EvalParams::default()
    };
    let mut ev = Evaluator::new();
    let r = ev.evaluate(&pair, &params).unwrap();
    let by = |label: &str| {
        r.results
            .iter()
            .find(|m| m.method == label)
            .unwrap_or_else(|| panic!("no {label} result"))
    };
    let hkt = by("hkt");
    let nn = by("hks-nn");
    println!(
        "hkt {:?}\nhks-nn {:?}",
        (
            hkt.score.matches,
            hkt.score.precision_5,
            hkt.score.hallucinated_share
        ),
        (nn.score.matches, nn.score.precision_5)
    );
    assert!(hkt.error.is_none(), "{:?}", hkt.error);
    // Measured (2026-12-14): 24 matches, precision@5 % 1.00, none hallucinated; hks-nn 0.20.
    // With relocation (features of A located on B's vertices from the verified matches):
    // 36 matches at 0.97, none hallucinated (feature to feature alone: 28 at 0.96).
    // Neither capture has three cluster centres (the first eigenfunctions of an open scan
    // peak on its cut boundary), so there is no upper level and two-level is one-level
    // matching, at the one-level time (2026-12-15: 44 matches at 0.93, none
    // hallucinated; at the lower level's time without clusters it was 36 at 0.97; with
    // the refinement 44 at 0.98).
    let one = by("hkt-1level");
    assert_eq!(
        (hkt.score.matches, hkt.score.correct_5),
        (one.score.matches, one.score.correct_5)
    );
    assert!(hkt.score.matches >= 40, "{:?}", hkt.score.matches);
    assert!(hkt.score.precision_5 >= 0.95, "{}", hkt.score.precision_5);
    // The refinement (B ends moved to the best-agreeing vertex nearby), measured
    // 2026-12-15: Eq. 8 1.35 -> 0.87 mean edge lengths, 41 -> 43 of 44 within 5 %.
    // Its final check drops the matches whose nearest other matches disagree with their
    // end: the two with the largest errors (4.8 and 8.2 edges, the one beyond 5 %),
    // Eq. 8 0.87 -> 0.70, 42 matches all within 5 %.
    let raw = by("hkt-unrefined");
    println!(
        "refined eq8 {:.2} p5 {:.3} ({} matches); unrefined eq8 {:.2} p5 {:.3} ({})",
        hkt.score.eq8_mean,
        hkt.score.precision_5,
        hkt.score.matches,
        raw.score.eq8_mean,
        raw.score.precision_5,
        raw.score.matches
    );
    // The polishing (both ends moved to where the nearest other matches' distances agree
    // best), measured 2026-12-15: Eq. 8 0.70 -> 0.42, the same 42 matches, all within 5 %.
    let rough = by("hkt-unpolished");
    println!(
        "polished eq8 {:.2} p5 {:.3}; unpolished eq8 {:.2} p5 {:.3}",
        hkt.score.eq8_mean, hkt.score.precision_5, rough.score.eq8_mean, rough.score.precision_5
    );
    assert!(rough.score.eq8_mean <= 0.75, "{}", rough.score.eq8_mean);
    assert!(rough.score.eq8_mean < 0.6 * raw.score.eq8_mean);
    assert!(rough.score.correct_5 > raw.score.correct_5);
    assert_eq!(hkt.score.matches, rough.score.matches);
    assert!(hkt.score.eq8_mean <= 0.55, "{}", hkt.score.eq8_mean);
    assert!(hkt.score.eq8_mean < 0.8 * rough.score.eq8_mean);
    assert!(hkt.score.matches <= raw.score.matches);
    assert!(hkt.score.matches + 4 >= raw.score.matches);
    assert!(hkt.score.precision_5 >= 0.97, "{}", hkt.score.precision_5);
    assert!(hkt.score.hallucinated_share <= 0.05);
    assert!(nn.score.precision_5 < 0.5, "{}", nn.score.precision_5);
}

/// Complete body against single-view captures of it (rest pose and dance pose). Matched
/// directly, the tensor verifies only a handful of matches (the complete body's heat
/// reaches its back, which the capture never saw); through virtual scans of the complete
/// body (`hkt::views`) each becomes a partial-partial match. Measured 2026-12-15: direct
/// 5 / 4 matches; through views partial 44 at P@5 1.00, partial-pose 41 at 0.98, none
/// hallucinated (41 at 1.00 with the polishing); with the matches other directions agree
/// on and the direction the matches face (2026-12-24) 52 and 47 at 1.00, Eq. 8 0.56 and
/// 0.68.
#[test]
fn complete_vs_capture_through_virtual_scans() {
    let mut lib = Library::new(std::path::Path::new("/nonexistent: the body is embedded"));
    let direct = MatchParams {
        views: hkt_track::hkt::views::ViewParams {
            mode: hkt_track::hkt::views::ViewMode::Never,
            ..Default::default()
        },
        ..MatchParams::default()
    };
    let params = EvalParams::hkt_against("hkt-direct", direct);
    let mut ev = Evaluator::new();
    for name in ["partial", "partial-pose"] {
        let pair = build_pair(name, &mut lib, &PairParams::default()).unwrap();
        let r = ev.evaluate(&pair, &params).unwrap();
        let (v, d) = (&r.results[0], &r.results[1]);
        assert!(v.error.is_none(), "{:?}", v.error);
        assert!(d.error.is_none(), "{:?}", d.error);
        let (s, sd) = (&v.score, &d.score);
        println!(
            "{name}: through views {} matches, P@5 {:.2}, {} hallucinated, Eq. 8 {:.2}; direct {} matches",
            s.matches, s.precision_5, s.hallucinated, s.eq8_mean, sd.matches
        );
        let used = v.views.as_ref().expect("virtual scans used");
        assert!(
            used.tried >= 8 && used.best.matches - used.dropped + used.added == s.matches,
            "{used:?}"
        );
        assert!(d.views.is_none());
        // Matches the neighbouring directions agree on (8 and 6 in session 20; 4 and 6
        // with the feature floor of session 21).
        assert!(used.added >= 1, "{name}: {used:?}");
        assert!(s.matches >= 40, "{name}: {}", s.matches);
        assert!(s.precision_5 >= 0.9, "{name}: {}", s.precision_5);
        assert!(
            s.hallucinated_share <= 0.05,
            "{name}: {}",
            s.hallucinated_share
        );
        assert!(sd.matches * 4 <= s.matches, "{name}: direct {}", sd.matches);
        // Polished on the complete body (2026-12-15): Eq. 8 0.79 -> 0.40 and 1.09 -> 0.70.
        // With the steps after the search (2026-12-24) 0.56 and 0.68: on `partial` the
        // added matches (44 -> 52, all within 5 %) sit where the view saw less well.
        let eq8_max = if name == "partial" { 0.65 } else { 0.85 };
        assert!(s.eq8_mean <= eq8_max, "{name}: Eq. 8 {}", s.eq8_mean);
    }
}
