//! Time for memory profiles: a [`Clock`] trait, the wall clock robots run
//! on, and a [`ManualClock`] tests advance by hand.
//!
//! The one thing to know: the knowledge base reads time only through the
//! clock it was opened with, in milliseconds since the Unix epoch; nothing
//! else in `kb` calls `SystemTime`, so tests of expiry are deterministic.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// A source of the current time, in milliseconds since the Unix epoch.
pub trait Clock: Send + Sync {
    /// The current time in milliseconds.
    fn now_ms(&self) -> u64;
}

/// The system's wall clock.
#[derive(Debug, Clone, Copy, Default)]
pub struct SystemClock;

impl Clock for SystemClock {
    fn now_ms(&self) -> u64 {
        SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
    }
}

/// A clock that moves only when told to; clones share the same time.
#[derive(Debug, Clone, Default)]
pub struct ManualClock(Arc<AtomicU64>);

impl ManualClock {
    /// A clock standing at `start_ms`.
    pub fn new(start_ms: u64) -> Self {
        Self(Arc::new(AtomicU64::new(start_ms)))
    }

    /// Moves the clock forward.
    pub fn advance(&self, by: Duration) {
        let ms = u64::try_from(by.as_millis()).unwrap_or(u64::MAX);
        self.0.fetch_add(ms, Ordering::SeqCst);
    }

    /// Sets the clock to an absolute time.
    pub fn set(&self, ms: u64) {
        self.0.store(ms, Ordering::SeqCst);
    }
}

impl Clock for ManualClock {
    fn now_ms(&self) -> u64 {
        self.0.load(Ordering::SeqCst)
    }
}

/// How long a fact is kept (seed 001, section 2.5.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Profile {
    /// Kept 10 seconds: what perception reports now.
    ShortTerm,
    /// Kept 300 seconds: what happened in the current episode.
    Episodic,
    /// Kept until removed.
    LongTerm,
}

impl Profile {
    /// The lifetime of a fact in this profile; `None` for never expiring.
    pub fn lifetime(self) -> Option<Duration> {
        match self {
            Profile::ShortTerm => Some(Duration::from_secs(10)),
            Profile::Episodic => Some(Duration::from_secs(300)),
            Profile::LongTerm => None,
        }
    }

    /// The name written in model files.
    pub fn as_str(self) -> &'static str {
        match self {
            Profile::ShortTerm => "short",
            Profile::Episodic => "episodic",
            Profile::LongTerm => "long",
        }
    }

    /// The profile of a name written by [`Profile::as_str`].
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "short" => Some(Profile::ShortTerm),
            "episodic" => Some(Profile::Episodic),
            "long" => Some(Profile::LongTerm),
            _ => None,
        }
    }

    /// When a fact added at `added_ms` expires, `None` for never.
    pub fn expires_at(self, added_ms: u64) -> Option<u64> {
        self.lifetime()
            .map(|d| added_ms.saturating_add(u64::try_from(d.as_millis()).unwrap_or(u64::MAX)))
    }
}
