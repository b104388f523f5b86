//! The training configuration: one TOML file (`m2v train --config FILE`), every key
//! optional, unknown keys refused. [`DEFAULT_CONFIG_TOML`] is the commented default
//! that `m2v train --show-default-config` prints; a test checks it parses to
//! [`EmbedConfig::default`].

use crate::error::{ModelError, Result};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// An image size `WxH` (written as the string `"160x120"` in TOML).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Size {
    /// A size.
    pub const fn new(width: u32, height: u32) -> Self {
        Self { width, height }
    }
}

impl std::str::FromStr for Size {
    type Err = BadValue;
    fn from_str(s: &str) -> std::result::Result<Self, BadValue> {
        let (w, h) = s
            .split_once('x')
            .ok_or_else(|| BadValue::new(s, "expected WxH, e.g. 160x120"))?;
        let w: u32 = w.parse().map_err(|_| BadValue::new(s, "bad width"))?;
        let h: u32 = h.parse().map_err(|_| BadValue::new(s, "bad height"))?;
        if !(16..=4096).contains(&w) || !(16..=4096).contains(&h) || w % 2 == 1 || h % 2 == 1 {
            return Err(BadValue::new(s, "width and height must be even, 16..4096"));
        }
        Ok(Self::new(w, h))
    }
}

impl std::fmt::Display for Size {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

impl Serialize for Size {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for Size {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// The backbone under the paper's head.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Backbone {
    /// A five-block CNN to stride 8, sized for 2-core CPUs.
    Small,
    /// torchvision's Inception-v3 up to Mixed_5d (the paper's).
    InceptionV3,
}

impl Backbone {
    /// The name used on the command line and in `model.toml`.
    pub fn name(self) -> &'static str {
        match self {
            Backbone::Small => "small",
            Backbone::InceptionV3 => "inception-v3",
        }
    }
}

impl std::str::FromStr for Backbone {
    type Err = BadValue;
    fn from_str(s: &str) -> std::result::Result<Self, BadValue> {
        match s {
            "small" => Ok(Backbone::Small),
            "inception-v3" => Ok(Backbone::InceptionV3),
            _ => Err(BadValue::new(s, "expected small or inception-v3")),
        }
    }
}

/// Which way the LSTM reads: both (the paper's biLSTM, over windows) or forward only
/// (streaming, state carried across frames).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Direction {
    /// The paper's biLSTM.
    #[default]
    Bidirectional,
    /// A unidirectional LSTM, stepped frame by frame.
    Forward,
}

impl Direction {
    /// The name used in configurations and `model.toml`.
    pub fn name(self) -> &'static str {
        match self {
            Direction::Bidirectional => "bidirectional",
            Direction::Forward => "forward",
        }
    }
}

impl std::str::FromStr for Direction {
    type Err = BadValue;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        match s {
            "bidirectional" => Ok(Direction::Bidirectional),
            "forward" => Ok(Direction::Forward),
            _ => Err(BadValue::new(s, "expected bidirectional or forward")),
        }
    }
}

/// What a training run scores (`[data] holdout`; docs/contracts.md, "Splits").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Holdout {
    /// The final run: fit on every training trial (validation part included), score the
    /// test trials once, at the end.
    #[default]
    Test,
    /// A recipe choice: fit on the training trials outside the validation part and score
    /// the validation part; the test trials are not opened.
    Validation,
}

impl Holdout {
    /// The name used in `model.toml`, reports and messages.
    pub fn name(self) -> &'static str {
        match self {
            Holdout::Test => "test",
            Holdout::Validation => "validation",
        }
    }
}

impl std::str::FromStr for Holdout {
    type Err = BadValue;
    fn from_str(s: &str) -> std::result::Result<Self, BadValue> {
        match s {
            "test" => Ok(Holdout::Test),
            "validation" => Ok(Holdout::Validation),
            _ => Err(BadValue::new(s, "expected test or validation")),
        }
    }
}

/// The metric-learning loss (paper Sec. III-A and Table I's rows).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LossKind {
    /// Triplet loss on surgeme labels (Motion2Vec).
    Triplet,
    /// N-pairs loss on surgeme labels.
    Npairs,
    /// Single-view time-contrastive loss (no labels).
    Svtcn,
    /// Temporal cycle consistency, regression variant (no labels).
    Tcc,
    /// Triplet + weighted svTCN (M2V-T).
    M2vT,
}

impl LossKind {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            LossKind::Triplet => "triplet",
            LossKind::Npairs => "npairs",
            LossKind::Svtcn => "svtcn",
            LossKind::Tcc => "tcc",
            LossKind::M2vT => "m2v-t",
        }
    }

    /// Whether the loss reads surgeme labels.
    pub fn needs_labels(self) -> bool {
        matches!(self, LossKind::Triplet | LossKind::Npairs | LossKind::M2vT)
    }
}

impl std::str::FromStr for LossKind {
    type Err = BadValue;
    fn from_str(s: &str) -> std::result::Result<Self, BadValue> {
        [
            LossKind::Triplet,
            LossKind::Npairs,
            LossKind::Svtcn,
            LossKind::Tcc,
            LossKind::M2vT,
        ]
        .into_iter()
        .find(|k| k.name() == s)
        .ok_or_else(|| BadValue::new(s, "expected triplet, npairs, svtcn, tcc or m2v-t"))
    }
}

/// How triplet negatives are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mining {
    /// A random negative (the paper's).
    Random,
    /// The closest negative farther than the positive (FaceNet's semi-hard), else the farthest.
    SemiHard,
}

/// Which training trials carry labels: all of them, a count, or a fraction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Labelled {
    /// Every training trial.
    All,
    /// This many trials.
    Count(usize),
    /// This fraction of the trials (0 < f < 1), rounded, at least one.
    Fraction(f64),
}

