//! The Motion2Vec learning core on tch (libtorch).
//!
//! For now this crate proves that libtorch from PyPI's `torch` wheel links and
//! runs (see `scripts/setup.sh`); the embedding network, metric losses and
//! sequence models of the paper (Tanwani et al., ICRA 2020, Sec. III) land here.
//!
//! ```
//! let info = m2v_learn::runtime_info();
//! assert!(info.threads >= 1);
//! ```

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
