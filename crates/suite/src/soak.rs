//! What `m2v suite-bench --soak SECONDS` measures: a long stream of stereo pairs (raw or
//! JPEG through image_transport's `compressed` topics) through the three nodes as
//! processes, with each node's resident memory sampled every 10 s, the labels lost
//! against the pairs the model's rate keeps, and the image -> segment latency per
//! window (5 minutes, or a sixth of a shorter soak). It measures; it does not pass or
//! fail.

use crate::error::Result;
use crate::harness::{Harness, Stream, advance};
use crate::suite::{NodeProc, nodes_dir, quantile, spawn_node, stop_nodes};
use m2v_node_logic::intake::EmbedderCounts;
use m2v_node_logic::stereo::RateGate;
use m2v_ros::qos::TopicQos;
use m2v_ros::transport::now_ns;
use m2v_ros::typed::{Incoming, subscribe};
use motion2vec_msgs::motion2vec::Segment;
use motion2vec_msgs::sensor_msgs::JointState;
use motion2vec_msgs::topics;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// A soak run (`m2v suite-bench --soak`'s flags, resolved).
#[derive(Debug, Clone)]
pub struct SoakConfig {
    /// The model directory.
    pub model: PathBuf,
    /// Seconds of stream.
    pub seconds: f64,
    /// Image size.
    pub size: (u32, u32),
    /// Offered stereo rate (Hz).
    pub rate_hz: f64,
    /// JPEG through `<topic>/compressed`, or raw.
    pub compressed: bool,
    /// ROS_DOMAIN_ID.
    pub domain_id: u16,
}

/// One window of the soak.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SoakWindow {
    /// Window start, seconds into the stream.
    pub from_s: f64,
    /// Window end.
    pub to_s: f64,
    /// Pairs published.
    pub pairs_sent: u64,
    /// Of those, the pairs the model's rate keeps: the labels expected.
    pub expected_labels: u64,
    /// Labels received for them.
    pub labels: u64,
    /// Image publication -> label arrival (ms): p50, p90, p99.
    pub image_to_segment_ms: [Option<f64>; 3],
}

/// Resident memory of one node over the soak.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RssTrace {
    /// (seconds into the stream, MiB).
    pub samples: Vec<(f64, f64)>,
    /// The value after the first minute (or a third of a shorter soak).
    pub baseline_mib: Option<f64>,
    /// The largest later value, relative to the baseline (0.05 = 5 % more).
    pub max_growth: Option<f64>,
}

/// Everything one soak measured (its JSON).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SoakReport {
    /// Image size.
    pub size: [u32; 2],
    /// `raw` or `compressed`.
    pub transport: String,
    /// Offered rate.
    pub rate_hz: f64,
    /// Seconds of stream.
    pub seconds: f64,
    /// Per window.
    pub windows: Vec<SoakWindow>,
    /// Per node.
    pub rss: BTreeMap<String, RssTrace>,
    /// Pairs published, labels expected, labels received, `/joint_states` received.
    pub totals: [u64; 4],
    /// The embedder's counts at shutdown.
    pub embedder: Option<EmbedderCounts>,
}

fn rss_mib(pid: u32) -> Option<f64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb: f64 = s
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

/// The soak's window: 5 minutes, or a sixth of a soak shorter than 30 minutes.
fn window_s(seconds: f64) -> f64 {
    if seconds >= 1800.0 {
        300.0
    } else {
        (seconds / 6.0).max(1.0)
    }
}

impl SoakWindow {
    /// Windows of `window_s` from 0 to `seconds` (the last one shorter).
    fn cover(seconds: f64, window_s: f64) -> Vec<Self> {
        let n = (seconds / window_s).ceil().max(1.0) as usize;
        (0..n)
            .map(|i| Self {
                from_s: i as f64 * window_s,
                to_s: ((i + 1) as f64 * window_s).min(seconds),
                ..Self::default()
            })
            .collect()
    }

    /// The image -> segment latency percentiles (50, 90, 99 %) of the window's labels.
    fn set_latencies(&mut self, ms: &mut [f64]) {
        ms.sort_by(f64::total_cmp);
        self.image_to_segment_ms = [quantile(ms, 0.5), quantile(ms, 0.9), quantile(ms, 0.99)];
    }
}

