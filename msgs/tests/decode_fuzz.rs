//! Property tests: decoding arbitrary, truncated or corrupted bytes never panics,
//! and every error names the type and a byte offset inside the payload.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use motion2vec_msgs::{
    MsgError, RosMessage, builtin_interfaces::Time, geometry_msgs, motion2vec, sensor_msgs,
    std_msgs,
};
use proptest::prelude::*;

fn image() -> sensor_msgs::Image {
    sensor_msgs::Image::packed(
        std_msgs::Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "left".into(),
        },
        4,
        2,
        "rgb8",
        (0..24).collect(),
    )
    .unwrap()
}

fn segment() -> motion2vec::Segment {
    motion2vec::Segment {
        header: std_msgs::Header {
            stamp: Time { sec: 9, nanosec: 1 },
            frame_id: "left".into(),
        },
        frame_index: 77,
        label_index: 2,
        surgeme: "POS-N".into(),
        gesture: "G2".into(),
        confidence: 0.5,
        probabilities: vec![0.25, 0.25, 0.5],
        future_frames: 10,
    }
}

/// Decodes with every type; asserts errors are well formed. Returns how many decoded.
fn decode_all(bytes: &[u8]) -> usize {
    fn one<M: RosMessage>(bytes: &[u8]) -> usize {
        match M::decode_cdr(bytes) {
            Ok(_) => 1,
            Err(e) => {
                let text = e.to_string();
                assert!(
                    text.starts_with(M::TYPE_NAME),
                    "error does not name the type: {text}"
                );
                let MsgError::Cdr { type_name, .. } = e else {
                    panic!("{e}")
                };
                assert_eq!(type_name, M::TYPE_NAME);
                assert!(
                    text.contains("offset") || text.contains("shorter"),
                    "{text}"
                );
                0
            }
        }
    }
    one::<Time>(bytes)
        + one::<std_msgs::Header>(bytes)
        + one::<std_msgs::String>(bytes)
        + one::<motion2vec_msgs::rosgraph_msgs::Clock>(bytes)
        + one::<sensor_msgs::Image>(bytes)
        + one::<sensor_msgs::JointState>(bytes)
        + one::<geometry_msgs::Point>(bytes)
        + one::<geometry_msgs::Quaternion>(bytes)
        + one::<geometry_msgs::Pose>(bytes)
        + one::<geometry_msgs::PoseStamped>(bytes)
        + one::<motion2vec::Embedding>(bytes)
        + one::<motion2vec::Segment>(bytes)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_bytes_never_panic(mut bytes in proptest::collection::vec(any::<u8>(), 0..256)) {
        decode_all(&bytes);
        // and with a valid header in front
        if bytes.len() >= 4 { bytes[..4].copy_from_slice(&[0, 1, 0, 0]); }
        decode_all(&bytes);
    }

    #[test]
    fn truncated_messages_fail_with_offset(cut in 0usize..200) {
        for payload in [image().encode_cdr().unwrap(), segment().encode_cdr().unwrap()] {
            let cut = cut.min(payload.len() - 1);
            decode_all(&payload[..cut]);
            prop_assert!(sensor_msgs::Image::decode_cdr(&payload[..cut]).is_err()
                || motion2vec::Segment::decode_cdr(&payload[..cut]).is_err());
        }
    }

    #[test]
    fn corrupted_messages_never_panic(pos in 0usize..200, byte in any::<u8>()) {
        for mut payload in [image().encode_cdr().unwrap(), segment().encode_cdr().unwrap()] {
            let pos = pos % payload.len();
            payload[pos] = byte;
            decode_all(&payload);
        }
    }

    #[test]
    fn segments_round_trip(frame in any::<u64>(), label in any::<i32>(), conf in any::<f32>(),
                           probs in proptest::collection::vec(any::<f32>(), 0..16),
                           name in "\\PC{0,20}") {
        let mut s = segment();
        s.frame_index = frame; s.label_index = label; s.confidence = conf;
        s.probabilities = probs; s.surgeme = name;
        let back = motion2vec::Segment::decode_cdr(&s.encode_cdr().unwrap()).unwrap();
        // compare bitwise so NaNs round-trip too
        prop_assert_eq!(back.confidence.to_bits(), s.confidence.to_bits());
        prop_assert_eq!(back.surgeme, s.surgeme);
        prop_assert_eq!(back.frame_index, s.frame_index);
        prop_assert_eq!(back.probabilities.iter().map(|p| p.to_bits()).collect::<Vec<_>>(),
                        s.probabilities.iter().map(|p| p.to_bits()).collect::<Vec<_>>());
    }
}

#[test]
fn truncated_image_error_names_type_and_offset() {
    let payload = image().encode_cdr().unwrap();
    let err = sensor_msgs::Image::decode_cdr(&payload[..payload.len() - 5]).unwrap_err();
    let text = err.to_string();
    assert!(
        text.starts_with("sensor_msgs/msg/Image: truncated at byte offset"),
        "{text}"
    );
}

#[test]
fn schema_text_has_every_dependency() {
    let s = geometry_msgs::PoseStamped::schema_text();
    let deps: Vec<&str> = s.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
    assert_eq!(
        deps,
        [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion"
        ]
    );
    assert_eq!(
        s.lines()
            .filter(|l| *l == motion2vec_msgs::SCHEMA_SEPARATOR)
            .count(),
        5
    );
    assert_eq!(
        sensor_msgs::Image::dds_type_name(),
        "sensor_msgs::msg::dds_::Image_"
    );
}

#[test]
fn image_validation_names_the_field() {
    let mut img = image();
    img.data.pop();
    let err = img.validate().unwrap_err().to_string();
    assert!(
        err.contains("field `data`") && err.contains("23 bytes"),
        "{err}"
    );
}
