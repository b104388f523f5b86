//! torchvision's Inception-v3 up to `Mixed_5d`, the paper's backbone (Sec. IV-B),
//! with torchvision's parameter names (`Conv2d_1a_3x3.conv.weight`,
//! `Mixed_5b.branch5x5_1.bn.running_mean`, ...), so weights exported from
//! torchvision by `scripts/export_torchvision.py` load by name. Input: images
//! normalised to `[-1, 1]` (what torchvision's `transform_input` produces for
//! ImageNet weights); output: 288 channels at stride 8 (35x35 for 299x299).

use super::head::ConvBn;
use tch::{Tensor, nn, nn::ModuleT};

/// torchvision's `InceptionA` block.
#[derive(Debug)]
struct InceptionA {
    b1: ConvBn,
    b5_1: ConvBn,
    b5_2: ConvBn,
    b3_1: ConvBn,
    b3_2: ConvBn,
    b3_3: ConvBn,
    pool: ConvBn,
}

impl InceptionA {
    fn new(p: &nn::Path, c_in: i64, pool_features: i64) -> Self {
        Self {
            b1: ConvBn::new(&(p / "branch1x1"), c_in, 64, 1, 1, 0),
            b5_1: ConvBn::new(&(p / "branch5x5_1"), c_in, 48, 1, 1, 0),
            b5_2: ConvBn::new(&(p / "branch5x5_2"), 48, 64, 5, 1, 2),
            b3_1: ConvBn::new(&(p / "branch3x3dbl_1"), c_in, 64, 1, 1, 0),
            b3_2: ConvBn::new(&(p / "branch3x3dbl_2"), 64, 96, 3, 1, 1),
            b3_3: ConvBn::new(&(p / "branch3x3dbl_3"), 96, 96, 3, 1, 1),
            pool: ConvBn::new(&(p / "branch_pool"), c_in, pool_features, 1, 1, 0),
        }
    }
}

impl ModuleT for InceptionA {
    fn forward_t(&self, xs: &Tensor, tr: bool) -> Tensor {
        let b1 = xs.apply_t(&self.b1, tr);
        let b5 = xs.apply_t(&self.b5_1, tr).apply_t(&self.b5_2, tr);
        let b3 = xs
            .apply_t(&self.b3_1, tr)
            .apply_t(&self.b3_2, tr)
            .apply_t(&self.b3_3, tr);
        // F.avg_pool2d(x, 3, stride=1, padding=1): count_include_pad=True
        let bp = xs
            .avg_pool2d([3, 3], [1, 1], [1, 1], false, true, None)
            .apply_t(&self.pool, tr);
        Tensor::cat(&[b1, b5, b3, bp], 1)
    }
}

/// Inception-v3 from the input to `Mixed_5d`.
#[derive(Debug)]
pub struct InceptionTrunk {
    stem: Vec<ConvBn>,
    mixed: Vec<InceptionA>,
}

/// Channels of `Mixed_5d`.
pub const OUT_CHANNELS: i64 = 288;

impl InceptionTrunk {
    /// The trunk's modules under `p`, named as in torchvision.
    pub fn new(p: &nn::Path) -> Self {
        Self {
            stem: vec![
                ConvBn::new(&(p / "Conv2d_1a_3x3"), 3, 32, 3, 2, 0),
                ConvBn::new(&(p / "Conv2d_2a_3x3"), 32, 32, 3, 1, 0),
                ConvBn::new(&(p / "Conv2d_2b_3x3"), 32, 64, 3, 1, 1),
                ConvBn::new(&(p / "Conv2d_3b_1x1"), 64, 80, 1, 1, 0),
                ConvBn::new(&(p / "Conv2d_4a_3x3"), 80, 192, 3, 1, 0),
            ],
            mixed: vec![
                InceptionA::new(&(p / "Mixed_5b"), 192, 32),
                InceptionA::new(&(p / "Mixed_5c"), 256, 64),
                InceptionA::new(&(p / "Mixed_5d"), 288, 64),
            ],
        }
    }
}

fn max_pool(xs: &Tensor) -> Tensor {
    xs.max_pool2d([3, 3], [2, 2], [0, 0], [1, 1], false)
}

impl ModuleT for InceptionTrunk {
    fn forward_t(&self, xs: &Tensor, tr: bool) -> Tensor {
        let s = &self.stem;
        let x = xs.apply_t(&s[0], tr).apply_t(&s[1], tr).apply_t(&s[2], tr);
        let x = max_pool(&x).apply_t(&s[3], tr).apply_t(&s[4], tr);
        self.mixed
            .iter()
            .fold(max_pool(&x), |x, m| x.apply_t(m, tr))
    }
}
