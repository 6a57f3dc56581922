//! What one batch of jobs produces before it is durable: index updates,
//! store changes, events and answers, in order. Nothing of it is seen
//! outside the writer until [`super::publish`] hands it on.

use crate::fleet::{CommitOutcome, Event, FleetError};
use crate::index::{ConflictEntry, Index, MainEntry, PatchRecord, PushOutcome};
use fleetkb_core::ids::ItemRef;
use git2::Oid;
use tokio::sync::oneshot;

/// A change to the index, applied to the working copy at once and to the
/// published one after the batch is durable.
#[derive(Debug, Clone)]
pub(crate) enum Update {
    Main(MainEntry),
    Side {
        id: Oid,
        tree: Oid,
        parent: Oid,
        items: Vec<(ItemRef, Option<Oid>)>,
    },
    Patch((String, String), PatchRecord),
    Robot(String, Oid),
    Conflict(Box<ConflictEntry>),
    /// Main's head made to hold this blob for the item, as its tree does
    /// (the index's repair when trailers disagree with the tree).
    Correct(ItemRef, Option<Oid>),
    /// The whole index, rebuilt by a replica's fast-forward that does not
    /// extend it ([`crate::history::extend`]).
    Replace(Box<Index>),
}

impl Update {
    pub(super) fn apply(&self, ix: &mut Index) {
        match self {
            Update::Main(e) => ix.push_main(e.clone()),
            Update::Side {
                id,
                tree,
                parent,
                items,
            } => {
                ix.push_side(*id, *tree, *parent, items);
            }
            Update::Patch(key, record) => {
                ix.patches.insert(key.clone(), record.clone());
            }
            Update::Robot(r, c) => {
                ix.robots.insert(r.clone(), *c);
            }
            Update::Conflict(c) => {
                ix.conflicts.insert(c.record.id.clone(), (**c).clone());
            }
            Update::Correct(item, blob) => ix.correct_head(item, *blob),
            Update::Replace(new) => *ix = (**new).clone(),
        }
    }
}

/// A job's answer, sent once the batch is published (or failed).
pub(super) enum Reply {
    Push(
        oneshot::Sender<Result<PushOutcome, FleetError>>,
        Result<PushOutcome, FleetError>,
    ),
    Commit(
        oneshot::Sender<Result<CommitOutcome, FleetError>>,
        Result<CommitOutcome, FleetError>,
    ),
}

impl Reply {
    /// Sends the answer; `failed` replaces a success (the batch could not
    /// be made durable).
    pub(super) fn send(self, failed: Option<&dyn Fn(&str) -> FleetError>) {
        match self {
            Reply::Push(tx, res) => {
                let _ = tx.send(match failed {
                    Some(f) => res.and(Err(f("push"))),
                    None => res,
                });
            }
            Reply::Commit(tx, res) => {
                let _ = tx.send(match failed {
                    Some(f) => res.and(Err(f("commit"))),
                    None => res,
                });
            }
        }
    }
}

#[derive(Default)]
pub(super) struct Batch {
    pub(super) updates: Vec<Update>,
    /// Graph IRI and its new N-Triples (`None`: removed), in order.
    pub(super) store: Vec<(String, Option<String>)>,
    pub(super) events: Vec<Event>,
    pub(super) replies: Vec<Reply>,
    /// Merge conflicts recorded (for the metrics).
    pub(super) conflicts: u64,
}

impl Batch {
    /// Moves one job's output into the batch, applying its updates to the
    /// working index; a failed job's output is dropped (its objects stay
    /// unreferenced).
    pub(super) fn take(&mut self, ix: &mut Index, job: Batch, ok: bool) {
        if !ok {
            return;
        }
        for u in &job.updates {
            u.apply(ix);
        }
        self.updates.extend(job.updates);
        self.store.extend(job.store);
        self.events.extend(job.events);
        self.conflicts += job.conflicts;
    }
}
