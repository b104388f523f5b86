//! `m2v bag record`: subscribe to topics on DDS and write what arrives to a bag,
//! flushing a chunk at least every second, finishing cleanly on SIGINT/SIGTERM.
//!
//! The suite's types are recorded through their serde structs; any other type is
//! recorded byte for byte as the publisher serialised it (as `ros2 bag record` does),
//! with its definition from `share/<pkg>/msg/` under `AMENT_PREFIX_PATH` when there is
//! one. A topic given without a type takes the type the DDS graph announces for it,
//! and is subscribed as soon as a publisher of it is discovered.

use crate::any::{Received, discovered_type, spawn_forwarder, spawn_raw_forwarder};
use crate::transport::{self, DdsConfig, NodeError};
use m2v_bag::{BagWriter, ChannelId, Compression, Qos, SplitLimits, WriteConfig};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

/// The type a topic of the suite carries (DESIGN.md's topic table), for `record`
/// without an explicit `topic:type`.
pub fn known_topic_type(topic: &str) -> Option<&'static str> {
    use motion2vec_msgs::topics as t;
    Some(match topic {
        t::LEFT_IMAGE | t::RIGHT_IMAGE => "sensor_msgs/msg/Image",
        t::EMBEDDING => "motion2vec_msgs/msg/Embedding",
        t::SEGMENT | t::GESTURE => "motion2vec_msgs/msg/Segment",
        t::SEGMENT_NAME => "std_msgs/msg/String",
        t::JOINT_STATES => "sensor_msgs/msg/JointState",
        "/clock" => "rosgraph_msgs/msg/Clock",
        _ if topic.ends_with("/servo_cp") || topic.ends_with("/measured_cp") => {
            "geometry_msgs/msg/PoseStamped"
        }
        _ if topic.ends_with("/servo_jp") || topic.ends_with("/measured_js") => {
            "sensor_msgs/msg/JointState"
        }
        _ => return None,
    })
}

/// What to record.
#[derive(Debug, Clone)]
pub struct RecordConfig {
    /// Output: `*.mcap` for a bare file, anything else a rosbag2 directory. Never overwritten.
    pub out: PathBuf,
    /// Topics with their ROS types; `None`: the type the DDS graph announces.
    pub topics: Vec<(String, Option<String>)>,
    /// Chunk compression.
    pub compression: Compression,
    /// Stop after this long (s); until a signal when `None`.
    pub duration_s: Option<f64>,
    /// Split a directory bag into several storage files (rosbag2's `--max-bag-size`,
    /// `--max-bag-duration`).
    pub split: SplitLimits,
    /// DDS domain and interfaces.
    pub dds: DdsConfig,
}

/// What was recorded.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordReport {
    /// Messages written per topic.
    pub recorded: BTreeMap<String, u64>,
    /// Where the bag is.
    pub out: PathBuf,
    /// Its storage files, in order.
    pub files: Vec<PathBuf>,
    /// Topics recorded as raw CDR (types the suite does not define), with their types.
    pub raw: BTreeMap<String, String>,
    /// Topics never seen on the DDS graph (given without a type): nothing recorded.
    pub undiscovered: Vec<String>,
}

/// The schema text for `type_name`: ours, or the `.msg` files under
/// `AMENT_PREFIX_PATH`, or empty (with a warning) when neither has it.
fn schema_for(topic: &str, type_name: &str) -> String {
    if let Some((_, s)) = motion2vec_msgs::known_types()
        .into_iter()
        .find(|(n, _)| *n == type_name)
    {
        return s;
    }
    match crate::msgdef::definition_from_env(type_name) {
        Ok(s) => s,
        Err(e) => {
            log::warn!(
                "{topic}: {e}: its messages are recorded byte for byte, but the bag has no definition of {type_name} (readers such as rosbags need one)"
            );
            String::new()
        }
    }
}

/// Records until `stop` resolves (or `duration_s` passes), then finishes the bag.
pub async fn record(
    cfg: &RecordConfig,
    stop: impl std::future::Future<Output = ()>,
) -> Result<RecordReport, NodeError> {
    let wcfg = WriteConfig {
        compression: cfg.compression,
        flush_interval: Some(Duration::from_secs(1)),
        split: cfg.split,
        ..Default::default()
    };
    let writer = BagWriter::create(&cfg.out, wcfg)?;
    let ctx = transport::context(&cfg.dds)?;
    let mut node = transport::node(&ctx, "bag_recorder")?;
    let spin = transport::spawn_spinner(&mut node)?;
    let (tx, mut rx) = tokio::sync::mpsc::channel::<Received>(4096);
    let mut r = Recorder {
        cfg,
        ctx: &ctx,
        node: &mut node,
        writer,
        tx,
        channels: vec![None; cfg.topics.len()],
        failed: vec![false; cfg.topics.len()],
        raw: BTreeMap::new(),
        tasks: Vec::new(),
        write_error: None,
    };
    for (i, (_, ty)) in cfg.topics.iter().enumerate() {
        if let Some(ty) = ty {
            r.channels[i] = Some(r.start(i, ty)?);
        }
    }
    log::info!(
        "recording {} topics to {}",
        cfg.topics.len(),
        cfg.out.display()
    );
    r.run(&mut rx, stop).await;
    for t in &r.tasks {
        t.abort();
    }
    // what already arrived is written too
    while let Ok(m) = rx.try_recv() {
        if r.write_error.is_some() {
            break;
        }
        r.write(&m);
    }
    let report = r.finish();
    spin.abort();
    drop(node);
    report
}

