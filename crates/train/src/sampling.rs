//! Which frames make a training batch, for each loss:
//! - class-balanced (triplet, N-pairs): `P` surgemes, `batch / P` labelled frames each;
//! - temporal (svTCN): a few videos, anchors spread over each with a positive within
//!   the positive window (or, multi-view, the other camera at the same instant);
//! - sequences (TCC): pairs of videos of different trials, `F` frames each in time order.
//!
//! All draws come from the caller's seeded generator, so training is reproducible.

use crate::error::Result;
use m2v_model::ModelError;
use m2v_model::data::{FrameRef, FrameSet};
use rand::Rng;
use rand::seq::{IndexedRandom, SliceRandom};

/// Draws batches from a frame set.
#[derive(Debug)]
pub struct Sampler {
    /// Labelled frames by class.
    by_class: Vec<Vec<FrameRef>>,
    /// Classes with labelled frames.
    present: Vec<usize>,
    /// Videos with at least two frames.
    videos: Vec<usize>,
}

impl Sampler {
    /// Indexes `set`'s frames; `needs_labels` refuses a set with fewer than two surgemes.
    pub fn new(set: &FrameSet, n_classes: usize, needs_labels: bool) -> Result<Self> {
        let mut by_class = vec![Vec::new(); n_classes];
        for (v, video) in set.videos.iter().enumerate() {
            for i in 0..video.len() {
                if let Some(c) = video.class(i) {
                    by_class[c].push((v, i));
                }
            }
        }
        let present: Vec<usize> = (0..n_classes)
            .filter(|&c| !by_class[c].is_empty())
            .collect();
        if needs_labels && present.len() < 2 {
            return Err(ModelError::TrainingSet(format!(
                "the labelled training frames hold {} surgeme{}: metric learning on labels needs at least two",
                present.len(),
                if present.len() == 1 { "" } else { "s" }
            )).into());
        }
        let videos: Vec<usize> = (0..set.videos.len())
            .filter(|&v| set.videos[v].len() >= 2)
            .collect();
        if videos.is_empty() {
            return Err(
                ModelError::TrainingSet("no training video has two frames or more".into()).into(),
            );
        }
        Ok(Self {
            by_class,
            present,
            videos,
        })
    }

    /// Labelled frames in the set.
    pub fn labelled_frames(&self) -> usize {
        self.by_class.iter().map(Vec::len).sum()
    }

    /// `n` frames: `classes_per_batch` classes (fewer if fewer are present), the same
    /// number of frames of each, consecutive in the batch (so N-pairs can pair them).
    pub fn class_balanced(
        &self,
        n: usize,
        classes_per_batch: usize,
        rng: &mut impl Rng,
    ) -> Vec<FrameRef> {
        let p = classes_per_batch.min(self.present.len()).max(1);
        let mut classes = self.present.clone();
        classes.shuffle(rng);
        let per = (n / p).max(2) & !1; // even, so frames pair up
        let mut out = Vec::with_capacity(n);
        let mut k = 0;
        while out.len() < n {
            let c = classes[k % p];
            let pool = &self.by_class[c];
            let take = per.min(n - out.len());
            if pool.len() >= take {
                out.extend(pool.choose_multiple(rng, take).copied());
            } else {
                out.extend((0..take).map(|_| pool[rng.random_range(0..pool.len())]));
            }
            k += 1;
        }
        out
    }

    /// `n` frames for svTCN: videos of 16 frames each, 8 anchors spread over the video
    /// with a positive within `positive_frames` of each (or, with `multi_view`, 8
    /// instants of a trial seen by both cameras).
    pub fn temporal(
        &self,
        set: &FrameSet,
        n: usize,
        positive_frames: usize,
        multi_view: bool,
        rng: &mut impl Rng,
    ) -> Vec<FrameRef> {
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let v = self.videos[rng.random_range(0..self.videos.len())];
            let len = set.videos[v].len();
            let pairs = 8.min((n - out.len()) / 2).max(1);
            for k in 0..pairs {
                // stratified: one anchor in each eighth of the video
                let lo = k * len / pairs;
                let hi = ((k + 1) * len / pairs).max(lo + 1);
                let a = rng.random_range(lo..hi);
                if multi_view {
                    let twin = set.videos.iter().position(|o| {
                        o.trial_index == set.videos[v].trial_index
                            && o.camera != set.videos[v].camera
                            && o.len() > a
                    });
                    out.push((v, a));
                    out.push((twin.unwrap_or(v), a));
                } else {
                    let w = positive_frames.max(1);
                    let p_lo = a.saturating_sub(w);
                    let p_hi = (a + w).min(len - 1);
                    let mut p = rng.random_range(p_lo..=p_hi);
                    if p == a {
                        p = if a + 1 < len { a + 1 } else { a - 1 };
                    }
                    out.push((v, a));
                    out.push((v, p));
                }
                if out.len() >= n {
                    break;
                }
            }
        }
        out.truncate(n);
        out
    }

    /// `pairs` pairs of videos of different trials, `frames` frames of each in time order
    /// (one drawn in each of `frames` equal stretches of the video).
    pub fn sequences(
        &self,
        set: &FrameSet,
        pairs: usize,
        frames: usize,
        rng: &mut impl Rng,
    ) -> Vec<FrameRef> {
        let mut out = Vec::with_capacity(2 * pairs * frames);
        let pick = |v: usize, rng: &mut dyn rand::RngCore, out: &mut Vec<FrameRef>| {
            let len = set.videos[v].len();
            for k in 0..frames {
                let lo = k * len / frames;
                let hi = ((k + 1) * len / frames).max(lo + 1).min(len);
                out.push((v, rng.random_range(lo.min(len - 1)..hi)));
            }
        };
        for _ in 0..pairs {
            let u = self.videos[rng.random_range(0..self.videos.len())];
            let others: Vec<usize> = self
                .videos
                .iter()
                .copied()
                .filter(|&o| set.videos[o].trial_index != set.videos[u].trial_index)
                .collect();
            let v = if others.is_empty() {
                u
            } else {
                others[rng.random_range(0..others.len())]
            };
            pick(u, rng, &mut out);
            pick(v, rng, &mut out);
        }
        out
    }
}