impl Labelled {
    /// How many of `n` trials are labelled.
    pub fn count(self, n: usize) -> usize {
        match self {
            Labelled::All => n,
            Labelled::Count(k) => k.min(n),
            Labelled::Fraction(f) => ((f * n as f64).round() as usize).clamp(1, n),
        }
    }
}

impl std::str::FromStr for Labelled {
    type Err = BadValue;
    fn from_str(s: &str) -> std::result::Result<Self, BadValue> {
        if s == "all" {
            return Ok(Labelled::All);
        }
        if let Ok(k) = s.parse::<usize>() {
            return if k == 0 {
                Err(BadValue::new(
                    s,
                    "0 labelled trials: at least one trial must carry labels",
                ))
            } else {
                Ok(Labelled::Count(k))
            };
        }
        match s.parse::<f64>() {
            Ok(f) if f > 0.0 && f < 1.0 => Ok(Labelled::Fraction(f)),
            Ok(1.0) => Ok(Labelled::All),
            _ => Err(BadValue::new(
                s,
                "expected all, a trial count >= 1, or a fraction in (0, 1]",
            )),
        }
    }
}

impl std::fmt::Display for Labelled {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Labelled::All => write!(f, "all"),
            Labelled::Count(k) => write!(f, "{k}"),
            Labelled::Fraction(x) => write!(f, "{x}"),
        }
    }
}

impl Serialize for Labelled {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for Labelled {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// The whole configuration of `m2v train --stage embed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct EmbedConfig {
    /// Which data, at which rate and size.
    pub data: DataConfig,
    /// The network.
    pub model: ModelConfig,
    /// The metric loss.
    pub loss: LossConfig,
    /// The optimiser and schedule.
    pub train: TrainConfig,
    /// Train-time augmentation.
    pub augment: AugmentConfig,
    /// The biLSTM segmenter stage.
    pub segmenter: SegmenterConfig,
    /// The semi-supervised rounds.
    pub semi: SemiConfig,
    /// The pose stage.
    pub pose: PoseConfig,
}

/// `[segmenter]` (paper Sec. III-B, IV-B).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmenterConfig {
    /// LSTM hidden units per direction (the paper: 256).
    pub hidden: i64,
    /// Window in frames (the paper: 64, 21.3 s at 3 fps).
    pub window: usize,
    /// Windows per batch (the paper: 64).
    pub batch: usize,
    /// Optimiser steps (ours: 1000; with the input noise, 1500 gave about a point less on
    /// both embeddings tried, RESULTS.md).
    pub steps: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// Standard deviation of Gaussian noise added to each embedding coordinate of the
    /// training windows (the embeddings are unit vectors; their coordinates spread by
    /// about 0.18); 0 = none. The training trials' embeddings come from the network that
    /// was fitted on them, so they are cleaner than any test trial's: the noise keeps the
    /// biLSTM from trusting them more than test embeddings deserve. Our recipe: 0.2 with
    /// 1000 steps, which beat 400 steps of 32 windows without noise on each of Table I's 4
    /// seeds, by 0.4-1.9 points (RESULTS.md); the paper's ([`EmbedConfig::paper`]) has none.
    pub input_noise: f64,
    /// Extra weight of the loss at each training window's last frame, the position the
    /// online causal policy (look-ahead 0, the segmenter node's default) reads, where the
    /// backward LSTM has seen one frame: loss = mean over the window's frames +
    /// `causal_weight` x the last frames' mean; 0 = none (the paper's). Ours: 1.0, which
    /// raised online causal accuracy on each of 3 seeds by 0.5-0.8 points (shipped
    /// model's embedding, RESULTS.md) and moved the offline policy's by +0.3 to -0.9.
    pub causal_weight: f64,
    /// `bidirectional` (the paper's biLSTM over windows) or `forward` (a streaming LSTM,
    /// its state carried across frames: one step per label, causal only; train it with
    /// a `window` longer than the longest trial, e.g. 512 at 3 fps, so that every
    /// training window starts at frame 0 as the stream does).
    pub direction: Direction,
}

impl Default for SegmenterConfig {
    fn default() -> Self {
        Self {
            hidden: 256,
            window: 64,
            batch: 64,
            steps: 1000,
            lr: 1e-3,
            input_noise: 0.2,
            causal_weight: 1.0,
            direction: Direction::Bidirectional,
        }
    }
}

/// `[semi]` (paper Sec. III-C).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SemiConfig {
    /// Most rounds of pseudo-labelling and retraining.
    pub max_rounds: usize,
    /// Stop when fewer than this fraction of pseudo-labels change in a round.
    pub tolerance: f64,
    /// Pseudo-labelled frames kept per surgeme: the most confident.
    pub top_k: usize,
    /// Embedding epochs per round (fine-tuning the previous round's embedding); 0 keeps
    /// the embedding, so that a round only pseudo-labels and retrains the segmenter on
    /// them (self-training of the biLSTM alone; needs `segmenter_pseudo`).
    pub epochs: usize,
    /// Also train each round's segmenter on the kept pseudo-labels of the unlabelled
    /// trials (self-training). The paper trains it on the labelled trials only (false).
    pub segmenter_pseudo: bool,
    /// Keep a pseudo-label only where the segmenter's probability of it is at least this
    /// (within the `top_k` per surgeme); 0 = the top-k alone (the paper's).
    pub min_confidence: f64,
}

impl Default for SemiConfig {
    fn default() -> Self {
        Self {
            max_rounds: 3,
            tolerance: 0.02,
            top_k: 300,
            epochs: 6,
            segmenter_pseudo: false,
            min_confidence: 0.0,
        }
    }
}

