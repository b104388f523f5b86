//! `m2v seqmodel --kind hmm|hsmm|crf|knn|rnn --embed EMB --root ROOT --out PRED`: a sequence
//! model of Table I's columns on any embedding in the `m2v embed` format
//! (`EMB/<trial>.npy` + `EMB/<trial>_frames.npy`), trained on the paper split's
//! training trials found in EMB (labels from ROOT's transcriptions at those frames),
//! writing prediction CSVs of its test trials that `m2v eval` scores.
//!
//! - `hmm`: Gaussian HMM, `--states` (30) states, EM in log space, the greedy state ->
//!   label map fitted on the training trials' Viterbi paths (`m2v_eval::hmm`);
//! - `hsmm`: Gaussian HSMM (explicit durations up to `--max-duration` frames), started
//!   from the fitted HMM, EM, the same greedy map (`m2v_eval::hsmm`);
//! - `crf`: linear-chain CRF, trained by maximum likelihood (`m2v_eval::crf`) on
//!   features standardised by the training frames' mean and deviation;
//! - `knn`: frame-wise k-NN (`--k`, 5) in the embedding space (`m2v_train::knn`);
//! - `rnn`: the paper's biLSTM (Sec. III-B) trained on these embeddings
//!   (`m2v_train::seqtrain`, `--rnn-steps`), offline labelling policy, or online with
//!   `--policy online --look-ahead L` as the segmenter node labels.
//!
//! The CSVs carry `frame,time_s,gesture,surgeme,confidence` (confidence 1: these
//! models give labels, not calibrated probabilities), the biLSTM's its `p_<class>`
//! columns too (docs/contracts.md). The models are
//! [`m2v_experiment::seqmodel`]'s; this module is their arguments.

use m2v_experiment::seqmodel::{Kind, SeqOptions, fit_predict_write};
use std::path::PathBuf;

/// Arguments of `m2v seqmodel`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model.
    #[arg(long, value_enum)]
    kind: Kind,
    /// Embeddings in the `m2v embed` format.
    #[arg(long)]
    embed: PathBuf,
    /// The JIGSAWS-layout root with the transcriptions.
    #[arg(long)]
    root: PathBuf,
    /// Output directory of the test trials' CSVs (must not exist).
    #[arg(long)]
    out: PathBuf,
    /// HMM states.
    #[arg(long, default_value_t = 30, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=500))]
    states: usize,
    /// HMM EM iterations.
    #[arg(long, default_value_t = 50, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    iters: usize,
    /// CRF epochs.
    #[arg(long, default_value_t = 30, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    epochs: usize,
    /// k of k-NN.
    #[arg(long, default_value_t = 5, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    k: usize,
    /// HSMM EM iterations (after the HMM's).
    #[arg(long, default_value_t = 10, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    hsmm_iters: usize,
    /// HSMM longest segment of one state, in frames (45 = 15 s at 3 fps).
    #[arg(long, default_value_t = 45, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=10_000))]
    max_duration: usize,
    /// biLSTM optimiser steps (each of --rnn-batch windows).
    #[arg(long, default_value_t = 1000, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    rnn_steps: usize,
    /// biLSTM windows per optimiser step (the paper's 64).
    #[arg(long, default_value_t = 64, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=4096))]
    rnn_batch: usize,
    /// biLSTM window in frames (64 = 21.3 s at 3 fps, the paper's); offline, each frame
    /// is labelled from the window centred on it.
    #[arg(long, default_value_t = 64, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(2..=4096))]
    rnn_window: usize,
    /// biLSTM hidden units per direction (the paper's 256).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(i64).range(1..=4096))]
    rnn_hidden: i64,
    /// Gaussian noise (standard deviation per coordinate) on the biLSTM's training
    /// embeddings; 0 = none (the paper's). Our recipe's 0.2 is the default.
    #[arg(long, default_value_t = 0.2, value_parser = super::embedding_noise)]
    rnn_noise: f64,
    /// Extra loss weight on each biLSTM training window's last frame (the position the
    /// online causal policy reads); 0 = none (the paper's).
    #[arg(long, default_value_t = 0.0, value_parser = super::non_negative)]
    rnn_causal_weight: f64,
    /// The biLSTM's labelling policy: offline (the paper's: the window centred on each
    /// frame) | online.
    #[arg(long, default_value = "offline")]
    policy: String,
    /// Online look-ahead in frames, 0 (causal) ..= 63 (with --policy online).
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=m2v_model::policy::MAX_LOOK_AHEAD as u64))]
    look_ahead: Option<u64>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Runs `m2v seqmodel`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let rnn_look_ahead = match super::labelling_policy(&args.policy, args.look_ahead)? {
        m2v_model::predict::Policy::Offline => None,
        m2v_model::predict::Policy::Online(l) => Some(l),
    };
    if args.kind != Kind::Rnn && (rnn_look_ahead.is_some() || args.rnn_causal_weight > 0.0) {
        anyhow::bail!("--policy online and --rnn-causal-weight apply to --kind rnn");
    }
    let opts = SeqOptions {
        states: args.states,
        iters: args.iters,
        hsmm_iters: args.hsmm_iters,
        max_duration: args.max_duration,
        epochs: args.epochs,
        k: args.k,
        rnn: m2v_model::config::SegmenterConfig {
            steps: args.rnn_steps,
            batch: args.rnn_batch,
            window: args.rnn_window,
            hidden: args.rnn_hidden,
            input_noise: args.rnn_noise,
            causal_weight: args.rnn_causal_weight,
            ..m2v_model::config::SegmenterConfig::default()
        },
        rnn_look_ahead,
        seed: args.seed,
    };
    let s = fit_predict_write(args.kind, &args.embed, &args.root, &args.out, &opts)?;
    println!(
        "{} on {} training trials -> {} test trials in {}: frame accuracy {:.3} ({} frames, {:.1} s); score with m2v eval --pred {} --root {}",
        args.kind.name(),
        s.train_trials,
        s.test_trials,
        args.out.display(),
        s.accuracy,
        s.frames,
        s.seconds,
        args.out.display(),
        args.root.display()
    );
    Ok(())
}
