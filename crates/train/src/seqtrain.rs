//! Training and scoring the biLSTM segmenter (paper Sec. III-B): random 64-frame windows
//! of the labelled trials' embedded sequences (every view), cross-entropy over every
//! frame of the window (padding of short trials ignored), Adam. With
//! [`SegmenterConfig::causal_weight`] > 0 the loss adds that weight times the
//! cross-entropy at each window's last frame: the one position that the online causal
//! policy ([`m2v_model::policy::Online`], look-ahead 0) reads, where the backward LSTM has
//! seen a single frame.

use crate::error::Result;
use crate::optim::AdamW;
use crate::sequences::TrialSeq;
use m2v_model::ModelError;
use m2v_model::config::SegmenterConfig;
use m2v_model::policy::{FrameLabel, label_offline};
use m2v_model::segmenter::{Segmenter, SegmenterSpec};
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
        return Err(ModelError::TrainingSet(
            "no labelled sequence to train the segmenter on".into(),
        )
        .into());
    }
    let d = usable[0].0.views[0].size2()?.1;
    tch::manual_seed(seed as i64);
    let spec = SegmenterSpec {
        input_dim: d,
        hidden: cfg.hidden,
        classes: classes as i64,
        window: cfg.window,
        direction: cfg.direction,
    };
    let seg = Segmenter::new(&spec, m2v_model::device())?;
    let mut opt = AdamW::new(&seg.vs, 0.0)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5345_4741);
    let w = cfg.window;
    progress.set_length(cfg.steps as u64);
    for step in 0..cfg.steps {
        let mut xs = Vec::with_capacity(cfg.batch);
        let mut ys: Vec<i64> = Vec::with_capacity(cfg.batch * w);
        // each window's last frame: its flat index in `ys`, and its label
        let mut last: Vec<(i64, i64)> = Vec::with_capacity(cfg.batch);
        for _ in 0..cfg.batch {
            let (s, t) = usable[rng.random_range(0..usable.len())];
            let view = &s.views[rng.random_range(0..3)];
            let n = s.len();
            let len = w.min(n);
            let start = rng.random_range(0..=(n - len));
            let mut x = view.f_narrow(0, start as i64, len as i64)?;
            if cfg.input_noise > 0.0 {
                // on the frames only, not on the padding of a short trial
                x = x.f_add(&x.f_randn_like()?.f_mul_scalar(cfg.input_noise)?)?;
            }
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
            last.push((
                (xs.len() - 1) as i64 * w as i64 + len as i64 - 1,
                t[start + len - 1].map_or(-100, |c| c as i64),
            ));
            ys.extend((0..w).map(|k| {
                if k < len {
                    t[start + k].map_or(-100, |c| c as i64)
                } else {
                    -100
                }
            }));
        }
        if ys.iter().all(|&c| c < 0) {
            // no window of the batch covers a kept frame (sparse pseudo-labels): the mean
            // over no target is 0/0, so the step is skipped rather than taken on a NaN
            progress.inc(1);
            continue;
        }
        let x = Tensor::f_stack(&xs, 0)?;
        let y = Tensor::f_from_slice(&ys)?.f_to_device(seg.vs.device())?;
        let logits = seg.logits(&x)?.f_reshape([-1, classes as i64])?;
        let mut loss =
            logits.f_cross_entropy_loss::<Tensor>(&y, None, tch::Reduction::Mean, -100, 0.0)?;
        if cfg.causal_weight > 0.0 && last.iter().any(|&(_, c)| c >= 0) {
            let (rows, labels): (Vec<i64>, Vec<i64>) = last.into_iter().unzip();
            let rows = Tensor::f_from_slice(&rows)?.f_to_device(seg.vs.device())?;
            let labels = Tensor::f_from_slice(&labels)?.f_to_device(seg.vs.device())?;
            let at_end = logits
                .f_index_select(0, &rows)?
                .f_cross_entropy_loss::<Tensor>(&labels, None, tch::Reduction::Mean, -100, 0.0)?;
            loss = loss.f_add(&at_end.f_mul_scalar(cfg.causal_weight)?)?;
        }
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
    camera: m2v_model::embed::CameraPolicy,
) -> Result<Vec<Vec<FrameLabel>>> {
    Ok(seqs
        .iter()
        .map(|s| label_offline(seg, s.view(camera)))
        .collect::<m2v_model::Result<_>>()?)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Two classes that a biLSTM separates by the sign of the first coordinate.
    fn seqs() -> Vec<TrialSeq> {
        (0..3)
            .map(|k| {
                let n = 40;
                let truth: Vec<usize> = (0..n).map(|i| usize::from(i >= n / 2)).collect();
                let x: Vec<f32> = truth
                    .iter()
                    .flat_map(|&c| [if c == 0 { -0.5 } else { 0.5 }, 0.1 * k as f32])
                    .collect();
                let t = Tensor::from_slice(&x).reshape([n as i64, 2]);
                TrialSeq {
                    trial: format!("T{k}"),
                    user: 'B',
                    views: [t.shallow_clone(), t.shallow_clone(), t],
                    truth,
                    labelled: true,
                    poses: vec![[[0.0; 8]; 2]; n],
                    source: (0..n).collect(),
                }
            })
            .collect()
    }

    fn weights(seg: &Segmenter) -> Vec<f32> {
        let w = seg
            .vs
            .variables()
            .remove("out.weight")
            .expect("out.weight")
            .flatten(0, -1);
        Vec::<f32>::try_from(&w).expect("f32 weights")
    }

    /// libtorch's generator is one per process: tests that seed it run one at a time.
    static TORCH_SEED: std::sync::Mutex<()> = std::sync::Mutex::new(());

    #[test]
    fn input_noise_is_seeded_and_changes_training_only_when_asked_for() {
        let _one = TORCH_SEED
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let s = seqs();
        let targets: Targets<'_> = s
            .iter()
            .map(|q| (q, q.truth.iter().map(|&c| Some(c)).collect()))
            .collect();
        let pb = indicatif::ProgressBar::hidden();
        let cfg = |noise: f64| SegmenterConfig {
            hidden: 4,
            window: 16,
            batch: 4,
            steps: 30,
            lr: 1e-2,
            input_noise: noise,
            causal_weight: 0.0,
            ..SegmenterConfig::default()
        };
        let train = |noise: f64| {
            let seg = train_segmenter(&targets, 2, &cfg(noise), 7, &pb).expect("trains");
            let acc = accuracy(
                &label_all(&seg, &s, m2v_model::embed::CameraPolicy::Fused).expect("labels"),
                &s,
            );
            (weights(&seg), acc)
        };
        let (clean, clean_acc) = train(0.0);
        let (noisy, noisy_acc) = train(0.1);
        assert_eq!(noisy, train(0.1).0, "the noise is drawn from the seed");
        assert_ne!(clean, noisy, "the noise reached the training windows");
        assert!(
            clean_acc > 0.9 && noisy_acc > 0.9,
            "{clean_acc} {noisy_acc}"
        );
    }

    #[test]
    fn causal_weight_changes_training_only_when_asked_for() {
        let _one = TORCH_SEED
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let s = seqs();
        let all_labelled: Targets<'_> = s
            .iter()
            .map(|q| (q, q.truth.iter().map(|&c| Some(c)).collect()))
            .collect();
        let pb = indicatif::ProgressBar::hidden();
        let train = |w: f64, targets: &Targets<'_>| {
            let cfg = SegmenterConfig {
                hidden: 4,
                window: 16,
                batch: 4,
                steps: 30,
                lr: 1e-2,
                input_noise: 0.0,
                causal_weight: w,
                ..SegmenterConfig::default()
            };
            weights(&train_segmenter(targets, 2, &cfg, 7, &pb).expect("trains"))
        };
        let plain = train(0.0, &all_labelled);
        let causal = train(2.0, &all_labelled);
        assert_eq!(causal, train(2.0, &all_labelled), "seeded");
        assert_ne!(plain, causal, "the last frames' loss counted");
        // windows of a 16-frame trial are the whole trial: with its last frame unlabelled
        // the causal term is empty and training is the plain one
        let short: Vec<TrialSeq> = s
            .iter()
            .map(|q| TrialSeq {
                trial: q.trial.clone(),
                user: q.user,
                views: [0, 1, 2].map(|v| q.views[v].narrow(0, 12, 16)),
                truth: q.truth[12..28].to_vec(),
                labelled: true,
                poses: q.poses[12..28].to_vec(),
                source: q.source[12..28].to_vec(),
            })
            .collect();
        let no_end: Targets<'_> = short
            .iter()
            .map(|q| {
                let mut t: Vec<Option<usize>> = q.truth.iter().map(|&c| Some(c)).collect();
                t[15] = None;
                (q, t)
            })
            .collect();
        assert_eq!(
            train(0.0, &no_end),
            train(2.0, &no_end),
            "only the windows' last frames carry the extra loss"
        );
    }

    #[test]
    fn batches_without_a_target_are_skipped_not_trained_on_a_nan() {
        let _one = TORCH_SEED
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let s = seqs();
        // one kept frame per 40-frame trial: most 8-frame windows hold no target
        let sparse: Targets<'_> = s
            .iter()
            .map(|q| {
                let mut t: Vec<Option<usize>> = vec![None; q.len()];
                t[0] = Some(q.truth[0]);
                (q, t)
            })
            .collect();
        let cfg = SegmenterConfig {
            hidden: 4,
            window: 8,
            batch: 1,
            steps: 40,
            lr: 1e-2,
            input_noise: 0.0,
            causal_weight: 1.0,
            ..SegmenterConfig::default()
        };
        let pb = indicatif::ProgressBar::hidden();
        let seg = train_segmenter(&sparse, 2, &cfg, 7, &pb).expect("trains on sparse targets");
        assert_eq!(pb.position(), 40, "every step counted");
        assert!(weights(&seg).iter().all(|w| w.is_finite()));
    }
}
