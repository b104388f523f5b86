//! Bags with a schema unknown to the suite: reported and skipped, not fatal.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_bag::{BagWriter, Qos, WriteConfig};
use motion2vec_msgs::std_msgs;
use std::process::Command;

const M2V: &str = env!("CARGO_BIN_EXE_m2v");

#[test]
fn an_unknown_schema_is_reported_and_skipped() {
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
    let out = Command::new(M2V)
        .args([
            "bag",
            "play",
            bag.to_str().unwrap(),
            "--delay",
            "0",
            "--domain-id",
            &domain,
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("published 5 messages"), "{text}");
    assert!(
        text.contains("skipped /alien: type foo_msgs/msg/Bar unknown to the suite"),
        "{text}"
    );
}
