//! Pairs of meshes with ground truth, built from real meshes.
//!
//! Every [`Pair`] names a complete *target* mesh and maps each vertex of its two shapes to
//! a point of that target ([`SurfacePoint`]), plus, for each vertex of A, whether its true
//! counterpart was captured in B (`present_a`; a match from an absent point is a
//! hallucination). The builders:
//!
//! | name | A | B |
//! |---|---|---|
//! | `pose` | body, rest | body posed by its rig (dance, linear blend skinning) |
//! | `partial` | body, complete | single-view depth capture of it (simulator camera) |
//! | `partial-pose` | body, complete, rest | depth capture of the posed body |
//! | `partial-partial` | capture of the rest body, front | capture of the posed body, 35 degrees aside |
//! | `noise` | body | body + Gaussian noise, sigma = 10 % of the mean edge length |
//! | `holes` | body | body with punched holes |
//! | `scale-0.5`, `scale-2` | body | body scaled by 0.5 / 2 |
//! | `shuffle` | body | body with its vertices in random order |
//! | `james` | real open face scan (`scans/james.obj`) | the same scan, bent |
//! | `man-partial` | CGAL man, complete | z-buffer single-view partial of it |
//!
//! The body is the MakeHuman mesh embedded in the binary (via `simulate`), so every body
//! pair builds without the data folder; only `james` and `man-partial` read files.
//! Capture truths are surface points; a target point counts as present in a capture when
//! a captured point lies within 1.5 mean edge lengths of it.
//!
//! The same functions build pairs from any mesh ([`PairKind::build`]), which is how the
//! always-run tests use them on generated shapes.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::perturb::{self, BendParams, ViewParams};
use super::{EvalError, SurfacePoint};
use crate::mesh::{dist, Mesh};

/// A complete mesh on which the truth of one or more pairs is expressed.
#[derive(Clone, Debug)]
pub struct Target {
    /// Short name (cache key for geodesic solvers and spectra).
    pub name: String,
    /// The mesh.
    pub mesh: Mesh,
}

/// Two shapes with ground truth on a complete target.
#[derive(Clone, Debug)]
pub struct Pair {
    /// Pair name (`partial`, `noise`, ...).
    pub name: String,
    /// One line saying how it was made.
    pub description: String,
    /// First shape (vertex numbering = its own; `source_index` is the identity).
    pub a: Mesh,
    /// Second shape.
    pub b: Mesh,
    /// Cache key of A's mesh (shapes with the same key are identical).
    pub a_key: String,
    /// Cache key of B's mesh.
    pub b_key: String,
    /// The complete target.
    pub target: Arc<Target>,
    /// For each vertex of A, its point on the target.
    pub truth_a: Vec<SurfacePoint>,
    /// For each vertex of B, its point on the target.
    pub truth_b: Vec<SurfacePoint>,
    /// For each vertex of A, whether its counterpart is present in B.
    pub present_a: Vec<bool>,
}

impl Pair {
    /// Share of A's vertices present in B.
    pub fn overlap(&self) -> f64 {
        let n = self.present_a.len().max(1);
        self.present_a.iter().filter(|&&p| p).count() as f64 / n as f64
    }

    /// Check that the truth arrays fit the meshes and point at target vertices.
    pub fn check(&self) -> Result<(), EvalError> {
        let err = |reason: String| EvalError::Pair {
            pair: self.name.clone(),
            reason,
        };
        if self.truth_a.len() != self.a.vertex_count()
            || self.present_a.len() != self.a.vertex_count()
        {
            return Err(err(
                "truth_a / present_a do not match A's vertex count".into()
            ));
        }
        if self.truth_b.len() != self.b.vertex_count() {
            return Err(err("truth_b does not match B's vertex count".into()));
        }
        let nt = self.target.mesh.vertex_count() as u32;
        for sp in self.truth_a.iter().chain(&self.truth_b) {
            if sp.verts.iter().any(|&v| v >= nt) {
                return Err(err(format!("truth refers to target vertex beyond {nt}")));
            }
        }
        Ok(())
    }

