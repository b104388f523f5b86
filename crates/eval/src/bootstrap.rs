//! Percentile-bootstrap intervals for the segmentation scores, over test trials and over
//! runs (training seeds, generator draws): the statistics that RESULTS.md's headline
//! figures and every "A beats B" carry (issue 46).
//!
//! A resample draws the runs with replacement, then the trials with replacement (the
//! same trials for every run of that resample: a trial is a unit every run scored), and
//! computes each score as `m2v eval` does: accuracy pooled over the drawn trials' frames,
//! edit averaged over them, F1@k from their TP/FP/FN summed, then the mean over the drawn
//! runs. The interval is the 2.5 and 97.5 percentiles of `resamples` such values; the
//! point figure is the score on the data as it is. A paired difference draws the same
//! runs and trials for both sides, so it measures A - B on the same exam, which is how a
//! reviewer reads "A beats B". Seeded: the same inputs and seed give the same interval.
//!
//! ```
//! use m2v_eval::bootstrap::{TrialCounts, intervals};
//! use m2v_eval::metrics::F1Counts;
//! let f1 = [F1Counts { tp: 3, fp: 1, fn_: 1 }; 3];
//! let run: Vec<TrialCounts> = (0..8)
//!     .map(|i| TrialCounts { frames: 100, correct: 80 + i, edit: 85.0, f1 })
//!     .collect();
//! let iv = intervals(&[run], 1000, 7).unwrap();
//! assert!((iv.accuracy.value - 0.835).abs() < 1e-12);
//! assert!(iv.accuracy.lo <= iv.accuracy.value && iv.accuracy.value <= iv.accuracy.hi);
//! ```

use crate::EvalError;
use crate::metrics::F1Counts;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What one run scored on one trial: what the pooled scores are built from.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrialCounts {
    /// Frames scored.
    pub frames: usize,
    /// Frames labelled right.
    pub correct: usize,
    /// Edit score of the trial (0..100).
    pub edit: f64,
    /// F1@10, F1@25, F1@50 counts.
    pub f1: [F1Counts; 3],
}

/// A figure with its 95 % bootstrap interval.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Interval {
    /// The figure on the data as it is.
    pub value: f64,
    /// 2.5th percentile of the resampled figures.
    pub lo: f64,
    /// 97.5th percentile.
    pub hi: f64,
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = f.precision().unwrap_or(3);
        write!(
            f,
            "{:.p$} [{:.p$}, {:.p$}]",
            self.value,
            self.lo,
            self.hi,
            p = p
        )
    }
}

/// The segmentation scores with their intervals.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Intervals {
    /// Frame accuracy (0..1).
    pub accuracy: Interval,
    /// Edit (0..100).
    pub edit: Interval,
    /// F1@10 (0..1).
    #[serde(rename = "f1@10")]
    pub f1_10: Interval,
    /// F1@25.
    #[serde(rename = "f1@25")]
    pub f1_25: Interval,
    /// F1@50.
    #[serde(rename = "f1@50")]
    pub f1_50: Interval,
    /// Resamples drawn.
    pub resamples: usize,
    /// The seed they were drawn with.
    pub seed: u64,
    /// Runs resampled (training seeds, generator draws).
    pub runs: usize,
    /// Trials each run scored.
    pub trials: usize,
}

/// The five scores of some runs on some trials: `runs[r][t]` is run r on trial t;
/// `run_picks` and `trial_picks` are one resample's indices.
fn scores(runs: &[&[TrialCounts]], run_picks: &[usize], trial_picks: &[usize]) -> [f64; 5] {
    let mut sum = [0.0; 5];
    for &r in run_picks {
        let run = runs[r];
        let (mut frames, mut correct, mut edit) = (0usize, 0usize, 0.0);
        let mut f1 = [F1Counts::default(); 3];
        for &t in trial_picks {
            let c = &run[t];
            frames += c.frames;
            correct += c.correct;
            edit += c.edit;
            for (acc, k) in f1.iter_mut().zip(&c.f1) {
                acc.add(*k);
            }
        }
        sum[0] += correct as f64 / frames.max(1) as f64;
        sum[1] += edit / trial_picks.len().max(1) as f64;
        for k in 0..3 {
            sum[2 + k] += f1[k].f1();
        }
    }
    sum.map(|s| s / run_picks.len().max(1) as f64)
}

