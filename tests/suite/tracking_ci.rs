//! Track accuracy against ground truth on a short seeded simulated capture, in CI.
//!
//! The whole pipeline runs in-process, as `hkt-track demo` does: the shipped MakeHuman body
//! (`data/makehuman/`, embedded in the library, so no `../shared` is needed) dances in front
//! of a simulated single-view depth camera with 1 % depth noise; [`daemon::run`] tracks
//! the frames with the real eigensolver and HKT matcher; [`score_run`] scores the tracks
//! against the simulator's per-vertex truth (5 % of sqrt(area), geodesic on the template).
//!
//! Kept small (16 frames at 256 x 256 pixels, about 6k vertices a frame) so the file runs
//! in 15-65 s on two busy cores (optimised test profile). Everything is seeded (dance,
//! noise, matcher), so the numbers are the same on every run; the thresholds are what was measured minus a stated
//! margin, so a matcher or tracker change that loses accuracy fails here, and an
//! improvement should raise them.
//!
//! A second run feeds the tracker garbage (every match redirected to another feature of the
//! other frame, deterministically): a tracker that still scored as well would not be using
//! its matches, so its accuracy must fall well below the real run's. (Not to zero: the
//! tracker also carries features by where their tracks were last seen.)

use std::path::Path;
use std::sync::Arc;

use hkt_track::config::Config;
use hkt_track::daemon::processor::LoadedFrame;
use hkt_track::daemon::processor::{AnalyseReport, FrameError, FrameProcessor, HktProcessor};
use hkt_track::daemon::{self, DaemonOptions, Mode, StopToken};
use hkt_track::eval::score::{score_run, ScoreParams, TrackScore};
use hkt_track::hkt::{self, Match};
use hkt_track::mesh::Mesh;
use hkt_track::simulate::{self, CaptureParams, Motion, SimParams};

/// Frames simulated.
const FRAMES: usize = 16;
/// Depth image width = height (about 6k vertices a frame; 328 gives the paper's 10k).
const RESOLUTION: usize = 256;

// Measured five times, because the matcher was reworked while this test was written: (A)
// with the matcher of 98e9902, (B) with that of 60490eb (many more features: 225 tracks
// instead of 34), both with the tracker of 42a5f4c, (C) at ecc3362 (growth tuned), (D)
// with grow_sigma 0.03, (E) with located track points (predictions and reference
// points, 0ac44b4), (F) with undetected tracks also reported at their located points, and
// (G) with ended reference tracks resuming and locations keeping tracks alive (session 4),
// (H) with the matcher's one-level time on open scans and too-small reference match sets
// dropped (tracks.ref_min_share, session 5).

/// Mean track accuracy (share of features on a correct track, reference frame left out).
/// Measured (A) 69.7 %, (B) 66.6 %, (C) 68.8 %, (D) 70.5 %, (E) 70.4 %, (F) 74.3 %, (G) 74.0 %,
/// (H) 79.9 %; margin about 10 points below the latest.
/// (On 24-30 frame dances at 10k vertices the chaining without position evidence scored
/// 46-61 % with matcher A and 47-55 % with B, where this one scores 71-84 % and 69-75 %.)
const MIN_MEAN_ACCURACY: f64 = 0.70;
/// Identity switches per 100 object-frames of coverage, by the CLEAR MOT rule (a track
/// keeps its object while still within the radius). Measured (G) 20.0, and 45.8 with
/// garbage matches; (H) 10.1, and 44.9 with garbage; margin 10 above (H). (A)-(F) were counted by the nearest-point rule, which also
/// counts two tracks within the radius trading places: 37.9, 56.1, 55.0, 56.1, 62.1, 50.9.
const MAX_SWITCHES_PER_100: f64 = 20.0;
/// Garbage matches must cost at least this much mean accuracy. Measured (A) 69.7 -> 40.8 %
/// (29 points), (B) 66.6 -> 33.7 % (33 points), (E) 70.4 -> 31.6 %; positions alone still carry some tracks,
/// which is what they are for. Margin 14 points below the lower.
const MIN_GARBAGE_LOSS: f64 = 0.15;

fn sim_params() -> SimParams {
    SimParams {
        frames: FRAMES,
        fps: 10.0,
        realtime: false,
        motion: Motion::Dance { seed: 0 },
        capture: CaptureParams {
            resolution: RESOLUTION,
            // 1 % of the camera's sampling step, as in the demo.
            noise_edge: 0.01,
            ..CaptureParams::default()
        },
        seed: 0,
        ..SimParams::default()
    }
}

