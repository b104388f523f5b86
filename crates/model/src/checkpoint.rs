//! Model directories: `model.toml` (architecture, input size, normalisation, class
//! map, split, training trials, loss, seed, commit, and a content hash of the
//! weights that serves as the model id) beside one safetensors file per part
//! (`embed.safetensors` here; the sequence and pose parts add theirs). Files are
//! written to a temporary name and renamed, so a crash never leaves half a model.

use crate::config::EmbedConfig;
use crate::error::{ModelError, Result, checkpoint_err, io_err};
use crate::limits::{MAX_INPUT_SIDE, MAX_WIDTH, MIN_INPUT_SIDE};
use crate::nets::{EmbeddingNet, NetSpec};
use m2v_data::classes::{ClassMap, Gesture};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The final evaluation's file in the model directory (written by training, shown by
/// `m2v model info`).
pub const EVAL_JSON: &str = "embed_eval.json";

/// The file name of the description.
pub const MODEL_TOML: &str = "model.toml";
/// The file name of the embedding part.
pub const EMBED_FILE: &str = "embed.safetensors";
/// The file name of the segmenter part.
pub const SEGMENTER_FILE: &str = "segmenter.safetensors";
/// The file name of the pose part.
pub const POSE_FILE: &str = "pose.safetensors";
/// The format version written.
pub const FORMAT: u32 = 1;

/// `model.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelToml {
    /// Format version (1).
    pub format: u32,
    /// The model id: the first 16 hex digits of the embedding weights' SHA-256.
    pub id: String,
    /// Frame rate the model sees.
    pub fps: f64,
    /// Gesture codes by class index (`IDLE`, `G1`, ...).
    pub classes: Vec<String>,
    /// The embedding part.
    pub embed: EmbedPart,
    /// The biLSTM segmenter part, once trained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segmenter: Option<SegmenterPart>,
    /// The pose part, once trained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<PosePart>,
    /// How it was trained.
    pub training: TrainingInfo,
}

/// `[segmenter]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmenterPart {
    /// Weights file, relative to the directory.
    pub file: String,
    /// SHA-256 of the file.
    pub sha256: String,
    /// The network.
    pub net: crate::segmenter::SegmenterSpec,
    /// Test frame accuracy (offline policy, fused cameras) when it was trained.
    pub test_accuracy: f64,
}

/// `[pose]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PosePart {
    /// Weights file, relative to the directory (tensors `<key>.fc0.weight`, ...).
    pub file: String,
    /// SHA-256 of the file.
    pub sha256: String,
    /// The networks: `all`, or one per surgeon letter.
    pub keys: Vec<String>,
    /// Standardisation of positions and jaws.
    pub scale: crate::pose::PoseScale,
    /// Variance of the image noise it was trained with.
    pub noise_variance: f64,
}

/// `[embed]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmbedPart {
    /// Weights file, relative to the directory.
    pub file: String,
    /// SHA-256 of the file.
    pub sha256: String,
    /// The network.
    pub net: NetSpec,
}

/// `[training]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingInfo {
    /// The dataset root it was trained on.
    pub root: String,
    /// The split (`paper`, `loso:K`, `louo:K`).
    pub split: String,
    /// The metric loss.
    pub loss: String,
    /// The seed.
    pub seed: u64,
    /// The commit of this repository it was trained from (`+dirty` with local changes).
    pub commit: String,
    /// Epochs trained.
    pub epochs: usize,
    /// The training trials it fit on (without the validation part when
    /// `config.data.holdout` is `validation`).
    pub train_trials: Vec<String>,
    /// The training trials whose labels were used.
    pub labelled_trials: Vec<String>,
    /// The split's test trials.
    pub test_trials: Vec<String>,
    /// The split's validation part (docs/contracts.md, "Splits"); absent in models
    /// trained before it existed.
    #[serde(default)]
    pub validation_trials: Vec<String>,
    /// The full configuration.
    pub config: EmbedConfig,
}

