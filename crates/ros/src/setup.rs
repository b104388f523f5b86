//! What every node binary does first: parse the ROS arguments, resolve and validate the
//! parameters, join the DDS domain, create the node (parameter services, `/rosout`) and
//! the per-topic QoS; and a logger that writes both to stderr and to `/rosout`.

use crate::params::{ParamError, ParamSpec, ParamValue, Params, Range};
use crate::qos::TopicQos;
use crate::rosargs::{ArgError, RosArgs};
use crate::transport::{self, DdsConfig, NodeError};
use ros2_client::{Context, Node, NodeName, NodeOptions};

/// Why a node could not start.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The command line.
    #[error(transparent)]
    Args(#[from] ArgError),
    /// A parameter.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// DDS.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// The environment (`ROS_DOMAIN_ID`, ...).
    #[error("environment variable {var}: {detail}")]
    Env {
        /// The variable.
        var: &'static str,
        /// Why.
        detail: String,
    },
    /// The `model` parameter is empty and no shipped model is found.
    #[error(
        "no model: the model parameter is empty and no shipped model was found{why}; pass `--ros-args -p model:=DIR`"
    )]
    NoModel {
        /// Why no checkout was found (` (...)`, or empty).
        why: String,
    },
    /// `--help` was asked: the text to print.
    #[error("{0}")]
    Help(String),
}

/// The DDS configuration from the environment: `ROS_DOMAIN_ID` (0..=232, default 0) and
/// `ROS_AUTOMATIC_DISCOVERY_RANGE` (`LOCALHOST`, the default here, keeps every packet on
/// loopback; `SUBNET` or `SYSTEM_DEFAULT` use every interface).
pub fn dds_from_env() -> Result<DdsConfig, SetupError> {
    let domain_id = match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| SetupError::Env {
                var: "ROS_DOMAIN_ID",
                detail: format!("{s:?} is not a domain id in 0..=232"),
            })?,
        _ => 0,
    };
    let loopback_only = match std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").as_deref() {
        Err(_) | Ok("") | Ok("LOCALHOST") => true,
        Ok("SUBNET") | Ok("SYSTEM_DEFAULT") => false,
        Ok(o) => {
            return Err(SetupError::Env {
                var: "ROS_AUTOMATIC_DISCOVERY_RANGE",
                detail: format!("{o:?}: use LOCALHOST, SUBNET or SYSTEM_DEFAULT"),
            });
        }
    };
    Ok(DdsConfig {
        domain_id,
        loopback_only,
    })
}

/// Direction of an endpoint, for its QoS-override parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// A publisher.
    Publisher,
    /// A subscription.
    Subscription,
}

impl Direction {
    fn key(self) -> &'static str {
        match self {
            Self::Publisher => "publisher",
            Self::Subscription => "subscription",
        }
    }
}

/// The name of one QoS-override parameter, as rclcpp spells it
/// (`qos_overrides./topic.publisher.depth`).
fn qos_param(topic: &str, dir: Direction, leaf: &str) -> String {
    format!("qos_overrides.{topic}.{}.{leaf}", dir.key())
}

/// The QoS-override parameters of one endpoint (`qos_overrides./topic.publisher.*`), with
/// `default` as their defaults.
pub fn qos_specs(topic: &str, dir: Direction, default: TopicQos) -> Vec<ParamSpec> {
    let p = |leaf: &str| qos_param(topic, dir, leaf);
    let (reliability, durability, history, depth) = default.override_values();
    vec![
        ParamSpec::new(
            &p("reliability"),
            ParamValue::String(reliability.into()),
            Range::Choice(vec!["reliable", "best_effort"]),
            "QoS reliability",
        ),
        ParamSpec::new(
            &p("durability"),
            ParamValue::String(durability.into()),
            Range::Choice(vec!["volatile", "transient_local"]),
            "QoS durability",
        ),
        ParamSpec::new(
            &p("history"),
            ParamValue::String(history.into()),
            Range::Choice(vec!["keep_last", "keep_all"]),
            "QoS history",
        ),
        ParamSpec::new(
            &p("depth"),
            ParamValue::Integer(depth),
            Range::Integer {
                min: 1,
                max: 10_000,
            },
            "QoS depth (keep_last)",
        ),
    ]
}

/// A running node: DDS context, the ros2-client node, its parameters and names.
pub struct NodeSetup {
    /// The DDS context (keep it alive as long as the node).
    pub ctx: Context,
    /// The node.
    pub node: Node,
    /// The validated parameters at start.
    pub params: Params,
    /// The command line.
    pub args: RosArgs,
    /// `/ns/name`.
    pub full_name: String,
    /// The namespace.
    pub namespace: String,
    /// Logging to stderr and `/rosout`.
    pub log: NodeLog,
    /// The subscriptions' DDS topics and requested QoS, which the QoS watch checks
    /// discovered writers against (started with the first subscription).
    watched: std::sync::Arc<std::sync::Mutex<Vec<(String, TopicQos)>>>,
}

