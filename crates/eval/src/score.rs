//! `m2v eval --pred PRED --root ROOT`: the prediction CSVs of `m2v predict`
//! (`PRED/<trial>.csv`, DESIGN.md's columns) scored against the root's transcriptions at
//! the frames the CSVs name. Parsing is sans-io ([`parse_predictions`]); every bad row
//! is an error naming the file and line.

use crate::EvalError;
use crate::metrics::{Confusion, EvalPy, F1Counts, edit_score, f1_counts_as};
use crate::pose::{ArmPose, PoseScores, score as pose_score};
use m2v_data::cache::psm_pose_targets;
use m2v_data::classes::Gesture;
use m2v_data::layout::SOURCE_FPS;
use m2v_data::layout::TrialData;
use m2v_data::resample::source_indices;
use std::collections::BTreeMap;

pub use crate::csv::{Predictions, parse_predictions};

/// One trial's scores.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrialScore {
    /// Frames scored.
    pub frames: usize,
    /// Frame accuracy (0..1).
    pub accuracy: f64,
    /// Edit score (0..100).
    pub edit: f64,
    /// F1@{10,25,50} of this trial alone (0..1).
    #[serde(rename = "f1@10")]
    pub f1_10: f64,
    /// F1@25.
    #[serde(rename = "f1@25")]
    pub f1_25: f64,
    /// F1@50.
    #[serde(rename = "f1@50")]
    pub f1_50: f64,
    /// Pose errors, when the CSV has poses.
    pub pose: Option<PoseScores>,
    /// Frames labelled right (what the bootstrap pools).
    #[serde(default)]
    pub correct: usize,
    /// F1@{10,25,50}'s TP/FP/FN (what the bootstrap sums).
    #[serde(default)]
    pub f1_counts: [crate::metrics::F1Counts; 3],
}

impl TrialScore {
    /// What [`crate::bootstrap`] resamples of this trial.
    pub fn counts(&self) -> crate::bootstrap::TrialCounts {
        crate::bootstrap::TrialCounts {
            frames: self.frames,
            correct: self.correct,
            edit: self.edit,
            f1: self.f1_counts,
        }
    }
}

/// What `m2v eval` reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EvalReport {
    /// Trials scored.
    pub trials: usize,
    /// Frames scored.
    pub frames: usize,
    /// Accuracy pooled over frames (0..1).
    pub accuracy: f64,
    /// Edit score averaged over trials (0..100, as MS-TCN prints it).
    pub edit: f64,
    /// F1@10 with TP/FP/FN summed over trials (0..1).
    #[serde(rename = "f1@10")]
    pub f1_10: f64,
    /// F1@25.
    #[serde(rename = "f1@25")]
    pub f1_25: f64,
    /// F1@50.
    #[serde(rename = "f1@50")]
    pub f1_50: f64,
    /// Per-trial scores.
    pub per_trial: BTreeMap<String, TrialScore>,
    /// Per-class precision and recall over all frames.
    pub per_class: BTreeMap<String, (f64, f64)>,
    /// Confusion matrix over all frames: labels, then counts `[truth][pred]`.
    pub confusion: (Vec<String>, Vec<Vec<usize>>),
    /// Pose errors over all frames of the trials whose CSVs have poses.
    pub pose: Option<PoseScores>,
}

impl EvalReport {
    /// Each trial's counts, in trial-name order (the order of `per_trial`).
    pub fn trial_counts(&self) -> Vec<crate::bootstrap::TrialCounts> {
        self.per_trial.values().map(TrialScore::counts).collect()
    }
}

/// The truth of `pred` from a loaded trial: labels (and pose targets) at its frames,
/// checking that the CSV covers the trial at its rate.
fn truth_of(
    pred: &Predictions,
    trial: &TrialData,
    file: &str,
) -> Result<(Vec<Gesture>, Vec<[ArmPose; 2]>), EvalError> {
    // the trial's frames: kinematics rows, or fewer where its videos are shorter (the
    // length `m2v predict` and `m2v embed` use: m2v_data::resample::aligned_len)
    let mut n = trial.kinematics.len();
    for v in &trial.files.video {
        if v.is_file() {
            n = n.min(m2v_data::video::probe(v)?.frames);
        }
    }
    if let Some((i, f)) = pred.frames.iter().enumerate().find(|(_, f)| **f >= n) {
        return Err(EvalError::Row {
            file: file.to_owned(),
            line: pred.lines.get(i).copied().unwrap_or(i + 2),
            detail: format!("frame {f} is not in {} ({n} frames)", trial.files.name),
        });
    }
    // the rate the CSV is at, from its frame step; it must cover the whole trial
    let step = pred.frames.get(1).map_or(1, |f| f - pred.frames[0]).max(1);
    let expected = source_indices(n, SOURCE_FPS, SOURCE_FPS / step as f64);
    if pred.frames != expected {
        return Err(EvalError::File {
            file: file.to_owned(),
            detail: format!(
                "{} rows but {} has {} frames at {:.3} fps (every {step}th of {n}): predictions and ground truth differ in length",
                pred.frames.len(),
                trial.files.name,
                expected.len(),
                SOURCE_FPS / step as f64
            ),
        });
    }
    let labels = pred.frames.iter().map(|&f| trial.labels[f]).collect();
    let poses = pred
        .frames
        .iter()
        .map(|&f| psm_pose_targets(&trial.kinematics[f]))
        .collect();
    Ok((labels, poses))
}

