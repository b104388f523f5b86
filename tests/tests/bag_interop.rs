//! Every bag we write (bare file and directory form) is decoded message by message by
//! rosbags' AnyReader and mcap-ros2-support; bags written by rosbags' Writer are read by ours.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_bag::{BagFile, BagWriter, Compression, Qos, WriteConfig};
use motion2vec_msgs::{
    RosMessage, builtin_interfaces, geometry_msgs, motion2vec, rosgraph_msgs, sensor_msgs, std_msgs,
};
use serde_json::Value;
use std::io::{Seek, Write};

fn values() -> serde_json::Map<String, Value> {
    let text = std::fs::read_to_string(m2v_tests::golden_values_path()).unwrap();
    serde_json::from_str::<Value>(&text)
        .unwrap()
        .as_object()
        .unwrap()
        .clone()
}

fn put<M: RosMessage, W: Write + Seek>(w: &mut BagWriter<W>, case: &str, fields: &Value, t: u64) {
    let ch = w
        .add_topic::<M>(&format!("/golden/{case}"), &Qos::default())
        .unwrap();
    let msg: M = serde_json::from_value(fields.clone()).unwrap();
    w.write(ch, t, &msg).unwrap();
}

/// Writes every golden case 3 times; returns the message count.
fn write_all<W: Write + Seek>(w: &mut BagWriter<W>) -> u64 {
    let mut n = 0;
    for k in 0..3 {
        for (case, v) in values() {
            let f = &v["fields"];
            let t = 1_000_000_000 + n * 1000 + k;
            match v["type"].as_str().unwrap() {
                "builtin_interfaces/msg/Time" => put::<builtin_interfaces::Time, _>(w, &case, f, t),
                "std_msgs/msg/Header" => put::<std_msgs::Header, _>(w, &case, f, t),
                "std_msgs/msg/String" => put::<std_msgs::String, _>(w, &case, f, t),
                "rosgraph_msgs/msg/Clock" => put::<rosgraph_msgs::Clock, _>(w, &case, f, t),
                "sensor_msgs/msg/Image" => put::<sensor_msgs::Image, _>(w, &case, f, t),
                "sensor_msgs/msg/CompressedImage" => {
                    put::<sensor_msgs::CompressedImage, _>(w, &case, f, t)
                }
                "sensor_msgs/msg/JointState" => put::<sensor_msgs::JointState, _>(w, &case, f, t),
                "geometry_msgs/msg/Point" => put::<geometry_msgs::Point, _>(w, &case, f, t),
                "geometry_msgs/msg/Quaternion" => {
                    put::<geometry_msgs::Quaternion, _>(w, &case, f, t)
                }
                "geometry_msgs/msg/Pose" => put::<geometry_msgs::Pose, _>(w, &case, f, t),
                "geometry_msgs/msg/PoseStamped" => {
                    put::<geometry_msgs::PoseStamped, _>(w, &case, f, t)
                }
                "motion2vec_msgs/msg/Embedding" => put::<motion2vec::Embedding, _>(w, &case, f, t),
                "motion2vec_msgs/msg/Segment" => put::<motion2vec::Segment, _>(w, &case, f, t),
                other => panic!("{other}"),
            }
            n += 1;
        }
    }
    n
}

fn check_with_python(bag: &std::path::Path, n: u64) {
    let vp = m2v_tests::golden_values_path();
    let out = m2v_tests::run_python(
        "tests/python/bag_interop.py",
        &["check", bag.to_str().unwrap(), vp.to_str().unwrap()],
    )
    .unwrap();
    let counts: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(counts["rosbags"].as_u64(), Some(n), "{bag:?}: {out}");
    assert_eq!(counts["mcap_ros2"].as_u64(), Some(n), "{bag:?}: {out}");
}

#[test]
fn rosbags_and_mcap_ros2_decode_every_message_of_our_bags() {
    let tmp = tempfile::tempdir().unwrap();
    for compression in [Compression::Zstd, Compression::Lz4, Compression::None] {
        let cfg = WriteConfig {
            compression,
            chunk_size_bytes: 1024,
            ..Default::default()
        };
        let file = tmp.path().join(format!("golden_{compression:?}.mcap"));
        let mut w = BagWriter::create_file(&file, cfg).unwrap();
        let n = write_all(&mut w);
        w.finish().unwrap();
        check_with_python(&file, n);

        let dir = tmp.path().join(format!("golden_dir_{compression:?}"));
        let mut w = BagWriter::create_dir(&dir, cfg).unwrap();
        let n = write_all(&mut w);
        w.finish().unwrap();
        check_with_python(&dir, n);
    }
}

#[test]
fn we_read_bags_written_by_rosbags() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("by_rosbags");
    let vp = m2v_tests::golden_values_path();
    m2v_tests::run_python(
        "tests/python/bag_interop.py",
        &["write", dir.to_str().unwrap(), vp.to_str().unwrap()],
    )
    .unwrap();
    let file = BagFile::open(&dir).unwrap();
    let bag = file.bag().unwrap();
    let values = values();
    let mut n = 0;
    for m in bag.messages() {
        let m = m.unwrap();
        let case = m.channel.topic.strip_prefix("/golden/").unwrap();
        let want = &values[case]["fields"];
        // decode with our types, then compare as JSON with the values
        let got = match m.channel.type_name.as_str() {
            "builtin_interfaces/msg/Time" => {
                serde_json::to_value(m.decode::<builtin_interfaces::Time>().unwrap())
            }
            "std_msgs/msg/Header" => serde_json::to_value(m.decode::<std_msgs::Header>().unwrap()),
            "std_msgs/msg/String" => serde_json::to_value(m.decode::<std_msgs::String>().unwrap()),
            "rosgraph_msgs/msg/Clock" => {
                serde_json::to_value(m.decode::<rosgraph_msgs::Clock>().unwrap())
            }
            "sensor_msgs/msg/CompressedImage" => {
                serde_json::to_value(m.decode::<sensor_msgs::CompressedImage>().unwrap())
            }
            "sensor_msgs/msg/Image" => {
                serde_json::to_value(m.decode::<sensor_msgs::Image>().unwrap())
            }
            "sensor_msgs/msg/JointState" => {
                serde_json::to_value(m.decode::<sensor_msgs::JointState>().unwrap())
            }
            "geometry_msgs/msg/Point" => {
                serde_json::to_value(m.decode::<geometry_msgs::Point>().unwrap())
            }
            "geometry_msgs/msg/Quaternion" => {
                serde_json::to_value(m.decode::<geometry_msgs::Quaternion>().unwrap())
            }
            "geometry_msgs/msg/Pose" => {
                serde_json::to_value(m.decode::<geometry_msgs::Pose>().unwrap())
            }
            "geometry_msgs/msg/PoseStamped" => {
                serde_json::to_value(m.decode::<geometry_msgs::PoseStamped>().unwrap())
            }
            "motion2vec_msgs/msg/Embedding" => {
                serde_json::to_value(m.decode::<motion2vec::Embedding>().unwrap())
            }
            "motion2vec_msgs/msg/Segment" => {
                serde_json::to_value(m.decode::<motion2vec::Segment>().unwrap())
            }
            other => panic!("{other}"),
        }
        .unwrap();
        assert_eq!(&got, want, "{case}");
        n += 1;
    }
    assert_eq!(n, values.len() * 3);
    assert_eq!(bag.profile, "ros2");
    // QoS from rosbags' metadata.yaml parse and match the channels
    for t in &file
        .metadata_yaml
        .as_ref()
        .unwrap()
        .topics_with_message_count
    {
        t.topic_metadata.qos().unwrap();
    }
}