fn processor() -> (Config, HktProcessor) {
    let cfg = Config::default();
    cfg.validate("tracking_ci")
        .expect("default config is valid");
    let p = HktProcessor::from_config(&cfg);
    (cfg, p)
}

/// The real processor, but every match points at the feature of the other frame that
/// comes `len / 2` places after the true target in the other frame's feature list: the
/// same number of matches with the same scores, all wrong.
struct Garbage(HktProcessor);

impl FrameProcessor for Garbage {
    type Shape = hkt::Shape;
    fn load(&self, path: &Path, max_vertices: usize) -> Result<LoadedFrame, FrameError> {
        self.0.load(path, max_vertices)
    }
    fn analyse(
        &self,
        mesh: Mesh,
        warm: Option<&hkt::Shape>,
    ) -> Result<(hkt::Shape, AnalyseReport), FrameError> {
        self.0.analyse(mesh, warm)
    }
    fn mesh<'a>(&self, shape: &'a hkt::Shape) -> &'a Mesh {
        self.0.mesh(shape)
    }
    fn features<'a>(&self, shape: &'a hkt::Shape) -> &'a [usize] {
        self.0.features(shape)
    }
    fn match_to(&self, current: &hkt::Shape, other: &hkt::Shape) -> Result<Vec<Match>, FrameError> {
        let f = &other.features;
        let n = f.len();
        Ok(self
            .0
            .match_to(current, other)?
            .into_iter()
            .map(|m| {
                let i = f.iter().position(|&v| v == m.b).unwrap_or(0);
                Match {
                    b: f[(i + n / 2) % n],
                    ..m
                }
            })
            .collect())
    }
    fn save(&self, shape: &hkt::Shape, w: &mut dyn std::io::Write) -> std::io::Result<()> {
        self.0.save(shape, w)
    }
    fn restore(&self, r: &mut dyn std::io::Read) -> Result<hkt::Shape, FrameError> {
        self.0.restore(r)
    }
}

fn track<P: FrameProcessor>(capture: &Path, out: &Path, cfg: Config, proc: P) -> TrackScore {
    let opts = DaemonOptions {
        input: capture.to_path_buf(),
        out: out.to_path_buf(),
        config: cfg,
        reference: None,
        mode: Mode::Batch,
        print: false,
    };
    let summary = daemon::run(&opts, Arc::new(proc), StopToken::new()).expect("tracker runs");
    assert_eq!(
        summary.good_frames, FRAMES as u64,
        "every simulated frame is good: {:?}",
        summary.failed
    );
    score_run(out, capture, &ScoreParams::default()).expect("scoring works")
}

#[test]
fn seeded_dance_is_tracked_accurately_and_garbage_matches_are_not() {
    let dir = tempfile::tempdir().unwrap();
    let capture = dir.path().join("capture");
    let written = simulate::write_sequence(&capture, &sim_params()).expect("simulates");
    assert_eq!(written.len(), FRAMES);

    let (cfg, p) = processor();
    let real = track(&capture, &dir.path().join("real"), cfg.clone(), p.clone());
    eprintln!(
        "real matches: mean accuracy {:.1} %, median {:.1} %, reference matches {:.1} %, \
         {} switches ({:.2} per 100 object-frames), drift {:+.1} points, {} tracks",
        100.0 * real.mean_accuracy,
        100.0 * real.median_accuracy,
        100.0 * real.ref_match_accuracy,
        real.identity_switches,
        real.switches_per_100_frames,
        real.drift.points,
        real.track_length.tracks
    );
    let garbage = track(&capture, &dir.path().join("garbage"), cfg, Garbage(p));
    eprintln!(
        "garbage matches: mean accuracy {:.1} %, {} switches ({:.2} per 100)",
        100.0 * garbage.mean_accuracy,
        garbage.identity_switches,
        garbage.switches_per_100_frames
    );

    assert_eq!(real.scored_frames, FRAMES - 1, "reference frame left out");
    assert!(
        real.mean_accuracy >= MIN_MEAN_ACCURACY,
        "mean track accuracy {:.3} < {MIN_MEAN_ACCURACY}",
        real.mean_accuracy
    );
    assert!(
        real.switches_per_100_frames <= MAX_SWITCHES_PER_100,
        "{:.2} identity switches per 100 object-frames > {MAX_SWITCHES_PER_100}",
        real.switches_per_100_frames
    );
    // The switch count must see garbage too (measured 44.9 against 10.1).
    assert!(
        garbage.switches_per_100_frames >= real.switches_per_100_frames + 10.0,
        "garbage matches give {:.2} switches per 100 (real {:.2})",
        garbage.switches_per_100_frames,
        real.switches_per_100_frames
    );
    assert!(
        garbage.mean_accuracy <= real.mean_accuracy - MIN_GARBAGE_LOSS,
        "garbage matches still give {:.3} accuracy (real {:.3})",
        garbage.mean_accuracy,
        real.mean_accuracy
    );
}