impl ModelToml {
    /// The class map.
    pub fn class_map(&self, file: &Path) -> Result<ClassMap> {
        let gestures = self
            .classes
            .iter()
            .map(|c| {
                Gesture::from_code(c).ok_or_else(|| ModelError::Checkpoint {
                    path: file.display().to_string(),
                    detail: format!("classes: unknown gesture code {c:?}"),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(ClassMap { gestures })
    }
}

/// The model id: the first 16 hex digits of the SHA-256 of the parts' hashes.
pub fn model_id(m: &ModelToml) -> String {
    let mut h = Sha256::new();
    h.update(format!("embed:{}\n", m.embed.sha256));
    if let Some(p) = &m.segmenter {
        h.update(format!("segmenter:{}\n", p.sha256));
    }
    if let Some(p) = &m.pose {
        h.update(format!("pose:{}\n", p.sha256));
    }
    format!("{:x}", h.finalize())[..16].to_owned()
}

/// Writes a part's weights with `save` to a temporary name, renames it into place and
/// returns its SHA-256.
pub fn write_part(
    dir: &Path,
    file: &str,
    save: impl FnOnce(&Path) -> Result<()>,
) -> Result<String> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let tmp = dir.join(format!("{file}.tmp"));
    save(&tmp)?;
    let sha = sha256_file(&tmp)?;
    let path = dir.join(file);
    std::fs::rename(&tmp, &path).map_err(io_err(&path))?;
    Ok(sha)
}

/// Writes `model.toml` (its id recomputed from the parts) to a temporary name and renames it.
pub fn write_model_toml(dir: &Path, m: &mut ModelToml) -> Result<()> {
    m.id = model_id(m);
    let text = toml::to_string(m).map_err(|e| checkpoint_err(dir, e.to_string()))?;
    let path = dir.join(MODEL_TOML);
    let tmp = dir.join(format!("{MODEL_TOML}.tmp"));
    std::fs::write(
        &tmp,
        format!("# Motion2Vec model directory (m2v model info DIR)\n{text}"),
    )
    .map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, &path).map_err(io_err(&path))
}

/// SHA-256 of a file, hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    Ok(format!("{:x}", Sha256::digest(&bytes)))
}

/// Whether `dir` exists and holds anything: a new run refuses such a directory.
pub fn is_nonempty_dir(dir: &Path) -> Result<bool> {
    Ok(dir.exists()
        && std::fs::read_dir(dir)
            .map_err(io_err(dir))?
            .next()
            .is_some())
}

/// Writes `net` and its description into `dir` (created if needed), replacing an
/// earlier checkpoint of the same training run. Returns the model id.
pub fn write_model(
    dir: &Path,
    net: &EmbeddingNet,
    classes: &ClassMap,
    fps: f64,
    training: TrainingInfo,
) -> Result<ModelToml> {
    let sha = write_part(dir, EMBED_FILE, |p| net.save(p))?;
    let mut m = ModelToml {
        format: FORMAT,
        id: String::new(),
        fps,
        classes: classes
            .gestures
            .iter()
            .map(|g| g.code().to_owned())
            .collect(),
        embed: EmbedPart {
            file: EMBED_FILE.into(),
            sha256: sha,
            net: net.spec.clone(),
        },
        segmenter: None,
        pose: None,
        training,
    };
    write_model_toml(dir, &mut m)?;
    Ok(m)
}

/// Reads and checks `dir/model.toml`.
pub fn read_model(dir: &Path) -> Result<ModelToml> {
    let path = dir.join(MODEL_TOML);
    if !path.is_file() {
        if crate::ensemble::is_ensemble(dir) {
            let members = crate::ensemble::read_ensemble(dir)?.members;
            return Err(checkpoint_err(
                dir,
                format!(
                    "an ensemble of {} models ({}), which m2v predict and m2v model info read; this reads one model directory: pass a member, e.g. {}",
                    members.len(),
                    members.join(", "),
                    dir.join(&members[0]).display()
                ),
            ));
        }
        return Err(checkpoint_err(
            dir,
            format!("no {MODEL_TOML}: not a model directory (m2v train writes one)"),
        ));
    }
    let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
    let m: ModelToml = toml::from_str(&text).map_err(|e| checkpoint_err(&path, e.to_string()))?;
    if m.format != FORMAT {
        return Err(checkpoint_err(
            &path,
            format!("format {} (this build reads {FORMAT})", m.format),
        ));
    }
    let classes = m.class_map(&path)?;
    if classes.len() < 2 {
        return Err(checkpoint_err(&path, "classes: fewer than two"));
    }
    validate(&m, &path)?;
    Ok(m)
}

/// Every field of `model.toml` that a loader relies on, checked in one place (every
/// loader reads through [`read_model`]; `m2v model info` reports the same faults): finite
/// and positive numbers, sizes the network and the memory allow, classes without
/// duplicates, parts consistent with each other (segmenter input = embedding width,
/// segmenter classes = the model's classes).
pub fn validate(m: &ModelToml, path: &Path) -> Result<()> {
    let bad = |detail: String| Err(checkpoint_err(path, detail));
    if !(m.fps.is_finite() && m.fps > 0.0 && m.fps <= 240.0) {
        return bad(format!("fps = {}: must be a frame rate in (0, 240]", m.fps));
    }
    let mut seen = std::collections::BTreeSet::new();
    if let Some(d) = m.classes.iter().find(|c| !seen.insert(c.as_str())) {
        return bad(format!("classes: {d} appears twice"));
    }
    let n = &m.embed.net;
    let side = MAX_INPUT_SIDE;
    if !(MIN_INPUT_SIDE..=side).contains(&n.input_width)
        || !(MIN_INPUT_SIDE..=side).contains(&n.input_height)
    {
        return bad(format!(
            "[embed.net] input_width x input_height = {}x{}: each side must be in {MIN_INPUT_SIDE}..={side}",
            n.input_width, n.input_height
        ));
    }
    for (name, v) in [
        ("embedding_dim", n.embedding_dim),
        ("head_channels", n.head_channels),
        ("head_fc", n.head_fc),
    ] {
        if !(1..=MAX_WIDTH).contains(&v) {
            return bad(format!(
                "[embed.net] {name} = {v}: must be in 1..={MAX_WIDTH}"
            ));
        }
    }
    if let Some(c) = n
        .small_channels
        .iter()
        .find(|c| !(1..=MAX_WIDTH).contains(*c))
    {
        return bad(format!(
            "[embed.net] small_channels has {c}: each must be in 1..={MAX_WIDTH}"
        ));
    }
    if n.mean.iter().any(|v| !v.is_finite()) || n.std.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return bad(format!(
            "[embed.net] mean {:?} / std {:?}: means must be finite, standard deviations finite and > 0",
            n.mean, n.std
        ));
    }
    if let Some(s) = &m.segmenter {
        let s = &s.net;
        if s.input_dim != n.embedding_dim {
            return bad(format!(
                "[segmenter.net] input_dim = {} but the embedding is {}-D",
                s.input_dim, n.embedding_dim
            ));
        }
        if s.classes != m.classes.len() as i64 {
            return bad(format!(
                "[segmenter.net] classes = {} but model.toml lists {} classes",
                s.classes,
                m.classes.len()
            ));
        }
        if !(1..=MAX_WIDTH).contains(&s.hidden) || !(2..=100_000).contains(&s.window) {
            return bad(format!(
                "[segmenter.net] hidden = {}, window = {}: hidden must be in 1..={MAX_WIDTH}, window in 2..=100000",
                s.hidden, s.window
            ));
        }
    }
    if let Some(p) = &m.pose {
        validate_pose(p, path)?;
    }
    if let Some(s) = &m.segmenter
        && !(s.test_accuracy.is_finite() && (0.0..=1.0).contains(&s.test_accuracy))
    {
        return bad(format!(
            "[segmenter] test_accuracy = {}: an accuracy is in 0..=1",
            s.test_accuracy
        ));
    }
    // the record of how the model was trained holds a configuration like any other
    m.training
        .config
        .validate(&format!("{} [training.config]", path.display()))
}

