//! Integration tests of the streaming tracker: the real `hkt-track` binary with the real
//! pipeline (loader, eigensolver, HKT matcher) on a temp folder of frames made from the test hand.
//!
//! * frames copied into a watched folder while it runs, by rename and in place, with a
//!   corrupt frame among them; SIGTERM (exit 0, summary written), restart, SIGINT; the
//!   outputs equal an uninterrupted `hkt-track run` over the same folder;
//! * `kill -9` at many moments and restart until done: outputs equal an uninterrupted
//!   run (nothing lost, nothing doubled);
//! * bad configuration is refused at start-up naming the key.
//!
//! Kept small (the 1197-vertex test hand, bent a little more every frame; k = 24) so the
//! file runs in well under a minute on two cores.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_hkt-track");

const CONFIG: &str = "\
[eigen]
k = 24
tol = 1e-6
[frames]
settle_ms = 300
close_grace_ms = 50
rescan_ms = 200
[tracks]
max_gap = 3
";

/// `frames` frames of the small test hand (tests/data/hand.off, 1197 vertices), bent a
/// little more in every frame, as binary PLY `frame_NNNN.ply`.
fn make_frames(dir: &Path, frames: usize) {
    use hkt_track::mesh::io::{load, save_ply};
    fs::create_dir_all(dir).unwrap();
    let hand = load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hand.off"))
        .unwrap()
        .mesh;
    let (lo, hi) = hand.bounding_box().unwrap();
    let h = hi[1] - lo[1];
    for i in 0..frames {
        let mut m = hand.clone();
        // Bend about the z axis by an angle growing with height and frame (near-isometric).
        let a = 0.03 * i as f64;
        for p in &mut m.positions {
            let t = a * (p[1] - lo[1]) / h;
            let (s, c) = t.sin_cos();
            let (x, y) = (p[0], p[1] - lo[1]);
            *p = [c * x - s * y, s * x + c * y + lo[1], p[2]];
        }
        save_ply(&dir.join(format!("frame_{i:04}.ply")), &m, None).unwrap();
    }
}

fn sim_frames(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "ply"))
        .collect();
    v.sort();
    v
}

fn write_config(dir: &Path, extra: &str) -> PathBuf {
    let p = dir.join("hkt-track.toml");
    fs::write(&p, format!("{CONFIG}{extra}")).unwrap();
    p
}

fn spawn(args: &[&str], dir: &Path, out: &Path, config: &Path, log: &Path) -> Child {
    Command::new(BIN)
        .args(args)
        .arg(dir)
        .arg("--out")
        .arg(out)
        .arg("--config")
        .arg(config)
        .arg("--quiet")
        .stdout(Stdio::null())
        .stderr(fs::File::create(log).unwrap())
        .spawn()
        .unwrap()
}

fn run_to_end(dir: &Path, out: &Path, config: &Path) {
    let log = out.with_extension("log");
    let st = spawn(&["run"], dir, out, config, &log).wait().unwrap();
    assert!(
        st.success(),
        "run failed: {}",
        fs::read_to_string(&log).unwrap_or_default()
    );
}

/// The outputs that must agree between runs: frame files without timings, failed
/// records, tracks.csv, and the summary without its timing fields. Input paths are
/// replaced by `IN` so that runs over different folders compare.
fn outputs(out: &Path, input: &Path) -> Vec<(String, String)> {
    let inp = input.canonicalize().unwrap().display().to_string();
    let mut v = Vec::new();
    for sub in ["frames", "failed"] {
        let d = out.join(sub);
        if !d.exists() {
            continue;
        }
        let mut names: Vec<PathBuf> = fs::read_dir(&d)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .collect();
        names.sort();
        for p in names {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            assert!(
                !name.starts_with('.'),
                "temporary file left in {}: {name}",
                d.display()
            );
            let mut j: serde_json::Value =
                serde_json::from_str(&fs::read_to_string(&p).unwrap()).unwrap();
            j.as_object_mut().unwrap().remove("timings_ms");
            v.push((format!("{sub}/{name}"), j.to_string().replace(&inp, "IN")));
        }
    }
    v.push((
        "tracks.csv".into(),
        fs::read_to_string(out.join("tracks.csv")).unwrap(),
    ));
    let mut s: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let o = s.as_object_mut().unwrap();
    o.remove("timings_ms");
    o.remove("throughput_fps");
    v.push(("summary.json".into(), s.to_string().replace(&inp, "IN")));
    v
}

