//! `m2v eval --pred PRED --root ROOT [--json OUT]`: the CSVs in PRED (`m2v predict`'s)
//! scored against ROOT's transcriptions at the frames they name (`m2v_eval::score`):
//! accuracy pooled over frames, MS-TCN's edit (0..100, averaged over trials) and
//! F1@{10,25,50} (TP/FP/FN summed over trials), per trial, per class, and pose errors.

use anyhow::Context as _;
use m2v_data::classes::ClassMap;
use m2v_data::layout::Dataset;
use m2v_eval::metrics::EvalPy;
use m2v_eval::score::{EvalReport, Predictions, evaluate_as, parse_predictions};
use std::collections::BTreeMap;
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

/// The trials `--trials` names, or `None` for `present`.
fn expected_trials(sel: &str, ds: &Dataset) -> anyhow::Result<Option<Vec<String>>> {
    Ok(match sel {
        "present" => None,
        "test" => Some(ds.paper_split().1),
        "all" => Some(ds.trials.iter().map(|t| t.name.clone()).collect()),
        names => {
            let v: Vec<String> = names
                .split(',')
                .map(str::trim)
                .filter(|n| !n.is_empty())
                .map(String::from)
                .collect();
            anyhow::ensure!(!v.is_empty(), "--trials {names:?}: no trial named");
            Some(v)
        }
    })
}

/// Scores the CSVs in `pred` of the trials `sel` names (see `--trials`) against `ds`'s
/// transcriptions.
pub fn score_selected(pred: &Path, ds: &Dataset, sel: &str) -> anyhow::Result<EvalReport> {
    score_selected_as(pred, ds, sel, EvalPy::Current)
}

/// [`score_selected`] with the F1 segment ends of a given eval.py.
pub fn score_selected_as(
    pred: &Path,
    ds: &Dataset,
    sel: &str,
    ends: EvalPy,
) -> anyhow::Result<EvalReport> {
    let mut csvs: Vec<PathBuf> = std::fs::read_dir(pred)
        .with_context(|| format!("reading {}", pred.display()))?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .collect();
    csvs.sort();
    anyhow::ensure!(!csvs.is_empty(), "{}: no .csv predictions", pred.display());
    if let Some(want) = expected_trials(sel, ds)? {
        let stem = |p: &PathBuf| {
            p.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        let have: std::collections::BTreeSet<String> = csvs.iter().map(stem).collect();
        let missing: Vec<&String> = want.iter().filter(|n| !have.contains(*n)).collect();
        if !missing.is_empty() {
            anyhow::bail!(
                "{}: no predictions of {} of the {} trials --trials {sel} names: {} (nothing scored)",
                pred.display(),
                missing.len(),
                want.len(),
                missing
                    .iter()
                    .map(|s| s.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        let (kept, left): (Vec<PathBuf>, Vec<PathBuf>) =
            csvs.into_iter().partition(|p| want.contains(&stem(p)));
        if !left.is_empty() {
            log::warn!(
                "left out (not among --trials {sel}): {}",
                left.iter().map(stem).collect::<Vec<_>>().join(", ")
            );
        }
        csvs = kept;
    }
    let classes = ClassMap::suturing();
    let mut preds: Vec<(String, String, Predictions)> = Vec::new();
    let mut trials = BTreeMap::new();
    for p in &csvs {
        let file = p.display().to_string();
        let text = std::fs::read_to_string(p).with_context(|| format!("reading {file}"))?;
        let name = p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let pred = parse_predictions(&text, &file, &classes)?;
        let t = ds
            .trial(&name)
            .with_context(|| format!("{file}: the trial it names"))?;
        trials.insert(name.clone(), ds.load(t)?);
        preds.push((name, file, pred));
    }
    Ok(evaluate_as(&preds, &trials, ends)?)
}

/// Scores a directory holding the paper split's test trials.
pub fn score_dir(pred: &Path, ds: &Dataset) -> anyhow::Result<EvalReport> {
    score_selected(pred, ds, "test")
}

/// Runs `m2v eval`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    if let Some(j) = &args.json
        && j.exists()
    {
        anyhow::bail!(
            "{}: already exists (refusing to overwrite an existing file)",
            j.display()
        );
    }
    let ds = Dataset::open(&args.root, "Suturing")?;
    let ends = if args.f1_2019 {
        EvalPy::Published2019
    } else {
        EvalPy::Current
    };
    let r = score_selected_as(&args.pred, &ds, &args.trials, ends)?;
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
    if let Some(out) = &args.json {
        super::write_new(out, &serde_json::to_string_pretty(&r)?)?;
    }
    Ok(())
}
