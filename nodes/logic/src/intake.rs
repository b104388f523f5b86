//! The embedder's intake, transport-free: each camera image checked on arrival (cheap:
//! header, sizes, encoding, data length; for a compressed image its format string and
//! the size in its JPEG/PNG header), left and right paired by stamp, the pairs
//! subsampled to the model's rate, and only the kept pairs converted to rgb8 (decoded,
//! for image_transport's `compressed`), so that frames the rate skips are never
//! decoded, converted or resized. [`CameraWatch`] tells a camera that went quiet from
//! one that never published.
//!
//! ```
//! use m2v_node_logic::intake::{Intake, Intaken};
//! use m2v_node_logic::stereo::Side;
//! use motion2vec_msgs::sensor_msgs::Image;
//! let mut intake = Intake::new(0, 3.0, 4096);
//! use motion2vec_msgs::{builtin_interfaces::Time, std_msgs::Header};
//! let image = |stamp_ns: u64| {
//!     let header = Header { stamp: Time::from_nanos(stamp_ns), frame_id: "left".into() };
//!     Image::packed(header, 4, 2, "rgb8", vec![0; 24]).unwrap()
//! };
//! let mut pairs = 0;
//! for frame in 0..30u64 {
//!     let stamp_ns = frame * 1_000_000_000 / 30;
//!     intake.push(Side::Left, image(stamp_ns).into(), 0);
//!     if let Intaken::Pair(_) = intake.push(Side::Right, image(stamp_ns).into(), 0) {
//!         pairs += 1;
//!     }
//! }
//! assert_eq!(pairs, 3);
//! assert_eq!(intake.counts().skipped_by_rate, 27);
//! ```

use crate::embedder::{
    CameraImage, Checked, ImageFault, Rgb, StereoRgb, check_camera_image, decode_checked,
};
use crate::stereo::{RateGate, Side, StereoPairer};
use std::time::{Duration, Instant};

/// What one image did to the intake.
#[derive(Debug)]
pub enum Intaken {
    /// Held until its partner comes (or counted unpaired later).
    Waiting,
    /// Its pair fell between two of the model's frames.
    SkippedByRate,
    /// A pair to embed.
    Pair(StereoRgb),
    /// Dropped: `side` is the faulty camera (`None`: the pair as a whole).
    Fault {
        /// The camera whose image is faulty, when it is one.
        side: Option<Side>,
        /// The image's or pair's stamp (ns).
        stamp_ns: u64,
        /// Why.
        fault: ImageFault,
    },
}

/// What the intake has counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct IntakeCounts {
    /// Images received per camera (left, right), malformed ones included.
    pub received: [u64; 2],
    /// Images dropped as malformed (their pair included) per camera.
    pub malformed: [u64; 2],
    /// Pairs made.
    pub paired: u64,
    /// Images that never found a partner, per camera.
    pub unpaired: [u64; 2],
    /// Images that came compressed, per camera.
    pub compressed: [u64; 2],
    /// Pairs whose two images differ in size.
    pub size_mismatch: u64,
    /// Pairs of one raw and one compressed image.
    pub mixed_transport: u64,
    /// Pairs skipped by the model's rate.
    pub skipped_by_rate: u64,
    /// Pairs handed on to be embedded.
    pub admitted: u64,
}

/// Every stage's counts of one embedder run: what its `counts_file` holds, and what
/// `m2v suite` reads to say where frames were lost.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EmbedderCounts {
    /// `raw` or `compressed`.
    pub image_transport: String,
    /// The rate gate (Hz).
    pub rate_hz: f64,
    /// Received, malformed, paired, unpaired, skipped by the rate, admitted.
    pub intake: IntakeCounts,
    /// Admitted pairs dropped by the bounded queue (or left in it at shutdown).
    pub dropped_by_queue: u64,
    /// Embeddings published.
    pub embedded: u64,
    /// Forward passes.
    pub batches: u64,
    /// Pairs whose forward pass or publication failed.
    pub failed: u64,
    /// Faults per cause (undecodable samples included).
    pub faults: std::collections::BTreeMap<String, u64>,
}

/// Pairing, rate gate and conversion of the embedder's input.
#[derive(Debug)]
pub struct Intake {
    pairer: StereoPairer<(Checked, u64)>,
    gate: RateGate,
    max_side: u32,
    resize_to: Option<(u32, u32)>,
    counts: IntakeCounts,
}

impl Intake {
    /// Pairs stamps within `slop_ns`, keeps pairs at `rate_hz` (0: all), refuses images
    /// with a side over `max_side`.
    pub fn new(slop_ns: u64, rate_hz: f64, max_side: u32) -> Self {
        Self {
            pairer: StereoPairer::new(slop_ns, 32),
            gate: RateGate::new(rate_hz),
            max_side,
            resize_to: None,
            counts: IntakeCounts::default(),
        }
    }

