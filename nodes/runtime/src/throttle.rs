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

    /// The value of `result`, or `None` after [`Throttle::warn`] under `key` with its error: one line
    /// for the publish-and-go-on of every node's loop.
    pub fn report<T, E: std::fmt::Display>(&mut self, key: &str, result: Result<T, E>) -> Option<T> {
        match result {
            Ok(value) => Some(value),
            Err(e) => {
                self.warn(key, e);
                None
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

    #[test]
    fn report_passes_values_and_counts_errors_under_their_key() {
        let mut t = Throttle::new(Duration::from_secs(60));
        assert_eq!(t.report::<u8, &str>("publish", Ok(7)), Some(7));
        assert_eq!(t.allow("publish"), Some(0), "a value logs nothing");
        assert_eq!(t.report::<u8, _>("publish", Err("no reader")), None);
        assert_eq!(t.report::<u8, _>("publish", Err("no reader")), None);
        assert_eq!(
            t.suppressed.get("publish"),
            Some(&2),
            "each error is warned under its key"
        );
    }
}
