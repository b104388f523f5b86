//! The embedder node: `/stereo/{left,right}/image_raw` (or, with
//! `image_transport:=compressed`, their `/compressed` topics) -> `/motion2vec/embedding`.
//! Thin: wiring only; the logic is `m2v_nodes::{intake, embedder}`.

use anyhow::Context as _;
use m2v_node_logic::embedder::{Backlog, CameraImage, EmbedCore, Fusion, PairQueue};
use m2v_node_logic::intake::{CameraWatch, EmbedderCounts, Intake, IntakeCounts, Intaken, Missing};
use m2v_node_logic::stereo::Side;
use m2v_nodes::specs::EmbedderParams;
use m2v_ros::setup::{Faults, NodeLog, NodeSetup, node_main};
use m2v_ros::transport::spawn_spinner;
use m2v_ros::typed::Incoming;
use motion2vec_msgs::motion2vec::Embedding;
use motion2vec_msgs::sensor_msgs::{CompressedImage, Image};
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

type SharedQueue = Arc<(Mutex<Shared>, Condvar)>;

#[derive(Default)]
struct Done {
    embedded: u64,
    batches: u64,
    failed: u64,
}

/// The node's parameters, read once at start.
struct Settings {
    rate_hz: f64,
    backlog: Backlog,
    max_batch: usize,
    fusion: Fusion,
    max_side: u32,
    missing_after: Duration,
    slop_ns: u64,
    max_queue: usize,
    compressed: bool,
    counts_file: Option<std::path::PathBuf>,
}

impl Settings {
    fn read(p: &EmbedderParams, model_fps: f64) -> anyhow::Result<Self> {
        Ok(Self {
            rate_hz: match p.rate_hz {
                r if r > 0.0 => r,
                _ => model_fps,
            },
            backlog: Backlog::parse(&p.when_behind).context("when_behind")?,
            max_batch: p.max_batch as usize,
            fusion: Fusion::parse(&p.fusion).context("fusion")?,
            max_side: p.max_image_side as u32,
            missing_after: Duration::from_secs_f64(p.missing_camera_s),
            slop_ns: (p.slop_s * 1e9) as u64,
            max_queue: p.max_queue as usize,
            compressed: p.image_transport == "compressed",
            counts_file: match p.counts_file.as_str() {
                "" => None,
                f => Some(f.into()),
            },
        })
    }
}

fn main() -> std::process::ExitCode {
    node_main("embedder", ABOUT, m2v_nodes::specs::embedder(), serve)
}

