//! Fig. 5 of Motion2Vec (Sec. IV-D, Tanwani et al., ICRA 2020, arXiv:2006.00545): test
//! frame accuracy against the fraction of labelled training demonstrations for five
//! methods (`m2v experiment labeled-fraction`):
//!
//! - `triplet-rnn-ss`: Motion2Vec with the semi-supervised rounds (Sec. III-C): the
//!   triplet embedding and biLSTM of the labelled trials, then pseudo-labels of the
//!   unlabelled ones, retraining, and the final model's biLSTM (at 100 % there is nothing
//!   to pseudo-label: it is `triplet-rnn`);
//! - `triplet-rnn`: the triplet embedding trained on the labelled trials, a biLSTM on them;
//! - `svtcn-rnn`: the svTCN embedding (no labels, every training trial), a biLSTM on the
//!   labelled trials;
//! - `triplet-hmm`, `svtcn-hmm`: a Gaussian HMM fitted on every training trial, its
//!   greedy state map on the labelled ones only, as the paper evaluates it.
//!
//! The labelled trials of a fraction are the seeded draw of `m2v train --labelled`;
//! every method of that fraction and seed uses the same ones. The triplet embedding of
//! every share trains as many optimiser steps as the one of 100 % (its steps per epoch,
//! from its `metrics.jsonl`, for the same epochs), so that the curve compares labels,
//! not training time: an epoch over one labelled trial is 1/31 of the batches of an
//! epoch over all of them. Layout of OUT (shared with
//! `table1`, whose svTCN and M2V cells are the 100 % points here):
//! `cells/svtcn/seed<S>/` (embedding, `pred-<model>-f<F>`), `cells/m2v-f<F>/seed<S>/`
//! (`model`, `embed`, `pred-*`, `ss/` the semi-supervised model; `cells/m2v/` at 100 %),
//! `fig5.json`, `fig5.md`, `figures/fig5_labeled_fraction.png`; another recipe of the
//! semi-supervised rounds ([`SemiRecipe`]) adds `ss<suffix>/`, `fig5<suffix>.*` and
//! `fig5_labeled_fraction<suffix>.png` beside them.

use crate::cells::{
    Common, cells_bar, embedded, mean_std, once, once_json, trained_model, write_result,
};
use crate::error::{AtPath as _, ExperimentError, InCell as _, Result};
use crate::seqmodel::{HmmCache, Kind, Predicted, load_split, to_tensor, write_predictions};
use crate::table1::{Row, column_score, row_embedding};
use m2v_data::classes::ClassMap;
use m2v_eval::scoring::score_dir;
use m2v_model::checkpoint::{EMBED_FILE, MODEL_TOML, load_segmenter, read_model};
use m2v_model::config::{Labelled, LossKind};
use m2v_train::pipeline::{StageRequest, stage_segmenter, stage_semi};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::Path;

/// The methods, in the figure's order.
pub const METHODS: [&str; 5] = [
    "triplet-rnn-ss",
    "triplet-rnn",
    "svtcn-rnn",
    "triplet-hmm",
    "svtcn-hmm",
];

/// One point of a curve.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Point {
    /// The `--labelled` value.
    pub labelled: String,
    /// Labelled training trials.
    pub labelled_trials: usize,
    /// Their share of the training trials.
    pub fraction: f64,
    /// Accuracy per seed.
    pub accuracy: Vec<f64>,
    /// Mean.
    pub mean: f64,
    /// Standard deviation over seeds.
    pub std: f64,
}

/// How `triplet-rnn-ss`'s semi-supervised rounds run: the size's `[semi]` (with
/// `quick`: 1 round of 1 epoch), with these changes. Each recipe has cells of its own
/// (`ss<suffix>`, `ss-embed<suffix>`, `pred-ss<suffix>`, `ss<suffix>.json`), so recipes
/// can be compared in one OUT.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SemiRecipe {
    /// Rounds (`[semi] max_rounds`), instead of the size's.
    pub rounds: Option<usize>,
    /// Embedding epochs per round (`[semi] epochs`), instead of the size's.
    pub epochs: Option<usize>,
    /// Each round's segmenter also trains on the kept pseudo-labels (`[semi]
    /// segmenter_pseudo`; the paper's trains on the labelled trials only).
    pub segmenter_pseudo: bool,
    /// The probability a pseudo-label needs to be kept (`[semi] min_confidence`), instead
    /// of the size's (0: the top-k alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_confidence: Option<f64>,
    /// Pseudo-labels kept per surgeme (`[semi] top_k`), instead of the size's 300.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub top_k: Option<usize>,
}

