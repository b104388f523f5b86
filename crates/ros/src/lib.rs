//! The ROS 2 layer of Motion2Vec, without libtorch: what every node binary and the bag
//! tools share, over the pure-Rust `ros2-client`.
//!
//! Nodes speak real DDS (RTPS): topic `rt/<name>`, type `pkg::msg::dds_::Type_`, CDR,
//! as ROS 2 does, so ROS 2 tools and nodes see them. By default a participant uses the
//! loopback interface only.
//!
//! - [`rosargs`] and [`params`]: rcl's `--ros-args` grammar, parameter files, declared
//!   and validated parameters; [`setup`]: a node's start (`node_main`), `/rosout` logging
//!   and fault counting;
//! - [`transport`]: DDS contexts, nodes, topic names; [`qos`]: QoS as rclcpp's override
//!   parameters; [`typed`]: typed publishers and subscriptions; [`runtime`]: tokio and
//!   signals;
//! - [`any`], [`play`], [`record`] and [`msgdef`]: any message type as raw CDR, for
//!   `m2v bag play` and `m2v bag record`.
//!
//! The node logic (`m2v-nodes`: stereo pairing, the embedder, the segmenter, the pose
//! decoder) imports none of this; the node binaries wire it to topics.
//!
//! ```
//! use m2v_ros::transport::topic_name;
//! let n = topic_name("/stereo/left/image_raw").unwrap();
//! assert_eq!(n.to_string(), "/stereo/left/image_raw");
//! assert!(topic_name("relative/topic").is_err());
//! ```

pub mod any;
pub mod msgdef;
pub mod params;
pub mod play;
pub mod qos;
pub mod record;
pub mod rosargs;
pub mod runtime;
pub mod setup;
pub mod transport;
pub mod typed;

pub use transport::{DdsConfig, NodeError};