/// A recording in progress: the bag being written and a forwarder per subscribed topic.
struct Recorder<'a> {
    cfg: &'a RecordConfig,
    ctx: &'a ros2_client::Context,
    node: &'a mut ros2_client::Node,
    writer: BagWriter<m2v_bag::FileOut>,
    tx: tokio::sync::mpsc::Sender<Received>,
    /// The bag channel of each configured topic, once subscribed.
    channels: Vec<Option<ChannelId>>,
    /// Topics whose discovered type could not be recorded.
    failed: Vec<bool>,
    /// Topics recorded as raw CDR, with their types.
    raw: BTreeMap<String, String>,
    tasks: Vec<tokio::task::JoinHandle<()>>,
    /// The first write error: the bag is finished with what was written, then it is reported.
    write_error: Option<m2v_bag::BagError>,
}

impl Recorder<'_> {
    /// Subscribes topic `i` as `type_name` and adds its bag channel.
    fn start(&mut self, i: usize, type_name: &str) -> Result<ChannelId, NodeError> {
        let qos = Qos::default();
        let ros_qos = crate::qos::TopicQos::from(&qos).to_ros();
        let topic = &self.cfg.topics[i].0;
        let schema = schema_for(topic, type_name);
        let ch = self
            .writer
            .add_topic_raw(topic, type_name, &schema, &[qos])?;
        let known = motion2vec_msgs::known_types()
            .iter()
            .any(|(n, _)| *n == type_name);
        let tx = self.tx.clone();
        let node = &mut *self.node;
        let task = if known {
            spawn_forwarder(node, i, topic, type_name, ros_qos, tx)?
        } else {
            self.raw.insert(topic.clone(), type_name.to_owned());
            spawn_raw_forwarder(self.ctx, node, i, topic, type_name, ros_qos, tx)?
        };
        self.tasks.push(task);
        log::info!("{topic}: recording {type_name}");
        Ok(ch)
    }

    /// Subscribes every untyped topic whose type the DDS graph now announces; a topic
    /// that cannot be recorded does not end the recording.
    fn discover(&mut self) {
        for i in 0..self.channels.len() {
            if self.channels[i].is_some() || self.failed[i] {
                continue;
            }
            let topic = &self.cfg.topics[i].0;
            let Some(ty) = discovered_type(self.ctx, topic) else {
                continue;
            };
            match self.start(i, &ty) {
                Ok(c) => self.channels[i] = Some(c),
                Err(e) => {
                    log::error!("{}: {ty}: {e}: not recorded", self.cfg.topics[i].0);
                    self.failed[i] = true;
                }
            }
        }
    }

    fn undiscovered(&self) -> bool {
        self.channels
            .iter()
            .zip(&self.failed)
            .any(|(c, f)| c.is_none() && !f)
    }

    /// Writes one received message; the first error is kept and reported at the end.
    /// Returns whether it was written.
    fn write(&mut self, r: &Received) -> bool {
        let Some(ch) = self.channels[r.index] else {
            return false;
        };
        let publish_ns = r.source_ns.unwrap_or(r.received_ns);
        match self.writer.write_raw(ch, r.received_ns, publish_ns, &r.cdr) {
            Ok(()) => true,
            Err(e) => {
                self.write_error = Some(e);
                false
            }
        }
    }

    /// Writes what arrives until `stop`, the duration, the end of the channel or a
    /// write error; flushes every second when something was written.
    async fn run(
        &mut self,
        rx: &mut tokio::sync::mpsc::Receiver<Received>,
        stop: impl std::future::Future<Output = ()>,
    ) {
        let mut stop = std::pin::pin!(stop);
        let deadline = self
            .cfg
            .duration_s
            .map(|s| tokio::time::Instant::now() + Duration::from_secs_f64(s));
        let mut flush_tick = tokio::time::interval(Duration::from_secs(1));
        let mut discovery_tick = tokio::time::interval(Duration::from_millis(100));
        let mut dirty = false;
        loop {
            let until_deadline = async {
                match deadline {
                    Some(d) => tokio::time::sleep_until(d).await,
                    None => std::future::pending().await,
                }
            };
            let undiscovered = self.undiscovered();
            tokio::select! {
                r = rx.recv() => {
                    let Some(r) = r else { break };
                    dirty |= self.write(&r);
                    if self.write_error.is_some() {
                        break;
                    }
                }
                _ = discovery_tick.tick(), if undiscovered => self.discover(),
                _ = flush_tick.tick() => {
                    if dirty {
                        if let Err(e) = self.writer.flush() {
                            self.write_error = Some(e);
                            break;
                        }
                        dirty = false;
                    }
                }
                _ = &mut stop => break,
                _ = until_deadline => break,
            }
        }
    }

    /// Finishes the bag (also after a write error, which is then returned).
    fn finish(self) -> Result<RecordReport, NodeError> {
        let undiscovered: Vec<String> = self
            .cfg
            .topics
            .iter()
            .zip(&self.channels)
            .filter(|(_, c)| c.is_none())
            .map(|((t, _), _)| t.clone())
            .collect();
        for t in &undiscovered {
            log::warn!("{t}: no publisher was discovered: nothing recorded");
        }
        let recorded = self.writer.counts().into_iter().collect();
        let files = self.writer.finish()?.mcap_paths;
        if let Some(e) = self.write_error {
            return Err(e.into());
        }
        Ok(RecordReport {
            recorded,
            out: self.cfg.out.clone(),
            files,
            raw: self.raw,
            undiscovered,
        })
    }
}
