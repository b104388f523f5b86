//! Train-time augmentation of `[0, 1]` float batches `(N, 3, H, W)`: a random crop
//! keeping at least `crop_scale_min` of each side, scaled back to the input size
//! (bilinear), then colour jitter (brightness, contrast, saturation factors in
//! `1 +- x`) and a white-balance shift (a gain in `1 +- x` per colour channel, as another
//! light or camera would give; off unless `white_balance > 0`, which draws nothing
//! when 0, so earlier recipes repeat exactly). Every draw comes from the caller's seeded
//! generator. Evaluation never augments.

use m2v_model::config::AugmentConfig;
use rand::Rng;
use tch::{Kind, Tensor};

/// An augmented copy of `x`.
pub fn augment(
    x: &Tensor,
    cfg: &AugmentConfig,
    rng: &mut impl Rng,
) -> Result<Tensor, tch::TchError> {
    if !cfg.enabled {
        return Ok(x.shallow_clone());
    }
    let (n, _, h, w) = x.size4()?;
    let mut out = Vec::with_capacity(n as usize);
    let factor = |rng: &mut dyn rand::RngCore, amp: f64| {
        if amp > 0.0 {
            1.0 + rng.random_range(-amp..=amp)
        } else {
            1.0
        }
    };
    for i in 0..n {
        let img = x.f_narrow(0, i, 1)?;
        let s = if cfg.crop_scale_min < 1.0 {
            rng.random_range(cfg.crop_scale_min..=1.0)
        } else {
            1.0
        };
        let (ch, cw) = (
            ((h as f64) * s).round() as i64,
            ((w as f64) * s).round() as i64,
        );
        let (ch, cw) = (ch.clamp(1, h), cw.clamp(1, w));
        let y0 = rng.random_range(0..=(h - ch));
        let x0 = rng.random_range(0..=(w - cw));
        let mut img = img.f_narrow(2, y0, ch)?.f_narrow(3, x0, cw)?;
        if (ch, cw) != (h, w) {
            img = img.f_upsample_bilinear2d([h, w], false, None, None)?;
        }
        let b = factor(rng, cfg.brightness);
        let c = factor(rng, cfg.contrast);
        let sat = factor(rng, cfg.saturation);
        img = img.f_mul_scalar(b)?;
        let mean = img.f_mean(Kind::Float)?;
        img = img.f_sub(&mean)?.f_mul_scalar(c)?.f_add(&mean)?;
        let grey = img.f_mean_dim([1i64].as_slice(), true, Kind::Float)?;
        img = img.f_sub(&grey)?.f_mul_scalar(sat)?.f_add(&grey)?;
        if cfg.white_balance > 0.0 {
            let gains: Vec<f32> = (0..3)
                .map(|_| factor(rng, cfg.white_balance) as f32)
                .collect();
            let gains = Tensor::from_slice(&gains)
                .f_view([1, 3, 1, 1])?
                .f_to_device(img.device())?;
            img = img.f_mul(&gains)?;
        }
        out.push(img);
    }
    Tensor::f_cat(&out, 0)?.f_clamp(0.0, 1.0)
}
