//! The N-pairs loss (Sohn, NeurIPS 2016) in the multi-class form of TensorFlow's
//! `npairs_loss`: logits `anchors . positives^T`, and a softmax cross-entropy against
//! targets spread evenly over the positives that share the anchor's label. Every
//! positive repels all negatives of the batch, not only the nearest.

use tch::{Kind, Tensor};

/// The loss of `anchors` and `positives` (`N x D` each, row `i` a pair of class `labels[i]`).
pub fn npairs_loss(
    anchors: &Tensor,
    positives: &Tensor,
    labels: &[i64],
) -> Result<Tensor, tch::TchError> {
    let dev = anchors.device();
    let l = Tensor::f_from_slice(labels)?.f_to_device(dev)?;
    let same = l
        .f_unsqueeze(1)?
        .f_eq_tensor(&l.f_unsqueeze(0)?)?
        .f_to_kind(Kind::Float)?;
    let target = same.f_div(&same.f_sum_dim_intlist(1, true, Kind::Float)?)?;
    let logits = anchors.f_matmul(&positives.f_transpose(0, 1)?)?;
    let logp = logits.f_log_softmax(1, Kind::Float)?;
    target
        .f_mul(&logp)?
        .f_sum_dim_intlist(1, false, Kind::Float)?
        .f_neg()?
        .f_mean(Kind::Float)
}

/// Pairs of a class-balanced batch: consecutive items of the same class, `(anchor, positive)`.
pub fn pairs(classes: &[Option<usize>]) -> (Vec<i64>, Vec<i64>, Vec<i64>) {
    let (mut a, mut p, mut l) = (Vec::new(), Vec::new(), Vec::new());
    let mut i = 0;
    while i + 1 < classes.len() {
        match (classes[i], classes[i + 1]) {
            (Some(x), Some(y)) if x == y => {
                a.push(i as i64);
                p.push(i as i64 + 1);
                l.push(x as i64);
                i += 2;
            }
            _ => i += 1,
        }
    }
    (a, p, l)
}
