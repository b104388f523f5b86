//! Split bags: a rosbag2 directory of several storage files written by `BagWriter` with
//! split limits, and read back by `BagFile` as one bag in log-time order.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use m2v_bag::{Bag, BagFile, BagMetadata, BagWriter, Qos, SplitLimits, WriteConfig};
use motion2vec_msgs::{RosMessage, std_msgs};

/// (topic, log time, payload) of every message, in the order read.
fn content(file: &BagFile) -> Vec<(String, u64, Vec<u8>)> {
    let bag = file.bag().unwrap();
    bag.messages()
        .map(|m| {
            let m = m.unwrap();
            (m.channel.topic.clone(), m.log_time_ns, m.data().to_vec())
        })
        .collect()
}

#[test]
fn a_split_by_duration_reads_as_the_unsplit_bag() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let mut w = BagWriter::create_dir(&whole, WriteConfig::default()).unwrap();
    let n = common::write_sample(&mut w, 60);
    w.finish().unwrap();

    let dir = tmp.path().join("split");
    let cfg = WriteConfig {
        chunk_size_bytes: 4096,
        split: SplitLimits {
            max_duration_ns: Some(500_000_000),
            max_bytes: None,
        },
        ..WriteConfig::default()
    };
    let mut w = BagWriter::create_dir(&dir, cfg).unwrap();
    assert_eq!(common::write_sample(&mut w, 60), n);
    let summary = w.finish().unwrap();
    // 60 frames at 30 Hz = 2 s: 4 files of 0.5 s, named as rosbag2 names them
    let names: Vec<String> = summary
        .mcap_paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "split_0.mcap",
            "split_1.mcap",
            "split_2.mcap",
            "split_3.mcap"
        ]
    );
    assert!(!dir.join("split.mcap").exists());
    let md =
        BagMetadata::from_file_yaml(&std::fs::read_to_string(dir.join("metadata.yaml")).unwrap())
            .unwrap();
    assert_eq!(md.relative_file_paths, names);
    assert_eq!(md.files.len(), 4);
    assert_eq!(md.message_count, n);
    assert_eq!(md.files.iter().map(|f| f.message_count).sum::<u64>(), n);
    let per_topic: u64 = md
        .topics_with_message_count
        .iter()
        .map(|t| t.message_count)
        .sum();
    assert_eq!(per_topic, n);
    // every file is a complete MCAP with every channel, and no message before its file's start
    for (i, p) in summary.mcap_paths.iter().enumerate() {
        let bytes = std::fs::read(p).unwrap();
        let b = Bag::parse(&bytes, &p.display().to_string()).unwrap();
        assert!(b.complete);
        assert_eq!(b.channels().len(), 3, "{}", p.display());
        let (start, end) = b.time_range_ns().unwrap();
        assert!(
            end - start < 500_000_000,
            "file {i} spans {} ns",
            end - start
        );
        assert_eq!(md.files[i].starting_time.nanoseconds_since_epoch, start);
    }

    let a = content(&BagFile::open(&whole).unwrap());
    let split = BagFile::open(&dir).unwrap();
    assert_eq!(split.mcap_paths.len(), 4);
    let b = content(&split);
    assert_eq!(a, b, "the split bag reads exactly as the whole one");
    let bag = split.bag().unwrap();
    let whole_file = BagFile::open(&whole).unwrap();
    let whole_bag = whole_file.bag().unwrap();
    assert_eq!(bag.topics(), whole_bag.topics());
    assert_eq!(bag.time_range_ns(), whole_bag.time_range_ns());
    assert!(bag.chunk_count() >= 4);
}

