//! Approximate-time synchronisation of 2–9 topics (message_filters' ApproximateTime takes up to 9) by header stamp, with message_filters' ApproximateTime
//! contract: each message is used at most once, sets are emitted in time order, spread ≤ slop, queues bounded.
//! One difference: a message stamped far in the future does not stall its topic (message_filters drops
//! every later message of that topic as out of order until the clock reaches the bad stamp); see
//! [`MAX_REORDER`].

use std::collections::VecDeque;

use plantstereo_msgs::builtin_interfaces::Time;

/// How far a topic's messages may arrive out of order, in stamp time. A message older than its topic's
/// newest by more than this, yet within it of another topic's newest, shows that the topic's newest was
/// stamped wrong (far in the future): the topic's queue is dropped and the message taken. A message far
/// older than every topic (a zero stamp) is dropped as out of order when its queue holds a newer one.
pub const MAX_REORDER: std::time::Duration = std::time::Duration::from_secs(1);

/// Matches messages of `N` topics whose stamps lie within `slop` of each other.
///
/// Messages are pushed with their topic index. A set is emitted once it is certain that no later message
/// could give a tighter set around the pivot (the latest of the queue heads): every topic has either a
/// message at or after the pivot, or a newer one behind its best candidate.
#[derive(Debug)]
pub struct ApproximateTimeSync<M> {
    queues: Vec<VecDeque<(i64, M)>>,
    /// The newest stamp taken on each topic (queued or already matched).
    newest: Vec<Option<i64>>,
    slop_ns: i64,
    queue_size: usize,
    dropped: u64,
}

impl<M> ApproximateTimeSync<M> {
    /// `topics` in 2..=9, `slop` in seconds, `queue_size` ≥ 1 messages per topic.
    pub fn new(topics: usize, slop: f64, queue_size: usize) -> Self {
        assert!(
            (2..=9).contains(&topics),
            "ApproximateTimeSync handles 2 to 9 topics, got {topics}"
        );
        ApproximateTimeSync {
            queues: (0..topics).map(|_| VecDeque::new()).collect(),
            newest: vec![None; topics],
            slop_ns: (slop * 1e9).round() as i64,
            queue_size: queue_size.max(1),
            dropped: 0,
        }
    }

    /// Messages discarded so far (queue overflow, out of order, or no partner within slop).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Adds a message of topic `topic` stamped `stamp`; returns a matched set (one per topic, in topic
    /// order) when one completes.
    pub fn push(&mut self, topic: usize, stamp: Time, msg: M) -> Option<Vec<M>> {
        let t = stamp.as_nanos();
        let reorder = MAX_REORDER.as_nanos() as i64;
        let others_newest = (0..self.queues.len())
            .filter(|&i| i != topic)
            .filter_map(|i| self.newest[i])
            .max();
        let last = self.newest[topic];
        if last.is_some_and(|last| t < last - reorder)
            && others_newest.is_some_and(|other| (t - other).abs() <= reorder)
        {
            // This topic's newest was stamped far ahead of the others: forget it and what followed.
            self.dropped += self.queues[topic].len() as u64;
            self.queues[topic].clear();
            self.newest[topic] = None;
        }
        let queue = &mut self.queues[topic];
        if queue.back().is_some_and(|(last, _)| t < *last) {
            self.dropped += 1; // out of order: message_filters drops these too
        } else {
            self.newest[topic] = Some(t);
            queue.push_back((t, msg));
            if queue.len() > self.queue_size {
                queue.pop_front();
                self.dropped += 1;
            }
        }
        self.try_match(true)
    }

    /// At the end of the input (shutdown, end of a bag): the best set within slop of what is queued,
    /// without waiting for later messages to confirm it — so the last frame is not lost.
    pub fn flush(&mut self) -> Option<Vec<M>> {
        self.try_match(false)
    }

