//! Bounds on what a peer may send, in one place. A request beyond them gets a coded error
//! (`BAD_REQUEST`, 250) before any work is done on it; a publication beyond them is logged
//! and dropped. Every error message quotes at most [`MAX_QUOTE_BYTES`] of any input.
//!
//! | what | limit | unit |
//! |---|---|---|
//! | map, robot, model, service and instance ids | [`MAX_ID_LEN`] = 64 | bytes (one key chunk, see [`crate::keys::validate_id`]) |
//! | `frame_id` of a request, goal or pose | [`MAX_FRAME_ID_LEN`] = 128 | bytes |
//! | name of a selector parameter | [`MAX_PARAM_NAME_LEN`] = 32 | bytes |
//! | goal `tolerance` | [`MAX_TOLERANCE_M`] = 5 | metres |
//! | obstacle `inflation_radius_m` | [`MAX_INFLATION_RADIUS_M`] = 5 | metres |
//! | input quoted by an error message | [`MAX_QUOTE_BYTES`] = 128 | bytes |
//! | message of an [`crate::ErrorReply`] | [`MAX_ERROR_MESSAGE_BYTES`] = 1024 | bytes |
//! | payload of each message type | [`max_payload_bytes`] (64 KiB to 128 MiB + 64 KiB) | bytes |
//! | Zenoh message (`transport/link/rx/max_message_size`) | [`ZENOH_MAX_MESSAGE_SIZE`] = 134,348,800 | bytes |
//! | `timeout_ms` of a plan, guidance or goal request | 1..=[`MAX_TIMEOUT_MS`] = 600,000 | milliseconds |
//!
//! ## Deadlines
//!
//! Every request may carry its budget (`timeout_ms`, relative: clocks of two hosts need not
//! agree), and each service passes on what is left of it. The chain, in one place:
//!
//! - astar-search gives a plan request at most `--plan-timeout-ms`
//!   ([`DEFAULT_PLAN_BUDGET_MS`] = 8 s) or the request's own `timeout_ms`, whichever is less:
//!   the map fetch (at most `--map-timeout-ms`, [`DEFAULT_MAP_TIMEOUT_MS`]), the guidance (at
//!   most `--guidance-timeout-ms`, [`DEFAULT_GUIDANCE_TIMEOUT_MS`]) and the search share it,
//!   and the query is answered `TIMEOUT` when it runs out;
//! - guidance-inference gets what is left in its request and drops the work when it is gone
//!   before the network starts (`TIMEOUT`);
//! - a robot (the ROS adapter, the mock robot) waits for a plan at least
//!   [`MIN_ROBOT_PLAN_TIMEOUT_MS`] = the plan budget and [`PLAN_REPLY_MARGIN_MS`] for the
//!   answer to travel back, so the planner always answers (a plan or a coded error) before
//!   the robot gives up. The adapter sends its own timeout less that margin as its goal's
//!   `timeout_ms`.

use crate::error::{ErrorCode, ErrorReply};
use crate::guidance::GridOptionsMsg;

pub use crate::keys::MAX_ID_LEN;

/// Longest `frame_id` accepted, in bytes. ROS frame names (`map`, `odom`, `spot/body`) are far
/// shorter; the bound keeps a request's frame from inflating the error reply or the plan.
pub const MAX_FRAME_ID_LEN: usize = 128;

/// Longest selector parameter name, in bytes (the known ones are at most 9). Longer names are
/// refused as unknown, quoted cut to [`MAX_QUOTE_BYTES`].
pub const MAX_PARAM_NAME_LEN: usize = 32;

/// Largest goal tolerance, metres: an occupied goal is moved to the nearest free cell within
/// this radius. 5 m is ten times a legged robot's footprint, and the search for the nearest free
/// cell stays under a millisecond at 5 cm cells (about 31,000 cells).
pub const MAX_TOLERANCE_M: f64 = 5.0;

/// Largest obstacle inflation radius, metres (the robot's footprint radius: Spot's is about
/// 0.55 m). Inflation costs time in proportion to the radius squared per obstacle cell.
pub const MAX_INFLATION_RADIUS_M: f64 = 5.0;

/// Most bytes of any input an error message or a log line quotes: a longer input is cut at a
/// character boundary and marked with its full length, so a 1 MB field gives an error message
/// of about 250 bytes at most.
pub const MAX_QUOTE_BYTES: usize = 128;

