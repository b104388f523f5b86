//! ROS 2 QoS profiles as rosbag2 writes them in `offered_qos_profiles` (version 9: string enums).

use serde::{Deserialize, Serialize};

/// History policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum History {
    /// Keep the last `depth` samples.
    KeepLast,
    /// Keep everything.
    KeepAll,
    /// The RMW default.
    SystemDefault,
    /// Not known.
    Unknown,
}

/// Reliability policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reliability {
    /// Resend lost samples.
    Reliable,
    /// Drop lost samples.
    BestEffort,
    /// The RMW default.
    SystemDefault,
    /// Not known.
    Unknown,
}

/// Durability policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Durability {
    /// Only live samples.
    Volatile,
    /// Late joiners get the last samples.
    TransientLocal,
    /// The RMW default.
    SystemDefault,
    /// Not known.
    Unknown,
}

/// A QoS duration: `{sec, nsec}`; rosbag2 writes "infinite" as the largest value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QosDuration {
    /// Seconds.
    pub sec: i64,
    /// Nanoseconds.
    pub nsec: i64,
}

impl QosDuration {
    /// RMW_DURATION_INFINITE as rosbag2 serialises it.
    pub const INFINITE: Self = Self {
        sec: 9_223_372_036,
        nsec: 854_775_807,
    };

    /// Total nanoseconds, with every spelling of "no limit" as `None`: zero (the RMW
    /// default, unset), rosbag2's RMW_DURATION_INFINITE, and the 32-bit maxima older
    /// rosbag2 and rmw implementations write (`sec: 2147483647`, `nsec: 4294967295`).
    pub fn limit_ns(&self) -> Option<i128> {
        let ns = i128::from(self.sec) * 1_000_000_000 + i128::from(self.nsec);
        if ns <= 0 || self.sec >= i64::from(i32::MAX) || *self == Self::INFINITE {
            None
        } else {
            Some(ns)
        }
    }
}

/// One offered QoS profile, fields in rosbag2's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Qos {
    /// History.
    pub history: History,
    /// Depth for keep_last.
    pub depth: u32,
    /// Reliability.
    pub reliability: Reliability,
    /// Durability.
    pub durability: Durability,
    /// Deadline.
    pub deadline: QosDuration,
    /// Lifespan.
    pub lifespan: QosDuration,
    /// Liveliness kind (`automatic`, `manual_by_topic`, ...).
    pub liveliness: Liveliness,
    /// Liveliness lease.
    pub liveliness_lease_duration: QosDuration,
    /// Whether the topic name skips ROS conventions.
    pub avoid_ros_namespace_conventions: bool,
}

impl Qos {
    /// Whether two profiles mean the same: durations compared by value with every
    /// notation of "infinite" equal, the depth ignored under keep_all, and `system_default`
    /// policies equal to each other. Two notations of one profile (rosbag2's metadata.yaml
    /// and its MCAP channel metadata of different versions) are then equal.
    pub fn same_meaning(&self, o: &Self) -> bool {
        let depth_matters = !matches!(self.history, History::KeepAll);
        self.history == o.history
            && (!depth_matters || self.depth == o.depth)
            && self.reliability == o.reliability
            && self.durability == o.durability
            && self.deadline.limit_ns() == o.deadline.limit_ns()
            && self.lifespan.limit_ns() == o.lifespan.limit_ns()
            && self.liveliness == o.liveliness
            && self.liveliness_lease_duration.limit_ns() == o.liveliness_lease_duration.limit_ns()
            && self.avoid_ros_namespace_conventions == o.avoid_ros_namespace_conventions
    }
}

/// Liveliness policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Liveliness {
    /// The middleware asserts it.
    Automatic,
    /// The application asserts it per topic.
    ManualByTopic,
    /// The RMW default.
    SystemDefault,
    /// Not known.
    Unknown,
}

impl Default for Qos {
    /// Reliable, volatile, keep last 10: the suite's stream profile.
    fn default() -> Self {
        Self {
            history: History::KeepLast,
            depth: 10,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            deadline: QosDuration::INFINITE,
            lifespan: QosDuration::INFINITE,
            liveliness: Liveliness::Automatic,
            liveliness_lease_duration: QosDuration::INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }
}

impl Qos {
    /// The `offered_qos_profiles` channel metadata for a list of profiles
    /// (rosbag2 version 9: a YAML sequence with string enums).
    pub fn to_yaml(profiles: &[Qos]) -> String {
        if profiles.is_empty() {
            return "[]".to_owned();
        }
        let mut s = String::new();
        for q in profiles {
            let d = |s: &mut String, name: &str, v: QosDuration| {
                s.push_str(&format!(
                    "  {name}:\n    sec: {}\n    nsec: {}\n",
                    v.sec, v.nsec
                ));
            };
            s.push_str(&format!("- history: {}\n", enum_name(&q.history)));
            s.push_str(&format!("  depth: {}\n", q.depth));
            s.push_str(&format!("  reliability: {}\n", enum_name(&q.reliability)));
            s.push_str(&format!("  durability: {}\n", enum_name(&q.durability)));
            d(&mut s, "deadline", q.deadline);
            d(&mut s, "lifespan", q.lifespan);
            s.push_str(&format!("  liveliness: {}\n", enum_name(&q.liveliness)));
            d(
                &mut s,
                "liveliness_lease_duration",
                q.liveliness_lease_duration,
            );
            s.push_str(&format!(
                "  avoid_ros_namespace_conventions: {}\n",
                q.avoid_ros_namespace_conventions
            ));
        }
        s.trim_end().to_owned()
    }

