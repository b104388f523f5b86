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
mod message;
pub mod topics;
mod types;

pub use cdr::CdrError;
pub use message::{MsgError, RosMessage, SCHEMA_SEPARATOR, schema_text};
pub use types::*;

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