/// `[pose]` (paper Sec. III-D).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoseConfig {
    /// One network per surgeon (M2V-per) instead of one for all (M2V-all).
    pub per_surgeon: bool,
    /// Variance of Gaussian noise on the normalised input images (the paper: 0.15); 0 = none.
    pub noise_variance: f64,
    /// Noisy passes over the training frames when noise is on.
    pub noise_passes: usize,
    /// Optimiser steps.
    pub steps: usize,
    /// Frames per batch.
    pub batch: usize,
    /// Adam learning rate.
    pub lr: f64,
}

impl Default for PoseConfig {
    fn default() -> Self {
        Self {
            per_surgeon: false,
            noise_variance: 0.0,
            noise_passes: 3,
            steps: 3000,
            batch: 256,
            lr: 1e-3,
        }
    }
}

/// `[data]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DataConfig {
    /// `paper`, `loso:K` (SuperTrialOut fold K) or `louo:K` (UserOut fold K).
    pub split: String,
    /// Training trials that carry labels: `all`, a count, or a fraction.
    pub labelled: Labelled,
    /// Frame rate the model sees (the paper: 3 fps).
    pub fps: f64,
    /// Where frame caches are kept (default: `$M2V_CACHE/frames/...`).
    pub cache_dir: Option<PathBuf>,
    /// Validation frames scored by 1-NN after each epoch (never test frames).
    pub eval_frames: usize,
    /// Training frames they are compared with.
    pub eval_reference_frames: usize,
    /// `"k/K"`: a cross-fitted member's embedding (`m2v train --crossfit K`) trains on the
    /// training trials outside fold k of K, the folds by trial number
    /// ([`crossfit_fold`]); the later stages use every training trial. None: every one.
    pub crossfit: Option<String>,
    /// `test` (the final run: every training trial, test scored once at the end) or
    /// `validation` (a recipe choice: the validation part held out and scored).
    pub holdout: Holdout,
}

impl Default for DataConfig {
    fn default() -> Self {
        Self {
            split: "paper".into(),
            labelled: Labelled::All,
            fps: 3.0,
            cache_dir: None,
            eval_frames: 512,
            eval_reference_frames: 4096,
            crossfit: None,
            holdout: Holdout::Test,
        }
    }
}

/// `[model]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// `small` or `inception-v3`.
    pub backbone: Backbone,
    /// Input size `WxH` (the paper: 320x240 for Inception).
    pub size: Size,
    /// Backbone weights (safetensors by torchvision parameter name); none = from scratch.
    pub weights: Option<PathBuf>,
    /// Embedding dimension (the paper: 32).
    pub embedding_dim: i64,
    /// Depth of the head's two 3x3 convolutions (the paper: 512).
    pub head_channels: i64,
    /// Width of the head's fully connected layer (the paper: 2048).
    pub head_fc: i64,
    /// Channels of the small backbone's five blocks.
    pub small_channels: [i64; 5],
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            backbone: Backbone::Small,
            size: Size::new(160, 120),
            weights: None,
            embedding_dim: 32,
            head_channels: 512,
            head_fc: 2048,
            small_channels: [32, 64, 64, 128, 128],
        }
    }
}

/// `[loss]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LossConfig {
    /// `triplet`, `npairs`, `svtcn`, `tcc` or `m2v-t`.
    pub kind: LossKind,
    /// Triplet margin (the paper: 0.2).
    pub margin: f64,
    /// `random` (the paper) or `semi-hard` negatives.
    pub mining: Mining,
    /// Classes in a triplet / N-pairs batch.
    pub classes_per_batch: usize,
    /// svTCN: positives within this many seconds of the anchor.
    pub tcn_positive_s: f64,
    /// svTCN: negatives beyond this many seconds.
    pub tcn_negative_s: f64,
    /// M2V-T: weight of the svTCN term.
    pub m2vt_weight: f64,
    /// TCC: softmax temperature.
    pub tcc_temperature: f64,
    /// TCC: weight of the log-variance term.
    pub tcc_variance_lambda: f64,
    /// TCC: frames per video in a batch.
    pub tcc_frames: usize,
    /// Use the other camera at the same instant as an extra positive (multi-view TCN style).
    pub multi_view: bool,
}

impl Default for LossConfig {
    fn default() -> Self {
        Self {
            kind: LossKind::Triplet,
            margin: 0.2,
            mining: Mining::Random,
            classes_per_batch: 8,
            tcn_positive_s: 2.0,
            tcn_negative_s: 4.0,
            m2vt_weight: 1.0,
            tcc_temperature: 0.1,
            tcc_variance_lambda: 0.001,
            tcc_frames: 32,
            multi_view: false,
        }
    }
}

/// `[train]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Passes over the schedule.
    pub epochs: usize,
    /// Frames per batch (the paper: 128).
    pub batch: usize,
    /// Batches per epoch; 0 = training frames / batch.
    pub steps_per_epoch: usize,
    /// Peak learning rate of AdamW (cosine schedule to 0).
    pub lr: f64,
    /// Decoupled weight decay.
    pub weight_decay: f64,
    /// Seed of the initialisation, sampling and augmentation.
    pub seed: u64,
    /// libtorch threads; 0 = libtorch's default.
    pub threads: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            epochs: 20,
            batch: 128,
            steps_per_epoch: 0,
            lr: 1e-3,
            weight_decay: 1e-4,
            seed: 0,
            threads: 0,
        }
    }
}

/// `[augment]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AugmentConfig {
    /// Augment training batches (never evaluation).
    pub enabled: bool,
    /// Random crops keep at least this fraction of each side, then scale back.
    pub crop_scale_min: f64,
    /// Brightness factor drawn from 1 +- this.
    pub brightness: f64,
    /// Contrast factor drawn from 1 +- this.
    pub contrast: f64,
    /// Saturation factor drawn from 1 +- this.
    pub saturation: f64,
    /// White balance: each colour channel's gain drawn from 1 +- this (0: off).
    pub white_balance: f64,
}

