//! `m2v data calibrate`: how hard a JIGSAWS-layout set is, measured two ways on the
//! paper's split at 3 fps: (a) frame accuracy of 1-nearest-neighbour on raw
//! downsampled pixels (capture1, 32x24 grey), (b) frame accuracy of a simple
//! sequence model on the ground-truth kinematics (k-NN over a +-1.3 s window of
//! standardised PSM positions, velocities and grippers, then a temporal majority
//! filter). A set where (a) is well below (b) shows gestures through motion, not
//! through appearance. Results go to stdout and, with --json, to a file.

use anyhow::Context as _;
use m2v_data::classes::Gesture;
use m2v_data::formats::{Arm, ArmState};
use m2v_data::layout::Dataset;
use m2v_data::resample::aligned_len;
use m2v_data::video::{ResampledReader, probe};
use std::path::PathBuf;

/// Arguments of `m2v data calibrate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset root (containing Suturing/).
    #[arg(long)]
    root: PathBuf,
    /// Rate of the evaluation.
    #[arg(long, default_value_t = 3.0, value_parser = super::frame_rate)]
    fps: f64,
    /// Write the figures as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

struct TrialSamples {
    pixels: Vec<Vec<f32>>,
    kin: Vec<Vec<f32>>,
    labels: Vec<Gesture>,
}

fn load(ds: &Dataset, name: &str, fps: f64) -> anyhow::Result<TrialSamples> {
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

/// Runs `m2v data calibrate`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let ds = Dataset::open(&args.root, "Suturing")?;
    let (train, test) = ds.paper_split();
    anyhow::ensure!(
        !train.is_empty() && !test.is_empty(),
        "the paper split needs at least 2 trials per surgeon"
    );
    let bar = indicatif::ProgressBar::new((train.len() + test.len()) as u64);
    let mut tr = Vec::new();
    for n in &train {
        tr.push(load(&ds, n, args.fps).with_context(|| format!("loading {n}"))?);
        bar.inc(1);
    }
    let mut te = Vec::new();
    for n in &test {
        te.push(load(&ds, n, args.fps).with_context(|| format!("loading {n}"))?);
        bar.inc(1);
    }
    bar.finish_and_clear();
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
    let half = (args.fps * 1.3).round() as isize;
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
    let acc_a = ok_a as f64 / n_a.max(1) as f64;
    let acc_b = ok_b as f64 / n_b.max(1) as f64;
    println!(
        "calibration of {} at {} fps, paper split ({} train / {} test trials):",
        args.root.display(),
        args.fps,
        train.len(),
        test.len()
    );
    println!(
        "  (a) 1-NN on raw 32x24 grey pixels:            frame accuracy {acc_a:.3} ({n_a} test frames)"
    );
    println!("  (b) windowed k-NN on kinematics + smoothing:  frame accuracy {acc_b:.3}");
    if let Some(p) = &args.json {
        let v = serde_json::json!({"fps": args.fps, "train_trials": train, "test_trials": test,
            "pixel_1nn_accuracy": acc_a, "kinematics_sequence_accuracy": acc_b, "test_frames": n_a});
        crate::commands::write_new(p, &serde_json::to_string_pretty(&v)?)?;
    }
    Ok(())
}
