//! One fleet at run time: its config, the published index, the in-memory
//! SPARQL store, reader handles on the repository, live graphs, events, and
//! the channel to its writer thread.
//!
//! Readers never wait for the writer and never see a commit before it is
//! durable: the writer publishes a batch (store first, then index) only after
//! its pack and refs are fsynced. Every method here may block on git or the
//! store; call them from `spawn_blocking`, never on the async executor.

use crate::auth::Caller;
use crate::config::FleetConfig;
use crate::index::{ConflictEntry, ConflictRecord, Index, PushOutcome, Trailers};
use crate::infer::Inferencer;
use crate::metrics::{FleetMetrics, Metrics};
use crate::repo::{self, MAIN_REF, RepoError};
use crate::snapshot;
use crate::writer::{self, EditJob, Expect, Job, PushJob, PushedItem, ResolveJob, Take};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemKind, ItemRef, MemberId, commit_iri};
use fleetkb_core::limits::{InputLimits, OverLimit};
use fleetkb_core::patch::{Change, Dataset, Op, Patch};
use fleetkb_core::validate::Violation;
use git2::{Oid, Repository};
use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::{GraphName, NamedNode, NamedOrBlankNode, Quad, Term, Triple};
use oxigraph::store::Store;
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, RwLock, mpsc};
use std::time::{Duration, Instant};

/// Seconds since the Unix epoch; injected so tests can fix time.
pub type Clock = fn() -> i64;

/// The system clock.
pub fn system_clock() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0)
}

/// Why a fleet operation failed; the HTTP layer maps each to its status.
#[derive(Debug, thiserror::Error)]
pub enum FleetError {
    #[error("commit {0} is not main or an ancestor of main")]
    UnknownCommit(String),
    #[error("{0}")]
    NotFound(String),
    #[error("{0}")]
    BadRequest(String),
    #[error("{} item(s) break their shapes", .0.len())]
    Invalid(Vec<(String, Vec<Violation>)>),
    /// An item would hold a literal or IRI longer than the hub's limit
    /// (`--max-literal`); `at` says where in the request (`change 3`).
    #[error("item {item}: {over}{} (the hub's --max-literal)", at.as_ref().map(|a| format!(" ({a})")).unwrap_or_default())]
    TooLarge {
        item: String,
        over: OverLimit,
        at: Option<String>,
    },
    #[error("the item changed since the ETag the request names (now {current})")]
    Stale { current: String },
    #[error("conflict {0} is already resolved")]
    AlreadyResolved(String),
    #[error(
        "patch id {id} was already used by {member} for a different patch (applied as {first}); send the same patch to retry, or a fresh id"
    )]
    PatchIdReused {
        id: String,
        member: String,
        first: String,
    },
    #[error(
        "conflict {}: main's {} changed since the conflict was recorded and the decision clashes with it; resolve against the current version (give its ETag as \"if_match\" to replace it)",
        .0.id,
        .0.item
    )]
    ResolutionClash(Box<ResolutionClash>),
    #[error("the hub is shutting down")]
    ShuttingDown,
    /// A fleet could not be opened (at start or when its file appeared):
    /// which fleet, which repository, and why.
    #[error("fleet {fleet}: cannot open its repository {}: {source}", path.display())]
    Open {
        fleet: String,
        path: PathBuf,
        source: Box<FleetError>,
    },
    /// The hub's disk (or quota) is full; the write changed nothing.
    #[error(
        "the hub's disk is full: the write was not stored and changed nothing; retry once space is freed"
    )]
    DiskFull,
    /// A queue or limit is full; the client may retry after `retry_after` s.
    #[error("{what}; retry in {retry_after} s")]
    Busy { what: String, retry_after: u64 },
    /// The fleet's writer failed (see [`crate::supervisor`]).
    #[error("the fleet's writer is down ({0}); see the hub's log")]
    WriterDown(String),
    #[error(transparent)]
    Repo(#[from] RepoError),
    #[error("store: {0}")]
    Store(String),
}

/// What a resolution clashed with: main's item as it is today (boxed in
/// [`FleetError::ResolutionClash`], so the error stays small).
#[derive(Debug)]
pub struct ResolutionClash {
    pub id: String,
    pub item: String,
    /// Main's version of the item now, as N-Triples.
    pub current: String,
    pub etag: Option<String>,
    /// Who wrote main's current version.
    pub by: Option<String>,
    pub reasons: Vec<crate::index::ReasonJson>,
}

impl From<git2::Error> for FleetError {
    fn from(e: git2::Error) -> Self {
        FleetError::Repo(RepoError::Git(e))
    }
}

/// A commit made on main for an edit or a resolution.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct CommitOutcome {
    pub commit: String,
    pub head: String,
    /// False when the edit changed nothing and no commit was made.
    #[serde(skip)]
    pub changed: bool,
    /// A resolution merged onto a main that had moved since the conflict.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub merged: bool,
}

/// One Server-Sent Event: `commit`, `conflict` or `resolved`.
#[derive(Debug, Clone)]
pub struct Event {
    pub kind: &'static str,
    pub data: serde_json::Value,
}

/// One entry of `GET /log`.
#[derive(Debug, Clone, Serialize)]
pub struct LogEntry {
    pub id: String,
    pub parents: Vec<String>,
    pub author: String,
    pub message: String,
    pub time: String,
    pub added: u64,
    pub removed: u64,
    /// The items the commit changed, as `{kind}/{id}`.
    pub items: Vec<String>,
    /// Conflict records the commit opened.
    pub conflicts: Vec<String>,
    /// Conflict records the commit resolved.
    pub resolved: Vec<String>,
}

