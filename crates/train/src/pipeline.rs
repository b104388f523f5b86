//! The stages of `m2v train` after the embedding, each on an existing model directory:
//! the biLSTM segmenter (Sec. III-B), the semi-supervised rounds (Sec. III-C) and pose
//! imitation (Sec. III-D). Every stage adds or replaces its part in `model.toml` and
//! writes its figures as JSON beside it.

use crate::error::Result;
use crate::posetrain::{PoseScores, evaluate, train_pose};
use crate::seqtrain::{Targets, accuracy, label_all, train_segmenter};
use crate::sequences::{TrialSeq, embed_set, embed_set_noisy};
use crate::train::{TrainRequest, train_embedding};
use m2v_data::layout::Dataset;
use m2v_model::ModelError;
use m2v_model::checkpoint::{self, POSE_FILE, PosePart, SEGMENTER_FILE, SegmenterPart};
use m2v_model::config::EmbedConfig;
use m2v_model::data::{FrameSet, FrameSpec, default_cache_dir, parse_split, run_trials};
use m2v_model::device;
use m2v_model::embed::CameraPolicy;
use m2v_model::error::io_err;
use m2v_model::nets::EmbeddingNet;
use m2v_model::policy::label_online;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What a stage runs on.
#[derive(Debug, Clone)]
pub struct StageRequest {
    /// The model directory.
    pub dir: PathBuf,
    /// The dataset root.
    pub root: PathBuf,
    /// The configuration (its `[segmenter]`, `[semi]`, `[pose]` sections; data, split
    /// and labelled trials come from the model's `model.toml`).
    pub config: EmbedConfig,
    /// The commit the code was built from.
    pub commit: String,
    /// Show progress bars.
    pub progress: bool,
}

struct Ctx {
    ds: Dataset,
    m: checkpoint::ModelToml,
    net: EmbeddingNet,
    train: FrameSet,
    test: FrameSet,
}

fn bar(show: bool, what: &str) -> indicatif::ProgressBar {
    crate::train::progress_bar(show, 1, what)
}

fn open_ctx(req: &StageRequest) -> Result<Ctx> {
    let (m, net) = checkpoint::load_embedding(&req.dir, device())?;
    let ds = Dataset::open(&req.root, "Suturing")?;
    let split = parse_split(&m.training.split).map_err(|e| ModelError::Config {
        file: "model.toml".into(),
        detail: format!("split {e}"),
    })?;
    // the embedding's fit and scored trials: a validation run's later stages hold the
    // validation part out as its embedding did, and never open the test trials
    let trials = run_trials(&ds, split, m.training.config.data.holdout)?;
    let test_trials = trials.scored().to_vec();
    let train_trials = trials.fit;
    let classes = m.class_map(&req.dir.join(checkpoint::MODEL_TOML))?;
    let cache_root = m
        .training
        .config
        .data
        .cache_dir
        .clone()
        .unwrap_or_else(|| default_cache_dir(&req.root));
    let spec = FrameSpec {
        fps: m.fps,
        size: (m.embed.net.input_width, m.embed.net.input_height),
        cache_root: &cache_root,
        classes: &classes,
    };
    let labelled: BTreeSet<String> = m.training.labelled_trials.iter().cloned().collect();
    let pb = indicatif::ProgressBar::hidden();
    let train = FrameSet::open(&ds, &train_trials, &labelled, &spec, &pb)?;
    let all: BTreeSet<String> = test_trials.iter().cloned().collect();
    let test = FrameSet::open(&ds, &test_trials, &all, &spec, &pb)?;
    Ok(Ctx {
        ds,
        m,
        net,
        train,
        test,
    })
}

fn user_of(ds: &Dataset) -> impl Fn(&str) -> char + '_ {
    |t: &str| ds.trial(t).map(|f| f.user).unwrap_or('?')
}

