//! `m2v data stats --root ROOT [--json]`: the label and motion statistics of a
//! JIGSAWS-layout set beside real JIGSAWS Suturing's (`m2v_synth::stats`).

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
    let s = stats::compute(&all, &index(&train), &index(&test), args.fps)
        .with_context(|| format!("statistics of {}", args.root.display()))?;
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
    println!(
        "{} of {} statistics within their bounds (classifier: 1-NN on the 76 standardised kinematics columns; scripts/stats_gb.py gives the gradient-boosting figure, JIGSAWS {:.3})",
        checks.len() - out,
        checks.len(),
        real.gradient_boosting_accuracy
    );
    Ok(())
}
