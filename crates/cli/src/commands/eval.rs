//! `m2v eval --pred PRED --root ROOT [--json OUT]`: the CSVs in PRED (`m2v predict`'s)
//! scored against ROOT's transcriptions at the frames they name (`m2v_eval::score`):
//! accuracy pooled over frames, MS-TCN's edit (0..100, averaged over trials) and
//! F1@{10,25,50} (TP/FP/FN summed over trials), per trial, per class, and pose errors.
//! The scoring is [`m2v_eval::scoring`]'s; this module is its arguments and report.

use m2v_data::layout::Dataset;
use m2v_eval::metrics::EvalPy;
use m2v_eval::scoring::score_selected_as;
use std::path::PathBuf;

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
    /// The trials PRED must hold: `test` (the paper split's test trials), `all`,
    /// `present` (whatever CSVs are there), or names separated by commas. A missing one
    /// is an error naming it; CSVs of other trials are left out and named on stderr.
    #[arg(long, default_value = "test")]
    trials: String,
    /// F1@k as MS-TCN's eval.py of 2019 computed it (the last segment of a video one
    /// frame short), for comparison with older papers; the default is today's eval.py
    /// (yabufarha/ms-tcn PR #28, 2020-07-29).
    #[arg(long)]
    f1_2019: bool,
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
    // the file first: a reader that stops early (`| head -1`) ends us by SIGPIPE
    if let Some(out) = &args.json {
        super::write_new(out, &serde_json::to_string_pretty(&r)?)?;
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