fn write_json(path: &Path, v: &impl Serialize) -> Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap_or_default())
        .map_err(io_err(path))?;
    Ok(())
}

/// The segmenter stage's figures.
#[derive(Debug, Clone, Serialize)]
pub struct SegmenterReport {
    /// Test frame accuracy, offline policy, fused cameras.
    pub test_accuracy: f64,
    /// Test frame accuracy, online causal (look-ahead 0), fused cameras.
    pub test_accuracy_online_causal: f64,
    /// Labelled training trials.
    pub labelled_trials: usize,
    /// Seconds.
    pub seconds: f64,
}

fn truth_targets(seqs: &[TrialSeq]) -> Targets<'_> {
    seqs.iter()
        .filter(|s| s.labelled)
        .map(|s| (s, s.truth.iter().map(|&c| Some(c)).collect()))
        .collect()
}

fn fit_segmenter(
    req: &StageRequest,
    m: &checkpoint::ModelToml,
    train: &[TrialSeq],
    test: &[TrialSeq],
) -> Result<(m2v_model::segmenter::Segmenter, f64)> {
    fit_segmenter_on(req, m, &truth_targets(train), test)
}

/// The labelled trials' truth and, for the unlabelled ones, their kept pseudo-labels
/// (`None` where a frame was not kept).
fn truth_and_pseudo_targets<'a>(
    seqs: &'a [TrialSeq],
    pseudo: &BTreeMap<String, Vec<Option<usize>>>,
) -> Targets<'a> {
    let mut t = truth_targets(seqs);
    t.extend(
        seqs.iter()
            .filter(|s| !s.labelled)
            .filter_map(|s| pseudo.get(&s.trial).map(|p| (s, p.clone()))),
    );
    t
}

fn fit_segmenter_on(
    req: &StageRequest,
    m: &checkpoint::ModelToml,
    targets: &Targets<'_>,
    test: &[TrialSeq],
) -> Result<(m2v_model::segmenter::Segmenter, f64)> {
    let pb = bar(req.progress, "segmenter");
    let seg = train_segmenter(
        targets,
        m.classes.len(),
        &req.config.segmenter,
        m.training.seed,
        &pb,
    )?;
    pb.finish_and_clear();
    let acc = accuracy(&label_all(&seg, test, CameraPolicy::Fused)?, test);
    Ok((seg, acc))
}

/// Writes the segmenter part; `model.toml`'s record of the training configuration takes
/// the `[segmenter]` settings it was trained with (a `--stage segmenter` run with another
/// config than the embedding's must not leave the embedding's recipe on record).
fn save_segmenter(
    dir: &Path,
    m: &mut checkpoint::ModelToml,
    seg: &m2v_model::segmenter::Segmenter,
    acc: f64,
    cfg: &m2v_model::config::SegmenterConfig,
) -> Result<()> {
    m.training.config.segmenter = cfg.clone();
    let sha = checkpoint::write_part(dir, SEGMENTER_FILE, |p| seg.save(p))?;
    m.segmenter = Some(SegmenterPart {
        file: SEGMENTER_FILE.into(),
        sha256: sha,
        net: seg.spec.clone(),
        test_accuracy: acc,
    });
    Ok(checkpoint::write_model_toml(dir, m)?)
}

/// Trains the segmenter on the labelled trials' embeddings and adds it to the model.
pub fn stage_segmenter(req: &StageRequest) -> Result<SegmenterReport> {
    let t0 = std::time::Instant::now();
    let mut ctx = open_ctx(req)?;
    let train = embed_set(&ctx.net, &ctx.train, user_of(&ctx.ds))?;
    let test = embed_set(&ctx.net, &ctx.test, user_of(&ctx.ds))?;
    let (seg, acc) = fit_segmenter(req, &ctx.m, &train, &test)?;
    let report = SegmenterReport {
        test_accuracy: acc,
        test_accuracy_online_causal: online_causal_accuracy(&seg, &test)?,
        labelled_trials: train.iter().filter(|s| s.labelled).count(),
        seconds: t0.elapsed().as_secs_f64(),
    };
    let mut m = ctx.m.clone();
    save_segmenter(&req.dir, &mut m, &seg, acc, &req.config.segmenter)?;
    ctx.m = m;
    write_json(&req.dir.join("segmenter.json"), &report)?;
    Ok(report)
}

