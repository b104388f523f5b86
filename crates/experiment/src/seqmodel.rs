//! The sequence models of Table I's columns (Motion2Vec Sec. IV; the biLSTM of Sec. III-B;
//! Tanwani et al., ICRA 2020, arXiv:2006.00545) on any embedding in the `m2v embed` format
//! (`EMB/<trial>.npy` + `EMB/<trial>_frames.npy`), trained on the paper split's training
//! trials found in EMB (labels from a root's transcriptions at those frames), writing
//! prediction CSVs of its test trials that [`crate::scoring`] scores.
//!
//! - `hmm`: Gaussian HMM, [`SeqOptions::states`] states, EM in log space, the greedy
//!   state -> label map fitted on the training trials' Viterbi paths (`m2v_eval::hmm`);
//! - `hsmm`: Gaussian HSMM (explicit durations up to [`SeqOptions::max_duration`] frames),
//!   started from the fitted HMM, EM, the same greedy map (`m2v_eval::hsmm`);
//! - `crf`: linear-chain CRF, trained by maximum likelihood (`m2v_eval::crf`) on
//!   features standardised by the training frames' mean and deviation;
//! - `knn`: frame-wise k-NN ([`SeqOptions::k`]) in the embedding space (`m2v_train::knn`);
//! - `rnn`: the paper's biLSTM (Sec. III-B) trained on these embeddings
//!   (`m2v_train::seqtrain`, [`SeqOptions::rnn`]), offline labelling policy, or online
//!   with a look-ahead ([`SeqOptions::rnn_look_ahead`]).
//!
//! The CSVs carry `frame,time_s,gesture,surgeme,confidence`. The biLSTM's add its
//! class probabilities (the full layout of `m2v_eval::csv`, without poses or embedding),
//! so that several can be averaged; the other models give labels only (confidence 1).
//!
//! The HMM and HSMM columns of one embedding start from the same HMM: an [`HmmCache`],
//! owned by the caller, keeps the last one fitted (EM is deterministic, so reuse changes
//! nothing but time).

use crate::error::{AtPath as _, ExperimentError, Result};
use m2v_data::classes::ClassMap;
use m2v_data::layout::Dataset;
use m2v_eval::crf::{Crf, CrfTrain};
use m2v_eval::hmm::{GaussianHmm, fit_state_map};
use m2v_eval::hsmm::GaussianHsmm;
use m2v_model::policy::{label_offline, label_online};
use m2v_train::seqtrain::{Targets, train_segmenter};
use m2v_train::sequences::TrialSeq;
use nalgebra::DMatrix;
use std::path::Path;

/// Which sequence model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Kind {
    /// Gaussian HMM with the greedy state map.
    Hmm,
    /// Linear-chain CRF.
    Crf,
    /// Frame-wise k-nearest neighbours.
    Knn,
    /// Gaussian HSMM (explicit durations) with the greedy state map.
    Hsmm,
    /// The biLSTM segmenter.
    Rnn,
}

impl Kind {
    /// The name on the command line and in result files.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Hmm => "hmm",
            Kind::Crf => "crf",
            Kind::Knn => "knn",
            Kind::Hsmm => "hsmm",
            Kind::Rnn => "rnn",
        }
    }
}

/// The settings of every sequence model.
#[derive(Debug, Clone)]
pub struct SeqOptions {
    /// HMM/HSMM states.
    pub states: usize,
    /// HMM EM iterations.
    pub iters: usize,
    /// HSMM EM iterations (after the HMM's).
    pub hsmm_iters: usize,
    /// HSMM longest duration, frames.
    pub max_duration: usize,
    /// CRF epochs.
    pub epochs: usize,
    /// k of k-NN.
    pub k: usize,
    /// biLSTM training.
    pub rnn: m2v_model::config::SegmenterConfig,
    /// The biLSTM's labelling policy: `None` offline (the paper's), `Some(L)` online with
    /// look-ahead `L` (0 = causal), as the segmenter node labels.
    pub rnn_look_ahead: Option<usize>,
    /// Seed.
    pub seed: u64,
}

