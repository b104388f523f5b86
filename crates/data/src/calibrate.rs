//! How hard a JIGSAWS-layout set is, measured two ways on the
//! paper's split at 3 fps: (a) frame accuracy of 1-nearest-neighbour on raw
//! downsampled pixels (capture1, 32x24 grey), (b) frame accuracy of a simple
//! sequence model on the ground-truth kinematics (k-NN over a +-1.3 s window of
//! standardised PSM positions, velocities and grippers, then a temporal majority
//! filter). A set where (a) is well below (b) shows gestures through motion, not
//! through appearance. `m2v data calibrate` prints it.

use crate::DataError;
use crate::classes::Gesture;
use crate::formats::{Arm, ArmState};
use crate::layout::Dataset;
use crate::resample::aligned_len;
use crate::video::{ResampledReader, probe};

/// The two figures of a set, on the paper split.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Calibration {
    /// Rate of the evaluation.
    pub fps: f64,
    /// The paper split's training trials.
    pub train_trials: Vec<String>,
    /// Its test trials.
    pub test_trials: Vec<String>,
    /// (a): 1-NN on raw 32x24 grey pixels.
    pub pixel_1nn_accuracy: f64,
    /// (b): windowed k-NN on kinematics + smoothing.
    pub kinematics_sequence_accuracy: f64,
    /// Test frames scored.
    pub test_frames: usize,
}

struct TrialSamples {
    pixels: Vec<Vec<f32>>,
    kin: Vec<Vec<f32>>,
    labels: Vec<Gesture>,
}

fn load(ds: &Dataset, name: &str, fps: f64) -> Result<TrialSamples, DataError> {
    let t = ds.trial(name)?;
    let d = ds.load(t)?;
    let info = probe(&t.video[0])?;
    let n = aligned_len(name, info.frames, d.kinematics.len());
    let mut reader = ResampledReader::open(&t.video[0], Some((32, 24)), n, info.fps, fps, true)?;
    let keep = reader.keep().to_vec();
    let mut buf = Vec::new();
    let mut pixels = Vec::with_capacity(keep.len());
    while reader.next_frame(&mut buf)?.is_some() {
        pixels.push(
            buf.chunks(3)
                .map(|p| (f32::from(p[0]) + f32::from(p[1]) + f32::from(p[2])) / 3.0)
                .collect(),
        );
    }
    let kin = keep[..pixels.len()]
        .iter()
        .map(|&s| {
            let row = &d.kinematics[s];
            let mut f = Vec::with_capacity(14);
            for arm in [Arm::PsmL, Arm::PsmR] {
                let a = ArmState::from_row(row, arm);
                f.extend(a.position_m.iter().map(|v| *v as f32));
                f.extend(a.linear_velocity.iter().map(|v| *v as f32));
                f.push(a.gripper_angle as f32);
            }
            f
        })
        .collect();
    let labels = keep[..pixels.len()].iter().map(|&s| d.labels[s]).collect();
    Ok(TrialSamples {
        pixels,
        kin,
        labels,
    })
}

fn dist2(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Windowed, standardised kinematic features of a trial.
fn windows(kin: &[Vec<f32>], mean: &[f32], std: &[f32], half: isize) -> Vec<Vec<f32>> {
    let n = kin.len() as isize;
    (0..n)
        .map(|i| {
            let mut f = Vec::new();
            for o in -half..=half {
                let j = (i + o).clamp(0, n - 1) as usize;
                f.extend(
                    kin[j]
                        .iter()
                        .zip(mean)
                        .zip(std)
                        .map(|((v, m), s)| (v - m) / s),
                );
            }
            f
        })
        .collect()
}

fn majority(labels: &[Gesture], half: usize) -> Vec<Gesture> {
    (0..labels.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(labels.len());
            let mut counts = std::collections::BTreeMap::new();
            for l in &labels[lo..hi] {
                *counts.entry(*l).or_insert(0usize) += 1;
            }
            counts
                .into_iter()
                .max_by_key(|(l, c)| (*c, *l == labels[i]))
                .map(|(l, _)| l)
                .unwrap_or(labels[i])
        })
        .collect()
}

