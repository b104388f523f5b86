//! `motion2vec_msgs` and the standard ROS 2 messages the Motion2Vec suite uses.
//!
//! Every type is a plain serde struct (what `ros2-client` publishes and
//! subscribes) that also implements [`RosMessage`]: it knows its ROS type name,
//! its full `ros2msg` schema text (the form MCAP bags embed), and encodes to and
//! decodes from a CDR payload with the 4-byte encapsulation header.
//!
//! ```
//! use motion2vec_msgs::{RosMessage, builtin_interfaces::Time, std_msgs::Header,
//!                       motion2vec::Embedding};
//!
//! let e = Embedding {
//!     header: Header { stamp: Time::from_nanos(1_500_000_000), frame_id: "left".into() },
//!     frame_index: 4,
//!     model_id: "3f2a".into(),
//!     vector: vec![0.6, 0.8],
//! };
//! let payload = e.encode_cdr()?;
//! assert_eq!(&payload[..4], &[0, 1, 0, 0]);
//! assert_eq!(Embedding::decode_cdr(&payload)?, e);
//! assert_eq!(Embedding::TYPE_NAME, "motion2vec_msgs/msg/Embedding");
//! assert!(Embedding::schema_text().contains("MSG: builtin_interfaces/Time"));
//! # Ok::<(), motion2vec_msgs::MsgError>(())
//! ```

pub mod cdr;
pub mod topics;
mod types;

pub use cdr::CdrError;
pub use types::*;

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

/// The suite's message types, the one table of them: expands `$callback! { Variant =>
/// path::Type, ... }` (the variant names are the type names). [`known_types`], the bag
/// tools' any-type publishers (`m2v_ros::any`) and the round-trip test all expand it, so
/// a type added here is known everywhere.
#[macro_export]
macro_rules! with_message_types {
    ($callback:ident) => {
        $callback! {
            Time => $crate::builtin_interfaces::Time,
            Header => $crate::std_msgs::Header,
            String => $crate::std_msgs::String,
            Clock => $crate::rosgraph_msgs::Clock,
            Image => $crate::sensor_msgs::Image,
            CompressedImage => $crate::sensor_msgs::CompressedImage,
            JointState => $crate::sensor_msgs::JointState,
            Point => $crate::geometry_msgs::Point,
            Quaternion => $crate::geometry_msgs::Quaternion,
            Pose => $crate::geometry_msgs::Pose,
            PoseStamped => $crate::geometry_msgs::PoseStamped,
            Embedding => $crate::motion2vec::Embedding,
            Segment => $crate::motion2vec::Segment,
        }
    };
}

/// Every message type of the suite by ROS type name, with its schema text:
/// what a bag writer registers and what `m2v bag info` can decode.
pub fn known_types() -> Vec<(&'static str, String)> {
    macro_rules! all {
        ($($v:ident => $t:ty),* $(,)?) => { vec![$((<$t>::TYPE_NAME, <$t>::schema_text())),*] };
    }
    with_message_types!(all)
}
