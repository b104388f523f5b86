//! `m2v bag record -o OUT TOPIC[:TYPE]...`.

use super::{DdsArgs, runtime, shutdown_signal};
use anyhow::bail;
use m2v_bag::Compression;
use std::path::PathBuf;

/// Arguments of `m2v bag record`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output: `*.mcap` for a bare file, otherwise a rosbag2 directory. Never overwritten.
    #[arg(short = 'o', long)]
    output: PathBuf,
    /// Topics, each optionally with its type: `/stereo/left/image_raw` or `/foo:std_msgs/msg/String`.
    /// Without a type, a topic of the suite has its own, and any other the type its
    /// publishers announce on the DDS graph (it is subscribed once one is discovered).
    /// Types the suite does not define are recorded byte for byte, with their
    /// definition from `share/<pkg>/msg/` under AMENT_PREFIX_PATH when found.
    #[arg(required = true)]
    topics: Vec<String>,
    /// Chunk compression: zstd, lz4 or none.
    #[arg(long, default_value = "zstd")]
    compression: Compression,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long, value_parser = super::super::positive)]
    duration: Option<f64>,
    /// Start a new storage file once the current one holds this many bytes (a directory
    /// bag only: NAME_0.mcap, NAME_1.mcap, ...; a file may pass it by up to one chunk).
    #[arg(long, value_name = "BYTES", value_parser = clap::value_parser!(u64).range(1..))]
    max_bag_size: Option<u64>,
    /// Start a new storage file for a message this many seconds after the current
    /// file's first one (a directory bag only).
    #[arg(long, value_name = "S", value_parser = super::super::positive)]
    max_bag_duration: Option<f64>,
    #[command(flatten)]
    dds: DdsArgs,
}

/// Runs `m2v bag record`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    if (args.max_bag_size.is_some() || args.max_bag_duration.is_some())
        && m2v_bag::is_mcap_path(&args.output)
    {
        bail!(
            "{}: --max-bag-size and --max-bag-duration split a directory bag; give a directory, not *.mcap",
            args.output.display()
        );
    }
    let mut topics = Vec::new();
    for t in &args.topics {
        let (topic, ty) = match t.split_once(':') {
            Some((topic, ty)) => (topic.to_owned(), Some(ty.to_owned())),
            // the suite's topics have their types; any other takes the DDS graph's
            None => (
                t.clone(),
                m2v_ros::record::known_topic_type(t).map(str::to_owned),
            ),
        };
        topics.push((topic, ty));
    }
    let cfg = m2v_ros::record::RecordConfig {
        out: args.output.clone(),
        topics,
        compression: args.compression,
        duration_s: args.duration,
        split: m2v_bag::SplitLimits {
            max_bytes: args.max_bag_size,
            max_duration_ns: args.max_bag_duration.map(|s| (s * 1e9) as u64),
        },
        dds: args.dds.config(),
    };
    let report = runtime()?.block_on(m2v_ros::record::record(&cfg, shutdown_signal()))?;
    let total: u64 = report.recorded.values().sum();
    println!("recorded {total} messages to {}", report.out.display());
    if report.files.len() > 1 {
        println!("  in {} storage files", report.files.len());
    }
    for (topic, n) in &report.recorded {
        match report.raw.get(topic) {
            Some(ty) => println!("  {topic}: {n} ({ty}, passed through as CDR)"),
            None => println!("  {topic}: {n}"),
        }
    }
    for topic in &report.undiscovered {
        println!("  {topic}: no publisher was discovered: nothing recorded");
    }
    Ok(())
}
