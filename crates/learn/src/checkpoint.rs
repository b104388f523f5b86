//! Model directories: `model.toml` (architecture, input size, normalisation, class
//! map, split, training trials, loss, seed, commit, and a content hash of the
//! weights that serves as the model id) beside one safetensors file per part
//! (`embed.safetensors` here; the sequence and pose parts add theirs). Files are
//! written to a temporary name and renamed, so a crash never leaves half a model.

use crate::config::EmbedConfig;
use crate::error::{LearnError, Result, io_err};
use crate::nets::{EmbeddingNet, NetSpec};
use m2v_data::classes::{ClassMap, Gesture};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The file name of the description.
pub const MODEL_TOML: &str = "model.toml";
/// The file name of the embedding part.
pub const EMBED_FILE: &str = "embed.safetensors";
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
    /// How it was trained.
    pub training: TrainingInfo,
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
    /// Training trials.
    pub train_trials: Vec<String>,
    /// The training trials whose labels were used.
    pub labelled_trials: Vec<String>,
    /// Test trials.
    pub test_trials: Vec<String>,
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
                Gesture::from_code(c).ok_or_else(|| LearnError::Checkpoint {
                    path: file.display().to_string(),
                    detail: format!("classes: unknown gesture code {c:?}"),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(ClassMap { gestures })
    }
}

/// SHA-256 of a file, hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    Ok(format!("{:x}", Sha256::digest(&bytes)))
}

fn checkpoint_err(path: &Path, detail: impl Into<String>) -> LearnError {
    LearnError::Checkpoint {
        path: path.display().to_string(),
        detail: detail.into(),
    }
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
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let weights = dir.join(EMBED_FILE);
    let tmp = dir.join(format!("{EMBED_FILE}.tmp"));
    net.save(&tmp)?;
    let sha = sha256_file(&tmp)?;
    std::fs::rename(&tmp, &weights).map_err(io_err(&weights))?;
    let m = ModelToml {
        format: FORMAT,
        id: sha[..16].to_owned(),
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
        training,
    };
    let text = toml::to_string(&m).map_err(|e| checkpoint_err(dir, e.to_string()))?;
    let path = dir.join(MODEL_TOML);
    let tmp = dir.join(format!("{MODEL_TOML}.tmp"));
    std::fs::write(
        &tmp,
        format!("# Motion2Vec model directory (m2v model info DIR)\n{text}"),
    )
    .map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, &path).map_err(io_err(&path))?;
    Ok(m)
}

/// Reads and checks `dir/model.toml`.
pub fn read_model(dir: &Path) -> Result<ModelToml> {
    let path = dir.join(MODEL_TOML);
    if !path.is_file() {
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
    Ok(m)
}

/// The path of a part's file.
pub fn part_path(dir: &Path, file: &str) -> PathBuf {
    dir.join(file)
}

/// Loads the embedding part of a model directory, checking its hash and every
/// tensor's name and shape against `model.toml`.
pub fn load_embedding(dir: &Path, device: tch::Device) -> Result<(ModelToml, EmbeddingNet)> {
    let m = read_model(dir)?;
    let weights = part_path(dir, &m.embed.file);
    if !weights.is_file() {
        return Err(checkpoint_err(
            &weights,
            "the embedding part is missing (model.toml's [embed] names it)",
        ));
    }
    let sha = sha256_file(&weights)?;
    if sha != m.embed.sha256 {
        return Err(checkpoint_err(
            &weights,
            format!(
                "SHA-256 {} but model.toml says {}: the weights changed after the model was written",
                &sha[..16],
                &m.embed.sha256.get(..16).unwrap_or(&m.embed.sha256)
            ),
        ));
    }
    let mut net = EmbeddingNet::new(&m.embed.net, device)?;
    net.load(&weights)?;
    Ok((m, net))
}
