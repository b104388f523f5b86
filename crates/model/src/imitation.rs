//! Decoded poses to da Vinci joint commands (paper Sec. III-D, "imitation on the da
//! Vinci arms"): each arm's pose, in the frame of the kinematics files (the endoscope
//! tip, `ECM_tip`, for JIGSAWS and our generator), goes through `m2v-kinematics`' IK,
//! warm-started from the arm's previous solution, to joints within their limits (an
//! unreachable pose gets the closest reachable one, flagged).

use crate::error::Result;
use m2v_kinematics::{DaVinci, IkConfig, IkSolution};
use nalgebra::Isometry3;

/// Turns decoded poses into joint commands for both PSMs, one frame after another.
#[derive(Debug, Clone)]
pub struct PoseCommander {
    robot: DaVinci,
    base_from_frame: [Isometry3<f64>; 2],
    warm: [Option<[f64; 6]>; 2],
    cfg: IkConfig,
}

/// The arms in output order.
pub const ARMS: [&str; 2] = ["PSM1", "PSM2"];

impl PoseCommander {
    /// A commander for poses given in `frame` of our URDF (e.g. `ECM_tip`).
    pub fn new(frame: &str) -> Result<Self> {
        let robot = DaVinci::default_model()?;
        let base_from_frame = [
            robot.base_from(ARMS[0], frame)?,
            robot.base_from(ARMS[1], frame)?,
        ];
        Ok(Self {
            robot,
            base_from_frame,
            warm: [None, None],
            cfg: IkConfig::default(),
        })
    }

    /// Forgets the warm starts (a new stream).
    pub fn reset(&mut self) {
        self.warm = [None, None];
    }

    /// Joint commands for poses `[arm][x y z qx qy qz qw jaw]`.
    pub fn command(&mut self, pose: &[[f64; 8]; 2]) -> Result<[IkSolution; 2]> {
        let mut out = Vec::with_capacity(2);
        for (a, p) in pose.iter().enumerate() {
            let arm = self.robot.arm(ARMS[a])?;
            let q = crate::pose::canonical_quaternion([p[3], p[4], p[5], p[6]]);
            let tip_in_frame = m2v_kinematics::Psm::target([p[0], p[1], p[2]], q, &self.cfg)?;
            let tip_in_base = self.base_from_frame[a] * tip_in_frame;
            let s = arm.ik(&tip_in_base, p[7], self.warm[a].as_ref(), &self.cfg)?;
            self.warm[a] = Some(s.joints);
            out.push(s);
        }
        let [a, b]: [IkSolution; 2] = out
            .try_into()
            .map_err(|_| crate::ModelError::TrainingSet("two arms".into()))?;
        Ok([a, b])
    }

    /// The model (for joint names and forward kinematics).
    pub fn robot(&self) -> &DaVinci {
        &self.robot
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pose_from_forward_kinematics_is_reached_within_limits() {
        let mut c = PoseCommander::new("ECM_tip").unwrap();
        let q = [0.2, -0.1, 0.12, 0.5, 0.3, -0.2];
        let mut pose = [[0.0; 8]; 2];
        for a in 0..2 {
            let arm = c.robot().arm(ARMS[a]).unwrap();
            let tip = c.base_from_frame[a].inverse() * arm.fk(&q);
            let r = tip.rotation.coords;
            let t = tip.translation.vector;
            pose[a] = [t.x, t.y, t.z, r[0], r[1], r[2], r[3], 0.3];
        }
        let s = c.command(&pose).unwrap();
        for (a, sol) in s.iter().enumerate() {
            assert!(sol.reached && sol.position_error_m < 1e-6, "{a}: {sol:?}");
            let (lo, hi) = c.robot().arm(ARMS[a]).unwrap().limits();
            assert!(
                sol.joints
                    .iter()
                    .zip(lo.iter().zip(&hi))
                    .all(|(j, (l, h))| l <= j && j <= h)
            );
        }
        // a second frame warm-starts from the first
        assert!(c.command(&pose).unwrap()[0].reached);
    }
}
