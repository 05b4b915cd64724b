//! `builtin_interfaces`: Time and Duration, the stamps every header carries.

use serde::{Deserialize, Serialize};

use crate::ros_message;

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the epoch (or of sim time).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}
ros_message!(
    Time,
    "builtin_interfaces/msg/Time",
    "int32 sec\nuint32 nanosec\n",
    []
);

impl Time {
    /// From nanoseconds since the epoch (negative values saturate to 0).
    pub fn from_nanos(ns: i64) -> Self {
        let ns = ns.max(0);
        Time {
            sec: (ns / 1_000_000_000).min(i32::MAX as i64) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since the epoch.
    pub fn as_nanos(&self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }

    /// The current wall-clock time.
    pub fn now() -> Self {
        let since = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Self::from_nanos(since.as_nanos() as i64)
    }
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Duration {
    pub sec: i32,
    pub nanosec: u32,
}
ros_message!(
    Duration,
    "builtin_interfaces/msg/Duration",
    "int32 sec\nuint32 nanosec\n",
    []
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nanos_round_trip() {
        let t = Time::from_nanos(1_700_000_000_123_456_789);
        assert_eq!(
            t,
            Time {
                sec: 1_700_000_000,
                nanosec: 123_456_789
            }
        );
        assert_eq!(t.as_nanos(), 1_700_000_000_123_456_789);
        assert_eq!(Time::from_nanos(-5), Time::default());
    }
}