/// One trial's embedding with its labels.
#[derive(Debug)]
pub struct Seq {
    /// Trial name.
    pub name: String,
    /// Source frame (at the video's rate) of every row.
    pub frames: Vec<usize>,
    /// Rows are frames.
    pub x: DMatrix<f64>,
    /// Ground-truth class of every row.
    pub y: Vec<usize>,
}

/// Reads `dir/<name>.npy` and `dir/<name>_frames.npy` with the trial's labels at those frames.
pub fn load(dir: &Path, ds: &Dataset, name: &str, classes: &ClassMap) -> Result<Seq> {
    let emb_dir = m2v_model::embed_dir::EmbedDir::new(dir);
    let t = emb_dir.read_trial(name)?;
    let fr_path = emb_dir.frames_path(name);
    let (rows, cols, data, frames) = (t.rows, t.cols, t.data, t.frames);
    let d = ds.load(ds.trial(name)?)?;
    let mut y = Vec::with_capacity(rows);
    let mut fs = Vec::with_capacity(rows);
    for (i, &f) in frames.iter().enumerate() {
        let f = usize::try_from(f)
            .ok()
            .filter(|f| *f < d.labels.len())
            .ok_or_else(|| ExperimentError::Store {
                path: fr_path.display().to_string(),
                detail: format!(
                    "row {i}: frame {f} is not in {name} ({} frames)",
                    d.labels.len()
                ),
            })?;
        let g = d.labels[f];
        y.push(classes.index(g).ok_or_else(|| {
            ExperimentError::Invalid(format!(
                "{name}: frame {f}: {} is not in the class set",
                g.code()
            ))
        })?);
        fs.push(f);
    }
    Ok(Seq {
        name: name.to_owned(),
        frames: fs,
        x: DMatrix::from_fn(rows, cols, |i, j| f64::from(data[i * cols + j])),
        y,
    })
}

/// One test trial's labels, and the per-class probability of every frame where the model
/// gives them (the biLSTM).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Predicted {
    /// Class index per frame.
    pub labels: Vec<usize>,
    /// Probability of every class per frame (`None`: labels only).
    pub probs: Option<Vec<Vec<f32>>>,
}

impl From<Vec<usize>> for Predicted {
    fn from(labels: Vec<usize>) -> Self {
        Self {
            labels,
            probs: None,
        }
    }
}

impl Predicted {
    /// The labels and probabilities of a labelling policy's output.
    pub fn from_frames(frames: Vec<m2v_model::policy::FrameLabel>) -> Self {
        let (labels, probs) = frames.into_iter().map(|l| (l.class, l.probs)).unzip();
        Self {
            labels,
            probs: Some(probs),
        }
    }
}

/// Writes one trial's predictions (never over an existing file): the base columns, and
/// the class probabilities where `p` has them.
pub fn write_csv(path: &Path, s: &Seq, p: &Predicted, classes: &ClassMap) -> Result<()> {
    let fps = m2v_data::layout::SOURCE_FPS;
    let mut csv = match p.probs {
        Some(_) => m2v_eval::csv::PredictionCsv::create_full(path, classes, fps, 0)?,
        None => m2v_eval::csv::PredictionCsv::create_labels(path, fps)?,
    };
    for (i, (&frame, &c)) in s.frames.iter().zip(&p.labels).enumerate() {
        let probs = p.probs.as_ref().and_then(|ps| ps.get(i));
        csv.write(&m2v_eval::csv::Row {
            frame,
            gesture: classes.gestures[c],
            confidence: probs
                .and_then(|ps| ps.get(c))
                .map_or(1.0, |&q| f64::from(q)),
            probabilities: probs.map_or(&[][..], Vec::as_slice),
            pose: None,
            embedding: &[],
        })?;
    }
    csv.finish()?;
    Ok(())
}

