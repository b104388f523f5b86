//! Instrument motion: per-gesture keyframes for both PSM tool tips ([`keyframes`]),
//! the surgeon's habits on top (detours, hesitations: [`with_habits`]), minimum-jerk
//! interpolation with a resting tool's tremor, then the da Vinci model's IK
//! (warm-started, [`ArmSolver`]) so every pose is one the arm can reach.
//!
//! One arm works while the other mostly rests, as in real suturing; the gripper angle
//! recorded in the kinematics goes past zero when a gripper squeezes the needle (as
//! JIGSAWS' does), while the rendered jaw opening is never negative.

use super::grammar::{Segment, SurgeonStyle, scatter};
use m2v_data::classes::Gesture;
use m2v_kinematics::{DaVinci, IkConfig, Isometry3, Psm, UnitQuaternion};
use nalgebra::{Matrix3, Rotation3, Translation3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Radius of the curved needle (m).
pub const NEEDLE_RADIUS_M: f64 = 0.006;

/// Where stitch `k` enters and leaves the tissue (world, z = 0 is the pad top).
pub fn stitch_points(k: usize) -> (Vector3<f64>, Vector3<f64>) {
    let x = -0.018 + 0.012 * k as f64;
    (Vector3::new(x, 0.007, 0.0), Vector3::new(x, -0.007, 0.0))
}

/// A tool-tip target: world position, roll about the approach axis, gripper angle
/// (negative: squeezing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    /// Time in the segment, 0..1.
    pub t: f64,
    /// Tool tip in the world (m).
    pub pos: Vector3<f64>,
    /// Roll about the approach axis (rad).
    pub roll: f64,
    /// Gripper angle (rad).
    pub grip: f64,
}

/// Something that changes the scene at a moment of a segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// The arm closes on the needle.
    Grasp(usize),
    /// The arm lets go of the needle (it falls onto the pad).
    Drop(usize),
    /// The needle has passed through stitch k.
    Passed(usize),
}

/// Both arms' keyframes and the events of one segment.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentPlan {
    /// Left (PSM1) and right (PSM2) keys, each from t = 0 to 1.
    pub keys: [Vec<Key>; 2],
    /// Events at their times.
    pub events: Vec<(f64, Event)>,
    /// A hesitation: time stands still for `len` of the segment from `at`.
    pub pause: Option<(f64, f64)>,
    /// Small corrective moves added to each arm's path: offsets (position, roll) at
    /// times; empty for none.
    pub wander: [Vec<Key>; 2],
    /// Of each interval between keys, the share spent moving (the surgeon's habit).
    pub move_share: f64,
    /// An arm that rests still through the segment (0.4 of the tremor, no
    /// corrective moves).
    pub still: [bool; 2],
}

/// Everything drawn in one frame.
#[derive(Debug, Clone)]
pub struct SceneFrame {
    /// Joints of PSM1 (left) and PSM2 (right).
    pub q: [[f64; 6]; 2],
    /// Jaw openings as drawn (rad, >= 0).
    pub jaw: [f64; 2],
    /// Gripper angles as the kinematics record them (rad; negative: squeezing).
    pub grip: [f64; 2],
    /// Tool tips in the world.
    pub tip_in_world: [Isometry3<f64>; 2],
    /// Wrist-pitch points (where the shaft ends) in the world.
    pub wrist_in_world: [Vector3<f64>; 2],
    /// RCM points in the world.
    pub rcm_in_world: [Vector3<f64>; 2],
    /// Needle frame in the world (the arc starts at its origin and bends along x then y).
    pub needle_in_world: Isometry3<f64>,
    /// Which arm holds the needle.
    pub needle_holder: Option<usize>,
    /// Stitches the needle has passed through.
    pub stitches_passed: usize,
    /// The label.
    pub gesture: Gesture,
}

impl SceneFrame {
    /// The frame of both arms' poses, their recorded gripper angles, the needle's state
    /// and the label (what the generator and the video twin both draw).
    pub fn of(poses: &[ArmPose; 2], grip: [f64; 2], needle: &Needle, gesture: Gesture) -> Self {
        let tips = [poses[0].tip_in_world, poses[1].tip_in_world];
        Self {
            q: [poses[0].q, poses[1].q],
            jaw: [poses[0].jaw, poses[1].jaw],
            grip,
            tip_in_world: tips,
            wrist_in_world: [poses[0].wrist_in_world, poses[1].wrist_in_world],
            rcm_in_world: [poses[0].rcm_in_world, poses[1].rcm_in_world],
            needle_in_world: needle.pose(&tips),
            needle_holder: needle.holder,
            stitches_passed: needle.passed,
            gesture,
        }
    }
}