impl Default for AugmentConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            crop_scale_min: 0.8,
            brightness: 0.2,
            contrast: 0.2,
            saturation: 0.2,
            white_balance: 0.0,
        }
    }
}

/// The default configuration with every key and its meaning.
pub const DEFAULT_CONFIG_TOML: &str = r#"# m2v train --stage embed: every key, its default and its meaning.
# Every key is optional; unknown keys are an error. Command-line flags override the file.

[data]
split = "paper"              # paper | loso:K (SuperTrialOut fold K) | louo:K (UserOut fold K)
holdout = "test"             # test: fit on every training trial, score test once at the end | validation: hold the validation part out (each surgeon's highest training trial) and score it
labelled = "all"             # training trials carrying labels: all | a count N | a fraction in (0, 1]
fps = 3.0                    # frame rate the model sees (the paper: 3 fps)
# cache_dir = "/path"        # frame caches (default: $M2V_CACHE/frames/<root>/)
eval_frames = 512            # validation frames scored by 1-NN after every epoch (never test)
eval_reference_frames = 4096 # training frames they are compared with (those of other trials)
# crossfit = "1/2"           # the embedding trains outside fold k of K (trial number mod K = k mod K); m2v train --crossfit K sets it per member

[model]
backbone = "small"           # small | inception-v3 (the paper's: torchvision's, up to Mixed_5d)
size = "160x120"             # input WxH (the paper: 320x240 for inception-v3)
# weights = "/path.safetensors"  # backbone weights by torchvision name; none = train from scratch
embedding_dim = 32           # the paper: 32
head_channels = 512          # depth of the head's two 3x3 convolutions (the paper: 512)
head_fc = 2048               # fully connected layer after the spatial softmax (the paper: 2048)
small_channels = [32, 64, 64, 128, 128]  # the small backbone's five blocks (strides 2, 2, 1, 2, 1)

[loss]
kind = "triplet"             # triplet | npairs | svtcn | tcc | m2v-t
margin = 0.2                 # triplet margin (the paper: 0.2)
mining = "random"            # random (the paper) | semi-hard
classes_per_batch = 8        # surgemes per triplet / N-pairs batch (batch / classes frames each)
tcn_positive_s = 2.0         # svTCN positives within this many seconds (6 frames at 3 fps)
tcn_negative_s = 4.0         # svTCN negatives beyond this many seconds (12 frames at 3 fps)
m2vt_weight = 1.0            # M2V-T = triplet + weight x svTCN
tcc_temperature = 0.1        # TCC softmax temperature
tcc_variance_lambda = 0.001  # TCC weight of the log-variance term
tcc_frames = 32              # TCC frames per video in a batch
multi_view = false           # the other camera at the same instant is an extra positive

[train]
epochs = 20
batch = 128                  # frames per batch (the paper: 128)
steps_per_epoch = 0          # 0 = training frames / batch
lr = 0.001                   # AdamW peak learning rate, cosine schedule to 0
weight_decay = 0.0001        # decoupled weight decay
seed = 0                     # initialisation, sampling and augmentation
threads = 0                  # libtorch threads; 0 = libtorch's default

[augment]
enabled = true               # training only, never evaluation
crop_scale_min = 0.8         # random crop keeps at least this fraction of each side
brightness = 0.2             # factor in 1 +- this
contrast = 0.2
saturation = 0.2
white_balance = 0.0          # each colour channel's gain in 1 +- this (another light or camera); 0: off

[segmenter]                  # the biLSTM stage (m2v train --stage segmenter)
hidden = 256                 # LSTM units per direction (the paper: 256)
window = 64                  # frames per window (the paper: 64 = 21.3 s at 3 fps)
batch = 64                   # windows per batch (the paper: 64)
steps = 1000                 # Adam steps
lr = 0.001
input_noise = 0.2            # Gaussian noise (std per coordinate) on the training embeddings (the paper: 0)
causal_weight = 1.0          # extra loss weight on each window's last frame (online causal's); the paper: 0
direction = "bidirectional"  # bidirectional (the paper's, windows) | forward (streaming: state carried frame to frame, causal; use window = 512)

[semi]                       # the semi-supervised rounds (m2v train --stage semi)
max_rounds = 3               # most rounds of pseudo-labelling + retraining
tolerance = 0.02             # stop when fewer pseudo-labels than this fraction change
top_k = 300                  # pseudo-labelled frames kept per surgeme (the most confident)
epochs = 6                   # embedding epochs per round, from the previous round's weights (0: keep it)
segmenter_pseudo = false     # also train each round's segmenter on the kept pseudo-labels
min_confidence = 0.0         # keep a pseudo-label only at this probability or more (0: top_k alone)

[pose]                       # pose imitation (m2v train --stage pose)
per_surgeon = false          # one network per surgeon (M2V-per) or one for all (M2V-all)
noise_variance = 0.0         # Gaussian noise on the normalised images (the paper: 0.15)
noise_passes = 3             # noisy passes over the training frames when noise is on
steps = 3000                 # Adam steps
batch = 256
lr = 0.001
"#;

impl EmbedConfig {
    /// Parses a TOML configuration; `file` names it in errors.
    pub fn from_toml(text: &str, file: &str) -> Result<Self> {
        let c: Self = toml::from_str(text).map_err(|e| ModelError::Config {
            file: file.into(),
            detail: e.to_string(),
        })?;
        c.validate(file)?;
        Ok(c)
    }

