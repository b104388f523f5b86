//! Publishers and subscriptions for any message type of the suite, chosen at
//! run time by ROS type name (what a bag's schema or `--topics` gives).

use crate::transport::{NodeError, topic_name};
use futures::StreamExt as _;
use motion2vec_msgs::RosMessage;
use ros2_client::{MessageTypeName, Node, Publisher, QosProfile, Subscription};

/// A received message, re-encoded as a CDR payload (header included).
#[derive(Debug, Clone)]
pub struct Received {
    /// Index of the subscription that got it.
    pub index: usize,
    /// The payload.
    pub cdr: Vec<u8>,
    /// Receive time (ns since the epoch).
    pub received_ns: u64,
    /// The publisher's source timestamp (ns), if the middleware gave one.
    pub source_ns: Option<u64>,
}

macro_rules! any_types {
    ($($variant:ident => $t:ty),* $(,)?) => {
        /// A publisher of one of the suite's message types.
        pub enum AnyPublisher {
            $(
                #[doc = concat!("`", stringify!($t), "`")]
                $variant(Publisher<$t>),
            )*
        }

        impl std::fmt::Debug for AnyPublisher {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.type_name())
            }
        }

        impl AnyPublisher {
            /// A publisher on `topic` for `type_name`; `Ok(None)` for a type the suite does not know.
            pub fn new(node: &mut Node, topic: &str, type_name: &str, qos: QosProfile) -> Result<Option<Self>, NodeError> {
                $(
                    if type_name == <$t>::TYPE_NAME {
                        let t = create_topic::<$t>(node, topic, &qos)?;
                        let p = node.create_publisher::<$t>(&t, Some(qos)).map_err(|e| create_err(topic, e))?;
                        return Ok(Some(AnyPublisher::$variant(p)));
                    }
                )*
                Ok(None)
            }

            /// The ROS type it publishes.
            pub fn type_name(&self) -> &'static str {
                match self { $(AnyPublisher::$variant(_) => <$t>::TYPE_NAME,)* }
            }

            /// Decodes a CDR payload as this publisher's type and publishes it.
            pub async fn publish_cdr(&self, topic: &str, cdr: &[u8]) -> Result<(), NodeError> {
                let err = |detail: String| NodeError::Publish { topic: topic.to_owned(), detail };
                match self {
                    $(AnyPublisher::$variant(p) => {
                        let m = <$t>::decode_cdr(cdr).map_err(|e| err(e.to_string()))?;
                        p.async_publish(m).await.map_err(|e| err(format!("{e:?}")))
                    })*
                }
            }

            /// Number of matched subscriptions.
            pub fn subscription_count(&self, node: &Node) -> usize {
                match self { $(AnyPublisher::$variant(p) => p.get_subscription_count(node),)* }
            }
        }

        /// Subscribes to `topic` as `type_name` and forwards every message, re-encoded
        /// as CDR, to `tx` until the channel closes. A message that cannot be
        /// re-encoded is logged, counted in the log, and skipped.
        pub fn spawn_forwarder(
            node: &mut Node,
            index: usize,
            topic: &str,
            type_name: &str,
            qos: QosProfile,
            tx: tokio::sync::mpsc::Sender<Received>,
        ) -> Result<tokio::task::JoinHandle<()>, NodeError> {
            $(
                if type_name == <$t>::TYPE_NAME {
                    let t = create_topic::<$t>(node, topic, &qos)?;
                    let sub: Subscription<$t> = node.create_subscription(&t, Some(qos)).map_err(|e| create_err(topic, e))?;
                    let topic = topic.to_owned();
                    return Ok(tokio::spawn(async move { forward(sub, index, topic, tx).await }));
                }
            )*
            Err(NodeError::UnknownType { topic: topic.to_owned(), type_name: type_name.to_owned() })
        }
    };
}

motion2vec_msgs::with_message_types!(any_types);

/// The error of creating an endpoint on `topic`.
pub(crate) fn create_err(topic: &str, e: impl std::fmt::Debug) -> NodeError {
    NodeError::Create {
        what: format!("endpoint on {topic}"),
        detail: format!("{e:?}"),
    }
}

