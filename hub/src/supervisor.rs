//! The writer thread's supervisor: a bounded queue in front of it, a
//! restart when it panics or cannot start, and its health for `/healthz`.
//!
//! The one thing to know before changing it: a write is acknowledged only
//! by the writer after its commit is durable (see [`crate::writer`]), so a
//! restart loses nothing that was acknowledged. The job the writer was
//! handling when it failed, and the rest of that batch, are answered
//! `unavailable` (their reply channels close); the next run starts again
//! from the published index, so whatever the failed run had not published
//! is forgotten, and its refs are rewritten from that index at the next
//! flush. After [`GIVE_UP_AFTER`] failures in a row without one durable
//! batch in between, the writer stays down: writes answer 503 and
//! `/healthz` says which fleet, until the hub is restarted.

use crate::fleet::{Fleet, FleetError};
use crate::writer::{self, Job};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;

/// The documented default of how many writes may wait for the writer.
pub const DEFAULT_QUEUE: usize = 1024;

/// Failures in a row (panics or failed starts, no durable batch between)
/// after which the writer is left down.
pub const GIVE_UP_AFTER: u32 = 5;

/// Seconds a client is told to wait (`Retry-After`) when the queue is full.
pub const RETRY_AFTER_SECONDS: u64 = 1;

/// What `/healthz` says about a fleet's writer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum WriterHealth {
    /// Taking writes.
    Running,
    /// Failed and about to be started again.
    Restarting { error: String, failures: u32 },
    /// Failed [`GIVE_UP_AFTER`] times in a row; writes are refused.
    Down { error: String },
}

#[derive(Debug)]
struct State {
    health: WriterHealth,
    failures: u32,
    restarts: u64,
}

/// The writer's queue and health, shared by the fleet (senders) and the
/// writer thread.
#[derive(Debug)]
pub struct Supervisor {
    capacity: usize,
    queued: AtomicUsize,
    state: Mutex<State>,
}

impl Supervisor {
    /// A supervisor for a queue of `capacity` jobs (at least 1).
    pub fn new(capacity: usize) -> Supervisor {
        Supervisor {
            capacity: capacity.max(1),
            queued: AtomicUsize::new(0),
            state: Mutex::new(State {
                // Until a start fails: the thread is spawned with the fleet.
                health: WriterHealth::Running,
                failures: 0,
                restarts: 0,
            }),
        }
    }

    /// The queue's channel (bounded).
    pub fn channel(&self) -> (mpsc::SyncSender<Job>, mpsc::Receiver<Job>) {
        mpsc::sync_channel(self.capacity)
    }

    /// How many jobs the queue holds at most.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Jobs waiting in the queue now.
    pub fn queued(&self) -> usize {
        self.queued.load(Ordering::Relaxed)
    }

    /// Times the writer was started again after a failure.
    pub fn restarts(&self) -> u64 {
        lock(&self.state).restarts
    }

    /// The writer's health now.
    pub fn health(&self) -> WriterHealth {
        lock(&self.state).health.clone()
    }

    /// Queues a job without waiting: `Busy` when the queue is full, the
    /// writer's failure when it is down, `ShuttingDown` when it stopped.
    pub fn send(&self, tx: &mpsc::SyncSender<Job>, job: Job) -> Result<(), FleetError> {
        if let WriterHealth::Down { error } = self.health() {
            return Err(FleetError::WriterDown(error));
        }
        match tx.try_send(job) {
            Ok(()) => {
                self.queued.fetch_add(1, Ordering::Relaxed);
                Ok(())
            }
            Err(mpsc::TrySendError::Full(_)) => Err(FleetError::Busy {
                what: format!(
                    "the fleet's write queue is full ({} writes wait for the writer)",
                    self.capacity
                ),
                retry_after: RETRY_AFTER_SECONDS,
            }),
            Err(mpsc::TrySendError::Disconnected(_)) => Err(self.gone()),
        }
    }

    /// The error for a write whose reply never came.
    pub fn gone(&self) -> FleetError {
        match self.health() {
            WriterHealth::Running => FleetError::ShuttingDown,
            WriterHealth::Restarting { error, .. } | WriterHealth::Down { error } => {
                FleetError::WriterDown(error)
            }
        }
    }

    pub(crate) fn started(&self) {
        lock(&self.state).health = WriterHealth::Running;
    }

    pub(crate) fn dequeued(&self, n: usize) {
        // Saturating: a job counted by `send` is always received before
        // it is dequeued, but never let a miscount wrap.
        let _ = self
            .queued
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |q| {
                Some(q.saturating_sub(n))
            });
    }

    pub(crate) fn batch_done(&self) {
        lock(&self.state).failures = 0;
    }

    /// Records a failure; true when the writer should be started again.
    fn failed(&self, error: String) -> bool {
        let mut s = lock(&self.state);
        s.failures += 1;
        if s.failures >= GIVE_UP_AFTER {
            s.health = WriterHealth::Down { error };
            false
        } else {
            s.health = WriterHealth::Restarting {
                error,
                failures: s.failures,
            };
            s.restarts += 1;
            true
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_owned())
}

/// The writer thread's body: runs [`writer::run`] until the queue is
/// closed and drained, starting it again (after a pause that doubles, up to
/// 5 s) when it panics or cannot open the repository.
pub fn supervise(fleet: Arc<Fleet>, rx: mpsc::Receiver<Job>, max_batch: usize) {
    let mut pause = Duration::from_millis(50);
    loop {
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let repo = crate::repo::open(fleet.path())?;
            writer::run(&fleet, repo, &rx, max_batch)
        }));
        let error = match run {
            Ok(Ok(())) => return,
            Ok(Err(e)) => format!("the writer cannot start: {e}"),
            Err(payload) => format!("the writer panicked: {}", panic_text(payload.as_ref())),
        };
        let again = fleet.supervisor.failed(error.clone());
        if !again {
            tracing::error!(fleet = %fleet.config.name, %error, failures = GIVE_UP_AFTER, "the writer failed too often in a row and stays down; writes are refused until the hub restarts");
            // Every queued write is answered (their reply channels close).
            drop(rx);
            return;
        }
        tracing::error!(fleet = %fleet.config.name, %error, "restarting the writer; the batch it was handling was not acknowledged");
        std::thread::sleep(pause);
        pause = (pause * 2).min(Duration::from_secs(5));
    }
}