    /// Reads and parses a TOML file.
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(crate::error::io_err(path))?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// The paper's size (Sec. IV-A, `configs/embed-paper-inception.toml`): Inception-v3 up
    /// to Mixed_5d at 320x240, two 512-deep convolutions, spatial softmax, FC 2048, 32-D;
    /// triplets with random negatives, batch 128, 30 epochs at 3e-4; the biLSTM 1500 steps
    /// on the embeddings as they are (no input noise, no causal weight). Meant for a GPU, with the ImageNet weights in
    /// `model.weights`.
    pub fn paper() -> Self {
        let mut c = Self::default();
        c.model.backbone = Backbone::InceptionV3;
        c.model.size = Size::new(320, 240);
        c.model.head_channels = 512;
        c.model.head_fc = 2048;
        c.loss.mining = Mining::Random;
        c.train.batch = 128;
        c.train.epochs = 30;
        c.train.lr = 3e-4;
        c.segmenter.steps = 1500;
        c.segmenter.input_noise = 0.0;
        c.segmenter.causal_weight = 0.0;
        c
    }

    /// The preset for our 2-core CPUs (`--quick`): the small backbone at 128x96 with a
    /// narrower head (128-deep convolutions, FC 512), semi-hard triplets, 12 epochs (on the
    /// default 4-stitch set, ~1,850 optimiser steps: what 24 epochs were on the 2-stitch set
    /// it replaced).
    pub fn quick() -> Self {
        let mut c = Self::default();
        c.model.size = Size::new(128, 96);
        c.model.head_channels = 128;
        c.model.head_fc = 512;
        c.loss.mining = Mining::SemiHard;
        c.train.epochs = 12;
        c
    }

