//! The evaluation runner end to end on a small generated shape: pairs are built, every
//! method runs and is scored, caches reuse eigensolves, and the table names every row.

use std::sync::Arc;

use hkt_track::eval::pairs::{PairKind, PairParams, Target};
use hkt_track::eval::runner::{evaluate_all, format_table, EvalParams};
use hkt_track::mesh::{norm, scale, shapes};
use hkt_track::spectrum::EigenParams;

/// A sphere with a few seeded smooth bumps: no symmetry, so every match has one answer.
fn bumpy() -> Arc<Target> {
    let mut m = shapes::icosphere(4);
    let bumps = [
        ([0.9, 0.3, 0.3], 0.5),
        ([-0.4, 0.8, 0.2], 0.35),
        ([0.1, -0.5, 0.85], 0.25),
        ([-0.6, -0.6, -0.5], 0.4),
    ];
    for p in &mut m.positions {
        let mut r = 1.0;
        for (c, h) in bumps {
            let c = scale(c, 1.0 / norm(c));
            let d = hkt_track::mesh::dist(*p, c);
            r += h * (-(d * d) / 0.08).exp();
        }
        *p = scale(*p, r);
    }
    Arc::new(Target {
        name: "bumpy".into(),
        mesh: m,
    })
}

#[test]
fn runner_scores_every_method_on_every_pair() {
    let t = bumpy();
    let p = PairParams::default();
    let pairs = vec![
        PairKind::Shuffle
            .build("shuffle", t.clone(), None, &p)
            .unwrap(),
        PairKind::Scale(2.0)
            .build("scale-2", t.clone(), None, &p)
            .unwrap(),
        PairKind::Noise.build("noise", t.clone(), None, &p).unwrap(),
    ];
    let params = EvalParams {
        eigen: EigenParams {
            k: 40,
            ..EigenParams::default()
        },
        ..EvalParams::default()
    };
    let report = evaluate_all(&pairs, &params);
    assert_eq!(report.pairs.len(), 3);
    // A (the target itself) is solved once for all three pairs: 1 + 3 eigensolves.
    assert_eq!(report.eigensolves.len(), 4);
    assert_eq!(report.pairs[0].eigen_ms[0], report.eigensolves[0].ms);
    assert_eq!(report.pairs[1].eigen_ms[0], 0.0);
    for pr in &report.pairs {
        assert!(pr.error.is_none(), "{}: {:?}", pr.pair, pr.error);
        let labels: Vec<&str> = pr.results.iter().map(|r| r.method.as_str()).collect();
        assert_eq!(labels, ["hkt", "hkt-1level", "hks-nn"]);
        for r in &pr.results {
            assert!(r.error.is_none(), "{} {}: {:?}", pr.pair, r.method, r.error);
            assert!(r.hks_ms > 0.0 && r.hkt_ms >= 0.0);
            assert_eq!(r.score.per_match_error.len(), r.score.matches);
        }
    }
    let table = format_table(&report);
    for name in ["shuffle", "scale-2", "noise", "hks-nn", "hkt-1level"] {
        assert!(table.contains(name), "table lacks {name}:\n{table}");
    }
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["pairs"].as_array().unwrap().len(), 3);
}
