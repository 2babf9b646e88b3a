//! Subscriptions that hand decoded messages to a handler, and the map-changed watch that the
//! services caching maps (astar-search, guidance-inference) share.

use tracing::warn;
use vitastar_proto::{MapChanged, Message, decode, keys, limits};
use zenoh::Session;
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;

/// Subscribes to `key` and calls `handler` with the key and the decoded message of every sample;
/// a sample larger than `T`'s payload limit (`vitastar_proto::limits::max_payload_bytes`) is
/// dropped with a log before it is copied or decoded, and one that does not decode as a `T` is
/// logged and dropped.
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
        .callback(move |sample| match decode_sample::<T>(&sample) {
            Ok(msg) => handler(sample.key_expr().as_str(), msg),
            Err(e) => warn!(key = %sample.key_expr(), "dropped: {e}"),
        })
        .await
        .map_err(crate::zerr)
}

/// Decodes a sample's payload as a `T`, after checking its size against `T`'s limit
/// (`vitastar_proto::limits::max_payload_bytes`): a larger payload is neither copied nor
/// decoded. The error says why, for the log.
pub fn decode_sample<T: Message>(sample: &Sample) -> Result<T, String> {
    limits::check_payload_len::<T>(sample.payload().len()).map_err(|e| e.message)?;
    decode::<T>(&sample.payload().to_bytes()).map_err(|e| format!("undecodable {}: {e}", T::NAME))
}

/// Calls `on_change` with every map change announced on `vitastar/map/*/changed` (map-ingest
/// announces each stored revision there), as [`subscribe`] does.
pub async fn watch_map_changes(
    session: &Session,
    on_change: impl Fn(MapChanged) + Send + Sync + 'static,
) -> anyhow::Result<Subscriber<()>> {
    subscribe(session, keys::MAP_CHANGED_ANY, move |_, c| on_change(c)).await
}
