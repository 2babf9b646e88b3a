//! Subscriptions that hand decoded messages to a handler, and the map-changed watch that the
//! services caching maps (astar-search, guidance-inference) share.

use tracing::warn;
use vitastar_proto::{MapChanged, Message, decode, keys};
use zenoh::Session;
use zenoh::pubsub::Subscriber;

/// Subscribes to `key` and calls `handler` with the key and the decoded message of every sample;
/// a sample that does not decode as a `T` is logged and dropped.
///
/// The handler runs on Zenoh's receiving thread, one sample after the other: it must not block
/// (spawn a task for longer work). The subscription ends when the returned subscriber is dropped.
pub async fn subscribe<T: Message + 'static>(
    session: &Session,
    key: &str,
    handler: impl Fn(&str, T) + Send + Sync + 'static,
) -> anyhow::Result<Subscriber<()>> {
    session
        .declare_subscriber(key)
        .callback(
            move |sample| match decode::<T>(&sample.payload().to_bytes()) {
                Ok(msg) => handler(sample.key_expr().as_str(), msg),
                Err(e) => warn!(key = %sample.key_expr(), "undecodable {}: {e}", T::NAME),
            },
        )
        .await
        .map_err(crate::zerr)
}

/// Calls `on_change` with every map change announced on `vitastar/map/*/changed` (map-ingest
/// announces each stored revision there), as [`subscribe`] does.
pub async fn watch_map_changes(
    session: &Session,
    on_change: impl Fn(MapChanged) + Send + Sync + 'static,
) -> anyhow::Result<Subscriber<()>> {
    subscribe(session, keys::MAP_CHANGED_ANY, move |_, c| on_change(c)).await
}
