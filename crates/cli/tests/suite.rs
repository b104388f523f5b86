//! The online suite end to end: `m2v suite` (bag play -> embedder -> segmenter + pose ->
//! record, every node a process of its own, real DDS on loopback) gives exactly the labels
//! of `m2v predict --policy online --look-ahead L` on the same bag, for L = 0 and L = 8;
//! every embedding gets its label and its pose; the recording holds them all.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
mod common;

use common::repo;

use common::{m2v, m2v_ok};

/// The gesture column of a predictions CSV.
fn csv_gestures(csv: &Path) -> Vec<String> {
    std::fs::read_to_string(csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().to_owned())
        .collect()
}

/// `topic` of a recorded bag, decoded, in log order.
fn recorded<M: motion2vec_msgs::RosMessage>(bag: &Path, topic: &str) -> Vec<M> {
    let file = m2v_bag::BagFile::open(bag).unwrap();
    let b = file.bag().unwrap();
    b.messages()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| M::decode_cdr(m.data()).unwrap())
        .collect()
}

/// Stereo pairs in a bag: its left images.
fn pairs_in(bag: &str) -> usize {
    let file = m2v_bag::BagFile::open(Path::new(bag)).unwrap();
    let b = file.bag().unwrap();
    b.topics()
        .iter()
        .find(|t| t.topic == motion2vec_msgs::topics::LEFT_IMAGE)
        .map_or(0, |t| t.count as usize)
}

fn suite_matches_predict(look_ahead: u64, domain: u16) {
    let bag = repo("bags/suturing_B001_3fps.mcap");
    let n = pairs_in(&bag);
    assert!(n > 50, "{n} pairs");
    let model = repo("models/suturing-quick");
    let tmp = tempfile::tempdir().unwrap();
    let rec = tmp.path().join("suite.mcap");
    let json = tmp.path().join("summary.json");
    let la = look_ahead.to_string();
    // a loaded machine may stall the stream for a second: the idle flush then labels
    // frames early (with less look-ahead); give it room
    let params = tmp.path().join("params.yaml");
    std::fs::write(
        &params,
        "/motion2vec/segmenter:\n  ros__parameters:\n    flush_after_s: 5.0\n",
    )
    .unwrap();
    let out = m2v_ok(&[
        "suite",
        &bag,
        "--params-file",
        params.to_str().unwrap(),
        "--model",
        &model,
        "--rate",
        "3",
        "--look-ahead",
        &la,
        "--record",
        rec.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "--domain-id",
        &domain.to_string(),
        "--logs",
        tmp.path().join("logs").to_str().unwrap(),
    ]);
    // the echo, as `ros2 topic echo /motion2vec/segment_name` prints it
    let echoed: Vec<&str> = out
        .lines()
        .filter_map(|l| l.strip_prefix("data: "))
        .collect();
    assert_eq!(echoed.len(), n, "{out}");
    assert!(out.contains("data: PUSH-N-T\n---\n"), "{out}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(summary["complete"], true, "{summary}");
    assert_eq!(summary["embeddings"], n, "{summary}");
    assert_eq!(summary["segments"], n, "{summary}");
    assert_eq!(summary["joint_states"], n, "{summary}");

    let pred = tmp.path().join("pred");
    m2v_ok(&[
        "predict",
        "--model",
        &model,
        "--bag",
        &bag,
        "--policy",
        "online",
        "--look-ahead",
        &la,
        "--no-pose",
        "--out",
        pred.to_str().unwrap(),
    ]);
    let want = csv_gestures(&pred.join("suturing_B001_3fps.csv"));
    let mut segs: Vec<motion2vec_msgs::motion2vec::Segment> = recorded(&rec, "/motion2vec/segment");
    segs.sort_by_key(|s| s.header.stamp.to_nanos());
    let got: Vec<String> = segs.iter().map(|s| s.gesture.clone()).collect();
    assert_eq!(
        got, want,
        "look-ahead {look_ahead}: node labels differ from m2v predict"
    );
    // frame indices and look-ahead as the message says
    assert!(
        segs.iter()
            .enumerate()
            .all(|(i, s)| s.frame_index == i as u64)
    );
    assert!(
        segs[..segs.len() - look_ahead as usize]
            .iter()
            .all(|s| s.future_frames == look_ahead as u32)
    );
    let names: Vec<motion2vec_msgs::std_msgs::String> = recorded(&rec, "/motion2vec/segment_name");
    assert_eq!(names.len(), n);
    // poses: both arms, commands and joint states for every frame
    for t in ["/PSM1/servo_cp", "/PSM2/servo_cp"] {
        let p: Vec<motion2vec_msgs::geometry_msgs::PoseStamped> = recorded(&rec, t);
        assert_eq!(p.len(), n, "{t}");
        assert!(p.iter().all(|p| p.header.frame_id == "ECM_tip"));
    }
    let js: Vec<motion2vec_msgs::sensor_msgs::JointState> = recorded(&rec, "/joint_states");
    assert_eq!(js.len(), n);
    assert_eq!(js[0].name.len(), 14, "{:?}", js[0].name);
    let jp: Vec<motion2vec_msgs::sensor_msgs::JointState> = recorded(&rec, "/PSM1/servo_jp");
    assert_eq!(jp[0].name[0], "outer_yaw");
}

#[test]
fn the_suite_labels_as_m2v_predict_online_causal() {
    suite_matches_predict(0, 71);
}

#[test]
fn the_suite_labels_as_m2v_predict_online_look_ahead_8() {
    suite_matches_predict(8, 72);
}

#[test]
fn the_suite_refuses_to_overwrite_a_recording() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = tmp.path().join("exists.mcap");
    std::fs::write(&rec, b"mine").unwrap();
    let (ok, _, err) = m2v(&[
        "suite",
        &repo("bags/suturing_B001_3fps.mcap"),
        "--record",
        rec.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("already exists"), "{err}");
    assert_eq!(std::fs::read(&rec).unwrap(), b"mine");
}
