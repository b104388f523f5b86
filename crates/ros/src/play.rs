//! `m2v bag play`: publish a bag's messages on DDS with the timing of their log times.

use crate::any::{AnyPublisher, RawPublisher};
use crate::transport::{self, DdsConfig, NodeError};
use m2v_bag::{BagFile, BagSet};
use motion2vec_msgs::{RosMessage, builtin_interfaces::Time, rosgraph_msgs::Clock};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How to play.
#[derive(Debug, Clone)]
pub struct PlayConfig {
    /// The bag (`.mcap` or rosbag2 directory).
    pub bag: PathBuf,
    /// Playback speed factor (2.0 = twice as fast).
    pub rate: f64,
    /// Start again at the end, until stopped.
    pub loop_playback: bool,
    /// Skip this many seconds from the start of the bag.
    pub start_offset_s: f64,
    /// Only these topics (all when empty).
    pub topics: Vec<String>,
    /// Also publish `/clock` (rosgraph_msgs/Clock) with the bag time.
    pub clock: bool,
    /// `/clock` rate (Hz).
    pub clock_hz: f64,
    /// Wait this long after creating the publishers before the first message.
    pub delay_s: f64,
    /// Before playing, wait (up to this long) until every publisher has a subscriber.
    pub wait_for_subscribers_s: Option<f64>,
    /// DDS domain and interfaces.
    pub dds: DdsConfig,
}

impl Default for PlayConfig {
    fn default() -> Self {
        Self {
            bag: PathBuf::new(),
            rate: 1.0,
            loop_playback: false,
            start_offset_s: 0.0,
            topics: Vec::new(),
            clock: false,
            clock_hz: 100.0,
            delay_s: 0.5,
            wait_for_subscribers_s: None,
            dds: DdsConfig::default(),
        }
    }
}

/// A publisher of one bag channel: through our types, or raw CDR for any other.
#[derive(Debug)]
enum PlayPublisher {
    Typed(AnyPublisher),
    Raw(RawPublisher),
}

impl PlayPublisher {
    async fn publish_cdr(&self, topic: &str, cdr: &[u8]) -> Result<(), NodeError> {
        match self {
            Self::Typed(p) => p.publish_cdr(topic, cdr).await,
            Self::Raw(p) => p.publish_cdr(topic, cdr).await,
        }
    }

    fn subscription_count(&self, node: &ros2_client::Node) -> usize {
        match self {
            Self::Typed(p) => p.subscription_count(node),
            Self::Raw(p) => p.subscription_count(node),
        }
    }
}

/// What was played.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlayReport {
    /// Messages published per topic.
    pub published: BTreeMap<String, u64>,
    /// Topics skipped (neither a suite type nor CDR): topic -> type.
    pub skipped_topics: BTreeMap<String, String>,
    /// Topics of types the suite does not define, their CDR passed through: topic -> type.
    pub passed_through: BTreeMap<String, String>,
    /// Messages that failed to decode or publish (logged, then skipped).
    pub failed: u64,
    /// `/clock` messages published.
    pub clock_messages: u64,
    /// Wall time of the playback (s).
    pub wall_s: f64,
}

type Publishers = BTreeMap<u16, (String, PlayPublisher)>;

