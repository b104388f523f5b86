//! `m2v experiment pose --root ROOT --out OUT [--quick] [--model DIR]`: Table II, pose
//! imitation (Sec. III-D) on the test trials: images-all (the untrained network's
//! features: no metric learning), M2V-all (one network for all surgeons on the
//! Motion2Vec embedding) and M2V-per (one per surgeon), each without and with Gaussian
//! noise of variance 0.15 on the normalised images (training and test). Median cosine
//! quaternion loss, median angle error and position RMSE per arm, with the paper's.
//! Fig. 4 (`figures/fig4_pose.png`): decoded against ground-truth positions of the first
//! test trial, images-all and M2V-all without noise.
//!
//! Layout of OUT: `cells/m2v/model` (the embedding, trained unless `--model` names one),
//! `cells/images/model`, `cells/<row>-noise<v>/` (a copy of the embedding with its pose
//! networks, `pose.json`), `table2.json`, `table2.md`, `figures/`.

use super::{Common, cells_bar, once, settings, trained_model, untrained_model};
use anyhow::Context as _;
use m2v_data::cache::pose_target;
use m2v_data::formats::{Arm, ArmState};
use m2v_learn::checkpoint::{EMBED_FILE, MODEL_TOML, load_pose};
use m2v_learn::config::LossKind;
use m2v_learn::embed::{CameraPolicy, EmbedRequest, TrialSelection, embed_trials};
use m2v_learn::pipeline::{StageRequest, stage_pose};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Arguments of `m2v experiment pose`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    /// Embedding epochs with --quick (when no --model).
    #[arg(long, default_value_t = 2, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    quick_epochs: usize,
    /// A trained Motion2Vec model directory to decode from, instead of training one.
    #[arg(long)]
    model: Option<PathBuf>,
}

/// Rows of Table II: (name, label, embedding, per surgeon).
const ROWS: [(&str, &str, &str, bool); 3] = [
    ("images-all", "Images - All", "images", false),
    ("m2v-all", "M2V - All", "m2v", false),
    ("m2v-per", "M2V - Per", "m2v", true),
];

/// The paper's Table II: (median cosine quaternion loss, RMSE cm), without and with noise.
const PAPER: [[(f64, f64); 2]; 3] = [
    [(63.87, 1.04), (89.97, 1.50)],
    [(61.49, 1.15), (59.89, 1.34)],
    [(36.49, 0.94), (37.21, 1.12)],
];

/// The noise variance of the paper.
pub const NOISE_VARIANCE: f64 = 0.15;

/// One cell of `table2.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PoseCell {
    /// Noise variance.
    pub noise_variance: f64,
    /// Position RMSE per arm, cm (PSM1, PSM2).
    pub rmse_cm: [f64; 2],
    /// Median quaternion loss per arm.
    pub median_quat_loss: [f64; 2],
    /// Median angle error per arm, degrees.
    pub median_angle_deg: [f64; 2],
    /// The paper's (median cosine quaternion loss, RMSE cm).
    pub paper: (f64, f64),
}

/// `table2.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Table2 {
    /// Settings.
    pub quick: bool,
    /// The Motion2Vec model decoded from.
    pub m2v_model: String,
    /// row -> cells (no noise, noise).
    pub rows: BTreeMap<String, Vec<PoseCell>>,
    /// Seconds of this invocation.
    pub seconds: f64,
}

fn copy_embedding(from: &Path, to: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("creating {}", to.display()))?;
    for f in [MODEL_TOML, EMBED_FILE] {
        std::fs::copy(from.join(f), to.join(f))
            .with_context(|| format!("copying {} to {}", from.join(f).display(), to.display()))?;
    }
    Ok(())
}

fn read_cell(dir: &Path, noise: f64, paper: (f64, f64)) -> anyhow::Result<PoseCell> {
    let path = dir.join("pose.json");
    let v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?,
    )
    .with_context(|| format!("{}: not JSON", path.display()))?;
    let pair = |k: &str| -> anyhow::Result<[f64; 2]> {
        serde_json::from_value(v["test"][k].clone())
            .with_context(|| format!("{}: test.{k}", path.display()))
    };
    Ok(PoseCell {
        noise_variance: noise,
        rmse_cm: pair("rmse_cm")?,
        median_quat_loss: pair("median_quat_loss")?,
        median_angle_deg: pair("median_angle_deg")?,
        paper,
    })
}

