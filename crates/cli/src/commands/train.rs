//! `m2v train`: the paper's training pipeline into one model directory: the embedding
//! (Sec. III-A), the biLSTM segmenter (III-B), the semi-supervised rounds (III-C, when
//! some training trials are unlabelled) and pose imitation (III-D). `--stage` runs one
//! of them; the later stages run on an existing directory. `--crossfit K` trains K
//! cross-fitted members into one ensemble directory (`m2v_model::ensemble`).

use anyhow::{Context as _, bail};
use m2v_model::config::{
    Backbone, DEFAULT_CONFIG_TOML, EmbedConfig, Holdout, Labelled, LossKind, Size,
};
use m2v_train::pipeline::{StageRequest, stage_pose, stage_segmenter, stage_semi};
use m2v_train::train::{TrainRequest, train_embedding};
use std::path::PathBuf;

/// Arguments of `m2v train`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset root (containing Suturing/).
    #[arg(long, required_unless_present = "show_default_config")]
    root: Option<PathBuf>,
    /// The model directory to write (must be new or empty, unless --resume).
    #[arg(long, required_unless_present = "show_default_config")]
    out: Option<PathBuf>,
    /// One stage: embed | segmenter | semi | pose (default: the whole pipeline; the
    /// semi-supervised rounds run when some training trials are unlabelled).
    #[arg(long)]
    stage: Option<String>,
    /// TOML configuration (see --show-default-config); flags override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print every configuration key with its default and meaning, then exit.
    #[arg(long)]
    show_default_config: bool,
    /// The preset for 2-core CPUs (small backbone at 128x96, narrow head, semi-hard triplets, 12 epochs).
    #[arg(long)]
    quick: bool,
    /// Continue the run in --out from its last checkpoint.
    #[arg(long)]
    resume: bool,
    /// Stop after this many epochs of this run (--resume continues it exactly).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    stop_after_epochs: Option<u64>,
    /// paper | loso:K | louo:K.
    #[arg(long)]
    split: Option<String>,
    /// test (the final run: fit on every training trial, score test once at the end) |
    /// validation (a recipe choice: hold the split's validation part out and score it;
    /// docs/contracts.md, "Splits").
    #[arg(long)]
    holdout: Option<Holdout>,
    /// triplet | npairs | svtcn | tcc | m2v-t.
    #[arg(long)]
    loss: Option<LossKind>,
    /// small | inception-v3.
    #[arg(long)]
    backbone: Option<Backbone>,
    /// Backbone weights (safetensors by torchvision name, scripts/export_torchvision.py).
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Input size WxH.
    #[arg(long)]
    size: Option<Size>,
    /// Epochs.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    epochs: Option<u64>,
    /// Frames per batch.
    #[arg(long, value_parser = clap::value_parser!(u64).range(4..))]
    batch: Option<u64>,
    /// Batches per epoch (default: training frames / batch).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    steps_per_epoch: Option<u64>,
    /// Seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Training trials carrying labels: all | N | FRACTION.
    #[arg(long)]
    labelled: Option<Labelled>,
    /// Frame cache directory.
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Train a cross-fitted ensemble of K members (2..=16) into --out: member k
    /// (`fold-k/`, a whole model directory) trains its embedding on the training trials
    /// outside fold k (the folds by trial number: number mod K = k mod K), its segmenter
    /// and pose on all of them; `ensemble.toml` lists them and `m2v predict --model OUT`
    /// averages their class probabilities. --stage and --resume apply to every member.
    #[arg(long, value_parser = clap::value_parser!(u64).range(2..=16))]
    crossfit: Option<u64>,
}

