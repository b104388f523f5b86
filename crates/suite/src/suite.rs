//! The online suite as one run (what `m2v suite` and `m2v demo` do): the three node
//! binaries started as processes, the bag played over DDS (loopback), a monitor that
//! echoes `/motion2vec/segment_name` as `ros2 topic echo` prints it and times every
//! stage, the outputs recorded, and a [`Summary`] with the frame accuracy against the
//! bag's `/jigsaws/gesture`. Node binaries built from other sources than this library
//! (another clone, an older commit) are refused before anything starts (`m2v_home`).

use crate::error::{Result, SuiteError, io_err};
use m2v_node_logic::intake::EmbedderCounts;
use m2v_ros::qos::TopicQos;
use m2v_ros::transport::{self, DdsConfig};
use m2v_ros::typed::{Incoming, subscribe};
use motion2vec_msgs::motion2vec::{Embedding, Segment};
use motion2vec_msgs::sensor_msgs::{CompressedImage, Image, JointState};
use motion2vec_msgs::std_msgs::String as RosString;
use motion2vec_msgs::topics;
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tokio::io::AsyncBufReadExt as _;

/// One run of the suite: `m2v suite`'s flags, resolved.
#[derive(Debug, Clone)]
pub struct SuiteConfig {
    /// The bag to play (stereo images; `/jigsaws/gesture` for the accuracy).
    pub bag: PathBuf,
    /// Playback speed factor.
    pub rate: f64,
    /// Record the outputs (and the bag's ground truth) to this new bag.
    pub record: Option<PathBuf>,
    /// The segmenter's look-ahead in frames (0 = causal).
    pub look_ahead: u64,
    /// The model directory the three nodes load.
    pub model: PathBuf,
    /// A ROS 2 parameters file for the nodes.
    pub params_file: Option<PathBuf>,
    /// ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 0).
    pub domain_id: Option<u16>,
    /// Do not echo the labels.
    pub no_echo: bool,
    /// Where the caller will write the summary as JSON: checked to be writable first.
    pub json: Option<PathBuf>,
    /// Where the nodes' logs go (default: a fresh temporary directory).
    pub logs: Option<PathBuf>,
    /// Directory of the node binaries (default: beside the running executable).
    pub nodes_dir: Option<PathBuf>,
    /// Give up waiting for the last label this many seconds after the bag has played.
    pub timeout: f64,
}

/// What a run gave.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Summary {
    /// The bag.
    pub bag: String,
    /// The model id (model.toml's `id`).
    pub model_id: String,
    /// Playback rate.
    pub rate: f64,
    /// The segmenter's look-ahead.
    pub look_ahead: u64,
    /// Left images seen by the monitor.
    pub left_images: u64,
    /// Embeddings seen.
    pub embeddings: u64,
    /// Labels seen on `/motion2vec/segment`.
    pub segments: u64,
    /// Names seen on `/motion2vec/segment_name`.
    pub segment_names: u64,
    /// `/joint_states` messages seen.
    pub joint_states: u64,
    /// Labels with a ground-truth gesture at their stamp.
    pub scored: u64,
    /// Of those, right.
    pub correct: u64,
    /// `correct / scored`.
    pub accuracy: Option<f64>,
    /// Left image arrival -> embedding arrival (ms): p50, p99.
    pub image_to_embedding_ms: [Option<f64>; 2],
    /// Left image arrival -> label arrival (ms): p50, p99 (includes the look-ahead wait).
    pub image_to_segment_ms: [Option<f64>; 2],
    /// Seconds from the first image to the last label.
    pub wall_s: f64,
    /// Where the outputs were recorded.
    pub recorded: Option<String>,
    /// Messages recorded per topic.
    pub recorded_counts: BTreeMap<String, u64>,
    /// Where the nodes' logs are.
    pub logs: String,
    /// Whether every embedding got its label and pose before the timeout, and every
    /// stereo pair of the bag at the model's rate its embedding.
    pub complete: bool,
    /// The camera topics' transport: `raw` or `compressed` (image_transport).
    pub image_transport: String,
    /// Stereo pairs in the bag at the model's rate (exact stamps): the labels expected.
    pub expected_labels: u64,
    /// Images per camera in the bag (left, right).
    pub bag_images: [u64; 2],
    /// The embedder's counts at shutdown (its `counts_file`).
    pub embedder: Option<EmbedderCounts>,
    /// Where the missing labels were lost (present when any is).
    pub lost: Option<Loss>,
}

