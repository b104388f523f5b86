//! The sequence model (paper Sec. III-B, IV-B): a 1-layer bidirectional LSTM with 256
//! hidden units per direction over windows of embedded frames, a linear layer to the
//! class logits, trained with cross-entropy on 64-frame windows (21.3 s at 3 fps).
//! Variables are named as `torch.nn.LSTM(bidirectional=True)`'s (`lstm.weight_ih_l0`,
//! `lstm.weight_hh_l0_reverse`, ...) plus `out.weight`, `out.bias`. How windows are
//! chosen for each frame (online with a look-ahead, offline) is [`crate::policy`].

use crate::error::{ModelError, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use tch::{Device, Kind, Tensor, nn, nn::Module, nn::RNN};

/// The shape of a segmenter: written to `model.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmenterSpec {
    /// Embedding dimension in.
    pub input_dim: i64,
    /// Hidden units per direction (the paper: 256).
    pub hidden: i64,
    /// Classes out.
    pub classes: i64,
    /// Window length in frames (the paper: 64).
    pub window: usize,
}

impl Default for SegmenterSpec {
    fn default() -> Self {
        Self {
            input_dim: 32,
            hidden: 256,
            classes: 11,
            window: 64,
        }
    }
}

/// A biLSTM segmenter with its own variables.
#[derive(Debug)]
pub struct Segmenter {
    /// All variables.
    pub vs: nn::VarStore,
    lstm: nn::LSTM,
    out: nn::Linear,
    /// Its shape.
    pub spec: SegmenterSpec,
}

impl Segmenter {
    /// A freshly initialised segmenter on `device`.
    pub fn new(spec: &SegmenterSpec, device: Device) -> Result<Self> {
        if spec.input_dim < 1 || spec.hidden < 1 || spec.classes < 2 || spec.window < 1 {
            return Err(ModelError::Config {
                file: "segmenter".into(),
                detail: format!("invalid segmenter shape {spec:?}"),
            });
        }
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let cfg = nn::RNNConfig {
            bidirectional: true,
            batch_first: true,
            ..Default::default()
        };
        let lstm = nn::lstm(&root / "lstm", spec.input_dim, spec.hidden, cfg);
        let out = nn::linear(
            &root / "out",
            2 * spec.hidden,
            spec.classes,
            Default::default(),
        );
        Ok(Self {
            vs,
            lstm,
            out,
            spec: spec.clone(),
        })
    }

    /// Logits `(B, T, C)` of windows `(B, T, D)` (float, on any device).
    pub fn logits(&self, x: &Tensor) -> Result<Tensor> {
        let s = x.size();
        if s.len() != 3
            || s[2] != self.spec.input_dim
            || s[1] < 1
            || s[0] < 1
            || x.kind() != Kind::Float
        {
            return Err(ModelError::Input {
                what: "segmenter input".into(),
                expected: format!("(B, T, {}) f32", self.spec.input_dim),
                got: format!("{s:?} {:?}", x.kind()),
            });
        }
        let x = x.f_to_device(self.vs.device())?;
        let (h, _) = self.lstm.seq(&x);
        Ok(self.out.forward(&h))
    }

    /// The stateless API: class probabilities `(T, C)` of one window `(T, D)`, in
    /// evaluation mode without gradients, on the CPU.
    pub fn window_probs(&self, window: &Tensor) -> Result<Tensor> {
        tch::no_grad(|| {
            let l = self.logits(&window.f_unsqueeze(0)?)?;
            Ok(l.f_squeeze_dim(0)?
                .f_softmax(-1, Kind::Float)?
                .f_to_device(Device::Cpu)?)
        })
    }

    /// Writes every variable to a safetensors file, in name order.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::nets::save_vars(&self.vs, path)
    }

    /// Loads a file written by [`save`](Self::save); names and shapes must match exactly.
    pub fn load(&mut self, path: &Path) -> Result<()> {
        let file = crate::nets::read_safetensors(path)?;
        let ours: BTreeMap<String, Tensor> = self.vs.variables().into_iter().collect();
        crate::nets::copy_checked(&ours, &file, "", path, true)
    }
}
