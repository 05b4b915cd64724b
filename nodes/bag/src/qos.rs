//! QoS as rosbag2 stores it (`offered_qos_profiles`, YAML text with numeric enums up to metadata v8 and
//! names in v9) to and from ros2-client profiles, so play offers what was recorded.

use plantstereo_runtime::dds::OfferedQos;
use plantstereo_runtime::qos;
use ros2_client::qos::{Durability, History, Reliability};
use ros2_client::QosProfile;
use serde_yaml::Value;

/// The QoS to publish a recorded topic with: the first offered profile of the recording (reliability,
/// durability, history depth); topics recorded without QoS get the reliable default.
pub fn profile_from_offered(text: &str) -> QosProfile {
    let first = serde_yaml::from_str::<Value>(text)
        .ok()
        .and_then(|v| v.as_sequence().and_then(|s| s.first().cloned()));
    let Some(p) = first else {
        return qos::reliable(10);
    };
    let field = |key: &str| p.get(key).cloned().unwrap_or(Value::Null);
    let is = |v: &Value, number: u64, name: &str| v.as_u64() == Some(number) || v.as_str() == Some(name);
    let depth = field("depth").as_u64().filter(|d| *d > 0).unwrap_or(10) as usize;
    let mut profile = if is(&field("reliability"), 2, "best_effort") {
        qos::sensor_data()
    } else {
        qos::reliable(depth)
    };
    profile = profile.history(if is(&field("history"), 2, "keep_all") {
        History::KeepAll
    } else {
        History::KeepLast { depth }
    });
    if is(&field("durability"), 1, "transient_local") {
        profile = profile.durability(Durability::TransientLocal);
    }
    profile
}

/// rosbag2's YAML text for a profile (metadata v5 numbers: reliability 1 reliable / 2 best effort,
/// durability 1 transient local / 2 volatile, history 1 keep last / 2 keep all).
pub fn offered_from_profile(profile: &QosProfile) -> String {
    let (history, depth) = match profile.history {
        History::KeepLast { depth } => (1, depth),
        History::KeepAll => (2, 0),
    };
    let reliability = if matches!(profile.reliability, Reliability::BestEffort) {
        2
    } else {
        1
    };
    let durability = if profile.durability == Durability::TransientLocal {
        1
    } else {
        2
    };
    format!(
        "- history: {history}\n  depth: {depth}\n  reliability: {reliability}\n  durability: {durability}\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false"
    )
}

/// The metadata v9 form of rosbag2's QoS text: a YAML list whose policies are rmw's names
/// (`rmw/src/qos_string_conversions.c`) instead of the numeric enums of v4–v8 (`rmw/types.h`:
/// history 0 system default, 1 keep last, 2 keep all, 3 unknown; reliability 1 reliable, 2 best effort;
/// durability 1 transient local, 2 volatile; liveliness 1 automatic, 2 manual by node, 3 manual by topic).
/// Text that is already in names, or not YAML, passes through as parsed (an empty list when empty).
pub fn profiles_v9(text: &str) -> Value {
    let parsed = serde_yaml::from_str::<Value>(text).unwrap_or(Value::Null);
    let Value::Sequence(profiles) = parsed else {
        return Value::Sequence(Vec::new());
    };
    let name = |policy: &str, v: &Value| -> Value {
        let Some(n) = v.as_u64() else { return v.clone() };
        let names: &[&str] = match policy {
            "history" => &["system_default", "keep_last", "keep_all", "unknown"],
            "reliability" => &[
                "system_default",
                "reliable",
                "best_effort",
                "unknown",
                "best_available",
            ],
            "durability" => &[
                "system_default",
                "transient_local",
                "volatile",
                "unknown",
                "best_available",
            ],
            "liveliness" => &[
                "system_default",
                "automatic",
                "manual_by_node",
                "manual_by_topic",
                "unknown",
                "best_available",
            ],
            _ => return v.clone(),
        };
        Value::String(names.get(n as usize).copied().unwrap_or("unknown").to_owned())
    };
    Value::Sequence(
        profiles
            .into_iter()
            .map(|p| match p {
                Value::Mapping(m) => Value::Mapping(
                    m.into_iter()
                        .map(|(k, v)| {
                            let v = k.as_str().map_or(v.clone(), |key| name(key, &v));
                            (k, v)
                        })
                        .collect(),
                ),
                other => other,
            })
            .collect(),
    )
}

