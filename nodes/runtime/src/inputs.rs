//! The pieces of every node's event loop: subscriptions tagged into one stream of the node's input enum,
//! the arm that drops (and reports) a message that does not decode, and the shutdown future to select on.
//!
//! A node's wiring then reads like dora's node template: `let mut inputs = merge(vec![tagged(&a, In::A),
//! tagged(&b, In::B)]);` and one `select!` with `Some(msg) = inputs.next() => match decoded(msg, …)`.

use futures::stream::{BoxStream, SelectAll};
use futures::StreamExt as _;
use ros2_client::{ReadResult, Subscription};

use crate::Throttle;

/// One stream of a node's inputs, whichever subscription delivers.
pub type Inputs<'a, T> = SelectAll<BoxStream<'a, ReadResult<T>>>;

/// The messages of `sub`, each made into the node's input by `tag` (an enum variant, usually).
pub fn tagged<'a, M, T>(
    sub: &'a Subscription<M>,
    tag: impl Fn(M) -> T + Send + 'a,
) -> BoxStream<'a, ReadResult<T>>
where
    M: 'static + serde::de::DeserializeOwned + Send + Sync,
{
    sub.async_stream()
        .map(move |m| m.map(|(msg, _)| tag(msg)))
        .boxed()
}

/// The messages of every reader in `subs` (the two of [`crate::RosNode::subscribe_streamed_or_latched`],
/// say), each made into the node's input by `tag`.
pub fn tagged_all<'a, M, T>(
    subs: &'a [Subscription<M>],
    tag: impl Fn(M) -> T + Clone + Send + 'a,
) -> Vec<BoxStream<'a, ReadResult<T>>>
where
    M: 'static + serde::de::DeserializeOwned + Send + Sync,
{
    subs.iter().map(|sub| tagged(sub, tag.clone())).collect()
}

/// Several tagged streams as one.
pub fn merge<'a, T>(streams: impl IntoIterator<Item = BoxStream<'a, ReadResult<T>>>) -> Inputs<'a, T> {
    futures::stream::select_all(streams)
}

/// The message, or `None` after a rate-limited warning naming `what` did not decode (the loop goes on).
pub fn decoded<T>(msg: ReadResult<T>, throttle: &mut Throttle, what: &str) -> Option<T> {
    match msg {
        Ok(m) => Some(m),
        Err(e) => {
            throttle.warn("decode", format!("dropped {what} that does not decode: {e:?}"));
            None
        }
    }
}

/// SIGINT or SIGTERM, ready to select on by `&mut` in every turn of the loop.
pub fn shutdown() -> std::pin::Pin<Box<dyn std::future::Future<Output = ()> + Send>> {
    Box::pin(crate::shutdown::signal())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decoded_passes_messages_and_drops_errors() {
        let mut throttle = Throttle::new(std::time::Duration::from_secs(5));
        assert_eq!(decoded::<u8>(Ok(3), &mut throttle, "a number"), Some(3));
        let bad: ReadResult<u8> = Err(ros2_client::ReadError::Deserialization {
            reason: "short".into(),
        });
        assert_eq!(decoded(bad, &mut throttle, "a number"), None);
    }
}
