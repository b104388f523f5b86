//! The embedding training loop (`m2v train --stage embed`; paper Sec. III-A, IV):
//! seeded batches from [`crate::sampling`], augmentation, the configured metric loss,
//! AdamW on a cosine schedule, a checkpoint after every epoch (the last good one is
//! kept when a loss turns NaN), `metrics.jsonl` with loss, time, images/s and the
//! 1-NN frame accuracy of a held-out slice, and exact resumption from the last epoch.

use crate::error::{Result, TrainError};
use crate::losses::{self, npairs, svtcn, tcc, triplet};
use crate::optim::{AdamW, cosine_lr};
use crate::{augment, knn};
use m2v_data::classes::ClassMap;
use m2v_data::layout::Dataset;
use m2v_model::ModelError;
use m2v_model::checkpoint::{self, TrainingInfo};
use m2v_model::config::{EmbedConfig, Holdout, Labelled, LossKind};
use m2v_model::data::{
    FrameRef, FrameSet, FrameSpec, RunTrials, default_cache_dir, parse_split, run_trials,
};
use m2v_model::embed::embed_frames;
use m2v_model::error::io_err;
use m2v_model::nets::{EmbeddingNet, NetSpec};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tch::{Device, Tensor};

/// What to train.
#[derive(Debug, Clone)]
pub struct TrainRequest {
    /// The JIGSAWS-layout root.
    pub root: PathBuf,
    /// The model directory to write.
    pub out: PathBuf,
    /// The configuration.
    pub config: EmbedConfig,
    /// Continue a run in `out` from its last checkpoint.
    pub resume: bool,
    /// The commit the code was built from.
    pub commit: String,
    /// Show progress bars (stderr).
    pub progress: bool,
    /// Stop after this many epochs of this run, as if interrupted (`--resume` continues).
    pub stop_after: Option<usize>,
    /// Start from this model directory's embedding instead of a fresh initialisation.
    pub init_from: Option<PathBuf>,
    /// The labelled trials, instead of a seeded draw of `data.labelled` of them.
    pub labelled: Option<BTreeSet<String>>,
    /// Pseudo-labels of unlabelled training trials, per frame (semi-supervised rounds).
    pub pseudo: std::collections::BTreeMap<String, Vec<Option<usize>>>,
}

impl TrainRequest {
    /// A request with no initial weights, drawn labels and no pseudo-labels.
    pub fn new(root: PathBuf, out: PathBuf, config: EmbedConfig, commit: String) -> Self {
        Self {
            root,
            out,
            config,
            resume: false,
            commit,
            progress: false,
            stop_after: None,
            init_from: None,
            labelled: None,
            pseudo: Default::default(),
        }
    }
}

/// What training achieved.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct EmbedReport {
    /// The model id.
    pub model_id: String,
    /// Epochs trained in total.
    pub epochs: usize,
    /// 1-NN frame accuracy of every test frame against the labelled training frames.
    pub knn1_accuracy: f64,
    /// Test frames scored (both cameras).
    pub test_frames: usize,
    /// Reference frames.
    pub reference_frames: usize,
    /// Wall time of this run, seconds.
    pub seconds: f64,
    /// Training images per second in this run.
    pub images_per_s: f64,
}

/// `train_state.json`: where a run stands, to resume it.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrainState {
    epochs_done: usize,
    optimizer_step: i64,
    config_toml: String,
}

const STATE: &str = "train_state.json";
const OPTIMIZER: &str = "optimizer.safetensors";
const METRICS: &str = "metrics.jsonl";
pub use m2v_model::checkpoint::EVAL_JSON;

/// The labelled trials: a seeded draw of `labelled.count(n)` of the training trials.
pub fn choose_labelled(train: &[String], labelled: Labelled, seed: u64) -> BTreeSet<String> {
    let mut v = train.to_vec();
    v.sort();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x4c41_4245_4c4c_4544);
    v.shuffle(&mut rng);
    v.into_iter().take(labelled.count(train.len())).collect()
}

fn epoch_rng(seed: u64, epoch: usize) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (epoch as u64 + 1))
}

/// A progress bar on stderr (hidden unless `show`).
pub(crate) fn progress_bar(show: bool, len: u64, what: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(len);
    pb.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{what} [{{elapsed_precise}}] {{bar:30}} {{pos}}/{{len}} {{msg}} (eta {{eta}})"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    pb
}

