//! `m2v learn bench`: training and inference images/s of m2v-train beside the same
//! network in PyTorch (`scripts/bench_torch.py`), run alternately in one process tree.

use anyhow::Context as _;
use m2v_train::bench::{bench_cases, infer_images_per_s, torch_images_per_s, train_images_per_s};
use std::path::PathBuf;

/// Arguments of `m2v learn`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, clap::Subcommand)]
enum Cmd {
    /// Images/s: training step (the --quick network) and inference (both backbones, batch 1 and 8).
    Bench {
        /// Python with torch 2.13 (default: $M2V_CACHE/venv-golden/bin/python, else python3).
        #[arg(long)]
        python: Option<PathBuf>,
        /// Timed training steps per measurement.
        #[arg(long, default_value_t = 6, value_parser = clap::value_parser!(u64).range(1..))]
        steps: u64,
        /// Alternating rounds (the best of each side is reported).
        #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..))]
        rounds: u64,
        /// Also write the table as JSON here (never overwritten).
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

fn python_default() -> PathBuf {
    let cache = std::env::var_os("M2V_CACHE")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/motion2vec")))
        .unwrap_or_default();
    let venv = cache.join("venv-golden/bin/python");
    if venv.is_file() {
        venv
    } else {
        PathBuf::from("python3")
    }
}

/// Runs `m2v learn`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let Cmd::Bench {
        python,
        steps,
        rounds,
        json,
    } = &args.cmd;
    super::refuse_existing(json.as_deref())?;
    let python = python.clone().unwrap_or_else(python_default);
    // the PyTorch side needs torch itself: say how to get it before anything is measured
    let has_torch = std::process::Command::new(&python)
        .args(["-c", "import torch"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !has_torch {
        anyhow::bail!(
            "{} has no torch: run `M2V_GOLDEN=1 scripts/setup.sh` (installs torch 2.13 + torchvision from PyPI, ~4.7 GB, into $M2V_CACHE/venv-golden), or pass --python PY",
            python.display()
        );
    }
    let script = super::home_file("scripts/bench_torch.py")?;
    let threads = tch::get_num_threads();
    let cases = bench_cases()?;
    eprintln!(
        "{threads} libtorch threads on both sides; python: {}",
        python.display()
    );
    println!("| measurement | m2v-train (tch) images/s | PyTorch images/s | ratio |");
    println!("|---|---|---|---|");
    let mut rows = Vec::new();
    for c in &cases {
        let (mut ours, mut theirs): (f64, Result<f64, String>) = (0.0, Err("not run".into()));
        for _ in 0..*rounds {
            let o = if c.train {
                train_images_per_s(&c.spec, c.batch, *steps as usize, 2)
            } else {
                let iters = if c.batch == 1 { 8 * *steps } else { 2 * *steps };
                infer_images_per_s(&c.spec, c.batch, iters as usize)
            }
            .with_context(|| c.name.clone())?;
            ours = ours.max(o);
            let s = if c.train {
                *steps
            } else if c.batch == 1 {
                8 * *steps
            } else {
                2 * *steps
            };
            let t = torch_images_per_s(&python, &script, c, s, threads);
            theirs = match (theirs, t) {
                (Ok(a), Ok(b)) => Ok(a.max(b)),
                (_, t) => t,
            };
        }
        let (t, r) = match &theirs {
            Ok(t) => (format!("{t:.1}"), format!("{:.2}x", ours / t)),
            Err(e) => (format!("n/a ({e})"), "-".into()),
        };
        println!("| {} | {ours:.1} | {t} | {r} |", c.name);
        rows.push(serde_json::json!({
            "measurement": c.name, "tch_images_per_s": ours,
            "torch_images_per_s": theirs.as_ref().ok(), "threads": threads,
        }));
    }
    if let Some(j) = json {
        crate::commands::write_new(j, &serde_json::to_string_pretty(&rows)?)?;
    }
    Ok(())
}