    /// This configuration with `set`'s `(KEY, VALUE)` pairs written over it, each KEY a
    /// dotted path into the TOML tables (`loss.mining`, `augment.brightness`), then
    /// validated; `source` names the settings in errors (`--embed-set`). An unknown key
    /// or a value of the wrong type is refused by name, as in a config file.
    pub fn with_settings(&self, set: &[(String, toml::Value)], source: &str) -> Result<Self> {
        if set.is_empty() {
            return Ok(self.clone());
        }
        let bad = |detail: String| ModelError::Config {
            file: source.into(),
            detail,
        };
        let mut root = toml::Table::try_from(self).map_err(|e| bad(e.to_string()))?;
        for (key, value) in set {
            let parts: Vec<&str> = key.split('.').collect();
            if parts.iter().any(|p| p.is_empty()) {
                return Err(bad(format!(
                    "{key:?}: expected a dotted key such as loss.mining"
                )));
            }
            let (last, tables) = parts.split_last().unwrap_or((&"", &[]));
            let mut table = &mut root;
            for (i, part) in tables.iter().enumerate() {
                let entry = table
                    .entry(part.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                table = match entry {
                    toml::Value::Table(t) => t,
                    _ => {
                        return Err(bad(format!(
                            "{key}: {} is a value, not a table",
                            parts[..=i].join(".")
                        )));
                    }
                };
            }
            table.insert(last.to_string(), value.clone());
            // each key checked as it is set, so an error names the one at fault
            toml::Value::Table(root.clone())
                .try_into::<Self>()
                .map_err(|e: toml::de::Error| bad(format!("{key} = {value}: {}", e.message())))?;
        }
        let c = toml::Value::Table(root)
            .try_into::<Self>()
            .map_err(|e: toml::de::Error| bad(e.message().to_string()))?;
        c.validate(source)?;
        Ok(c)
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// Checks every value; `file` names the source in errors.
    pub fn validate(&self, file: &str) -> Result<()> {
        self.check_scalars(file)?;
        self.check_upper_bounds(file)?;
        self.check_batches(file)?;
        self.check_parts(file)
    }

    /// The loss, training and augmentation numbers: finite, positive where they must be.
    fn check_scalars(&self, file: &str) -> Result<()> {
        pos(file, "data.fps", self.data.fps)?;
        pos(file, "loss.margin", self.loss.margin)?;
        pos(file, "loss.tcn_positive_s", self.loss.tcn_positive_s)?;
        pos(file, "loss.tcn_negative_s", self.loss.tcn_negative_s)?;
        pos(file, "loss.tcc_temperature", self.loss.tcc_temperature)?;
        nonneg(
            file,
            "loss.tcc_variance_lambda",
            self.loss.tcc_variance_lambda,
        )?;
        nonneg(file, "loss.m2vt_weight", self.loss.m2vt_weight)?;
        pos(file, "train.lr", self.train.lr)?;
        nonneg(file, "train.weight_decay", self.train.weight_decay)?;
        nonneg(file, "augment.brightness", self.augment.brightness)?;
        nonneg(file, "augment.contrast", self.augment.contrast)?;
        nonneg(file, "augment.saturation", self.augment.saturation)?;
        nonneg(file, "augment.white_balance", self.augment.white_balance)?;
        if self.loss.tcn_negative_s <= self.loss.tcn_positive_s {
            return bad(
                file,
                format!(
                    "loss.tcn_negative_s = {} must exceed loss.tcn_positive_s = {}",
                    self.loss.tcn_negative_s, self.loss.tcn_positive_s
                ),
            );
        }
        if !(self.augment.crop_scale_min > 0.0 && self.augment.crop_scale_min <= 1.0) {
            return bad(
                file,
                format!(
                    "augment.crop_scale_min = {}: must be in (0, 1]",
                    self.augment.crop_scale_min
                ),
            );
        }
        if self.train.epochs == 0 {
            return bad(file, "train.epochs = 0: nothing to train".into());
        }
        Ok(())
    }

    /// What a run can do at all, checked before anything is allocated: input sizes,
    /// layer widths and counts.
    fn check_upper_bounds(&self, file: &str) -> Result<()> {
        at_most(
            file,
            "data.fps",
            self.data.fps,
            1000.0,
            "frames per second of video",
        )?;
        for (name, v) in [
            ("augment.brightness", self.augment.brightness),
            ("augment.contrast", self.augment.contrast),
            ("augment.saturation", self.augment.saturation),
            ("augment.white_balance", self.augment.white_balance),
        ] {
            at_most(
                file,
                name,
                v,
                1.0,
                "the factor 1 +- this must not turn negative",
            )?;
        }
        at_most(
            file,
            "segmenter.input_noise",
            self.segmenter.input_noise,
            1.0,
            "the embeddings are unit vectors",
        )?;
        let side = crate::limits::MAX_INPUT_SIDE;
        let (w, h) = (self.model.size.width, self.model.size.height);
        if !(crate::limits::MIN_INPUT_SIDE..=side).contains(&w)
            || !(crate::limits::MIN_INPUT_SIDE..=side).contains(&h)
        {
            return bad(
                file,
                format!(
                    "model.size = {w}x{h}: each side must be in {}..={side}",
                    crate::limits::MIN_INPUT_SIDE
                ),
            );
        }
        let width = crate::limits::MAX_WIDTH;
        for (name, v) in [
            ("model.embedding_dim", self.model.embedding_dim),
            ("model.head_channels", self.model.head_channels),
            ("model.head_fc", self.model.head_fc),
            ("segmenter.hidden", self.segmenter.hidden),
        ] {
            if v > width {
                return bad(file, format!("{name} = {v}: at most {width}"));
            }
        }
        for (name, v, max) in [
            ("train.epochs", self.train.epochs, 100_000),
            ("train.batch", self.train.batch, 65_536),
            (
                "train.steps_per_epoch",
                self.train.steps_per_epoch,
                10_000_000,
            ),
            ("train.threads", self.train.threads, 1024),
            ("data.eval_frames", self.data.eval_frames, 10_000_000),
            ("segmenter.window", self.segmenter.window, 100_000),
            ("segmenter.batch", self.segmenter.batch, 65_536),
            ("segmenter.steps", self.segmenter.steps, 10_000_000),
            ("pose.steps", self.pose.steps, 10_000_000),
            ("pose.batch", self.pose.batch, 65_536),
            ("pose.noise_passes", self.pose.noise_passes, 1000),
            ("semi.max_rounds", self.semi.max_rounds, 1000),
            ("semi.top_k", self.semi.top_k, 10_000_000),
            ("semi.epochs", self.semi.epochs, 100_000),
        ] {
            if v > max {
                return bad(file, format!("{name} = {v}: at most {max}"));
            }
        }
        Ok(())
    }

    /// The data's fold and held-out slice, and what one batch holds.
    fn check_batches(&self, file: &str) -> Result<()> {
        let (w, h) = (self.model.size.width, self.model.size.height);
        if let Some(c) = &self.data.crossfit
            && let Err(e) = parse_crossfit(c)
        {
            return bad(file, format!("data.crossfit = {c:?}: {}", e.expected));
        }
        if self.data.eval_frames == 0 {
            return bad(
                file,
                "data.eval_frames = 0: at least 1 (the validation 1-NN of every epoch)".into(),
            );
        }
        // one batch of float images must fit in memory (16 GiB, far beyond a CPU run)
        let batch_bytes = self.train.batch as u64 * u64::from(w) * u64::from(h) * 3 * 4;
        if batch_bytes > 16 << 30 {
            return bad(
                file,
                format!(
                    "train.batch = {} of {w}x{h} images is {:.1} GiB of input alone: at most 16 GiB",
                    self.train.batch,
                    batch_bytes as f64 / f64::from(1u32 << 30)
                ),
            );
        }
        if self.train.batch < 4 {
            return bad(
                file,
                format!("train.batch = {}: at least 4", self.train.batch),
            );
        }
        let class_batches = matches!(
            self.loss.kind,
            LossKind::Triplet | LossKind::Npairs | LossKind::M2vT
        );
        if class_batches
            && (self.loss.classes_per_batch < 2
                || self.loss.classes_per_batch > self.train.batch / 2)
        {
            return bad(
                file,
                format!(
                    "loss.classes_per_batch = {}: between 2 and batch / 2",
                    self.loss.classes_per_batch
                ),
            );
        }
        if self.loss.kind == LossKind::Tcc
            && (self.loss.tcc_frames < 2 || 2 * self.loss.tcc_frames > self.train.batch)
        {
            return bad(
                file,
                format!(
                    "loss.tcc_frames = {}: between 2 and batch / 2",
                    self.loss.tcc_frames
                ),
            );
        }
        if self.model.embedding_dim < 1 || self.model.head_channels < 1 || self.model.head_fc < 1 {
            return bad(
                file,
                "model.embedding_dim, head_channels and head_fc must be >= 1".into(),
            );
        }
        if self.model.small_channels.iter().any(|&c| c < 1) {
            return bad(file, "model.small_channels must be >= 1".into());
        }
        Ok(())
    }

    /// The segmenter's, pose network's and semi-supervision's settings, and the split.
    fn check_parts(&self, file: &str) -> Result<()> {
        pos(file, "segmenter.lr", self.segmenter.lr)?;
        nonneg(file, "segmenter.input_noise", self.segmenter.input_noise)?;
        nonneg(
            file,
            "segmenter.causal_weight",
            self.segmenter.causal_weight,
        )?;
        pos(file, "pose.lr", self.pose.lr)?;
        nonneg(file, "pose.noise_variance", self.pose.noise_variance)?;
        nonneg(file, "semi.tolerance", self.semi.tolerance)?;
        if self.segmenter.hidden < 1
            || self.segmenter.window < 2
            || self.segmenter.batch < 1
            || self.segmenter.steps < 1
        {
            return bad(
                file,
                "segmenter.hidden, batch, steps must be >= 1 and window >= 2".into(),
            );
        }
        if self.pose.steps < 1 || self.pose.batch < 1 || self.pose.noise_passes < 1 {
            return bad(
                file,
                "pose.steps, batch and noise_passes must be >= 1".into(),
            );
        }
        if self.semi.max_rounds < 1 || self.semi.top_k < 1 {
            return bad(file, "semi.max_rounds and top_k must be >= 1".into());
        }
        if self.semi.epochs == 0 && !self.semi.segmenter_pseudo {
            return bad(file, "semi.epochs = 0 keeps the embedding, and with semi.segmenter_pseudo = false the segmenter would retrain on the same labels each round: set segmenter_pseudo = true, or epochs >= 1".into());
        }
        let c = self.semi.min_confidence;
        if !(0.0..=1.0).contains(&c) {
            return bad(
                file,
                format!("semi.min_confidence = {c}: a probability, between 0 and 1"),
            );
        }
        parse_split(&self.data.split).map_err(|e| ModelError::Config {
            file: file.into(),
            detail: format!("split {e}"),
        })?;
        Ok(())
    }
}

/// A [`ModelError::Config`] about `file`.
fn bad<T>(file: &str, detail: String) -> Result<T> {
    Err(ModelError::Config {
        file: file.into(),
        detail,
    })
}

/// `v` must be finite and > 0.
fn pos(file: &str, name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        bad(file, format!("{name} = {v}: must be a finite number > 0"))
    }
}

/// `v` must be finite and >= 0.
fn nonneg(file: &str, name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        bad(file, format!("{name} = {v}: must be a finite number >= 0"))
    }
}

