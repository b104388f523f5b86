//! The cells every experiment of Motion2Vec's Sec. IV (Tanwani et al., ICRA 2020,
//! arXiv:2006.00545) is made of, their resumable store in an output directory OUT, and
//! the settings they share ([`Common`]).
//!
//! Every experiment is a grid of cells (an embedding, a sequence model, a seed, ...),
//! each computed once: a step fills `NAME.partial` and renames it to `NAME` when done,
//! so a rerun of the same experiment skips what is finished and redoes only what was
//! interrupted (an interrupted embedding training continues from its last epoch).
//! The experiments of one OUT share their cells (Table I's M2V and svTCN embeddings are
//! the ones Fig. 5 and Table II use); `experiment.json` records the settings the cells
//! depend on, a run with other settings is refused, and `OUT/.lock` keeps a second
//! experiment from running in the same OUT at once.
//! Training and evaluation stay apart: every score is read back from the saved
//! embeddings (`m2v embed` format) and prediction CSVs (`m2v eval`'s input).

use crate::error::{AtPath as _, ExperimentError, InCell as _, Result};
use m2v_data::layout::Dataset;
use m2v_model::config::{EmbedConfig, LossKind, Split};
use m2v_model::embed::{CameraPolicy, EmbedRequest, TrialSelection, embed_trials};
use m2v_train::train::{TrainRequest, train_embedding, write_untrained};
use std::path::{Path, PathBuf};

/// The settings every experiment shares (`m2v experiment`'s common options).
#[derive(Debug, Clone)]
pub struct Common {
    /// Dataset root (containing Suturing/).
    pub root: PathBuf,
    /// Output directory (created; a rerun with the same settings resumes it).
    pub out: PathBuf,
    /// The size for our 2-core CPUs (small backbone at 128x96, few epochs, one seed);
    /// without it (or `paper`) the library's default size.
    pub quick: bool,
    /// Seeds to average over (default: 1 with `quick`, the paper's 4 without).
    pub seeds: Option<u64>,
    /// The first seed (seeds run `first_seed..first_seed + seeds`), so that more seeds
    /// can be added to a cell in another OUT, or on another machine, without rerunning
    /// the first ones.
    pub first_seed: u64,
    /// Backbone weights (safetensors by torchvision name) for the paper size.
    pub weights: Option<PathBuf>,
    /// Frame cache directory.
    pub cache: Option<PathBuf>,
    /// Embedding epochs with `quick`.
    pub quick_epochs: usize,
    /// biLSTM optimiser steps, instead of the size's (1000; 1500 with `paper`).
    pub rnn_steps: Option<usize>,
    /// Gaussian noise on the biLSTM's training embeddings (`[segmenter] input_noise`),
    /// instead of the recipe's 0.2 (0 with `paper`).
    pub rnn_noise: Option<f64>,
    /// Settings written over every trained embedding's configuration (`--embed-set
    /// KEY=VALUE`, e.g. `loss.mining = "random"`): one change at a time, for ablations.
    pub embed_set: Vec<(String, toml::Value)>,
    /// The commit the running program was built from, recorded in the model directories
    /// the experiments train.
    pub commit: String,
    /// The paper's size exactly (`--paper`): [`EmbedConfig::paper`] (Inception-v3 with
    /// ImageNet weights at 320x240, 30 epochs), the paper's seeds (4).
    pub paper: bool,
    /// The train/test split every cell of this OUT uses (the paper's, or one fold of
    /// LOUO/LOSO: `table1 --protocol louo` runs each fold in its own OUT).
    pub split: Split,
    /// Adam steps of Table II's pose networks, instead of the size's (1500 with `quick`,
    /// `[pose] steps` otherwise).
    pub pose_steps: Option<usize>,
}

/// The tables of the embedding's configuration that `--embed-set` may write.
pub const EMBED_SET_TABLES: [&str; 5] = ["data", "model", "loss", "train", "augment"];
/// The keys the experiments set per cell, which `--embed-set` may not.
pub const EMBED_SET_OWNED: [&str; 5] = [
    "data.split",
    "data.labelled",
    "loss.kind",
    "train.seed",
    "model.weights",
];

