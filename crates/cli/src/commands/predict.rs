//! `m2v predict --model DIR (--root ROOT --trials test|all|NAME,... | --bag FILE)
//! [--policy offline|online] [--look-ahead L] --out PRED`: one CSV per trial (or bag)
//! with labels, probabilities, decoded poses and embeddings (m2v_model::predict).
//!
//! Bags: the stereo pairs of `/stereo/left/image_raw` and `/stereo/right/image_raw`
//! with equal header stamps, rgb8, bgr8 or mono8 of any size (resized to the model's
//! input with the frame caches' resize); the `frame` column is the stamp times
//! `--source-fps` (the bags of `m2v bag from-jigsaws` stamp source frame / 30 s).

use anyhow::{Context as _, bail};
use m2v_model::embed::{CameraPolicy, TrialSelection, resolve_trials};
use m2v_model::predict::{Policy, Predictor};
use std::path::PathBuf;

/// Arguments of `m2v predict`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model directory (embedding, segmenter and pose parts), or an ensemble of
    /// them (`m2v train --crossfit K`: the members' probabilities averaged).
    #[arg(long)]
    model: PathBuf,
    /// Dataset root (containing Suturing/).
    #[arg(long, conflicts_with = "bag", required_unless_present = "bag")]
    root: Option<PathBuf>,
    /// test (the model's test trials) | validation (its validation part) | all | names
    /// separated by commas (with --root).
    #[arg(long, default_value = "test", conflicts_with = "bag")]
    trials: TrialSelection,
    /// A bag with the stereo topics instead of --root.
    #[arg(long)]
    bag: Option<PathBuf>,
    /// offline (the paper's: the window centred on each frame) | online.
    #[arg(long, default_value = "offline")]
    policy: String,
    /// Online look-ahead in frames, 0 (causal) ..= 63.
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=m2v_model::policy::MAX_LOOK_AHEAD as u64))]
    look_ahead: Option<u64>,
    /// Output directory: PRED/<trial>.csv (never overwritten).
    #[arg(long)]
    out: PathBuf,
    /// fused | left | right.
    #[arg(long, default_value = "fused")]
    camera: CameraPolicy,
    /// Leave the pose columns empty (for a model without a pose part).
    #[arg(long)]
    no_pose: bool,
    /// The surgeon's per-surgeon pose network for a bag (default: the all-surgeon one;
    /// with --root each trial's own surgeon).
    #[arg(long, conflicts_with = "no_pose")]
    surgeon: Option<char>,
    /// Source frame rate of a bag's stamps.
    #[arg(long, default_value_t = m2v_data::layout::SOURCE_FPS, value_parser = super::frame_rate)]
    source_fps: f64,
    /// Frame cache directory (with --root).
    #[arg(long, conflicts_with = "bag")]
    cache: Option<PathBuf>,
}

/// Runs `m2v predict`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let policy = super::labelling_policy(&args.policy, args.look_ahead)?;
    if !(args.source_fps.is_finite() && args.source_fps > 0.0) {
        bail!(
            "--source-fps {}: must be a finite number > 0",
            args.source_fps
        );
    }
    if args.surgeon.is_some() && args.bag.is_none() {
        bail!(
            "--surgeon applies to --bag (with --root, each trial's own surgeon's network is used)"
        );
    }
    let p = Predictor::load(&args.model, !args.no_pose)
        .with_context(|| format!("loading {}", args.model.display()))?;
    if let Some(u) = args.surgeon {
        p.check_surgeon(u)?;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    if let Some(bag) = &args.bag {
        return predict_bag(args, &p, bag, policy);
    }
    let Some(root) = &args.root else {
        bail!("--root or --bag is required")
    };
    let ds = m2v_data::layout::Dataset::open(root, "Suturing")?;
    let names = resolve_trials(&ds, &args.trials, &p.model.training)?;
    for n in &names {
        let csv = args.out.join(format!("{n}.csv"));
        if csv.exists() {
            bail!("{} already exists: refusing to overwrite it", csv.display());
        }
    }
    let cache_root = args
        .cache
        .clone()
        .unwrap_or_else(|| m2v_model::data::default_cache_dir(root));
    let bar = indicatif::ProgressBar::new(names.len() as u64);
    let mut frames_total = 0;
    for n in &names {
        bar.set_message(n.clone());
        let csv = args.out.join(format!("{n}.csv"));
        frames_total += p.predict_trial(&ds, n, &cache_root, policy, args.camera, &csv)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    println!(
        "predicted {} trials ({frames_total} frames, {} policy) into {}",
        names.len(),
        match policy {
            Policy::Offline => "offline".to_owned(),
            Policy::Online(l) => format!("online, look-ahead {l}"),
        },
        args.out.display()
    );
    Ok(())
}

fn predict_bag(
    args: &Args,
    p: &Predictor,
    path: &std::path::Path,
    policy: Policy,
) -> anyhow::Result<()> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "bag".into());
    let csv = args.out.join(format!("{stem}.csv"));
    if csv.exists() {
        bail!("{} already exists: refusing to overwrite it", csv.display());
    }
    let input = p.input_size();
    let sp = m2v_suite::offline::read_stereo_pairs(path, Some(input))?;
    if sp.unpaired > 0 || sp.undecodable > 0 {
        eprintln!(
            "{}: {} images without a partner of the same stamp, {} undecodable: skipped",
            path.display(),
            sp.unpaired,
            sp.undecodable
        );
    }
    let pairs: Vec<m2v_model::predict::StereoFrame<'_>> = sp
        .pairs
        .iter()
        .map(|([l, r], size)| ([l.as_slice(), r.as_slice()], *size))
        .collect();
    let rows = p.predict_pairs(
        &pairs,
        &sp.stamps,
        args.source_fps,
        args.camera,
        policy,
        args.surgeon,
        &csv,
    )?;
    println!(
        "predicted {} ({} stereo pairs) into {}",
        path.display(),
        rows,
        csv.display()
    );
    Ok(())
}
