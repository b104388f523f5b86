//! `m2v experiment table1 --root ROOT --out OUT [--quick] [--seeds N]`: Table I, every
//! embedding row (iPCA, TCC, svTCN, Images, N-pairs, M2V = triplet, M2V-T) x every
//! sequence column (KNN, HMM, HSMM, CRF, RNN) on the paper split, test frame accuracy
//! averaged over seeds, with MS-TCN's edit and F1@25 beside it in the JSON.
//!
//! Layout of OUT: `cells/<row>/seed<S>/{model,embed}` (the embedding, `m2v embed`
//! format), `cells/<row>/seed<S>/pred-<column>/` (test CSVs) and `<column>.json` (their
//! `m2v eval` report); `table1.json`, `table1.md`, `figures/` (Fig. 1 t-SNE, Fig. 2
//! ribbons, Fig. 3 confusion of M2V + RNN, all of seed 0).

use super::{Common, cells_bar, embedded, mean_std, once, once_json, settings};
use crate::commands::eval::score_dir;
use crate::commands::seqmodel::{Kind, SeqOptions, fit_predict, load_split, write_predictions};
use anyhow::Context as _;
use m2v_data::classes::ClassMap;
use m2v_data::layout::Dataset;
use m2v_eval::ipca::IncrementalPca;
use m2v_eval::score::EvalReport;
use m2v_learn::config::{LossKind, SegmenterConfig};
use m2v_learn::data::{FrameSet, FrameSpec, default_cache_dir};
use m2v_learn::embed::{CameraPolicy, EmbedIndex};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Arguments of `m2v experiment table1`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    /// Embedding epochs with --quick.
    #[arg(long, default_value_t = 2, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    quick_epochs: usize,
    /// Only these rows (ipca, tcc, svtcn, images, npairs, m2v, m2v-t; default all).
    #[arg(long, value_delimiter = ',')]
    rows: Option<Vec<Row>>,
    /// Only these columns (knn, hmm, hsmm, crf, rnn; default all).
    #[arg(long, value_delimiter = ',', value_enum)]
    columns: Option<Vec<Kind>>,
}

impl std::str::FromStr for Row {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ROWS.into_iter().find(|r| r.name() == s).ok_or_else(|| {
            format!(
                "{s:?}: not a row (expected one of {})",
                ROWS.map(Row::name).join(", ")
            )
        })
    }
}

/// An embedding row of Table I.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Row {
    /// Incremental PCA of downsampled frames.
    Ipca,
    /// Temporal cycle consistency.
    Tcc,
    /// Single-view TCN.
    Svtcn,
    /// The untrained network (backbone features, no metric learning).
    Images,
    /// N-pairs on labels.
    Npairs,
    /// Motion2Vec: triplet loss on labels.
    M2v,
    /// Triplet + svTCN.
    M2vT,
}

/// Rows in the paper's order.
pub const ROWS: [Row; 7] = [
    Row::Ipca,
    Row::Tcc,
    Row::Svtcn,
    Row::Images,
    Row::Npairs,
    Row::M2v,
    Row::M2vT,
];

/// Columns in the paper's order.
pub const COLUMNS: [Kind; 5] = [Kind::Knn, Kind::Hmm, Kind::Hsmm, Kind::Crf, Kind::Rnn];

