//! The paper's embedding head (Sec. IV-B): two 3x3 convolutions (batch norm, ReLU)
//! on the backbone's features, a spatial softmax, a fully connected layer with ReLU,
//! a linear embedding layer and L2 normalisation.

use super::spatial_softmax::SpatialSoftmax;
use tch::{Tensor, nn, nn::ModuleT};

/// A 3x3 or 1x1 convolution without bias, batch norm (eps 1e-3), ReLU: torchvision's
/// `BasicConv2d` (`<path>.conv`, `<path>.bn`).
#[derive(Debug)]
pub struct ConvBn {
    conv: nn::Conv2D,
    bn: nn::BatchNorm,
}

impl ConvBn {
    /// A square kernel.
    pub fn new(p: &nn::Path, c_in: i64, c_out: i64, k: i64, stride: i64, pad: i64) -> Self {
        Self::rect(p, c_in, c_out, [k, k], [stride, stride], [pad, pad])
    }

    /// Any kernel shape.
    pub fn rect(
        p: &nn::Path,
        c_in: i64,
        c_out: i64,
        k: [i64; 2],
        stride: [i64; 2],
        pad: [i64; 2],
    ) -> Self {
        let cfg = nn::ConvConfigND::<[i64; 2]> {
            stride,
            padding: pad,
            bias: false,
            ..Default::default()
        };
        let bn = nn::BatchNormConfig {
            eps: 0.001,
            ..Default::default()
        };
        Self {
            conv: nn::conv(p / "conv", c_in, c_out, k, cfg),
            bn: nn::batch_norm2d(p / "bn", c_out, bn),
        }
    }
}

impl ModuleT for ConvBn {
    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        xs.apply(&self.conv).apply_t(&self.bn, train).relu()
    }
}

/// The head: `(N, C, H, W)` backbone features to `(N, D)` unit vectors.
#[derive(Debug)]
pub struct Head {
    conv1: ConvBn,
    conv2: ConvBn,
    spatial: SpatialSoftmax,
    fc: nn::Linear,
    embed: nn::Linear,
}

impl Head {
    /// `c_in` backbone channels, `channels`-deep convolutions, an `fc`-wide layer, `dim` outputs.
    pub fn new(p: &nn::Path, c_in: i64, channels: i64, fc: i64, dim: i64) -> Self {
        Self {
            conv1: ConvBn::new(&(p / "conv1"), c_in, channels, 3, 1, 1),
            conv2: ConvBn::new(&(p / "conv2"), channels, channels, 3, 1, 1),
            spatial: SpatialSoftmax::new(&(p / "spatial_softmax")),
            fc: nn::linear(p / "fc", 2 * channels, fc, Default::default()),
            embed: nn::linear(p / "embedding", fc, dim, Default::default()),
        }
    }

    /// The unnormalised embedding (before the L2 normalisation).
    pub fn forward_raw(&self, xs: &Tensor, train: bool) -> Result<Tensor, tch::TchError> {
        let f = xs.apply_t(&self.conv1, train).apply_t(&self.conv2, train);
        Ok(self
            .spatial
            .forward(&f)?
            .apply(&self.fc)
            .f_relu()?
            .apply(&self.embed))
    }

    /// The unit-norm embedding.
    pub fn forward(&self, xs: &Tensor, train: bool) -> Result<Tensor, tch::TchError> {
        l2_normalise(&self.forward_raw(xs, train)?)
    }
}

/// Rows scaled to unit L2 norm (`x / max(|x|, 1e-12)`, as `torch.nn.functional.normalize`).
pub fn l2_normalise(x: &Tensor) -> Result<Tensor, tch::TchError> {
    let n = x
        .f_norm_scalaropt_dim(2.0, [-1i64].as_slice(), true)?
        .f_clamp_min(1e-12)?;
    x.f_div(&n)
}