impl std::fmt::Debug for NodeSetup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "NodeSetup({})", self.full_name)
    }
}

impl NodeSetup {
    /// Parses `argv` (after the program name), resolves the parameters (declared by
    /// `specs`) and creates node `default_name` in namespace `/motion2vec` unless
    /// remapped. `about` is the `--help` text's first lines.
    pub fn start(
        default_name: &str,
        about: &str,
        specs: Vec<ParamSpec>,
        argv: Vec<String>,
    ) -> Result<Self, SetupError> {
        let args = RosArgs::parse(argv)?;
        let namespace = args
            .namespace
            .clone()
            .unwrap_or_else(|| "/motion2vec".into());
        let name = args
            .node_name
            .clone()
            .unwrap_or_else(|| default_name.to_owned());
        let full_name = format!("{}/{name}", namespace.trim_end_matches('/'));
        if args.other.iter().any(|a| a == "--params-template") {
            return Err(SetupError::Help(
                Params::defaults(specs).params_file(&full_name),
            ));
        }
        if args.other.iter().any(|a| a == "--help" || a == "-h") {
            let p = Params::defaults(specs);
            return Err(SetupError::Help(format!(
                "{about}\n\nUsage: {default_name} [--params-template] [--ros-args [-p NAME:=VALUE]... [--params-file FILE]... [-r FROM:=TO]... [-r __ns:=/NS] [-r __node:=NAME] [--log-level LEVEL]]\n\nParameters (default [range]):\n{}\n\nEnvironment: ROS_DOMAIN_ID (0..=232), ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST by default: loopback only; SUBNET: every interface).",
                p.describe()
            )));
        }
        if let Some(a) = args.other.first() {
            return Err(ArgError {
                arg: a.clone(),
                detail: "not a ROS argument: put parameters after --ros-args as -p NAME:=VALUE (see --help)".into(),
            }
            .into());
        }
        if let Some(level) = &args.log_level {
            log::set_max_level(match level.as_str() {
                "debug" => log::LevelFilter::Debug,
                "info" => log::LevelFilter::Info,
                "warn" => log::LevelFilter::Warn,
                _ => log::LevelFilter::Error,
            });
        }
        let params = Params::resolve(specs, &args.params_files, &args.params, &full_name)?;
        let dds = dds_from_env()?;
        let ctx = transport::context(&dds)?;
        let started = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let mut opts = NodeOptions::new()
            .enable_rosout(!args.rosout_disabled)
            .start_parameter_services(true)
            .parameter_validator(Box::new(params.validator(started.clone())))
            .parameter_describer(Box::new(params.describer()));
        for s in params.specs() {
            if let Some(v) = params.get(&s.name) {
                opts = opts.declare_parameter(&s.name, v.to_ros());
            }
        }
        let node_name = NodeName::new(&namespace, &name).map_err(|e| NodeError::Create {
            what: format!("node {full_name}"),
            detail: format!("{e:?}"),
        })?;
        let node = ctx
            .new_node(node_name, opts)
            .map_err(|e| NodeError::Create {
                what: format!("node {full_name}"),
                detail: e.to_string(),
            })?;
        started.store(true, std::sync::atomic::Ordering::SeqCst);
        let log = NodeLog {
            handle: std::sync::Arc::new(node.logging_handle()),
            name: full_name.clone(),
        };
        log.info(&format!(
            "{full_name} on ROS_DOMAIN_ID {} ({}), parameters:\n{}",
            dds.domain_id,
            if dds.loopback_only {
                "loopback only"
            } else {
                "every interface"
            },
            params.describe()
        ));
        Ok(Self {
            ctx,
            node,
            params,
            args,
            full_name,
            namespace,
            log,
            watched: Default::default(),
        })
    }

    /// A topic after remapping.
    pub fn topic(&self, topic: &str) -> String {
        self.args.resolve_topic(topic, &self.namespace)
    }

    /// The QoS of an endpoint from its override parameters (declared with [`qos_specs`]).
    pub fn qos(&self, topic: &str, dir: Direction) -> Result<TopicQos, SetupError> {
        let p = |leaf: &str| qos_param(topic, dir, leaf);
        let get = |leaf: &str| self.params.get(&p(leaf)).cloned();
        let s = |v: Option<ParamValue>| match v {
            Some(ParamValue::String(s)) => Some(s),
            _ => None,
        };
        let depth = match get("depth") {
            Some(ParamValue::Integer(d)) => Some(d),
            _ => None,
        };
        TopicQos::default()
            .with_overrides(
                s(get("reliability")).as_deref(),
                s(get("durability")).as_deref(),
                s(get("history")).as_deref(),
                depth,
            )
            .map_err(|e| {
                ParamError {
                    source_name: p(""),
                    detail: e.to_string(),
                }
                .into()
            })
    }