/// Min-jerk blend.
fn minjerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// Of each interval between keys, the share spent moving; the tool then dwells at the
/// key (surgeons move, then adjust and look).
const MOVE_SHARE: f64 = 0.55;

/// The target at time `t` between the keys around it.
pub fn interp(keys: &[Key], t: f64) -> Key {
    interp_with(keys, t, MOVE_SHARE)
}

/// The target at time `t` between the keys around it, moving for `move_share` of each
/// interval and dwelling for the rest.
pub fn interp_with(keys: &[Key], t: f64, move_share: f64) -> Key {
    let mut a = keys[0];
    for &b in &keys[1..] {
        if t <= b.t {
            let s = minjerk((t - a.t) / ((b.t - a.t) * move_share).max(1e-9));
            return Key {
                t,
                pos: a.pos + (b.pos - a.pos) * s,
                roll: a.roll + (b.roll - a.roll) * s,
                grip: a.grip + (b.grip - a.grip) * s,
            };
        }
        a = b;
    }
    a
}

/// One arm's pose as drawn: joints, tip, wrist, RCM, jaw opening.
#[derive(Debug, Clone, Copy)]
pub struct ArmPose {
    /// Joints.
    pub q: [f64; 6],
    /// Tool tip in the world.
    pub tip_in_world: Isometry3<f64>,
    /// Wrist-pitch point in the world.
    pub wrist_in_world: Vector3<f64>,
    /// RCM point in the world.
    pub rcm_in_world: Vector3<f64>,
    /// Jaw opening reached (rad).
    pub jaw: f64,
}

/// Both PSMs of the model, solving tool-tip targets in the world by warm-started IK.
#[derive(Debug)]
pub struct ArmSolver<'a> {
    psms: [&'a Psm; 2],
    world_from_base: [Isometry3<f64>; 2],
    cfg: IkConfig,
    q_prev: [Option<[f64; 6]>; 2],
}

impl<'a> ArmSolver<'a> {
    /// The solver of `dv`'s two PSMs.
    pub fn new(dv: &'a DaVinci) -> Self {
        let base = |f: &str| {
            dv.robot
                .fixed_transform("world", f)
                .unwrap_or_else(|_| Isometry3::identity())
        };
        Self {
            psms: [&dv.psm1, &dv.psm2],
            world_from_base: [base("PSM1_base"), base("PSM2_base")],
            cfg: IkConfig::default(),
            q_prev: [None, None],
        }
    }

    /// The RCM of arm `a` in the world.
    pub fn rcm(&self, a: usize) -> Vector3<f64> {
        self.world_from_base[a].translation.vector
    }

    /// The tool orientation the generator uses: the approach axis along the shaft, tilted
    /// down, rolled by `roll`.
    pub fn orientation(&self, a: usize, pos: &Vector3<f64>, roll: f64) -> UnitQuaternion<f64> {
        let shaft = (pos - self.rcm(a)).normalize();
        let approach = (shaft * 0.6 + Vector3::new(0.0, 0.0, -0.4)).normalize();
        let yref = if a == 0 { Vector3::y() } else { -Vector3::y() };
        let xa = yref.cross(&approach).normalize();
        let ya = approach.cross(&xa);
        let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[xa, ya, approach]))
            * Rotation3::from_axis_angle(&Vector3::z_axis(), roll);
        UnitQuaternion::from_rotation_matrix(&r)
    }

    /// Arm `a` at `target` (world) with jaw opening `jaw`, and whether IK reached it; an
    /// unreachable target keeps the previous joints.
    pub fn solve(&mut self, a: usize, target: &Isometry3<f64>, jaw: f64) -> (ArmPose, bool) {
        let target_base = self.world_from_base[a].inverse() * target;
        let sol = self.psms[a].ik(
            &target_base,
            jaw.max(0.0),
            self.q_prev[a].as_ref(),
            &self.cfg,
        );
        let ok = sol.is_ok();
        let (q, jaw) = match sol {
            Ok(s) => (s.joints, s.jaw),
            Err(_) => (
                self.q_prev[a].unwrap_or([0.0, 0.0, 0.12, 0.0, 0.0, 0.0]),
                0.0,
            ),
        };
        self.q_prev[a] = Some(q);
        let frames = self.psms[a].chain.frames_unchecked(&q);
        let pose = ArmPose {
            q,
            tip_in_world: self.world_from_base[a] * frames[6],
            wrist_in_world: (self.world_from_base[a] * frames[4]).translation.vector,
            rcm_in_world: self.rcm(a),
            jaw,
        };
        (pose, ok)
    }
}