/// Frame accuracy of the online causal policy (look-ahead 0, fused cameras): what the
/// segmenter node labels live.
fn online_causal_accuracy(seg: &m2v_model::segmenter::Segmenter, test: &[TrialSeq]) -> Result<f64> {
    let online: Vec<_> = test
        .iter()
        .map(|s| label_online(seg, s.view(CameraPolicy::Fused), 0))
        .collect::<m2v_model::Result<_>>()?;
    Ok(accuracy(&online, test))
}

/// One semi-supervised round's figures.
#[derive(Debug, Clone, Serialize)]
pub struct SemiRound {
    /// 1-based round.
    pub round: usize,
    /// Pseudo-labels (all unlabelled frames) that agree with the hidden ground truth.
    pub pseudo_agreement: f64,
    /// ... of the kept (top-k per surgeme) ones.
    pub kept_agreement: f64,
    /// Pseudo-labelled frames kept.
    pub kept_frames: usize,
    /// Fraction of pseudo-labels that changed since the last round (1 in the first).
    pub changed: f64,
    /// Test accuracy of the biLSTM after the round (offline, fused).
    pub test_accuracy: f64,
    /// ... online causal (look-ahead 0, fused).
    pub test_accuracy_online_causal: f64,
}

/// The semi-supervised stage's figures.
#[derive(Debug, Clone, Serialize)]
pub struct SemiReport {
    /// Test accuracy before the rounds (supervised only, the same labelled trials).
    pub supervised_test_accuracy: f64,
    /// ... online causal (look-ahead 0).
    pub supervised_test_accuracy_online_causal: f64,
    /// The rounds.
    pub rounds: Vec<SemiRound>,
    /// Test accuracy after the last round.
    pub final_test_accuracy: f64,
    /// ... online causal (look-ahead 0).
    pub final_test_accuracy_online_causal: f64,
    /// Seconds.
    pub seconds: f64,
}

/// Pseudo-labels by trial, every frame's prediction by sequence.
type Pseudo = (BTreeMap<String, Vec<Option<usize>>>, Vec<Vec<usize>>);

/// Pseudo-labels of unlabelled sequences (Sec. III-C): every frame's offline label, and of
/// those the ones [`keep_pseudo`] keeps.
fn pseudo_labels(
    seg: &m2v_model::segmenter::Segmenter,
    unl: &[&TrialSeq],
    semi: &m2v_model::config::SemiConfig,
) -> Result<Pseudo> {
    let mut labels = Vec::with_capacity(unl.len());
    for s in unl {
        let l = m2v_model::policy::label_offline(seg, s.view(CameraPolicy::Fused))?;
        labels.push(
            l.iter()
                .map(|l| (l.class, l.confidence))
                .collect::<Vec<_>>(),
        );
    }
    let kept = keep_pseudo(&labels, semi.top_k, semi.min_confidence);
    let map = unl.iter().map(|s| s.trial.clone()).zip(kept).collect();
    let preds = labels
        .iter()
        .map(|l| l.iter().map(|&(c, _)| c).collect())
        .collect();
    Ok((map, preds))
}