impl SemiRecipe {
    /// `config` of this recipe at the size (`quick`: 1 round of 1 epoch by default).
    pub fn apply(&self, config: &mut m2v_model::config::SemiConfig, quick: bool) {
        if quick {
            config.max_rounds = 1;
            config.epochs = 1;
        }
        if let Some(r) = self.rounds {
            config.max_rounds = r;
        }
        if let Some(e) = self.epochs {
            config.epochs = e;
        }
        config.segmenter_pseudo = self.segmenter_pseudo;
        if let Some(c) = self.min_confidence {
            config.min_confidence = c;
        }
        if let Some(k) = self.top_k {
            config.top_k = k;
        }
    }

    /// The same recipe with the changes that are the size's own defaults dropped, so
    /// that `--semi-rounds 1` with `quick` is the default recipe, with its cells.
    pub fn canonical(self, quick: bool) -> Self {
        let mut base = m2v_model::config::SemiConfig::default();
        Self::default().apply(&mut base, quick);
        Self {
            rounds: self.rounds.filter(|&r| r != base.max_rounds),
            epochs: self.epochs.filter(|&e| e != base.epochs),
            segmenter_pseudo: self.segmenter_pseudo,
            min_confidence: self.min_confidence.filter(|&c| c != base.min_confidence),
            top_k: self.top_k.filter(|&k| k != base.top_k),
        }
    }

    /// The suffix of this recipe's cells: empty for the size's own, else e.g.
    /// `-r3-e2-pseudo` or `-e0-pseudo-k1000000-c0.9`.
    pub fn suffix(&self) -> String {
        let mut s = String::new();
        if let Some(r) = self.rounds {
            s.push_str(&format!("-r{r}"));
        }
        if let Some(e) = self.epochs {
            s.push_str(&format!("-e{e}"));
        }
        if self.segmenter_pseudo {
            s.push_str("-pseudo");
        }
        if let Some(k) = self.top_k {
            s.push_str(&format!("-k{k}"));
        }
        if let Some(c) = self.min_confidence {
            s.push_str(&format!("-c{c}"));
        }
        s
    }
}

/// `fig5.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Fig5 {
    /// Settings.
    pub quick: bool,
    /// The semi-supervised rounds' recipe (the changes asked for).
    #[serde(default)]
    pub semi: SemiRecipe,
    /// The `[semi]` table the rounds ran with: the size's, with the recipe applied
    /// (absent in files written before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub semi_config: Option<m2v_model::config::SemiConfig>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Training trials.
    pub train_trials: usize,
    /// method -> points.
    pub methods: BTreeMap<String, Vec<Point>>,
    /// Seconds of this invocation.
    pub seconds: f64,
}

fn tag(l: Labelled) -> String {
    l.to_string()
}

/// Optimiser steps per epoch of a trained model: its first epoch's batches, used and
/// skipped, from `metrics.jsonl`.
fn steps_per_epoch(model: &Path) -> Result<usize> {
    let p = model.join("metrics.jsonl");
    let text = std::fs::read_to_string(&p).at(&p)?;
    let first = text.lines().next().ok_or_else(|| ExperimentError::Store {
        path: p.display().to_string(),
        detail: "no epoch recorded".into(),
    })?;
    let v: serde_json::Value = serde_json::from_str(first).at(&p)?;
    let n = |k: &str| v[k].as_u64();
    match (n("steps"), n("skipped_batches")) {
        (Some(s), skipped) => {
            usize::try_from(s + skipped.unwrap_or(0)).map_err(|_| ExperimentError::Store {
                path: p.display().to_string(),
                detail: format!("steps = {s}: not a count"),
            })
        }
        (None, _) => Err(ExperimentError::Store {
            path: p.display().to_string(),
            detail: "line 1 has no \"steps\"".into(),
        }),
    }
}

