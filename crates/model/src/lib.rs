//! A Motion2Vec model, loaded and run on tch (libtorch): what the nodes, `m2v predict`
//! and `m2v embed` need, and nothing of training (that is `m2v-train`). Tanwani et al.,
//! "Motion2Vec: Semi-Supervised Representation Learning from Surgical Videos", ICRA 2020.
//!
//! - [`nets`]: the Siamese embedding network (Sec. III-A, IV-B): a backbone (the
//!   paper's Inception-v3 to Mixed_5d, or a small CNN for CPUs), two 3x3 conv, a
//!   spatial softmax, FC, a 32-D unit-norm embedding;
//! - [`segmenter`] and [`policy`]: the biLSTM over embedded windows (Sec. III-B) and how
//!   a frame's label is chosen (online with a look-ahead, offline);
//! - [`pose`]: the pose network (Sec. III-D) and its decoding, [`imitation`]: IK commands;
//! - [`checkpoint`]: model directories (`model.toml` + safetensors), [`config`]: the
//!   configuration they record, [`limits`]: the bounds both are checked against;
//! - [`ensemble`]: cross-fitted members whose class probabilities [`predict`] averages;
//! - [`embed`]: `m2v embed`'s per-trial `.npy` files ([`embed_dir`], [`npy`]), [`data`]:
//!   frames streamed from memory-mapped caches.
//!
//! ```
//! use m2v_model::{config::ModelConfig, nets::{EmbeddingNet, NetSpec, images_from_rgb8}};
//!
//! let mut cfg = ModelConfig::default();
//! (cfg.head_channels, cfg.head_fc, cfg.small_channels) = (8, 16, [4, 4, 4, 8, 8]);
//! cfg.size = "32x24".parse()?;
//! let net = EmbeddingNet::new(&NetSpec::from_config(&cfg), tch::Device::Cpu)?;
//! let images = images_from_rgb8(&vec![128u8; 2 * 32 * 24 * 3], 2, 32, 24)?;
//! let e = net.embed_images(&images)?;
//! assert_eq!(e.size(), [2, 32]);
//! let norm = e.norm_scalaropt_dim(2.0, [1i64].as_slice(), false);
//! assert!((norm.double_value(&[0]) - 1.0).abs() < 1e-5);
//! // an image of the wrong size is an error, not a libtorch panic
//! let wrong = images_from_rgb8(&vec![0u8; 16 * 16 * 3], 1, 16, 16)?;
//! assert!(net.embed_images(&wrong).unwrap_err().to_string().contains("(N, 24, 32, 3) u8"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod camera;
pub mod checkpoint;
pub mod config;
pub mod data;
pub mod embed;
pub mod embed_dir;
pub mod ensemble;
pub mod error;
pub mod imitation;
pub mod inspect;
pub mod limits;
pub mod nets;
pub mod npy;
pub mod policy;
pub mod pose;
pub mod predict;
pub mod segmenter;

pub use error::{ModelError, Result};

/// The device training and inference use: the first GPU when libtorch sees one.
pub fn device() -> tch::Device {
    tch::Device::cuda_if_available()
}

/// What the linked libtorch offers on this machine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RuntimeInfo {
    /// Intra-op threads libtorch uses.
    pub threads: i32,
    /// Whether a CUDA device is usable (needs the `--no-as-needed` CUDA build, see README).
    pub cuda: bool,
    /// Number of CUDA devices.
    pub cuda_devices: i64,
}

/// Queries the linked libtorch.
pub fn runtime_info() -> RuntimeInfo {
    RuntimeInfo {
        threads: tch::get_num_threads(),
        cuda: tch::Cuda::is_available(),
        cuda_devices: tch::Cuda::device_count(),
    }
}