/// The DDS topic of `M` on ROS topic `topic` (`rt/...`, `pkg::msg::dds_::Type_`).
pub(crate) fn create_topic<M: RosMessage>(
    node: &Node,
    topic: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, NodeError> {
    node.create_topic(
        &topic_name(topic)?,
        MessageTypeName::new(M::PACKAGE, M::NAME),
        qos,
    )
    .map_err(|e| create_err(topic, e))
}

async fn forward<M: RosMessage + 'static>(
    sub: Subscription<M>,
    index: usize,
    topic: String,
    tx: tokio::sync::mpsc::Sender<Received>,
) {
    let mut stream = std::pin::pin!(sub.async_stream());
    let mut bad = 0u64;
    while let Some(item) = stream.next().await {
        match item {
            Ok((msg, info)) => {
                let cdr = match msg.encode_cdr() {
                    Ok(c) => c,
                    Err(e) => {
                        bad += 1;
                        log::warn!("{topic}: message {bad} skipped: {e}");
                        continue;
                    }
                };
                let source_ns = info
                    .source_timestamp()
                    .and_then(|t| u64::try_from(t.to_nanos()).ok());
                let r = Received {
                    index,
                    cdr,
                    received_ns: crate::transport::now_ns(),
                    source_ns,
                };
                if tx.send(r).await.is_err() {
                    return;
                }
            }
            Err(e) => {
                bad += 1;
                log::warn!("{topic}: malformed sample {bad} skipped: {e:?}");
            }
        }
    }
}

/// A serialised message body passed through untouched: the CDR bytes after the 4-byte
/// encapsulation header, written back byte for byte (a CDR tuple of `u8` has neither
/// length nor padding), so `m2v bag play` carries any type whose schema the bag holds,
/// as `ros2 bag play` does.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawCdr(pub Vec<u8>);

impl serde::Serialize for RawCdr {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple as _;
        let mut t = s.serialize_tuple(self.0.len())?;
        for b in &self.0 {
            t.serialize_element(b)?;
        }
        t.end()
    }
}

/// A publisher of [`RawCdr`] bodies under any ROS type name.
pub struct RawPublisher {
    type_name: String,
    publisher: Publisher<RawCdr>,
}

impl std::fmt::Debug for RawPublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RawPublisher({})", self.type_name)
    }
}

impl RawPublisher {
    /// A publisher on `topic` for `type_name` (`pkg/msg/Type`).
    pub fn new(
        node: &mut Node,
        topic: &str,
        type_name: &str,
        qos: QosProfile,
    ) -> Result<Self, NodeError> {
        let (pkg, name) = split_type(topic, type_name)?;
        let t = node
            .create_topic(&topic_name(topic)?, MessageTypeName::new(&pkg, &name), &qos)
            .map_err(|e| create_err(topic, e))?;
        let publisher = node
            .create_publisher::<RawCdr>(&t, Some(qos))
            .map_err(|e| create_err(topic, e))?;
        Ok(Self {
            type_name: type_name.to_owned(),
            publisher,
        })
    }

    /// Publishes a bag's CDR payload (encapsulation header included) as it is. Only
    /// little-endian CDR is passed through (the middleware writes its own header).
    pub async fn publish_cdr(&self, topic: &str, cdr: &[u8]) -> Result<(), NodeError> {
        let err = |detail: String| NodeError::Publish {
            topic: topic.to_owned(),
            detail,
        };
        match cdr.get(..4) {
            Some([0, 1, _, _]) => {}
            Some(h) => {
                return Err(err(format!(
                    "CDR encapsulation {h:02x?}: only little-endian CDR (00 01) is passed through"
                )));
            }
            None => {
                return Err(err(format!(
                    "payload of {} bytes has no CDR header",
                    cdr.len()
                )));
            }
        }
        self.publisher
            .async_publish(RawCdr(cdr[4..].to_vec()))
            .await
            .map_err(|e| err(format!("{e:?}")))
    }

    /// Matched subscriptions.
    pub fn subscription_count(&self, node: &Node) -> usize {
        self.publisher.get_subscription_count(node)
    }
}

/// A received sample exactly as the writer serialised it: the bytes after the 4-byte
/// encapsulation header, and whether they are big-endian CDR.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawSample {
    /// The serialised body.
    pub body: Vec<u8>,
    /// Big-endian (`00 00`) rather than little-endian (`00 01`) CDR.
    pub big_endian: bool,
}

impl RawSample {
    /// The payload as a bag stores it: the encapsulation header, then the body.
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.body.len() + 4);
        out.extend_from_slice(&[0, u8::from(!self.big_endian), 0, 0]);
        out.extend_from_slice(&self.body);
        out
    }
}

mod raw_adapter {
    use super::RawSample;
    use ros2_client::dds::rustdds::RepresentationIdentifier as Rep;
    use ros2_client::dds::rustdds::no_key::{Decode, DefaultDecoder, DeserializerAdapter};

    /// Deserialises nothing: keeps the sample's bytes.
    pub struct RawAdapter;

    const ENCODINGS: [Rep; 2] = [Rep::CDR_LE, Rep::CDR_BE];

