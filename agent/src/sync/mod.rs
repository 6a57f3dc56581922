//! The robot's sync client: push the staged changes to the hub as one RDF
//! Patch (`POST /fleets/{f}/changes`), then pull `GET /changes?since=BASE`,
//! keeping the robot's own version of every item under an open conflict
//! until an operator resolves it.
//!
//! The one thing to know: the outgoing patch is written to
//! `{kb}/sync/outbox.patch` (atomically, fsynced) *before* it is sent, and
//! removed only after the hub's 201 has been acted on. Any later sync,
//! including one after a crash or a timeout, resends that same file with the
//! same `H id`, and the hub answers a repeated id with its first result and
//! applies nothing twice. Staged changes leave the KB only once the hub has
//! accepted them; an unreachable or misbehaving hub leaves everything staged.
//!
//! Files under `{kb}/sync/`:
//!
//! | file | holds |
//! |---|---|
//! | `outbox.patch` | the push in flight, if any |
//! | `held.json` | `[{conflict, item}]`: items kept at the robot's version until their conflict is resolved |

mod client;
mod error;

pub use client::{
    ConflictReason, ConflictSummary, FleetInfo, HubClient, Member, PushResult, Resolution, Row,
};
pub use error::SyncError;

use crate::fsio::{self, Batch, remove_durable, write_atomic};
use crate::kb::{Kb, Staged};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemRef, commit_iri, commit_of_iri};
use fleetkb_core::patch::{self, Change, Dataset, Patch};
use fleetkb_core::progress::Reporter;
use oxigraph::model::GraphName;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::time::Duration;

const SYNC_DIR: &str = "sync";
const OUTBOX: &str = "outbox.patch";
const HELD: &str = "held.json";

/// Timeouts of the hub connection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timeouts {
    /// Time allowed to open a connection.
    pub connect: Duration,
    /// Time allowed for one whole request and its answer.
    pub request: Duration,
}

impl Default for Timeouts {
    fn default() -> Self {
        Self {
            connect: Duration::from_secs(5),
            request: Duration::from_secs(30),
        }
    }
}

/// What one sync did; the JSON form is what `fleetkb agent sync` prints.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SyncSummary {
    /// Items the push carried (0 when nothing was staged).
    pub pushed: usize,
    /// Items the pull changed locally.
    pub pulled: usize,
    /// The fleet commit the KB now stands on.
    pub head: String,
    /// Open conflicts on items this robot holds at its own version.
    pub conflicts: Vec<String>,
    /// Items the KB does not hold because they break the item limits
    /// (the hub allows more, or a file in the folder): reported, not fatal.
    #[serde(default)]
    pub skipped: Vec<crate::kb::Skipped>,
}

/// An item kept at the robot's version while its conflict is open.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Held {
    /// The hub's conflict id.
    pub conflict: String,
    /// The item, as `{kind}/{id}`.
    pub item: String,
}

/// A pull fetched and computed, not yet applied.
struct Pulled {
    /// The items it changes (`None`: deleted).
    changes: Vec<(ItemRef, Option<CanonicalGraph>)>,
    /// The fleet's head.
    head: String,
    /// Whether there is anything to record (items or a new head).
    moved: bool,
}

/// Syncs one knowledge base with its hub.
#[derive(Debug)]
pub struct SyncClient {
    hub: HubClient,
    progress: Reporter,
}

/// Checks that the hub's `you` is the KB's robot: a KB pushing with
/// another member's token would credit its changes to that member. A hub
/// that does not say who the token is passes.
pub fn check_member(config: &crate::kb::KbConfig, info: &FleetInfo) -> Result<(), SyncError> {
    match &info.you {
        Some(you) if you.id != config.robot.as_str() => Err(SyncError::WrongMember {
            fleet: config.fleet.to_string(),
            robot: config.robot.to_string(),
            member: you.id.clone(),
            role: you.role.clone(),
        }),
        _ => Ok(()),
    }
}

impl SyncClient {
    /// A client for the hub, fleet and token of `config`, with default
    /// timeouts.
    pub fn new(config: &crate::kb::KbConfig) -> Result<Self, SyncError> {
        Self::with_timeouts(config, Timeouts::default())
    }

