//! FK and IK queries on the da Vinci model in any fixed frame of the URDF: the JSON
//! contract of `m2v kin fk` and `m2v kin ik` (one object, or an array: a trajectory, IK
//! warm-started from the previous solution).

use crate::{ARM_JOINTS, DaVinci, IkConfig, IkSolution, Isometry3, KinError, Psm};
use serde::{Deserialize, Serialize};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
/// One FK query: six joint values and the jaw (rad; missing = 0, closed).
pub struct FkRequest {
    /// `joints`.
    pub joints: Vec<f64>,
    #[serde(default)]
    /// `jaw`.
    pub jaw: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
/// One IK query: a tool-tip pose in the query's frame, the jaw, an optional seed.
pub struct IkRequest {
    /// `position_m`.
    pub position_m: [f64; 3],
    /// `orientation_xyzw`.
    pub orientation_xyzw: [f64; 4],
    #[serde(default)]
    /// `jaw`.
    pub jaw: f64,
    /// `seed`.
    pub seed: Option<[f64; 6]>,
}

#[derive(Debug, Serialize)]
/// An FK answer (also the shape of a pose in the query's frame).
pub struct FkReply<'a> {
    /// `arm`.
    pub arm: &'a str,
    /// `frame`.
    pub frame: &'a str,
    /// `joint_names`.
    pub joint_names: [&'static str; 6],
    /// `joints`.
    pub joints: Vec<f64>,
    /// `jaw`.
    pub jaw: f64,
    /// `position_m`.
    pub position_m: [f64; 3],
    /// `orientation_xyzw`.
    pub orientation_xyzw: [f64; 4],
}

#[derive(Debug, Serialize)]
/// An IK answer.
pub struct IkReply<'a> {
    /// `arm`.
    pub arm: &'a str,
    /// `frame`.
    pub frame: &'a str,
    /// `joint_names`.
    pub joint_names: [&'static str; 6],
    #[serde(flatten)]
    /// `solution`.
    pub solution: IkSolution,
}

fn xyzw(iso: &Isometry3<f64>) -> [f64; 4] {
    let q = iso.rotation.coords; // (i, j, k, w)
    [q[0], q[1], q[2], q[3]]
}

/// `frame_from_base` of `arm`: identity for `base`, else the fixed frame's inverse.
fn frame_from_base(dv: &DaVinci, arm: &str, frame: &str) -> Result<Isometry3<f64>, KinError> {
    if frame == "base" {
        Ok(Isometry3::identity())
    } else {
        Ok(dv.base_from(arm, frame)?.inverse())
    }
}

fn at(i: usize, e: KinError) -> KinError {
    KinError::Query {
        index: i,
        source: Box::new(e),
    }
}

/// Forward kinematics of each request, poses in `frame`.
pub fn fk<'a>(
    dv: &DaVinci,
    arm: &'a str,
    frame: &'a str,
    inputs: &[FkRequest],
) -> Result<Vec<FkReply<'a>>, KinError> {
    let psm: &Psm = dv.arm(arm)?;
    let frame_from_base = frame_from_base(dv, arm, frame)?;
    let mut out = Vec::with_capacity(inputs.len());
    for (i, inp) in inputs.iter().enumerate() {
        let tip = psm.chain.tip_in_base(&inp.joints).map_err(|e| at(i, e))?;
        let (lo, hi) = psm.jaw_limits;
        if !(lo..=hi).contains(&inp.jaw) {
            return Err(at(
                i,
                KinError::OutOfLimit {
                    joint_name: "jaw".into(),
                    position: inp.jaw,
                    min_limit: lo,
                    max_limit: hi,
                },
            ));
        }
        let pose = frame_from_base * tip;
        out.push(FkReply {
            arm,
            frame,
            joint_names: ARM_JOINTS,
            joints: inp.joints.clone(),
            jaw: inp.jaw,
            position_m: pose.translation.vector.into(),
            orientation_xyzw: xyzw(&pose),
        });
    }
    Ok(out)
}

/// Inverse kinematics of each request (a trajectory: each solve warm-started from the
/// previous solution unless the request has a seed); unreachable targets come back
/// clamped within the limits with `reached: false` (and a warning).
pub fn ik<'a>(
    dv: &DaVinci,
    arm: &'a str,
    frame: &'a str,
    inputs: &[IkRequest],
) -> Result<Vec<IkReply<'a>>, KinError> {
    let psm: &Psm = dv.arm(arm)?;
    let frame_from_base = frame_from_base(dv, arm, frame)?;
    let cfg = IkConfig::default();
    let mut out = Vec::with_capacity(inputs.len());
    let mut prev: Option<[f64; 6]> = None;
    for (i, inp) in inputs.iter().enumerate() {
        let target =
            Psm::target(inp.position_m, inp.orientation_xyzw, &cfg).map_err(|e| at(i, e))?;
        let tip_in_base = frame_from_base.inverse() * target;
        let seed = inp.seed.or(prev);
        let sol = psm
            .ik(&tip_in_base, inp.jaw, seed.as_ref(), &cfg)
            .map_err(|e| at(i, e))?;
        if !sol.reached {
            log::warn!(
                "input {i}: target not reached, clamped to the closest pose within limits \
                 ({:.2} mm, {:.2} deg off{})",
                sol.position_error_m * 1e3,
                sol.orientation_error_rad.to_degrees(),
                if sol.jaw_clamped { ", jaw clamped" } else { "" }
            );
        }
        prev = Some(sol.joints);
        out.push(IkReply {
            arm,
            frame,
            joint_names: ARM_JOINTS,
            solution: sol,
        });
    }
    Ok(out)
}