/// Longest message an [`ErrorReply`] carries, in bytes; [`ErrorReply::new`] cuts longer ones
/// (a decoder's message can echo a field of the payload).
pub const MAX_ERROR_MESSAGE_BYTES: usize = 1024;

/// Cells of the largest map accepted anywhere (`vitastar_core::geometry::MAX_CELLS`, 2^26).
pub const MAX_MAP_CELLS: usize = vitastar_core::geometry::MAX_CELLS as usize;

/// Room for a message's fields around its bulk data (ids, info, msgpack headers), bytes.
pub const HEADER_BYTES: usize = 64 << 10;

/// Largest payload of a message without bulk data (poses, goals, statuses, plan and guidance
/// requests, errors, map announcements and acks), bytes: 64 KiB.
pub const MAX_SMALL_PAYLOAD_BYTES: usize = 64 << 10;

/// Largest [`crate::MapMsg`] payload, bytes: one byte a cell as msgpack `bin`, for
/// [`MAX_MAP_CELLS`] cells, plus [`HEADER_BYTES`] (64 MiB + 64 KiB).
pub const MAX_MAP_PAYLOAD_BYTES: usize = MAX_MAP_CELLS + HEADER_BYTES;

/// Largest [`crate::GuidanceReply`] payload, bytes: two bytes a cell for [`MAX_MAP_CELLS`]
/// cells, plus [`HEADER_BYTES`] (128 MiB + 64 KiB). The largest legal message of the protocol.
pub const MAX_GUIDANCE_PAYLOAD_BYTES: usize = 2 * MAX_MAP_CELLS + HEADER_BYTES;

/// Largest [`crate::Plan`] or [`crate::RobotPlan`] payload, bytes: 64 MiB, about two million
/// poses of 34 bytes.
pub const MAX_PLAN_PAYLOAD_BYTES: usize = 64 << 20;

/// Largest [`crate::MapList`] payload, bytes: 4 MiB.
pub const MAX_MAP_LIST_PAYLOAD_BYTES: usize = 4 << 20;

/// The `transport/link/rx/max_message_size` of every Zenoh configuration in `deploy/zenoh/`,
/// bytes: the largest legal message ([`MAX_GUIDANCE_PAYLOAD_BYTES`]) and 64 KiB for Zenoh's
/// own headers and an attachment. Zenoh drops a larger message before reassembling it (its
/// default is 1 GiB).
pub const ZENOH_MAX_MESSAGE_SIZE: usize = MAX_GUIDANCE_PAYLOAD_BYTES + (64 << 10);

/// Largest `timeout_ms` a request may carry, milliseconds (10 minutes): longer budgets are
/// refused with `BAD_REQUEST`.
pub const MAX_TIMEOUT_MS: u32 = 600_000;

/// astar-search's default wait for map-ingest (`--map-timeout-ms`), milliseconds.
pub const DEFAULT_MAP_TIMEOUT_MS: u32 = 3_000;

/// astar-search's default wait for guidance-inference (`--guidance-timeout-ms`), milliseconds.
pub const DEFAULT_GUIDANCE_TIMEOUT_MS: u32 = 10_000;

/// astar-search's default budget of one plan request, all steps together
/// (`--plan-timeout-ms`), milliseconds: the map fetch and the guidance each get at most what
/// is left of it.
pub const DEFAULT_PLAN_BUDGET_MS: u32 = 8_000;

/// Time allowed for a plan to travel back to a robot after the planner's budget, milliseconds.
pub const PLAN_REPLY_MARGIN_MS: u32 = 1_000;

/// The shortest time a robot may wait for a plan, milliseconds: [`DEFAULT_PLAN_BUDGET_MS`] +
/// [`PLAN_REPLY_MARGIN_MS`] (9 s). A robot waiting less would give up on plans the planner is
/// still allowed to make.
pub const MIN_ROBOT_PLAN_TIMEOUT_MS: u32 = DEFAULT_PLAN_BUDGET_MS + PLAN_REPLY_MARGIN_MS;

// The chain holds by construction: checked when the crate compiles.
const _: () = assert!(DEFAULT_MAP_TIMEOUT_MS < DEFAULT_PLAN_BUDGET_MS);
const _: () = assert!(MIN_ROBOT_PLAN_TIMEOUT_MS <= MAX_TIMEOUT_MS);

