//! The Motion2Vec suite as one job, over the node binaries of `m2v-nodes`:
//! - [`suite`]: the three nodes as processes with a bag player, a monitor and a recorder
//!   (`m2v suite`, `m2v demo`);
//! - [`bench`] and [`soak`]: their throughput and their long-run behaviour
//!   (`m2v suite-bench [--soak S]`);
//! - [`offline`]: a bag's stereo pairs read as the embedder pairs them, without DDS
//!   (`m2v predict --bag`).

pub mod bench;
mod error;
mod harness;
pub mod offline;
pub mod soak;
pub mod suite;

pub use error::{Result, SuiteError};