/// 1-NN accuracy of `query` frames against `reference` frames (their ground truth).
pub fn knn1(
    net: &EmbeddingNet,
    train: &FrameSet,
    reference: &[FrameRef],
    test: &FrameSet,
    query: &[FrameRef],
) -> Result<f64> {
    let r = embed_frames(net, train, reference, 64)?;
    let q = embed_frames(net, test, query, 64)?;
    let pred = knn::knn_predict(&r, &labels_of(train, reference), &q, 1)?;
    Ok(knn::accuracy(&pred, &labels_of(test, query)))
}

/// 1-NN accuracy of `query` frames of `test` against the `reference` frames of `train`
/// that come from other trials than the query's own (leave-trial-out): the per-epoch
/// monitor, whose trials may also be training trials (holdout `test`), where a frame's
/// neighbour in its own video would make it trivial. Where no trial is shared it is
/// [`knn1`].
pub fn knn1_other_trials(
    net: &EmbeddingNet,
    train: &FrameSet,
    reference: &[FrameRef],
    test: &FrameSet,
    query: &[FrameRef],
) -> Result<f64> {
    let r = embed_frames(net, train, reference, 64)?;
    let q = embed_frames(net, test, query, 64)?;
    let (r_labels, q_labels) = (labels_of(train, reference), labels_of(test, query));
    fn trial_of<'a>(set: &'a FrameSet, &(v, _): &FrameRef) -> &'a str {
        set.videos[v].trial.as_str()
    }
    let mut by_trial: BTreeMap<&str, Vec<i64>> = BTreeMap::new();
    for (i, f) in query.iter().enumerate() {
        by_trial
            .entry(trial_of(test, f))
            .or_default()
            .push(i as i64);
    }
    let (mut right, mut scored) = (0usize, 0usize);
    for (trial, rows) in by_trial {
        let keep: Vec<i64> = (0..reference.len())
            .filter(|&j| trial_of(train, &reference[j]) != trial)
            .map(|j| j as i64)
            .collect();
        if keep.is_empty() {
            continue;
        }
        let refs = r.f_index_select(0, &Tensor::from_slice(&keep))?;
        let labels: Vec<usize> = keep.iter().map(|&j| r_labels[j as usize]).collect();
        let qs = q.f_index_select(0, &Tensor::from_slice(&rows))?;
        let pred = knn::knn_predict(&refs, &labels, &qs, 1)?;
        right += pred
            .iter()
            .zip(&rows)
            .filter(|(p, i)| **p == q_labels[**i as usize])
            .count();
        scored += rows.len();
    }
    Ok(right as f64 / scored.max(1) as f64)
}

/// The true label of each frame `refs` of `set`.
fn labels_of(set: &FrameSet, refs: &[FrameRef]) -> Vec<usize> {
    refs.iter().map(|&(v, i)| set.videos[v].truth[i]).collect()
}

/// The share of the commonest label in `truth` when a classifier's `accuracy` on it is no
/// better than always naming that label (an embedding that did not learn), else `None`.
pub fn not_learned(accuracy: f64, truth: &[usize]) -> Option<f64> {
    let mut counts = std::collections::BTreeMap::<usize, usize>::new();
    for &t in truth {
        *counts.entry(t).or_default() += 1;
    }
    let top = counts.values().copied().max()?;
    let share = top as f64 / truth.len() as f64;
    (accuracy <= share).then_some(share)
}

