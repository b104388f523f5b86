//! Table I of Motion2Vec (Sec. IV, Tanwani et al., ICRA 2020, arXiv:2006.00545):
//! every embedding row (iPCA, TCC, svTCN, Images, N-pairs, M2V = triplet, M2V-T) x every
//! sequence column (KNN, HMM, HSMM, CRF, RNN) on the paper split, test frame accuracy
//! averaged over seeds, with MS-TCN's edit and F1@25 beside it in the JSON
//! (`m2v experiment table1`).
//!
//! Layout of OUT: `cells/<row>/seed<S>/{model,embed}` (the embedding, `m2v embed`
//! format), `cells/<row>/seed<S>/pred-<column>/` (test CSVs) and `<column>.json` (their
//! `m2v eval` report); `table1.json`, `table1.md`, `figures/` (Fig. 1 t-SNE, Fig. 2
//! ribbons, Fig. 3 confusion of M2V + RNN, all of seed 0).

use crate::cells::{Common, cells_bar, embedded, mean_std, once, once_json, write_result};
use crate::error::{AtPath as _, ExperimentError, InCell as _, Result};
use crate::seqmodel::{HmmCache, Kind, SeqOptions, fit_predict, load_split, write_predictions};
use m2v_data::classes::ClassMap;
use m2v_data::layout::Dataset;
use m2v_eval::ipca::IncrementalPca;
use m2v_eval::score::EvalReport;
use m2v_eval::scoring::score_dir;
use m2v_model::config::LossKind;
use m2v_model::data::{FrameSet, FrameSpec, default_cache_dir};
use m2v_model::embed::{CameraPolicy, EmbedIndex};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};