async fn serve(mut s: NodeSetup) -> anyhow::Result<()> {
    let p = s.params.clone();
    let model_dir = m2v_ros::setup::model_dir(&p)?;
    let params = EmbedderParams::read(&p);
    let threads = params.torch_threads;
    if threads > 0 {
        tch::set_num_threads(threads as i32);
    }
    let core = EmbedCore::load(&model_dir)?;
    let (input_w, input_h) = core.input_size();
    let set = Settings::read(&params, core.fps())?;
    // image_transport: `<base>/compressed` carries sensor_msgs/CompressedImage
    let bases = [topics::LEFT_IMAGE, topics::RIGHT_IMAGE];
    let inputs = bases.map(|b| {
        if set.compressed {
            topics::compressed(b)
        } else {
            b.to_owned()
        }
    });
    let names = [s.topic(&inputs[0]), s.topic(&inputs[1])];
    let spin = spawn_spinner(&mut s.node)?;
    let (raw_tx, mut raw_rx) = tokio::sync::mpsc::channel::<(Side, Incoming<Image>)>(64);
    let (comp_tx, mut comp_rx) =
        tokio::sync::mpsc::channel::<(Side, Incoming<CompressedImage>)>(64);
    let mut subs = Vec::new();
    for (side, topic) in [Side::Left, Side::Right].into_iter().zip(&inputs) {
        subs.push(if set.compressed {
            s.subscribe::<CompressedImage, Side>(topic, side, comp_tx.clone())?
        } else {
            s.subscribe::<Image, Side>(topic, side, raw_tx.clone())?
        });
    }
    drop((raw_tx, comp_tx));
    let publisher = s.publisher::<Embedding>(topics::EMBEDDING)?;
    s.log.info(&ready_message(
        &core,
        &model_dir,
        &names,
        &set,
        &s.topic(topics::EMBEDDING),
    ));
    let shared: SharedQueue = Arc::new((
        Mutex::new(Shared {
            queue: PairQueue::new(set.max_queue),
            fusion: set.fusion,
            stop: false,
        }),
        Condvar::new(),
    ));
    let worker = spawn_worker(core, publisher, Arc::clone(&shared), &set, s.log.clone())?;
    let mut intake = Intake::new(set.slop_ns, set.rate_hz, set.max_side)
        .resize_to(input_w as u32, input_h as u32);
    let mut watch = CameraWatch::new(set.missing_after);
    let mut faults = Faults::default();
    let mut tick = tokio::time::interval(Duration::from_millis(500));
    let mut stop = std::pin::pin!(m2v_ros::runtime::shutdown_signal());
    loop {
        tokio::select! {
            _ = &mut stop => break,
            _ = tick.tick() => {
                apply_dynamic(&s, &params, &mut intake, &shared);
                if let Some(m) = watch.check(Instant::now(), intake.counts().received) {
                    // with a publisher on the graph it may be the transport, not the camera
                    let publishers = s.node.publisher_count(&names[m.quiet.index()]);
                    s.log.error(&missing_message(&m, &names, publishers));
                }
            }
            msg = raw_rx.recv(), if !set.compressed => {
                let Some((side, incoming)) = msg else { break };
                on_image(&s, side, camera(incoming), &names, &mut intake, &mut watch, &mut faults, &shared);
            }
            msg = comp_rx.recv(), if set.compressed => {
                let Some((side, incoming)) = msg else { break };
                on_image(&s, side, camera(incoming), &names, &mut intake, &mut watch, &mut faults, &shared);
            }
        }
    }
    let (dropped, done) = stop_worker(&shared, worker)?;
    for t in subs {
        t.abort();
    }
    s.log.info(&stopping_message(
        &intake.counts(),
        set.rate_hz,
        &done,
        dropped,
        &faults,
    ));
    if let Some(f) = &set.counts_file {
        write_counts(f, &set, &intake, dropped, &done, &faults)?;
    }
    drop(spin);
    Ok(())
}

/// The log line of a node ready to embed.
fn ready_message(
    core: &EmbedCore,
    model_dir: &std::path::Path,
    names: &[String; 2],
    set: &Settings,
    out: &str,
) -> String {
    format!(
        "ready: model {} ({}, input {}x{}), {} + {} ({}) -> {out} at {} Hz, fusion {:?}, when behind: {:?}",
        core.model_id(),
        model_dir.display(),
        core.input_size().0,
        core.input_size().1,
        names[0],
        names[1],
        if set.compressed { "compressed" } else { "raw" },
        set.rate_hz,
        set.fusion,
        set.backlog
    )
}

/// Every stage's counts as JSON in `counts_file` (at shutdown).
fn write_counts(
    f: &std::path::Path,
    set: &Settings,
    intake: &Intake,
    dropped: u64,
    done: &Done,
    faults: &Faults,
) -> anyhow::Result<()> {
    let counts = EmbedderCounts {
        image_transport: if set.compressed { "compressed" } else { "raw" }.into(),
        rate_hz: set.rate_hz,
        intake: intake.counts(),
        dropped_by_queue: dropped,
        embedded: done.embedded,
        batches: done.batches,
        failed: done.failed,
        faults: faults.counts().clone(),
    };
    let text = serde_json::to_string_pretty(&counts)? + "\n";
    std::fs::write(f, text).with_context(|| format!("counts_file {}", f.display()))?;
    Ok(())
}

/// A delivery of either transport as a camera image.
fn camera<M: Into<CameraImage>>(m: Incoming<M>) -> Incoming<CameraImage> {
    match m {
        Incoming::Msg(d) => Incoming::Msg(m2v_ros::typed::Delivered {
            msg: d.msg.into(),
            received_ns: d.received_ns,
            source_ns: d.source_ns,
        }),
        Incoming::Malformed(e) => Incoming::Malformed(e),
    }
}

