//! The one piece of off-loop work a node has in flight (matching a pair, logging a frame): awaiting it
//! inside `tokio::select!` without busy-polling when there is none.

use tokio::task::{JoinError, JoinHandle};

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
}
