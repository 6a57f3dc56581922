//! A robot's push, in the order it happens: answered from the record if
//! this patch was applied already; the robot's own commit on its `prev`;
//! then either main moves to it (`prev` was main's head) or it is merged
//! into main item by item, by the fleet's own ontology, conflicts recorded
//! under `conflicts/{id}/`.

use super::batch::{Batch, Update};
use super::context::{Ctx, blob_of, counts, main_head, reasons_json};
use super::jobs::PushedItem;
use crate::auth::Caller;
use crate::fleet::{Event, FleetError, rfc3339};
use crate::index::{
    AppliedPatch, ConflictCommits, ConflictEntry, ConflictRecord, Index, MainEntry, PatchRecord,
    PushOutcome, Trailers,
};
use crate::repo::{Author, Storage};
use fleetkb_core::ids::ItemRef;
use fleetkb_core::merge::{ItemMerge, MergeRules, merge_item};
use git2::Oid;

/// A push as the writer applies it (the job without its answer channel).
pub(super) struct Push<'a> {
    pub(super) caller: &'a Caller,
    pub(super) patch_id: &'a str,
    pub(super) digest: &'a str,
    pub(super) prev: Oid,
    pub(super) items: &'a [PushedItem],
}

/// The robot's own commit: `prev` plus its changes.
struct Own {
    id: Oid,
    /// Its author, also the merge's.
    author: Author,
    tree: Oid,
    /// The items it changes, with their new blob.
    items: Vec<(ItemRef, Option<Oid>)>,
    /// Per pushed item, in order: the robot's blob.
    theirs: Vec<Option<Oid>>,
}

