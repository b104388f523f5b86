//! Evaluation without a network, for any embedding or prediction: the field's
//! segmentation metrics ([`metrics`], MS-TCN's eval.py semantics), pose errors
//! ([`pose`], paper Table II), and prediction CSVs of `m2v predict` scored against a
//! JIGSAWS-layout root's transcriptions ([`score`], `m2v eval`), the sequence baselines
//! of Table I on any embedding ([`hmm`], [`hsmm`], [`crf`]; [`chain`] holds their shared
//! recursions), the iPCA embedding ([`ipca`]) and Fig. 1's t-SNE ([`tsne`]).
//!
//! ```
//! use m2v_eval::metrics::{edit_score, segments};
//! let labels = ["G2", "G2", "G3", "G3", "G3", "G6"];
//! assert_eq!(segments(&labels), vec![("G2", 0, 2), ("G3", 2, 5), ("G6", 5, 6)]);
//! assert_eq!(edit_score(&["G2", "G3"], &["G2", "G6"]), 50.0);
//! ```

pub mod bootstrap;
pub mod chain;
pub mod crf;
pub mod csv;
pub mod hmm;
pub mod hsmm;
pub mod ipca;
pub mod metrics;
pub mod pose;
pub mod score;
pub mod scoring;
pub mod tsne;

/// Everything that can go wrong evaluating.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// A line of a predictions CSV is malformed or disagrees with the trial.
    #[error("{file}:{line}: {detail}")]
    Row {
        /// The CSV.
        file: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        detail: String,
    },
    /// A whole file is unusable (empty, no header, unknown trial).
    #[error("{file}: {detail}")]
    File {
        /// The file.
        file: String,
        /// What is wrong.
        detail: String,
    },
    /// A batch the incremental PCA cannot fold in.
    #[error("a batch of {rows} frames x {cols} columns: {detail}")]
    Batch {
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// What the PCA needs.
        detail: String,
    },
    /// Scores that cannot be resampled (no trial, or runs of different trials).
    #[error("{detail}")]
    Bootstrap {
        /// What is wrong.
        detail: String,
    },
    /// Reading the dataset failed.
    #[error(transparent)]
    Data(#[from] m2v_data::DataError),
    /// Reading a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
}