impl Row {
    /// Directory name.
    pub fn name(self) -> &'static str {
        match self {
            Row::Ipca => "ipca",
            Row::Tcc => "tcc",
            Row::Svtcn => "svtcn",
            Row::Images => "images",
            Row::Npairs => "npairs",
            Row::M2v => "m2v",
            Row::M2vT => "m2v-t",
        }
    }

    /// The paper's label.
    pub fn label(self) -> &'static str {
        match self {
            Row::Ipca => "iPCA",
            Row::Tcc => "TCC",
            Row::Svtcn => "svTCN",
            Row::Images => "Images",
            Row::Npairs => "N-Pairs",
            Row::M2v => "M2V",
            Row::M2vT => "M2V-T",
        }
    }

    fn loss(self) -> Option<LossKind> {
        match self {
            Row::Tcc => Some(LossKind::Tcc),
            Row::Svtcn => Some(LossKind::Svtcn),
            Row::Npairs => Some(LossKind::Npairs),
            Row::M2v => Some(LossKind::Triplet),
            Row::M2vT => Some(LossKind::M2vT),
            Row::Ipca | Row::Images => None,
        }
    }

    /// The paper's Table I row (KNN, HMM, HSMM, CRF, RNN).
    pub fn paper(self) -> [f64; 5] {
        match self {
            Row::Ipca => [0.586, 0.395, 0.392, 0.415, 0.721],
            Row::Tcc => [0.667, 0.662, 0.642, 0.601, 0.727],
            Row::Svtcn => [0.792, 0.676, 0.661, 0.723, 0.812],
            Row::Images => [0.748, 0.716, 0.712, 0.811, 0.835],
            Row::Npairs => [0.835, 0.799, 0.794, 0.824, 0.854],
            Row::M2v => [0.829, 0.831, 0.812, 0.838, 0.855],
            Row::M2vT => [0.844, 0.828, 0.822, 0.801, 0.843],
        }
    }
}

/// The sequence models' settings at each size.
pub fn seq_options(quick: bool, seed: u64) -> SeqOptions {
    if quick {
        SeqOptions {
            states: 30,
            iters: 20,
            hsmm_iters: 5,
            max_duration: 45,
            epochs: 10,
            k: 1,
            rnn: SegmenterConfig {
                steps: 400,
                batch: 32,
                ..SegmenterConfig::default()
            },
            seed,
        }
    } else {
        SeqOptions {
            states: 30,
            iters: 100,
            hsmm_iters: 20,
            max_duration: 60,
            epochs: 30,
            k: 1,
            rnn: SegmenterConfig::default(),
            seed,
        }
    }
}

/// One cell's figures, as `table1.json` holds them.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CellScore {
    /// Accuracy per seed.
    pub accuracy: Vec<f64>,
    /// Mean accuracy.
    pub mean: f64,
    /// Standard deviation over seeds.
    pub std: f64,
    /// Mean edit (0..100).
    pub edit: f64,
    /// Mean F1@25.
    pub f1_25: f64,
    /// The paper's accuracy.
    pub paper: f64,
}

/// `table1.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Table1 {
    /// Settings.
    pub quick: bool,
    /// Seeds averaged.
    pub seeds: Vec<u64>,
    /// Test trials and frames.
    pub test_trials: usize,
    /// Test frames.
    pub test_frames: usize,
    /// row -> column -> score.
    pub cells: BTreeMap<String, BTreeMap<String, CellScore>>,
    /// Wall-clock seconds of this invocation.
    pub seconds: f64,
}