    /// A client with explicit timeouts.
    pub fn with_timeouts(
        config: &crate::kb::KbConfig,
        timeouts: Timeouts,
    ) -> Result<Self, SyncError> {
        Ok(Self {
            hub: HubClient::new(
                &config.hub_url,
                config.fleet.as_str(),
                config.token.as_deref(),
                timeouts,
            )?,
            progress: Reporter::silent(),
        })
    }

    /// Reports how far a sync got (items pushed, received, stored) to
    /// `progress`.
    pub fn with_progress(mut self, progress: Reporter) -> Self {
        self.progress = progress;
        self
    }

    /// The underlying HTTP client.
    pub fn hub(&self) -> &HubClient {
        &self.hub
    }

    /// Pushes the staged changes (or resends the push in flight), then
    /// pulls main. On any error every staged change is still on disk.
    pub fn sync(&self, kb: &mut Kb) -> Result<SyncSummary, SyncError> {
        let started = std::time::Instant::now();
        self.progress.update("sync: asking the hub", 0, None);
        let result = self.sync_steps(kb);
        let summary = match &result {
            Ok(s) => format!(
                "sync: pushed {} item(s), pulled {} item(s) in {:.1} s",
                s.pushed,
                s.pulled,
                started.elapsed().as_secs_f64()
            ),
            // The caller reports the error itself.
            Err(_) => String::new(),
        };
        self.progress.finish("sync", &summary);
        result
    }

    fn sync_steps(&self, kb: &mut Kb) -> Result<SyncSummary, SyncError> {
        let dir = kb.dir().join(SYNC_DIR);
        let mut held = read_held(&dir)?;
        let mut first_pull = 0;
        if kb.config().base_commit.is_none() {
            first_pull = self.first_contact(kb)?;
        }
        self.release_resolved(kb, &mut held)?;
        let mut pushed = 0;
        let mut landing = None;
        let outbox = dir.join(OUTBOX);
        let pending = match read_outbox(&outbox)? {
            Some(p) => Some(p),
            None => build_push(kb, &held)?
                .map(|p| -> Result<Patch, SyncError> {
                    // Durable before it is sent: a retry resends these bytes.
                    // An unfinished batch that removes the outbox is
                    // finished first, or its replay would drop this one.
                    fsio::recover(kb.dir())?;
                    write_atomic(&outbox, p.to_text().as_bytes())?;
                    Ok(p)
                })
                .transpose()?,
        };
        if let Some(patch) = pending {
            let text = patch.to_text();
            self.progress.update(
                &format!("sync: pushing {} change(s)", patch.changes.len()),
                0,
                None,
            );
            let result = match self.hub.push(&text) {
                Ok(r) => r,
                Err(e) => {
                    if e.is_rejection() {
                        // A rejected push changed nothing on the hub: the
                        // next sync builds a fresh one from what is staged.
                        remove_durable(&outbox)?;
                    }
                    return Err(e);
                }
            };
            let genid = kb.config().graph_base.genid_prefix();
            let items = items_of(kb, &patch)?;
            pushed = items.len();
            for id in &result.conflicts {
                if held.iter().any(|h| &h.conflict == id) {
                    continue;
                }
                let item = self.hub.conflict_item(id)?;
                held.push(Held {
                    conflict: id.clone(),
                    item,
                });
            }
            let held_items: BTreeSet<&str> = held.iter().map(|h| h.item.as_str()).collect();
            // Clear only what is still staged exactly as it was sent: a
            // change staged after the outbox was written stays for later.
            let sent = sent_versions(kb, &patch, &items, &genid);
            let done: Vec<ItemRef> = items
                .iter()
                .filter(|i| !held_items.contains(i.to_string().as_str()))
                .filter(|i| {
                    let staged = match kb.staged().get(*i) {
                        Some(Staged::Put(g)) => Some(g.clone()),
                        Some(Staged::Delete) => None,
                        None => return false,
                    };
                    sent.get(*i).is_some_and(|s| *s == staged)
                })
                .cloned()
                .collect();
            // The held list, the cleared staged files and the outbox's
            // removal land together (with the pull, below): a crash leaves
            // either the outbox, whose resend the hub answers the same, or
            // none of it.
            let mut also = Batch::new(kb.dir());
            held_ops(&mut also, &held)?;
            also.remove(&Path::new(SYNC_DIR).join(OUTBOX));
            landing = Some((done, also));
        }
        // The pull reads only the synced items and the base commit, which
        // the push's end leaves alone, so both share one batch.
        let fetched = self.fetch(kb);
        let (done, also) = landing.unwrap_or_else(|| (Vec::new(), Batch::new(kb.dir())));
        let pulled = match fetched {
            Ok(p) => p,
            Err(e) => {
                kb.land_sync(&done, also, None)?;
                return Err(e);
            }
        };
        let apply = pulled
            .moved
            .then_some((&pulled.changes[..], pulled.head.as_str()));
        self.progress.update(
            &format!("sync: writing {} pulled item(s)", pulled.changes.len()),
            0,
            None,
        );
        kb.land_sync(&done, also, apply)?;
        Ok(SyncSummary {
            pushed,
            pulled: first_pull + pulled.changes.len(),
            head: pulled.head,
            conflicts: held.iter().map(|h| h.conflict.clone()).collect(),
            skipped: kb.skipped().into_iter().cloned().collect(),
        })
    }

