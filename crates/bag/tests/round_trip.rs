//! Writing and reading back: typed messages, log-time order, both bag forms, every compression.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use m2v_bag::{Bag, BagError, BagFile, BagWriter, Compression, WriteConfig};
use motion2vec_msgs::{geometry_msgs, motion2vec, sensor_msgs};

#[test]
fn messages_come_back_typed_and_in_log_time_order() {
    for compression in [Compression::Zstd, Compression::Lz4, Compression::None] {
        // small chunks so the merge across chunks is exercised
        let (bytes, n) = common::sample_bytes(
            60,
            WriteConfig {
                compression,
                chunk_size_bytes: 2048,
                ..Default::default()
            },
        );
        let bag = Bag::parse(&bytes, "sample.mcap").unwrap();
        assert!(bag.complete && bag.chunk_count() > 5, "{compression:?}");
        let msgs: Vec<_> = bag.messages().collect::<Result<_, _>>().unwrap();
        assert_eq!(msgs.len() as u64, n);
        assert!(
            msgs.windows(2)
                .all(|w| w[0].log_time_ns <= w[1].log_time_ns),
            "log-time order"
        );
        let mut frame = 0;
        for m in &msgs {
            match m.channel.topic.as_str() {
                "/stereo/left/image_raw" => {
                    assert_eq!(
                        m.decode::<sensor_msgs::Image>().unwrap(),
                        common::image(frame, 16, 8)
                    );
                    frame += 1;
                }
                "/jigsaws/gesture" => {
                    let s = m.decode::<motion2vec::Segment>().unwrap();
                    assert_eq!(s, common::segment(s.frame_index));
                }
                "/PSM1/measured_cp" => {
                    m.decode::<geometry_msgs::PoseStamped>().unwrap();
                }
                t => panic!("unexpected topic {t}"),
            }
        }
        let topics = bag.topics();
        let img = topics
            .iter()
            .find(|t| t.topic == "/stereo/left/image_raw")
            .unwrap();
        assert_eq!(
            (img.count, img.type_name.as_str()),
            (60, "sensor_msgs/msg/Image")
        );
        let md = bag.rosbag2.as_ref().unwrap();
        assert_eq!((md.version, md.message_count), (9, n));
        let compressed = match compression {
            Compression::Zstd => "zstd",
            Compression::Lz4 => "lz4",
            Compression::None => "",
        };
        assert!(
            bag.compression().contains_key(compressed),
            "{:?}",
            bag.compression()
        );
    }
}

#[test]
fn wrong_type_is_refused() {
    let (bytes, _) = common::sample_bytes(2, WriteConfig::default());
    let bag = Bag::parse(&bytes, "sample.mcap").unwrap();
    let m = bag.messages().next().unwrap().unwrap();
    let err = m.decode::<motion2vec::Embedding>().unwrap_err();
    assert!(matches!(err, BagError::TypeMismatch { .. }), "{err}");
}

#[test]
fn directory_form_round_trips_and_never_overwrites() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("trial_b001");
    let mut w = BagWriter::create_dir(&dir, WriteConfig::default()).unwrap();
    let n = common::write_sample(&mut w, 20);
    w.finish().unwrap();
    assert!(dir.join("metadata.yaml").is_file() && dir.join("trial_b001.mcap").is_file());
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    assert!(
        text.starts_with("rosbag2_bagfile_information:\n  version: 9\n"),
        "{text}"
    );
    assert!(text.contains("history: keep_last"), "{text}");
    let file = BagFile::open(&dir).unwrap();
    let bag = file.bag().unwrap();
    assert_eq!(bag.messages().count() as u64, n);
    let yaml = file.metadata_yaml.as_ref().unwrap();
    for t in &yaml.topics_with_message_count {
        let ch = bag
            .channels()
            .into_iter()
            .find(|c| c.topic == t.topic_metadata.name)
            .unwrap();
        assert_eq!(
            t.topic_metadata.qos().unwrap(),
            ch.qos,
            "QoS in metadata.yaml equal the channel's"
        );
    }
    // never overwrite
    assert!(matches!(
        BagWriter::create_dir(&dir, WriteConfig::default()),
        Err(BagError::Exists { .. })
    ));
    let file = dir.join("trial_b001.mcap");
    assert!(matches!(
        BagWriter::create_file(&file, WriteConfig::default()),
        Err(BagError::Exists { .. })
    ));
    assert!(BagWriter::create_file(&tmp.path().join("x.bag"), WriteConfig::default()).is_err());
}
