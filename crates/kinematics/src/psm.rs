//! A da Vinci patient-side manipulator: 6 arm joints plus the jaw, with an
//! analytic inverse kinematics for its remote centre of motion (RCM) structure
//! and damped least squares for what the analytic solution cannot reach.
//!
//! The analytic solution (derived for the dVRK's modified-DH table, see
//! urdf/README.md): with the tool tip pose given, the wrist-yaw frame 6 is known;
//! the wrist-pitch point lies on a circle of radius `a5` around its origin, and
//! the shaft through it must pass through the RCM (the base origin), which fixes
//! the wrist yaw up to a half turn; the shaft direction then gives yaw and pitch,
//! its length the insertion, and the rest of the rotation roll and wrist pitch.
//! Up to four branches are evaluated; the one within limits closest to the
//! previous solution (warm start) wins.

use crate::{KinError, Robot, SerialChain};
use nalgebra::{
    Isometry3, Matrix3, Matrix6, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6,
};
use std::f64::consts::{FRAC_PI_2, PI};

/// Names of the six arm joints, without the arm prefix (as on `/PSM1/servo_jp`).
pub const ARM_JOINTS: [&str; 6] = [
    "outer_yaw",
    "outer_pitch",
    "outer_insertion",
    "outer_roll",
    "outer_wrist_pitch",
    "outer_wrist_yaw",
];

/// Tolerances and iteration limits of the solver.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IkConfig {
    /// A solution within this distance of the target position counts as reached (m).
    pub position_tolerance_m: f64,
    /// ... and within this rotation of the target orientation (rad).
    pub orientation_tolerance_rad: f64,
    /// How far a target quaternion's norm may be from 1 before it is rejected.
    pub quaternion_norm_tolerance: f64,
    /// Damped-least-squares iterations for unreachable targets.
    pub max_iterations: usize,
    /// Damping of the least-squares steps.
    pub damping: f64,
    /// Metres that weigh as much as one radian when a target cannot be reached exactly.
    pub metres_per_radian: f64,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self {
            position_tolerance_m: 1e-4,
            orientation_tolerance_rad: 0.1f64.to_radians(),
            quaternion_norm_tolerance: 1e-3,
            max_iterations: 100,
            damping: 1e-3,
            metres_per_radian: 0.01,
        }
    }
}

/// How a solution was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IkMethod {
    /// The closed-form RCM solution.
    Analytic,
    /// Damped least squares within the joint limits (target out of reach).
    DampedLeastSquares,
}

/// An inverse kinematics result. Joints are always within limits.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IkSolution {
    /// The six arm joints (rad, insertion in m), in [`ARM_JOINTS`] order.
    pub joints: [f64; 6],
    /// Jaw angle (rad), clamped into its limits.
    pub jaw: f64,
    /// Whether the pose (within tolerance) and the jaw angle were reached.
    pub reached: bool,
    /// Distance from the target position (m).
    pub position_error_m: f64,
    /// Rotation from the achieved to the target orientation (rad).
    pub orientation_error_rad: f64,
    /// Whether the requested jaw angle was outside its limits.
    pub jaw_clamped: bool,
    /// Which solver produced it.
    pub method: IkMethod,
}

/// The dVRK modified-DH constants of a PSM, measured off its URDF chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PsmGeometry {
    /// Wrist-pitch point along the shaft from the RCM at zero insertion (m): `-0.4318 + 0.4162`.
    pub shaft_offset_m: f64,
    /// Wrist pitch to wrist yaw axis distance, `a5` (m).
    pub wrist_a_m: f64,
    /// `wrist_yaw_from_tip`: the tool-tip frame in the wrist-yaw frame.
    pub tip_in_wrist_yaw: Isometry3<f64>,
}

/// One PSM of a robot model.
#[derive(Debug, Clone)]
pub struct Psm {
    /// Arm name, e.g. `PSM1`.
    pub name: String,
    /// Base (RCM) to tool tip.
    pub chain: SerialChain,
    /// Jaw limits (rad).
    pub jaw_limits: (f64, f64),
    /// The constants of the analytic solver.
    pub geometry: PsmGeometry,
    lower: [f64; 6],
    upper: [f64; 6],
}

fn rx(a: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a),
    )
}
fn rz(a: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a),
    )
}

/// Wraps an angle into (-pi, pi].
fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI { w + 2.0 * PI } else { w }
}

