//! A fleet's writer thread: the only code that creates commits and moves
//! refs, one batch at a time (group commit).
//!
//! It takes every queued job, turns each into commits in order on a working
//! copy of the index, makes the whole batch durable with one pack and one
//! `packed-refs` rename, then publishes (store, then index, then events,
//! then a signal to the inference thread) and only then answers each job. If making the batch durable fails, nothing is
//! published, every job in it gets an error, and the working index is reset
//! to the published one, so a rejected or failed write changes nothing.
//! Between batches, once the fleet has more than
//! [`REPACK_THRESHOLD`](crate::repo::REPACK_THRESHOLD) packs, it folds them
//! (see [`crate::repo`]); pushes that arrive meanwhile wait in the queue and
//! go in the next batch.

use crate::auth::Caller;
use crate::config::Role;
use crate::fleet::{CommitOutcome, Event, Fleet, FleetError, ResolutionClash, rfc3339};
use crate::index::{
    AppliedPatch, ConflictCommits, ConflictEntry, ConflictRecord, Index, MainEntry, PatchRecord,
    PushOutcome, ReasonJson, ResolutionJson, Trailers,
};
use crate::infer::Changes;
use crate::repo::{Author, MAIN_REF, REPACK_THRESHOLD, RepoWriter, robot_ref};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{GraphBase, ItemKind, ItemRef};
use fleetkb_core::merge::{ItemMerge, MergeRules, merge_item};
use git2::{Oid, Repository};
use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::{GraphName, GraphNameRef, NamedNode, Triple};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::sync::mpsc;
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
    fn name(&self) -> &'static str {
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
    pub refs: BTreeMap<String, Oid>,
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

/// A change to the index, applied to the working copy at once and to the
/// published one after the batch is durable.
#[derive(Debug, Clone)]
enum Update {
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
    /// The whole index, rebuilt by a replica's fast-forward.
    Replace(Box<Index>),
}

fn apply(ix: &mut Index, u: &Update) {
    match u {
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
        Update::Replace(new) => *ix = (**new).clone(),
    }
}

enum Reply {
    Push(
        oneshot::Sender<Result<PushOutcome, FleetError>>,
        Result<PushOutcome, FleetError>,
    ),
    Commit(
        oneshot::Sender<Result<CommitOutcome, FleetError>>,
        Result<CommitOutcome, FleetError>,
    ),
}

#[derive(Default)]
struct Batch {
    updates: Vec<Update>,
    /// Graph IRI and its new N-Triples (`None`: removed), in order.
    store: Vec<(String, Option<String>)>,
    events: Vec<Event>,
    replies: Vec<Reply>,
}