/// The paper split's training and test trials found in `embed` (both must be there,
/// with one width).
pub fn load_split(
    embed: &Path,
    ds: &Dataset,
    classes: &ClassMap,
    split: m2v_model::config::Split,
) -> Result<(Vec<Seq>, Vec<Seq>)> {
    let (train_names, test_names) = m2v_model::data::split_trials(ds, split)?;
    // (present, absent) names: each file looked at once, nothing read before the checks
    let split = |names: Vec<String>| -> (Vec<String>, Vec<String>) {
        names
            .into_iter()
            .partition(|n| embed.join(format!("{n}.npy")).is_file())
    };
    let (train_here, missing_train) = split(train_names);
    let (test_here, missing_test) = split(test_names);
    if !test_here.is_empty() && !missing_test.is_empty() {
        return Err(ExperimentError::Invalid(format!(
            "{}: no embedding of the test trial(s) {} ({}.npy), so they cannot be scored; `m2v embed --trials all` writes every trial",
            embed.display(),
            missing_test.join(", "),
            missing_test[0]
        )));
    }
    if !train_here.is_empty() && !missing_train.is_empty() {
        log::warn!(
            "{}: no embedding of the training trial(s) {}: fitted without them",
            embed.display(),
            missing_train.join(", ")
        );
    }
    let load_all = |names: &[String]| -> Result<Vec<Seq>> {
        names.iter().map(|n| load(embed, ds, n, classes)).collect()
    };
    let train = load_all(&train_here)?;
    let test = load_all(&test_here)?;
    if train.is_empty() || test.is_empty() {
        return Err(ExperimentError::Invalid(format!(
            "{}: needs embeddings of the paper split's training and test trials (found {} and {}); `m2v embed --trials all` writes them",
            embed.display(),
            train.len(),
            test.len()
        )));
    }
    if let Some(s) = train
        .iter()
        .chain(&test)
        .find(|s| s.x.ncols() != train.first().map_or(0, |t| t.x.ncols()))
    {
        return Err(ExperimentError::Invalid(format!(
            "{}: {} columns, but {} has {}: embeddings of different models?",
            embed.join(format!("{}.npy", s.name)).display(),
            s.x.ncols(),
            train[0].name,
            train[0].x.ncols()
        )));
    }
    Ok((train, test))
}

