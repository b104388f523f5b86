//! `m2v bag record`: subscribe to topics on DDS and write what arrives to a bag,
//! flushing a chunk at least every second, finishing cleanly on SIGINT/SIGTERM.

use crate::any::{Received, spawn_forwarder};
use crate::transport::{self, DdsConfig, NodeError};
use m2v_bag::{BagWriter, ChannelId, Compression, Qos, WriteConfig};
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
    /// Topics with their ROS types.
    pub topics: Vec<(String, String)>,
    /// Chunk compression.
    pub compression: Compression,
    /// Stop after this long (s); until a signal when `None`.
    pub duration_s: Option<f64>,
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
}

/// Records until `stop` resolves (or `duration_s` passes), then finishes the bag.
pub async fn record(
    cfg: &RecordConfig,
    stop: impl std::future::Future<Output = ()>,
) -> Result<RecordReport, NodeError> {
    let wcfg = WriteConfig {
        compression: cfg.compression,
        flush_interval: Some(Duration::from_secs(1)),
        ..Default::default()
    };
    let is_file = cfg.out.extension().and_then(|e| e.to_str()) == Some("mcap");
    let mut writer = if is_file {
        BagWriter::create_file(&cfg.out, wcfg)?
    } else {
        BagWriter::create_dir(&cfg.out, wcfg)?
    };
    let ctx = transport::context(&cfg.dds)?;
    let mut node = transport::node(&ctx, "bag_recorder")?;
    let spin = transport::spawn_spinner(&mut node)?;

    let (tx, mut rx) = tokio::sync::mpsc::channel::<Received>(4096);
    let mut channels: Vec<(String, ChannelId)> = Vec::new();
    let mut tasks = Vec::new();
    for (i, (topic, type_name)) in cfg.topics.iter().enumerate() {
        let schema = motion2vec_msgs::known_types()
            .into_iter()
            .find(|(n, _)| n == type_name)
            .map(|(_, s)| s)
            .ok_or_else(|| NodeError::UnknownType {
                topic: topic.clone(),
                type_name: type_name.clone(),
            })?;
        let qos = Qos::default();
        channels.push((
            topic.clone(),
            writer.add_topic_raw(topic, type_name, &schema, &[qos])?,
        ));
        tasks.push(spawn_forwarder(
            &mut node,
            i,
            topic,
            type_name,
            crate::qos::TopicQos::from(&qos).to_ros(),
            tx.clone(),
        )?);
    }
    drop(tx);
    log::info!(
        "recording {} topics to {}",
        channels.len(),
        cfg.out.display()
    );

    let mut stop = std::pin::pin!(stop);
    let deadline = cfg
        .duration_s
        .map(|s| tokio::time::Instant::now() + Duration::from_secs_f64(s));
    let mut flush_tick = tokio::time::interval(Duration::from_secs(1));
    let mut dirty = false;
    loop {
        let until_deadline = async {
            match deadline {
                Some(d) => tokio::time::sleep_until(d).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            r = rx.recv() => match r {
                Some(r) => {
                    let (_, ch) = &channels[r.index];
                    writer.write_raw(*ch, r.received_ns, r.source_ns.unwrap_or(r.received_ns), &r.cdr)?;
                    dirty = true;
                }
                None => break,
            },
            _ = flush_tick.tick() => {
                if dirty {
                    writer.flush()?;
                    dirty = false;
                }
            }
            _ = &mut stop => break,
            _ = until_deadline => break,
        }
    }
    for t in &tasks {
        t.abort();
    }
    // what already arrived is written too
    while let Ok(r) = rx.try_recv() {
        let (_, ch) = &channels[r.index];
        writer.write_raw(
            *ch,
            r.received_ns,
            r.source_ns.unwrap_or(r.received_ns),
            &r.cdr,
        )?;
    }
    let recorded = writer.counts().into_iter().collect();
    writer.finish()?;
    spin.abort();
    drop(node);
    Ok(RecordReport {
        recorded,
        out: cfg.out.clone(),
    })
}
