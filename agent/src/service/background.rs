//! The service's background work: the 10 Hz tick (facts whose memory
//! profile ran out expire), the sync thread and the watcher of the hub's
//! event stream.
//!
//! The one thing to know: there is one sync thread and it runs
//! `SyncClient::sync` (the same code as `agent sync`), so no second sync
//! implementation exists; every reason to sync (a staged change, after a
//! short debounce; a commit announced by the hub; a request; the periodic
//! timer; a retry) only sets a flag in [`Control`] and wakes that thread.
//! While the hub is unreachable, retries back off exponentially (1 s,
//! doubling, at most 60 s); a sync request waits for its own sync.

use super::{ServiceError, ServiceEvent, Shared};
use crate::sync::{SyncClient, SyncError, SyncSummary};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

const BACKOFF_FIRST: Duration = Duration::from_secs(1);
const BACKOFF_MAX: Duration = Duration::from_secs(60);

/// What `GET /status` says of the background sync.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SyncStatus {
    /// Syncs run since the service started.
    pub syncs: u64,
    /// When the last successful sync ended (milliseconds since the epoch).
    pub last_ok_ms: Option<u64>,
    /// The last successful sync's summary.
    pub last_summary: Option<SyncSummary>,
    /// The last sync's error, when it failed.
    pub last_error: Option<String>,
    /// Whether the hub answered the last sync.
    pub hub_reachable: Option<bool>,
    /// The current wait before a retry, in seconds (0 when none).
    pub backoff_s: f64,
    /// Live graphs published to the hub.
    pub live_published: u64,
}

#[derive(Default)]
struct State {
    /// A staged change waiting for its push, since when.
    changed_at: Option<Instant>,
    /// Sync requests made, and how many of them a finished sync served.
    requested: u64,
    served: u64,
    /// The hub announced a commit.
    pull: bool,
    /// A failed sync to retry, at this time.
    retry_at: Option<Instant>,
    /// A live graph to publish (the latest only).
    live: Option<String>,
    last: Option<Result<SyncSummary, (bool, String)>>,
    status: SyncStatus,
}

/// The flags the sync thread waits on.
#[derive(Default)]
pub(crate) struct Control {
    state: Mutex<State>,
    cv: Condvar,
}

impl Control {
    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A staged change: push it after the debounce.
    pub(crate) fn changed(&self) {
        let mut st = self.state();
        st.changed_at.get_or_insert_with(Instant::now);
        self.cv.notify_all();
    }

    /// Publishes a live graph at the next occasion.
    pub(crate) fn publish_live(&self, ntriples: String) {
        self.state().live = Some(ntriples);
        self.cv.notify_all();
    }

    pub(crate) fn wake(&self) {
        self.cv.notify_all();
    }

    pub(crate) fn set_error(&self, e: String) {
        self.state().status.last_error = Some(e);
    }

    pub(crate) fn status(&self) -> SyncStatus {
        self.state().status.clone()
    }

    /// Asks for a sync and waits until one that started after the request
    /// ends; its result.
    pub(crate) fn request_and_wait(&self, stop: &AtomicBool) -> Result<SyncSummary, ServiceError> {
        let mut st = self.state();
        st.requested += 1;
        let ticket = st.requested;
        self.cv.notify_all();
        while st.served < ticket {
            if stop.load(Ordering::SeqCst) {
                return Err(ServiceError::Stopping);
            }
            st = self
                .cv
                .wait_timeout(st, Duration::from_millis(200))
                .map(|(g, _)| g)
                .unwrap_or_else(|e| e.into_inner().0);
        }
        match st.last.clone() {
            Some(Ok(s)) => Ok(s),
            Some(Err((unreachable, message))) => Err(ServiceError::SyncFailed {
                unreachable,
                message,
            }),
            None => Err(ServiceError::Stopping),
        }
    }
}

/// Expires facts and runs the full reasoner over changed models, until
/// the service stops.
pub(crate) fn tick(shared: &Shared) {
    while !shared.stop.load(Ordering::SeqCst) {
        std::thread::sleep(shared.options.tick_every);
        if let Ok(mut kb) = shared.kb.lock()
            && let Err(e) = kb.tick()
        {
            tracing::warn!("knowledge base tick: {e}");
        }
    }
}

/// What woke the sync thread.
struct Job {
    sync: bool,
    ticket: u64,
    live: Option<String>,
}

