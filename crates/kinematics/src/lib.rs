//! The dual-arm da Vinci model of the Motion2Vec suite and its kinematics.
//!
//! The robot is our own URDF (`urdf/davinci.urdf`, built from the dVRK's
//! published modified-DH parameters; see `urdf/README.md`), loaded with
//! `urdf-rs` and checked (every joint names existing links, one tree, known
//! joint types, finite numbers). Kinematics run on `nalgebra`: forward
//! kinematics and the geometric Jacobian of any serial chain, and for each PSM
//! an analytic inverse kinematics around the remote centre of motion with
//! damped least squares for targets out of reach. The pose node uses it to turn
//! predicted end-effector poses (paper Sec. III-C, pose imitation) into joint
//! commands.
//!
//! ```
//! use m2v_kinematics::{DaVinci, IkConfig};
//!
//! let dv = DaVinci::default_model()?;
//! let q = [0.2, -0.1, 0.12, 0.5, 0.3, -0.2];
//! let tip_in_base = dv.psm1.fk(&q);
//! let sol = dv.psm1.ik(&tip_in_base, 0.4, Some(&q), &IkConfig::default())?;
//! assert!(sol.reached && sol.position_error_m < 1e-9);
//! assert!(sol.joints.iter().zip(q).all(|(a, b)| (a - b).abs() < 1e-9));
//! # Ok::<(), m2v_kinematics::KinError>(())
//! ```

mod chain;
mod error;
mod model;
mod psm;
pub mod query;

pub use chain::SerialChain;
pub use error::KinError;
pub use model::{JointKind, JointModel, Robot};
pub use psm::{
    ARM_JOINTS, IkConfig, IkMethod, IkSolution, Psm, PsmGeometry, pose_error,
    quaternion_from_matrix,
};

pub use nalgebra::{Isometry3, UnitQuaternion};

/// The text of `urdf/davinci.urdf`, built in.
pub const DAVINCI_URDF: &str = include_str!("../../../urdf/davinci.urdf");

/// The two PSMs and the camera of our da Vinci model.
#[derive(Debug, Clone)]
pub struct DaVinci {
    /// The whole model.
    pub robot: Robot,
    /// The left arm (JIGSAWS PSM-L, kinematics columns 39-57).
    pub psm1: Psm,
    /// The right arm (JIGSAWS PSM-R, columns 58-76).
    pub psm2: Psm,
}

impl DaVinci {
    /// The built-in model.
    pub fn default_model() -> Result<Self, KinError> {
        Self::from_urdf_str(DAVINCI_URDF, "urdf/davinci.urdf")
    }

    /// A model from URDF text (`source_name` is used in errors).
    pub fn from_urdf_str(xml: &str, source_name: &str) -> Result<Self, KinError> {
        Self::from_robot(Robot::from_urdf_str(xml, source_name)?)
    }

    /// A model from a URDF file.
    pub fn from_urdf_file(path: &std::path::Path) -> Result<Self, KinError> {
        Self::from_robot(Robot::from_urdf_file(path)?)
    }

    fn from_robot(robot: Robot) -> Result<Self, KinError> {
        let psm1 = Psm::from_robot(&robot, "PSM1")?;
        let psm2 = Psm::from_robot(&robot, "PSM2")?;
        Ok(Self { robot, psm1, psm2 })
    }

    /// The arm named `PSM1` or `PSM2`.
    pub fn arm(&self, name: &str) -> Result<&Psm, KinError> {
        match name {
            "PSM1" => Ok(&self.psm1),
            "PSM2" => Ok(&self.psm2),
            _ => Err(KinError::Unknown {
                what: "arm (the arms are PSM1 and PSM2)",
                name: name.to_owned(),
            }),
        }
    }

    /// `base_from_frame` for an arm's base and a fixed frame such as `world`,
    /// `ECM_tip` (the endoscope) or `camera_left_optical`.
    pub fn base_from(&self, arm: &str, frame: &str) -> Result<Isometry3<f64>, KinError> {
        self.robot.fixed_transform(&format!("{arm}_base"), frame)
    }
}