/// One robot's sync state, an entry of `GET /robots`.
#[derive(Debug, Clone, Serialize)]
pub struct RobotStatus {
    pub id: String,
    pub platform: Option<String>,
    /// The robot's last pushed commit (`refs/robots/{robot}`), if any.
    pub last_push: Option<String>,
    /// When that commit was made (UTC).
    pub last_push_time: Option<String>,
    /// Main's head the robot's last pull (`GET /changes`) brought it to.
    pub last_sync: Option<String>,
    /// When that pull was (UTC).
    pub last_sync_time: Option<String>,
    /// Main's commits the robot has not seen: those since the later of its
    /// last pull and its last push reaching main. `None` before either.
    pub behind: Option<usize>,
    /// Seconds until its live graph expires; `None` when it has none.
    pub live_for: Option<u64>,
}

/// Options of a fleet at start.
#[derive(Debug, Clone)]
pub struct FleetOptions {
    pub clock: Clock,
    /// Largest number of queued writes made durable together.
    pub max_batch: usize,
    /// Where loading the store at start reports how far it got.
    pub progress: fleetkb_core::progress::Reporter,
    /// What an item may hold; every write path refuses more.
    pub limits: InputLimits,
    /// Most writes waiting for the writer; more are refused with 503.
    pub queue: usize,
}

impl Default for FleetOptions {
    fn default() -> Self {
        FleetOptions {
            clock: system_clock,
            max_batch: 256,
            progress: fleetkb_core::progress::Reporter::silent(),
            limits: InputLimits::DEFAULT,
            queue: crate::supervisor::DEFAULT_QUEUE,
        }
    }
}

/// A running fleet.
pub struct Fleet {
    /// The configuration the fleet was opened with. Its name and graph base
    /// never change while the hub runs; members and description may (a
    /// reload of the fleet file): read those from [`Fleet::current_config`].
    pub config: FleetConfig,
    /// The configuration as last (re)loaded.
    current: RwLock<Arc<FleetConfig>>,
    path: PathBuf,
    pub(crate) index: RwLock<Index>,
    pub(crate) store: Store,
    /// Reader handles, with the pack generation they were opened in.
    readers: Mutex<Vec<(u64, Repository)>>,
    /// Bumped by the writer after a repack: older handles hold removed
    /// packs open, so they are dropped rather than pooled again.
    pack_generation: std::sync::atomic::AtomicU64,
    jobs: Mutex<Option<mpsc::SyncSender<Job>>>,
    /// The writer's queue bound, restarts and health.
    pub supervisor: crate::supervisor::Supervisor,
    writer: Mutex<Option<std::thread::JoinHandle<()>>>,
    pub(crate) events: tokio::sync::broadcast::Sender<Event>,
    live: Mutex<HashMap<String, Instant>>,
    /// Each member's last pull (its last sync).
    pulls: crate::pulls::Pulls,
    /// This fleet's figures (shown only to its members).
    pub metrics: Arc<FleetMetrics>,
    pub(crate) clock: Clock,
    pub(crate) inferencer: Inferencer,
    /// What an item may hold (the hub's `--max-literal`).
    pub limits: InputLimits,
    /// How the store was filled at open.
    pub restored: Restored,
    /// The commit of the store snapshot on disk, once known to be there.
    snapshot_at: Mutex<Option<Oid>>,
}

/// How a fleet's store was filled at open, and how long it took.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Restored {
    /// The snapshot's commit, or `None`: rebuilt from git.
    pub snapshot: Option<Oid>,
    /// Items of main read from git (all of them on a rebuild; those
    /// changed since the snapshot's commit otherwise).
    pub from_git: usize,
    /// Quads inserted in all.
    pub quads: u64,
    /// Time to fill the store.
    pub ms: u64,
    /// Time to rebuild the index from git before it (always done).
    pub index_ms: u64,
}

impl std::fmt::Debug for Fleet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fleet")
            .field("name", &self.config.name)
            .field("path", &self.path)
            .finish()
    }
}

/// The bundled ontology's items, as the first commit of a new fleet.
fn seed_items() -> Vec<(ItemRef, CanonicalGraph)> {
    fleetkb_core::ontology::Ontology::bundled()
        .items()
        .into_iter()
        .map(|(id, g)| (ItemRef::new(ItemKind::Ontology, id), g))
        .collect()
}

impl Fleet {
    /// Opens the fleet's repository under `data` (creating and seeding it on
    /// first start), rebuilds every index from it and starts the writer.
    /// An error names the fleet and its repository ([`FleetError::Open`]).
    pub fn open(
        config: FleetConfig,
        data: &Path,
        metrics: Arc<Metrics>,
        options: FleetOptions,
    ) -> Result<Arc<Fleet>, FleetError> {
        let path = data.join(format!("{}.git", config.name));
        let fleet = config.name.to_string();
        Self::open_at(config, path.clone(), metrics, options).map_err(|source| FleetError::Open {
            fleet,
            path,
            source: Box::new(source),
        })
    }

