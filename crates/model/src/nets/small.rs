//! The `small` backbone: five 3x3 conv blocks (batch norm, ReLU) with strides
//! 2, 2, 1, 2, 1, so 160x120 becomes a 20x15 feature map (stride 8). Sized to
//! train on a 2-core CPU; the paper's Inception trunk is [`super::inception`].

use super::head::ConvBn;
use tch::{Tensor, nn, nn::ModuleT};

/// The strides of the five blocks.
pub const STRIDES: [i64; 5] = [2, 2, 1, 2, 1];

/// Five conv blocks to stride 8.
#[derive(Debug)]
pub struct SmallCnn {
    blocks: Vec<ConvBn>,
    /// Channels of the last block.
    pub out_channels: i64,
}

impl SmallCnn {
    /// Blocks `block0..block4` under `p` with these channel counts.
    pub fn new(p: &nn::Path, channels: [i64; 5]) -> Self {
        let mut c_in = 3;
        let blocks = channels
            .iter()
            .zip(STRIDES)
            .enumerate()
            .map(|(i, (&c, s))| {
                let b = ConvBn::new(&(p / format!("block{i}")), c_in, c, 3, s, 1);
                c_in = c;
                b
            })
            .collect();
        Self {
            blocks,
            out_channels: channels[4],
        }
    }
}

impl ModuleT for SmallCnn {
    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        self.blocks
            .iter()
            .fold(xs.shallow_clone(), |x, b| x.apply_t(b, train))
    }
}
