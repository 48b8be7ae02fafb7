//! The MPFB2 armature: rest frames in Blender's conventions, forward kinematics, two-bone IK
//! and linear blend skinning matrices.
//!
//! Blender conventions, as the rig data was authored: a bone's local Y axis runs from head to
//! tail, the roll angle turns the X/Z axes about Y (`vec_roll_to_mat3`), a pose bone's
//! location and rotation are expressed in the bone's own rest frame, and a bone's posed
//! matrix is `parent_pose * (parent_rest⁻¹ * rest) * local`. Everything here is in Blender
//! armature space (Z up, -Y front, metres); the body converts to the OBJ's Y-up frame.

use serde::Deserialize;

pub use crate::mesh::mat3::Mat3;
/// A vector.
pub type Vec3 = [f64; 3];

pub(crate) use crate::mesh::mat3::{
    apply, axis_angle, column, from_columns, mul, normalize, transpose, IDENTITY,
};
use crate::mesh::{add, cross, dot, norm, scale, sub};

/// Blender's Euler XYZ: X is applied first, so the matrix is `Rz * Ry * Rx`.
pub(crate) fn euler_xyz(e: Vec3) -> Mat3 {
    let rx = axis_angle([1.0, 0.0, 0.0], e[0]);
    let ry = axis_angle([0.0, 1.0, 0.0], e[1]);
    let rz = axis_angle([0.0, 0.0, 1.0], e[2]);
    mul(&rz, &mul(&ry, &rx))
}