/// The pseudo-labels kept of each sequence's (class, probability) per frame: for each
/// surgeme, the `top_k` most probable frames predicted as it, of those only the ones at
/// `min_confidence` or more; `None` elsewhere.
fn keep_pseudo(
    labels: &[Vec<(usize, f32)>],
    top_k: usize,
    min_confidence: f64,
) -> Vec<Vec<Option<usize>>> {
    // compared in the probabilities' own precision, so that a floor of 0.7 keeps 0.7f32
    let floor = min_confidence as f32;
    let mut cands: BTreeMap<usize, Vec<(f32, usize, usize)>> = BTreeMap::new();
    for (si, l) in labels.iter().enumerate() {
        for (i, &(c, p)) in l.iter().enumerate() {
            if p >= floor {
                cands.entry(c).or_default().push((p, si, i));
            }
        }
    }
    let mut kept: Vec<Vec<Option<usize>>> = labels.iter().map(|l| vec![None; l.len()]).collect();
    for (c, mut v) in cands {
        v.sort_by(|a, b| b.0.total_cmp(&a.0));
        for &(_, si, i) in v.iter().take(top_k) {
            kept[si][i] = Some(c);
        }
    }
    kept
}

/// The semi-supervised rounds (Sec. III-C): pseudo-label the unlabelled training trials
/// with the segmenter, keep the top-k per surgeme, retrain the embedding on labelled +
/// pseudo-labelled frames (from the previous weights), retrain the segmenter, repeat
/// until fewer than `tolerance` of the pseudo-labels change or `max_rounds`. With
/// `epochs = 0` the embedding stays and each round retrains the segmenter alone, on the
/// labelled trials and the kept pseudo-labels (self-training).
pub fn stage_semi(req: &StageRequest) -> Result<SemiReport> {
    let t0 = std::time::Instant::now();
    let ctx = open_ctx(req)?;
    let (supervised, semi_dir) = semi_can_start(req, &ctx)?;
    let held = ctx.m.training.config.data.holdout.name();
    let labelled: BTreeSet<String> = ctx.m.training.labelled_trials.iter().cloned().collect();
    let (_, mut seg) = checkpoint::load_segmenter(&req.dir, device())?;
    let mut net_dir = req.dir.clone();
    let mut net = ctx.net;
    let mut rounds = Vec::new();
    let mut prev: Option<Vec<Vec<usize>>> = None;
    let mut final_acc = supervised;
    let mut log = Vec::new();
    let keep_embedding = req.config.semi.epochs == 0;
    let mut train = embed_set(&net, &ctx.train, user_of(&ctx.ds))?;
    let mut test = embed_set(&net, &ctx.test, user_of(&ctx.ds))?;
    let supervised_online = online_causal_accuracy(&seg, &test)?;
    let mut final_online = supervised_online;
    for round in 1..=req.config.semi.max_rounds {
        let unl: Vec<&TrialSeq> = train.iter().filter(|s| !s.labelled).collect();
        let (pseudo, preds) = pseudo_labels(&seg, &unl, &req.config.semi)?;
        let ag = agreement(&unl, &pseudo, &preds, prev.as_deref());
        let out = semi_dir.join(format!("round{round}"));
        let seg_pseudo = req.config.semi.segmenter_pseudo.then(|| pseudo.clone());
        if keep_embedding {
            std::fs::create_dir_all(&out).map_err(io_err(&out))?;
        } else {
            // retrain the embedding from the current weights on labelled + pseudo-labelled frames
            net = retrain_embedding(req, &ctx.m, &net_dir, &out, &labelled, pseudo)?;
            net_dir = out.clone();
            train = embed_set(&net, &ctx.train, user_of(&ctx.ds))?;
            test = embed_set(&net, &ctx.test, user_of(&ctx.ds))?;
        }
        let (s2, acc) = match &seg_pseudo {
            Some(p) => fit_segmenter_on(req, &ctx.m, &truth_and_pseudo_targets(&train, p), &test)?,
            None => fit_segmenter(req, &ctx.m, &train, &test)?,
        };
        seg = s2;
        seg.save(&out.join(SEGMENTER_FILE))?;
        final_acc = acc;
        final_online = online_causal_accuracy(&seg, &test)?;
        let r = SemiRound {
            round,
            pseudo_agreement: ag.pseudo,
            kept_agreement: ag.kept,
            kept_frames: ag.kept_frames,
            changed: ag.changed,
            test_accuracy: acc,
            test_accuracy_online_causal: final_online,
        };
        log.push(serde_json::to_string(&r).unwrap_or_default());
        std::fs::write(req.dir.join("semi.jsonl"), log.join("\n") + "\n")
            .map_err(io_err(&req.dir))?;
        if req.progress {
            eprintln!(
                "semi round {round}: pseudo-labels {:.3} right ({} kept, {:.3} right), {:.1} % changed, {} accuracy {acc:.3} (online causal {final_online:.3})",
                r.pseudo_agreement,
                r.kept_frames,
                r.kept_agreement,
                100.0 * ag.changed,
                held
            );
        }
        rounds.push(r);
        let stop = ag.changed < req.config.semi.tolerance;
        prev = Some(preds);
        if stop {
            break;
        }
    }
    // the last round's embedding and segmenter become the model's
    keep_supervised(&req.dir, &semi_dir)?;
    let mut m = ctx.m;
    if !keep_embedding {
        m.embed.sha256 = checkpoint::write_part(&req.dir, checkpoint::EMBED_FILE, |p| net.save(p))?;
    }
    save_segmenter(&req.dir, &mut m, &seg, final_acc, &req.config.segmenter)?;
    let report = SemiReport {
        supervised_test_accuracy: supervised,
        supervised_test_accuracy_online_causal: supervised_online,
        rounds,
        final_test_accuracy: final_acc,
        final_test_accuracy_online_causal: final_online,
        seconds: t0.elapsed().as_secs_f64(),
    };
    write_json(&req.dir.join("semi.json"), &report)?;
    Ok(report)
}

