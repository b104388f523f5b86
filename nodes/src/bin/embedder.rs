//! The embedder node: `/stereo/{left,right}/image_raw` -> `/motion2vec/embedding`.
//! Thin: wiring only; the logic is `m2v_nodes::{stereo, embedder}`.

use anyhow::Context as _;
use m2v_nodes::embedder::{Backlog, EmbedCore, Fusion, ImageFault, PairQueue, StereoRgb, into_rgb};
use m2v_nodes::stereo::{RateGate, Side, StereoPairer};
use m2v_ros::params::ParamValue;
use m2v_ros::setup::{Faults, NodeSetup, node_main};
use m2v_ros::transport::spawn_spinner;
use m2v_ros::typed::Incoming;
use motion2vec_msgs::motion2vec::Embedding;
use motion2vec_msgs::sensor_msgs::Image;
use motion2vec_msgs::topics;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

const ABOUT: &str = "embedder: pairs the stereo endoscope images by stamp, subsamples them to the \
model's rate, embeds each pair with the Motion2Vec network and publishes /motion2vec/embedding.";

struct Shared {
    queue: PairQueue,
    fusion: Fusion,
    stop: bool,
}

#[derive(Default)]
struct Done {
    embedded: u64,
    batches: u64,
    failed: u64,
}

fn main() -> std::process::ExitCode {
    node_main("embedder", ABOUT, m2v_nodes::specs::embedder(), serve)
}

