//! Spatial softmax (Finn et al., "Deep Spatial Autoencoders", ICRA 2016), as the
//! paper's head uses it (Sec. IV-B): per channel, a softmax over the feature map
//! with a learned temperature, then the expected x and y image coordinates.

use tch::{Kind, Tensor, nn};

/// A spatial softmax with a learned temperature (`<path>.temperature`, initialised to 1).
#[derive(Debug)]
pub struct SpatialSoftmax {
    /// The temperature `alpha` of `softmax(features / alpha)`.
    pub temperature: Tensor,
}

impl SpatialSoftmax {
    /// A new layer under `p`.
    pub fn new(p: &nn::Path) -> Self {
        Self {
            temperature: p.var("temperature", &[1], nn::Init::Const(1.0)),
        }
    }

    /// `(N, C, H, W)` features to `(N, 2C)` keypoints: the expected x of every
    /// channel, then the expected y, in `[-1, 1]` (x left to right, y top to bottom).
    pub fn forward(&self, xs: &Tensor) -> Result<Tensor, tch::TchError> {
        spatial_softmax(xs, &self.temperature)
    }
}

/// The function itself, for tests and for callers holding their own temperature.
pub fn spatial_softmax(xs: &Tensor, temperature: &Tensor) -> Result<Tensor, tch::TchError> {
    let (n, c, h, w) = xs.size4()?;
    let opts = (xs.kind(), xs.device());
    let pos_x = Tensor::f_linspace(-1.0, 1.0, w, opts)?
        .f_view([1, w])?
        .f_expand([h, w], false)?
        .f_reshape([h * w])?;
    let pos_y = Tensor::f_linspace(-1.0, 1.0, h, opts)?
        .f_view([h, 1])?
        .f_expand([h, w], false)?
        .f_reshape([h * w])?;
    let p = xs
        .f_reshape([n, c, h * w])?
        .f_div(temperature)?
        .f_softmax(-1, Kind::Float)?;
    let ex = p.f_mul(&pos_x)?.f_sum_dim_intlist(-1, false, Kind::Float)?;
    let ey = p.f_mul(&pos_y)?.f_sum_dim_intlist(-1, false, Kind::Float)?;
    Tensor::f_cat(&[ex, ey], 1)
}