/// The model's supervised test accuracy and `semi/`, when semi-supervision can start: a
/// segmenter trained, unlabelled trials to pseudo-label, no `semi/` of an earlier run.
fn semi_can_start(req: &StageRequest, ctx: &Ctx) -> Result<(f64, PathBuf)> {
    let Some(seg_part) = &ctx.m.segmenter else {
        return Err(ModelError::Checkpoint {
            path: req.dir.display().to_string(),
            detail: "--stage semi needs a segmenter: run --stage segmenter first".into(),
        }
        .into());
    };
    let supervised = seg_part.test_accuracy;
    if ctx.train.videos.iter().all(|v| v.labelled) {
        return Err(ModelError::TrainingSet("every training trial is labelled: semi-supervision needs unlabelled trials (--labelled N or FRACTION)".into()).into());
    }
    let semi_dir = req.dir.join("semi");
    if semi_dir.exists() {
        return Err(ModelError::Exists {
            path: semi_dir.display().to_string(),
        }
        .into());
    }
    Ok((supervised, semi_dir))
}

/// How one round's pseudo-labels compare with the truth (which semi-supervision never
/// reads: this is the report's) and with the round before.
struct Agreement {
    /// Of every unlabelled frame's prediction.
    pseudo: f64,
    /// Of the kept (confident) pseudo-labels.
    kept: f64,
    kept_frames: usize,
    /// The fraction of predictions that changed since the previous round (1 in the first).
    changed: f64,
}

fn agreement(
    unl: &[&TrialSeq],
    pseudo: &BTreeMap<String, Vec<Option<usize>>>,
    preds: &[Vec<usize>],
    prev: Option<&[Vec<usize>]>,
) -> Agreement {
    let total: usize = unl.iter().map(|s| s.len()).sum();
    let agree: usize = unl
        .iter()
        .zip(preds)
        .map(|(s, p)| s.truth.iter().zip(p).filter(|(a, b)| a == b).count())
        .sum();
    let (mut kept_right, mut kept_n) = (0, 0);
    for s in unl {
        for (i, p) in pseudo[&s.trial].iter().enumerate() {
            if let Some(c) = p {
                kept_n += 1;
                kept_right += usize::from(*c == s.truth[i]);
            }
        }
    }
    let changed = match prev {
        None => 1.0,
        Some(old) => {
            let diff: usize = old
                .iter()
                .zip(preds)
                .map(|(a, b)| a.iter().zip(b).filter(|(x, y)| x != y).count())
                .sum();
            diff as f64 / total.max(1) as f64
        }
    };
    Agreement {
        pseudo: agree as f64 / total.max(1) as f64,
        kept: kept_right as f64 / kept_n.max(1) as f64,
        kept_frames: kept_n,
        changed,
    }
}