    /// Parses `offered_qos_profiles` text, accepting the version-8 integer enums too.
    pub fn parse_yaml(text: &str) -> Result<Vec<Qos>, String> {
        if text.trim().is_empty() {
            return Ok(Vec::new());
        }
        let raw: Vec<serde_yaml::Value> =
            serde_yaml::from_str(text).map_err(|e| format!("offered_qos_profiles: {e}"))?;
        raw.into_iter().map(|v| Qos::from_value(&v)).collect()
    }

    fn from_value(v: &serde_yaml::Value) -> Result<Qos, String> {
        let get = |k: &str| {
            v.get(k)
                .ok_or_else(|| format!("offered_qos_profiles: missing field `{k}`"))
        };
        // version <= 8 writes integers: 0 system default, 1 first kind, 2 second kind, 3 unknown
        let idx = |k: &str, names: &[&str]| -> Result<usize, String> {
            let f = get(k)?;
            if let Some(n) = f.as_u64() {
                return Ok(match n {
                    1 => 1,
                    2 => 2,
                    0 => 0,
                    _ => 3,
                });
            }
            let s = f.as_str().ok_or_else(|| {
                format!("offered_qos_profiles: `{k}` is neither a name nor a number")
            })?;
            names
                .iter()
                .position(|n| *n == s)
                .ok_or_else(|| format!("offered_qos_profiles: unknown {k} {s:?}"))
        };
        let dur = |k: &str| -> Result<QosDuration, String> {
            let f = get(k)?;
            let sec = f.get("sec").and_then(serde_yaml::Value::as_i64);
            let nsec = f.get("nsec").and_then(serde_yaml::Value::as_i64);
            match (sec, nsec) {
                (Some(sec), Some(nsec)) => Ok(QosDuration { sec, nsec }),
                _ => Err(format!(
                    "offered_qos_profiles: `{k}` needs integer sec and nsec"
                )),
            }
        };
        let history = [
            History::SystemDefault,
            History::KeepLast,
            History::KeepAll,
            History::Unknown,
        ][idx(
            "history",
            &["system_default", "keep_last", "keep_all", "unknown"],
        )?];
        let reliability = [
            Reliability::SystemDefault,
            Reliability::Reliable,
            Reliability::BestEffort,
            Reliability::Unknown,
        ][idx(
            "reliability",
            &["system_default", "reliable", "best_effort", "unknown"],
        )?];
        let durability = [
            Durability::SystemDefault,
            Durability::TransientLocal,
            Durability::Volatile,
            Durability::Unknown,
        ][idx(
            "durability",
            &["system_default", "transient_local", "volatile", "unknown"],
        )?];
        let liveliness = [
            Liveliness::SystemDefault,
            Liveliness::Automatic,
            Liveliness::ManualByTopic,
            Liveliness::Unknown,
        ][idx(
            "liveliness",
            &["system_default", "automatic", "manual_by_topic", "unknown"],
        )?];
        let depth = get("depth")?
            .as_u64()
            .ok_or("offered_qos_profiles: `depth` is not an integer")?;
        Ok(Qos {
            history,
            depth: u32::try_from(depth)
                .map_err(|_| format!("offered_qos_profiles: depth {depth} too large"))?,
            reliability,
            durability,
            deadline: dur("deadline")?,
            lifespan: dur("lifespan")?,
            liveliness,
            liveliness_lease_duration: dur("liveliness_lease_duration")?,
            avoid_ros_namespace_conventions: get("avoid_ros_namespace_conventions")?
                .as_bool()
                .unwrap_or(false),
        })
    }
}

fn enum_name<T: Serialize>(v: &T) -> String {
    serde_yaml::to_string(v)
        .map(|s| s.trim().to_owned())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    #[test]
    fn one_profile_in_two_notations_has_the_same_meaning() {
        let a = Qos::default();
        let mut b = a;
        b.deadline = QosDuration {
            sec: 2_147_483_647,
            nsec: 4_294_967_295,
        };
        b.lifespan = QosDuration { sec: 0, nsec: 0 };
        b.liveliness_lease_duration = QosDuration::INFINITE;
        assert!(a.same_meaning(&b), "{a:?} {b:?}");
        let mut all = a;
        all.history = History::KeepAll;
        let mut all0 = all;
        all0.depth = 0;
        assert!(all.same_meaning(&all0));
        let mut c = a;
        c.reliability = Reliability::BestEffort;
        assert!(!a.same_meaning(&c));
        let mut d = a;
        d.deadline = QosDuration { sec: 1, nsec: 0 };
        assert!(!a.same_meaning(&d));
    }

    use super::*;

    #[test]
    fn yaml_round_trips_and_reads_version_8() {
        let q = vec![
            Qos::default(),
            Qos {
                reliability: Reliability::BestEffort,
                depth: 1,
                ..Qos::default()
            },
        ];
        let text = Qos::to_yaml(&q);
        assert!(
            text.starts_with("- history: keep_last\n  depth: 10\n  reliability: reliable"),
            "{text}"
        );
        assert_eq!(Qos::parse_yaml(&text).unwrap(), q);
        let v8 = "- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false";
        assert_eq!(Qos::parse_yaml(v8).unwrap(), vec![Qos::default()]);
        assert_eq!(Qos::parse_yaml("[]").unwrap(), vec![]);
        assert!(
            Qos::parse_yaml("- history: sometimes\n  depth: 1")
                .unwrap_err()
                .contains("unknown history")
        );
    }
}
