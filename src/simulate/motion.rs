//! Motions for the body: the shipped MPFB2 walk cycle (Blender Bezier f-curves with IK
//! targets) and a seeded procedural dance.
//!
//! The walk cycle drives the spine, neck, head, clavicles and toes directly and the limbs
//! through IK bones (`left_foot_ik`, `left_hand_ik`, ...). The IK bones are not part of the
//! deforming rig; their rest frames are those of the limb ends (`foot.L`, `wrist.L`: the
//! cycle's numbers only make sense in those frames, and its foot drift then equals the root
//! drift), the feet are free in the world and the hands follow the root. Knee and elbow
//! pole bones are replaced by poles derived from the feet and the chest (knees forward,
//! elbows back), which the walk's IK would give anyway.

use serde::Deserialize;

use super::rig::{self, axis_angle, euler_xyz, LocalPose, Mat3, Rig, Vec3};

/// What the body does over time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// The rest (A-)pose, not moving.
    Rest,
    /// The shipped walk cycle (24 fps, 40 frames per cycle), walking on the spot: the
    /// forward drift of the root is removed so the body stays in front of the camera.
    Walk,
    /// A procedural dance: large, smooth, periodic arm, leg and torso rotations. The seed
    /// picks phases and amplitudes.
    Dance {
        /// Seed of the phases and amplitudes.
        seed: u64,
    },
}

impl Motion {
    /// Parse `walk`, `dance`, `rest` (the dance gets `seed`).
    pub fn from_name(name: &str, seed: u64) -> Option<Self> {
        match name {
            "walk" => Some(Motion::Walk),
            "dance" => Some(Motion::Dance { seed }),
            "rest" => Some(Motion::Rest),
            _ => None,
        }
    }

    /// The motion's period in seconds (`None` for the rest pose).
    pub fn period_s(&self) -> Option<f64> {
        match self {
            Motion::Rest => None,
            Motion::Walk => Some(40.0 / 24.0),
            Motion::Dance { .. } => Some(DANCE_PERIOD_S),
        }
    }
}

#[derive(Debug, Deserialize)]
struct WalkFile {
    frame_rate: f64,
    period_frames: f64,
    curves: Vec<CurveFile>,
}

#[derive(Debug, Deserialize)]
struct CurveFile {
    bone: String,
    channel: String,
    index: usize,
    /// `[frame, value, left handle frame, left value, right handle frame, right value]`.
    keys: Vec<[f64; 6]>,
}

#[derive(Clone, Copy, Debug)]
struct Key {
    x: f64,
    y: f64,
    hl: [f64; 2],
    hr: [f64; 2],
}

#[derive(Clone, Debug)]
struct Curve {
    keys: Vec<Key>,
}

impl Curve {
    /// Value at `f` in `[0, period)`, wrapping between the last and first key when the
    /// curve does not span the whole cycle.
    fn eval(&self, f: f64, period: f64) -> f64 {
        let k = &self.keys;
        if k.len() == 1 {
            return k[0].y;
        }
        let first = k[0];
        let last = k[k.len() - 1];
        let shift = |key: Key, dx: f64| Key {
            x: key.x + dx,
            hl: [key.hl[0] + dx, key.hl[1]],
            hr: [key.hr[0] + dx, key.hr[1]],
            ..key
        };
        if f >= last.x {
            return bezier(&last, &shift(first, period), f);
        }
        if f < first.x {
            return bezier(&shift(last, -period), &first, f);
        }
        let i = k.partition_point(|key| key.x <= f).saturating_sub(1);
        bezier(&k[i], &k[(i + 1).min(k.len() - 1)], f)
    }
}

/// One Bezier segment between keys, evaluated at frame `f` as Blender does: handles are
/// shortened when they overlap in time (`BKE_fcurve_correct_bezpart`), then x(t) = f is
/// solved for t (x is monotonic after the correction) and y(t) returned.
fn bezier(a: &Key, b: &Key, f: f64) -> f64 {
    let len = b.x - a.x;
    if len <= 0.0 {
        return a.y;
    }
    let mut p1 = a.hr;
    let mut p2 = b.hl;
    let h1 = [a.x - p1[0], a.y - p1[1]];
    let h2 = [b.x - p2[0], b.y - p2[1]];
    let (len1, len2) = (h1[0].abs(), h2[0].abs());
    if len1 + len2 > len {
        let fac = len / (len1 + len2);
        p1 = [a.x - fac * h1[0], a.y - fac * h1[1]];
        p2 = [b.x - fac * h2[0], b.y - fac * h2[1]];
    }
    let cubic = |p0: f64, p1: f64, p2: f64, p3: f64, t: f64| {
        let s = 1.0 - t;
        s * s * s * p0 + 3.0 * s * s * t * p1 + 3.0 * s * t * t * p2 + t * t * t * p3
    };
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if cubic(a.x, p1[0], p2[0], b.x, mid) < f {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    cubic(a.y, p1[1], p2[1], b.y, 0.5 * (lo + hi))
}

/// Channel of a bone animated by the walk.
#[derive(Clone, Debug)]
struct BoneTrack {
    name: String,
    location: [Option<Curve>; 3],
    rotation: [Option<Curve>; 3],
}

/// The parsed walk cycle.
#[derive(Clone, Debug)]
pub struct WalkCycle {
    frame_rate: f64,
    period: f64,
    tracks: Vec<BoneTrack>,
}

/// Location and Euler rotation of an animated bone at one instant.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Channels {
    pub loc: Vec3,
    pub rot: Vec3,
}

