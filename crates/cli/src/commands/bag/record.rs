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
    /// The suite's own topics need no type.
    #[arg(required = true)]
    topics: Vec<String>,
    /// Chunk compression: zstd, lz4 or none.
    #[arg(long, default_value = "zstd")]
    compression: Compression,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long, value_parser = super::super::positive)]
    duration: Option<f64>,
    #[command(flatten)]
    dds: DdsArgs,
}

/// Runs `m2v bag record`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut topics = Vec::new();
    for t in &args.topics {
        let (topic, ty) = match t.split_once(':') {
            Some((topic, ty)) => (topic.to_owned(), ty.to_owned()),
            None => match m2v_nodes::record::known_topic_type(t) {
                Some(ty) => (t.clone(), ty.to_owned()),
                None => {
                    bail!("topic {t}: not a topic of the suite; give its type as {t}:pkg/msg/Type")
                }
            },
        };
        topics.push((topic, ty));
    }
    let cfg = m2v_nodes::record::RecordConfig {
        out: args.output.clone(),
        topics,
        compression: args.compression,
        duration_s: args.duration,
        dds: args.dds.config(),
    };
    let report = runtime()?.block_on(m2v_nodes::record::record(&cfg, shutdown_signal()))?;
    let total: u64 = report.recorded.values().sum();
    println!("recorded {total} messages to {}", report.out.display());
    for (topic, n) in &report.recorded {
        println!("  {topic}: {n}");
    }
    Ok(())
}