    /// A pair whose shapes are both made of target vertices: `a_old[i]` / `b_old[j]` are
    /// the target vertices of A's vertex `i` / B's vertex `j`.
    #[allow(clippy::too_many_arguments)]
    pub fn from_vertex_maps(
        name: &str,
        description: &str,
        target: Arc<Target>,
        a: Mesh,
        a_key: String,
        a_old: &[u32],
        b: Mesh,
        b_key: String,
        b_old: &[u32],
    ) -> Self {
        let mut in_b = vec![false; target.mesh.vertex_count()];
        for &o in b_old {
            in_b[o as usize] = true;
        }
        let present_a = a_old.iter().map(|&o| in_b[o as usize]).collect();
        Self {
            name: name.into(),
            description: description.into(),
            a,
            b,
            a_key,
            b_key,
            truth_a: a_old.iter().map(|&o| SurfacePoint::vertex(o)).collect(),
            truth_b: b_old.iter().map(|&o| SurfacePoint::vertex(o)).collect(),
            present_a,
            target,
        }
    }
}

/// For each point of `truth_a`, whether some point of `truth_b` lies within `radius`
/// (Euclidean, on the rest target: at the scale of a few edges it equals the geodesic).
pub fn present_by_radius(
    target: &Mesh,
    truth_a: &[SurfacePoint],
    truth_b: &[SurfacePoint],
    radius: f64,
) -> Vec<bool> {
    // A uniform hash grid with cells of the radius: each query looks at 27 cells. (A
    // kd-tree splits badly on point sets that are flat in one axis.)
    let r = radius.max(f64::MIN_POSITIVE);
    let cell = |p: [f64; 3]| {
        [
            (p[0] / r).floor() as i64,
            (p[1] / r).floor() as i64,
            (p[2] / r).floor() as i64,
        ]
    };
    let mut grid: HashMap<[i64; 3], Vec<[f64; 3]>> = HashMap::new();
    for p in truth_b {
        let q = p.position(target);
        grid.entry(cell(q)).or_default().push(q);
    }
    truth_a
        .iter()
        .map(|p| {
            let q = p.position(target);
            let c = cell(q);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(v) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                            if v.iter().any(|&b| dist(b, q) <= radius) {
                                return true;
                            }
                        }
                    }
                }
            }
            false
        })
        .collect()
}

/// Simulator truth (template triangle + barycentric weights) as target surface points.
pub fn from_sim_truth(
    template: &Mesh,
    pts: &[crate::simulate::truth::SurfacePoint],
) -> Vec<SurfacePoint> {
    pts.iter()
        .map(|p| SurfacePoint::on_face(template, p.triangle as usize, p.bary))
        .collect()
}

impl Pair {
    /// A pair whose shapes carry truth as surface points (e.g. depth-camera captures);
    /// an A point is present in B when a B point lies within `radius` of it.
    #[allow(clippy::too_many_arguments)]
    pub fn from_points(
        name: &str,
        description: &str,
        target: Arc<Target>,
        a: Mesh,
        a_key: String,
        truth_a: Vec<SurfacePoint>,
        b: Mesh,
        b_key: String,
        truth_b: Vec<SurfacePoint>,
        radius: f64,
    ) -> Self {
        let present_a = present_by_radius(&target.mesh, &truth_a, &truth_b, radius);
        Self {
            name: name.into(),
            description: description.into(),
            a,
            b,
            a_key,
            b_key,
            truth_a,
            truth_b,
            present_a,
            target,
        }
    }
}

/// The kinds of pair, independent of which mesh they are built from.
#[derive(Clone, Debug, PartialEq)]
pub enum PairKind {
    /// A = target, B = target deformed (same connectivity).
    Deformed,
    /// A = target, B = visible part of the target.
    Partial,
    /// A = target, B = visible part of the deformed target.
    PartialDeformed,
    /// A = visible part of the target from one side, B = visible part of the deformed target
    /// from another.
    PartialPartial,
    /// A = target, B = target + Gaussian noise.
    Noise,
    /// A = target, B = target with holes.
    Holes,
    /// A = target, B = target scaled.
    Scale(f64),
    /// A = target, B = target with shuffled vertices.
    Shuffle,
}

/// Knobs shared by the builders.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PairParams {
    /// Seed for noise, holes and shuffles.
    pub seed: u64,
    /// Noise sigma relative to the mean edge length (paper: 0.1).
    pub noise_rel: f64,
    /// Number of holes.
    pub holes: usize,
    /// Hole radius relative to sqrt(area).
    pub hole_radius_rel: f64,
    /// Bend used as the deformation where no rig is available.
    pub bend: BendParams,
    /// Camera for the single-view partial scans.
    pub view: ViewParams,
    /// Angle (degrees, about the long axis) between the two views of `partial-partial`.
    pub second_view_deg: f64,
}