    fn open_at(
        config: FleetConfig,
        path: PathBuf,
        metrics: Arc<Metrics>,
        options: FleetOptions,
    ) -> Result<Arc<Fleet>, FleetError> {
        let (repo, _) = repo::open_or_init(&path)?;
        let mut refs = repo::read_refs(&repo)?;
        if !refs.contains_key(MAIN_REF) {
            let mut w = repo::RepoWriter::new(&repo)?;
            let mut tree = w.empty_tree()?;
            let mut trailers = Trailers::default();
            let mut changes = Vec::new();
            for (item, graph) in seed_items() {
                let blob = w.blob(graph.to_ntriples().as_bytes())?;
                trailers.added += graph.len() as u64;
                changes.push((item.repo_path(), Some(blob)));
                trailers.items.push((item, Some(blob)));
            }
            tree = w.update_tree(tree, &changes)?;
            let author = repo::Author {
                name: "fleetkb-hub".into(),
                email: "hub@fleetkb.invalid".into(),
                time: (options.clock)(),
            };
            let message = trailers.message(&format!(
                "seed fleet {} with the bundled ontology",
                config.name
            ));
            let root = w.commit(tree, &[], &author, &message)?;
            refs.insert(MAIN_REF.to_owned(), root);
            w.flush(&refs)?;
        }
        // A repository from before the sharded layout is moved first, so
        // that main's tree is in one layout before anything indexes it.
        crate::layout::move_to_sharded(&repo, &mut refs, (options.clock)(), config.name.as_str())?;
        drop(repo);
        let repo = repo::open(&path)?;
        let started = Instant::now();
        let index = crate::history::build_index(&repo, &refs)?;
        let index_ms = started.elapsed().as_millis() as u64;
        let (store, mut restored) = open_store(&path, &config, &index, &options.progress)?;
        restored.index_ms = index_ms;
        let index_head = index.head_id();
        let inferencer = Inferencer::start(
            config.name.as_str(),
            store.clone(),
            config.graph_base.clone(),
        )
        .map_err(|e| FleetError::Store(format!("cannot start the inference thread: {e}")))?;
        let (events, _) = tokio::sync::broadcast::channel(1024);
        let supervisor = crate::supervisor::Supervisor::new(options.queue);
        let (tx, rx) = supervisor.channel();
        let metrics = metrics.fleet(config.name.as_str());
        let pulls = crate::pulls::Pulls::load(&path);
        let fleet = Arc::new(Fleet {
            current: RwLock::new(Arc::new(config.clone())),
            config,
            path,
            index: RwLock::new(index),
            store,
            readers: Mutex::new(vec![(0, repo)]),
            pack_generation: std::sync::atomic::AtomicU64::new(0),
            jobs: Mutex::new(Some(tx)),
            supervisor,
            writer: Mutex::new(None),
            events,
            live: Mutex::new(HashMap::new()),
            pulls,
            metrics,
            clock: options.clock,
            inferencer,
            limits: options.limits,
            snapshot_at: Mutex::new(restored.snapshot.filter(|c| index_head == Some(*c))),
            restored,
        });
        let for_thread = Arc::clone(&fleet);
        let max_batch = options.max_batch.max(1);
        let handle = std::thread::Builder::new()
            .name(format!("writer-{}", fleet.config.name))
            .spawn(move || crate::supervisor::supervise(for_thread, rx, max_batch))
            .map_err(|e| FleetError::Store(format!("cannot start the writer thread: {e}")))?;
        *lock(&fleet.writer) = Some(handle);
        Ok(fleet)
    }

    /// The configuration as last loaded: members and description current,
    /// name and graph base as at open.
    pub fn current_config(&self) -> Arc<FleetConfig> {
        Arc::clone(&self.current.read().unwrap_or_else(|e| e.into_inner()))
    }

    /// Takes a reloaded configuration (members, description). The caller
    /// has checked that its name and graph base are the running ones.
    pub(crate) fn set_config(&self, config: FleetConfig) {
        debug_assert_eq!(config.name, self.config.name);
        debug_assert_eq!(config.graph_base, self.config.graph_base);
        *self.current.write().unwrap_or_else(|e| e.into_inner()) = Arc::new(config);
    }

    /// The repository folder.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The SPARQL store: main's item graphs (`{graph_base}{kind}/{id}`),
    /// current as of the published head, the live graphs, and the inferred
    /// graph `{graph_base}inferred`, which may lag main (see [`crate::infer`]).
    pub fn store(&self) -> &Store {
        &self.store
    }

    /// Waits until the inferred graph covers main as published when called,
    /// or the timeout passes; true when it does.
    pub fn wait_inferred(&self, timeout: Duration) -> bool {
        self.inferencer.wait_current(timeout)
    }

