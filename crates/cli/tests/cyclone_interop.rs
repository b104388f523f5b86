//! What `m2v bag play` publishes reaches an independent DDS implementation
//! (Eclipse Cyclone DDS, the stand-in for `ros2 topic echo`) under the ROS 2 naming
//! rules, field for field, including a motion2vec_msgs type.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use m2v_bag::{BagWriter, Qos, WriteConfig};
use motion2vec_msgs::{builtin_interfaces::Time, motion2vec::Segment, std_msgs};
use std::io::BufRead;
use std::process::{Command, Stdio};

#[test]
fn cyclone_dds_receives_our_segments_and_strings() {
    let tmp = tempfile::tempdir().unwrap();
    let bag = tmp.path().join("segments.mcap");
    let mut w = BagWriter::create_file(&bag, WriteConfig::default()).unwrap();
    let seg = w
        .add_topic::<Segment>("/motion2vec/segment", &Qos::default())
        .unwrap();
    let name = w
        .add_topic::<std_msgs::String>("/motion2vec/segment_name", &Qos::default())
        .unwrap();
    let surgemes = ["REACH-N-R", "POS-N", "PUSH-N-T", "TRANS-L-R"];
    let n = 20u64;
    for i in 0..n {
        let t = 1_000_000_000 + i * 100_000_000;
        let s = Segment {
            header: std_msgs::Header {
                stamp: Time::from_nanos(t),
                frame_id: "camera_left_optical".into(),
            },
            frame_index: i,
            label_index: (i % 4 + 1) as i32,
            surgeme: surgemes[(i % 4) as usize].into(),
            gesture: format!("G{}", i % 4 + 1),
            confidence: 0.5 + (i as f32) / 64.0,
            probabilities: vec![0.25, 0.5, 0.125, 0.125],
            future_frames: 63,
        };
        w.write(seg, t, &s).unwrap();
        w.write(
            name,
            t,
            &std_msgs::String {
                data: s.surgeme.clone(),
            },
        )
        .unwrap();
    }
    w.finish().unwrap();

    let domain = (std::process::id() % 100 + 10).to_string();
    let python = std::env::var("M2V_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = format!(
        "{}/../../tests/python/dds_echo.py",
        std::env::var("CARGO_MANIFEST_DIR")
            .unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").to_owned())
    );
    let mut echo = Command::new(python)
        .args([script.as_str(), &domain, &(2 * n).to_string(), "60"])
        .args([
            "/motion2vec/segment:motion2vec_msgs/msg/Segment",
            "/motion2vec/segment_name:std_msgs/msg/String",
        ])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(echo.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().unwrap().unwrap(), "ready");
    let _ = common::m2v_ok(&[
        "bag",
        "play",
        bag.to_str().unwrap(),
        "--wait-for-subscribers",
        "30",
        "--delay",
        "1",
        "--domain-id",
        &domain,
    ]);
    let got: Vec<serde_json::Value> = lines
        .map(|l| serde_json::from_str(&l.unwrap()).unwrap())
        .collect();
    assert!(
        echo.wait().unwrap().success(),
        "cyclone got {} of {}",
        got.len(),
        2 * n
    );
    let segs: Vec<&serde_json::Value> = got
        .iter()
        .filter(|v| v["topic"] == "/motion2vec/segment")
        .map(|v| &v["msg"])
        .collect();
    assert_eq!(segs.len() as u64, n);
    for (i, s) in segs.iter().enumerate() {
        assert_eq!(s["frame_index"], i as u64);
        assert_eq!(s["surgeme"], surgemes[i % 4]);
        assert_eq!(s["header"]["frame_id"], "camera_left_optical");
        assert_eq!(
            s["header"]["stamp"]["nanosec"],
            (i as u64 % 10) * 100_000_000
        );
        assert_eq!(
            s["probabilities"],
            serde_json::json!([0.25, 0.5, 0.125, 0.125])
        );
        assert_eq!(s["future_frames"], 63);
        assert_eq!(
            s["confidence"].as_f64().unwrap(),
            f64::from(0.5 + (i as f32) / 64.0)
        );
    }
    let names: Vec<&str> = got
        .iter()
        .filter(|v| v["topic"] == "/motion2vec/segment_name")
        .map(|v| v["msg"]["data"].as_str().unwrap())
        .collect();
    assert_eq!(names.len() as u64, n);
    assert_eq!(names[2], "PUSH-N-T");
}
