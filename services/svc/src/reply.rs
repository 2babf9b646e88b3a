//! Answering queries and publishing in the one way every service uses: msgpack payloads with the
//! `application/octet-stream;msgpack` encoding, errors as encoded [`ErrorReply`]s.

use tracing::{debug, warn};
use vitastar_proto::{ENCODING_SCHEMA, ErrorReply, Message, decode, encode};
use zenoh::Session;
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh::query::Query;

/// The encoding of every protocol message: `application/octet-stream;msgpack`.
pub fn msgpack() -> Encoding {
    Encoding::APPLICATION_OCTET_STREAM.with_schema(ENCODING_SCHEMA)
}

/// Replies with an encoded message on the query's key.
pub async fn ok<T: Message>(query: &Query, msg: &T) {
    let bytes = match encode(msg) {
        Ok(b) => b,
        Err(e) => {
            error(query, &ErrorReply::from(e)).await;
            return;
        }
    };
    if let Err(e) = query
        .reply(query.key_expr().clone(), bytes)
        .encoding(msgpack())
        .await
    {
        warn!(key = %query.key_expr(), "cannot send reply: {e}");
    }
}

/// Replies with an error (an encoded [`ErrorReply`]).
pub async fn error(query: &Query, error: &ErrorReply) {
    debug!(key = %query.key_expr(), %error, "error reply");
    let bytes = encode(error).unwrap_or_else(|_| error.to_string().into_bytes());
    if let Err(e) = query.reply_err(bytes).encoding(msgpack()).await {
        warn!(key = %query.key_expr(), "cannot send error reply: {e}");
    }
}

/// Replies with the message, or with the error.
pub async fn result<T: Message>(query: &Query, result: &Result<T, ErrorReply>) {
    match result {
        Ok(msg) => ok(query, msg).await,
        Err(e) => error(query, e).await,
    }
}

/// Encodes `msg` and puts it on `key`, waiting for room rather than dropping it when the link
/// is congested. A message that cannot be encoded or sent is logged and dropped.
pub async fn publish<T: Message>(session: &Session, key: &str, msg: &T) {
    match encode(msg) {
        Ok(bytes) => {
            if let Err(e) = session
                .put(key, bytes)
                .encoding(msgpack())
                .congestion_control(CongestionControl::Block)
                .await
            {
                warn!(%key, "cannot publish {}: {e}", T::NAME);
            }
        }
        Err(e) => warn!(%key, "cannot encode {}: {e}", T::NAME),
    }
}

/// The payload of a query that carries a `T`, if any, checked against `T`'s payload limit
/// (`vitastar_proto::limits::max_payload_bytes`) before it is copied: a larger one is a
/// `BAD_REQUEST` error, logged.
pub fn payload_of<T: Message>(query: &Query) -> Result<Option<Vec<u8>>, ErrorReply> {
    let Some(p) = query.payload() else {
        return Ok(None);
    };
    if let Err(e) = vitastar_proto::limits::check_payload_len::<T>(p.len()) {
        warn!(key = %query.key_expr(), "query refused: {}", e.message);
        return Err(e);
    }
    Ok(Some(p.to_bytes().into_owned()))
}

/// Asks `key` with `request` as the payload and decodes the first reply as an `R`: `Ok(None)`
/// when nothing answered within `timeout`; `Err` with the answering service's error (as
/// [`error_reply`] reads it), or why the request could not be sent or the reply not decoded.
pub async fn ask<Q: Message, R: Message>(
    session: &Session,
    key: &str,
    request: &Q,
    timeout: std::time::Duration,
) -> Result<Option<R>, String> {
    let bytes = encode(request).map_err(|e| e.to_string())?;
    let replies = session
        .get(key)
        .payload(bytes)
        .encoding(msgpack())
        .timeout(timeout)
        .await
        .map_err(|e| e.to_string())?;
    let Ok(reply) = replies.recv_async().await else {
        return Ok(None);
    };
    match reply.result() {
        Ok(s) => decode::<R>(&s.payload().to_bytes())
            .map(Some)
            .map_err(|e| e.to_string()),
        Err(e) => Err(error_reply(&e.payload().to_bytes()).to_string()),
    }
}

/// The [`ErrorReply`] of an error reply's payload: the encoded message a service sent with
/// [`error`], or, for an error Zenoh made itself (a query timeout), its text with code `TIMEOUT`.
pub fn error_reply(payload: &[u8]) -> ErrorReply {
    decode::<ErrorReply>(payload).unwrap_or_else(|_| {
        ErrorReply::new(
            vitastar_proto::ErrorCode::Timeout,
            String::from_utf8_lossy(payload).into_owned(),
        )
    })
}
