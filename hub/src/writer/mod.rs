//! A fleet's writer thread: the only code that creates commits and moves
//! refs, one batch at a time (group commit).
//!
//! A batch goes one way through these files:
//! 1. [`run`] takes every queued job ([`jobs`]);
//! 2. [`Writer::apply`] turns each into commits in order on a working copy
//!    of the index, through the [`Storage`] it owns ([`push`] for robots'
//!    pushes, [`edit`] for direct edits and resolutions), collecting a
//!    [`batch::Batch`] of index updates, store changes, events and answers;
//! 3. [`Writer::make_durable`] flushes the storage (one pack, then the
//!    refs, both fsynced);
//! 4. only then [`publish::Publisher`] publishes the batch (store, then
//!    index, then events, then a signal to the inference thread) and
//!    answers each job.
//!
//! If making the batch durable fails, nothing is published, every job in it
//! gets an error, and the working index is reset to the published one, so
//! a rejected or failed write changes nothing. Between batches the storage
//! does its housekeeping ([`Storage::maintain`]: the git one folds packs on
//! a thread of its own, see [`crate::repo`]), so pushes do not wait for it.

mod batch;
mod context;
mod edit;
mod jobs;
mod publish;
mod push;
#[cfg(test)]
mod tests;

pub(crate) use batch::Update;
pub use context::Ctx;
pub use jobs::{AdoptJob, EditJob, Expect, Job, PushJob, PushedItem, ResolveJob, Take};
pub(crate) use push::already_applied;

use crate::fleet::{Fleet, FleetError};
use crate::index::Index;
use crate::repo::{MAIN_REF, RepoError, RepoWriter, Storage, robot_ref};
use batch::{Batch, Reply};
use git2::Repository;
use publish::Publisher;
use std::collections::BTreeMap;
use std::sync::mpsc;
use std::time::Duration;

/// The writer's state between batches: the storage it owns and the index
/// as its own commits have left it (ahead of the published one while a
/// batch is being made).
pub struct Writer<S: Storage> {
    storage: S,
    working: Index,
}

impl<S: Storage> Writer<S> {
    /// A writer on `storage` whose index starts as `published`.
    pub fn new(storage: S, published: Index) -> Writer<S> {
        Writer {
            storage,
            working: published,
        }
    }

    /// Applies each job in order (each seeing the ones before it), and
    /// returns what they made; nothing of it is durable yet.
    fn apply(&mut self, cx: &Ctx<'_>, jobs: Vec<Job>) -> Batch {
        let mut batch = Batch::default();
        for job in jobs {
            self.apply_one(cx, &mut batch, job);
        }
        batch
    }

    fn apply_one(&mut self, cx: &Ctx<'_>, batch: &mut Batch, job: Job) {
        let mut out = Batch::default();
        let (st, ix) = (&mut self.storage as &mut dyn Storage, &self.working);
        let reply = match job {
            Job::Push(j) => {
                let p = push::Push {
                    caller: &j.caller,
                    patch_id: &j.patch_id,
                    digest: &j.digest,
                    prev: j.prev,
                    items: &j.items,
                };
                let res = push::push(cx, st, ix, &mut out, &p);
                Reply::Push(j.reply, res)
            }
            Job::Edit(j) => {
                let res = edit::edit(
                    cx, st, ix, &mut out, &j.caller, j.items, &j.expect, &j.message,
                );
                Reply::Commit(j.reply, res)
            }
            Job::Resolve(j) => {
                let res = edit::resolve(
                    cx, st, ix, &mut out, &j.caller, &j.id, j.take, j.message, j.if_match,
                );
                Reply::Commit(j.reply, res)
            }
            Job::Adopt(j) => {
                let head = j.refs.get(MAIN_REF).map(|h| h.to_string());
                let res = crate::follow::adopt::prepare(cx, &j.repo, ix, &j.refs).map(|adopted| {
                    let changed = adopted.is_some();
                    if let Some(a) = adopted {
                        out.updates = a.updates;
                        out.store = a.store;
                        out.events = a.events;
                    }
                    let head = head.unwrap_or_default();
                    crate::fleet::CommitOutcome {
                        commit: head.clone(),
                        head,
                        changed,
                        merged: false,
                    }
                });
                Reply::Commit(j.reply, res)
            }
            Job::Crash => panic!("writer fault injected by a test"),
        };
        let ok = match &reply {
            Reply::Push(_, r) => r.is_ok(),
            Reply::Commit(_, r) => r.is_ok(),
        };
        batch.take(&mut self.working, out, ok);
        batch.replies.push(reply);
    }

