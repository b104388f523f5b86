//! Table II of Motion2Vec (Sec. IV, Tanwani et al., ICRA 2020, arXiv:2006.00545), pose
//! imitation (Sec. III-D) on the test trials (`m2v experiment pose`): images-all (the
//! pose network on Table I's "Images" features: the untrained network's backbone, no
//! metric learning), M2V-all (one network for all surgeons on the Motion2Vec embedding)
//! and M2V-per (one per surgeon), each without and with Gaussian noise of variance 0.15
//! on the normalised images (training and test). Median cosine quaternion loss, median
//! angle error and position RMSE per arm, with the paper's.
//! Fig. 4 (`figures/fig4_pose.png`): decoded against ground-truth positions of the first
//! test trial, images-all and M2V-all without noise.
//!
//! Layout of OUT (shared with `table1`, whose first-seed M2V and Images models these are;
//! seed 0 unless `--first-seed`): `cells/m2v/seed0/model` (the embedding, trained unless
//! [`run`] is given a model), `cells/images/seed0/model`, `cells/<row>-noise<v>/` (a copy
//! of the embedding with its pose networks, `pose.json`), `table2.json`, `table2.md`,
//! `figures/`.

use crate::cells::{Common, cells_bar, once, trained_model, untrained_model, write_result};
use crate::error::{AtPath as _, ExperimentError, InCell as _, Result};
use crate::seqmodel::{Seq, load, load_split, to_tensor};
use m2v_data::cache::psm_pose_targets;
use m2v_data::classes::ClassMap;
use m2v_data::layout::Dataset;
use m2v_model::checkpoint::{EMBED_FILE, MODEL_TOML, load_pose};
use m2v_model::config::LossKind;
use m2v_model::embed::{CameraPolicy, EmbedRequest, TrialSelection, embed_trials};
use m2v_model::pose::decode;
use m2v_train::pipeline::{StageRequest, stage_pose};
use m2v_train::posetrain::{evaluate, key_for, train_pose};
use m2v_train::sequences::TrialSeq;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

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

fn copy_embedding(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to).at(to)?;
    for f in [MODEL_TOML, EMBED_FILE] {
        std::fs::copy(from.join(f), to.join(f)).at(&from.join(f))?;
    }
    Ok(())
}

fn read_cell(dir: &Path, noise: f64, paper: (f64, f64)) -> Result<PoseCell> {
    let path = dir.join("pose.json");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).at(&path)?).at(&path)?;
    let pair = |k: &str| -> Result<[f64; 2]> {
        serde_json::from_value(v["test"][k].clone()).map_err(|_| ExperimentError::Store {
            path: path.display().to_string(),
            detail: format!("no test.{k}"),
        })
    };
    Ok(PoseCell {
        noise_variance: noise,
        rmse_cm: pair("rmse_cm")?,
        median_quat_loss: pair("median_quat_loss")?,
        median_angle_deg: pair("median_angle_deg")?,
        paper,
    })
}

