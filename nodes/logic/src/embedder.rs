//! The embedder's logic, transport-free (paper Sec. III-A): images checked and
//! converted, stereo pairs queued without bound never, embedded with the model's
//! network exactly as training preprocessed frames (`m2v_data::image::resize_rgb8` to
//! the input size, the model's normalisation), the cameras fused.

use crate::CoreError;
use m2v_model::embed::CameraPolicy;
use m2v_model::nets::EmbeddingNet;
use motion2vec_msgs::builtin_interfaces::Time;
use motion2vec_msgs::motion2vec::Embedding;
use motion2vec_msgs::sensor_msgs::{CompressedImage, Image};
use motion2vec_msgs::std_msgs::Header;
use std::collections::VecDeque;
use std::path::Path;

/// The default of the embedder's `max_image_side`: images wider or taller are refused
/// (`m2v predict --bag` refuses them too).
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// How the two cameras make one embedding (the `fusion` parameter).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fusion {
    /// Mean of the two unit vectors, renormalised.
    Mean,
    /// Left camera only.
    Left,
    /// Right camera only.
    Right,
}

impl Fusion {
    /// From the parameter's value.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "mean" => Self::Mean,
            "left" => Self::Left,
            "right" => Self::Right,
            _ => return None,
        })
    }

    fn policy(self) -> CameraPolicy {
        match self {
            Self::Mean => CameraPolicy::Fused,
            Self::Left => CameraPolicy::Left,
            Self::Right => CameraPolicy::Right,
        }
    }
}

/// Why an image was dropped; [`ImageFault::cause`] is the counter's key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImageFault {
    /// Width or height is zero.
    #[error("empty image {width}x{height}")]
    Empty {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// Larger than the node accepts.
    #[error("{width}x{height} is larger than max_image_side {max}")]
    TooLarge {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// The limit.
        max: u32,
    },
    /// Encoding, step or data length wrong.
    #[error("{0}")]
    Layout(String),
    /// An encoding the model cannot take.
    #[error("{0}")]
    Encoding(String),
    /// A compressed image whose `format` names no codec we decode.
    #[error("{0}")]
    Format(String),
    /// A compressed image that does not decode (truncated, corrupt, not the codec named).
    #[error("{0}")]
    Corrupt(String),
    /// A pair of one raw and one compressed image.
    #[error("left is {left}, right is {right}: a pair must come through one transport")]
    MixedTransport {
        /// `raw` or `compressed`.
        left: &'static str,
        /// `raw` or `compressed`.
        right: &'static str,
    },
    /// The two images of a pair differ in size.
    #[error("left is {left:?}, right is {right:?}")]
    StereoSize {
        /// Left (width, height).
        left: (u32, u32),
        /// Right (width, height).
        right: (u32, u32),
    },
}

impl ImageFault {
    /// The counter key.
    pub fn cause(&self) -> &'static str {
        match self {
            Self::Empty { .. } => "empty image",
            Self::TooLarge { .. } => "absurd image size",
            Self::Layout(_) => "bad step or data length",
            Self::Encoding(_) => "unsupported encoding",
            Self::StereoSize { .. } => "left and right sizes differ",
            Self::Format(_) => "unknown compressed format",
            Self::Corrupt(_) => "corrupt compressed image",
            Self::MixedTransport { .. } => "one raw and one compressed image",
        }
    }
}

/// An image checked and converted to packed rgb8.
#[derive(Debug, Clone, PartialEq)]
pub struct Rgb {
    /// Packed rgb8, `width * height * 3` bytes.
    pub data: Vec<u8>,
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// The message's frame id.
    pub frame_id: String,
}

/// Checks an image (sizes, step, data length, encoding) and converts it to rgb8.
pub fn to_rgb(img: &Image, max_side: u32) -> Result<Rgb, ImageFault> {
    check_image(img, max_side)?;
    Ok(Rgb {
        data: img
            .to_rgb8()
            .map_err(|e| ImageFault::Layout(e.to_string()))?,
        width: img.width,
        height: img.height,
        frame_id: img.header.frame_id.clone(),
    })
}

/// [`to_rgb`] taking the message: a packed rgb8 image gives up its buffer (no copy).
pub fn into_rgb(img: Image, max_side: u32) -> Result<Rgb, ImageFault> {
    check_image(&img, max_side)?;
    convert_checked(img)
}

