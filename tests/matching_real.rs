//! Real-data suite of the matcher (needs /work/shared/data; run with
//! `cargo test --release --test matching_real -- --ignored --nocapture`).

mod matching_util;
use hkt_track::hkt::{MatchParams, Method};
use matching_util::*;

const DATA: &str = "/work/shared/data";

fn report(
    name: &str,
    full: &hkt_track::mesh::Mesh,
    a: &hkt_track::mesh::Mesh,
    b: &hkt_track::mesh::Mesh,
    k: usize,
    p: &MatchParams,
) -> Score {
    let (sa, sb, m) = run_pair(a, b, k, p);
    let s = score(full, &sa, &sb, &m);
    println!(
        "{name}: V {} / {}, F {} / {}, matches {}, correct5 {}, p5 {:.3}, p10 {:.3}, hall {:.3}, err {:.4} | stats {:?}",
        a.vertex_count(), b.vertex_count(), sa.features.len(), sb.features.len(),
        s.matches, s.correct5, s.precision5, s.precision10, s.hallucinated, s.mean_error, m.stats
    );
    s
}

#[test]
#[ignore]
fn explore() {
    let name = std::env::var("MESH").unwrap_or("cgal/hand.off".into());
    let k: usize = std::env::var("K")
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(100);
    let full = load(&format!("{DATA}/{name}"));
    let view = [0.0, 0.0, -1.0];
    let part = shuffled(&scaled(&single_view(&full, view, 400), 1.7), 7);
    println!(
        "visible {:.3}",
        part.vertex_count() as f64 / full.vertex_count() as f64
    );
    for (lbl, method, one) in [
        ("hkt2", Method::Hkt, false),
        ("hkt1", Method::Hkt, true),
        ("nn", Method::HksNn, true),
    ] {
        let base: MatchParams =
            serde_json::from_str(&std::env::var("PARAMS").unwrap_or("{}".into())).unwrap();
        let p = MatchParams {
            method,
            one_level: one,
            ..base
        };
        report(&format!("{lbl} full->part"), &full, &full, &part, k, &p);
        report(&format!("{lbl} part->full"), &full, &part, &full, k, &p);
        report(
            &format!("{lbl} full->full"),
            &full,
            &full,
            &shuffled(&full, 3),
            k,
            &p,
        );
    }
}
