//! Training and scoring the biLSTM segmenter (paper Sec. III-B): random 64-frame windows
//! of the labelled trials' embedded sequences (every view), cross-entropy over every
//! frame of the window (padding of short trials ignored), Adam.

use crate::config::SegmenterConfig;
use crate::error::{LearnError, Result};
use crate::optim::AdamW;
use crate::policy::{FrameLabel, label_offline};
use crate::segmenter::{Segmenter, SegmenterSpec};
use crate::sequences::TrialSeq;
use rand::{Rng, SeedableRng};
use tch::{Kind, Tensor};

/// Labels per frame a segmenter trains on: the truth of labelled trials, or pseudo-labels.
pub type Targets<'a> = Vec<(&'a TrialSeq, Vec<Option<usize>>)>;

/// Trains a segmenter on `targets` (frames with `None` are ignored).
pub fn train_segmenter(
    targets: &Targets<'_>,
    classes: usize,
    cfg: &SegmenterConfig,
    seed: u64,
    progress: &indicatif::ProgressBar,
) -> Result<Segmenter> {
    let usable: Vec<&(&TrialSeq, Vec<Option<usize>>)> = targets
        .iter()
        .filter(|(s, t)| !s.is_empty() && t.iter().any(Option::is_some))
        .collect();
    if usable.is_empty() {
        return Err(LearnError::TrainingSet(
            "no labelled sequence to train the segmenter on".into(),
        ));
    }
    let d = usable[0].0.views[0].size2()?.1;
    tch::manual_seed(seed as i64);
    let spec = SegmenterSpec {
        input_dim: d,
        hidden: cfg.hidden,
        classes: classes as i64,
        window: cfg.window,
    };
    let seg = Segmenter::new(&spec, crate::train::device())?;
    let mut opt = AdamW::new(&seg.vs, 0.0)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5345_4741);
    let w = cfg.window;
    progress.set_length(cfg.steps as u64);
    for step in 0..cfg.steps {
        let mut xs = Vec::with_capacity(cfg.batch);
        let mut ys: Vec<i64> = Vec::with_capacity(cfg.batch * w);
        for _ in 0..cfg.batch {
            let (s, t) = usable[rng.random_range(0..usable.len())];
            let view = &s.views[rng.random_range(0..3)];
            let n = s.len();
            let len = w.min(n);
            let start = rng.random_range(0..=(n - len));
            let mut x = view.f_narrow(0, start as i64, len as i64)?;
            if len < w {
                x = Tensor::f_cat(
                    &[
                        x,
                        Tensor::f_zeros([(w - len) as i64, d], (Kind::Float, tch::Device::Cpu))?,
                    ],
                    0,
                )?;
            }
            xs.push(x);
            ys.extend((0..w).map(|k| {
                if k < len {
                    t[start + k].map_or(-100, |c| c as i64)
                } else {
                    -100
                }
            }));
        }
        let x = Tensor::f_stack(&xs, 0)?;
        let y = Tensor::f_from_slice(&ys)?.f_to_device(seg.vs.device())?;
        let logits = seg.logits(&x)?;
        let loss = logits
            .f_reshape([-1, classes as i64])?
            .f_cross_entropy_loss::<Tensor>(&y, None, tch::Reduction::Mean, -100, 0.0)?;
        let v = opt.minimise(&loss, cfg.lr, step, cfg.steps, "segmenter")?;
        progress.inc(1);
        if step % 50 == 0 {
            progress.set_message(format!("segmenter loss {v:.3}"));
        }
    }
    Ok(seg)
}

/// Offline-policy labels of a view of every sequence.
pub fn label_all(
    seg: &Segmenter,
    seqs: &[TrialSeq],
    camera: crate::embed::CameraPolicy,
) -> Result<Vec<Vec<FrameLabel>>> {
    seqs.iter()
        .map(|s| label_offline(seg, s.view(camera)))
        .collect()
}

/// Frame accuracy of labels against the sequences' truth, pooled over frames.
pub fn accuracy(labels: &[Vec<FrameLabel>], seqs: &[TrialSeq]) -> f64 {
    let (mut right, mut total) = (0usize, 0usize);
    for (l, s) in labels.iter().zip(seqs) {
        right += l
            .iter()
            .zip(&s.truth)
            .filter(|(a, b)| a.class == **b)
            .count();
        total += s.len();
    }
    if total == 0 {
        0.0
    } else {
        right as f64 / total as f64
    }
}
