//! Direct edits of items on main, and operators' resolutions of conflicts:
//! each one commit on main's head, built by [`MainChange`].

use super::batch::{Batch, Update};
use super::context::{Ctx, blob_of, counts, main_head, reasons_json};
use super::jobs::{Expect, Take};
use crate::auth::Caller;
use crate::config::Role;
use crate::fleet::{CommitOutcome, Event, FleetError, ResolutionClash, rfc3339};
use crate::index::{ConflictEntry, Index, MainEntry, ResolutionJson, Trailers};
use crate::repo::Storage;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::ItemRef;
use fleetkb_core::merge::{ItemMerge, MergeRules, merge_item};
use git2::Oid;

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
        cx: &Ctx<'_>,
        st: &mut dyn Storage,
        ix: &Index,
        out: &mut Batch,
        item: &ItemRef,
        graph: Option<&CanonicalGraph>,
    ) -> Result<(), FleetError> {
        let blob = blob_of(st, graph)?;
        let current = ix.item_at_head(item);
        if blob == current {
            return Ok(());
        }
        let old = cx.read_graph(st, current)?;
        let (a, r) = counts(old.as_ref(), graph);
        self.added += a;
        self.removed += r;
        self.tree.push((item.repo_path(), blob));
        self.items.push((item.clone(), blob));
        out.store.push((
            cx.graph_base.item_graph(item),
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
        cx: &Ctx<'_>,
        st: &mut dyn Storage,
        out: &mut Batch,
        caller: &Caller,
        head: &MainEntry,
        summary: &str,
        body: &str,
        resolved: Vec<String>,
    ) -> Result<Oid, FleetError> {
        let tree = st.update_tree(head.tree, &self.tree)?;
        let trailers = Trailers {
            items: self.items.clone(),
            resolved,
            added: self.added,
            removed: self.removed,
            ..Trailers::default()
        };
        let commit = st.commit(
            tree,
            &[head.id],
            &cx.author(caller),
            &trailers.message(&format!("{summary}{body}")),
        )?;
        out.events.push(cx.commit_event(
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
pub(super) fn edit(
    cx: &Ctx<'_>,
    st: &mut dyn Storage,
    ix: &Index,
    out: &mut Batch,
    caller: &Caller,
    items: Vec<(ItemRef, Option<CanonicalGraph>)>,
    expect: &[(ItemRef, Expect)],
    message: &str,
) -> Result<CommitOutcome, FleetError> {
    let head = main_head(ix)?;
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
        change.item(cx, st, ix, out, item, graph)?;
    }
    if change.tree.is_empty() {
        return Ok(CommitOutcome {
            commit: head.id.to_string(),
            head: head.id.to_string(),
            changed: false,
            merged: false,
        });
    }
    let commit = change.commit(cx, st, out, caller, &head, message, "", Vec::new())?;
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
pub(super) fn resolve(
    cx: &Ctx<'_>,
    st: &mut dyn Storage,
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
    let head = main_head(ix)?;
    let item = ItemRef::parse(&entry.record.kind, &entry.record.item)
        .map_err(|e| FleetError::Store(format!("conflict {id}: {e}")))?;
    let decision = match &take {
        Take::Base => cx.read_graph(st, entry.sides[0])?,
        Take::Ours => cx.read_graph(st, entry.sides[1])?,
        Take::Theirs => cx.read_graph(st, entry.sides[2])?,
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
        let then = cx.read_graph(st, entry.sides[1])?;
        let now = cx.read_graph(st, current)?;
        match merge_item(
            Some(item.kind),
            then.as_ref(),
            now.as_ref(),
            decision.as_ref(),
            &MergeRules::with_functional(cx.functional()),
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
        time: rfc3339((cx.clock)()),
        message: message.clone(),
        merged: moved,
    });
    let json = serde_json::to_vec_pretty(&record).map_err(|e| FleetError::Store(e.to_string()))?;
    let record_blob = st.blob(&json)?;
    let mut change = MainChange::default();
    change
        .tree
        .push((format!("conflicts/{id}/record.json"), Some(record_blob)));
    change.item(cx, st, ix, out, &item, content.as_ref())?;
    let summary = format!(
        "resolve conflict {id} on {item}: take {}{}",
        take.name(),
        if moved { ", merged onto main" } else { "" }
    );
    let body = message.map(|m| format!("\n\n{m}")).unwrap_or_default();
    let commit = change.commit(
        cx,
        st,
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
            "fleet": cx.name,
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