impl Common {
    /// The seeds.
    pub fn seed_list(&self, full: u64) -> Vec<u64> {
        let n = self.seeds.unwrap_or(if self.quick { 1 } else { full });
        (self.first_seed..self.first_seed + n).collect()
    }

    /// The directory of one cell: `OUT/cells/<name>/seed<S>`.
    pub fn cell_dir(&self, name: &str, seed: u64) -> PathBuf {
        self.out
            .join("cells")
            .join(name)
            .join(format!("seed{seed}"))
    }

    /// The embedding configuration of this size for `loss` and `seed`, with
    /// [`Common::embed_set`] written over it.
    pub fn embed_config(&self, loss: LossKind, seed: u64) -> Result<EmbedConfig> {
        let mut c = if self.paper {
            EmbedConfig::paper()
        } else if self.quick {
            let mut c = EmbedConfig::quick();
            c.train.epochs = self.quick_epochs;
            c
        } else {
            EmbedConfig::default()
        };
        for (key, _) in &self.embed_set {
            let table = key.split('.').next().unwrap_or_default();
            if !EMBED_SET_TABLES.contains(&table) || EMBED_SET_OWNED.contains(&key.as_str()) {
                return Err(ExperimentError::Invalid(format!(
                    "--embed-set {key}: only the embedding's own settings can be set ([{}], except {}: the experiment sets those per cell)",
                    EMBED_SET_TABLES.join("], ["),
                    EMBED_SET_OWNED.join(", ")
                )));
            }
        }
        c = c.with_settings(&self.embed_set, "--embed-set")?;
        c.loss.kind = loss;
        c.train.seed = seed;
        c.data.split = self.split.name();
        if let Some(w) = &self.weights {
            c.model.weights = Some(w.clone());
        }
        if let Some(d) = &self.cache {
            c.data.cache_dir = Some(d.clone());
        }
        Ok(c)
    }

    /// The sequence models' settings of this size (and `rnn_steps`, `rnn_noise`).
    pub fn seq_options(&self, seed: u64) -> crate::seqmodel::SeqOptions {
        let mut o = crate::seqmodel::seq_options(self.quick, seed);
        if self.paper {
            // the paper's biLSTM: 1500 steps on the embeddings as they are (the flags
            // below still apply over it)
            o.rnn = EmbedConfig::paper().segmenter;
        }
        if let Some(n) = self.rnn_steps {
            o.rnn.steps = n;
        }
        if let Some(z) = self.rnn_noise {
            o.rnn.input_noise = z;
        }
        o
    }

    /// The settings every cell depends on, recorded in `experiment.json`: the
    /// experiments of one OUT share their cells (Table I's M2V and svTCN embeddings are
    /// Fig. 5's and Table II's), so they must agree on these.
    pub fn settings_json(&self) -> serde_json::Value {
        let mut v = serde_json::json!({
            "root": self.root.display().to_string(),
            "quick": self.quick,
            "quick_epochs": self.quick_epochs,
            "weights": self.weights.as_ref().map(|w| w.display().to_string()),
            "rnn_steps": self.rnn_steps,
        });
        // the paper split and size are left implicit, so OUTs written before they existed
        // resume
        if self.split != Split::Paper {
            v["split"] = self.split.name().into();
        }
        if self.paper {
            v["paper"] = true.into();
        }
        // the pose networks' budget, when not the size's: left implicit as well, so that
        // an OUT of the sizes' budgets is every experiment's
        if let Some(n) = self.pose_steps {
            v["pose_steps"] = n.into();
        }
        // the biLSTM's recipe as the cells get it (the size's, --rnn-steps, --rnn-noise):
        // an OUT made under another (before 1000 steps with input noise 0.2 were the
        // recipe) is refused, so no table mixes cells of two recipes
        let rnn = self.seq_options(0).rnn;
        v["rnn"] = serde_json::json!({
            "steps": rnn.steps,
            "batch": rnn.batch,
            "window": rnn.window,
            "input_noise": rnn.input_noise,
        });
        // none is the default recipe, left implicit as the split is
        if !self.embed_set.is_empty() {
            let set: serde_json::Map<String, serde_json::Value> = self
                .embed_set
                .iter()
                .map(|(k, v)| (k.clone(), v.to_string().into()))
                .collect();
            v["embed_set"] = set.into();
        }
        v
    }

