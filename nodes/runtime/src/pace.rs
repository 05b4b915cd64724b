//! Consumer-paced publishing for producers we control (the simulator, `bag play`): after each frame the
//! producer waits until the chain's output topic has delivered one message, so the number of outputs
//! does not depend on how fast this machine matches. A timeout keeps a stalled consumer from stopping
//! the producer for good.
//!
//! Contract: [`Pacer::arm`] right before publishing a frame forgets outputs that arrived earlier (late
//! answers to a frame already timed out), [`Pacer::wait`] then returns `true` on the first output that
//! arrives after it, or `false` after the timeout. Any message type: the topic's type comes from discovery.

use std::time::Duration;

use futures::StreamExt;
use tokio::sync::mpsc;

use crate::RosNode;

/// Waits for one message on a topic per published frame.
pub struct Pacer {
    topic: String,
    timeout: Duration,
    arrivals: mpsc::Receiver<()>,
    forward: tokio::task::JoinHandle<()>,
    timeouts: u64,
}

impl Pacer {
    /// Waits (up to `timeout`) until `topic` has a publisher, then subscribes to it with the QoS its
    /// publishers offer (reliable when all are: a dropped fragment must not cost a frame).
    pub async fn connect(node: &RosNode, topic: &str, timeout: Duration) -> anyhow::Result<Pacer> {
        let resolved = node.resolve(topic)?;
        let deadline = tokio::time::Instant::now() + timeout;
        let (type_name, writers) = loop {
            let writers = node.offered_qos(topic)?;
            let type_name = node
                .discovered_topics()
                .into_iter()
                .find(|(name, _)| *name == resolved)
                .map(|(_, t)| t);
            if let (Some(type_name), false) = (type_name, writers.is_empty()) {
                break (type_name, writers);
            }
            anyhow::ensure!(
                tokio::time::Instant::now() < deadline,
                "pacing by {resolved}: no publisher of it appeared within {:.0} s",
                timeout.as_secs_f64()
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        };
        let (_, reader) = node.raw_reader(topic, &type_name, crate::dds::matching_qos(&writers, 4))?;
        let (tx, arrivals) = mpsc::channel(64);
        let forward = tokio::spawn(async move {
            let mut stream = Box::pin(reader.as_async_stream());
            while let Some(sample) = stream.next().await {
                if sample.is_ok() && tx.send(()).await.is_err() {
                    break;
                }
            }
        });
        tracing::info!(topic = %resolved, r#type = %type_name, "pacing by the consumer's output");
        Ok(Pacer {
            topic: resolved,
            timeout,
            arrivals,
            forward,
            timeouts: 0,
        })
    }

    /// Forgets outputs received so far; call right before publishing the frame to wait for.
    pub fn arm(&mut self) {
        while self.arrivals.try_recv().is_ok() {}
    }

    /// Waits for the next output: `true` when one came, `false` after the timeout (warned, counted).
    pub async fn wait(&mut self) -> bool {
        match tokio::time::timeout(self.timeout, self.arrivals.recv()).await {
            Ok(Some(())) => true,
            Ok(None) | Err(_) => {
                self.timeouts += 1;
                tracing::warn!(
                    topic = %self.topic,
                    timeouts = self.timeouts,
                    "no output within {:.0} s: publishing the next frame anyway",
                    self.timeout.as_secs_f64()
                );
                false
            }
        }
    }

    /// Frames whose output did not come in time.
    pub fn timeouts(&self) -> u64 {
        self.timeouts
    }
}

impl Drop for Pacer {
    fn drop(&mut self) {
        self.forward.abort();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pacer fed by hand (no DDS): the contract of `arm` and `wait`.
    fn manual(timeout: Duration) -> (Pacer, mpsc::Sender<()>) {
        let (tx, arrivals) = mpsc::channel(64);
        let pacer = Pacer {
            topic: "/out".into(),
            timeout,
            arrivals,
            forward: tokio::spawn(async {}),
            timeouts: 0,
        };
        (pacer, tx)
    }

    #[tokio::test]
    async fn waits_for_one_output_per_frame_and_forgets_stale_ones() {
        let (mut pacer, tx) = manual(Duration::from_millis(200));
        tx.send(()).await.unwrap();
        tx.send(()).await.unwrap();
        pacer.arm();
        // Outputs from before arming do not count for this frame.
        assert!(!pacer.wait().await);
        assert_eq!(pacer.timeouts(), 1);
        pacer.arm();
        let sender = tx.clone();
        tokio::spawn(async move {
            tokio::time::sleep(Duration::from_millis(30)).await;
            sender.send(()).await.unwrap();
        });
        assert!(pacer.wait().await, "the output after arming ends the wait");
        assert_eq!(pacer.timeouts(), 1);
    }
}
