//! What `m2v suite-bench` measures: the nodes against the bare model, side by side in one run.
//!
//! 1. **Bare forward**: the embedder's own code (for `--transport compressed` the JPEG
//!    decode, then `EmbedCore::embed`: resize to the model's input, one forward pass of
//!    the two views) on synthetic stereo pairs of `--size` in this process, pair after
//!    pair.
//! 2. **Through the nodes**: the embedder and segmenter as processes, fed by a publisher
//!    in this process with stereo pairs of `--size` (rgb8 `sensor_msgs/Image`, or JPEG
//!    `CompressedImage` on `/compressed` encoded before the stream starts, as a camera
//!    driver would in its own process) stamped with the wall clock:
//!    image -> segment latency (publish to arrival of the label, look-ahead 0) and
//!    throughput, at 3 Hz and 30 Hz (embedding at the model's rate and at every pair),
//!    and in a closed loop (the next pair as soon as one of two in flight is embedded:
//!    the node's throughput, set against the bare forward rate).
//! 3. **Look-ahead**: the whole suite on the shipped bag for each look-ahead value,
//!    latency and frame accuracy.
//!
//! It measures; it does not pass or fail.

use crate::error::{Result, SuiteError};
use crate::harness::{Harness, JPEG_QUALITY, Stream, advance};
use crate::suite::{NodeProc, SuiteConfig, nodes_dir, quantile, run_suite, spawn_node, stop_nodes};
use m2v_data::codec::Codec;
use m2v_node_logic::embedder::{EmbedCore, Fusion, Rgb, StereoRgb};
use m2v_ros::qos::TopicQos;
use m2v_ros::transport::now_ns;
use m2v_ros::typed::{Incoming, subscribe};
use motion2vec_msgs::motion2vec::{Embedding, Segment};
use motion2vec_msgs::topics;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use std::time::{Duration, Instant};

/// What to measure (`m2v suite-bench`'s flags, resolved).
#[derive(Debug, Clone)]
pub struct BenchConfig {
    /// The model directory.
    pub model: PathBuf,
    /// Seconds of stream per node scenario.
    pub seconds: f64,
    /// Image size of the synthetic stream.
    pub size: (u32, u32),
    /// Pairs for the bare forward timing.
    pub pairs: usize,
    /// Look-ahead values for the accuracy/latency table (empty: skip it).
    pub look_aheads: Vec<u64>,
    /// Bag for the look-ahead table.
    pub bag: PathBuf,
    /// Playback rate of the look-ahead runs.
    pub bag_rate: f64,
    /// ROS_DOMAIN_ID of the runs.
    pub domain_id: u16,
    /// The camera -> embedder hop: raw images, or JPEG through image_transport's
    /// `compressed` topics.
    pub compressed: bool,
    /// The offered rate of the fast scenarios (default 30 Hz).
    pub rate_hz: f64,
}

impl BenchConfig {
    fn model(&self) -> &Path {
        &self.model
    }
    fn bag(&self) -> &Path {
        &self.bag
    }
}

/// The bare forward timing.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Bare {
    pub pairs: usize,
    pub mean_ms: f64,
    pub p50_ms: f64,
    pub p99_ms: f64,
    pub pairs_per_s: f64,
}

/// One stream through the embedder and segmenter nodes.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Scenario {
    pub name: String,
    pub offered_hz: f64,
    pub embed_rate_hz: f64,
    pub published_pairs: u64,
    pub embeddings: u64,
    pub segments: u64,
    pub embeddings_per_s: f64,
    pub image_to_embedding_ms: [Option<f64>; 2],
    pub image_to_segment_ms: [Option<f64>; 2],
    /// The embedder's counts at shutdown.
    pub embedder: Option<m2v_node_logic::intake::EmbedderCounts>,
}

/// One look-ahead run of the whole suite.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LookAheadRow {
    pub look_ahead: u64,
    pub accuracy: Option<f64>,
    pub image_to_segment_ms: [Option<f64>; 2],
}

/// Everything one `m2v suite-bench` run measured (its JSON).
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchReport {
    /// The bare forward timing.
    pub bare: Bare,
    /// The node scenarios.
    pub scenarios: Vec<Scenario>,
    /// The look-ahead table.
    pub look_ahead: Vec<LookAheadRow>,
    /// Image size.
    pub size: [u32; 2],
    /// `raw` or `compressed`.
    pub transport: String,
    /// Mean JPEG size of one image (bytes), for `compressed`.
    pub jpeg_bytes: Option<u64>,
    /// Playback rate of the look-ahead runs.
    #[serde(skip)]
    pub bag_rate: f64,
}