/// Where a trial's tools start and where the needle lies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    /// Tool homes, left and right.
    pub homes: [Vector3<f64>; 2],
    /// Where the needle lies at the start.
    pub needle_start: Isometry3<f64>,
    /// Each tool's habitual roll in this trial (rad).
    pub roll_bias: [f64; 2],
    /// This trial's offset of each tool's targets, on top of the surgeon's (m).
    pub target_offset_m: [Vector3<f64>; 2],
}

impl Layout {
    /// A trial's layout, varied a little by `rng`.
    pub fn random(rng: &mut ChaCha8Rng) -> Self {
        let j = |rng: &mut ChaCha8Rng, m: f64| rng.random_range(-m..m);
        Self {
            homes: [
                Vector3::new(-0.03 + j(rng, 0.002), 0.004 + j(rng, 0.002), 0.03),
                Vector3::new(0.03 + j(rng, 0.002), 0.004 + j(rng, 0.002), 0.03),
            ],
            needle_start: Isometry3::from_parts(
                Translation3::new(0.028 + j(rng, 0.003), -0.02 + j(rng, 0.002), 0.0015),
                UnitQuaternion::from_euler_angles(0.0, 0.0, rng.random_range(0.0..6.2)),
            ),
            roll_bias: [j(rng, 0.3), j(rng, 0.3)],
            target_offset_m: [0, 1].map(|_| {
                Vector3::new(j(rng, 0.004), j(rng, 0.004), j(rng, 0.002))
                    * super::grammar::scatter::TRIAL
            }),
        }
    }
}

/// What happens to the needle during a gesture, at which share of it: who grasps it,
/// when it is dropped (by `holder`), when it has passed through stitch `stitch`. The
/// generator's keyframes and the video twin of recorded kinematics both follow this.
pub fn gesture_events(g: Gesture, stitch: usize, holder: Option<usize>) -> Vec<(f64, Event)> {
    match g {
        Gesture::G1 => vec![(0.9, Event::Grasp(1))],
        Gesture::G8 => vec![(0.35, Event::Grasp(0)), (0.7, Event::Grasp(1))],
        Gesture::G3 => vec![(0.95, Event::Passed(stitch))],
        Gesture::G6 => vec![(0.35, Event::Grasp(0))],
        Gesture::G4 => vec![(0.75, Event::Grasp(1))],
        Gesture::G11 => vec![(0.38, Event::Drop(holder.unwrap_or(1)))],
        _ => Vec::new(),
    }
}