/// The configuration the flags describe.
fn config(args: &Args) -> anyhow::Result<EmbedConfig> {
    let mut c = match (&args.config, args.quick) {
        (Some(p), false) => EmbedConfig::from_file(p)?,
        (None, true) => EmbedConfig::quick(),
        (None, false) => EmbedConfig::default(),
        (Some(_), true) => bail!("--quick and --config: choose one"),
    };
    if let Some(s) = &args.split {
        c.data.split.clone_from(s);
    }
    if let Some(h) = args.holdout {
        c.data.holdout = h;
    }
    if let Some(l) = args.loss {
        c.loss.kind = l;
    }
    if let Some(b) = args.backbone {
        c.model.backbone = b;
    }
    if let Some(w) = &args.weights {
        c.model.weights = Some(w.clone());
    }
    if let Some(s) = args.size {
        c.model.size = s;
    }
    if let Some(e) = args.epochs {
        c.train.epochs = e as usize;
    }
    if let Some(b) = args.batch {
        c.train.batch = b as usize;
    }
    if let Some(s) = args.steps_per_epoch {
        c.train.steps_per_epoch = s as usize;
    }
    if let Some(s) = args.seed {
        c.train.seed = s;
    }
    if let Some(l) = args.labelled {
        c.data.labelled = l;
    }
    if let Some(d) = &args.cache {
        c.data.cache_dir = Some(d.clone());
    }
    let source = match &args.config {
        Some(p) => format!("{} with the command line's flags", p.display()),
        None => "the command line".into(),
    };
    c.validate(&source)?;
    Ok(c)
}

/// Runs `m2v train`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    if args.show_default_config {
        print!("{DEFAULT_CONFIG_TOML}");
        return Ok(());
    }
    let (Some(root), Some(out)) = (&args.root, &args.out) else {
        bail!("--root and --out are required");
    };
    let stage = args.stage.as_deref();
    if let Some(s) = stage
        && !["embed", "segmenter", "semi", "pose"].contains(&s)
    {
        bail!("--stage {s:?}: expected embed, segmenter, semi or pose");
    }
    let cfg = config(args)?;
    if let Some(folds) = args.crossfit {
        return crossfit(args, root, out, &cfg, folds as usize);
    }
    pipeline(args, root, out, cfg)
}