/// Plays the bag until its end (or forever with `loop_playback`), or until `stop` resolves.
pub async fn play(
    cfg: &PlayConfig,
    stop: impl std::future::Future<Output = ()>,
) -> Result<PlayReport, NodeError> {
    check(cfg)?;
    let file = BagFile::open(&cfg.bag)?;
    let bag = file.bag()?;
    let ctx = transport::context(&cfg.dds)?;
    let mut node = transport::node(&ctx, "bag_player")?;
    let spin = transport::spawn_spinner(&mut node)?;

    let mut report = PlayReport::default();
    let pubs = publishers(&mut node, &bag, cfg, &mut report)?;
    let clock_pub = if cfg.clock {
        AnyPublisher::new(
            &mut node,
            "/clock",
            Clock::TYPE_NAME,
            transport::stream_qos(),
        )?
    } else {
        None
    };
    if let Some(limit) = cfg.wait_for_subscribers_s {
        wait_for_subscribers(&node, &pubs, limit).await;
    }
    tokio::time::sleep(Duration::from_secs_f64(cfg.delay_s.max(0.0))).await;
    let Some(from_ns) = start_ns(&bag, cfg)? else {
        log::warn!("{}: the bag has no messages", bag.name());
        return Ok(report);
    };
    let wall_start = Instant::now();
    let mut stop = std::pin::pin!(stop);
    let mut clock = ClockState {
        publisher: clock_pub,
        period_s: 1.0 / cfg.clock_hz,
        last: None,
    };
    loop {
        let stopped = play_pass(
            &bag,
            &pubs,
            cfg,
            from_ns,
            &mut clock,
            &mut stop,
            &mut report,
        )
        .await?;
        if stopped || !cfg.loop_playback {
            break;
        }
    }
    report.wall_s = wall_start.elapsed().as_secs_f64();
    // let the last samples reach reliable readers before the writers go away
    tokio::time::sleep(Duration::from_millis(500)).await;
    drop(pubs);
    drop(clock);
    spin.abort();
    drop(node);
    Ok(report)
}

/// Every number of the configuration finite and in range.
fn check(cfg: &PlayConfig) -> Result<(), NodeError> {
    let wait = cfg.wait_for_subscribers_s.unwrap_or(0.0);
    for (what, v, ok) in [
        ("rate", cfg.rate, cfg.rate > 0.0),
        (
            "start offset",
            cfg.start_offset_s,
            cfg.start_offset_s >= 0.0,
        ),
        ("clock rate", cfg.clock_hz, cfg.clock_hz > 0.0),
        ("delay", cfg.delay_s, cfg.delay_s >= 0.0),
        ("wait for subscribers", wait, wait >= 0.0),
    ] {
        if !(ok && v.is_finite()) {
            return Err(NodeError::Input {
                what: format!("bag play: {what}"),
                detail: format!("{v} is not a finite number in range"),
            });
        }
    }
    Ok(())
}

/// One publisher per played channel, with the QoS the bag recorded: through our types,
/// or the raw CDR of any other CDR type; what cannot be played is listed in `report`.
fn publishers(
    node: &mut ros2_client::Node,
    bag: &BagSet<'_>,
    cfg: &PlayConfig,
    report: &mut PlayReport,
) -> Result<Publishers, NodeError> {
    let mut pubs = Publishers::new();
    for ch in bag.channels() {
        if !cfg.topics.is_empty() && !cfg.topics.contains(&ch.topic) {
            continue;
        }
        let qos = ch
            .qos
            .first()
            .map(|q| crate::qos::TopicQos::from(q).to_ros())
            .unwrap_or_else(transport::stream_qos);
        let publisher = match AnyPublisher::new(node, &ch.topic, &ch.type_name, qos.clone())? {
            Some(p) => PlayPublisher::Typed(p),
            // a type the suite does not define: its CDR passes through untouched
            None if ch.message_encoding == "cdr" => {
                match RawPublisher::new(node, &ch.topic, &ch.type_name, qos) {
                    Ok(p) => {
                        report
                            .passed_through
                            .insert(ch.topic.clone(), ch.type_name.clone());
                        PlayPublisher::Raw(p)
                    }
                    Err(e) => {
                        log::warn!("{}: topic {}: {e}: skipped", bag.name(), ch.topic);
                        report
                            .skipped_topics
                            .insert(ch.topic.clone(), ch.type_name.clone());
                        continue;
                    }
                }
            }
            None => {
                log::warn!(
                    "{}: topic {} has type {:?} in encoding {:?}, neither a suite type nor CDR: skipped",
                    bag.name(),
                    ch.topic,
                    ch.type_name,
                    ch.message_encoding
                );
                report
                    .skipped_topics
                    .insert(ch.topic.clone(), ch.type_name.clone());
                continue;
            }
        };
        report.published.insert(ch.topic.clone(), 0);
        pubs.insert(ch.id, (ch.topic.clone(), publisher));
    }
    for t in &cfg.topics {
        if !report.published.contains_key(t) && !report.skipped_topics.contains_key(t) {
            log::warn!(
                "{}: --topics names {t}, which the bag does not have",
                bag.name()
            );
        }
    }
    Ok(pubs)
}