/// Applies one push; its updates, store changes and events go to `out`.
pub(super) fn push(
    cx: &Ctx<'_>,
    st: &mut dyn Storage,
    ix: &Index,
    out: &mut Batch,
    p: &Push<'_>,
) -> Result<PushOutcome, FleetError> {
    // Checked again here: two pushes with one id may share a batch.
    if let Some(done) = already_applied(ix, p.caller, p.patch_id, p.digest)? {
        return Ok(done);
    }
    let head = main_head(ix)?;
    let Some(own) = own_commit(cx, st, ix, p, head.id)? else {
        // Only headers, only aborted transactions, or changes that cancel
        // out: nothing to commit, and nothing recorded (a retry is again a
        // no-op). The answer names main's head as both commit and head.
        return Ok(PushOutcome {
            commit: head.id.to_string(),
            head: head.id.to_string(),
            merged: false,
            conflicts: Vec::new(),
        });
    };
    out.updates
        .push(Update::Robot(p.caller.member.to_string(), own.id));
    let outcome = if p.prev == head.id {
        fast_forward(cx, out, p, own)
    } else {
        merge_into_main(cx, st, ix, out, p, &head, own)?
    };
    out.updates.push(Update::Patch(
        (p.caller.member.to_string(), p.patch_id.to_owned()),
        PatchRecord {
            digest: Some(p.digest.to_owned()),
            outcome: outcome.clone(),
        },
    ));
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

fn applied(p: &Push<'_>) -> AppliedPatch {
    AppliedPatch {
        member: p.caller.member.to_string(),
        id: p.patch_id.to_owned(),
        digest: Some(p.digest.to_owned()),
    }
}

fn summary(p: &Push<'_>, items: usize) -> String {
    format!("push from {}: {items} item(s)", p.caller.member)
}

/// Writes the robot's commit on `prev`; `None` when no item changes. The
/// commit carries the patch trailer only when it becomes main itself.
fn own_commit(
    cx: &Ctx<'_>,
    st: &mut dyn Storage,
    ix: &Index,
    p: &Push<'_>,
    head: Oid,
) -> Result<Option<Own>, FleetError> {
    let prev_tree = ix
        .tree_of(p.prev)
        .ok_or_else(|| FleetError::UnknownCommit(p.prev.to_string()))?;
    let mut tree_changes = Vec::new();
    let mut items = Vec::new();
    let mut theirs = Vec::with_capacity(p.items.len());
    let (mut added, mut removed) = (0, 0);
    for item in p.items {
        let blob = blob_of(st, item.theirs.as_ref())?;
        theirs.push(blob);
        if blob != item.base {
            // A base from before the move to the sharded layout still has
            // the item at its flat path; the robot's commit must not hold
            // it twice (removing a path that is absent changes nothing).
            tree_changes.push((item.item.flat_repo_path(), None));
            tree_changes.push((item.item.repo_path(), blob));
            items.push((item.item.clone(), blob));
            added += item.added;
            removed += item.removed;
        }
    }
    if items.is_empty() {
        return Ok(None);
    }
    let tree = st.update_tree(prev_tree, &tree_changes)?;
    let trailers = Trailers {
        patch: (p.prev == head).then(|| applied(p)),
        items: items.clone(),
        added,
        removed,
        ..Trailers::default()
    };
    let message = trailers.message(&summary(p, items.len()));
    let author = cx.author(p.caller);
    let id = st.commit(tree, &[p.prev], &author, &message)?;
    Ok(Some(Own {
        id,
        author,
        tree,
        items,
        theirs,
    }))
}

/// `prev` was main's head: the robot's commit becomes main.
fn fast_forward(cx: &Ctx<'_>, out: &mut Batch, p: &Push<'_>, own: Own) -> PushOutcome {
    for (item, blob) in p.items.iter().zip(&own.theirs) {
        if *blob != item.base {
            out.store.push((
                cx.graph_base.item_graph(&item.item),
                item.theirs.as_ref().map(|g| g.to_ntriples()),
            ));
        }
    }
    let member = p.caller.member.as_str();
    let summary = summary(p, own.items.len());
    out.events
        .push(cx.commit_event(own.id, &[p.prev], member, &summary, &own.items));
    out.updates.push(Update::Main(MainEntry {
        id: own.id,
        tree: own.tree,
        author: member.to_owned(),
        items: own.items,
    }));
    PushOutcome {
        commit: own.id.to_string(),
        head: own.id.to_string(),
        merged: false,
        conflicts: Vec::new(),
    }
}

/// What merging one pushed item into main gives.
enum ItemOutcome {
    /// Main keeps its version.
    Unchanged,
    /// Main takes this blob and content, with these line counts.
    Takes {
        blob: Option<Oid>,
        ntriples: Option<String>,
        added: u64,
        removed: u64,
    },
    /// The item conflicts: the reasons and main's blob.
    Conflict {
        reasons: Vec<fleetkb_core::merge::ConflictReason>,
        ours: Option<Oid>,
    },
}

/// Merges one pushed item whose blob differs from its base into main.
fn merge_one(
    cx: &Ctx<'_>,
    st: &mut dyn Storage,
    ix: &Index,
    item: &PushedItem,
    theirs: Option<Oid>,
) -> Result<ItemOutcome, FleetError> {
    let ours = ix.item_at_head(&item.item);
    if ours == theirs {
        return Ok(ItemOutcome::Unchanged);
    }
    if ours == item.base {
        return Ok(ItemOutcome::Takes {
            blob: theirs,
            ntriples: item.theirs.as_ref().map(|g| g.to_ntriples()),
            added: item.added,
            removed: item.removed,
        });
    }
    let base_g = cx.read_graph(st, item.base)?;
    let ours_g = cx.read_graph(st, ours)?;
    let rules = MergeRules::with_functional(cx.functional());
    match merge_item(
        Some(item.item.kind),
        base_g.as_ref(),
        ours_g.as_ref(),
        item.theirs.as_ref(),
        &rules,
    ) {
        ItemMerge::Clean(merged) => {
            let blob = blob_of(st, merged.as_ref())?;
            if blob == ours {
                return Ok(ItemOutcome::Unchanged);
            }
            let (added, removed) = counts(ours_g.as_ref(), merged.as_ref());
            Ok(ItemOutcome::Takes {
                blob,
                ntriples: merged.map(|g| g.to_ntriples()),
                added,
                removed,
            })
        }
        ItemMerge::Conflict { reasons, .. } => Ok(ItemOutcome::Conflict { reasons, ours }),
    }
}

/// `prev` is behind main: the robot's commit stays a side commit and a
/// merge commit (main, then the robot's) becomes main.
fn merge_into_main(
    cx: &Ctx<'_>,
    st: &mut dyn Storage,
    ix: &Index,
    out: &mut Batch,
    p: &Push<'_>,
    head: &MainEntry,
    own: Own,
) -> Result<PushOutcome, FleetError> {
    out.updates.push(Update::Side {
        id: own.id,
        tree: own.tree,
        parent: p.prev,
        items: own.items.clone(),
    });
    let mut tree = Vec::new();
    let mut items = Vec::new();
    let mut conflicts = Vec::new();
    let mut next_conflict: u64 = ix.next_conflict_id().parse().unwrap_or(1);
    let (mut added, mut removed) = (0, 0);
    let now = rfc3339((cx.clock)());
    for (item, theirs) in p.items.iter().zip(&own.theirs) {
        if *theirs == item.base {
            continue;
        }
        match merge_one(cx, st, ix, item, *theirs)? {
            ItemOutcome::Unchanged => {}
            ItemOutcome::Takes {
                blob,
                ntriples,
                added: a,
                removed: r,
            } => {
                added += a;
                removed += r;
                tree.push((item.item.repo_path(), blob));
                items.push((item.item.clone(), blob));
                out.store
                    .push((cx.graph_base.item_graph(&item.item), ntriples));
            }
            ItemOutcome::Conflict { reasons, ours } => {
                let id = format!("{next_conflict:06}");
                next_conflict += 1;
                let sides = [item.base, ours, *theirs];
                let record = ConflictRecord {
                    id: id.clone(),
                    state: "open".into(),
                    kind: item.item.kind.to_string(),
                    item: item.item.id.to_string(),
                    robot: p.caller.member.to_string(),
                    reasons: reasons_json(&reasons),
                    created: now.clone(),
                    commits: ConflictCommits {
                        base: p.prev.to_string(),
                        ours: head.id.to_string(),
                        theirs: own.id.to_string(),
                    },
                    ours_by: ix.item_author(&item.item).map(str::to_owned),
                    theirs_by: Some(p.caller.member.to_string()),
                    resolution: None,
                };
                record_conflict(cx, st, out, &mut tree, record, sides)?;
                conflicts.push(id);
            }
        }
    }
    let merge_tree = st.update_tree(head.tree, &tree)?;
    let trailers = Trailers {
        patch: Some(applied(p)),
        push: Some(own.id),
        items: items.clone(),
        conflicts: conflicts.clone(),
        resolved: Vec::new(),
        added,
        removed,
    };
    let member = p.caller.member.as_str();
    let summary = if conflicts.is_empty() {
        format!("merge push from {member}")
    } else {
        format!(
            "merge push from {member} with {} conflict(s)",
            conflicts.len()
        )
    };
    let parents = [head.id, own.id];
    let merge = st.commit(
        merge_tree,
        &parents,
        &own.author,
        &trailers.message(&summary),
    )?;
    out.events
        .push(cx.commit_event(merge, &parents, member, &summary, &items));
    out.updates.push(Update::Main(MainEntry {
        id: merge,
        tree: merge_tree,
        author: member.to_owned(),
        items,
    }));
    out.conflicts += conflicts.len() as u64;
    Ok(PushOutcome {
        commit: own.id.to_string(),
        head: merge.to_string(),
        merged: true,
        conflicts,
    })
}

/// Adds a conflict's record and its three sides to the merge's tree
/// changes, and queues its event and index entry.
fn record_conflict(
    cx: &Ctx<'_>,
    st: &mut dyn Storage,
    out: &mut Batch,
    tree: &mut Vec<(String, Option<Oid>)>,
    record: ConflictRecord,
    sides: [Option<Oid>; 3],
) -> Result<(), FleetError> {
    let json = serde_json::to_vec_pretty(&record).map_err(|e| FleetError::Store(e.to_string()))?;
    let dir = format!("conflicts/{}", record.id);
    tree.push((format!("{dir}/record.json"), Some(st.blob(&json)?)));
    for (name, blob) in ["base.nt", "ours.nt", "theirs.nt"].into_iter().zip(sides) {
        if let Some(b) = blob {
            tree.push((format!("{dir}/{name}"), Some(b)));
        }
    }
    out.events.push(Event {
        kind: "conflict",
        data: serde_json::json!({
            "fleet": cx.name,
            "id": record.id,
            "kind": record.kind,
            "item": record.item,
            "robot": record.robot,
            "reasons": record.reasons,
        }),
    });
    out.updates.push(Update::Conflict(Box::new(ConflictEntry {
        record,
        sides,
        resolved_in: None,
    })));
    Ok(())
}