    fn try_match(&mut self, wait_for_later: bool) -> Option<Vec<M>> {
        loop {
            if self.queues.iter().any(|q| q.is_empty()) {
                return None;
            }
            let pivot = self.queues.iter().map(|q| q[0].0).max().expect("non-empty");
            // Best candidate of each topic: the message closest to the pivot.
            let picks: Vec<usize> = self
                .queues
                .iter()
                .map(|q| {
                    (0..q.len())
                        .min_by_key(|&i| ((q[i].0 - pivot).abs(), i))
                        .expect("non-empty")
                })
                .collect();
            let stamps: Vec<i64> = picks.iter().zip(&self.queues).map(|(&i, q)| q[i].0).collect();
            let spread = stamps.iter().max().unwrap() - stamps.iter().min().unwrap();
            if spread > self.slop_ns {
                // The oldest head cannot be part of any set within slop once a later head exists beyond it.
                let (oldest, _) = self
                    .queues
                    .iter()
                    .enumerate()
                    .min_by_key(|(_, q)| q[0].0)
                    .expect("non-empty");
                self.queues[oldest].pop_front();
                self.dropped += 1;
                continue;
            }
            let settled = picks
                .iter()
                .zip(&self.queues)
                .all(|(&i, q)| q[i].0 >= pivot || i + 1 < q.len());
            if wait_for_later && !settled {
                return None;
            }
            let mut set = Vec::with_capacity(picks.len());
            for (q, &i) in self.queues.iter_mut().zip(&picks) {
                self.dropped += i as u64;
                q.drain(..i);
                set.push(q.pop_front().expect("picked").1);
            }
            return Some(set);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flush_gives_the_last_set_that_waits_for_confirmation() {
        let mut sync = ApproximateTimeSync::new(2, 0.01, 5);
        assert!(sync.push(0, ms(100), "a100").is_none());
        // b lags a by 4 ms: the set could still tighten if a later `a` came, so push holds it.
        assert!(sync.push(1, ms(104), "b104").is_none());
        assert_eq!(sync.flush(), Some(vec!["a100", "b104"]));
        assert_eq!(sync.flush(), None);
    }

    fn ms(v: i64) -> Time {
        Time::from_nanos(1_000_000_000_000 + v * 1_000_000)
    }

    #[test]
    fn exact_pairs_match_immediately() {
        let mut sync = ApproximateTimeSync::new(2, 0.01, 5);
        assert_eq!(sync.push(0, ms(0), "l0"), None);
        assert_eq!(sync.push(1, ms(0), "r0"), Some(vec!["l0", "r0"]));
        assert_eq!(sync.push(1, ms(66), "r1"), None);
        assert_eq!(sync.push(0, ms(66), "l1"), Some(vec!["l1", "r1"]));
        assert_eq!(sync.dropped(), 0);
    }

    #[test]
    fn picks_the_closest_within_slop() {
        let mut sync = ApproximateTimeSync::new(2, 0.02, 10);
        sync.push(0, ms(100), "l100");
        assert_eq!(
            sync.push(1, ms(85), "r85"),
            None,
            "r85 is not settled: a closer right may follow"
        );
        assert_eq!(
            sync.push(1, ms(98), "r98"),
            None,
            "r98 closest but a later one might be closer"
        );
        assert_eq!(sync.push(1, ms(130), "r130"), Some(vec!["l100", "r98"]));
        assert_eq!(sync.dropped(), 1, "r85 was superseded");
    }

    #[test]
    fn messages_without_partner_are_dropped() {
        let mut sync = ApproximateTimeSync::new(2, 0.005, 10);
        sync.push(0, ms(0), 0);
        sync.push(0, ms(66), 1);
        assert_eq!(
            sync.push(1, ms(67), 101),
            None,
            "a left closer to 67 may still come"
        );
        assert_eq!(sync.push(0, ms(132), 2), Some(vec![1, 101]));
        assert_eq!(sync.dropped(), 1, "left 0 had no partner");
    }

    #[test]
    fn five_topics_match_as_two_do() {
        // The register check's set: left, right, disparity, sources, camera_info of one ZED frame.
        let mut sync = ApproximateTimeSync::new(5, 0.01, 15);
        for topic in [4, 0, 1, 2] {
            assert!(sync.push(topic, ms(100), topic).is_none());
        }
        assert!(
            sync.push(3, ms(101), 3).is_none(),
            "a later frame could still come closer"
        );
        for topic in 0..5 {
            let set = sync.push(topic, ms(200), 10 + topic);
            assert_eq!(set.is_some(), topic == 4, "{topic}");
            if let Some(set) = set {
                assert_eq!(set, vec![0, 1, 2, 3, 4]);
            }
        }
        assert_eq!(sync.flush(), Some(vec![10, 11, 12, 13, 14]));
    }

    #[test]
    fn three_topics_and_bounded_queues() {
        let mut sync = ApproximateTimeSync::new(3, 0.01, 2);
        for i in 0..5 {
            assert_eq!(sync.push(0, ms(i * 10), i), None);
        }
        assert_eq!(sync.dropped(), 3, "queue holds 2");
        assert_eq!(sync.push(1, ms(40), 10), None);
        assert_eq!(sync.push(2, ms(41), 20), None);
        assert_eq!(
            sync.push(0, ms(50), 5),
            None,
            "topic 1 could still get a message nearer 41"
        );
        assert_eq!(sync.push(1, ms(48), 11), Some(vec![4, 10, 20]));
        assert_eq!(sync.dropped(), 4);
    }

    #[test]
    fn a_far_future_stamp_does_not_stall_its_topic_and_a_zero_stamp_is_dropped() {
        let far = Time::from_nanos(2_000_000_000_000_000_000);
        let mut sync = ApproximateTimeSync::new(2, 0.01, 5);
        assert_eq!(sync.push(0, ms(10_000), 0), None);
        assert_eq!(sync.push(1, ms(10_000), 100), Some(vec![0, 100]));
        // A left image stamped in the year 2033, then the camera goes on as before. While the bad one
        // heads its queue, the right image of 66 ms has no partner.
        assert_eq!(sync.push(0, far, -1), None);
        assert_eq!(sync.push(1, ms(10_066), 101), None);
        // The next good left image is 63 years older than the bad one but near the right stamps: the bad
        // one goes, and the next pair matches (message_filters would drop every left image until 2033).
        assert_eq!(sync.push(0, ms(10_066), 1), None);
        assert_eq!(sync.push(0, ms(10_133), 2), None);
        assert_eq!(sync.push(1, ms(10_133), 102), Some(vec![2, 102]));
        assert_eq!(sync.push(0, ms(10_166), 3), None);
        assert_eq!(sync.push(1, ms(10_166), 103), Some(vec![3, 103]));
        // A zero stamp is far older than every topic: dropped as out of order, the queue kept (10 s of
        // stamps so that zero is far from them).
        assert_eq!(sync.push(0, ms(10_200), 4), None);
        let dropped = sync.dropped();
        assert_eq!(sync.push(0, Time::from_nanos(0), -2), None);
        assert_eq!(sync.dropped(), dropped + 1);
        assert_eq!(sync.push(1, ms(10_200), 104), Some(vec![4, 104]));
    }

    #[test]
    fn out_of_order_messages_are_dropped() {
        let mut sync = ApproximateTimeSync::new(2, 0.01, 5);
        sync.push(0, ms(10), 1);
        sync.push(0, ms(5), 2);
        assert_eq!(sync.dropped(), 1);
        assert_eq!(sync.push(1, ms(10), 3), Some(vec![1, 3]));
    }

    #[test]
    fn each_message_is_used_once() {
        let mut sync = ApproximateTimeSync::new(2, 0.05, 5);
        assert!(sync.push(0, ms(0), 0).is_none());
        assert_eq!(sync.push(1, ms(0), 100), Some(vec![0, 100]));
        assert!(sync.push(1, ms(10), 101).is_none(), "left 0 was consumed");
    }
}
