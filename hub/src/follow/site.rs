//! A site hub: its robots push here (the normal merge); its own commits
//! travel upstream as RDF Patches from the durable outbox of
//! [`super::state`], and the upstream's main comes back through the normal
//! merge, as a push by the member [`UPSTREAM_MEMBER`].
//!
//! A round: first every local change not yet acknowledged is sent (one
//! patch for each run of local commits on main, id
//! `urn:fleetkb:site:{fleet}:{last commit}`, based on the upstream's main
//! as last merged), then the upstream is fetched and its new main merged
//! (patch id `urn:fleetkb:upstream:{commit}`, based on the site commit that
//! holds the upstream's previous main). The upstream's three-way merge
//! records a clash there; the merge back records it here, so both hubs
//! show it. While the link is down nothing is lost: robots go on pushing
//! to main here, the outbox is the commits after `forwarded`, and a round
//! runs on each local commit, each upstream event, and each poll.

use super::FollowOptions;
use super::state::{InFlight, Refused, SiteState};
use super::upstream::{Link, LinkError};
use crate::auth::Caller;
use crate::fleet::{Fleet, FleetError};
use crate::http::Hub;
use crate::index::ConflictRecord;
use crate::repo;
use crate::writer::Take;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemRef, MemberId, commit_iri};
use fleetkb_core::patch::{Change, Dataset, Patch};
use git2::{Oid, Repository};
use std::collections::BTreeSet;
use std::sync::Arc;

/// The member the site's merges of the upstream are made as; its commits
/// on the site's main are never sent back upstream, so no member of a
/// site's fleet may have this id.
pub const UPSTREAM_MEMBER: &str = "upstream";

/// Keeps the site and its upstream in step until the task is dropped.
pub async fn run(hub: Arc<Hub>, options: FollowOptions) {
    let Some(fleet) = hub.fleets.get(&options.fleet) else {
        tracing::error!(fleet = %options.fleet, "the followed fleet is not open on this hub");
        return;
    };
    let mut state = match SiteState::load(fleet.path()) {
        Ok(Some(s)) => s,
        Ok(None) => {
            tracing::error!(fleet = %fleet.config.name, "the fleet has no site state; it is not following");
            return;
        }
        Err(e) => {
            tracing::error!(fleet = %fleet.config.name, error = %e, "cannot read the site state; not following");
            return;
        }
    };
    let link = Link::new(options);
    let listener = tokio::spawn(link.clone().listen());
    let mut local = fleet.subscribe();
    let mut rounds = super::upstream::Rounds::default();
    loop {
        let result = round(&fleet, &link, &mut state).await;
        rounds.report(
            fleet.config.name.as_str(),
            result,
            "pushes are kept here and sent when it answers",
        );
        if *hub.stopping.borrow() {
            break;
        }
        tokio::select! {
            () = link.changed.notified() => {}
            r = local.recv() => {
                if matches!(r, Err(tokio::sync::broadcast::error::RecvError::Closed)) {
                    break;
                }
            }
            () = tokio::time::sleep(link.poll_interval()) => {}
        }
        // Everything that happened meanwhile is handled by this round.
        while !matches!(
            local.try_recv(),
            Err(tokio::sync::broadcast::error::TryRecvError::Empty
                | tokio::sync::broadcast::error::TryRecvError::Closed)
        ) {}
    }
    listener.abort();
}

/// Sends the outbox, then merges the upstream's main.
async fn round(fleet: &Arc<Fleet>, link: &Link, state: &mut SiteState) -> Result<(), LinkError> {
    forward(fleet, link, state).await?;
    merge_upstream(fleet, link, state).await
}

/// What to do with the commits after `forwarded`.
enum Next {
    Nothing,
    /// Only the site's merges of the upstream: nothing to send up to here.
    Skip(Oid),
    Send {
        from: Oid,
        to: Oid,
    },
}

