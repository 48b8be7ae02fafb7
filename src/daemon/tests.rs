//! Plumbing tests of the daemon with the cheap [`IndexProcessor`] double: ordering,
//! state and restart equivalence, bad frames, watching, stopping.

use std::fs;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::processor::IndexProcessor;
use super::*;
use crate::mesh::io::save_ply;
use crate::mesh::shapes;

fn frame_mesh(i: usize) -> Mesh {
    let mut m = shapes::icosphere(1);
    // A gentle deformation that differs per frame.
    for p in &mut m.positions {
        p[0] *= 1.0 + 0.02 * i as f64;
    }
    m
}

fn write_frame(dir: &Path, name: &str, i: usize) {
    save_ply(&dir.join(name), &frame_mesh(i), None).unwrap();
}

fn opts(input: &Path, out: &Path, mode: Mode) -> DaemonOptions {
    let mut config = Config::default();
    config.frames.settle_ms = 200;
    config.frames.rescan_ms = 100;
    config.tracks.max_gap = 2;
    DaemonOptions {
        input: input.to_path_buf(),
        out: out.to_path_buf(),
        config,
        reference: None,
        mode,
        print: false,
    }
}

fn proc(delay_ms: u64) -> Arc<IndexProcessor> {
    Arc::new(IndexProcessor {
        stride: 5,
        delay_ms,
    })
}

/// Everything in OUT that must be equal between runs: frame files without their
/// timings, failed records, the CSV bytes.
fn outputs(out: &Path) -> Vec<(String, String)> {
    let mut v = Vec::new();
    for sub in ["frames", "failed"] {
        let d = out.join(sub);
        if !d.exists() {
            continue;
        }
        let mut names: Vec<_> = fs::read_dir(&d)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .collect();
        names.sort();
        for p in names {
            let mut j: serde_json::Value =
                serde_json::from_str(&fs::read_to_string(&p).unwrap()).unwrap();
            if let Some(o) = j.as_object_mut() {
                o.remove("timings_ms");
            }
            v.push((
                p.file_name().unwrap().to_string_lossy().into_owned(),
                j.to_string(),
            ));
        }
    }
    v.push((
        "tracks.csv".into(),
        fs::read_to_string(out.join("tracks.csv")).unwrap(),
    ));
    v
}