/// iPCA embedding of every trial: frames downsampled to 32 x 24, 32 components fitted
/// incrementally (batches of 256) on the training trials' frames of both cameras; a
/// trial's row is the mean of its two cameras' projections.
pub fn ipca_embed(
    ds: &Dataset,
    c: &Common,
    fps: f64,
    size: (u32, u32),
    out: &Path,
) -> anyhow::Result<()> {
    const W: u32 = 32;
    const H: u32 = 24;
    const COMPONENTS: usize = 32;
    let classes = ClassMap::suturing();
    let cache_root = c
        .cache
        .clone()
        .unwrap_or_else(|| default_cache_dir(&c.root));
    let spec = FrameSpec {
        fps,
        size,
        cache_root: &cache_root,
        classes: &classes,
    };
    let names: Vec<String> = ds.trials.iter().map(|t| t.name.clone()).collect();
    let hidden = indicatif::ProgressBar::hidden();
    let set = FrameSet::open(ds, &names, &BTreeSet::new(), &spec, &hidden)?;
    let small = |v: usize, i: usize| -> anyhow::Result<Vec<f64>> {
        let f = set.videos[v].cache.frame(i)?;
        let r =
            m2v_data::image::resize_rgb8(f, size.0, size.1, W, H).map_err(anyhow::Error::msg)?;
        Ok(r.iter().map(|b| f64::from(*b) / 255.0).collect())
    };
    let dims = (W * H * 3) as usize;
    let (train, _) = ds.paper_split();
    let train: BTreeSet<&String> = train.iter().collect();
    let mut pca = IncrementalPca::new(COMPONENTS, dims);
    let mut batch: Vec<Vec<f64>> = Vec::new();
    let flush = |batch: &mut Vec<Vec<f64>>, pca: &mut IncrementalPca| -> anyhow::Result<()> {
        if batch.len() >= COMPONENTS {
            let m = DMatrix::from_fn(batch.len(), dims, |i, j| batch[i][j]);
            pca.partial_fit(&m).map_err(anyhow::Error::msg)?;
        }
        batch.clear();
        Ok(())
    };
    for (v, video) in set.videos.iter().enumerate() {
        if !train.contains(&video.trial) {
            continue;
        }
        for i in 0..video.len() {
            batch.push(small(v, i)?);
            if batch.len() == 256 {
                flush(&mut batch, &mut pca)?;
            }
        }
    }
    flush(&mut batch, &mut pca)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut index = EmbedIndex {
        model_id: "ipca".into(),
        camera: CameraPolicy::Fused,
        fps,
        dim: COMPONENTS as i64,
        trials: BTreeMap::new(),
    };
    for (ti, name) in names.iter().enumerate() {
        let vids: Vec<usize> = (0..set.videos.len())
            .filter(|&v| set.videos[v].trial_index == ti)
            .collect();
        let n = vids.iter().map(|&v| set.videos[v].len()).min().unwrap_or(0);
        let mut sum = DMatrix::zeros(n, COMPONENTS);
        for &v in &vids {
            let rows: Vec<Vec<f64>> = (0..n).map(|i| small(v, i)).collect::<anyhow::Result<_>>()?;
            let m = DMatrix::from_fn(n, dims, |i, j| rows[i][j]);
            sum += pca.transform(&m);
        }
        sum /= vids.len().max(1) as f64;
        let data: Vec<f32> = (0..n)
            .flat_map(|i| (0..COMPONENTS).map(move |j| (i, j)))
            .map(|(i, j)| sum[(i, j)] as f32)
            .collect();
        std::fs::write(
            out.join(format!("{name}.npy")),
            m2v_learn::npy::encode_f32(n, COMPONENTS, &data),
        )?;
        let src: Vec<i64> = vids
            .first()
            .map(|&v| {
                set.videos[v].cache.header.source_indices[..n]
                    .iter()
                    .map(|&s| s as i64)
                    .collect()
            })
            .unwrap_or_default();
        std::fs::write(
            out.join(format!("{name}_frames.npy")),
            m2v_learn::npy::encode_i64(&src),
        )?;
        index.trials.insert(name.clone(), n);
    }
    std::fs::write(
        out.join("embed.json"),
        serde_json::to_string_pretty(&index)?,
    )?;
    Ok(())
}

/// The embedding directory of a row and seed, made once (training it first).
pub fn row_embedding(
    row: Row,
    seed: u64,
    c: &Common,
    ds: &Dataset,
    quick_epochs: usize,
) -> anyhow::Result<PathBuf> {
    let cell = c
        .out
        .join("cells")
        .join(row.name())
        .join(format!("seed{seed}"));
    std::fs::create_dir_all(&cell).with_context(|| format!("creating {}", cell.display()))?;
    let embed = cell.join("embed");
    let model = cell.join("model");
    let base = c.embed_config(row.loss().unwrap_or(LossKind::Triplet), seed, quick_epochs);
    match row {
        Row::Ipca => {
            let size = (base.model.size.width, base.model.size.height);
            once(&embed, |tmp| ipca_embed(ds, c, base.data.fps, size, tmp))?;
        }
        Row::Images => {
            super::untrained_model(&model, &c.root, &base)?;
            embedded(&embed, &model, &c.root, c.cache.as_deref())?;
        }
        _ => {
            super::trained_model(&model, &c.root, &base)?;
            embedded(&embed, &model, &c.root, c.cache.as_deref())?;
        }
    }
    Ok(embed)
}