impl std::str::FromStr for Row {
    type Err = ExperimentError;
    fn from_str(s: &str) -> Result<Self> {
        ROWS.into_iter().find(|r| r.name() == s).ok_or_else(|| {
            ExperimentError::Invalid(format!(
                "{s:?}: not a row (expected one of {})",
                ROWS.map(Row::name).join(", ")
            ))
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

/// One cell's figures, as `table1.json` holds them.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CellScore {
    /// Accuracy per seed.
    pub accuracy: Vec<f64>,
    /// Mean accuracy.
    pub mean: f64,
    /// Sample standard deviation over seeds.
    pub std: f64,
    /// The mean accuracy's 95 % interval: a bootstrap over the test trials and the seeds
    /// ([`accuracy_interval`]); absent in tables written before it.
    #[serde(default)]
    pub accuracy_ci: Option<[f64; 2]>,
    /// Mean edit (0..100).
    pub edit: f64,
    /// Mean F1@25.
    pub f1_25: f64,
    /// Mean F1@10.
    #[serde(default)]
    pub f1_10: f64,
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

/// Features of frames `idx` of video `v`, one row per frame.
pub type Features<'a> = dyn FnMut(&FrameSet, usize, &[usize]) -> Result<DMatrix<f64>> + 'a;

/// Every trial of `ds` as 32 principal components of `features`, fitted incrementally
/// (IncrementalPCA, batches of 256 frames) on the paper split's training frames of both
/// cameras; a trial's row is the mean of its two cameras' projections. Written in the
/// `m2v embed` format into `out`.
pub fn pca_embed(
    ds: &Dataset,
    c: &Common,
    fps: f64,
    size: (u32, u32),
    model_id: &str,
    features: &mut Features<'_>,
    out: &Path,
) -> Result<()> {
    const COMPONENTS: usize = 32;
    const BATCH: usize = 256;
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
    let (train, _) = c.split_trials(ds)?;
    let train: BTreeSet<&String> = train.iter().collect();
    let mut pca: Option<IncrementalPca> = None;
    for v in 0..set.videos.len() {
        if !train.contains(&set.videos[v].trial) {
            continue;
        }
        let n = set.videos[v].len();
        let idx: Vec<usize> = (0..n).collect();
        for chunk in idx.chunks(BATCH) {
            if chunk.len() < COMPONENTS {
                continue;
            }
            let m = features(&set, v, chunk)?;
            let p = pca.get_or_insert_with(|| IncrementalPca::new(COMPONENTS, m.ncols()));
            p.partial_fit(&m)?;
        }
    }
    let pca = pca.ok_or_else(|| {
        ExperimentError::Invalid("no training frames to fit the principal components on".into())
    })?;
    let emb_dir = m2v_model::embed_dir::EmbedDir::new(out);
    emb_dir.create_for(&names)?;
    let mut index = EmbedIndex {
        model_id: model_id.into(),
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
        let idx: Vec<usize> = (0..n).collect();
        for &v in &vids {
            let mut rows = Vec::new();
            for chunk in idx.chunks(BATCH) {
                rows.push(pca.transform(&features(&set, v, chunk)?));
            }
            let mut at = 0;
            for r in rows {
                let mut view = sum.rows_mut(at, r.nrows());
                view += &r;
                at += r.nrows();
            }
        }
        sum /= vids.len().max(1) as f64;
        let data: Vec<f32> = (0..n)
            .flat_map(|i| (0..COMPONENTS).map(move |j| (i, j)))
            .map(|(i, j)| sum[(i, j)] as f32)
            .collect();
        let src: Vec<i64> = vids
            .first()
            .map(|&v| {
                set.videos[v].cache.header.source_indices[..n]
                    .iter()
                    .map(|&s| s as i64)
                    .collect()
            })
            .unwrap_or_default();
        emb_dir.write_trial(name, n, COMPONENTS, &data, &src)?;
        index.trials.insert(name.clone(), n);
    }
    emb_dir.write_index(&index)?;
    Ok(())
}

/// Frames downsampled to 32 x 24 (area averaging), RGB in 0..1: iPCA's input.
pub fn pixel_features(
    size: (u32, u32),
) -> impl FnMut(&FrameSet, usize, &[usize]) -> Result<DMatrix<f64>> {
    const W: u32 = 32;
    const H: u32 = 24;
    move |set, v, idx| {
        let dims = (W * H * 3) as usize;
        let mut m = DMatrix::zeros(idx.len(), dims);
        for (r, &i) in idx.iter().enumerate() {
            let f = set.videos[v].cache.frame(i)?;
            let small = m2v_data::image::resize_rgb8(f, size.0, size.1, W, H)
                .map_err(ExperimentError::Invalid)?;
            for (j, b) in small.iter().enumerate() {
                m[(r, j)] = f64::from(*b) / 255.0;
            }
        }
        Ok(m)
    }
}

/// The backbone's feature map of a network before any metric learning, averaged over a
/// 2 x 2 grid of the image ("Images"): what the head would see, without the head. With
/// `noise_std`, Gaussian noise of that deviation is added to the normalised images
/// (Table II's robustness test), seeded.
pub fn backbone_features(
    net: &m2v_model::nets::EmbeddingNet,
    noise_std: Option<(f64, u64)>,
) -> impl FnMut(&FrameSet, usize, &[usize]) -> Result<DMatrix<f64>> + '_ {
    if let Some((_, seed)) = noise_std {
        tch::manual_seed(seed as i64);
    }
    move |set, v, idx| {
        let mut parts = Vec::new();
        for chunk in idx.chunks(64) {
            let refs: Vec<(usize, usize)> = chunk.iter().map(|&i| (v, i)).collect();
            let mut x = net.preprocess(&set.gather(&refs)?)?;
            if let Some((std, _)) = noise_std {
                let g = tch::Tensor::f_randn(x.size(), (tch::Kind::Float, x.device()))?;
                x = x.f_add(&g.f_mul_scalar(std)?)?;
            }
            let f = tch::no_grad(|| net.features_t(&x, false));
            let pooled = f
                .f_adaptive_avg_pool2d([2, 2])?
                .f_flatten(1, -1)?
                .f_to_device(tch::Device::Cpu)?
                .f_to_kind(tch::Kind::Double)?;
            parts.push(pooled);
        }
        let t = tch::Tensor::f_cat(&parts, 0)?;
        let (rows, cols) = t.size2()?;
        let data = Vec::<f64>::try_from(t.f_flatten(0, -1)?)?;
        Ok(DMatrix::from_row_slice(rows as usize, cols as usize, &data))
    }
}

/// The embedding directory of a row and seed, made once (training it first).
pub fn row_embedding(row: Row, seed: u64, c: &Common, ds: &Dataset) -> Result<PathBuf> {
    let cell = c.cell_dir(row.name(), seed);
    std::fs::create_dir_all(&cell).at(&cell)?;
    let embed = cell.join("embed");
    let model = cell.join("model");
    let base = c.embed_config(row.loss().unwrap_or(LossKind::Triplet), seed)?;
    match row {
        Row::Ipca => {
            let size = (base.model.size.width, base.model.size.height);
            once(&embed, |tmp| {
                pca_embed(
                    ds,
                    c,
                    base.data.fps,
                    size,
                    "ipca",
                    &mut pixel_features(size),
                    tmp,
                )
            })?;
        }
        Row::Images => {
            crate::cells::untrained_model(&model, &c.root, &base, &c.commit)?;
            images_embedding(ds, c, &model, None, &embed)?;
        }
        _ => {
            crate::cells::trained_model(&model, &c.root, &base, &c.commit)?;
            embedded(&embed, &model, &c.root, c.cache.as_deref())?;
        }
    }
    Ok(embed)
}

/// The "Images" embedding of the untrained network in `model`: its backbone's pooled
/// features, 32 principal components ([`pca_embed`], [`backbone_features`]), made once.
pub fn images_embedding(
    ds: &Dataset,
    c: &Common,
    model: &Path,
    noise_std: Option<(f64, u64)>,
    embed: &Path,
) -> Result<()> {
    once(embed, |tmp| {
        let (m, net) = m2v_model::checkpoint::load_embedding(model, m2v_model::device())?;
        let size = (m.embed.net.input_width, m.embed.net.input_height);
        let id = format!("images-{}", m.id);
        pca_embed(
            ds,
            c,
            m.fps,
            size,
            &id,
            &mut backbone_features(&net, noise_std),
            tmp,
        )
    })?;
    Ok(())
}

/// One sequence model on one embedding: predictions then their score, each made once
/// (the HMM and HSMM columns through the run's `hmm`).
#[allow(clippy::too_many_arguments)] // a cell's coordinates, its settings and the run's HMM
pub fn column_score(
    embed: &Path,
    kind: Kind,
    labelled: Option<&BTreeSet<String>>,
    opts: &SeqOptions,
    ds: &Dataset,
    split: m2v_model::config::Split,
    out_dir: &Path,
    tag: &str,
    hmm: &mut HmmCache,
) -> Result<EvalReport> {
    let pred = out_dir.join(format!("pred-{tag}"));
    once(&pred, |tmp| {
        let classes = ClassMap::suturing();
        let (train, test) = load_split(embed, ds, &classes, split)?;
        let mask: Vec<bool> = train
            .iter()
            .map(|s| labelled.is_none_or(|l| l.contains(&s.name)))
            .collect();
        let p = fit_predict(kind, &train, &mask, &test, &classes, opts, hmm)?;
        write_predictions(tmp, &test, &p, &classes)
    })?;
    once_json(&out_dir.join(format!("{tag}.json")), || {
        if split == m2v_model::config::Split::Paper {
            return Ok(score_dir(&pred, ds)?);
        }
        // a fold's test trials, by name
        let (_, test) = m2v_model::data::split_trials(ds, split)?;
        Ok(m2v_eval::scoring::score_selected(
            &pred,
            ds,
            &test.join(","),
        )?)
    })
}

/// Table I of `rows` x `columns` (default: all of them) into `c.out`, cells made once:
/// `table1.json`, `table1.md` and the figures. The markdown table and where the figures
/// went are written to `report` (`m2v experiment table1` gives it stdout).
pub fn run(
    c: &Common,
    rows: Option<&[Row]>,
    columns: Option<&[Kind]>,
    report: &mut dyn Write,
) -> Result<Table1> {
    let ds = c.dataset()?;
    let rows: Vec<Row> = rows.map_or_else(|| ROWS.to_vec(), <[Row]>::to_vec);
    let columns: Vec<Kind> = columns.map_or_else(|| COLUMNS.to_vec(), <[Kind]>::to_vec);
    let table = cells_table(c, &ds, &rows, &columns)?;
    let figs = write_result(&c.out, "table1", &table, &markdown(&table), report)?;
    // the figures show M2V (or the last row run) with the first seed (0 unless --first-seed)
    let shown = if rows.contains(&Row::M2v) {
        Row::M2v
    } else {
        rows.last().copied().unwrap_or(Row::M2v)
    };
    let cell = c.cell_dir(shown.name(), c.first_seed);
    crate::figures::table1_figures(&ds, &cell, shown.label(), &columns, &figs)
        .in_cell(|| "the figures".into())?;
    crate::cells::report_figures(report, &figs, table.seconds)?;
    Ok(table)
}

/// The cells `rows` x `columns` of Table I in `c.out` (made once, on `c.split`) and the
/// table of every cell that OUT holds.
fn cells_table(c: &Common, ds: &Dataset, rows: &[Row], columns: &[Kind]) -> Result<Table1> {
    let t0 = std::time::Instant::now();
    let seeds = c.seed_list(4);
    let _lock = c.open_out()?;
    let mut hmm = HmmCache::new();
    let total = (seeds.len() * rows.len() * (1 + columns.len())) as u64;
    let pb = cells_bar(total, "table1");
    let mut reports: BTreeMap<(usize, usize), Vec<EvalReport>> = BTreeMap::new();
    for &seed in &seeds {
        for &row in rows {
            let ri = ROWS.iter().position(|r| *r == row).unwrap_or(0);
            pb.set_message(format!("{} seed {seed}: embedding", row.label()));
            let t1 = std::time::Instant::now();
            let embed = row_embedding(row, seed, c, ds)
                .in_cell(|| format!("{} seed {seed}", row.label()))?;
            log::info!(
                "{} seed {seed}: embedding ({:.1} s)",
                row.label(),
                t1.elapsed().as_secs_f64()
            );
            pb.inc(1);
            let cell = embed.parent().map(Path::to_owned).unwrap_or_default();
            for &kind in columns {
                let ci = COLUMNS.iter().position(|k| *k == kind).unwrap_or(0);
                pb.set_message(format!("{} seed {seed}: {}", row.label(), kind.name()));
                let t1 = std::time::Instant::now();
                let r = column_score(
                    &embed,
                    kind,
                    None,
                    &c.seq_options(seed),
                    ds,
                    c.split,
                    &cell,
                    kind.name(),
                    &mut hmm,
                )
                .in_cell(|| format!("{} + {} seed {seed}", row.label(), kind.name()))?;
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
    read_earlier_cells(c, &seeds, rows, columns, &mut reports)?;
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
                accuracy_ci: accuracy_interval(rs),
                edit: mean_std(&rs.iter().map(|r| r.edit).collect::<Vec<_>>()).0,
                f1_25: mean_std(&rs.iter().map(|r| r.f1_25).collect::<Vec<_>>()).0,
                f1_10: mean_std(&rs.iter().map(|r| r.f1_10).collect::<Vec<_>>()).0,
                paper: ROWS[*ri].paper()[*ci],
            },
        );
    }
    Ok(Table1 {
        quick: c.quick,
        seeds,
        test_trials,
        test_frames,
        cells,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The table shows every cell its OUT holds: the cells of earlier runs with other
/// `--rows` or `--columns` (same settings: experiment.json) are read back, not dropped.
fn read_earlier_cells(
    c: &Common,
    seeds: &[u64],
    rows: &[Row],
    columns: &[Kind],
    reports: &mut BTreeMap<(usize, usize), Vec<EvalReport>>,
) -> Result<()> {
    for &seed in seeds {
        for (ri, row) in ROWS.iter().enumerate() {
            for (ci, kind) in COLUMNS.iter().enumerate() {
                if rows.contains(row) && columns.contains(kind) {
                    continue;
                }
                let json = c
                    .cell_dir(row.name(), seed)
                    .join(format!("{}.json", kind.name()));
                if json.is_file() {
                    let text = std::fs::read_to_string(&json).at(&json)?;
                    let r: EvalReport = serde_json::from_str(&text).at(&json)?;
                    reports.entry((ri, ci)).or_default().push(r);
                }
            }
        }
    }
    Ok(())
}

/// LOUO figures published on JIGSAWS Suturing video, to sit beside ours: Lea et al.'s
/// TCN as issue 24 cites it (accuracy, edit 0..100, F1@10).
pub const PUBLISHED_LOUO: (&str, f64, f64, f64) = ("TCN (video)", 0.817, 86.6, 0.910);

/// One cell of Table I under LOUO.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LouoCell {
    /// Test frame accuracy per fold (each the mean over seeds), in fold order.
    pub accuracy: Vec<f64>,
    /// Mean over folds.
    pub mean: f64,
    /// Standard deviation over folds.
    pub std: f64,
    /// Mean edit over folds (0..100).
    pub edit: f64,
    /// Mean F1@10 over folds.
    pub f1_10: f64,
}

/// `table1_louo.json`: Table I's cells under LOUO.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Louo {
    /// The folds run (JIGSAWS' UserOut K: surgeon K's trials held out).
    pub folds: Vec<usize>,
    /// Seeds per fold.
    pub seeds: Vec<u64>,
    /// Settings.
    pub quick: bool,
    /// row -> column -> score.
    pub cells: BTreeMap<String, BTreeMap<String, LouoCell>>,
    /// Each fold's Table I (`OUT/louo/foldK/table1.json` holds the same).
    pub per_fold: Vec<Table1>,
    /// Wall-clock seconds of this invocation.
    pub seconds: f64,
}

/// Table I under the LOUO protocol of the JIGSAWS literature (`m2v experiment table1
/// --protocol louo`): the cells of `rows` x `columns` on each UserOut fold (one surgeon's
/// trials held out, the other seven's trained on), each fold in its own OUT
/// (`OUT/louo/foldK`, resumable like any OUT); the table is each cell's mean and spread
/// over folds, beside [`PUBLISHED_LOUO`]. Writes `table1_louo.json` and `.md` into OUT.
pub fn run_louo(
    c: &Common,
    rows: Option<&[Row]>,
    columns: Option<&[Kind]>,
    report: &mut dyn Write,
) -> Result<Louo> {
    let t0 = std::time::Instant::now();
    let ds = c.dataset()?;
    let folds: Vec<usize> = (1..=8)
        .filter(|&k| ds.experimental_split("UserOut", k, false).is_ok())
        .collect();
    if folds.is_empty() {
        return Err(ExperimentError::Invalid(format!(
            "{}: no UserOut fold under Experimental_setup/Suturing/unBalanced/GestureClassification/UserOut (JIGSAWS ships them, m2v synth writes them)",
            c.root.display()
        )));
    }
    let rows: Vec<Row> = rows.map_or_else(|| ROWS.to_vec(), <[Row]>::to_vec);
    let columns: Vec<Kind> = columns.map_or_else(|| COLUMNS.to_vec(), <[Kind]>::to_vec);
    let _lock = c.open_out()?;
    let mut per_fold = Vec::new();
    for &k in &folds {
        let ck = Common {
            out: c.out.join("louo").join(format!("fold{k}")),
            split: m2v_model::config::Split::Louo(k),
            ..c.clone()
        };
        let t = cells_table(&ck, &ds, &rows, &columns).in_cell(|| format!("LOUO fold {k}"))?;
        let json = ck.out.join("table1.json");
        std::fs::write(&json, serde_json::to_string_pretty(&t)?).at(&json)?;
        log::info!("LOUO fold {k} of {}: done", folds.len());
        per_fold.push(t);
    }
    let mut cells: BTreeMap<String, BTreeMap<String, LouoCell>> = BTreeMap::new();
    for row in ROWS {
        for col in COLUMNS {
            let got: Vec<&CellScore> = per_fold
                .iter()
                .filter_map(|t| t.cells.get(row.name()).and_then(|r| r.get(col.name())))
                .collect();
            if got.len() != per_fold.len() {
                continue;
            }
            let acc: Vec<f64> = got.iter().map(|s| s.mean).collect();
            let (mean, std) = mean_std(&acc);
            cells.entry(row.name().into()).or_default().insert(
                col.name().into(),
                LouoCell {
                    accuracy: acc,
                    mean,
                    std,
                    edit: mean_std(&got.iter().map(|s| s.edit).collect::<Vec<_>>()).0,
                    f1_10: mean_std(&got.iter().map(|s| s.f1_10).collect::<Vec<_>>()).0,
                },
            );
        }
    }
    let louo = Louo {
        folds,
        seeds: c.seed_list(4),
        quick: c.quick,
        cells,
        per_fold,
        seconds: t0.elapsed().as_secs_f64(),
    };
    write_result(&c.out, "table1_louo", &louo, &markdown_louo(&louo), report)?;
    writeln!(report, "{:.1} min", louo.seconds / 60.0).map_err(ExperimentError::Report)?;
    Ok(louo)
}

/// The LOUO table: one line per cell, mean +- std over folds, beside the published figure.
pub fn markdown_louo(t: &Louo) -> String {
    let (name, acc, edit, f1) = PUBLISHED_LOUO;
    let mut s = format!(
        "Table I under LOUO: {} folds (one surgeon held out each), test frame accuracy mean ± sample std over folds (each fold: mean over {} seed(s)){}; edit and F1@10 mean over folds.\n\n| cell | accuracy | edit | F1@10 |\n|---|---|---|---|\n",
        t.folds.len(),
        t.seeds.len(),
        if t.quick { ", --quick" } else { "" }
    );
    for row in ROWS {
        for col in COLUMNS {
            if let Some(c) = t.cells.get(row.name()).and_then(|r| r.get(col.name())) {
                s.push_str(&format!(
                    "| {}-{} | {:.3} ± {:.3} | {:.1} | {:.3} |\n",
                    row.label(),
                    col.name().to_uppercase(),
                    c.mean,
                    c.std,
                    c.edit,
                    c.f1_10
                ));
            }
        }
    }
    s.push_str(&format!(
        "| {name}, published | {acc:.3} | {edit:.1} | {f1:.3} |\n"
    ));
    s
}

/// Resamples of [`accuracy_interval`], and their seed (fixed: a table's interval repeats).
pub const BOOTSTRAP_RESAMPLES: usize = 2000;
const BOOTSTRAP_SEED: u64 = 46;

/// The 95 % interval of the mean accuracy of `runs` (one per seed, the same test trials):
/// a bootstrap over seeds and test trials (`m2v_eval::bootstrap`); none when the runs do
/// not score the same trials.
pub fn accuracy_interval(runs: &[EvalReport]) -> Option<[f64; 2]> {
    let names: Vec<&String> = runs.first()?.per_trial.keys().collect();
    if runs
        .iter()
        .any(|r| r.per_trial.keys().collect::<Vec<_>>() != names)
    {
        return None;
    }
    // the frames right from each trial's accuracy (exact; and tables written before the
    // counts were kept have them this way too)
    let counts: Vec<Vec<m2v_eval::bootstrap::TrialCounts>> = runs
        .iter()
        .map(|r| {
            r.per_trial
                .values()
                .map(|t| m2v_eval::bootstrap::TrialCounts {
                    correct: (t.accuracy * t.frames as f64).round() as usize,
                    ..t.counts()
                })
                .collect()
        })
        .collect();
    let iv = m2v_eval::bootstrap::intervals(&counts, BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED).ok()?;
    Some([iv.accuracy.lo, iv.accuracy.hi])
}

/// The markdown table: ours (mean +- std over seeds) with the paper's in parentheses.
pub fn markdown(t: &Table1) -> String {
    let mut s = format!(
        "Table I: test frame accuracy, {} test trials ({} frames), mean ± sample std over {} seed(s) [95 % interval, a bootstrap over test trials and seeds]{}; the paper's in parentheses.\n\n| | KNN | HMM | HSMM | CRF | RNN |\n|---|---|---|---|---|---|\n",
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
                    let ci = c
                        .accuracy_ci
                        .map(|[lo, hi]| format!(" [{lo:.3}, {hi:.3}]"))
                        .unwrap_or_default();
                    s.push_str(&format!(
                        " {:.3} ± {:.3}{ci} ({:.3}) |",
                        c.mean, c.std, c.paper
                    ));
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