/// Each node's resident memory now (`at_s` into the soak).
fn sample_rss(
    pids: &[(&'static str, Option<u32>)],
    at_s: f64,
    rss: &mut BTreeMap<String, RssTrace>,
) {
    for (name, pid) in pids {
        if let Some(mib) = pid.and_then(rss_mib) {
            rss.entry((*name).to_owned())
                .or_default()
                .samples
                .push((at_s, mib));
        }
    }
}

impl RssTrace {
    /// The baseline: the first sample from `baseline_s` on; and the largest growth over
    /// it since.
    fn settle(&mut self, baseline_s: f64) {
        let after = || self.samples.iter().filter(|(at, _)| *at >= baseline_s);
        self.baseline_mib = after().next().map(|s| s.1);
        self.max_growth = self
            .baseline_mib
            .and_then(|b| after().map(|s| s.1 / b - 1.0).max_by(f64::total_cmp));
    }
}

/// Runs the soak (see the module docs).
pub fn run_soak(args: &SoakConfig) -> Result<SoakReport> {
    let (w, h) = args.size;
    let stream = Stream::new(w, h, args.compressed)?;
    let logs = crate::error::temp_dir("m2v-soak-")?.keep();
    let counts_file = logs.join("embedder_counts.json");
    let dir = nodes_dir(None)?;
    let model = std::fs::canonicalize(&args.model).map_err(crate::error::io_err(&args.model))?;
    let model = format!("model:={}", model.display());
    let model_fps = m2v_model::checkpoint::read_model(&args.model)?.fps;
    let transport = if args.compressed { "compressed" } else { "raw" };
    let p = |v: String| ["-p".to_owned(), v];
    // our RELIABLE cameras into RELIABLE image subscriptions, as the suite's replay
    let replay_qos = crate::suite::replay_qos_file()?;
    let rt = crate::error::runtime()?;
    let mut report = rt.block_on(async {
        let mut nodes = vec![
            spawn_node(
                &dir,
                "segmenter",
                &[p(model.clone()), p("flush_after_s:=0.5".into())].concat(),
                args.domain_id,
                &logs,
            )?,
            spawn_node(&dir, "pose", &p(model.clone()), args.domain_id, &logs)?,
            spawn_node(
                &dir,
                "embedder",
                &[
                    [
                        "--params-file".to_owned(),
                        replay_qos.path().display().to_string(),
                    ],
                    p(model.clone()),
                    p(format!("image_transport:={transport}")),
                    p(format!("counts_file:={}", counts_file.display())),
                ]
                .concat(),
                args.domain_id,
                &logs,
            )?,
        ];
        let r = soak_loop(args, &stream, model_fps, &mut nodes).await;
        stop_nodes(&mut nodes).await;
        r
    })?;
    report.transport = transport.into();
    report.embedder = std::fs::read_to_string(&counts_file)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    eprintln!("soak: node logs in {}", logs.display());
    Ok(report)
}

async fn soak_loop(
    args: &SoakConfig,
    stream: &Stream,
    model_fps: f64,
    nodes: &mut [NodeProc],
) -> Result<SoakReport> {
    let (w, h) = args.size;
    let mut hn = Harness::open(args.domain_id, "suite_soak", args.compressed)?;
    let q = TopicQos::default();
    let (stx, mut srx) = tokio::sync::mpsc::channel::<((), Incoming<Segment>)>(4096);
    let (jtx, mut jrx) = tokio::sync::mpsc::channel::<((), Incoming<JointState>)>(4096);
    let _subs = [
        subscribe(&mut hn.node, topics::SEGMENT, &q, (), stx)?,
        subscribe(&mut hn.node, topics::JOINT_STATES, &q, (), jtx)?,
    ];
    hn.ready(nodes, Duration::from_millis(1500)).await?;
    let pids: Vec<(&'static str, Option<u32>)> =
        nodes.iter().map(|n| (n.name(), n.pid())).collect();
    let window_s = window_s(args.seconds);
    let baseline_s = 60.0f64.min(args.seconds / 3.0);
    let period = Duration::from_secs_f64(1.0 / args.rate_hz);
    let start = tokio::time::Instant::now();
    let start_ns = now_ns();
    let end = start + Duration::from_secs_f64(args.seconds);
    let mut next = start;
    let mut next_rss = start;
    let mut gate = RateGate::new(model_fps);
    // stamp -> window of every pair sent; the pairs the model's rate keeps, counted by
    // this process's own gate (the embedder's gate may start on another pair, so labels
    // are matched to any pair sent, and the loss is the difference of the counts)
    let mut sent: BTreeMap<u64, usize> = BTreeMap::new();
    let mut expected_total = 0u64;
    let mut windows = SoakWindow::cover(args.seconds, window_s);
    let n_windows = windows.len();
    let mut latencies: Vec<Vec<f64>> = vec![Vec::new(); n_windows];
    let mut rss: BTreeMap<String, RssTrace> = BTreeMap::new();
    let (mut k, mut labels, mut joints) = (0u64, 0u64, 0u64);
    let bar = indicatif::ProgressBar::new(args.seconds as u64);
    let mut quiet_since: Option<Instant> = None;
    loop {
        let publishing = tokio::time::Instant::now() < end;
        if !publishing {
            // every label in and 1 s for the pairs still in flight (the intake is counted at stop)
            let q = *quiet_since.get_or_insert_with(Instant::now);
            let drained = labels >= expected_total && q.elapsed() > Duration::from_secs(1);
            if q.elapsed() > Duration::from_secs(5) || drained {
                break;
            }
        }
        tokio::select! {
            _ = tokio::time::sleep_until(next), if publishing => {
                let stamp = now_ns();
                hn.cams.publish(stream.frame(k), stamp, w, h)?;
                let at_s = stamp.saturating_sub(start_ns) as f64 / 1e9;
                let win = ((at_s / window_s) as usize).min(n_windows - 1);
                windows[win].pairs_sent += 1;
                sent.insert(stamp, win);
                if gate.admit(stamp) {
                    windows[win].expected_labels += 1;
                    expected_total += 1;
                }
                k += 1;
                bar.set_position(at_s as u64);
                advance(&mut next, period);
            }
            _ = tokio::time::sleep_until(next_rss) => {
                sample_rss(&pids, start.elapsed().as_secs_f64(), &mut rss);
                next_rss += Duration::from_secs(10);
            }
            Some(((), Incoming::Msg(d))) = srx.recv() => {
                quiet_since = None;
                let stamp = d.msg.header.stamp.to_nanos();
                if let Some(&win) = sent.get(&stamp) {
                    labels += 1;
                    windows[win].labels += 1;
                    latencies[win].push(d.received_ns.saturating_sub(stamp) as f64 / 1e6);
                }
            }
            Some(((), Incoming::Msg(_))) = jrx.recv() => { joints += 1; }
            _ = tokio::time::sleep(Duration::from_millis(200)) => {}
        }
    }
    bar.finish_and_clear();
    for (win, l) in windows.iter_mut().zip(latencies.iter_mut()) {
        win.set_latencies(l);
    }
    for t in rss.values_mut() {
        t.settle(baseline_s);
    }
    Ok(SoakReport {
        size: [w, h],
        rate_hz: args.rate_hz,
        seconds: args.seconds,
        windows,
        rss,
        totals: [k, expected_total, labels, joints],
        ..SoakReport::default()
    })
}

impl SoakReport {
    /// The tables `m2v suite-bench --soak` prints (markdown, as BENCHMARKS.md holds them).
    pub fn tables(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        let [sent, expected, labels, joints] = self.totals;
        let ms = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.1}"));
        let _ = writeln!(
            out,
            "soak: {} s of {}x{} {} stereo at {} Hz: {sent} pairs sent, {expected} kept by the model's rate, {labels} labelled ({} lost), {joints} /joint_states",
            self.seconds,
            self.size[0],
            self.size[1],
            self.transport,
            self.rate_hz,
            expected.saturating_sub(labels)
        );
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "| window (s) | pairs sent | labels expected | labels | image->segment p50 / p90 / p99 ms |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|");
        for w in &self.windows {
            let _ = writeln!(
                out,
                "| {:.0}-{:.0} | {} | {} | {} | {} / {} / {} |",
                w.from_s,
                w.to_s,
                w.pairs_sent,
                w.expected_labels,
                w.labels,
                ms(w.image_to_segment_ms[0]),
                ms(w.image_to_segment_ms[1]),
                ms(w.image_to_segment_ms[2])
            );
        }
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "| node | RSS after the first minute MiB | at the end MiB | largest growth after it |"
        );
        let _ = writeln!(out, "|---|---|---|---|");
        for (name, t) in &self.rss {
            let _ = writeln!(
                out,
                "| {name} | {} | {} | {} |",
                t.baseline_mib.map_or("-".into(), |v| format!("{v:.1}")),
                t.samples
                    .last()
                    .map_or("-".into(), |v| format!("{:.1}", v.1)),
                t.max_growth
                    .map_or("-".into(), |g| format!("{:+.1} %", g * 100.0))
            );
        }
        out
    }
}