/// One sequence model on one embedding: predictions then their score, each made once.
pub fn column_score(
    embed: &Path,
    kind: Kind,
    labelled: Option<&BTreeSet<String>>,
    opts: &SeqOptions,
    ds: &Dataset,
    out_dir: &Path,
    tag: &str,
) -> anyhow::Result<EvalReport> {
    let pred = out_dir.join(format!("pred-{tag}"));
    once(&pred, |tmp| {
        let classes = ClassMap::suturing();
        let (train, test) = load_split(embed, ds, &classes)?;
        let mask: Vec<bool> = train
            .iter()
            .map(|s| labelled.is_none_or(|l| l.contains(&s.name)))
            .collect();
        let p = fit_predict(kind, &train, &mask, &test, &classes, opts)?;
        write_predictions(tmp, &test, &p, &classes)
    })?;
    once_json(&out_dir.join(format!("{tag}.json")), || {
        score_dir(&pred, ds)
    })
}

/// Runs `m2v experiment table1`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let c = &args.common;
    let ds = c.dataset()?;
    let seeds = c.seed_list(4);
    let rows: Vec<Row> = args.rows.clone().unwrap_or_else(|| ROWS.to_vec());
    let columns: Vec<Kind> = args.columns.clone().unwrap_or_else(|| COLUMNS.to_vec());
    settings(&c.out, &{
        let mut v = c.settings_json("table1");
        v["quick_epochs"] = serde_json::json!(args.quick_epochs);
        v["seeds"] = serde_json::json!(seeds);
        v["rows"] = serde_json::json!(rows.iter().map(|r| r.name()).collect::<Vec<_>>());
        v["columns"] = serde_json::json!(columns.iter().map(|k| k.name()).collect::<Vec<_>>());
        v
    })?;
    let total = (seeds.len() * rows.len() * (1 + columns.len())) as u64;
    let pb = cells_bar(total, "table1");
    let mut reports: BTreeMap<(usize, usize), Vec<EvalReport>> = BTreeMap::new();
    for &seed in &seeds {
        for &row in &rows {
            let ri = ROWS.iter().position(|r| *r == row).unwrap_or(0);
            pb.set_message(format!("{} seed {seed}: embedding", row.label()));
            let t1 = std::time::Instant::now();
            let embed = row_embedding(row, seed, c, &ds, args.quick_epochs)
                .with_context(|| format!("{} seed {seed}", row.label()))?;
            log::info!(
                "{} seed {seed}: embedding ({:.1} s)",
                row.label(),
                t1.elapsed().as_secs_f64()
            );
            pb.inc(1);
            let cell = embed.parent().map(Path::to_owned).unwrap_or_default();
            for &kind in &columns {
                let ci = COLUMNS.iter().position(|k| *k == kind).unwrap_or(0);
                pb.set_message(format!("{} seed {seed}: {}", row.label(), kind.name()));
                let t1 = std::time::Instant::now();
                let r = column_score(
                    &embed,
                    kind,
                    None,
                    &c.seq_options(seed),
                    &ds,
                    &cell,
                    kind.name(),
                )
                .with_context(|| format!("{} + {} seed {seed}", row.label(), kind.name()))?;
                log::info!(
                    "{} + {} seed {seed}: accuracy {:.3} ({:.1} s)",
                    row.label(),
                    kind.name(),
                    r.accuracy,
                    t1.elapsed().as_secs_f64()
                );
                reports.entry((ri, ci)).or_default().push(r);
                pb.inc(1);
            }
        }
    }
    pb.finish_and_clear();
    let mut cells: BTreeMap<String, BTreeMap<String, CellScore>> = BTreeMap::new();
    let (mut test_trials, mut test_frames) = (0, 0);
    for ((ri, ci), rs) in &reports {
        let acc: Vec<f64> = rs.iter().map(|r| r.accuracy).collect();
        let (mean, std) = mean_std(&acc);
        test_trials = rs[0].trials;
        test_frames = rs[0].frames;
        cells.entry(ROWS[*ri].name().into()).or_default().insert(
            COLUMNS[*ci].name().into(),
            CellScore {
                accuracy: acc,
                mean,
                std,
                edit: mean_std(&rs.iter().map(|r| r.edit).collect::<Vec<_>>()).0,
                f1_25: mean_std(&rs.iter().map(|r| r.f1_25).collect::<Vec<_>>()).0,
                paper: ROWS[*ri].paper()[*ci],
            },
        );
    }
    let table = Table1 {
        quick: c.quick,
        seeds: seeds.clone(),
        test_trials,
        test_frames,
        cells,
        seconds: t0.elapsed().as_secs_f64(),
    };
    std::fs::write(
        c.out.join("table1.json"),
        serde_json::to_string_pretty(&table)?,
    )?;
    let md = markdown(&table);
    std::fs::write(c.out.join("table1.md"), &md)?;
    print!("{md}");
    let figs = c.out.join("figures");
    std::fs::create_dir_all(&figs)?;
    // the figures show M2V (or the last row run) with seed 0
    let shown = if rows.contains(&Row::M2v) {
        Row::M2v
    } else {
        rows.last().copied().unwrap_or(Row::M2v)
    };
    let cell = c.out.join("cells").join(shown.name()).join("seed0");
    super::figures::table1_figures(&ds, &cell, shown.label(), &columns, &figs)
        .context("drawing the figures")?;
    println!(
        "figures: {}; {:.1} min",
        figs.display(),
        table.seconds / 60.0
    );
    Ok(())
}

