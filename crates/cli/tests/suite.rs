//! The online suite end to end: `m2v suite` (bag play -> embedder -> segmenter + pose ->
//! record, every node a process of its own, real DDS on loopback) gives exactly the labels
//! of `m2v predict --policy online --look-ahead L` on the same bag, for L = 0 and L = 8;
//! every embedding gets its label and its pose; the recording holds them all. The same on
//! the bag compressed to JPEG (image_transport's `/compressed` topics); a stream with
//! corrupt JPEGs loses exactly those pairs, says at which stage, and exits 1.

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

/// Stereo pairs in a bag: its left images (raw or compressed).
fn pairs_in(bag: &str) -> usize {
    let file = m2v_bag::BagFile::open(Path::new(bag)).unwrap();
    let b = file.bag().unwrap();
    let left = motion2vec_msgs::topics::LEFT_IMAGE;
    b.topics()
        .iter()
        .find(|t| t.topic == left || t.topic == motion2vec_msgs::topics::compressed(left))
        .map_or(0, |t| t.count as usize)
}

/// The shipped bag with its images as JPEG (`m2v bag compress`), in `dir`.
fn jpeg_bag(dir: &Path) -> String {
    let out = dir.join("b001_jpeg.mcap");
    m2v_ok(&[
        "bag",
        "compress",
        &repo("bags/suturing_B001_3fps.mcap"),
        "--compress",
        "jpeg:90",
        "--out",
        out.to_str().unwrap(),
    ]);
    out.display().to_string()
}

fn suite_matches_predict(look_ahead: u64, domain: u16) {
    let bag = repo("bags/suturing_B001_3fps.mcap");
    suite_matches_predict_on(&bag, look_ahead, domain);
}

/// Runs the suite on `bag` and checks its labels against `m2v predict`'s; returns them.
fn suite_matches_predict_on(bag: &str, look_ahead: u64, domain: u16) -> Vec<String> {
    let bag = bag.to_owned();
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
    let stem = Path::new(&bag).file_stem().unwrap().to_str().unwrap();
    let want = csv_gestures(&pred.join(format!("{stem}.csv")));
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
    let transport = if bag.ends_with("_jpeg.mcap") {
        "compressed"
    } else {
        "raw"
    };
    assert_eq!(summary["image_transport"], transport, "{summary}");
    assert_eq!(summary["expected_labels"], n, "{summary}");
    assert_eq!(summary["embedder"]["intake"]["admitted"], n, "{summary}");
    got
}

#[test]
fn the_suite_labels_a_jpeg_stream_as_m2v_predict_and_near_the_raw_labels() {
    let tmp = tempfile::tempdir().unwrap();
    let bag = jpeg_bag(tmp.path());
    let jpeg = suite_matches_predict_on(&bag, 0, 73);
    // JPEG changes pixels: how far are its labels from the raw bag's?
    let pred = tmp.path().join("raw");
    m2v_ok(&[
        "predict",
        "--model",
        &repo("models/suturing-quick"),
        "--bag",
        &repo("bags/suturing_B001_3fps.mcap"),
        "--policy",
        "online",
        "--no-pose",
        "--out",
        pred.to_str().unwrap(),
    ]);
    let raw = csv_gestures(&pred.join("suturing_B001_3fps.csv"));
    assert_eq!(raw.len(), jpeg.len());
    let same = raw.iter().zip(&jpeg).filter(|(a, b)| a == b).count();
    let agreement = same as f64 / raw.len() as f64;
    eprintln!(
        "JPEG q90 labels agree with the raw bag's on {same} of {} frames ({agreement:.3})",
        raw.len()
    );
    assert!(agreement >= 0.95, "{agreement}");
}

