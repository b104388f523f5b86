//! The prediction CSV, the one owner of its layout (written by `m2v predict` and
//! `m2v seqmodel`, read by `m2v eval`): `frame,time_s,gesture,surgeme,confidence`, then
//! in the full layout `p_<class>` per class, `psm{1,2}_{x,y,z,qx,qy,qz,qw,jaw}` (empty
//! when the model has no pose part) and `e0..e<dim-1>`. `frame` is the 0-based source
//! frame, `time_s` = frame / source fps. Reading: [`read`].

use crate::EvalError;
use m2v_data::classes::{ClassMap, Gesture};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The five columns every prediction CSV starts with.
pub const BASE_COLUMNS: [&str; 5] = ["frame", "time_s", "gesture", "surgeme", "confidence"];

/// The pose columns of each arm, after `psm1_` / `psm2_`.
pub const POSE_COLUMNS: [&str; 8] = ["x", "y", "z", "qx", "qy", "qz", "qw", "jaw"];

/// Parses a prediction CSV (`file` names it in errors); labels must be in `classes`.
pub use crate::score::parse_predictions as read;

/// The header of the full layout.
pub fn header(classes: &ClassMap, embedding_dim: usize) -> String {
    let mut h: Vec<String> = BASE_COLUMNS.iter().map(|c| (*c).to_owned()).collect();
    h.extend(classes.gestures.iter().map(|g| format!("p_{}", g.code())));
    for arm in ["psm1", "psm2"] {
        h.extend(POSE_COLUMNS.iter().map(|c| format!("{arm}_{c}")));
    }
    h.extend((0..embedding_dim).map(|i| format!("e{i}")));
    h.join(",")
}

/// One row.
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    /// 0-based source frame.
    pub frame: usize,
    /// The label.
    pub gesture: Gesture,
    /// Its probability (1 for a sequence model without one).
    pub confidence: f64,
    /// Per-class probabilities (full layout).
    pub probabilities: &'a [f32],
    /// Decoded poses of PSM1 and PSM2 (full layout; `None` leaves the columns empty).
    pub pose: Option<&'a [[f64; 8]; 2]>,
    /// The embedding (full layout).
    pub embedding: &'a [f32],
}

/// A prediction CSV being written; a file that exists is never overwritten.
#[derive(Debug)]
pub struct PredictionCsv {
    path: PathBuf,
    w: std::io::BufWriter<std::fs::File>,
    source_fps: f64,
    full: Option<(usize, usize)>,
}

impl PredictionCsv {
    fn open(
        path: &Path,
        source_fps: f64,
        header: &str,
        full: Option<(usize, usize)>,
    ) -> Result<Self, EvalError> {
        let f = std::fs::File::options()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::AlreadyExists {
                    EvalError::File {
                        file: path.display().to_string(),
                        detail: "already exists: refusing to overwrite it".into(),
                    }
                } else {
                    io(path, e)
                }
            })?;
        let mut c = Self {
            path: path.to_owned(),
            w: std::io::BufWriter::new(f),
            source_fps,
            full,
        };
        writeln!(c.w, "{header}").map_err(|e| io(&c.path, e))?;
        Ok(c)
    }

    /// The full layout (`m2v predict`): probabilities of `classes`, poses, an embedding
    /// of `embedding_dim` columns.
    pub fn create_full(
        path: &Path,
        classes: &ClassMap,
        source_fps: f64,
        embedding_dim: usize,
    ) -> Result<Self, EvalError> {
        let h = header(classes, embedding_dim);
        Self::open(
            path,
            source_fps,
            &h,
            Some((classes.gestures.len(), embedding_dim)),
        )
    }

    /// The five base columns only (`m2v seqmodel`'s label-only models).
    pub fn create_labels(path: &Path, source_fps: f64) -> Result<Self, EvalError> {
        Self::open(path, source_fps, &BASE_COLUMNS.join(","), None)
    }

    /// Writes a row; in the full layout its probabilities and embedding must have the
    /// header's widths.
    pub fn write(&mut self, r: &Row<'_>) -> Result<(), EvalError> {
        let mut row = format!(
            "{},{:.6},{},{},",
            r.frame,
            r.frame as f64 / self.source_fps,
            r.gesture.code(),
            r.gesture.surgeme()
        );
        let Some((classes, dim)) = self.full else {
            // a sequence model's label, without a probability of its own
            row.push_str(&format_confidence(r.confidence));
            return writeln!(self.w, "{row}").map_err(|e| io(&self.path, e));
        };
        if r.probabilities.len() != classes || r.embedding.len() != dim {
            return Err(EvalError::File {
                file: self.path.display().to_string(),
                detail: format!(
                    "frame {}: {} probabilities and {} embedding values, the header has {classes} and {dim}",
                    r.frame,
                    r.probabilities.len(),
                    r.embedding.len()
                ),
            });
        }
        row.push_str(&format!("{:.6}", r.confidence));
        for p in r.probabilities {
            row.push_str(&format!(",{p:.6}"));
        }
        match r.pose {
            Some(ps) => {
                for v in ps.iter().flatten() {
                    row.push_str(&format!(",{v:.6}"));
                }
            }
            None => row.push_str(&",".repeat(16)),
        }
        for v in r.embedding {
            row.push_str(&format!(",{v:.6}"));
        }
        writeln!(self.w, "{row}").map_err(|e| io(&self.path, e))
    }

    /// Flushes the file.
    pub fn finish(mut self) -> Result<(), EvalError> {
        self.w.flush().map_err(|e| io(&self.path, e))
    }
}

fn format_confidence(c: f64) -> String {
    if c == 1.0 {
        "1".into()
    } else {
        format!("{c:.6}")
    }
}

fn io(path: &Path, source: std::io::Error) -> EvalError {
    EvalError::Io {
        path: path.display().to_string(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_is_written_reads_back() {
        let tmp = tempfile::tempdir().unwrap();
        let classes = ClassMap::suturing();
        let path = tmp.path().join("T.csv");
        let mut c = PredictionCsv::create_full(&path, &classes, 30.0, 2).unwrap();
        let probs = vec![0.0f32; classes.gestures.len()];
        let pose = [[0.01, 0.02, 0.03, 0.0, 0.0, 0.0, 1.0, 0.2]; 2];
        for frame in [0, 10] {
            c.write(&Row {
                frame,
                gesture: classes.gestures[1],
                confidence: 0.5,
                probabilities: &probs,
                pose: Some(&pose),
                embedding: &[0.5, -0.5],
            })
            .unwrap();
        }
        c.finish().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("frame,time_s,gesture,surgeme,confidence,p_"));
        let back = read(&text, "T.csv", &classes).unwrap();
        assert_eq!(back.frames, vec![0, 10]);
        assert_eq!(back.labels, vec![classes.gestures[1]; 2]);
        assert!(back.poses.is_some());
        assert!(
            PredictionCsv::create_labels(&path, 30.0).is_err(),
            "never overwritten"
        );
        // empty pose columns (`--no-pose`) read as no pose
        let no_pose = tmp.path().join("U.csv");
        let mut c = PredictionCsv::create_full(&no_pose, &classes, 30.0, 2).unwrap();
        for frame in [0, 10] {
            c.write(&Row {
                frame,
                gesture: classes.gestures[2],
                confidence: 0.5,
                probabilities: &probs,
                pose: None,
                embedding: &[0.5, -0.5],
            })
            .unwrap();
        }
        c.finish().unwrap();
        let back = read(
            &std::fs::read_to_string(&no_pose).unwrap(),
            "U.csv",
            &classes,
        )
        .unwrap();
        assert!(back.poses.is_none());
    }
}
