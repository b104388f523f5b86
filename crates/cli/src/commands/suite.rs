//! `m2v suite BAG [--rate R] [--record OUT] [--look-ahead L]`: the online suite without
//! ROS 2 installed (what `launch_scripts/suite.sh` runs). It starts the three node
//! binaries (`embedder`, `segmenter`, `pose`, beside `m2v`) as separate processes,
//! plays BAG over DDS (loopback, `ROS_DOMAIN_ID`), echoes `/motion2vec/segment_name` the
//! way `ros2 topic echo` prints it, records the outputs if asked, and exits once the bag
//! has played and the last label is out, with the frame accuracy against the bag's
//! `/jigsaws/gesture` and the latency figures.

use m2v_suite::suite::SuiteConfig;
use std::path::PathBuf;

use super::positive;

/// Arguments of `m2v suite`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The bag to play (stereo images; `/jigsaws/gesture` for the accuracy).
    pub bag: PathBuf,
    /// Playback speed factor.
    #[arg(long, default_value_t = 1.0, value_parser = positive)]
    pub rate: f64,
    /// Record the suite's outputs (and the bag's ground truth) to this bag: `*.mcap` or a
    /// rosbag2 directory. Never overwritten.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// The segmenter's look-ahead in frames (0 = causal).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=m2v_model::policy::MAX_LOOK_AHEAD as u64))]
    pub look_ahead: u64,
    /// The model directory the three nodes load (default: the checkout's shipped
    /// `models/suturing-quick`, found at run time as the end of `--help` says).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// A ROS 2 parameters file for the nodes (`/**` and per-node sections).
    #[arg(long)]
    pub params_file: Option<PathBuf>,
    /// ROS_DOMAIN_ID for everything (default: $ROS_DOMAIN_ID or 0).
    #[arg(long, value_parser = clap::value_parser!(u16).range(0..=232))]
    pub domain_id: Option<u16>,
    /// Do not echo the labels.
    #[arg(long)]
    pub no_echo: bool,
    /// Write the summary (counts, accuracy, latencies) as JSON here. Never overwritten.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Where the nodes' logs go (default: a fresh temporary directory).
    #[arg(long)]
    pub logs: Option<PathBuf>,
    /// Directory of the node binaries (default: beside this m2v).
    #[arg(long)]
    pub nodes_dir: Option<PathBuf>,
    /// Give up waiting for the last label this many seconds after the bag has played.
    #[arg(long, default_value_t = 60.0, value_parser = positive)]
    pub timeout: f64,
}

/// Runs `m2v suite`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    super::refuse_existing(args.json.as_deref())?;
    super::run_and_report(&config(args)?)
}

/// The run `args` ask for, the defaults found at run time.
pub fn config(args: &Args) -> anyhow::Result<SuiteConfig> {
    Ok(SuiteConfig {
        bag: args.bag.clone(),
        rate: args.rate,
        record: args.record.clone(),
        look_ahead: args.look_ahead,
        model: super::model_or_shipped(args.model.as_deref())?,
        params_file: args.params_file.clone(),
        domain_id: args.domain_id,
        no_echo: args.no_echo,
        json: args.json.clone(),
        logs: args.logs.clone(),
        nodes_dir: args.nodes_dir.clone(),
        timeout: args.timeout,
    })
}