/// Where the labels a run did not give were lost, stage by stage: images per camera up
/// to the pairing (an image refused on arrival also leaves its partner unpaired, so one
/// lost pair can show in two stages), pairs after it.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Loss {
    /// Expected labels without one.
    pub labels: u64,
    /// Images of the bag the embedder never received, per camera (transport).
    pub not_received: [u64; 2],
    /// Images dropped as malformed or undecodable, per camera.
    pub malformed: [u64; 2],
    /// Images without a partner, per camera.
    pub unpaired: [u64; 2],
    /// Pairs of different sizes or transports.
    pub bad_pairs: u64,
    /// Admitted pairs dropped by the embedder's bounded queue.
    pub dropped_by_queue: u64,
    /// Pairs whose forward pass or publication failed.
    pub failed: u64,
    /// Embeddings published without a label seen (segmenter, or its topic).
    pub embedded_not_labelled: u64,
    /// Labels without their pose on `/joint_states`.
    pub poses_missing: u64,
    /// Labels without their name on `/motion2vec/segment_name`.
    pub names_missing: u64,
    /// Whether the embedder's counts were read (it wrote its `counts_file` on a clean stop).
    pub counted: bool,
}

impl Loss {
    /// `unpaired 3 left + 0 right, dropped by the queue 9, ...` (the non-zero stages).
    pub fn stages(&self) -> String {
        let two = |what: &str, v: [u64; 2]| {
            (v != [0, 0]).then(|| format!("{what} {} left + {} right", v[0], v[1]))
        };
        let one = |what: &str, v: u64| (v > 0).then(|| format!("{what} {v}"));
        let parts: Vec<String> = [
            two("not received by the embedder", self.not_received),
            two("malformed", self.malformed),
            two("unpaired", self.unpaired),
            one("pairs of different size or transport", self.bad_pairs),
            one("dropped by the queue", self.dropped_by_queue),
            one("failed", self.failed),
            one("embedded but not labelled", self.embedded_not_labelled),
            one("labels without a pose", self.poses_missing),
            one("labels without a name", self.names_missing),
            (!self.counted).then(|| {
                "the embedder's counts are unavailable (it did not stop cleanly: see its log)"
                    .to_owned()
            }),
        ]
        .into_iter()
        .flatten()
        .collect();
        if parts.is_empty() {
            "no stage counted a loss (the labels were published but not seen)".into()
        } else {
            parts.join(", ")
        }
    }
}

/// What the suite knows of a bag before playing it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BagPlan {
    /// The camera topics are image_transport's `/compressed` ones.
    pub compressed: bool,
    /// Images per camera.
    pub images: [u64; 2],
    /// Stereo pairs at the model's rate (exact stamps, the embedder's default).
    pub expected_pairs: u64,
}

/// The camera transport and the expected pairs of `bag` at `fps`, as the embedder
/// with its default parameters pairs and gates them.
pub fn plan_bag(bag: &Path, fps: f64) -> Result<BagPlan> {
    let file = m2v_bag::BagFile::open(bag)?;
    let b = file.bag()?;
    let here: Vec<String> = b.topics().iter().map(|t| t.topic.clone()).collect();
    // the topics `m2v predict --bag` reads: raw where the bag has them, else /compressed
    let cams = crate::offline::camera_topics(bag, &here)?;
    let compressed = cams[0].ends_with("/compressed");
    let mut stamps: [Vec<u64>; 2] = [Vec::new(), Vec::new()];
    for m in b.messages() {
        let m = m?;
        let Some((i, _)) = crate::offline::camera_side(bag, &cams, &m)? else {
            continue;
        };
        // both types begin with their header: the stamp without copying the pixels
        let header: motion2vec_msgs::std_msgs::Header = motion2vec_msgs::cdr::from_slice(m.data())
            .map_err(|source| SuiteError::Message {
                bag: bag.display().to_string(),
                topic: m.channel.topic.clone(),
                source,
            })?;
        stamps[i].push(header.stamp.to_nanos());
    }
    // the embedder's pairs (equal stamps) through its gate, in the order it receives them
    let right: std::collections::BTreeSet<u64> = stamps[1].iter().copied().collect();
    let mut seen = std::collections::BTreeSet::new();
    let mut gate = m2v_node_logic::stereo::RateGate::new(fps);
    let expected_pairs = stamps[0]
        .iter()
        .filter(|s| right.contains(s) && seen.insert(**s))
        .filter(|&&s| gate.admit(s))
        .count() as u64;
    Ok(BagPlan {
        compressed,
        images: [stamps[0].len() as u64, stamps[1].len() as u64],
        expected_pairs,
    })
}

/// Quantile `q` of sorted values.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted.get(i).copied()
}

