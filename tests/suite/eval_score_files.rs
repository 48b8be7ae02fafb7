//! `score_run` end to end on files: a short simulated sequence (simulator truth files),
//! tracker records written by an ideal "tracker" that follows each reference point by its
//! true position, then the same with two tracks swapped, and a malformed record.

use std::path::Path;

use hkt_track::eval::score::{score_run, ScoreParams};
use hkt_track::export::{
    EigenRecord, FeatureRecord, FrameRecord, FrameStatsRecord, Timings, FRAME_SCHEMA,
};
use hkt_track::mesh::dist;
use hkt_track::simulate::{self, Body, CaptureParams, Motion, SimParams};
use hkt_track::tracks::Source;

fn record(frame: usize, truth_dir: &Path, feats: Vec<FeatureRecord>) -> FrameRecord {
    FrameRecord {
        schema: FRAME_SCHEMA.into(),
        producer: String::new(),
        frame: frame as u64,
        source: truth_dir
            .join(simulate::frame_name(frame))
            .display()
            .to_string(),
        vertex_count: 0,
        mesh_vertex_count: 0,
        reference: truth_dir
            .join(simulate::frame_name(0))
            .display()
            .to_string(),
        previous: None,
        denoise: None,
        clean: None,
        eigen: EigenRecord::default(),
        stats: FrameStatsRecord::default(),
        features: feats,
        timings_ms: Timings::default(),
    }
}

/// Simulate, then write records of an ideal tracker; `swap_last` swaps the ids of tracks
/// 0 and 1 in the last frame.
fn write_run(sim_dir: &Path, out_dir: &Path, frames: usize, swap_last: bool) {
    let body = Body::default_body();
    let t = body.template();
    std::fs::create_dir_all(out_dir.join("frames")).unwrap();
    let truths: Vec<_> = (0..frames)
        .map(|i| simulate::truth::load(&sim_dir.join(simulate::truth_name(i))).unwrap())
        .collect();
    let refs: Vec<[f64; 3]> = truths[0]
        .points
        .iter()
        .step_by(25)
        .map(|p| p.on(t))
        .collect();
    for (i, tr) in truths.iter().enumerate() {
        let rest: Vec<[f64; 3]> = tr.points.iter().map(|p| p.on(t)).collect();
        let mut feats = Vec::new();
        for (j, r) in refs.iter().enumerate() {
            let (v, d) = rest
                .iter()
                .enumerate()
                .map(|(v, p)| (v, dist(*p, *r)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            if d > 0.03 {
                continue; // not visible in this frame
            }
            let mut track = j as u64;
            if swap_last && i == frames - 1 && j < 2 {
                track = 1 - j as u64;
            }
            feats.push(FeatureRecord {
                track,
                vertex: v as u32,
                position: [0.0; 3],
                feature_vertex: None,
                confidence: 1.0,
                source: if i == 0 { Source::New } else { Source::Both },
                ref_vertex: if i == 0 { None } else { Some((j * 25) as u32) },
                prev_vertex: None,
            });
        }
        let rec = record(i, sim_dir, feats);
        std::fs::write(
            out_dir.join(format!("frames/frame_{i:04}.tracks.json")),
            serde_json::to_string(&rec).unwrap(),
        )
        .unwrap();
    }
}

#[test]
fn ideal_tracker_scores_high_and_a_swap_is_seen() {
    let dir = tempfile::tempdir().unwrap();
    let sim_dir = dir.path().join("sim");
    let frames = 5;
    let params = SimParams {
        frames,
        motion: Motion::Walk,
        capture: CaptureParams {
            resolution: 96,
            ..CaptureParams::default()
        },
        ..SimParams::default()
    };
    simulate::write_sequence(&sim_dir, &params).unwrap();

    let good = dir.path().join("good");
    write_run(&sim_dir, &good, frames, false);
    let s = score_run(&good, &sim_dir, &ScoreParams::default()).unwrap();
    assert_eq!(s.frames.len(), frames);
    assert!(s.frames[0].is_reference);
    assert_eq!(s.scored_frames, frames - 1);
    assert!(s.objects > 10, "objects {}", s.objects);
    assert!(s.mean_accuracy > 0.95, "accuracy {}", s.mean_accuracy);
    assert!(s.ref_match_accuracy > 0.95);
    assert_eq!(s.identity_switches, 0);

    let swapped = dir.path().join("swapped");
    write_run(&sim_dir, &swapped, frames, true);
    let s2 = score_run(&swapped, &sim_dir, &ScoreParams::default()).unwrap();
    assert!(
        s2.identity_switches >= 2,
        "switches {}",
        s2.identity_switches
    );
    let last = s2.frames.last().unwrap();
    assert!(last.correct + 2 <= s.frames.last().unwrap().correct);
}

#[test]
fn malformed_inputs_are_typed_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // No frames folder at all.
    let e = score_run(&out, dir.path(), &ScoreParams::default()).unwrap_err();
    assert!(e.to_string().contains("frames"), "{e}");
    // A record that is not JSON.
    std::fs::create_dir_all(out.join("frames")).unwrap();
    std::fs::write(out.join("frames/frame_0000.tracks.json"), b"{not json").unwrap();
    let e = score_run(&out, dir.path(), &ScoreParams::default()).unwrap_err();
    assert!(e.to_string().contains("frame_0000.tracks.json"), "{e}");
    // A valid record whose truth file is missing.
    let rec = record(0, dir.path(), Vec::new());
    std::fs::write(
        out.join("frames/frame_0000.tracks.json"),
        serde_json::to_string(&rec).unwrap(),
    )
    .unwrap();
    let e = score_run(&out, dir.path(), &ScoreParams::default()).unwrap_err();
    assert!(e.to_string().contains("frame_0000.truth"), "{e}");
}
