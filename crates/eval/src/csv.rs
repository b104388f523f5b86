//! The prediction CSV, the one owner of its layout (written by `m2v predict` and
//! `m2v seqmodel`, read by `m2v eval`): `frame,time_s,gesture,surgeme,confidence`, then
//! in the full layout `p_<class>` per class, `psm{1,2}_{x,y,z,qx,qy,qz,qw,jaw}` (empty
//! when the model has no pose part) and `e0..e<dim-1>`. `frame` is the 0-based source
//! frame, `time_s` = frame / source fps. Reading: [`read`].

use crate::EvalError;
use crate::pose::ArmPose;
use m2v_data::classes::{ClassMap, Gesture};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The five columns every prediction CSV starts with.
pub const BASE_COLUMNS: [&str; 5] = ["frame", "time_s", "gesture", "surgeme", "confidence"];

/// The pose columns of each arm, after `psm1_` / `psm2_`.
pub const POSE_COLUMNS: [&str; 8] = ["x", "y", "z", "qx", "qy", "qz", "qw", "jaw"];

/// Parses a prediction CSV (`file` names it in errors); labels must be in `classes`.
pub use parse_predictions as read;

/// One trial's predictions.
#[derive(Debug, Clone, PartialEq)]
pub struct Predictions {
    /// 0-based source frames (30 Hz).
    pub frames: Vec<usize>,
    /// The predicted label of each.
    pub labels: Vec<Gesture>,
    /// Decoded poses (PSM1, PSM2), when the CSV has them.
    pub poses: Option<Vec<[ArmPose; 2]>>,
    /// The 1-based line of each row in its file.
    pub lines: Vec<usize>,
}

/// The largest magnitude a pose column may hold: positions are metres within reach of a
/// da Vinci arm, quaternion components and jaw angles are at most a few units.
const MAX_POSE_VALUE: f64 = 100.0;

/// The columns a prediction CSV's header names, by position.
struct Columns<'a> {
    names: Vec<&'a str>,
    frame: usize,
    label: usize,
    /// The 16 pose columns (PSM1 then PSM2), when the header has them all.
    pose: Option<Vec<usize>>,
}

/// Parses a prediction CSV (`file` names it in errors). Labels must be in `classes`.
pub fn parse_predictions(
    text: &str,
    file: &str,
    classes: &ClassMap,
) -> Result<Predictions, EvalError> {
    let row_err = |line: usize, detail: String| EvalError::Row {
        file: file.to_owned(),
        line,
        detail,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
    let Some((_, header)) = lines.next() else {
        return Err(EvalError::File {
            file: file.to_owned(),
            detail: "empty: no header".into(),
        });
    };
    let cols = columns(header).map_err(|d| row_err(1, d))?;
    let mut out = Predictions {
        frames: Vec::new(),
        labels: Vec::new(),
        poses: cols.pose.as_ref().map(|_| Vec::new()),
        lines: Vec::new(),
    };
    // whether the rows so far carry poses (all or none may)
    let mut pose_rows: Option<bool> = None;
    for (n, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let (frame, g, pose) =
            parse_row(&f, &cols, classes, out.frames.last().copied()).map_err(|d| row_err(n, d))?;
        if let Some(poses) = out.poses.as_mut() {
            let has = pose.is_some();
            if pose_rows.is_some_and(|had| had != has) {
                return Err(row_err(
                    n,
                    if has {
                        "a pose, but the rows before have empty pose columns".into()
                    } else {
                        "no pose, but the rows before have poses".into()
                    },
                ));
            }
            pose_rows = Some(has);
            poses.extend(pose);
        }
        out.frames.push(frame);
        out.labels.push(g);
        out.lines.push(n);
    }
    if out.frames.is_empty() {
        return Err(EvalError::File {
            file: file.to_owned(),
            detail: "no prediction rows".into(),
        });
    }
    if pose_rows == Some(false) {
        out.poses = None;
    }
    Ok(out)
}

/// The header's columns: `frame` and `gesture` must be there.
fn columns(header: &str) -> Result<Columns<'_>, String> {
    let names: Vec<&str> = header.split(',').collect();
    let col = |name: &str| names.iter().position(|c| *c == name);
    let (Some(frame), Some(label)) = (col("frame"), col("gesture")) else {
        return Err(format!(
            "the header needs `frame` and `gesture` columns: {header:?}"
        ));
    };
    let pose: Option<Vec<usize>> = ["psm1", "psm2"]
        .iter()
        .flat_map(|arm| POSE_COLUMNS.iter().map(move |c| format!("{arm}_{c}")))
        .map(|name| col(&name))
        .collect();
    Ok(Columns {
        names,
        frame,
        label,
        pose,
    })
}

/// One row: its frame (after `previous`), label (in `classes`) and pose (`None` when the
/// CSV has no pose columns or they are empty, as `m2v predict --no-pose` writes them).
fn parse_row(
    f: &[&str],
    cols: &Columns<'_>,
    classes: &ClassMap,
    previous: Option<usize>,
) -> Result<(usize, Gesture, Option<[ArmPose; 2]>), String> {
    if f.len() != cols.names.len() {
        return Err(format!(
            "{} fields, the header has {}",
            f.len(),
            cols.names.len()
        ));
    }
    let frame: usize = f[cols.frame]
        .trim()
        .parse()
        .map_err(|_| format!("frame {:?} is not a frame number", f[cols.frame]))?;
    if previous.is_some_and(|p| frame <= p) {
        return Err(format!(
            "frame {frame} does not come after the previous row's"
        ));
    }
    let code = f[cols.label].trim();
    let g = Gesture::from_code(code)
        .filter(|g| classes.index(*g).is_some())
        .ok_or_else(|| {
            format!(
                "label {code:?} is not in the class set ({})",
                classes
                    .gestures
                    .iter()
                    .map(|g| g.code())
                    .collect::<Vec<_>>()
                    .join(" ")
            )
        })?;
    let pose = match &cols.pose {
        Some(pc) if !pc.iter().all(|&c| f[c].trim().is_empty()) => Some(parse_pose(f, pc, cols)?),
        _ => None,
    };
    Ok((frame, g, pose))
}

/// The two arms' poses of a row from its 16 pose columns.
fn parse_pose(f: &[&str], pc: &[usize], cols: &Columns<'_>) -> Result<[ArmPose; 2], String> {
    let mut p = [[0.0; 8]; 2];
    for (k, &c) in pc.iter().enumerate() {
        p[k / 8][k % 8] = f[c]
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && v.abs() <= MAX_POSE_VALUE)
            .ok_or_else(|| {
                format!(
                    "{}: {:?} is not a pose value (a finite number of at most {MAX_POSE_VALUE} in magnitude: metres, quaternion, radians)",
                    cols.names[c], f[c]
                )
            })?;
    }
    Ok(p)
}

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
