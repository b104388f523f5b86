//! Temporal cycle consistency, regression variant (Dwibedi et al., CVPR 2019), as in
//! the authors' `tcc/deterministic_alignment.py` and `losses.py` (`regression_mse_var`):
//! every frame `u_i` of one video finds its soft nearest neighbour in the other
//! (`softmax(-|u_i - v_j|^2 / (D * temperature))`), which cycles back to a distribution
//! `beta` over the first video's frames; the loss is
//! `mean_i (exp(-log var_i) (t_i - mu_i)^2 + lambda log var_i)` with `mu`, `var` the
//! mean and variance of the (normalised) frame times under `beta`.

use tch::{Kind, Tensor};

/// Scaled negative squared L2 similarity: `-|a_i - b_j|^2 / D / temperature`.
fn similarity(a: &Tensor, b: &Tensor, temperature: f64) -> Result<Tensor, tch::TchError> {
    let d = a.size2()?.1 as f64;
    let aa = a.f_square()?.f_sum_dim_intlist(1, true, Kind::Float)?;
    let bb = b
        .f_square()?
        .f_sum_dim_intlist(1, true, Kind::Float)?
        .f_transpose(0, 1)?;
    let ab = a.f_matmul(&b.f_transpose(0, 1)?)?;
    let dist = aa.f_add(&bb)?.f_sub(&ab.f_mul_scalar(2.0)?)?;
    dist.f_mul_scalar(-1.0 / d / temperature)
}

/// One direction: `u -> v -> u`, with `steps_u` the normalised times of `u`'s frames.
pub fn cycle_loss(
    u: &Tensor,
    v: &Tensor,
    steps_u: &Tensor,
    temperature: f64,
    variance_lambda: f64,
) -> Result<Tensor, tch::TchError> {
    let alpha = similarity(u, v, temperature)?.f_softmax(1, Kind::Float)?;
    let nn = alpha.f_matmul(v)?;
    let beta = similarity(&nn, u, temperature)?.f_softmax(1, Kind::Float)?;
    let steps = steps_u.f_unsqueeze(0)?;
    let mu = beta
        .f_mul(&steps)?
        .f_sum_dim_intlist(1, false, Kind::Float)?;
    let var = steps
        .f_sub(&mu.f_unsqueeze(1)?)?
        .f_square()?
        .f_mul(&beta)?
        .f_sum_dim_intlist(1, false, Kind::Float)?;
    let log_var = var.f_log()?;
    let sq = steps_u.f_sub(&mu)?.f_square()?;
    log_var
        .f_neg()?
        .f_exp()?
        .f_mul(&sq)?
        .f_add(&log_var.f_mul_scalar(variance_lambda)?)?
        .f_mean(Kind::Float)
}

/// Both directions of a pair of videos, averaged.
pub fn tcc_loss(
    u: &Tensor,
    v: &Tensor,
    steps_u: &Tensor,
    steps_v: &Tensor,
    temperature: f64,
    variance_lambda: f64,
) -> Result<Tensor, tch::TchError> {
    let a = cycle_loss(u, v, steps_u, temperature, variance_lambda)?;
    let b = cycle_loss(v, u, steps_v, temperature, variance_lambda)?;
    a.f_add(&b)?.f_mul_scalar(0.5)
}