/// The semi-supervised model of a fraction, made once: a copy of the triplet embedding,
/// its biLSTM on the labelled trials, then the rounds.
fn semi_model(model: &Path, dir: &Path, c: &Common, semi: SemiRecipe) -> Result<()> {
    once(dir, |tmp| {
        std::fs::create_dir_all(tmp).at(tmp)?;
        for f in [MODEL_TOML, EMBED_FILE, "config.toml"] {
            std::fs::copy(model.join(f), tmp.join(f)).at(&model.join(f))?;
        }
        let mut config = read_model(model)?.training.config;
        // the biLSTM recipe of triplet-rnn (the size's, --rnn-steps, --rnn-noise)
        config.segmenter = c.seq_options(0).rnn;
        semi.apply(&mut config.semi, c.quick);
        let req = StageRequest {
            dir: tmp.to_owned(),
            root: c.root.clone(),
            config,
            commit: c.commit.clone(),
            progress: false,
        };
        stage_segmenter(&req)?;
        stage_semi(&req)?;
        Ok(())
    })?;
    Ok(())
}

/// The default labelled shares: 1, 0.25, 0.5, all with `quick`; 1, 0.1, 0.25, 0.5,
/// 0.75, all without.
fn default_fractions(quick: bool) -> Vec<Labelled> {
    let mut v = vec![Labelled::Count(1)];
    if quick {
        v.extend([Labelled::Fraction(0.25), Labelled::Fraction(0.5)]);
    } else {
        v.extend([0.1, 0.25, 0.5, 0.75].map(Labelled::Fraction));
    }
    v.push(Labelled::All);
    v
}

/// method -> fraction index -> (labelled count, accuracy per seed)
type Accuracies = BTreeMap<&'static str, BTreeMap<usize, (usize, Vec<f64>)>>;

/// Fig. 5 at the labelled shares `fractions` (default: 1, 0.25, 0.5, all with `quick`;
/// 1, 0.1, 0.25, 0.5, 0.75, all without) into `c.out`, cells made once: `fig5.json`,
/// `fig5.md` and the figure. The markdown table and where the figure went are written to
/// `report` (`m2v experiment labeled-fraction` gives it stdout).
pub fn run(
    c: &Common,
    fractions: Option<&[Labelled]>,
    semi: SemiRecipe,
    report: &mut dyn Write,
) -> Result<Fig5> {
    let t0 = std::time::Instant::now();
    let semi = semi.canonical(c.quick);
    let ds = c.dataset()?;
    let seeds = c.seed_list(5);
    let fractions = fractions
        .map(<[Labelled]>::to_vec)
        .unwrap_or_else(|| default_fractions(c.quick));
    let _lock = c.open_out()?;
    let (train_names, _) = ds.paper_split();
    let mut shares = Shares {
        c,
        ds: &ds,
        classes: ClassMap::suturing(),
        train_trials: train_names.len(),
        hmm: HmmCache::new(),
        semi,
        pb: cells_bar((seeds.len() * (1 + fractions.len() * 6)) as u64, "fig5  "),
        acc: BTreeMap::new(),
    };
    for &seed in &seeds {
        shares.seed(seed, &fractions)?;
    }
    shares.pb.finish_and_clear();
    let mut semi_config = m2v_model::config::SemiConfig::default();
    semi.apply(&mut semi_config, c.quick);
    let fig = Fig5 {
        quick: c.quick,
        semi,
        semi_config: Some(semi_config),
        seeds,
        train_trials: train_names.len(),
        methods: points(&shares.acc, &fractions, train_names.len()),
        seconds: t0.elapsed().as_secs_f64(),
    };
    write_fig(c, &fig, report)?;
    Ok(fig)
}

/// The curves' points: mean and spread over seeds of each method at each share.
fn points(
    acc: &Accuracies,
    fractions: &[Labelled],
    train_trials: usize,
) -> BTreeMap<String, Vec<Point>> {
    acc.iter()
        .map(|(m, by)| {
            let pts = by
                .iter()
                .map(|(fi, (n, a))| {
                    let (mean, std) = mean_std(a);
                    Point {
                        labelled: fractions[*fi].to_string(),
                        labelled_trials: *n,
                        fraction: *n as f64 / train_trials.max(1) as f64,
                        accuracy: a.clone(),
                        mean,
                        std,
                    }
                })
                .collect();
            ((*m).to_owned(), pts)
        })
        .collect()
}

