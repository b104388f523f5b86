//! `m2v suite-bench`: the nodes against the bare model, side by side in one run.
//! (the measurements: `m2v_suite::bench`). It measures; it does not pass or fail.

use m2v_suite::bench::{BenchConfig, run_bench};
use std::path::PathBuf;

/// Arguments of `m2v suite-bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The model directory (default: the checkout's shipped model, see `--help`'s end).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Seconds of stream per node scenario.
    #[arg(long, default_value_t = 15.0, value_parser = super::positive)]
    seconds: f64,
    /// Image size of the synthetic stream.
    #[arg(long, default_value = "640x480", value_parser = super::parse_size)]
    size: (u32, u32),
    /// Pairs for the bare forward timing.
    #[arg(long, default_value_t = 60, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pairs: usize,
    /// Look-ahead values for the accuracy/latency table (empty: skip it).
    #[arg(long, value_delimiter = ',', default_value = "0,2,4,8,16,32", num_args = 0..)]
    look_aheads: Vec<u64>,
    /// Bag for the look-ahead table (default: the checkout's shipped test bag).
    #[arg(long)]
    bag: Option<PathBuf>,
    /// Playback rate of the look-ahead runs (1 = real time, so latencies are real).
    #[arg(long, default_value_t = 1.0, value_parser = super::positive)]
    bag_rate: f64,
    /// ROS_DOMAIN_ID of the runs.
    #[arg(long, default_value_t = 58, value_parser = clap::value_parser!(u16).range(0..=232))]
    domain_id: u16,
    /// The camera -> embedder hop: `raw` (sensor_msgs/Image) or `compressed` (JPEG
    /// through image_transport's `<topic>/compressed`, the embedder with
    /// `image_transport:=compressed`).
    #[arg(long, default_value = "raw", value_parser = ["raw", "compressed"])]
    transport: String,
    /// Offered rate of the fast scenarios (Hz).
    #[arg(long, default_value_t = 30.0, value_parser = super::positive)]
    rate: f64,
    /// Instead of the tables: a soak of this many seconds of `--size` stereo at `--rate`
    /// through the three nodes (RSS per node every 10 s, labels lost, latency per
    /// window: 5 minutes from 1800 s on, a sixth of a shorter soak; `--soak 1800` is the
    /// documented 30-minute run).
    #[arg(long, value_parser = super::positive)]
    soak: Option<f64>,
    /// Also write the results as JSON here. Never overwritten.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Runs `m2v suite-bench`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    // the defaults, found at run time, before anything starts
    let model = super::model_or_shipped(args.model.as_deref())?;
    if let Some(seconds) = args.soak {
        super::refuse_existing(args.json.as_deref())?;
        let report = m2v_suite::soak::run_soak(&m2v_suite::soak::SoakConfig {
            model,
            seconds,
            size: args.size,
            rate_hz: args.rate,
            compressed: args.transport == "compressed",
            domain_id: args.domain_id,
        })?;
        print!("{}", report.tables());
        if let Some(j) = &args.json {
            super::write_new(j, &(serde_json::to_string_pretty(&report)? + "\n"))?;
        }
        return Ok(());
    }
    let bag = if args.look_aheads.is_empty() {
        PathBuf::new()
    } else {
        super::bag_or_shipped(args.bag.as_deref())?
    };
    super::refuse_existing(args.json.as_deref())?;
    let report = run_bench(&BenchConfig {
        model,
        seconds: args.seconds,
        size: args.size,
        pairs: args.pairs,
        look_aheads: args.look_aheads.clone(),
        bag,
        bag_rate: args.bag_rate,
        domain_id: args.domain_id,
        compressed: args.transport == "compressed",
        rate_hz: args.rate,
    })?;
    print!("{}", report.tables());
    if let Some(j) = &args.json {
        super::write_new(j, &(serde_json::to_string_pretty(&report)? + "\n"))?;
    }
    Ok(())
}
