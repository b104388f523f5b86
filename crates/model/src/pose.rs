//! Pose imitation (paper Sec. III-D, IV-B): a feed-forward network on the frozen
//! embedding, hidden layers 512, 256, 128, 64, 32, 16 (ReLU), to per arm (PSM1, PSM2)
//! a position (3, standardised by the training set's mean and deviation, kept in
//! `model.toml`), a quaternion (4, normalised and sign-canonical: `w >= 0`) and the jaw
//! angle (1, standardised). Loss per arm: MSE on position + quaternion distance
//! `1 - |<q, q'>|` + jaw MSE, averaged over the arms.

use crate::error::{ModelError, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use tch::{Device, Kind, Tensor, nn, nn::Module};

/// Hidden layers of the paper's network.
pub const HIDDEN: [i64; 6] = [512, 256, 128, 64, 32, 16];
/// Outputs per arm: x y z, qx qy qz qw, jaw.
pub const PER_ARM: i64 = 8;

/// A sign-canonical unit quaternion `x y z w`: `w >= 0`, and for `w == 0` the first
/// non-zero of `x, y, z` positive (`q` and `-q` are the same rotation).
pub fn canonical_quaternion(q: [f64; 4]) -> [f64; 4] {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(n.is_finite() && n > 0.0) {
        return [0.0, 0.0, 0.0, 1.0];
    }
    let q = q.map(|v| v / n);
    let lead = [q[3], q[0], q[1], q[2]]
        .into_iter()
        .find(|v| v.abs() > 1e-12)
        .unwrap_or(1.0);
    if lead < 0.0 { q.map(|v| -v) } else { q }
}

/// Rows of `(N, 4)` quaternions normalised and made sign-canonical (`w >= 0`).
pub fn canonicalise(q: &Tensor) -> Result<Tensor> {
    let q = crate::nets::head::l2_normalise(q)?;
    let w = q.f_narrow(1, 3, 1)?;
    let sign = w.f_sign()?.f_add_scalar(0.5)?.f_sign()?; // w >= 0 -> 1, w < 0 -> -1
    Ok(q.f_mul(&sign)?)
}

/// The pose loss of predictions and targets `(N, 16)` (standardised positions and jaws).
pub fn pose_loss(pred: &Tensor, target: &Tensor) -> Result<Tensor> {
    let mut total: Option<Tensor> = None;
    for arm in 0..2 {
        let o = arm * PER_ARM;
        let part = |t: &Tensor, at: i64, len: i64| t.f_narrow(1, o + at, len);
        let pos = part(pred, 0, 3)?.f_mse_loss(&part(target, 0, 3)?, tch::Reduction::Mean)?;
        let q = crate::nets::head::l2_normalise(&part(pred, 3, 4)?)?;
        let dot = q
            .f_mul(&part(target, 3, 4)?)?
            .f_sum_dim_intlist(1, false, Kind::Float)?
            .f_abs()?;
        let rot = dot.f_neg()?.f_add_scalar(1.0)?.f_mean(Kind::Float)?;
        let jaw = part(pred, 7, 1)?.f_mse_loss(&part(target, 7, 1)?, tch::Reduction::Mean)?;
        let l = pos.f_add(&rot)?.f_add(&jaw)?;
        total = Some(match total {
            None => l,
            Some(t) => t.f_add(&l)?,
        });
    }
    match total {
        Some(t) => Ok(t.f_mul_scalar(0.5)?),
        None => Err(ModelError::Input {
            what: "pose".into(),
            expected: "two arms".into(),
            got: "none".into(),
        }),
    }
}

/// Standardisation of positions and jaws: per arm mean and deviation of x y z jaw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseScale {
    /// Mean of x, y, z, jaw per arm.
    pub mean: [[f64; 4]; 2],
    /// Standard deviation of x, y, z, jaw per arm.
    pub std: [[f64; 4]; 2],
}

#[allow(clippy::needless_range_loop)] // arms and coordinates index several arrays at once
impl PoseScale {
    /// Fitted to pose targets `[arm][x y z qx qy qz qw jaw]`.
    pub fn fit(targets: &[[[f64; 8]; 2]]) -> Self {
        let n = targets.len().max(1) as f64;
        let mut mean = [[0.0; 4]; 2];
        let mut std = [[0.0; 4]; 2];
        let pick = |p: &[f64; 8], k: usize| if k < 3 { p[k] } else { p[7] };
        for a in 0..2 {
            for k in 0..4 {
                let m = targets.iter().map(|t| pick(&t[a], k)).sum::<f64>() / n;
                let v = targets
                    .iter()
                    .map(|t| (pick(&t[a], k) - m).powi(2))
                    .sum::<f64>()
                    / n;
                mean[a][k] = m;
                std[a][k] = v.sqrt().max(1e-6);
            }
        }
        Self { mean, std }
    }