    /// A read view of the index.
    pub fn index(&self) -> std::sync::RwLockReadGuard<'_, Index> {
        self.index.read().unwrap_or_else(|e| e.into_inner())
    }

    /// The fleet's bare repository, `{data}/{fleet}.git` (served read only
    /// by [`crate::git_http`]).
    pub fn repo_path(&self) -> &std::path::Path {
        &self.path
    }

    /// Main's head commit.
    pub fn head(&self) -> Option<Oid> {
        self.index().head_id()
    }

    /// Receives every event from now on.
    pub fn subscribe(&self) -> tokio::sync::broadcast::Receiver<Event> {
        self.events.subscribe()
    }

    /// Runs `f` with a repository handle from the pool.
    pub fn with_repo<R>(
        &self,
        f: impl FnOnce(&Repository) -> Result<R, FleetError>,
    ) -> Result<R, FleetError> {
        use std::sync::atomic::Ordering;
        let generation = self.pack_generation.load(Ordering::Acquire);
        let repo = match lock(&self.readers).pop() {
            Some((g, r)) if g == generation => r,
            _ => repo::open(&self.path)?,
        };
        let out = f(&repo);
        let mut pool = lock(&self.readers);
        if pool.len() < 8 && self.pack_generation.load(Ordering::Acquire) == generation {
            pool.push((generation, repo));
        }
        out
    }

    /// Called by the writer after a repack removed packs: pooled reader
    /// handles are dropped (they keep the removed files open).
    pub(crate) fn packs_replaced(&self) {
        self.pack_generation
            .fetch_add(1, std::sync::atomic::Ordering::AcqRel);
        lock(&self.readers).clear();
    }

    /// Parses a commit id the index knows (main or an ancestor of it).
    pub fn known_commit(&self, commit: &str) -> Result<Oid, FleetError> {
        let unknown = || FleetError::UnknownCommit(commit.to_owned());
        if commit.len() != 40 {
            return Err(unknown());
        }
        let oid = Oid::from_str(commit).map_err(|_| unknown())?;
        if self.index().knows(oid) {
            Ok(oid)
        } else {
            Err(unknown())
        }
    }

    /// An item's blob id and canonical N-Triples, on main or at `commit`.
    pub fn item(&self, item: &ItemRef, commit: Option<Oid>) -> Result<(Oid, Vec<u8>), FleetError> {
        let blob = {
            let ix = self.index();
            match commit {
                Some(c) => ix.item_at(c, item),
                None => ix.item_at_head(item),
            }
        };
        let blob = blob.ok_or_else(|| FleetError::NotFound(format!("no item {item}")))?;
        let bytes = self.with_repo(|r| Ok(repo::read_blob(r, blob)?))?;
        Ok((blob, bytes))
    }

    /// The whole dataset of item graphs at a commit (for `?commit=` queries).
    pub fn tree_at(&self, commit: Oid) -> Result<Dataset, FleetError> {
        let tree = self
            .index()
            .tree_of(commit)
            .ok_or_else(|| FleetError::UnknownCommit(commit.to_string()))?;
        let genid = self.config.graph_base.genid_prefix();
        self.with_repo(|r| {
            let mut out = Dataset::new();
            // Either layout: a commit from before the move is flat.
            for (item, blob) in tree_items(r, tree)? {
                let graph = stored_graph(r, blob, &item, &genid)?;
                out.insert(self.config.graph_base.item_graph(&item), graph);
            }
            Ok(out)
        })
    }

    /// Main's items, optionally of one kind.
    pub fn items(&self, kind: Option<ItemKind>) -> Vec<ItemRef> {
        self.index()
            .head_items
            .keys()
            .filter(|i| kind.is_none_or(|k| i.kind == k))
            .cloned()
            .collect()
    }

    /// Item counts on main, by kind.
    pub fn counts(&self) -> BTreeMap<&'static str, usize> {
        let mut out: BTreeMap<&'static str, usize> =
            ItemKind::ALL.iter().map(|k| (k.as_str(), 0)).collect();
        for item in self.index().head_items.keys() {
            *out.entry(item.kind.as_str()).or_default() += 1;
        }
        out
    }

    /// Main's commits, newest first (first parents only).
    pub fn log(&self, limit: usize) -> Result<Vec<LogEntry>, FleetError> {
        let ids: Vec<Oid> = {
            let ix = self.index();
            ix.main.iter().rev().take(limit).map(|e| e.id).collect()
        };
        self.with_repo(|r| {
            ids.iter()
                .map(|id| {
                    let c = repo::commit_info(r, *id)?;
                    let t = Trailers::parse(&c.message)
                        .map(|(t, _)| t)
                        .unwrap_or_default();
                    let message = crate::index::message_text(&c.message);
                    Ok(LogEntry {
                        id: c.id.to_string(),
                        parents: c.parents.iter().map(|p| p.to_string()).collect(),
                        author: c.author,
                        message,
                        time: rfc3339(c.time),
                        added: t.added,
                        removed: t.removed,
                        items: t.items.iter().map(|(i, _)| i.to_string()).collect(),
                        conflicts: t.conflicts,
                        resolved: t.resolved,
                    })
                })
                .collect()
        })
    }

    /// Every robot member's last push, how far main moved since it reached
    /// main, and whether its live graph is up.
    pub fn robots(&self) -> Result<Vec<RobotStatus>, FleetError> {
        let config = self.current_config();
        let now = Instant::now();
        let live = lock(&self.live).clone();
        // Under the index's lock only what it knows; commit times after.
        let robots: Vec<(RobotStatus, Option<Oid>)> = {
            let ix = self.index();
            config
                .members
                .iter()
                .filter(|m| m.role == crate::config::Role::Robot)
                .map(|m| {
                    let last = ix.robots.get(m.id.as_str()).copied();
                    let pull = self.pulls.get(m.id.as_str());
                    let pulled_to = pull.as_ref().and_then(|p| Oid::from_str(&p.head).ok());
                    let behind = [last, pulled_to]
                        .into_iter()
                        .flatten()
                        .map(|c| ix.behind(c))
                        .min();
                    let status = RobotStatus {
                        id: m.id.to_string(),
                        platform: m.platform.clone(),
                        last_push: last.map(|c| c.to_string()),
                        last_push_time: None,
                        last_sync_time: pull.as_ref().map(|p| rfc3339(p.time)),
                        last_sync: pull.map(|p| p.head),
                        behind,
                        live_for: live
                            .get(m.id.as_str())
                            .filter(|t| **t > now)
                            .map(|t| t.duration_since(now).as_secs()),
                    };
                    (status, last)
                })
                .collect()
        };
        self.with_repo(|r| {
            robots
                .into_iter()
                .map(|(mut status, last)| {
                    if let Some(c) = last {
                        status.last_push_time = Some(rfc3339(repo::commit_info(r, c)?.time));
                    }
                    Ok(status)
                })
                .collect()
        })
    }

    /// A member's pull: [`Fleet::changes_since`], recorded as the member's
    /// last sync.
    pub fn pull(&self, member: &str, since: Option<Oid>) -> Result<String, FleetError> {
        let (head, text) = self.changes_to_head(since)?;
        self.pulls.record(member, head.to_string(), (self.clock)());
        Ok(text)
    }

    /// RDF Patch text from `since` (or from empty) to main's head: `D` rows
    /// before `A` rows, each quad naming its item graph. Reads only the items
    /// changed since `since`.
    pub fn changes_since(&self, since: Option<Oid>) -> Result<String, FleetError> {
        Ok(self.changes_to_head(since)?.1)
    }

    /// Main's head and the patch from `since` to it.
    fn changes_to_head(&self, since: Option<Oid>) -> Result<(Oid, String), FleetError> {
        let (head, pairs) = {
            let ix = self.index();
            let head = ix
                .head_id()
                .ok_or_else(|| FleetError::Store("fleet has no main".into()))?;
            let pairs: Vec<(ItemRef, Option<Oid>, Option<Oid>)> = match since {
                Some(c) => ix
                    .changed_since(c)
                    .ok_or_else(|| FleetError::UnknownCommit(c.to_string()))?
                    .into_iter()
                    .map(|item| {
                        let old = ix.item_at(c, &item);
                        let new = ix.item_at_head(&item);
                        (item, old, new)
                    })
                    .filter(|(_, old, new)| old != new)
                    .collect(),
                None => ix
                    .head_items
                    .iter()
                    .map(|(i, b)| (i.clone(), None, Some(*b)))
                    .collect(),
            };
            (head, pairs)
        };
        let genid = self.config.graph_base.genid_prefix();
        let (old, new) = self.with_repo(|r| {
            let mut old = Dataset::new();
            let mut new = Dataset::new();
            for (item, before, after) in &pairs {
                let graph = self.config.graph_base.item_graph(item);
                for (blob, side) in [(before, &mut old), (after, &mut new)] {
                    if let Some(b) = blob {
                        side.insert(graph.clone(), stored_graph(r, *b, item, &genid)?);
                    }
                }
            }
            Ok((old, new))
        })?;
        let patch = Patch {
            id: Some(commit_iri(&head.to_string())),
            prev: since.map(|c| commit_iri(&c.to_string())),
            headers: Vec::new(),
            changes: fleetkb_core::patch::diff(&old, &new),
        };
        Ok((head, patch.to_text()))
    }

    /// Conflict records, optionally filtered by state.
    pub fn conflicts(&self, state: Option<&str>) -> Vec<ConflictRecord> {
        self.index()
            .conflicts
            .values()
            .filter(|c| state.is_none_or(|s| c.record.state == s))
            .map(|c| c.record.clone())
            .collect()
    }

    /// One conflict record with its three sides' N-Triples.
    pub fn conflict(&self, id: &str) -> Result<(ConflictEntry, [String; 3]), FleetError> {
        let entry = self
            .index()
            .conflicts
            .get(id)
            .cloned()
            .ok_or_else(|| FleetError::NotFound(format!("no conflict {id}")))?;
        let sides = self.with_repo(|r| {
            let read = |b: Option<Oid>| -> Result<String, FleetError> {
                match b {
                    Some(b) => Ok(String::from_utf8_lossy(&repo::read_blob(r, b)?).into_owned()),
                    None => Ok(String::new()),
                }
            };
            Ok([
                read(entry.sides[0])?,
                read(entry.sides[1])?,
                read(entry.sides[2])?,
            ])
        })?;
        Ok((entry, sides))
    }

    fn send(&self, job: Job) -> Result<(), FleetError> {
        match lock(&self.jobs).as_ref() {
            Some(tx) => self.supervisor.send(tx, job),
            None => Err(FleetError::ShuttingDown),
        }
    }

    /// Makes the writer thread panic (tests of its supervision).
    #[doc(hidden)]
    pub fn crash_writer(&self) -> Result<(), FleetError> {
        self.send(Job::Crash)
    }

    /// Applies a parsed patch as `caller`'s push: checks graphs, ids and
    /// items, then queues it for the writer and waits until it is durable.
    pub async fn push(
        self: &Arc<Self>,
        caller: &Caller,
        patch_id: String,
        prev: Oid,
        changes: Vec<Change>,
    ) -> Result<PushOutcome, FleetError> {
        let started = Instant::now();
        if !crate::index::valid_patch_id(&patch_id) {
            return Err(FleetError::BadRequest(format!(
                "H id {patch_id:?} is not a usable id: give an IRI without spaces or control characters"
            )));
        }
        let (digest, changes) = patch_digest(prev, changes);
        if let Some(done) = writer::already_applied(&self.index(), caller, &patch_id, &digest)? {
            return Ok(done);
        }
        let fleet = Arc::clone(self);
        let items = tokio::task::spawn_blocking(move || fleet.prepare_push(prev, &changes))
            .await
            .map_err(|e| FleetError::Store(format!("push preparation failed: {e}")))??;
        let (reply, wait) = tokio::sync::oneshot::channel();
        self.send(Job::Push(PushJob {
            caller: caller.clone(),
            patch_id,
            digest,
            prev,
            items,
            reply,
        }))?;
        let out = wait.await.map_err(|_| self.supervisor.gone())?;
        self.metrics
            .observe_push(started.elapsed(), out.as_ref().ok());
        out
    }

    /// Groups a patch's changes by item, applies them to the items at `prev`
    /// and validates the results.
    pub(crate) fn prepare_push(
        &self,
        prev: Oid,
        changes: &[Change],
    ) -> Result<Vec<PushedItem>, FleetError> {
        let base = &self.config.graph_base;
        let mut by_item: BTreeMap<ItemRef, Vec<&Change>> = BTreeMap::new();
        for (n, change) in changes.iter().enumerate() {
            let graph = match &change.quad.graph_name {
                GraphName::NamedNode(g) => g.as_str(),
                other => {
                    return Err(FleetError::BadRequest(format!(
                        "change {}: every quad must name its item graph ({base}{{kind}}/{{id}}), not {}",
                        n + 1,
                        if other.is_default_graph() {
                            "the default graph".to_owned()
                        } else {
                            other.to_string()
                        }
                    )));
                }
            };
            let item = base
                .item_of_graph(graph)
                .map_err(|e| FleetError::BadRequest(format!("change {}: {e}", n + 1)))?;
            // Only what is added: deleting an oversized triple that is
            // already stored is how it gets cleaned up.
            if change.op == Op::Add
                && let Err(over) = self.limits.check_quad(&change.quad)
            {
                return Err(FleetError::TooLarge {
                    item: item.to_string(),
                    over,
                    at: Some(format!("change {}", n + 1)),
                });
            }
            if change.op == Op::Delete
                && (matches!(change.quad.subject, NamedOrBlankNode::BlankNode(_))
                    || matches!(change.quad.object, Term::BlankNode(_)))
            {
                return Err(FleetError::BadRequest(format!(
                    "change {}: a deletion cannot name a blank node; stored items have none (use the skolem IRI)",
                    n + 1
                )));
            }
            by_item.entry(item).or_default().push(change);
        }
        let genid = base.genid_prefix();
        let bases: Vec<Option<Oid>> = {
            let ix = self.index();
            if !ix.knows(prev) {
                return Err(FleetError::UnknownCommit(prev.to_string()));
            }
            by_item.keys().map(|i| ix.item_at(prev, i)).collect()
        };
        let base_graphs: Vec<(String, CanonicalGraph)> = self.with_repo(|r| {
            by_item
                .keys()
                .zip(&bases)
                .map(|(item, blob)| {
                    let graph = match blob {
                        Some(b) => stored_graph(r, *b, item, &genid)?,
                        None => CanonicalGraph::empty(),
                    };
                    Ok((base.item_graph(item), graph))
                })
                .collect()
        })?;
        // Theirs: the changes applied in order to the items at `prev`, with
        // the core's skolemization, so a robot that applies its own patch
        // locally gets the very same IRIs.
        let before: Dataset = base_graphs.iter().cloned().collect();
        let mut after = fleetkb_core::patch::apply(&before, changes, &genid);
        let mut out = Vec::with_capacity(by_item.len());
        let mut invalid = Vec::new();
        for ((item, base_blob), (graph, base_graph)) in
            by_item.into_keys().zip(bases).zip(base_graphs)
        {
            let theirs = after.remove(&graph).unwrap_or_default();
            if !theirs.is_empty() {
                let violations = fleetkb_core::validate::validate_item(item.kind, &theirs);
                if !violations.is_empty() {
                    invalid.push((item.to_string(), violations));
                }
            }
            let added = theirs.minus(&base_graph).len() as u64;
            let removed = base_graph.minus(&theirs).len() as u64;
            out.push(PushedItem {
                item,
                base: base_blob,
                theirs: (!theirs.is_empty()).then_some(theirs),
                added,
                removed,
            });
        }
        if !invalid.is_empty() {
            return Err(FleetError::Invalid(invalid));
        }
        Ok(out)
    }

    /// Replaces (`Some`) or deletes (`None`) items as one commit on main,
    /// after checking each expectation (`If-Match`); the seam SPARQL Update
    /// and the Graph Store Protocol commit through.
    pub async fn edit(
        &self,
        caller: &Caller,
        items: Vec<(ItemRef, Option<CanonicalGraph>)>,
        expect: Vec<(ItemRef, Expect)>,
        message: String,
    ) -> Result<CommitOutcome, FleetError> {
        let mut invalid = Vec::new();
        for (item, graph) in &items {
            if let Some(g) = graph {
                self.limits
                    .check_graph(g)
                    .map_err(|over| FleetError::TooLarge {
                        item: item.to_string(),
                        over,
                        at: None,
                    })?;
                let v = fleetkb_core::validate::validate_item(item.kind, g);
                if !v.is_empty() {
                    invalid.push((item.to_string(), v));
                }
            }
        }
        if !invalid.is_empty() {
            return Err(FleetError::Invalid(invalid));
        }
        let (reply, wait) = tokio::sync::oneshot::channel();
        self.send(Job::Edit(EditJob {
            caller: caller.clone(),
            items,
            expect,
            message,
            reply,
        }))?;
        wait.await.map_err(|_| self.supervisor.gone())?
    }

    /// Resolves an open conflict by taking a side or an edited item.
    pub async fn resolve(
        &self,
        caller: &Caller,
        id: String,
        take: Take,
        message: Option<String>,
        if_match: Option<Oid>,
    ) -> Result<CommitOutcome, FleetError> {
        let (reply, wait) = tokio::sync::oneshot::channel();
        self.send(Job::Resolve(ResolveJob {
            caller: caller.clone(),
            id,
            take,
            message,
            if_match,
            reply,
        }))?;
        wait.await.map_err(|_| self.supervisor.gone())?
    }

    /// Moves main and the robot refs to commits fetched from the upstream
    /// (a read replica, [`crate::follow`]); only a fast-forward.
    pub async fn adopt(&self, refs: BTreeMap<String, Oid>) -> Result<CommitOutcome, FleetError> {
        let (reply, wait) = tokio::sync::oneshot::channel();
        self.send(Job::Adopt(writer::AdoptJob {
            refs,
            repo: self.path.clone(),
            reply,
        }))?;
        wait.await.map_err(|_| self.supervisor.gone())?
    }

    /// Replaces a robot's live graph; it expires after `ttl`.
    pub fn put_live(
        &self,
        robot: &MemberId,
        triples: Vec<Triple>,
        ttl: Duration,
    ) -> Result<(), FleetError> {
        let graph = NamedNode::new(self.config.graph_base.live_graph(robot))
            .map_err(|e| FleetError::BadRequest(e.to_string()))?;
        let genid = self.config.graph_base.genid_prefix();
        let canonical = CanonicalGraph::from_triples(triples, &genid);
        let mut live = lock(&self.live);
        let store_err = |e: oxigraph::store::StorageError| FleetError::Store(e.to_string());
        let mut tx = self.store.start_transaction().map_err(store_err)?;
        tx.clear_graph(graph.as_ref()).map_err(store_err)?;
        for t in canonical.triples() {
            tx.insert(t.in_graph(graph.as_ref()).as_ref());
        }
        tx.commit().map_err(store_err)?;
        live.insert(robot.to_string(), Instant::now() + ttl);
        Ok(())
    }

    /// Drops the live graphs whose time is up.
    pub fn expire_live(&self) -> Result<usize, FleetError> {
        let now = Instant::now();
        let mut live = lock(&self.live);
        let expired: Vec<String> = live
            .iter()
            .filter(|(_, t)| **t <= now)
            .map(|(r, _)| r.clone())
            .collect();
        for robot in &expired {
            live.remove(robot);
            if let Ok(member) = MemberId::new(robot)
                && let Ok(g) = NamedNode::new(self.config.graph_base.live_graph(&member))
            {
                self.store
                    .clear_graph(g.as_ref())
                    .map_err(|e| FleetError::Store(e.to_string()))?;
            }
        }
        Ok(expired.len())
    }

    /// Stops taking writes, lets the writer finish every queued one, and
    /// waits for it.
    pub fn shutdown(&self) {
        lock(&self.jobs).take();
        if let Some(handle) = lock(&self.writer).take()
            && handle.join().is_err()
        {
            tracing::error!(fleet = %self.config.name, "writer thread panicked");
        }
        self.inferencer.shutdown();
        self.pulls.flush((self.clock)());
        self.save_snapshot();
    }

    /// Saves a store snapshot at main's head unless one is there already:
    /// at shutdown, once the writer has stopped, so that the store is
    /// exactly main (see [`crate::snapshot`]). Failing only costs the next
    /// start a rebuild from git, so it is logged, never fatal.
    fn save_snapshot(&self) {
        let mut at = lock(&self.snapshot_at);
        let index = self.index.read().unwrap_or_else(|e| e.into_inner());
        let Some(head) = index.head_id() else {
            return;
        };
        if *at == Some(head) {
            return;
        }
        let started = Instant::now();
        match snapshot::write(
            &self.path,
            self.store.iter(),
            &self.config.graph_base,
            head,
            &index.head_items,
        ) {
            Ok(file) => {
                *at = Some(head);
                tracing::info!(fleet = %self.config.name, file = %file.display(), ms = started.elapsed().as_millis() as u64, "store snapshot saved");
            }
            Err(e) => {
                tracing::warn!(fleet = %self.config.name, error = %e, "store snapshot not saved; the next start rebuilds the store from git")
            }
        }
    }
}