/// The smallest rotation taking unit `a` onto unit `b`.
pub(crate) fn rotation_between(a: Vec3, b: Vec3) -> Mat3 {
    let axis = cross(a, b);
    let s = norm(axis);
    let c = dot(a, b).clamp(-1.0, 1.0);
    if s < 1e-12 {
        if c > 0.0 {
            return IDENTITY;
        }
        // Opposite: turn half a revolution about any axis perpendicular to a.
        let helper = if a[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        return axis_angle(normalize(cross(a, helper)), std::f64::consts::PI);
    }
    axis_angle(scale(axis, 1.0 / s), s.atan2(c))
}

/// Blender's `vec_roll_to_mat3_normalized`: the bone frame whose Y axis is `nor` (unit),
/// turned by `roll` about it. Ported with its special handling near -Y.
pub(crate) fn vec_roll_to_mat3(nor: Vec3, roll: f64) -> Mat3 {
    const SAFE_THRESHOLD: f64 = 6.1e-3;
    const CRITICAL_THRESHOLD: f64 = 2.5e-4;
    let [x, y, z] = nor;
    let mut theta = 1.0 + y;
    let theta_alt = x * x + z * z;
    let b = if theta > SAFE_THRESHOLD || theta_alt > CRITICAL_THRESHOLD * CRITICAL_THRESHOLD {
        if theta <= SAFE_THRESHOLD {
            theta = theta_alt * 0.5 + theta_alt * theta_alt * 0.125;
        }
        from_columns(
            [1.0 - x * x / theta, -x, -x * z / theta],
            [x, y, z],
            [-x * z / theta, -z, 1.0 - z * z / theta],
        )
    } else {
        from_columns([-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0])
    };
    mul(&axis_angle(nor, roll), &b)
}

#[derive(Debug, Deserialize)]
struct RigFile {
    bones: Vec<BoneFile>,
}

#[derive(Debug, Deserialize)]
struct BoneFile {
    name: String,
    parent: Option<String>,
    head: Vec3,
    tail: Vec3,
    roll: f64,
}

/// One bone at rest, in armature space.
#[derive(Clone, Debug)]
pub struct Bone {
    /// Name as in the MPFB2 rig (`upperarm01.L`, ...).
    pub name: String,
    /// Index of the parent bone (parents come before children).
    pub parent: Option<usize>,
    /// Rest head position.
    pub head: Vec3,
    /// Rest tail position.
    pub tail: Vec3,
    /// Rest frame: columns are the bone's X, Y (head to tail), Z axes.
    pub rest: Mat3,
}

/// The armature, bones ordered parents first.
#[derive(Clone, Debug)]
pub struct Rig {
    /// Bones, parents before children.
    pub bones: Vec<Bone>,
}

/// A bone's posed transform in armature space: `x_armature = rot * x_local + head`.
#[derive(Clone, Copy, Debug)]
pub struct BonePose {
    /// Posed frame (columns are the posed bone axes).
    pub rot: Mat3,
    /// Posed head position.
    pub head: Vec3,
}

/// Local pose of every bone (in its rest frame), as Blender stores it.
#[derive(Clone, Debug)]
pub struct LocalPose {
    /// Rotation per bone.
    pub rot: Vec<Mat3>,
    /// Location per bone, in the bone's rest frame.
    pub loc: Vec<Vec3>,
}

impl LocalPose {
    /// The rest pose for `n` bones.
    pub fn rest(n: usize) -> Self {
        Self {
            rot: vec![IDENTITY; n],
            loc: vec![[0.0; 3]; n],
        }
    }
}

impl Rig {
    /// Parse the compact rig JSON shipped in `data/makehuman/rig.json`.
    pub(crate) fn from_json(text: &str) -> Result<Self, String> {
        let file: RigFile = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let mut bones: Vec<Bone> = Vec::with_capacity(file.bones.len());
        for b in file.bones {
            let parent = match &b.parent {
                None => None,
                Some(p) => Some(bones.iter().position(|q| &q.name == p).ok_or_else(|| {
                    format!("bone {} lists parent {p} before it is defined", b.name)
                })?),
            };
            let d = sub(b.tail, b.head);
            if norm(d) <= 0.0 {
                return Err(format!("bone {} has zero length", b.name));
            }
            // Blender's series expansion near -Y leaves the frame off orthonormal by ~1e-6;
            // re-orthonormalise (keeping Y) so the rest pose reproduces the mesh exactly.
            let m = vec_roll_to_mat3(normalize(d), b.roll);
            let y = normalize(d);
            let x = normalize(sub(column(&m, 0), scale(y, dot(column(&m, 0), y))));
            bones.push(Bone {
                rest: from_columns(x, y, cross(x, y)),
                name: b.name,
                parent,
                head: b.head,
                tail: b.tail,
            });
        }
        Ok(Self { bones })
    }

    /// Index of a bone by name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.bones.iter().position(|b| b.name == name)
    }

    /// The pose of bone `b` when its own local transform is identity, given its parent's
    /// posed transform (Blender: `parent_pose * parent_rest⁻¹ * rest`).
    pub(crate) fn unposed_child(&self, b: usize, parent: Option<&BonePose>) -> BonePose {
        let bone = &self.bones[b];
        match (bone.parent, parent) {
            (Some(p), Some(pp)) => {
                let pb = &self.bones[p];
                let prt = transpose(&pb.rest);
                let rel_rot = mul(&prt, &bone.rest);
                let rel_t = apply(&prt, sub(bone.head, pb.head));
                BonePose {
                    rot: mul(&pp.rot, &rel_rot),
                    head: add(pp.head, apply(&pp.rot, rel_t)),
                }
            }
            _ => BonePose {
                rot: bone.rest,
                head: bone.head,
            },
        }
    }

    /// Forward kinematics: posed transforms of all bones.
    pub fn forward(&self, local: &LocalPose) -> Vec<BonePose> {
        let mut out: Vec<BonePose> = Vec::with_capacity(self.bones.len());
        for b in 0..self.bones.len() {
            let base = self.unposed_child(b, self.bones[b].parent.map(|p| &out[p]));
            out.push(compose_local(&base, &local.rot[b], local.loc[b]));
        }
        out
    }

    /// Skinning transform of each bone: `x_posed = rot * x_rest + trans`.
    pub fn skinning(&self, posed: &[BonePose]) -> Vec<(Mat3, Vec3)> {
        self.bones
            .iter()
            .zip(posed)
            .map(|(b, p)| {
                let r = mul(&p.rot, &transpose(&b.rest));
                (r, sub(p.head, apply(&r, b.head)))
            })
            .collect()
    }
}