    /// Resizes every kept image to `(width, height)` (the network's input, with the one
    /// resize of the project) before handing the pair on, so a queue of HD pairs holds
    /// model-size frames, not decoded HD ones.
    pub fn resize_to(mut self, width: u32, height: u32) -> Self {
        self.resize_to = Some((width, height));
        self
    }

    /// A sample of `side` that did not decode as a message at all (CDR): received and
    /// malformed, as an image that fails its checks.
    pub fn undecodable(&mut self, side: Side) {
        self.counts.received[side.index()] += 1;
        self.counts.malformed[side.index()] += 1;
    }

    /// Changes the pairing slop (the dynamic `slop_s` parameter).
    pub fn set_slop_ns(&mut self, slop_ns: u64) {
        self.pairer.set_slop_ns(slop_ns);
    }

    /// One image of `side` (raw or compressed), arrived at `received_ns` (ns since the
    /// epoch).
    pub fn push(&mut self, side: Side, img: CameraImage, received_ns: u64) -> Intaken {
        let i = side.index();
        self.counts.received[i] += 1;
        if matches!(img, CameraImage::Compressed(_)) {
            self.counts.compressed[i] += 1;
        }
        let stamp_ns = img.stamp_ns();
        let checked = match check_camera_image(img, self.max_side) {
            Ok(c) => c,
            Err(fault) => {
                self.counts.malformed[i] += 1;
                return Intaken::Fault {
                    side: Some(side),
                    stamp_ns,
                    fault,
                };
            }
        };
        let Some(pair) = self.pairer.push(side, stamp_ns, (checked, received_ns)) else {
            return Intaken::Waiting;
        };
        let (l, r) = (&pair.left.0, &pair.right.0);
        let pair_fault = |fault| Intaken::Fault {
            side: None,
            stamp_ns: pair.stamp_ns,
            fault,
        };
        if l.image.transport() != r.image.transport() {
            self.counts.mixed_transport += 1;
            return pair_fault(ImageFault::MixedTransport {
                left: l.image.transport(),
                right: r.image.transport(),
            });
        }
        if l.size != r.size {
            self.counts.size_mismatch += 1;
            return pair_fault(ImageFault::StereoSize {
                left: l.size,
                right: r.size,
            });
        }
        if !self.gate.would_admit(pair.stamp_ns) {
            self.gate.admit(pair.stamp_ns);
            self.counts.skipped_by_rate += 1;
            return Intaken::SkippedByRate;
        }
        let received_ns = pair.left.1.max(pair.right.1);
        // checked on arrival: only the conversion (or the decode) and the resize are left
        let resize_to = self.resize_to;
        let convert = |c: Checked, side: Side| {
            decode_checked(c)
                .and_then(|rgb| match resize_to {
                    Some((w, h)) => resize_rgb(rgb, w, h),
                    None => Ok(rgb),
                })
                .map_err(|f| (side, f))
        };
        let converted = convert(pair.left.0, Side::Left)
            .and_then(|l| Ok((l, convert(pair.right.0, Side::Right)?)));
        match converted {
            Ok((left, right)) => {
                self.gate.admit(pair.stamp_ns);
                self.counts.admitted += 1;
                Intaken::Pair(StereoRgb {
                    stamp_ns: pair.stamp_ns,
                    received_ns,
                    left,
                    right,
                })
            }
            Err((side, fault)) => {
                // the slot stays open: the next pair can take it
                self.gate.pass(pair.stamp_ns);
                self.counts.malformed[side.index()] += 1;
                Intaken::Fault {
                    side: Some(side),
                    stamp_ns: pair.stamp_ns,
                    fault,
                }
            }
        }
    }

    /// The counts so far (the pairer's included).
    pub fn counts(&self) -> IntakeCounts {
        IntakeCounts {
            paired: self.pairer.paired(),
            unpaired: self.pairer.unpaired(),
            ..self.counts
        }
    }
}

/// `rgb` resized to `w x h` with the project's one resize (unchanged at that size).
pub fn resize_rgb(rgb: Rgb, w: u32, h: u32) -> Result<Rgb, ImageFault> {
    if (rgb.width, rgb.height) == (w, h) {
        return Ok(rgb);
    }
    let data = m2v_data::image::resize_rgb8(&rgb.data, rgb.width, rgb.height, w, h)
        .map_err(ImageFault::Layout)?;
    Ok(Rgb {
        data,
        width: w,
        height: h,
        frame_id: rgb.frame_id,
    })
}

