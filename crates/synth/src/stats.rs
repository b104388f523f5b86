//! The statistics that say whether a JIGSAWS-layout set moves like real JIGSAWS
//! Suturing (`m2v data stats`): label statistics (gestures per trial, mean segment
//! length, share of frames, the most frequent transitions), motion statistics (PSM
//! tool-tip speed, gripper angle) and how well a frame classifier reads the gesture
//! from the kinematics, all at one rate (3 fps, the paper's, Sec. IV) on the paper's
//! split. [`real_jigsaws`] holds the figures measured on the released JIGSAWS
//! Suturing transcriptions and kinematics with the same definitions; [`compare`] puts a
//! set beside them.
//!
//! Definitions (the same code for every set):
//! - a *segment* is a run of equal labels at the stats rate; IDLE runs are not
//!   segments (they are frames outside every transcribed gesture);
//! - *transitions* are pairs of consecutive segments (IDLE runs skipped);
//! - *tool-tip speed* is |p(i+1) - p(i)| x rate of each PSM's position column, both PSMs
//!   pooled, in mm/s; the *gripper angle* pools both PSMs' gripper columns (rad);
//! - the *classifiers* say how hard the set is to read: 1-nearest-neighbour on the 76
//!   kinematics columns standardised with the training frames' mean and deviation, and
//!   gradient boosting on those columns plus the tool-tip and gripper deltas at +-1 s and
//!   +-2 s (scikit-learn, `scripts/stats_gb.py`, which `m2v data stats` runs), both
//!   trained on the paper's training trials and scored on its test trials, both to be
//!   within 0.03 of real JIGSAWS'; *majority* is the share of test frames whose label is
//!   the most frequent training label.

use m2v_data::DataError;
use m2v_data::classes::Gesture;
use m2v_data::formats::{Arm, ArmState, KINEMATICS_COLUMNS};
use m2v_data::layout::TrialData;
use m2v_data::resample::source_indices;
use std::collections::BTreeMap;

/// One trial at the stats rate.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSeries {
    /// Trial name.
    pub name: String,
    /// Label of each sample.
    pub labels: Vec<Gesture>,
    /// Kinematics row of each sample.
    pub kinematics: Vec<[f64; KINEMATICS_COLUMNS]>,
}

/// `d` (30 Hz JIGSAWS) resampled to `fps` by the project's one frame mapping.
pub fn at_rate(d: &TrialData, source_fps: f64, fps: f64) -> TrialSeries {
    let idx = source_indices(d.kinematics.len(), source_fps, fps);
    TrialSeries {
        name: d.files.name.clone(),
        labels: idx.iter().map(|&i| d.labels[i]).collect(),
        kinematics: idx.iter().map(|&i| d.kinematics[i]).collect(),
    }
}

/// A set's statistics.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Stats {
    /// Rate (fps).
    pub fps: f64,
    /// Trials.
    pub trials: usize,
    /// Segments (gesture runs) per trial, averaged.
    pub gestures_per_trial: f64,
    /// Mean segment length per gesture (s).
    pub mean_segment_s: BTreeMap<String, f64>,
    /// Share of all frames per label, IDLE included.
    pub share_of_frames: BTreeMap<String, f64>,
    /// Transition counts over all trials, most frequent first (`"G2>G3"`, count).
    pub transitions: Vec<(String, usize)>,
    /// PSM tool-tip speed, 10th / 50th / 90th percentile (mm/s).
    pub tip_speed_mm_s: [f64; 3],
    /// PSM gripper angle, 5th and 95th percentile (rad).
    pub gripper_rad: [f64; 2],
    /// Frame accuracy of 1-NN on standardised kinematics (paper split).
    pub knn_accuracy: f64,
    /// Frame accuracy of gradient boosting on the kinematics and their deltas
    /// (`scripts/stats_gb.py`); `None` where it was not measured.
    pub gradient_boosting_accuracy: Option<f64>,
    /// Frame accuracy of always answering the most frequent training label.
    pub majority_accuracy: f64,
    /// Test frames the accuracies are over.
    pub test_frames: usize,
}

