//! The MakeHuman body shipped in `data/makehuman/`: template mesh, MPFB2 rig, skinning
//! weights (mapped onto `notoes.obj`'s vertex numbering) and the walk cycle, embedded in the
//! binary. [`Body::pose`] skins it with linear blend skinning.
//!
//! Coordinates: the template and every posed mesh are in the OBJ's frame (Y up, the body
//! faces +Z, metres). The rig lives in Blender armature space (Z up, faces -Y); the body
//! converts at the boundary: `blender = (x, -z, y)`.

use super::motion::{channel_rotation, DanceAngles, Motion, WalkCycle};
use super::rig::{self, local_for_global, BonePose, LocalPose, Mat3, Rig, Vec3};
use super::SimError;
use crate::mesh::{add, norm, scale, sub, Mesh};

const OBJ: &str = include_str!("../../data/makehuman/notoes.obj");
const RIG: &str = include_str!("../../data/makehuman/rig.json");
const WEIGHTS: &[u8] = include_bytes!("../../data/makehuman/weights.bin");
const WALK: &str = include_str!("../../data/makehuman/walk.json");

/// A skinned body: template mesh, rig, weights, walk cycle.
#[derive(Clone, Debug)]
pub struct Body {
    template: Mesh,
    /// Face count of the OBJ before triangulation and, per triangle, the OBJ face it
    /// came from.
    triangle_face: Vec<u32>,
    rig: Rig,
    /// Weights in compressed rows: vertex v uses `weight_bone[start[v]..start[v+1]]`.
    weight_start: Vec<u32>,
    weight_bone: Vec<u16>,
    weight: Vec<f64>,
    walk: WalkCycle,
    /// Rest positions in Blender armature space.
    rest_blender: Vec<Vec3>,
}

fn to_blender(p: Vec3) -> Vec3 {
    [p[0], -p[2], p[1]]
}

fn from_blender(p: Vec3) -> Vec3 {
    [p[0], p[2], -p[1]]
}

/// Parse the vertices and faces of an OBJ held in memory; polygons are fan-triangulated
/// (`a b c d` -> `a b c`, `a c d`), which defines the template triangle numbering used by
/// the ground truth. Returns the mesh and, per triangle, its OBJ face index.
pub fn parse_obj(text: &str, name: &str) -> Result<(Mesh, Vec<u32>), SimError> {
    let bad = |line: usize, what: &str| SimError::Data {
        what: name.to_string(),
        detail: format!("line {}: {what}", line + 1),
    };
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    let mut face_of = Vec::new();
    let mut obj_faces = 0u32;
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_ascii_whitespace();
        match it.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for c in &mut p {
                    *c = it
                        .next()
                        .and_then(|s| s.parse().ok())
                        .ok_or_else(|| bad(ln, "vertex needs three numbers"))?;
                }
                positions.push(p);
            }
            Some("f") => {
                let idx: Vec<u32> = it
                    .map(|s| {
                        let head = s.split('/').next().unwrap_or("");
                        head.parse::<i64>()
                            .ok()
                            .filter(|&i| i >= 1 && (i as usize) <= positions.len())
                            .map(|i| (i - 1) as u32)
                    })
                    .collect::<Option<_>>()
                    .ok_or_else(|| bad(ln, "face index missing or out of range"))?;
                if idx.len() < 3 {
                    return Err(bad(ln, "face with fewer than three corners"));
                }
                for k in 1..idx.len() - 1 {
                    faces.push([idx[0], idx[k], idx[k + 1]]);
                    face_of.push(obj_faces);
                }
                obj_faces += 1;
            }
            _ => {}
        }
    }
    Ok((Mesh::new(positions, faces), face_of))
}

impl Body {
    /// The body shipped in the binary (MakeHuman `notoes.obj`, 12 272 vertices).
    pub fn default_body() -> Body {
        Self::from_embedded().expect("embedded body data is valid (checked by tests)")
    }

    fn from_embedded() -> Result<Body, SimError> {
        let (template, triangle_face) = parse_obj(OBJ, "data/makehuman/notoes.obj")?;
        let rig = Rig::from_json(RIG).map_err(|detail| SimError::Data {
            what: "data/makehuman/rig.json".into(),
            detail,
        })?;
        let walk = WalkCycle::from_json(WALK).map_err(|detail| SimError::Data {
            what: "data/makehuman/walk.json".into(),
            detail,
        })?;
        let (weight_start, weight_bone, weight) =
            parse_weights(WEIGHTS, template.vertex_count(), rig.bones.len())?;
        let rest_blender = template.positions.iter().map(|&p| to_blender(p)).collect();
        Ok(Body {
            template,
            triangle_face,
            rig,
            weight_start,
            weight_bone,
            weight,
            walk,
            rest_blender,
        })
    }