    /// Pulls main into the synced items; returns the items changed and the
    /// new head.
    pub fn pull(&self, kb: &mut Kb) -> Result<(usize, String), SyncError> {
        let pulled = self.fetch(kb)?;
        if pulled.moved {
            self.progress.update(
                &format!("sync: writing {} pulled item(s)", pulled.changes.len()),
                0,
                None,
            );
            kb.apply_pulled(&pulled.changes, &pulled.head)?;
        }
        Ok((pulled.changes.len(), pulled.head))
    }

    /// What a pull brings, not yet applied.
    fn fetch(&self, kb: &Kb) -> Result<Pulled, SyncError> {
        let since = kb.config().base_commit.clone();
        self.progress
            .update("sync: receiving the fleet's changes", 0, None);
        let text = self.hub.changes(since.as_deref())?;
        self.progress.update("sync: reading the changes", 0, None);
        let patch = Patch::parse(&text).map_err(|e| SyncError::Garbage {
            what: "the changes patch".into(),
            message: e.to_string(),
        })?;
        let head = patch
            .id
            .as_deref()
            .and_then(commit_of_iri)
            .ok_or_else(|| SyncError::Garbage {
                what: "the changes patch".into(),
                message: "no `H id <urn:fleetkb:commit:...>` header".into(),
            })?
            .to_owned();
        let base = kb.config().graph_base.clone();
        let mut graphs: BTreeMap<String, ItemRef> = BTreeMap::new();
        for c in &patch.changes {
            if let GraphName::NamedNode(g) = &c.quad.graph_name
                && !graphs.contains_key(g.as_str())
            {
                let item = base
                    .item_of_graph(g.as_str())
                    .map_err(|e| SyncError::Garbage {
                        what: "the changes patch".into(),
                        message: e.to_string(),
                    })?;
                graphs.insert(g.as_str().to_owned(), item);
            }
        }
        let old: Dataset = graphs
            .iter()
            .filter_map(|(g, i)| kb.synced().get(i).map(|c| (g.clone(), c.clone())))
            .collect();
        let new = patch::apply(&old, &patch.changes, &base.genid_prefix());
        // An item the KB skipped (too large) has no local version for the
        // diff to apply to: it comes whole, and the KB checks it again.
        let mut changes: Vec<(ItemRef, Option<CanonicalGraph>)> = graphs
            .iter()
            .map(|(g, i)| match kb.skips(i) {
                true => Ok((i.clone(), self.hub.item(i)?)),
                false => Ok((i.clone(), new.get(g).cloned())),
            })
            .collect::<Result<_, SyncError>>()?;
        for item in kb.skipped_files() {
            if !graphs.values().any(|i| *i == item) {
                changes.push((item.clone(), self.hub.item(&item)?));
            }
        }
        Ok(Pulled {
            moved: since.as_deref() != Some(head.as_str()) || !changes.is_empty(),
            changes,
            head,
        })
    }

    /// Blocks until the hub's event stream announces a commit (Server-Sent
    /// Events), or `wait` passes; `true` when a commit came, so the caller
    /// should sync.
    pub fn wait_for_commit(&self, wait: Duration) -> Result<bool, SyncError> {
        self.hub.wait_for_event("commit", wait)
    }