/// The keyframes of one segment from the arms' current targets `cur`. The working arm
/// moves through the gesture; the other rests where it is.
pub fn keyframes(
    seg: &Segment,
    cur: [Key; 2],
    needle: &Isometry3<f64>,
    holder: Option<usize>,
    layout: &Layout,
    style: &SurgeonStyle,
) -> SegmentPlan {
    let (e, x) = stitch_points(seg.stitch);
    let c = Vector3::new(0.0, 0.0, 0.022);
    let (hold, closed, open) = (style.hold_grip, style.closed_grip, style.open_grip);
    let k = |t: f64, pos: Vector3<f64>, roll: f64, grip: f64| Key { t, pos, roll, grip };
    let [l0, r0] = cur;
    let v = Vector3::new;
    let rest = |a: Key| vec![a, Key { t: 1.0, ..a }];
    let keys: [Vec<Key>; 2] = match seg.gesture {
        Gesture::G1 => {
            let n = needle.translation.vector;
            [
                rest(l0),
                vec![
                    r0,
                    k(0.45, n + v(0.0, 0.0, 0.012), 0.3, open),
                    k(0.8, n + v(0.0, 0.0, 0.002), 0.5, open),
                    k(0.92, n + v(0.0, 0.0, 0.002), 0.5, hold),
                    k(1.0, n + v(0.0, 0.0, 0.004), 0.5, hold),
                ],
            ]
        }
        Gesture::G5 => [
            rest(l0),
            vec![r0, k(1.0, c + v(0.008, 0.0, 0.0), 0.2, hold)],
        ],
        Gesture::G8 => {
            // the left hand takes the needle, the right re-grasps it turned
            let meet = r0.pos + v(-0.008, 0.0, 0.002);
            [
                vec![
                    l0,
                    k(0.25, meet, -0.3, open),
                    k(0.35, meet, -0.3, hold),
                    k(0.72, meet, -0.3, hold),
                    k(0.8, meet, -0.3, open),
                    k(1.0, l0.pos + v(0.004, 0.0, 0.0), 0.0, closed),
                ],
                vec![
                    r0,
                    k(0.38, r0.pos, r0.roll, hold),
                    k(0.45, r0.pos, r0.roll, open),
                    k(0.62, r0.pos + v(0.002, 0.003, 0.002), r0.roll + 0.8, open),
                    k(0.7, r0.pos + v(0.002, 0.003, 0.002), r0.roll + 0.8, hold),
                    k(1.0, r0.pos + v(0.002, 0.003, 0.002), r0.roll + 0.9, hold),
                ],
            ]
        }
        Gesture::G2 => [
            vec![l0, k(1.0, x + v(-0.008, -0.01, 0.012), 0.0, closed)],
            vec![
                r0,
                k(0.7, e + v(0.004, 0.009, 0.009), 0.9, hold),
                k(1.0, e + v(0.002, 0.006, 0.004), 1.0, hold),
            ],
        ],
        Gesture::G3 if seg.failed => [
            rest(l0),
            // in part way, then the needle is backed out to where the push began
            vec![
                r0,
                k(0.25, e + v(0.001, 0.002, 0.002), 1.3, hold),
                k(0.55, e + v(-0.001, -0.002, 0.0), 1.6, hold),
                k(1.0, e + v(0.004, 0.009, 0.009), 0.9, hold),
            ],
        ],
        Gesture::G3 => {
            [
                vec![
                    l0,
                    k(0.85, l0.pos, l0.roll, closed),
                    k(1.0, l0.pos + v(0.002, 0.002, -0.002), l0.roll, open),
                ],
                // the needle is driven in bites: push, ease off, push again
                vec![
                    r0,
                    k(0.2, e + v(0.001, 0.002, 0.002), 1.3, hold),
                    k(0.32, e + v(0.004, 0.004, 0.005), 1.4, hold),
                    k(0.5, (e + x) / 2.0 + v(0.002, 0.0, 0.0015), 1.9, hold),
                    k(0.62, (e + x) / 2.0 + v(0.005, 0.003, 0.005), 2.0, hold),
                    k(0.8, x + v(0.002, 0.002, 0.003), 2.3, hold),
                    k(1.0, x + v(0.002, 0.006, 0.006), 2.4, hold),
                ],
            ]
        }
        Gesture::G6 => [
            vec![
                l0,
                k(0.25, x + v(0.0, -0.002, 0.004), -0.2, open),
                k(0.35, x + v(0.0, -0.002, 0.002), -0.2, hold),
                k(1.0, v(-0.034, -0.022, 0.036), -0.5, hold),
            ],
            vec![
                r0,
                k(0.35, r0.pos, r0.roll, r0.grip),
                k(0.45, r0.pos, r0.roll, open),
                k(0.7, r0.pos + v(0.003, 0.0, 0.004), r0.roll, open),
                k(1.0, v(0.022, 0.006, 0.024), 0.3, closed),
            ],
        ],
        Gesture::G9 => [
            rest(l0),
            vec![
                r0,
                k(0.35, x + v(0.012, -0.006, 0.008), 0.2, open),
                k(0.5, x + v(0.012, -0.006, 0.006), 0.2, hold * 0.8),
                k(0.9, v(0.036, -0.012, 0.02), 0.1, hold * 0.8),
                k(1.0, v(0.036, -0.012, 0.02), 0.1, closed),
            ],
        ],
        Gesture::G10 => [
            vec![
                l0,
                k(0.5, v(-0.02, -0.012, 0.03), -0.3, l0.grip),
                k(1.0, v(-0.04, -0.03, 0.046), -0.6, l0.grip),
            ],
            rest(r0),
        ],
        Gesture::G4 => {
            let c2 = v(-0.004, 0.0, 0.022);
            [
                vec![
                    l0,
                    k(0.45, c2, 0.0, hold),
                    k(0.75, c2, 0.0, hold),
                    k(0.82, c2, 0.0, open),
                    k(1.0, layout.homes[0], 0.0, closed),
                ],
                vec![
                    r0,
                    k(0.5, c2 + v(0.009, 0.0, 0.003), 0.4, open),
                    k(0.7, c2 + v(0.008, 0.0, 0.001), 0.5, open),
                    k(0.75, c2 + v(0.008, 0.0, 0.001), 0.5, hold),
                    k(1.0, c + v(0.01, 0.0, 0.002), 0.6, hold),
                ],
            ]
        }
        Gesture::G11 => {
            let d = v(0.024, -0.022, 0.004);
            let h = holder.unwrap_or(1);
            let ends = [v(-0.042, 0.026, 0.04), v(0.042, 0.026, 0.04)];
            let mut keys = [vec![l0], vec![r0]];
            let o = 1 - h;
            keys[h].push(k(0.3, d, 0.2, hold));
            keys[h].push(k(0.38, d + v(0.0, 0.0, 0.002), 0.2, open));
            keys[h].push(k(0.6, ends[h], 0.0, closed));
            keys[o].push(k(0.5, cur[o].pos, cur[o].roll, cur[o].grip));
            keys[o].push(k(0.7, ends[o], 0.0, closed));
            for kk in &mut keys {
                let last = *kk.last().unwrap_or(&l0);
                kk.push(Key { t: 1.0, ..last });
            }
            keys
        }
        _ => [rest(l0), rest(r0)],
    };
    let mut keys = keys;
    // the surgeon's and the trial's habitual targets
    for (a, ks) in keys.iter_mut().enumerate() {
        let off = Vector3::from(style.target_offset_m[a]) + layout.target_offset_m[a];
        move_targets(ks, off, 0.0);
    }
    let events = if seg.failed {
        Vec::new()
    } else {
        gesture_events(seg.gesture, seg.stitch, holder)
    };
    SegmentPlan {
        keys,
        events,
        pause: None,
        wander: [Vec::new(), Vec::new()],
        move_share: style.move_share,
        still: [false, false],
    }
}