    /// What `--paper` will run, and how long it should take on one GPU: `trained` trained
    /// embeddings per seed over `ds`'s training frames, then every trial embedded. The
    /// rates are assumptions, said as such (no GPU here to measure them on).
    pub fn paper_plan(&self, ds: &Dataset, trained: usize) -> Result<String> {
        /// Inception-v3 to Mixed_5d at 320x240, fp32, batch 128, forward + backward
        /// (an A100/H100-class GPU; assumed, not measured).
        const TRAIN_IMAGES_S: f64 = 500.0;
        /// The same network forward only.
        const EMBED_IMAGES_S: f64 = 2000.0;
        let cfg = self.embed_config(LossKind::Triplet, 0)?;
        let (train, _) = self.split_trials(ds)?;
        // images per trial: both cameras, at the model's rate (each trial read once)
        let mut images = std::collections::BTreeMap::new();
        for t in &ds.trials {
            let n = ds.load(t)?.kinematics.len() as f64;
            images.insert(
                &t.name,
                2.0 * n * cfg.data.fps / m2v_data::layout::SOURCE_FPS,
            );
        }
        let train_images: f64 = train.iter().filter_map(|n| images.get(n)).sum();
        let all_images: f64 = images.values().sum();
        let seeds = self.seed_list(4).len();
        let runs = (trained * seeds) as f64;
        let train_s = runs * cfg.train.epochs as f64 * train_images / TRAIN_IMAGES_S;
        let embed_s = runs * all_images / EMBED_IMAGES_S;
        Ok(format!(
            "paper size: {} at {}x{} (weights {}), head {}x3x3 conv x2 -> spatial softmax -> FC {} -> {}-D, {} epochs of {:.0} training images, batch {}; {} trained embedding(s) x {} seed(s)\nexpected on one GPU: {:.1} h ({:.1} h training at an assumed {} images/s, {:.1} h embedding at {} images/s; the sequence models add minutes on a CPU)",
            cfg.model.backbone.name(),
            cfg.model.size.width,
            cfg.model.size.height,
            cfg.model
                .weights
                .as_ref()
                .map_or_else(|| "none".to_owned(), |w| w.display().to_string()),
            cfg.model.head_channels,
            cfg.model.head_fc,
            cfg.model.embedding_dim,
            cfg.train.epochs,
            train_images,
            cfg.train.batch,
            trained,
            seeds,
            (train_s + embed_s) / 3600.0,
            train_s / 3600.0,
            TRAIN_IMAGES_S,
            embed_s / 3600.0,
            EMBED_IMAGES_S,
        ))
    }

    /// The (train, test) trials of this OUT's split.
    pub fn split_trials(&self, ds: &Dataset) -> Result<(Vec<String>, Vec<String>)> {
        Ok(m2v_model::data::split_trials(ds, self.split)?)
    }

    /// Opens OUT for one experiment: takes its lock (one experiment at a time per OUT)
    /// and records or checks the shared settings.
    pub fn open_out(&self) -> Result<OutLock> {
        std::fs::create_dir_all(&self.out).at(&self.out)?;
        let lock = OutLock::take(&self.out)?;
        settings(&self.out, &self.settings_json())?;
        Ok(lock)
    }

    /// Opens the root.
    pub fn dataset(&self) -> Result<Dataset> {
        Ok(Dataset::open(&self.root, "Suturing")?)
    }
}