/// Table II into `c.out`, cells made once, decoding from `model` (a trained Motion2Vec
/// model directory) or, without it, from the M2V embedding trained here: `table2.json`,
/// `table2.md` and Fig. 4. The markdown table and where the figures went are written to
/// `report` (`m2v experiment pose` gives it stdout).
pub fn run(c: &Common, model: Option<&Path>, report: &mut dyn Write) -> Result<Table2> {
    let t0 = std::time::Instant::now();
    // every input checked before the first cell: a given model's embedding must load
    if let Some(m) = model {
        m2v_model::checkpoint::load_embedding(m, tch::Device::Cpu)
            .in_cell(|| format!("--model {}", m.display()))?;
    }
    let ds = c.dataset()?;
    let _lock = c.open_out()?;
    let cells = c.out.join("cells");
    let pb = cells_bar(2 + 6, "pose  ");
    // one seed: the first (0 unless --first-seed)
    let seed = c.first_seed;
    let cfg = c.embed_config(LossKind::Triplet, seed)?;
    let m2v = match model {
        Some(m) => m.to_owned(),
        None => {
            pb.set_message("M2V embedding");
            let dir = c.cell_dir("m2v", seed).join("model");
            trained_model(&dir, &c.root, &cfg, &c.commit)?;
            dir
        }
    };
    pb.inc(1);
    let images = c.cell_dir("images", seed).join("model");
    untrained_model(&images, &c.root, &cfg, &c.commit)?;
    pb.inc(1);
    let mut rows = BTreeMap::new();
    for (ri, (name, label, emb, per)) in ROWS.iter().enumerate() {
        let source = &m2v;
        let mut out = Vec::new();
        for (ni, noise) in [0.0, NOISE_VARIANCE].into_iter().enumerate() {
            pb.set_message(format!("{label}, noise {noise}"));
            let dir = cells.join(format!("{name}-noise{noise}"));
            once(&dir, |tmp| {
                let mut config = cfg.clone();
                config.pose.per_surgeon = *per;
                config.pose.noise_variance = noise;
                if c.quick {
                    config.pose.steps = 1500;
                    config.pose.noise_passes = 1;
                }
                if let Some(n) = c.pose_steps {
                    config.pose.steps = n;
                }
                if *emb == "m2v" {
                    copy_embedding(source, tmp)?;
                    stage_pose(&StageRequest {
                        dir: tmp.to_owned(),
                        root: c.root.clone(),
                        config,
                        commit: c.commit.clone(),
                        progress: false,
                    })?;
                    m2v_trace(c, &ds, tmp)
                } else {
                    images_cell(c, &ds, &images, noise, &config, tmp)
                }
            })
            .in_cell(|| format!("{label}, noise {noise}"))?;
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
    let figs = write_result(&c.out, "table2", &table, &markdown(&table), report)?;
    fig4(&ds, &cells, &figs.join("fig4_pose.png")).in_cell(|| "Fig. 4".into())?;
    crate::cells::report_figures(report, &figs, table.seconds)?;
    Ok(table)
}

/// A decoded trajectory of the first test trial, saved with its cell for Fig. 4.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Trace {
    /// The trial.
    pub trial: String,
    /// Source frame of every row.
    pub frames: Vec<usize>,
    /// Decoded positions, cm: per frame, per arm (PSM1, PSM2), x y z.
    pub position_cm: Vec<[[f64; 3]; 2]>,
}

fn first_test(ds: &Dataset) -> Result<String> {
    ds.paper_split()
        .1
        .first()
        .cloned()
        .ok_or_else(|| ExperimentError::Invalid("no test trial".into()))
}

fn write_trace(dir: &Path, trial: &str, frames: &[usize], decoded: &[[[f64; 8]; 2]]) -> Result<()> {
    let t = Trace {
        trial: trial.to_owned(),
        frames: frames.to_vec(),
        position_cm: decoded
            .iter()
            .map(|f| f.map(|a| [a[0] * 100.0, a[1] * 100.0, a[2] * 100.0]))
            .collect(),
    };
    std::fs::write(dir.join("trace.json"), serde_json::to_string(&t)?).at(&dir.join("trace.json"))
}

/// The first test trial decoded by an M2V cell's pose networks (no noise on the frames).
fn m2v_trace(c: &Common, ds: &Dataset, dir: &Path) -> Result<()> {
    let trial = first_test(ds)?;
    let emb = dir.join("trace-embed");
    embed_trials(&EmbedRequest {
        model: dir.to_owned(),
        root: c.root.clone(),
        trials: TrialSelection::Names(vec![trial.clone()]),
        out: emb.clone(),
        camera: CameraPolicy::Fused,
        cache_dir: c.cache.clone(),
        progress: false,
    })?;
    let s = load(&emb, ds, &trial, &ClassMap::suturing())?;
    let user = ds.trial(&trial)?.user;
    let (_, models) = load_pose(dir, m2v_model::device())?;
    let net = key_for(&models.nets, user)
        .ok_or_else(|| ExperimentError::Invalid(format!("no pose network for surgeon {user}")))?;
    let decoded = decode(net, &models.scale, &to_tensor(&s.x))?;
    write_trace(dir, &trial, &s.frames, &decoded)
}

/// A trial's embedding with its pose targets, for the pose networks.
fn with_poses(s: &Seq, ds: &Dataset) -> Result<TrialSeq> {
    let t = ds.trial(&s.name)?;
    let data = ds.load(t)?;
    let poses = s
        .frames
        .iter()
        .map(|&f| psm_pose_targets(&data.kinematics[f]))
        .collect();
    let x = to_tensor(&s.x);
    Ok(TrialSeq {
        trial: s.name.clone(),
        user: t.user,
        views: [x.shallow_clone(), x.shallow_clone(), x],
        truth: s.y.clone(),
        labelled: true,
        poses,
        source: s.frames.clone(),
    })
}

/// images-all: the pose network on the "Images" features (the untrained network's
/// backbone, pooled, 32 principal components; Table I's Images row), with noise of
/// `noise` variance on the frames (training and test) when it is not 0.
fn images_cell(
    c: &Common,
    ds: &Dataset,
    model: &Path,
    noise: f64,
    cfg: &m2v_model::config::EmbedConfig,
    dir: &Path,
) -> Result<()> {
    let cell = model.parent().map(Path::to_owned).unwrap_or_default();
    let embed = if noise > 0.0 {
        cell.join(format!("embed-noise{noise}"))
    } else {
        cell.join("embed")
    };
    let noise_std = (noise > 0.0).then(|| (noise.sqrt(), cfg.train.seed ^ 0xfeed));
    crate::table1::images_embedding(ds, c, model, noise_std, &embed)?;
    let classes = ClassMap::suturing();
    let (train, test) = load_split(&embed, ds, &classes, m2v_model::config::Split::Paper)?;
    let train: Vec<TrialSeq> = train
        .iter()
        .map(|s| with_poses(s, ds))
        .collect::<Result<_>>()?;
    let test_seqs: Vec<TrialSeq> = test
        .iter()
        .map(|s| with_poses(s, ds))
        .collect::<Result<_>>()?;
    let (scale, nets) = train_pose(
        &train,
        &cfg.pose,
        cfg.train.seed,
        &indicatif::ProgressBar::hidden(),
    )?;
    let scores = evaluate(&nets, &scale, &test_seqs)?;
    std::fs::create_dir_all(dir).at(dir)?;
    let pose_json = dir.join("pose.json");
    std::fs::write(
        &pose_json,
        serde_json::to_string_pretty(&serde_json::json!({
            "kind": "images-all",
            "noise_variance": noise,
            "embedding": embed.display().to_string(),
            "test": scores,
        }))?,
    )
    .at(&pose_json)?;
    let first = first_test(ds)?;
    let s = test
        .iter()
        .find(|s| s.name == first)
        .ok_or_else(|| ExperimentError::Invalid("no embedding of the first test trial".into()))?;
    let user = ds.trial(&first)?.user;
    let net = key_for(&nets, user)
        .ok_or_else(|| ExperimentError::Invalid(format!("no pose network for surgeon {user}")))?;
    let decoded = decode(net, &scale, &to_tensor(&s.x))?;
    write_trace(dir, &first, &s.frames, &decoded)
}

/// Fig. 4: the first test trial decoded by images-all and M2V-all (no noise), from the
/// traces saved with their cells, against the recorded kinematics.
fn fig4(ds: &Dataset, cells: &Path, out: &Path) -> Result<()> {
    let mut series = Vec::new();
    let mut trial = String::new();
    let mut frames = Vec::new();
    for (name, label) in [("images-all", "images-all"), ("m2v-all", "M2V-all")] {
        let path = cells.join(format!("{name}-noise0")).join("trace.json");
        let t: Trace =
            serde_json::from_str(&std::fs::read_to_string(&path).at(&path)?).at(&path)?;
        trial.clone_from(&t.trial);
        frames.clone_from(&t.frames);
        series.push((label.to_owned(), t.position_cm));
    }
    let data = ds.load(ds.trial(&trial)?)?;
    let truth = frames
        .iter()
        .map(|&f| {
            psm_pose_targets(&data.kinematics[f])
                .map(|p| [p[0] * 100.0, p[1] * 100.0, p[2] * 100.0])
        })
        .collect();
    series.insert(0, ("ground truth".to_owned(), truth));
    let time_s: Vec<f64> = frames.iter().map(|f| *f as f64 / 30.0).collect();
    crate::figures::pose_png(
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