    /// The rest-pose template (OBJ vertex numbering, fan-triangulated faces).
    pub fn template(&self) -> &Mesh {
        &self.template
    }

    /// For each template triangle, the index of the OBJ polygon it was cut from.
    pub fn triangle_obj_face(&self) -> &[u32] {
        &self.triangle_face
    }

    /// The armature.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// Posed bone transforms (Blender armature space) for `motion` at `time_s`.
    pub fn bone_poses(&self, motion: &Motion, time_s: f64) -> Vec<BonePose> {
        match motion {
            Motion::Rest => self.rig.forward(&LocalPose::rest(self.rig.bones.len())),
            Motion::Dance { seed } => self
                .rig
                .forward(&DanceAngles::new(*seed).pose(&self.rig, time_s)),
            Motion::Walk => self.walk_pose(time_s),
        }
    }

    /// The full posed body at `time_s` (template vertex numbering and faces).
    pub fn pose(&self, motion: &Motion, time_s: f64) -> Mesh {
        let poses = self.bone_poses(motion, time_s);
        self.skin(&poses)
    }

    /// Linear blend skinning with the given bone poses.
    pub fn skin(&self, poses: &[BonePose]) -> Mesh {
        let skin: Vec<(Mat3, Vec3)> = self.rig.skinning(poses);
        let mut positions = Vec::with_capacity(self.rest_blender.len());
        for (v, &p) in self.rest_blender.iter().enumerate() {
            let (s, e) = (
                self.weight_start[v] as usize,
                self.weight_start[v + 1] as usize,
            );
            let mut q = [0.0; 3];
            for k in s..e {
                let (r, t) = &skin[self.weight_bone[k] as usize];
                q = add(q, scale(add(rig::apply(r, p), *t), self.weight[k]));
            }
            positions.push(from_blender(q));
        }
        Mesh {
            positions,
            faces: self.template.faces.clone(),
            source_index: self.template.source_index.clone(),
        }
    }

    /// The walk at `time_s`: FK for the torso, two-bone IK for the limbs.
    fn walk_pose(&self, time_s: f64) -> Vec<BonePose> {
        let rig = &self.rig;
        let walk = &self.walk;
        let f = walk.frame_at(time_s);
        let phase = f / walk.period();
        let n = rig.bones.len();
        let mut local = LocalPose::rest(n);
        let root = rig.index("root").unwrap_or(0);
        let root_drift = walk.drift("root");
        for (b, bone) in rig.bones.iter().enumerate() {
            if let Some(c) = walk.channels(&bone.name, f) {
                local.rot[b] = channel_rotation(&c);
                local.loc[b] = c.loc;
                if b == root {
                    // Walk on the spot: take away the steady forward drift.
                    local.loc[b] = sub(c.loc, scale(root_drift, phase));
                }
            }
        }
        // The world drift the feet must lose too.
        let drift_world = scale(rig::apply(&rig.bones[root].rest, root_drift), phase);

        // Limb targets from the IK bones: (chain start bone, mid bone, end bone, IK bone).
        struct Limb {
            upper: usize,
            lower: usize,
            end: usize,
            ik: &'static str,
            leg: bool,
        }
        let mut limbs = Vec::new();
        for (s, side) in [(".L", "left"), (".R", "right")] {
            for (upper, lower, end, leg) in [
                ("upperleg01", "lowerleg01", "foot", true),
                ("upperarm01", "lowerarm01", "wrist", false),
            ] {
                if let (Some(u), Some(l), Some(e)) = (
                    rig.index(&format!("{upper}{s}")),
                    rig.index(&format!("{lower}{s}")),
                    rig.index(&format!("{end}{s}")),
                ) {
                    let ik: &'static str = match (side, leg) {
                        ("left", true) => "left_foot_ik",
                        ("right", true) => "right_foot_ik",
                        ("left", false) => "left_hand_ik",
                        _ => "right_hand_ik",
                    };
                    limbs.push(Limb {
                        upper: u,
                        lower: l,
                        end: e,
                        ik,
                        leg,
                    });
                }
            }
        }
        let mut lower_turn: Vec<Option<Mat3>> = vec![None; n];
        let mut end_frame: Vec<Option<Mat3>> = vec![None; n];
        let mut out: Vec<BonePose> = Vec::with_capacity(n);
        for b in 0..n {
            let parent = rig.bones[b].parent.map(|p| out[p]);
            let base = rig.unposed_child(b, parent.as_ref());
            let mut rot = local.rot[b];
            if let Some(limb) = limbs.iter().find(|l| l.upper == b) {
                if let Some(c) = walk.channels(limb.ik, f) {
                    let end_rest = &rig.bones[limb.end];
                    // The IK bone rests where the limb end rests, in its frame.
                    let mut target = add(end_rest.head, rig::apply(&end_rest.rest, c.loc));
                    let mut target_frame = rig::mul(&end_rest.rest, &channel_rotation(&c));
                    if limb.leg {
                        target = sub(target, drift_world);
                    } else {
                        // Hands ride on the root.
                        let rp = out[root];
                        let rr = rig::mul(&rp.rot, &rig::transpose(&rig.bones[root].rest));
                        target = add(rp.head, rig::apply(&rr, sub(target, rig.bones[root].head)));
                        target_frame = rig::mul(&rr, &target_frame);
                    }
                    let m = rig::mul(&base.rot, &rig::transpose(&rig.bones[b].rest));
                    let hip = base.head;
                    let up = &rig.bones[b];
                    let mid = rig.bones[limb.lower].head;
                    let knee_fk = add(hip, rig::apply(&m, sub(mid, up.head)));
                    let end_fk = add(hip, rig::apply(&m, sub(end_rest.head, up.head)));
                    let a = norm(sub(mid, up.head));
                    let bl = norm(sub(end_rest.head, mid));
                    // Poles: knees forward along the foot, elbows back.
                    let (pole_rest, pole) = if limb.leg {
                        let fwd = rig::column(&target_frame, 1);
                        ([0.0, -1.0, 0.0], [fwd[0], fwd[1], 0.0])
                    } else {
                        let chest = out[rig.bones[b].parent.unwrap_or(root)].rot;
                        let chest_rest = rig.bones[rig.bones[b].parent.unwrap_or(root)].rest;
                        let cr = rig::mul(&chest, &rig::transpose(&chest_rest));
                        ([0.0, 1.0, 0.0], rig::apply(&cr, [0.0, 1.0, 0.0]))
                    };
                    let p0 = rig::apply(&m, pole_rest);
                    let (joint, end) = rig::two_bone(hip, a, bl, target, pole);
                    let q1 = rig::mul(
                        &rig::frame(sub(joint, hip), pole),
                        &rig::transpose(&rig::frame(sub(knee_fk, hip), p0)),
                    );
                    let shin0 = rig::normalize(rig::apply(&q1, sub(end_fk, knee_fk)));
                    let q2 = rig::rotation_between(shin0, rig::normalize(sub(end, joint)));
                    rot = local_for_global(&base, &rig::mul(&q1, &base.rot));
                    lower_turn[limb.lower] = Some(q2);
                    end_frame[limb.end] = Some(target_frame);
                }
            }
            if let Some(q) = lower_turn[b] {
                rot = local_for_global(&base, &rig::mul(&q, &base.rot));
            }
            if let Some(g) = end_frame[b] {
                rot = local_for_global(&base, &g);
            }
            out.push(rig::compose_local(&base, &rot, local.loc[b]));
        }
        out
    }
}

