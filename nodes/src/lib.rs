//! The Motion2Vec ROS 2 suite over the pure-Rust `ros2-client`: the embedder, segmenter
//! and pose nodes (`src/bin/`), their transport-free logic, and the bag player and
//! recorder behind `m2v bag play/record`.
//!
//! Nodes speak real DDS (RTPS): topic `rt/<name>`, type `pkg::msg::dds_::Type_`, CDR,
//! as ROS 2 does, so ROS 2 tools and nodes see them. By default a participant uses the
//! loopback interface only.
//!
//! The logic takes messages in and gives messages out, with no transport inside, so
//! node, replay and tests drive the same code:
//! - [`stereo`]: pairing left and right images by stamp (exact or within a slop) and
//!   subsampling to the model's rate;
//! - [`embedder`]: image checks, the bounded pair queue, the embedding network;
//! - [`segmenter`]: the online biLSTM over the embedding stream, resets on gaps;
//! - [`pose`]: decoded poses through the IK to CRTK joint commands.
//!
//! The adapters: [`setup`] (ROS arguments, [`params`], DDS, `/rosout`), [`typed`]
//! publishers and subscriptions, [`qos`], [`runtime`], [`transport`]; [`any`], [`play`]
//! and [`record`] for bags.
//!
//! ```
//! use m2v_nodes::stereo::{RateGate, Side, StereoPairer};
//! let mut pairer = StereoPairer::new(0, 8);
//! let mut gate = RateGate::new(3.0);
//! let mut kept = Vec::new();
//! for frame in 0..30u64 {
//!     let stamp_ns = frame * 1_000_000_000 / 30;
//!     assert!(pairer.push(Side::Left, stamp_ns, frame).is_none());
//!     if let Some(pair) = pairer.push(Side::Right, stamp_ns, frame) {
//!         if gate.admit(pair.stamp_ns) {
//!             kept.push(pair.left);
//!         }
//!     }
//! }
//! assert_eq!(kept, [0, 10, 20]);
//! ```

pub mod any;
pub mod embedder;
pub mod msgdef;
pub mod params;
pub mod play;
pub mod pose;
pub mod qos;
pub mod record;
pub mod rosargs;
pub mod runtime;
pub mod segmenter;
pub mod setup;
pub mod stereo;
pub mod transport;
pub mod typed;

pub use transport::{DdsConfig, NodeError};