/// The conversion of [`into_rgb`] for an image that [`check_image`] has passed.
pub fn convert_checked(img: Image) -> Result<Rgb, ImageFault> {
    let data = if img.encoding == "rgb8" && img.step == img.width.saturating_mul(3) {
        img.data
    } else {
        img.to_rgb8()
            .map_err(|e| ImageFault::Layout(e.to_string()))?
    };
    Ok(Rgb {
        data,
        width: img.width,
        height: img.height,
        frame_id: img.header.frame_id,
    })
}

/// The checks of [`to_rgb`] without the conversion: sizes, encoding, step and length.
pub fn check_image(img: &Image, max_side: u32) -> Result<(), ImageFault> {
    if img.width == 0 || img.height == 0 {
        return Err(ImageFault::Empty {
            width: img.width,
            height: img.height,
        });
    }
    if img.width > max_side || img.height > max_side {
        return Err(ImageFault::TooLarge {
            width: img.width,
            height: img.height,
            max: max_side,
        });
    }
    if !matches!(img.encoding.as_str(), "rgb8" | "bgr8" | "mono8") {
        return Err(ImageFault::Encoding(format!(
            "encoding {:?}: the embedder takes rgb8, bgr8 or mono8",
            img.encoding
        )));
    }
    img.validate()
        .map_err(|e| ImageFault::Layout(e.to_string()))
}

/// A camera image as either transport carries it: raw `sensor_msgs/Image`, or
/// image_transport's `sensor_msgs/CompressedImage` (JPEG or PNG).
#[derive(Debug, Clone, PartialEq)]
pub enum CameraImage {
    /// `<base>` (e.g. `/stereo/left/image_raw`).
    Raw(Image),
    /// `<base>/compressed`.
    Compressed(CompressedImage),
}

impl From<Image> for CameraImage {
    fn from(i: Image) -> Self {
        Self::Raw(i)
    }
}

impl From<CompressedImage> for CameraImage {
    fn from(i: CompressedImage) -> Self {
        Self::Compressed(i)
    }
}

impl CameraImage {
    /// The header's stamp (ns).
    pub fn stamp_ns(&self) -> u64 {
        match self {
            Self::Raw(i) => i.header.stamp.to_nanos(),
            Self::Compressed(i) => i.header.stamp.to_nanos(),
        }
    }

    /// `raw` or `compressed`.
    pub fn transport(&self) -> &'static str {
        match self {
            Self::Raw(_) => "raw",
            Self::Compressed(_) => "compressed",
        }
    }
}

/// A camera image checked on arrival: its size (from the header of a compressed image,
/// without decoding it) and codec.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked {
    /// The image.
    pub image: CameraImage,
    /// (width, height).
    pub size: (u32, u32),
    codec: Option<m2v_data::codec::Codec>,
}

/// Checks a camera image without decoding it: a raw image as [`check_image`] does; a
/// compressed one by its format string and its header's size.
pub fn check_camera_image(image: CameraImage, max_side: u32) -> Result<Checked, ImageFault> {
    match &image {
        CameraImage::Raw(img) => {
            check_image(img, max_side)?;
            Ok(Checked {
                size: (img.width, img.height),
                image,
                codec: None,
            })
        }
        CameraImage::Compressed(c) => {
            let codec = m2v_data::codec::Codec::from_format(&c.format)
                .map_err(|e| ImageFault::Format(e.to_string()))?;
            let (width, height) = m2v_data::codec::peek_size(codec, &c.data)
                .map_err(|e| ImageFault::Corrupt(e.to_string()))?;
            if width == 0 || height == 0 {
                return Err(ImageFault::Empty { width, height });
            }
            if width > max_side || height > max_side {
                return Err(ImageFault::TooLarge {
                    width,
                    height,
                    max: max_side,
                });
            }
            Ok(Checked {
                size: (width, height),
                image,
                codec: Some(codec),
            })
        }
    }
}

/// Converts a checked camera image to rgb8: a raw one as [`convert_checked`], a
/// compressed one decoded (a stream that does not decode is [`ImageFault::Corrupt`]).
pub fn decode_checked(c: Checked) -> Result<Rgb, ImageFault> {
    match (c.image, c.codec) {
        (CameraImage::Raw(img), _) => convert_checked(img),
        (CameraImage::Compressed(img), Some(codec)) => {
            let max_side = c.size.0.max(c.size.1);
            let (data, (width, height)) = m2v_data::codec::decode_rgb8(codec, &img.data, max_side)
                .map_err(|e| ImageFault::Corrupt(e.to_string()))?;
            if (width, height) != c.size {
                return Err(ImageFault::Corrupt(format!(
                    "decoded {width}x{height}, header said {}x{}",
                    c.size.0, c.size.1
                )));
            }
            Ok(Rgb {
                data,
                width,
                height,
                frame_id: img.header.frame_id,
            })
        }
        (CameraImage::Compressed(_), None) => {
            Err(ImageFault::Format("compressed image not checked".into()))
        }
    }
}

