//! The work the writer takes: pushes, direct edits and resolutions, each
//! with the channel its answer goes back on.

use crate::auth::Caller;
use crate::fleet::{CommitOutcome, FleetError};
use crate::index::PushOutcome;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::ItemRef;
use git2::Oid;
use tokio::sync::oneshot;

/// One item of a push, applied to its base in the request handler.
#[derive(Debug)]
pub struct PushedItem {
    pub item: ItemRef,
    /// The item's blob at the push's `prev`.
    pub base: Option<Oid>,
    /// The robot's version (`None`: deleted or empty).
    pub theirs: Option<CanonicalGraph>,
    pub added: u64,
    pub removed: u64,
}

/// A robot's or operator's patch.
#[derive(Debug)]
pub struct PushJob {
    pub caller: Caller,
    pub patch_id: String,
    /// SHA-256 of the normalized patch ([`crate::fleet::patch_digest`]).
    pub digest: String,
    pub prev: Oid,
    pub items: Vec<PushedItem>,
    pub reply: oneshot::Sender<Result<PushOutcome, FleetError>>,
}

/// What an edit expects of an item on main before it applies.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Expect {
    /// `If-Match`: the item's current blob (its ETag) is this one.
    Blob(Oid),
    /// `If-Match: *`: the item exists (412 otherwise).
    Any,
    /// The item exists (404 otherwise), e.g. for DELETE.
    Exists,
}

/// Direct edits of items on main.
#[derive(Debug)]
pub struct EditJob {
    pub caller: Caller,
    pub items: Vec<(ItemRef, Option<CanonicalGraph>)>,
    pub expect: Vec<(ItemRef, Expect)>,
    pub message: String,
    pub reply: oneshot::Sender<Result<CommitOutcome, FleetError>>,
}

/// What a resolution takes.
#[derive(Debug, Clone)]
pub enum Take {
    Base,
    Ours,
    Theirs,
    /// An edited item, already validated.
    Edited(CanonicalGraph),
}

impl Take {
    pub(super) fn name(&self) -> &'static str {
        match self {
            Take::Base => "base",
            Take::Ours => "ours",
            Take::Theirs => "theirs",
            Take::Edited(_) => "edited",
        }
    }
}

/// An operator's resolution of a conflict.
#[derive(Debug)]
pub struct ResolveJob {
    pub caller: Caller,
    pub id: String,
    pub take: Take,
    pub message: Option<String>,
    /// The ETag of main's item the operator saw: when it is still main's,
    /// the decision replaces the item as is; otherwise 412.
    pub if_match: Option<Oid>,
    pub reply: oneshot::Sender<Result<CommitOutcome, FleetError>>,
}

/// Main and the robot refs moved to commits fetched from the upstream.
#[derive(Debug)]
pub struct AdoptJob {
    /// The refs as the hub keeps them (`refs/heads/main`, `refs/robots/*`).
    pub refs: std::collections::BTreeMap<String, git2::Oid>,
    /// The fleet's repository, where the fetch put the commits.
    pub repo: std::path::PathBuf,
    pub reply: oneshot::Sender<Result<CommitOutcome, FleetError>>,
}

/// Work for the writer.
#[derive(Debug)]
pub enum Job {
    Push(PushJob),
    Edit(EditJob),
    Resolve(ResolveJob),
    /// A read replica's fast-forward to its upstream's refs, fetched
    /// already ([`crate::follow`]).
    Adopt(AdoptJob),
    /// Makes the writer thread panic, so tests can check that it is
    /// restarted and that `/healthz` reports it meanwhile.
    #[doc(hidden)]
    Crash,
}
