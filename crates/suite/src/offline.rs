//! What `m2v predict --bag` reads: the stereo pairs of a bag as the embedder node pairs
//! them (equal header stamps), decoded to rgb8 with the embedder's own checks and
//! decoders (raw `sensor_msgs/Image`, or image_transport's `CompressedImage` on
//! `<topic>/compressed`), with what could not be paired or decoded counted.

use crate::error::{Result, SuiteError};
use m2v_node_logic::embedder::{CameraImage, check_camera_image, decode_checked};
use motion2vec_msgs::sensor_msgs::{CompressedImage, Image};
use motion2vec_msgs::{RosMessage, topics};
use std::collections::BTreeMap;
use std::path::Path;

/// An rgb8 frame and its (width, height).
pub type Frame = (Vec<u8>, (u32, u32));

/// Left and right rgb8 images of a pair, and their (width, height).
pub type Pair = ([Vec<u8>; 2], (u32, u32));

/// The stereo pairs of a bag, in stamp order.
#[derive(Debug, Default)]
pub struct StereoPairs {
    /// The header stamp of each pair (ns).
    pub stamps: Vec<u64>,
    /// Left and right rgb8 images of each pair, and their size.
    pub pairs: Vec<Pair>,
    /// Images without a partner of the same stamp.
    pub unpaired: usize,
    /// Images that could not be decoded.
    pub undecodable: usize,
    /// The topics read (left, right).
    pub topics: [String; 2],
}

/// The camera topic of each side in a bag: the raw one where the bag has it, else its
/// `/compressed` twin.
pub fn camera_topics(path: &Path, here: &[String]) -> Result<[String; 2]> {
    let pick = |base: &str| {
        let comp = topics::compressed(base);
        if here.iter().any(|t| t == base) {
            Ok(base.to_owned())
        } else if here.contains(&comp) {
            Ok(comp)
        } else {
            Err(SuiteError::Input(format!(
                "{}: neither {base} nor {comp} (it has: {}): predict needs both stereo cameras",
                path.display(),
                here.join(", ")
            )))
        }
    };
    let [l, r] = [pick(topics::LEFT_IMAGE)?, pick(topics::RIGHT_IMAGE)?];
    if l.ends_with("/compressed") != r.ends_with("/compressed") {
        return Err(SuiteError::Input(format!(
            "{}: the cameras come through different transports ({l} and {r}); the embedder pairs one transport (image_transport:=raw or compressed)",
            path.display()
        )));
    }
    Ok([l, r])
}

/// The camera (0 left, 1 right) of a message on one of `cams`, and whether it comes
/// compressed; `None` for any other topic, an error for a camera topic of the wrong type.
pub fn camera_side(
    path: &Path,
    cams: &[String; 2],
    m: &m2v_bag::RawMessage<'_>,
) -> Result<Option<(usize, bool)>> {
    let Some(cam) = cams.iter().position(|c| *c == m.channel.topic) else {
        return Ok(None);
    };
    let compressed = m.channel.topic.ends_with("/compressed");
    let want = if compressed {
        CompressedImage::TYPE_NAME
    } else {
        Image::TYPE_NAME
    };
    if m.channel.type_name != want {
        return Err(SuiteError::Input(format!(
            "{}: {} has type {}, expected {want}",
            path.display(),
            m.channel.topic,
            m.channel.type_name,
        )));
    }
    Ok(Some((cam, compressed)))
}

/// Reads the pairs of `/stereo/left/image_raw` and `/stereo/right/image_raw` (or their
/// `/compressed` topics: JPEG or PNG) of the bag at `path` (rgb8, bgr8 or mono8 up to the
/// embedder's `max_image_side`; the two images of a pair the same size and through the
/// same transport), each image resized to `resize_to` as it is read (the network's input:
/// the embedder resizes the same way, and a bag of HD frames is not held at full size).
pub fn read_stereo_pairs(path: &Path, resize_to: Option<(u32, u32)>) -> Result<StereoPairs> {
    let file = m2v_bag::BagFile::open(path)?;
    let bag = file.bag()?;
    let topics_here: Vec<String> = bag.topics().iter().map(|t| t.topic.clone()).collect();
    let cams = camera_topics(path, &topics_here)?;
    // stereo pairs by header stamp
    let mut sides: [BTreeMap<u64, Frame>; 2] = [BTreeMap::new(), BTreeMap::new()];
    let mut bad = 0usize;
    for m in bag.messages() {
        let m = m?;
        let Some((cam, compressed)) = camera_side(path, &cams, &m)? else {
            continue;
        };
        let img: CameraImage = if compressed {
            m.decode::<CompressedImage>()?.into()
        } else {
            m.decode::<Image>()?.into()
        };
        let stamp_ns = img.stamp_ns();
        let rgb = check_camera_image(img, m2v_node_logic::embedder::MAX_IMAGE_SIDE)
            .and_then(decode_checked)
            .and_then(|rgb| match resize_to {
                Some((w, h)) => m2v_node_logic::intake::resize_rgb(rgb, w, h),
                None => Ok(rgb),
            });
        match rgb {
            Ok(rgb) => {
                sides[cam].insert(stamp_ns, (rgb.data, (rgb.width, rgb.height)));
            }
            Err(e) => {
                bad += 1;
                log::warn!(
                    "{}: {} at {} ns: {e} (skipped)",
                    path.display(),
                    m.channel.topic,
                    m.log_time_ns
                );
            }
        }
    }
    let stamps: Vec<u64> = sides[0]
        .keys()
        .filter(|s| sides[1].contains_key(s))
        .copied()
        .collect();
    let unpaired = sides[0].len() + sides[1].len() - 2 * stamps.len();
    let mut pairs = Vec::with_capacity(stamps.len());
    for s in &stamps {
        let (Some((l, ls)), Some((r, rs))) = (sides[0].remove(s), sides[1].remove(s)) else {
            continue;
        };
        if ls != rs {
            return Err(SuiteError::Input(format!(
                "{}: left {}x{} and right {}x{} images at {s} ns differ in size",
                path.display(),
                ls.0,
                ls.1,
                rs.0,
                rs.1
            )));
        }
        pairs.push(([l, r], ls));
    }
    Ok(StereoPairs {
        stamps,
        pairs,
        unpaired,
        undecodable: bad,
        topics: cams,
    })
}