fn wait_until(what: &str, timeout: Duration, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(
            t.elapsed() < timeout,
            "timed out after {timeout:?} waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(25));
    }
}

fn signal(child: &mut Child, sig: &str) -> std::process::ExitStatus {
    let st = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let t = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return st;
        }
        assert!(
            t.elapsed() < Duration::from_secs(15),
            "no exit within 15 s of SIG{sig}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn done_count(out: &Path) -> usize {
    ["frames", "failed"]
        .iter()
        .map(|s| fs::read_dir(out.join(s)).map(|d| d.count()).unwrap_or(0))
        .sum()
}

const CORRUPT: &[u8] = b"ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\n\
property float y\nproperty float z\nelement face 50\nproperty list uchar int vertex_indices\nend_header\n\x01\x02";

#[test]
fn watch_takes_frames_as_they_land_survives_sigterm_and_matches_a_batch_run() {
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("src");
    let dir = tmp.path().join("capture");
    let out = tmp.path().join("out");
    fs::create_dir_all(&dir).unwrap();
    make_frames(&src, 8);
    let frames = sim_frames(&src);
    assert_eq!(frames.len(), 8);
    let cfg = write_config(tmp.path(), "[export]\nply = true\n");
    let log = tmp.path().join("watch1.log");
    let mut child = spawn(&["watch"], &dir, &out, &cfg, &log);

    // Frames arrive one by one, in natural order; each waits for the previous to be
    // done so that the processing order is the batch order.
    let mut expected = 0usize;
    let mut deliver = |i: usize, name: &str, bytes: &[u8], how: &str| {
        match how {
            "rename" => {
                let tmpname = dir.join(format!(".{name}.part"));
                fs::write(&tmpname, bytes).unwrap();
                fs::rename(&tmpname, dir.join(name)).unwrap();
            }
            _ => {
                // In place, in two writes with a pause shorter than the settle time.
                let mut f = fs::File::create(dir.join(name)).unwrap();
                f.write_all(&bytes[..bytes.len() / 2]).unwrap();
                f.flush().unwrap();
                std::thread::sleep(Duration::from_millis(120));
                f.write_all(&bytes[bytes.len() / 2..]).unwrap();
            }
        }
        expected += 1;
        let want = expected;
        wait_until(
            &format!("frame {i} ({name})"),
            Duration::from_secs(60),
            || done_count(&out) >= want,
        );
    };
    for (i, f) in frames.iter().take(4).enumerate() {
        let name = f.file_name().unwrap().to_str().unwrap().to_string();
        deliver(
            i,
            &name,
            &fs::read(f).unwrap(),
            if i % 2 == 0 { "rename" } else { "in-place" },
        );
        if i == 1 {
            deliver(99, "frame_0001x.ply", CORRUPT, "rename");
        }
    }
    assert!(!out.join("failed/frame_0000.error.json").exists());
    let st = signal(&mut child, "TERM");
    assert!(
        st.success(),
        "watch exit status after SIGTERM: {st:?}\n{}",
        fs::read_to_string(&log).unwrap()
    );
    assert!(
        out.join("summary.json").exists(),
        "summary written on SIGTERM"
    );
    let failed = fs::read_to_string(out.join("failed/frame_0001x.error.json")).unwrap();
    assert!(failed.contains("frame_0001x.ply"), "{failed}");
    let logtext = fs::read_to_string(&log).unwrap();
    assert!(
        logtext.contains("WARN") && logtext.contains("frame failed"),
        "WARN line for the corrupt frame"
    );

    // Restart; the rest of the frames land while it runs.
    let log2 = tmp.path().join("watch2.log");
    let mut child = spawn(&["watch"], &dir, &out, &cfg, &log2);
    for (i, f) in frames.iter().enumerate().skip(4) {
        let name = f.file_name().unwrap().to_str().unwrap().to_string();
        deliver(
            i,
            &name,
            &fs::read(f).unwrap(),
            if i % 2 == 0 { "in-place" } else { "rename" },
        );
    }
    // SIGINT (Ctrl-C) behaves like SIGTERM.
    let st = signal(&mut child, "INT");
    assert!(st.success(), "{}", fs::read_to_string(&log2).unwrap());
    assert_eq!(
        fs::read_dir(out.join("ply")).unwrap().count(),
        8,
        "coloured PLY per good frame"
    );

    // Uninterrupted batch run over the final folder gives the same outputs.
    let out2 = tmp.path().join("out2");
    run_to_end(&dir, &out2, &cfg);
    assert_eq!(outputs(&out, &dir), outputs(&out2, &dir));
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["frames"], 9);
    assert_eq!(summary["good_frames"], 8);
    // The capture folder holds exactly what we put there.
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 9);
}