/// A camera gone quiet while the other goes on.
#[derive(Debug, Clone, PartialEq)]
pub struct Missing {
    /// The quiet camera.
    pub quiet: Side,
    /// Seconds since its last image (`None`: it never sent one).
    pub quiet_for_s: Option<f64>,
    /// Images the busy camera has sent.
    pub busy_received: u64,
}

/// Watches the arrival times of both cameras.
#[derive(Debug, Clone)]
pub struct CameraWatch {
    missing_after: Duration,
    first_rx: [Option<Instant>; 2],
    last_rx: [Option<Instant>; 2],
    reported: bool,
}

impl CameraWatch {
    /// A camera is missing after `missing_after` without an image while the other sends.
    pub fn new(missing_after: Duration) -> Self {
        Self {
            missing_after,
            first_rx: [None, None],
            last_rx: [None, None],
            reported: false,
        }
    }

    /// An image of `side` arrived at `now`.
    pub fn saw(&mut self, side: Side, now: Instant) {
        self.first_rx[side.index()].get_or_insert(now);
        self.last_rx[side.index()] = Some(now);
    }

    /// A newly missing camera (reported once until both send again): one that sent
    /// nothing for `missing_after`, or that never sent while the other has been sending
    /// for that long.
    pub fn check(&mut self, now: Instant, received: [u64; 2]) -> Option<Missing> {
        let fresh = |t: Option<Instant>| {
            t.is_some_and(|t| now.saturating_duration_since(t) < self.missing_after)
        };
        let [l, r] = [fresh(self.last_rx[0]), fresh(self.last_rx[1])];
        if l && r {
            self.reported = false;
            return None;
        }
        if l == r || self.reported {
            return None;
        }
        let quiet = if l { 1 } else { 0 };
        let quiet_for = self.last_rx[quiet].map(|t| now.saturating_duration_since(t));
        // a camera that never sent: missing once the other has sent for that long
        let waited =
            quiet_for.or(self.first_rx[1 - quiet].map(|t| now.saturating_duration_since(t)));
        if waited.is_none_or(|d| d <= self.missing_after) {
            return None;
        }
        self.reported = true;
        Some(Missing {
            quiet: if quiet == 0 { Side::Left } else { Side::Right },
            quiet_for_s: quiet_for.map(|d| d.as_secs_f64()),
            busy_received: received[1 - quiet],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use motion2vec_msgs::builtin_interfaces::Time;

    use m2v_data::codec::Compress;
    use motion2vec_msgs::sensor_msgs::{CompressedImage, Image};

    fn header(stamp_ns: u64) -> motion2vec_msgs::std_msgs::Header {
        motion2vec_msgs::std_msgs::Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: "camera".into(),
        }
    }

    fn raw(stamp_ns: u64, w: u32, h: u32) -> Image {
        Image::packed(
            header(stamp_ns),
            w,
            h,
            "rgb8",
            vec![7; (w * h * 3) as usize],
        )
        .unwrap()
    }

    fn image(stamp_ns: u64, w: u32, h: u32) -> CameraImage {
        raw(stamp_ns, w, h).into()
    }

    fn compressed(stamp_ns: u64, c: Compress, w: u32, h: u32) -> CameraImage {
        let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i % 200) as u8).collect();
        CameraImage::Compressed(CompressedImage {
            header: header(stamp_ns),
            format: c.format_string().into(),
            data: c.encode(&rgb, w, h).unwrap(),
        })
    }

    #[test]
    fn malformed_images_are_counted_on_arrival_and_sizes_must_agree() {
        let mut intake = Intake::new(0, 0.0, 64);
        let mut bad = raw(5, 4, 2);
        bad.data.truncate(3);
        assert!(matches!(
            intake.push(Side::Left, bad.into(), 0),
            Intaken::Fault {
                side: Some(Side::Left),
                ..
            }
        ));
        assert!(matches!(
            intake.push(Side::Right, image(6, 100, 2), 0),
            Intaken::Fault {
                fault: ImageFault::TooLarge { .. },
                ..
            }
        ));
        assert!(matches!(
            intake.push(Side::Left, image(9, 4, 2), 0),
            Intaken::Waiting
        ));
        assert!(matches!(
            intake.push(Side::Right, image(9, 2, 4), 0),
            Intaken::Fault {
                side: None,
                fault: ImageFault::StereoSize { .. },
                ..
            }
        ));
        assert!(matches!(
            intake.push(Side::Left, image(12, 4, 2), 1),
            Intaken::Waiting
        ));
        let Intaken::Pair(p) = intake.push(Side::Right, image(12, 4, 2), 3) else {
            panic!("a pair")
        };
        assert_eq!((p.stamp_ns, p.received_ns, p.left.data.len()), (12, 3, 24));
        let c = intake.counts();
        assert_eq!(c.received, [3, 3]);
        assert_eq!(c.malformed, [1, 1]);
        assert_eq!((c.paired, c.size_mismatch, c.admitted), (2, 1, 1));
    }