/// Runs the three measurements of `m2v suite-bench` (see the module docs).
pub fn run_bench(args: &BenchConfig) -> Result<BenchReport> {
    let (w, h) = args.size;
    let transport = if args.compressed { "compressed" } else { "raw" };
    eprintln!(
        "bare forward: {} pairs of {w}x{h} ({transport})",
        args.pairs
    );
    let stream = Stream::new(w, h, args.compressed)?;
    let bare = bare_forward(args, &stream)?;
    let rt = crate::error::runtime()?;
    let fast = args.rate_hz;
    let plan = [
        ("3 Hz stereo, embed every pair".to_owned(), 3.0, 0.0),
        (
            format!("{fast} Hz stereo, embed at the model's 3 Hz"),
            fast,
            0.0,
        ),
        (format!("{fast} Hz stereo, embed every pair"), fast, 1000.0),
        (
            "closed loop: 2 pairs in flight, embed every pair".to_owned(),
            0.0,
            1000.0,
        ),
    ];
    let mut scenarios = Vec::new();
    for (name, hz, embed_rate) in &plan {
        let (name, hz, embed_rate) = (name.as_str(), *hz, *embed_rate);
        eprintln!("nodes: {name} ({hz:.1} Hz for {} s)", args.seconds);
        // 0 Hz: a closed loop
        scenarios.push(rt.block_on(scenario(args, &stream, name, hz, embed_rate))?);
    }
    let rows = look_ahead_rows(&rt, args)?;
    Ok(BenchReport {
        bare,
        scenarios,
        look_ahead: rows,
        size: [w, h],
        transport: transport.into(),
        jpeg_bytes: stream.jpeg_bytes(),
        bag_rate: args.bag_rate,
    })
}