/// Depth noise of 1 mm per metre (about a sixth of an edge along the normal): the frames
/// are rough enough to be smoothed (`[mesh.smooth]`, on by default), the tracks are more
/// accurate than without it, and the outputs still give every vertex at the file's
/// position (the smoothing moves only what the spectrum sees).
#[test]
fn noisy_dance_is_denoised_and_outputs_keep_the_files_positions() {
    // As many frames as the first test, so that `track` serves both.
    const NOISY_FRAMES: usize = FRAMES;
    let dir = tempfile::tempdir().unwrap();
    let (capture, sim) = depth_noise_capture(dir.path(), NOISY_FRAMES, 0.001);
    let out = dir.path().join("smoothed");
    let smoothed = track_with(&capture, &out, Config::default());
    let mut off = Config::default();
    off.mesh.smooth.iterations = 0;
    let raw = track_with(&capture, &dir.path().join("raw"), off);
    eprintln!(
        "noisy dance: mean accuracy {:.1} % smoothed, {:.1} % not; switches {:.2} / {:.2} per 100",
        100.0 * smoothed.mean_accuracy,
        100.0 * raw.mean_accuracy,
        smoothed.switches_per_100_frames,
        raw.switches_per_100_frames
    );
    for f in 0..NOISY_FRAMES {
        let stem = format!("frame_{f:04}");
        let rec = frame_record(&out, f);
        let d = rec
            .denoise
            .as_ref()
            .expect("smoothing is on: the record says so");
        assert!(d.smoothed && d.roughness > 0.08, "{stem}: {d:?}");
        assert_camera_found(d, &sim, f);
        let file = hkt_track::mesh::io::load(&capture.join(format!("{stem}.ply"))).unwrap();
        // The file's own numbering and positions (before any clean-up).
        let positions = &file.mesh.positions;
        let by_file: std::collections::HashMap<u32, [f64; 3]> = file
            .mesh
            .source_index
            .iter()
            .zip(positions)
            .map(|(&s, &p)| (s, p))
            .collect();
        assert!(!rec.features.is_empty());
        for x in &rec.features {
            assert_eq!(
                by_file.get(&x.vertex),
                Some(&x.position),
                "{stem}: vertex {} is not reported at the file's position",
                x.vertex
            );
        }
    }
    assert!(
        smoothed.mean_accuracy >= raw.mean_accuracy + MIN_DENOISE_GAIN,
        "smoothing gains {:.3} - {:.3} < {MIN_DENOISE_GAIN}",
        smoothed.mean_accuracy,
        raw.mean_accuracy
    );
}

/// The seeded dance of [`sim_params`] at 10k vertices a frame (the paper's size: at
/// 256 x 256 pixels depth noise matters less and the smoothing costs a little), with depth
/// noise of `depth` (a fraction of the depth) and no other noise, written under `dir`.
fn depth_noise_capture(dir: &Path, frames: usize, depth: f64) -> (std::path::PathBuf, SimParams) {
    let capture = dir.join("capture");
    let sim = SimParams {
        frames,
        capture: CaptureParams {
            resolution: 328,
            noise_edge: 0.0,
            noise_depth: depth,
            ..sim_params().capture
        },
        ..sim_params()
    };
    simulate::write_sequence(&capture, &sim).expect("simulates");
    (capture, sim)
}

/// The tracker's record of frame `f` in its output folder `out`.
fn frame_record(out: &Path, f: usize) -> hkt_track::export::FrameRecord {
    let path = out.join(format!("frames/frame_{f:04}.tracks.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path:?}: {e}"))
}

/// [`track`] with the real processor of `cfg`.
fn track_with(capture: &Path, out: &Path, cfg: Config) -> TrackScore {
    let p = HktProcessor::from_config(&cfg);
    track(capture, out, cfg, p)
}