/// Runs `m2v experiment pose`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let c = &args.common;
    let ds = c.dataset()?;
    settings(&c.out, &{
        let mut v = c.settings_json("pose");
        v["quick_epochs"] = serde_json::json!(args.quick_epochs);
        v["model"] = serde_json::json!(args.model.as_ref().map(|m| m.display().to_string()));
        v
    })?;
    let cells = c.out.join("cells");
    let pb = cells_bar(2 + 6, "pose  ");
    let cfg = c.embed_config(LossKind::Triplet, 0, args.quick_epochs);
    let m2v = match &args.model {
        Some(m) => m.clone(),
        None => {
            pb.set_message("M2V embedding");
            let dir = cells.join("m2v/model");
            trained_model(&dir, &c.root, &cfg)?;
            dir
        }
    };
    pb.inc(1);
    let images = cells.join("images/model");
    untrained_model(&images, &c.root, &cfg)?;
    pb.inc(1);
    let mut rows = BTreeMap::new();
    for (ri, (name, label, emb, per)) in ROWS.iter().enumerate() {
        let source = if *emb == "m2v" { &m2v } else { &images };
        let mut out = Vec::new();
        for (ni, noise) in [0.0, NOISE_VARIANCE].into_iter().enumerate() {
            pb.set_message(format!("{label}, noise {noise}"));
            let dir = cells.join(format!("{name}-noise{noise}"));
            once(&dir, |tmp| {
                copy_embedding(source, tmp)?;
                let mut config = cfg.clone();
                config.pose.per_surgeon = *per;
                config.pose.noise_variance = noise;
                if c.quick {
                    config.pose.steps = 1500;
                    config.pose.noise_passes = 1;
                }
                stage_pose(&StageRequest {
                    dir: tmp.to_owned(),
                    root: c.root.clone(),
                    config,
                    commit: super::commit(),
                    progress: false,
                })?;
                Ok(())
            })
            .with_context(|| format!("{label}, noise {noise}"))?;
            out.push(read_cell(&dir, noise, PAPER[ri][ni])?);
            pb.inc(1);
        }
        rows.insert((*name).to_owned(), out);
    }
    pb.finish_and_clear();
    let table = Table2 {
        quick: c.quick,
        m2v_model: m2v.display().to_string(),
        rows,
        seconds: t0.elapsed().as_secs_f64(),
    };
    std::fs::write(
        c.out.join("table2.json"),
        serde_json::to_string_pretty(&table)?,
    )?;
    let md = markdown(&table);
    std::fs::write(c.out.join("table2.md"), &md)?;
    print!("{md}");
    let figs = c.out.join("figures");
    std::fs::create_dir_all(&figs)?;
    fig4(c, &ds, &cells, &figs.join("fig4_pose.png")).context("drawing Fig. 4")?;
    println!(
        "figures: {}; {:.1} min",
        figs.display(),
        table.seconds / 60.0
    );
    Ok(())
}

/// Fig. 4: the first test trial decoded by images-all and M2V-all (no noise).
fn fig4(
    c: &Common,
    ds: &m2v_data::layout::Dataset,
    cells: &Path,
    out: &Path,
) -> anyhow::Result<()> {
    let (_, test) = ds.paper_split();
    let trial = test.first().context("no test trial")?;
    let data = ds.load(ds.trial(trial)?)?;
    let user = ds.trial(trial)?.user;
    let mut series = Vec::new();
    let mut time_s = Vec::new();
    let mut truth = Vec::new();
    for (name, label) in [("images-all", "images-all"), ("m2v-all", "M2V-all")] {
        let dir = cells.join(format!("{name}-noise0"));
        let emb = dir.join("fig4-embed");
        once(&emb, |tmp| {
            embed_trials(&EmbedRequest {
                model: dir.clone(),
                root: c.root.clone(),
                trials: TrialSelection::Names(vec![trial.clone()]),
                out: tmp.to_owned(),
                camera: CameraPolicy::Fused,
                cache_dir: c.cache.clone(),
                progress: false,
            })?;
            Ok(())
        })?;
        let classes = m2v_data::classes::ClassMap::suturing();
        let s = crate::commands::seqmodel::load(&emb, ds, trial, &classes)?;
        let (_, models) = load_pose(&dir, m2v_learn::train::device())?;
        let net = m2v_learn::posetrain::key_for(&models.nets, user).context("no pose network")?;
        let decoded = m2v_learn::posetrain::decode(
            net,
            &models.scale,
            &crate::commands::seqmodel::to_tensor(&s.x),
        )?;
        if truth.is_empty() {
            time_s = s.frames.iter().map(|f| *f as f64 / 30.0).collect();
            truth = s
                .frames
                .iter()
                .map(|&f| {
                    [Arm::PsmL, Arm::PsmR].map(|a| {
                        let p = pose_target(&ArmState::from_row(&data.kinematics[f], a));
                        [p[0] * 100.0, p[1] * 100.0, p[2] * 100.0]
                    })
                })
                .collect();
        }
        let cm = decoded
            .iter()
            .map(|f| f.map(|a| [a[0] * 100.0, a[1] * 100.0, a[2] * 100.0]))
            .collect();
        series.push((label.to_owned(), cm));
    }
    series.insert(0, ("ground truth".to_owned(), truth));
    super::figures::pose_png(
        &format!("{trial}: decoded positions against the ground truth (test trial)"),
        &time_s,
        &series,
        out,
    )
}

/// The markdown table, ours beside the paper's.
pub fn markdown(t: &Table2) -> String {
    let mut s = String::from(
        "Table II: pose imitation on the test trials (PSM1 / PSM2), the paper's in parentheses (its quaternion column's scale is not stated; ours is the median of 1 - |cos| of the quaternion angle).\n\n| | noise | median quaternion loss | median angle error (deg) | position RMSE (cm) |\n|---|---|---|---|---|\n",
    );
    for (name, label, _, _) in ROWS {
        for cell in t.rows.get(name).into_iter().flatten() {
            s.push_str(&format!(
                "| **{label}** | {} | {:.4} / {:.4} ({:.2}) | {:.1} / {:.1} | {:.2} / {:.2} ({:.2}) |\n",
                if cell.noise_variance > 0.0 {
                    format!("{}", cell.noise_variance)
                } else {
                    "-".to_owned()
                },
                cell.median_quat_loss[0],
                cell.median_quat_loss[1],
                cell.paper.0,
                cell.median_angle_deg[0],
                cell.median_angle_deg[1],
                cell.rmse_cm[0],
                cell.rmse_cm[1],
                cell.paper.1,
            ));
        }
    }
    s
}
