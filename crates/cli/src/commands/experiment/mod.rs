//! `m2v experiment table1 | labeled-fraction | pose`: the paper's experiments (Sec. IV),
//! each one command writing JSON, a markdown table with the paper's numbers beside ours,
//! and PNG figures, into `--out`.
//!
//! Every experiment is a grid of cells (an embedding, a sequence model, a seed, ...),
//! each computed once: a step fills `NAME.partial` and renames it to `NAME` when done,
//! so a rerun of the same command skips what is finished and redoes only what was
//! interrupted (an interrupted embedding training continues from its last epoch).
//! The experiments of one OUT share their cells (Table I's M2V and svTCN embeddings are
//! the ones Fig. 5 and Table II use); `experiment.json` records the settings the cells
//! depend on, a run with other settings is refused, and `OUT/.lock` keeps a second
//! experiment from running in the same OUT at once.
//! Training and evaluation stay apart: every score is read back from the saved
//! embeddings (`m2v embed` format) and prediction CSVs (`m2v eval`'s input).
//!
//! The experiments are `m2v_experiment`'s ([`m2v_experiment::table1`],
//! [`m2v_experiment::fraction`], [`m2v_experiment::pose`]); this module is their
//! arguments.

use m2v_experiment::seqmodel::Kind;
use m2v_experiment::table1::Row;
use m2v_model::config::Labelled;
use std::path::PathBuf;

/// Arguments of `m2v experiment`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Which experiment.
    #[command(subcommand)]
    pub which: Which,
}

/// The experiments.
#[derive(Debug, clap::Subcommand)]
pub enum Which {
    /// Table I: every embedding row x every sequence column, averaged over seeds.
    Table1(Table1Args),
    /// Fig. 5: accuracy against the fraction of labelled demonstrations.
    LabeledFraction(FractionArgs),
    /// Table II: pose imitation from images and from Motion2Vec, with and without noise.
    Pose(PoseArgs),
}

/// Runs `m2v experiment`: the experiment's markdown table and where its figures went on
/// stdout.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut stdout = std::io::stdout();
    let common = match &args.which {
        Which::Table1(a) => &a.common,
        Which::LabeledFraction(a) => &a.common,
        Which::Pose(a) => &a.common,
    };
    if common.paper && common.weights.is_none() {
        anyhow::bail!(
            "--paper trains the paper's Inception-v3 from its ImageNet weights: give them with --weights FILE (safetensors by torchvision name; `python scripts/export_torchvision.py --weights DEFAULT --out inception_v3_imagenet.safetensors` writes them where torchvision can download them)"
        );
    }
    // the settings are checked before anything is read or trained
    common
        .settings()
        .embed_config(m2v_model::config::LossKind::Triplet, 0)?;
    if let Which::Table1(a) = &args.which
        && a.common.paper
    {
        let c = a.common.settings();
        let rows = a
            .rows
            .clone()
            .unwrap_or_else(|| m2v_experiment::table1::ROWS.to_vec());
        let trained = rows
            .iter()
            .filter(|r| !matches!(r, Row::Ipca | Row::Images))
            .count();
        println!("{}", c.paper_plan(&c.dataset()?, trained)?);
        if a.plan {
            return Ok(());
        }
    }
    match &args.which {
        Which::Table1(a) => match a.protocol {
            Protocol::Paper => {
                m2v_experiment::table1::run(
                    &a.common.settings(),
                    a.rows.as_deref(),
                    a.columns.as_deref(),
                    &mut stdout,
                )?;
            }
            Protocol::Louo => {
                m2v_experiment::table1::run_louo(
                    &a.common.settings(),
                    a.rows.as_deref(),
                    a.columns.as_deref(),
                    &mut stdout,
                )?;
            }
        },
        Which::LabeledFraction(a) => {
            let semi = m2v_experiment::fraction::SemiRecipe {
                rounds: a.semi_rounds,
                epochs: a.semi_epochs,
                segmenter_pseudo: a.semi_pseudo_segmenter,
                min_confidence: a.semi_min_confidence,
                top_k: a.semi_top_k,
            };
            m2v_experiment::fraction::run(
                &a.common.settings(),
                a.fractions.as_deref(),
                semi,
                &mut stdout,
            )?;
        }
        Which::Pose(a) => {
            let c = m2v_experiment::cells::Common {
                pose_steps: a.pose_steps,
                ..a.common.settings()
            };
            m2v_experiment::pose::run(&c, a.model.as_deref(), &mut stdout)?;
        }
    }
    Ok(())
}

