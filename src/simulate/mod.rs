//! Capture simulator: a skinned MakeHuman body seen by a virtual depth camera.
//!
//! The body ([`Body`]: MakeHuman `notoes.obj`, its MPFB2 rig and skinning weights, shipped
//! in `data/makehuman/` and embedded in the binary) is posed by a [`Motion`] (the shipped
//! walk cycle or a seeded dance) with linear blend skinning, then seen by a single-view
//! depth camera ([`capture()`]): each frame is a fresh open triangle mesh with holes, and
//! every vertex carries its ground-truth surface point on the template ([`truth`]).
//! [`write_sequence`] writes frames as `frame_NNNN.ply` + `frame_NNNN.truth` atomically,
//! optionally at the frame rate, so it can feed `hkt-track watch` live.
//!
//! ```
//! use hkt_track::simulate::{self, Body, CaptureParams, Motion, SimParams};
//! let body = Body::default_body();
//! let motion = Motion::Dance { seed: 1 };
//! let posed = body.pose(&motion, 0.5); // template numbering, 12 272 vertices
//! assert_eq!(posed.vertex_count(), body.template().vertex_count());
//!
//! let params = SimParams { capture: CaptureParams { resolution: 96, ..Default::default() }, ..Default::default() };
//! let cap = simulate::capture(&posed, &params.camera(0), &params.capture, 7);
//! assert_eq!(cap.truth.len(), cap.mesh.vertex_count());
//! // Each vertex is the surface point it claims (no noise here).
//! let p = cap.truth[0].on(&posed);
//! assert!(hkt_track::mesh::dist(p, cap.mesh.positions[0]) < 1e-9);
//! ```

mod body;
pub mod capture;
mod motion;
pub mod rig;
pub mod truth;

pub use body::{parse_obj, Body};
pub use capture::{capture, Capture, CaptureParams};
pub use motion::{Motion, DANCE_PERIOD_S};
pub use truth::{FrameTruth, SurfacePoint};

pub use crate::render::raster::Camera;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Simulator errors.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Embedded or shipped data is malformed.
    #[error("{what}: {detail}")]
    Data {
        /// Which data.
        what: String,
        /// What is wrong.
        detail: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A truth file is malformed.
    #[error("{path}: {detail}")]
    Truth {
        /// File.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// A mesh could not be written.
    #[error(transparent)]
    Mesh(#[from] crate::mesh::io::MeshError),
    /// Parameters that cannot work.
    #[error("invalid simulation parameters: {0}")]
    Params(String),
}

/// A whole simulated sequence.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SimParams {
    /// Number of frames.
    pub frames: usize,
    /// Capture rate: simulated seconds between frames are `1 / fps`.
    pub fps: f64,
    /// Write frames in real time at `fps` (false: as fast as possible).
    pub realtime: bool,
    /// The motion.
    #[serde(serialize_with = "ser_motion")]
    pub motion: Motion,
    /// Motion time of frame 0, seconds.
    pub start_s: f64,
    /// How the camera captures.
    pub capture: CaptureParams,
    /// Camera turns this many degrees about the body per frame (0: fixed, facing it).
    pub orbit_deg_per_frame: f64,
    /// Camera distance from the body's centre, metres.
    pub camera_distance: f64,
    /// Seed of noise and holes (each frame gets its own stream).
    pub seed: u64,
}

fn ser_motion<S: serde::Serializer>(m: &Motion, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&match m {
        Motion::Rest => "rest".to_string(),
        Motion::Walk => "walk".to_string(),
        Motion::Dance { seed } => format!("dance (seed {seed})"),
    })
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            frames: 60,
            fps: 30.0,
            realtime: false,
            motion: Motion::Dance { seed: 0 },
            start_s: 0.0,
            capture: CaptureParams::default(),
            orbit_deg_per_frame: 0.0,
            camera_distance: 3.0,
            seed: 0,
        }
    }
}

/// Centre of the framed region (a little above the body's middle) in template coordinates.
const FRAME_CENTER: [f64; 3] = [0.0, 0.05, 0.0];
/// Height of the framed region in metres (room for raised arms).
const FRAME_HEIGHT: f64 = 2.2;

impl SimParams {
    /// Motion time of frame `i`, seconds.
    pub fn time_of(&self, i: usize) -> f64 {
        self.start_s + i as f64 / self.fps
    }

    /// The depth camera of frame `i`: in front of the body (+Z), slightly raised, turned by
    /// the orbit, framing a 2.2 m tall region.
    pub fn camera(&self, i: usize) -> Camera {
        let fov = 2.0
            * (0.5 * FRAME_HEIGHT / self.camera_distance)
                .atan()
                .to_degrees();
        Camera::orbit(
            FRAME_CENTER,
            self.camera_distance,
            0.3,
            self.orbit_deg_per_frame * i as f64,
            fov,
        )
    }

    fn check(&self) -> Result<(), SimError> {
        let p = &self.capture;
        let bad = |s: &str| Err(SimError::Params(s.to_string()));
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return bad("fps must be a positive number");
        }
        if p.resolution < 8 || p.resolution > 8192 {
            return bad("resolution must lie in 8..=8192");
        }
        if !(p.scale.is_finite() && p.scale > 0.0) {
            return bad("scale must be positive");
        }
        if !(p.noise_edge >= 0.0 && p.noise_depth >= 0.0) {
            return bad("noise must be >= 0");
        }
        if self.camera_distance.is_nan() || self.camera_distance <= 0.5 {
            return bad("camera distance must exceed 0.5 m");
        }
        Ok(())
    }
}

