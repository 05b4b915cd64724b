//! Per-frame work off the event loop (matching a pair, registering a depth image, logging a frame): one
//! job in flight, awaited inside `tokio::select!` without busy-polling, and newest-wins queueing.

use tokio::task::{JoinError, JoinHandle};

/// Runs blocking per-frame work on tokio's blocking pool, one job at a time. Work submitted while a job
/// runs waits in a single slot; newer work replaces it (counted in [`NewestWins::skipped`]), so a slow
/// stage processes the newest frame next instead of queueing stale ones.
pub struct NewestWins<T> {
    running: Option<JoinHandle<T>>,
    waiting: Option<Box<dyn FnOnce() -> T + Send>>,
    skipped: u64,
}

impl<T: Send + 'static> Default for NewestWins<T> {
    fn default() -> Self {
        NewestWins {
            running: None,
            waiting: None,
            skipped: 0,
        }
    }
}

impl<T: Send + 'static> NewestWins<T> {
    pub fn new() -> Self {
        Self::default()
    }

    /// Starts `work` now when idle; otherwise it waits, replacing (and counting) work that waited.
    pub fn submit(&mut self, work: impl FnOnce() -> T + Send + 'static) {
        if self.running.is_none() {
            self.running = Some(tokio::task::spawn_blocking(work));
        } else if self.waiting.replace(Box::new(work)).is_some() {
            self.skipped += 1;
        }
    }

    /// Resolves with the result of the running job and starts the waiting one; never resolves while
    /// idle, so a `select!` arm on it just stays quiet.
    pub async fn finished(&mut self) -> Result<T, JoinError> {
        let result = finished(&mut self.running).await;
        self.running = self.waiting.take().map(tokio::task::spawn_blocking);
        result
    }

    /// Whether a job is running or waiting.
    pub fn busy(&self) -> bool {
        self.running.is_some() || self.waiting.is_some()
    }

    /// Work replaced by newer work before it started.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// At shutdown: the results of the running and the waiting job, so accepted work is not lost.
    pub async fn drain(mut self) -> Vec<Result<T, JoinError>> {
        let mut out = Vec::new();
        while self.busy() {
            out.push(self.finished().await);
        }
        out
    }
}

/// Resolves when the job in `slot` finishes; never resolves while the slot is empty, so the select arm
/// simply stays idle. The caller empties the slot when it takes the result.
pub async fn finished<T>(slot: &mut Option<JoinHandle<T>>) -> Result<T, JoinError> {
    match slot.as_mut() {
        Some(handle) => handle.await,
        None => std::future::pending().await,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn waits_for_the_job_and_idles_without_one() {
        let mut slot = Some(tokio::spawn(async { 7 }));
        assert_eq!(finished(&mut slot).await.unwrap(), 7);
        let mut empty: Option<JoinHandle<u8>> = None;
        let idle = tokio::time::timeout(std::time::Duration::from_millis(20), finished(&mut empty)).await;
        assert!(idle.is_err(), "an empty slot never resolves");
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn newest_wins_runs_one_job_and_keeps_only_the_newest_waiting() {
        let mut jobs = NewestWins::new();
        let (go, gate) = std::sync::mpsc::channel::<()>();
        jobs.submit(move || {
            gate.recv().unwrap();
            1
        });
        jobs.submit(|| 2);
        jobs.submit(|| 3);
        assert_eq!(jobs.skipped(), 1, "2 was replaced by 3 before it started");
        go.send(()).unwrap();
        assert_eq!(jobs.finished().await.unwrap(), 1);
        assert_eq!(
            jobs.finished().await.unwrap(),
            3,
            "the waiting job started by itself"
        );
        assert!(!jobs.busy());
        let idle = tokio::time::timeout(std::time::Duration::from_millis(20), jobs.finished()).await;
        assert!(idle.is_err(), "idle never resolves");
        jobs.submit(|| 4);
        jobs.submit(|| 5);
        let rest: Vec<i32> = jobs.drain().await.into_iter().map(Result::unwrap).collect();
        assert_eq!(rest, [4, 5], "drain keeps what was accepted");
    }
}