/// Locks a mutex, recovering from poisoning (state behind these mutexes is
/// replaced whole, never left half-updated).
pub(crate) fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// SHA-256 (hex) of a push's normalized patch: `H prev` and the committed
/// changes as the core writes them, so the same patch sent again, however
/// it was spelled, hashes the same, and any other content does not. The
/// changes are handed back (moved through, not copied).
pub fn patch_digest(prev: Oid, changes: Vec<Change>) -> (String, Vec<Change>) {
    use sha2::Digest;
    let patch = Patch {
        id: None,
        prev: Some(commit_iri(&prev.to_string())),
        headers: Vec::new(),
        changes,
    };
    let digest = sha2::Sha256::digest(patch.to_text().as_bytes());
    let hex = digest.iter().map(|b| format!("{b:02x}")).collect();
    (hex, patch.changes)
}

/// A stored item blob as a canonical graph (stored items are canonical,
/// so this only checks the lines).
pub(crate) fn stored_graph(
    r: &Repository,
    blob: Oid,
    item: &ItemRef,
    genid: &str,
) -> Result<CanonicalGraph, FleetError> {
    let bytes = repo::read_blob(r, blob)?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| FleetError::Store(format!("stored {item} is not UTF-8: {e}")))?;
    CanonicalGraph::parse_ntriples(text, genid)
        .map_err(|e| FleetError::Store(format!("stored {item}: {e}")))
}

