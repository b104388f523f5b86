//! `m2v learn bench`: training and inference images/s of m2v-learn beside the same
//! network in PyTorch (`scripts/bench_torch.py`), run alternately in one process tree.

use anyhow::Context as _;
use m2v_learn::bench::{infer_images_per_s, train_images_per_s};
use m2v_learn::config::{Backbone, EmbedConfig, ModelConfig};
use m2v_learn::nets::NetSpec;
use std::path::{Path, PathBuf};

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

struct Case {
    name: String,
    spec: NetSpec,
    train: bool,
    batch: usize,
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

fn torch_side(
    python: &Path,
    script: &Path,
    c: &Case,
    steps: u64,
    threads: i32,
) -> Result<f64, String> {
    let s = &c.spec;
    let out = std::process::Command::new(python)
        .arg(script)
        .args(["--mode", if c.train { "train" } else { "infer" }])
        .args(["--backbone", s.backbone.name()])
        .args(["--size", &format!("{}x{}", s.input_width, s.input_height)])
        .args(["--batch", &c.batch.to_string()])
        .args(["--head-channels", &s.head_channels.to_string()])
        .args(["--head-fc", &s.head_fc.to_string()])
        .args([
            "--small-channels",
            &s.small_channels.map(|x| x.to_string()).join(","),
        ])
        .args([
            "--steps",
            &steps.to_string(),
            "--threads",
            &threads.to_string(),
        ])
        .output()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(err.lines().last().unwrap_or("failed").to_owned());
    }
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).map_err(|e| format!("bad output: {e}"))?;
    v["images_per_s"]
        .as_f64()
        .ok_or_else(|| "no images_per_s".into())
}

/// Runs `m2v learn`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let Cmd::Bench {
        python,
        steps,
        rounds,
        json,
    } = &args.cmd;
    if let Some(j) = json
        && j.exists()
    {
        anyhow::bail!("{} already exists: refusing to overwrite it", j.display());
    }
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
    let quick = NetSpec::from_config(&EmbedConfig::quick().model);
    let inception = NetSpec::from_config(&ModelConfig {
        backbone: Backbone::InceptionV3,
        size: "320x240".parse().map_err(anyhow::Error::msg)?,
        ..ModelConfig::default()
    });
    let mut cases = vec![Case {
        name: format!(
            "train step, small (--quick) {}x{}, batch 128",
            quick.input_width, quick.input_height
        ),
        spec: quick.clone(),
        train: true,
        batch: 128,
    }];
    for (label, spec) in [
        ("small (--quick) 128x96", &quick),
        ("inception-v3 320x240, paper head", &inception),
    ] {
        for b in [1, 8] {
            cases.push(Case {
                name: format!("inference, {label}, batch {b}"),
                spec: spec.clone(),
                train: false,
                batch: b,
            });
        }
    }
    eprintln!(
        "{threads} libtorch threads on both sides; python: {}",
        python.display()
    );
    println!("| measurement | m2v-learn (tch) images/s | PyTorch images/s | ratio |");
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
            let t = torch_side(&python, &script, c, s, threads);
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