/// The embedding retrained from `from`'s weights on labelled and pseudo-labelled frames
/// into `out`.
fn retrain_embedding(
    req: &StageRequest,
    m: &checkpoint::ModelToml,
    from: &Path,
    out: &Path,
    labelled: &BTreeSet<String>,
    pseudo: BTreeMap<String, Vec<Option<usize>>>,
) -> Result<EmbeddingNet> {
    let mut cfg = m.training.config.clone();
    cfg.train.epochs = req.config.semi.epochs;
    let mut treq = TrainRequest::new(req.root.clone(), out.to_owned(), cfg, req.commit.clone());
    treq.progress = req.progress;
    treq.init_from = Some(from.to_owned());
    treq.labelled = Some(labelled.clone());
    treq.pseudo = pseudo;
    train_embedding(&treq)?;
    Ok(checkpoint::load_embedding(out, device())?.1)
}

/// The supervised embedding, segmenter and model.toml copied to `semi/supervised/`.
fn keep_supervised(dir: &Path, semi_dir: &Path) -> Result<()> {
    let keep = semi_dir.join("supervised");
    std::fs::create_dir_all(&keep).map_err(io_err(&keep))?;
    for f in [
        checkpoint::EMBED_FILE,
        SEGMENTER_FILE,
        checkpoint::MODEL_TOML,
    ] {
        std::fs::copy(dir.join(f), keep.join(f)).map_err(io_err(&keep))?;
    }
    Ok(())
}

/// The pose stage's figures.
#[derive(Debug, Clone, Serialize)]
pub struct PoseReport {
    /// M2V-all or M2V-per.
    pub kind: String,
    /// Noise variance on the images (train and test).
    pub noise_variance: f64,
    /// Test scores (fused cameras).
    pub test: PoseScores,
    /// Seconds.
    pub seconds: f64,
}

