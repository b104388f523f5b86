//! `m2v demo`: the README's main job. The online suite (`m2v suite`: the embedder,
//! segmenter and pose nodes as separate ROS 2 processes over DDS on loopback) on the
//! shipped test bag with the shipped model: each label echoed as `ros2 topic echo
//! /motion2vec/segment_name` prints it, the outputs recorded to a new MCAP bag, then the
//! frame accuracy against the bag's `/jigsaws/gesture` and the latency figures.

use anyhow::Context as _;
use m2v_suite::suite;
use std::path::PathBuf;

/// Arguments of `m2v demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The bag to replay (default: the checkout's shipped `bags/suturing_B001_3fps.mcap`,
    /// found at run time as the end of `--help` says).
    #[arg(long)]
    bag: Option<PathBuf>,
    /// Playback speed factor.
    #[arg(long, default_value_t = 2.0, value_parser = super::positive)]
    rate: f64,
    /// ROS_DOMAIN_ID for the demo (loopback only).
    #[arg(long, default_value_t = 57, value_parser = clap::value_parser!(u16).range(0..=232))]
    domain_id: u16,
    /// The model directory (default: the checkout's shipped `models/suturing-quick`).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Online look-ahead in frames (0 = causal).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=m2v_model::policy::MAX_LOOK_AHEAD as u64))]
    look_ahead: u64,
    /// A new directory for the recording, the summary and the node logs (default:
    /// `$M2V_CACHE/demo/<UTC time>`).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Runs `m2v demo`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    // every input checked before anything is written or started
    let bag = super::bag_or_shipped(args.bag.as_deref())?;
    let model = super::model_or_shipped(args.model.as_deref())?;
    suite::check_inputs(&bag, &model)?;
    let dir = suite::nodes_dir(None)?;
    for n in suite::NODES {
        suite::node_binary(&dir, n)?;
    }
    let out = match &args.out {
        Some(o) => o.clone(),
        None => {
            let cache = std::env::var_os("M2V_CACHE").map_or_else(
                || {
                    PathBuf::from(std::env::var_os("HOME").unwrap_or_default())
                        .join(".cache/motion2vec")
                },
                PathBuf::from,
            );
            let secs = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0);
            cache.join("demo").join(format!("run-{secs}"))
        }
    };
    if out.exists() {
        anyhow::bail!(
            "{}: already exists (the demo writes a new directory)",
            out.display()
        );
    }
    std::fs::create_dir_all(&out).with_context(|| out.display().to_string())?;
    println!(
        "Motion2Vec for ROS 2: the online suite on {} (ROS_DOMAIN_ID {}, loopback), model {}, look-ahead {}",
        bag.display(),
        args.domain_id,
        model.display(),
        args.look_ahead
    );
    if let Ok(home) = m2v_home::Home::find() {
        println!("files of {}", home.describe());
    }
    println!("echo of /motion2vec/segment_name (as `ros2 topic echo` prints it):");
    let cfg = suite::SuiteConfig {
        bag,
        rate: args.rate,
        record: Some(out.join("suite.mcap")),
        look_ahead: args.look_ahead,
        model,
        params_file: None,
        domain_id: Some(args.domain_id),
        no_echo: false,
        json: Some(out.join("summary.json")),
        logs: Some(out.join("logs")),
        nodes_dir: None,
        timeout: 60.0,
    };
    super::run_and_report(&cfg)
}
