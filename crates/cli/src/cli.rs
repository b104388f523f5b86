//! The clap types of `m2v`, one module per subcommand in `commands/`.

use clap::{CommandFactory as _, FromArgMatches as _, Parser, Subcommand};

/// Motion2Vec for ROS 2: segmentation of surgical video into surgemes, offline and online.
#[derive(Debug, Parser)]
#[command(name = "m2v", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// JIGSAWS data: info, frame caches, calibration.
    Data(crate::commands::data::Args),
    /// Write a synthetic JIGSAWS Suturing set.
    Synth(crate::commands::synth::Args),
    /// The main job: the online suite on the shipped bag and model, echoed, recorded, scored.
    #[cfg(feature = "learn")]
    Demo(crate::commands::demo::Args),
    /// Run the three nodes on a bag: play, echo the labels, record, score (launch_scripts/suite.sh).
    #[cfg(feature = "learn")]
    Suite(crate::commands::suite::Args),
    /// Benchmark: node latency and throughput against the bare model, and the look-ahead table.
    #[cfg(feature = "learn")]
    SuiteBench(crate::commands::suite_bench::Args),
    /// Bags: from-jigsaws, compress, info, play, record, bench, recover, reindex.
    Bag(crate::commands::bag::Args),
    /// The da Vinci model: forward and inverse kinematics (JSON on stdin and stdout).
    Kin(crate::commands::kin::Args),
    /// The message types: list them, show their schema text.
    Msgs(crate::commands::msgs::Args),
    /// Train a model directory: embedding, segmenter, semi-supervised rounds, pose.
    #[cfg(feature = "learn")]
    Train(crate::commands::train::Args),
    /// Model directories: info.
    #[cfg(feature = "learn")]
    Model(crate::commands::model::Args),
    /// Embed every frame of some trials with a model (.npy per trial).
    #[cfg(feature = "learn")]
    Embed(crate::commands::embed::Args),
    /// Labels, probabilities, poses and embeddings per frame of trials or a bag (CSV).
    #[cfg(feature = "learn")]
    Predict(crate::commands::predict::Args),
    /// Score prediction CSVs against a root's transcriptions (accuracy, edit, F1@k, pose).
    Eval(crate::commands::eval::Args),
    /// A sequence model (HMM, CRF, k-NN) on saved embeddings: train, predict test CSVs.
    #[cfg(feature = "learn")]
    Seqmodel(crate::commands::seqmodel::Args),
    /// The paper's experiments: Table I, Fig. 5 (labelled fraction), Table II (pose).
    #[cfg(feature = "learn")]
    Experiment(crate::commands::experiment::Args),
    /// The learning core: benchmarks against PyTorch.
    #[cfg(feature = "learn")]
    Learn(crate::commands::learn::Args),
}

/// Parses the command line; `--help` of `m2v` and of the commands with shipped defaults
/// ends with where this process finds the checkout's files (`m2v_home`).
pub fn parse() -> Cli {
    let line = m2v_home::help_line();
    let mut cmd = Cli::command().after_help(line.clone());
    for sub in ["demo", "suite", "suite-bench", "learn"] {
        if cmd.find_subcommand(sub).is_some() {
            cmd = cmd.mut_subcommand(sub, |c| c.after_help(line.clone()));
        }
    }
    let matches = cmd.get_matches();
    Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit())
}
