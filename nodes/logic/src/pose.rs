//! The pose node's logic, transport-free (paper Sec. III-C/D): an embedding decoded by the
//! pose network to both PSMs' tool-tip poses (in the endoscope frame `ECM_tip`), then
//! through the warm-started IK of `m2v-kinematics` to joint commands within the limits,
//! as the dVRK's CRTK topics and `/joint_states` carry them.

use crate::CoreError;
use m2v_kinematics::ARM_JOINTS;
use m2v_model::checkpoint::PoseModels;
use m2v_model::imitation::{ARMS, PoseCommander};
use motion2vec_msgs::builtin_interfaces::Time;
use motion2vec_msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion};
use motion2vec_msgs::motion2vec::Embedding;
use motion2vec_msgs::sensor_msgs::JointState;
use motion2vec_msgs::std_msgs::Header;
use motion2vec_msgs::topics;
use std::path::Path;

/// The messages of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseOutputs {
    /// `/PSM{1,2}/servo_cp`.
    pub servo_cp: [PoseStamped; 2],
    /// `/PSM{1,2}/servo_jp` (six arm joints, names without the arm prefix).
    pub servo_jp: [JointState; 2],
    /// `/PSM{1,2}/jaw/servo_jp`.
    pub jaw_servo_jp: [JointState; 2],
    /// `/joint_states` (every active joint of the URDF, arm-prefixed).
    pub joint_states: JointState,
    /// Whether each arm's IK reached the pose (else the closest reachable one).
    pub reached: [bool; 2],
}

/// The pose networks and the IK of a model directory.
#[derive(Debug)]
pub struct PoseCore {
    models: PoseModels,
    key: String,
    input_dim: i64,
    commander: PoseCommander,
    frame_id: String,
    last_stamp_ns: Option<u64>,
}

impl PoseCore {
    /// Loads the pose part of `dir` and picks the network of `surgeon` ("" = the
    /// all-surgeon one). A model without a pose part, or without that surgeon's
    /// network, is refused.
    pub fn load(dir: &Path, surgeon: &str, frame_id: &str) -> Result<Self, CoreError> {
        let model_err = |detail: String| CoreError::Model {
            dir: dir.display().to_string(),
            detail,
        };
        let (model, models) = m2v_model::checkpoint::load_pose(dir, m2v_model::device())
            .map_err(|e| model_err(e.to_string()))?;
        let key = if surgeon.is_empty() { "all" } else { surgeon };
        let Some(net) = models.nets.get(key) else {
            return Err(model_err(format!(
                "no pose network {key:?} (the model has: {})",
                models.nets.keys().cloned().collect::<Vec<_>>().join(", ")
            )));
        };
        if net.input_dim != model.embed.net.embedding_dim {
            return Err(model_err(format!(
                "the pose network takes {}-D input but the embedding is {}-D",
                net.input_dim, model.embed.net.embedding_dim
            )));
        }
        Ok(Self {
            input_dim: net.input_dim,
            key: key.to_owned(),
            models,
            commander: PoseCommander::new(frame_id)?,
            frame_id: frame_id.to_owned(),
            last_stamp_ns: None,
        })
    }

    /// Decodes one embedding and solves the IK.
    pub fn push(&mut self, e: &Embedding) -> Result<PoseOutputs, CoreError> {
        let d = self.input_dim as usize;
        if e.vector.len() != d || e.vector.iter().any(|x| !x.is_finite()) {
            return Err(CoreError::Input {
                what: "embedding".into(),
                detail: format!(
                    "vector of {} values (want {d} finite values)",
                    e.vector.len()
                ),
            });
        }
        let stamp_ns = e.header.stamp.to_nanos();
        if self.last_stamp_ns.is_some_and(|l| stamp_ns <= l) {
            // a new stream: warm starts from the old one would only mislead the IK
            self.commander.reset();
        }
        self.last_stamp_ns = Some(stamp_ns);
        let x = tch::Tensor::f_from_slice(&e.vector)
            .and_then(|t| t.f_view([1, d as i64]))
            .map_err(m2v_model::ModelError::from)?;
        let net = self
            .models
            .nets
            .get(&self.key)
            .ok_or_else(|| CoreError::Input {
                what: "pose".into(),
                detail: format!("no network {}", self.key),
            })?;
        let poses = m2v_model::pose::decode(net, &self.models.scale, &x)?;
        let pose = poses.first().ok_or_else(|| CoreError::Input {
            what: "pose".into(),
            detail: "the network gave no pose".into(),
        })?;
        let ik = self.commander.command(pose)?;
        let header = |frame_id: &str| Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: frame_id.to_owned(),
        };
        let cp = |a: usize| {
            let p = &pose[a];
            let q = m2v_model::pose::canonical_quaternion([p[3], p[4], p[5], p[6]]);
            PoseStamped {
                header: header(&self.frame_id),
                pose: Pose {
                    position: Point {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                    },
                    orientation: Quaternion {
                        x: q[0],
                        y: q[1],
                        z: q[2],
                        w: q[3],
                    },
                },
            }
        };
        let jp = |a: usize| JointState {
            header: header(""),
            name: ARM_JOINTS.iter().map(|j| (*j).to_owned()).collect(),
            position: ik[a].joints.to_vec(),
            ..JointState::default()
        };
        let jaw = |a: usize| JointState {
            header: header(""),
            name: vec!["jaw".into()],
            position: vec![ik[a].jaw],
            ..JointState::default()
        };
        let mut all = JointState {
            header: header(""),
            ..JointState::default()
        };
        for (a, arm) in ARMS.iter().enumerate() {
            for (j, q) in ARM_JOINTS.iter().zip(ik[a].joints) {
                all.name.push(format!("{arm}_{j}"));
                all.position.push(q);
            }
            all.name.push(format!("{arm}_jaw"));
            all.position.push(ik[a].jaw);
        }
        Ok(PoseOutputs {
            servo_cp: [cp(0), cp(1)],
            servo_jp: [jp(0), jp(1)],
            jaw_servo_jp: [jaw(0), jaw(1)],
            joint_states: all,
            reached: [ik[0].reached, ik[1].reached],
        })
    }
}

/// The topics the pose node publishes.
pub fn out_topics() -> Vec<String> {
    let mut t = Vec::new();
    for arm in ARMS {
        t.push(topics::psm(arm, "servo_cp"));
        t.push(topics::psm(arm, "servo_jp"));
        t.push(topics::psm(arm, "jaw/servo_jp"));
    }
    t.push(topics::JOINT_STATES.to_owned());
    t
}
