//! ROS 2 transport of the Motion2Vec suite, over the pure-Rust `ros2-client`.
//!
//! Nodes speak real DDS (RTPS): topic `rt/<name>`, type
//! `pkg::msg::dds_::Type_`, CDR, as ROS 2 does, so ROS 2 tools and nodes see
//! them. By default a participant uses the loopback interface only (set
//! [`DdsConfig::loopback_only`] to false, or `--dds-network all` on the command
//! line, to reach other hosts).
//!
//! The logic of the nodes lives in plain library code elsewhere; this crate is
//! the adapter: [`transport`] (contexts, nodes, QoS), [`any`] (publishers and
//! subscriptions for any message type of the suite, chosen at run time by type
//! name), and the bag [`play`]er and [`record`]er behind `m2v bag play/record`.

pub mod any;
pub mod play;
pub mod record;
pub mod transport;

pub use transport::{DdsConfig, NodeError};