/// `fig5.json`, `fig5.md` and the curve PNG (`fig5<suffix>.*` and
/// `fig5_labeled_fraction<suffix>.png` for another semi-supervised recipe, so that no
/// recipe's figure replaces another's); the table and the figure's place to `report`.
fn write_fig(c: &Common, fig: &Fig5, report: &mut dyn Write) -> Result<()> {
    let sfx = fig.semi.suffix();
    let figs = write_result(&c.out, &format!("fig5{sfx}"), fig, &markdown(fig), report)?;
    let series: Vec<(String, Vec<(f64, f64)>)> = METHODS
        .iter()
        .filter_map(|m| {
            fig.methods.get(*m).map(|p| {
                (
                    (*m).to_owned(),
                    p.iter().map(|p| (p.fraction, p.mean)).collect(),
                )
            })
        })
        .collect();
    crate::figures::curve_png(
        &format!(
            "Fig. 5: labelled demonstrations ({} training trials, {} seed(s))",
            fig.train_trials,
            fig.seeds.len()
        ),
        &series,
        &figs.join(format!("fig5_labeled_fraction{sfx}.png")),
    )?;
    crate::cells::report_figures(report, &figs, fig.seconds)?;
    Ok(())
}

/// The cells of Fig. 5 as they are made, seed by seed and share by share.
struct Shares<'a> {
    c: &'a Common,
    ds: &'a m2v_data::layout::Dataset,
    classes: ClassMap,
    train_trials: usize,
    hmm: HmmCache,
    semi: SemiRecipe,
    pb: indicatif::ProgressBar,
    acc: Accuracies,
}