/// Checks an optional `timeout_ms` (`what` names the field): absent, or 1..=[`MAX_TIMEOUT_MS`].
pub fn check_timeout_ms(what: &str, t: Option<u32>) -> Result<(), ErrorReply> {
    match t {
        Some(ms) if !(1..=MAX_TIMEOUT_MS).contains(&ms) => Err(bad(format!(
            "{what} must be milliseconds in 1..={MAX_TIMEOUT_MS}, got {ms}"
        ))),
        _ => Ok(()),
    }
}

/// The largest payload accepted for the message type named `message` ([`crate::Message::NAME`]),
/// bytes; checked before the payload is copied or decoded. Unknown names get the small limit.
///
/// | message | limit |
/// |---|---|
/// | `MapMsg` | [`MAX_MAP_PAYLOAD_BYTES`] (64 MiB + 64 KiB) |
/// | `GuidanceReply` | [`MAX_GUIDANCE_PAYLOAD_BYTES`] (128 MiB + 64 KiB) |
/// | `Plan`, `RobotPlan` | [`MAX_PLAN_PAYLOAD_BYTES`] (64 MiB) |
/// | `MapList` | [`MAX_MAP_LIST_PAYLOAD_BYTES`] (4 MiB) |
/// | every other message | [`MAX_SMALL_PAYLOAD_BYTES`] (64 KiB) |
pub fn max_payload_bytes(message: &str) -> usize {
    match message {
        "MapMsg" => MAX_MAP_PAYLOAD_BYTES,
        "GuidanceReply" => MAX_GUIDANCE_PAYLOAD_BYTES,
        "Plan" | "RobotPlan" => MAX_PLAN_PAYLOAD_BYTES,
        "MapList" => MAX_MAP_LIST_PAYLOAD_BYTES,
        _ => MAX_SMALL_PAYLOAD_BYTES,
    }
}

/// Checks that a payload of `len` bytes is within [`max_payload_bytes`] for `T`: an error
/// `BAD_REQUEST` that says so otherwise.
pub fn check_payload_len<T: crate::Message>(len: usize) -> Result<(), ErrorReply> {
    let max = max_payload_bytes(T::NAME);
    if len > max {
        return Err(bad(format!(
            "a {} payload is {len} bytes, at most {max} are accepted",
            T::NAME
        )));
    }
    Ok(())
}

/// `s` as an error message quotes it: unchanged up to [`MAX_QUOTE_BYTES`], else its first
/// characters (at most that many bytes) followed by `… (N bytes)`.
pub fn quote(s: &str) -> std::borrow::Cow<'_, str> {
    cut(s, MAX_QUOTE_BYTES)
}

/// `s` cut at a character boundary to at most `max` bytes, marked with its full length.
pub(crate) fn cut(s: &str, max: usize) -> std::borrow::Cow<'_, str> {
    if s.len() <= max {
        return s.into();
    }
    let mut end = max;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}… ({} bytes)", &s[..end], s.len()).into()
}

fn bad(message: String) -> ErrorReply {
    ErrorReply::new(ErrorCode::BadRequest, message)
}

/// Checks a `frame_id` (`what` names the field in the error): at most [`MAX_FRAME_ID_LEN`]
/// bytes.
pub fn check_frame_id(what: &str, frame: &str) -> Result<(), ErrorReply> {
    if frame.len() > MAX_FRAME_ID_LEN {
        return Err(bad(format!(
            "{what} is {} bytes long, at most {MAX_FRAME_ID_LEN} are accepted: `{}`",
            frame.len(),
            quote(frame)
        )));
    }
    Ok(())
}

/// True for a goal tolerance that is accepted: finite, in metres, in `0..=MAX_TOLERANCE_M`.
pub fn tolerance_ok(t: f64) -> bool {
    t.is_finite() && (0.0..=MAX_TOLERANCE_M).contains(&t)
}

