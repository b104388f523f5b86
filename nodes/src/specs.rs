//! The nodes' declared parameters (ROS 2 parameters with ranges; `<node> --help` lists
//! them): the one place the node logic meets the ROS layer's parameter types.

use m2v_ros::params::{ParamSpec, ParamValue, Range};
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

/// The node's parameters (declared, with ranges; `--help` lists them).
pub fn embedder() -> Vec<ParamSpec> {
    let mut s = vec![
        model_spec(),
        ParamSpec::new(
            "slop_s",
            ParamValue::Double(0.0),
            Range::Double { min: 0.0, max: 1.0 },
            "pair left and right stamps within this many seconds (0 = exactly equal)",
        )
        .dynamic(),
        ParamSpec::new(
            "rate_hz",
            ParamValue::Double(0.0),
            Range::Double {
                min: 0.0,
                max: 1000.0,
            },
            "embed one pair per 1/rate_hz of stamp time (0 = the model's rate)",
        ),
        ParamSpec::new(
            "fusion",
            ParamValue::String("mean".into()),
            Range::Choice(vec!["mean", "left", "right"]),
            "mean of the two unit vectors renormalised, or one camera",
        )
        .dynamic(),
        ParamSpec::new(
            "when_behind",
            ParamValue::String("batch".into()),
            Range::Choice(vec!["batch", "newest"]),
            "embed the waiting pairs together, or only the newest (dropping the rest)",
        ),
        ParamSpec::new(
            "max_batch",
            ParamValue::Integer(16),
            Range::Integer { min: 1, max: 256 },
            "pairs per forward pass when behind",
        ),
        ParamSpec::new(
            "max_queue",
            ParamValue::Integer(64),
            Range::Integer { min: 1, max: 4096 },
            "pairs waiting at most; beyond, the oldest is dropped (counted)",
        ),
        ParamSpec::new(
            "max_image_side",
            ParamValue::Integer(i64::from(m2v_node_logic::embedder::MAX_IMAGE_SIDE)),
            Range::Integer { min: 1, max: 65535 },
            "images wider or taller than this are dropped as absurd",
        ),
        ParamSpec::new(
            "missing_camera_s",
            ParamValue::Double(3.0),
            Range::Double {
                min: 0.1,
                max: 3600.0,
            },
            "report a missing camera after this long with images on one side only",
        ),
        ParamSpec::new(
            "image_transport",
            ParamValue::String("raw".into()),
            Range::Choice(vec!["raw", "compressed"]),
            "raw: sensor_msgs/Image on the image topics; compressed: image_transport's sensor_msgs/CompressedImage (jpeg, png) on <topic>/compressed",
        ),
        ParamSpec::new(
            "counts_file",
            ParamValue::String(String::new()),
            Range::Any,
            "at shutdown, write every stage's counts (received, paired, skipped, dropped, embedded) as JSON here ('' = none)",
        ),
        ParamSpec::new(
            "torch_threads",
            ParamValue::Integer(0),
            Range::Integer { min: 0, max: 256 },
            "libtorch intra-op threads (0 = libtorch's default)",
        ),
    ];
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
    let mut s = vec![
        model_spec(),
        ParamSpec::new(
            "look_ahead",
            ParamValue::Integer(0),
            Range::Integer {
                min: 0,
                max: m2v_model::policy::MAX_LOOK_AHEAD as i64,
            },
            "future frames each label waits for (0 = causal); a change flushes the stream",
        )
        .dynamic(),
        ParamSpec::new(
            "max_gap_s",
            ParamValue::Double(2.0),
            Range::Double {
                min: 0.001,
                max: 86_400.0,
            },
            "a larger step between stamps (or one going backwards) ends the stream and starts over",
        ),
        ParamSpec::new(
            "flush_after_s",
            ParamValue::Double(1.0),
            Range::Double {
                min: 0.01,
                max: 3600.0,
            },
            "with no embedding for this long (wall time), label the frames still waiting",
        ),
        ParamSpec::new(
            "check_model_id",
            ParamValue::Bool(true),
            Range::Any,
            "drop embeddings of another embedding model (model_id)",
        ),
    ];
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
    let mut s = vec![
        model_spec(),
        ParamSpec::new(
            "surgeon",
            ParamValue::String(String::new()),
            Range::Any,
            "the per-surgeon pose network of this surgeon (\"\" = the all-surgeon one)",
        ),
        ParamSpec::new(
            "frame_id",
            ParamValue::String(topics::ECM_FRAME.into()),
            Range::Any,
            "URDF frame the decoded poses are in (the kinematics files' frame)",
        ),
    ];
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