#[test]
fn a_split_by_size_keeps_files_near_the_limit() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bysize");
    let cfg = WriteConfig {
        chunk_size_bytes: 1024,
        compression: m2v_bag::Compression::None,
        split: SplitLimits {
            max_bytes: Some(20_000),
            max_duration_ns: None,
        },
        ..WriteConfig::default()
    };
    let mut w = BagWriter::create_dir(&dir, cfg).unwrap();
    let n = common::write_sample(&mut w, 200); // 200 images of 16x8x3 bytes, and poses
    let summary = w.finish().unwrap();
    assert!(summary.mcap_paths.len() >= 3, "{:?}", summary.mcap_paths);
    for p in &summary.mcap_paths[..summary.mcap_paths.len() - 1] {
        let len = std::fs::metadata(p).unwrap().len();
        // the limit is checked before each message; a file passes it by at most one chunk
        // and its summary (which repeats the ~5 KB of schemas here)
        assert!(
            (20_000..36_000).contains(&len),
            "{}: {len} bytes",
            p.display()
        );
    }
    let file = BagFile::open(&dir).unwrap();
    assert_eq!(file.bag().unwrap().messages().count() as u64, n);
    assert_eq!(
        file.size_bytes(),
        summary
            .mcap_paths
            .iter()
            .map(|p| std::fs::metadata(p).unwrap().len())
            .sum::<u64>()
    );
}

#[test]
fn files_that_number_channels_differently_read_as_one_topic_set() {
    // two storage files written separately, declaring their topics in opposite orders
    // (so each topic has another channel id in each), listed by a metadata.yaml
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    std::fs::create_dir(&dir).unwrap();
    let mut parts = Vec::new();
    for (k, topics) in [["/a", "/b"], ["/b", "/a"]].iter().enumerate() {
        let name = format!("bag_{k}.mcap");
        let path = dir.join(&name);
        let mut w = BagWriter::create_file(&path, WriteConfig::default()).unwrap();
        let ids: Vec<_> = topics
            .iter()
            .map(|t| w.add_topic::<std_msgs::String>(t, &Qos::default()).unwrap())
            .collect();
        for i in 0..5u64 {
            for (t, id) in topics.iter().zip(&ids) {
                let t_ns = (k as u64 * 10 + i) * 1_000_000 + u64::from(*t == "/b");
                w.write(
                    *id,
                    t_ns,
                    &std_msgs::String {
                        data: format!("{t}{k}{i}"),
                    },
                )
                .unwrap();
            }
        }
        parts.push((name, w.finish().unwrap().metadata));
    }
    let md = BagMetadata::merge(&parts).unwrap();
    std::fs::write(dir.join("metadata.yaml"), md.to_file_yaml().unwrap()).unwrap();

    let file = BagFile::open(&dir).unwrap();
    let bag = file.bag().unwrap();
    let channels = bag.channels();
    assert_eq!(channels.len(), 2, "{channels:?}");
    let topics = bag.topics();
    assert_eq!(
        topics
            .iter()
            .map(|t| (t.topic.as_str(), t.count))
            .collect::<Vec<_>>(),
        [("/a", 10), ("/b", 10)]
    );
    let mut last = 0;
    for m in bag.messages() {
        let m = m.unwrap();
        assert!(m.log_time_ns >= last, "log-time order across files");
        last = m.log_time_ns;
        let text = m.decode::<std_msgs::String>().unwrap().data;
        assert!(
            text.starts_with(&m.channel.topic),
            "{text} on {}",
            m.channel.topic
        );
        // one channel per topic whichever file the message came from
        let ch = channels
            .iter()
            .find(|c| c.topic == m.channel.topic)
            .unwrap();
        assert_eq!(ch.id, m.channel.id);
    }
    assert_eq!(std_msgs::String::TYPE_NAME, topics[0].type_name);

    // a file metadata.yaml names but that is missing is an error naming it
    std::fs::remove_file(dir.join("bag_1.mcap")).unwrap();
    let e = BagFile::open(&dir).unwrap_err().to_string();
    assert!(e.contains("bag_1.mcap"), "{e}");
}

#[test]
fn only_a_directory_bag_can_be_split() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = WriteConfig {
        split: SplitLimits {
            max_bytes: Some(1000),
            max_duration_ns: None,
        },
        ..WriteConfig::default()
    };
    let e = BagWriter::create_file(&tmp.path().join("x.mcap"), cfg)
        .unwrap_err()
        .to_string();
    assert!(e.contains("directory"), "{e}");
}
