//! `m2v demo`: the README's main job. Today: the shipped test bag replayed over
//! DDS by `m2v bag play` (a separate process), and this process subscribing like
//! a ROS 2 node to the stereo stream and the ground-truth gestures, pairing the
//! cameras by stamp, embedding each pair with the shipped model and segmenting the
//! stream online (`m2v_learn::policy::Online`, the code the segmenter node runs),
//! printing truth and prediction as they change. The node binaries take this over.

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
    /// The model directory.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/suturing-quick"))]
    model: PathBuf,
    /// Online look-ahead in frames (0 = causal).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=63))]
    look_ahead: u64,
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
    let model = m2v_learn::predict::Predictor::load(&args.model, false)
        .with_context(|| format!("the model {}", args.model.display()))?;
    let mut online = m2v_learn::policy::Online::new(&model.seg, args.look_ahead as usize)?;
    println!(
        "model {} ({}), online segmentation with a look-ahead of {} frames",
        model.model.id,
        args.model.display(),
        args.look_ahead
    );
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
    let mut pending: BTreeMap<u64, [Option<Image>; 2]> = BTreeMap::new();
    let mut pair_stamps: Vec<u64> = Vec::new();
    let mut truth: BTreeMap<u64, String> = BTreeMap::new();
    let mut predicted: Vec<(u64, String)> = Vec::new();
    let mut latency_ms: Vec<f64> = Vec::new();
    let mut shown = (String::new(), String::new());
    let mut pairs = 0u64;
    let mut per_gesture: BTreeMap<String, u64> = BTreeMap::new();
    let mut player_done: Option<Instant> = None;
    let mut last_msg = Instant::now();
    println!(
        "{:>7}  {:<5} {:<10} {:<5} {:<10} stereo pairs so far",
        "t (s)", "truth", "", "model", ""
    );
    let classes = model.classes.clone();
    let show = |t: f64,
                truth_code: Option<&String>,
                pred: Option<&String>,
                pairs: u64,
                shown: &mut (String, String)| {
        let tc = truth_code.cloned().unwrap_or_else(|| shown.0.clone());
        let pc = pred.cloned().unwrap_or_else(|| shown.1.clone());
        if (tc.clone(), pc.clone()) != *shown {
            let name =
                |c: &str| m2v_data::classes::Gesture::from_code(c).map_or("", |g| g.surgeme());
            println!(
                "{t:>7.1}  {tc:<5} {:<10} {pc:<5} {:<10} {pairs}",
                name(&tc),
                name(&pc)
            );
            *shown = (tc, pc);
        }
    };
    // pairs wait here, so that receiving (cheap) goes first and embedding (slow) after
    let mut todo: std::collections::VecDeque<(u64, Image, Image)> = Default::default();
    loop {
        if player_done.is_some() && todo.is_empty() && last_msg.elapsed() > Duration::from_secs(3) {
            break;
        }
        tokio::select! {
            biased;
            r = rx.recv() => {
                let Some(r) = r else { break };
                last_msg = Instant::now();
                counts[r.index] += 1;
                match r.index {
                    0 | 1 => {
                        let img = Image::decode_cdr(&r.cdr)?;
                        let stamp = img.header.stamp.to_nanos();
                        let slot = pending.entry(stamp).or_default();
                        slot[r.index] = Some(img);
                        if let [Some(_), Some(_)] = slot
                            && let Some([Some(l), Some(rt)]) = pending.remove(&stamp)
                        {
                            pairs += 1;
                            // everything older than this pair will not be paired any more
                            pending.retain(|&s, _| s > stamp);
                            todo.push_back((stamp, l, rt));
                        }
                    }
                    _ => {
                        let s = Segment::decode_cdr(&r.cdr)?;
                        *per_gesture.entry(format!("{} {}", s.gesture, s.surgeme)).or_default() += 1;
                        truth.insert(s.header.stamp.to_nanos(), s.gesture.clone());
                    }
                }
            }
            _ = std::future::ready(()), if !todo.is_empty() => {
                if let Some((stamp, l, rt)) = todo.pop_front() {
                    let started = Instant::now();
                    let (lb, rb) = (l.to_rgb8()?, rt.to_rgb8()?);
                    let e = model.embed_pairs(&[([lb.as_slice(), rb.as_slice()], (l.width, l.height))], m2v_learn::embed::CameraPolicy::Fused)?;
                    let v: Vec<f32> = Vec::<f32>::try_from(e.flatten(0, -1))?;
                    pair_stamps.push(stamp);
                    if let Some(label) = online.push(&v)? {
                        latency_ms.push(started.elapsed().as_secs_f64() * 1e3);
                        let code = classes.gestures[label.class].code().to_owned();
                        let s = pair_stamps[label.index];
                        show(t0.elapsed().as_secs_f64(), truth.get(&s), Some(&code), pairs, &mut shown);
                        predicted.push((s, code));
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
    for label in online.finish()? {
        predicted.push((
            pair_stamps[label.index],
            classes.gestures[label.class].code().to_owned(),
        ));
    }
    let scored: Vec<bool> = predicted
        .iter()
        .filter_map(|(s, c)| truth.get(s).map(|t| t == c))
        .collect();
    let right = scored.iter().filter(|&&b| b).count();
    latency_ms.sort_by(f64::total_cmp);
    let pct = |q: f64| {
        latency_ms
            .get(((latency_ms.len() as f64 - 1.0) * q).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    println!(
        "segmented {} frames online: frame accuracy {:.3} against /jigsaws/gesture ({right} of {}); embed + segment per stereo pair p50 {:.1} ms, p99 {:.1} ms",
        predicted.len(),
        right as f64 / scored.len().max(1) as f64,
        scored.len(),
        pct(0.5),
        pct(0.99)
    );
    println!(
        "not yet in the suite: the embedder, segmenter and pose nodes as ROS 2 processes (their issue is open)"
    );
    Ok(())
}
