//! The error type of training: a model's own errors ([`ModelError`]) and what only
//! training can meet.

use m2v_model::ModelError;

/// Everything that can go wrong training a model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainError {
    /// Building, reading, writing or running the model failed.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A loss became NaN or infinite.
    #[error(
        "loss is {value} at epoch {epoch}, batch {batch}: training stopped; the last good checkpoint is kept in {kept}"
    )]
    NonFinite {
        /// 1-based epoch.
        epoch: usize,
        /// 1-based batch within the epoch.
        batch: usize,
        /// The loss value.
        value: f64,
        /// Where the last good checkpoint is.
        kept: String,
    },
}

impl From<tch::TchError> for TrainError {
    fn from(e: tch::TchError) -> Self {
        TrainError::Model(e.into())
    }
}

impl From<m2v_data::DataError> for TrainError {
    fn from(e: m2v_data::DataError) -> Self {
        TrainError::Model(e.into())
    }
}

impl From<m2v_eval::EvalError> for TrainError {
    fn from(e: m2v_eval::EvalError) -> Self {
        TrainError::Model(e.into())
    }
}

impl From<m2v_kinematics::KinError> for TrainError {
    fn from(e: m2v_kinematics::KinError) -> Self {
        TrainError::Model(e.into())
    }
}

/// Result of training.
pub type Result<T, E = TrainError> = std::result::Result<T, E>;