/// The same statistics of real JIGSAWS Suturing (39 transcriptions, 38 kinematics
/// files, public copies of the release; issue 13 of this project), where known.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Reference {
    /// Segments per trial.
    pub gestures_per_trial: f64,
    /// Mean segment length per gesture (s).
    pub mean_segment_s: Vec<(&'static str, f64)>,
    /// Share of frames.
    pub share_of_frames: Vec<(&'static str, f64)>,
    /// The 8 most frequent transitions with their counts.
    pub transitions: Vec<(&'static str, usize)>,
    /// Trials the transition counts are over.
    pub transition_trials: usize,
    /// Tool-tip speed p10 / p50 / p90 (mm/s).
    pub tip_speed_mm_s: [f64; 3],
    /// Gripper angle p5 / p95 (rad).
    pub gripper_rad: [f64; 2],
    /// 1-NN on standardised kinematics.
    pub knn_accuracy: f64,
    /// Gradient boosting on the kinematics + deltas at +-1 s and +-2 s (scikit-learn;
    /// `scripts/stats_gb.py` measures it on any set).
    pub gradient_boosting_accuracy: f64,
    /// Majority class.
    pub majority_accuracy: f64,
}

/// Real JIGSAWS Suturing at 3 fps on the paper's split.
pub fn real_jigsaws() -> Reference {
    Reference {
        gestures_per_trial: 19.9,
        mean_segment_s: vec![
            ("G1", 2.1),
            ("G2", 3.5),
            ("G3", 8.7),
            ("G4", 4.5),
            ("G5", 3.0),
            ("G6", 4.8),
            ("G8", 6.5),
            ("G9", 3.0),
            ("G10", 12.2),
            ("G11", 7.4),
        ],
        share_of_frames: vec![
            ("G3", 0.328),
            ("G6", 0.186),
            ("G2", 0.136),
            ("G4", 0.127),
            ("G11", 0.069),
            ("G8", 0.065),
            ("G5", 0.026),
            ("G9", 0.017),
            ("IDLE", 0.018),
            ("G1", 0.015),
            ("G10", 0.012),
        ],
        transitions: vec![
            ("G2>G3", 153),
            ("G3>G6", 148),
            ("G4>G2", 105),
            ("G6>G4", 98),
            ("G8>G2", 40),
            ("G6>G11", 33),
            ("G1>G5", 28),
            ("G5>G8", 27),
        ],
        transition_trials: 39,
        tip_speed_mm_s: [0.4, 5.0, 28.6],
        gripper_rad: [-1.02, 0.51],
        knn_accuracy: 0.813,
        gradient_boosting_accuracy: 0.908,
        majority_accuracy: 0.347,
    }
}

/// Percentile `q` (0..1) of `v` (sorted in place), linear between samples.
pub fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let x = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (x - lo as f64)
}

/// Runs of equal labels: (label, length).
fn runs(labels: &[Gesture]) -> Vec<(Gesture, usize)> {
    let mut out: Vec<(Gesture, usize)> = Vec::new();
    for &l in labels {
        match out.last_mut() {
            Some((g, n)) if *g == l => *n += 1,
            _ => out.push((l, 1)),
        }
    }
    out
}

fn standardise(
    rows: &[&[f64; KINEMATICS_COLUMNS]],
) -> ([f64; KINEMATICS_COLUMNS], [f64; KINEMATICS_COLUMNS]) {
    let n = rows.len().max(1) as f64;
    let mut mean = [0.0; KINEMATICS_COLUMNS];
    let mut std = [0.0; KINEMATICS_COLUMNS];
    for r in rows {
        for (m, v) in mean.iter_mut().zip(r.iter()) {
            *m += v / n;
        }
    }
    for r in rows {
        for ((s, v), m) in std.iter_mut().zip(r.iter()).zip(&mean) {
            *s += (v - m) * (v - m) / n;
        }
    }
    for s in &mut std {
        *s = s.sqrt().max(1e-9);
    }
    (mean, std)
}

/// The statistics of `all` trials at `fps`; the classifiers train on the trials
/// `train` and are scored on `test` (indices into `all`).
pub fn compute(
    all: &[TrialSeries],
    train: &[usize],
    test: &[usize],
    fps: f64,
) -> Result<Stats, DataError> {
    let bad = |detail: String| DataError::Layout {
        path: "stats".into(),
        detail,
    };
    if all.is_empty() {
        return Err(bad("no trial to compute statistics over".into()));
    }
    if let Some(t) = all.iter().find(|t| t.labels.is_empty()) {
        return Err(bad(format!("{}: empty trial (no frame)", t.name)));
    }
    if let Some(t) = all.iter().find(|t| t.labels.len() != t.kinematics.len()) {
        return Err(bad(format!(
            "{}: {} labels but {} kinematics rows",
            t.name,
            t.labels.len(),
            t.kinematics.len()
        )));
    }
    let labels = label_stats(all, fps);
    let (tip_speed_mm_s, gripper_rad) = motion_stats(all, fps);
    let (knn_accuracy, majority_accuracy, test_frames) = nearest_neighbour(all, train, test)?;
    Ok(Stats {
        fps,
        trials: all.len(),
        gestures_per_trial: labels.segments as f64 / all.len() as f64,
        mean_segment_s: labels.mean_segment_s,
        share_of_frames: labels.share_of_frames,
        transitions: labels.transitions,
        tip_speed_mm_s,
        gripper_rad,
        knn_accuracy,
        gradient_boosting_accuracy: None,
        majority_accuracy,
        test_frames,
    })
}

/// The annotations' statistics of a set.
struct LabelStats {
    segments: usize,
    mean_segment_s: BTreeMap<String, f64>,
    share_of_frames: BTreeMap<String, f64>,
    transitions: Vec<(String, usize)>,
}

/// Segments, their mean length per gesture, each gesture's share of the frames and the
/// transitions between gestures, most frequent first.
fn label_stats(all: &[TrialSeries], fps: f64) -> LabelStats {
    let mut frames: BTreeMap<Gesture, usize> = BTreeMap::new();
    let mut seg_frames: BTreeMap<Gesture, (usize, usize)> = BTreeMap::new();
    let mut transitions: BTreeMap<(Gesture, Gesture), usize> = BTreeMap::new();
    let mut segments = 0usize;
    for t in all {
        let segs: Vec<(Gesture, usize)> = runs(&t.labels)
            .into_iter()
            .inspect(|(g, n)| *frames.entry(*g).or_default() += n)
            .filter(|(g, _)| *g != Gesture::Idle)
            .collect();
        segments += segs.len();
        for (g, n) in &segs {
            let e = seg_frames.entry(*g).or_default();
            e.0 += 1;
            e.1 += n;
        }
        for w in segs.windows(2) {
            *transitions.entry((w[0].0, w[1].0)).or_default() += 1;
        }
    }
    let total: usize = frames.values().sum();
    let mean_segment_s = seg_frames
        .iter()
        .map(|(g, (count, n))| (g.code().to_owned(), *n as f64 / *count as f64 / fps))
        .collect();
    let share_of_frames = frames
        .iter()
        .map(|(g, n)| (g.code().to_owned(), *n as f64 / total as f64))
        .collect();
    let mut transitions: Vec<(String, usize)> = transitions
        .into_iter()
        .map(|((a, b), n)| (format!("{}>{}", a.code(), b.code()), n))
        .collect();
    transitions.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    LabelStats {
        segments,
        mean_segment_s,
        share_of_frames,
        transitions,
    }
}

/// The tool tips' speed percentiles (10, 50, 90 %, mm/s) and the grippers' angle
/// percentiles (5, 95 %, rad), both arms.
fn motion_stats(all: &[TrialSeries], fps: f64) -> ([f64; 3], [f64; 2]) {
    let mut speeds = Vec::new();
    let mut grippers = Vec::new();
    for t in all {
        for arm in [Arm::PsmL, Arm::PsmR] {
            let states: Vec<ArmState> = t
                .kinematics
                .iter()
                .map(|r| ArmState::from_row(r, arm))
                .collect();
            for w in states.windows(2) {
                let d: f64 = (0..3)
                    .map(|k| (w[1].position_m[k] - w[0].position_m[k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                speeds.push(d * fps * 1000.0);
            }
            grippers.extend(states.iter().map(|s| s.gripper_angle));
        }
    }
    let tip_speed_mm_s = [
        percentile(&mut speeds, 0.1),
        percentile(&mut speeds, 0.5),
        percentile(&mut speeds, 0.9),
    ];
    let gripper_rad = [
        percentile(&mut grippers, 0.05),
        percentile(&mut grippers, 0.95),
    ];
    (tip_speed_mm_s, gripper_rad)
}

/// The 1-NN classifier on standardised kinematics rows (train trials -> test trials),
/// and the majority class, as accuracies over the test frames, and their number.
fn nearest_neighbour(
    all: &[TrialSeries],
    train: &[usize],
    test: &[usize],
) -> Result<(f64, f64, usize), DataError> {
    let bad = |detail: String| DataError::Layout {
        path: "stats".into(),
        detail,
    };
    if train.is_empty() || test.is_empty() {
        return Err(bad(
            "the paper split needs at least 2 trials per surgeon (a train and a test trial)".into(),
        ));
    }
    if let Some(&i) = train.iter().chain(test).find(|&&i| i >= all.len()) {
        return Err(bad(format!("trial index {i} out of range")));
    }
    let train_rows: Vec<(&[f64; KINEMATICS_COLUMNS], Gesture)> = train
        .iter()
        .flat_map(|&i| all[i].kinematics.iter().zip(all[i].labels.iter().copied()))
        .collect();
    let (mean, std) = standardise(&train_rows.iter().map(|r| r.0).collect::<Vec<_>>());
    let z = |r: &[f64; KINEMATICS_COLUMNS]| -> Vec<f32> {
        r.iter()
            .zip(&mean)
            .zip(&std)
            .map(|((v, m), s)| ((v - m) / s) as f32)
            .collect()
    };
    let train_z: Vec<(Vec<f32>, Gesture)> = train_rows.iter().map(|(r, l)| (z(r), *l)).collect();
    let mut counts: BTreeMap<Gesture, usize> = BTreeMap::new();
    for (_, l) in &train_rows {
        *counts.entry(*l).or_default() += 1;
    }
    let majority = counts
        .iter()
        .max_by_key(|(_, n)| **n)
        .map(|(g, _)| *g)
        .unwrap_or(Gesture::Idle);
    let (mut ok_knn, mut ok_major, mut n_test) = (0usize, 0usize, 0usize);
    for &i in test {
        for (r, l) in all[i].kinematics.iter().zip(&all[i].labels) {
            let q = z(r);
            let best = train_z
                .iter()
                .map(|(f, g)| {
                    let d: f32 = f.iter().zip(&q).map(|(a, b)| (a - b) * (a - b)).sum();
                    (d, *g)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|x| x.1);
            ok_knn += usize::from(best == Some(*l));
            ok_major += usize::from(majority == *l);
            n_test += 1;
        }
    }
    Ok((
        ok_knn as f64 / n_test.max(1) as f64,
        ok_major as f64 / n_test.max(1) as f64,
        n_test,
    ))
}

/// One statistic beside the real figure.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Check {
    /// What it is, e.g. `share G3`.
    pub name: String,
    /// This set's value.
    pub ours: f64,
    /// Real JIGSAWS'.
    pub real: f64,
    /// The bound it must meet: within 25 % of the real value; for the classifiers'
    /// accuracies within 0.03, for the majority class within 0.1.
    pub bound: String,
    /// Whether it does.
    pub ok: bool,
}

/// Every statistic of `s` beside `real`: relative ones within 25 %, the classifiers
/// within 0.03 (gradient boosting where measured), the majority class within 0.1.
/// Transition counts are scaled to the reference's number of trials.
pub fn compare(s: &Stats, real: &Reference) -> Vec<Check> {
    let rel = |name: String, ours: f64, real: f64| Check {
        ok: (ours - real).abs() <= 0.25 * real.abs(),
        bound: "within 25 %".into(),
        name,
        ours,
        real,
    };
    let abs = |name: String, ours: f64, real: f64, by: f64| Check {
        ok: (ours - real).abs() <= by + 1e-12,
        bound: format!("within {by}"),
        name,
        ours,
        real,
    };
    let mut out = vec![rel(
        "gestures per trial".into(),
        s.gestures_per_trial,
        real.gestures_per_trial,
    )];
    for (g, v) in &real.mean_segment_s {
        let ours = s.mean_segment_s.get(*g).copied().unwrap_or(0.0);
        out.push(rel(format!("mean segment {g} (s)"), ours, *v));
    }
    for (g, v) in &real.share_of_frames {
        let ours = s.share_of_frames.get(*g).copied().unwrap_or(0.0);
        out.push(rel(format!("share {g}"), ours, *v));
    }
    let scale = real.transition_trials as f64 / s.trials.max(1) as f64;
    for (t, n) in &real.transitions {
        let ours = s
            .transitions
            .iter()
            .find(|(k, _)| k == t)
            .map_or(0.0, |(_, c)| *c as f64 * scale);
        out.push(rel(
            format!("transitions {t} (per {} trials)", real.transition_trials),
            ours,
            *n as f64,
        ));
    }
    for (i, p) in ["p10", "p50", "p90"].iter().enumerate() {
        out.push(rel(
            format!("tool-tip speed {p} (mm/s)"),
            s.tip_speed_mm_s[i],
            real.tip_speed_mm_s[i],
        ));
    }
    for (i, p) in ["p5", "p95"].iter().enumerate() {
        out.push(rel(
            format!("gripper angle {p} (rad)"),
            s.gripper_rad[i],
            real.gripper_rad[i],
        ));
    }
    out.push(abs(
        "1-NN on standardised kinematics".into(),
        s.knn_accuracy,
        real.knn_accuracy,
        0.03,
    ));
    if let Some(gb) = s.gradient_boosting_accuracy {
        out.push(abs(
            "gradient boosting on kinematics + deltas".into(),
            gb,
            real.gradient_boosting_accuracy,
            0.03,
        ));
    }
    out.push(abs(
        "majority class".into(),
        s.majority_accuracy,
        real.majority_accuracy,
        0.1,
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use Gesture::*;

    fn series(name: &str, labels: &[Gesture], x_mm: impl Fn(usize) -> f64) -> TrialSeries {
        let kinematics = (0..labels.len())
            .map(|i| {
                let mut r = [0.0; KINEMATICS_COLUMNS];
                let mut s = ArmState::from_row(&r, Arm::PsmL);
                s.position_m = [x_mm(i) / 1000.0, 0.0, 0.0];
                s.gripper_angle = labels[i] as usize as f64 * 0.1;
                s.write_row(&mut r, Arm::PsmL);
                s.write_row(&mut r, Arm::PsmR);
                r
            })
            .collect();
        TrialSeries {
            name: name.into(),
            labels: labels.to_vec(),
            kinematics,
        }
    }

    #[test]
    fn label_statistics_count_runs_without_idle() {
        let a = series("a", &[Idle, G1, G1, G5, G5, G5, Idle, G8, G2, G2], |i| {
            i as f64
        });
        let b = series("b", &[G1, G5, G5, G2, G2, G2], |i| 2.0 * i as f64);
        let s = compute(&[a, b], &[0], &[1], 3.0).unwrap();
        assert_eq!(s.gestures_per_trial, 3.5); // G1 G5 G8 G2 | G1 G5 G2
        assert_eq!(s.mean_segment_s["G5"], 2.5 / 3.0);
        assert_eq!(s.share_of_frames["IDLE"], 2.0 / 16.0);
        assert_eq!(s.transitions[0], ("G1>G5".to_owned(), 2));
        assert!(s.transitions.contains(&("G5>G8".to_owned(), 1))); // across the IDLE run
        // speeds: 3 mm/s (trial a) and 6 mm/s (b), per arm
        assert_eq!(s.tip_speed_mm_s[0], 3.0);
        assert_eq!(s.tip_speed_mm_s[2], 6.0);
        // the classifier reads the gripper column (label-coded here): exact on trial b
        assert_eq!(s.knn_accuracy, 1.0);
        assert_eq!(s.test_frames, 6);
    }

    #[test]
    fn percentiles_interpolate() {
        let mut v = vec![4.0, 1.0, 3.0, 2.0];
        assert_eq!(percentile(&mut v, 0.5), 2.5);
        assert_eq!(percentile(&mut v, 0.0), 1.0);
        assert_eq!(percentile(&mut v, 1.0), 4.0);
    }

    #[test]
    fn bad_input_names_the_trial() {
        let mut a = series("Suturing_B001", &[G1, G1], |_| 0.0);
        a.kinematics.pop();
        let e = compute(&[a], &[0], &[0], 3.0).unwrap_err().to_string();
        assert!(
            e.contains("Suturing_B001: 2 labels but 1 kinematics rows"),
            "{e}"
        );
        let e = compute(&[series("x", &[], |_| 0.0)], &[], &[], 3.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("x: empty trial"), "{e}");
    }

    #[test]
    fn the_real_figures_pass_their_own_bounds() {
        let r = real_jigsaws();
        let s = Stats {
            fps: 3.0,
            trials: 39,
            gestures_per_trial: r.gestures_per_trial,
            mean_segment_s: r
                .mean_segment_s
                .iter()
                .map(|(g, v)| ((*g).to_owned(), *v))
                .collect(),
            share_of_frames: r
                .share_of_frames
                .iter()
                .map(|(g, v)| ((*g).to_owned(), *v))
                .collect(),
            transitions: r
                .transitions
                .iter()
                .map(|(t, n)| ((*t).to_owned(), *n))
                .collect(),
            tip_speed_mm_s: r.tip_speed_mm_s,
            gripper_rad: r.gripper_rad,
            knn_accuracy: r.knn_accuracy,
            gradient_boosting_accuracy: Some(r.gradient_boosting_accuracy),
            majority_accuracy: r.majority_accuracy,
            test_frames: 1,
        };
        let checks = compare(&s, &r);
        assert!(checks.iter().all(|c| c.ok));
        assert!(
            checks
                .iter()
                .any(|c| c.name.starts_with("gradient boosting"))
        );
        // the classifiers' bound is 0.03: an easier set is out
        let easy = Stats {
            knn_accuracy: r.knn_accuracy + 0.04,
            ..s
        };
        let out: Vec<_> = compare(&easy, &r).into_iter().filter(|c| !c.ok).collect();
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].bound, "within 0.03");
    }
}