    /// Before the first sync: check that the token is the KB's robot,
    /// adopt the fleet's graph base when the KB holds no synced items yet
    /// (a KB made while the hub was unreachable has a provisional one), and
    /// pull main; returns the items pulled.
    fn first_contact(&self, kb: &mut Kb) -> Result<usize, SyncError> {
        let info = self.hub.fleet_info()?;
        check_member(kb.config(), &info)?;
        let graph_base = info.graph_base;
        if graph_base != kb.config().graph_base && kb.synced().is_empty() {
            rebase_staged(kb, &graph_base)?;
            let mut config = kb.config().clone();
            if config.entity_base == config.graph_base.as_str() {
                config.entity_base = graph_base.as_str().to_owned();
            }
            config.graph_base = graph_base;
            kb.set_config(config)?;
        }
        // The first push needs a base: pull main first.
        Ok(self.pull(kb)?.0)
    }

    /// Drops the robot's held version of every item whose conflict the hub
    /// reports resolved; the pull then brings main's decision.
    fn release_resolved(&self, kb: &mut Kb, held: &mut Vec<Held>) -> Result<(), SyncError> {
        if held.is_empty() {
            return Ok(());
        }
        let resolved = self.hub.resolved_conflicts()?;
        let (gone, keep): (Vec<Held>, Vec<Held>) =
            held.drain(..).partition(|h| resolved.contains(&h.conflict));
        *held = keep;
        let still: BTreeSet<&str> = held.iter().map(|h| h.item.as_str()).collect();
        let mut release = Vec::new();
        for h in &gone {
            if still.contains(h.item.as_str()) {
                continue;
            }
            if let Some((kind, id)) = h.item.split_once('/')
                && let Ok(item) = ItemRef::parse(kind, id)
            {
                release.push(item);
            }
        }
        let mut also = Batch::new(kb.dir());
        held_ops(&mut also, held)?;
        kb.land_sync(&release, also, None)?;
        // Rebuild the synced versions of released items from main: the
        // change that settled them may predate the KB's base.
        if !release.is_empty() {
            let mut changes = Vec::new();
            for item in &release {
                changes.push((item.clone(), self.hub.item(item)?));
            }
            let head = kb.config().base_commit.clone().unwrap_or_default();
            if !head.is_empty() {
                kb.apply_pulled(&changes, &head)?;
            }
        }
        Ok(())
    }
}

/// Re-stages every staged item whose blank-node IRIs were minted under the
/// KB's provisional graph base (`{base}.well-known/genid/...`) with those
/// IRIs under the fleet's `new` base, so what is pushed names the fleet's
/// graphs only. Items without such IRIs are left as they are.
fn rebase_staged(kb: &mut Kb, new: &fleetkb_core::ids::GraphBase) -> Result<(), SyncError> {
    let old_genid = kb.config().graph_base.genid_prefix();
    let new_genid = new.genid_prefix();
    let from = format!("<{old_genid}");
    let to = format!("<{new_genid}");
    let moved: Vec<(ItemRef, CanonicalGraph)> = kb
        .staged()
        .iter()
        .filter_map(|(item, change)| match change {
            Staged::Put(g) => {
                let text = g.to_ntriples();
                text.contains(&from)
                    .then(|| (item.clone(), text.replace(&from, &to)))
            }
            Staged::Delete => None,
        })
        .map(|(item, text)| {
            CanonicalGraph::parse(
                text.as_bytes(),
                fleetkb_core::rdf_input::RdfSyntax::NTriples,
                &new_genid,
            )
            .map(|g| (item, g))
            .map_err(|e| SyncError::Outbox {
                message: format!("re-basing a staged item on the fleet's graph base: {e}"),
            })
        })
        .collect::<Result<_, _>>()?;
    for (item, graph) in moved {
        kb.stage_put(item.kind, &item.id, graph)?;
    }
    Ok(())
}

/// Items held at the robot's version, as recorded in the KB folder.
pub fn held(kb: &Kb) -> Result<Vec<Held>, SyncError> {
    read_held(&kb.dir().join(SYNC_DIR))
}

/// Whether a push is in flight (written, not yet acknowledged).
pub fn has_outbox(kb: &Kb) -> bool {
    kb.dir().join(SYNC_DIR).join(OUTBOX).exists()
}

