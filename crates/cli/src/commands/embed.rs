//! `m2v embed --model DIR --root ROOT --trials test|all|NAME,... --out DIR`: the
//! embedding of every frame at the model's rate, one `.npy` per trial.

use anyhow::Context as _;
use m2v_model::embed::{CameraPolicy, EmbedRequest, TrialSelection, embed_trials};
use std::path::PathBuf;

/// Arguments of `m2v embed`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model directory.
    #[arg(long)]
    model: PathBuf,
    /// Dataset root (containing Suturing/).
    #[arg(long)]
    root: PathBuf,
    /// test (the model's test trials) | validation (its validation part) | all | names
    /// separated by commas.
    #[arg(long, default_value = "test")]
    trials: TrialSelection,
    /// Output directory (OUT/<trial>.npy, OUT/<trial>_frames.npy, OUT/embed.json; never overwritten).
    #[arg(long)]
    out: PathBuf,
    /// fused (mean of both cameras, renormalised) | left | right.
    #[arg(long, default_value = "fused")]
    camera: CameraPolicy,
    /// Frame cache directory.
    #[arg(long)]
    cache: Option<PathBuf>,
}

/// Runs `m2v embed`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let req = EmbedRequest {
        model: args.model.clone(),
        root: args.root.clone(),
        trials: args.trials.clone(),
        out: args.out.clone(),
        camera: args.camera,
        cache_dir: args.cache.clone(),
        progress: true,
    };
    let index =
        embed_trials(&req).with_context(|| format!("embedding into {}", args.out.display()))?;
    let frames: usize = index.trials.values().sum();
    println!(
        "embedded {} trials ({frames} frames at {} fps, {}-D, model {}) into {}",
        index.trials.len(),
        index.fps,
        index.dim,
        index.model_id,
        args.out.display()
    );
    Ok(())
}
