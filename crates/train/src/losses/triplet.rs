//! The triplet loss (paper Eq. 3): `mean_t max(0, |xi_t - xi_t+|^2 - |xi_t - xi_t-|^2 + margin)`
//! on unit-norm embeddings, and its miners: for every anchor a random positive, and a
//! random negative (the paper's) or the semi-hard one (FaceNet: the closest negative
//! farther than the positive, else the farthest).

use super::Triplets;
use m2v_model::config::Mining;
use rand::Rng;
use tch::{Kind, Tensor};

/// The mean hinge over `t`'s triplets of rows of `emb` (`N x D`).
pub fn triplet_loss(emb: &Tensor, t: &Triplets, margin: f64) -> Result<Tensor, tch::TchError> {
    let dev = emb.device();
    let idx = |v: &[i64]| Tensor::f_from_slice(v).and_then(|x| x.f_to_device(dev));
    let a = emb.f_index_select(0, &idx(&t.anchor)?)?;
    let p = emb.f_index_select(0, &idx(&t.positive)?)?;
    let n = emb.f_index_select(0, &idx(&t.negative)?)?;
    let dap = a
        .f_sub(&p)?
        .f_square()?
        .f_sum_dim_intlist(1, false, Kind::Float)?;
    let dan = a
        .f_sub(&n)?
        .f_square()?
        .f_sum_dim_intlist(1, false, Kind::Float)?;
    dap.f_sub(&dan)?
        .f_add_scalar(margin)?
        .f_clamp_min(0.0)?
        .f_mean(Kind::Float)
}

/// Triplets of a batch of `n` items: every anchor with at least one positive and one
/// negative gets a random positive and a negative chosen by `mining` from the squared
/// distances `dist` (`n x n`, row-major; only read for semi-hard mining).
pub fn mine(
    n: usize,
    is_positive: impl Fn(usize, usize) -> bool,
    is_negative: impl Fn(usize, usize) -> bool,
    mining: Mining,
    dist: &[f32],
    rng: &mut impl Rng,
) -> Triplets {
    let mut t = Triplets::default();
    for a in 0..n {
        let pos: Vec<usize> = (0..n).filter(|&j| j != a && is_positive(a, j)).collect();
        let neg: Vec<usize> = (0..n).filter(|&j| j != a && is_negative(a, j)).collect();
        if pos.is_empty() || neg.is_empty() {
            continue;
        }
        let p = pos[rng.random_range(0..pos.len())];
        let ng = match mining {
            Mining::Random => neg[rng.random_range(0..neg.len())],
            Mining::SemiHard => {
                let dap = dist[a * n + p];
                let d = |j: usize| dist[a * n + j];
                neg.iter()
                    .copied()
                    .filter(|&j| d(j) > dap)
                    .min_by(|&x, &y| d(x).total_cmp(&d(y)))
                    .or_else(|| neg.iter().copied().max_by(|&x, &y| d(x).total_cmp(&d(y))))
                    .unwrap_or(neg[0])
            }
        };
        t.anchor.push(a as i64);
        t.positive.push(p as i64);
        t.negative.push(ng as i64);
    }
    t
}

/// Label triplets: positives share the anchor's class, negatives do not (unlabelled
/// items, `None`, take part in neither).
pub fn mine_by_label(
    classes: &[Option<usize>],
    mining: Mining,
    dist: &[f32],
    rng: &mut impl Rng,
) -> Triplets {
    mine(
        classes.len(),
        |i, j| classes[i].is_some() && classes[i] == classes[j],
        |i, j| classes[i].is_some() && classes[j].is_some() && classes[i] != classes[j],
        mining,
        dist,
        rng,
    )
}