/// The markdown table: ours (mean +- std over seeds) with the paper's in parentheses.
pub fn markdown(t: &Table1) -> String {
    let mut s = format!(
        "Table I: test frame accuracy, {} test trials ({} frames), mean over {} seed(s){}; the paper's in parentheses.\n\n| | KNN | HMM | HSMM | CRF | RNN |\n|---|---|---|---|---|---|\n",
        t.test_trials,
        t.test_frames,
        t.seeds.len(),
        if t.quick { ", --quick" } else { "" }
    );
    for row in ROWS {
        s.push_str(&format!("| **{}** |", row.label()));
        for col in COLUMNS {
            match t.cells.get(row.name()).and_then(|r| r.get(col.name())) {
                Some(c) if t.seeds.len() > 1 => {
                    s.push_str(&format!(" {:.3} ± {:.3} ({:.3}) |", c.mean, c.std, c.paper));
                }
                Some(c) => s.push_str(&format!(" {:.3} ({:.3}) |", c.mean, c.paper)),
                None => s.push_str(" - |"),
            }
        }
        s.push('\n');
    }
    s.push_str("\nEdit (0..100) / F1@25, same cells:\n\n| | KNN | HMM | HSMM | CRF | RNN |\n|---|---|---|---|---|---|\n");
    for row in ROWS {
        s.push_str(&format!("| **{}** |", row.label()));
        for col in COLUMNS {
            match t.cells.get(row.name()).and_then(|r| r.get(col.name())) {
                Some(c) => s.push_str(&format!(" {:.1} / {:.3} |", c.edit, c.f1_25)),
                None => s.push_str(" - |"),
            }
        }
        s.push('\n');
    }
    s
}