impl Default for PairParams {
    fn default() -> Self {
        Self {
            seed: 0x5eed,
            noise_rel: 0.1,
            holes: 6,
            hole_radius_rel: 0.04,
            bend: BendParams::default(),
            view: ViewParams::default(),
            second_view_deg: 35.0,
        }
    }
}

/// Rotate a direction about the mesh's longest bounding-box axis by `deg` degrees.
fn rotate_about_long_axis(mesh: &Mesh, dir: [f64; 3], deg: f64) -> [f64; 3] {
    let (lo, hi) = mesh.bounding_box().unwrap_or(([0.0; 3], [1.0; 3]));
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let axis = (0..3)
        .max_by(|&a, &b| ext[a].total_cmp(&ext[b]))
        .unwrap_or(1);
    let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
    let (s, c) = deg.to_radians().sin_cos();
    let mut out = dir;
    out[i] = c * dir[i] - s * dir[j];
    out[j] = s * dir[i] + c * dir[j];
    out
}

impl PairKind {
    /// Build a pair of this kind on `target`. `deformed` is the target in another pose
    /// (same vertices and faces); when `None` the bend of `params.bend` stands in.
    pub fn build(
        &self,
        name: &str,
        target: Arc<Target>,
        deformed: Option<(&Mesh, &str)>,
        params: &PairParams,
    ) -> Result<Pair, EvalError> {
        let t = &target.mesh;
        let n = t.vertex_count() as u32;
        let ident: Vec<u32> = (0..n).collect();
        let tkey = target.name.clone();
        let bent;
        let (deformed, dkey, dwhat) = match deformed {
            Some((m, how)) => {
                if m.vertex_count() != t.vertex_count() || m.faces != t.faces {
                    return Err(EvalError::Pair {
                        pair: name.into(),
                        reason: "deformed mesh does not share the target's connectivity".into(),
                    });
                }
                (m, format!("{tkey}/{how}"), how.to_string())
            }
            None => {
                bent = perturb::bend(t, &params.bend);
                (
                    &bent,
                    format!("{tkey}/bend{}", params.bend.angle_deg),
                    format!("bent {} degrees", params.bend.angle_deg),
                )
            }
        };
        let pair = match self {
            PairKind::Deformed => Pair::from_vertex_maps(
                name,
                &format!("{tkey}: rest vs {dwhat}"),
                target.clone(),
                t.clone(),
                tkey.clone(),
                &ident,
                deformed.clone(),
                dkey,
                &ident,
            ),
            PairKind::Partial => {
                let (b, b_old) = perturb::visible_part(t, &params.view);
                Pair::from_vertex_maps(
                    name,
                    &format!("{tkey}: complete vs single-view partial"),
                    target.clone(),
                    t.clone(),
                    tkey.clone(),
                    &ident,
                    b,
                    format!("{tkey}/view0"),
                    &b_old,
                )
            }
            PairKind::PartialDeformed => {
                let (b, b_old) = perturb::visible_part(deformed, &params.view);
                Pair::from_vertex_maps(
                    name,
                    &format!("{tkey}: complete rest vs single-view partial, {dwhat}"),
                    target.clone(),
                    t.clone(),
                    tkey.clone(),
                    &ident,
                    b,
                    format!("{dkey}/view0"),
                    &b_old,
                )
            }
            PairKind::PartialPartial => {
                let (a, a_old) = perturb::visible_part(t, &params.view);
                let mut v2 = params.view.clone();
                let d1 = perturb::view_direction(t, &params.view);
                v2.direction = Some(rotate_about_long_axis(t, d1, params.second_view_deg));
                let (b, b_old) = perturb::visible_part(deformed, &v2);
                Pair::from_vertex_maps(
                    name,
                    &format!(
                        "{tkey}: partial rest (front) vs partial {dwhat} ({} degrees aside)",
                        params.second_view_deg
                    ),
                    target.clone(),
                    a,
                    format!("{tkey}/view0"),
                    &a_old,
                    b,
                    format!("{dkey}/view{}", params.second_view_deg),
                    &b_old,
                )
            }
            PairKind::Noise => Pair::from_vertex_maps(
                name,
                &format!(
                    "{tkey}: clean vs Gaussian noise sigma = {} mean edge",
                    params.noise_rel
                ),
                target.clone(),
                t.clone(),
                tkey.clone(),
                &ident,
                perturb::gaussian_noise(t, params.noise_rel, params.seed),
                format!("{tkey}/noise{}/{}", params.noise_rel, params.seed),
                &ident,
            ),
            PairKind::Holes => {
                let (b, b_old) =
                    perturb::punch_holes(t, params.holes, params.hole_radius_rel, params.seed);
                Pair::from_vertex_maps(
                    name,
                    &format!(
                        "{tkey}: complete vs {} holes of radius {} sqrt(area)",
                        params.holes, params.hole_radius_rel
                    ),
                    target.clone(),
                    t.clone(),
                    tkey.clone(),
                    &ident,
                    b,
                    format!("{tkey}/holes/{}", params.seed),
                    &b_old,
                )
            }
            PairKind::Scale(s) => Pair::from_vertex_maps(
                name,
                &format!("{tkey}: original vs scaled {s}x"),
                target.clone(),
                t.clone(),
                tkey.clone(),
                &ident,
                perturb::scaled(t, *s),
                format!("{tkey}/scale{s}"),
                &ident,
            ),
            PairKind::Shuffle => {
                let (b, b_old) = perturb::shuffled(t, params.seed);
                Pair::from_vertex_maps(
                    name,
                    &format!("{tkey}: original vs vertices in random order"),
                    target.clone(),
                    t.clone(),
                    tkey.clone(),
                    &ident,
                    b,
                    format!("{tkey}/shuffle/{}", params.seed),
                    &b_old,
                )
            }
        };
        pair.check()?;
        Ok(pair)
    }
}