/// Checks grid options received from a peer (or given on a command line): a threshold in
/// `0..=100` percent and an inflation radius in `0..=MAX_INFLATION_RADIUS_M` metres.
pub fn check_grid_options(g: &GridOptionsMsg) -> Result<(), ErrorReply> {
    if !(g.threshold.is_finite() && (0.0..=100.0).contains(&g.threshold)) {
        return Err(bad(format!(
            "grid threshold must be a percentage in 0..=100, got {}",
            g.threshold
        )));
    }
    let r = g.inflation_radius_m;
    if !(r.is_finite() && (0.0..=MAX_INFLATION_RADIUS_M).contains(&r)) {
        return Err(bad(format!(
            "inflation radius must be metres in 0..={MAX_INFLATION_RADIUS_M}, got {r}"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ParamError, PlanRequest, Planner, PoseSpec};

    #[test]
    fn quotes_are_cut_at_a_character_boundary() {
        assert_eq!(quote("short"), "short");
        let long = "é".repeat(1_000_000);
        let q = quote(&long);
        assert!(q.len() <= MAX_QUOTE_BYTES + 32, "{}", q.len());
        assert!(q.ends_with("… (2000000 bytes)"), "{q}");
        assert!(q.starts_with("éé"));
    }

    fn request() -> PlanRequest {
        PlanRequest::new(
            "office01",
            PoseSpec::new(1.0, 1.0, None),
            PoseSpec::new(2.0, 2.0, Some(0.0)),
            Planner::Astar,
        )
    }

    const BASE: &str = "map=office01;start=1,1;goal=2,2,0";

    #[test]
    fn a_5_mb_frame_id_gets_a_short_coded_error() {
        let frame = "f".repeat(5 << 20);
        let mut req = request();
        req.frame_id = Some(frame.clone());
        let e = req.validate().unwrap_err();
        assert_eq!(e.code, ErrorCode::BadRequest);
        assert!(e.message.len() <= 250, "{} bytes", e.message.len());
        assert!(
            e.message.starts_with("frame_id is 5242880 bytes long"),
            "{e}"
        );

        let e = ErrorReply::from(
            PlanRequest::from_params(&format!("{BASE};frame={frame}")).unwrap_err(),
        );
        assert_eq!(e.code, ErrorCode::BadRequest);
        assert!(
            e.message.len() <= 250,
            "{} bytes: {}",
            e.message.len(),
            quote(&e.message)
        );
        assert!(e.message.contains("5242880 bytes"), "{e}");

        // The longest accepted frame goes through.
        req.frame_id = Some("f".repeat(MAX_FRAME_ID_LEN));
        req.validate().unwrap();
    }

    #[test]
    fn tolerances_out_of_bounds_are_coded_errors() {
        for t in ["1e308", "NaN", "-1", "inf", "5.0001"] {
            let e = ErrorReply::from(
                PlanRequest::from_params(&format!("{BASE};tolerance={t}")).unwrap_err(),
            );
            assert_eq!(e.code, ErrorCode::BadRequest, "{t}: {e}");
            assert_eq!(
                e.message,
                format!("parameter `tolerance`: expected metres in 0..=5, got `{t}`")
            );
        }
        for t in [1e308, f64::NAN, -1.0, f64::INFINITY] {
            let mut req = request();
            req.tolerance_m = Some(t);
            let e = req.validate().unwrap_err();
            assert_eq!(e.code, ErrorCode::BadRequest, "{t}: {e}");
            assert!(e.message.starts_with("parameter `tolerance`"), "{e}");
        }
        let ok = PlanRequest::from_params(&format!("{BASE};tolerance=5")).unwrap();
        assert_eq!(ok.tolerance_m, Some(MAX_TOLERANCE_M));
        ok.validate().unwrap();
    }

    #[test]
    fn inflation_radius_is_bounded() {
        let g = |r| GridOptionsMsg {
            threshold: 65.0,
            allow_unknown: false,
            inflation_radius_m: r,
        };
        for r in [1e308, f64::NAN, -0.1, 5.01] {
            let e = check_grid_options(&g(r)).unwrap_err();
            assert_eq!(e.code, ErrorCode::BadRequest);
            assert!(
                e.message
                    .starts_with("inflation radius must be metres in 0..=5"),
                "{e}"
            );
        }
        check_grid_options(&g(0.0)).unwrap();
        check_grid_options(&g(MAX_INFLATION_RADIUS_M)).unwrap();
        let mut t = g(0.0);
        t.threshold = f64::NAN;
        assert_eq!(
            check_grid_options(&t).unwrap_err().code,
            ErrorCode::BadRequest
        );
    }

    #[test]
    fn parameter_errors_quote_at_most_200_bytes_of_their_input() {
        let huge = "x".repeat(1 << 20);
        for params in [
            format!("map=office01;start={huge};goal=2,2"),
            format!("{BASE};planner={huge}"),
            format!("{BASE};tolerance={huge}"),
            format!("{BASE};cost_model={huge}"),
            format!("{BASE};cost_factor={huge}"),
            format!("{BASE};{huge}=1"),
            format!("map={huge};start=1,1;goal=2,2"),
            format!("{BASE};{huge}=1;{huge}=1"),
        ] {
            let e: ParamError = PlanRequest::from_params(&params).unwrap_err();
            let msg = e.to_string();
            assert!(msg.len() <= 250, "{} bytes: {}", msg.len(), quote(&msg));
            assert!(msg.contains("(1048576 bytes)"), "{msg}");
        }
        let mut req = request();
        req.map_id = huge.clone();
        let e = req.validate().unwrap_err();
        assert!(e.message.len() <= 250, "{}", e.message.len());
    }

    #[test]
    fn payload_limits_fit_the_largest_legal_messages() {
        use crate::{GuidanceReply, MapMsg, Message, PlanStatus, RobotPose};
        assert_eq!(MAX_MAP_PAYLOAD_BYTES, 67_174_400);
        assert_eq!(MAX_GUIDANCE_PAYLOAD_BYTES, 134_283_264);
        assert_eq!(max_payload_bytes(MapMsg::NAME), MAX_MAP_PAYLOAD_BYTES);
        assert_eq!(
            max_payload_bytes(GuidanceReply::NAME),
            MAX_GUIDANCE_PAYLOAD_BYTES
        );
        assert_eq!(max_payload_bytes(RobotPose::NAME), 65_536);
        check_payload_len::<PlanStatus>(65_536).unwrap();
        let e = check_payload_len::<PlanStatus>(65_537).unwrap_err();
        assert_eq!(e.code, ErrorCode::BadRequest);
        assert_eq!(
            e.message,
            "a PlanStatus payload is 65537 bytes, at most 65536 are accepted"
        );
        // Every Zenoh configuration of the deployment lowers the message size to the bound.
        for (name, text) in [
            ("router", include_str!("../../deploy/zenoh/router.json5")),
            (
                "router-acl",
                include_str!("../../deploy/zenoh/router-acl.json5"),
            ),
            ("client", include_str!("../../deploy/zenoh/client.json5")),
            ("make-certs.sh", include_str!("../../deploy/make-certs.sh")),
        ] {
            let line = format!("max_message_size: {ZENOH_MAX_MESSAGE_SIZE}");
            assert!(text.contains(&line), "{name} lacks `{line}`");
        }
    }

    #[test]
    fn timeout_parameters_are_bounded_milliseconds() {
        let r = PlanRequest::from_params(&format!("{BASE};timeout=2500")).unwrap();
        assert_eq!(r.timeout_ms, Some(2500));
        assert_eq!(PlanRequest::from_params(&r.to_params()).unwrap(), r);
        r.validate().unwrap();
        for t in ["0", "600001", "-5", "1e3", "x"] {
            let e = ErrorReply::from(
                PlanRequest::from_params(&format!("{BASE};timeout={t}")).unwrap_err(),
            );
            assert_eq!(e.code, ErrorCode::BadRequest, "{t}");
            assert_eq!(
                e.message,
                format!("parameter `timeout`: expected milliseconds in 1..=600000, got `{t}`")
            );
        }
        let mut req = request();
        req.timeout_ms = Some(0);
        assert_eq!(req.validate().unwrap_err().code, ErrorCode::BadRequest);
    }

    #[test]
    fn timeouts_are_bounded() {
        for t in [None, Some(1), Some(MAX_TIMEOUT_MS)] {
            check_timeout_ms("timeout_ms", t).unwrap();
        }
        for t in [0, MAX_TIMEOUT_MS + 1, u32::MAX] {
            let e = check_timeout_ms("timeout_ms", Some(t)).unwrap_err();
            assert_eq!(e.code, ErrorCode::BadRequest);
            assert_eq!(
                e.message,
                format!("timeout_ms must be milliseconds in 1..=600000, got {t}")
            );
        }
    }

    #[test]
    fn error_reply_messages_are_bounded() {
        let e = ErrorReply::new(ErrorCode::MalformedPayload, "y".repeat(1 << 20));
        assert!(
            e.message.len() <= MAX_ERROR_MESSAGE_BYTES + 32,
            "{}",
            e.message.len()
        );
        assert!(e.message.ends_with("(1048576 bytes)"));
        assert_eq!(
            ErrorReply::new(ErrorCode::Unknown, "short").message,
            "short"
        );
    }
}
