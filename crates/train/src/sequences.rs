//! Trials as embedded sequences: what the segmenter, the pseudo-labels and the pose
//! network train and evaluate on. Each trial has three views: capture1, capture2 and
//! their fusion (the mean of the two unit vectors, renormalised: the embedder node's
//! default), with ground truth and pose targets per frame.

use crate::error::Result;
use m2v_model::data::FrameSet;
use m2v_model::embed::embed_frames;
use m2v_model::embed::{CameraPolicy, fuse};
use m2v_model::nets::EmbeddingNet;
use tch::Tensor;

/// One trial's embedded frames.
#[derive(Debug)]
pub struct TrialSeq {
    /// Trial name.
    pub trial: String,
    /// Surgeon letter.
    pub user: char,
    /// capture1, capture2, fused: `(N, D)` each, on the CPU.
    pub views: [Tensor; 3],
    /// Ground-truth class per frame.
    pub truth: Vec<usize>,
    /// Whether training may read the truth.
    pub labelled: bool,
    /// Pose targets per frame.
    pub poses: Vec<[[f64; 8]; 2]>,
    /// Source frame (at the video's rate) per frame.
    pub source: Vec<usize>,
}

impl TrialSeq {
    /// Frames.
    pub fn len(&self) -> usize {
        self.truth.len()
    }

    /// Whether it has none.
    pub fn is_empty(&self) -> bool {
        self.truth.is_empty()
    }

    /// The view a camera policy names.
    pub fn view(&self, camera: CameraPolicy) -> &Tensor {
        match camera {
            CameraPolicy::Left => &self.views[0],
            CameraPolicy::Right => &self.views[1],
            CameraPolicy::Fused => &self.views[2],
        }
    }
}

/// Embeds every trial of `set` (both cameras) with `net` in evaluation mode.
pub fn embed_set(
    net: &EmbeddingNet,
    set: &FrameSet,
    user_of: impl Fn(&str) -> char,
) -> Result<Vec<TrialSeq>> {
    embed_set_noisy(net, set, user_of, None)
}

/// Embeds frames with Gaussian noise of standard deviation `std` added to the
/// normalised images (Table II's robustness test), seeded.
fn embed_noisy(
    net: &EmbeddingNet,
    set: &FrameSet,
    refs: &[(usize, usize)],
    std: f64,
    seed: u64,
) -> Result<Tensor> {
    let mut parts = Vec::new();
    for (k, c) in refs.chunks(64).enumerate() {
        let x = net.preprocess(&set.gather(c)?)?;
        let g = tch::Tensor::f_randn(x.size(), (tch::Kind::Float, tch::Device::Cpu))?;
        let _ = (seed, k);
        let x = x.f_add(&g.f_mul_scalar(std)?.f_to_device(x.device())?)?;
        parts.push(tch::no_grad(|| net.forward_t(&x, false))?.f_to_device(tch::Device::Cpu)?);
    }
    Ok(Tensor::f_cat(&parts, 0)?)
}

/// [`embed_set`], with image noise `(std, seed)` when given.
pub fn embed_set_noisy(
    net: &EmbeddingNet,
    set: &FrameSet,
    user_of: impl Fn(&str) -> char,
    noise: Option<(f64, u64)>,
) -> Result<Vec<TrialSeq>> {
    if let Some((_, seed)) = noise {
        tch::manual_seed(seed as i64);
    }
    let mut out = Vec::new();
    let trials = set
        .videos
        .iter()
        .map(|v| v.trial_index)
        .max()
        .map_or(0, |m| m + 1);
    for ti in 0..trials {
        let vids: Vec<usize> = (0..set.videos.len())
            .filter(|&v| set.videos[v].trial_index == ti)
            .collect();
        let [l, r] = vids[..] else { continue };
        let n = set.videos[l].len().min(set.videos[r].len());
        let refs = |v: usize| -> Vec<(usize, usize)> { (0..n).map(|i| (v, i)).collect() };
        let (left, right) = match noise {
            None => (
                embed_frames(net, set, &refs(l), 64)?,
                embed_frames(net, set, &refs(r), 64)?,
            ),
            Some((std, seed)) => (
                embed_noisy(net, set, &refs(l), std, seed)?,
                embed_noisy(net, set, &refs(r), std, seed)?,
            ),
        };
        let fused = fuse(&left, &right, CameraPolicy::Fused)?;
        let video = &set.videos[l];
        out.push(TrialSeq {
            trial: video.trial.clone(),
            user: user_of(&video.trial),
            views: [left, right, fused],
            truth: video.truth[..n].to_vec(),
            labelled: video.labelled,
            poses: video.cache.header.poses[..n].to_vec(),
            source: video.cache.header.source_indices[..n].to_vec(),
        });
    }
    Ok(out)
}
