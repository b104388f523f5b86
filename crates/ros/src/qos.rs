//! The live transport's QoS: what a node offers or requests on one topic, set per topic
//! by the ROS 2 QoS-override parameters
//! (`qos_overrides./topic.publisher.reliability:=best_effort`, as rclcpp names them).

use ros2_client::QosProfile;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};

/// Reliability of a topic's endpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TopicReliability {
    /// Every sample is delivered (acknowledged, resent).
    Reliable,
    /// Samples may be lost.
    BestEffort,
}

/// Durability of a topic's endpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TopicDurability {
    /// Late joiners get nothing of the past.
    Volatile,
    /// Late joiners get the writer's history.
    TransientLocal,
}

/// History of a topic's endpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TopicHistory {
    /// Keep the last `depth` samples.
    KeepLast(u32),
    /// Keep every sample (bounded by the middleware's resource limits).
    KeepAll,
}

/// QoS of one endpoint. The default is the suite's stream profile: RELIABLE, VOLATILE,
/// KEEP_LAST 10 (ROS 2's default profile).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicQos {
    /// Reliability.
    pub reliability: TopicReliability,
    /// Durability.
    pub durability: TopicDurability,
    /// History.
    pub history: TopicHistory,
}

impl Default for TopicQos {
    fn default() -> Self {
        Self {
            reliability: TopicReliability::Reliable,
            durability: TopicDurability::Volatile,
            history: TopicHistory::KeepLast(10),
        }
    }
}

/// A QoS override value rclcpp would not accept.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field} {value}: use {expected}")]
pub struct OverrideError {
    /// `reliability`, `durability`, `history` or `depth`.
    pub field: &'static str,
    /// The value given.
    pub value: String,
    /// What it may be.
    pub expected: &'static str,
}

impl TopicQos {
    /// What the suite's image subscriptions request by default: the reliability of ROS 2's
    /// sensor-data profile (`rmw_qos_profile_sensor_data`: BEST_EFFORT), VOLATILE, KEEP_LAST
    /// 10. A BEST_EFFORT reader matches BEST_EFFORT and RELIABLE writers alike, so a camera
    /// driver publishing either way is heard; `m2v suite` asks RELIABLE for its own lossless
    /// replay.
    pub fn sensor_data() -> Self {
        Self {
            reliability: TopicReliability::BestEffort,
            ..Self::default()
        }
    }

    /// rclcpp's spelling of each field, as the QoS-override parameters take them:
    /// (reliability, durability, history, depth).
    pub fn override_values(&self) -> (&'static str, &'static str, &'static str, i64) {
        let r = match self.reliability {
            TopicReliability::Reliable => "reliable",
            TopicReliability::BestEffort => "best_effort",
        };
        let d = match self.durability {
            TopicDurability::Volatile => "volatile",
            TopicDurability::TransientLocal => "transient_local",
        };
        let (h, depth) = match self.history {
            TopicHistory::KeepLast(n) => ("keep_last", i64::from(n)),
            TopicHistory::KeepAll => ("keep_all", 10),
        };
        (r, d, h, depth)
    }

    /// Why a writer offering `offered` can never match a reader requesting `self`
    /// (DDS's requested-offered rules for the policies the suite sets), or `None` when
    /// they match. Names the policy as DDS and ROS 2 do (`RELIABILITY`, `DURABILITY`).
    pub fn incompatible_with_offered(&self, offered: &OfferedQos) -> Option<Incompatible> {
        if self.reliability == TopicReliability::Reliable
            && offered.reliability == TopicReliability::BestEffort
        {
            return Some(Incompatible {
                policy: "RELIABILITY",
                requested: "RELIABLE",
                offered: "BEST_EFFORT",
            });
        }
        if self.durability == TopicDurability::TransientLocal
            && offered.durability == TopicDurability::Volatile
        {
            return Some(Incompatible {
                policy: "DURABILITY",
                requested: "TRANSIENT_LOCAL",
                offered: "VOLATILE",
            });
        }
        None
    }

    /// The ros2-client profile.
    pub fn to_ros(&self) -> QosProfile {
        let reliability = match self.reliability {
            TopicReliability::BestEffort => Reliability::BestEffort,
            TopicReliability::Reliable => Reliability::Reliable {
                when_full: WhenFull::Block,
            },
        };
        let durability = match self.durability {
            TopicDurability::TransientLocal => Durability::TransientLocal,
            TopicDurability::Volatile => Durability::Volatile,
        };
        let history = match self.history {
            TopicHistory::KeepAll => History::KeepAll,
            TopicHistory::KeepLast(d) => History::KeepLast {
                depth: d.max(1) as usize,
            },
        };
        QosProfile::publisher_default()
            .reliability(reliability)
            .durability(durability)
            .history(history)
    }

