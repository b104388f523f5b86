//! `m2v bag ...`: from-jigsaws, compress, info, play, record, recover, reindex, bench.

mod bench;
mod compress;
mod from_jigsaws;
mod info;
mod play;
mod record;
mod recover;
mod reindex;

/// Arguments of `m2v bag`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, clap::Subcommand)]
enum Cmd {
    /// Convert a JIGSAWS trial (stereo video, kinematics, gestures) to a bag.
    FromJigsaws(from_jigsaws::Args),
    /// Copy a bag with its stereo images as image_transport's `compressed` topics (JPEG/PNG).
    Compress(compress::Args),
    /// Topics, types, counts, duration, compression (like `ros2 bag info`).
    Info(info::Args),
    /// Publish a bag on DDS with the timing of its log times.
    Play(play::Args),
    /// Subscribe to topics on DDS and write them to a bag.
    Record(record::Args),
    /// Write/read throughput against rosbags, side by side in one run.
    Bench(bench::Args),
    /// Restore every complete chunk of a truncated or damaged bag into a new one.
    Recover(recover::Args),
    /// Rebuild a rosbag2 directory's metadata.yaml (a recording killed before writing it).
    Reindex(reindex::Args),
}

/// Runs `m2v bag`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    match &args.cmd {
        Cmd::Bench(a) => bench::run(a),
        Cmd::Compress(a) => compress::run(a),
        Cmd::FromJigsaws(a) => from_jigsaws::run(a),
        Cmd::Info(a) => info::run(a),
        Cmd::Play(a) => play::run(a),
        Cmd::Record(a) => record::run(a),
        Cmd::Recover(a) => recover::run(a),
        Cmd::Reindex(a) => reindex::run(a),
    }
}

/// DDS options shared by play and record.
#[derive(Debug, Clone, clap::Args)]
pub struct DdsArgs {
    /// ROS_DOMAIN_ID, 0..=232 (default: $ROS_DOMAIN_ID or 0).
    #[arg(long, value_parser = clap::value_parser!(u16).range(0..=232))]
    domain_id: Option<u16>,
    /// Network interfaces: `lo` (loopback only, the default) or `all`.
    #[arg(long, default_value = "lo", value_parser = ["lo", "all"])]
    dds_network: String,
}

impl DdsArgs {
    fn config(&self) -> m2v_ros::DdsConfig {
        let mut c = m2v_ros::DdsConfig::default();
        if let Some(d) = self.domain_id {
            c.domain_id = d;
        }
        c.loopback_only = self.dds_network == "lo";
        c
    }
}

pub(crate) use m2v_ros::runtime::shutdown_signal;

/// A tokio runtime for the DDS commands.
fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    Ok(m2v_ros::runtime::runtime()?)
}