#[test]
fn corrupt_jpegs_are_counted_by_stage_and_the_run_exits_1() {
    use motion2vec_msgs::RosMessage as _;
    use motion2vec_msgs::sensor_msgs::CompressedImage;
    let tmp = tempfile::tempdir().unwrap();
    let good = jpeg_bag(tmp.path());
    // 3 left images cut short, one right image in a format nobody decodes
    let bad = tmp.path().join("corrupt.mcap");
    {
        let file = m2v_bag::BagFile::open(Path::new(&good)).unwrap();
        let b = file.bag().unwrap();
        let mut w = m2v_bag::BagWriter::create(&bad, Default::default()).unwrap();
        let mut ids = std::collections::BTreeMap::new();
        let mut seen = [0usize; 2];
        for m in b.messages() {
            let m = m.unwrap();
            let ch = &m.channel;
            let id = *ids.entry(ch.topic.clone()).or_insert_with(|| {
                w.add_topic_raw(&ch.topic, &ch.type_name, &ch.schema_text, &ch.qos)
                    .unwrap()
            });
            let side = [
                "/stereo/left/image_raw/compressed",
                "/stereo/right/image_raw/compressed",
            ]
            .iter()
            .position(|t| *t == ch.topic);
            let Some(side) = side else {
                w.write_raw(id, m.log_time_ns, m.publish_time_ns, m.data())
                    .unwrap();
                continue;
            };
            seen[side] += 1;
            let mut img = CompressedImage::decode_cdr(m.data()).unwrap();
            match (side, seen[side]) {
                (0, 10 | 20 | 30) => img.data.truncate(img.data.len() * 2 / 3),
                (1, 40) => img.format = "rgb8; theora compressed".into(),
                _ => {}
            }
            w.write(id, m.log_time_ns, &img).unwrap();
        }
        w.finish().unwrap();
    }
    let json = tmp.path().join("summary.json");
    let (ok, out, err) = m2v(&[
        "suite",
        bad.to_str().unwrap(),
        "--model",
        &repo("models/suturing-quick"),
        "--rate",
        "3",
        "--no-echo",
        "--json",
        json.to_str().unwrap(),
        "--domain-id",
        "74",
        "--timeout",
        "20",
    ]);
    assert!(!ok, "{out}\n{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let n = pairs_in(&good) as u64;
    assert_eq!(s["expected_labels"], n, "{s}");
    // the node went on: every other pair was labelled
    assert_eq!(s["segments"], n - 4, "{s}");
    assert_eq!(s["lost"]["labels"], 4, "{s}");
    assert_eq!(s["lost"]["malformed"], serde_json::json!([3, 1]), "{s}");
    assert_eq!(
        s["embedder"]["faults"]["corrupt compressed image"], 3,
        "{s}"
    );
    assert_eq!(
        s["embedder"]["faults"]["unknown compressed format"], 1,
        "{s}"
    );
    assert!(out.contains("lost: 4 of"), "{out}");
    assert!(
        err.contains("malformed 3 left + 1 right, unpaired 1 left + 0 right"),
        "{err}"
    );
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

#[test]
fn a_60_s_soak_of_30_hz_jpeg_stereo_through_the_three_nodes_loses_no_label() {
    // the CI version of `m2v suite-bench --soak 1800` (BENCHMARKS.md)
    let tmp = tempfile::tempdir().unwrap();
    let json = tmp.path().join("soak.json");
    let out = m2v_ok(&[
        "suite-bench",
        "--soak",
        "60",
        "--size",
        "640x480",
        "--transport",
        "compressed",
        "--domain-id",
        "75",
        "--json",
        json.to_str().unwrap(),
    ]);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let t = s["totals"].as_array().unwrap();
    let (sent, expected, labels) = (
        t[0].as_u64().unwrap(),
        t[1].as_u64().unwrap(),
        t[2].as_u64().unwrap(),
    );
    assert!(sent > 1000, "{s}");
    // 60 s at the model's 3 fps
    assert!((150..=185).contains(&expected), "{s}");
    assert_eq!(labels, expected, "labels lost:\n{out}");
    assert_eq!(s["embedder"]["intake"]["compressed"][0], sent, "{s}");
    assert_eq!(s["windows"].as_array().unwrap().len(), 6, "{s}");
    for node in ["embedder", "segmenter", "pose"] {
        let samples = s["rss"][node]["samples"].as_array().unwrap();
        assert!(samples.len() >= 5, "{node}: {s}");
        assert!(
            s["rss"][node]["baseline_mib"].as_f64().unwrap() > 1.0,
            "{node}"
        );
    }
    assert!(out.contains("| window (s) |"), "{out}");
}
