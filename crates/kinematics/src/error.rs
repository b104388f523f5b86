//! The one error type of this crate.

/// What can go wrong loading a robot model or solving its kinematics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KinError {
    /// The URDF is not well-formed XML or not a URDF urdf-rs accepts.
    #[error("{source_name}: {detail}")]
    Parse {
        /// File name or `<string>`.
        source_name: String,
        /// The parser's message, with the line where known.
        detail: String,
    },
    /// An element of the URDF is invalid (unknown joint type, NaN value, missing attribute).
    #[error("{source_name}:{line}: {element} {name:?}: {detail}")]
    Element {
        /// File name or `<string>`.
        source_name: String,
        /// 1-based line of the element.
        line: u32,
        /// `joint` or `link`.
        element: &'static str,
        /// The element's name attribute.
        name: String,
        /// What is wrong.
        detail: String,
    },
    /// A joint names a link that does not exist.
    #[error("joint {joint:?}: {role} link {link:?} does not exist")]
    MissingLink {
        /// The joint.
        joint: String,
        /// `parent` or `child`.
        role: &'static str,
        /// The missing link.
        link: String,
    },
    /// A link is the child of more than one joint, or the joints form a cycle.
    #[error("link {link:?} {detail}")]
    NotATree {
        /// A link on the cycle or with two parents.
        link: String,
        /// Which.
        detail: String,
    },
    /// No chain joins the two links.
    #[error("no kinematic chain from {base:?} to {tip:?}")]
    NoChain {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
    },
    /// A joint or link name is unknown.
    #[error("unknown {what} {name:?}")]
    Unknown {
        /// `joint`, `link` or `arm`.
        what: &'static str,
        /// The name asked for.
        name: String,
    },
    /// One query of a batch (`m2v kin`'s JSON array) failed.
    #[error("input {index}: {source}")]
    Query {
        /// Its 0-based index.
        index: usize,
        /// Why.
        source: Box<KinError>,
    },
    /// A vector has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    SizeMismatch {
        /// What was given.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// An input value is not finite.
    #[error("{what} is not finite: {value:?}")]
    NotFinite {
        /// What was given.
        what: &'static str,
        /// The offending values.
        value: Vec<f64>,
    },
    /// A quaternion given as a pose target is not of unit norm.
    #[error("quaternion {value:?} has norm {norm}, not 1 (tolerance {tolerance})")]
    NotUnitQuaternion {
        /// x, y, z, w.
        value: [f64; 4],
        /// Its norm.
        norm: f64,
        /// Allowed deviation from 1.
        tolerance: f64,
    },
    /// A joint value lies outside the joint's limits.
    #[error("joint {joint_name:?} at {position} is outside [{min_limit}, {max_limit}]")]
    OutOfLimit {
        /// The joint.
        joint_name: String,
        /// Its value.
        position: f64,
        /// Lower limit.
        min_limit: f64,
        /// Upper limit.
        max_limit: f64,
    },
    /// The chain is not a dVRK-style PSM, so the analytic solver does not apply.
    #[error("chain {base:?} -> {tip:?} is not a PSM: {detail}")]
    NotAPsm {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
        /// Why.
        detail: String,
    },
}