#[test]
fn batch_processes_frames_in_natural_order_with_all_outputs() {
    let input = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    for (i, n) in ["f_10.ply", "f_2.ply", "f_1.ply"].iter().enumerate() {
        write_frame(input.path(), n, i);
    }
    fs::write(input.path().join(".hidden.ply"), "junk").unwrap();
    fs::write(input.path().join("f_3.ply.part"), "junk").unwrap();
    let before: Vec<_> = list_frames(input.path(), &FrameFilter::new(&["*".into()])).unwrap();
    let s = run(
        &opts(input.path(), out.path(), Mode::Batch),
        proc(0),
        StopToken::new(),
    )
    .unwrap();
    assert_eq!((s.frames, s.good_frames), (3, 3));
    assert!(s.failed.is_empty());
    let rec = |stem: &str| -> FrameRecord {
        serde_json::from_str(
            &fs::read_to_string(out.path().join(format!("frames/{stem}.tracks.json"))).unwrap(),
        )
        .unwrap()
    };
    assert_eq!(rec("f_1").frame, 0);
    assert_eq!(rec("f_2").frame, 1);
    assert_eq!(rec("f_10").frame, 2);
    let r = rec("f_10");
    assert!(r.previous.as_deref().unwrap().ends_with("f_2.ply"));
    assert!(r.reference.ends_with("f_1.ply"));
    // Same numbering in every frame: every feature continues its reference track.
    let first = rec("f_1");
    let ids = |r: &FrameRecord| {
        r.features
            .iter()
            .map(|f| (f.vertex, f.track))
            .collect::<Vec<_>>()
    };
    assert_eq!(ids(&first), ids(&r));
    assert!(r
        .features
        .iter()
        .all(|f| f.source == crate::tracks::Source::Both));
    assert_eq!(r.stats.quality_prev, Some(r.stats.quality_prev.unwrap()));
    // What clean-up found is in the record: one closed sphere, nothing dropped.
    let c = r.clean.expect("a clean-up record");
    assert_eq!((c.components, c.boundary_loops), (1, 0));
    assert_eq!((c.faces_dropped, c.vertices_dropped), (0, 0));
    // CSV: header + one row per feature per frame.
    let csv = fs::read_to_string(out.path().join("tracks.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * first.features.len());
    assert!(out.path().join("summary.json").exists());
    // The input folder is untouched.
    let after: Vec<_> = list_frames(input.path(), &FrameFilter::new(&["*".into()])).unwrap();
    assert_eq!(before, after);
    assert!(!input.path().join("frames").exists());
}

#[test]
fn a_frame_with_clean_up_says_what_was_dropped_in_its_record() {
    let input = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    write_frame(input.path(), "f_0.ply", 0);
    // Frame 1: the sphere with one face twice and a vertex no face uses.
    let mut m = frame_mesh(1);
    m.faces.push(m.faces[0]);
    m.positions.push([5.0, 5.0, 5.0]);
    m.source_index.push(m.source_index.len() as u32);
    save_ply(&input.path().join("f_1.ply"), &m, None).unwrap();
    run(
        &opts(input.path(), out.path(), Mode::Batch),
        proc(0),
        StopToken::new(),
    )
    .unwrap();
    let r: FrameRecord = serde_json::from_str(
        &fs::read_to_string(out.path().join("frames/f_1.tracks.json")).unwrap(),
    )
    .unwrap();
    let c = r.clean.expect("a clean-up record");
    assert_eq!((c.faces_dropped, c.vertices_dropped), (1, 1));
    assert_eq!(r.vertex_count, m.positions.len());
    assert_eq!(r.mesh_vertex_count, m.positions.len() - 1);
}

#[test]
fn restart_after_interrupted_commit_equals_uninterrupted_run() {
    let input = tempfile::tempdir().unwrap();
    for i in 0..6 {
        write_frame(input.path(), &format!("frame_{i}.ply"), i);
    }
    // Uninterrupted.
    let full = tempfile::tempdir().unwrap();
    run(
        &opts(input.path(), full.path(), Mode::Batch),
        proc(0),
        StopToken::new(),
    )
    .unwrap();
    let expected = outputs(full.path());

    // Interrupted: a run that saw only frames 0..3, whose state we keep, then a full
    // run whose state we throw away (as if killed after writing outputs of frames 3..6
    // but before committing them), then a restart from the kept state.
    let part_in = tempfile::tempdir().unwrap();
    for i in 0..3 {
        write_frame(part_in.path(), &format!("frame_{i}.ply"), i);
    }
    let out = tempfile::tempdir().unwrap();
    run(
        &opts(part_in.path(), out.path(), Mode::Batch),
        proc(0),
        StopToken::new(),
    )
    .unwrap();
    let saved = tempfile::tempdir().unwrap();
    copy_dir(&out.path().join("state"), saved.path());
    for i in 3..6 {
        write_frame(part_in.path(), &format!("frame_{i}.ply"), i);
    }
    run(
        &opts(part_in.path(), out.path(), Mode::Batch),
        proc(0),
        StopToken::new(),
    )
    .unwrap();
    fs::remove_dir_all(out.path().join("state")).unwrap();
    copy_dir(saved.path(), &out.path().join("state"));
    let s = run(
        &opts(part_in.path(), out.path(), Mode::Batch),
        proc(0),
        StopToken::new(),
    )
    .unwrap();
    assert_eq!(s.frames, 6);
    let got = outputs(out.path());
    // Paths differ between the two input folders; compare with them normalised.
    let norm = |v: Vec<(String, String)>, dir: &Path| -> Vec<(String, String)> {
        let d = dir.canonicalize().unwrap().display().to_string();
        v.into_iter()
            .map(|(n, t)| (n, t.replace(&d, "IN")))
            .collect()
    };
    assert_eq!(norm(got, part_in.path()), norm(expected, input.path()));
}

fn copy_dir(from: &Path, to: &Path) {
    fs::create_dir_all(to).unwrap();
    for e in fs::read_dir(from).unwrap().flatten() {
        fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

#[test]
fn bad_frames_are_recorded_and_the_next_good_frame_matches_the_last_good_one() {
    let input = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    write_frame(input.path(), "f_1.ply", 0);
    fs::write(
        input.path().join("f_2.ply"),
        b"ply\nformat ascii 1.0\nelement vertex 3\n",
    )
    .unwrap(); // truncated
    fs::write(input.path().join("f_3.obj"), b"").unwrap(); // empty
    fs::write(
        input.path().join("f_4.obj"),
        b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
    )
    .unwrap(); // zero area
    fs::write(
        input.path().join("f_5.obj"),
        b"v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap(); // NaN
    write_frame(input.path(), "f_6.ply", 1);
    let mut o = opts(input.path(), out.path(), Mode::Batch);
    o.config.frames.max_file_bytes = 1 << 20;
    let s = run(&o, proc(0), StopToken::new()).unwrap();
    assert_eq!((s.frames, s.good_frames), (6, 2));
    for stem in ["f_2", "f_3", "f_4", "f_5"] {
        let p = out.path().join(format!("failed/{stem}.error.json"));
        let r: FailedRecord = serde_json::from_str(&fs::read_to_string(&p).unwrap()).unwrap();
        assert!(
            r.reason.contains(stem),
            "reason names the file: {}",
            r.reason
        );
    }
    let r: FrameRecord = serde_json::from_str(
        &fs::read_to_string(out.path().join("frames/f_6.tracks.json")).unwrap(),
    )
    .unwrap();
    assert!(r.previous.unwrap().ends_with("f_1.ply"));
    assert_eq!(r.frame, 5);
    assert!(r.stats.matches_prev > 0);
    // Too large: a limit below the frame's size.
    let out2 = tempfile::tempdir().unwrap();
    let mut o = opts(input.path(), out2.path(), Mode::Batch);
    o.config.frames.max_file_bytes = 100;
    let s = run(&o, proc(0), StopToken::new()).unwrap();
    assert_eq!(s.good_frames, 0);
    let r = fs::read_to_string(out2.path().join("failed/f_1.error.json")).unwrap();
    assert!(r.contains("max_file_bytes"), "{r}");
}

#[test]
fn restart_with_another_config_is_refused() {
    let input = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    write_frame(input.path(), "a.ply", 0);
    run(
        &opts(input.path(), out.path(), Mode::Batch),
        proc(0),
        StopToken::new(),
    )
    .unwrap();
    let mut o = opts(input.path(), out.path(), Mode::Batch);
    o.config.tracks.max_gap = 9;
    let e = run(&o, proc(0), StopToken::new()).unwrap_err();
    assert!(e.to_string().contains("different configuration"), "{e}");
    assert!(e.is_permanent(), "a restart cannot fix {e}");
    // Output folder equal to the input folder is refused too.
    let e = run(
        &opts(input.path(), input.path(), Mode::Batch),
        proc(0),
        StopToken::new(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("must not be the input"), "{e}");
    assert!(e.is_permanent());
}

fn wait_for(what: &str, timeout: Duration, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn restart_by_another_output_revision_is_refused() {
    let input = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    write_frame(input.path(), "a.ply", 0);
    let o = opts(input.path(), out.path(), Mode::Batch);
    run(&o, proc(0), StopToken::new()).unwrap();
    // Every output names its maker.
    let producer = crate::producer();
    let read = |rel: &str| fs::read_to_string(out.path().join(rel)).unwrap();
    let summary: Summary = serde_json::from_str(&read("summary.json")).unwrap();
    assert_eq!(summary.producer, producer);
    let rec: FrameRecord = serde_json::from_str(&read("frames/a.tracks.json")).unwrap();
    assert_eq!(rec.producer, producer);
    // The same build resumes.
    run(&o, proc(0), StopToken::new()).unwrap();
    let state_path = out.path().join("state/state.json");
    let edit = |f: &dyn Fn(&mut serde_json::Map<String, serde_json::Value>)| {
        let mut v: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(&state_path).unwrap()).unwrap();
        f(v.as_object_mut().unwrap());
        fs::write(&state_path, serde_json::to_vec(&v).unwrap()).unwrap();
    };
    // A folder from before revisions were recorded has neither field.
    edit(&|m| {
        m.remove("output_revision");
        m.remove("producer");
    });
    let e = run(&o, proc(0), StopToken::new()).unwrap_err().to_string();
    assert!(e.contains("before output revisions were recorded"), "{e}");
    assert!(e.contains(&producer) && e.contains("another --out"), "{e}");
    // A later revision, named by its producer.
    edit(&|m| {
        m.insert(
            "output_revision".into(),
            (crate::OUTPUT_REVISION + 1).into(),
        );
        m.insert(
            "producer".into(),
            "hkt-track 9.9.9 (output revision 99)".into(),
        );
    });
    let e = run(&o, proc(0), StopToken::new()).unwrap_err();
    assert!(e.is_permanent());
    let e = e.to_string();
    assert!(e.contains("started by hkt-track 9.9.9"), "{e}");
    // Nothing was written over: the refused runs left the outputs as they were.
    let again: FrameRecord = serde_json::from_str(&read("frames/a.tracks.json")).unwrap();
    assert_eq!(again, rec);
}

#[test]
fn watch_takes_frames_written_in_place_and_by_rename_then_stops() {
    let input = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    write_frame(input.path(), "f_0.ply", 0); // present at start
    let stop = StopToken::new();
    let o = opts(input.path(), out.path(), Mode::Watch);
    let stop2 = stop.clone();
    let h = std::thread::spawn(move || run(&o, proc(0), stop2));
    let frames = out.path().join("frames");
    wait_for("f_0", Duration::from_secs(20), || {
        frames.join("f_0.tracks.json").exists()
    });
    // Rename writer.
    write_frame(input.path(), ".f_1.ply.tmp", 1);
    fs::rename(
        input.path().join(".f_1.ply.tmp"),
        input.path().join("f_1.ply"),
    )
    .unwrap();
    wait_for("f_1", Duration::from_secs(20), || {
        frames.join("f_1.tracks.json").exists()
    });
    // In-place writer, slow: first half, pause, second half.
    let tmp = tempfile::tempdir().unwrap();
    write_frame(tmp.path(), "x.ply", 2);
    let bytes = fs::read(tmp.path().join("x.ply")).unwrap();
    {
        use std::io::Write;
        let mut f = fs::File::create(input.path().join("f_2.ply")).unwrap();
        f.write_all(&bytes[..bytes.len() / 2]).unwrap();
        f.flush().unwrap();
        std::thread::sleep(Duration::from_millis(100)); // shorter than settle, no close yet
        f.write_all(&bytes[bytes.len() / 2..]).unwrap();
    }
    wait_for("f_2", Duration::from_secs(20), || {
        frames.join("f_2.tracks.json").exists()
    });
    assert!(
        !out.path().join("failed").exists(),
        "half-written frame read too early"
    );
    stop.stop();
    let s = h.join().unwrap().unwrap();
    assert_eq!(s.good_frames, 3);
    assert!(out.path().join("summary.json").exists());
}

#[test]
fn stop_abandons_queued_frames_quickly_and_a_restart_finishes_them() {
    let input = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    for i in 0..12 {
        write_frame(input.path(), &format!("f{i}.ply"), i);
    }
    let stop = StopToken::new();
    let o = opts(input.path(), out.path(), Mode::Batch);
    let stop2 = stop.clone();
    let h = std::thread::spawn(move || run(&o, proc(150), stop2));
    std::thread::sleep(Duration::from_millis(500));
    let t = Instant::now();
    stop.stop();
    let s = h.join().unwrap().unwrap();
    assert!(
        t.elapsed() < Duration::from_secs(3),
        "stop took {:?}",
        t.elapsed()
    );
    assert!(s.frames < 12, "stopped early, {} frames done", s.frames);
    let s = run(
        &opts(input.path(), out.path(), Mode::Batch),
        proc(0),
        StopToken::new(),
    )
    .unwrap();
    assert_eq!(s.frames, 12);
    let csv = fs::read_to_string(out.path().join("tracks.csv")).unwrap();
    let rec: FrameRecord = serde_json::from_str(
        &fs::read_to_string(out.path().join("frames/f0.tracks.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + 12 * rec.features.len(),
        "no frame lost or doubled"
    );
}

#[test]
fn external_reference_anchors_tracks() {
    let input = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let refdir = tempfile::tempdir().unwrap();
    write_frame(refdir.path(), "ref.ply", 0);
    write_frame(input.path(), "a.ply", 1);
    let mut o = opts(input.path(), out.path(), Mode::Batch);
    o.reference = Some(refdir.path().join("ref.ply"));
    run(&o, proc(0), StopToken::new()).unwrap();
    let r: FrameRecord =
        serde_json::from_str(&fs::read_to_string(out.path().join("frames/a.tracks.json")).unwrap())
            .unwrap();
    assert!(r.reference.ends_with("ref.ply"));
    assert!(r
        .features
        .iter()
        .all(|f| f.source == crate::tracks::Source::Reference && f.ref_vertex == Some(f.vertex)));
}

/// The index double with hooks: `before_load` runs before each frame is loaded (a
/// delay, a panic), and meshes of `fail_vertices` vertices fail their eigensolve.
struct Hooked {
    inner: IndexProcessor,
    before_load: fn(&Path),
    fail_vertices: Option<usize>,
}

impl Hooked {
    fn new(before_load: fn(&Path), fail_vertices: Option<usize>) -> Arc<Self> {
        Arc::new(Self {
            inner: IndexProcessor {
                stride: 5,
                delay_ms: 0,
            },
            before_load,
            fail_vertices,
        })
    }
}

impl FrameProcessor for Hooked {
    type Shape = processor::IndexShape;
    fn load(&self, path: &Path, max_vertices: usize) -> Result<LoadedFrame, FrameError> {
        (self.before_load)(path);
        self.inner.load(path, max_vertices)
    }
    fn analyse(
        &self,
        mesh: Mesh,
        warm: Option<&Self::Shape>,
    ) -> Result<(Self::Shape, AnalyseReport), FrameError> {
        if Some(mesh.vertex_count()) == self.fail_vertices {
            return Err(FrameError::new(
                Stage::Spectrum,
                "eigensolve did not verify: residual 1e-2",
            ));
        }
        self.inner.analyse(mesh, warm)
    }
    fn mesh<'a>(&self, s: &'a Self::Shape) -> &'a Mesh {
        self.inner.mesh(s)
    }
    fn features<'a>(&self, s: &'a Self::Shape) -> &'a [usize] {
        self.inner.features(s)
    }
    fn match_to(&self, a: &Self::Shape, b: &Self::Shape) -> Result<Vec<Match>, FrameError> {
        self.inner.match_to(a, b)
    }
    fn save(&self, s: &Self::Shape, w: &mut dyn std::io::Write) -> std::io::Result<()> {
        self.inner.save(s, w)
    }
    fn restore(&self, r: &mut dyn std::io::Read) -> Result<Self::Shape, FrameError> {
        self.inner.restore(r)
    }
}

#[test]
fn failed_eigensolve_is_a_failed_frame_and_the_run_goes_on() {
    let input = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    write_frame(input.path(), "f_1.ply", 0);
    save_ply(&input.path().join("f_2.ply"), &shapes::icosphere(2), None).unwrap();
    write_frame(input.path(), "f_3.ply", 1);
    let p = Hooked::new(|_| {}, Some(shapes::icosphere(2).vertex_count()));
    let s = run(
        &opts(input.path(), out.path(), Mode::Batch),
        p,
        StopToken::new(),
    )
    .unwrap();
    assert_eq!((s.frames, s.good_frames), (3, 2));
    let r: FailedRecord = serde_json::from_str(
        &fs::read_to_string(out.path().join("failed/f_2.error.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(r.stage, "spectrum");
    assert!(r.reason.contains("did not verify"));
    let f3: FrameRecord = serde_json::from_str(
        &fs::read_to_string(out.path().join("frames/f_3.tracks.json")).unwrap(),
    )
    .unwrap();
    assert!(f3.previous.unwrap().ends_with("f_1.ply"));
    assert!(f3.stats.matches_prev > 0);
}

/// Early frames load slowest, so that loaders side by side finish them out of order.
fn slow_early_loads(path: &Path) {
    let stem = path.file_stem().unwrap().to_string_lossy();
    let i: u64 = stem.trim_start_matches("f_").parse().unwrap_or(0);
    std::thread::sleep(Duration::from_millis(15 * 8u64.saturating_sub(i)));
}

#[test]
fn loaders_side_by_side_keep_frame_order_and_outputs() {
    let input = tempfile::tempdir().unwrap();
    for i in 1..=7 {
        if i == 4 {
            fs::write(input.path().join("f_4.ply"), "ply\nformat ascii 1.0\njunk").unwrap();
        } else {
            write_frame(input.path(), &format!("f_{i}.ply"), i);
        }
    }
    let run_with = |loaders: usize| {
        let out = tempfile::tempdir().unwrap();
        let mut o = opts(input.path(), out.path(), Mode::Batch);
        o.config.pipeline.loaders = loaders;
        let p = Hooked::new(slow_early_loads, None);
        let s = run(&o, p, StopToken::new()).unwrap();
        assert_eq!((s.frames, s.good_frames), (7, 6), "loaders = {loaders}");
        let f5: FrameRecord = serde_json::from_str(
            &fs::read_to_string(out.path().join("frames/f_5.tracks.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(f5.frame, 4, "loaders = {loaders}");
        assert!(f5.previous.unwrap().ends_with("f_3.ply"));
        (outputs(out.path()), out)
    };
    let (one, _a) = run_with(1);
    let (three, _b) = run_with(3);
    assert_eq!(one, three);
}

#[test]
fn loaders_outside_their_range_are_refused() {
    let mut c = Config::default();
    for bad in [0, 9] {
        c.pipeline.loaders = bad;
        let e = c.validate("test.toml").unwrap_err().to_string();
        assert!(e.contains("pipeline.loaders"), "{e}");
    }
}

/// A bug in loading `f_3`.
fn panic_on_f3(path: &Path) {
    if path.ends_with("f_3.ply") {
        panic!("a bug in loading");
    }
}

#[test]
fn a_panicking_stage_is_an_error_not_a_short_run() {
    let input = tempfile::tempdir().unwrap();
    for i in 1..=4 {
        write_frame(input.path(), &format!("f_{i}.ply"), i);
    }
    for loaders in [1, 2] {
        let out = tempfile::tempdir().unwrap();
        let mut o = opts(input.path(), out.path(), Mode::Batch);
        o.config.pipeline.loaders = loaders;
        let p = Hooked::new(panic_on_f3, None);
        let e = run(&o, p, StopToken::new()).unwrap_err();
        assert!(
            matches!(&e, DaemonError::Stage { thread, message }
                if thread.starts_with("hkt-loader") && message.contains("a bug in loading")),
            "loaders = {loaders}: {e}"
        );
        // The frames before it were committed; the restart would take the rest.
        assert!(out.path().join("frames/f_2.tracks.json").exists());
        assert!(!out.path().join("frames/f_4.tracks.json").exists());
    }
    // Watching, too, the run ends with the error instead of waiting for frames (here
    // the failing frame is the last, so nothing else would wake the feeder).
    fs::remove_file(input.path().join("f_4.ply")).unwrap();
    let out = tempfile::tempdir().unwrap();
    let p = Hooked::new(panic_on_f3, None);
    let o = opts(input.path(), out.path(), Mode::Watch);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(run(&o, p, StopToken::new()));
    });
    let e = rx
        .recv_timeout(Duration::from_secs(30))
        .expect("the watching run ends when a stage dies")
        .unwrap_err();
    assert!(matches!(e, DaemonError::Stage { .. }), "{e}");
    assert!(out.path().join("frames/f_2.tracks.json").exists());
}