/// `v` must be at most `max` (`why` says why).
fn at_most(file: &str, name: &str, v: f64, max: f64, why: &str) -> Result<()> {
    if v <= max {
        Ok(())
    } else {
        bad(file, format!("{name} = {v}: must be at most {max} ({why})"))
    }
}

/// A train/test split of a JIGSAWS root.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    /// The paper's: one trial per surgeon held out.
    Paper,
    /// `Experimental_setup` SuperTrialOut fold (1..=5).
    Loso(usize),
    /// `Experimental_setup` UserOut fold (1..=8).
    Louo(usize),
}

impl Split {
    /// `paper`, `loso:K` or `louo:K`: what [`parse_split`] reads (the `[data] split` string).
    pub fn name(self) -> String {
        match self {
            Split::Paper => "paper".into(),
            Split::Loso(k) => format!("loso:{k}"),
            Split::Louo(k) => format!("louo:{k}"),
        }
    }
}

/// A value (a flag's, or a configuration string's) that is not what it must be.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{value:?}: {expected}")]
pub struct BadValue {
    /// What was given.
    pub value: String,
    /// What it must be.
    pub expected: String,
}

impl BadValue {
    /// `value` is not `expected`.
    pub fn new(value: &str, expected: impl Into<String>) -> Self {
        Self {
            value: value.to_owned(),
            expected: expected.into(),
        }
    }
}

/// Parses `paper`, `loso:K` or `louo:K`.
pub fn parse_split(s: &str) -> std::result::Result<Split, BadValue> {
    if s == "paper" {
        return Ok(Split::Paper);
    }
    let bad = |expected: String| BadValue {
        value: s.to_owned(),
        expected,
    };
    let fold = |k: &str, max: usize, name: &str| -> std::result::Result<usize, BadValue> {
        match k.parse::<usize>() {
            Ok(k) if (1..=max).contains(&k) => Ok(k),
            _ => Err(bad(format!("{name} folds are 1..={max}"))),
        }
    };
    if let Some(k) = s.strip_prefix("loso:") {
        return Ok(Split::Loso(fold(k, 5, "loso")?));
    }
    if let Some(k) = s.strip_prefix("louo:") {
        return Ok(Split::Louo(fold(k, 8, "louo")?));
    }
    Err(bad("expected paper, loso:K or louo:K".into()))
}

/// The most folds `m2v train --crossfit` splits the training trials into.
pub const MAX_CROSSFIT_FOLDS: usize = 16;

/// Reads `data.crossfit`, `"k/K"`: fold k (1-based) of K (2..=[`MAX_CROSSFIT_FOLDS`]).
pub fn parse_crossfit(s: &str) -> std::result::Result<(usize, usize), BadValue> {
    let expected = BadValue {
        value: s.to_owned(),
        expected: format!("expected k/K, a fold k in 1..=K of K in 2..={MAX_CROSSFIT_FOLDS}"),
    };
    let (k, n) = s.split_once('/').ok_or_else(|| expected.clone())?;
    let (Ok(k), Ok(n)) = (k.trim().parse::<usize>(), n.trim().parse::<usize>()) else {
        return Err(expected);
    };
    if !(2..=MAX_CROSSFIT_FOLDS).contains(&n) || !(1..=n).contains(&k) {
        return Err(expected);
    }
    Ok((k, n))
}