/// Moves every key the tool moves to (one away from where the segment starts) by `pos`
/// and rolls it by `roll`; keys where the tool stays where it started are left.
fn move_targets(keys: &mut [Key], pos: Vector3<f64>, roll: f64) {
    let start = keys.first().map_or_else(Vector3::zeros, |k| k.pos);
    for key in keys.iter_mut().skip(1) {
        if (key.pos - start).norm() > 1e-9 {
            key.pos += pos;
            key.roll += roll;
        }
    }
}

/// The surgeon's habits on a plan: small corrective moves of both tools every second
/// or so (larger for the tool that is not working), a detour of each arm that moves
/// far, and maybe a hesitation. `seconds` is the segment's length.
pub fn with_habits(
    mut plan: SegmentPlan,
    style: &SurgeonStyle,
    seconds: f64,
    rng: &mut ChaCha8Rng,
) -> SegmentPlan {
    // this time's scatter of the targets around the habitual ones, of the moments the
    // tool reaches them, and of how hard the jaws close or how far they open
    for keys in &mut plan.keys {
        let off = rnd3(rng, -1.0) * style.target_scatter_m;
        let grip_off = rng.random_range(-1.0..1.0) * 0.12 * scatter::INSTANCE;
        let roll_off = rng.random_range(-1.0..1.0) * 0.05 * scatter::INSTANCE;
        move_targets(keys, off, roll_off);
        let start_grip = keys[0].grip;
        for key in keys.iter_mut().skip(1) {
            if (key.grip - start_grip).abs() > 1e-9 {
                key.grip += grip_off;
            }
        }
        for i in 1..keys.len().saturating_sub(1) {
            let (lo, hi) = (keys[i - 1].t, keys[i + 1].t);
            let t = keys[i].t + rng.random_range(-1.0..1.0) * 0.5 * (hi - lo) * 0.5;
            keys[i].t = t.clamp(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo));
        }
    }
    add_wander(&mut plan, style, seconds, rng);
    // the first long move goes round by the surgeon's side of approach, and wanders
    for (a, keys) in plan.keys.iter_mut().enumerate() {
        let len = match keys.get(1) {
            Some(k1) => (k1.pos - keys[0].pos).norm(),
            None => continue,
        };
        if len < 0.004 {
            continue;
        }
        let mid = interp(keys, keys[1].t * 0.5);
        let off = Vector3::from(style.approach[a]) * len + rnd3(rng, 0.0) * style.detour_m;
        keys.insert(
            1,
            Key {
                pos: mid.pos + off,
                ..mid
            },
        );
    }
    add_regrasps(&mut plan, style, rng);
    plan.pause = rng
        .random_bool(style.hesitation.clamp(0.0, 1.0))
        .then(|| (rng.random_range(0.2..0.7), rng.random_range(0.15..0.35)));
    plan
}

