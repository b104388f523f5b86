//! Single-view time-contrastive loss (Sermanet et al., "Time-Contrastive Networks",
//! ICRA 2018), as the paper's svTCN baseline: the triplet loss where the positive is a
//! frame of the same video within `positive_s` seconds of the anchor and the negative
//! one of the same video more than `negative_s` seconds away. The TCN code's 6 and 12
//! frames are 2 s and 4 s at the paper's 3 fps; windows in seconds mean the same at
//! any rate. With `multi_view`, the other camera at the same instant is the positive
//! (multi-view TCN).

use super::Triplets;
use super::triplet::mine;
use m2v_model::config::Mining;
use rand::Rng;

/// Where a batch item comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeRef {
    /// Trial index.
    pub trial: usize,
    /// Camera (0 left, 1 right).
    pub camera: usize,
    /// Time in the trial, seconds.
    pub time_s: f64,
}

/// svTCN triplets of a batch.
pub fn mine_by_time(
    items: &[TimeRef],
    positive_s: f64,
    negative_s: f64,
    multi_view: bool,
    mining: Mining,
    dist: &[f32],
    rng: &mut impl Rng,
) -> Triplets {
    let same_video =
        |i: usize, j: usize| items[i].trial == items[j].trial && items[i].camera == items[j].camera;
    let dt = |i: usize, j: usize| (items[i].time_s - items[j].time_s).abs();
    mine(
        items.len(),
        |i, j| {
            if multi_view {
                items[i].trial == items[j].trial
                    && items[i].camera != items[j].camera
                    && dt(i, j) < 1e-6
            } else {
                same_video(i, j) && dt(i, j) <= positive_s
            }
        },
        |i, j| items[i].trial == items[j].trial && dt(i, j) > negative_s,
        mining,
        dist,
        rng,
    )
}
