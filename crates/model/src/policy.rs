//! Which window labels which frame: the one place the labelling policies are defined.
//! `m2v predict` and the segmenter node both call [`Online`] (or [`label_offline`]),
//! so offline and online are one code path.
//!
//! - **Online, look-ahead `L`** (`0..=63`; `L = 0` is causal): the label of frame `t`
//!   is emitted when frame `t + L` arrives, from the window of the last 64 frames
//!   ending at `t + L` (shorter at the start of the stream), read at `t`'s position.
//!   When the stream ends, [`Online::finish`] labels the frames still waiting from the
//!   window ending at the last frame.
//! - **Offline** (the paper's evaluation): every frame is labelled from the 64-frame
//!   window centred on it (`t - 32 ..= t + 31`), shifted to stay inside the sequence
//!   (the whole sequence when it is shorter).
//! - **A forward (streaming) segmenter** ([`crate::segmenter::Direction::Forward`]) reads
//!   no window: online, each pushed frame is labelled at once from the LSTM state carried
//!   since the stream began (look-ahead 0 only; one LSTM step per frame), and offline the
//!   whole sequence is read once from its start, which gives the same labels.

use crate::error::{ModelError, Result};
use crate::segmenter::{Segmenter, StreamState};
use std::collections::VecDeque;
use tch::{Kind, Tensor};

pub use crate::limits::MAX_LOOK_AHEAD;

/// The label of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameLabel {
    /// 0-based index of the frame in the stream.
    pub index: usize,
    /// Class index with the highest probability.
    pub class: usize,
    /// Its probability.
    pub confidence: f32,
    /// Probability of every class.
    pub probs: Vec<f32>,
    /// Frames after this one that the window held.
    pub future_frames: usize,
}

fn label_at(probs: &Tensor, pos: usize, index: usize, future: usize) -> Result<FrameLabel> {
    let row: Vec<f32> = Vec::<f32>::try_from(probs.f_get(pos as i64)?)?;
    Ok(label_row(row, index, future))
}

fn label_row(row: Vec<f32>, index: usize, future: usize) -> FrameLabel {
    let (class, confidence) =
        row.iter()
            .copied()
            .enumerate()
            .fold(
                (0, f32::NEG_INFINITY),
                |b, (i, p)| if p > b.1 { (i, p) } else { b },
            );
    FrameLabel {
        index,
        class,
        confidence,
        probs: row,
        future_frames: future,
    }
}

/// The online segmenter: a step-wise state machine, `push(embedding) -> Option<label>`.
#[derive(Debug)]
pub struct Online<'a> {
    seg: &'a Segmenter,
    look_ahead: usize,
    window: VecDeque<Vec<f32>>,
    /// A forward segmenter's state after the frames pushed (none before the first).
    state: Option<StreamState>,
    pushed: usize,
    emitted: usize,
}

impl<'a> Online<'a> {
    /// A segmenter with look-ahead `look_ahead` (`0..=63`; 0 for a forward segmenter).
    pub fn new(seg: &'a Segmenter, look_ahead: usize) -> Result<Self> {
        let max = if seg.streams() {
            0
        } else {
            seg.spec.window.saturating_sub(1).min(MAX_LOOK_AHEAD)
        };
        if look_ahead > max {
            return Err(ModelError::LookAhead { look_ahead, max });
        }
        Ok(Self {
            seg,
            look_ahead,
            window: VecDeque::with_capacity(if seg.streams() { 0 } else { seg.spec.window }),
            state: None,
            pushed: 0,
            emitted: 0,
        })
    }

    /// The look-ahead.
    pub fn look_ahead(&self) -> usize {
        self.look_ahead
    }

    /// Frames labelled since the start or the last reset.
    pub fn emitted(&self) -> usize {
        self.emitted
    }

    /// Frames pushed since the start or the last reset.
    pub fn pushed(&self) -> usize {
        self.pushed
    }

    /// Forgets the stream (a gap, a stamp going backwards): the next push is frame 0.
    pub fn reset(&mut self) {
        self.window.clear();
        self.state = None;
        self.pushed = 0;
        self.emitted = 0;
    }

    fn window_probs(&self) -> Result<Tensor> {
        let d = self.seg.spec.input_dim as usize;
        let flat: Vec<f32> = self.window.iter().flatten().copied().collect();
        let w = Tensor::f_from_slice(&flat)?.f_view([self.window.len() as i64, d as i64])?;
        self.seg.window_probs(&w)
    }