/// `base * T(loc) * R(rot)`.
pub(crate) fn compose_local(base: &BonePose, rot: &Mat3, loc: Vec3) -> BonePose {
    BonePose {
        rot: mul(&base.rot, rot),
        head: add(base.head, apply(&base.rot, loc)),
    }
}

/// The local rotation that makes a bone whose identity-local pose is `base` end up with the
/// armature-space frame `target`.
pub(crate) fn local_for_global(base: &BonePose, target: &Mat3) -> Mat3 {
    mul(&transpose(&base.rot), target)
}

/// Analytic two-bone IK: the joint position for a chain `root -(a)- joint -(b)- end` reaching
/// for `target`, bending toward `pole` (a direction). Returns (joint, end). Out-of-reach
/// targets straighten the chain toward them.
pub(crate) fn two_bone(root: Vec3, a: f64, b: f64, target: Vec3, pole: Vec3) -> (Vec3, Vec3) {
    let to = sub(target, root);
    let dist = norm(to).max(1e-9);
    let u = scale(to, 1.0 / dist);
    // Keep a sliver of bend so the hinge plane stays defined.
    let d = dist.clamp((a - b).abs() + 1e-6, (a + b) * 0.9999);
    let along = (a * a - b * b + d * d) / (2.0 * d);
    let h = (a * a - along * along).max(0.0).sqrt();
    let mut v = sub(pole, scale(u, dot(pole, u)));
    if norm(v) < 1e-9 {
        v = if u[0].abs() < 0.9 {
            cross(u, [1.0, 0.0, 0.0])
        } else {
            cross(u, [0.0, 1.0, 0.0])
        };
    }
    let v = normalize(v);
    let joint = add(root, add(scale(u, along), scale(v, h)));
    let end = add(root, scale(u, d));
    (joint, end)
}

/// Orthonormal frame from a primary direction and a secondary hint (Gram–Schmidt).
pub(crate) fn frame(primary: Vec3, hint: Vec3) -> Mat3 {
    let x = normalize(primary);
    let mut y = sub(hint, scale(x, dot(hint, x)));
    if norm(y) < 1e-9 {
        y = if x[0].abs() < 0.9 {
            cross(x, [1.0, 0.0, 0.0])
        } else {
            cross(x, [0.0, 1.0, 0.0])
        };
    }
    let y = normalize(y);
    from_columns(x, y, cross(x, y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vec_roll_frame_is_orthonormal_with_y_along_bone() {
        for nor in [
            [0.3, -0.9, 0.2],
            [0.0, -1.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
        ] {
            let n = normalize(nor);
            let m = vec_roll_to_mat3(n, 0.7);
            let y = column(&m, 1);
            assert!(norm(sub(y, n)) < 1e-9, "{nor:?}");
            let mtm = mul(&transpose(&m), &m);
            for (r, row) in mtm.iter().enumerate() {
                for (c, v) in row.iter().enumerate() {
                    assert!((v - if r == c { 1.0 } else { 0.0 }).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn two_bone_reaches_reachable_target() {
        let (j, e) = two_bone([0.0; 3], 1.0, 1.0, [1.2, 0.3, 0.0], [0.0, 0.0, 1.0]);
        assert!(norm(sub(e, [1.2, 0.3, 0.0])) < 1e-9);
        assert!((norm(j) - 1.0).abs() < 1e-9);
        assert!((norm(sub(e, j)) - 1.0).abs() < 1e-9);
        assert!(j[2] > 0.0, "bends toward the pole");
    }
}