impl Psm {
    /// The arm `name` (`PSM1`) of a robot: joints `{name}_outer_*` from link
    /// `{name}_base` to `{name}_tool_tip_link`, and `{name}_jaw`.
    pub fn from_robot(robot: &Robot, name: &str) -> Result<Self, KinError> {
        let base = format!("{name}_base");
        let tip = format!("{name}_tool_tip_link");
        let chain = SerialChain::new(robot, &base, &tip)?;
        let not_psm = |detail: String| KinError::NotAPsm {
            base: base.clone(),
            tip: tip.clone(),
            detail,
        };
        let want: Vec<String> = ARM_JOINTS.iter().map(|j| format!("{name}_{j}")).collect();
        if chain.joint_names() != want {
            return Err(not_psm(format!(
                "joints are {:?}, expected {want:?}",
                chain.joint_names()
            )));
        }
        let jaw = robot.joint(&format!("{name}_jaw"))?;
        let mut lower = [0.0; 6];
        let mut upper = [0.0; 6];
        for (i, j) in chain.joints.iter().enumerate() {
            lower[i] = j.lower;
            upper[i] = j.upper;
        }
        let frames = chain.frames_unchecked(&[0.0; 6]);
        let z3 = frames[2].rotation * chain.joints[2].axis.into_inner();
        let p5 = frames[4].translation.vector;
        let p6 = frames[5].translation.vector;
        let geometry = PsmGeometry {
            shaft_offset_m: p5.dot(&z3),
            wrist_a_m: (p6 - p5).norm(),
            tip_in_wrist_yaw: frames[5].inverse() * frames[6],
        };
        let psm = Self {
            name: name.to_owned(),
            chain,
            jaw_limits: (jaw.lower, jaw.upper),
            geometry,
            lower,
            upper,
        };
        // The analytic solver assumes the dVRK's DH structure: check the URDF has it.
        let mut s = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..32 {
            let q: [f64; 6] = std::array::from_fn(|i| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                let u = (s >> 11) as f64 / (1u64 << 53) as f64;
                psm.lower[i] + u * (psm.upper[i] - psm.lower[i])
            });
            let a = psm.chain.fk_unchecked(&q);
            let b = psm.dh_fk(&q);
            let err = (a.translation.vector - b.translation.vector).norm()
                + a.rotation.angle_to(&b.rotation);
            if err.is_nan() || err >= 1e-9 {
                return Err(not_psm(format!(
                    "the dVRK DH model differs from the URDF by {err:e} at {q:?}"
                )));
            }
        }
        Ok(psm)
    }

    /// Joint limits of the six arm joints.
    pub fn limits(&self) -> ([f64; 6], [f64; 6]) {
        (self.lower, self.upper)
    }

    /// `tip_in_base` (the base is the RCM) for six arm joints.
    pub fn fk(&self, q: &[f64; 6]) -> Isometry3<f64> {
        self.chain.fk_unchecked(q)
    }

    /// The frames 1..6 of the DH model up to `upto` (exclusive of the tip offset).
    fn dh_frame(&self, q: &[f64; 6], upto: usize) -> Isometry3<f64> {
        let g = &self.geometry;
        let rows: [(f64, f64, f64, f64); 6] = [
            (FRAC_PI_2, 0.0, q[0] + FRAC_PI_2, 0.0),
            (-FRAC_PI_2, 0.0, q[1] - FRAC_PI_2, 0.0),
            (FRAC_PI_2, 0.0, 0.0, q[2] + g.shaft_offset_m),
            (0.0, 0.0, q[3], 0.0),
            (-FRAC_PI_2, 0.0, q[4] - FRAC_PI_2, 0.0),
            (-FRAC_PI_2, g.wrist_a_m, q[5] - FRAC_PI_2, 0.0),
        ];
        let mut t = Isometry3::identity();
        for &(alpha, a, theta, d) in &rows[..upto] {
            t = t
                * rx(alpha)
                * Isometry3::translation(a, 0.0, 0.0)
                * rz(theta)
                * Isometry3::translation(0.0, 0.0, d);
        }
        t
    }

    fn dh_fk(&self, q: &[f64; 6]) -> Isometry3<f64> {
        self.dh_frame(q, 6) * self.geometry.tip_in_wrist_yaw
    }

    /// Checks a pose target: finite, unit quaternion (x, y, z, w). Returns the pose.
    pub fn target(
        position_m: [f64; 3],
        quat_xyzw: [f64; 4],
        cfg: &IkConfig,
    ) -> Result<Isometry3<f64>, KinError> {
        if position_m.iter().any(|v| !v.is_finite()) {
            return Err(KinError::NotFinite {
                what: "target position",
                value: position_m.to_vec(),
            });
        }
        if quat_xyzw.iter().any(|v| !v.is_finite()) {
            return Err(KinError::NotFinite {
                what: "target quaternion",
                value: quat_xyzw.to_vec(),
            });
        }
        let [x, y, z, w] = quat_xyzw;
        let q = nalgebra::Quaternion::new(w, x, y, z);
        let norm = q.norm();
        if (norm - 1.0).abs() > cfg.quaternion_norm_tolerance {
            return Err(KinError::NotUnitQuaternion {
                value: quat_xyzw,
                norm,
                tolerance: cfg.quaternion_norm_tolerance,
            });
        }
        Ok(Isometry3::from_parts(
            Translation3::new(position_m[0], position_m[1], position_m[2]),
            UnitQuaternion::from_quaternion(q),
        ))
    }

    /// Inverse kinematics: joints that put the tool tip at `tip_in_base` and the jaw at `jaw`,
    /// warm-started from `seed` (the previous solution) when given.
    pub fn ik(
        &self,
        tip_in_base: &Isometry3<f64>,
        jaw: f64,
        seed: Option<&[f64; 6]>,
        cfg: &IkConfig,
    ) -> Result<IkSolution, KinError> {
        let t = tip_in_base;
        let tv = t.translation.vector;
        if tv
            .iter()
            .chain(t.rotation.coords.iter())
            .any(|v| !v.is_finite())
        {
            return Err(KinError::NotFinite {
                what: "target pose",
                value: tv.iter().chain(t.rotation.coords.iter()).copied().collect(),
            });
        }
        if !jaw.is_finite() {
            return Err(KinError::NotFinite {
                what: "jaw angle",
                value: vec![jaw],
            });
        }
        if let Some(s) = seed {
            self.chain.check(s)?;
        }
        let home = [0.0, 0.0, 0.12, 0.0, 0.0, 0.0];
        let reference = seed.copied().unwrap_or(home);
        let jaw_c = jaw.clamp(self.jaw_limits.0, self.jaw_limits.1);
        let jaw_clamped = jaw_c != jaw;

        let mut best: Option<(f64, [f64; 6])> = None; // (distance to reference, q)
        let mut least_bad: Option<(f64, [f64; 6])> = None; // (limit violation, q)
        for q in self.analytic_branches(t, &reference) {
            let violation: f64 = (0..6)
                .map(|i| (self.lower[i] - q[i]).max(0.0) + (q[i] - self.upper[i]).max(0.0))
                .sum();
            if violation <= 1e-10 {
                let q: [f64; 6] = std::array::from_fn(|i| q[i].clamp(self.lower[i], self.upper[i]));
                let d = distance(&q, &reference);
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, q));
                }
            } else if least_bad.is_none_or(|(bv, _)| violation < bv) {
                least_bad = Some((violation, q));
            }
        }
        if let Some((_, q)) = best {
            let (pe, oe) = pose_error(&self.fk(&q), t);
            if pe <= cfg.position_tolerance_m && oe <= cfg.orientation_tolerance_rad {
                return Ok(IkSolution {
                    joints: q,
                    jaw: jaw_c,
                    reached: !jaw_clamped,
                    position_error_m: pe,
                    orientation_error_rad: oe,
                    jaw_clamped,
                    method: IkMethod::Analytic,
                });
            }
        }
        // Out of reach (or a degenerate pose): the closest pose within the limits.
        let start = best
            .map(|b| b.1)
            .or(least_bad.map(|b| b.1))
            .unwrap_or(reference);
        let start: [f64; 6] = std::array::from_fn(|i| {
            if start[i].is_finite() {
                start[i].clamp(self.lower[i], self.upper[i])
            } else {
                reference[i]
            }
        });
        let q = self.dls(t, start, cfg);
        let (pe, oe) = pose_error(&self.fk(&q), t);
        let pose_ok = pe <= cfg.position_tolerance_m && oe <= cfg.orientation_tolerance_rad;
        Ok(IkSolution {
            joints: q,
            jaw: jaw_c,
            reached: pose_ok && !jaw_clamped,
            position_error_m: pe,
            orientation_error_rad: oe,
            jaw_clamped,
            method: IkMethod::DampedLeastSquares,
        })
    }

    /// The closed-form solutions (up to four), angles wrapped, roll nearest the reference.
    fn analytic_branches(&self, t: &Isometry3<f64>, reference: &[f64; 6]) -> Vec<[f64; 6]> {
        let g = &self.geometry;
        let w6 = t * g.tip_in_wrist_yaw.inverse(); // wrist-yaw frame in base
        let r6: Matrix3<f64> = w6.rotation.to_rotation_matrix().into_inner();
        let p6 = w6.translation.vector;
        let o6 = -(r6.transpose() * p6); // the RCM in frame 6
        let mut out = Vec::with_capacity(4);
        let th0 = (-o6.y).atan2(o6.x);
        for th6 in [th0, th0 + PI] {
            let x5_in6 = Vector3::new(th6.cos(), -th6.sin(), 0.0);
            let p5 = p6 - r6 * x5_in6 * g.wrist_a_m;
            let len = p5.norm();
            if len < 1e-12 {
                continue;
            }
            for sign in [1.0, -1.0] {
                let z3 = p5 * (sign / len);
                let q3 = sign * len - g.shaft_offset_m;
                let q2 = -(z3.y.clamp(-1.0, 1.0)).asin();
                let q1 = z3.x.atan2(-z3.z);
                let r3: Matrix3<f64> = self
                    .dh_frame(&[q1, q2, q3, 0.0, 0.0, 0.0], 3)
                    .rotation
                    .to_rotation_matrix()
                    .into_inner();
                let r56: Matrix3<f64> = (rx(-FRAC_PI_2) * rz(th6))
                    .rotation
                    .to_rotation_matrix()
                    .into_inner();
                let m = r3.transpose() * r6 * r56.transpose();
                let theta5 = (-m[(2, 0)]).atan2(-m[(2, 1)]);
                let roll = (-m[(0, 2)]).atan2(m[(1, 2)]);
                // roll spans more than a turn: take the copy nearest the reference
                let q4 = [roll - 2.0 * PI, roll, roll + 2.0 * PI]
                    .into_iter()
                    .filter(|r| *r >= self.lower[3] - 1e-12 && *r <= self.upper[3] + 1e-12)
                    .min_by(|a, b| {
                        (a - reference[3])
                            .abs()
                            .total_cmp(&(b - reference[3]).abs())
                    })
                    .unwrap_or(roll);
                out.push([
                    wrap(q1),
                    q2,
                    q3,
                    q4,
                    wrap(theta5 + FRAC_PI_2),
                    wrap(th6 + FRAC_PI_2),
                ]);
            }
        }
        out
    }

    /// Damped least squares with joint limits (projected steps), minimising the
    /// weighted pose error; returns the best joints seen.
    fn dls(&self, target: &Isometry3<f64>, start: [f64; 6], cfg: &IkConfig) -> [f64; 6] {
        let w = 1.0 / cfg.metres_per_radian;
        let mut q = start;
        let err = |q: &[f64; 6]| {
            let cur = self.fk(q);
            let dp = (target.translation.vector - cur.translation.vector) * w;
            let dr = (target.rotation * cur.rotation.inverse()).scaled_axis();
            Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
        };
        let mut e = err(&q);
        let mut best = (e.norm(), q);
        let mut lambda = cfg.damping;
        for _ in 0..cfg.max_iterations {
            let mut jac = self.chain.jacobian_unchecked(&q);
            for c in 0..6 {
                for r in 0..3 {
                    jac[(r, c)] *= w;
                }
            }
            let jj: Matrix6<f64> = &jac * jac.transpose() + Matrix6::identity() * (lambda * lambda);
            let Some(inv) = jj.try_inverse() else { break };
            let dq = jac.transpose() * (inv * e);
            let cand: [f64; 6] =
                std::array::from_fn(|i| (q[i] + dq[i]).clamp(self.lower[i], self.upper[i]));
            let ce = err(&cand);
            let (old, new) = (e.norm(), ce.norm());
            if new < old {
                q = cand;
                e = ce;
                lambda = (lambda * 0.5).max(1e-6);
                best = (new, q);
                // converged onto the target, or stalled against the limits
                let pos = (e.x * e.x + e.y * e.y + e.z * e.z).sqrt() / w;
                let rot = (e[3] * e[3] + e[4] * e[4] + e[5] * e[5]).sqrt();
                let on_target = pos <= cfg.position_tolerance_m * 0.01
                    && rot <= cfg.orientation_tolerance_rad * 0.01;
                if on_target || old - new < 1e-9 * old {
                    break;
                }
            } else {
                lambda *= 4.0;
                if lambda > 1e3 {
                    break;
                }
            }
        }
        best.1
    }
}

/// Weighted distance between joint vectors (insertion in cm-like units).
fn distance(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    (0..6)
        .map(|i| {
            let d = if i == 2 {
                (a[i] - b[i]) * 10.0
            } else {
                a[i] - b[i]
            };
            d * d
        })
        .sum()
}

/// (position error m, orientation error rad) between two poses.
pub fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        a.rotation.angle_to(&b.rotation),
    )
}

/// A rotation matrix (row-major, possibly slightly non-orthonormal) to the nearest unit quaternion.
pub fn quaternion_from_matrix(m: &[f64; 9]) -> UnitQuaternion<f64> {
    let mat = Matrix3::from_row_slice(m);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&mat))
}