/// Trains `kind` on `train` and labels every frame of `test`. Only the trials with
/// `labelled[i]` lend their labels (the HMM's and HSMM's state map, the k-NN reference,
/// the CRF's and the biLSTM's training); the HMM and HSMM fit their states on every
/// training trial, unsupervised, or take the HMM `hmm` holds of the same data and settings.
pub fn fit_predict(
    kind: Kind,
    train: &[Seq],
    labelled: &[bool],
    test: &[Seq],
    classes: &ClassMap,
    o: &SeqOptions,
    hmm: &mut HmmCache,
) -> Result<Vec<Predicted>> {
    let with_labels: Vec<&Seq> = train
        .iter()
        .zip(labelled)
        .filter(|(_, l)| **l)
        .map(|(s, _)| s)
        .collect();
    if with_labels.is_empty() {
        return Err(ExperimentError::Invalid(format!(
            "no labelled training trial among {}",
            train.len()
        )));
    }
    let xs: Vec<DMatrix<f64>> = train.iter().map(|s| s.x.clone()).collect();
    let state_map = |paths: Vec<Vec<usize>>| -> Vec<usize> {
        let (p, l): (Vec<Vec<usize>>, Vec<Vec<usize>>) = paths
            .into_iter()
            .zip(train.iter().zip(labelled))
            .filter(|(_, (_, l))| **l)
            .map(|(p, (s, _))| (p, s.y.clone()))
            .unzip();
        fit_state_map(&p, &l, o.states, classes.len())
    };
    let labels_only = |ls: Vec<Vec<usize>>| ls.into_iter().map(Predicted::from).collect();
    Ok(match kind {
        Kind::Hmm | Kind::Hsmm => labels_only({
            let h = hmm.fitted(&xs, o);
            if kind == Kind::Hmm {
                let map = state_map(xs.iter().map(|x| h.viterbi(x).1).collect());
                test.iter()
                    .map(|s| h.viterbi(&s.x).1.into_iter().map(|st| map[st]).collect())
                    .collect()
            } else {
                let mut m = GaussianHsmm::from_hmm(h, &xs, o.max_duration);
                let hist = m.fit(&xs, o.hsmm_iters, 1e-3);
                log::info!(
                    "HSMM: {} EM steps, log-likelihood {:?}",
                    hist.len(),
                    hist.last()
                );
                let map = state_map(xs.iter().map(|x| m.viterbi(x).1).collect());
                test.iter()
                    .map(|s| m.viterbi(&s.x).1.into_iter().map(|st| map[st]).collect())
                    .collect()
            }
        }),
        Kind::Crf => {
            // a linear model: features standardised by the training frames' statistics
            let z = Standardise::fit(with_labels.iter().map(|s| &s.x));
            let data: Vec<(DMatrix<f64>, Vec<usize>)> = with_labels
                .iter()
                .map(|s| (z.apply(&s.x), s.y.clone()))
                .collect();
            let mut crf = Crf::zeros(classes.len(), train[0].x.ncols());
            let cfg = CrfTrain {
                epochs: o.epochs,
                seed: o.seed,
                ..CrfTrain::default()
            };
            let hist = crf.fit(&data, &cfg);
            log::info!("CRF: NLL per frame {:?}", hist.last());
            labels_only(test.iter().map(|s| crf.viterbi(&z.apply(&s.x))).collect())
        }
        Kind::Knn => knn_fit_predict(&with_labels, test, o)?,
        Kind::Rnn => rnn_fit_predict(train, labelled, test, classes, o)?,
    })
}

/// k-NN of each test frame among the labelled training frames.
fn knn_fit_predict(with_labels: &[&Seq], test: &[Seq], o: &SeqOptions) -> Result<Vec<Predicted>> {
    let labels_only = |ls: Vec<Vec<usize>>| ls.into_iter().map(Predicted::from).collect();
    let refs: Vec<tch::Tensor> = with_labels.iter().map(|s| to_tensor(&s.x)).collect();
    let reference = tch::Tensor::f_cat(&refs, 0)?;
    let labels: Vec<usize> = with_labels
        .iter()
        .flat_map(|s| s.y.iter().copied())
        .collect();
    if o.k > labels.len() {
        return Err(ExperimentError::Invalid(format!(
            "--k {}: more neighbours than the {} labelled reference frames",
            o.k,
            labels.len()
        )));
    }
    Ok(labels_only(
        test.iter()
            .map(|s| m2v_train::knn::knn_predict(&reference, &labels, &to_tensor(&s.x), o.k))
            .collect::<Result<_, _>>()?,
    ))
}

/// The biLSTM trained on the labelled trials, labelling each test trial (offline, or
/// online with `o.rnn_look_ahead`).
fn rnn_fit_predict(
    train: &[Seq],
    labelled: &[bool],
    test: &[Seq],
    classes: &ClassMap,
    o: &SeqOptions,
) -> Result<Vec<Predicted>> {
    let seqs: Vec<TrialSeq> = train
        .iter()
        .zip(labelled)
        .map(|(s, l)| trial_seq(s, *l))
        .collect();
    let targets: Targets<'_> = seqs
        .iter()
        .filter(|s| s.labelled)
        .map(|s| (s, s.truth.iter().map(|c| Some(*c)).collect()))
        .collect();
    let seg = train_segmenter(
        &targets,
        classes.len(),
        &o.rnn,
        o.seed,
        &indicatif::ProgressBar::hidden(),
    )?;
    test.iter()
        .map(|s| {
            let x = to_tensor(&s.x);
            let labels = match o.rnn_look_ahead {
                None => label_offline(&seg, &x)?,
                Some(l) => label_online(&seg, &x, l)?,
            };
            Ok(Predicted::from_frames(labels))
        })
        .collect::<Result<_>>()
}