/// A stereo pair ready to embed.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoRgb {
    /// The pair's stamp (the left image's).
    pub stamp_ns: u64,
    /// Left.
    pub left: Rgb,
    /// Right.
    pub right: Rgb,
    /// When the later of the two images arrived (ns since the epoch), for latency figures.
    pub received_ns: u64,
}

/// What the embedder does when it falls behind (the `when_behind` parameter).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backlog {
    /// Embed the waiting pairs together (up to `max_batch`), oldest first: nothing is
    /// lost while the queue bound is not reached.
    Batch,
    /// Embed only the newest pair; the older ones are dropped (counted).
    Newest,
}

impl Backlog {
    /// From the parameter's value.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "batch" => Self::Batch,
            "newest" => Self::Newest,
            _ => return None,
        })
    }
}

/// The bounded queue between receiving (cheap) and embedding (slow). Full, it drops
/// the oldest pair; every drop is counted.
#[derive(Debug, Clone)]
pub struct PairQueue {
    queue: VecDeque<StereoRgb>,
    max_len: usize,
    dropped: u64,
}

impl PairQueue {
    /// A queue of at most `max_len` pairs.
    pub fn new(max_len: usize) -> Self {
        Self {
            queue: VecDeque::new(),
            max_len: max_len.max(1),
            dropped: 0,
        }
    }

    /// Adds a pair (dropping the oldest when full).
    pub fn push(&mut self, p: StereoRgb) {
        self.queue.push_back(p);
        while self.queue.len() > self.max_len {
            self.queue.pop_front();
            self.dropped += 1;
        }
    }

    /// The next pairs to embed by `backlog`.
    pub fn take(&mut self, backlog: Backlog, max_batch: usize) -> Vec<StereoRgb> {
        match backlog {
            Backlog::Batch => {
                let n = self.queue.len().min(max_batch.max(1));
                self.queue.drain(..n).collect()
            }
            Backlog::Newest => {
                let newest = self.queue.pop_back();
                self.dropped += self.queue.len() as u64;
                self.queue.clear();
                newest.into_iter().collect()
            }
        }
    }

    /// Waiting pairs.
    pub fn len(&self) -> usize {
        self.queue.len()
    }

    /// Whether nothing waits.
    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }

    /// Pairs dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

/// The embedding network of a model directory and the stream's frame counter.
#[derive(Debug)]
pub struct EmbedCore {
    net: EmbeddingNet,
    model_id: String,
    fps: f64,
    next_frame: u64,
}

/// The embedding's `model_id`: the first 16 hex digits of the embedding weights' SHA-256.
pub fn embed_model_id(model: &m2v_model::checkpoint::ModelToml) -> String {
    model.embed.sha256.chars().take(16).collect()
}

impl EmbedCore {
    /// Loads the embedding part of `dir`.
    pub fn load(dir: &Path) -> Result<Self, CoreError> {
        let (model, net) = m2v_model::checkpoint::load_embedding(dir, m2v_model::device())
            .map_err(|e| CoreError::Model {
                dir: dir.display().to_string(),
                detail: e.to_string(),
            })?;
        Ok(Self {
            model_id: embed_model_id(&model),
            fps: model.fps,
            net,
            next_frame: 0,
        })
    }

    /// The model's frame rate (Hz).
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// The model id written into every embedding.
    pub fn model_id(&self) -> &str {
        &self.model_id
    }

    /// The network's input size (width, height).
    pub fn input_size(&self) -> (i64, i64) {
        (
            i64::from(self.net.spec.input_width),
            i64::from(self.net.spec.input_height),
        )
    }