/// An exclusive lock on `OUT/.lock`, held while an experiment runs (released when
/// dropped, or when the process ends however it ends).
#[derive(Debug)]
pub struct OutLock {
    _file: std::fs::File,
}

impl OutLock {
    fn take(out: &Path) -> Result<Self> {
        let path = out.join(".lock");
        let file = std::fs::File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .at(&path)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(ExperimentError::Invalid(format!(
                    "{}: another m2v experiment is running in this directory (one at a time: they share its cells)",
                    out.display()
                )));
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(e).at(&path);
            }
        }
        Ok(Self { _file: file })
    }
}

/// Records the settings in `out/experiment.json`, or checks them against an earlier run.
pub fn settings(out: &Path, value: &serde_json::Value) -> Result<()> {
    std::fs::create_dir_all(out).at(out)?;
    let path = out.join("experiment.json");
    let text = serde_json::to_string_pretty(value)?;
    if path.exists() {
        let old = std::fs::read_to_string(&path).at(&path)?;
        let old: serde_json::Value = serde_json::from_str(&old).at(&path)?;
        if &old != value {
            return Err(ExperimentError::Invalid(format!(
                "{}: this directory holds a run with other settings ({}); choose a new --out",
                path.display(),
                serde_json::to_string(&old)?
            )));
        }
        return Ok(());
    }
    std::fs::write(&path, text).at(&path)
}

/// `dir`, made once: `fill` writes into `dir.partial`, which becomes `dir` when it
/// returns. A leftover `.partial` of an interrupted run is removed first. Returns
/// whether it ran.
pub fn once(dir: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<bool> {
    if dir.exists() {
        return Ok(false);
    }
    let tmp = partial(dir);
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).at(&tmp)?;
    }
    fill(&tmp)?;
    std::fs::rename(&tmp, dir).at(dir)?;
    Ok(true)
}

/// An experiment's result in `OUT`: `STEM.json` and `STEM.md` (replaced on every run,
/// they show every cell OUT holds), the markdown also to `report`; returns where the
/// figures go (`OUT/figures`, created).
pub fn write_result<T: serde::Serialize>(
    out: &Path,
    stem: &str,
    result: &T,
    md: &str,
    report: &mut dyn std::io::Write,
) -> Result<PathBuf> {
    let json = out.join(format!("{stem}.json"));
    std::fs::write(&json, serde_json::to_string_pretty(result)?).at(&json)?;
    let md_path = out.join(format!("{stem}.md"));
    std::fs::write(&md_path, md).at(&md_path)?;
    write!(report, "{md}").map_err(ExperimentError::Report)?;
    let figs = out.join("figures");
    std::fs::create_dir_all(&figs).at(&figs)?;
    Ok(figs)
}

/// The last line of an experiment's report: where its figures are and how long it took.
pub fn report_figures(report: &mut dyn std::io::Write, figs: &Path, seconds: f64) -> Result<()> {
    writeln!(
        report,
        "figures: {}; {:.1} min",
        figs.display(),
        seconds / 60.0
    )
    .map_err(ExperimentError::Report)
}

/// A JSON file, written once: `make` computes it unless it exists, in which case it is
/// read back.
pub fn once_json<T: serde::Serialize + serde::de::DeserializeOwned>(
    path: &Path,
    make: impl FnOnce() -> Result<T>,
) -> Result<T> {
    if path.exists() {
        let text = std::fs::read_to_string(path).at(path)?;
        return serde_json::from_str(&text).at(path);
    }
    let v = make()?;
    let tmp = path.with_extension("json.partial");
    std::fs::write(&tmp, serde_json::to_string_pretty(&v)?).at(&tmp)?;
    std::fs::rename(&tmp, path).at(&tmp)?;
    Ok(v)
}