/// The writer thread's body: runs until every sender is gone and the queue
/// is drained; an error means it could not start. It is run (and, after
/// a panic or a failed start, run again) by [`crate::supervisor`].
pub fn run(
    fleet: &Fleet,
    repo: Repository,
    rx: &mpsc::Receiver<Job>,
    max_batch: usize,
) -> Result<(), crate::repo::RepoError> {
    let mut w = RepoWriter::new(&repo)?;
    // From the published index: after a restart, whatever the failed run
    // had not published is forgotten (it was never acknowledged).
    let mut working = fleet.index().clone();
    fleet.supervisor.started();
    while let Ok(first) = rx.recv() {
        let mut jobs = vec![first];
        while jobs.len() < max_batch {
            match rx.try_recv() {
                Ok(j) => jobs.push(j),
                Err(_) => break,
            }
        }
        let mut batch = Batch::default();
        fleet.supervisor.dequeued(jobs.len());
        let t0 = std::time::Instant::now();
        let n_jobs = jobs.len();
        for job in jobs {
            process(fleet, &mut w, &mut working, &mut batch, job);
        }
        let t1 = std::time::Instant::now();
        let durable = if batch.updates.is_empty() {
            Ok(())
        } else {
            let mut refs = BTreeMap::new();
            if let Some(h) = working.head_id() {
                refs.insert(MAIN_REF.to_owned(), h);
            }
            for (robot, c) in &working.robots {
                refs.insert(robot_ref(robot), *c);
            }
            w.flush(&refs)
        };
        let t2 = std::time::Instant::now();
        tracing::debug!(fleet = %fleet.config.name, jobs = n_jobs, process_us = (t1 - t0).as_micros() as u64, flush_us = (t2 - t1).as_micros() as u64, "batch");
        match durable {
            Ok(()) => {
                publish(fleet, batch);
                fleet.supervisor.batch_done();
                repack(fleet, &mut w);
            }
            Err(e) => {
                // A full disk is logged by the repository writer, once.
                if !e.is_disk_full() {
                    tracing::error!(fleet = %fleet.config.name, error = %e, "batch could not be made durable; nothing of it was published");
                }
                let _ = w.discard();
                working = fleet.index().clone();
                let failed = |what: &str| {
                    if e.is_disk_full() {
                        FleetError::DiskFull
                    } else {
                        FleetError::Store(format!("the {what} could not be made durable"))
                    }
                };
                for r in batch.replies {
                    match r {
                        Reply::Push(tx, res) => {
                            let _ = tx.send(res.and(Err(failed("push"))));
                        }
                        Reply::Commit(tx, res) => {
                            let _ = tx.send(res.and(Err(failed("commit"))));
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// Folds the fleet's packs when there are too many; a failure leaves the
/// repository valid (see [`crate::repo`]) and is only logged.
fn repack(fleet: &Fleet, w: &mut RepoWriter<'_>) {
    match w.repack_if_needed(REPACK_THRESHOLD) {
        Ok(None) => {}
        Ok(Some(stats)) => {
            fleet.packs_replaced();
            tracing::info!(fleet = %fleet.config.name, folded = stats.folded, objects = stats.objects, bytes = stats.bytes, packs = stats.packs_after, ms = stats.elapsed.as_millis() as u64, "repacked");
        }
        Err(e) => {
            tracing::warn!(fleet = %fleet.config.name, error = %e, "repack failed; the packs stay as they are");
        }
    }
}

fn publish(fleet: &Fleet, batch: Batch) {
    let changes = update_store(fleet, &batch.store).unwrap_or_else(|e| {
        tracing::error!(fleet = %fleet.config.name, error = %e, "store update failed");
        Changes::full()
    });
    if !batch.store.is_empty() {
        fleet.inferencer.changed(changes);
    }
    {
        let mut ix = fleet.index.write().unwrap_or_else(|e| e.into_inner());
        for u in &batch.updates {
            apply(&mut ix, u);
        }
    }
    for e in batch.events {
        let _ = fleet.events.send(e);
    }
    for r in batch.replies {
        match r {
            Reply::Push(tx, res) => {
                let _ = tx.send(res);
            }
            Reply::Commit(tx, res) => {
                let _ = tx.send(res);
            }
        }
    }
}

/// Replaces each changed item graph in the store, in one transaction, and
/// tells what changed for the inference thread: the triples added to and
/// removed from non-ontology items, or that only a full pass will do (an
/// ontology item changed). Reading a graph's old triples, and asking the
/// store whether a triple taken out of one item is still in another, costs
/// the change, not the fleet.
fn update_store(fleet: &Fleet, changes: &[(String, Option<String>)]) -> Result<Changes, String> {
    let mut out = Changes::default();
    if changes.is_empty() {
        return Ok(out);
    }
    let graph_base = &fleet.config.graph_base;
    // A graph's content as of this batch so far (an item may change twice).
    let mut latest: HashMap<&str, HashSet<Triple>> = HashMap::new();
    let mut taken_out: HashSet<Triple> = HashSet::new();
    let mut tx = fleet.store.start_transaction().map_err(|e| e.to_string())?;
    for (graph, content) in changes {
        let g = NamedNode::new_unchecked(graph.clone());
        let old = match latest.remove(graph.as_str()) {
            Some(old) => old,
            None => fleet
                .store
                .quads_for_pattern(None, None, None, Some(GraphNameRef::NamedNode(g.as_ref())))
                .map(|q| q.map(Triple::from).map_err(|e| e.to_string()))
                .collect::<Result<_, _>>()?,
        };
        let mut new = HashSet::new();
        if let Some(text) = content {
            for quad in RdfParser::from_format(RdfFormat::NTriples).for_slice(text.as_bytes()) {
                new.insert(Triple::from(quad.map_err(|e| e.to_string())?));
            }
        }
        // Only what changed: an unchanged triple keeps its store entry
        // (the memory store never frees one, and each removal and
        // re-insertion lengthens its version list).
        let in_g = GraphNameRef::NamedNode(g.as_ref());
        for t in old.difference(&new) {
            tx.remove(t.as_ref().in_graph(in_g));
        }
        for t in new.difference(&old) {
            tx.insert(t.as_ref().in_graph(in_g));
        }
        let ontology = graph_base
            .item_of_graph(graph)
            .is_ok_and(|i| i.kind == ItemKind::Ontology);
        if ontology {
            out.full |= old != new;
        } else {
            taken_out.extend(old.difference(&new).cloned());
            out.added.extend(new.difference(&old).cloned());
        }
        latest.insert(graph.as_str(), new);
    }
    tx.commit().map_err(|e| e.to_string())?;
    if out.full {
        out.added.clear();
        return Ok(out);
    }
    // Taken out of one item, a triple may still be asserted by another.
    out.removed = taken_out
        .into_iter()
        .filter(|t| !in_an_item(&fleet.store, graph_base, t))
        .collect();
    Ok(out)
}

/// Whether a non-ontology item graph of the store holds `t`.
fn in_an_item(store: &oxigraph::store::Store, graph_base: &GraphBase, t: &Triple) -> bool {
    store
        .quads_for_pattern(
            Some(t.subject.as_ref()),
            Some(t.predicate.as_ref()),
            Some(t.object.as_ref()),
            None,
        )
        .filter_map(Result::ok)
        .any(|q| match &q.graph_name {
            GraphName::NamedNode(g) => graph_base
                .item_of_graph(g.as_str())
                .is_ok_and(|i| i.kind != ItemKind::Ontology),
            _ => false,
        })
}

fn process(fleet: &Fleet, w: &mut RepoWriter<'_>, ix: &mut Index, batch: &mut Batch, job: Job) {
    match job {
        Job::Push(j) => {
            let reply = j.reply;
            let mut local = Batch::default();
            let res = push(
                fleet,
                w,
                ix,
                &mut local,
                &j.caller,
                &j.patch_id,
                &j.digest,
                j.prev,
                j.items,
            );
            finish(ix, batch, local, res.is_ok());
            batch.replies.push(Reply::Push(reply, res));
        }
        Job::Edit(j) => {
            let reply = j.reply;
            let mut local = Batch::default();
            let res = edit(
                fleet, w, ix, &mut local, &j.caller, j.items, &j.expect, &j.message,
            );
            finish(ix, batch, local, res.is_ok());
            batch.replies.push(Reply::Commit(reply, res));
        }
        Job::Resolve(j) => {
            let reply = j.reply;
            let mut local = Batch::default();
            let res = resolve(
                fleet, w, ix, &mut local, &j.caller, &j.id, j.take, j.message, j.if_match,
            );
            finish(ix, batch, local, res.is_ok());
            batch.replies.push(Reply::Commit(reply, res));
        }
        Job::Adopt(j) => {
            let head = j.refs.get(MAIN_REF).copied();
            let res = crate::follow::adopt::prepare(fleet, ix, &j.refs).map(|adopted| {
                let changed = adopted.is_some();
                if let Some(a) = adopted {
                    let local = Batch {
                        updates: vec![Update::Replace(Box::new(a.index))],
                        store: a.store,
                        events: a.events,
                        replies: Vec::new(),
                    };
                    finish(ix, batch, local, true);
                }
                let head = head.map(|h| h.to_string()).unwrap_or_default();
                CommitOutcome {
                    commit: head.clone(),
                    head,
                    changed,
                    merged: false,
                }
            });
            batch.replies.push(Reply::Commit(j.reply, res));
        }
        Job::Crash => panic!("writer fault injected by a test"),
    }
}

/// Moves one job's updates into the batch, applying them to the working
/// index; a failed job's updates are dropped (its objects stay unreferenced).
fn finish(ix: &mut Index, batch: &mut Batch, local: Batch, ok: bool) {
    if !ok {
        return;
    }
    for u in &local.updates {
        apply(ix, u);
    }
    batch.updates.extend(local.updates);
    batch.store.extend(local.store);
    batch.events.extend(local.events);
}

fn author_of(fleet: &Fleet, caller: &Caller) -> Author {
    Author {
        name: caller.member.to_string(),
        email: format!("{}@{}.fleetkb.invalid", caller.member, caller.fleet),
        time: (fleet.clock)(),
    }
}

/// The functional properties the fleet's ontology items on main declare
/// (read from the published store, one index lookup): a fleet that
/// versions its ontology merges by its own, not the bundled one.
fn fleet_functional(fleet: &Fleet) -> std::collections::HashSet<String> {
    use fleetkb_core::vocab::{owl, rdf};
    use oxigraph::model::{GraphName, NamedNodeRef, NamedOrBlankNode};
    let rdf_type = NamedNodeRef::new_unchecked(rdf::TYPE);
    let functional = NamedNodeRef::new_unchecked(owl::FUNCTIONAL_PROPERTY);
    let quads =
        fleet
            .store()
            .quads_for_pattern(None, Some(rdf_type), Some(functional.into()), None);
    let mut out = std::collections::HashSet::new();
    for quad in quads.flatten() {
        if let (GraphName::NamedNode(g), NamedOrBlankNode::NamedNode(s)) =
            (&quad.graph_name, &quad.subject)
            && fleet
                .config
                .graph_base
                .item_of_graph(g.as_str())
                .is_ok_and(|i| i.kind == ItemKind::Ontology)
        {
            out.insert(s.as_str().to_owned());
        }
    }
    out
}

fn read_graph(
    fleet: &Fleet,
    w: &RepoWriter<'_>,
    blob: Option<Oid>,
) -> Result<Option<CanonicalGraph>, FleetError> {
    let Some(b) = blob else { return Ok(None) };
    // The blob may have been made earlier in this batch, not flushed yet.
    let bytes = w.read_blob(b)?;
    let genid = fleet.config.graph_base.genid_prefix();
    std::str::from_utf8(&bytes)
        .map_err(|e| e.to_string())
        .and_then(|text| CanonicalGraph::parse_ntriples(text, &genid).map_err(|e| e.to_string()))
        .map(Some)
        .map_err(|e| FleetError::Store(format!("stored blob {b} is not canonical N-Triples: {e}")))
}

pub(crate) fn commit_event(
    fleet: &Fleet,
    commit: Oid,
    parents: &[Oid],
    author: &str,
    summary: &str,
    items: &[(ItemRef, Option<Oid>)],
) -> Event {
    Event {
        kind: "commit",
        data: serde_json::json!({
            "fleet": fleet.config.name.as_str(),
            "commit": commit.to_string(),
            "parents": parents.iter().map(|p| p.to_string()).collect::<Vec<_>>(),
            "author": author,
            "message": summary,
            "items": items.iter().map(|(i, _)| i.to_string()).collect::<Vec<_>>(),
        }),
    }
}

/// Per-item line counts of a change from `old` to `new`.
fn counts(old: Option<&CanonicalGraph>, new: Option<&CanonicalGraph>) -> (u64, u64) {
    let empty = CanonicalGraph::empty();
    let (o, n) = (old.unwrap_or(&empty), new.unwrap_or(&empty));
    (n.minus(o).len() as u64, o.minus(n).len() as u64)
}

#[allow(clippy::too_many_arguments)]
fn push(
    fleet: &Fleet,
    w: &mut RepoWriter<'_>,
    ix: &Index,
    out: &mut Batch,
    caller: &Caller,
    patch_id: &str,
    digest: &str,
    prev: Oid,
    items: Vec<PushedItem>,
) -> Result<PushOutcome, FleetError> {
    // Checked again here: two pushes with one id may share a batch.
    if let Some(done) = already_applied(ix, caller, patch_id, digest)? {
        return Ok(done);
    }
    let head = ix
        .head()
        .cloned()
        .ok_or_else(|| FleetError::Store("fleet has no main".into()))?;
    let applied = || AppliedPatch {
        member: caller.member.to_string(),
        id: patch_id.to_owned(),
        digest: Some(digest.to_owned()),
    };
    let record = |outcome: &PushOutcome| {
        Update::Patch(
            (caller.member.to_string(), patch_id.to_owned()),
            PatchRecord {
                digest: Some(digest.to_owned()),
                outcome: outcome.clone(),
            },
        )
    };
    let prev_tree = ix
        .tree_of(prev)
        .ok_or_else(|| FleetError::UnknownCommit(prev.to_string()))?;
    let author = author_of(fleet, caller);
    // The robot's own commit: prev plus its changes.
    let mut tree_changes = Vec::new();
    let mut own_items = Vec::new();
    let mut theirs_blobs = Vec::with_capacity(items.len());
    let (mut added, mut removed) = (0, 0);
    for p in &items {
        let blob = match &p.theirs {
            Some(g) => Some(w.blob(g.to_ntriples().as_bytes())?),
            None => None,
        };
        theirs_blobs.push(blob);
        if blob != p.base {
            // A base from before the move to the sharded layout still has
            // the item at its flat path; the robot's commit must not hold
            // it twice (removing a path that is absent changes nothing).
            tree_changes.push((p.item.flat_repo_path(), None));
            tree_changes.push((p.item.repo_path(), blob));
            own_items.push((p.item.clone(), blob));
            added += p.added;
            removed += p.removed;
        }
    }
    if own_items.is_empty() {
        // Only headers, only aborted transactions, or changes that cancel
        // out: nothing to commit, and nothing recorded (a retry is again a
        // no-op). The answer names main's head as both commit and head.
        return Ok(PushOutcome {
            commit: head.id.to_string(),
            head: head.id.to_string(),
            merged: false,
            conflicts: Vec::new(),
        });
    }
    let own_tree = w.update_tree(prev_tree, &tree_changes)?;
    let summary = format!("push from {}: {} item(s)", caller.member, own_items.len());
    let ff = prev == head.id;
    let own_trailers = Trailers {
        patch: ff.then(applied),
        items: own_items.clone(),
        added,
        removed,
        ..Trailers::default()
    };
    let own = w.commit(own_tree, &[prev], &author, &own_trailers.message(&summary))?;
    out.updates
        .push(Update::Robot(caller.member.to_string(), own));
    if ff {
        for (p, blob) in items.iter().zip(&theirs_blobs) {
            if *blob != p.base {
                out.store.push((
                    fleet.config.graph_base.item_graph(&p.item),
                    p.theirs.as_ref().map(|g| g.to_ntriples()),
                ));
            }
        }
        out.events.push(commit_event(
            fleet,
            own,
            &[prev],
            caller.member.as_str(),
            &summary,
            &own_items,
        ));
        out.updates.push(Update::Main(MainEntry {
            id: own,
            tree: own_tree,
            author: caller.member.to_string(),
            items: own_items,
        }));
        let outcome = PushOutcome {
            commit: own.to_string(),
            head: own.to_string(),
            merged: false,
            conflicts: Vec::new(),
        };
        out.updates.push(record(&outcome));
        return Ok(outcome);
    }
    out.updates.push(Update::Side {
        id: own,
        tree: own_tree,
        parent: prev,
        items: own_items,
    });
    // Merge into main item by item, by the fleet's own ontology.
    let functional = fleet_functional(fleet);
    let rules = MergeRules::with_functional(&functional);
    let mut main_changes = Vec::new();
    let mut main_items = Vec::new();
    let mut conflict_ids = Vec::new();
    let mut next_conflict: u64 = ix.next_conflict_id().parse().unwrap_or(1);
    let (mut m_added, mut m_removed) = (0, 0);
    let now = rfc3339((fleet.clock)());
    for (p, theirs_blob) in items.iter().zip(&theirs_blobs) {
        if *theirs_blob == p.base {
            continue;
        }
        let ours_blob = ix.item_at_head(&p.item);
        if ours_blob == *theirs_blob {
            continue;
        }
        let graph = fleet.config.graph_base.item_graph(&p.item);
        if ours_blob == p.base {
            main_changes.push((p.item.repo_path(), *theirs_blob));
            main_items.push((p.item.clone(), *theirs_blob));
            out.store
                .push((graph, p.theirs.as_ref().map(|g| g.to_ntriples())));
            m_added += p.added;
            m_removed += p.removed;
            continue;
        }
        let base_g = read_graph(fleet, w, p.base)?;
        let ours_g = read_graph(fleet, w, ours_blob)?;
        match merge_item(
            Some(p.item.kind),
            base_g.as_ref(),
            ours_g.as_ref(),
            p.theirs.as_ref(),
            &rules,
        ) {
            ItemMerge::Clean(merged) => {
                let blob = match &merged {
                    Some(g) => Some(w.blob(g.to_ntriples().as_bytes())?),
                    None => None,
                };
                if blob != ours_blob {
                    let (a, r) = counts(ours_g.as_ref(), merged.as_ref());
                    m_added += a;
                    m_removed += r;
                    main_changes.push((p.item.repo_path(), blob));
                    main_items.push((p.item.clone(), blob));
                    out.store.push((graph, merged.map(|g| g.to_ntriples())));
                }
            }
            ItemMerge::Conflict { reasons, .. } => {
                let id = format!("{next_conflict:06}");
                next_conflict += 1;
                let record = ConflictRecord {
                    id: id.clone(),
                    state: "open".into(),
                    kind: p.item.kind.to_string(),
                    item: p.item.id.to_string(),
                    robot: caller.member.to_string(),
                    reasons: reasons_json(&reasons),
                    created: now.clone(),
                    commits: ConflictCommits {
                        base: prev.to_string(),
                        ours: head.id.to_string(),
                        theirs: own.to_string(),
                    },
                    ours_by: ix.item_author(&p.item).map(str::to_owned),
                    theirs_by: Some(caller.member.to_string()),
                    resolution: None,
                };
                let json = serde_json::to_vec_pretty(&record)
                    .map_err(|e| FleetError::Store(e.to_string()))?;
                let record_blob = w.blob(&json)?;
                let dir = format!("conflicts/{id}");
                main_changes.push((format!("{dir}/record.json"), Some(record_blob)));
                for (name, blob) in [
                    ("base.nt", p.base),
                    ("ours.nt", ours_blob),
                    ("theirs.nt", *theirs_blob),
                ] {
                    if let Some(b) = blob {
                        main_changes.push((format!("{dir}/{name}"), Some(b)));
                    }
                }
                out.events.push(Event {
                    kind: "conflict",
                    data: serde_json::json!({
                        "fleet": fleet.config.name.as_str(),
                        "id": id,
                        "kind": record.kind,
                        "item": record.item,
                        "robot": record.robot,
                        "reasons": record.reasons,
                    }),
                });
                out.updates.push(Update::Conflict(Box::new(ConflictEntry {
                    record,
                    sides: [p.base, ours_blob, *theirs_blob],
                    resolved_in: None,
                })));
                conflict_ids.push(id);
            }
        }
    }
    let merge_tree = w.update_tree(head.tree, &main_changes)?;
    let trailers = Trailers {
        patch: Some(applied()),
        push: Some(own),
        items: main_items.clone(),
        conflicts: conflict_ids.clone(),
        resolved: Vec::new(),
        added: m_added,
        removed: m_removed,
    };
    let merge_summary = if conflict_ids.is_empty() {
        format!("merge push from {}", caller.member)
    } else {
        format!(
            "merge push from {} with {} conflict(s)",
            caller.member,
            conflict_ids.len()
        )
    };
    let parents = [head.id, own];
    let merge = w.commit(
        merge_tree,
        &parents,
        &author,
        &trailers.message(&merge_summary),
    )?;
    out.events.push(commit_event(
        fleet,
        merge,
        &parents,
        caller.member.as_str(),
        &merge_summary,
        &main_items,
    ));
    out.updates.push(Update::Main(MainEntry {
        id: merge,
        tree: merge_tree,
        author: caller.member.to_string(),
        items: main_items,
    }));
    fleet.metrics.count_conflicts(conflict_ids.len() as u64);
    let outcome = PushOutcome {
        commit: own.to_string(),
        head: merge.to_string(),
        merged: true,
        conflicts: conflict_ids,
    };
    out.updates.push(record(&outcome));
    Ok(outcome)
}

/// The first result of the member's push with this id, if it was applied
/// with the same patch; `PatchIdReused` (409) if with a different one.
pub(crate) fn already_applied(
    ix: &Index,
    caller: &Caller,
    patch_id: &str,
    digest: &str,
) -> Result<Option<PushOutcome>, FleetError> {
    let Some(done) = ix.applied(caller.member.as_str(), patch_id) else {
        return Ok(None);
    };
    match &done.digest {
        Some(d) if d != digest => Err(FleetError::PatchIdReused {
            id: patch_id.to_owned(),
            member: caller.member.to_string(),
            first: done.outcome.commit.clone(),
        }),
        _ => Ok(Some(done.outcome.clone())),
    }
}

/// A single-parent commit on main being built by an edit or a resolution:
/// its tree entries, the items it changes and their triple counts.
#[derive(Default)]
struct MainChange {
    /// Tree entries to write: repository path and blob (`None`: remove).
    tree: Vec<(String, Option<Oid>)>,
    /// Items changed, with their new blob.
    items: Vec<(ItemRef, Option<Oid>)>,
    added: u64,
    removed: u64,
}

impl MainChange {
    /// Adds an item's new content (`None`: deleted) unless main already
    /// holds exactly that, and queues the store update.
    fn item(
        &mut self,
        fleet: &Fleet,
        w: &mut RepoWriter<'_>,
        ix: &Index,
        out: &mut Batch,
        item: &ItemRef,
        graph: Option<&CanonicalGraph>,
    ) -> Result<(), FleetError> {
        let blob = match graph {
            Some(g) => Some(w.blob(g.to_ntriples().as_bytes())?),
            None => None,
        };
        let current = ix.item_at_head(item);
        if blob == current {
            return Ok(());
        }
        let old = read_graph(fleet, w, current)?;
        let (a, r) = counts(old.as_ref(), graph);
        self.added += a;
        self.removed += r;
        self.tree.push((item.repo_path(), blob));
        self.items.push((item.clone(), blob));
        out.store.push((
            fleet.config.graph_base.item_graph(item),
            graph.map(|g| g.to_ntriples()),
        ));
        Ok(())
    }

    /// Commits on top of `head` as `caller`, with `summary` (the event's
    /// message), `body` after it and the trailers, and queues the commit
    /// event and main's new entry.
    #[allow(clippy::too_many_arguments)]
    fn commit(
        self,
        fleet: &Fleet,
        w: &mut RepoWriter<'_>,
        out: &mut Batch,
        caller: &Caller,
        head: &MainEntry,
        summary: &str,
        body: &str,
        resolved: Vec<String>,
    ) -> Result<Oid, FleetError> {
        let tree = w.update_tree(head.tree, &self.tree)?;
        let trailers = Trailers {
            items: self.items.clone(),
            resolved,
            added: self.added,
            removed: self.removed,
            ..Trailers::default()
        };
        let commit = w.commit(
            tree,
            &[head.id],
            &author_of(fleet, caller),
            &trailers.message(&format!("{summary}{body}")),
        )?;
        out.events.push(commit_event(
            fleet,
            commit,
            &[head.id],
            caller.member.as_str(),
            summary,
            &self.items,
        ));
        out.updates.push(Update::Main(MainEntry {
            id: commit,
            tree,
            author: caller.member.to_string(),
            items: self.items,
        }));
        Ok(commit)
    }
}

#[allow(clippy::too_many_arguments)]
fn edit(
    fleet: &Fleet,
    w: &mut RepoWriter<'_>,
    ix: &Index,
    out: &mut Batch,
    caller: &Caller,
    items: Vec<(ItemRef, Option<CanonicalGraph>)>,
    expect: &[(ItemRef, Expect)],
    message: &str,
) -> Result<CommitOutcome, FleetError> {
    let head = ix
        .head()
        .cloned()
        .ok_or_else(|| FleetError::Store("fleet has no main".into()))?;
    for (item, e) in expect {
        let current = ix.item_at_head(item);
        match (e, current) {
            (Expect::Blob(b), Some(c)) if c == *b => {}
            (Expect::Blob(_), Some(c)) => {
                return Err(FleetError::Stale {
                    current: c.to_string(),
                });
            }
            (Expect::Blob(_), None) | (Expect::Any, None) => {
                return Err(FleetError::Stale {
                    current: "absent".into(),
                });
            }
            (Expect::Any, Some(_)) => {}
            (Expect::Exists, Some(_)) => {}
            (Expect::Exists, None) => return Err(FleetError::NotFound(format!("no item {item}"))),
        }
    }
    let mut change = MainChange::default();
    for (item, graph) in &items {
        let graph = graph.as_ref().filter(|g| !g.is_empty());
        change.item(fleet, w, ix, out, item, graph)?;
    }
    if change.tree.is_empty() {
        return Ok(CommitOutcome {
            commit: head.id.to_string(),
            head: head.id.to_string(),
            changed: false,
            merged: false,
        });
    }
    let commit = change.commit(fleet, w, out, caller, &head, message, "", Vec::new())?;
    if caller.role == Role::Robot {
        out.updates
            .push(Update::Robot(caller.member.to_string(), commit));
    }
    Ok(CommitOutcome {
        commit: commit.to_string(),
        head: commit.to_string(),
        changed: true,
        merged: false,
    })
}

#[allow(clippy::too_many_arguments)]
fn resolve(
    fleet: &Fleet,
    w: &mut RepoWriter<'_>,
    ix: &Index,
    out: &mut Batch,
    caller: &Caller,
    id: &str,
    take: Take,
    message: Option<String>,
    if_match: Option<Oid>,
) -> Result<CommitOutcome, FleetError> {
    let entry = ix
        .conflicts
        .get(id)
        .cloned()
        .ok_or_else(|| FleetError::NotFound(format!("no conflict {id}")))?;
    if entry.record.state != "open" {
        return Err(FleetError::AlreadyResolved(id.to_owned()));
    }
    let head = ix
        .head()
        .cloned()
        .ok_or_else(|| FleetError::Store("fleet has no main".into()))?;
    let item = ItemRef::parse(&entry.record.kind, &entry.record.item)
        .map_err(|e| FleetError::Store(format!("conflict {id}: {e}")))?;
    let decision = match &take {
        Take::Base => read_graph(fleet, w, entry.sides[0])?,
        Take::Ours => read_graph(fleet, w, entry.sides[1])?,
        Take::Theirs => read_graph(fleet, w, entry.sides[2])?,
        Take::Edited(g) => Some(g.clone()),
    }
    .filter(|g| !g.is_empty());
    if let Some(g) = &decision {
        let violations = fleetkb_core::validate::validate_item(item.kind, g);
        if !violations.is_empty() {
            return Err(FleetError::Invalid(vec![(item.to_string(), violations)]));
        }
    }
    // Main may have moved on since the conflict was recorded (another
    // resolution, an edit, a later push). The decision is about the
    // record's `ours`, so it is merged three-way onto today's main: base
    // is what main held then, one side the decision, the other today's
    // main. Replacing the item outright would silently undo those later
    // decisions. `if_match` naming today's version says the operator has
    // seen it, so the decision then replaces it as is.
    let current = ix.item_at_head(&item);
    if let Some(expected) = if_match
        && current != Some(expected)
    {
        return Err(FleetError::Stale {
            current: current.map_or_else(|| "absent".to_owned(), |c| c.to_string()),
        });
    }
    let moved = current != entry.sides[1] && if_match.is_none();
    let content = if moved {
        let then = read_graph(fleet, w, entry.sides[1])?;
        let now = read_graph(fleet, w, current)?;
        match merge_item(
            Some(item.kind),
            then.as_ref(),
            now.as_ref(),
            decision.as_ref(),
            &MergeRules::with_functional(&fleet_functional(fleet)),
        ) {
            ItemMerge::Clean(merged) => merged.filter(|g| !g.is_empty()),
            ItemMerge::Conflict { reasons, .. } => {
                return Err(FleetError::ResolutionClash(Box::new(ResolutionClash {
                    id: id.to_owned(),
                    item: item.to_string(),
                    current: now.map(|g| g.to_ntriples()).unwrap_or_default(),
                    etag: current.map(|c| c.to_string()),
                    by: ix.item_author(&item).map(str::to_owned),
                    reasons: reasons_json(&reasons),
                })));
            }
        }
    } else {
        decision
    };
    let mut record = entry.record.clone();
    record.state = "resolved".into();
    record.resolution = Some(ResolutionJson {
        take: take.name().to_owned(),
        by: caller.member.to_string(),
        time: rfc3339((fleet.clock)()),
        message: message.clone(),
        merged: moved,
    });
    let json = serde_json::to_vec_pretty(&record).map_err(|e| FleetError::Store(e.to_string()))?;
    let record_blob = w.blob(&json)?;
    let mut change = MainChange::default();
    change
        .tree
        .push((format!("conflicts/{id}/record.json"), Some(record_blob)));
    change.item(fleet, w, ix, out, &item, content.as_ref())?;
    let summary = format!(
        "resolve conflict {id} on {item}: take {}{}",
        take.name(),
        if moved { ", merged onto main" } else { "" }
    );
    let body = message.map(|m| format!("\n\n{m}")).unwrap_or_default();
    let commit = change.commit(
        fleet,
        w,
        out,
        caller,
        &head,
        &summary,
        &body,
        vec![id.to_owned()],
    )?;
    out.events.push(Event {
        kind: "resolved",
        data: serde_json::json!({
            "fleet": fleet.config.name.as_str(),
            "id": id,
            "commit": commit.to_string(),
            "take": take.name(),
            "by": caller.member.as_str(),
            "merged": moved,
        }),
    });
    out.updates.push(Update::Conflict(Box::new(ConflictEntry {
        record,
        sides: entry.sides,
        resolved_in: Some(commit.to_string()),
    })));
    Ok(CommitOutcome {
        commit: commit.to_string(),
        head: commit.to_string(),
        changed: true,
        merged: moved,
    })
}

/// A merge's conflict reasons as records and answers carry them.
fn reasons_json(reasons: &[fleetkb_core::merge::ConflictReason]) -> Vec<ReasonJson> {
    reasons
        .iter()
        .map(|r| ReasonJson {
            code: r.code().to_owned(),
            message: r.to_string(),
        })
        .collect()
}