/// Per-column standardisation (mean 0, variance 1 over the fitted rows; a constant
/// column is only centred).
struct Standardise {
    mean: Vec<f64>,
    scale: Vec<f64>,
}

impl Standardise {
    fn fit<'a>(xs: impl Iterator<Item = &'a DMatrix<f64>> + Clone) -> Self {
        let d = xs.clone().next().map_or(0, |x| x.ncols());
        let n: usize = xs.clone().map(|x| x.nrows()).sum();
        let mut mean = vec![0.0; d];
        for x in xs.clone() {
            for (j, m) in mean.iter_mut().enumerate() {
                *m += x.column(j).sum();
            }
        }
        mean.iter_mut().for_each(|m| *m /= n.max(1) as f64);
        let mut var = vec![0.0; d];
        for x in xs {
            for (j, v) in var.iter_mut().enumerate() {
                *v += x
                    .column(j)
                    .iter()
                    .map(|a| (a - mean[j]).powi(2))
                    .sum::<f64>();
            }
        }
        let scale = var
            .iter()
            .map(|v| {
                let s = (v / n.max(1) as f64).sqrt();
                if s > 1e-12 && s.is_finite() {
                    1.0 / s
                } else {
                    1.0
                }
            })
            .collect();
        Self { mean, scale }
    }

    fn apply(&self, x: &DMatrix<f64>) -> DMatrix<f64> {
        DMatrix::from_fn(x.nrows(), x.ncols(), |i, j| {
            (x[(i, j)] - self.mean[j]) * self.scale[j]
        })
    }
}

/// The last HMM fitted through it, with the key of its data and settings: the HMM the HMM
/// and HSMM columns start from (the HSMM column of an experiment follows its HMM column on
/// the same embedding; EM is deterministic, so reuse changes nothing). One per run, owned
/// by its caller and passed to [`fit_predict`].
#[derive(Debug, Default)]
pub struct HmmCache {
    last: Option<(u64, GaussianHmm)>,
}

impl HmmCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The HMM of `xs` and `o`'s states, iterations and seed: fitted by EM, or the one
    /// this cache fitted last on the same data and settings.
    pub fn fitted(&mut self, xs: &[DMatrix<f64>], o: &SeqOptions) -> &GaussianHmm {
        use std::hash::{Hash as _, Hasher as _};
        let mut hasher = std::collections::hash_map::DefaultHasher::new();
        (o.states, o.iters, o.seed).hash(&mut hasher);
        for x in xs {
            (x.nrows(), x.ncols()).hash(&mut hasher);
            x.iter().for_each(|v| v.to_bits().hash(&mut hasher));
        }
        let key = hasher.finish();
        if self.last.as_ref().is_some_and(|(k, _)| *k != key) {
            self.last = None;
        }
        let (_, h) = self.last.get_or_insert_with(|| {
            let mut h = GaussianHmm::init(xs, o.states, o.seed);
            let hist = h.fit(xs, o.iters, 1e-3);
            log::info!(
                "HMM: {} EM steps, log-likelihood {:?}",
                hist.len(),
                hist.last()
            );
            (key, h)
        });
        h
    }
}

/// An `(N, D)` f32 tensor of the rows.
pub fn to_tensor(m: &DMatrix<f64>) -> tch::Tensor {
    let v: Vec<f32> = (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)] as f32))
        .collect();
    tch::Tensor::from_slice(&v).reshape([m.nrows() as i64, m.ncols() as i64])
}

