//! `m2v data stats --root ROOT [--json] [--python PY|none]`: the label and motion
//! statistics of a JIGSAWS-layout set beside real JIGSAWS Suturing's
//! (`m2v_synth::stats`), with the gradient-boosting figure from `scripts/stats_gb.py`.

use anyhow::Context as _;
use m2v_data::layout::Dataset;
use m2v_synth::stats::{self, TrialSeries};
use std::path::PathBuf;

/// Arguments of `m2v data stats`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset root (containing Suturing/).
    #[arg(long)]
    root: PathBuf,
    /// Rate the statistics are taken at (the paper's: 3).
    #[arg(long, default_value_t = 3.0, value_parser = crate::commands::frame_rate)]
    fps: f64,
    /// Print JSON (the statistics, the real figures and each comparison) instead of the table.
    #[arg(long)]
    json: bool,
    /// Python with scikit-learn for the gradient-boosting figure (default: $M2V_PYTHON,
    /// then the project's venv, then python3); `none` leaves that figure out.
    #[arg(long)]
    python: Option<String>,
}

/// The gradient-boosting frame accuracy of `root` by `scripts/stats_gb.py`.
fn gradient_boosting(python: &str, root: &std::path::Path, fps: f64) -> anyhow::Result<f64> {
    let script = crate::commands::home_file("scripts/stats_gb.py")?;
    let tmp = tempfile::tempdir()?;
    let json = tmp.path().join("gb.json");
    let out = std::process::Command::new(python)
        .arg(&script)
        .arg(root)
        .args(["--fps", &fps.to_string(), "--json"])
        .arg(&json)
        .output()
        .with_context(|| format!("running {python} {}", script.display()))?;
    if !out.status.success() {
        anyhow::bail!(
            "{} failed (it needs numpy and scikit-learn: scripts/setup.sh installs them; \
             --python none leaves the figure out): {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&json).with_context(|| format!("reading {}", json.display()))?,
    )?;
    v["gradient_boosting_accuracy"].as_f64().with_context(|| {
        format!(
            "{}: no gradient_boosting_accuracy in its output",
            script.display()
        )
    })
}

/// Runs `m2v data stats`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let ds = Dataset::open(&args.root, "Suturing")?;
    let (train, test) = ds.paper_split();
    let usable: Vec<_> = ds
        .trials
        .iter()
        .filter(|t| t.transcription.is_some())
        .collect();
    anyhow::ensure!(
        !usable.is_empty(),
        "{}: no trial has both kinematics and a transcription",
        args.root.display()
    );
    let bar = indicatif::ProgressBar::new(usable.len() as u64);
    let mut all: Vec<TrialSeries> = Vec::new();
    for t in &usable {
        let d = ds.load(t).with_context(|| format!("loading {}", t.name))?;
        all.push(stats::at_rate(&d, m2v_data::layout::SOURCE_FPS, args.fps));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let index = |names: &[String]| -> Vec<usize> {
        names
            .iter()
            .filter_map(|n| all.iter().position(|t| &t.name == n))
            .collect()
    };
    let mut s = stats::compute(&all, &index(&train), &index(&test), args.fps)
        .with_context(|| format!("statistics of {}", args.root.display()))?;
    let python = crate::commands::python_for(args.python.as_deref());
    if python != "none" {
        s.gradient_boosting_accuracy = Some(gradient_boosting(&python, &args.root, args.fps)?);
    }
    let real = stats::real_jigsaws();
    let checks = stats::compare(&s, &real);
    if args.json {
        let v = serde_json::json!({"root": args.root.display().to_string(), "stats": s,
            "real_jigsaws": real, "checks": checks});
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "{} at {} fps: {} trials; classifiers on the paper split ({} test frames)",
        args.root.display(),
        args.fps,
        s.trials,
        s.test_frames
    );
    println!(
        "{:<44} {:>9} {:>9}  {:<12}",
        "statistic", "this set", "JIGSAWS", "bound"
    );
    for c in &checks {
        println!(
            "{:<44} {:>9.3} {:>9.3}  {:<12} {}",
            c.name,
            c.ours,
            c.real,
            c.bound,
            if c.ok { "ok" } else { "OUT" }
        );
    }
    let top: Vec<String> = s
        .transitions
        .iter()
        .take(8)
        .map(|(t, n)| format!("{t} {n}"))
        .collect();
    println!("most frequent transitions here: {}", top.join(", "));
    let out = checks.iter().filter(|c| !c.ok).count();
    let classifiers = if s.gradient_boosting_accuracy.is_some() {
        "classifiers: 1-NN on the 76 standardised kinematics columns, gradient boosting on them and their deltas (scripts/stats_gb.py)".to_owned()
    } else {
        format!(
            "classifier: 1-NN on the 76 standardised kinematics columns; gradient boosting left out (--python none; JIGSAWS {:.3})",
            real.gradient_boosting_accuracy
        )
    };
    println!(
        "{} of {} statistics within their bounds ({classifiers})",
        checks.len() - out,
        checks.len(),
    );
    Ok(())
}
