//! `m2v model info DIR`: what a model directory (or each member of an ensemble) holds.

use anyhow::Context as _;
use m2v_model::checkpoint::{MODEL_TOML, read_model};
use std::path::PathBuf;

/// Arguments of `m2v model`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, clap::Subcommand)]
enum Cmd {
    /// Architecture, input, classes, training data, parts and their integrity.
    Info {
        /// The model directory, or an ensemble (each member's figures).
        dir: PathBuf,
        /// model.toml as JSON instead of the summary.
        #[arg(long)]
        json: bool,
    },
}

/// Runs `m2v model`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let Cmd::Info { dir, json } = &args.cmd;
    if !m2v_model::ensemble::is_ensemble(dir) {
        return info(dir, *json);
    }
    let e = m2v_model::ensemble::read_ensemble(dir)?;
    if *json {
        let mut members = Vec::new();
        for m in &e.members {
            let p = dir.join(m);
            members.push(
                read_model(&p)
                    .with_context(|| format!("reading {}", p.join(MODEL_TOML).display()))?,
            );
        }
        let v = serde_json::json!({ "ensemble": e, "members": members });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "Ensemble:     {} ({} members, {}: m2v predict averages their class probabilities; poses and embeddings are the first member's)",
        dir.display(),
        e.members.len(),
        e.kind
    );
    let mut faults = Vec::new();
    for m in &e.members {
        println!();
        if let Err(err) = info(&dir.join(m), false) {
            faults.push(format!("{err:#}"));
        }
    }
    if !faults.is_empty() {
        anyhow::bail!("{}", faults.join("\n"));
    }
    Ok(())
}

/// `m2v model info` of one model directory.
fn info(dir: &std::path::Path, json: bool) -> anyhow::Result<()> {
    let i = m2v_model::inspect::inspect(dir)
        .with_context(|| format!("reading {}", dir.join(MODEL_TOML).display()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&i.model)?);
        return Ok(());
    }
    print!("{i}");
    let faults = i.faults();
    if !faults.is_empty() {
        anyhow::bail!(
            "{}: {} part(s) do not match model.toml ({}): the model does not load",
            dir.display(),
            faults.len(),
            faults.join("; ")
        );
    }
    Ok(())
}