/// Every pair name [`build_pair`] knows, in table order.
pub const PAIR_NAMES: &[&str] = &[
    "pose",
    "partial",
    "partial-pose",
    "partial-partial",
    "noise",
    "holes",
    "scale-0.5",
    "scale-2",
    "shuffle",
    "james",
    "man-partial",
];

/// The pairs `hkt-track eval` runs when none are named.
pub const DEFAULT_PAIRS: &[&str] = &[
    "pose",
    "partial",
    "partial-pose",
    "partial-partial",
    "noise",
    "holes",
    "scale-0.5",
    "scale-2",
    "shuffle",
    "james",
];

/// The dance pose used for the `pose` pairs: seed and time (seconds). At a quarter of the
/// 4 s period the arms, legs and torso are far from rest.
pub const POSE_DANCE: (u64, f64) = (0, 1.0);

/// Azimuth (degrees) of the second camera of `partial-partial`.
pub const SECOND_VIEW_DEG: f64 = 35.0;

/// Loads (once) the meshes the pairs are built from: the MakeHuman body shipped in the
/// binary (posed by its rig and captured by the simulator's depth camera), and real meshes
/// from the data folder.
#[derive(Debug)]
pub struct Library {
    data_dir: PathBuf,
    sim: Option<crate::simulate::Body>,
    body: Option<Arc<Target>>,
    man: Option<Arc<Target>>,
    james: Option<Arc<Target>>,
}

impl Library {
    /// A library reading real meshes from `data_dir` (the `shared/data` folder).
    pub fn new(data_dir: &Path) -> Self {
        Self {
            data_dir: data_dir.to_path_buf(),
            sim: None,
            body: None,
            man: None,
            james: None,
        }
    }