/// The loss of one batch, or `None` when the batch holds no usable tuple.
fn batch_loss(
    cfg: &EmbedConfig,
    emb: &Tensor,
    refs: &[FrameRef],
    set: &FrameSet,
    rng: &mut ChaCha8Rng,
) -> Result<Option<Tensor>> {
    let l = &cfg.loss;
    let n = refs.len();
    let host: Vec<f32> =
        Vec::<f32>::try_from(emb.f_detach()?.f_to_device(Device::Cpu)?.f_flatten(0, -1)?)?;
    let d = emb.size2()?.1 as usize;
    let sub_dist = |lo: usize, hi: usize| losses::squared_distances(&host[lo * d..hi * d], hi - lo);
    let classes = |r: &[FrameRef]| -> Vec<Option<usize>> {
        r.iter().map(|&(v, i)| set.videos[v].class(i)).collect()
    };
    let times = |r: &[FrameRef]| -> Vec<svtcn::TimeRef> {
        r.iter()
            .map(|&(v, i)| svtcn::TimeRef {
                trial: set.videos[v].trial_index,
                camera: set.videos[v].camera,
                time_s: set.time_s((v, i)),
            })
            .collect()
    };
    // the triplet loss of mined triplets over batch rows lo..hi (none when nothing was mined)
    let loss_of = |t: &losses::Triplets, lo: usize, hi: usize| -> Result<Option<Tensor>> {
        if t.is_empty() {
            return Ok(None);
        }
        let rows = emb.f_narrow(0, lo as i64, (hi - lo) as i64)?;
        Ok(Some(triplet::triplet_loss(&rows, t, l.margin)?))
    };
    let triplet_on = |lo: usize, hi: usize, rng: &mut ChaCha8Rng| -> Result<Option<Tensor>> {
        let t = triplet::mine_by_label(&classes(&refs[lo..hi]), l.mining, &sub_dist(lo, hi), rng);
        loss_of(&t, lo, hi)
    };
    let svtcn_on = |lo: usize, hi: usize, rng: &mut ChaCha8Rng| -> Result<Option<Tensor>> {
        let t = svtcn::mine_by_time(
            &times(&refs[lo..hi]),
            l.tcn_positive_s,
            l.tcn_negative_s,
            l.multi_view,
            l.mining,
            &sub_dist(lo, hi),
            rng,
        );
        loss_of(&t, lo, hi)
    };
    Ok(match l.kind {
        LossKind::Triplet => triplet_on(0, n, rng)?,
        LossKind::Svtcn => svtcn_on(0, n, rng)?,
        LossKind::M2vT => {
            let half = n / 2;
            match (triplet_on(0, half, rng)?, svtcn_on(half, n, rng)?) {
                (Some(a), Some(b)) => Some(a.f_add(&b.f_mul_scalar(l.m2vt_weight)?)?),
                (a, b) => a.or(b),
            }
        }
        LossKind::Npairs => {
            let (a, p, lab) = npairs::pairs(&classes(refs));
            if a.len() < 2 {
                None
            } else {
                let ia = Tensor::f_from_slice(&a)?.f_to_device(emb.device())?;
                let ip = Tensor::f_from_slice(&p)?.f_to_device(emb.device())?;
                Some(npairs::npairs_loss(
                    &emb.f_index_select(0, &ia)?,
                    &emb.f_index_select(0, &ip)?,
                    &lab,
                )?)
            }
        }
        LossKind::Tcc => tcc_batch_loss(l, emb, refs, set)?,
    })
}

/// TCC over consecutive pairs of `tcc_frames`-frame clips of the batch, averaged.
fn tcc_batch_loss(
    l: &m2v_model::config::LossConfig,
    emb: &Tensor,
    refs: &[FrameRef],
    set: &FrameSet,
) -> Result<Option<Tensor>> {
    let n = refs.len();
    let f = l.tcc_frames;
    let mut total: Option<Tensor> = None;
    let pairs = n / (2 * f);
    for k in 0..pairs {
        let (u0, v0) = (2 * k * f, (2 * k + 1) * f);
        let steps = |lo: usize| -> Result<Tensor> {
            let s: Vec<f32> = refs[lo..lo + f]
                .iter()
                .map(|&(v, i)| i as f32 / set.videos[v].len().max(1) as f32)
                .collect();
            Ok(Tensor::f_from_slice(&s)?.f_to_device(emb.device())?)
        };
        let loss = tcc::tcc_loss(
            &emb.f_narrow(0, u0 as i64, f as i64)?,
            &emb.f_narrow(0, v0 as i64, f as i64)?,
            &steps(u0)?,
            &steps(v0)?,
            l.tcc_temperature,
            l.tcc_variance_lambda,
        )?;
        total = Some(match total {
            None => loss,
            Some(t) => t.f_add(&loss)?,
        });
    }
    Ok(match total {
        Some(t) => Some(t.f_div_scalar(pairs as f64)?),
        None => None,
    })
}

/// The frames of one training batch for the configured loss.
fn sample_batch(
    cfg: &EmbedConfig,
    sampler: &crate::sampling::Sampler,
    set: &FrameSet,
    rng: &mut ChaCha8Rng,
) -> Vec<FrameRef> {
    let b = cfg.train.batch;
    let pos_frames = (cfg.loss.tcn_positive_s * cfg.data.fps).round().max(1.0) as usize;
    match cfg.loss.kind {
        LossKind::Triplet | LossKind::Npairs => {
            sampler.class_balanced(b, cfg.loss.classes_per_batch, rng)
        }
        LossKind::Svtcn => sampler.temporal(set, b, pos_frames, cfg.loss.multi_view, rng),
        LossKind::Tcc => sampler.sequences(
            set,
            (b / (2 * cfg.loss.tcc_frames)).max(1),
            cfg.loss.tcc_frames,
            rng,
        ),
        LossKind::M2vT => {
            let mut v = sampler.class_balanced(b / 2, cfg.loss.classes_per_batch, rng);
            v.extend(sampler.temporal(set, b - b / 2, pos_frames, cfg.loss.multi_view, rng));
            v
        }
    }
}