/// The sync thread.
pub(crate) fn sync_loop(shared: &Shared, client: SyncClient) {
    let every = shared.options.sync_every;
    let mut next_periodic = Instant::now();
    let mut backoff: Option<Duration> = None;
    loop {
        let Some(job) = next_job(shared, every, next_periodic) else {
            return;
        };
        if job.sync {
            let result = match shared.kb.lock() {
                Ok(mut kb) => client.sync(&mut kb),
                Err(_) => return,
            };
            let now = Instant::now();
            if let Some(e) = every {
                next_periodic = now + e;
            }
            let mut st = shared.sync.state();
            st.status.syncs += 1;
            let event = match &result {
                Ok(summary) => {
                    backoff = None;
                    st.retry_at = None;
                    st.status.backoff_s = 0.0;
                    st.status.hub_reachable = Some(true);
                    st.status.last_error = None;
                    st.status.last_ok_ms = Some(now_ms());
                    st.status.last_summary = Some(summary.clone());
                    ServiceEvent::Sync {
                        ok: true,
                        summary: Some(summary.clone()),
                        error: None,
                        retry_in_s: None,
                    }
                }
                Err(e) => {
                    let wait = backoff.map_or(BACKOFF_FIRST, |b| (b * 2).min(BACKOFF_MAX));
                    backoff = Some(wait);
                    st.retry_at = Some(now + wait);
                    st.status.backoff_s = wait.as_secs_f64();
                    st.status.hub_reachable = Some(!e.is_unreachable());
                    st.status.last_error = Some(e.to_string());
                    ServiceEvent::Sync {
                        ok: false,
                        summary: None,
                        error: Some(e.to_string()),
                        retry_in_s: Some(wait.as_secs_f64()),
                    }
                }
            };
            st.last = Some(result.map_err(|e: SyncError| (e.is_unreachable(), e.to_string())));
            st.served = st.served.max(job.ticket);
            shared.sync.cv.notify_all();
            drop(st);
            let _ = shared.events.send(event);
        }
        if let Some(text) = job.live {
            let robot = match shared.kb.lock() {
                Ok(kb) => kb.config().robot.to_string(),
                Err(_) => return,
            };
            match client
                .hub()
                .put_live(&robot, &text, shared.options.live_ttl)
            {
                Ok(()) => shared.sync.state().status.live_published += 1,
                Err(e) => {
                    tracing::info!("live graph not published: {e}");
                    // Kept for the next occasion unless a newer one came.
                    let mut st = shared.sync.state();
                    if st.live.is_none() && !e.is_rejection() {
                        st.live = Some(text);
                        let wait = backoff.unwrap_or(BACKOFF_FIRST);
                        st.retry_at = Some(st.retry_at.map_or(Instant::now() + wait, |t| t));
                    }
                }
            }
        }
    }
}

/// Waits until there is something to do; `None` when the service stops.
fn next_job(shared: &Shared, every: Option<Duration>, next_periodic: Instant) -> Option<Job> {
    let debounce = shared.options.debounce;
    let mut st = shared.sync.state();
    loop {
        if shared.stop.load(Ordering::SeqCst) {
            return None;
        }
        let now = Instant::now();
        let change_due = st.changed_at.map(|t| t + debounce);
        let requested = st.requested > st.served;
        let in_backoff = st.retry_at.is_some_and(|t| now < t);
        let due = |t: Option<Instant>| t.is_some_and(|t| now >= t);
        let sync = requested
            || (!in_backoff
                && (due(change_due)
                    || st.pull
                    || due(st.retry_at)
                    || every.is_some() && now >= next_periodic));
        let live = st.live.is_some() && !in_backoff;
        if sync || live {
            let ticket = st.requested;
            if sync {
                st.changed_at = None;
                st.pull = false;
            }
            return Some(Job {
                sync,
                ticket,
                live: if live { st.live.take() } else { None },
            });
        }
        let mut wake = now + Duration::from_secs(1);
        for t in [change_due, st.retry_at, every.map(|_| next_periodic)]
            .into_iter()
            .flatten()
        {
            wake = wake.min(t);
        }
        let wait = wake
            .saturating_duration_since(now)
            .max(Duration::from_millis(5));
        st = shared
            .sync
            .cv
            .wait_timeout(st, wait)
            .map(|(g, _)| g)
            .unwrap_or_else(|e| e.into_inner().0);
    }
}

/// Follows the hub's event stream and asks for a pull on each commit;
/// backs off while the hub is unreachable.
pub(crate) fn watch_hub(shared: &Shared) {
    let client = match shared.kb.lock() {
        Ok(kb) => SyncClient::new(kb.config()),
        Err(_) => return,
    };
    let Ok(client) = client else { return };
    let mut backoff = BACKOFF_FIRST;
    while !shared.stop.load(Ordering::SeqCst) {
        match client.wait_for_commit(Duration::from_secs(5)) {
            Ok(true) => {
                backoff = BACKOFF_FIRST;
                shared.sync.state().pull = true;
                shared.sync.cv.notify_all();
            }
            Ok(false) => backoff = BACKOFF_FIRST,
            Err(_) => {
                let until = Instant::now() + backoff;
                while Instant::now() < until && !shared.stop.load(Ordering::SeqCst) {
                    std::thread::sleep(Duration::from_millis(100));
                }
                backoff = (backoff * 2).min(BACKOFF_MAX);
            }
        }
    }
}

fn now_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}