/// Sends every run of local commits after `forwarded`, one patch each.
async fn forward(fleet: &Arc<Fleet>, link: &Link, state: &mut SiteState) -> Result<(), LinkError> {
    loop {
        let flight = match state.in_flight.clone() {
            Some(f) => f,
            None => {
                let (from, to) = match plan(fleet, state)? {
                    Next::Nothing => return Ok(()),
                    Next::Skip(to) => {
                        state.forwarded = to.to_string();
                        state.save(fleet.path())?;
                        continue;
                    }
                    Next::Send { from, to } => (from, to),
                };
                let flight = InFlight {
                    id: format!("urn:fleetkb:site:{}:{to}", fleet.config.name),
                    prev: state.merged_upstream.clone(),
                    from: from.to_string(),
                    to: to.to_string(),
                };
                // Pinned before it is sent: a resend is this very patch.
                state.in_flight = Some(flight.clone());
                state.save(fleet.path())?;
                flight
            }
        };
        let f = Arc::clone(fleet);
        let pinned = flight.clone();
        let patch = tokio::task::spawn_blocking(move || forwarded_patch(&f, &pinned))
            .await
            .map_err(|e| FleetError::Store(format!("building the forwarded patch: {e}")))??;
        if let Some(text) = patch {
            match link.push(text.clone()).await {
                Ok(outcome) => {
                    if !outcome.conflicts.is_empty() {
                        tracing::info!(fleet = %fleet.config.name, conflicts = ?outcome.conflicts, upstream = %link.options.upstream, "the upstream recorded conflicts with this site's changes");
                    }
                }
                Err(LinkError::Refused { status, body, .. })
                    if super::upstream::refuses_for_good(status) =>
                {
                    let refused = set_aside(fleet, &flight, status, body, &text)?;
                    tracing::error!(fleet = %fleet.config.name, patch = %refused.id, status, error = %refused.error, file = %refused.file, upstream = %link.options.upstream, "the upstream refused this site's patch for good: set aside (its changes stay here only), the next ones go on");
                    state.refused.push(refused);
                }
                Err(e) => return Err(e),
            }
        }
        state.forwarded = flight.to;
        state.in_flight = None;
        state.save(fleet.path())?;
    }
}

/// Keeps a refused patch's bytes in `fleetkb-refused-{to}.rdfp` in the
/// repository folder; the record that names it goes into the state.
fn set_aside(
    fleet: &Fleet,
    flight: &InFlight,
    status: u16,
    error: String,
    text: &str,
) -> Result<Refused, FleetError> {
    let file = format!("fleetkb-refused-{}.rdfp", flight.to);
    repo::fetch::write_file_atomically(fleet.path(), &file, text.as_bytes())?;
    Ok(Refused {
        id: flight.id.clone(),
        from: flight.from.clone(),
        to: flight.to.clone(),
        status,
        error,
        at: crate::fleet::rfc3339((fleet.clock)()),
        file,
    })
}

/// Finds the next run of local commits after `forwarded` (skipping the
/// site's merges of the upstream, whose changes came from there).
fn plan(fleet: &Fleet, state: &SiteState) -> Result<Next, FleetError> {
    let forwarded = oid(&state.forwarded)?;
    let ix = fleet.index();
    let pos = ix
        .main
        .iter()
        .rposition(|e| e.id == forwarded)
        .ok_or_else(|| {
            FleetError::Store(format!(
                "the site state's forwarded commit {forwarded} is not on main"
            ))
        })?;
    let after = &ix.main[pos + 1..];
    let skip = after
        .iter()
        .take_while(|e| e.author == UPSTREAM_MEMBER)
        .count();
    let from = if skip > 0 {
        after[skip - 1].id
    } else {
        forwarded
    };
    let run = after[skip..]
        .iter()
        .take_while(|e| e.author != UPSTREAM_MEMBER)
        .last();
    Ok(match run {
        Some(last) => Next::Send { from, to: last.id },
        None if skip > 0 => Next::Skip(from),
        None => Next::Nothing,
    })
}

