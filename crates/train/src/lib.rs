//! Training Motion2Vec on tch (libtorch): Tanwani et al., "Motion2Vec: Semi-Supervised
//! Representation Learning from Surgical Videos", ICRA 2020. What a model *is* and how
//! it runs is `m2v-model`; this crate makes one.
//!
//! One file per building block:
//! - [`losses`]: triplet (the paper's), N-pairs, svTCN, TCC, and M2V-T (Table I);
//! - [`sampling`] and [`augment`]: what a batch holds;
//! - [`train`]: the embedding loop (Sec. III-A), [`optim`]: AdamW whose state is
//!   checkpointed, [`knn`]: the nearest-neighbour score each epoch reports;
//! - [`sequences`] and [`seqtrain`]: the biLSTM segmenter on embedded trials (Sec. III-B);
//! - [`posetrain`]: pose imitation (Sec. III-D);
//! - [`pipeline`]: `m2v train`'s stages with the semi-supervised rounds (Sec. III-C),
//!   [`crossfit`]: `m2v train --crossfit K`'s members;
//! - [`bench`]: `m2v learn bench`.
//!
//! ```
//! use m2v_train::losses::{Triplets, triplet::triplet_loss};
//! use tch::Tensor;
//!
//! // one triplet whose negative is farther than its positive by more than the margin
//! let e = Tensor::from_slice(&[0.0f32, 0.0, 0.1, 0.0, 2.0, 0.0]).view([3, 2]);
//! let t = Triplets { anchor: vec![0], positive: vec![1], negative: vec![2] };
//! let loss = triplet_loss(&e, &t, 0.2)?;
//! assert!(loss.double_value(&[]).abs() < 1e-6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod augment;
pub mod bench;
pub mod error;
pub mod knn;
pub mod losses;
pub mod optim;
pub mod pipeline;
pub mod posetrain;
pub mod sampling;
pub mod seqtrain;
pub mod sequences;
pub mod train;

pub use error::{Result, TrainError};