    /// Adds the next frame's embedding; returns the label of frame `pushed - 1 - L` once
    /// it is due.
    pub fn push(&mut self, embedding: &[f32]) -> Result<Option<FrameLabel>> {
        let d = self.seg.spec.input_dim as usize;
        if embedding.len() != d || embedding.iter().any(|x| !x.is_finite()) {
            return Err(ModelError::Input {
                what: "embedding".into(),
                expected: format!("{d} finite values"),
                got: format!("{} values", embedding.len()),
            });
        }
        if self.seg.streams() {
            let (probs, state) = self.seg.step(embedding, self.state.as_ref())?;
            self.state = Some(state);
            let t = self.pushed;
            self.pushed += 1;
            self.emitted = self.pushed;
            return Ok(Some(label_row(probs, t, 0)));
        }
        if self.window.len() == self.seg.spec.window {
            self.window.pop_front();
        }
        self.window.push_back(embedding.to_vec());
        self.pushed += 1;
        let newest = self.pushed - 1;
        if newest < self.look_ahead {
            return Ok(None);
        }
        let t = newest - self.look_ahead;
        if t < self.emitted {
            // already labelled by an early `finish` (a stalled stream that went on)
            return Ok(None);
        }
        let start = self.pushed - self.window.len();
        let probs = self.window_probs()?;
        self.emitted = t + 1;
        Ok(Some(label_at(&probs, t - start, t, self.look_ahead)?))
    }

    /// Labels the frames still waiting for their look-ahead, from the last window.
    pub fn finish(&mut self) -> Result<Vec<FrameLabel>> {
        if self.emitted >= self.pushed {
            return Ok(Vec::new());
        }
        let start = self.pushed - self.window.len();
        let probs = self.window_probs()?;
        let last = self.pushed - 1;
        let out = (self.emitted..self.pushed)
            .map(|t| label_at(&probs, t - start, t, last - t))
            .collect::<Result<Vec<_>>>()?;
        self.emitted = self.pushed;
        Ok(out)
    }
}

/// Labels a whole sequence `(N, D)` online with look-ahead `L`: [`Online`] frame by frame.
pub fn label_online(seg: &Segmenter, seq: &Tensor, look_ahead: usize) -> Result<Vec<FrameLabel>> {
    let (n, _) = seq.size2()?;
    let mut online = Online::new(seg, look_ahead)?;
    let mut out = Vec::with_capacity(n as usize);
    for i in 0..n {
        let e: Vec<f32> = Vec::<f32>::try_from(seq.f_get(i)?.f_to_kind(Kind::Float)?)?;
        out.extend(online.push(&e)?);
    }
    out.extend(online.finish()?);
    Ok(out)
}

/// The offline window of frame `t` in a sequence of `n`: (start, length).
pub fn offline_window(t: usize, n: usize, window: usize) -> (usize, usize) {
    let len = window.min(n);
    let start = t.saturating_sub(window / 2).min(n - len);
    (start, len)
}

/// Labels a whole sequence `(N, D)` by the offline policy (windows batched).
pub fn label_offline(seg: &Segmenter, seq: &Tensor) -> Result<Vec<FrameLabel>> {
    let (n, _) = seq.size2()?;
    let n = n as usize;
    if n == 0 {
        return Ok(Vec::new());
    }
    if seg.streams() {
        // the whole sequence from its start: what the stream's steps compute
        let probs = tch::no_grad(|| -> Result<Tensor> {
            Ok(seg
                .logits(&seq.f_unsqueeze(0)?)?
                .f_squeeze_dim(0)?
                .f_softmax(-1, Kind::Float)?
                .f_to_device(tch::Device::Cpu)?)
        })?;
        return (0..n).map(|t| label_at(&probs, t, t, 0)).collect();
    }
    let w = seg.spec.window;
    let starts: Vec<(usize, usize)> = (0..n).map(|t| offline_window(t, n, w)).collect();
    let mut distinct: Vec<(usize, usize)> = starts.clone();
    distinct.dedup();
    let mut probs_of = std::collections::HashMap::new();
    for chunk in distinct.chunks(64) {
        let len = chunk[0].1;
        let windows = chunk
            .iter()
            .map(|&(s, _)| seq.f_narrow(0, s as i64, len as i64))
            .collect::<Result<Vec<_>, _>>()?;
        let batch = Tensor::f_stack(&windows, 0)?;
        let p = tch::no_grad(|| -> Result<Tensor> {
            Ok(seg
                .logits(&batch)?
                .f_softmax(-1, Kind::Float)?
                .f_to_device(tch::Device::Cpu)?)
        })?;
        for (k, &(s, _)) in chunk.iter().enumerate() {
            probs_of.insert(s, p.f_get(k as i64)?);
        }
    }
    (0..n)
        .map(|t| {
            let (s, len) = starts[t];
            label_at(&probs_of[&s], t - s, t, s + len - 1 - t)
        })
        .collect()
}