/// The options every experiment shares.
#[derive(Debug, Clone, clap::Args)]
pub struct Common {
    /// Dataset root (containing Suturing/).
    #[arg(long)]
    pub root: PathBuf,
    /// Output directory (created; a rerun with the same settings resumes it).
    #[arg(long)]
    pub out: PathBuf,
    /// The size for our 2-core CPUs (small backbone at 128x96, few epochs, one seed);
    /// without it (or --paper) the library's default size (small backbone at 160x120, 20
    /// epochs, 4 seeds).
    #[arg(long, conflicts_with = "paper")]
    pub quick: bool,
    /// The paper's size exactly, for a user with JIGSAWS and a GPU: Inception-v3 from its
    /// ImageNet weights (--weights) at 320x240, 30 epochs, 4 seeds; prints what it will
    /// run and its expected time on one GPU first.
    #[arg(long)]
    pub paper: bool,
    /// Seeds to average over (default: 1 with --quick, the paper's 4 without).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=16))]
    pub seeds: Option<u64>,
    /// The first seed: `--seeds N --first-seed K` runs seeds K..K+N-1, to add seeds to
    /// a cell run elsewhere without rerunning the first ones (each seed's cells are its
    /// own, so an OUT may also hold seeds of several runs).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=1000))]
    pub first_seed: u64,
    /// Backbone weights (safetensors by torchvision name) for the paper size.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Frame cache directory.
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Embedding epochs with --quick.
    #[arg(long, default_value_t = 2, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub quick_epochs: usize,
    /// biLSTM optimiser steps, instead of the size's (1000; 1500 with --paper).
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub rnn_steps: Option<usize>,
    /// Gaussian noise (standard deviation per coordinate) on the biLSTM's training
    /// embeddings, instead of the recipe's 0.2 (0 with --paper; `[segmenter]
    /// input_noise`). An OUT made under another recipe is refused.
    #[arg(long, value_parser = crate::commands::embedding_noise)]
    pub rnn_noise: Option<f64>,
    /// A setting written over every trained embedding's configuration, as KEY=VALUE with
    /// KEY a dotted path into the config file's tables (`--embed-set loss.mining=random
    /// --embed-set augment.brightness=0.4`); repeatable. For ablations: one change at a
    /// time, each in its own OUT (experiment.json records them).
    #[arg(long = "embed-set", value_name = "KEY=VALUE", value_parser = crate::commands::toml_setting)]
    pub embed_set: Vec<(String, toml::Value)>,
}

impl Common {
    /// The library's settings, with the commit this binary was built from.
    fn settings(&self) -> m2v_experiment::cells::Common {
        m2v_experiment::cells::Common {
            root: self.root.clone(),
            out: self.out.clone(),
            quick: self.quick,
            seeds: self.seeds,
            first_seed: self.first_seed,
            weights: self.weights.clone(),
            cache: self.cache.clone(),
            quick_epochs: self.quick_epochs,
            rnn_steps: self.rnn_steps,
            rnn_noise: self.rnn_noise,
            embed_set: self.embed_set.clone(),
            commit: env!("M2V_GIT_COMMIT").into(),
            split: m2v_model::config::Split::Paper,
            paper: self.paper,
            pose_steps: None,
        }
    }
}

/// Arguments of `m2v experiment table1`.
#[derive(Debug, clap::Args)]
pub struct Table1Args {
    #[command(flatten)]
    common: Common,
    /// Only these rows (ipca, tcc, svtcn, images, npairs, m2v, m2v-t; default all).
    #[arg(long, value_delimiter = ',')]
    rows: Option<Vec<Row>>,
    /// Only these columns (knn, hmm, hsmm, crf, rnn; default all).
    #[arg(long, value_delimiter = ',', value_enum)]
    columns: Option<Vec<Kind>>,
    /// The evaluation protocol: the paper's split, or LOUO (JIGSAWS' UserOut: 8 folds,
    /// one surgeon held out each; `OUT/louo/foldK`, then `OUT/table1_louo.{json,md}`).
    #[arg(long, value_enum, default_value_t = Protocol::Paper)]
    protocol: Protocol,
    /// With --paper: print what it would run and its expected GPU time, and stop.
    #[arg(long, requires = "paper")]
    plan: bool,
}

/// Table I's evaluation protocols.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Protocol {
    /// The paper's split: each surgeon's last trial held out.
    Paper,
    /// Leave one user out, the 8 UserOut folds of the JIGSAWS literature.
    Louo,
}

/// Arguments of `m2v experiment labeled-fraction`.
#[derive(Debug, clap::Args)]
pub struct FractionArgs {
    #[command(flatten)]
    common: Common,
    /// Labelled shares: a trial count, a fraction in (0, 1) or `all`, separated by
    /// commas (default: 1,0.25,0.5,all with --quick; 1,0.1,0.25,0.5,0.75,all without).
    #[arg(long, value_delimiter = ',')]
    fractions: Option<Vec<Labelled>>,
    /// Semi-supervised rounds, instead of the size's (1 with --quick, 3 without).
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=100))]
    semi_rounds: Option<usize>,
    /// Embedding epochs per semi-supervised round, instead of the size's (1 with --quick,
    /// 6 without); 0 keeps the embedding, so each round retrains the biLSTM alone on the
    /// pseudo-labels (needs --semi-pseudo-segmenter).
    #[arg(
        long,
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=1000),
        requires_if("0", "semi_pseudo_segmenter")
    )]
    semi_epochs: Option<usize>,
    /// Each round's biLSTM also trains on the kept pseudo-labels of the unlabelled trials
    /// (self-training); the paper's trains on the labelled trials only.
    #[arg(long)]
    semi_pseudo_segmenter: bool,
    /// Keep a pseudo-label only where the biLSTM's probability of it is at least this
    /// (within the --semi-top-k per surgeme); default 0, the top-k alone.
    #[arg(long, value_parser = crate::commands::probability)]
    semi_min_confidence: Option<f64>,
    /// Pseudo-labels kept per surgeme, the most probable, instead of 300 (the same count
    /// for every surgeme); a count above the unlabelled frames, with
    /// --semi-min-confidence, keeps every frame over the floor, in the surgemes' own
    /// proportions.
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=10_000_000))]
    semi_top_k: Option<usize>,
}

/// Arguments of `m2v experiment pose`.
#[derive(Debug, clap::Args)]
pub struct PoseArgs {
    #[command(flatten)]
    common: Common,
    /// A trained Motion2Vec model directory to decode from, instead of training one.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Adam steps of each pose network, instead of the size's (1500 with --quick, `[pose]
    /// steps` = 3000 otherwise). experiment.json records it: an OUT made with other steps
    /// is refused.
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pose_steps: Option<usize>,
}
