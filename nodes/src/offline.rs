//! What `m2v predict --bag` reads: the stereo pairs of a bag as the embedder node pairs
//! them (equal header stamps), decoded to rgb8, with what could not be paired or decoded
//! counted.

use anyhow::bail;
use motion2vec_msgs::{RosMessage, sensor_msgs::Image, topics};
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
}

/// Reads the pairs of `/stereo/left/image_raw` and `/stereo/right/image_raw` of the bag
/// at `path` (rgb8, bgr8 or mono8 of any size; the two images of a pair the same size).
pub fn read_stereo_pairs(path: &Path) -> anyhow::Result<StereoPairs> {
    let file = m2v_bag::BagFile::open(path)?;
    let bag = file.bag()?;
    let topics_here: Vec<String> = bag.topics().iter().map(|t| t.topic.clone()).collect();
    for t in [topics::LEFT_IMAGE, topics::RIGHT_IMAGE] {
        if !topics_here.iter().any(|x| x == t) {
            bail!(
                "{}: no {t} topic (it has: {}): predict needs both stereo topics",
                path.display(),
                topics_here.join(", ")
            );
        }
    }
    // stereo pairs by header stamp
    let mut sides: [BTreeMap<u64, Frame>; 2] = [BTreeMap::new(), BTreeMap::new()];
    let mut bad = 0usize;
    for m in bag.messages() {
        let m = m?;
        let cam = match m.channel.topic.as_str() {
            topics::LEFT_IMAGE => 0,
            topics::RIGHT_IMAGE => 1,
            _ => continue,
        };
        if m.channel.type_name != Image::TYPE_NAME {
            bail!(
                "{}: {} has type {}, expected {}",
                path.display(),
                m.channel.topic,
                m.channel.type_name,
                Image::TYPE_NAME
            );
        }
        let img: Image = m.decode()?;
        match img.to_rgb8() {
            Ok(rgb) => {
                sides[cam].insert(img.header.stamp.to_nanos(), (rgb, (img.width, img.height)));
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
        anyhow::ensure!(
            ls == rs,
            "{}: left {}x{} and right {}x{} images at {s} ns differ in size",
            path.display(),
            ls.0,
            ls.1,
            rs.0,
            rs.1
        );
        pairs.push(([l, r], ls));
    }
    Ok(StereoPairs {
        stamps,
        pairs,
        unpaired,
        undecodable: bad,
    })
}