/// Calibrates `ds` at `fps` on the paper split; `progress` is called after each trial is
/// loaded.
pub fn calibrate(
    ds: &Dataset,
    fps: f64,
    progress: &mut dyn FnMut(),
) -> Result<Calibration, DataError> {
    let (train, test) = ds.paper_split();
    if train.is_empty() || test.is_empty() {
        return Err(DataError::Layout {
            path: ds.root.display().to_string(),
            detail: "the paper split needs at least 2 trials per surgeon".into(),
        });
    }
    let mut tr = Vec::new();
    for n in &train {
        tr.push(load(ds, n, fps)?);
        progress();
    }
    let mut te = Vec::new();
    for n in &test {
        te.push(load(ds, n, fps)?);
        progress();
    }
    // (a) 1-NN on pixels
    let train_px: Vec<(&Vec<f32>, Gesture)> = tr
        .iter()
        .flat_map(|t| t.pixels.iter().zip(t.labels.iter().copied()))
        .collect();
    let (mut ok_a, mut n_a) = (0usize, 0usize);
    for t in &te {
        for (p, l) in t.pixels.iter().zip(&t.labels) {
            let best = train_px
                .iter()
                .min_by(|a, b| dist2(a.0, p).total_cmp(&dist2(b.0, p)))
                .map(|x| x.1);
            ok_a += usize::from(best == Some(*l));
            n_a += 1;
        }
    }
    // (b) windowed k-NN on kinematics + majority filter
    let dims = tr[0].kin[0].len();
    let all: Vec<&Vec<f32>> = tr.iter().flat_map(|t| t.kin.iter()).collect();
    let mean: Vec<f32> = (0..dims)
        .map(|d| all.iter().map(|v| v[d]).sum::<f32>() / all.len() as f32)
        .collect();
    let std: Vec<f32> = (0..dims)
        .map(|d| {
            (all.iter().map(|v| (v[d] - mean[d]).powi(2)).sum::<f32>() / all.len() as f32)
                .sqrt()
                .max(1e-6)
        })
        .collect();
    let half = (fps * 1.3).round() as isize;
    let train_w: Vec<(Vec<f32>, Gesture)> = tr
        .iter()
        .flat_map(|t| {
            windows(&t.kin, &mean, &std, half)
                .into_iter()
                .zip(t.labels.iter().copied())
        })
        .collect();
    let k = 7;
    let (mut ok_b, mut n_b) = (0usize, 0usize);
    for t in &te {
        let w = windows(&t.kin, &mean, &std, half);
        let raw: Vec<Gesture> = w
            .iter()
            .map(|f| {
                let mut d: Vec<(f32, Gesture)> =
                    train_w.iter().map(|(g, l)| (dist2(g, f), *l)).collect();
                d.select_nth_unstable_by(k, |a, b| a.0.total_cmp(&b.0));
                let mut votes = std::collections::BTreeMap::new();
                for (_, l) in &d[..k] {
                    *votes.entry(*l).or_insert(0usize) += 1;
                }
                votes
                    .into_iter()
                    .max_by_key(|(_, c)| *c)
                    .map(|(l, _)| l)
                    .unwrap_or(Gesture::Idle)
            })
            .collect();
        let smooth = majority(&raw, 2);
        for (p, l) in smooth.iter().zip(&t.labels) {
            ok_b += usize::from(p == l);
            n_b += 1;
        }
    }
    Ok(Calibration {
        fps,
        train_trials: train,
        test_trials: test,
        pixel_1nn_accuracy: ok_a as f64 / n_a.max(1) as f64,
        kinematics_sequence_accuracy: ok_b as f64 / n_b.max(1) as f64,
        test_frames: n_a,
    })
}
