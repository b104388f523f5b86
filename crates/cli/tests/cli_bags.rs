//! Bags with a schema unknown to the suite: reported, and played as raw CDR.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use m2v_bag::{BagWriter, Qos, WriteConfig};
use motion2vec_msgs::std_msgs;
use std::process::Command;

const M2V: &str = env!("CARGO_BIN_EXE_m2v");

#[test]
fn an_unknown_schema_is_reported_and_passed_through() {
    let tmp = tempfile::tempdir().unwrap();
    let bag = tmp.path().join("mixed.mcap");
    let mut w = BagWriter::create_file(&bag, WriteConfig::default()).unwrap();
    let known = w
        .add_topic::<std_msgs::String>("/motion2vec/segment_name", &Qos::default())
        .unwrap();
    let alien = w
        .add_topic_raw("/alien", "foo_msgs/msg/Bar", "int32 x\n", &[Qos::default()])
        .unwrap();
    for i in 0..5u64 {
        w.write(
            known,
            i * 1000,
            &std_msgs::String {
                data: format!("s{i}"),
            },
        )
        .unwrap();
        w.write_raw(alien, i * 1000 + 1, i * 1000 + 1, &[0, 1, 0, 0, 7, 0, 0, 0])
            .unwrap();
    }
    w.finish().unwrap();

    let out = Command::new(M2V)
        .args(["bag", "info", bag.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("/alien") && text.contains("foo_msgs/msg/Bar"),
        "{text}"
    );

    let domain = (std::process::id() % 50 + 160).to_string();
    let text = common::m2v_ok(&[
        "bag",
        "play",
        bag.to_str().unwrap(),
        "--delay",
        "0",
        "--domain-id",
        &domain,
    ]);
    assert!(text.contains("published 10 messages"), "{text}");
    assert!(
        text.contains("/alien: type foo_msgs/msg/Bar is not a suite type: its CDR was passed through untouched"),
        "{text}"
    );
}

#[test]
fn play_with_clock_publishes_bag_time_on_clock() {
    let tmp = tempfile::tempdir().unwrap();
    let bag = tmp.path().join("strings.mcap");
    let mut w = BagWriter::create_file(&bag, WriteConfig::default()).unwrap();
    let ch = w
        .add_topic::<std_msgs::String>("/motion2vec/segment_name", &Qos::default())
        .unwrap();
    for i in 0..20u64 {
        w.write(
            ch,
            5_000_000_000 + i * 50_000_000,
            &std_msgs::String {
                data: format!("s{i}"),
            },
        )
        .unwrap();
    }
    w.finish().unwrap();
    let out = tmp.path().join("clock.mcap");
    let domain = (std::process::id() % 20 + 211).to_string();
    let rec = Command::new(M2V)
        .args([
            "bag",
            "record",
            "-o",
            out.to_str().unwrap(),
            "/clock",
            "/motion2vec/segment_name",
            "--domain-id",
            &domain,
        ])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let _ = common::m2v_ok(&[
        "bag",
        "play",
        bag.to_str().unwrap(),
        "--clock",
        "--wait-for-subscribers",
        "20",
        "--domain-id",
        &domain,
    ]);
    std::thread::sleep(std::time::Duration::from_secs(1));
    assert!(
        Command::new("kill")
            .args(["-TERM", &rec.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let rec_out = rec.wait_with_output().unwrap();
    assert!(
        rec_out.status.success(),
        "SIGTERM finishes the recording cleanly"
    );
    let file = m2v_bag::BagFile::open(&out).unwrap();
    let bag = file.bag().unwrap();
    let msgs: Vec<_> = bag.messages().map(|m| m.unwrap()).collect();
    let clocks: Vec<u64> = msgs
        .iter()
        .filter(|m| m.channel.topic == "/clock")
        .map(|m| {
            m.decode::<motion2vec_msgs::rosgraph_msgs::Clock>()
                .unwrap()
                .clock
                .to_nanos()
        })
        .collect();
    assert_eq!(
        msgs.iter()
            .filter(|m| m.channel.topic == "/motion2vec/segment_name")
            .count(),
        20
    );
    assert!(!clocks.is_empty(), "no /clock received");
    assert!(
        clocks
            .iter()
            .all(|t| (5_000_000_000..=6_000_000_000).contains(t)),
        "{clocks:?}"
    );
    assert!(clocks.windows(2).all(|w| w[0] <= w[1]));
}
