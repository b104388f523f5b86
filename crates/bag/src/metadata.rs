//! rosbag2's `metadata.yaml` (version 9), also embedded in the MCAP as the
//! `rosbag2` metadata record's `serialized_metadata`.

use crate::Qos;
use serde::{Deserialize, Serialize};

/// The version we write: QoS enums as strings.
pub const ROSBAG2_VERSION: u32 = 9;

/// `{nanoseconds: N}`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Nanoseconds {
    /// Nanoseconds.
    pub nanoseconds: u64,
}

/// `{nanoseconds_since_epoch: N}`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SinceEpoch {
    /// Nanoseconds since the epoch.
    pub nanoseconds_since_epoch: u64,
}

/// One topic of the bag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicMetadata {
    /// Topic name.
    pub name: String,
    /// ROS type, `pkg/msg/Type`.
    #[serde(rename = "type")]
    pub type_name: String,
    /// `cdr`.
    pub serialization_format: String,
    /// A YAML sequence (version 9) or a YAML string (version <= 8).
    #[serde(default)]
    pub offered_qos_profiles: serde_yaml::Value,
    /// RIHS01 hash; empty when not computed.
    #[serde(default)]
    pub type_description_hash: String,
}

impl TopicMetadata {
    /// The QoS profiles, whichever form they were written in.
    pub fn qos(&self) -> Result<Vec<Qos>, String> {
        match &self.offered_qos_profiles {
            serde_yaml::Value::Null => Ok(Vec::new()),
            serde_yaml::Value::String(s) => Qos::parse_yaml(s),
            v => Qos::parse_yaml(&serde_yaml::to_string(v).map_err(|e| e.to_string())?),
        }
    }
}

/// A topic and how many messages it has.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopicWithCount {
    /// The topic.
    pub topic_metadata: TopicMetadata,
    /// Its message count.
    pub message_count: u64,
}

/// One storage file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileInfo {
    /// Path relative to the bag directory.
    pub path: String,
    /// First message.
    pub starting_time: SinceEpoch,
    /// Last minus first message time.
    pub duration: Nanoseconds,
    /// Messages in the file.
    pub message_count: u64,
}

/// The body of `rosbag2_bagfile_information`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagMetadata {
    /// Format version (9).
    pub version: u32,
    /// `mcap`.
    pub storage_identifier: String,
    /// Storage files, relative.
    #[serde(default)]
    pub relative_file_paths: Vec<String>,
    /// Last minus first message time.
    pub duration: Nanoseconds,
    /// First message.
    pub starting_time: SinceEpoch,
    /// All messages.
    pub message_count: u64,
    /// Topics.
    #[serde(default)]
    pub topics_with_message_count: Vec<TopicWithCount>,
    /// Compression of whole files (we compress chunks inside the MCAP instead: empty).
    #[serde(default)]
    pub compression_format: String,
    /// Compression mode (empty).
    #[serde(default)]
    pub compression_mode: String,
    /// Per-file details.
    #[serde(default)]
    pub files: Vec<FileInfo>,
    /// Free-form key/values.
    #[serde(default)]
    pub custom_data: Option<std::collections::BTreeMap<String, String>>,
    /// The ROS distribution that wrote it.
    #[serde(default)]
    pub ros_distro: String,
}

#[derive(Debug, Serialize, Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: BagMetadata,
}

impl BagMetadata {
    /// The `metadata.yaml` file text.
    pub fn to_file_yaml(&self) -> Result<String, serde_yaml::Error> {
        serde_yaml::to_string(&MetadataFile {
            rosbag2_bagfile_information: self.clone(),
        })
    }

    /// The text of the `serialized_metadata` record (without the top-level key).
    pub fn to_record_yaml(&self) -> Result<String, serde_yaml::Error> {
        serde_yaml::to_string(self)
    }

    /// Parses a `metadata.yaml` file.
    pub fn from_file_yaml(text: &str) -> Result<Self, serde_yaml::Error> {
        serde_yaml::from_str::<MetadataFile>(text).map(|f| f.rosbag2_bagfile_information)
    }