    /// Load a mesh file as a target (vertex numbering reset to the loaded order).
    fn load_target(&self, rel: &str, name: &str) -> Result<Arc<Target>, EvalError> {
        let path = self.data_dir.join(rel);
        let loaded = crate::mesh::io::load(&path).map_err(|e| EvalError::Input {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let m = loaded.mesh;
        // Pair meshes number their vertices 0..n so that matcher output maps straight back.
        let mesh = Mesh::new(m.positions, m.faces);
        Ok(Arc::new(Target {
            name: name.into(),
            mesh,
        }))
    }

    /// The simulator's skinned body (embedded in the binary; no data folder needed).
    pub fn sim_body(&mut self) -> &crate::simulate::Body {
        self.sim
            .get_or_insert_with(crate::simulate::Body::default_body)
    }

    /// The MakeHuman body's rest template (`notoes.obj`, the simulator's triangulation).
    pub fn body(&mut self) -> Arc<Target> {
        if self.body.is_none() {
            let t = self.sim_body().template().clone();
            self.body = Some(Arc::new(Target {
                name: "body".into(),
                mesh: Mesh::new(t.positions, t.faces),
            }));
        }
        self.body.clone().expect("just set")
    }

    /// The body posed by its rig ([`POSE_DANCE`]), same vertices and faces as [`Library::body`].
    pub fn posed_body(&mut self) -> Mesh {
        let (seed, t) = POSE_DANCE;
        let m = self
            .sim_body()
            .pose(&crate::simulate::Motion::Dance { seed }, t);
        Mesh::new(m.positions, m.faces)
    }

    /// The CGAL man (`cgal/man.off`).
    pub fn man(&mut self) -> Result<Arc<Target>, EvalError> {
        if self.man.is_none() {
            self.man = Some(self.load_target("cgal/man.off", "man")?);
        }
        Ok(self.man.clone().expect("just set"))
    }

    /// The real open face scan (`scans/james.obj`).
    pub fn james(&mut self) -> Result<Arc<Target>, EvalError> {
        if self.james.is_none() {
            self.james = Some(self.load_target("scans/james.obj", "james")?);
        }
        Ok(self.james.clone().expect("just set"))
    }
}

/// A single-view capture of `posed` (the body with template faces) by the simulator's
/// depth camera at `azimuth_deg`, with its truth on the rest template.
pub fn capture_body(
    template: &Mesh,
    posed: &Mesh,
    azimuth_deg: f64,
    seed: u64,
) -> (Mesh, Vec<SurfacePoint>) {
    let sp = crate::simulate::SimParams {
        orbit_deg_per_frame: azimuth_deg,
        ..crate::simulate::SimParams::default()
    };
    let cap = crate::simulate::capture(posed, &sp.camera(1), &sp.capture, seed);
    let truth = from_sim_truth(template, &cap.truth);
    (Mesh::new(cap.mesh.positions, cap.mesh.faces), truth)
}

/// Radius within which a captured point stands for a target point (`present_a`): one and
/// a half of the coarser of the two samplings' mean edge lengths.
fn presence_radius(target: &Mesh, capture: &Mesh) -> f64 {
    1.5 * target.mean_edge_length().max(capture.mean_edge_length())
}

/// The body pairs whose B (and A) are depth-camera captures by the simulator.
fn body_capture_pair(
    name: &str,
    lib: &mut Library,
    params: &PairParams,
) -> Result<Pair, EvalError> {
    let body = lib.body();
    let t = &body.mesh;
    let ident: Vec<SurfacePoint> = (0..t.vertex_count() as u32)
        .map(SurfacePoint::vertex)
        .collect();
    let (seed, time) = POSE_DANCE;
    let posed_key = format!("body/dance{seed}@{time}");
    let pair = match name {
        "partial" => {
            let (b, tb) = capture_body(t, t, 0.0, params.seed);
            let r = presence_radius(t, &b);
            Pair::from_points(
                name,
                "body: complete rest vs single-view depth capture of it",
                body.clone(),
                t.clone(),
                "body".into(),
                ident,
                b,
                "body/capture0".into(),
                tb,
                r,
            )
        }
        "partial-pose" => {
            let posed = lib.posed_body();
            let (b, tb) = capture_body(t, &posed, 0.0, params.seed);
            let r = presence_radius(t, &b);
            Pair::from_points(
                name,
                &format!("body: complete rest vs depth capture of the dance pose (seed {seed}, {time} s)"),
                body.clone(),
                t.clone(),
                "body".into(),
                ident,
                b,
                format!("{posed_key}/capture0"),
                tb,
                r,
            )
        }
        "partial-partial" => {
            let posed = lib.posed_body();
            let (a, ta) = capture_body(t, t, 0.0, params.seed);
            let (b, tb) = capture_body(t, &posed, SECOND_VIEW_DEG, params.seed ^ 1);
            let r = presence_radius(&a, &b);
            Pair::from_points(
                name,
                &format!(
                    "body: capture of the rest pose (front) vs capture of the dance pose {SECOND_VIEW_DEG} degrees aside"
                ),
                body.clone(),
                a,
                "body/capture0".into(),
                ta,
                b,
                format!("{posed_key}/capture{SECOND_VIEW_DEG}"),
                tb,
                r,
            )
        }
        _ => unreachable!("only called for capture pairs"),
    };
    pair.check()?;
    Ok(pair)
}

/// Build the pair called `name` from the library's meshes.
pub fn build_pair(name: &str, lib: &mut Library, params: &PairParams) -> Result<Pair, EvalError> {
    if matches!(name, "partial" | "partial-pose" | "partial-partial") {
        return body_capture_pair(name, lib, params);
    }
    let body_kind = match name {
        "pose" => Some(PairKind::Deformed),
        "noise" => Some(PairKind::Noise),
        "holes" => Some(PairKind::Holes),
        "scale-0.5" => Some(PairKind::Scale(0.5)),
        "scale-2" => Some(PairKind::Scale(2.0)),
        "shuffle" => Some(PairKind::Shuffle),
        _ => None,
    };
    if let Some(kind) = body_kind {
        let body = lib.body();
        let posed = lib.posed_body();
        let (seed, t) = POSE_DANCE;
        let how = format!("dance{seed}@{t}");
        return kind.build(name, body, Some((&posed, &how)), params);
    }
    match name {
        "james" => {
            let james = lib.james()?;
            // A face scan: a gentler bend about its middle (a nod), the scan stays open.
            let bend = BendParams {
                angle_deg: 25.0,
                band_start: 0.35,
                band_end: 0.65,
                ..BendParams::default()
            };
            let p = PairParams {
                bend,
                ..params.clone()
            };
            let mut pair = PairKind::Deformed.build(name, james, None, &p)?;
            pair.description = "james.obj (real open scan) vs itself bent 25 degrees".into();
            Ok(pair)
        }
        _ if name.starts_with("capture:") => {
            // Any mesh file against a depth capture of it: the simulator's camera looking
            // 17 degrees (about the long axis) off the shortest axis, at 40 degrees field
            // of view and a 300-pixel image, with depth noise of 5 % of an edge (none of
            // which the virtual scans of `hkt::views` reproduce exactly).
            let rel = &name["capture:".len()..];
            let target = lib.load_target(rel, rel)?;
            let t = &target.mesh;
            let dir = perturb::view_direction(t, &ViewParams::default());
            let dir = rotate_about_long_axis(t, dir, 17.0);
            let camera = crate::render::raster::Camera::framing(t, dir, 40.0);
            let cp = crate::simulate::CaptureParams {
                resolution: 300,
                noise_edge: 0.05,
                ..crate::simulate::CaptureParams::default()
            };
            let cap = crate::simulate::capture(t, &camera, &cp, params.seed);
            let tb = from_sim_truth(t, &cap.truth);
            let b = Mesh::new(cap.mesh.positions, cap.mesh.faces);
            let r = presence_radius(t, &b);
            let ident: Vec<SurfacePoint> = (0..t.vertex_count() as u32)
                .map(SurfacePoint::vertex)
                .collect();
            let pair = Pair::from_points(
                name,
                &format!("{rel}: complete vs a depth capture of it"),
                target.clone(),
                t.clone(),
                rel.into(),
                ident,
                b,
                format!("{rel}/capture"),
                tb,
                r,
            );
            pair.check()?;
            Ok(pair)
        }
        _ if name.starts_with("partial:") => {
            // Any mesh file (relative to the data folder, or absolute) against the part of
            // it a depth camera along its shortest axis sees.
            let rel = &name["partial:".len()..];
            let target = lib.load_target(rel, rel)?;
            PairKind::Partial.build(name, target, None, params)
        }
        "man-partial" => {
            // The CGAL man stands along z and faces -y: the camera stands in front of him.
            let p = PairParams {
                view: ViewParams {
                    direction: Some([0.0, 1.0, 0.0]),
                    ..params.view.clone()
                },
                ..params.clone()
            };
            PairKind::Partial.build(name, lib.man()?, None, &p)
        }
        _ => Err(EvalError::Pair {
            pair: name.into(),
            reason: format!(
                "unknown pair; known: {}, partial:MESH, capture:MESH",
                PAIR_NAMES.join(", ")
            ),
        }),
    }
}