    /// A publisher on `topic` (after remapping) with its QoS-override parameters.
    pub fn publisher<M>(
        &mut self,
        topic: &str,
    ) -> Result<crate::typed::TypedPublisher<M>, SetupError>
    where
        M: motion2vec_msgs::RosMessage + serde::Serialize + std::fmt::Debug + 'static,
    {
        let qos = self.qos(topic, Direction::Publisher)?;
        let name = self.topic(topic);
        Ok(crate::typed::TypedPublisher::new(
            &mut self.node,
            &name,
            &qos,
        )?)
    }

    /// A subscription on `topic` (after remapping) with its QoS-override parameters,
    /// forwarding to `tx` tagged with `tag`.
    pub fn subscribe<M, T>(
        &mut self,
        topic: &str,
        tag: T,
        tx: tokio::sync::mpsc::Sender<(T, crate::typed::Incoming<M>)>,
    ) -> Result<tokio::task::JoinHandle<()>, SetupError>
    where
        M: motion2vec_msgs::RosMessage + serde::de::DeserializeOwned + Send + Sync + 'static,
        T: Clone + Send + 'static,
    {
        let qos = self.qos(topic, Direction::Subscription)?;
        let name = self.topic(topic);
        self.watch_qos(&name, qos);
        Ok(crate::typed::subscribe(
            &mut self.node,
            &name,
            &qos,
            tag,
            tx,
        )?)
    }

    /// Adds a subscription to the QoS watch, starting the watch with the first one: every
    /// second it compares the writers that discovery found on the watched topics with what
    /// the subscription requests, and logs each writer that can never match once, naming
    /// the topic and the policy (DDS itself drops such a pair silently on this side).
    fn watch_qos(&self, topic: &str, qos: TopicQos) {
        let first = {
            let mut w = self
                .watched
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            w.push((format!("rt{topic}"), qos));
            w.len() == 1
        };
        if !first {
            return;
        }
        let watched = self.watched.clone();
        let dp = self.ctx.domain_participant();
        let log = self.log.clone();
        tokio::spawn(async move {
            let mut told = std::collections::BTreeSet::new();
            loop {
                tokio::time::sleep(std::time::Duration::from_secs(1)).await;
                let watched = watched
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .clone();
                for w in dp.discovered_writers() {
                    let p = &w.publication_topic_data;
                    let Some((_, requested)) = watched.iter().find(|(t, _)| *t == p.topic_name)
                    else {
                        continue;
                    };
                    let offered = crate::qos::OfferedQos::from_discovered(&w);
                    if let Some(why) = requested.incompatible_with_offered(&offered)
                        && told.insert(p.key)
                    {
                        let topic = p.topic_name.strip_prefix("rt").unwrap_or(&p.topic_name);
                        log.warn(&format!(
                            "topic {topic}: a publisher offers {} {} but this subscription requests {}: DDS never matches them, so nothing from it is received (set qos_overrides.{topic}.subscription.{}:={})",
                            why.policy,
                            why.offered,
                            why.requested,
                            why.policy.to_lowercase(),
                            why.offered.to_lowercase(),
                        ));
                    }
                }
            }
        });
    }

    /// The current value of a parameter, as set through the parameter services (or at start).
    pub fn current(&self, name: &str) -> Option<ParamValue> {
        self.node
            .get_parameter(name)
            .as_ref()
            .and_then(ParamValue::from_ros)
    }
}

/// Logs to stderr (the `log` crate) and to `/rosout`.
#[derive(Clone)]
pub struct NodeLog {
    handle: std::sync::Arc<ros2_client::NodeLoggingHandle>,
    name: String,
}

impl std::fmt::Debug for NodeLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "NodeLog({})", self.name)
    }
}

impl NodeLog {
    fn emit(&self, level: log::Level, msg: &str) {
        use ros2_client::log::LogLevel;
        log::log!(level, "[{}] {msg}", self.name);
        let l = match level {
            log::Level::Error => LogLevel::Error,
            log::Level::Warn => LogLevel::Warn,
            log::Level::Info => LogLevel::Info,
            _ => LogLevel::Debug,
        };
        if log::log_enabled!(level) {
            ros2_client::rosout!(*self.handle, l, "{msg}");
        }
    }
    /// Info.
    pub fn info(&self, msg: &str) {
        self.emit(log::Level::Info, msg);
    }
    /// Warning.
    pub fn warn(&self, msg: &str) {
        self.emit(log::Level::Warn, msg);
    }
    /// Error.
    pub fn error(&self, msg: &str) {
        self.emit(log::Level::Error, msg);
    }
}