/// The fold (1..=`folds`) of JIGSAWS trial number `number` (1..5): `number mod folds`,
/// with 0 read as `folds`. With 2 folds, fold 1 holds each surgeon's 001, 003 and 005,
/// fold 2 their 002 and 004; with 4, fold k holds the 00k (and fold 1 also the 005).
pub fn crossfit_fold(number: u32, folds: usize) -> usize {
    match number as usize % folds {
        0 => folds,
        k => k,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossfit_folds_are_read_and_refused_by_value() {
        assert_eq!(parse_crossfit("1/2"), Ok((1, 2)));
        assert_eq!(parse_crossfit(" 4 / 4"), Ok((4, 4)));
        for bad in ["0/2", "3/2", "1/1", "1/17", "1", "a/b", "1/2/3", ""] {
            assert!(parse_crossfit(bad).is_err(), "{bad}");
        }
        let folds: Vec<usize> = (1..=5).map(|n| crossfit_fold(n, 2)).collect();
        assert_eq!(folds, [1, 2, 1, 2, 1]);
        let folds: Vec<usize> = (1..=5).map(|n| crossfit_fold(n, 4)).collect();
        assert_eq!(folds, [1, 2, 3, 4, 1]);
        let e = EmbedConfig::from_toml("[data]\ncrossfit = \"3/2\"\n", "c.toml").unwrap_err();
        assert!(e.to_string().contains("data.crossfit"), "{e}");
    }

    #[test]
    fn the_commented_default_is_the_default() {
        let c = EmbedConfig::from_toml(DEFAULT_CONFIG_TOML, "default").unwrap_or_else(|e| {
            panic!("{e}");
        });
        assert_eq!(c, EmbedConfig::default());
    }

    #[test]
    fn settings_write_over_the_config_and_are_refused_by_key() {
        let set = |k: &str, v: toml::Value| vec![(k.to_string(), v)];
        let q = EmbedConfig::quick();
        let c = q
            .with_settings(&set("loss.mining", "random".into()), "--embed-set")
            .unwrap();
        assert_eq!(c.loss.mining, Mining::Random);
        assert_eq!(
            EmbedConfig {
                loss: q.loss.clone(),
                ..c
            },
            q
        );
        let c = q
            .with_settings(&set("augment.brightness", 0.4.into()), "--embed-set")
            .unwrap();
        assert_eq!(c.augment.brightness, 0.4);
        let c = q
            .with_settings(&set("model.size", "160x120".into()), "--embed-set")
            .unwrap();
        assert_eq!(c.model.size, Size::new(160, 120));
        for (k, v, says) in [
            ("loss.minning", toml::Value::from("random"), "minning"),
            ("loss.mining", "hardest".into(), "loss.mining"),
            ("model.head_fc", "wide".into(), "model.head_fc"),
            ("augment.brightness", 5.0.into(), "augment.brightness"),
            (
                "loss.mining.kind",
                "random".into(),
                "loss.mining is a value",
            ),
            ("loss..mining", "random".into(), "dotted key"),
        ] {
            let e = q
                .with_settings(&set(k, v), "--embed-set")
                .unwrap_err()
                .to_string();
            assert!(e.contains("--embed-set") && e.contains(says), "{k}: {e}");
        }
    }

    #[test]
    fn split_names_parse_back() {
        for s in [Split::Paper, Split::Loso(3), Split::Louo(8)] {
            assert_eq!(parse_split(&s.name()), Ok(s));
        }
    }

    #[test]
    fn the_paper_preset_is_the_shipped_paper_config() {
        let text = include_str!("../../../configs/embed-paper-inception.toml");
        let c = EmbedConfig::from_toml(text, "configs/embed-paper-inception.toml")
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c, EmbedConfig::paper());
    }

    #[test]
    fn unknown_keys_and_bad_values_are_refused_with_their_name() {
        let e = EmbedConfig::from_toml("[train]\nepoch = 3\n", "c.toml").unwrap_err();
        assert!(e.to_string().contains("epoch"), "{e}");
        let e = EmbedConfig::from_toml("[loss]\nmargin = -1.0\n", "c.toml").unwrap_err();
        assert!(e.to_string().contains("loss.margin"), "{e}");
        let e = EmbedConfig::from_toml("[model]\nsize = \"7x5\"\n", "c.toml").unwrap_err();
        assert!(e.to_string().contains("7x5"), "{e}");
        let e = EmbedConfig::from_toml("[data]\nlabelled = \"0\"\n", "c.toml").unwrap_err();
        assert!(e.to_string().contains("at least one"), "{e}");
        let e = EmbedConfig::from_toml("[data]\nsplit = \"loso:9\"\n", "c.toml").unwrap_err();
        assert!(e.to_string().contains("loso"), "{e}");
        // absurd sizes are refused by name before anything trains
        for (toml, name) in [
            ("[augment]\ncontrast = 1.5\n", "augment.contrast"),
            ("[augment]\nbrightness = 1e9\n", "augment.brightness"),
            ("[data]\nfps = 1e9\n", "data.fps"),
            ("[segmenter]\ninput_noise = 2.0\n", "segmenter.input_noise"),
            ("[segmenter]\ninput_noise = -0.1\n", "segmenter.input_noise"),
            ("[pose]\nlr = inf\n", "pose.lr"),
        ] {
            let e = EmbedConfig::from_toml(toml, "c.toml")
                .unwrap_err()
                .to_string();
            assert!(e.contains(name) && e.contains("c.toml"), "{toml}: {e}");
        }
    }

    #[test]
    fn round_trips_through_toml() {
        let c = EmbedConfig::quick();
        assert_eq!(EmbedConfig::from_toml(&c.to_toml(), "x").ok(), Some(c));
    }

    #[test]
    fn labelled_counts() {
        assert_eq!("all".parse::<Labelled>().map(|l| l.count(31)), Ok(31));
        assert_eq!("8".parse::<Labelled>().map(|l| l.count(31)), Ok(8));
        assert_eq!("0.25".parse::<Labelled>().map(|l| l.count(31)), Ok(8));
        assert_eq!("0.01".parse::<Labelled>().map(|l| l.count(31)), Ok(1));
        assert!("0".parse::<Labelled>().is_err());
        assert!("1.5".parse::<Labelled>().is_err());
        assert!("nan".parse::<Labelled>().is_err());
    }
}

#[cfg(test)]
mod sample_configs {
    use super::*;

    #[test]
    fn every_sample_config_parses_and_quick_matches_the_preset() {
        // cargo sets CARGO_MANIFEST_DIR when it runs a test: this checkout's configs
        let dir = std::path::PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap())
            .join("../../configs");
        let mut n = 0;
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                let c = EmbedConfig::from_file(&p).unwrap_or_else(|e| panic!("{e}"));
                if p.file_name().is_some_and(|f| f == "embed-quick.toml") {
                    assert_eq!(c, EmbedConfig::quick());
                }
                n += 1;
            }
        }
        assert!(n >= 3, "{n} sample configs in {}", dir.display());
    }
}
