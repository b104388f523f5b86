//! Fixtures built in code: a small bag with images, segments and poses on interleaved topics.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use m2v_bag::{BagWriter, Qos, WriteConfig};
use motion2vec_msgs::{
    builtin_interfaces::Time, geometry_msgs, motion2vec, sensor_msgs, std_msgs::Header,
};
use std::io::{Seek, Write};

pub fn header(stamp_ns: u64, frame: &str) -> Header {
    Header {
        stamp: Time::from_nanos(stamp_ns),
        frame_id: frame.into(),
    }
}

pub fn image(i: u64, w: u32, h: u32) -> sensor_msgs::Image {
    let data = (0..(w * h * 3) as u64)
        .map(|k| ((k * 7 + i * 13) % 251) as u8)
        .collect();
    sensor_msgs::Image::packed(
        header(i * 33_333_333, "camera_left_optical"),
        w,
        h,
        "rgb8",
        data,
    )
    .unwrap()
}

pub fn segment(i: u64) -> motion2vec::Segment {
    motion2vec::Segment {
        header: header(i * 333_333_333, "camera_left_optical"),
        frame_index: i,
        label_index: (i % 11) as i32,
        surgeme: "PUSH-N-T".into(),
        gesture: "G3".into(),
        confidence: 1.0,
        probabilities: vec![],
        future_frames: 0,
    }
}

pub fn pose(i: u64) -> geometry_msgs::PoseStamped {
    let mut p = geometry_msgs::PoseStamped {
        header: header(i * 33_333_333, "PSM1_base"),
        ..Default::default()
    };
    p.pose.position.x = i as f64 * 1e-3;
    p
}

/// `frames` stereo-less frames at 30 Hz with a pose each, and a segment every 10th frame.
pub fn write_sample<W: Write + Seek>(w: &mut BagWriter<W>, frames: u64) -> u64 {
    let img = w
        .add_topic::<sensor_msgs::Image>("/stereo/left/image_raw", &Qos::default())
        .unwrap();
    let seg = w
        .add_topic::<motion2vec::Segment>("/jigsaws/gesture", &Qos::default())
        .unwrap();
    let cp = w
        .add_topic::<geometry_msgs::PoseStamped>("/PSM1/measured_cp", &Qos::default())
        .unwrap();
    let mut n = 0;
    for i in 0..frames {
        let t = i * 33_333_333;
        // write the pose slightly out of order to exercise the log-time merge
        w.write(cp, t + 1, &pose(i)).unwrap();
        w.write(img, t, &image(i, 16, 8)).unwrap();
        n += 2;
        if i % 10 == 0 {
            w.write(seg, t, &segment(i)).unwrap();
            n += 1;
        }
    }
    n
}

pub fn sample_bytes(frames: u64, config: WriteConfig) -> (Vec<u8>, u64) {
    let mut cur = std::io::Cursor::new(Vec::new());
    let mut w = BagWriter::new(&mut cur, "sample.mcap", config).unwrap();
    let n = write_sample(&mut w, frames);
    w.finish().unwrap();
    (cur.into_inner(), n)
}