/// Scores every `(trial name, CSV file name, predictions)` against the loaded trials,
/// F1 as today's MS-TCN eval.py computes it.
pub fn evaluate(
    preds: &[(String, String, Predictions)],
    trials: &BTreeMap<String, TrialData>,
) -> Result<EvalReport, EvalError> {
    evaluate_as(preds, trials, EvalPy::Current)
}

/// [`evaluate`] with the F1 segment ends of a given eval.py.
pub fn evaluate_as(
    preds: &[(String, String, Predictions)],
    trials: &BTreeMap<String, TrialData>,
    ends: EvalPy,
) -> Result<EvalReport, EvalError> {
    let mut per_trial = BTreeMap::new();
    let mut conf: Confusion<Gesture> = Confusion::default();
    let mut f1 = [F1Counts::default(); 3];
    let mut edit_sum = 0.0;
    let (mut pose_pred, mut pose_truth) = (Vec::new(), Vec::new());
    for (name, file, p) in preds {
        let trial = trials.get(name).ok_or_else(|| EvalError::File {
            file: file.clone(),
            detail: format!("no trial {name} in the root (kinematics/AllGestures/{name}.txt)"),
        })?;
        let (truth, poses) = truth_of(p, trial, file)?;
        conf.add(&p.labels, &truth);
        let counts = [0.1, 0.25, 0.5].map(|o| f1_counts_as(&p.labels, &truth, o, ends));
        for (acc, c) in f1.iter_mut().zip(&counts) {
            acc.add(*c);
        }
        let edit = edit_score(&p.labels, &truth);
        edit_sum += edit;
        let pose = p.poses.as_ref().map(|pp| {
            pose_pred.extend_from_slice(pp);
            pose_truth.extend_from_slice(&poses);
            pose_score(pp, &poses)
        });
        let right = p.labels.iter().zip(&truth).filter(|(a, b)| a == b).count();
        per_trial.insert(
            name.clone(),
            TrialScore {
                frames: truth.len(),
                accuracy: right as f64 / truth.len() as f64,
                edit,
                f1_10: counts[0].f1(),
                f1_25: counts[1].f1(),
                f1_50: counts[2].f1(),
                pose,
                correct: right,
                f1_counts: counts,
            },
        );
    }
    if preds.is_empty() {
        return Err(EvalError::File {
            file: "PRED".into(),
            detail: "no prediction CSV to score".into(),
        });
    }
    let labels = conf.labels();
    let matrix = labels
        .iter()
        .map(|t| labels.iter().map(|p| conf.get(*t, *p)).collect())
        .collect();
    Ok(EvalReport {
        trials: preds.len(),
        frames: conf.total(),
        accuracy: conf.correct() as f64 / conf.total().max(1) as f64,
        edit: edit_sum / preds.len() as f64,
        f1_10: f1[0].f1(),
        f1_25: f1[1].f1(),
        f1_50: f1[2].f1(),
        per_trial,
        per_class: labels
            .iter()
            .map(|g| (g.code().to_owned(), conf.precision_recall(*g)))
            .collect(),
        confusion: (labels.iter().map(|g| g.code().to_owned()).collect(), matrix),
        pose: (!pose_pred.is_empty()).then(|| pose_score(&pose_pred, &pose_truth)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::csv::POSE_COLUMNS;
    use m2v_data::classes::ClassMap;

    const HEADER: &str = "frame,time_s,gesture,surgeme,confidence";

    #[test]
    fn bad_rows_name_the_file_and_line() {
        let c = ClassMap::suturing();
        let e = parse_predictions(
            &format!("{HEADER}\n0,0,G2,POS-N,1\n10,0.3,G7,X,1\n"),
            "p.csv",
            &c,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("p.csv:3: label \"G7\" is not in the class set"),
            "{e}"
        );
        let e = parse_predictions(
            &format!("{HEADER}\n10,0,G2,POS-N,1\n0,0.3,G3,X,1\n"),
            "p.csv",
            &c,
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("p.csv:3: frame 0 does not come after"), "{e}");
        let e = parse_predictions(&format!("{HEADER}\n"), "p.csv", &c)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "p.csv: no prediction rows");
        let e = parse_predictions("a,b\n1,2\n", "p.csv", &c)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv:1: the header needs"), "{e}");
        let e = parse_predictions(&format!("{HEADER}\n0,0,G2\n"), "p.csv", &c)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv:2: 3 fields, the header has 5"), "{e}");
    }

    #[test]
    fn labels_and_poses_parse() {
        let c = ClassMap::suturing();
        let mut h = HEADER.to_owned();
        let mut row = "0,0,IDLE,IDLE,0.5".to_owned();
        for arm in ["psm1", "psm2"] {
            for k in POSE_COLUMNS {
                h.push_str(&format!(",{arm}_{k}"));
                row.push_str(",0.5");
            }
        }
        let p = parse_predictions(&format!("{h}\n{row}\n"), "p.csv", &c).unwrap();
        assert_eq!(p.labels, [Gesture::Idle]);
        assert_eq!(p.poses.unwrap()[0][1][7], 0.5);
    }
}