/// Checks that every run scored the same, non-zero number of trials.
fn check_shape(runs: &[&[TrialCounts]], what: &str) -> Result<usize, EvalError> {
    let trials = runs.first().map_or(0, |r| r.len());
    if trials == 0 {
        return Err(EvalError::Bootstrap {
            detail: format!("{what}: no run or no trial to resample"),
        });
    }
    if let Some((i, r)) = runs.iter().enumerate().find(|(_, r)| r.len() != trials) {
        return Err(EvalError::Bootstrap {
            detail: format!(
                "{what}: run {i} scored {} trials, run 0 scored {trials}: every run must score the same trials",
                r.len()
            ),
        });
    }
    Ok(trials)
}

/// `resamples` bootstrap draws of `f` (the five figures of one resample's run and trial
/// picks): each figure's percentile interval, around its `point` value.
fn percentile_intervals(
    point: [f64; 5],
    n_runs: usize,
    n_trials: usize,
    resamples: usize,
    seed: u64,
    f: impl Fn(&[usize], &[usize]) -> [f64; 5],
) -> [Interval; 5] {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draws: [Vec<f64>; 5] = Default::default();
    let (mut run_picks, mut trial_picks) = (vec![0; n_runs], vec![0; n_trials]);
    for _ in 0..resamples {
        for p in run_picks.iter_mut() {
            *p = rng.random_range(0..n_runs);
        }
        for p in trial_picks.iter_mut() {
            *p = rng.random_range(0..n_trials);
        }
        for (d, v) in draws.iter_mut().zip(f(&run_picks, &trial_picks)) {
            d.push(v);
        }
    }
    let mut out = [Interval {
        value: 0.0,
        lo: 0.0,
        hi: 0.0,
    }; 5];
    for ((o, d), value) in out.iter_mut().zip(draws.iter_mut()).zip(point) {
        d.sort_by(f64::total_cmp);
        *o = Interval {
            value,
            lo: percentile(d, 0.025),
            hi: percentile(d, 0.975),
        };
    }
    out
}

/// The `q` quantile of sorted `v` (linear between order statistics, as NumPy's default).
pub fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos - pos.floor());
    match v.get(i + 1) {
        Some(next) => v[i] + frac * (next - v[i]),
        None => v[i],
    }
}

fn assemble(
    iv: [Interval; 5],
    resamples: usize,
    seed: u64,
    runs: usize,
    trials: usize,
) -> Intervals {
    Intervals {
        accuracy: iv[0],
        edit: iv[1],
        f1_10: iv[2],
        f1_25: iv[3],
        f1_50: iv[4],
        resamples,
        seed,
        runs,
        trials,
    }
}

/// The scores of `runs` (each the same trials, in the same order) with their 95 %
/// intervals from `resamples` draws over runs and trials.
pub fn intervals(
    runs: &[Vec<TrialCounts>],
    resamples: usize,
    seed: u64,
) -> Result<Intervals, EvalError> {
    let runs: Vec<&[TrialCounts]> = runs.iter().map(Vec::as_slice).collect();
    let trials = check_shape(&runs, "the bootstrap")?;
    let all_runs: Vec<usize> = (0..runs.len()).collect();
    let all_trials: Vec<usize> = (0..trials).collect();
    let point = scores(&runs, &all_runs, &all_trials);
    let iv = percentile_intervals(point, runs.len(), trials, resamples, seed, |r, t| {
        scores(&runs, r, t)
    });
    Ok(assemble(iv, resamples, seed, runs.len(), trials))
}

/// A - B with 95 % intervals: both sides resampled with the same runs and trials (run i
/// of A is paired with run i of B, as the same training seed; trial t with trial t).
pub fn paired_difference(
    a: &[Vec<TrialCounts>],
    b: &[Vec<TrialCounts>],
    resamples: usize,
    seed: u64,
) -> Result<Intervals, EvalError> {
    let a: Vec<&[TrialCounts]> = a.iter().map(Vec::as_slice).collect();
    let b: Vec<&[TrialCounts]> = b.iter().map(Vec::as_slice).collect();
    let trials = check_shape(&a, "the paired bootstrap, side A")?;
    let trials_b = check_shape(&b, "the paired bootstrap, side B")?;
    if a.len() != b.len() || trials != trials_b {
        return Err(EvalError::Bootstrap {
            detail: format!(
                "a paired difference needs the same runs and trials on both sides: A has {} runs of {trials} trials, B {} of {trials_b}",
                a.len(),
                b.len()
            ),
        });
    }
    let diff = |r: &[usize], t: &[usize]| {
        let (sa, sb) = (scores(&a, r, t), scores(&b, r, t));
        std::array::from_fn(|k| sa[k] - sb[k])
    };
    let all_runs: Vec<usize> = (0..a.len()).collect();
    let all_trials: Vec<usize> = (0..trials).collect();
    let point = diff(&all_runs, &all_trials);
    let iv = percentile_intervals(point, a.len(), trials, resamples, seed, diff);
    Ok(assemble(iv, resamples, seed, a.len(), trials))
}

