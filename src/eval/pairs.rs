//! Pairs of meshes with ground truth, built from real meshes.
//!
//! Every [`Pair`] names a complete *target* mesh and maps each vertex of its two shapes to
//! a point of that target ([`SurfacePoint`]), plus, for each vertex of A, whether its true
//! counterpart was captured in B (`present_a`; a match from an absent point is a
//! hallucination). The builders:
//!
//! | name | A | B |
//! |---|---|---|
//! | `pose` | body, rest | body, posed (bend at the waist where no rig is available) |
//! | `partial` | body, complete | single-view partial scan of the same body |
//! | `partial-pose` | body, complete, rest | single-view partial scan of the posed body |
//! | `partial-partial` | front view, rest | view 35 degrees to the side, posed |
//! | `noise` | body | body + Gaussian noise, sigma = 10 % of the mean edge length |
//! | `holes` | body | body with punched holes |
//! | `scale-0.5`, `scale-2` | body | body scaled by 0.5 / 2 |
//! | `shuffle` | body | body with its vertices in random order |
//! | `james` | real open face scan | the same scan, bent |
//! | `man-partial` | CGAL man, complete | single-view partial scan of it |
//!
//! The same functions build pairs from any mesh ([`PairKind::build`]), which is how the
//! always-run tests use them on generated shapes.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::perturb::{self, BendParams, ViewParams};
use super::{EvalError, SurfacePoint};
use crate::mesh::Mesh;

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
                v2.direction = rotate_about_long_axis(t, v2.direction, params.second_view_deg);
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

/// Loads (once) the real meshes the pairs are built from.
#[derive(Debug)]
pub struct Library {
    data_dir: PathBuf,
    body: Option<Arc<Target>>,
    man: Option<Arc<Target>>,
    james: Option<Arc<Target>>,
    posed_body: Option<(Mesh, String)>,
}

impl Library {
    /// A library reading from `data_dir` (the `shared/data` folder).
    pub fn new(data_dir: &Path) -> Self {
        Self {
            data_dir: data_dir.to_path_buf(),
            body: None,
            man: None,
            james: None,
            posed_body: None,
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

    /// The MakeHuman body (`makehuman/notoes.obj`, triangulated).
    pub fn body(&mut self) -> Result<Arc<Target>, EvalError> {
        if self.body.is_none() {
            self.body = Some(self.load_target("makehuman/notoes.obj", "body")?);
        }
        Ok(self.body.clone().expect("just set"))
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

    /// The body in another pose, with the same vertices and faces as [`Library::body`],
    /// and a word on how it was posed. `None` while no rig-driven pose is available
    /// (the builders then bend the body instead).
    pub fn posed_body(&mut self) -> Result<Option<(Mesh, String)>, EvalError> {
        Ok(self.posed_body.clone())
    }

    /// Set the posed body (used when a rig-posed body is available).
    pub fn set_posed_body(&mut self, mesh: Mesh, how: &str) {
        self.posed_body = Some((mesh, how.into()));
    }
}

/// Build the pair called `name` from the library's meshes.
pub fn build_pair(name: &str, lib: &mut Library, params: &PairParams) -> Result<Pair, EvalError> {
    let body_kind = match name {
        "pose" => Some(PairKind::Deformed),
        "partial" => Some(PairKind::Partial),
        "partial-pose" => Some(PairKind::PartialDeformed),
        "partial-partial" => Some(PairKind::PartialPartial),
        "noise" => Some(PairKind::Noise),
        "holes" => Some(PairKind::Holes),
        "scale-0.5" => Some(PairKind::Scale(0.5)),
        "scale-2" => Some(PairKind::Scale(2.0)),
        "shuffle" => Some(PairKind::Shuffle),
        _ => None,
    };
    if let Some(kind) = body_kind {
        let body = lib.body()?;
        let posed = lib.posed_body()?;
        let deformed = posed.as_ref().map(|(m, how)| (m, how.as_str()));
        return kind.build(name, body, deformed, params);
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
        "man-partial" => PairKind::Partial.build(name, lib.man()?, None, params),
        _ => Err(EvalError::Pair {
            pair: name.into(),
            reason: format!("unknown pair; known: {}", PAIR_NAMES.join(", ")),
        }),
    }
}
