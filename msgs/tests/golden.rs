//! Our CDR bytes equal what rosbags writes for the same values (fixtures made by
//! `golden/make_fixtures.py`; `tests/python/test_golden.py` checks they are current).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use motion2vec_msgs::{
    RosMessage, builtin_interfaces, geometry_msgs, motion2vec, rosgraph_msgs, sensor_msgs, std_msgs,
};
use serde_json::Value;
use std::path::Path;

fn check<M: RosMessage + PartialEq + std::fmt::Debug>(case: &str, fields: &Value, dir: &Path) {
    let expected = std::fs::read(dir.join(format!("{case}.cdr"))).unwrap();
    let value: M = serde_json::from_value(fields.clone())
        .unwrap_or_else(|e| panic!("{case}: values.json does not fit {}: {e}", M::TYPE_NAME));
    let ours = value.encode_cdr().unwrap();
    assert_eq!(
        ours,
        expected,
        "{case} ({}): our CDR differs from rosbags'",
        M::TYPE_NAME
    );
    let back = M::decode_cdr(&expected).unwrap();
    assert_eq!(back, value, "{case}: decoding rosbags' bytes");
}

#[test]
fn cdr_matches_rosbags_for_every_type() {
    let dir = Path::new(
        &std::env::var("CARGO_MANIFEST_DIR")
            .unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").to_owned()),
    )
    .join("tests/golden");
    let values: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("values.json")).unwrap()).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for (case, v) in values.as_object().unwrap() {
        let ty = v["type"].as_str().unwrap();
        let f = &v["fields"];
        match ty {
            "builtin_interfaces/msg/Time" => check::<builtin_interfaces::Time>(case, f, &dir),
            "std_msgs/msg/Header" => check::<std_msgs::Header>(case, f, &dir),
            "std_msgs/msg/String" => check::<std_msgs::String>(case, f, &dir),
            "rosgraph_msgs/msg/Clock" => check::<rosgraph_msgs::Clock>(case, f, &dir),
            "sensor_msgs/msg/Image" => check::<sensor_msgs::Image>(case, f, &dir),
            "sensor_msgs/msg/CompressedImage" => {
                check::<sensor_msgs::CompressedImage>(case, f, &dir)
            }
            "sensor_msgs/msg/JointState" => check::<sensor_msgs::JointState>(case, f, &dir),
            "geometry_msgs/msg/Point" => check::<geometry_msgs::Point>(case, f, &dir),
            "geometry_msgs/msg/Quaternion" => check::<geometry_msgs::Quaternion>(case, f, &dir),
            "geometry_msgs/msg/Pose" => check::<geometry_msgs::Pose>(case, f, &dir),
            "geometry_msgs/msg/PoseStamped" => check::<geometry_msgs::PoseStamped>(case, f, &dir),
            "motion2vec_msgs/msg/Embedding" => check::<motion2vec::Embedding>(case, f, &dir),
            "motion2vec_msgs/msg/Segment" => check::<motion2vec::Segment>(case, f, &dir),
            other => panic!("{case}: unknown type {other}"),
        }
        seen.insert(ty.to_owned());
    }
    let all: std::collections::BTreeSet<_> = motion2vec_msgs::known_types()
        .into_iter()
        .map(|(n, _)| n.to_owned())
        .collect();
    assert_eq!(seen, all, "every message type has a golden case");
}
