//! The robot's agent as a service (`fleetkb agent serve`, SPEC section 9):
//! one process that owns the KB folder (`lock`), keeps the [`Kb`] in
//! memory, answers the KB-API socket of the ORO / KnowledgeCore family
//! (`protocol`, `api`, `socket`), assesses world snapshots into the
//! agents' models, and syncs with the hub in the background (`background`).
//! The local HTTP API is the binary's (`src/cmd/serve/`): the agent crate
//! never links axum; it calls the methods of [`Service`].
//!
//! The one thing to know: there is one `Kb`, behind one mutex, and every
//! path in (socket clients, HTTP handlers, the sync thread, the 10 Hz
//! tick) takes that mutex for the length of one operation. Nothing here
//! copies the knowledge base, keeps a second store or a second sync
//! state: what is durable is what `Kb` and `SyncClient` make durable, so a
//! kill at any moment loses no staged change (the sync's outbox resends
//! an interrupted push under the same id, applied once).

mod act;
mod api;
mod background;
pub mod client;
pub mod lock;
mod oro;
pub mod protocol;
mod socket;

pub use api::METHODS;
pub use background::SyncStatus;
pub use client::{ClientError, KbApiClient};
pub use lock::{Holder, KbLock, LockError};
pub use oro::{MYSELF, Names};

use crate::assess::{Assessment, Perspective, Thresholds, World, assess};
use crate::kb::{Kb, KbError, ModelId, Profile, Staged};
use crate::platform::PlatformLibrary;
use crate::sync::{SyncError, SyncSummary};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemId, ItemKind};
use fleetkb_core::vocab::{kb as kbv, rdf};
use oxigraph::model::{NamedOrBlankNode, Term, Triple};
use oxigraph::sparql::QueryResults;
use serde::Serialize;
use std::collections::{BTreeMap, HashSet};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, RwLock};
use std::thread::JoinHandle;
use std::time::Duration;

/// How the service runs.
#[derive(Debug, Clone)]
pub struct ServiceOptions {
    /// Where the KB-API socket listens (`None`: no socket).
    pub kb_api: Option<String>,
    /// Background sync: the longest time between two syncs (`None`: only
    /// on request).
    pub sync_every: Option<Duration>,
    /// How long after a staged change the push waits for more.
    pub debounce: Duration,
    /// How often facts whose memory profile ran out expire.
    pub tick_every: Duration,
    /// The longest KB-API request, in bytes.
    pub max_request: usize,
    /// How long a partial KB-API request may wait for its `#end#`.
    pub frame_timeout: Duration,
    /// The robot platforms folder world snapshots are assessed with.
    pub robots: PathBuf,
    /// How long the live graph published after a world snapshot lives on
    /// the hub.
    pub live_ttl: Duration,
}

impl Default for ServiceOptions {
    fn default() -> Self {
        Self {
            kb_api: Some("127.0.0.1:6969".into()),
            sync_every: Some(Duration::from_secs(5)),
            debounce: Duration::from_millis(200),
            tick_every: Duration::from_millis(100),
            max_request: protocol::DEFAULT_MAX_REQUEST,
            frame_timeout: Duration::from_secs(30),
            robots: PathBuf::from("robots"),
            live_ttl: Duration::from_secs(60),
        }
    }
}

/// Why a service call failed.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    #[error("KB-API socket {addr}: {source}")]
    Bind {
        addr: String,
        #[source]
        source: std::io::Error,
    },
    #[error("world snapshot: {0}")]
    World(String),
    #[error(transparent)]
    Kb(#[from] KbError),
    #[error(transparent)]
    Sync(#[from] SyncError),
    #[error(transparent)]
    Lock(#[from] LockError),
    #[error("{0}")]
    Bad(String),
    /// A sync the service ran failed (`unreachable`: the hub could not be
    /// reached or stalled).
    #[error("{message}")]
    SyncFailed { unreachable: bool, message: String },
    #[error("the service is stopping")]
    Stopping,
}

/// What the service tells listeners of its event stream (`GET /events`).
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServiceEvent {
    /// A subscription fired.
    Kb {
        id: String,
        model: String,
        became_true: bool,
        bindings: serde_json::Value,
    },
    /// A sync ended (`summary` on success, `error` otherwise).
    Sync {
        ok: bool,
        #[serde(skip_serializing_if = "Option::is_none")]
        summary: Option<SyncSummary>,
        #[serde(skip_serializing_if = "Option::is_none")]
        error: Option<String>,
        #[serde(skip_serializing_if = "Option::is_none")]
        retry_in_s: Option<f64>,
    },
    /// A world snapshot was assessed into the models.
    World { report: WorldReport },
}

impl ServiceEvent {
    /// The SSE event name.
    pub fn name(&self) -> &'static str {
        match self {
            ServiceEvent::Kb { .. } => "kb",
            ServiceEvent::Sync { .. } => "sync",
            ServiceEvent::World { .. } => "world",
        }
    }
}

/// What one world snapshot changed.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct WorldReport {
    /// Per model: facts added and removed.
    pub models: BTreeMap<String, ModelChange>,
    /// Warnings about the snapshot (unknown classes, ...).
    pub warnings: Vec<String>,
}

