//! `m2v bag play BAG [--rate R] [--loop] [--start-offset S] [--topics T..] [--clock]`.

use super::{DdsArgs, runtime, shutdown_signal};
use std::path::PathBuf;

/// Arguments of `m2v bag play`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A `.mcap` file or a rosbag2 directory.
    bag: PathBuf,
    /// Playback speed factor.
    #[arg(long, default_value_t = 1.0, value_parser = super::super::positive)]
    rate: f64,
    /// Play again from the start at the end, until interrupted.
    #[arg(long = "loop")]
    loop_playback: bool,
    /// Start this many seconds into the bag.
    #[arg(long, default_value_t = 0.0, value_parser = super::super::non_negative)]
    start_offset: f64,
    /// Only these topics.
    #[arg(long, num_args = 1..)]
    topics: Vec<String>,
    /// Publish /clock (rosgraph_msgs/Clock) with the bag's time.
    #[arg(long)]
    clock: bool,
    /// /clock rate in Hz.
    #[arg(long, default_value_t = 100.0, value_parser = super::super::positive)]
    clock_hz: f64,
    /// Seconds to wait after creating the publishers (discovery) before playing.
    #[arg(long, default_value_t = 0.5, value_parser = super::super::non_negative)]
    delay: f64,
    /// Wait up to this many seconds for every topic to have a subscriber first.
    #[arg(long, value_parser = super::super::non_negative)]
    wait_for_subscribers: Option<f64>,
    #[command(flatten)]
    dds: DdsArgs,
}

/// Runs `m2v bag play`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let cfg = m2v_ros::play::PlayConfig {
        bag: args.bag.clone(),
        rate: args.rate,
        loop_playback: args.loop_playback,
        start_offset_s: args.start_offset,
        topics: args.topics.clone(),
        clock: args.clock,
        clock_hz: args.clock_hz,
        delay_s: args.delay,
        wait_for_subscribers_s: args.wait_for_subscribers,
        dds: args.dds.config(),
    };
    let report = runtime()?.block_on(m2v_ros::play::play(&cfg, shutdown_signal()))?;
    let total: u64 = report.published.values().sum();
    println!("published {total} messages in {:.2} s", report.wall_s);
    for (topic, n) in &report.published {
        println!("  {topic}: {n}");
    }
    if report.clock_messages > 0 {
        println!("  /clock: {}", report.clock_messages);
    }
    for (topic, ty) in &report.passed_through {
        println!("  {topic}: type {ty} is not a suite type: its CDR was passed through untouched");
    }
    for (topic, ty) in &report.skipped_topics {
        println!("  skipped {topic}: type {ty} is neither a suite type nor CDR");
    }
    if report.failed > 0 {
        println!(
            "  {} messages failed to publish (see the log)",
            report.failed
        );
    }
    Ok(())
}
