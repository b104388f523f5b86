//! AdamW (Loshchilov & Hutter) with decoupled weight decay, and a cosine learning
//! rate schedule. Our own, rather than tch's, so that its moments are saved with a
//! checkpoint and a resumed run continues exactly where it stopped.

use crate::error::{Result, TrainError};
use m2v_model::ModelError;
use std::collections::BTreeMap;
use std::path::Path;
use tch::Tensor;

/// AdamW over named trainable tensors.
#[derive(Debug)]
pub struct AdamW {
    params: Vec<(String, Tensor)>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    /// Steps taken.
    pub step: i64,
    /// Decoupled weight decay.
    pub weight_decay: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
}

impl AdamW {
    /// An optimiser of the trainable tensors of `vs` (betas 0.9, 0.999, eps 1e-8).
    pub fn new(vs: &tch::nn::VarStore, weight_decay: f64) -> Result<Self> {
        let trainable: Vec<Tensor> = vs.trainable_variables();
        let mut params: Vec<(String, Tensor)> = vs
            .variables()
            .into_iter()
            .filter(|(_, t)| t.requires_grad() && trainable.iter().any(|x| x.is_set_to(t)))
            .collect();
        params.sort_by(|a, b| a.0.cmp(&b.0));
        let zeros = |p: &Tensor| p.f_zeros_like();
        let m = params
            .iter()
            .map(|(_, p)| zeros(p))
            .collect::<Result<_, _>>()?;
        let v = params
            .iter()
            .map(|(_, p)| zeros(p))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            params,
            m,
            v,
            step: 0,
            weight_decay,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        })
    }

    /// Clears every gradient.
    pub fn zero_grad(&mut self) {
        for (_, p) in &mut self.params {
            p.zero_grad();
        }
    }

    /// One update at learning rate `lr` from the current gradients.
    pub fn step(&mut self, lr: f64) -> Result<()> {
        self.step += 1;
        let bc1 = 1.0 - self.beta1.powi(self.step as i32);
        let bc2 = 1.0 - self.beta2.powi(self.step as i32);
        let (b1, b2, eps, wd) = (self.beta1, self.beta2, self.eps, self.weight_decay);
        tch::no_grad(|| -> Result<()> {
            for (k, (_, p)) in self.params.iter_mut().enumerate() {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                let m = &mut self.m[k];
                let v = &mut self.v[k];
                let _ = m.f_mul_scalar_(b1)?.f_add_(&g.f_mul_scalar(1.0 - b1)?)?;
                let _ = v
                    .f_mul_scalar_(b2)?
                    .f_add_(&g.f_square()?.f_mul_scalar(1.0 - b2)?)?;
                if wd > 0.0 {
                    let _ = p.f_mul_scalar_(1.0 - lr * wd)?;
                }
                let denom = v.f_div_scalar(bc2)?.f_sqrt()?.f_add_scalar(eps)?;
                let upd = m.f_div(&denom)?.f_mul_scalar(lr / bc1)?;
                let _ = p.f_sub_(&upd)?;
            }
            Ok(())
        })
    }

    /// One step of a run of `total` steps on `loss`, at the cosine schedule's rate from
    /// `peak`: refuses a non-finite loss (naming the `what` and step), else backward and
    /// update. Returns the loss value.
    pub fn minimise(
        &mut self,
        loss: &Tensor,
        peak: f64,
        step: usize,
        total: usize,
        what: &str,
    ) -> Result<f64> {
        let v = loss.f_double_value(&[])?;
        if !v.is_finite() {
            return Err(TrainError::NonFinite {
                epoch: 1,
                batch: step + 1,
                value: v,
                kept: format!("none ({what})"),
            });
        }
        self.zero_grad();
        loss.f_backward()?;
        self.step(cosine_lr(peak, step, total))?;
        Ok(v)
    }

    /// Writes the moments (`m.<name>`, `v.<name>`) to a safetensors file.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut named = Vec::new();
        for (k, (name, _)) in self.params.iter().enumerate() {
            named.push((format!("m.{name}"), self.m[k].shallow_clone()));
            named.push((format!("v.{name}"), self.v[k].shallow_clone()));
        }
        Tensor::write_safetensors(&named, path).map_err(|e| ModelError::Checkpoint {
            path: path.display().to_string(),
            detail: e.to_string(),
        })?;
        Ok(())
    }

    /// Reads the moments written by [`save`](Self::save) and the step count.
    pub fn load(&mut self, path: &Path, step: i64) -> Result<()> {
        let file: BTreeMap<String, Tensor> = m2v_model::nets::read_safetensors(path)?;
        for (k, (name, p)) in self.params.iter().enumerate() {
            for (which, dst) in [("m", &mut self.m[k]), ("v", &mut self.v[k])] {
                let key = format!("{which}.{name}");
                let src = file.get(&key).ok_or_else(|| ModelError::MissingTensor {
                    file: path.display().to_string(),
                    name: key.clone(),
                    expected: p.size(),
                })?;
                if src.size() != p.size() {
                    return Err(ModelError::TensorShape {
                        file: path.display().to_string(),
                        name: key,
                        expected: p.size(),
                        got: src.size(),
                    }
                    .into());
                }
                *dst = src.f_to_device(p.device())?;
            }
        }
        self.step = step;
        Ok(())
    }
}

/// The cosine schedule: `peak * (1 + cos(pi * step / total)) / 2`.
pub fn cosine_lr(peak: f64, step: usize, total: usize) -> f64 {
    let t = if total == 0 {
        1.0
    } else {
        (step as f64 / total as f64).min(1.0)
    };
    peak * 0.5 * (1.0 + (std::f64::consts::PI * t).cos())
}
