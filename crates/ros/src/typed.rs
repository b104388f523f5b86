//! Typed publishers and subscriptions: messages go to and come from DDS as our serde
//! structs, decoded once (no CDR round trip in between).

use crate::any::{create_err, create_topic};
use crate::qos::TopicQos;
use crate::transport::NodeError;
use futures::StreamExt as _;
use motion2vec_msgs::RosMessage;
use ros2_client::{Node, Publisher};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A received message with its arrival time.
#[derive(Debug, Clone)]
pub struct Delivered<M> {
    /// The message.
    pub msg: M,
    /// When it arrived here (ns since the epoch).
    pub received_ns: u64,
    /// The publisher's source timestamp (ns), if the middleware gave one.
    pub source_ns: Option<u64>,
}

/// What a subscription task sends on: a message, or a sample that did not decode.
#[derive(Debug, Clone)]
pub enum Incoming<M> {
    /// A message.
    Msg(Delivered<M>),
    /// A malformed sample: the middleware's reason.
    Malformed(String),
}

/// A publisher of `M` on one topic.
pub struct TypedPublisher<M: RosMessage> {
    topic: String,
    publisher: Publisher<M>,
}

impl<M: RosMessage> std::fmt::Debug for TypedPublisher<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "TypedPublisher({} on {})", M::TYPE_NAME, self.topic)
    }
}

impl<M: RosMessage + Serialize + std::fmt::Debug + 'static> TypedPublisher<M> {
    /// A publisher on `topic` with `qos`.
    pub fn new(node: &mut Node, topic: &str, qos: &TopicQos) -> Result<Self, NodeError> {
        let t = create_topic::<M>(node, topic, &qos.to_ros())?;
        let publisher = node
            .create_publisher::<M>(&t, Some(qos.to_ros()))
            .map_err(|e| create_err(topic, e))?;
        Ok(Self {
            topic: topic.to_owned(),
            publisher,
        })
    }

    /// The topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Publishes one message (blocking only when the writer's reliable history is full).
    pub fn publish(&self, msg: M) -> Result<(), NodeError> {
        self.publisher.publish(msg).map_err(|e| NodeError::Publish {
            topic: self.topic.clone(),
            detail: format!("{e:?}"),
        })
    }

    /// Publishes one message, awaiting room in the writer's history.
    pub async fn publish_async(&self, msg: M) -> Result<(), NodeError> {
        self.publisher
            .async_publish(msg)
            .await
            .map_err(|e| NodeError::Publish {
                topic: self.topic.clone(),
                detail: format!("{e:?}"),
            })
    }

    /// Matched subscriptions.
    pub fn subscription_count(&self, node: &Node) -> usize {
        self.publisher.get_subscription_count(node)
    }
}

/// Subscribes `M` on `topic` and forwards every sample to `tx`, tagged with `tag`,
/// until the channel closes. Malformed samples are forwarded as
/// [`Incoming::Malformed`] so that the node counts and logs them.
pub fn subscribe<M, T>(
    node: &mut Node,
    topic: &str,
    qos: &TopicQos,
    tag: T,
    tx: tokio::sync::mpsc::Sender<(T, Incoming<M>)>,
) -> Result<tokio::task::JoinHandle<()>, NodeError>
where
    M: RosMessage + DeserializeOwned + Send + Sync + 'static,
    T: Clone + Send + 'static,
{
    let t = create_topic::<M>(node, topic, &qos.to_ros())?;
    let sub: ros2_client::Subscription<M> = node
        .create_subscription(&t, Some(qos.to_ros()))
        .map_err(|e| create_err(topic, e))?;
    Ok(tokio::spawn(async move {
        let mut stream = std::pin::pin!(sub.async_stream());
        while let Some(item) = stream.next().await {
            let incoming = match item {
                Ok((msg, info)) => Incoming::Msg(Delivered {
                    msg,
                    received_ns: crate::transport::now_ns(),
                    source_ns: info
                        .source_timestamp()
                        .and_then(|t| u64::try_from(t.to_nanos()).ok()),
                }),
                Err(e) => Incoming::Malformed(format!("{e:?}")),
            };
            if tx.send((tag.clone(), incoming)).await.is_err() {
                return;
            }
        }
    }))
}