impl WalkCycle {
    pub(crate) fn from_json(text: &str) -> Result<Self, String> {
        let file: WalkFile = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let mut tracks: Vec<BoneTrack> = Vec::new();
        for c in file.curves {
            if c.index > 2 || c.keys.is_empty() {
                return Err(format!(
                    "curve {} {} {} is malformed",
                    c.bone, c.channel, c.index
                ));
            }
            let pos = match tracks.iter().position(|t| t.name == c.bone) {
                Some(p) => p,
                None => {
                    tracks.push(BoneTrack {
                        name: c.bone.clone(),
                        location: [None, None, None],
                        rotation: [None, None, None],
                    });
                    tracks.len() - 1
                }
            };
            let mut keys: Vec<Key> = c
                .keys
                .iter()
                .map(|k| Key {
                    x: k[0],
                    y: k[1],
                    hl: [k[2], k[3]],
                    hr: [k[4], k[5]],
                })
                .collect();
            keys.sort_by(|a, b| a.x.total_cmp(&b.x));
            let curve = Some(Curve { keys });
            match c.channel.as_str() {
                "location" => tracks[pos].location[c.index] = curve,
                "rotation_euler" => tracks[pos].rotation[c.index] = curve,
                other => return Err(format!("unknown channel {other}")),
            }
        }
        Ok(Self {
            frame_rate: file.frame_rate,
            period: file.period_frames,
            tracks,
        })
    }

    /// Channels of `bone` at frame `f` in `[0, period)`.
    pub(crate) fn channels(&self, bone: &str, f: f64) -> Option<Channels> {
        let t = self.tracks.iter().find(|t| t.name == bone)?;
        let ev = |c: &[Option<Curve>; 3]| {
            let mut v = [0.0; 3];
            for i in 0..3 {
                if let Some(c) = &c[i] {
                    v[i] = c.eval(f, self.period);
                }
            }
            v
        };
        Some(Channels {
            loc: ev(&t.location),
            rot: ev(&t.rotation),
        })
    }

    /// Per-cycle forward drift of `bone`'s location (last key minus first key of curves that
    /// span the cycle).
    pub(crate) fn drift(&self, bone: &str) -> Vec3 {
        let mut d = [0.0; 3];
        if let Some(t) = self.tracks.iter().find(|t| t.name == bone) {
            for (i, c) in t.location.iter().enumerate() {
                if let Some(c) = c {
                    let (a, b) = (c.keys[0], c.keys[c.keys.len() - 1]);
                    if a.x <= 0.0 && b.x >= self.period {
                        d[i] = b.y - a.y;
                    }
                }
            }
        }
        d
    }

    /// Frame within the cycle at time `t_s`.
    pub(crate) fn frame_at(&self, t_s: f64) -> f64 {
        (t_s * self.frame_rate).rem_euclid(self.period)
    }

    /// Cycle length in frames.
    pub(crate) fn period(&self) -> f64 {
        self.period
    }
}

/// Dance period: every joint angle is a sum of harmonics of this.
pub const DANCE_PERIOD_S: f64 = 4.0;

/// Angles (radians) of a seeded periodic dance at time `t`.
pub(crate) struct DanceAngles {
    phases: Vec<f64>,
}

impl DanceAngles {
    pub(crate) fn new(seed: u64) -> Self {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        Self {
            phases: (0..64)
                .map(|_| rng.gen_range(0.0..std::f64::consts::TAU))
                .collect(),
        }
    }

    /// A smooth periodic signal in [-1, 1]: fundamental plus a second harmonic, channel `i`.
    fn wave(&self, i: usize, t: f64) -> f64 {
        let w = std::f64::consts::TAU / DANCE_PERIOD_S;
        0.7 * (w * t + self.phases[2 * i]).sin()
            + 0.3 * (2.0 * w * t + self.phases[2 * i + 1]).sin()
    }

    /// Map the wave to `[lo, hi]`.
    fn range(&self, i: usize, t: f64, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * 0.5 * (1.0 + self.wave(i, t))
    }

