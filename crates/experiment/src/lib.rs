//! The experiments of Motion2Vec (Tanwani et al., "Motion2Vec: Semi-Supervised
//! Representation Learning from Surgical Videos", ICRA 2020, arXiv:2006.00545, Sec. IV)
//! as a library: the sequence models of Table I fitted on saved embeddings (Gaussian HMM
//! and HSMM, linear-chain CRF, k-NN, the biLSTM) and their test trials' prediction CSVs
//! ([`seqmodel`]), scored as `m2v eval` scores them (`m2v_eval::scoring`); and the
//! experiments themselves, each a grid of cells
//! computed once into a resumable output directory ([`cells`]): Table I ([`table1`]),
//! Fig. 5 ([`fraction`]), Table II ([`pose`]) and the figures ([`figures`]). Training and
//! evaluation stay apart: every score is read back from saved embeddings (the `m2v embed`
//! format) and prediction CSVs (`m2v eval`'s input). The `m2v` command line is a thin
//! layer over this crate (`m2v seqmodel`, `m2v eval`, `m2v experiment`).
//!
//! Errors are one [`ExperimentError`]: a cell's failure names the cell
//! ([`ExperimentError::Cell`]), a file's its path.

pub mod cells;
mod error;
pub mod figures;
pub mod fraction;
pub mod pose;
pub mod seqmodel;
pub mod table1;

pub use error::{ExperimentError, Result};