fn seeded_subset(all: Vec<FrameRef>, n: usize, seed: u64) -> Vec<FrameRef> {
    let mut v = all;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x4556_414c);
    v.shuffle(&mut rng);
    v.truncate(n);
    v.sort();
    v
}

fn append_jsonl(path: &Path, value: &serde_json::Value) -> Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(io_err(path))?;
    writeln!(f, "{value}").map_err(io_err(path))?;
    Ok(())
}

/// Trains the embedding of `req.config` on `req.root` into `req.out`.
pub fn train_embedding(req: &TrainRequest) -> Result<EmbedReport> {
    let started = Instant::now();
    let cfg = &req.config;
    cfg.validate("configuration")?;
    let config_toml = cfg.to_toml();
    let start = resume_point(req, &config_toml)?;
    if cfg.train.threads > 0 {
        tch::set_num_threads(cfg.train.threads as i32);
    }
    let sets = open_sets(req)?;
    let (net, opt) = init_net(req, &config_toml, start.optimizer_step)?;
    let mut run = Run::new(req, sets, net, opt, config_toml)?;
    let end_epoch = req.stop_after.map_or(cfg.train.epochs, |n| {
        (start.epochs_done + n).min(cfg.train.epochs)
    });
    let pb = progress_bar(req.progress, run.total_steps() as u64, "train   ");
    pb.set_position((start.epochs_done * run.steps) as u64);
    let train_started = Instant::now();
    for epoch in start.epochs_done..end_epoch {
        let stats = run.epoch(epoch, &pb)?;
        let msg = run.save_epoch(epoch, &stats)?;
        if pb.is_hidden() {
            // no terminal (a log file): the epoch lines still show
            eprintln!("{msg}");
        } else {
            pb.println(msg);
        }
    }
    pb.finish_and_clear();
    run.final_report(end_epoch, started, train_started.elapsed().as_secs_f64())
}

/// Where a run starts: epoch 0 and optimiser step 0, or the state `--resume` finds.
struct Start {
    epochs_done: usize,
    optimizer_step: i64,
}

/// Reads `train_state.json` for `--resume` (refusing a state that does not belong to
/// this configuration), or checks that a fresh run's directory is empty.
fn resume_point(req: &TrainRequest, config_toml: &str) -> Result<Start> {
    let out = &req.out;
    let state_path = out.join(STATE);
    if !req.resume {
        if checkpoint::is_nonempty_dir(out)? {
            return Err(ModelError::Exists {
                path: format!(
                    "{} (not empty; --resume continues a run there)",
                    out.display()
                ),
            }
            .into());
        }
        return Ok(Start {
            epochs_done: 0,
            optimizer_step: 0,
        });
    }
    let bad = |detail: String| ModelError::Checkpoint {
        path: state_path.display().to_string(),
        detail,
    };
    let text = std::fs::read_to_string(&state_path).map_err(|_| ModelError::Checkpoint {
        path: out.display().to_string(),
        detail: format!("--resume: no {STATE} here, nothing to resume"),
    })?;
    let st: TrainState = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    if st.config_toml != config_toml {
        return Err(TrainError::from(bad("--resume: the configuration differs from the one this run started with (see config.toml there)".into())));
    }
    let epochs = req.config.train.epochs;
    if st.epochs_done > epochs {
        return Err(TrainError::from(bad(format!(
            "epochs_done = {} but the configuration trains {epochs} epochs: the state does not belong to this run",
            st.epochs_done
        ))));
    }
    if st.optimizer_step < 0 {
        return Err(TrainError::from(bad(format!(
            "optimizer_step = {} is negative",
            st.optimizer_step
        ))));
    }
    Ok(Start {
        epochs_done: st.epochs_done,
        optimizer_step: st.optimizer_step,
    })
}

/// The frame sets a run trains and evaluates on.
struct Sets {
    /// What the run fits on, monitors and scores.
    trials: RunTrials,
    labelled: BTreeSet<String>,
    classes: ClassMap,
    train: FrameSet,
    /// The per-epoch monitor's frames: the validation part, or the training trials
    /// themselves where the split has none (scored leave-trial-out either way); `None`
    /// when they are `test`'s (a validation run watches what it scores).
    monitor: Option<FrameSet>,
    /// What the run scores once, at its end (the holdout: test or validation trials).
    test: FrameSet,
}