/// `--crossfit K`: the members `fold-1` .. `fold-K` in turn, then `ensemble.toml`.
fn crossfit(
    args: &Args,
    root: &std::path::Path,
    out: &std::path::Path,
    cfg: &EmbedConfig,
    folds: usize,
) -> anyhow::Result<()> {
    use m2v_model::ensemble::{self, EnsembleToml};
    if let Some(c) = &cfg.data.crossfit {
        bail!(
            "--crossfit {folds} and data.crossfit = {c:?}: --crossfit sets each member's fold; leave data.crossfit out of the configuration"
        );
    }
    let members: Vec<String> = (1..=folds).map(|k| format!("fold-{k}")).collect();
    // a new ensemble starts as a new model directory does: the whole pipeline or its first stage
    if matches!(args.stage.as_deref(), None | Some("embed")) && !args.resume {
        if m2v_model::checkpoint::is_nonempty_dir(out)? {
            bail!(
                "{} already exists and is not empty: refusing to overwrite it (--resume continues a run)",
                out.display()
            );
        }
    } else if !members.iter().any(|m| out.join(m).is_dir()) {
        bail!(
            "{}: no members (fold-1 ..) of an ensemble to {}",
            out.display(),
            if args.resume {
                "resume"
            } else {
                "train a stage of"
            }
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    for (k, name) in members.iter().enumerate() {
        let mut c = cfg.clone();
        c.data.crossfit = Some(format!("{}/{folds}", k + 1));
        eprintln!(
            "cross-fitted member {} of {folds}: its embedding trains outside fold {}, into {}",
            k + 1,
            k + 1,
            out.join(name).display()
        );
        println!("member {name}:");
        pipeline(args, root, &out.join(name), c)
            .with_context(|| format!("cross-fitted member {}", out.join(name).display()))?;
    }
    // an ensemble labels frames: written once every member has a segmenter
    let mut unfinished = Vec::new();
    for m in &members {
        if m2v_model::checkpoint::read_model(&out.join(m))?
            .segmenter
            .is_none()
        {
            unfinished.push(m.as_str());
        }
    }
    if !unfinished.is_empty() {
        println!(
            "ensemble: {} without a segmenter yet, so no {} in {} (--resume or --stage segmenter writes it)",
            unfinished.join(", "),
            ensemble::ENSEMBLE_TOML,
            out.display()
        );
        return Ok(());
    }
    if !ensemble::is_ensemble(out) {
        ensemble::write_ensemble(
            out,
            &EnsembleToml {
                format: ensemble::FORMAT,
                kind: "crossfit".into(),
                members,
            },
        )?;
    }
    println!(
        "ensemble: {folds} cross-fitted members in {} (m2v predict --model {} averages them)",
        out.display(),
        out.display()
    );
    Ok(())
}

/// The stages of one model directory `out`.
fn pipeline(
    args: &Args,
    root: &std::path::Path,
    out: &std::path::Path,
    cfg: EmbedConfig,
) -> anyhow::Result<()> {
    let (root, out) = (root.to_path_buf(), out.to_path_buf());
    let stage = args.stage.as_deref();
    let commit: String = env!("M2V_GIT_COMMIT").into();
    if matches!(stage, None | Some("embed")) {
        let mut req = TrainRequest::new(root.clone(), out.clone(), cfg.clone(), commit.clone());
        req.resume = args.resume;
        req.progress = true;
        req.stop_after = args.stop_after_epochs.map(|n| n as usize);
        eprintln!(
            "training the embedding ({} loss, {} backbone at {}, {} epochs) into {}",
            req.config.loss.kind.name(),
            req.config.model.backbone.name(),
            req.config.model.size,
            req.config.train.epochs,
            out.display()
        );
        let r =
            train_embedding(&req).with_context(|| format!("training into {}", out.display()))?;
        println!(
            "embedding: model {} in {}: 1-NN frame accuracy {:.3} ({} {} frames against {} labelled training frames), {} epochs in {:.0} s ({:.0} images/s)",
            r.model_id,
            out.display(),
            r.knn1_accuracy,
            r.test_frames,
            req.config.data.holdout.name(),
            r.reference_frames,
            r.epochs,
            r.seconds,
            r.images_per_s
        );
        if stage.is_some() || args.stop_after_epochs.is_some() {
            return Ok(());
        }
    }
    // what the model's stages score: its embedding's holdout (model.toml), not the flags'
    let held = m2v_model::checkpoint::read_model(&out)?
        .training
        .config
        .data
        .holdout
        .name();
    let sreq = StageRequest {
        dir: out.clone(),
        root,
        config: cfg,
        commit,
        progress: true,
    };
    if matches!(stage, None | Some("segmenter")) {
        let r = stage_segmenter(&sreq)
            .with_context(|| format!("segmenter stage in {}", out.display()))?;
        println!(
            "segmenter: {held} frame accuracy {:.3} (offline policy), {:.3} (online, causal), {} labelled trial{}, {:.0} s",
            r.test_accuracy,
            r.test_accuracy_online_causal,
            r.labelled_trials,
            plural(r.labelled_trials),
            r.seconds
        );
    }
    let unlabelled = {
        let m = m2v_model::checkpoint::read_model(&out)?;
        m.training.labelled_trials.len() < m.training.train_trials.len()
    };
    if stage == Some("semi") || (stage.is_none() && unlabelled) {
        let r = stage_semi(&sreq)
            .with_context(|| format!("semi-supervised stage in {}", out.display()))?;
        println!(
            "semi-supervised: {held} frame accuracy {:.3} -> {:.3} in {} round{}, online causal {:.3} -> {:.3} ({:.0} s)",
            r.supervised_test_accuracy,
            r.final_test_accuracy,
            r.rounds.len(),
            plural(r.rounds.len()),
            r.supervised_test_accuracy_online_causal,
            r.final_test_accuracy_online_causal,
            r.seconds
        );
    }
    if matches!(stage, None | Some("pose")) {
        let r = stage_pose(&sreq).with_context(|| format!("pose stage in {}", out.display()))?;
        println!(
            "pose ({}): position RMSE PSM1 {:.2} cm, PSM2 {:.2} cm; median angle error {:.1} / {:.1} deg ({} {held} frames, {:.0} s)",
            r.kind,
            r.test.rmse_cm[0],
            r.test.rmse_cm[1],
            r.test.median_angle_deg[0],
            r.test.median_angle_deg[1],
            r.test.frames,
            r.seconds
        );
    }
    Ok(())
}

/// "s" unless there is one: `1 labelled trial`, `8 labelled trials`.
fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}
