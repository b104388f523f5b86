//! Throughput of the training step and of inference, for `m2v learn bench` (which
//! runs `scripts/bench_torch.py`, the same network in PyTorch, beside it).
//!
//! A training step is what [`crate::train`] does per batch minus reading frames:
//! rgb8 to float, normalise, forward in training mode, triplets by label (8 classes
//! of 16 frames, random negatives), the triplet loss, backward, AdamW.

use crate::error::Result;
use crate::losses::{squared_distances, triplet};
use crate::optim::AdamW;
use m2v_model::config::{Backbone, EmbedConfig, Mining, ModelConfig};
use m2v_model::nets::{EmbeddingNet, NetSpec};
use rand::{Rng, SeedableRng};
use std::time::Instant;
use tch::{Device, Kind, Tensor};

fn random_images(spec: &NetSpec, n: usize, device: Device) -> Result<Tensor> {
    Ok(Tensor::f_randint(
        256,
        [
            n as i64,
            spec.input_height as i64,
            spec.input_width as i64,
            3,
        ],
        (Kind::Uint8, device),
    )?)
}

/// Training images per second over `steps` steps after `warmup` steps.
pub fn train_images_per_s(
    spec: &NetSpec,
    batch: usize,
    steps: usize,
    warmup: usize,
) -> Result<f64> {
    tch::manual_seed(0);
    let device = m2v_model::device();
    let net = EmbeddingNet::new(spec, device)?;
    let mut opt = AdamW::new(&net.vs, 1e-4)?;
    let imgs = random_images(spec, batch, device)?;
    let classes: Vec<Option<usize>> = (0..batch).map(|i| Some(i / 16 % 8)).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut t0 = Instant::now();
    for s in 0..warmup + steps {
        if s == warmup {
            t0 = Instant::now();
        }
        let x = net.normalise(&net.to_unit(&imgs)?)?;
        let emb = net.forward_t(&x, true)?;
        let host =
            Vec::<f32>::try_from(emb.f_detach()?.f_to_device(Device::Cpu)?.f_flatten(0, -1)?)?;
        let dist = squared_distances(&host, batch);
        let t = triplet::mine_by_label(&classes, Mining::Random, &dist, &mut rng);
        let loss = triplet::triplet_loss(&emb, &t, 0.2)?;
        opt.zero_grad();
        loss.f_backward()?;
        opt.step(1e-3 * (1.0 + 0.01 * rng.random::<f64>()))?;
    }
    Ok((steps * batch) as f64 / t0.elapsed().as_secs_f64())
}

/// Inference images per second (rgb8 in, embeddings out, evaluation mode).
pub fn infer_images_per_s(spec: &NetSpec, batch: usize, iters: usize) -> Result<f64> {
    tch::manual_seed(0);
    let net = EmbeddingNet::new(spec, m2v_model::device())?;
    let imgs = random_images(spec, batch, net.device())?;
    let _ = net.embed_images(&imgs)?;
    let t0 = Instant::now();
    for _ in 0..iters {
        let _ = net.embed_images(&imgs)?;
    }
    Ok((iters * batch) as f64 / t0.elapsed().as_secs_f64())
}

/// One measurement of `m2v learn bench`.
#[derive(Debug, Clone)]
pub struct BenchCase {
    /// Its row name.
    pub name: String,
    /// The network.
    pub spec: NetSpec,
    /// A training step (else inference).
    pub train: bool,
    /// Images per batch.
    pub batch: usize,
}

/// The measurements of `m2v learn bench`: a training step of the `--quick` network, and
/// inference of both backbones at batch 1 and 8.
pub fn bench_cases() -> Result<Vec<BenchCase>> {
    let quick = NetSpec::from_config(&EmbedConfig::quick().model);
    let inception = NetSpec::from_config(&ModelConfig {
        backbone: Backbone::InceptionV3,
        size: m2v_model::config::Size {
            width: 320,
            height: 240,
        },
        ..ModelConfig::default()
    });
    let mut cases = vec![BenchCase {
        name: format!(
            "train step, small (--quick) {}x{}, batch 128",
            quick.input_width, quick.input_height
        ),
        spec: quick.clone(),
        train: true,
        batch: 128,
    }];
    for (label, spec) in [
        ("small (--quick) 128x96", &quick),
        ("inception-v3 320x240, paper head", &inception),
    ] {
        for b in [1, 8] {
            cases.push(BenchCase {
                name: format!("inference, {label}, batch {b}"),
                spec: spec.clone(),
                train: false,
                batch: b,
            });
        }
    }
    Ok(cases)
}

/// Images/s of the same measurement in PyTorch: `python script` (`scripts/bench_torch.py`)
/// with the case's network, `steps` timed steps and `threads` threads; `Err` says why
/// it could not be measured.
pub fn torch_images_per_s(
    python: &std::path::Path,
    script: &std::path::Path,
    c: &BenchCase,
    steps: u64,
    threads: i32,
) -> std::result::Result<f64, String> {
    let s = &c.spec;
    let out = std::process::Command::new(python)
        .arg(script)
        .args(["--mode", if c.train { "train" } else { "infer" }])
        .args(["--backbone", s.backbone.name()])
        .args(["--size", &format!("{}x{}", s.input_width, s.input_height)])
        .args(["--batch", &c.batch.to_string()])
        .args(["--head-channels", &s.head_channels.to_string()])
        .args(["--head-fc", &s.head_fc.to_string()])
        .args([
            "--small-channels",
            &s.small_channels.map(|x| x.to_string()).join(","),
        ])
        .args([
            "--steps",
            &steps.to_string(),
            "--threads",
            &threads.to_string(),
        ])
        .output()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(err.lines().last().unwrap_or("failed").to_owned());
    }
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).map_err(|e| format!("bad output: {e}"))?;
    v["images_per_s"]
        .as_f64()
        .ok_or_else(|| "no images_per_s".into())
}