#[test]
fn kill_9_at_any_moment_then_restart_equals_an_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("capture");
    // 20 frames: long enough a run that several of the kills below land mid-run on a
    // fast machine too (with 10, after the session-5 eigensolver speed-up, a run could
    // finish before enough kills had landed).
    make_frames(&dir, 20);
    fs::write(dir.join("frame_0004b.ply"), CORRUPT).unwrap();
    let cfg = write_config(tmp.path(), "");
    let reference = tmp.path().join("reference");
    run_to_end(&dir, &reference, &cfg);
    let expected = outputs(&reference, &dir);
    let total = done_count(&reference);
    assert_eq!(total, 21);
    // The real pipeline found features and chained them: rows for many frames per track.
    let csv = fs::read_to_string(reference.join("tracks.csv")).unwrap();
    let rows = csv.lines().count() - 1;
    let tracks: std::collections::BTreeSet<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert!(rows >= 10 * 5, "only {rows} track rows");
    assert!(
        tracks.len() * 3 <= rows,
        "{} tracks for {rows} rows: tracks do not continue",
        tracks.len()
    );

    let out = tmp.path().join("out");
    // Kill after a range of delays (ms), so that kills land in loading, solving,
    // writing outputs and committing; restart each time.
    let delays = [
        60u64, 250, 130, 420, 90, 330, 170, 510, 40, 280, 200, 610, 150,
    ];
    let mut kills_mid_run = 0;
    let mut finished = false;
    for (n, &d) in delays.iter().cycle().take(60).enumerate() {
        let log = tmp.path().join(format!("kill{n}.log"));
        let mut child = spawn(&["run"], &dir, &out, &cfg, &log);
        std::thread::sleep(Duration::from_millis(d));
        if let Some(st) = child.try_wait().unwrap() {
            assert!(st.success(), "{}", fs::read_to_string(&log).unwrap());
            finished = true;
            break;
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let done = done_count(&out);
        if done > 0 && done < total {
            kills_mid_run += 1;
        }
    }
    if !finished {
        run_to_end(&dir, &out, &cfg);
    }
    assert!(
        kills_mid_run >= 2,
        "only {kills_mid_run} kills landed mid-run"
    );
    assert_eq!(outputs(&out, &dir), expected);
}

/// `[mesh.simplify]`: frames above the target are tracked on a subset of their vertices,
/// which the records count, and every reported point is still a vertex of the frame's
/// file, at its file position.
#[test]
fn simplified_frames_report_file_vertices() {
    use hkt_track::mesh::io::load;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("capture");
    make_frames(&dir, 3);
    let out = tmp.path().join("out");
    let cfg = write_config(tmp.path(), "[mesh.simplify]\ntarget_vertices = 600\n");
    run_to_end(&dir, &out, &cfg);
    let mut records = 0;
    for frame in sim_frames(&dir) {
        let file = load(&frame).unwrap().mesh;
        let stem = frame.file_stem().unwrap().to_string_lossy().into_owned();
        let rec = fs::read_dir(out.join("frames"))
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .find(|p| p.file_name().unwrap().to_string_lossy().starts_with(&stem))
            .unwrap_or_else(|| panic!("no record for {stem}"));
        let j: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(&rec).unwrap()).unwrap();
        let n = j["vertex_count"].as_u64().unwrap() as usize;
        let kept = j["mesh_vertex_count"].as_u64().unwrap() as usize;
        assert_eq!(n, file.vertex_count());
        assert!(kept <= 600, "{kept} vertices tracked");
        assert_eq!(
            j["clean"]["vertices_simplified"].as_u64().unwrap() as usize,
            n - kept
        );
        let features = j["features"].as_array().unwrap();
        assert!(features.len() >= 10, "{} features", features.len());
        for f in features {
            let v = f["vertex"].as_u64().unwrap() as usize;
            let p: Vec<f64> = f["position"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            assert_eq!(
                file.source_index[v] as usize, v,
                "the test hand's PLY is clean"
            );
            for c in 0..3 {
                assert!(
                    (p[c] - file.positions[v][c]).abs() < 1e-6,
                    "vertex {v}: {p:?}"
                );
            }
        }
        records += 1;
    }
    assert_eq!(records, 3);
}