async fn serve(mut s: NodeSetup) -> anyhow::Result<()> {
    let p = s.params.clone();
    let model_dir = m2v_ros::setup::model_dir(&p)?;
    let threads = p.i64("torch_threads");
    if threads > 0 {
        tch::set_num_threads(threads as i32);
    }
    let mut core = EmbedCore::load(&model_dir)?;
    let rate_hz = match p.f64("rate_hz") {
        r if r > 0.0 => r,
        _ => core.fps(),
    };
    let backlog = Backlog::parse(p.str("when_behind")).context("when_behind")?;
    let max_batch = p.i64("max_batch") as usize;
    let fusion = Fusion::parse(p.str("fusion")).context("fusion")?;
    let max_side = p.i64("max_image_side") as u32;
    let missing_after = Duration::from_secs_f64(p.f64("missing_camera_s"));
    let names = [s.topic(topics::LEFT_IMAGE), s.topic(topics::RIGHT_IMAGE)];
    let out_topic = s.topic(topics::EMBEDDING);
    let spin = spawn_spinner(&mut s.node)?;
    let (tx, mut rx) = tokio::sync::mpsc::channel::<(Side, Incoming<Image>)>(64);
    let subs = [
        s.subscribe::<Image, Side>(topics::LEFT_IMAGE, Side::Left, tx.clone())?,
        s.subscribe::<Image, Side>(topics::RIGHT_IMAGE, Side::Right, tx.clone())?,
    ];
    drop(tx);
    let publisher = s.publisher::<Embedding>(topics::EMBEDDING)?;
    s.log.info(&format!(
        "ready: model {} ({}, input {}x{}), {} + {} -> {out_topic} at {rate_hz} Hz, fusion {:?}, when behind: {backlog:?}",
        core.model_id(),
        model_dir.display(),
        core.input_size().0,
        core.input_size().1,
        names[0],
        names[1],
        fusion
    ));

    let shared = Arc::new((
        Mutex::new(Shared {
            queue: PairQueue::new(p.i64("max_queue") as usize),
            fusion,
            stop: false,
        }),
        Condvar::new(),
    ));
    let worker = {
        let shared = Arc::clone(&shared);
        let log = s.log.clone();
        std::thread::Builder::new()
            .name("embed".into())
            .spawn(move || {
                let mut done = Done::default();
                let (lock, cv) = &*shared;
                loop {
                    let (batch, fusion) = {
                        let Ok(mut g) = lock.lock() else { break };
                        while g.queue.is_empty() && !g.stop {
                            g = match cv.wait(g) {
                                Ok(g) => g,
                                Err(_) => return done,
                            };
                        }
                        if g.stop {
                            break;
                        }
                        (g.queue.take(backlog, max_batch), g.fusion)
                    };
                    match core.embed(&batch, fusion) {
                        Ok(msgs) => {
                            done.batches += 1;
                            for m in msgs {
                                match publisher.publish(m) {
                                    Ok(()) => done.embedded += 1,
                                    Err(e) => {
                                        done.failed += 1;
                                        log.warn(&e.to_string());
                                    }
                                }
                            }
                        }
                        Err(e) => {
                            done.failed += batch.len() as u64;
                            log.warn(&format!("{} pairs dropped: {e}", batch.len()));
                        }
                    }
                }
                done
            })?
    };

    let mut pairer: StereoPairer<(m2v_nodes::embedder::Rgb, u64)> =
        StereoPairer::new((p.f64("slop_s") * 1e9) as u64, 32);
    let mut gate = RateGate::new(rate_hz);
    let mut faults = Faults::default();
    let mut skipped_by_rate = 0u64;
    let mut last_rx: [Option<Instant>; 2] = [None, None];
    let mut missing_reported = false;
    let mut tick = tokio::time::interval(Duration::from_millis(500));
    let mut stop = std::pin::pin!(m2v_ros::runtime::shutdown_signal());
    loop {
        tokio::select! {
            _ = &mut stop => break,
            _ = tick.tick() => {
                // dynamic parameters
                if let Some(ParamValue::Double(slop)) = s.current("slop_s") {
                    pairer.set_slop_ns((slop * 1e9) as u64);
                }
                if let Some(ParamValue::String(f)) = s.current("fusion")
                    && let Some(f) = Fusion::parse(&f)
                    && let Ok(mut g) = shared.0.lock()
                {
                    g.fusion = f;
                }
                // a camera that stopped while the other goes on
                let fresh = |t: &Option<Instant>| t.is_some_and(|t| t.elapsed() < missing_after);
                let [l, r] = [fresh(&last_rx[0]), fresh(&last_rx[1])];
                if l != r && (last_rx[0].is_some() || last_rx[1].is_some()) {
                    let quiet = if l { 1 } else { 0 };
                    let busy = 1 - quiet;
                    let since = last_rx[quiet].map_or(Duration::MAX, |t| t.elapsed());
                    if since > missing_after && !missing_reported {
                        s.log.error(&format!(
                            "one camera is missing: no image on {} for {:.1} s while {} has {} images; stereo pairs need both cameras (not falling back to mono)",
                            names[quiet],
                            since.min(Duration::from_secs(99_999)).as_secs_f64(),
                            names[busy],
                            pairer.received()[busy]
                        ));
                        missing_reported = true;
                    }
                } else if l && r {
                    missing_reported = false;
                }
            }
            msg = rx.recv() => {
                let Some((side, incoming)) = msg else { break };
                let i = if side == Side::Left { 0 } else { 1 };
                last_rx[i] = Some(Instant::now());
                let d = match incoming {
                    Incoming::Msg(d) => d,
                    Incoming::Malformed(e) => {
                        faults.record(&s.log, "undecodable sample", &format!("{}: {e}", names[i]));
                        continue;
                    }
                };
                let stamp = d.msg.header.stamp.to_nanos();
                let rgb = match into_rgb(d.msg, max_side) {
                    Ok(r) => r,
                    Err(f) => {
                        faults.record(&s.log, f.cause(), &format!("{}: {f}", names[i]));
                        continue;
                    }
                };
                let Some(pair) = pairer.push(side, stamp, (rgb, d.received_ns)) else { continue };
                let (l, r) = (&pair.left.0, &pair.right.0);
                if (l.width, l.height) != (r.width, r.height) {
                    let f = ImageFault::StereoSize { left: (l.width, l.height), right: (r.width, r.height) };
                    faults.record(&s.log, f.cause(), &format!("pair at {} ns: {f}", pair.stamp_ns));
                    continue;
                }
                if !gate.admit(pair.stamp_ns) {
                    skipped_by_rate += 1;
                    continue;
                }
                let item = StereoRgb {
                    stamp_ns: pair.stamp_ns,
                    received_ns: pair.left.1.max(pair.right.1),
                    left: pair.left.0,
                    right: pair.right.0,
                };
                if let Ok(mut g) = shared.0.lock() {
                    g.queue.push(item);
                }
                shared.1.notify_one();
            }
        }
    }
    let dropped = {
        let mut g = shared
            .0
            .lock()
            .map_err(|_| anyhow::anyhow!("embed worker panicked"))?;
        g.stop = true;
        g.queue.dropped() + g.queue.len() as u64
    };
    shared.1.notify_all();
    let done = worker
        .join()
        .map_err(|_| anyhow::anyhow!("embed worker panicked"))?;
    for t in subs {
        t.abort();
    }
    let [rl, rr] = pairer.received();
    let [ul, ur] = pairer.unpaired();
    s.log.info(&format!(
        "stopping: received {rl} left + {rr} right images, {} pairs ({ul} left + {ur} right unpaired), {skipped_by_rate} skipped by the {rate_hz} Hz rate, {} embedded in {} forward passes, {dropped} dropped while behind, {} failed; malformed: {}",
        pairer.paired(),
        done.embedded,
        done.batches,
        done.failed,
        faults.summary()
    ));
    drop(spin);
    Ok(())
}
