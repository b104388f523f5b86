//! The sequence model (paper Sec. III-B, IV-B): a 1-layer bidirectional LSTM with 256
//! hidden units per direction over windows of embedded frames, a linear layer to the
//! class logits, trained with cross-entropy on 64-frame windows (21.3 s at 3 fps).
//! Variables are named as `torch.nn.LSTM(bidirectional=True)`'s (`lstm.weight_ih_l0`,
//! `lstm.weight_hh_l0_reverse`, ...) plus `out.weight`, `out.bias`. How windows are
//! chosen for each frame (online with a look-ahead, offline) is [`crate::policy`].
//!
//! [`Direction::Forward`] is the streaming variant (issue 46): a unidirectional LSTM whose
//! state is carried from frame to frame, so that labelling a frame costs one LSTM step
//! ([`Segmenter::step`]), not a 64-frame window, and every label is causal. Trained on
//! windows as long as a whole trial (`window` over the longest trial: every training
//! window then starts at frame 0 with a zero state, as the stream does).

use crate::error::{ModelError, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use tch::{Device, Kind, Tensor, nn, nn::Module, nn::RNN};

pub use crate::config::Direction;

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
    /// Bidirectional (the paper's; absent in models written before the forward one
    /// existed) or forward (streaming).
    #[serde(default)]
    pub direction: Direction,
}

impl Default for SegmenterSpec {
    fn default() -> Self {
        Self {
            input_dim: 32,
            hidden: 256,
            classes: 11,
            window: 64,
            direction: Direction::Bidirectional,
        }
    }
}

/// The carried state of a forward segmenter between frames: the LSTM's `(h, c)`.
#[derive(Debug)]
pub struct StreamState(Tensor, Tensor);

/// A segmenter (biLSTM, or forward LSTM) with its own variables.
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
        let bidirectional = spec.direction == Direction::Bidirectional;
        let cfg = nn::RNNConfig {
            bidirectional,
            batch_first: true,
            ..Default::default()
        };
        let lstm = nn::lstm(&root / "lstm", spec.input_dim, spec.hidden, cfg);
        let out = nn::linear(
            &root / "out",
            if bidirectional { 2 } else { 1 } * spec.hidden,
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

    /// Whether it is a forward (streaming) segmenter, labelling frame by frame.
    pub fn streams(&self) -> bool {
        self.spec.direction == Direction::Forward
    }

    /// One frame of a forward segmenter: the class probabilities of the frame whose
    /// embedding is `x` (`input_dim` values), given the state after the frames before it
    /// (`None` at the start of a stream), and the state after it. Without gradients, on
    /// the CPU; one LSTM step, whatever the stream's length.
    pub fn step(&self, x: &[f32], state: Option<&StreamState>) -> Result<(Vec<f32>, StreamState)> {
        if !self.streams() {
            return Err(ModelError::Config {
                file: "segmenter".into(),
                detail: "step() needs a forward segmenter; a bidirectional one labels windows"
                    .into(),
            });
        }
        if x.len() != self.spec.input_dim as usize || x.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::Input {
                what: "embedding".into(),
                expected: format!("{} finite values", self.spec.input_dim),
                got: format!("{} values", x.len()),
            });
        }
        tch::no_grad(|| {
            let dev = self.vs.device();
            let input = Tensor::f_from_slice(x)?
                .f_view([1, self.spec.input_dim])?
                .f_to_device(dev)?;
            let st = match state {
                Some(StreamState(h, c)) => nn::LSTMState((h.shallow_clone(), c.shallow_clone())),
                None => self.lstm.zero_state(1),
            };
            let next = self.lstm.step(&input, &st);
            let h = next.h().f_view([1, self.spec.hidden])?;
            let probs = self
                .out
                .forward(&h)
                .f_softmax(-1, Kind::Float)?
                .f_view([self.spec.classes])?
                .f_to_device(Device::Cpu)?;
            let row = Vec::<f32>::try_from(probs)?;
            Ok((row, StreamState(next.h(), next.c())))
        })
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