/// The sample standard deviation (n - 1), the one convention of every table; 0 for fewer
/// than two values.
pub fn sample_std(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(correct: &[usize]) -> Vec<TrialCounts> {
        correct
            .iter()
            .map(|&c| TrialCounts {
                frames: 100,
                correct: c,
                edit: c as f64,
                f1: [F1Counts {
                    tp: c / 10,
                    fp: 10 - c / 10,
                    fn_: 10 - c / 10,
                }; 3],
            })
            .collect()
    }

    #[test]
    fn equal_trials_give_a_zero_width_interval() {
        let iv = intervals(&[run(&[80; 6])], 500, 1).unwrap();
        assert_eq!(iv.accuracy.value, 0.8);
        assert_eq!((iv.accuracy.lo, iv.accuracy.hi), (0.8, 0.8));
        assert_eq!(iv.edit.value, 80.0);
    }

    #[test]
    fn the_interval_holds_the_figure_and_is_seeded() {
        let r = run(&[60, 70, 80, 90, 95, 85, 75, 65]);
        let a = intervals(std::slice::from_ref(&r), 2000, 3).unwrap();
        let b = intervals(&[r], 2000, 3).unwrap();
        assert_eq!(a, b);
        assert!((a.accuracy.value - 0.775).abs() < 1e-12);
        assert!(a.accuracy.lo < 0.775 && 0.775 < a.accuracy.hi, "{a:?}");
        // the trials' spread is 0.12 (sample std): the mean's 95 % interval is about
        // +-1.96 * 0.12 / sqrt(8) = +-0.08 (a little narrower: the bootstrap's n, not n-1)
        let half = (a.accuracy.hi - a.accuracy.lo) / 2.0;
        assert!((0.05..0.1).contains(&half), "{a:?}");
    }

    #[test]
    fn a_paired_difference_sees_a_small_constant_gain_that_separate_intervals_hide() {
        let b = run(&[60, 70, 80, 90, 95, 85, 75, 65]);
        let a = run(&[62, 72, 82, 92, 97, 87, 77, 67]);
        let d =
            paired_difference(std::slice::from_ref(&a), std::slice::from_ref(&b), 1000, 5).unwrap();
        assert!((d.accuracy.value - 0.02).abs() < 1e-12);
        assert!((d.accuracy.lo - 0.02).abs() < 1e-12 && (d.accuracy.hi - 0.02).abs() < 1e-12);
        let (ia, ib) = (
            intervals(&[a], 1000, 5).unwrap(),
            intervals(&[b], 1000, 5).unwrap(),
        );
        assert!(
            ia.accuracy.lo < ib.accuracy.hi,
            "the separate intervals overlap"
        );
    }

    #[test]
    fn runs_widen_the_interval_and_ragged_runs_are_refused() {
        let one = intervals(&[run(&[80; 8])], 1000, 2).unwrap();
        let two = intervals(&[run(&[70; 8]), run(&[90; 8])], 1000, 2).unwrap();
        assert_eq!(two.accuracy.value, 0.8);
        assert!(two.accuracy.hi - two.accuracy.lo > one.accuracy.hi - one.accuracy.lo);
        let e = intervals(&[run(&[80; 8]), run(&[80; 7])], 10, 0).unwrap_err();
        assert!(e.to_string().contains("run 1 scored 7 trials"), "{e}");
        let e = paired_difference(&[run(&[80; 8])], &[run(&[80; 7])], 10, 0).unwrap_err();
        assert!(e.to_string().contains("same runs and trials"), "{e}");
    }

    #[test]
    fn percentiles_and_the_sample_std_match_numpy() {
        // numpy.percentile([1, 2, 3, 4], [2.5, 97.5]) -> [1.075, 3.925]
        let v = [1.0, 2.0, 3.0, 4.0];
        assert!((percentile(&v, 0.025) - 1.075).abs() < 1e-12);
        assert!((percentile(&v, 0.975) - 3.925).abs() < 1e-12);
        // numpy.std([1, 2, 3, 4], ddof=1) -> 1.2909944487358056
        assert!((sample_std(&v) - 1.290_994_448_735_805_6).abs() < 1e-12);
        assert_eq!(sample_std(&[5.0]), 0.0);
    }
}