/// Every item file of a tree, in either layout (a commit from before the
/// move to `{kind}/{shard}/{id}.nt` is flat): item and blob.
pub(crate) fn tree_items(repo: &Repository, tree: Oid) -> Result<Vec<(ItemRef, Oid)>, FleetError> {
    let kinds: Vec<&str> = ItemKind::ALL.iter().map(|k| k.as_str()).collect();
    Ok(repo::tree_blobs(repo, tree, &kinds)?
        .into_iter()
        .filter_map(|(path, blob)| Some((ItemRef::from_repo_path(&path)?, blob)))
        .collect())
}

/// The items that differ between two trees, read from git (for commits
/// whose trailers are not trusted).
pub(crate) fn tree_delta(
    repo: &Repository,
    old: Option<Oid>,
    new: Oid,
) -> Result<Vec<(ItemRef, Option<Oid>)>, FleetError> {
    Ok(repo::diff_blobs(repo, old, new)?
        .into_iter()
        .filter_map(|(path, blob)| Some((ItemRef::from_repo_path(&path)?, blob)))
        .collect())
}

/// A store holding main's items: loaded from the newest snapshot that is
/// on main and agrees with the index (then the items main changed since
/// are read from git), else rebuilt from git; see [`crate::snapshot`].
fn open_store(
    path: &Path,
    config: &FleetConfig,
    index: &Index,
    progress: &fleetkb_core::progress::Reporter,
) -> Result<(Store, Restored), FleetError> {
    let started = Instant::now();
    let new_store = || Store::new().map_err(|e| FleetError::Store(e.to_string()));
    match restore(path, config, index, progress) {
        Ok(Some((store, snapshot, from_git, quads))) => {
            let ms = started.elapsed().as_millis() as u64;
            tracing::info!(fleet = %config.name, %snapshot, items_from_git = from_git, quads, ms, "store loaded from its snapshot");
            return Ok((
                store,
                Restored {
                    snapshot: Some(snapshot),
                    from_git,
                    quads,
                    ms,
                    index_ms: 0,
                },
            ));
        }
        Ok(None) => {
            tracing::info!(fleet = %config.name, "no store snapshot on main; rebuilding the store from git")
        }
        Err(e) => {
            tracing::warn!(fleet = %config.name, error = %e, "store snapshot not used; rebuilding the store from git")
        }
    }
    let store = new_store()?;
    let items: Vec<(&ItemRef, Oid)> = index.head_items.iter().map(|(i, b)| (i, *b)).collect();
    let from_git = items.len();
    let quads = load_store(path, &store, config, items, progress)?;
    Ok((
        store,
        Restored {
            snapshot: None,
            from_git,
            quads,
            ms: started.elapsed().as_millis() as u64,
            index_ms: 0,
        },
    ))
}

