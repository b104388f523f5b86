//! What `m2v bag bench` times: writing and reading 640x480 rgb8 frames per compression
//! (the rosbags side is `bags/bench_rosbags.py`).

use crate::error::BagError;
use crate::{BagFile, BagWriter, Compression, Qos, WriteConfig};
use motion2vec_msgs::{builtin_interfaces::Time, sensor_msgs::Image, std_msgs::Header};
use std::path::Path;
use std::time::Instant;

/// `n` frames of 640x480 rgb8, textured like video (compressible, not trivially).
pub fn frames(n: u64) -> Result<Vec<Image>, BagError> {
    let size = 640 * 480 * 3;
    // textured like video (compressible, not trivially): shifted windows of a noisy gradient
    let mut s = 0x9e37_79b9_u32;
    let base: Vec<u8> = (0..2 * size)
        .map(|k| {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (((k % 1920) / 8 + (k / 1920) / 4) as u32 + (s & 7)) as u8
        })
        .collect();
    (0..n)
        .map(|i| {
            let off = (i as usize * 3 * 13) % size;
            let h = Header {
                stamp: Time::from_nanos(i * 33_333_333),
                frame_id: "camera_left_optical".into(),
            };
            Image::packed(h, 640, 480, "rgb8", base[off..off + size].to_vec()).map_err(|e| {
                BagError::Usage {
                    detail: e.to_string(),
                }
            })
        })
        .collect()
}

/// Seconds to write `frames` to a new bare bag at `path`.
pub fn write(path: &Path, frames: &[Image], compression: Compression) -> Result<f64, BagError> {
    let t0 = Instant::now();
    let mut w = BagWriter::create_file(
        path,
        WriteConfig {
            compression,
            ..Default::default()
        },
    )?;
    let ch = w.add_topic::<Image>(motion2vec_msgs::topics::LEFT_IMAGE, &Qos::default())?;
    for f in frames {
        w.write(ch, f.header.stamp.to_nanos(), f)?;
    }
    w.finish()?;
    Ok(t0.elapsed().as_secs_f64())
}

/// Seconds to read back and decode every image of the bag at `path`, and the image bytes.
pub fn read(path: &Path) -> Result<(f64, usize), BagError> {
    let t0 = Instant::now();
    let file = BagFile::open(path)?;
    let bag = file.bag()?;
    let mut n = 0;
    for m in bag.messages() {
        n += m?.decode::<Image>()?.data.len();
    }
    Ok((t0.elapsed().as_secs_f64(), n))
}
