//! What every message type is ([`RosMessage`]) and how encoding one fails ([`MsgError`]).

use crate::cdr::{self, CdrError};
use serde::{Serialize, de::DeserializeOwned};

/// The line that separates definitions in a `ros2msg` schema: 80 `=`.
pub const SCHEMA_SEPARATOR: &str =
    "================================================================================";

/// A failure to encode or decode a message, naming its ROS type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MsgError {
    /// The CDR payload is malformed (truncated, corrupt, wrong header) or the value unencodable.
    #[error("{type_name}: {source}")]
    Cdr {
        /// The ROS type, e.g. `sensor_msgs/msg/Image`.
        type_name: &'static str,
        /// What went wrong, with the byte offset.
        source: CdrError,
    },
    /// A message decoded but its fields disagree (for example image data of the wrong size).
    #[error("{type_name}: field `{field}`: {detail}")]
    Field {
        /// The ROS type.
        type_name: &'static str,
        /// The field at fault.
        field: &'static str,
        /// What is wrong with it.
        detail: String,
    },
}

/// A message type as ROS 2 knows it.
pub trait RosMessage: Serialize + DeserializeOwned + Sized {
    /// Package, e.g. `sensor_msgs`.
    const PACKAGE: &'static str;
    /// Type name within the package, e.g. `Image`.
    const NAME: &'static str;
    /// Full ROS 2 type name, e.g. `sensor_msgs/msg/Image`.
    const TYPE_NAME: &'static str;
    /// The `.msg` text of this type alone.
    const DEFINITION: &'static str;
    /// Every type this one uses (directly or not), depth first in order of first use,
    /// as (`pkg/Type`, `.msg` text).
    const DEPENDENCIES: &'static [(&'static str, &'static str)];

    /// The `ros2msg` schema text: the root definition, then each dependency after
    /// a line of 80 `=` and a line `MSG: pkg/Type`, as rosbag2 writes it.
    fn schema_text() -> String {
        schema_text(Self::DEFINITION, Self::DEPENDENCIES)
    }

    /// The DDS type name ROS 2 uses: `sensor_msgs::msg::dds_::Image_`.
    fn dds_type_name() -> String {
        format!("{}::msg::dds_::{}_", Self::PACKAGE, Self::NAME)
    }

    /// Encodes as a CDR payload with the `00 01 00 00` header.
    fn encode_cdr(&self) -> Result<Vec<u8>, MsgError> {
        cdr::to_vec(self).map_err(|source| MsgError::Cdr {
            type_name: Self::TYPE_NAME,
            source,
        })
    }

    /// Encodes into `buf` (cleared first), reusing its allocation.
    fn encode_cdr_into(&self, buf: &mut Vec<u8>) -> Result<(), MsgError> {
        buf.clear();
        cdr::to_writer(self, buf).map_err(|source| MsgError::Cdr {
            type_name: Self::TYPE_NAME,
            source,
        })
    }

    /// Decodes a CDR payload; errors name the type and the byte offset.
    fn decode_cdr(payload: &[u8]) -> Result<Self, MsgError> {
        cdr::from_slice(payload).map_err(|source| MsgError::Cdr {
            type_name: Self::TYPE_NAME,
            source,
        })
    }
}

/// Joins a root definition and its dependencies into `ros2msg` schema text.
pub fn schema_text(root: &str, deps: &[(&str, &str)]) -> String {
    let mut s =
        String::with_capacity(root.len() + deps.iter().map(|d| d.1.len() + 100).sum::<usize>());
    s.push_str(root.trim_end());
    s.push('\n');
    for (name, text) in deps {
        s.push_str(SCHEMA_SEPARATOR);
        s.push('\n');
        s.push_str("MSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(text.trim_end());
        s.push('\n');
    }
    s
}