impl Sets {
    /// The per-epoch monitor's frames.
    fn monitor(&self) -> &FrameSet {
        self.monitor.as_ref().unwrap_or(&self.test)
    }
}

/// Opens (building the caches where needed) the training and test frames of a request.
fn open_sets(req: &TrainRequest) -> Result<Sets> {
    let cfg = &req.config;
    let (ds, trials, labelled) = trials_of(req)?;
    let (train_trials, test_trials) = (&trials.fit, trials.scored());
    let classes = ClassMap::suturing();
    let cache_root = cfg
        .data
        .cache_dir
        .clone()
        .unwrap_or_else(|| default_cache_dir(&req.root));
    // both cameras of the fit, scored and (under holdout test) watched trials
    let watched = match trials.holdout {
        Holdout::Validation => 0,
        Holdout::Test if trials.validation.is_empty() => train_trials.len(),
        Holdout::Test => trials.validation.len(),
    };
    let pb = progress_bar(
        req.progress,
        2 * (train_trials.len() + test_trials.len() + watched) as u64,
        "frames  ",
    );
    // label-reading losses train on the labelled trials only
    let used: Vec<String> = if labelled_only(cfg) {
        train_trials
            .iter()
            .filter(|t| labelled.contains(*t))
            .cloned()
            .collect()
    } else {
        train_trials.clone()
    };
    let used = crossfit_trials(&ds, used, cfg.data.crossfit.as_deref())?;
    let spec = FrameSpec {
        fps: cfg.data.fps,
        size: (cfg.model.size.width, cfg.model.size.height),
        cache_root: &cache_root,
        classes: &classes,
    };
    let mut train = FrameSet::open(&ds, &used, &labelled, &spec, &pb)?;
    train.set_pseudo(&req.pseudo);
    let all: BTreeSet<String> = test_trials.iter().cloned().collect();
    let test = FrameSet::open(&ds, test_trials, &all, &spec, &pb)?;
    let monitor = match trials.holdout {
        Holdout::Validation => None,
        Holdout::Test if trials.validation.is_empty() => {
            log::info!(
                "the {} split of {} has no validation part: the per-epoch 1-NN watches the training trials, each against the others",
                cfg.data.split,
                req.root.display()
            );
            Some(FrameSet::open(&ds, &used, &all, &spec, &pb)?)
        }
        Holdout::Test => Some(FrameSet::open(&ds, &trials.validation, &all, &spec, &pb)?),
    };
    pb.finish_and_clear();
    Ok(Sets {
        trials,
        labelled,
        classes,
        train,
        monitor,
        test,
    })
}

/// The trials a cross-fitted member's embedding trains on (`data.crossfit = "k/K"`):
/// `trials` outside fold k, the folds by trial number
/// ([`m2v_model::config::crossfit_fold`]); all of `trials` without a fold.
fn crossfit_trials(
    ds: &Dataset,
    trials: Vec<String>,
    crossfit: Option<&str>,
) -> Result<Vec<String>> {
    let Some(c) = crossfit else {
        return Ok(trials);
    };
    let (k, folds) = m2v_model::config::parse_crossfit(c).map_err(|e| ModelError::Config {
        file: "the training configuration".into(),
        detail: format!("data.crossfit = {e}"),
    })?;
    let mut out = Vec::with_capacity(trials.len());
    for t in trials {
        if m2v_model::config::crossfit_fold(ds.trial(&t)?.number, folds) != k {
            out.push(t);
        }
    }
    if out.is_empty() {
        return Err(ModelError::TrainingSet(format!(
            "data.crossfit = {c:?}: every training trial of {} is in fold {k} of {folds} (the folds go by trial number), so this member's embedding has none to train on",
            ds.root.display()
        )).into());
    }
    Ok(out)
}

/// Whether the loss reads labels and so trains on the labelled trials only.
fn labelled_only(cfg: &EmbedConfig) -> bool {
    cfg.loss.kind.needs_labels() && cfg.loss.kind != LossKind::M2vT
}

