//! The harness `m2v suite-bench` and its soak share: a stream of synthetic stereo pairs
//! (raw, or JPEG encoded before it starts), the cameras that publish it, and the DDS
//! participant, node and spinner that watch the nodes under test.

use crate::error::{Result, SuiteError};
use crate::suite::{NodeProc, wait_ready};
use m2v_data::bench::endoscope_frame;
use m2v_data::codec::Compress;
use m2v_ros::qos::TopicQos;
use m2v_ros::transport::{self, DdsConfig};
use m2v_ros::typed::TypedPublisher;
use motion2vec_msgs::builtin_interfaces::Time;
use motion2vec_msgs::sensor_msgs::{CompressedImage, Image};
use motion2vec_msgs::std_msgs::Header;
use motion2vec_msgs::topics;
use std::time::{Duration, Instant};

/// JPEG quality of the compressed stream (as common camera drivers).
pub(crate) const JPEG_QUALITY: u8 = 90;

/// One stereo frame of the benchmark's stream, raw and (for `compressed`) as JPEG.
pub(crate) struct StreamFrame {
    pub(crate) raw: [Vec<u8>; 2],
    pub(crate) jpeg: Option<[Vec<u8>; 2]>,
}

/// The 8 stereo frames the benchmark streams in a loop, encoded before it starts.
pub(crate) struct Stream {
    frames: Vec<StreamFrame>,
}

impl Stream {
    pub(crate) fn new(w: u32, h: u32, compressed: bool) -> Result<Self> {
        let jpeg = Compress::Jpeg {
            quality: JPEG_QUALITY,
        };
        let frames = (0..8u64)
            .map(|k| {
                let raw = [
                    endoscope_frame(w, h, k, false),
                    endoscope_frame(w, h, k, true),
                ];
                let jpeg = if compressed {
                    Some([jpeg.encode(&raw[0], w, h)?, jpeg.encode(&raw[1], w, h)?])
                } else {
                    None
                };
                Ok(StreamFrame { raw, jpeg })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { frames })
    }

    pub(crate) fn frame(&self, k: u64) -> &StreamFrame {
        &self.frames[(k % self.frames.len() as u64) as usize]
    }

    pub(crate) fn jpeg_bytes(&self) -> Option<u64> {
        let sizes: Vec<u64> = self
            .frames
            .iter()
            .filter_map(|f| f.jpeg.as_ref())
            .flat_map(|j| j.iter().map(|b| b.len() as u64))
            .collect();
        (!sizes.is_empty()).then(|| sizes.iter().sum::<u64>() / sizes.len() as u64)
    }
}

/// The two camera publishers of one transport.
pub(crate) enum Cameras {
    Raw([TypedPublisher<Image>; 2]),
    Compressed([TypedPublisher<CompressedImage>; 2]),
}

impl Cameras {
    pub(crate) fn new(
        node: &mut ros2_client::Node,
        compressed: bool,
        q: &TopicQos,
    ) -> Result<Self> {
        let [l, r] = [topics::LEFT_IMAGE, topics::RIGHT_IMAGE];
        Ok(if compressed {
            Self::Compressed([
                TypedPublisher::new(node, &topics::compressed(l), q)?,
                TypedPublisher::new(node, &topics::compressed(r), q)?,
            ])
        } else {
            Self::Raw([
                TypedPublisher::new(node, l, q)?,
                TypedPublisher::new(node, r, q)?,
            ])
        })
    }

    fn subscribed(&self, node: &ros2_client::Node) -> bool {
        match self {
            Self::Raw(p) => p.iter().all(|p| p.subscription_count(node) > 0),
            Self::Compressed(p) => p.iter().all(|p| p.subscription_count(node) > 0),
        }
    }

    /// Waits (30 s at most) until the embedder subscribes to both cameras.
    pub(crate) async fn wait_subscribed(&self, node: &ros2_client::Node) -> Result<()> {
        let t0 = Instant::now();
        while !self.subscribed(node) {
            if t0.elapsed() >= Duration::from_secs(30) {
                return Err(SuiteError::Node {
                    node: "embedder",
                    detail: "did not subscribe to the images within 30 s".into(),
                });
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        Ok(())
    }

    pub(crate) fn publish(&self, f: &StreamFrame, stamp_ns: u64, w: u32, h: u32) -> Result<()> {
        let frames = [topics::LEFT_OPTICAL_FRAME, topics::RIGHT_OPTICAL_FRAME];
        let header = |i: usize| Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: frames[i].into(),
        };
        for i in 0..2 {
            match (self, &f.jpeg) {
                (Self::Compressed(p), Some(j)) => p[i].publish(CompressedImage {
                    header: header(i),
                    format: Compress::Jpeg {
                        quality: JPEG_QUALITY,
                    }
                    .format_string()
                    .into(),
                    data: j[i].clone(),
                }),
                (Self::Raw(p), _) => p[i].publish(Image {
                    header: header(i),
                    height: h,
                    width: w,
                    encoding: "rgb8".into(),
                    is_bigendian: 0,
                    step: w * 3,
                    data: f.raw[i].clone(),
                }),
                (Self::Compressed(_), None) => {
                    return Err(SuiteError::Publish("no JPEG frames encoded".into()));
                }
            }?;
        }
        Ok(())
    }
}

/// This process's side of a run: a DDS participant on the run's domain (loopback), a
/// node with its spinner, and the two cameras.
pub(crate) struct Harness {
    pub(crate) node: ros2_client::Node,
    pub(crate) cams: Cameras,
    _spin: tokio::task::JoinHandle<()>,
    _ctx: ros2_client::Context,
}

impl Harness {
    /// Joins `domain_id` as node `name` with the cameras of one transport.
    pub(crate) fn open(domain_id: u16, name: &str, compressed: bool) -> Result<Self> {
        let dds = DdsConfig {
            domain_id,
            loopback_only: true,
        };
        let ctx = transport::context(&dds)?;
        let mut node = transport::node(&ctx, name)?;
        let spin = transport::spawn_spinner(&mut node)?;
        let cams = Cameras::new(&mut node, compressed, &TopicQos::default())?;
        Ok(Self {
            node,
            cams,
            _spin: spin,
            _ctx: ctx,
        })
    }

    /// Waits until the nodes are ready and the embedder hears both cameras, then lets
    /// discovery settle for `settle`.
    pub(crate) async fn ready(&self, nodes: &mut [NodeProc], settle: Duration) -> Result<()> {
        wait_ready(nodes).await?;
        self.cams.wait_subscribed(&self.node).await?;
        tokio::time::sleep(settle).await;
        Ok(())
    }
}

/// The publishing clock: the next tick one period after the last, or now when behind.
pub(crate) fn advance(next: &mut tokio::time::Instant, period: Duration) {
    *next += period;
    let now = tokio::time::Instant::now();
    if *next < now {
        *next = now;
    }
}