    /// Build the local pose of the dance at time `t`.
    pub(crate) fn pose(&self, rig: &Rig, t: f64) -> LocalPose {
        let mut local = LocalPose::rest(rig.bones.len());
        let deg = std::f64::consts::PI / 180.0;
        let x = [1.0, 0.0, 0.0];
        let y = [0.0, 1.0, 0.0];
        let z = [0.0, 0.0, 1.0];
        // Rotate bone `name` about an armature-space axis through its head, in its rest
        // frame; the parent chain carries it along.
        let mut turn = |name: &str, r: Mat3| {
            if let Some(b) = rig.index(name) {
                let rest = rig.bones[b].rest;
                let l = rig::mul(&rig::transpose(&rest), &rig::mul(&r, &rest));
                local.rot[b] = rig::mul(&local.rot[b], &l);
            }
        };
        let rot = |axis: Vec3, a: f64| axis_angle(axis, a);
        // Torso: bend, lean and twist spread over five spine bones.
        let side = self.range(0, t, -18.0, 18.0) * deg / 5.0;
        let lean = self.range(1, t, -10.0, 22.0) * deg / 5.0;
        let twist = self.range(2, t, -30.0, 30.0) * deg / 5.0;
        for s in ["spine05", "spine04", "spine03", "spine02", "spine01"] {
            turn(
                s,
                rig::mul(&rot(z, twist), &rig::mul(&rot(y, side), &rot(x, -lean))),
            );
        }
        turn("root", rot(z, self.range(3, t, -25.0, 25.0) * deg));
        turn("neck01", rot(x, self.range(4, t, -15.0, 15.0) * deg));
        turn("head", rot(z, self.range(5, t, -20.0, 20.0) * deg));
        for (side_i, (s, sign)) in [(".L", -1.0), (".R", 1.0)].into_iter().enumerate() {
            let c = 8 + 8 * side_i;
            // Arm: raise sideways from near the hip to well above the shoulder, swing forward
            // and back, bend the elbow.
            let raise = self.range(c, t, -35.0, 105.0) * deg;
            let swing = self.range(c + 1, t, -45.0, 55.0) * deg;
            turn(
                &format!("upperarm01{s}"),
                rig::mul(&rot(x, -swing), &rot(y, sign * raise)),
            );
            if let Some(b) = rig.index(&format!("lowerarm01{s}")) {
                let hinge = rig::column(&rig.bones[b].rest, 0);
                turn(
                    &format!("lowerarm01{s}"),
                    rot(hinge, self.range(c + 2, t, 5.0, 110.0) * deg),
                );
            }
            // Leg: hip flexion and abduction, knee bend that follows the flexion.
            let flex = self.range(c + 3, t, -15.0, 45.0) * deg;
            let abd = self.range(c + 4, t, -10.0, 10.0) * deg;
            turn(
                &format!("upperleg01{s}"),
                rig::mul(&rot(x, -flex), &rot(y, sign * abd)),
            );
            if let Some(b) = rig.index(&format!("lowerleg01{s}")) {
                let hinge = rig::column(&rig.bones[b].rest, 0);
                let knee =
                    (0.6 * flex.max(0.0) + self.range(c + 5, t, 0.0, 25.0) * deg).min(100.0 * deg);
                turn(&format!("lowerleg01{s}"), rot(hinge, knee));
            }
        }
        local
    }
}

/// Euler rotation of walk channels.
pub(crate) fn channel_rotation(c: &Channels) -> Mat3 {
    euler_xyz(c.rot)
}

#[cfg(test)]
mod tests {
    use super::*;

    const WALK: &str = include_str!("../../data/makehuman/walk.json");

    #[test]
    fn bezier_curves_pass_through_their_keys_and_stay_in_the_handle_hull() {
        let w = WalkCycle::from_json(WALK).unwrap();
        let mut checked = 0;
        for t in &w.tracks {
            for c in t.location.iter().chain(&t.rotation).flatten() {
                for k in &c.keys {
                    if k.x < w.period {
                        assert!(
                            (c.eval(k.x, w.period) - k.y).abs() < 1e-9,
                            "{} at {}",
                            t.name,
                            k.x
                        );
                        checked += 1;
                    }
                }
                for pair in c.keys.windows(2) {
                    let (a, b) = (pair[0], pair[1]);
                    let lo = a.y.min(b.y).min(a.hr[1]).min(b.hl[1]) - 1e-9;
                    let hi = a.y.max(b.y).max(a.hr[1]).max(b.hl[1]) + 1e-9;
                    for s in 1..10 {
                        let v = c.eval(a.x + (b.x - a.x) * s as f64 / 10.0, w.period);
                        assert!(v >= lo && v <= hi, "{}: {v} outside [{lo}, {hi}]", t.name);
                    }
                }
            }
        }
        assert!(checked > 300);
    }

    #[test]
    fn a_straight_bezier_is_linear() {
        let a = Key {
            x: 0.0,
            y: 0.0,
            hl: [-1.0, -1.0],
            hr: [1.0, 1.0],
        };
        let b = Key {
            x: 3.0,
            y: 3.0,
            hl: [2.0, 2.0],
            hr: [4.0, 4.0],
        };
        for f in [0.3, 1.5, 2.9] {
            assert!((bezier(&a, &b, f) - f).abs() < 1e-9);
        }
    }
}