/// Counts faults by cause and logs the first of each cause (then every 1000th), so a
/// flood of bad input is visible without flooding the log.
#[derive(Debug, Default, Clone)]
pub struct Faults {
    counts: std::collections::BTreeMap<String, u64>,
}

impl Faults {
    /// Records one fault of `cause` (`detail` is logged the first time).
    pub fn record(&mut self, log: &NodeLog, cause: &str, detail: &str) {
        let n = self.counts.entry(cause.to_owned()).or_default();
        *n += 1;
        if *n == 1 || n.is_multiple_of(1000) {
            log.warn(&format!("{cause} (#{n}, counted and dropped): {detail}"));
        }
    }

    /// The message of an incoming sample, or `None` for a sample that did not decode,
    /// which is counted as an "undecodable sample" of `topic` (and logged the first time).
    pub fn delivered<M>(
        &mut self,
        log: &NodeLog,
        topic: &str,
        incoming: crate::typed::Incoming<M>,
    ) -> Option<crate::typed::Delivered<M>> {
        match incoming {
            crate::typed::Incoming::Msg(d) => Some(d),
            crate::typed::Incoming::Malformed(e) => {
                self.record(log, "undecodable sample", &format!("{topic}: {e}"));
                None
            }
        }
    }

    /// Total.
    pub fn total(&self) -> u64 {
        self.counts.values().sum()
    }

    /// Per cause.
    pub fn counts(&self) -> &std::collections::BTreeMap<String, u64> {
        &self.counts
    }

    /// `cause n, cause n` (or `none`).
    pub fn summary(&self) -> String {
        if self.counts.is_empty() {
            return "none".into();
        }
        self.counts
            .iter()
            .map(|(c, n)| format!("{c} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The `main` of a node binary: logging, the ROS arguments, the runtime, `serve`, and
/// the exit status (0 after a clean shutdown, 2 with a message on a bad start).
pub fn node_main<F, Fut, E>(
    default_name: &str,
    about: &str,
    specs: Vec<ParamSpec>,
    serve: F,
) -> std::process::ExitCode
where
    F: FnOnce(NodeSetup) -> Fut,
    Fut: std::future::Future<Output = Result<(), E>>,
    E: std::fmt::Display,
{
    let argv: Vec<String> = std::env::args().skip(1).collect();
    // `m2v suite` asks each node which sources it was built from before starting it
    if argv.first().map(String::as_str) == Some(m2v_home::BUILD_ID_FLAG) {
        println!("{}", m2v_home::BUILD_ID);
        return std::process::ExitCode::SUCCESS;
    }
    crate::runtime::init_logging();
    let rt = match crate::runtime::runtime() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("{default_name}: cannot start the runtime: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    // the DDS participant spawns its threads inside the runtime's context
    let setup = {
        let _guard = rt.enter();
        NodeSetup::start(default_name, about, specs, argv)
    };
    let setup = match setup {
        Ok(s) => s,
        Err(SetupError::Help(text)) => {
            // `--help | head` closes the pipe early: not a fault
            use std::io::Write as _;
            let _ = writeln!(std::io::stdout(), "{text}");
            return std::process::ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("{default_name}: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    match rt.block_on(serve(setup)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{default_name}: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

/// The `model` parameter every node declares.
pub fn model_spec() -> ParamSpec {
    ParamSpec::new(
        "model",
        ParamValue::String(default_model_dir()),
        Range::Any,
        "model directory (model.toml + safetensors parts, as `m2v train` writes it)",
    )
}

/// The shipped model (`models/suturing-quick`) of the checkout found at run time
/// (`m2v_home`: the executable's checkout, `M2V_HOME`, the working directory's), or `""`
/// when there is none: [`model_dir`] then says what to pass.
pub fn default_model_dir() -> String {
    m2v_home::Home::find()
        .map(|h| h.shipped_model().display().to_string())
        .unwrap_or_default()
}

/// The `model` parameter as a directory, or an error that says what to pass.
pub fn model_dir(p: &crate::params::Params) -> Result<std::path::PathBuf, SetupError> {
    let m = p.str("model");
    if m.is_empty() {
        let why = m2v_home::Home::find()
            .err()
            .map_or_else(String::new, |e| format!(" ({e})"));
        return Err(SetupError::NoModel { why });
    }
    Ok(std::path::PathBuf::from(m))
}