/// Waits up to `limit_s` until every publisher has a subscriber.
async fn wait_for_subscribers(node: &ros2_client::Node, pubs: &Publishers, limit_s: f64) {
    let t0 = Instant::now();
    while pubs.values().any(|(_, p)| p.subscription_count(node) == 0) {
        if t0.elapsed().as_secs_f64() > limit_s {
            log::warn!("not every topic has a subscriber after {limit_s} s: playing anyway");
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The log time playback starts at (`None` for a bag without messages); an offset past
/// the bag's end is refused (nothing would ever play; with `--loop`, a busy loop).
fn start_ns(bag: &BagSet<'_>, cfg: &PlayConfig) -> Result<Option<u64>, NodeError> {
    let Some((bag_start, bag_end)) = bag.time_range_ns() else {
        return Ok(None);
    };
    let from_ns = bag_start + (cfg.start_offset_s.max(0.0) * 1e9) as u64;
    if from_ns > bag_end {
        return Err(NodeError::Input {
            what: format!("{}: start offset", bag.name()),
            detail: format!(
                "{} s is past the bag's end ({:.3} s after its start)",
                cfg.start_offset_s,
                (bag_end - bag_start) as f64 / 1e9
            ),
        });
    }
    Ok(Some(from_ns))
}

/// `/clock` publishing: at most one message per period, stamped with the bag time.
struct ClockState {
    publisher: Option<AnyPublisher>,
    period_s: f64,
    last: Option<Instant>,
}

impl ClockState {
    async fn tick(&mut self, log_time_ns: u64, report: &mut PlayReport) {
        let Some(cp) = &self.publisher else { return };
        if self
            .last
            .is_some_and(|t| t.elapsed().as_secs_f64() < self.period_s)
        {
            return;
        }
        let c = Clock {
            clock: Time::from_nanos(log_time_ns),
        };
        if let Ok(cdr) = c.encode_cdr()
            && cp.publish_cdr("/clock", &cdr).await.is_ok()
        {
            report.clock_messages += 1;
        }
        self.last = Some(Instant::now());
    }
}

/// One pass over the bag from `from_ns`, each message at its log time scaled by the
/// rate. Returns whether `stop` fired.
async fn play_pass(
    bag: &BagSet<'_>,
    pubs: &Publishers,
    cfg: &PlayConfig,
    from_ns: u64,
    clock: &mut ClockState,
    stop: &mut std::pin::Pin<&mut impl std::future::Future<Output = ()>>,
    report: &mut PlayReport,
) -> Result<bool, NodeError> {
    let pass_start = Instant::now();
    for m in bag.messages() {
        let m = m?;
        if m.log_time_ns < from_ns {
            continue;
        }
        let Some((topic, publisher)) = pubs.get(&m.channel.id) else {
            continue;
        };
        let due =
            pass_start + Duration::from_secs_f64((m.log_time_ns - from_ns) as f64 / 1e9 / cfg.rate);
        tokio::select! {
            _ = tokio::time::sleep_until(due.into()) => {}
            _ = stop.as_mut() => return Ok(true),
        }
        clock.tick(m.log_time_ns, report).await;
        match publisher.publish_cdr(topic, m.data()).await {
            Ok(()) => *report.published.entry(topic.clone()).or_default() += 1,
            Err(e) => {
                report.failed += 1;
                log::warn!("{e} (message at log time {} ns skipped)", m.log_time_ns);
            }
        }
    }
    Ok(false)
}