/// Trains the pose networks on the frozen embedding and adds them to the model.
pub fn stage_pose(req: &StageRequest) -> Result<PoseReport> {
    let t0 = std::time::Instant::now();
    let ctx = open_ctx(req)?;
    let p = &req.config.pose;
    let seed = ctx.m.training.seed;
    let train: Vec<TrialSeq> = if p.noise_variance > 0.0 {
        let std = p.noise_variance.sqrt();
        let mut all = Vec::new();
        for pass in 0..p.noise_passes {
            all.extend(embed_set_noisy(
                &ctx.net,
                &ctx.train,
                user_of(&ctx.ds),
                Some((std, seed + pass as u64)),
            )?);
        }
        all
    } else {
        embed_set(&ctx.net, &ctx.train, user_of(&ctx.ds))?
    };
    let test = if p.noise_variance > 0.0 {
        embed_set_noisy(
            &ctx.net,
            &ctx.test,
            user_of(&ctx.ds),
            Some((p.noise_variance.sqrt(), seed ^ 0xfeed)),
        )?
    } else {
        embed_set(&ctx.net, &ctx.test, user_of(&ctx.ds))?
    };
    let pb = bar(req.progress, "pose     ");
    let (scale, nets) = train_pose(&train, p, seed, &pb)?;
    pb.finish_and_clear();
    let scores = evaluate(&nets, &scale, &test)?;
    let named: Vec<(String, tch::Tensor)> = nets
        .iter()
        .flat_map(|(k, n)| {
            n.vs.variables()
                .into_iter()
                .map(move |(v, t)| (format!("{k}.{v}"), t))
        })
        .collect::<BTreeMap<_, _>>()
        .into_iter()
        .collect();
    let sha = checkpoint::write_part(&req.dir, POSE_FILE, |path| {
        tch::Tensor::write_safetensors(&named, path).map_err(|e| ModelError::Checkpoint {
            path: path.display().to_string(),
            detail: e.to_string(),
        })
    })?;
    let mut m = ctx.m;
    m.pose = Some(PosePart {
        file: POSE_FILE.into(),
        sha256: sha,
        keys: nets.keys().cloned().collect(),
        scale,
        noise_variance: p.noise_variance,
    });
    checkpoint::write_model_toml(&req.dir, &mut m)?;
    let report = PoseReport {
        kind: if p.per_surgeon {
            "M2V-per".into()
        } else {
            "M2V-all".into()
        },
        noise_variance: p.noise_variance,
        test: scores,
        seconds: t0.elapsed().as_secs_f64(),
    };
    write_json(&req.dir.join("pose.json"), &report)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Kind, Tensor};

    fn seq(trial: &str, truth: Vec<usize>, labelled: bool) -> TrialSeq {
        let n = truth.len();
        let x = || Tensor::zeros([n as i64, 2], (Kind::Float, tch::Device::Cpu));
        TrialSeq {
            trial: trial.into(),
            user: 'B',
            views: [x(), x(), x()],
            truth,
            labelled,
            poses: vec![[[0.0; 8]; 2]; n],
            source: (0..n).collect(),
        }
    }

    #[test]
    fn pseudo_labels_kept_are_the_top_k_per_surgeme_at_the_confidence_floor() {
        // two sequences; surgeme 0 has four candidates, surgeme 1 two
        let labels = vec![
            vec![(0, 0.9), (0, 0.5), (1, 0.95)],
            vec![(0, 0.7), (1, 0.4), (0, 0.99)],
        ];
        // top 2 per surgeme, no floor: 0.99 and 0.9 of surgeme 0, both of surgeme 1
        assert_eq!(
            keep_pseudo(&labels, 2, 0.0),
            vec![vec![Some(0), None, Some(1)], vec![None, Some(1), Some(0)]]
        );
        // a floor of 0.6 drops surgeme 1's 0.4, and the top 2 of surgeme 0 stay
        assert_eq!(
            keep_pseudo(&labels, 2, 0.6),
            vec![vec![Some(0), None, Some(1)], vec![None, None, Some(0)]]
        );
        // the floor alone: every frame at 0.7 or more
        assert_eq!(
            keep_pseudo(&labels, 100, 0.7),
            vec![vec![Some(0), None, Some(1)], vec![Some(0), None, Some(0)]]
        );
    }

    #[test]
    fn self_training_targets_are_the_truth_of_labelled_trials_and_the_kept_pseudo_labels() {
        let seqs = [
            seq("L", vec![1, 2, 3], true),
            seq("U", vec![4, 4, 4], false),
            seq("V", vec![5, 5], false),
        ];
        // V has no pseudo-labels (no frame kept): it contributes nothing
        let pseudo = BTreeMap::from([("U".to_owned(), vec![Some(7), None, Some(4)])]);
        let t = truth_and_pseudo_targets(&seqs, &pseudo);
        let got: Vec<(&str, Vec<Option<usize>>)> = t
            .iter()
            .map(|(s, l)| (s.trial.as_str(), l.clone()))
            .collect();
        assert_eq!(
            got,
            vec![
                ("L", vec![Some(1), Some(2), Some(3)]),
                ("U", vec![Some(7), None, Some(4)]),
            ]
        );
        // the paper's targets never read an unlabelled trial's truth
        let t = truth_targets(&seqs);
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].0.trial, "L");
    }
}
