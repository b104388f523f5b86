//! Split rosbag2 directories (several storage files) at the command line: `bag info`
//! counts them as one bag, `bag recover` takes every file, `bag reindex` rebuilds a
//! metadata.yaml that lists them all, an unfinished last file included.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::m2v;
use m2v_bag::{BagWriter, Qos, SplitLimits, WriteConfig};
use motion2vec_msgs::std_msgs;

/// A split bag of `n` strings on two topics at 10 Hz, a new file every second.
fn split_bag(dir: &std::path::Path, n: u64) -> Vec<std::path::PathBuf> {
    let cfg = WriteConfig {
        chunk_size_bytes: 256,
        split: SplitLimits {
            max_duration_ns: Some(1_000_000_000),
            max_bytes: None,
        },
        ..WriteConfig::default()
    };
    let mut w = BagWriter::create_dir(dir, cfg).unwrap();
    let a = w
        .add_topic::<std_msgs::String>("/a", &Qos::default())
        .unwrap();
    let b = w
        .add_topic::<std_msgs::String>("/b", &Qos::default())
        .unwrap();
    for i in 0..n {
        let ch = if i % 2 == 0 { a } else { b };
        let data = format!("message {i}");
        w.write(ch, i * 100_000_000, &std_msgs::String { data })
            .unwrap();
    }
    w.finish().unwrap().mcap_paths
}

fn info(dir: &str) -> serde_json::Value {
    let (ok, out, err) = m2v(&["bag", "info", dir, "--json"]);
    assert!(ok, "{err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn split_bags_read_recover_and_reindex_as_one() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rec");
    let d = dir.to_str().unwrap();
    let files = split_bag(&dir, 35);
    assert_eq!(files.len(), 4);

    let v = info(d);
    assert_eq!(v["message_count"], 35, "{v}");
    assert_eq!(v["files"].as_array().unwrap().len(), 4, "{v}");
    assert_eq!(v["duration_s"], 3.4, "{v}");
    let (ok, text, _) = m2v(&["bag", "info", d]);
    assert!(
        ok && text.contains("rec_3.mcap") && text.contains("Messages:          35"),
        "{text}"
    );

    // recover: every storage file into one new bag
    let out = tmp.path().join("whole.mcap");
    let (ok, text, err) = m2v(&["bag", "recover", d, out.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(text.starts_with("recovered 35 messages"), "{text}");
    assert_eq!(info(out.to_str().unwrap())["message_count"], 35);

    // reindex: metadata.yaml lost; rebuilt listing every file in split order
    std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
    let (ok, text, err) = m2v(&["bag", "reindex", d]);
    assert!(ok, "{err}");
    assert!(
        text.contains("35 messages on 2 topics in rec_0.mcap, rec_1.mcap, rec_2.mcap, rec_3.mcap"),
        "{text}"
    );
    let v = info(d);
    assert_eq!(v["message_count"], 35, "{v}");

    // killed while writing the last file: its complete chunks are recovered beside it
    std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
    let last = files.last().unwrap();
    let bytes = std::fs::read(last).unwrap();
    std::fs::write(last, &bytes[..bytes.len() / 2]).unwrap();
    let (ok, text, err) = m2v(&["bag", "reindex", d]);
    assert!(ok, "{err}");
    assert!(text.contains("rec_3.mcap: unfinished; recovered"), "{text}");
    assert!(text.contains("rec_3.reindexed.mcap"), "{text}");
    let v = info(d);
    let n = v["message_count"].as_u64().unwrap();
    // (the cut fell after the last chunk here: nothing of it was lost)
    assert!((30..=35).contains(&n), "{v}");
    assert!(
        v["files"][3]
            .as_str()
            .unwrap()
            .ends_with("rec_3.reindexed.mcap"),
        "{v}"
    );
}

#[test]
fn record_refuses_to_split_a_bare_file() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x.mcap");
    let (ok, _, err) = m2v(&[
        "bag",
        "record",
        "-o",
        out.to_str().unwrap(),
        "/a:std_msgs/msg/String",
        "--max-bag-duration",
        "1",
    ]);
    assert!(!ok && err.contains("directory"), "{err}");
    assert!(!out.exists());
}