/// The network and optimiser: from the checkpoint (`--resume`), from `--init-from`,
/// from backbone weights, or freshly initialised; a fresh run writes `config.toml`.
fn init_net(
    req: &TrainRequest,
    config_toml: &str,
    resume_step: i64,
) -> Result<(EmbeddingNet, AdamW)> {
    let (cfg, out) = (&req.config, &req.out);
    tch::manual_seed(cfg.train.seed as i64);
    let mut net = EmbeddingNet::new(&NetSpec::from_config(&cfg.model), m2v_model::device())?;
    if req.resume {
        net.load(&out.join(checkpoint::EMBED_FILE))?;
        let mut opt = AdamW::new(&net.vs, cfg.train.weight_decay)?;
        opt.load(&out.join(OPTIMIZER), resume_step)?;
        return Ok((net, opt));
    }
    if let Some(dir) = &req.init_from {
        let (_, init) = checkpoint::load_embedding(dir, m2v_model::device())?;
        if init.spec != net.spec {
            return Err(ModelError::Checkpoint {
                path: dir.display().to_string(),
                detail: "its embedding network differs from the configuration's".into(),
            }
            .into());
        }
        tch::no_grad(|| net.vs.copy(&init.vs))?;
    } else if let Some(w) = &cfg.model.weights {
        let n = net.load_backbone(w)?;
        log::info!("loaded {n} backbone tensors from {}", w.display());
    }
    let opt = AdamW::new(&net.vs, cfg.train.weight_decay)?;
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    std::fs::write(out.join("config.toml"), config_toml).map_err(io_err(out))?;
    Ok((net, opt))
}

/// What one epoch did.
struct EpochStats {
    loss_sum: f64,
    used_batches: usize,
    skipped: usize,
    seconds: f64,
}

impl EpochStats {
    fn mean_loss(&self) -> f64 {
        if self.used_batches > 0 {
            self.loss_sum / self.used_batches as f64
        } else {
            f64::NAN
        }
    }
}

/// A training run in progress: the network, its optimiser and the frames.
struct Run<'a> {
    req: &'a TrainRequest,
    sets: Sets,
    net: EmbeddingNet,
    opt: AdamW,
    sampler: crate::sampling::Sampler,
    config_toml: String,
    steps: usize,
    labelled_refs: Vec<FrameRef>,
    eval_ref: Vec<FrameRef>,
    eval_query: Vec<FrameRef>,
    trained_images: usize,
}

impl<'a> Run<'a> {
    fn new(
        req: &'a TrainRequest,
        sets: Sets,
        net: EmbeddingNet,
        opt: AdamW,
        config_toml: String,
    ) -> Result<Self> {
        let cfg = &req.config;
        let sampler = crate::sampling::Sampler::new(
            &sets.train,
            sets.classes.len(),
            cfg.loss.kind.needs_labels(),
        )?;
        let frames_per_epoch = if labelled_only(cfg) {
            sampler.labelled_frames()
        } else {
            sets.train.frame_count()
        };
        let steps = if cfg.train.steps_per_epoch > 0 {
            cfg.train.steps_per_epoch
        } else {
            (frames_per_epoch / cfg.train.batch).max(1)
        };
        let labelled_refs: Vec<FrameRef> = sets
            .train
            .all_frames()
            .into_iter()
            .filter(|&(v, _)| sets.train.videos[v].labelled)
            .collect();
        if labelled_refs.is_empty() {
            return Err(ModelError::TrainingSet("no labelled training frames".into()).into());
        }
        let eval_ref = seeded_subset(
            labelled_refs.clone(),
            cfg.data.eval_reference_frames,
            cfg.train.seed,
        );
        let eval_query = seeded_subset(
            sets.monitor().all_frames(),
            cfg.data.eval_frames,
            cfg.train.seed ^ 1,
        );
        Ok(Self {
            req,
            sets,
            net,
            opt,
            sampler,
            config_toml,
            steps,
            labelled_refs,
            eval_ref,
            eval_query,
            trained_images: 0,
        })
    }

    fn total_steps(&self) -> usize {
        self.steps * self.req.config.train.epochs
    }