    /// Reads `reliability`, `durability`, `history` and `depth` as rclcpp's QoS
    /// overrides spell them (`reliable`/`best_effort`, `volatile`/`transient_local`,
    /// `keep_last`/`keep_all`); `None` leaves a field as it is.
    pub fn with_overrides(
        mut self,
        reliability: Option<&str>,
        durability: Option<&str>,
        history: Option<&str>,
        depth: Option<i64>,
    ) -> Result<Self, OverrideError> {
        let bad = |field: &'static str, value: String, expected: &'static str| OverrideError {
            field,
            value,
            expected,
        };
        if let Some(r) = reliability {
            self.reliability = match r {
                "reliable" => TopicReliability::Reliable,
                "best_effort" => TopicReliability::BestEffort,
                o => {
                    return Err(bad(
                        "reliability",
                        format!("{o:?}"),
                        "reliable or best_effort",
                    ));
                }
            };
        }
        if let Some(d) = durability {
            self.durability = match d {
                "volatile" => TopicDurability::Volatile,
                "transient_local" => TopicDurability::TransientLocal,
                o => {
                    return Err(bad(
                        "durability",
                        format!("{o:?}"),
                        "volatile or transient_local",
                    ));
                }
            };
        }
        let depth = match depth {
            Some(d) if !(1..=10_000).contains(&d) => {
                return Err(bad("depth", d.to_string(), "a depth in 1..=10000"));
            }
            Some(d) => Some(d as u32),
            None => None,
        };
        match (history, depth) {
            (Some("keep_all"), _) => self.history = TopicHistory::KeepAll,
            (Some("keep_last"), d) => {
                let keep = match self.history {
                    TopicHistory::KeepLast(k) => k,
                    TopicHistory::KeepAll => 10,
                };
                self.history = TopicHistory::KeepLast(d.unwrap_or(keep));
            }
            (Some(o), _) => return Err(bad("history", format!("{o:?}"), "keep_last or keep_all")),
            (None, Some(d)) => {
                if let TopicHistory::KeepLast(_) = self.history {
                    self.history = TopicHistory::KeepLast(d);
                }
            }
            (None, None) => {}
        }
        Ok(self)
    }
}

/// What a discovered writer offers, of the policies [`TopicQos`] requests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OfferedQos {
    /// Reliability.
    pub reliability: TopicReliability,
    /// Durability.
    pub durability: TopicDurability,
}

impl OfferedQos {
    /// From a discovered writer's publication data. A writer that leaves a policy out
    /// offers DDS's default: RELIABLE for writers, VOLATILE (DDS 1.4, 2.2.3).
    pub fn from_discovered(w: &ros2_client::dds::rustdds::discovery::DiscoveredWriterData) -> Self {
        use ros2_client::ros2::policy;
        let p = &w.publication_topic_data;
        Self {
            reliability: match p.reliability {
                Some(policy::Reliability::BestEffort) => TopicReliability::BestEffort,
                _ => TopicReliability::Reliable,
            },
            durability: match p.durability {
                Some(policy::Durability::Volatile) | None => TopicDurability::Volatile,
                Some(_) => TopicDurability::TransientLocal,
            },
        }
    }
}

/// A requested-offered mismatch: the policy and both sides' values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Incompatible {
    /// `RELIABILITY` or `DURABILITY`.
    pub policy: &'static str,
    /// What the reader requests.
    pub requested: &'static str,
    /// What the writer offers.
    pub offered: &'static str,
}

impl std::fmt::Display for TopicQos {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = match self.reliability {
            TopicReliability::Reliable => "RELIABLE",
            TopicReliability::BestEffort => "BEST_EFFORT",
        };
        let d = match self.durability {
            TopicDurability::Volatile => "VOLATILE",
            TopicDurability::TransientLocal => "TRANSIENT_LOCAL",
        };
        match self.history {
            TopicHistory::KeepLast(n) => write!(f, "{r} / {d} / KEEP_LAST {n}"),
            TopicHistory::KeepAll => write!(f, "{r} / {d} / KEEP_ALL"),
        }
    }
}

impl From<&m2v_bag::Qos> for TopicQos {
    /// A bag channel's offered profile (what `m2v bag play` offers again).
    fn from(q: &m2v_bag::Qos) -> Self {
        Self {
            reliability: match q.reliability {
                m2v_bag::Reliability::BestEffort => TopicReliability::BestEffort,
                _ => TopicReliability::Reliable,
            },
            durability: match q.durability {
                m2v_bag::Durability::TransientLocal => TopicDurability::TransientLocal,
                _ => TopicDurability::Volatile,
            },
            history: match q.history {
                m2v_bag::History::KeepAll => TopicHistory::KeepAll,
                _ => TopicHistory::KeepLast(q.depth.max(1)),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_best_effort_reader_matches_both_writers_and_a_reliable_one_only_reliable() {
        let be = OfferedQos {
            reliability: TopicReliability::BestEffort,
            durability: TopicDurability::Volatile,
        };
        let rel = OfferedQos {
            reliability: TopicReliability::Reliable,
            ..be
        };
        let sensor = TopicQos::sensor_data();
        assert_eq!(sensor.incompatible_with_offered(&be), None);
        assert_eq!(sensor.incompatible_with_offered(&rel), None);
        assert_eq!(TopicQos::default().incompatible_with_offered(&rel), None);
        let why = TopicQos::default().incompatible_with_offered(&be);
        assert_eq!(
            why,
            Some(Incompatible {
                policy: "RELIABILITY",
                requested: "RELIABLE",
                offered: "BEST_EFFORT"
            })
        );
        let latched = TopicQos {
            durability: TopicDurability::TransientLocal,
            ..sensor
        };
        assert_eq!(
            latched.incompatible_with_offered(&be).map(|i| i.policy),
            Some("DURABILITY")
        );
        assert_eq!(
            sensor.override_values(),
            ("best_effort", "volatile", "keep_last", 10)
        );
    }

    #[test]
    fn overrides_apply_and_bad_values_name_the_field() {
        let q = TopicQos::default()
            .with_overrides(Some("best_effort"), None, Some("keep_last"), Some(3))
            .unwrap_or_default();
        assert_eq!(q.reliability, TopicReliability::BestEffort);
        assert_eq!(q.history, TopicHistory::KeepLast(3));
        assert_eq!(q.to_string(), "BEST_EFFORT / VOLATILE / KEEP_LAST 3");
        let e = TopicQos::default().with_overrides(Some("sometimes"), None, None, None);
        assert!(matches!(e, Err(m) if m.to_string().contains("reliability")));
        assert!(
            TopicQos::default()
                .with_overrides(None, None, None, Some(0))
                .is_err()
        );
    }
}
