//! `m2v model info DIR`: what a model directory (or each member of an ensemble) holds.

use anyhow::Context as _;
use m2v_model::checkpoint::{MODEL_TOML, read_model, sha256_file};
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
    let m =
        read_model(dir).with_context(|| format!("reading {}", dir.join(MODEL_TOML).display()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&m)?);
        return Ok(());
    }
    let n = &m.embed.net;
    let t = &m.training;
    let weights = dir.join(&m.embed.file);
    let mut faults: Vec<String> = Vec::new();
    let integrity = match sha256_file(&weights) {
        Ok(s) if s == m.embed.sha256 => "ok".to_owned(),
        Ok(s) => format!("CHANGED (sha256 {} differs from model.toml's)", &s[..16]),
        Err(e) => format!("MISSING ({e})"),
    };
    if integrity != "ok" {
        faults.push(format!("embed {}: {integrity}", m.embed.file));
    }
    let size = std::fs::metadata(&weights).map(|m| m.len()).unwrap_or(0);
    println!("Model:        {}", m.id);
    println!("Directory:    {}", dir.display());
    println!(
        "Embedding:    {} backbone, input {}x{} at {} fps, head {}x3x3 conv -> spatial softmax -> FC {} -> {}-D unit norm",
        n.backbone.name(),
        n.input_width,
        n.input_height,
        m.fps,
        n.head_channels,
        n.head_fc,
        n.embedding_dim
    );
    println!("Normalise:    mean {:?} std {:?}", n.mean, n.std);
    println!(
        "Classes:      {} ({})",
        m.classes.len(),
        m.classes.join(" ")
    );
    println!(
        "Training:     loss {}, split {}, seed {}, {} epochs, commit {}",
        t.loss, t.split, t.seed, t.epochs, t.commit
    );
    println!(
        "Trials:       {} train ({} labelled), {} test; root {}",
        t.train_trials.len(),
        t.labelled_trials.len(),
        t.test_trials.len(),
        t.root
    );
    if let Some(c) = &t.config.data.crossfit {
        println!(
            "Cross-fit:    fold {c}: the embedding trained on the training trials outside this fold, the segmenter and pose on all {}",
            t.train_trials.len()
        );
    }
    println!(
        "Parts:        embed  {} ({:.1} MB, sha256 {}…: {integrity})",
        m.embed.file,
        size as f64 / 1e6,
        &m.embed.sha256[..16.min(m.embed.sha256.len())]
    );
    let mut check = |file: &str, sha: &str| {
        let r = match sha256_file(&dir.join(file)) {
            Ok(s) if s == sha => "ok".to_owned(),
            Ok(_) => "CHANGED".to_owned(),
            Err(_) => "MISSING".to_owned(),
        };
        if r != "ok" {
            faults.push(format!("{file}: {r}"));
        }
        r
    };
    if let Some(p) = &m.segmenter {
        println!(
            "              segmenter {} (biLSTM {} per direction, {}-frame windows, {} classes; test accuracy {:.3}: {})",
            p.file,
            p.net.hidden,
            p.net.window,
            p.net.classes,
            p.test_accuracy,
            check(&p.file, &p.sha256)
        );
    } else {
        println!("              segmenter: none (m2v train --stage segmenter)");
    }
    if let Some(p) = &m.pose {
        println!(
            "              pose {} (networks: {}; image noise variance {}: {})",
            p.file,
            p.keys.join(" "),
            p.noise_variance,
            check(&p.file, &p.sha256)
        );
    } else {
        println!("              pose: none (m2v train --stage pose)");
    }
    let eval = dir.join(m2v_model::checkpoint::EVAL_JSON);
    if let Ok(text) = std::fs::read_to_string(&eval)
        && let Ok(v) = serde_json::from_str::<serde_json::Value>(&text)
    {
        println!(
            "Evaluation:   1-NN frame accuracy {:.3} ({} test frames)",
            v["knn1_accuracy"].as_f64().unwrap_or(f64::NAN),
            v["test_frames"]
        );
    }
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
