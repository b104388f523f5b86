//! What `m2v model info` says of a model directory: its `model.toml` and whether each
//! part's file is there with the hash `model.toml` records.

use crate::checkpoint::{EVAL_JSON, ModelToml, read_model, sha256_file};
use crate::error::Result;
use std::path::{Path, PathBuf};

/// Whether a part's file matches `model.toml`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Integrity {
    /// There, with the recorded SHA-256.
    Ok,
    /// There, with another hash (its first 16 hex digits).
    Changed(String),
    /// Not readable (why).
    Missing(String),
}

impl std::fmt::Display for Integrity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Ok => write!(f, "ok"),
            Self::Changed(s) => write!(f, "CHANGED (sha256 {s} differs from model.toml's)"),
            Self::Missing(e) => write!(f, "MISSING ({e})"),
        }
    }
}

/// One part (embed, segmenter, pose) and its file's state.
#[derive(Debug, Clone, PartialEq)]
pub struct PartCheck {
    /// The part's file, relative to the model directory.
    pub file: String,
    /// Its size in bytes (0 when unreadable).
    pub bytes: u64,
    /// Whether it matches `model.toml`.
    pub integrity: Integrity,
}

/// A model directory as `m2v model info` shows it.
#[derive(Debug, Clone)]
pub struct ModelInfo {
    /// The directory.
    pub dir: PathBuf,
    /// Its `model.toml` (validated).
    pub model: ModelToml,
    /// The embedding part.
    pub embed: PartCheck,
    /// The segmenter part, when the model has one.
    pub segmenter: Option<PartCheck>,
    /// The pose part, when the model has one.
    pub pose: Option<PartCheck>,
    /// The final 1-NN frame accuracy and test frames of `embed_eval.json`, when present.
    pub knn1: Option<(f64, u64)>,
}

fn check_part(dir: &Path, file: &str, sha: &str) -> PartCheck {
    let path = dir.join(file);
    let integrity = match sha256_file(&path) {
        Ok(s) if s == sha => Integrity::Ok,
        Ok(s) => Integrity::Changed(s[..16.min(s.len())].to_owned()),
        Err(e) => Integrity::Missing(e.to_string()),
    };
    PartCheck {
        file: file.to_owned(),
        bytes: std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0),
        integrity,
    }
}

/// Reads `dir/model.toml` and checks each part's file against it.
pub fn inspect(dir: &Path) -> Result<ModelInfo> {
    let m = read_model(dir)?;
    let embed = check_part(dir, &m.embed.file, &m.embed.sha256);
    let segmenter = m
        .segmenter
        .as_ref()
        .map(|p| check_part(dir, &p.file, &p.sha256));
    let pose = m.pose.as_ref().map(|p| check_part(dir, &p.file, &p.sha256));
    let knn1 = std::fs::read_to_string(dir.join(EVAL_JSON))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .map(|v| {
            (
                v["knn1_accuracy"].as_f64().unwrap_or(f64::NAN),
                v["test_frames"].as_u64().unwrap_or(0),
            )
        });
    Ok(ModelInfo {
        dir: dir.to_owned(),
        model: m,
        embed,
        segmenter,
        pose,
        knn1,
    })
}

impl ModelInfo {
    /// The parts whose files do not match `model.toml`, as `file: state`.
    pub fn faults(&self) -> Vec<String> {
        [
            Some(&self.embed),
            self.segmenter.as_ref(),
            self.pose.as_ref(),
        ]
        .into_iter()
        .flatten()
        .filter(|p| p.integrity != Integrity::Ok)
        .map(|p| format!("{}: {}", p.file, p.integrity))
        .collect()
    }
}

impl std::fmt::Display for ModelInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let m = &self.model;
        let n = &m.embed.net;
        let t = &m.training;
        writeln!(f, "Model:        {}", m.id)?;
        writeln!(f, "Directory:    {}", self.dir.display())?;
        writeln!(
            f,
            "Embedding:    {} backbone, input {}x{} at {} fps, head {}x3x3 conv -> spatial softmax -> FC {} -> {}-D unit norm",
            n.backbone.name(),
            n.input_width,
            n.input_height,
            m.fps,
            n.head_channels,
            n.head_fc,
            n.embedding_dim
        )?;
        writeln!(f, "Normalise:    mean {:?} std {:?}", n.mean, n.std)?;
        writeln!(
            f,
            "Classes:      {} ({})",
            m.classes.len(),
            m.classes.join(" ")
        )?;
        writeln!(
            f,
            "Training:     loss {}, split {}, seed {}, {} epochs, commit {}",
            t.loss, t.split, t.seed, t.epochs, t.commit
        )?;
        writeln!(
            f,
            "Trials:       {} train ({} labelled), {} test; root {}",
            t.train_trials.len(),
            t.labelled_trials.len(),
            t.test_trials.len(),
            t.root
        )?;
        if let Some(c) = &t.config.data.crossfit {
            writeln!(
                f,
                "Cross-fit:    fold {c}: the embedding trained on the training trials outside this fold, the segmenter and pose on all {}",
                t.train_trials.len()
            )?;
        }
        self.fmt_parts(f)
    }
}

impl ModelInfo {
    fn fmt_parts(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let m = &self.model;
        writeln!(
            f,
            "Parts:        embed  {} ({:.1} MB, sha256 {}…: {})",
            m.embed.file,
            self.embed.bytes as f64 / 1e6,
            &m.embed.sha256[..16.min(m.embed.sha256.len())],
            self.embed.integrity
        )?;
        let short = |c: &PartCheck| match &c.integrity {
            Integrity::Ok => "ok",
            Integrity::Changed(_) => "CHANGED",
            Integrity::Missing(_) => "MISSING",
        };
        match (&m.segmenter, &self.segmenter) {
            (Some(p), Some(c)) => writeln!(
                f,
                "              segmenter {} ({}, {} classes; {} accuracy {:.3}: {})",
                p.file,
                match p.net.direction {
                    crate::segmenter::Direction::Bidirectional => format!(
                        "biLSTM {} per direction, {}-frame windows",
                        p.net.hidden, p.net.window
                    ),
                    crate::segmenter::Direction::Forward => format!(
                        "forward LSTM {}, streaming: state carried frame to frame",
                        p.net.hidden
                    ),
                },
                p.net.classes,
                m.training.config.data.holdout.name(),
                p.test_accuracy,
                short(c)
            )?,
            _ => writeln!(
                f,
                "              segmenter: none (m2v train --stage segmenter)"
            )?,
        }
        match (&m.pose, &self.pose) {
            (Some(p), Some(c)) => writeln!(
                f,
                "              pose {} (networks: {}; image noise variance {}: {})",
                p.file,
                p.keys.join(" "),
                p.noise_variance,
                short(c)
            )?,
            _ => writeln!(f, "              pose: none (m2v train --stage pose)")?,
        }
        if let Some((acc, frames)) = self.knn1 {
            writeln!(
                f,
                "Evaluation:   1-NN frame accuracy {acc:.3} ({frames} test frames)"
            )?;
        }
        Ok(())
    }
}
