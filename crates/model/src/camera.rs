//! Which camera's embedding stands for a frame: one of the stereo pair, or both fused.

use crate::config::BadValue;
use crate::error::Result;
use crate::nets::head::l2_normalise;
use serde::{Deserialize, Serialize};
use tch::Tensor;

/// Which camera's frames make a trial's embedding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CameraPolicy {
    /// The mean of the two unit-norm views, renormalised (the embedder node's default).
    Fused,
    /// capture1 only.
    Left,
    /// capture2 only.
    Right,
}

impl std::str::FromStr for CameraPolicy {
    type Err = BadValue;
    fn from_str(s: &str) -> std::result::Result<Self, BadValue> {
        match s {
            "fused" => Ok(Self::Fused),
            "left" => Ok(Self::Left),
            "right" => Ok(Self::Right),
            _ => Err(BadValue::new(s, "expected fused, left or right")),
        }
    }
}

/// Fuses per-camera embeddings by the policy.
pub fn fuse(left: &Tensor, right: &Tensor, policy: CameraPolicy) -> Result<Tensor> {
    Ok(match policy {
        CameraPolicy::Left => left.shallow_clone(),
        CameraPolicy::Right => right.shallow_clone(),
        CameraPolicy::Fused => l2_normalise(&left.f_add(right)?.f_mul_scalar(0.5)?)?,
    })
}