/// A random vector, x and y in -1..1, z in z0..1.
fn rnd3(rng: &mut ChaCha8Rng, z0: f64) -> Vector3<f64> {
    Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(z0..1.0),
    )
}

/// Corrective moves: an offset wandering between random points every period, from and
/// back to zero, added to the path (it never splits the gesture's moves); a resting tool
/// may instead stay still.
fn add_wander(plan: &mut SegmentPlan, style: &SurgeonStyle, seconds: f64, rng: &mut ChaCha8Rng) {
    for (a, keys) in plan.keys.iter().enumerate() {
        let path: f64 = keys.windows(2).map(|w| (w[1].pos - w[0].pos).norm()).sum();
        let resting = path < 0.004;
        if resting && rng.random_bool(style.rest.clamp(0.0, 1.0)) {
            plan.still[a] = true;
            continue;
        }
        let size = if resting {
            style.fidget_m
        } else {
            style.fidget_m * 0.6
        };
        let n = ((seconds / style.fidget_period_s).round() as usize).max(1);
        let mut knots = vec![Key {
            t: 0.0,
            pos: Vector3::zeros(),
            roll: 0.0,
            grip: 0.0,
        }];
        for i in 1..n {
            let off = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-0.5..0.5),
            ) * size;
            knots.push(Key {
                t: i as f64 / n as f64,
                pos: off,
                roll: rng.random_range(-0.15..0.15),
                grip: 0.0,
            });
        }
        knots.push(Key { t: 1.0, ..knots[0] });
        plan.wander[a] = knots;
    }
}

/// A grasp that slips: the jaws open, the tool backs off and closes again.
fn add_regrasps(plan: &mut SegmentPlan, style: &SurgeonStyle, rng: &mut ChaCha8Rng) {
    for keys in &mut plan.keys {
        if !rng.random_bool(style.regrasp.clamp(0.0, 1.0)) {
            continue;
        }
        let grasp = (1..keys.len().saturating_sub(1))
            .find(|&i| keys[i].grip < -0.7 && keys[i - 1].grip > 0.2);
        if let Some(i) = grasp {
            let (ki, dt) = (keys[i], keys[i + 1].t - keys[i].t);
            let back = Vector3::new(0.0, 0.0, 0.003) + rnd3(rng, -1.0) * 0.0015;
            keys.insert(
                i + 1,
                Key {
                    t: ki.t + 0.35 * dt,
                    pos: ki.pos + back,
                    grip: style.open_grip,
                    ..ki
                },
            );
            keys.insert(
                i + 2,
                Key {
                    t: ki.t + 0.7 * dt,
                    ..ki
                },
            );
        }
    }
}

/// Segment time with the hesitation: time stands still for `len` from `at`.
fn warp(pause: Option<(f64, f64)>, t: f64) -> f64 {
    match pause {
        // a pause must end before the segment does (else time would stop at `at`)
        Some((at, len)) if t > at && at + len < 0.95 => {
            (at + (t - at - len).max(0.0) / (1.0 - at - len) * (1.0 - at)).min(1.0)
        }
        _ => t,
    }
}