/// A trial as the biLSTM trains on it: the one view in every slot.
fn trial_seq(s: &Seq, labelled: bool) -> TrialSeq {
    let x = to_tensor(&s.x);
    TrialSeq {
        trial: s.name.clone(),
        user: s.name.chars().nth("Suturing_".len()).unwrap_or('?'),
        views: [x.shallow_clone(), x.shallow_clone(), x],
        truth: s.y.clone(),
        labelled,
        poses: vec![[[0.0; 8]; 2]; s.y.len()],
        source: s.frames.clone(),
    }
}

/// Writes `test`'s predictions into a new directory `out`.
pub fn write_predictions(
    out: &Path,
    test: &[Seq],
    predictions: &[Predicted],
    classes: &ClassMap,
) -> Result<()> {
    std::fs::create_dir_all(out).at(out)?;
    for (s, p) in test.iter().zip(predictions) {
        write_csv(&out.join(format!("{}.csv", s.name)), s, p, classes)?;
    }
    Ok(())
}

/// What [`fit_predict_write`] did.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Training trials fitted on.
    pub train_trials: usize,
    /// Test trials labelled (one CSV each).
    pub test_trials: usize,
    /// Test frames labelled.
    pub frames: usize,
    /// Frame accuracy over the test frames.
    pub accuracy: f64,
    /// Seconds from the fit's start to the last CSV written.
    pub seconds: f64,
}

/// `kind` trained on the paper split's training trials of `embed` (every one labelled,
/// labels from `root`'s transcriptions), its labels of the test trials written as CSVs
/// into `out`, which must not exist (`m2v seqmodel`).
pub fn fit_predict_write(
    kind: Kind,
    embed: &Path,
    root: &Path,
    out: &Path,
    o: &SeqOptions,
) -> Result<Summary> {
    let ds = Dataset::open(root, "Suturing")?;
    let classes = ClassMap::suturing();
    let (train, test) = load_split(embed, &ds, &classes, m2v_model::config::Split::Paper)?;
    if out.exists() {
        return Err(ExperimentError::Invalid(format!(
            "{}: already exists (refusing to overwrite)",
            out.display()
        )));
    }
    let t0 = std::time::Instant::now();
    let predictions = fit_predict(
        kind,
        &train,
        &vec![true; train.len()],
        &test,
        &classes,
        o,
        &mut HmmCache::new(),
    )?;
    write_predictions(out, &test, &predictions, &classes)?;
    let right: usize = test
        .iter()
        .zip(&predictions)
        .map(|(s, p)| s.y.iter().zip(&p.labels).filter(|(a, b)| a == b).count())
        .sum();
    let frames: usize = test.iter().map(|s| s.y.len()).sum();
    Ok(Summary {
        train_trials: train.len(),
        test_trials: test.len(),
        frames,
        accuracy: right as f64 / frames.max(1) as f64,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
/// The sequence models' settings at each size.
pub fn seq_options(quick: bool, seed: u64) -> SeqOptions {
    if quick {
        SeqOptions {
            states: 30,
            iters: 20,
            hsmm_iters: 5,
            max_duration: 45,
            epochs: 30,
            k: 1,
            // the library's recipe (1000 steps of 64 windows, input noise 0.2): 400 steps
            // of 32 without noise gave 0.4-1.9 points less on each of 4 seeds (RESULTS.md);
            // Table I scores the offline policy, and its cells were measured without the
            // causal weight (which is for the online policy)
            rnn: m2v_model::config::SegmenterConfig {
                causal_weight: 0.0,
                ..m2v_model::config::SegmenterConfig::default()
            },
            rnn_look_ahead: None,
            seed,
        }
    } else {
        SeqOptions {
            states: 30,
            iters: 100,
            hsmm_iters: 20,
            max_duration: 60,
            epochs: 30,
            k: 1,
            rnn: m2v_model::config::SegmenterConfig {
                causal_weight: 0.0,
                ..m2v_model::config::SegmenterConfig::default()
            },
            rnn_look_ahead: None,
            seed,
        }
    }
}