/// The patch of every staged change not held, against the synced items,
/// with a fresh `H id`; `None` when there is nothing to send.
fn build_push(kb: &Kb, held: &[Held]) -> Result<Option<Patch>, SyncError> {
    let held_items: BTreeSet<&str> = held.iter().map(|h| h.item.as_str()).collect();
    let base = &kb.config().graph_base;
    let mut old = Dataset::new();
    let mut new = Dataset::new();
    for (item, change) in kb.staged() {
        if held_items.contains(format!("{}/{}", item.kind, item.id).as_str()) {
            continue;
        }
        let graph = base.item_graph(item);
        if let Some(g) = kb.synced().get(item) {
            old.insert(graph.clone(), g.clone());
        }
        if let Staged::Put(g) = change {
            new.insert(graph, g.clone());
        }
    }
    let changes = patch::diff(&old, &new);
    if changes.is_empty() {
        return Ok(None);
    }
    let prev = kb
        .config()
        .base_commit
        .as_deref()
        .ok_or(SyncError::NoBase)?;
    Ok(Some(Patch {
        id: Some(fresh_id()),
        prev: Some(commit_iri(prev)),
        headers: Vec::new(),
        changes,
    }))
}

/// The items a patch touches.
fn items_of(kb: &Kb, patch: &Patch) -> Result<Vec<ItemRef>, SyncError> {
    let base = &kb.config().graph_base;
    let mut out = BTreeSet::new();
    for c in &patch.changes {
        if let GraphName::NamedNode(g) = &c.quad.graph_name {
            let item = base
                .item_of_graph(g.as_str())
                .map_err(|e| SyncError::Outbox {
                    message: e.to_string(),
                })?;
            out.insert(item);
        }
    }
    Ok(out.into_iter().collect())
}

/// What each item became by the push: the synced version with the patch
/// applied (`None`: deleted).
fn sent_versions(
    kb: &Kb,
    patch: &Patch,
    items: &[ItemRef],
    genid: &str,
) -> BTreeMap<ItemRef, Option<CanonicalGraph>> {
    let base = &kb.config().graph_base;
    let old: Dataset = items
        .iter()
        .filter_map(|i| kb.synced().get(i).map(|g| (base.item_graph(i), g.clone())))
        .collect();
    let changes: Vec<Change> = patch.changes.clone();
    let new = patch::apply(&old, &changes, genid);
    items
        .iter()
        .map(|i| (i.clone(), new.get(&base.item_graph(i)).cloned()))
        .collect()
}

/// A fresh `urn:uuid:` (version 4) patch id.
fn fresh_id() -> String {
    let v: u128 = rand::random();
    let v = (v & !(0xf << 76) | (0x4 << 76)) & !(0x3 << 62) | (0x2 << 62);
    let h = format!("{v:032x}");
    format!(
        "urn:uuid:{}-{}-{}-{}-{}",
        &h[0..8],
        &h[8..12],
        &h[12..16],
        &h[16..20],
        &h[20..32]
    )
}

fn read_outbox(path: &Path) -> Result<Option<Patch>, SyncError> {
    let Some(data) = fsio::read_if_exists(path)? else {
        return Ok(None);
    };
    let text = String::from_utf8(data).map_err(|_| SyncError::Outbox {
        message: format!("{}: not UTF-8 text", path.display()),
    })?;
    let patch = Patch::parse(&text).map_err(|e| SyncError::Outbox {
        message: format!("{}: {e}", path.display()),
    })?;
    if patch.id.is_none() || patch.prev.is_none() {
        return Err(SyncError::Outbox {
            message: format!("{}: no `H id` or `H prev`", path.display()),
        });
    }
    Ok(Some(patch))
}

fn read_held(dir: &Path) -> Result<Vec<Held>, SyncError> {
    let path = dir.join(HELD);
    match fsio::read_if_exists(&path)? {
        Some(data) => serde_json::from_slice(&data).map_err(|e| SyncError::Outbox {
            message: format!("{}: {e}", path.display()),
        }),
        None => Ok(Vec::new()),
    }
}

/// Adds the writing of `sync/held.json` (its removal when nothing is held)
/// to a batch on the KB folder.
fn held_ops(batch: &mut Batch, held: &[Held]) -> Result<(), SyncError> {
    let rel = Path::new(SYNC_DIR).join(HELD);
    if held.is_empty() {
        batch.remove(&rel);
    } else {
        let data = serde_json::to_vec_pretty(held).map_err(|e| SyncError::Outbox {
            message: format!("held conflicts: {e}"),
        })?;
        batch.put(&rel, data);
    }
    Ok(())
}
