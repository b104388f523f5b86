//! `m2v demo`: the README's main job. Today: the shipped test bag replayed over
//! DDS by `m2v bag play` (a separate process), and this process subscribing like
//! a ROS 2 node to the stereo stream and the ground-truth gestures, printing them
//! as they arrive. The online nodes (embedder, segmenter, pose) join as they land.

use anyhow::Context as _;
use m2v_nodes::{DdsConfig, any::spawn_forwarder, transport};
use motion2vec_msgs::{RosMessage, motion2vec::Segment, sensor_msgs::Image};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Arguments of `m2v demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The bag to replay.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../../bags/suturing_B001_3fps.mcap"))]
    bag: PathBuf,
    /// Playback speed factor.
    #[arg(long, default_value_t = 3.0)]
    rate: f64,
    /// ROS_DOMAIN_ID for the demo (loopback only).
    #[arg(long, default_value_t = 57, value_parser = clap::value_parser!(u16).range(0..=232))]
    domain_id: u16,
}

/// Runs `m2v demo`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(demo(args))
}

async fn demo(args: &Args) -> anyhow::Result<()> {
    let bag = std::fs::canonicalize(&args.bag)
        .with_context(|| format!("the demo bag {}", args.bag.display()))?;
    println!(
        "Motion2Vec for ROS 2 demo: replaying {} over DDS (loopback, domain {})",
        bag.display(),
        args.domain_id
    );
    let dds = DdsConfig {
        domain_id: args.domain_id,
        loopback_only: true,
    };
    let ctx = transport::context(&dds)?;
    let mut node = transport::node(&ctx, "demo_monitor")?;
    let spin = transport::spawn_spinner(&mut node)?;
    let topics = [
        ("/stereo/left/image_raw", Image::TYPE_NAME),
        ("/stereo/right/image_raw", Image::TYPE_NAME),
        ("/jigsaws/gesture", Segment::TYPE_NAME),
    ];
    let (tx, mut rx) = tokio::sync::mpsc::channel(256);
    let mut tasks = Vec::new();
    for (i, (topic, ty)) in topics.iter().enumerate() {
        tasks.push(spawn_forwarder(
            &mut node,
            i,
            topic,
            ty,
            transport::stream_qos(),
            tx.clone(),
        )?);
    }
    drop(tx);
    let exe = std::env::current_exe()?;
    let mut player = tokio::process::Command::new(exe)
        .args(["bag", "play"])
        .arg(&bag)
        .args([
            "--rate",
            &args.rate.to_string(),
            "--wait-for-subscribers",
            "15",
            "--delay",
            "0.5",
        ])
        .args(["--domain-id", &args.domain_id.to_string(), "--topics"])
        .args(topics.iter().map(|t| t.0))
        .stdout(std::process::Stdio::null())
        .kill_on_drop(true)
        .spawn()
        .context("starting `m2v bag play`")?;
    let t0 = Instant::now();
    let mut counts = [0u64; 3];
    let mut last_stamp: [Option<u64>; 2] = [None, None];
    let mut pairs = 0u64;
    let mut current = String::new();
    let mut per_gesture: BTreeMap<String, u64> = BTreeMap::new();
    let mut player_done: Option<Instant> = None;
    let mut last_msg = Instant::now();
    println!(
        "{:>7}  {:<20} {:<6} {:<10} stereo pairs so far",
        "t (s)", "topic", "code", "surgeme"
    );
    loop {
        if player_done.is_some_and(|t| t.elapsed() > Duration::from_secs(2)) {
            break;
        }
        tokio::select! {
            r = rx.recv() => {
                let Some(r) = r else { break };
                last_msg = Instant::now();
                counts[r.index] += 1;
                match r.index {
                    0 | 1 => {
                        let img = Image::decode_cdr(&r.cdr)?;
                        last_stamp[r.index] = Some(img.header.stamp.to_nanos());
                        if last_stamp[0].is_some() && last_stamp[0] == last_stamp[1] {
                            pairs += 1;
                            last_stamp = [None, None];
                        }
                    }
                    _ => {
                        let s = Segment::decode_cdr(&r.cdr)?;
                        *per_gesture.entry(format!("{} {}", s.gesture, s.surgeme)).or_default() += 1;
                        if s.gesture != current {
                            current.clone_from(&s.gesture);
                            println!("{:>7.1}  {:<20} {:<6} {:<10} {pairs}", t0.elapsed().as_secs_f64(), "/jigsaws/gesture", s.gesture, s.surgeme);
                        }
                    }
                }
            }
            st = player.wait(), if player_done.is_none() => {
                let st = st?;
                anyhow::ensure!(st.success(), "`m2v bag play` failed: {st}");
                player_done = Some(Instant::now());
            }
            _ = tokio::time::sleep(Duration::from_millis(200)) => {
                anyhow::ensure!(last_msg.elapsed() < Duration::from_secs(120), "no message for 120 s");
            }
        }
    }
    for t in &tasks {
        t.abort();
    }
    spin.abort();
    println!(
        "received {} left and {} right images ({pairs} stereo pairs with one stamp) and {} gesture labels in {:.1} s",
        counts[0],
        counts[1],
        counts[2],
        t0.elapsed().as_secs_f64()
    );
    for (g, n) in &per_gesture {
        println!("  {g:<16} {n:>4} frames");
    }
    println!(
        "not yet in the suite: the embedder, segmenter and pose nodes (their issues are open)"
    );
    Ok(())
}