/// The frame was smoothed along the rays of a camera fitted to its noise, and that camera
/// is the simulator's (within 2 % of its distance).
fn assert_camera_found(d: &hkt_track::export::DenoiseRecord, sim: &SimParams, frame: usize) {
    use hkt_track::mesh::smooth::SmoothMethod;
    assert_eq!(d.method, Some(SmoothMethod::Rays), "frame {frame}: {d:?}");
    let fit = d.rays.expect("a camera is fitted");
    let eye = sim.camera(frame).eye;
    let hkt_track::mesh::smooth::Sensor::Centre(c) = fit.sensor else {
        panic!("frame {frame}: a camera 3 m away is a centre: {fit:?}");
    };
    let off = hkt_track::mesh::dist(c, eye);
    assert!(
        off < 0.02 * sim.camera_distance,
        "frame {frame}: camera fitted at {c:?}, {off:.3} m from the simulator's {eye:?}"
    );
}

/// Depth noise of 1 % of the depth (about 4 lateral vertex spacings at 10k vertices: the
/// issue's wording): smoothing along the rays of the camera fitted to the noise tracks
/// far better than Taubin smoothing, which leaves noise a few edges long.
#[test]
fn one_percent_depth_noise_is_smoothed_along_rays() {
    let dir = tempfile::tempdir().unwrap();
    let (capture, sim) = depth_noise_capture(dir.path(), FRAMES, 0.01);
    let out = dir.path().join("rays");
    let rays = track_with(&capture, &out, Config::default());
    let mut taubin_cfg = Config::default();
    taubin_cfg.mesh.smooth.method = hkt_track::mesh::smooth::SmoothMethod::Taubin;
    let taubin = track_with(&capture, &dir.path().join("taubin"), taubin_cfg);
    eprintln!(
        "1 % depth noise: mean accuracy {:.1} % along rays, {:.1} % Taubin; switches {:.2} / {:.2} per 100",
        100.0 * rays.mean_accuracy,
        100.0 * taubin.mean_accuracy,
        rays.switches_per_100_frames,
        taubin.switches_per_100_frames
    );
    for f in 0..FRAMES {
        let rec = frame_record(&out, f);
        let d = rec.denoise.as_ref().expect("smoothing is on");
        assert_camera_found(d, &sim, f);
        let noise = d.rays.unwrap().noise;
        assert!(
            (3.0..5.0).contains(&noise),
            "frame {f}: depth noise {noise}"
        );
    }
    assert!(
        rays.mean_accuracy >= MIN_RAYS_ACCURACY,
        "{:.3} < {MIN_RAYS_ACCURACY}",
        rays.mean_accuracy
    );
    assert!(
        rays.mean_accuracy >= taubin.mean_accuracy + MIN_RAYS_GAIN,
        "along rays {:.3}, Taubin {:.3}: gain < {MIN_RAYS_GAIN}",
        rays.mean_accuracy,
        taubin.mean_accuracy
    );
}

/// Mean accuracy at 1 % depth noise along rays: measured 81.2 % (session 24; switches
/// 10.6 per 100 object-frames), margin about 11 points; 87.0 % since the surface carry
/// (session 26; switches 8.32).
const MIN_RAYS_ACCURACY: f64 = 0.70;
/// Its gain over Taubin smoothing there: measured 81.2 - 36.4 = 44.8 points (Taubin:
/// 63.3 switches per 100); margin about half. Session 26: 87.0 - 43.4 = 43.6.
const MIN_RAYS_GAIN: f64 = 0.25;

/// Mean accuracy the smoothing must add on the noisy dance. Measured 65.1 -> 77.1 %
/// (12.0 points; switches 24.9 -> 13.5 per 100 object-frames) at the default 3
/// iterations (79.3 % at 10). Since the tracker polishes and smooths its exported points
/// (session 17), which the noisy frames gain from too, 77.8 -> 82.5 % (4.7 points;
/// switches 14.6 -> 11.1); margin about half. Along rays (session 24), 79.7 -> 83.3 %
/// (3.6 points; switches 10.4 -> 6.6). Since the tracker carries points by aligning the
/// surface around them (session 26, `tracks.carry_radius`), which steadies the tracks
/// on the frames that are not denoised too, 86.8 -> 88.1 % (1.3 points; switches 6.60 ->
/// 6.44); margin about half. (The 1 % depth test below keeps the large gain.)
const MIN_DENOISE_GAIN: f64 = 0.006;