impl Summary {
    /// What `m2v suite` and `m2v demo` print after a run: the counts, the accuracy, the
    /// latencies and where the recording and the logs are.
    pub fn report(&self) -> String {
        use std::fmt::Write as _;
        let s = self;
        let mut out = String::new();

        let ms = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.1} ms"));
        let _ = writeln!(
            out,
            "suite: {} stereo frames played at {}x, {} embeddings, {} labels, {} poses ({})",
            s.left_images,
            s.rate,
            s.embeddings,
            s.segments,
            s.joint_states,
            if s.complete {
                "every frame labelled"
            } else {
                "INCOMPLETE: see the node logs"
            }
        );
        let _ = match s.accuracy {
            Some(a) => writeln!(
                out,
                "frame accuracy {a:.3} against {} ({} of {}), look-ahead {} frames",
                topics::GESTURE,
                s.correct,
                s.scored,
                s.look_ahead
            ),
            None => writeln!(out, "frame accuracy: no {} in the bag", topics::GESTURE),
        };
        let _ = writeln!(
            out,
            "latency: image -> embedding p50 {}, p99 {}; image -> segment p50 {}, p99 {}",
            ms(s.image_to_embedding_ms[0]),
            ms(s.image_to_embedding_ms[1]),
            ms(s.image_to_segment_ms[0]),
            ms(s.image_to_segment_ms[1])
        );
        if let Some(r) = &s.recorded {
            let total: u64 = s.recorded_counts.values().sum();
            let _ = writeln!(out, "recorded {total} messages to {r}");
        }
        if let Some(l) = &s.lost {
            let _ = writeln!(
                out,
                "lost: {} of {} expected labels ({} stereo pairs at the model's rate); by stage: {}",
                l.labels,
                s.expected_labels,
                s.image_transport,
                l.stages()
            );
        }
        let _ = writeln!(out, "node logs: {}", s.logs);
        out
    }
}

/// The topics the suite records: every output, and the bag's ground truth.
pub fn recorded_topics() -> Vec<(String, String)> {
    let mut t: Vec<String> = vec![
        topics::EMBEDDING.into(),
        topics::SEGMENT.into(),
        topics::SEGMENT_NAME.into(),
        topics::JOINT_STATES.into(),
        topics::GESTURE.into(),
    ];
    for arm in ["PSM1", "PSM2"] {
        for leaf in ["servo_cp", "servo_jp", "jaw/servo_jp", "measured_cp"] {
            t.push(topics::psm(arm, leaf));
        }
    }
    t.into_iter()
        .filter_map(|t| m2v_ros::record::known_topic_type(&t).map(|ty| (t, ty.to_owned())))
        .collect()
}

/// The bag topics the suite plays: the stereo images, the ground-truth gestures and the
/// ground-truth arm poses (`/PSM*/measured_cp`: what viz/live.py and RViz draw the decoded
/// poses against, and what a recording keeps).
pub fn played_topics(compressed: bool) -> Vec<String> {
    let cams = [topics::LEFT_IMAGE, topics::RIGHT_IMAGE].map(|t| {
        if compressed {
            topics::compressed(t)
        } else {
            t.to_owned()
        }
    });
    vec![
        cams[0].clone(),
        cams[1].clone(),
        topics::GESTURE.to_owned(),
        topics::psm("PSM1", "measured_cp"),
        topics::psm("PSM2", "measured_cp"),
    ]
}

/// A node process of the suite.
pub struct NodeProc {
    name: &'static str,
    child: tokio::process::Child,
    log: PathBuf,
    ready: Option<tokio::sync::oneshot::Receiver<()>>,
}

impl std::fmt::Debug for NodeProc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeProc")
            .field("name", &self.name)
            .field("pid", &self.child.id())
            .field("log", &self.log)
            .finish_non_exhaustive()
    }
}

impl NodeProc {
    /// The node's name (`embedder`, ...).
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Its process id while it runs.
    pub fn pid(&self) -> Option<u32> {
        self.child.id()
    }
}

