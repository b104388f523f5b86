//! Instrument motion: per-gesture keyframes for both PSM tool tips, minimum-jerk
//! interpolation with the surgeon's tremor, hesitations and detours, then the
//! da Vinci model's IK (warm-started) so every pose is one the arm can reach.

use super::grammar::{Segment, SurgeonStyle};
use crate::classes::Gesture;
use m2v_kinematics::{DaVinci, IkConfig, Isometry3, UnitQuaternion};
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

/// A tool-tip target: world position, roll about the approach axis, jaw angle.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Key {
    t: f64,
    pos: Vector3<f64>,
    roll: f64,
    jaw: f64,
}

/// Something that changes the scene at a moment of a segment.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Event {
    /// The arm closes on the needle.
    Grasp(usize),
    /// The arm lets go of the needle (it falls onto the pad).
    Drop(usize),
    /// The needle has passed through stitch k.
    Passed(usize),
}

/// Everything drawn in one frame.
#[derive(Debug, Clone)]
pub struct SceneFrame {
    /// Joints of PSM1 (left) and PSM2 (right).
    pub q: [[f64; 6]; 2],
    /// Jaw angles.
    pub jaw: [f64; 2],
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

/// Min-jerk blend.
fn minjerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

fn interp(keys: &[Key], t: f64) -> Key {
    let mut a = keys[0];
    for &b in &keys[1..] {
        if t <= b.t {
            let s = minjerk((t - a.t) / (b.t - a.t).max(1e-9));
            return Key {
                t,
                pos: a.pos + (b.pos - a.pos) * s,
                roll: a.roll + (b.roll - a.roll) * s,
                jaw: a.jaw + (b.jaw - a.jaw) * s,
            };
        }
        a = b;
    }
    a
}

/// The state carried from segment to segment.
#[derive(Debug, Clone)]
struct ArmState {
    pos: Vector3<f64>,
    roll: f64,
    jaw: f64,
}

/// Generates every frame of a trial. Returns frames with their scene state.
pub fn simulate(
    dv: &DaVinci,
    style: &SurgeonStyle,
    segments: &[Segment],
    rng: &mut ChaCha8Rng,
) -> Vec<SceneFrame> {
    let homes = [
        Vector3::new(-0.03 + rng.random_range(-0.005..0.005), 0.004, 0.03),
        Vector3::new(0.03 + rng.random_range(-0.005..0.005), 0.004, 0.03),
    ];
    let mut arms = [
        ArmState {
            pos: homes[0],
            roll: 0.0,
            jaw: 0.1,
        },
        ArmState {
            pos: homes[1],
            roll: 0.0,
            jaw: 0.1,
        },
    ];
    let needle_start = Vector3::new(0.028 + rng.random_range(-0.004..0.004), -0.02, 0.0015);
    let mut needle_lying = Isometry3::from_parts(
        Translation3::from(needle_start),
        UnitQuaternion::from_euler_angles(0.0, 0.0, rng.random_range(0.0..std::f64::consts::TAU)),
    );
    let mut holder: Option<usize> = None;
    let mut passed = 0usize;
    let world_from_base = [
        dv.robot
            .fixed_transform("world", "PSM1_base")
            .unwrap_or_else(|_| Isometry3::identity()),
        dv.robot
            .fixed_transform("world", "PSM2_base")
            .unwrap_or_else(|_| Isometry3::identity()),
    ];
    let psms = [&dv.psm1, &dv.psm2];
    let cfg = IkConfig::default();
    let mut q_prev: [Option<[f64; 6]>; 2] = [None, None];
    let mut tremor = [Vector3::zeros(), Vector3::zeros()];
    let mut out = Vec::new();

    for seg in segments {
        let (e, x) = stitch_points(seg.stitch);
        let c = Vector3::new(0.0, 0.0, 0.022);
        let cur = |a: &ArmState| Key {
            t: 0.0,
            pos: a.pos,
            roll: a.roll,
            jaw: a.jaw,
        };
        let k = |t: f64, pos: Vector3<f64>, roll: f64, jaw: f64| Key { t, pos, roll, jaw };
        let (l0, r0) = (cur(&arms[0]), cur(&arms[1]));
        let drift = |rng: &mut ChaCha8Rng, p: Vector3<f64>| {
            p + Vector3::new(
                rng.random_range(-0.002..0.002),
                rng.random_range(-0.002..0.002),
                rng.random_range(-0.001..0.001),
            )
        };
        let mut events: Vec<(f64, Event)> = Vec::new();
        let (lk, rk): (Vec<Key>, Vec<Key>) = match seg.gesture {
            Gesture::G1 => {
                let n = needle_lying.translation.vector;
                events.push((0.9, Event::Grasp(1)));
                (
                    vec![l0, k(1.0, drift(rng, l0.pos), l0.roll, l0.jaw)],
                    vec![
                        r0,
                        k(0.55, n + Vector3::new(0.0, 0.0, 0.012), 0.3, 0.9),
                        k(0.85, n + Vector3::new(0.0, 0.0, 0.002), 0.5, 0.9),
                        k(1.0, n + Vector3::new(0.0, 0.0, 0.003), 0.5, 0.05),
                    ],
                )
            }
            Gesture::G5 => (
                vec![l0, k(1.0, Vector3::new(-0.016, 0.002, 0.024), 0.0, 0.2)],
                vec![r0, k(1.0, c + Vector3::new(0.008, 0.0, 0.0), 0.2, 0.05)],
            ),
            Gesture::G8 => (
                vec![
                    l0,
                    k(0.5, r0.pos + Vector3::new(-0.008, 0.0, 0.002), -0.3, 0.7),
                    k(1.0, l0.pos, 0.0, 0.2),
                ],
                vec![
                    r0,
                    k(
                        0.4,
                        r0.pos + Vector3::new(0.002, 0.003, 0.002),
                        r0.roll + 0.5,
                        0.05,
                    ),
                    k(1.0, r0.pos, r0.roll + 0.9, 0.05),
                ],
            ),
            Gesture::G2 => (
                vec![l0, k(1.0, x + Vector3::new(-0.008, -0.01, 0.012), 0.0, 0.3)],
                vec![
                    r0,
                    k(0.7, e + Vector3::new(0.004, 0.009, 0.009), 0.9, 0.05),
                    k(1.0, e + Vector3::new(0.003, 0.007, 0.006), 1.0, 0.05),
                ],
            ),
            Gesture::G3 => {
                events.push((0.95, Event::Passed(seg.stitch)));
                (
                    vec![l0, k(1.0, drift(rng, l0.pos), l0.roll, 0.6)],
                    vec![
                        r0,
                        k(0.5, e + Vector3::new(0.002, 0.0, 0.003), 1.6, 0.05),
                        k(1.0, x + Vector3::new(0.002, 0.004, 0.004), 2.3, 0.05),
                    ],
                )
            }
            Gesture::G6 => {
                events.push((0.45, Event::Grasp(0)));
                (
                    vec![
                        l0,
                        k(0.3, x + Vector3::new(0.0, -0.002, 0.004), -0.2, 0.8),
                        k(0.45, x + Vector3::new(0.0, -0.002, 0.002), -0.2, 0.05),
                        k(1.0, Vector3::new(-0.032, -0.02, 0.034), -0.5, 0.05),
                    ],
                    vec![
                        r0,
                        k(0.45, r0.pos, r0.roll, 0.05),
                        k(0.6, r0.pos + Vector3::new(0.003, 0.0, 0.004), r0.roll, 0.6),
                        k(1.0, Vector3::new(0.022, 0.006, 0.022), 0.3, 0.3),
                    ],
                )
            }
            Gesture::G9 => (
                vec![l0, k(1.0, drift(rng, l0.pos), l0.roll, l0.jaw)],
                vec![
                    r0,
                    k(0.4, x + Vector3::new(0.012, -0.006, 0.008), 0.2, 0.7),
                    k(0.55, x + Vector3::new(0.012, -0.006, 0.006), 0.2, 0.05),
                    k(1.0, Vector3::new(0.036, -0.012, 0.02), 0.1, 0.05),
                ],
            ),
            Gesture::G10 => (
                vec![l0, k(1.0, Vector3::new(-0.042, -0.03, 0.046), -0.6, l0.jaw)],
                vec![r0, k(1.0, drift(rng, r0.pos), r0.roll, r0.jaw)],
            ),
            Gesture::G4 => {
                let c2 = Vector3::new(-0.004, 0.0, 0.022);
                events.push((0.75, Event::Grasp(1)));
                (
                    vec![
                        l0,
                        k(0.45, c2, 0.0, 0.05),
                        k(0.8, c2, 0.0, 0.05),
                        k(0.88, c2, 0.0, 0.7),
                        k(1.0, homes[0], 0.0, 0.3),
                    ],
                    vec![
                        r0,
                        k(0.5, c2 + Vector3::new(0.009, 0.0, 0.003), 0.4, 0.8),
                        k(0.75, c2 + Vector3::new(0.008, 0.0, 0.001), 0.5, 0.05),
                        k(1.0, c + Vector3::new(0.01, 0.0, 0.002), 0.6, 0.05),
                    ],
                )
            }
            Gesture::G11 => {
                let d = Vector3::new(0.024, -0.022, 0.004);
                events.push((0.45, Event::Drop(holder.unwrap_or(1))));
                let h = holder.unwrap_or(1);
                let mut lk = vec![l0];
                let mut rk = vec![r0];
                let (hk, ok) = if h == 0 {
                    (&mut lk, &mut rk)
                } else {
                    (&mut rk, &mut lk)
                };
                hk.push(k(0.4, d, 0.2, 0.05));
                hk.push(k(0.5, d + Vector3::new(0.0, 0.0, 0.002), 0.2, 0.8));
                ok.push(k(0.5, ok[0].pos, ok[0].roll, ok[0].jaw));
                lk.push(k(1.0, Vector3::new(-0.042, 0.026, 0.04), 0.0, 0.1));
                rk.push(k(1.0, Vector3::new(0.042, 0.026, 0.04), 0.0, 0.1));
                (lk, rk)
            }
            _ => (
                vec![l0, k(1.0, drift(rng, l0.pos), l0.roll, l0.jaw)],
                vec![r0, k(1.0, drift(rng, r0.pos), r0.roll, r0.jaw)],
            ),
        };
        // the surgeon's habits: a detour of the moving arm, maybe a pause
        let detour = |rng: &mut ChaCha8Rng, keys: Vec<Key>| -> Vec<Key> {
            if keys.len() < 2 || (keys[1].pos - keys[0].pos).norm() < 0.004 {
                return keys;
            }
            let mut v = keys.clone();
            let mid = interp(&keys, keys[1].t * 0.5);
            let off = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(0.0..1.0),
            ) * style.detour_m;
            v.insert(
                1,
                Key {
                    pos: mid.pos + off,
                    ..mid
                },
            );
            v
        };
        let lk = detour(rng, lk);
        let rk = detour(rng, rk);
        let pause = rng.random_bool(style.hesitation.clamp(0.0, 1.0)).then(|| {
            let at = rng.random_range(0.2..0.7);
            (at, rng.random_range(0.15..0.35))
        });
        let warp = |t: f64| -> f64 {
            match pause {
                // time stands still for `len` of the segment at `at`
                Some((at, len)) if t > at => {
                    (at + (t - at - len).max(0.0) / (1.0 - at - len) * (1.0 - at)).min(1.0)
                }
                _ => t,
            }
        };
        let mut ev = events.clone();
        for f in 0..seg.frames {
            let t = warp((f as f64 + 1.0) / seg.frames as f64);
            ev.retain(|(at, e)| {
                if t < *at {
                    return true;
                }
                match *e {
                    Event::Grasp(a) => holder = Some(a),
                    Event::Drop(_) => {
                        if let Some(h) = holder.take() {
                            let tip = out
                                .last()
                                .map(|s: &SceneFrame| s.tip_in_world[h])
                                .unwrap_or(needle_lying);
                            let mut p = tip.translation.vector;
                            p.z = 0.0015;
                            needle_lying = Isometry3::from_parts(
                                Translation3::from(p),
                                UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7),
                            );
                        }
                    }
                    Event::Passed(k) => passed = passed.max(k + 1),
                }
                false
            });
            let keys = [interp(&lk, t), interp(&rk, t)];
            let mut frame_q = [[0.0; 6]; 2];
            let mut tips = [Isometry3::identity(); 2];
            let mut wrists = [Vector3::zeros(); 2];
            let mut rcms = [Vector3::zeros(); 2];
            let mut jaws = [0.0; 2];
            for a in 0..2 {
                // tremor: a slowly varying random walk pulled back to zero
                let kick = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                tremor[a] = tremor[a] * 0.85 + kick * style.tremor_m * 0.5;
                let pos = keys[a].pos + tremor[a];
                let rcm = world_from_base[a].translation.vector;
                let shaft = (pos - rcm).normalize();
                let approach = (shaft * 0.6 + Vector3::new(0.0, 0.0, -0.4)).normalize();
                let yref = if a == 0 { Vector3::y() } else { -Vector3::y() };
                let xa = yref.cross(&approach).normalize();
                let ya = approach.cross(&xa);
                let r =
                    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[xa, ya, approach]));
                let r = r * Rotation3::from_axis_angle(&Vector3::z_axis(), keys[a].roll);
                let target_world = Isometry3::from_parts(
                    Translation3::from(pos),
                    UnitQuaternion::from_rotation_matrix(&r),
                );
                let target_base = world_from_base[a].inverse() * target_world;
                let sol = psms[a].ik(&target_base, keys[a].jaw.max(0.0), q_prev[a].as_ref(), &cfg);
                let (q, jaw) = match sol {
                    Ok(s) => (s.joints, s.jaw),
                    Err(_) => (q_prev[a].unwrap_or([0.0, 0.0, 0.12, 0.0, 0.0, 0.0]), 0.0),
                };
                q_prev[a] = Some(q);
                let frames = psms[a].chain.frames_unchecked(&q);
                tips[a] = world_from_base[a] * frames[6];
                wrists[a] = (world_from_base[a] * frames[4]).translation.vector;
                rcms[a] = rcm;
                frame_q[a] = q;
                jaws[a] = jaw;
            }
            for a in 0..2 {
                arms[a] = ArmState {
                    pos: keys[a].pos,
                    roll: keys[a].roll,
                    jaw: keys[a].jaw,
                };
            }
            let needle = match holder {
                Some(h) => tips[h],
                None => needle_lying,
            };
            out.push(SceneFrame {
                q: frame_q,
                jaw: jaws,
                tip_in_world: tips,
                wrist_in_world: wrists,
                rcm_in_world: rcms,
                needle_in_world: needle,
                needle_holder: holder,
                stitches_passed: passed,
                gesture: seg.gesture,
            });
        }
    }
    out
}