/// One simulated frame, in memory.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Frame index.
    pub index: usize,
    /// Motion time, seconds.
    pub time_s: f64,
    /// The camera that captured it.
    pub camera: Camera,
    /// The full posed body (template numbering).
    pub posed: crate::mesh::Mesh,
    /// The capture.
    pub capture: Capture,
}

/// Frame-by-frame simulation with one body.
#[derive(Clone, Debug)]
pub struct Simulator {
    /// The body.
    pub body: Body,
    /// The parameters.
    pub params: SimParams,
}

impl Simulator {
    /// A simulator with the shipped body.
    pub fn new(params: SimParams) -> Result<Self, SimError> {
        params.check()?;
        Ok(Self {
            body: Body::default_body(),
            params,
        })
    }

    /// Simulate frame `i` (deterministic: depends only on the parameters and `i`).
    pub fn frame(&self, i: usize) -> Frame {
        let time_s = self.params.time_of(i);
        let camera = self.params.camera(i);
        let posed = self.body.pose(&self.params.motion, time_s);
        let seed = self.params.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (i as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
        let capture = capture(&posed, &camera, &self.params.capture, seed);
        Frame {
            index: i,
            time_s,
            camera,
            posed,
            capture,
        }
    }
}

/// What [`write_sequence`] wrote for one frame.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FrameWritten {
    /// Frame index.
    pub index: usize,
    /// The PLY.
    pub mesh: PathBuf,
    /// The truth file.
    pub truth: PathBuf,
    /// Vertices in the frame.
    pub vertices: usize,
    /// Triangles in the frame.
    pub faces: usize,
    /// Seconds spent simulating (posing and capturing) the frame.
    pub simulate_s: f64,
    /// Seconds spent writing it.
    pub write_s: f64,
}

/// Name of frame `i`'s mesh file.
pub fn frame_name(i: usize) -> String {
    format!("frame_{i:04}.ply")
}

/// Name of frame `i`'s truth file.
pub fn truth_name(i: usize) -> String {
    format!("frame_{i:04}.truth")
}

/// Simulate and write a sequence into `out_dir` (created if missing): `sequence.json`
/// (parameters and cameras), then per frame `frame_NNNN.truth` and `frame_NNNN.ply`, each
/// written to a hidden temporary file and renamed, the truth first so a watcher that sees a
/// PLY finds its truth. With `realtime`, frame `i` is not written before `i / fps` seconds.
pub fn write_sequence(out_dir: &Path, params: &SimParams) -> Result<Vec<FrameWritten>, SimError> {
    write_sequence_with(out_dir, params, |_| {})
}

/// [`write_sequence`] with a callback after each frame (progress, logging).
pub fn write_sequence_with(
    out_dir: &Path,
    params: &SimParams,
    mut each: impl FnMut(&FrameWritten),
) -> Result<Vec<FrameWritten>, SimError> {
    let sim = Simulator::new(params.clone())?;
    std::fs::create_dir_all(out_dir).map_err(|e| SimError::Io {
        path: out_dir.to_path_buf(),
        source: e,
    })?;
    let meta = serde_json::json!({
        "format": "hkt-track simulated sequence 1",
        "template": "data/makehuman/notoes.obj (fan-triangulated; truth triangles index it)",
        "template_vertices": sim.body.template().vertex_count(),
        "template_triangles": sim.body.template().face_count(),
        "coordinates": "template frame: Y up, body faces +Z, metres (times capture.scale)",
        "params": params,
        "cameras": (0..params.frames).map(|i| params.camera(i)).collect::<Vec<_>>(),
        "times_s": (0..params.frames).map(|i| params.time_of(i)).collect::<Vec<_>>(),
    });
    truth::write_atomic(
        &out_dir.join("sequence.json"),
        serde_json::to_string_pretty(&meta)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    let start = Instant::now();
    let mut out = Vec::with_capacity(params.frames);
    for i in 0..params.frames {
        let t0 = Instant::now();
        let frame = sim.frame(i);
        let simulate_s = t0.elapsed().as_secs_f64();
        if params.realtime {
            let due = Duration::from_secs_f64(i as f64 / params.fps);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        let t1 = Instant::now();
        let mesh_path = out_dir.join(frame_name(i));
        let truth_path = out_dir.join(truth_name(i));
        truth::save(
            &truth_path,
            &FrameTruth {
                frame: i as u32,
                time_s: frame.time_s,
                template_vertices: sim.body.template().vertex_count() as u32,
                template_triangles: sim.body.template().face_count() as u32,
                points: frame.capture.truth.clone(),
            },
        )?;
        crate::mesh::io::save_ply(&mesh_path, &frame.capture.mesh, None)?;
        let w = FrameWritten {
            index: i,
            mesh: mesh_path,
            truth: truth_path,
            vertices: frame.capture.mesh.vertex_count(),
            faces: frame.capture.mesh.face_count(),
            simulate_s,
            write_s: t1.elapsed().as_secs_f64(),
        };
        each(&w);
        out.push(w);
    }
    Ok(out)
}