/// The `[pose]` part of a model.toml.
fn validate_pose(p: &PosePart, path: &Path) -> Result<()> {
    let bad = |detail: String| Err(checkpoint_err(path, detail));
    if p.keys.is_empty() {
        return bad("[pose] keys: no network".into());
    }
    let finite = p.scale.mean.iter().flatten().all(|v| v.is_finite())
        && p.scale
            .std
            .iter()
            .flatten()
            .all(|v| v.is_finite() && *v > 0.0);
    if !finite {
        return bad(
            "[pose.scale]: means must be finite, standard deviations finite and > 0".into(),
        );
    }
    if !(p.noise_variance.is_finite() && (0.0..=1.0).contains(&p.noise_variance)) {
        return bad(format!(
            "[pose] noise_variance = {}: must be in 0..=1 (images are in [0, 1])",
            p.noise_variance
        ));
    }
    Ok(())
}

/// The path of a part's file.
pub fn part_path(dir: &Path, file: &str) -> PathBuf {
    dir.join(file)
}

/// A part's file, checked to exist and to have the hash `model.toml` records.
fn checked_part(dir: &Path, part: &str, file: &str, sha256: &str) -> Result<PathBuf> {
    let weights = part_path(dir, file);
    if !weights.is_file() {
        return Err(checkpoint_err(
            &weights,
            format!("the {part} part is missing (model.toml's [{part}] names it)"),
        ));
    }
    let sha = sha256_file(&weights)?;
    if sha != sha256 {
        return Err(checkpoint_err(
            &weights,
            format!(
                "SHA-256 {} but model.toml says {}: the weights changed after the model was written",
                &sha[..16],
                sha256.get(..16).unwrap_or(sha256)
            ),
        ));
    }
    Ok(weights)
}

