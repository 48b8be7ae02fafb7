//! Pictures from tracker output files: a frame's tracks.json over its mesh, with the
//! previous frame and match lines, and a run's timeline and timings.

use hkt_track::export::{
    EigenRecord, FeatureRecord, FrameRecord, FrameStatsRecord, Timings, FRAME_SCHEMA,
};
use hkt_track::render::{self, files};
use hkt_track::simulate::{self, CaptureParams, Motion, SimParams};
use hkt_track::tracks::Source;

fn record(
    frame: u64,
    source: &str,
    previous: Option<&str>,
    feats: &[(u64, u32, Option<u32>)],
    n: usize,
) -> FrameRecord {
    FrameRecord {
        schema: FRAME_SCHEMA.into(),
        producer: String::new(),
        frame,
        source: source.into(),
        vertex_count: n,
        mesh_vertex_count: n,
        reference: "frame_0000.ply".into(),
        previous: previous.map(String::from),
        denoise: None,
        clean: None,
        eigen: EigenRecord::default(),
        stats: FrameStatsRecord {
            features: feats.len(),
            live_tracks: feats.len(),
            ..Default::default()
        },
        features: feats
            .iter()
            .map(|&(track, vertex, prev)| FeatureRecord {
                track,
                vertex,
                position: [0.0; 3],
                feature_vertex: None,
                confidence: 1.0,
                source: Source::Both,
                ref_vertex: None,
                prev_vertex: prev,
            })
            .collect(),
        timings_ms: Timings {
            load: 3.0,
            eigen: 20.0 + frame as f64,
            features: 4.0,
            total: 30.0,
            ..Default::default()
        },
    }
}

#[test]
fn tracks_files_render_alone_with_previous_and_as_run_plots() {
    let dir = tempfile::tempdir().unwrap();
    let params = SimParams {
        frames: 2,
        motion: Motion::Walk,
        capture: CaptureParams {
            resolution: 100,
            ..Default::default()
        },
        ..Default::default()
    };
    let written = simulate::write_sequence(dir.path(), &params).unwrap();
    let frames_dir = dir.path().join("out/frames");
    std::fs::create_dir_all(&frames_dir).unwrap();
    // Features: the middle vertex of each frame, matched to the previous frame's.
    let mid: Vec<u32> = written.iter().map(|w| (w.vertices / 2) as u32).collect();
    let src: Vec<String> = written
        .iter()
        .map(|w| w.mesh.to_string_lossy().into_owned())
        .collect();
    let recs = [
        record(0, &src[0], None, &[(5, mid[0], None)], written[0].vertices),
        record(
            1,
            &src[1],
            Some(&src[0]),
            &[(5, mid[1], Some(mid[0]))],
            written[1].vertices,
        ),
    ];
    for (i, r) in recs.iter().enumerate() {
        std::fs::write(
            frames_dir.join(format!("frame_{i:04}.tracks.json")),
            serde_json::to_string(r).unwrap(),
        )
        .unwrap();
    }
    let c = render::track_color(5);
    let has = |img: &render::RgbImage| img.pixels.iter().filter(|&&p| p == c).count();

    let one =
        files::tracks_picture(&frames_dir.join("frame_0001.tracks.json"), false, 200, 200).unwrap();
    assert_eq!((one.width, one.height), (200, 200));
    assert!(has(&one) > 5, "the feature dot is missing");
    let two =
        files::tracks_picture(&frames_dir.join("frame_0001.tracks.json"), true, 200, 200).unwrap();
    assert_eq!((two.width, two.height), (400, 200));
    assert!(has(&two) > 10);
    assert!(
        files::tracks_picture(&frames_dir.join("frame_0000.tracks.json"), true, 100, 100).is_err(),
        "frame 0 has no previous"
    );

    let tl = files::run_timeline(&dir.path().join("out"), 400, 240).unwrap();
    assert!(has(&tl) > 20);
    let tm = files::run_timings(&dir.path().join("out"), 500, 300).unwrap();
    assert_eq!(tm.width, 500);
    let e = files::run_timeline(dir.path(), 400, 240)
        .unwrap_err()
        .to_string();
    assert!(e.contains("tracks.json"), "{e}");
}
