//! The nodes' declared parameters (ROS 2 parameters with ranges; `<node> --help` lists
//! them): the one place the node logic meets the ROS layer's parameter types.

use m2v_ros::params::{ParamSpec, Range};
use m2v_ros::qos::TopicQos;
use m2v_ros::setup::{Direction, model_spec, qos_specs};
use motion2vec_msgs::topics;

/// The four topics the embedder may subscribe to, each with its own QoS parameters: left
/// and right, raw and image_transport's `compressed`.
pub fn image_topics() -> [String; 4] {
    let [l, r] = [topics::LEFT_IMAGE, topics::RIGHT_IMAGE];
    [
        l.to_owned(),
        topics::compressed(l),
        r.to_owned(),
        topics::compressed(r),
    ]
}

m2v_ros::node_params! {
    /// The embedder's parameters (besides `model` and the topics' QoS overrides).
    pub struct EmbedderParams {
        /// pair left and right stamps within this many seconds (0 = exactly equal)
        slop_s: f64 = 0.0, Range::Double { min: 0.0, max: 1.0 }, dynamic;
        /// embed one pair per 1/rate_hz of stamp time (0 = the model's rate)
        rate_hz: f64 = 0.0, Range::Double { min: 0.0, max: 1000.0 };
        /// mean of the two unit vectors renormalised, or one camera
        fusion: String = "mean".into(), Range::Choice(vec!["mean", "left", "right"]), dynamic;
        /// embed the waiting pairs together, or only the newest (dropping the rest)
        when_behind: String = "batch".into(), Range::Choice(vec!["batch", "newest"]);
        /// pairs per forward pass when behind
        max_batch: i64 = 16, Range::Integer { min: 1, max: 256 };
        /// pairs waiting at most; beyond, the oldest is dropped (counted)
        max_queue: i64 = 64, Range::Integer { min: 1, max: 4096 };
        /// images wider or taller than this are dropped as absurd
        max_image_side: i64 = i64::from(m2v_node_logic::embedder::MAX_IMAGE_SIDE),
            Range::Integer { min: 1, max: 65535 };
        /// report a missing camera after this long with images on one side only
        missing_camera_s: f64 = 3.0, Range::Double { min: 0.1, max: 3600.0 };
        /// raw: sensor_msgs/Image on the image topics; compressed: image_transport's
        /// sensor_msgs/CompressedImage (jpeg, png) on <topic>/compressed
        image_transport: String = "raw".into(), Range::Choice(vec!["raw", "compressed"]);
        /// at shutdown, write every stage's counts (received, paired, skipped, dropped,
        /// embedded) as JSON here ('' = none)
        counts_file: String = String::new(), Range::Any;
        /// libtorch intra-op threads (0 = libtorch's default)
        torch_threads: i64 = 0, Range::Integer { min: 0, max: 256 };
    }
}

m2v_ros::node_params! {
    /// The segmenter's parameters (besides `model` and the topics' QoS overrides).
    pub struct SegmenterParams {
        /// future frames each label waits for (0 = causal); a change flushes the stream
        look_ahead: i64 = 0,
            Range::Integer { min: 0, max: m2v_model::policy::MAX_LOOK_AHEAD as i64 }, dynamic;
        /// a larger step between stamps (or one going backwards) ends the stream and
        /// starts over
        max_gap_s: f64 = 2.0, Range::Double { min: 0.001, max: 86_400.0 };
        /// with no embedding for this long (wall time), label the frames still waiting
        flush_after_s: f64 = 1.0, Range::Double { min: 0.01, max: 3600.0 };
        /// drop embeddings of another embedding model (model_id)
        check_model_id: bool = true, Range::Any;
    }
}

m2v_ros::node_params! {
    /// The pose node's parameters (besides `model` and the topics' QoS overrides).
    pub struct PoseParams {
        /// the per-surgeon pose network of this surgeon ("" = the all-surgeon one)
        surgeon: String = String::new(), Range::Any;
        /// URDF frame the decoded poses are in (the kinematics files' frame)
        frame_id: String = topics::ECM_FRAME.into(), Range::Any;
    }
}

/// The node's parameters (declared, with ranges; `--help` lists them).
pub fn embedder() -> Vec<ParamSpec> {
    let mut s = vec![model_spec()];
    s.extend(EmbedderParams::declared());
    // images: BEST_EFFORT by default, so a sensor-data camera is heard as well as a
    // RELIABLE one (`m2v suite` asks RELIABLE for its replay)
    for t in image_topics() {
        s.extend(qos_specs(
            &t,
            Direction::Subscription,
            TopicQos::sensor_data(),
        ));
    }
    s.extend(qos_specs(
        topics::EMBEDDING,
        Direction::Publisher,
        TopicQos::default(),
    ));
    s
}

/// The node's parameters (declared, with ranges; `--help` lists them).
pub fn segmenter() -> Vec<ParamSpec> {
    let mut s = vec![model_spec()];
    s.extend(SegmenterParams::declared());
    s.extend(qos_specs(
        topics::EMBEDDING,
        Direction::Subscription,
        TopicQos::default(),
    ));
    s.extend(qos_specs(
        topics::SEGMENT,
        Direction::Publisher,
        TopicQos::default(),
    ));
    s.extend(qos_specs(
        topics::SEGMENT_NAME,
        Direction::Publisher,
        TopicQos::default(),
    ));
    s
}

/// The node's parameters (declared, with ranges; `--help` lists them).
pub fn pose() -> Vec<ParamSpec> {
    let mut s = vec![model_spec()];
    s.extend(PoseParams::declared());
    s.extend(qos_specs(
        topics::EMBEDDING,
        Direction::Subscription,
        TopicQos::default(),
    ));
    for t in m2v_node_logic::pose::out_topics() {
        s.extend(qos_specs(&t, Direction::Publisher, TopicQos::default()));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use m2v_ros::params::{ParamValue, Params};

    #[test]
    fn typed_parameters_read_their_declared_defaults_and_values() {
        let p = Params::defaults(embedder());
        let e = EmbedderParams::read(&p);
        assert_eq!((e.max_batch, e.fusion.as_str()), (16, "mean"));
        assert_eq!(
            e.max_image_side,
            i64::from(m2v_node_logic::embedder::MAX_IMAGE_SIDE)
        );
        let mut p = Params::defaults(segmenter());
        p.set("look_ahead", &ParamValue::Integer(5))
            .unwrap_or_default();
        let s = SegmenterParams::read(&p);
        assert_eq!((s.look_ahead, s.check_model_id), (5, true));
        // each typed name is declared, with the QoS overrides and `model` beside them
        for (names, specs) in [
            (EmbedderParams::NAMES, embedder()),
            (SegmenterParams::NAMES, segmenter()),
            (PoseParams::NAMES, pose()),
        ] {
            for n in names {
                assert!(specs.iter().any(|s| s.name == *n), "{n}");
            }
            assert_eq!(specs[0].name, "model");
        }
        // only the parameters `ros2 param set` may change are dynamic
        let dynamic: Vec<String> = embedder()
            .into_iter()
            .chain(segmenter())
            .chain(pose())
            .filter(|s| s.dynamic)
            .map(|s| s.name)
            .collect();
        assert_eq!(dynamic, ["slop_s", "fusion", "look_ahead"]);
    }
}