    /// The metadata of one storage file `path` holding `topics` (each topic's name, type,
    /// serialisation format, offered QoS and message count) between `start_ns` and
    /// `end_ns`, written by `ros_distro`. The message count is the topics' sum.
    pub fn single_file(
        path: &str,
        start_ns: u64,
        end_ns: u64,
        topics: impl IntoIterator<Item = (String, String, String, Vec<crate::Qos>, u64)>,
        ros_distro: String,
    ) -> BagMetadata {
        let topics_with_message_count: Vec<TopicWithCount> = topics
            .into_iter()
            .map(
                |(name, type_name, serialization_format, qos, message_count)| TopicWithCount {
                    topic_metadata: TopicMetadata {
                        name,
                        type_name,
                        serialization_format,
                        offered_qos_profiles: serde_yaml::to_value(&qos)
                            .unwrap_or(serde_yaml::Value::Null),
                        type_description_hash: String::new(),
                    },
                    message_count,
                },
            )
            .collect();
        let total = topics_with_message_count
            .iter()
            .map(|t| t.message_count)
            .sum();
        let starting_time = SinceEpoch {
            nanoseconds_since_epoch: start_ns,
        };
        let duration = Nanoseconds {
            nanoseconds: end_ns.saturating_sub(start_ns),
        };
        BagMetadata {
            version: ROSBAG2_VERSION,
            storage_identifier: "mcap".into(),
            relative_file_paths: vec![path.to_owned()],
            duration,
            starting_time,
            message_count: total,
            topics_with_message_count,
            compression_format: String::new(),
            compression_mode: String::new(),
            files: vec![FileInfo {
                path: path.to_owned(),
                starting_time,
                duration,
                message_count: total,
            }],
            custom_data: None,
            ros_distro,
        }
    }

    /// The metadata of a split bag from that of its storage files, in order: each
    /// `(relative path, metadata of that file alone)`. Files, paths and message counts
    /// are concatenated and summed, the time range spans them all, and each topic
    /// keeps the first file's type and QoS. `None` for no files.
    pub fn merge(parts: &[(String, BagMetadata)]) -> Option<BagMetadata> {
        let (_, first) = parts.first()?;
        let mut out = first.clone();
        out.relative_file_paths = parts.iter().map(|(p, _)| p.clone()).collect();
        out.files = Vec::new();
        out.topics_with_message_count = Vec::new();
        let mut start = u64::MAX;
        let mut end = 0u64;
        for (path, md) in parts {
            let s = md.starting_time.nanoseconds_since_epoch;
            if md.message_count > 0 {
                start = start.min(s);
                end = end.max(s.saturating_add(md.duration.nanoseconds));
            }
            out.files.push(FileInfo {
                path: path.clone(),
                starting_time: md.starting_time,
                duration: md.duration,
                message_count: md.message_count,
            });
            for t in &md.topics_with_message_count {
                match out
                    .topics_with_message_count
                    .iter_mut()
                    .find(|o| o.topic_metadata.name == t.topic_metadata.name)
                {
                    Some(o) => o.message_count += t.message_count,
                    None => out.topics_with_message_count.push(t.clone()),
                }
            }
        }
        if start == u64::MAX {
            start = first.starting_time.nanoseconds_since_epoch;
            end = start;
        }
        out.message_count = parts.iter().map(|(_, m)| m.message_count).sum();
        out.starting_time = SinceEpoch {
            nanoseconds_since_epoch: start,
        };
        out.duration = Nanoseconds {
            nanoseconds: end - start,
        };
        Some(out)
    }

    /// Parses a `serialized_metadata` record (with or without the top-level key).
    pub fn from_record_yaml(text: &str) -> Result<Self, serde_yaml::Error> {
        Self::from_file_yaml(text).or_else(|_| serde_yaml::from_str(text))
    }
}