    /// Embeds pairs (one forward pass per camera for the whole batch) into messages,
    /// numbered on from the last call.
    pub fn embed(
        &mut self,
        pairs: &[StereoRgb],
        fusion: Fusion,
    ) -> Result<Vec<Embedding>, CoreError> {
        if pairs.is_empty() {
            return Ok(Vec::new());
        }
        for p in pairs {
            if (p.left.width, p.left.height) != (p.right.width, p.right.height) {
                let f = ImageFault::StereoSize {
                    left: (p.left.width, p.left.height),
                    right: (p.right.width, p.right.height),
                };
                return Err(CoreError::Input {
                    what: "stereo pair".into(),
                    detail: f.to_string(),
                });
            }
        }
        let frames: Vec<m2v_model::predict::StereoFrame<'_>> = pairs
            .iter()
            .map(|p| {
                (
                    [p.left.data.as_slice(), p.right.data.as_slice()],
                    (p.left.width, p.left.height),
                )
            })
            .collect();
        let e = m2v_model::predict::embed_stereo(&self.net, &frames, fusion.policy())?;
        let (n, d) = e.size2().map_err(m2v_model::ModelError::from)?;
        let flat = Vec::<f32>::try_from(e.f_flatten(0, -1).map_err(m2v_model::ModelError::from)?)
            .map_err(m2v_model::ModelError::from)?;
        debug_assert_eq!(n as usize, pairs.len());
        Ok(pairs
            .iter()
            .zip(flat.chunks(d as usize))
            .map(|(p, v)| {
                let frame_index = self.next_frame;
                self.next_frame += 1;
                Embedding {
                    header: Header {
                        stamp: Time::from_nanos(p.stamp_ns),
                        frame_id: p.left.frame_id.clone(),
                    },
                    frame_index,
                    model_id: self.model_id.clone(),
                    vector: v.to_vec(),
                }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(w: u32, h: u32, enc: &str, len: usize) -> Image {
        Image {
            width: w,
            height: h,
            encoding: enc.into(),
            step: w * motion2vec_msgs::sensor_msgs::bytes_per_pixel(enc).unwrap_or(3),
            data: vec![7; len],
            ..Image::default()
        }
    }

    #[test]
    fn malformed_images_have_a_cause_each() {
        assert!(to_rgb(&img(4, 2, "rgb8", 24), 8192).is_ok());
        let moved = into_rgb(img(4, 2, "rgb8", 24), 8192).map(|r| r.data.len());
        assert_eq!(moved, Ok(24));
        assert!(into_rgb(img(4, 2, "rgb8", 23), 8192).is_err());
        let mono = to_rgb(&img(4, 2, "mono8", 8), 8192).map(|r| r.data.len());
        assert_eq!(mono, Ok(24));
        let cause = |i: &Image| to_rgb(i, 8192).err().map(|e| e.cause());
        assert_eq!(
            cause(&img(4, 2, "rgb8", 23)),
            Some("bad step or data length")
        );
        assert_eq!(cause(&img(0, 2, "rgb8", 0)), Some("empty image"));
        assert_eq!(
            cause(&img(4, 2, "yuv422", 16)),
            Some("unsupported encoding")
        );
        assert_eq!(cause(&img(4, 2, "rgba8", 32)), Some("unsupported encoding"));
        let huge = Image {
            width: 100_000,
            height: 100_000,
            encoding: "rgb8".into(),
            ..Image::default()
        };
        assert_eq!(cause(&huge), Some("absurd image size"));
        let mut short_step = img(4, 2, "rgb8", 24);
        short_step.step = 5;
        assert_eq!(cause(&short_step), Some("bad step or data length"));
    }

    fn pair(t: u64) -> StereoRgb {
        let rgb = Rgb {
            data: vec![0; 3],
            width: 1,
            height: 1,
            frame_id: String::new(),
        };
        StereoRgb {
            stamp_ns: t,
            left: rgb.clone(),
            right: rgb,
            received_ns: 0,
        }
    }

    #[test]
    fn the_queue_is_bounded_and_counts_drops() {
        let mut q = PairQueue::new(3);
        for t in 0..5 {
            q.push(pair(t));
        }
        assert_eq!((q.len(), q.dropped()), (3, 2));
        let b = q.take(Backlog::Batch, 2);
        assert_eq!(b.iter().map(|p| p.stamp_ns).collect::<Vec<_>>(), [2, 3]);
        q.push(pair(5));
        q.push(pair(6));
        let n = q.take(Backlog::Newest, 16);
        assert_eq!(n.iter().map(|p| p.stamp_ns).collect::<Vec<_>>(), [6]);
        assert_eq!((q.len(), q.dropped()), (0, 4));
    }
}