/// The patch of a flight: the items the commits in (`from`, `to`] changed,
/// from their version at `from` to their version at `to`; `None` when the
/// changes cancel out. Made from commits, so the same flight gives the
/// same bytes every time.
fn forwarded_patch(fleet: &Fleet, flight: &InFlight) -> Result<Option<String>, FleetError> {
    let (from, to, prev) = (oid(&flight.from)?, oid(&flight.to)?, oid(&flight.prev)?);
    let (old, new): (Vec<_>, Vec<_>) = {
        let ix = fleet.index();
        let start = ix.main.iter().rposition(|e| e.id == from);
        let end = ix.main.iter().rposition(|e| e.id == to);
        let (Some(start), Some(end)) = (start, end) else {
            return Err(FleetError::Store(format!(
                "the site state's flight {}..{} is not on main",
                flight.from, flight.to
            )));
        };
        let items: BTreeSet<&ItemRef> = ix.main[start + 1..=end]
            .iter()
            .flat_map(|e| e.items.iter().map(|(i, _)| i))
            .collect();
        items
            .into_iter()
            .map(|i| {
                (
                    (i.clone(), ix.item_at(from, i)),
                    (i.clone(), ix.item_at(to, i)),
                )
            })
            .unzip()
    };
    let changes = fleet.with_repo(|r| diff_items(fleet, r, &old, &new))?;
    if changes.is_empty() {
        return Ok(None);
    }
    let patch = Patch {
        id: Some(flight.id.clone()),
        prev: Some(commit_iri(&prev.to_string())),
        headers: Vec::new(),
        changes,
    };
    Ok(Some(patch.to_text()))
}

/// The changes from one version of some items to another (blobs; `None`:
/// absent).
fn diff_items(
    fleet: &Fleet,
    r: &Repository,
    old: &[(ItemRef, Option<Oid>)],
    new: &[(ItemRef, Option<Oid>)],
) -> Result<Vec<Change>, FleetError> {
    let genid = fleet.config.graph_base.genid_prefix();
    let mut sides = [Dataset::new(), Dataset::new()];
    for (side, items) in sides.iter_mut().zip([old, new]) {
        for (item, blob) in items {
            if let Some(b) = blob {
                let graph = crate::fleet::stored_graph(r, *b, item, &genid)?;
                side.insert(fleet.config.graph_base.item_graph(item), graph);
            }
        }
    }
    Ok(fleetkb_core::patch::diff(&sides[0], &sides[1]))
}

/// Fetches the upstream and merges its new main into the site's.
async fn merge_upstream(
    fleet: &Arc<Fleet>,
    link: &Link,
    state: &mut SiteState,
) -> Result<(), LinkError> {
    let refs = link.fetch(fleet.path().to_owned()).await?;
    if refs.main.to_string() == state.merged_upstream {
        return Ok(());
    }
    let (old, merged_as) = (oid(&state.merged_upstream)?, oid(&state.merged_as)?);
    let new = refs.main;
    close_resolved(fleet, old, new).await?;
    let f = Arc::clone(fleet);
    let changes = tokio::task::spawn_blocking(move || upstream_changes(&f, old, new, merged_as))
        .await
        .map_err(|e| FleetError::Store(format!("reading the upstream's changes: {e}")))??;
    if !changes.is_empty() {
        let caller = Caller {
            fleet: fleet.config.name.clone(),
            member: MemberId::new(UPSTREAM_MEMBER).map_err(|e| FleetError::Store(e.to_string()))?,
            role: crate::config::Role::Robot,
        };
        let outcome = fleet
            .push(
                &caller,
                format!("urn:fleetkb:upstream:{new}"),
                merged_as,
                changes,
            )
            .await?;
        if !outcome.conflicts.is_empty() {
            tracing::info!(fleet = %fleet.config.name, conflicts = ?outcome.conflicts, "the upstream's main clashes with this site's: conflicts recorded here");
        }
        state.merged_as = outcome.commit;
    }
    state.merged_upstream = new.to_string();
    state.save(fleet.path())?;
    Ok(())
}