/// The store from the newest usable snapshot, with what main changed
/// since read from git; `None` when no snapshot is on main; an error
/// when the chosen one is corrupt or disagrees with the index.
fn restore(
    path: &Path,
    config: &FleetConfig,
    index: &Index,
    progress: &fleetkb_core::progress::Reporter,
) -> Result<Option<(Store, Oid, usize, u64)>, FleetError> {
    let mut on_main: Vec<(usize, Oid, PathBuf)> = Vec::new();
    for (commit, file) in snapshot::present(path) {
        match index.place(commit) {
            Some(crate::index::Place::Main(p)) => on_main.push((p, commit, file)),
            _ => {
                tracing::warn!(fleet = %config.name, %commit, "a store snapshot of a commit not on main; ignored")
            }
        }
    }
    let Some((_, commit, file)) = on_main.into_iter().max_by_key(|(p, _, _)| *p) else {
        return Ok(None);
    };
    let bad = |e: snapshot::SnapshotError| FleetError::Store(e.to_string());
    let loaded = snapshot::read(&file).map_err(bad)?;
    let items = snapshot::items_at(index, commit)
        .ok_or_else(|| FleetError::Store(format!("commit {commit} left the index")))?;
    if loaded.commit != commit
        || loaded.digest != snapshot::items_digest(items.iter().map(|(i, b)| (i, *b)))
    {
        return Err(FleetError::Store(format!(
            "snapshot {} does not hold main's items at {commit}",
            file.display()
        )));
    }
    let store = Store::new().map_err(|e| FleetError::Store(e.to_string()))?;
    let mut quads = snapshot::load(&loaded, &store).map_err(bad)?;
    drop(loaded);
    let changed = index.changed_since(commit).unwrap_or_default();
    if !changed.is_empty() {
        let mut t = store
            .start_transaction()
            .map_err(|e| FleetError::Store(e.to_string()))?;
        for item in &changed {
            let graph = NamedNode::new_unchecked(config.graph_base.item_graph(item));
            t.clear_graph(graph.as_ref())
                .map_err(|e| FleetError::Store(e.to_string()))?;
        }
        t.commit().map_err(|e| FleetError::Store(e.to_string()))?;
        let now: Vec<(&ItemRef, Oid)> = changed
            .iter()
            .filter_map(|i| Some((i, index.item_at_head(i)?)))
            .collect();
        quads += load_store(path, &store, config, now, progress)?;
    }
    Ok(Some((store, commit, changed.len(), quads)))
}

