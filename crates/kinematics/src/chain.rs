//! A serial chain between two links: forward kinematics and the geometric Jacobian.

use crate::{JointKind, JointModel, KinError, Robot};
use nalgebra::{DMatrix, Isometry3, Matrix6xX, Vector3};

/// The joints between a base link and a tip link, fixed ones folded into their neighbours.
#[derive(Debug, Clone)]
pub struct SerialChain {
    /// Base link.
    pub base: String,
    /// Tip link.
    pub tip: String,
    /// The moving joints, base first.
    pub joints: Vec<JointModel>,
    /// `joint_i_origin` premultiplied by the fixed joints before it.
    origins: Vec<Isometry3<f64>>,
    /// Fixed transform from the last moving joint's child to the tip.
    tip_offset: Isometry3<f64>,
}

impl SerialChain {
    /// The chain from `base` to `tip` of a robot. Mimic joints on the way are refused.
    pub fn new(robot: &Robot, base: &str, tip: &str) -> Result<Self, KinError> {
        let mut joints = Vec::new();
        let mut origins = Vec::new();
        let mut pending = Isometry3::identity();
        for j in robot.path(base, tip)? {
            if let Some((m, _, _)) = &j.mimic {
                return Err(KinError::NoChain {
                    base: base.to_owned(),
                    tip: format!("{tip} (joint {} mimics {m})", j.name),
                });
            }
            if j.is_active() {
                origins.push(pending * j.origin);
                pending = Isometry3::identity();
                joints.push(j.clone());
            } else {
                pending *= j.origin;
            }
        }
        Ok(Self {
            base: base.to_owned(),
            tip: tip.to_owned(),
            joints,
            origins,
            tip_offset: pending,
        })
    }

    /// Number of moving joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Joint names, base first.
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }

    /// Checks length, finiteness and limits of a joint vector.
    pub fn check(&self, q: &[f64]) -> Result<(), KinError> {
        if q.len() != self.dof() {
            return Err(KinError::SizeMismatch {
                what: "joint positions",
                expected: self.dof(),
                got: q.len(),
            });
        }
        if q.iter().any(|v| !v.is_finite()) {
            return Err(KinError::NotFinite {
                what: "joint positions",
                value: q.to_vec(),
            });
        }
        for (j, &v) in self.joints.iter().zip(q) {
            if v < j.lower - 1e-12 || v > j.upper + 1e-12 {
                return Err(KinError::OutOfLimit {
                    joint_name: j.name.clone(),
                    position: v,
                    min_limit: j.lower,
                    max_limit: j.upper,
                });
            }
        }
        Ok(())
    }

    /// `tip_in_base` for joint values `q` (checked: length, finite, within limits).
    pub fn tip_in_base(&self, q: &[f64]) -> Result<Isometry3<f64>, KinError> {
        self.check(q)?;
        Ok(self.fk_unchecked(q))
    }

    /// `tip_in_base` without checks; `q` must have `dof()` values.
    #[inline]
    pub fn fk_unchecked(&self, q: &[f64]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for ((j, o), &v) in self.joints.iter().zip(&self.origins).zip(q) {
            t = t * o * motion(j, v);
        }
        t * self.tip_offset
    }

    /// Every moving joint's frame in the base (after its motion), then the tip.
    pub fn frames_unchecked(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut t = Isometry3::identity();
        let mut out = Vec::with_capacity(self.dof() + 1);
        for ((j, o), &v) in self.joints.iter().zip(&self.origins).zip(q) {
            t = t * o * motion(j, v);
            out.push(t);
        }
        out.push(t * self.tip_offset);
        out
    }

    /// Geometric Jacobian of the tip in the base frame: rows vx vy vz wx wy wz.
    pub fn jacobian_unchecked(&self, q: &[f64]) -> Matrix6xX<f64> {
        let frames = self.frames_unchecked(q);
        let p_tip = frames[self.dof()].translation.vector;
        let mut jac = Matrix6xX::zeros(self.dof());
        for (i, j) in self.joints.iter().enumerate() {
            let f = &frames[i];
            let axis: Vector3<f64> = f.rotation * j.axis.into_inner();
            let (lin, ang) = match j.kind {
                JointKind::Prismatic => (axis, Vector3::zeros()),
                _ => (axis.cross(&(p_tip - f.translation.vector)), axis),
            };
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
        }
        jac
    }

    /// Checked Jacobian.
    pub fn jacobian(&self, q: &[f64]) -> Result<DMatrix<f64>, KinError> {
        self.check(q)?;
        let j = self.jacobian_unchecked(q);
        Ok(DMatrix::from_column_slice(6, self.dof(), j.as_slice()))
    }
}

#[inline]
fn motion(j: &JointModel, q: f64) -> Isometry3<f64> {
    // the joint model's transform with an identity origin
    match j.kind {
        JointKind::Fixed => Isometry3::identity(),
        JointKind::Prismatic => Isometry3::translation(j.axis.x * q, j.axis.y * q, j.axis.z * q),
        JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
            nalgebra::Translation3::identity(),
            nalgebra::UnitQuaternion::from_axis_angle(&j.axis, q),
        ),
    }
}