fn partial(dir: &Path) -> PathBuf {
    let mut s = dir.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

/// A trained embedding model directory, made once; an interrupted training continues
/// from its last finished epoch. `commit` is recorded in it.
pub fn trained_model(dir: &Path, root: &Path, cfg: &EmbedConfig, commit: &str) -> Result<()> {
    if dir.exists() {
        return Ok(());
    }
    let tmp = partial(dir);
    let resume = tmp.join("train_state.json").is_file();
    if tmp.exists() && !resume {
        std::fs::remove_dir_all(&tmp).at(&tmp)?;
    }
    let mut req = TrainRequest::new(root.to_owned(), tmp.clone(), cfg.clone(), commit.to_owned());
    req.resume = resume;
    req.progress = false;
    train_embedding(&req).in_cell(|| format!("training {}", tmp.display()))?;
    std::fs::rename(&tmp, dir).at(&tmp)?;
    Ok(())
}

/// The untrained network's model directory ("Images"), made once. `commit` is recorded
/// in it.
pub fn untrained_model(dir: &Path, root: &Path, cfg: &EmbedConfig, commit: &str) -> Result<()> {
    once(dir, |tmp| {
        let req = TrainRequest::new(
            root.to_owned(),
            tmp.to_owned(),
            cfg.clone(),
            commit.to_owned(),
        );
        Ok(write_untrained(&req)?)
    })?;
    Ok(())
}

/// Every trial embedded with `model` (fused cameras) into `dir`, made once.
pub fn embedded(dir: &Path, model: &Path, root: &Path, cache: Option<&Path>) -> Result<()> {
    once(dir, |tmp| {
        embed_trials(&EmbedRequest {
            model: model.to_owned(),
            root: root.to_owned(),
            trials: TrialSelection::All,
            out: tmp.to_owned(),
            camera: CameraPolicy::Fused,
            cache_dir: cache.map(Path::to_owned),
            progress: false,
        })?;
        Ok(())
    })?;
    Ok(())
}

/// A progress bar over an experiment's cells (stderr).
pub fn cells_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let pb = indicatif::ProgressBar::new(len);
    pb.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{what} [{{elapsed_precise}}] {{bar:30}} {{pos}}/{{len}} cells {{msg}}"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    pb
}

/// Mean and sample standard deviation (n - 1: the one convention of every table,
/// [`m2v_eval::bootstrap::sample_std`]; 0 for one value).
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (m, m2v_eval::bootstrap::sample_std(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn common(quick: bool, seeds: Option<u64>, first_seed: u64) -> Common {
        Common {
            root: PathBuf::from("root"),
            out: PathBuf::from("out"),
            quick,
            seeds,
            first_seed,
            weights: None,
            cache: None,
            quick_epochs: 2,
            rnn_steps: None,
            rnn_noise: None,
            embed_set: Vec::new(),
            commit: "test".into(),
            paper: false,
            split: Split::Paper,
            pose_steps: None,
        }
    }

    #[test]
    fn spreads_are_sample_standard_deviations() {
        // numpy.std([0.80, 0.82, 0.84, 0.86], ddof=1) = 0.025819888974716
        let (m, s) = mean_std(&[0.80, 0.82, 0.84, 0.86]);
        assert!((m - 0.83).abs() < 1e-12);
        assert!((s - 0.025_819_888_974_716).abs() < 1e-12, "{s}");
        assert_eq!(mean_std(&[0.8]), (0.8, 0.0));
    }

    #[test]
    fn seeds_start_at_the_first_seed() {
        assert_eq!(common(true, None, 0).seed_list(4), vec![0]);
        assert_eq!(common(false, None, 0).seed_list(4), vec![0, 1, 2, 3]);
        assert_eq!(common(true, Some(2), 2).seed_list(4), vec![2, 3]);
        assert_eq!(common(false, None, 5).seed_list(4), vec![5, 6, 7, 8]);
        // each seed's embedding is trained with that seed
        let c = common(true, Some(2), 2);
        let seeds: Vec<u64> = c
            .seed_list(4)
            .into_iter()
            .map(|s| c.embed_config(LossKind::Triplet, s).map(|e| e.train.seed))
            .collect::<Result<_>>()
            .unwrap();
        assert_eq!(seeds, vec![2, 3]);
    }
}