    /// One epoch of optimiser steps; a non-finite loss stops the run (the last
    /// epoch's checkpoint stays).
    fn epoch(&mut self, epoch: usize, pb: &indicatif::ProgressBar) -> Result<EpochStats> {
        let cfg = &self.req.config;
        let t0 = Instant::now();
        let mut rng = epoch_rng(cfg.train.seed, epoch);
        let mut stats = EpochStats {
            loss_sum: 0.0,
            used_batches: 0,
            skipped: 0,
            seconds: 0.0,
        };
        let train = &self.sets.train;
        for s in 0..self.steps {
            let refs = sample_batch(cfg, &self.sampler, train, &mut rng);
            let imgs = train.gather(&refs)?;
            let x = self.net.to_unit(&imgs)?;
            let x = augment::augment(&x, &cfg.augment, &mut rng)?;
            let x = self.net.normalise(&x)?;
            let emb = self.net.forward_t(&x, true)?;
            let Some(loss) = batch_loss(cfg, &emb, &refs, train, &mut rng)? else {
                stats.skipped += 1;
                continue;
            };
            let value = loss.f_double_value(&[])?;
            if !value.is_finite() {
                pb.abandon();
                let kept = if epoch == 0 {
                    "none (the first epoch did not finish)".to_owned()
                } else {
                    format!("{} (epoch {epoch})", self.req.out.display())
                };
                return Err(TrainError::NonFinite {
                    epoch: epoch + 1,
                    batch: s + 1,
                    value,
                    kept,
                });
            }
            self.opt.zero_grad();
            loss.f_backward()?;
            let lr = cosine_lr(cfg.train.lr, epoch * self.steps + s, self.total_steps());
            self.opt.step(lr)?;
            stats.loss_sum += value;
            stats.used_batches += 1;
            self.trained_images += refs.len();
            pb.inc(1);
            pb.set_message(format!("epoch {} loss {:.4}", epoch + 1, stats.mean_loss()));
        }
        stats.seconds = t0.elapsed().as_secs_f64();
        Ok(stats)
    }

    fn info(&self, epochs: usize) -> TrainingInfo {
        let cfg = &self.req.config;
        TrainingInfo {
            root: self.req.root.display().to_string(),
            split: cfg.data.split.clone(),
            loss: cfg.loss.kind.name().into(),
            seed: cfg.train.seed,
            commit: self.req.commit.clone(),
            epochs,
            train_trials: self.sets.trials.fit.clone(),
            labelled_trials: self.sets.labelled.iter().cloned().collect(),
            test_trials: self.sets.trials.test.clone(),
            validation_trials: self.sets.trials.validation.clone(),
            config: cfg.clone(),
        }
    }

    /// Scores the held-out slice, writes the checkpoint, the optimiser, the state and a
    /// `metrics.jsonl` line (each file replaced atomically); returns the epoch's log line.
    fn save_epoch(&self, epoch: usize, stats: &EpochStats) -> Result<String> {
        let (cfg, out) = (&self.req.config, &self.req.out);
        let s = &self.sets;
        let acc = knn1_other_trials(
            &self.net,
            &s.train,
            &self.eval_ref,
            s.monitor(),
            &self.eval_query,
        )?;
        checkpoint::write_model(
            out,
            &self.net,
            &s.classes,
            cfg.data.fps,
            self.info(epoch + 1),
        )?;
        let opt_tmp = out.join(format!("{OPTIMIZER}.tmp"));
        self.opt.save(&opt_tmp)?;
        std::fs::rename(&opt_tmp, out.join(OPTIMIZER)).map_err(io_err(out))?;
        let st = TrainState {
            epochs_done: epoch + 1,
            optimizer_step: self.opt.step,
            config_toml: self.config_toml.clone(),
        };
        let state_path = out.join(STATE);
        let st_tmp = out.join(format!("{STATE}.tmp"));
        std::fs::write(
            &st_tmp,
            serde_json::to_string_pretty(&st).unwrap_or_default(),
        )
        .map_err(io_err(&st_tmp))?;
        std::fs::rename(&st_tmp, &state_path).map_err(io_err(&state_path))?;
        let line = serde_json::json!({
            "epoch": epoch + 1,
            "steps": stats.used_batches,
            "skipped_batches": stats.skipped,
            "loss": stats.mean_loss(),
            "lr_end": cosine_lr(cfg.train.lr, (epoch + 1) * self.steps, self.total_steps()),
            "seconds": stats.seconds,
            "images_per_s": (stats.used_batches * cfg.train.batch) as f64 / stats.seconds.max(1e-9),
            "knn1_accuracy": acc,
            "eval_frames": self.eval_query.len(),
            "eval_reference_frames": self.eval_ref.len(),
        });
        append_jsonl(&out.join(METRICS), &line)?;
        Ok(format!(
            "epoch {:>3}/{}: loss {:.4}  1-NN {:.3}  {:.0} s",
            epoch + 1,
            cfg.train.epochs,
            stats.mean_loss(),
            acc,
            stats.seconds
        ))
    }