/// The needle and what has happened to it.
#[derive(Debug, Clone, Copy)]
pub struct Needle {
    /// Where it lies when no arm holds it.
    pub lying: Isometry3<f64>,
    /// The arm holding it.
    pub holder: Option<usize>,
    /// Stitches it has passed through.
    pub passed: usize,
}

impl Needle {
    /// Applies an event; `tips` (the arms' last tool tips) place a dropped needle.
    pub fn apply(&mut self, e: Event, tips: Option<&[Isometry3<f64>; 2]>) {
        match e {
            Event::Grasp(a) => self.holder = Some(a),
            Event::Drop(_) => {
                if let Some(h) = self.holder.take() {
                    let mut p =
                        tips.map_or(self.lying.translation.vector, |t| t[h].translation.vector);
                    p.z = 0.0015;
                    self.lying = Isometry3::from_parts(
                        Translation3::from(p),
                        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7),
                    );
                }
            }
            Event::Passed(k) => self.passed = self.passed.max(k + 1),
        }
    }

    /// Its pose: at the holder's tool tip, or where it lies.
    pub fn pose(&self, tips: &[Isometry3<f64>; 2]) -> Isometry3<f64> {
        self.holder.map_or(self.lying, |h| tips[h])
    }
}

/// A resting tool's tremor: a slowly varying random walk pulled back to zero.
fn tremor_step(tremor: &mut Vector3<f64>, amplitude_m: f64, rng: &mut ChaCha8Rng) {
    let kick = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    *tremor = *tremor * 0.85 + kick * amplitude_m * 0.5;
}

/// Generates every frame of a trial. Returns frames with their scene state.
pub fn simulate(
    dv: &DaVinci,
    style: &SurgeonStyle,
    segments: &[Segment],
    fps: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<SceneFrame> {
    let layout = Layout::random(rng);
    let mut solver = ArmSolver::new(dv);
    let mut cur = [0, 1].map(|a| Key {
        t: 0.0,
        pos: layout.homes[a],
        roll: 0.0,
        grip: style.closed_grip,
    });
    let mut needle = Needle {
        lying: layout.needle_start,
        holder: None,
        passed: 0,
    };
    // a trial that does not open by reaching for the needle starts with it in the right hand
    let first = segments.iter().find(|s| s.gesture != Gesture::Idle);
    if first.is_some_and(|s| s.gesture != Gesture::G1) {
        needle.holder = Some(1);
        cur[1].grip = style.hold_grip;
    }
    let mut tremor = [Vector3::zeros(), Vector3::zeros()];
    let mut out: Vec<SceneFrame> = Vec::new();
    for seg in segments {
        let plan = keyframes(seg, cur, &needle.lying, needle.holder, &layout, style);
        let plan = with_habits(plan, style, seg.frames as f64 / fps, rng);
        let mut events = plan.events.clone();
        for f in 0..seg.frames {
            let t = warp(plan.pause, (f as f64 + 1.0) / seg.frames as f64);
            let last_tips = out.last().map(|s| s.tip_in_world);
            events.retain(|(at, e)| {
                let due = t >= *at;
                if due {
                    needle.apply(*e, last_tips.as_ref());
                }
                !due
            });
            let keys = [0, 1].map(|a| {
                let k = interp_with(&plan.keys[a], t, plan.move_share);
                if plan.wander[a].is_empty() {
                    return k;
                }
                let w = interp(&plan.wander[a], t);
                Key {
                    pos: k.pos + w.pos,
                    roll: k.roll + w.roll,
                    ..k
                }
            });
            let poses = [0, 1].map(|a| {
                let amplitude = style.tremor_m * if plan.still[a] { 0.4 } else { 1.0 };
                tremor_step(&mut tremor[a], amplitude, rng);
                let pos = keys[a].pos + tremor[a];
                let target = Isometry3::from_parts(
                    Translation3::from(pos),
                    solver.orientation(a, &pos, keys[a].roll + layout.roll_bias[a]),
                );
                solver.solve(a, &target, keys[a].grip).0
            });
            cur = [0, 1].map(|a| Key {
                t: 0.0,
                ..interp_with(&plan.keys[a], t, plan.move_share)
            });
            out.push(SceneFrame::of(
                &poses,
                [keys[0].grip, keys[1].grip],
                &needle,
                seg.gesture,
            ));
        }
    }
    out
}