/// The channel `offered_qos_profiles` text for a bag of metadata `version`: as recorded up to v8,
/// `YAML::Dump` of the v9 list in v9 (what Jazzy's `serialize_rclcpp_qos_vector` writes).
pub fn channel_text(text: &str, version: u32) -> String {
    if version >= 9 {
        serde_yaml::to_string(&profiles_v9(text))
            .expect("QoS serialises")
            .trim_end()
            .to_owned()
    } else {
        text.to_owned()
    }
}

/// rosbag2's text for the publishers discovery shows: one entry each, history "system default" depth 0
/// (DDS discovery does not carry history), with their reliability and durability.
pub fn offered_from_writers(writers: &[OfferedQos]) -> String {
    writers
        .iter()
        .map(|w| {
            format!(
                "- history: 3\n  depth: 0\n  reliability: {}\n  durability: {}\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false",
                if w.reliable { 1 } else { 2 },
                if w.transient_local { 1 } else { 2 }
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The subscription `ros2 bag record` would choose: reliable only if every writer is, transient local
/// only if every writer is (so latched samples such as `/tf_static` are recorded), keep last `depth`.
pub fn adapted_to_writers(writers: &[OfferedQos], depth: usize) -> QosProfile {
    let all = |f: fn(&OfferedQos) -> bool| !writers.is_empty() && writers.iter().all(f);
    let mut profile = if all(|w| w.reliable) {
        qos::reliable(depth)
    } else {
        qos::sensor_data()
    };
    profile = profile.history(History::KeepLast { depth });
    if all(|w| w.transient_local) {
        profile = profile.durability(Durability::TransientLocal);
    }
    profile
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subscription_adapts_to_the_publishers() {
        let reliable_latched = OfferedQos {
            reliable: true,
            transient_local: true,
        };
        let best_effort = OfferedQos {
            reliable: false,
            transient_local: false,
        };
        let p = adapted_to_writers(&[reliable_latched], 100);
        assert!(matches!(p.reliability, Reliability::Reliable { .. }));
        assert_eq!(p.durability, Durability::TransientLocal);
        let p = adapted_to_writers(&[reliable_latched, best_effort], 100);
        assert_eq!(
            (p.reliability, p.durability),
            (Reliability::BestEffort, Durability::Volatile)
        );
        assert_eq!(p.history, History::KeepLast { depth: 100 });
        let text = offered_from_writers(&[reliable_latched, best_effort]);
        let back: Vec<serde_yaml::Value> = serde_yaml::from_str(&text).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0]["durability"], serde_yaml::Value::from(1));
        assert_eq!(back[1]["reliability"], serde_yaml::Value::from(2));
        let replayed = profile_from_offered(&text);
        assert_eq!(
            replayed.durability,
            Durability::TransientLocal,
            "play offers what the first publisher did"
        );
    }

    #[test]
    fn round_trip_and_rosbag2_texts() {
        for p in [qos::sensor_data(), qos::reliable(10), qos::latched()] {
            let back = profile_from_offered(&offered_from_profile(&p));
            assert_eq!(
                (back.reliability == Reliability::BestEffort),
                (p.reliability == Reliability::BestEffort)
            );
            assert_eq!(back.durability, p.durability);
            assert_eq!(back.history, p.history);
        }
        // From the talker fixture: /topic is reliable, volatile, keep-all (history 3 = system default → keep last).
        let talker = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n";
        let p = profile_from_offered(talker);
        assert!(matches!(p.reliability, Reliability::Reliable { .. }));
        assert_eq!(p.durability, Durability::Volatile);
        assert_eq!(p.history, History::KeepLast { depth: 10 });
        let v9 =
            "- history: keep_last\n  depth: 1\n  reliability: best_effort\n  durability: transient_local\n";
        let p = profile_from_offered(v9);
        assert_eq!(
            (p.reliability, p.durability),
            (Reliability::BestEffort, Durability::TransientLocal)
        );
        assert!(matches!(
            profile_from_offered("").reliability,
            Reliability::Reliable { .. }
        ));
    }
}