    /// The final score, every test frame against every labelled training frame, written
    /// to `embed_eval.json`.
    fn final_report(&self, epochs: usize, started: Instant, train_s: f64) -> Result<EmbedReport> {
        let out = &self.req.out;
        let m = checkpoint::read_model(out)?;
        let query = self.sets.test.all_frames();
        let s = &self.sets;
        let acc = knn1(&self.net, &s.train, &self.labelled_refs, &s.test, &query)?;
        if let Some(share) = not_learned(acc, &labels_of(&s.test, &query)) {
            log::warn!(
                "{}: the embedding did not learn: its 1-NN {held} accuracy {acc:.3} is no better than always naming the commonest surgeme ({share:.3} of the {held} frames); train it again with another train.seed or more epochs (metrics.jsonl has the loss per epoch)",
                out.display(),
                held = s.trials.holdout.name()
            );
        }
        let report = EmbedReport {
            model_id: m.id,
            epochs,
            knn1_accuracy: acc,
            test_frames: query.len(),
            reference_frames: self.labelled_refs.len(),
            seconds: started.elapsed().as_secs_f64(),
            images_per_s: self.trained_images as f64 / train_s.max(1e-9),
        };
        let p = out.join(EVAL_JSON);
        std::fs::write(
            &p,
            serde_json::to_string_pretty(&report).unwrap_or_default(),
        )
        .map_err(io_err(&p))?;
        Ok(report)
    }
}

/// The dataset of a request, the trials its run fits on, monitors and scores
/// (`data.split` under `data.holdout`), and the labelled training trials (the request's,
/// or a seeded draw of `data.labelled` of the fit trials).
type Trials = (Dataset, RunTrials, BTreeSet<String>);

fn trials_of(req: &TrainRequest) -> Result<Trials> {
    let cfg = &req.config;
    let ds = Dataset::open(&req.root, "Suturing")?;
    let split = parse_split(&cfg.data.split).map_err(|e| ModelError::Config {
        file: "the training configuration".into(),
        detail: format!("data.split = {e}"),
    })?;
    let trials = run_trials(&ds, split, cfg.data.holdout)?;
    if let Labelled::Count(k) = cfg.data.labelled
        && k > trials.fit.len()
        && req.labelled.is_none()
    {
        return Err(ModelError::Config {
            file: "the training configuration".into(),
            detail: format!(
                "data.labelled = {k} labelled trials, but the split {:?} (holdout {}) has only {} training trials to fit on",
                cfg.data.split,
                cfg.data.holdout.name(),
                trials.fit.len()
            ),
        }
        .into());
    }
    let labelled = req
        .labelled
        .clone()
        .unwrap_or_else(|| choose_labelled(&trials.fit, cfg.data.labelled, cfg.train.seed));
    Ok((ds, trials, labelled))
}

/// Writes a model directory with the configuration's network as initialised, before
/// any metric learning: the "Images" baseline of Table I and Table II (the backbone's
/// features through an untrained head; the backbone pretrained when
/// `model.weights` names ImageNet weights, else seeded random). `model.toml` records
/// 0 epochs. `out` must be new or empty.
pub fn write_untrained(req: &TrainRequest) -> Result<()> {
    let cfg = &req.config;
    cfg.validate("configuration")?;
    let out = &req.out;
    if checkpoint::is_nonempty_dir(out)? {
        return Err(ModelError::Exists {
            path: format!("{} (not empty)", out.display()),
        }
        .into());
    }
    let (_, trials, labelled) = trials_of(req)?;
    tch::manual_seed(cfg.train.seed as i64);
    let mut net = EmbeddingNet::new(&NetSpec::from_config(&cfg.model), m2v_model::device())?;
    if let Some(w) = &cfg.model.weights {
        let n = net.load_backbone(w)?;
        log::info!("loaded {n} backbone tensors from {}", w.display());
    }
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    std::fs::write(out.join("config.toml"), cfg.to_toml()).map_err(io_err(out))?;
    let info = TrainingInfo {
        root: req.root.display().to_string(),
        split: cfg.data.split.clone(),
        loss: "none".into(),
        seed: cfg.train.seed,
        commit: req.commit.clone(),
        epochs: 0,
        train_trials: trials.fit,
        labelled_trials: labelled.into_iter().collect(),
        test_trials: trials.test,
        validation_trials: trials.validation,
        config: cfg.clone(),
    };
    checkpoint::write_model(out, &net, &ClassMap::suturing(), cfg.data.fps, info)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::not_learned;

    #[test]
    fn an_embedding_no_better_than_the_commonest_surgeme_did_not_learn() {
        // 3 of 5 frames are surgeme 2: always naming it scores 0.6
        let truth = [2, 2, 1, 2, 0];
        assert_eq!(not_learned(0.5, &truth), Some(0.6));
        assert_eq!(not_learned(0.6, &truth), Some(0.6));
        assert_eq!(not_learned(0.8, &truth), None);
        assert_eq!(not_learned(0.0, &[]), None);
    }
}