    impl DeserializerAdapter<RawSample> for RawAdapter {
        type Error = std::convert::Infallible;
        type Decoded = RawSample;
        fn supported_encodings() -> &'static [Rep] {
            &ENCODINGS
        }
        fn transform_decoded(decoded: RawSample) -> RawSample {
            decoded
        }
    }

    #[derive(Clone)]
    pub struct RawDecoder;

    impl<'de> Decode<'de, RawSample> for RawDecoder {
        type Error = std::convert::Infallible;
        fn decode_bytes(self, bytes: &'de [u8], encoding: Rep) -> Result<RawSample, Self::Error> {
            Ok(RawSample {
                body: bytes.to_vec(),
                big_endian: encoding == Rep::CDR_BE,
            })
        }
    }

    impl DefaultDecoder<RawSample> for RawAdapter {
        type Decoder = RawDecoder;
        const DECODER: RawDecoder = RawDecoder;
    }
}

/// `pkg/msg/Type` as `(pkg, Type)`.
fn split_type(topic: &str, type_name: &str) -> Result<(String, String), NodeError> {
    let mut parts = type_name.split('/');
    match (parts.next(), parts.next(), parts.next(), parts.next()) {
        (Some(pkg), Some("msg"), Some(name), None) if !pkg.is_empty() && !name.is_empty() => {
            Ok((pkg.to_owned(), name.to_owned()))
        }
        _ => Err(NodeError::UnknownType {
            topic: topic.to_owned(),
            type_name: type_name.to_owned(),
        }),
    }
}

/// The ROS type of a DDS type name (`pkg::msg::dds_::Type_` -> `pkg/msg/Type`), as the
/// DDS graph announces ROS 2 topics.
pub fn ros_type_of_dds(dds_type: &str) -> Option<String> {
    let (pkg, rest) = dds_type.split_once("::msg::dds_::")?;
    let name = rest.strip_suffix('_')?;
    (!pkg.is_empty() && !name.is_empty() && !name.contains("::"))
        .then(|| format!("{pkg}/msg/{name}"))
}

/// The ROS type of `topic` as the DDS graph announces it, if a participant has.
pub fn discovered_type(ctx: &ros2_client::Context, topic: &str) -> Option<String> {
    let dds_name = format!("rt{topic}");
    ctx.discovered_topics()
        .into_iter()
        .find(|t| t.name == dds_name)
        .and_then(|t| ros_type_of_dds(&t.type_name))
}

/// Subscribes to `topic` as `type_name` (any type, defined by us or not) and forwards
/// every sample's bytes untouched, encapsulation header included, to `tx` until the
/// channel closes: what `ros2 bag record` stores.
pub fn spawn_raw_forwarder(
    ctx: &ros2_client::Context,
    node: &Node,
    index: usize,
    topic: &str,
    type_name: &str,
    qos: QosProfile,
    tx: tokio::sync::mpsc::Sender<Received>,
) -> Result<tokio::task::JoinHandle<()>, NodeError> {
    let (pkg, name) = split_type(topic, type_name)?;
    let t = node
        .create_topic(&topic_name(topic)?, MessageTypeName::new(&pkg, &name), &qos)
        .map_err(|e| create_err(topic, e))?;
    let policies = ros2_client::dds::rustdds::QosPolicies::from(qos);
    let subscriber = ctx
        .domain_participant()
        .create_subscriber(&policies)
        .map_err(|e| create_err(topic, e))?;
    let reader = subscriber
        .create_simple_datareader_no_key::<RawSample, raw_adapter::RawAdapter>(&t, Some(policies))
        .map_err(|e| create_err(topic, e))?;
    let topic = topic.to_owned();
    Ok(tokio::spawn(async move {
        // the subscriber must live as long as its reader
        let _subscriber = subscriber;
        let mut stream = std::pin::pin!(reader.as_async_stream());
        let mut bad = 0u64;
        while let Some(item) = stream.next().await {
            match item {
                Ok(dcc) => {
                    let source_ns = dcc
                        .source_timestamp()
                        .and_then(|t| ros2_client::ROSTime::try_from(t).ok())
                        .and_then(|t| u64::try_from(t.to_nanos()).ok());
                    let r = Received {
                        index,
                        cdr: dcc.sample.to_cdr(),
                        received_ns: crate::transport::now_ns(),
                        source_ns,
                    };
                    if tx.send(r).await.is_err() {
                        return;
                    }
                }
                Err(e) => {
                    bad += 1;
                    log::warn!("{topic}: sample {bad} skipped: {e:?}");
                }
            }
        }
    }))
}
