//! `m2v eval --pred PRED --root ROOT [--json OUT]`: the CSVs in PRED (`m2v predict`'s)
//! scored against ROOT's transcriptions at the frames they name (`m2v_eval::score`):
//! accuracy pooled over frames, MS-TCN's edit (0..100, averaged over trials) and
//! F1@{10,25,50} (TP/FP/FN summed over trials), per trial, per class, and pose errors.
//! The scoring is [`m2v_eval::scoring`]'s; this module is its arguments and report.

use anyhow::Context;
use m2v_data::layout::Dataset;
use m2v_eval::bootstrap::{Intervals, intervals, paired_difference};
use m2v_eval::metrics::EvalPy;
use m2v_eval::score::EvalReport;
use m2v_eval::scoring::score_selected_as;
use std::path::{Path, PathBuf};

/// Arguments of `m2v eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The predictions directory (`<trial>.csv` files, as `m2v predict --out` writes).
    #[arg(long)]
    pred: PathBuf,
    /// The JIGSAWS-layout root (containing Suturing/) with the transcriptions.
    #[arg(long)]
    root: PathBuf,
    /// Write the scores as JSON here (never overwritten).
    #[arg(long)]
    json: Option<PathBuf>,
    /// The trials PRED must hold: `test` (the paper split's test trials), `validation`
    /// (its validation part, docs/contracts.md "Splits"), `all`,
    /// `present` (whatever CSVs are there), or names separated by commas. A missing one
    /// is an error naming it; CSVs of other trials are left out and named on stderr.
    #[arg(long, default_value = "test")]
    trials: String,
    /// F1@k as MS-TCN's eval.py of 2019 computed it (the last segment of a video one
    /// frame short), for comparison with older papers; the default is today's eval.py
    /// (yabufarha/ms-tcn PR #28, 2020-07-29).
    #[arg(long)]
    f1_2019: bool,
    /// Also give each score's 95 % interval from N bootstrap resamples of the trials
    /// (percentile; m2v_eval::bootstrap), and with --baseline the paired difference.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    bootstrap: Option<u32>,
    /// The seed of the bootstrap's draws (the same seed, the same interval).
    #[arg(long, default_value_t = 0, requires = "bootstrap")]
    seed: u64,
    /// Another predictions directory of the same trials: prints PRED - BASELINE with its
    /// paired 95 % interval (both resampled with the same trials).
    #[arg(long, value_name = "DIR", requires = "bootstrap")]
    baseline: Option<PathBuf>,
}

/// Runs `m2v eval`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    super::refuse_existing(args.json.as_deref())?;
    let ds = Dataset::open(&args.root, "Suturing")?;
    let ends = if args.f1_2019 {
        EvalPy::Published2019
    } else {
        EvalPy::Current
    };
    let r = score_selected_as(&args.pred, &ds, &args.trials, ends)?;
    let intervals = match args.bootstrap {
        Some(n) => Some(bootstrap_of(args, &ds, ends, &r, n as usize)?),
        None => None,
    };
    // the file first: a reader that stops early (`| head -1`) ends us by SIGPIPE
    if let Some(out) = &args.json {
        let mut v = serde_json::to_value(&r)?;
        if let (Some((iv, diff)), Some(obj)) = (&intervals, v.as_object_mut()) {
            obj.insert("bootstrap".into(), serde_json::to_value(iv)?);
            if let Some(d) = diff {
                obj.insert("paired_difference".into(), serde_json::to_value(d)?);
            }
        }
        super::write_new(out, &serde_json::to_string_pretty(&v)?)?;
    }
    println!(
        "{} trials, {} frames: accuracy {:.3}  edit {:.1}  F1@10 {:.3}  F1@25 {:.3}  F1@50 {:.3}",
        r.trials, r.frames, r.accuracy, r.edit, r.f1_10, r.f1_25, r.f1_50
    );
    println!(
        "{:<16} {:>6} {:>8} {:>6} {:>6} {:>6} {:>6}",
        "trial", "frames", "accuracy", "edit", "F1@10", "F1@25", "F1@50"
    );
    for (name, t) in &r.per_trial {
        println!(
            "{name:<16} {:>6} {:>8.3} {:>6.1} {:>6.3} {:>6.3} {:>6.3}",
            t.frames, t.accuracy, t.edit, t.f1_10, t.f1_25, t.f1_50
        );
    }
    if let Some((iv, diff)) = &intervals {
        print_intervals(iv, diff.as_ref(), args.baseline.as_deref());
    }
    let pr: Vec<String> = r
        .per_class
        .iter()
        .map(|(g, (p, rc))| format!("{g} {p:.2}/{rc:.2}"))
        .collect();
    println!("precision/recall per class: {}", pr.join("  "));
    if let Some(p) = &r.pose {
        println!(
            "pose ({} frames): position RMSE {:.2} / {:.2} cm, median quaternion loss {:.4} / {:.4}, median angle {:.1} / {:.1} deg (PSM1 / PSM2)",
            p.frames,
            p.rmse_cm[0],
            p.rmse_cm[1],
            p.median_quat_loss[0],
            p.median_quat_loss[1],
            p.median_angle_deg[0],
            p.median_angle_deg[1]
        );
    }
    Ok(())
}

/// The report's intervals, and with `--baseline` the paired difference against it.
fn bootstrap_of(
    args: &Args,
    ds: &Dataset,
    ends: EvalPy,
    r: &EvalReport,
    n: usize,
) -> anyhow::Result<(Intervals, Option<Intervals>)> {
    let iv = intervals(&[r.trial_counts()], n, args.seed)?;
    let Some(base) = &args.baseline else {
        return Ok((iv, None));
    };
    let b = score_selected_as(base, ds, &args.trials, ends)
        .with_context(|| format!("--baseline {}", base.display()))?;
    let (ta, tb): (Vec<&String>, Vec<&String>) =
        (r.per_trial.keys().collect(), b.per_trial.keys().collect());
    if ta != tb {
        anyhow::bail!(
            "--baseline {}: scores trials {tb:?}, --pred {} scores {ta:?}: a paired difference needs the same trials",
            base.display(),
            args.pred.display()
        );
    }
    let d = paired_difference(&[r.trial_counts()], &[b.trial_counts()], n, args.seed)?;
    Ok((iv, Some(d)))
}

fn print_intervals(iv: &Intervals, diff: Option<&Intervals>, baseline: Option<&Path>) {
    println!(
        "95 % intervals ({} bootstrap resamples of the {} trials, seed {}): accuracy {}  edit {:.1}  F1@10 {}  F1@25 {}  F1@50 {}",
        iv.resamples, iv.trials, iv.seed, iv.accuracy, iv.edit, iv.f1_10, iv.f1_25, iv.f1_50
    );
    if let (Some(d), Some(b)) = (diff, baseline) {
        println!(
            "minus {} (paired, the same resamples): accuracy {:+.3} [{:+.3}, {:+.3}]  edit {:+.1} [{:+.1}, {:+.1}]  F1@10 {:+.3} [{:+.3}, {:+.3}]",
            b.display(),
            d.accuracy.value,
            d.accuracy.lo,
            d.accuracy.hi,
            d.edit.value,
            d.edit.lo,
            d.edit.hi,
            d.f1_10.value,
            d.f1_10.lo,
            d.f1_10.hi
        );
    }
}