/// Facts one snapshot added to and removed from one model.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct ModelChange {
    pub added: usize,
    pub removed: usize,
}

/// What the threads share.
pub(crate) struct Shared {
    pub(crate) kb: Mutex<Kb>,
    names: RwLock<Names>,
    pub(crate) events: tokio::sync::broadcast::Sender<ServiceEvent>,
    pub(crate) event_counter: Arc<AtomicU64>,
    pub(crate) stop: AtomicBool,
    pub(crate) options: ServiceOptions,
    pub(crate) sync: background::Control,
    lock: Mutex<Option<KbLock>>,
    holder: Mutex<Holder>,
}

impl Shared {
    pub(crate) fn names(&self) -> Names {
        self.names
            .read()
            .map(|n| n.clone())
            .unwrap_or_else(|e| e.into_inner().clone())
    }
}

/// A running service. [`Service::shutdown`] stops it cleanly; dropping it
/// does too.
pub struct Service {
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
    kb_api: Option<SocketAddr>,
    platforms: PlatformLibrary,
    /// The conversations `POST /say` continues.
    dialogue: Mutex<crate::dialogue::Dialogue>,
    /// Execution's state: the last world snapshot, plans waiting for a
    /// person (`act.rs`).
    acting: Mutex<act::Acting>,
}

impl std::fmt::Debug for Service {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Service")
            .field("kb_api", &self.kb_api)
            .finish_non_exhaustive()
    }
}

impl Service {
    /// Starts serving an open knowledge base whose folder `lock` holds:
    /// binds the KB-API socket, starts the tick and sync threads.
    pub fn start(kb: Kb, lock: KbLock, options: ServiceOptions) -> Result<Service, ServiceError> {
        let listener = match &options.kb_api {
            Some(addr) => Some(
                TcpListener::bind(addr).map_err(|source| ServiceError::Bind {
                    addr: addr.clone(),
                    source,
                })?,
            ),
            None => None,
        };
        let kb_api = listener.as_ref().and_then(|l| l.local_addr().ok());
        let names = Names {
            entity_base: kb.config().entity_base.clone(),
            world_bases: Vec::new(),
            robot: kb.config().robot.to_string(),
        };
        let sync_client = crate::sync::SyncClient::with_timeouts(
            kb.config(),
            crate::sync::Timeouts {
                connect: Duration::from_secs(2),
                request: Duration::from_secs(20),
            },
        );
        let (events, _) = tokio::sync::broadcast::channel(1024);
        let holder = Holder {
            kb_api: kb_api.map(|a| a.to_string()),
            ..Holder::serving()
        };
        let platforms = PlatformLibrary::new(&options.robots);
        let shared = Arc::new(Shared {
            kb: Mutex::new(kb),
            names: RwLock::new(names),
            events,
            event_counter: Arc::new(AtomicU64::new(0)),
            stop: AtomicBool::new(false),
            options,
            sync: background::Control::default(),
            lock: Mutex::new(Some(lock)),
            holder: Mutex::new(holder.clone()),
        });
        if let Some(l) = shared.lock.lock().expect("not poisoned yet").as_mut() {
            l.record(&holder)?;
        }
        let mut threads = Vec::new();
        if let Some(listener) = listener {
            let s = shared.clone();
            threads.push(spawn("kb-api", move || socket::serve(listener, s)));
        }
        let s = shared.clone();
        threads.push(spawn("kb-tick", move || background::tick(&s)));
        match sync_client {
            Ok(client) => {
                let s = shared.clone();
                threads.push(spawn("kb-sync", move || background::sync_loop(&s, client)));
                let s = shared.clone();
                // Not joined: it may sit in a long read of the hub's events.
                let _ = std::thread::Builder::new()
                    .name("kb-hub-events".into())
                    .spawn(move || background::watch_hub(&s));
            }
            Err(e) => {
                tracing::warn!("background sync is off: {e}");
                shared.sync.set_error(e.to_string());
            }
        }
        Ok(Service {
            shared,
            threads,
            kb_api,
            platforms,
            dialogue: Mutex::new(crate::dialogue::Dialogue::new()),
            acting: Mutex::new(act::Acting::default()),
        })
    }