#[test]
fn bad_configuration_is_refused_naming_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("capture");
    fs::create_dir_all(&dir).unwrap();
    let run = |input: &Path, out: &Path, extra: &[&std::ffi::OsStr]| {
        let o = Command::new(BIN)
            .arg("run")
            .arg(input)
            .arg("--out")
            .arg(out)
            .args(extra)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let out = tmp.path().join("out");
    for (extra, key) in [
        ("[tracks]\nmax_gapp = 2\n", "max_gapp"),
        ("[pipeline]\nqueue_depth = 0\n", "pipeline.queue_depth"),
        (
            "[mesh.simplify]\ntarget_vertices = 50\n",
            "mesh.simplify.target_vertices",
        ),
    ] {
        let cfg = tmp.path().join("bad.toml");
        fs::write(&cfg, extra).unwrap();
        let (code, err) = run(&dir, &out, &["--config".as_ref(), cfg.as_os_str()]);
        // 78 (EX_CONFIG): a restart cannot fix it, so systemd does not retry.
        assert_eq!(code, Some(78), "{err}");
        assert!(err.contains(key), "stderr should name {key}: {err}");
    }
    // A flag that breaks a limit is refused the same way.
    let (code, err) = run(&dir, &out, &["--k".as_ref(), "1".as_ref()]);
    assert_eq!(code, Some(78), "{err}");
    assert!(err.contains("eigen.k"), "{err}");
    // So is an output folder that is the input folder.
    let (code, err) = run(&dir, &dir, &[]);
    assert_eq!(code, Some(78), "{err}");
    assert!(err.contains("must not be the input"), "{err}");
    // An input folder that is not there may yet appear (a mount): status 1, retried.
    let (code, err) = run(&tmp.path().join("nowhere"), &out, &[]);
    assert_eq!(code, Some(1), "{err}");
}

#[test]
fn demo_refuses_a_bad_configuration_before_writing_anything() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demo");
    let demo = |cfg: &Path| {
        Command::new(BIN)
            .arg("demo")
            .arg("--out")
            .arg(&out)
            .arg("--config")
            .arg(cfg)
            .output()
            .unwrap()
    };
    let cfg = tmp.path().join("bad.toml");
    fs::write(&cfg, "[eigen]\nk = 1\n").unwrap();
    let o = demo(&cfg);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("eigen.k") && err.contains("bad.toml"), "{err}");
    assert!(
        !out.exists(),
        "the demo wrote {} before refusing",
        out.display()
    );
    // A missing file is named as well.
    let o = demo(&tmp.path().join("nowhere.toml"));
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("nowhere.toml"));
    assert!(!out.exists());
}

#[test]
fn systemd_units_run_unprivileged_and_hardened() {
    // `systemd-analyze verify` needs the binary installed; it was run by hand (see the
    // README). This checks the directives the service depends on are all there.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("systemd");
    for unit in ["hkt-track.service", "hkt-track@.service"] {
        let text = fs::read_to_string(root.join(unit)).unwrap();
        let has = |d: &str| {
            text.lines()
                .any(|l| l.trim() == d || l.trim().starts_with(&format!("{d}=")))
        };
        for d in [
            "User",
            "NoNewPrivileges=yes",
            "ProtectSystem=strict",
            "ProtectHome=yes",
            "PrivateTmp=yes",
            "ReadWritePaths",
            "ReadOnlyPaths",
            "Restart=on-failure",
            "RestartPreventExitStatus=78",
            "StandardOutput=journal",
            "KillSignal=SIGTERM",
        ] {
            assert!(has(d), "{unit}: missing {d}");
        }
        assert!(
            !text.lines().any(|l| l.trim() == "User=root"),
            "{unit} runs as root"
        );
        let exec = text.lines().find(|l| l.starts_with("ExecStart=")).unwrap();
        assert!(exec.contains(" watch ") && exec.contains("--out"), "{exec}");
    }
    let t = fs::read_to_string(root.join("hkt-track@.service")).unwrap();
    assert!(t.contains("/srv/capture/%i") && t.contains("/var/lib/hkt-track/%i"));
}