fn tail(path: &Path, n: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

pub fn spawn_node(
    dir: &Path,
    name: &'static str,
    ros_args: &[String],
    domain: u16,
    logs: &Path,
) -> Result<NodeProc> {
    let exe = node_binary(dir, name)?;
    let mut child = tokio::process::Command::new(&exe)
        .arg("--ros-args")
        .args(ros_args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .map_err(io_err(&exe))?;
    let log = logs.join(format!("{name}.log"));
    let mut file = std::fs::File::create(&log).map_err(io_err(&log))?;
    let stderr = child.stderr.take().ok_or_else(|| SuiteError::Node {
        node: name,
        detail: "started without its stderr".into(),
    })?;
    let (tx, rx) = tokio::sync::oneshot::channel();
    tokio::spawn(async move {
        let mut tx = Some(tx);
        let mut lines = tokio::io::BufReader::new(stderr).lines();
        while let Ok(Some(line)) = lines.next_line().await {
            let _ = writeln!(file, "{line}");
            if line.contains("] ready:")
                && let Some(tx) = tx.take()
            {
                let _ = tx.send(());
            }
            if line.contains("WARN") || line.contains("ERROR") {
                log::warn!("{name}: {line}");
            }
        }
    });
    Ok(NodeProc {
        name,
        child,
        log,
        ready: Some(rx),
    })
}

/// A node that exited before it was ready, with the end of its log.
fn exited(n: &NodeProc, st: std::process::ExitStatus) -> SuiteError {
    SuiteError::Node {
        node: n.name,
        detail: format!("exited before it was ready ({st}):\n{}", tail(&n.log, 8)),
    }
}

pub async fn wait_ready(nodes: &mut [NodeProc]) -> Result<()> {
    let deadline = Instant::now() + Duration::from_secs(120);
    for n in nodes.iter_mut() {
        let Some(mut rx) = n.ready.take() else {
            continue;
        };
        loop {
            tokio::select! {
                r = &mut rx => {
                    if r.is_err() {
                        let st = n.child.wait().await.map_err(io_err(&n.log))?;
                        return Err(exited(n, st));
                    }
                    break;
                }
                st = n.child.wait() => {
                    let st = st.map_err(io_err(&n.log))?;
                    // give the log reader a moment to write the last lines
                    tokio::time::sleep(Duration::from_millis(100)).await;
                    return Err(exited(n, st));
                }
                _ = tokio::time::sleep(Duration::from_millis(200)) => {
                    if Instant::now() > deadline {
                        return Err(SuiteError::Node {
                            node: n.name,
                            detail: format!("was not ready after 120 s (log: {})", n.log.display()),
                        });
                    }
                }
            }
        }
    }
    Ok(())
}

pub async fn stop_nodes(nodes: &mut [NodeProc]) {
    for n in nodes.iter() {
        if let Some(pid) = n.child.id() {
            let _ = std::process::Command::new("kill")
                .args(["-INT", &pid.to_string()])
                .status();
        }
    }
    for n in nodes.iter_mut() {
        match tokio::time::timeout(Duration::from_secs(10), n.child.wait()).await {
            Ok(Ok(st)) if st.success() => {}
            Ok(Ok(st)) => log::warn!(
                "the {} node exited with {st} (log: {})",
                n.name,
                n.log.display()
            ),
            _ => {
                log::warn!("the {} node did not stop on SIGINT: killed", n.name);
                let _ = n.child.kill().await;
            }
        }
    }
}

/// The node binary `name` in `dir`, checked to be built from the same sources as this
/// `m2v` (`m2v_home::BUILD_ID`); an error that says what to run otherwise.
pub fn node_binary(dir: &Path, name: &str) -> Result<PathBuf> {
    let exe = dir.join(name);
    if !exe.is_file() {
        return Err(SuiteError::NodeBinary(format!(
            "node binary {} not found: build the suite with `cargo build --workspace --bins` (scripts/run.sh does), or pass --nodes-dir",
            exe.display()
        )));
    }
    if let Err(why) = m2v_home::check_same_build(&exe) {
        return Err(SuiteError::NodeBinary(format!(
            "refusing to start the {name} node: {why}; rebuild with `cargo build --workspace --bins` (scripts/run.sh does), or pass --nodes-dir"
        )));
    }
    Ok(exe)
}

/// Where the node binaries are.
pub fn nodes_dir(given: Option<&Path>) -> Result<PathBuf> {
    if let Some(d) = given {
        return Ok(d.to_owned());
    }
    let exe = std::env::current_exe().map_err(io_err(Path::new("m2v")))?;
    let Some(dir) = exe.parent() else {
        return Err(SuiteError::NodeBinary(format!(
            "{}: no directory to find the node binaries in: pass --nodes-dir",
            exe.display()
        )));
    };
    // `cargo test` runs m2v from target/debug; its deps/ holds test binaries only
    Ok(if dir.ends_with("deps") {
        dir.parent().unwrap_or(dir).to_owned()
    } else {
        dir.to_owned()
    })
}

/// The node binaries the suite starts.
pub const NODES: [&str; 3] = ["segmenter", "pose", "embedder"];

/// The bag is a file or directory and the model a directory with a `model.toml`: one line
/// naming the path and what to pass otherwise.
pub fn check_inputs(bag: &Path, model: &Path) -> Result<()> {
    if !bag.exists() {
        return Err(SuiteError::Input(format!(
            "the bag {} does not exist: pass --bag FILE",
            bag.display()
        )));
    }
    if m2v_model::ensemble::is_ensemble(model) {
        // its message names a member to pass instead
        m2v_model::checkpoint::read_model(model)?;
    }
    if !model.join("model.toml").is_file() {
        return Err(SuiteError::Input(format!(
            "the model {} is not a model directory (no model.toml): pass --model DIR",
            model.display()
        )));
    }
    Ok(())
}

/// Runs the suite once (nodes, player, monitor, recorder) and returns its summary.
pub async fn run_suite(args: &SuiteConfig) -> Result<Summary> {
    let bag = std::fs::canonicalize(&args.bag).map_err(io_err(&args.bag))?;
    let model = std::fs::canonicalize(&args.model).map_err(io_err(&args.model))?;
    let model_toml = m2v_model::checkpoint::read_model(&model)?;
    let plan = plan_bag(&bag, model_toml.fps)?;
    check_outputs(args)?;
    let dds = {
        let mut d = DdsConfig::default();
        if let Some(id) = args.domain_id {
            d.domain_id = id;
        }
        d.loopback_only = true;
        d
    };
    let logs = match &args.logs {
        Some(l) => {
            std::fs::create_dir_all(l).map_err(io_err(l))?;
            l.clone()
        }
        None => crate::error::temp_dir("m2v-suite-logs-")?.keep(),
    };
    let dir = nodes_dir(args.nodes_dir.as_deref())?;
    for n in NODES {
        node_binary(&dir, n)?;
    }
    let mut ros_args = vec!["-p".to_owned(), format!("model:={}", model.display())];
    if let Some(f) = &args.params_file {
        ros_args.push("--params-file".into());
        ros_args.push(f.display().to_string());
    }
    let mut seg_args = ros_args.clone();
    seg_args.extend(["-p".to_owned(), format!("look_ahead:={}", args.look_ahead)]);
    let counts_file = logs.join("embedder_counts.json");
    let _ = std::fs::remove_file(&counts_file);
    // the replay is lossless: the embedder's image subscriptions RELIABLE (they default to
    // BEST_EFFORT, for sensor-data cameras), unless the user's params file, read after
    // this one, says otherwise
    let replay_qos = replay_qos_file()?;
    let mut emb_args = vec![
        "--params-file".to_owned(),
        replay_qos.path().display().to_string(),
    ];
    emb_args.extend(ros_args.iter().cloned());
    emb_args.extend([
        "-p".to_owned(),
        format!("counts_file:={}", counts_file.display()),
        "-p".to_owned(),
        format!(
            "image_transport:={}",
            if plan.compressed { "compressed" } else { "raw" }
        ),
    ]);
    eprintln!(
        "suite: starting embedder, segmenter and pose on ROS_DOMAIN_ID {} (loopback) with model {} ({}); logs in {}",
        dds.domain_id,
        model_toml.id,
        model.display(),
        logs.display()
    );
    let mut nodes = vec![
        spawn_node(&dir, "segmenter", &seg_args, dds.domain_id, &logs)?,
        spawn_node(&dir, "pose", &ros_args, dds.domain_id, &logs)?,
        spawn_node(&dir, "embedder", &emb_args, dds.domain_id, &logs)?,
    ];
    let result = drive(args, &bag, &dds, plan.compressed, &mut nodes).await;
    stop_nodes(&mut nodes).await;
    let mut summary = result?;
    summary.model_id = model_toml.id.clone();
    summary.logs = logs.display().to_string();
    summary.image_transport = if plan.compressed { "compressed" } else { "raw" }.into();
    summary.expected_labels = plan.expected_pairs;
    summary.bag_images = plan.images;
    summary.embedder = std::fs::read_to_string(&counts_file)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    account(&mut summary);
    Ok(summary)
}

/// The recording must not exist, and the recording and the JSON summary must be writable
/// where they go: checked before the run, not after it.
fn check_outputs(args: &SuiteConfig) -> Result<()> {
    if let Some(r) = &args.record
        && r.exists()
    {
        return Err(SuiteError::Exists {
            path: r.display().to_string(),
        });
    }
    for out in args.record.iter().chain(&args.json) {
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
            _ => PathBuf::from("."),
        };
        let probe = tempfile::Builder::new()
            .prefix(".m2v-write-check-")
            .tempfile_in(&parent);
        if let Err(source) = probe {
            return Err(SuiteError::NotWritable {
                path: out.display().to_string(),
                dir: parent.display().to_string(),
                source,
            });
        }
    }
    Ok(())
}

/// The embedder's image subscriptions as the suite's replay asks them, RELIABLE, as a ROS 2
/// parameters file (a temporary file, removed when the returned handle drops).
pub(crate) fn replay_qos_file() -> Result<tempfile::NamedTempFile> {
    use std::io::Write as _;
    let mut text = String::from(
        "# m2v suite: its replay is lossless, so the embedder's image subscriptions are RELIABLE\n/motion2vec/embedder:\n  ros__parameters:\n    qos_overrides:\n",
    );
    for topic in m2v_nodes::specs::image_topics() {
        text.push_str(&format!(
            "      {topic}:\n        subscription: {{reliability: reliable}}\n"
        ));
    }
    let mut f = tempfile::Builder::new()
        .prefix("m2v-suite-qos-")
        .suffix(".yaml")
        .tempfile()
        .map_err(io_err(&std::env::temp_dir()))?;
    f.write_all(text.as_bytes())
        .and_then(|()| f.flush())
        .map_err(io_err(f.path()))?;
    Ok(f)
}

/// Completes `complete` with the expected labels and fills `lost` from the embedder's
/// counts.
fn account(s: &mut Summary) {
    s.complete = s.complete && s.segments >= s.expected_labels;
    if s.complete {
        return;
    }
    let mut l = Loss {
        labels: s.expected_labels.saturating_sub(s.segments),
        poses_missing: s.segments.saturating_sub(s.joint_states),
        names_missing: s.segments.saturating_sub(s.segment_names),
        counted: s.embedder.is_some(),
        ..Loss::default()
    };
    if let Some(e) = &s.embedder {
        let c = &e.intake;
        l.not_received = [0, 1].map(|i| s.bag_images[i].saturating_sub(c.received[i]));
        l.malformed = c.malformed;
        l.unpaired = c.unpaired;
        l.bad_pairs = c.size_mismatch + c.mixed_transport;
        l.dropped_by_queue = e.dropped_by_queue;
        l.failed = e.failed;
        l.embedded_not_labelled = e.embedded.saturating_sub(s.segments);
    }
    s.lost = Some(l);
}

async fn drive(
    args: &SuiteConfig,
    bag: &Path,
    dds: &DdsConfig,
    compressed: bool,
    nodes: &mut [NodeProc],
) -> Result<Summary> {
    // the monitor: our `ros2 topic echo`, and the stamps for latency and accuracy
    let ctx = transport::context(dds)?;
    let mut node = transport::node(&ctx, "suite_monitor")?;
    let _spin = transport::spawn_spinner(&mut node)?;
    let mut monitor = Monitor::subscribe(&mut node, compressed)?;
    wait_ready(nodes).await?;
    let (rec_stop_tx, rec_stop_rx) = tokio::sync::oneshot::channel::<()>();
    let recorder = args
        .record
        .as_ref()
        .map(|out| start_recorder(out, dds, rec_stop_rx));
    // discovery between the nodes, the recorder and the player
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let (play_stop_tx, play_stop_rx) = tokio::sync::oneshot::channel::<()>();
    let mut player = start_player(args, bag, dds, compressed, play_stop_rx);
    let mut tally = Tally {
        summary: Summary {
            bag: bag.display().to_string(),
            rate: args.rate,
            look_ahead: args.look_ahead,
            ..Default::default()
        },
        ..Tally::default()
    };
    let played = monitor.run(args, bag, &mut player, &mut tally).await?;
    if !played {
        let _ = play_stop_tx.send(());
        let _ = player.await;
    }
    let mut s = tally.finish();
    if let Some(rec) = recorder {
        // the last messages reach the recorder as they reached us
        tokio::time::sleep(Duration::from_millis(500)).await;
        let _ = rec_stop_tx.send(());
        let report = rec.await.map_err(|source| SuiteError::Task {
            what: "recorder",
            source,
        })??;
        s.recorded = Some(report.out.display().to_string());
        s.recorded_counts = report.recorded;
    }
    Ok(s)
}

type Recorder = tokio::task::JoinHandle<Result<m2v_ros::record::RecordReport, m2v_ros::NodeError>>;

/// `m2v bag record` of the suite's outputs (and the bag's ground truth) into `out`,
/// until `stop` fires.
fn start_recorder(
    out: &Path,
    dds: &DdsConfig,
    stop: tokio::sync::oneshot::Receiver<()>,
) -> Recorder {
    let cfg = m2v_ros::record::RecordConfig {
        out: out.to_owned(),
        topics: recorded_topics()
            .into_iter()
            .map(|(t, ty)| (t, Some(ty)))
            .collect(),
        compression: m2v_bag::Compression::Zstd,
        duration_s: None,
        split: Default::default(),
        dds: *dds,
    };
    tokio::spawn(async move {
        m2v_ros::record::record(&cfg, async {
            let _ = stop.await;
        })
        .await
    })
}

/// The player, in-process on a DDS participant of its own (as `m2v bag play` plays).
type Player = tokio::task::JoinHandle<Result<m2v_ros::play::PlayReport, m2v_ros::NodeError>>;

/// Plays the bag's inputs at `--rate` once every subscriber is there, until its end or
/// until `stop` fires.
fn start_player(
    args: &SuiteConfig,
    bag: &Path,
    dds: &DdsConfig,
    compressed: bool,
    stop: tokio::sync::oneshot::Receiver<()>,
) -> Player {
    let cfg = m2v_ros::play::PlayConfig {
        bag: bag.to_owned(),
        rate: args.rate,
        topics: played_topics(compressed),
        delay_s: 0.5,
        wait_for_subscribers_s: Some(20.0),
        dds: *dds,
        ..Default::default()
    };
    // the bag's readers are not `Send`: the player runs on a blocking thread of its own,
    // driven by this runtime's handle
    let rt = tokio::runtime::Handle::current();
    tokio::task::spawn_blocking(move || {
        rt.block_on(m2v_ros::play::play(&cfg, async {
            let _ = stop.await;
        }))
    })
}

type Rx<K, M> = tokio::sync::mpsc::Receiver<(K, Incoming<M>)>;

/// The monitor's subscriptions (their tasks end when it is dropped).
struct Monitor {
    img: Rx<(), Image>,
    cimg: Rx<(), CompressedImage>,
    emb: Rx<(), Embedding>,
    /// `true`: `/motion2vec/segment`; `false`: the bag's `/jigsaws/gesture`.
    seg: Rx<bool, Segment>,
    name: Rx<(), RosString>,
    js: Rx<(), JointState>,
    _subs: Vec<tokio::task::JoinHandle<()>>,
}

impl Monitor {
    fn subscribe(node: &mut ros2_client::Node, compressed: bool) -> Result<Self> {
        let qos = TopicQos::default();
        let (img_tx, img) = tokio::sync::mpsc::channel(256);
        let (cimg_tx, cimg) = tokio::sync::mpsc::channel(256);
        let left = if compressed {
            subscribe(
                node,
                &topics::compressed(topics::LEFT_IMAGE),
                &qos,
                (),
                cimg_tx,
            )?
        } else {
            subscribe(node, topics::LEFT_IMAGE, &qos, (), img_tx)?
        };
        let (emb_tx, emb) = tokio::sync::mpsc::channel(1024);
        let (seg_tx, seg) = tokio::sync::mpsc::channel(1024);
        let (name_tx, name) = tokio::sync::mpsc::channel(1024);
        let (js_tx, js) = tokio::sync::mpsc::channel(1024);
        let subs = vec![
            left,
            subscribe(node, topics::EMBEDDING, &qos, (), emb_tx)?,
            subscribe(node, topics::SEGMENT, &qos, true, seg_tx.clone())?,
            subscribe(node, topics::GESTURE, &qos, false, seg_tx)?,
            subscribe(node, topics::SEGMENT_NAME, &qos, (), name_tx)?,
            subscribe(node, topics::JOINT_STATES, &qos, (), js_tx)?,
        ];
        Ok(Self {
            img,
            cimg,
            emb,
            seg,
            name,
            js,
            _subs: subs,
        })
    }

    /// Counts and times every message until each embedding has its label, name and
    /// pose (or the timeout after the bag ended, or a signal). Returns whether the
    /// player finished.
    async fn run(
        &mut self,
        args: &SuiteConfig,
        bag: &Path,
        player: &mut Player,
        t: &mut Tally,
    ) -> Result<bool> {
        let mut played: Option<Instant> = None;
        let mut last_msg = Instant::now();
        let mut stdout = std::io::stdout().lock();
        let mut stop = std::pin::pin!(m2v_ros::runtime::shutdown_signal());
        loop {
            if let Some(p) = played {
                if t.all_in() && last_msg.elapsed() > Duration::from_millis(500) {
                    t.summary.complete = true;
                    break;
                }
                if p.elapsed().as_secs_f64() > args.timeout {
                    let s = &t.summary;
                    log::warn!(
                        "{} s after the bag ended: {} embeddings, {} labels, {} poses: stopping",
                        args.timeout,
                        s.embeddings,
                        s.segments,
                        s.joint_states
                    );
                    break;
                }
            }
            let got = tokio::select! {
                _ = &mut stop => {
                    log::warn!("interrupted");
                    break;
                }
                report = &mut *player, if played.is_none() => {
                    let report = report
                        .map_err(|source| SuiteError::Task {
                            what: "bag player",
                            source,
                        })?
                        .map_err(|source| SuiteError::Play {
                            bag: bag.display().to_string(),
                            source: Box::new(source),
                        })?;
                    log::debug!("played {:?}", report.published);
                    played = Some(Instant::now());
                    false
                }
                Some(((), m)) = self.img.recv() => { t.image(stamp_of(m, |i| i.header.stamp)); true }
                Some(((), m)) = self.cimg.recv() => { t.image(stamp_of(m, |i| i.header.stamp)); true }
                Some(((), m)) = self.emb.recv() => { t.embedding(m); true }
                Some((is_output, m)) = self.seg.recv() => { t.segment(is_output, m); true }
                Some(((), m)) = self.name.recv() => {
                    if let Incoming::Msg(d) = m {
                        t.summary.segment_names += 1;
                        if !args.no_echo {
                            let _ = writeln!(stdout, "data: {}\n---", d.msg.data);
                            let _ = stdout.flush();
                        }
                    }
                    true
                }
                Some(((), m)) = self.js.recv() => {
                    if matches!(m, Incoming::Msg(_)) {
                        t.summary.joint_states += 1;
                    }
                    true
                }
                _ = tokio::time::sleep(Duration::from_millis(100)) => false,
            };
            if got {
                last_msg = Instant::now();
            }
        }
        Ok(played.is_some())
    }
}

/// A delivered image's (stamp, arrival) in ns, by either transport.
fn stamp_of<M>(
    m: Incoming<M>,
    stamp: impl Fn(&M) -> motion2vec_msgs::builtin_interfaces::Time,
) -> Option<(u64, u64)> {
    match m {
        Incoming::Msg(d) => Some((stamp(&d.msg).to_nanos(), d.received_ns)),
        Incoming::Malformed(_) => None,
    }
}

/// What the monitor has seen: counts, arrival times by stamp, labels and ground truth.
#[derive(Default)]
struct Tally {
    summary: Summary,
    left_rx_ns: BTreeMap<u64, u64>,
    truth: BTreeMap<u64, String>,
    predicted: Vec<(u64, String)>,
    to_emb: Vec<f64>,
    to_seg: Vec<f64>,
    first_image: Option<Instant>,
    last_label: Option<Instant>,
}

impl Tally {
    /// Every embedding has its label, its name and its pose.
    fn all_in(&self) -> bool {
        let s = &self.summary;
        s.embeddings > 0
            && s.segments >= s.embeddings
            && s.joint_states >= s.embeddings
            && s.segment_names >= s.segments
    }

    /// A left image's (stamp, arrival) in ns.
    fn image(&mut self, m: Option<(u64, u64)>) {
        if let Some((stamp_ns, received_ns)) = m {
            self.first_image.get_or_insert_with(Instant::now);
            self.summary.left_images += 1;
            self.left_rx_ns.insert(stamp_ns, received_ns);
        }
    }

    fn embedding(&mut self, m: Incoming<Embedding>) {
        if let Incoming::Msg(d) = m {
            self.summary.embeddings += 1;
            if let Some(t) = self.left_rx_ns.get(&d.msg.header.stamp.to_nanos()) {
                self.to_emb
                    .push(d.received_ns.saturating_sub(*t) as f64 / 1e6);
            }
        }
    }

    fn segment(&mut self, is_output: bool, m: Incoming<Segment>) {
        let Incoming::Msg(d) = m else { return };
        let stamp = d.msg.header.stamp.to_nanos();
        if !is_output {
            self.truth.insert(stamp, d.msg.gesture);
            return;
        }
        self.summary.segments += 1;
        self.last_label = Some(Instant::now());
        if let Some(t) = self.left_rx_ns.get(&stamp) {
            self.to_seg
                .push(d.received_ns.saturating_sub(*t) as f64 / 1e6);
        }
        self.predicted.push((stamp, d.msg.gesture));
    }

    /// The summary: wall time, accuracy against the ground truth, latency percentiles.
    fn finish(mut self) -> Summary {
        let s = &mut self.summary;
        s.wall_s = match (self.first_image, self.last_label) {
            (Some(f), Some(l)) => l.saturating_duration_since(f).as_secs_f64(),
            _ => 0.0,
        };
        for (stamp, g) in &self.predicted {
            if let Some(t) = self.truth.get(stamp) {
                s.scored += 1;
                if t == g {
                    s.correct += 1;
                }
            }
        }
        s.accuracy = (s.scored > 0).then(|| s.correct as f64 / s.scored as f64);
        self.to_emb.sort_by(f64::total_cmp);
        self.to_seg.sort_by(f64::total_cmp);
        s.image_to_embedding_ms = [quantile(&self.to_emb, 0.5), quantile(&self.to_emb, 0.99)];
        s.image_to_segment_ms = [quantile(&self.to_seg, 0.5), quantile(&self.to_seg, 0.99)];
        self.summary
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use m2v_node_logic::intake::IntakeCounts;

    #[test]
    fn lost_labels_are_told_by_stage() {
        let mut s = Summary {
            complete: true,
            expected_labels: 10,
            segments: 6,
            joint_states: 6,
            segment_names: 6,
            bag_images: [10, 10],
            embedder: Some(EmbedderCounts {
                intake: IntakeCounts {
                    received: [9, 10],
                    malformed: [0, 1],
                    unpaired: [1, 0],
                    ..IntakeCounts::default()
                },
                dropped_by_queue: 1,
                embedded: 7,
                ..EmbedderCounts::default()
            }),
            ..Summary::default()
        };
        account(&mut s);
        assert!(!s.complete, "6 of 10 labels is not complete");
        let l = s.lost.clone().unwrap();
        assert_eq!((l.labels, l.not_received, l.unpaired), (4, [1, 0], [1, 0]));
        assert_eq!((l.dropped_by_queue, l.embedded_not_labelled), (1, 1));
        assert_eq!(
            l.stages(),
            "not received by the embedder 1 left + 0 right, malformed 0 left + 1 right, \
             unpaired 1 left + 0 right, dropped by the queue 1, embedded but not labelled 1"
        );
        assert!(
            s.report().contains("lost: 4 of 10 expected labels"),
            "{}",
            s.report()
        );
        // every label in: complete, nothing lost
        let mut s = Summary {
            complete: true,
            expected_labels: 10,
            segments: 10,
            ..Summary::default()
        };
        account(&mut s);
        assert!(s.complete && s.lost.is_none());
        // every label, but poses missing and no counts from the embedder
        let mut s = Summary {
            complete: false,
            expected_labels: 10,
            segments: 10,
            segment_names: 10,
            joint_states: 7,
            ..Summary::default()
        };
        account(&mut s);
        let stages = s.lost.map(|l| l.stages()).unwrap_or_default();
        assert_eq!(
            stages,
            "labels without a pose 3, the embedder's counts are unavailable (it did not stop cleanly: see its log)"
        );
    }
}
