//! DDS contexts and nodes, topic names.

use ros2_client::{Context, Name, Node, NodeName, NodeOptions, QosProfile};
use std::net::{IpAddr, Ipv4Addr};

/// Errors of the transport layer, naming the topic or node.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NodeError {
    /// A DDS entity could not be created.
    #[error("{what}: {detail}")]
    Create {
        /// The participant, node, topic or endpoint.
        what: String,
        /// The middleware's message.
        detail: String,
    },
    /// A topic name is not a valid ROS 2 name.
    #[error("topic {topic:?}: {detail}")]
    BadTopic {
        /// The name given.
        topic: String,
        /// Why.
        detail: String,
    },
    /// A message type is not one the suite knows.
    #[error(
        "topic {topic}: type {type_name:?} is not a message type of the suite (see `m2v msgs list`)"
    )]
    UnknownType {
        /// The topic.
        topic: String,
        /// The type.
        type_name: String,
    },
    /// A bag could not be read or written.
    #[error(transparent)]
    Bag(#[from] m2v_bag::BagError),
    /// A message the node cannot use (counted and dropped by the node).
    #[error("{what}: {detail}")]
    Input {
        /// The message or field.
        what: String,
        /// Why.
        detail: String,
    },
    /// Publishing failed.
    #[error("topic {topic}: {detail}")]
    Publish {
        /// The topic.
        topic: String,
        /// Why.
        detail: String,
    },
}

/// How to join the DDS domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DdsConfig {
    /// ROS_DOMAIN_ID.
    pub domain_id: u16,
    /// Use only the loopback interface (the default: traffic never leaves the host).
    pub loopback_only: bool,
}

impl Default for DdsConfig {
    fn default() -> Self {
        let domain_id = std::env::var("ROS_DOMAIN_ID")
            .ok()
            .and_then(|d| d.parse().ok())
            .unwrap_or(0);
        Self {
            domain_id,
            loopback_only: true,
        }
    }
}

/// A ros2-client context for the configured domain and interfaces.
pub fn context(cfg: &DdsConfig) -> Result<Context, NodeError> {
    let create = |e: &dyn std::fmt::Display| NodeError::Create {
        what: format!("DDS participant (domain {})", cfg.domain_id),
        detail: e.to_string(),
    };
    // RTPS ports are 7400 + 250 * domain + ...: beyond 232 they overflow u16 (and RustDDS panics)
    if cfg.domain_id > 232 {
        return Err(create(&format!(
            "domain id {} is out of range 0..=232",
            cfg.domain_id
        )));
    }
    let mut builder = ros2_client::dds::rustdds::DomainParticipantBuilder::new(cfg.domain_id);
    if cfg.loopback_only {
        builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let dp = builder.build().map_err(|e| create(&e))?;
    Context::from_domain_participant(dp).map_err(|e| create(&e))
}

/// A node named `{base}_{pid}` in namespace `/motion2vec` (unique per process).
pub fn node(ctx: &Context, base: &str) -> Result<Node, NodeError> {
    let name = format!("{base}_{}", std::process::id());
    let node_name = NodeName::new("/motion2vec", &name).map_err(|e| NodeError::Create {
        what: format!("node {name}"),
        detail: format!("{e:?}"),
    })?;
    ctx.new_node(node_name, NodeOptions::new().enable_rosout(true))
        .map_err(|e| NodeError::Create {
            what: format!("node {name}"),
            detail: e.to_string(),
        })
}

/// Splits `/stereo/left/image_raw` into namespace `/stereo/left` and name `image_raw`.
pub fn topic_name(topic: &str) -> Result<Name, NodeError> {
    let bad = |detail: &str| NodeError::BadTopic {
        topic: topic.to_owned(),
        detail: detail.to_owned(),
    };
    let t = topic
        .strip_prefix('/')
        .ok_or_else(|| bad("must be absolute (start with /)"))?;
    let (ns, base) = match t.rsplit_once('/') {
        Some((ns, base)) => (format!("/{ns}"), base),
        None => ("/".to_owned(), t),
    };
    Name::new(&ns, base).map_err(|e| bad(&format!("{e:?}")))
}

/// The suite's stream profile: reliable, volatile, keep last 10.
pub fn stream_qos() -> QosProfile {
    crate::qos::TopicQos::default().to_ros()
}

/// Nanoseconds since the epoch, now.
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// Runs the node's spinner (discovery, graph and status events) on the tokio runtime.
pub fn spawn_spinner(node: &mut Node) -> Result<tokio::task::JoinHandle<()>, NodeError> {
    let spinner = node.spinner().map_err(|e| NodeError::Create {
        what: "spinner".into(),
        detail: format!("{e:?}"),
    })?;
    Ok(tokio::spawn(async move {
        if let Err(e) = spinner.spin().await {
            log::warn!("spinner stopped: {e:?}");
        }
    }))
}
