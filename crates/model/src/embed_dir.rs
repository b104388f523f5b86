//! The embedding directory, the one owner of its files (what `m2v embed` writes and
//! `m2v seqmodel` and the experiments read): `DIR/<trial>.npy` (`float32`, one row per
//! frame), `DIR/<trial>_frames.npy` (`int64`, the 0-based source frame of each row) and
//! `DIR/embed.json` ([`EmbedIndex`]). Files are written once: an existing one is refused.

use crate::camera::CameraPolicy;
use crate::error::{ModelError, Result, create_new, io_err};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// `OUT/embed.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmbedIndex {
    /// The model id.
    pub model_id: String,
    /// The camera policy.
    pub camera: CameraPolicy,
    /// Frame rate of the rows.
    pub fps: f64,
    /// Columns.
    pub dim: i64,
    /// Rows per trial.
    pub trials: BTreeMap<String, usize>,
}

/// One trial's rows, read back.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialEmbedding {
    /// Rows (frames).
    pub rows: usize,
    /// Columns (embedding width).
    pub cols: usize,
    /// Row-major values, every one finite.
    pub data: Vec<f32>,
    /// The source frame of each row.
    pub frames: Vec<i64>,
}

/// An embedding directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EmbedDir {
    /// Where it is.
    pub path: PathBuf,
}

impl EmbedDir {
    /// The directory at `path` (nothing is read or created).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self { path: path.into() }
    }

    /// `<trial>.npy`.
    pub fn embedding_path(&self, trial: &str) -> PathBuf {
        self.path.join(format!("{trial}.npy"))
    }

    /// `<trial>_frames.npy`.
    pub fn frames_path(&self, trial: &str) -> PathBuf {
        self.path.join(format!("{trial}_frames.npy"))
    }

    /// `embed.json`.
    pub fn index_path(&self) -> PathBuf {
        self.path.join("embed.json")
    }

    /// Refuses, before anything is computed, a directory that already holds any file the
    /// embedding of `trials` would write; creates it otherwise.
    pub fn create_for(&self, trials: &[String]) -> Result<()> {
        let mut paths: Vec<PathBuf> = trials
            .iter()
            .flat_map(|t| [self.embedding_path(t), self.frames_path(t)])
            .collect();
        paths.push(self.index_path());
        if let Some(p) = paths.iter().find(|p| p.exists()) {
            return Err(ModelError::Exists {
                path: p.display().to_string(),
            });
        }
        std::fs::create_dir_all(&self.path).map_err(io_err(&self.path))
    }

    /// Writes one trial's `rows x cols` values and the source frame of each row.
    pub fn write_trial(
        &self,
        trial: &str,
        rows: usize,
        cols: usize,
        data: &[f32],
        frames: &[i64],
    ) -> Result<()> {
        if data.len() != rows * cols || frames.len() != rows {
            return Err(ModelError::Input {
                what: format!("the embedding of {trial}"),
                expected: format!("{rows} x {cols} values and {rows} frames"),
                got: format!("{} values and {} frames", data.len(), frames.len()),
            });
        }
        write_new(
            &self.embedding_path(trial),
            &crate::npy::encode_f32(rows, cols, data),
        )?;
        write_new(&self.frames_path(trial), &crate::npy::encode_i64(frames))
    }

    /// Writes `embed.json`.
    pub fn write_index(&self, index: &EmbedIndex) -> Result<()> {
        let text = serde_json::to_string_pretty(index).map_err(|e| ModelError::Checkpoint {
            path: self.index_path().display().to_string(),
            detail: e.to_string(),
        })?;
        write_new(&self.index_path(), text.as_bytes())
    }

    /// Reads `embed.json`.
    pub fn read_index(&self) -> Result<EmbedIndex> {
        let p = self.index_path();
        let text = std::fs::read_to_string(&p).map_err(io_err(&p))?;
        serde_json::from_str(&text).map_err(|e| ModelError::Checkpoint {
            path: p.display().to_string(),
            detail: format!("not an embed.json: {e}"),
        })
    }

    /// Reads one trial back; non-finite values and a frame count other than the row
    /// count are errors naming the file.
    pub fn read_trial(&self, trial: &str) -> Result<TrialEmbedding> {
        let bad = |p: &Path, detail: String| ModelError::Checkpoint {
            path: p.display().to_string(),
            detail,
        };
        let ep = self.embedding_path(trial);
        let fp = self.frames_path(trial);
        let (rows, cols, data) = crate::npy::decode_f32(&std::fs::read(&ep).map_err(io_err(&ep))?)
            .map_err(|e| bad(&ep, e.detail))?;
        let frames = crate::npy::decode_i64(&std::fs::read(&fp).map_err(io_err(&fp))?)
            .map_err(|e| bad(&fp, e.detail))?;
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(bad(
                &ep,
                format!(
                    "row {}, column {}: {} is not a finite number",
                    i / cols.max(1),
                    i % cols.max(1),
                    data[i]
                ),
            ));
        }
        if frames.len() != rows {
            return Err(bad(
                &fp,
                format!(
                    "{} frames for {rows} embedding rows in {}",
                    frames.len(),
                    ep.display()
                ),
            ));
        }
        Ok(TrialEmbedding {
            rows,
            cols,
            data,
            frames,
        })
    }
}

fn write_new(path: &Path, bytes: &[u8]) -> Result<()> {
    create_new(path)?.write_all(bytes).map_err(io_err(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trial_round_trips_and_nothing_is_overwritten() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = EmbedDir::new(tmp.path().join("emb"));
        dir.create_for(&["T".into()]).unwrap();
        dir.write_trial("T", 2, 3, &[0., 1., 2., 3., 4., 5.], &[0, 10])
            .unwrap();
        let t = dir.read_trial("T").unwrap();
        assert_eq!((t.rows, t.cols, t.frames.clone()), (2, 3, vec![0, 10]));
        assert_eq!(t.data[5], 5.0);
        assert!(matches!(
            dir.write_trial("T", 2, 3, &[0.; 6], &[0, 10]),
            Err(ModelError::Exists { .. })
        ));
        assert!(matches!(
            dir.create_for(&["T".into()]),
            Err(ModelError::Exists { .. })
        ));
        assert!(dir.write_trial("U", 2, 3, &[0.; 5], &[0, 10]).is_err());
    }
}