    /// Makes the batch durable: its objects, then every ref as the working
    /// index has them (main and each robot's last push).
    fn make_durable(&mut self, batch: &Batch) -> Result<(), RepoError> {
        if batch.updates.is_empty() {
            return Ok(());
        }
        let mut refs = BTreeMap::new();
        if let Some(h) = self.working.head_id() {
            refs.insert(MAIN_REF.to_owned(), h);
        }
        for (robot, c) in &self.working.robots {
            refs.insert(robot_ref(robot), *c);
        }
        self.storage.flush(&refs)
    }

    /// After a failed flush: the batch's objects are dropped, the working
    /// index is the published one again, and every job is answered with
    /// the failure.
    fn fail(&mut self, batch: Batch, e: &RepoError, published: Index) {
        self.storage.discard();
        self.working = published;
        let failed = |what: &str| {
            if e.is_disk_full() {
                FleetError::DiskFull
            } else {
                FleetError::Store(format!("the {what} could not be made durable"))
            }
        };
        for r in batch.replies {
            r.send(Some(&failed));
        }
    }
}

/// How long the writer waits for a job while its storage's housekeeping
/// runs, before it looks at that again.
const HOUSEKEEPING_POLL: Duration = Duration::from_millis(50);

/// The writer thread's body: runs until every sender is gone and the queue
/// is drained; an error means it could not start. It is run (and, after
/// a panic or a failed start, run again) by [`crate::supervisor`].
pub fn run(
    fleet: &Fleet,
    repo: Repository,
    rx: &mpsc::Receiver<Job>,
    max_batch: usize,
) -> Result<(), RepoError> {
    let out = Publisher::of(fleet);
    // From the published index: after a restart, whatever the failed run
    // had not published is forgotten (it was never acknowledged).
    let mut w = Writer::new(RepoWriter::new(&repo)?, out.index());
    fleet.supervisor.started();
    loop {
        let first = if w.storage.busy() {
            match rx.recv_timeout(HOUSEKEEPING_POLL) {
                Ok(j) => j,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    maintain(fleet, &out, &mut w.storage);
                    continue;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        } else {
            match rx.recv() {
                Ok(j) => j,
                Err(_) => break,
            }
        };
        let mut jobs = vec![first];
        while jobs.len() < max_batch {
            match rx.try_recv() {
                Ok(j) => jobs.push(j),
                Err(_) => break,
            }
        }
        fleet.supervisor.dequeued(jobs.len());
        let cx = Ctx::new(
            fleet.config.name.as_str(),
            &fleet.config.graph_base,
            fleet.clock,
            || out.functional(),
        );
        let t0 = std::time::Instant::now();
        let n_jobs = jobs.len();
        let batch = w.apply(&cx, jobs);
        let t1 = std::time::Instant::now();
        let durable = w.make_durable(&batch);
        let t2 = std::time::Instant::now();
        tracing::debug!(fleet = %fleet.config.name, jobs = n_jobs, process_us = (t1 - t0).as_micros() as u64, flush_us = (t2 - t1).as_micros() as u64, "batch");
        match durable {
            Ok(()) => {
                out.publish(batch);
                fleet.supervisor.batch_done();
                maintain(fleet, &out, &mut w.storage);
            }
            Err(e) => {
                // A full disk is logged by the repository writer, once.
                if !e.is_disk_full() {
                    tracing::error!(fleet = %fleet.config.name, error = %e, "batch could not be made durable; nothing of it was published");
                }
                w.fail(batch, &e, out.index());
            }
        }
    }
    Ok(())
}

/// The storage's housekeeping between batches; a failure leaves the
/// repository valid (see [`crate::repo`]) and is only logged.
fn maintain(fleet: &Fleet, out: &Publisher<'_>, storage: &mut dyn Storage) {
    match storage.maintain() {
        Ok(None) => {}
        Ok(Some(stats)) => {
            out.packs_replaced();
            tracing::info!(fleet = %fleet.config.name, folded = stats.folded, objects = stats.objects, bytes = stats.bytes, packs = stats.packs_after, ms = stats.elapsed.as_millis() as u64, "repacked");
        }
        Err(e) => {
            tracing::warn!(fleet = %fleet.config.name, error = %e, "repack failed; the packs stay as they are");
        }
    }
}