/// Loads the segmenter part; a model without one is an error saying how to train it.
pub fn load_segmenter(
    dir: &Path,
    device: tch::Device,
) -> Result<(ModelToml, crate::segmenter::Segmenter)> {
    let m = read_model(dir)?;
    let Some(p) = &m.segmenter else {
        return Err(checkpoint_err(
            &dir.join(MODEL_TOML),
            "no [segmenter] part: train one with m2v train --stage segmenter",
        ));
    };
    let w = checked_part(dir, "segmenter", &p.file, &p.sha256)?;
    let mut seg = crate::segmenter::Segmenter::new(&p.net, device)?;
    seg.load(&w)?;
    if seg.spec.classes as usize != m.classes.len() {
        return Err(checkpoint_err(
            &w,
            format!(
                "{} classes, model.toml lists {}",
                seg.spec.classes,
                m.classes.len()
            ),
        ));
    }
    Ok((m, seg))
}

/// The pose networks of a model directory, by key (`all` or a surgeon letter).
#[derive(Debug)]
pub struct PoseModels {
    /// Standardisation of the outputs.
    pub scale: crate::pose::PoseScale,
    /// The networks.
    pub nets: std::collections::BTreeMap<String, crate::pose::PoseNet>,
}

/// Loads the pose part; a model without one is an error saying how to train it.
pub fn load_pose(dir: &Path, device: tch::Device) -> Result<(ModelToml, PoseModels)> {
    let m = read_model(dir)?;
    let Some(p) = &m.pose else {
        return Err(checkpoint_err(
            &dir.join(MODEL_TOML),
            "no [pose] part: train one with m2v train --stage pose",
        ));
    };
    let w = checked_part(dir, "pose", &p.file, &p.sha256)?;
    let file = crate::nets::read_safetensors(&w)?;
    let mut nets = std::collections::BTreeMap::new();
    for key in &p.keys {
        let mut net = crate::pose::PoseNet::new(m.embed.net.embedding_dim, device);
        net.load_from(&file, &format!("{key}."), &w)?;
        nets.insert(key.clone(), net);
    }
    Ok((
        m.clone(),
        PoseModels {
            scale: p.scale.clone(),
            nets,
        },
    ))
}

/// Loads the embedding part of a model directory, checking its hash and every
/// tensor's name and shape against `model.toml`.
pub fn load_embedding(dir: &Path, device: tch::Device) -> Result<(ModelToml, EmbeddingNet)> {
    let m = read_model(dir)?;
    let weights = checked_part(dir, "embed", &m.embed.file, &m.embed.sha256)?;
    let mut net = EmbeddingNet::new(&m.embed.net, device)?;
    net.load(&weights)?;
    Ok((m, net))
}