/// Closes the site's open conflicts that the upstream has settled: each
/// conflict record that the upstream's main from `old` to `new` resolved
/// names an item; the site's open conflicts on that item made by merging
/// the upstream (robot [`UPSTREAM_MEMBER`]) are resolved here with the
/// upstream's item as it is at `new`, as [`UPSTREAM_MEMBER`] (so the
/// resolution is not sent back). Runs before `new` is merged, so that
/// the merge finds the site's item already equal to the upstream's. An
/// item the upstream's resolution removed leaves the site's conflict
/// open for an operator (logged).
async fn close_resolved(fleet: &Arc<Fleet>, old: Oid, new: Oid) -> Result<(), FleetError> {
    let f = Arc::clone(fleet);
    let settled = tokio::task::spawn_blocking(move || settled_upstream(&f, old, new))
        .await
        .map_err(|e| FleetError::Store(format!("reading the upstream's conflicts: {e}")))??;
    if settled.is_empty() {
        return Ok(());
    }
    let caller = Caller {
        fleet: fleet.config.name.clone(),
        member: MemberId::new(UPSTREAM_MEMBER).map_err(|e| FleetError::Store(e.to_string()))?,
        role: crate::config::Role::Operator,
    };
    for (item, upstream_id, graph) in settled {
        let open: Vec<String> = fleet
            .index()
            .conflicts
            .values()
            .filter(|c| {
                c.record.state == "open"
                    && c.record.robot == UPSTREAM_MEMBER
                    && c.record.kind == item.kind.as_str()
                    && c.record.item == item.id.as_str()
            })
            .map(|c| c.record.id.clone())
            .collect();
        for id in open {
            let Some(graph) = graph.clone() else {
                tracing::warn!(fleet = %fleet.config.name, conflict = %id, %item, upstream_conflict = %upstream_id, "the upstream resolved its conflict by removing the item; this site's conflict stays open for an operator");
                continue;
            };
            let message =
                format!("resolved upstream (its conflict {upstream_id}): the upstream's {item}");
            fleet
                .resolve(
                    &caller,
                    id.clone(),
                    Take::Edited(graph),
                    Some(message),
                    None,
                )
                .await?;
            tracing::info!(fleet = %fleet.config.name, conflict = %id, %item, upstream_conflict = %upstream_id, "closed: the upstream resolved the same clash");
        }
    }
    Ok(())
}

/// The items of the upstream's conflict records that are open (or absent)
/// at `old` and settled at `new`, with the record's id and the item's
/// graph at `new` (`None`: removed there).
fn settled_upstream(
    fleet: &Fleet,
    old: Oid,
    new: Oid,
) -> Result<Vec<(ItemRef, String, Option<CanonicalGraph>)>, FleetError> {
    let genid = fleet.config.graph_base.genid_prefix();
    fleet.with_repo(|r| {
        let (old_tree, new_tree) = (
            repo::commit_info(r, old)?.tree,
            repo::commit_info(r, new)?.tree,
        );
        let mut out = Vec::new();
        for (path, blob) in repo::diff_blobs(r, Some(old_tree), new_tree)? {
            let (Some(blob), true) = (
                blob,
                path.starts_with("conflicts/") && path.ends_with("/record.json"),
            ) else {
                continue;
            };
            let record: ConflictRecord = match serde_json::from_slice(&repo::read_blob(r, blob)?) {
                Ok(c) => c,
                Err(e) => {
                    tracing::warn!(fleet = %fleet.config.name, %path, error = %e, "the upstream's conflict record is not readable; skipped");
                    continue;
                }
            };
            let Ok(item) = ItemRef::parse(&record.kind, &record.item) else {
                continue;
            };
            if record.state == "open" {
                continue;
            }
            let graph = repo::blob_at(r, new_tree, &item.repo_path())?
                .map(|b| crate::fleet::stored_graph(r, b, &item, &genid))
                .transpose()?;
            out.push((item, record.id, graph));
        }
        Ok(out)
    })
}

/// The upstream's changes from `old` to `new` (its commits, fetched), as
/// changes to the site commit `merged_as`, which holds `old`'s items.
fn upstream_changes(
    fleet: &Fleet,
    old: Oid,
    new: Oid,
    merged_as: Oid,
) -> Result<Vec<Change>, FleetError> {
    fleet.with_repo(|r| {
        let (old_tree, new_tree) = (
            repo::commit_info(r, old)?.tree,
            repo::commit_info(r, new)?.tree,
        );
        let after = crate::fleet::tree_delta(r, Some(old_tree), new_tree)?;
        let before: Vec<(ItemRef, Option<Oid>)> = {
            let ix = fleet.index();
            after
                .iter()
                .map(|(i, _)| (i.clone(), ix.item_at(merged_as, i)))
                .collect()
        };
        diff_items(fleet, r, &before, &after)
    })
}

fn oid(s: &str) -> Result<Oid, FleetError> {
    Oid::from_str(s).map_err(|e| FleetError::Store(format!("site state: commit {s:?}: {e}")))
}
