//! The planner link: whether the planner side (router and astar-search, over the robot's
//! link) answers. The rules that follow from it are the executor's ("Link to the planner").
//!
//! Every `--link-probe-ms` the adapter asks, on its own Zenoh session, for the liveliness
//! token of astar-search (`vitastar/alive/astar-search/*`). The router answers from the tokens
//! it holds, so the query and its answer cross the robot link; no answer within the probe
//! period, or no token (astar-search is gone), is a failed probe. [`LinkWatch`] turns probe
//! results into events: down once no probe succeeded for `execution.link_timeout_s`, up at the
//! first success after that. The link is taken as up at start, so a planner that does not
//! answer within the first `link_timeout_s` counts as lost like any later loss.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tracing::debug;
use vitastar_proto::keys;
use vitastar_svc::zenoh::Session;

use crate::adapter::Event;

/// Probe results → link changes (pure).
#[derive(Debug)]
pub struct LinkWatch {
    timeout: Duration,
    last_ok: Instant,
    down_since: Option<Instant>,
}

impl LinkWatch {
    /// A watch that takes the link as up at `now`; down after `timeout` without a success.
    pub fn new(timeout: Duration, now: Instant) -> Self {
        Self {
            timeout,
            last_ok: now,
            down_since: None,
        }
    }

    /// Whether the link counts as up.
    pub fn is_up(&self) -> bool {
        self.down_since.is_none()
    }

    /// One probe's result at `now` (`Err`: why it failed). Returns the change, if any: whether
    /// the link is up now, and what was seen.
    pub fn probe(&mut self, result: Result<(), String>, now: Instant) -> Option<(bool, String)> {
        match result {
            Ok(()) => {
                self.last_ok = now;
                let since = self.down_since.take()?;
                Some((
                    true,
                    format!(
                        "astar-search answered again after {:.1} s",
                        now.saturating_duration_since(since).as_secs_f64()
                    ),
                ))
            }
            Err(e) => {
                let silent = now.saturating_duration_since(self.last_ok);
                if self.down_since.is_some() || silent < self.timeout {
                    return None;
                }
                self.down_since = Some(now);
                Some((
                    false,
                    format!(
                        "no answer from astar-search over the robot link for {:.1} s (limit {:.1} s; last probe: {e})",
                        silent.as_secs_f64(),
                        self.timeout.as_secs_f64()
                    ),
                ))
            }
        }
    }
}

/// The link state shared with the `GetPlan` service: `Some(why)` while the planner is
/// unreachable.
#[derive(Clone, Debug, Default)]
pub struct SharedLink(Arc<Mutex<Option<String>>>);

impl SharedLink {
    /// Why the planner is unreachable, `None` while it is reachable.
    pub fn down(&self) -> Option<String> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    fn set(&self, down: Option<String>) {
        *self.0.lock().unwrap_or_else(|e| e.into_inner()) = down;
    }
}

/// One probe: the liveliness query for astar-search's token, answered within `timeout`.
pub async fn probe(session: &Session, key: &str, timeout: Duration) -> Result<(), String> {
    let t0 = Instant::now();
    let replies = session
        .liveliness()
        .get(key)
        .timeout(timeout)
        .await
        .map_err(|e| format!("the liveliness query failed: {e}"))?;
    // The channel ends at the query's timeout at the latest; the margin only guards that.
    let margin = Duration::from_millis(200);
    match tokio::time::timeout(timeout + margin, replies.recv_async()).await {
        Ok(Ok(reply)) => reply.result().map(|_| ()).map_err(|e| {
            format!(
                "error reply: {}",
                e.payload().try_to_string().unwrap_or_default()
            )
        }),
        Ok(Err(_)) if t0.elapsed() + Duration::from_millis(50) < timeout => {
            Err("the router knows no astar-search token".into())
        }
        _ => Err(format!("no answer within {} ms", timeout.as_millis())),
    }
}

/// Probes every `period` (each probe waits at most `period`) and reports changes as
/// [`Event::PlannerLink`] on `tx`, and in `shared`; ends when `tx` is closed.
pub async fn watch(
    session: Session,
    period: Duration,
    timeout: Duration,
    shared: SharedLink,
    tx: crate::ros::EventSender,
) {
    let key = match keys::alive_any(keys::service::ASTAR_SEARCH) {
        Ok(k) => k,
        Err(e) => {
            tracing::error!("no planner link watch: {e}");
            return;
        }
    };
    let mut w = LinkWatch::new(timeout, Instant::now());
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        tick.tick().await;
        let r = probe(&session, &key, period).await;
        if let Err(e) = &r {
            debug!("planner link probe failed: {e}");
        }
        let now = Instant::now();
        if let Some((up, why)) = w.probe(r, now) {
            shared.set((!up).then(|| why.clone()));
            if tx.send((Event::PlannerLink { up, why }, now)).is_err() {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn down_after_the_timeout_without_an_answer_and_up_at_the_first_answer() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        let mut w = LinkWatch::new(Duration::from_secs(2), t0);
        assert!(w.is_up());
        assert_eq!(w.probe(Ok(()), ms(500)), None);
        // Failures for less than the timeout since the last answer: still up.
        assert_eq!(w.probe(Err("x".into()), ms(1000)), None);
        assert_eq!(w.probe(Err("x".into()), ms(2400)), None);
        let (up, why) = w.probe(Err("no answer".into()), ms(2600)).unwrap();
        assert!(!up && !w.is_up());
        assert!(
            why.contains("for 2.1 s") && why.contains("no answer"),
            "{why}"
        );
        // Reported once.
        assert_eq!(w.probe(Err("x".into()), ms(3000)), None);
        let (up, why) = w.probe(Ok(()), ms(7600)).unwrap();
        assert!(up && w.is_up());
        assert!(why.contains("after 5.0 s"), "{why}");
        assert_eq!(w.probe(Ok(()), ms(8000)), None);
        // The clock starts again from the last answer.
        assert_eq!(w.probe(Err("x".into()), ms(9900)), None);
        assert!(w.probe(Err("x".into()), ms(10_100)).is_some());
    }

    #[test]
    fn a_silent_start_counts_from_the_start() {
        let t0 = Instant::now();
        let mut w = LinkWatch::new(Duration::from_secs(1), t0);
        assert_eq!(
            w.probe(Err("x".into()), t0 + Duration::from_millis(900)),
            None
        );
        assert!(
            w.probe(Err("x".into()), t0 + Duration::from_millis(1100))
                .is_some_and(|(up, _)| !up)
        );
    }

    #[test]
    fn shared_link_tells_why_it_is_down() {
        let s = SharedLink::default();
        assert_eq!(s.down(), None);
        s.set(Some("gone".into()));
        assert_eq!(s.clone().down().as_deref(), Some("gone"));
    }
}