    #[test]
    fn compressed_pairs_are_decoded_only_when_kept_and_bad_ones_counted() {
        let jpeg = Compress::Jpeg { quality: 90 };
        // 30 Hz of JPEG pairs kept at 3 Hz: 3 of 30 decoded
        let mut intake = Intake::new(0, 3.0, 4096);
        let mut pairs = Vec::new();
        for k in 0..30u64 {
            let t = k * 1_000_000_000 / 30;
            intake.push(Side::Left, compressed(t, jpeg, 32, 24), 0);
            if let Intaken::Pair(p) =
                intake.push(Side::Right, compressed(t, Compress::Png, 32, 24), 0)
            {
                pairs.push(p);
            }
        }
        assert_eq!(pairs.len(), 3);
        assert_eq!(pairs[0].left.data.len(), 32 * 24 * 3);
        let c = intake.counts();
        assert_eq!(
            (c.compressed, c.skipped_by_rate, c.admitted),
            ([30, 30], 27, 3)
        );

        let mut intake = Intake::new(0, 0.0, 4096);
        let fault = |i: Intaken| match i {
            Intaken::Fault { fault, .. } => Some(fault.cause()),
            _ => None,
        };
        // an unknown format, a cut stream, a mixed pair: counted, dropped, named
        let CameraImage::Compressed(mut depth) = compressed(1, jpeg, 32, 24) else {
            unreachable!()
        };
        depth.format = "16UC1; compressedDepth png".into();
        assert_eq!(
            fault(intake.push(Side::Left, depth.into(), 0)),
            Some("unknown compressed format")
        );
        let CameraImage::Compressed(mut cut) = compressed(2, jpeg, 256, 192) else {
            unreachable!()
        };
        cut.data.truncate(cut.data.len() * 3 / 4);
        // the header is intact: it pairs, and fails when decoded
        assert!(matches!(
            intake.push(Side::Left, cut.into(), 0),
            Intaken::Waiting
        ));
        assert_eq!(
            fault(intake.push(Side::Right, compressed(2, jpeg, 256, 192), 0)),
            Some("corrupt compressed image")
        );
        let CameraImage::Compressed(mut junk) = compressed(3, jpeg, 32, 24) else {
            unreachable!()
        };
        junk.data = vec![1, 2, 3];
        assert_eq!(
            fault(intake.push(Side::Left, junk.into(), 0)),
            Some("corrupt compressed image")
        );
        intake.push(Side::Left, image(4, 32, 24), 0);
        assert_eq!(
            fault(intake.push(Side::Right, compressed(4, jpeg, 32, 24), 0)),
            Some("one raw and one compressed image")
        );
        // and the stream goes on
        intake.push(Side::Left, compressed(5, jpeg, 32, 24), 0);
        assert!(matches!(
            intake.push(Side::Right, compressed(5, jpeg, 32, 24), 0),
            Intaken::Pair(_)
        ));
        let c = intake.counts();
        assert_eq!((c.malformed, c.mixed_transport, c.admitted), ([3, 0], 1, 1));
    }

    #[test]
    fn a_quiet_camera_is_reported_once_with_whether_it_ever_sent() {
        let t0 = Instant::now();
        let s = |x: f64| t0 + Duration::from_secs_f64(x);
        let mut w = CameraWatch::new(Duration::from_secs(1));
        assert_eq!(w.check(s(0.0), [0, 0]), None);
        w.saw(Side::Left, s(0.1));
        assert_eq!(w.check(s(0.5), [1, 0]), None, "not yet a second");
        w.saw(Side::Left, s(1.5));
        let m = w.check(s(1.6), [2, 0]).unwrap();
        assert_eq!(
            (m.quiet, m.quiet_for_s, m.busy_received),
            (Side::Right, None, 2)
        );
        w.saw(Side::Left, s(1.9));
        assert_eq!(w.check(s(2.0), [3, 0]), None, "reported once");
        w.saw(Side::Right, s(2.1));
        w.saw(Side::Left, s(2.1));
        assert_eq!(w.check(s(2.2), [4, 1]), None);
        w.saw(Side::Left, s(3.5));
        let m = w.check(s(3.6), [5, 1]).unwrap();
        assert_eq!(m.quiet, Side::Right);
        assert!((m.quiet_for_s.unwrap() - 1.5).abs() < 1e-9);
    }
}