/// The embedding network alone on the stream's pairs (decode included for JPEG), after
/// 5 warm-up pairs.
fn bare_forward(args: &BenchConfig, stream: &Stream) -> Result<Bare> {
    let (w, h) = args.size;
    let mut core = EmbedCore::load(args.model())?;
    let mut times = Vec::new();
    for k in 0..(args.pairs + 5) as u64 {
        let f = stream.frame(k);
        // raw frames are moved into the node's pair, not copied: copy them untimed
        let mut raw = f.jpeg.is_none().then(|| f.raw.clone());
        let t0 = Instant::now();
        let mut rgb = |i: usize| -> Result<Rgb> {
            Ok(Rgb {
                data: match (&f.jpeg, raw.as_mut()) {
                    (Some(j), _) => m2v_data::codec::decode_rgb8(Codec::Jpeg, &j[i], w.max(h))?.0,
                    (None, Some(r)) => std::mem::take(&mut r[i]),
                    (None, None) => return Err(SuiteError::Publish("no frame".into())),
                },
                width: w,
                height: h,
                frame_id: String::new(),
            })
        };
        let (left, right) = (rgb(0)?, rgb(1)?);
        let p = StereoRgb {
            stamp_ns: k,
            left,
            right,
            received_ns: 0,
        };
        core.embed(std::slice::from_ref(&p), Fusion::Mean)?;
        if k >= 5 {
            times.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    times.sort_by(f64::total_cmp);
    let bare = Bare {
        pairs: times.len(),
        mean_ms: mean,
        p50_ms: quantile(&times, 0.5).unwrap_or(f64::NAN),
        p99_ms: quantile(&times, 0.99).unwrap_or(f64::NAN),
        pairs_per_s: 1e3 / mean,
    };
    Ok(bare)
}

/// The suite on the bag at each look-ahead: accuracy and latency.
fn look_ahead_rows(rt: &tokio::runtime::Runtime, args: &BenchConfig) -> Result<Vec<LookAheadRow>> {
    let mut rows = Vec::new();
    for &l in &args.look_aheads {
        eprintln!(
            "suite on {} at {}x, look-ahead {l}",
            args.bag().display(),
            args.bag_rate
        );
        let a = SuiteConfig {
            bag: args.bag().to_owned(),
            rate: args.bag_rate,
            record: None,
            look_ahead: l,
            model: args.model().to_owned(),
            params_file: None,
            domain_id: Some(args.domain_id),
            no_echo: true,
            json: None,
            logs: None,
            nodes_dir: None,
            timeout: 60.0,
        };
        let s = rt.block_on(run_suite(&a))?;
        rows.push(LookAheadRow {
            look_ahead: l,
            accuracy: s.accuracy,
            image_to_segment_ms: s.image_to_segment_ms,
        });
    }
    Ok(rows)
}

impl BenchReport {
    /// The tables `m2v suite-bench` prints (markdown, as BENCHMARKS.md holds them).
    pub fn tables(&self) -> String {
        use std::fmt::Write as _;
        let (bare, scenarios, rows) = (&self.bare, &self.scenarios, &self.look_ahead);
        let [w, h] = self.size;
        let bag_rate = self.bag_rate;
        let mut out = String::new();
        let ms = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.1}"));
        let (what, decode) = match self.jpeg_bytes {
            Some(b) => (
                format!(
                    "JPEG q{JPEG_QUALITY} stereo, {:.0} kB per image",
                    b as f64 / 1e3
                ),
                "JPEG decode + ",
            ),
            None => ("rgb8 stereo".to_owned(), ""),
        };
        let _ = writeln!(
            out,
            "bare forward ({decode}resize {w}x{h} -> model input + one forward of both views), {} pairs: mean {:.1} ms, p50 {:.1} ms, p99 {:.1} ms = {:.1} pairs/s",
            bare.pairs, bare.mean_ms, bare.p50_ms, bare.p99_ms, bare.pairs_per_s
        );
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "| stream ({w}x{h} {what}) | offered Hz | pairs sent | embeddings | embeddings/s | vs bare | image->embedding p50 / p99 ms | image->segment p50 / p99 ms | p99 - bare p50 ms | embedder: received L/R, paired, skipped by rate, dropped by queue, malformed |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|");
        for s in scenarios.iter() {
            let stages = s.embedder.as_ref().map_or("-".to_owned(), |e| {
                let c = &e.intake;
                format!(
                    "{}/{}, {}, {}, {}, {}",
                    c.received[0],
                    c.received[1],
                    c.paired,
                    c.skipped_by_rate,
                    e.dropped_by_queue,
                    c.malformed[0] + c.malformed[1]
                )
            });
            let _ = writeln!(
                out,
                "| {} | {:.1} | {} | {} | {:.1} | {:.2}x | {} / {} | {} / {} | {} | {stages} |",
                s.name,
                s.offered_hz,
                s.published_pairs,
                s.embeddings,
                s.embeddings_per_s,
                s.embeddings_per_s / bare.pairs_per_s,
                ms(s.image_to_embedding_ms[0]),
                ms(s.image_to_embedding_ms[1]),
                ms(s.image_to_segment_ms[0]),
                ms(s.image_to_segment_ms[1]),
                ms(s.image_to_segment_ms[1].map(|p| p - bare.p50_ms)),
            );
        }
        if !rows.is_empty() {
            let _ = writeln!(out);
            let _ = writeln!(
                out,
                "| look-ahead (frames) | frame accuracy | image->segment p50 / p99 ms (bag at {}x) |",
                bag_rate
            );
            let _ = writeln!(out, "|---|---|---|");
            for r in rows.iter() {
                let _ = writeln!(
                    out,
                    "| {} | {} | {} / {} |",
                    r.look_ahead,
                    r.accuracy.map_or("-".into(), |a| format!("{a:.3}")),
                    ms(r.image_to_segment_ms[0]),
                    ms(r.image_to_segment_ms[1])
                );
            }
        }
        out
    }
}

async fn scenario(
    args: &BenchConfig,
    stream: &Stream,
    name: &str,
    hz: f64,
    embed_rate: f64,
) -> Result<Scenario> {
    let (w, h) = args.size;
    let logs = crate::error::temp_dir("m2v-suite-bench-")?;
    let dir = nodes_dir(None)?;
    let counts_file = logs.path().join("embedder_counts.json");
    let model = std::fs::canonicalize(args.model()).map_err(crate::error::io_err(args.model()))?;
    let model = format!("model:={}", model.display());
    // our RELIABLE cameras into RELIABLE image subscriptions, as the suite's replay
    let replay_qos = crate::suite::replay_qos_file()?;
    let mut nodes: Vec<NodeProc> = vec![
        spawn_node(
            &dir,
            "segmenter",
            &[
                "-p".into(),
                model.clone(),
                "-p".into(),
                "flush_after_s:=0.3".into(),
            ],
            args.domain_id,
            logs.path(),
        )?,
        spawn_node(
            &dir,
            "embedder",
            &[
                "--params-file".into(),
                replay_qos.path().display().to_string(),
                "-p".into(),
                model,
                "-p".into(),
                format!("rate_hz:={embed_rate}"),
                "-p".into(),
                "max_queue:=4096".into(),
                "-p".into(),
                format!(
                    "image_transport:={}",
                    if args.compressed { "compressed" } else { "raw" }
                ),
                "-p".into(),
                format!("counts_file:={}", counts_file.display()),
            ],
            args.domain_id,
            logs.path(),
        )?,
    ];
    let r = measure(args, stream, name, hz, embed_rate, w, h, &mut nodes).await;
    stop_nodes(&mut nodes).await;
    let mut r = r?;
    r.embedder = std::fs::read_to_string(&counts_file)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    Ok(r)
}

