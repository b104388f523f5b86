//! The logic of the Motion2Vec nodes, without any transport: this crate depends on no
//! DDS crate (neither ros2-client, rustdds nor the ROS layer `m2v-ros`; the architecture
//! test checks its dependency tree), as in openrr's `arci`. The node binaries
//! (`m2v-nodes`) and the suite (`m2v-suite`) drive it.
//!
//! The logic takes messages in and gives messages out, so node, replay and tests drive
//! the same code:
//! - [`stereo`]: pairing left and right images by stamp (exact or within a slop) and
//!   subsampling to the model's rate;
//! - [`intake`]: the embedder's input: checks on arrival, pairing, the rate gate, and
//!   conversion of the kept pairs only; a watch over quiet cameras;
//! - [`embedder`]: image checks, the bounded pair queue, the embedding network;
//! - [`segmenter`]: the online biLSTM over the embedding stream, resets on gaps;
//! - [`pose`]: decoded poses through the IK to CRTK joint commands.
//!
//! The binaries (`m2v-nodes`) wire them to topics through `m2v-ros` (ROS arguments,
//! parameters, DDS, `/rosout`, typed pub/sub) and declare each node's parameters.
//!
//! ```
//! use m2v_node_logic::stereo::{RateGate, Side, StereoPairer};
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

pub mod embedder;
pub mod intake;
pub mod pose;
pub mod segmenter;
pub mod stereo;

/// Errors of the node logic, naming the model directory or the message.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CoreError {
    /// A model directory that does not fit the node.
    #[error("model {dir}: {detail}")]
    Model {
        /// The model directory.
        dir: String,
        /// What does not fit.
        detail: String,
    },
    /// A message the node cannot use (counted and dropped by the node).
    #[error("{what}: {detail}")]
    Input {
        /// The message or field.
        what: String,
        /// Why.
        detail: String,
    },
    /// The learning core (inference) failed.
    #[error(transparent)]
    Learn(#[from] m2v_model::ModelError),
}
