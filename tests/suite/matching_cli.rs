//! `hkt-track match` end to end (CI; the body ships in the repo): the complete MakeHuman
//! body against one simulated depth capture of it goes through virtual scans, and the JSON
//! names vertices of the two input files; `--no-views` matches directly.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_hkt-track");

fn body() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/makehuman/notoes.obj")
}

fn run_match(a: &Path, b: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let st = Command::new(BIN)
        .arg("match")
        .arg(a)
        .arg(b)
        .arg("--out")
        .arg(out)
        .args(["--k", "100"])
        .args(extra)
        .status()
        .unwrap();
    assert!(st.success());
    serde_json::from_slice(&std::fs::read(out).unwrap()).unwrap()
}

/// One simulated depth capture of the body (`DIR/frames/frame_0000.ply`).
fn simulate_one_capture(dir: &Path) -> PathBuf {
    let frames = dir.join("frames");
    let st = Command::new(BIN)
        .args(["simulate", "--frames", "1", "--fast", "--out"])
        .arg(&frames)
        .status()
        .unwrap();
    assert!(st.success());
    frames.join("frame_0000.ply")
}

#[test]
fn complete_body_against_a_capture_goes_through_virtual_scans() {
    let dir = std::env::temp_dir().join(format!("hkt-match-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let capture = simulate_one_capture(&dir);

    let v = run_match(&body(), &capture, &dir.join("views.json"), &[]);
    // The feature floor of a pairwise match is spelled out, not `null`.
    assert_eq!(
        v["params"]["match"]["features"]["min_features"], 50,
        "{}",
        v["params"]
    );
    let views = &v["views"];
    assert_eq!(views["complete"], "a", "{views}");
    assert_eq!(views["used"], true, "{views}");
    assert!(views["tried"].as_array().unwrap().len() >= 8);
    let matches = v["matches"].as_array().unwrap();
    // The best direction's matches, less those dropped as inconsistent, plus those the
    // other directions agree on.
    let count = |k: &str| views[k].as_u64().unwrap_or_else(|| panic!("{k}: {views}"));
    assert_eq!(
        views["best"]["matches"].as_u64().unwrap() - count("dropped") + count("added"),
        matches.len() as u64,
        "{views}"
    );
    let features: Vec<u64> = v["a"]["features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    let (fa, fb) = (
        v["a"]["file_vertices"].as_u64().unwrap(),
        v["b"]["file_vertices"].as_u64().unwrap(),
    );
    assert!(matches.len() >= 30, "{} matches", matches.len());
    let mut at_features = 0;
    for m in matches {
        let (a, b) = (m["a"].as_u64().unwrap(), m["b"].as_u64().unwrap());
        assert!(a < fa && b < fb, "{m}");
        at_features += usize::from(features.contains(&a));
        let s = m["score"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&s));
    }
    // The complete side's ends are its vertices under the best scan's features, moved by
    // the polishing (`hkt::polish`, up to 3 mean edge lengths, before and after the fit)
    // and the surface fit (`hkt::surface_fit`, up to 12): every end lies within 18 mean
    // edge lengths of a feature (2026-12-24: 16 of 50 still at one, all within 10.5).
    let loaded = hkt_track::mesh::io::load(&body()).unwrap();
    let at_file: std::collections::HashMap<u64, [f64; 3]> = loaded
        .mesh
        .source_index
        .iter()
        .zip(&loaded.mesh.positions)
        .map(|(&f, &p)| (f as u64, p))
        .collect();
    let edge = loaded.mesh.mean_edge_length();
    let farthest = matches
        .iter()
        .map(|m| {
            let p = at_file[&m["a"].as_u64().unwrap()];
            features
                .iter()
                .map(|f| hkt_track::mesh::dist(p, at_file[f]))
                .fold(f64::INFINITY, f64::min)
                / edge
        })
        .fold(0.0, f64::max);
    let fitted = v["stats"]["surface_fitted"].as_u64().unwrap();
    println!(
        "{at_features} of {} A ends at features, all within {farthest:.1} edges of one; {fitted} moved by the surface fit",
        matches.len()
    );
    assert!(farthest <= 18.0, "{farthest}");
    assert!(fitted > 0 && at_features < matches.len(), "{}", v["stats"]);
    assert!(v["timings_ms"]["views"].as_f64().unwrap() > 0.0);

    let d = run_match(&body(), &capture, &dir.join("direct.json"), &["--no-views"]);
    assert!(d["views"].is_null());
    let direct = d["matches"].as_array().unwrap().len();
    assert!(direct * 3 <= matches.len(), "direct {direct}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `--simplify`: both scans brought down to a third of their vertices (each its own
/// subset: the second file is the first with its vertices in another order), and the
/// matches still name vertices of the input files: their two ends lie at the same place.
#[test]
fn simplified_scans_still_name_file_vertices() {
    use hkt_track::mesh::io::{load, save_ply};
    use hkt_track::mesh::Mesh;
    let dir = std::env::temp_dir().join(format!("hkt-match-simplify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let a_path = simulate_one_capture(&dir);
    let a = load(&a_path).unwrap();
    let shuffled = crate::matching_util::shuffled(&a.mesh, 11);
    let b_path = dir.join("shuffled.ply");
    save_ply(
        &b_path,
        &Mesh::new(shuffled.positions, shuffled.faces),
        None,
    )
    .unwrap();
    let b = load(&b_path).unwrap();
    let n = a.mesh.vertex_count();
    let target = n / 3;
    let target_arg = target.to_string();
    let v = run_match(
        &a_path,
        &b_path,
        &dir.join("simplified.json"),
        &["--simplify", &target_arg, "--no-views"],
    );
    for side in ["a", "b"] {
        assert!(
            v[side]["vertices"].as_u64().unwrap() <= target as u64,
            "{}",
            v[side]
        );
        assert_eq!(v[side]["file_vertices"].as_u64().unwrap() as usize, n);
    }
    // File vertex -> position, for each file.
    let by_file = |m: &Mesh| -> std::collections::HashMap<u32, [f64; 3]> {
        m.source_index
            .iter()
            .copied()
            .zip(m.positions.iter().copied())
            .collect()
    };
    let (pa, pb) = (by_file(&a.mesh), by_file(&b.mesh));
    let radius = 0.05 * a.mesh.total_area().sqrt();
    let matches = v["matches"].as_array().unwrap();
    assert!(matches.len() >= 20, "{} matches", matches.len());
    let close = matches
        .iter()
        .filter(|m| {
            let i = m["a"].as_u64().unwrap() as u32;
            let j = m["b"].as_u64().unwrap() as u32;
            let (x, y) = (pa[&i], pb[&j]);
            let d = ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt();
            d <= radius
        })
        .count();
    assert!(
        close as f64 >= 0.9 * matches.len() as f64,
        "{close} of {} matches within 5 % of sqrt(area)",
        matches.len()
    );
    std::fs::remove_dir_all(&dir).ok();
}