#[allow(clippy::too_many_arguments)]
async fn measure(
    args: &BenchConfig,
    stream: &Stream,
    name: &str,
    hz: f64,
    embed_rate: f64,
    w: u32,
    h: u32,
    nodes: &mut [NodeProc],
) -> Result<Scenario> {
    let mut hn = Harness::open(args.domain_id, "suite_bench", args.compressed)?;
    let q = TopicQos::default();
    let (etx, mut erx) = tokio::sync::mpsc::channel::<((), Incoming<Embedding>)>(4096);
    let (stx, mut srx) = tokio::sync::mpsc::channel::<((), Incoming<Segment>)>(4096);
    let _subs = [
        subscribe(&mut hn.node, topics::EMBEDDING, &q, (), etx)?,
        subscribe(&mut hn.node, topics::SEGMENT, &q, (), stx)?,
    ];
    hn.ready(nodes, Duration::from_millis(1000)).await?;
    let mut sent: BTreeMap<u64, u64> = BTreeMap::new();
    let (mut to_emb, mut to_seg) = (Vec::new(), Vec::new());
    let (mut n_emb, mut n_seg) = (0u64, 0u64);
    let (mut first_emb, mut last_emb): (Option<u64>, u64) = (None, 0);
    let closed_loop = hz <= 0.0;
    let period = if closed_loop {
        Duration::ZERO
    } else {
        Duration::from_secs_f64(1.0 / hz)
    };
    let t0 = tokio::time::Instant::now();
    let end = t0 + Duration::from_secs_f64(args.seconds);
    let mut next = t0;
    let mut k = 0u64;
    let mut quiet_since = None;
    loop {
        let publishing = tokio::time::Instant::now() < end;
        if !publishing {
            let q = *quiet_since.get_or_insert_with(Instant::now);
            if q.elapsed() > Duration::from_secs(3) {
                break;
            }
        }
        tokio::select! {
            _ = tokio::time::sleep_until(next), if publishing && (!closed_loop || k < n_emb + 2) => {
                let stamp = now_ns();
                hn.cams.publish(stream.frame(k), stamp, w, h)?;
                sent.insert(stamp, stamp);
                k += 1;
                advance(&mut next, period);
            }
            Some(((), Incoming::Msg(d))) = erx.recv() => {
                quiet_since = None;
                n_emb += 1;
                first_emb.get_or_insert(d.received_ns);
                last_emb = d.received_ns;
                if let Some(t) = sent.get(&d.msg.header.stamp.to_nanos()) {
                    to_emb.push(d.received_ns.saturating_sub(*t) as f64 / 1e6);
                }
            }
            _ = tokio::time::sleep(Duration::from_millis(100)) => {}
            Some(((), Incoming::Msg(d))) = srx.recv() => {
                quiet_since = None;
                n_seg += 1;
                if d.msg.future_frames == 0
                    && let Some(t) = sent.get(&d.msg.header.stamp.to_nanos())
                {
                    to_seg.push(d.received_ns.saturating_sub(*t) as f64 / 1e6);
                }
            }
        }
    }
    to_emb.sort_by(f64::total_cmp);
    to_seg.sort_by(f64::total_cmp);
    let span_s = first_emb.map_or(0.0, |f| last_emb.saturating_sub(f) as f64 / 1e9);
    Ok(Scenario {
        name: name.to_owned(),
        offered_hz: if closed_loop {
            k as f64 / args.seconds
        } else {
            hz
        },
        embed_rate_hz: embed_rate,
        published_pairs: k,
        embeddings: n_emb,
        segments: n_seg,
        embeddings_per_s: if span_s > 0.0 {
            (n_emb.saturating_sub(1)) as f64 / span_s
        } else {
            0.0
        },
        image_to_embedding_ms: [quantile(&to_emb, 0.5), quantile(&to_emb, 0.99)],
        image_to_segment_ms: [quantile(&to_seg, 0.5), quantile(&to_seg, 0.99)],
        embedder: None,
    })
}