/// Compressed weight rows: row starts, bone per entry, weight per entry.
type WeightRows = (Vec<u32>, Vec<u16>, Vec<f64>);

/// `weights.bin`: `b"HKTW"`, u32 version (1), u32 vertex count, u32 bone count, then per
/// vertex a u8 count and that many (u8 bone index, u16 weight * 65535), little-endian.
fn parse_weights(bytes: &[u8], nv: usize, nb: usize) -> Result<WeightRows, SimError> {
    let err = |detail: &str| SimError::Data {
        what: "data/makehuman/weights.bin".into(),
        detail: detail.to_string(),
    };
    if bytes.len() < 16 || &bytes[0..4] != b"HKTW" {
        return Err(err("not a weights file (magic)"));
    }
    let u32_at = |o: usize| {
        u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as usize
    };
    if u32_at(4) != 1 || u32_at(8) != nv || u32_at(12) != nb {
        return Err(err(
            "version, vertex count or bone count does not match the mesh and rig",
        ));
    }
    let mut o = 16;
    let (mut start, mut bone, mut weight) = (vec![0u32], Vec::new(), Vec::new());
    for _ in 0..nv {
        let c = *bytes.get(o).ok_or_else(|| err("truncated"))? as usize;
        o += 1;
        let s0 = weight.len();
        for _ in 0..c {
            let rec = bytes.get(o..o + 3).ok_or_else(|| err("truncated"))?;
            o += 3;
            let b = rec[0] as usize;
            if b >= nb {
                return Err(err("bone index out of range"));
            }
            bone.push(b as u16);
            weight.push(u16::from_le_bytes([rec[1], rec[2]]) as f64);
        }
        let sum: f64 = weight[s0..].iter().sum();
        if sum <= 0.0 {
            return Err(err("a vertex has no weights"));
        }
        for w in &mut weight[s0..] {
            *w /= sum;
        }
        start.push(weight.len() as u32);
    }
    Ok((start, bone, weight))
}