impl Shares<'_> {
    /// Every share of one seed: the svTCN embedding and the 100 % triplet embedding
    /// first (its steps per epoch are every share's), then each share's cells.
    fn seed(&mut self, seed: u64, fractions: &[Labelled]) -> Result<()> {
        let c = self.c;
        self.pb.set_message(format!("svTCN seed {seed}"));
        let svtcn = row_embedding(Row::Svtcn, seed, c, self.ds)?;
        self.pb.inc(1);
        let full_cell = c.cell_dir("m2v", seed);
        self.pb
            .set_message(format!("triplet, all labelled, seed {seed}"));
        let mut full_cfg = c.embed_config(LossKind::Triplet, seed)?;
        full_cfg.data.labelled = Labelled::All;
        trained_model(&full_cell.join("model"), &c.root, &full_cfg, &c.commit)?;
        let full_steps = steps_per_epoch(&full_cell.join("model"))?;
        for (fi, &f) in fractions.iter().enumerate() {
            self.share(seed, fi, f, full_steps, &svtcn)?;
        }
        Ok(())
    }

    /// One share of one seed: its triplet embedding, the four rnn/hmm cells on it and
    /// on the svTCN embedding, and the semi-supervised model.
    fn share(
        &mut self,
        seed: u64,
        fi: usize,
        f: Labelled,
        full_steps: usize,
        svtcn: &Path,
    ) -> Result<()> {
        let c = self.c;
        // with every trial labelled, the triplet embedding is Table I's M2V row
        let name = if f == Labelled::All {
            "m2v".to_owned()
        } else {
            format!("m2v-f{}", tag(f))
        };
        let cell = c.cell_dir(&name, seed);
        std::fs::create_dir_all(&cell).at(&cell)?;
        self.pb
            .set_message(format!("triplet, {f} labelled, seed {seed}"));
        let mut cfg = c.embed_config(LossKind::Triplet, seed)?;
        cfg.data.labelled = f;
        if f != Labelled::All {
            cfg.train.steps_per_epoch = full_steps;
        }
        let model = cell.join("model");
        trained_model(&model, &c.root, &cfg, &c.commit)?;
        let embed = cell.join("embed");
        embedded(&embed, &model, &c.root, c.cache.as_deref())?;
        self.pb.inc(1);
        let labelled: BTreeSet<String> = read_model(&model)?
            .training
            .labelled_trials
            .into_iter()
            .collect();
        let n = labelled.len();
        let opts = c.seq_options(seed);
        // the svTCN embedding's predictions of this share (Table I's at 100 %)
        let suffix = if f == Labelled::All {
            String::new()
        } else {
            format!("-f{}", tag(f))
        };
        let svtcn_cell = svtcn.parent().unwrap_or(Path::new(""));
        for (m, kind, emb, out) in [
            ("triplet-rnn", Kind::Rnn, embed.as_path(), cell.as_path()),
            ("triplet-hmm", Kind::Hmm, &embed, &cell),
            ("svtcn-rnn", Kind::Rnn, svtcn, svtcn_cell),
            ("svtcn-hmm", Kind::Hmm, svtcn, svtcn_cell),
        ] {
            self.pb
                .set_message(format!("{m}, {f} labelled, seed {seed}"));
            let t = if out == cell {
                kind.name().to_owned()
            } else {
                format!("{}{suffix}", kind.name())
            };
            let r = column_score(
                emb,
                kind,
                Some(&labelled),
                &opts,
                self.ds,
                m2v_model::config::Split::Paper,
                out,
                &t,
                &mut self.hmm,
            )
            .in_cell(|| format!("{m}, {f} labelled, seed {seed}"))?;
            self.put(m, fi, n, r.accuracy);
            self.pb.inc(1);
        }
        self.pb
            .set_message(format!("triplet-rnn-ss, {f} labelled, seed {seed}"));
        let ss = if n == self.train_trials {
            // nothing to pseudo-label: the supervised model
            score_dir(&cell.join("pred-rnn"), self.ds)?.accuracy
        } else {
            self.semi_accuracy(&cell, &model)?
        };
        self.put("triplet-rnn-ss", fi, n, ss);
        self.pb.inc(1);
        Ok(())
    }

    /// The semi-supervised model of a share's cell (made once), its embedding, its
    /// biLSTM's offline predictions and their accuracy.
    fn semi_accuracy(&self, cell: &Path, model: &Path) -> Result<f64> {
        let c = self.c;
        let sfx = self.semi.suffix();
        let dir = cell.join(format!("ss{sfx}"));
        semi_model(model, &dir, c, self.semi)?;
        let ss_embed = cell.join(format!("ss-embed{sfx}"));
        embedded(&ss_embed, &dir, &c.root, c.cache.as_deref())?;
        let pred = cell.join(format!("pred-ss{sfx}"));
        once(&pred, |tmp| {
            let (_, test) = load_split(
                &ss_embed,
                self.ds,
                &self.classes,
                m2v_model::config::Split::Paper,
            )?;
            let (_, seg) = load_segmenter(&dir, m2v_model::device())?;
            let p: Vec<Predicted> = test
                .iter()
                .map(|s| {
                    Ok(Predicted::from_frames(m2v_model::policy::label_offline(
                        &seg,
                        &to_tensor(&s.x),
                    )?))
                })
                .collect::<Result<_>>()?;
            write_predictions(tmp, &test, &p, &self.classes)
        })?;
        Ok(once_json(&cell.join(format!("ss{sfx}.json")), || {
            Ok(score_dir(&pred, self.ds)?)
        })?
        .accuracy)
    }

    fn put(&mut self, m: &'static str, fi: usize, n: usize, a: f64) {
        self.acc
            .entry(m)
            .or_default()
            .entry(fi)
            .or_insert_with(|| (n, Vec::new()))
            .1
            .push(a);
    }
}

/// The markdown table: one row per method, one column per labelled share.
pub fn markdown(f: &Fig5) -> String {
    let Some(first) = f.methods.values().next() else {
        return String::new();
    };
    let mut s = format!(
        "Fig. 5: test frame accuracy against labelled training trials (of {}), mean ± sample std over {} seed(s){}{}.\n\n| method |",
        f.train_trials,
        f.seeds.len(),
        if f.quick { ", --quick" } else { "" },
        if f.semi == SemiRecipe::default() {
            String::new()
        } else {
            format!(", semi-supervised recipe {}", &f.semi.suffix()[1..])
        }
    );
    for p in first {
        s.push_str(&format!(
            " {} ({:.0} %) |",
            p.labelled_trials,
            100.0 * p.fraction
        ));
    }
    s.push_str("\n|---|");
    s.push_str(&"---|".repeat(first.len()));
    s.push('\n');
    for m in METHODS {
        if let Some(pts) = f.methods.get(m) {
            s.push_str(&format!("| {m} |"));
            for p in pts {
                if p.accuracy.len() > 1 {
                    s.push_str(&format!(" {:.3} ± {:.3} |", p.mean, p.std));
                } else {
                    s.push_str(&format!(" {:.3} |", p.mean));
                }
            }
            s.push('\n');
        }
    }
    s
}