    /// The KB-API socket's address, once bound.
    pub fn kb_api_addr(&self) -> Option<SocketAddr> {
        self.kb_api
    }

    /// Records the local HTTP address in the lock file, so CLI commands
    /// given the same `--kb` find the service.
    pub fn set_listen(&self, addr: SocketAddr) -> Result<(), ServiceError> {
        let holder = {
            let mut h = self
                .shared
                .holder
                .lock()
                .map_err(|_| ServiceError::Stopping)?;
            h.listen = Some(addr.to_string());
            h.clone()
        };
        if let Some(l) = self
            .shared
            .lock
            .lock()
            .map_err(|_| ServiceError::Stopping)?
            .as_mut()
        {
            l.record(&holder)?;
        }
        Ok(())
    }

    /// Listens to the service's events (subscriptions, syncs, worlds).
    pub fn events(&self) -> tokio::sync::broadcast::Receiver<ServiceEvent> {
        self.shared.events.subscribe()
    }

    fn kb(&self) -> Result<MutexGuard<'_, Kb>, ServiceError> {
        if self.shared.stop.load(Ordering::SeqCst) {
            return Err(ServiceError::Stopping);
        }
        self.shared.kb.lock().map_err(|_| ServiceError::Stopping)
    }

    /// The status `GET /status` and `agent status` print.
    pub fn status(&self) -> Result<serde_json::Value, ServiceError> {
        let mut value = {
            let kb = self.kb()?;
            let mut v = kb_status(&kb)?;
            let models: Vec<serde_json::Value> = kb
                .models()
                .iter()
                .map(|m| {
                    let (asserted, inferred) = kb.model_size(m);
                    serde_json::json!({"id": m.to_string(), "asserted": asserted, "inferred": inferred})
                })
                .collect();
            v["models"] = serde_json::Value::Array(models);
            v
        };
        let holder = self
            .shared
            .holder
            .lock()
            .map_err(|_| ServiceError::Stopping)?
            .clone();
        value["service"] = serde_json::json!({
            "pid": holder.pid,
            "kb_api": holder.kb_api,
            "listen": holder.listen,
            "sync": self.shared.sync.status(),
        });
        Ok(value)
    }

    /// Stages a new version of an item (as `agent put`); the background
    /// sync pushes it shortly.
    pub fn put_item(
        &self,
        kind: ItemKind,
        id: &ItemId,
        graph: CanonicalGraph,
    ) -> Result<(), ServiceError> {
        self.kb()?.stage_put(kind, id, graph)?;
        self.shared.sync.changed();
        Ok(())
    }

    /// Stages the deletion of an item (as `agent rm`).
    pub fn remove_item(&self, kind: ItemKind, id: &ItemId) -> Result<(), ServiceError> {
        self.kb()?.stage_delete(kind, id)?;
        self.shared.sync.changed();
        Ok(())
    }

    /// The graph base blank nodes of a put item are named under.
    pub fn genid_prefix(&self) -> Result<String, ServiceError> {
        Ok(self.kb()?.config().graph_base.genid_prefix())
    }

    /// SPARQL over the local knowledge (as `agent query`): the union of
    /// every graph, or one model's with `model`; SPARQL JSON results.
    pub fn query(&self, sparql: &str, model: Option<&str>) -> Result<Vec<u8>, ServiceError> {
        let mut kb = self.kb()?;
        let results = match model {
            None => kb.query(sparql)?,
            Some(m) => {
                let m = ModelId::new(m).map_err(|e| ServiceError::Bad(e.to_string()))?;
                kb.query_model(&m, sparql)?
            }
        };
        results_json(results).map_err(ServiceError::Bad)
    }

    /// Syncs now (waiting for a sync in progress to end first); the same
    /// summary `agent sync` prints.
    pub fn sync_now(&self) -> Result<SyncSummary, ServiceError> {
        if self.shared.stop.load(Ordering::SeqCst) {
            return Err(ServiceError::Stopping);
        }
        self.shared.sync.request_and_wait(&self.shared.stop)
    }

    /// Assesses a world snapshot (SPEC section 7) into the agents' models,
    /// as `agent assess` computes it: each model's perceived relations
    /// become the snapshot's where its agent perceives them (those that no
    /// longer hold are removed, new ones added, unchanged ones left alone,
    /// so subscriptions see only real changes); what the agent does not
    /// perceive stays as it believed it (`assess::perspective`: a false
    /// belief lasts until the person sees the change). The robot's own
    /// perception is then republished as its live graph on the hub.
    pub fn assess_world(&self, text: &str) -> Result<WorldReport, ServiceError> {
        let (world, mut report, assessment, by_model) = world_models(text, &self.platforms)?;
        if let Ok(mut names) = self.shared.names.write()
            && !names.world_bases.contains(&world.base)
        {
            names.world_bases.push(world.base.clone());
        }
        let live = perceive_models(&mut *self.kb()?, &assessment, &by_model, &mut report)?;
        self.keep_world(text);
        if let Some(text) = live {
            self.shared.sync.publish_live(text);
        }
        let _ = self.shared.events.send(ServiceEvent::World {
            report: report.clone(),
        });
        Ok(report)
    }

    /// Hears one utterance of `speaker` (SPEC section 10, `POST /say`):
    /// the robot's answer and what it did, as JSON.
    pub fn say(
        &self,
        speaker: &str,
        text: &str,
        lang: &str,
    ) -> Result<serde_json::Value, ServiceError> {
        let mut kb = self.kb()?;
        let mut dialogue = self.dialogue.lock().map_err(|_| ServiceError::Stopping)?;
        let reply = dialogue
            .say(&mut kb, speaker, text, lang)
            .map_err(dialogue_error)?;
        if !reply.staged.is_empty() {
            self.shared.sync.changed();
        }
        Ok(reply.to_json())
    }

    /// Shows the robot what `speaker` did while it watches them ("Watch
    /// my actions.", `POST /watch`): `snapshots` are JSON lines, one world
    /// with its `time` a line (`watch::read_jsonl`); each action recognized
    /// is announced and the first it does not know is asked about (the
    /// next `say` of the speaker describes it). The reply as `say` answers.
    pub fn watch(&self, speaker: &str, snapshots: &str) -> Result<serde_json::Value, ServiceError> {
        let params = crate::watch::WatchParams::default();
        let seq = crate::watch::read_jsonl(snapshots, "snapshots")
            .map_err(|e| ServiceError::Bad(e.to_string()))?;
        let obs = crate::watch::observe(&seq, &self.platforms, &params)
            .map_err(|e| ServiceError::Bad(format!("snapshots: {e}")))?;
        let mut kb = self.kb()?;
        let mut dialogue = self.dialogue.lock().map_err(|_| ServiceError::Stopping)?;
        let reply = dialogue
            .watched(&mut kb, speaker, &obs, &params.matcher)
            .map_err(dialogue_error)?;
        Ok(reply.to_json())
    }

    /// Stops the threads, makes the model journals durable and releases
    /// the folder. Staged changes were durable when they were staged.
    pub fn shutdown(mut self) -> Result<(), ServiceError> {
        self.stop()
    }

    fn stop(&mut self) -> Result<(), ServiceError> {
        if self.shared.stop.swap(true, Ordering::SeqCst) {
            return Ok(());
        }
        self.shared.sync.wake();
        if let Some(addr) = self.kb_api {
            // Wakes the accept loop so it sees the stop flag.
            let _ = TcpStream::connect_timeout(&addr, Duration::from_secs(1));
        }
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        let result = match self.shared.kb.lock() {
            Ok(mut kb) => kb.sync_to_disk().map_err(ServiceError::from),
            Err(_) => Ok(()),
        };
        if let Ok(mut l) = self.shared.lock.lock() {
            l.take();
        }
        result
    }
}