    /// A target row of 16 (standardised position and jaw, canonical quaternion).
    pub fn encode(&self, t: &[[f64; 8]; 2]) -> [f32; 16] {
        let mut out = [0f32; 16];
        for a in 0..2 {
            let p = &t[a];
            let q = canonical_quaternion([p[3], p[4], p[5], p[6]]);
            let o = a * 8;
            for k in 0..3 {
                out[o + k] = ((p[k] - self.mean[a][k]) / self.std[a][k]) as f32;
            }
            for k in 0..4 {
                out[o + 3 + k] = q[k] as f32;
            }
            out[o + 7] = ((p[7] - self.mean[a][3]) / self.std[a][3]) as f32;
        }
        out
    }

    /// A network output row back to poses `[arm][x y z qx qy qz qw jaw]` in metres and radians.
    pub fn decode(&self, row: &[f32]) -> [[f64; 8]; 2] {
        let mut out = [[0.0; 8]; 2];
        for a in 0..2 {
            let o = a * 8;
            let r = |k: usize| f64::from(row.get(o + k).copied().unwrap_or(0.0));
            for k in 0..3 {
                out[a][k] = r(k) * self.std[a][k] + self.mean[a][k];
            }
            let q = canonical_quaternion([r(3), r(4), r(5), r(6)]);
            out[a][3..7].copy_from_slice(&q);
            out[a][7] = r(7) * self.std[a][3] + self.mean[a][3];
        }
        out
    }
}

/// The pose network with its own variables (`fc0..fc5`, `out`).
#[derive(Debug)]
pub struct PoseNet {
    /// All variables.
    pub vs: nn::VarStore,
    layers: Vec<nn::Linear>,
    out: nn::Linear,
    /// Input dimension.
    pub input_dim: i64,
}

impl PoseNet {
    /// A new network from `input_dim` embeddings.
    pub fn new(input_dim: i64, device: Device) -> Self {
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let mut layers = Vec::new();
        let mut c = input_dim;
        for (i, &h) in HIDDEN.iter().enumerate() {
            layers.push(nn::linear(
                &root / format!("fc{i}"),
                c,
                h,
                Default::default(),
            ));
            c = h;
        }
        let out = nn::linear(&root / "out", c, 2 * PER_ARM, Default::default());
        Self {
            vs,
            layers,
            out,
            input_dim,
        }
    }

    /// Outputs `(N, 16)` of embeddings `(N, D)`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let s = x.size();
        if s.len() != 2 || s[1] != self.input_dim || x.kind() != Kind::Float {
            return Err(ModelError::Input {
                what: "pose input".into(),
                expected: format!("(N, {}) f32", self.input_dim),
                got: format!("{s:?} {:?}", x.kind()),
            });
        }
        let mut h = x.f_to_device(self.vs.device())?;
        for l in &self.layers {
            h = l.forward(&h).f_relu()?;
        }
        Ok(self.out.forward(&h))
    }

    /// Writes the variables, in name order.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::nets::save_vars(&self.vs, path)
    }

    /// Loads variables saved under `prefix` in `file` (exact names and shapes).
    pub fn load_from(
        &mut self,
        file: &BTreeMap<String, Tensor>,
        prefix: &str,
        path: &Path,
    ) -> Result<()> {
        let ours: BTreeMap<String, Tensor> = self
            .vs
            .variables()
            .into_iter()
            .map(|(k, v)| (format!("{prefix}{k}"), v))
            .collect();
        let sub: BTreeMap<String, Tensor> = file
            .iter()
            .filter(|(k, _)| k.starts_with(prefix))
            .map(|(k, v)| (k.clone(), v.shallow_clone()))
            .collect();
        crate::nets::copy_checked(&ours, &sub, "", path, true)
    }
}

/// Decodes poses of embeddings `(N, D)` with a network.
pub fn decode(net: &PoseNet, scale: &PoseScale, x: &Tensor) -> Result<Vec<[[f64; 8]; 2]>> {
    let out = tch::no_grad(|| net.forward(x))?
        .f_to_device(tch::Device::Cpu)?
        .f_to_kind(Kind::Float)?;
    let flat = Vec::<f32>::try_from(out.f_flatten(0, -1)?)?;
    Ok(flat.chunks(16).map(|r| scale.decode(r)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternions_are_made_canonical() {
        assert_eq!(
            canonical_quaternion([0.0, 0.0, 0.0, -2.0]),
            [0.0, 0.0, 0.0, 1.0]
        );
        assert_eq!(
            canonical_quaternion([0.0, -1.0, 0.0, 0.0]),
            [0.0, 1.0, 0.0, 0.0]
        );
        assert_eq!(
            canonical_quaternion([f64::NAN, 0.0, 0.0, 1.0]),
            [0.0, 0.0, 0.0, 1.0]
        );
        let s = PoseScale::fit(&[[[0.1, 0.2, 0.3, 0.0, 0.0, 0.0, -1.0, 0.5]; 2]; 3]);
        let row = s.encode(&[[0.1, 0.2, 0.3, 0.0, 0.0, 0.0, -1.0, 0.5]; 2]);
        let back = s.decode(&row);
        assert!((back[0][2] - 0.3).abs() < 1e-6 && (back[1][6] - 1.0).abs() < 1e-6);
    }
}
