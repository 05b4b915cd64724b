//! Rate-limited logging: a node that cannot process its input says why once per period, not once
//! per message.

use std::collections::HashMap;
use std::time::{Duration, Instant};

/// Remembers when each kind of message was last logged.
#[derive(Debug)]
pub struct Throttle {
    period: Duration,
    last: HashMap<String, Instant>,
    suppressed: HashMap<String, u64>,
}

impl Throttle {
    pub fn new(period: Duration) -> Self {
        Throttle {
            period,
            last: HashMap::new(),
            suppressed: HashMap::new(),
        }
    }

    /// Whether a message of `key` may be logged now; `Some(n)` carries how many were held back since.
    pub fn allow(&mut self, key: &str) -> Option<u64> {
        let now = Instant::now();
        match self.last.get(key) {
            Some(t) if now.duration_since(*t) < self.period => {
                *self.suppressed.entry(key.to_owned()).or_default() += 1;
                None
            }
            _ => {
                self.last.insert(key.to_owned(), now);
                Some(self.suppressed.remove(key).unwrap_or(0))
            }
        }
    }

    /// Logs `message` as a warning under `key`, at most once per period.
    pub fn warn(&mut self, key: &str, message: impl std::fmt::Display) {
        if let Some(held) = self.allow(key) {
            if held > 0 {
                tracing::warn!("{message} ({held} more like this not shown)");
            } else {
                tracing::warn!("{message}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_message_per_period_and_a_count_of_the_rest() {
        let mut t = Throttle::new(Duration::from_millis(50));
        assert_eq!(t.allow("a"), Some(0));
        assert_eq!(t.allow("a"), None);
        assert_eq!(t.allow("a"), None);
        assert_eq!(t.allow("b"), Some(0), "keys are independent");
        std::thread::sleep(Duration::from_millis(60));
        assert_eq!(t.allow("a"), Some(2));
    }
}
