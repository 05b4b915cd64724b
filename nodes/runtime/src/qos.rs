//! QoS presets matching rclcpp's: sensor data (best effort, keep last 5), reliable default (keep last 10),
//! and latched (reliable, transient local) for camera_info and `/tf_static`.

use ros2_client::{
    qos::{Durability, History, WhenFull},
    QosProfile,
};

/// `rclcpp::SensorDataQoS`: best effort, volatile, keep last 5. Matches any publisher.
pub fn sensor_data() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .history(History::KeepLast { depth: 5 })
}

/// rclcpp's default: reliable, volatile, keep last `depth` (10 in ROS). A full queue blocks the
/// writer up to 100 ms, then the sample is dropped, so a slow reader can't stall a node forever.
pub fn reliable(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::Wait(std::time::Duration::from_millis(100)))
        .history(History::KeepLast { depth })
}

/// Latched topics (`/tf_static`, camera_info of drivers that latch): reliable, transient local, keep
/// last 1; late joiners still receive the last sample.
pub fn latched() -> QosProfile {
    reliable(1).durability(Durability::TransientLocal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::qos::Reliability;

    #[test]
    fn presets() {
        assert_eq!(sensor_data().reliability, Reliability::BestEffort);
        assert_eq!(sensor_data().history, History::KeepLast { depth: 5 });
        assert!(matches!(reliable(10).reliability, Reliability::Reliable { .. }));
        assert_eq!(reliable(10).history, History::KeepLast { depth: 10 });
        assert_eq!(latched().durability, Durability::TransientLocal);
    }
}