impl Drop for Service {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

fn spawn(name: &str, f: impl FnOnce() + Send + 'static) -> JoinHandle<()> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .expect("the system can start a thread")
}

/// The relations situation assessment states (SPEC section 2): what a new
/// snapshot replaces in a model. Types are only ever added.
const PERCEIVED: [&str; 13] = [
    kbv::IS_ON,
    kbv::IS_IN,
    kbv::IS_NEXT_TO,
    kbv::IS_VISIBLE,
    kbv::LOOKS_AT,
    kbv::POINTS_AT,
    kbv::CAN_REACH,
    kbv::IS_IN_FRONT_OF,
    kbv::IS_BEHIND,
    kbv::IS_LEFT_OF,
    kbv::IS_RIGHT_OF,
    kbv::IS_NEAR,
    kbv::IS_FAR,
];

/// A world snapshot assessed into each agent's perceived facts (by agent
/// id), before any knowledge base is touched.
pub(crate) type ByModel = BTreeMap<String, HashSet<Triple>>;

fn world_models(
    text: &str,
    platforms: &PlatformLibrary,
) -> Result<(World, WorldReport, Assessment, ByModel), ServiceError> {
    let (world, warnings) = World::parse(text).map_err(|e| ServiceError::World(e.to_string()))?;
    let (assessment, by_model) = assessed(&world, platforms).map_err(ServiceError::World)?;
    let report = WorldReport {
        warnings: warnings.iter().map(ToString::to_string).collect(),
        ..WorldReport::default()
    };
    Ok((world, report, assessment, by_model))
}

/// A world assessed, and its quads as triples per agent model.
pub(crate) fn assessed(
    world: &World,
    platforms: &PlatformLibrary,
) -> Result<(Assessment, ByModel), String> {
    let assessment = assess(world, platforms, &Thresholds::default()).map_err(|e| e.to_string())?;
    let quads = assessment.quads().map_err(|e| e.to_string())?;
    let prefix = world.model_iri("");
    let mut by_model: ByModel = BTreeMap::new();
    for q in quads {
        let oxigraph::model::GraphName::NamedNode(g) = &q.graph_name else {
            continue;
        };
        let Some(agent) = g.as_str().strip_prefix(&prefix) else {
            continue;
        };
        by_model
            .entry(agent.to_owned())
            .or_default()
            .insert(Triple::new(q.subject, q.predicate, q.object));
    }
    Ok((assessment, by_model))
}

/// Each model's perceived facts become the snapshot's where its agent
/// perceives them; the robot's own perception is returned as N-Triples
/// (its live graph).
pub(crate) fn perceive_models(
    kb: &mut Kb,
    assessment: &Assessment,
    by_model: &ByModel,
    report: &mut WorldReport,
) -> Result<Option<String>, ServiceError> {
    let me = kb.me();
    let mut live = None;
    for (agent, new) in by_model {
        let model = ModelId::new(agent).map_err(|e| ServiceError::World(e.to_string()))?;
        let Some(view) = assessment.perspective(agent) else {
            continue;
        };
        let change = perceive(kb, &model, new, view)?;
        report.models.insert(agent.clone(), change);
        if model == me {
            live = Some(ntriples(new));
        }
    }
    Ok(live)
}

/// Assesses a world snapshot into a knowledge base opened directly (what
/// `agent chat --world` does without a running service).
pub fn assess_into(
    kb: &mut Kb,
    text: &str,
    platforms: &PlatformLibrary,
) -> Result<WorldReport, ServiceError> {
    let (_, mut report, assessment, by_model) = world_models(text, platforms)?;
    perceive_models(kb, &assessment, &by_model, &mut report)?;
    Ok(report)
}

/// Makes a model's perceived relations those of `new` where `view` covers
/// them. Types are diffed too but never removed, so an unchanged snapshot
/// adds, refreshes and writes nothing (counting every type of the snapshot
/// as added was how an unchanged snapshot reported ~8 facts added).
fn perceive(
    kb: &mut Kb,
    model: &ModelId,
    new: &HashSet<Triple>,
    view: &Perspective,
) -> Result<ModelChange, KbError> {
    let graph = kb.model_graph(model);
    let list: Vec<String> = PERCEIVED
        .iter()
        .chain([&rdf::TYPE])
        .map(|p| format!("<{p}>"))
        .collect();
    let q = format!(
        "SELECT ?s ?p ?o WHERE {{ GRAPH <{}> {{ ?s ?p ?o }} FILTER(?p IN ({})) }}",
        graph.as_str(),
        list.join(", ")
    );
    let mut held = HashSet::new();
    if let QueryResults::Solutions(solutions) = kb.query(&q)? {
        for s in solutions.flatten() {
            if let (Some(Term::NamedNode(subject)), Some(Term::NamedNode(p)), Some(o)) =
                (s.get("s"), s.get("p"), s.get("o"))
            {
                held.insert(Triple::new(
                    NamedOrBlankNode::NamedNode(subject.clone()),
                    p.clone(),
                    o.clone(),
                ));
            }
        }
    }
    let covered = |t: &Triple| {
        let object = match &t.object {
            Term::NamedNode(o) => Some(o.as_str()),
            _ => None,
        };
        let subject = match &t.subject {
            NamedOrBlankNode::NamedNode(s) => s.as_str(),
            NamedOrBlankNode::BlankNode(_) => return false,
        };
        t.predicate.as_str() != rdf::TYPE && view.covers(subject, t.predicate.as_str(), object)
    };
    let mut gone: Vec<String> = held
        .iter()
        .filter(|t| !new.contains(*t) && covered(t))
        .map(|t| format!("{} {} {}", t.subject, t.predicate, t.object))
        .collect();
    gone.sort_unstable();
    let mut fresh: Vec<Triple> = new.iter().filter(|t| !held.contains(*t)).cloned().collect();
    fresh.sort_by_cached_key(ToString::to_string);
    let mut change = ModelChange::default();
    if !gone.is_empty() {
        let refs: Vec<&str> = gone.iter().map(String::as_str).collect();
        change.removed = kb.remove(model, &refs)?.retracted.len();
    }
    if !fresh.is_empty() {
        change.added = kb
            .add_triples(model, &fresh, Profile::LongTerm)?
            .asserted
            .len();
    }
    Ok(change)
}

fn ntriples(triples: &HashSet<Triple>) -> String {
    let mut lines: Vec<String> = triples.iter().map(|t| format!("{t} .\n")).collect();
    lines.sort_unstable();
    lines.concat()
}

/// The status of a KB folder (what `agent status` prints): hub, fleet,
/// robot, base commit, staged changes, a push in flight, held conflicts.
pub fn kb_status(kb: &Kb) -> Result<serde_json::Value, SyncError> {
    let held = crate::sync::held(kb)?;
    let staged: Vec<serde_json::Value> = kb
        .staged()
        .iter()
        .map(|(item, change)| {
            let op = match change {
                Staged::Put(_) => "put",
                Staged::Delete => "delete",
            };
            serde_json::json!({"item": item.to_string(), "op": op})
        })
        .collect();
    let config = kb.config();
    Ok(serde_json::json!({
        "hub": config.hub_url,
        "fleet": config.fleet.to_string(),
        "robot": config.robot.to_string(),
        "graph_base": config.graph_base.to_string(),
        "base_commit": config.base_commit,
        "staged": staged,
        "push_in_flight": crate::sync::has_outbox(kb),
        "conflicts": held,
        "skipped": kb.skipped(),
    }))
}

/// SELECT or ASK results as SPARQL JSON; CONSTRUCT and DESCRIBE are refused.
pub fn results_json(results: QueryResults<'_>) -> Result<Vec<u8>, String> {
    use oxigraph::sparql::results::{QueryResultsFormat, QueryResultsSerializer};
    let serializer = QueryResultsSerializer::from_format(QueryResultsFormat::Json);
    match results {
        QueryResults::Boolean(b) => serializer
            .serialize_boolean_to_writer(Vec::new(), b)
            .map_err(|e| e.to_string()),
        QueryResults::Solutions(solutions) => {
            let mut w = serializer
                .serialize_solutions_to_writer(Vec::new(), solutions.variables().to_vec())
                .map_err(|e| e.to_string())?;
            for s in solutions {
                let s = s.map_err(|e| e.to_string())?;
                w.serialize(&s).map_err(|e| e.to_string())?;
            }
            w.finish().map_err(|e| e.to_string())
        }
        QueryResults::Graph(_) => {
            Err("CONSTRUCT and DESCRIBE are not supported here; use SELECT or ASK".to_owned())
        }
    }
}

/// A dialogue's error as the service's: the KB's as is, the rest bad input.
fn dialogue_error(e: crate::dialogue::DialogueError) -> ServiceError {
    match e {
        crate::dialogue::DialogueError::Kb(k) => ServiceError::Kb(k),
        other => ServiceError::Bad(other.to_string()),
    }
}