/// One camera image: through the intake, a kept pair onto the queue, a fault counted.
#[allow(clippy::too_many_arguments)]
fn on_image(
    s: &NodeSetup,
    side: Side,
    incoming: Incoming<CameraImage>,
    names: &[String; 2],
    intake: &mut Intake,
    watch: &mut CameraWatch,
    faults: &mut Faults,
    shared: &SharedQueue,
) {
    watch.saw(side, Instant::now());
    let Some(d) = faults.delivered(&s.log, &names[side.index()], incoming) else {
        intake.undecodable(side);
        return;
    };
    match intake.push(side, d.msg, d.received_ns) {
        Intaken::Pair(item) => {
            if let Ok(mut g) = shared.0.lock() {
                g.queue.push(item);
            }
            shared.1.notify_one();
        }
        Intaken::Fault {
            side: Some(f),
            fault,
            ..
        } => {
            faults.record(
                &s.log,
                fault.cause(),
                &format!("{}: {fault}", names[f.index()]),
            );
        }
        Intaken::Fault {
            side: None,
            fault,
            stamp_ns,
        } => {
            faults.record(
                &s.log,
                fault.cause(),
                &format!("pair at {stamp_ns} ns: {fault}"),
            );
        }
        Intaken::Waiting | Intaken::SkippedByRate => {}
    }
}

/// The dynamic parameters: `slop_s` and `fusion`.
fn apply_dynamic(s: &NodeSetup, start: &EmbedderParams, intake: &mut Intake, shared: &SharedQueue) {
    let now = start.with_current(|name| s.current(name));
    intake.set_slop_ns((now.slop_s * 1e9) as u64);
    if let Some(f) = Fusion::parse(&now.fusion)
        && let Ok(mut g) = shared.0.lock()
    {
        g.fusion = f;
    }
}

fn missing_message(m: &Missing, names: &[String; 2], publishers: usize) -> String {
    let (quiet, busy) = (&names[m.quiet.index()], &names[1 - m.quiet.index()]);
    let since = match m.quiet_for_s {
        Some(s) => format!("no image on {quiet} for {:.1} s", s.min(99_999.0)),
        None => format!("no image on {quiet} yet"),
    };
    if publishers > 0 {
        return format!(
            "one camera is missing: {since} while {busy} has {} images, though {quiet} has {publishers} publisher(s) on the graph: its camera stopped sending, or the transport stalls on its samples (large raw images stall RustDDS; image_transport:=compressed carries HD stereo)",
            m.busy_received
        );
    }
    format!(
        "one camera is missing: {since} while {busy} has {} images; stereo pairs need both cameras (not falling back to mono)",
        m.busy_received
    )
}

fn stopping_message(
    c: &IntakeCounts,
    rate_hz: f64,
    done: &Done,
    dropped: u64,
    faults: &Faults,
) -> String {
    let ([rl, rr], [ul, ur]) = (c.received, c.unpaired);
    format!(
        "stopping: received {rl} left + {rr} right images, {} pairs ({ul} left + {ur} right unpaired), {} skipped by the {rate_hz} Hz rate, {} embedded in {} forward passes, {dropped} dropped while behind, {} failed; malformed: {}",
        c.paired,
        c.skipped_by_rate,
        done.embedded,
        done.batches,
        done.failed,
        faults.summary()
    )
}

/// The embedding thread: takes pairs from the queue as `backlog` says, embeds them and
/// publishes the embeddings, until `stop`.
fn spawn_worker(
    mut core: EmbedCore,
    publisher: m2v_ros::typed::TypedPublisher<Embedding>,
    shared: SharedQueue,
    set: &Settings,
    log: NodeLog,
) -> anyhow::Result<std::thread::JoinHandle<Done>> {
    let (backlog, max_batch) = (set.backlog, set.max_batch);
    Ok(std::thread::Builder::new()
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
        })?)
}

/// Stops the worker; returns the pairs dropped while behind (and still queued) and
/// what the worker did.
fn stop_worker(
    shared: &SharedQueue,
    worker: std::thread::JoinHandle<Done>,
) -> anyhow::Result<(u64, Done)> {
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
    Ok((dropped, done))
}