/// Loads main's items into the store, one named graph each.
///
/// Reading and parsing the blobs runs on its own thread, feeding batches to
/// this one, which inserts them: the two halves cost about the same, so a
/// restart takes half as long on two cores. The blobs are the hub's own
/// canonical N-Triples, checked when they were pushed, so they are parsed
/// leniently (no IRI re-validation).
fn load_store(
    path: &Path,
    store: &Store,
    config: &FleetConfig,
    items: Vec<(&ItemRef, Oid)>,
    progress: &fleetkb_core::progress::Reporter,
) -> Result<u64, FleetError> {
    const BATCH: usize = 64 * 1024;
    let task = format!("fleet {}: loading items", config.name);
    let task = task.as_str();
    let total = items.len() as u64;
    let started = Instant::now();
    let mut triples = 0u64;
    let store_err = |e: oxigraph::store::StorageError| FleetError::Store(e.to_string());
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::sync_channel::<Vec<Quad>>(4);
        let parser = scope.spawn(move || -> Result<(), FleetError> {
            let repo = repo::open(path)?;
            let mut batch = Vec::with_capacity(BATCH);
            for (n, (item, blob)) in items.into_iter().enumerate() {
                progress.update(task, n as u64, Some(total));
                let bytes = repo::read_blob(&repo, blob)?;
                let graph = NamedNode::new_unchecked(config.graph_base.item_graph(item));
                for quad in RdfParser::from_format(RdfFormat::NTriples)
                    .lenient()
                    .with_default_graph(graph)
                    .for_slice(&bytes)
                {
                    batch.push(quad.map_err(|e| FleetError::Store(format!("{item}: {e}")))?);
                }
                if batch.len() >= BATCH && tx.send(std::mem::take(&mut batch)).is_err() {
                    return Ok(());
                }
            }
            if !batch.is_empty() {
                let _ = tx.send(batch);
            }
            Ok(())
        });
        let mut t = store.start_transaction().map_err(store_err)?;
        while let Ok(batch) = rx.recv() {
            triples += batch.len() as u64;
            for quad in &batch {
                t.insert(quad.as_ref());
            }
        }
        parser
            .join()
            .map_err(|_| FleetError::Store("the store loader thread panicked".into()))??;
        t.commit().map_err(store_err)?;
        // The progress line is cleared before the log writes to stderr.
        progress.finish(
            task,
            &format!(
                "fleet {}: {total} items, {triples} triples loaded in {:.1} s",
                config.name,
                started.elapsed().as_secs_f64()
            ),
        );
        tracing::info!(fleet = %config.name, items = total, triples, ms = started.elapsed().as_millis() as u64, "fleet loaded");
        Ok(triples)
    })
}

pub use fleetkb_core::time::rfc3339;
