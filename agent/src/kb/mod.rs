//! The robot's local knowledge base: the fleet's items as last synced, the
//! robot's staged changes, and one model per agent (the robot's own and one
//! per person or robot it interacts with), queryable together with SPARQL
//! and kept reasoned over; plus the ORO operations on each model (seed 001,
//! section 2): add, remove, update, find, safe add, label lookup,
//! categorization, memory profiles and events.
//!
//! The one thing to know before changing it: the in-memory oxigraph
//! [`Store`] is a *projection*. The truth is the KB folder (items, staged
//! changes, model snapshots and journals, see `items` and `model`) plus,
//! for each model, the asserted facts, their materialization by
//! `fleetkb_core::reason` (the rule set the hub uses too) and a copy of the
//! closure in [`facts::FactIndex`]. Every mutation goes through [`Kb::mutate`] (memory
//! only, reversible) and then [`Kb::commit`] (store, journal, events), in
//! that order, so a refused `safe_add` or a failed write leaves nothing
//! behind. Graphs in the store:
//!
//! | graph | holds |
//! |---|---|
//! | `{graph_base}{kind}/{id}` | an item: the staged version if any, else the synced one (ontology items fall back to the bundled ontology) |
//! | `{graph_base}models/{agent}` | what the model asserts |
//! | `{graph_base}inferred/{agent}` | what the model's reasoning adds |
//! | `{graph_base}inferred` | what reasoning adds to the items (with the ontology, and the items' own schema triples), as the hub's graph of that name |
//! | `{graph_base}local/ontology` | the robot's own ontology extensions |
//! | `{graph_base}local/ontology-inferred` | what reasoning adds to the ontology alone |

mod categorize;
mod clock;
mod config;
mod error;
mod events;
mod facts;
mod items;
mod model;
mod skipped;
mod statements;
mod terms;
#[cfg(test)]
mod tests_batch;

pub use categorize::{Discriminant, Found, ResourceKind};
pub use clock::{Clock, ManualClock, Profile, SystemClock};
pub use config::{FORMAT_VERSION, KbConfig};
pub use error::KbError;
pub use events::{Binding, Callback, Event, EventKind, SubscriptionId, Trigger};
pub use items::Staged;
pub use model::ModelId;
pub use skipped::{Skipped, SkippedFrom};

use crate::fsio::{self, Batch};
use events::Subscription;
use facts::{FactIndex, View};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemId, ItemKind, ItemRef};
use fleetkb_core::limits::InputLimits;
use fleetkb_core::ontology::Ontology;
use fleetkb_core::rdf_input::{RdfSyntax, parse_triples};
use fleetkb_core::reason::{Materialization, Reasoner};
use fleetkb_core::vocab::xsd;
use model::{Meta, Model};
use oxigraph::model::{GraphName, NamedNode, Quad, Term, Triple};
use oxigraph::sparql::{PreparedSparqlQuery, QueryResults, SparqlEvaluator};
use oxigraph::store::Store;
use statements::{PREFIXES, Syntax, Tok};
use std::cmp::Reverse;
use std::collections::{BTreeMap, BTreeSet, BinaryHeap, HashMap, HashSet};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use terms::{Fact, Id, Interner, Vocab};

const CONFIG_FILE: &str = "kb.toml";
const SYNCED: &str = "synced";
const STAGED: &str = "staged";
const MODELS: &str = "models";
const LOCAL_ONTOLOGY: &str = "local/ontology.nt";

/// A pull to record: the items it changes (`None`: deleted) and the
/// commit it was made at.
pub(crate) type Pulled<'a> = (&'a [(ItemRef, Option<CanonicalGraph>)], &'a str);

/// What a change did to a model, as triples.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Change {
    /// Facts the model now asserts that it did not before.
    pub asserted: Vec<Triple>,
    /// Facts the model no longer asserts.
    pub retracted: Vec<Triple>,
    /// Facts reasoning now adds (not asserted).
    pub inferred: Vec<Triple>,
    /// Facts that no longer hold at all (neither asserted nor inferred).
    pub lost: Vec<Triple>,
}

/// Why [`Kb::safe_add`] refused statements.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Contradiction {
    /// A functional property would have two values.
    Functional {
        subject: Term,
        property: Term,
        values: Vec<Term>,
    },
    /// The subject would belong to two disjoint classes.
    Disjoint {
        subject: Term,
        class: Term,
        other: Term,
    },
    /// A value outside the property's declared range.
    Range {
        subject: Term,
        property: Term,
        value: Term,
        range: Term,
    },
    /// The subject would be an `owl:Nothing`.
    Unsatisfiable { subject: Term },
}

impl fmt::Display for Contradiction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Contradiction::Functional {
                subject,
                property,
                values,
            } => {
                let values: Vec<String> = values.iter().map(ToString::to_string).collect();
                write!(
                    f,
                    "{property} is functional but {subject} would have {} values: {}",
                    values.len(),
                    values.join(", ")
                )
            }
            Contradiction::Disjoint {
                subject,
                class,
                other,
            } => write!(
                f,
                "{subject} would be both a {class} and a {other}, which are disjoint"
            ),
            Contradiction::Range {
                subject,
                property,
                value,
                range,
            } => write!(
                f,
                "{subject} {property} {value}: the value is not a {range}, the range of {property}"
            ),
            Contradiction::Unsatisfiable { subject } => {
                write!(f, "{subject} would be an owl:Nothing")
            }
        }
    }
}

/// What one mutation did, in memory, before it is committed.
#[derive(Debug, Default)]
struct Delta {
    /// Facts newly asserted.
    asserted: Vec<Fact>,
    /// Facts asserted before whose profile or time changed: (fact, old meta).
    refreshed: Vec<(Fact, Meta)>,
    /// Facts no longer asserted, with their meta.
    retracted: Vec<(Fact, Meta)>,
    /// Facts that entered the closure.
    entered: Vec<Fact>,
    /// Facts that left the closure.
    left: Vec<Fact>,
}

/// The fleet's items reasoned over together, as the hub reasons over main.
struct ItemsReasoning {
    /// How many items state each triple (a triple leaves the reasoning
    /// when the last item stating it does).
    counts: HashMap<Triple, u32>,
    reasoning: Materialization,
    /// Triples whose count went from 0 to 1 or from 1 to 0 since the last
    /// [`Kb::reason_over_items`].
    pending_add: Vec<Triple>,
    pending_remove: Vec<Triple>,
}

/// A robot's local knowledge base, open on its folder.
pub struct Kb {
    dir: PathBuf,
    config: KbConfig,
    clock: Arc<dyn Clock>,
    store: Store,
    terms: Interner,
    vocab: Vocab,
    syntax: Syntax,
    /// Closure of the ontology alone; every model sits on it.
    base: FactIndex,
    /// The ontology (fleet items, bundled, the robot's own) compiled once
    /// for every model and the items.
    reasoner: Reasoner,
    items_reasoning: ItemsReasoning,
    tbox_graphs: Vec<NamedNode>,
    local_ontology: CanonicalGraph,
    synced: BTreeMap<ItemRef, CanonicalGraph>,
    staged: BTreeMap<ItemRef, Staged>,
    /// What an item may hold: the core's limits, the hub's by default.
    limits: InputLimits,
    /// The hub's items not held here (beyond `limits`): recorded in
    /// `sync/skipped.json`, or synced files found too large at open.
    skipped: BTreeMap<ItemRef, Skipped>,
    /// Staged files too large to load (left on disk, not pushed).
    skipped_staged: BTreeMap<ItemRef, Skipped>,
    models: Vec<Model>,
    model_index: HashMap<ModelId, usize>,
    expiry: BinaryHeap<Reverse<(u64, usize, Fact)>>,
    subscriptions: Vec<Subscription>,
    next_subscription: u64,
    /// Where storing many items and reasoning over the ontology report.
    progress: fleetkb_core::progress::Reporter,
}

impl fmt::Debug for Kb {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Kb")
            .field("dir", &self.dir)
            .field("robot", &self.config.robot)
            .field("models", &self.models.len())
            .field("staged", &self.staged.len())
            .finish_non_exhaustive()
    }
}

impl Kb {
    /// Makes a new, empty knowledge base folder (what `agent init` does).
    /// Refuses a folder that already holds one.
    pub fn create(dir: &Path, config: &KbConfig) -> Result<(), KbError> {
        let config_path = dir.join(CONFIG_FILE);
        if config_path.exists() {
            return Err(KbError::AlreadyExists {
                path: dir.to_owned(),
            });
        }
        for sub in [SYNCED, STAGED, MODELS, "local"] {
            let d = dir.join(sub);
            std::fs::create_dir_all(&d).map_err(KbError::io(&d))?;
        }
        write_config(&config_path, config)
    }

    /// Opens a knowledge base folder; `clock` drives memory profiles.
    /// The one write it may make before reading is to finish a batch that
    /// committed before a crash (or drop one that never committed, see
    /// `crate::fsio`); beyond that nothing on disk changes when this fails.
    pub fn open(dir: &Path, clock: Arc<dyn Clock>) -> Result<Kb, KbError> {
        std::fs::read_dir(dir).map_err(KbError::io(dir))?;
        let config_path = dir.join(CONFIG_FILE);
        if !config_path.exists() {
            return Err(KbError::NotAKb {
                path: dir.to_owned(),
            });
        }
        fsio::recover(dir)?;
        let text = fsio::read(&config_path)?;
        let text = String::from_utf8(text).map_err(|_| KbError::Config {
            path: config_path.clone(),
            message: "not UTF-8 text".into(),
        })?;
        let config = KbConfig::from_toml(&text, &config_path)?;
        let genid = config.graph_base.genid_prefix();
        // Read everything before writing anything. An item beyond the
        // limits is skipped and reported, never fatal.
        let limits = InputLimits::DEFAULT;
        let (synced, oversized) = items::load_synced(&dir.join(SYNCED), &genid, &limits)?;
        let mut skipped = skipped::load(dir)?;
        for (item, over) in oversized {
            let record = Skipped::new(&item, SkippedFrom::Synced, &over);
            skipped.insert(item, record);
        }
        let (staged, oversized) = items::load_staged(&dir.join(STAGED), &genid, &limits)?;
        let skipped_staged = oversized
            .into_iter()
            .map(|(item, over)| {
                let record = Skipped::new(&item, SkippedFrom::Staged, &over);
                (item, record)
            })
            .collect();
        let local_path = dir.join(LOCAL_ONTOLOGY);
        let local_ontology = if local_path.exists() {
            let data = fsio::read(&local_path)?;
            CanonicalGraph::parse(&data, RdfSyntax::NTriples, &genid).map_err(|e| {
                let (line, column) = e.position.unwrap_or((1, 1));
                KbError::Corrupt {
                    path: local_path.clone(),
                    line,
                    column,
                    message: e.message,
                }
            })?
        } else {
            CanonicalGraph::empty()
        };
        let mut terms = Interner::default();
        let vocab = Vocab::new(&mut terms);
        let mut loaded = Vec::new();
        let models_dir = dir.join(MODELS);
        let mut ids = BTreeSet::new();
        for (path, name, is_dir) in fsio::list(&models_dir)? {
            let stem = name
                .strip_suffix(".nt")
                .or_else(|| name.strip_suffix(".journal"));
            match stem.filter(|_| !is_dir).and_then(|s| ModelId::new(s).ok()) {
                Some(id) => {
                    ids.insert(id);
                }
                None => {
                    return Err(KbError::UnexpectedFile {
                        path,
                        why: "expected {agent}.nt or {agent}.journal with a valid model id".into(),
                    });
                }
            }
        }
        for id in ids {
            let (snapshot, journal) = model::paths(&models_dir, &id);
            let (asserted, replayed) = model::load(&snapshot, &journal, &mut terms)?;
            loaded.push((id, asserted, replayed));
        }
        let mut kb = Kb {
            dir: dir.to_owned(),
            syntax: Syntax {
                base: config.entity_base.clone(),
            },
            config,
            clock,
            store: Store::new()?,
            terms,
            vocab,
            base: FactIndex::default(),
            reasoner: Reasoner::default(),
            items_reasoning: ItemsReasoning {
                counts: HashMap::new(),
                reasoning: Reasoner::default().materialize(&[]),
                pending_add: Vec::new(),
                pending_remove: Vec::new(),
            },
            tbox_graphs: Vec::new(),
            local_ontology,
            synced,
            staged,
            limits,
            skipped,
            skipped_staged,
            models: Vec::new(),
            model_index: HashMap::new(),
            expiry: BinaryHeap::new(),
            subscriptions: Vec::new(),
            next_subscription: 1,
            progress: fleetkb_core::progress::Reporter::silent(),
        };
        let items: BTreeSet<ItemRef> = kb.synced.keys().chain(kb.staged.keys()).cloned().collect();
        for item in &items {
            kb.refresh_item_graph(item)?;
        }
        let now = kb.clock.now_ms();
        let mut compact = Vec::new();
        for (id, mut asserted, replayed) in loaded {
            let before = asserted.len();
            asserted.retain(|_, m| m.expires_at().is_none_or(|t| t > now));
            let mi = kb.model_slot(&id);
            for (f, m) in &asserted {
                if let Some(t) = m.expires_at() {
                    kb.expiry.push(Reverse((t, mi, *f)));
                }
            }
            kb.models[mi].asserted = asserted;
            if replayed > 0 || before != kb.models[mi].asserted.len() {
                compact.push(mi);
            }
        }
        kb.rebuild_tbox()?;
        for mi in compact {
            kb.compact_model(mi)?;
        }
        Ok(kb)
    }

    /// The configuration read from `kb.toml`.
    pub fn config(&self) -> &KbConfig {
        &self.config
    }

    /// The knowledge base folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Replaces the configuration and writes `kb.toml` atomically.
    pub fn set_config(&mut self, config: KbConfig) -> Result<(), KbError> {
        self.settle()?;
        write_config(&self.dir.join(CONFIG_FILE), &config)?;
        self.syntax.base = config.entity_base.clone();
        self.config = config;
        Ok(())
    }

    /// Reports long work from now on (storing thousands of pulled items,
    /// reasoning over a changed ontology) to `progress`. These are steps
    /// of the caller's work: the KB updates, the caller finishes.
    pub fn set_progress(&mut self, progress: fleetkb_core::progress::Reporter) {
        self.progress = progress;
    }

    /// The robot's own model.
    pub fn me(&self) -> ModelId {
        ModelId::new(self.config.robot.as_str()).expect("a member id is a valid model id")
    }

    /// Every model the base holds, sorted.
    pub fn models(&self) -> Vec<ModelId> {
        let mut ids: Vec<ModelId> = self.model_index.keys().cloned().collect();
        ids.sort();
        ids
    }

    /// The graph IRI of a model's asserted facts.
    pub fn model_graph(&self, model: &ModelId) -> NamedNode {
        self.graph(&format!("models/{model}"))
    }

    /// The graph IRI of a model's inferred facts.
    pub fn inferred_graph(&self, model: &ModelId) -> NamedNode {
        self.graph(&format!("inferred/{model}"))
    }

    fn graph(&self, suffix: &str) -> NamedNode {
        NamedNode::new_unchecked(format!("{}{suffix}", self.config.graph_base))
    }

    /// The in-memory store, for read-only use (SPARQL through
    /// [`Kb::query`] is the usual way in).
    pub fn store(&self) -> &Store {
        &self.store
    }

    // ----- items: synced and staged -------------------------------------

    /// The fleet's items as last synced.
    pub fn synced(&self) -> &BTreeMap<ItemRef, CanonicalGraph> {
        &self.synced
    }

    /// The staged changes, by item.
    pub fn staged(&self) -> &BTreeMap<ItemRef, Staged> {
        &self.staged
    }

    /// What an item may hold here; anything more is skipped.
    pub fn limits(&self) -> &InputLimits {
        &self.limits
    }

    /// Items not held because they break the limits: the hub's (pulled or
    /// found in `synced/`), then staged files; for a person and for
    /// `agent status`.
    pub fn skipped(&self) -> Vec<&Skipped> {
        self.skipped
            .values()
            .chain(self.skipped_staged.values())
            .collect()
    }

    /// Whether the hub's version of `item` is not held here (so a pull
    /// that touches it must fetch it whole).
    pub fn skips(&self, item: &ItemRef) -> bool {
        self.skipped.contains_key(item)
    }

    /// The items whose synced file was found too large at open: the next
    /// pull asks the hub for them whole (it may have fixed or deleted
    /// them) and removes the file.
    pub fn skipped_files(&self) -> Vec<ItemRef> {
        self.skipped
            .iter()
            .filter(|(_, s)| s.from == SkippedFrom::Synced)
            .map(|(i, _)| i.clone())
            .collect()
    }

    /// An item as the robot sees it: staged if staged, else synced.
    pub fn item(&self, item: &ItemRef) -> Option<&CanonicalGraph> {
        match self.staged.get(item) {
            Some(Staged::Put(g)) => Some(g),
            Some(Staged::Delete) => None,
            None => self.synced.get(item),
        }
    }

    /// Stages a new version of an item, validated at once against its
    /// shapes; an invalid item is refused and nothing is staged. Durable
    /// when this returns.
    pub fn stage_put(
        &mut self,
        kind: ItemKind,
        id: &ItemId,
        graph: CanonicalGraph,
    ) -> Result<(), KbError> {
        let item = ItemRef::new(kind, id.clone());
        if let Err(over) = self.limits.check_graph(&graph) {
            return Err(KbError::TooLarge { item, over });
        }
        let violations = fleetkb_core::validate::validate_item(kind, &graph);
        if !violations.is_empty() {
            return Err(KbError::InvalidItem { item, violations });
        }
        let change = Staged::Put(graph);
        self.settle()?;
        items::write_staged(&self.dir.join(STAGED), &item, &change)?;
        self.skipped_staged.remove(&item);
        self.staged.insert(item.clone(), change);
        self.item_changed(&item)
    }

    /// Stages the deletion of an item. An item that only ever existed as a
    /// staged put simply loses its staged version. Durable when this returns.
    pub fn stage_delete(&mut self, kind: ItemKind, id: &ItemId) -> Result<(), KbError> {
        let item = ItemRef::new(kind, id.clone());
        self.settle()?;
        if self.synced.contains_key(&item) {
            items::write_staged(&self.dir.join(STAGED), &item, &Staged::Delete)?;
            self.staged.insert(item.clone(), Staged::Delete);
        } else {
            items::remove_staged(&self.dir.join(STAGED), &item)?;
            self.staged.remove(&item);
        }
        self.skipped_staged.remove(&item);
        self.item_changed(&item)
    }

    /// Drops staged changes (after the hub accepted them), all in one
    /// durable batch.
    pub fn clear_staged(&mut self, done: &[ItemRef]) -> Result<(), KbError> {
        self.land_sync(done, Batch::new(&self.dir), None)
    }

    /// Records items pulled from the hub (`None`: deleted) and the commit
    /// they were pulled at, in one durable batch: the item files and the
    /// base commit in `kb.toml` land together or not at all.
    pub fn apply_pulled(
        &mut self,
        changes: &[(ItemRef, Option<CanonicalGraph>)],
        head: &str,
    ) -> Result<(), KbError> {
        self.land_sync(&[], Batch::new(&self.dir), Some((changes, head)))
    }

    /// The end of a sync as one durable batch: drop the staged changes
    /// `done`, apply `also` (more files of the KB folder: the sync client's
    /// outbox and held list) and, with `pulled`, record pulled items and
    /// the new base commit. All of it lands, or none of it.
    pub(crate) fn land_sync(
        &mut self,
        done: &[ItemRef],
        mut batch: Batch,
        pulled: Option<Pulled<'_>>,
    ) -> Result<(), KbError> {
        for item in done {
            batch.remove(&Path::new(STAGED).join(items::rel_path(item)));
        }
        let mut skipped = self.skipped.clone();
        let screened = pulled.map(|(changes, head)| (self.screen(changes, &mut skipped), head));
        let config = screened.as_ref().map(|(changes, head)| {
            match skipped::file(&skipped) {
                Some(bytes) => batch.put(Path::new(skipped::SKIPPED), bytes),
                None => batch.remove(Path::new(skipped::SKIPPED)),
            }
            self.add_pulled(&mut batch, changes, head)
        });
        let late = land(batch)?;
        // Memory follows the disk, even when the batch committed but could
        // not be completed now (its journal finishes it later).
        for item in done {
            self.staged.remove(item);
        }
        if screened.is_some() {
            self.skipped = skipped;
        }
        let changes = screened.as_ref().map_or(&[][..], |(c, _)| &c[..]);
        for (item, graph) in changes {
            match graph {
                Some(g) => {
                    self.synced.insert(item.clone(), g.clone());
                }
                None => {
                    self.synced.remove(item);
                }
            }
        }
        if let Some(config) = config {
            self.config = config;
        }
        let touched: BTreeSet<&ItemRef> =
            done.iter().chain(changes.iter().map(|(i, _)| i)).collect();
        self.items_changed(touched.into_iter())?;
        late.map_or(Ok(()), Err)
    }

    /// The pulled changes as the KB keeps them: an item beyond the limits
    /// becomes a deletion of the local copy and a record in `skipped`
    /// (and one within them again loses its record); synced files found
    /// too large at open are removed now, their records kept as the hub's.
    fn screen(
        &self,
        changes: &[(ItemRef, Option<CanonicalGraph>)],
        skipped: &mut BTreeMap<ItemRef, Skipped>,
    ) -> Vec<(ItemRef, Option<CanonicalGraph>)> {
        let mut out = Vec::with_capacity(changes.len());
        for (item, graph) in changes {
            let kept = match graph {
                Some(g) => match self.limits.check_graph(g) {
                    Ok(()) => Some(g.clone()),
                    Err(over) => {
                        skipped.insert(item.clone(), Skipped::new(item, SkippedFrom::Hub, &over));
                        out.push((item.clone(), None));
                        continue;
                    }
                },
                None => None,
            };
            skipped.remove(item);
            out.push((item.clone(), kept));
        }
        for (item, record) in skipped.iter_mut() {
            if record.from == SkippedFrom::Synced {
                record.from = SkippedFrom::Hub;
                if !out.iter().any(|(i, _)| i == item) {
                    out.push((item.clone(), None));
                }
            }
        }
        out
    }

    /// Finishes a batch that committed but could not be completed (an I/O
    /// error after its commit point) before a single-file write to a file
    /// it may touch, which a later replay would otherwise undo. Without a
    /// journal this is one failed `open`.
    fn settle(&self) -> Result<(), KbError> {
        fsio::recover(&self.dir)?;
        Ok(())
    }

    /// Adds the files [`Kb::apply_pulled`] writes to `batch`: every pulled
    /// item, then `kb.toml` with the new base commit; returns that
    /// configuration.
    fn add_pulled(
        &self,
        batch: &mut Batch,
        changes: &[(ItemRef, Option<CanonicalGraph>)],
        head: &str,
    ) -> KbConfig {
        for (item, graph) in changes {
            let rel = Path::new(SYNCED).join(items::rel_path(item));
            match graph {
                Some(g) => batch.put(&rel, g.to_ntriples().into_bytes()),
                None => batch.remove(&rel),
            }
        }
        let mut config = self.config.clone();
        config.base_commit = Some(head.to_owned());
        batch.put_private(Path::new(CONFIG_FILE), config.to_toml().into_bytes());
        config
    }

    fn item_changed(&mut self, item: &ItemRef) -> Result<(), KbError> {
        self.items_changed(std::iter::once(item))
    }

    /// Refreshes the store's graphs of changed items, and the ontology's
    /// closure once if any of them is an ontology item.
    fn items_changed<'a>(
        &mut self,
        changed: impl ExactSizeIterator<Item = &'a ItemRef>,
    ) -> Result<(), KbError> {
        // Only updates: the work (a sync) is ended by whoever began it.
        let total = changed.len() as u64;
        let mut ontology = false;
        for (n, item) in changed.enumerate() {
            self.progress.update("storing items", n as u64, Some(total));
            self.refresh_item_graph(item)?;
            ontology |= item.kind == ItemKind::Ontology;
        }
        if ontology {
            self.progress.update("reasoning over the ontology", 0, None);
            self.rebuild_tbox()?;
        } else {
            self.reason_over_items()?;
        }
        Ok(())
    }

    /// Brings the items' reasoning and its graph `{graph_base}inferred` up
    /// to date with the triples items gained or lost since the last call.
    fn reason_over_items(&mut self) -> Result<(), KbError> {
        let r = &mut self.items_reasoning;
        let gone = std::mem::take(&mut r.pending_remove);
        let new = std::mem::take(&mut r.pending_add);
        let mut deltas = Vec::new();
        if !gone.is_empty() {
            deltas.push(r.reasoning.remove(&gone));
        }
        if !new.is_empty() {
            deltas.push(r.reasoning.add(&new));
        }
        if deltas.is_empty() {
            return Ok(());
        }
        let g = NamedNode::new_unchecked(self.config.graph_base.inferred_graph());
        let mut tx = self.store.start_transaction()?;
        for d in &deltas {
            for t in d.lost.iter().chain(&d.now_asserted) {
                tx.remove(t.as_ref().in_graph(g.as_ref()));
            }
            for t in &d.inferred {
                tx.insert(t.as_ref().in_graph(g.as_ref()));
            }
        }
        tx.commit()?;
        Ok(())
    }

    /// Reasons over every item's triples from the start (the ontology
    /// changed) and rewrites `{graph_base}inferred`.
    fn rebuild_items_reasoning(&mut self) -> Result<(), KbError> {
        let r = &mut self.items_reasoning;
        r.pending_add.clear();
        r.pending_remove.clear();
        let all: Vec<Triple> = r.counts.keys().cloned().collect();
        r.reasoning = self.reasoner.materialize(&all);
        let g = NamedNode::new_unchecked(self.config.graph_base.inferred_graph());
        self.store.clear_graph(g.as_ref())?;
        let inferred = r.reasoning.inference().triples;
        self.store.extend(
            inferred
                .into_iter()
                .map(|t| Quad::new(t.subject, t.predicate, t.object, g.clone())),
        )?;
        Ok(())
    }

    /// What an item graph holds: the robot's view, and for ontology items
    /// the bundled file when the fleet has not sent its own.
    fn item_content(&self, item: &ItemRef) -> Option<CanonicalGraph> {
        if self.staged.contains_key(item) || self.synced.contains_key(item) {
            return self.item(item).cloned();
        }
        if item.kind == ItemKind::Ontology {
            return Ontology::bundled()
                .items()
                .into_iter()
                .find(|(id, _)| *id == item.id)
                .map(|(_, g)| g);
        }
        None
    }

    /// Rewrites an item's graph; a non-ontology item's triples that came or
    /// went are queued for the items' reasoning.
    fn refresh_item_graph(&mut self, item: &ItemRef) -> Result<(), KbError> {
        let graph = NamedNode::new_unchecked(self.config.graph_base.item_graph(item));
        let counted = item.kind != ItemKind::Ontology;
        let mut old: HashSet<Triple> = HashSet::new();
        if counted {
            for q in self
                .store
                .quads_for_pattern(None, None, None, Some(graph.as_ref().into()))
            {
                old.insert(Triple::from(q?));
            }
        }
        self.store.clear_graph(graph.as_ref())?;
        let new: HashSet<Triple> = self
            .item_content(item)
            .map(|c| c.triples().into_iter().collect())
            .unwrap_or_default();
        let g = GraphName::NamedNode(graph);
        self.store.extend(new.iter().map(|t| {
            Quad::new(
                t.subject.clone(),
                t.predicate.clone(),
                t.object.clone(),
                g.clone(),
            )
        }))?;
        if counted {
            let r = &mut self.items_reasoning;
            for t in old.difference(&new) {
                if let Some(n) = r.counts.get_mut(t) {
                    *n -= 1;
                    if *n == 0 {
                        r.counts.remove(t);
                        r.pending_remove.push(t.clone());
                    }
                }
            }
            for t in new.difference(&old) {
                let n = r.counts.entry(t.clone()).or_insert(0);
                *n += 1;
                if *n == 1 {
                    r.pending_add.push(t.clone());
                }
            }
        }
        Ok(())
    }

    // ----- ontology -------------------------------------------------------

    /// Adds ontology triples (Turtle) of the robot's own, e.g. classes it
    /// learnt or a test's small TBox; they are kept in
    /// `local/ontology.nt`, reasoned with like the fleet's ontology, and
    /// apply to every model. Returns the number of new triples.
    pub fn extend_ontology(&mut self, turtle: &str) -> Result<usize, KbError> {
        let triples = parse_triples(
            turtle.as_bytes(),
            RdfSyntax::Turtle,
            Some(&self.config.entity_base),
        )
        .map_err(|e| KbError::Statement {
            statement: "ontology extension".into(),
            column: e.position.map_or(1, |p| p.1 as usize),
            message: e.to_string(),
        })?;
        let mut all = self.local_ontology.triples();
        let before = all.len();
        all.extend(triples);
        let graph = CanonicalGraph::from_triples(all, &self.config.graph_base.genid_prefix());
        let added = graph.len().saturating_sub(before);
        if added == 0 {
            return Ok(0);
        }
        fsio::write_atomic(
            &self.dir.join(LOCAL_ONTOLOGY),
            graph.to_ntriples().as_bytes(),
        )?;
        self.local_ontology = graph;
        self.rebuild_tbox()?;
        Ok(added)
    }

    /// Recomputes the ontology's closure and every model on top of it.
    fn rebuild_tbox(&mut self) -> Result<(), KbError> {
        let mut ontology_items: BTreeSet<ItemRef> = self
            .synced
            .keys()
            .chain(self.staged.keys())
            .filter(|i| i.kind == ItemKind::Ontology)
            .cloned()
            .collect();
        for (id, _) in Ontology::bundled().items() {
            ontology_items.insert(ItemRef::new(ItemKind::Ontology, id));
        }
        let mut tbox = Vec::new();
        let mut graphs = Vec::new();
        for item in &ontology_items {
            self.refresh_item_graph(item)?;
            if let Some(g) = self.item_content(item) {
                tbox.extend(g.triples());
                graphs.push(NamedNode::new_unchecked(
                    self.config.graph_base.item_graph(item),
                ));
            }
        }
        let local_graph = self.graph("local/ontology");
        let local_inferred = self.graph("local/ontology-inferred");
        self.store.clear_graph(local_graph.as_ref())?;
        let local = self.local_ontology.triples();
        self.store.extend(local.iter().map(|t| {
            Quad::new(
                t.subject.clone(),
                t.predicate.clone(),
                t.object.clone(),
                local_graph.clone(),
            )
        }))?;
        tbox.extend(local);
        graphs.push(local_graph);
        graphs.push(local_inferred.clone());

        let bundled = Reasoner::bundled();
        let same = {
            let mine: HashSet<&Triple> = tbox.iter().collect();
            let theirs: HashSet<&Triple> = bundled.tbox().iter().collect();
            mine == theirs
        };
        let reasoner = if same {
            bundled.clone()
        } else {
            Reasoner::new(tbox.clone())
        };
        // The ontology's closure: what it states, what it entails alone.
        let mut base = FactIndex::default();
        let mut asserted: HashSet<Fact> = HashSet::new();
        for t in &tbox {
            let f = self.terms.fact_of(t);
            asserted.insert(f);
            base.insert(f);
        }
        for p in Ontology::bundled().functional_properties() {
            let p = self.terms.intern_iri(p);
            base.insert([p, self.vocab.type_, self.vocab.functional]);
        }
        for t in reasoner.infer(&[]).triples {
            base.insert(self.terms.fact_of(&t));
        }
        self.store.clear_graph(local_inferred.as_ref())?;
        let mut tx = self.store.start_transaction()?;
        for f in base.iter() {
            if !asserted.contains(f)
                && let Some(q) = self.terms.quad(*f, local_inferred.as_ref())
            {
                tx.insert(q);
            }
        }
        tx.commit()?;
        self.base = base;
        self.reasoner = reasoner;
        self.tbox_graphs = graphs;
        self.rebuild_items_reasoning()?;
        for mi in 0..self.models.len() {
            self.rebuild_model(mi)?;
        }
        Ok(())
    }

    /// Recomputes one model's materialization from its asserted facts and
    /// rewrites its graphs in the store.
    fn rebuild_model(&mut self, mi: usize) -> Result<(), KbError> {
        let triples: Vec<Triple> = self.models[mi]
            .asserted
            .keys()
            .filter_map(|f| self.terms.triple(*f))
            .collect();
        let reasoning = self.reasoner.materialize(&triples);
        let mut closure = FactIndex::default();
        for f in self.models[mi].asserted.keys() {
            closure.insert(*f);
        }
        for t in reasoning.inference().triples {
            let f = self.terms.fact_of(&t);
            if !self.base.contains(&f) {
                closure.insert(f);
            }
        }
        let m = &mut self.models[mi];
        m.reasoning = reasoning;
        m.closure = closure;
        self.store.clear_graph(m.graph.as_ref())?;
        self.store.clear_graph(m.inferred.as_ref())?;
        let mut tx = self.store.start_transaction()?;
        for f in m.closure.iter() {
            let g = if m.asserted.contains_key(f) {
                &m.graph
            } else {
                &m.inferred
            };
            if let Some(q) = self.terms.quad(*f, g.as_ref()) {
                tx.insert(q);
            }
        }
        tx.commit()?;
        self.fire_events(mi, None, None)
    }

    // ----- models and their files -----------------------------------------

    /// The slot of a model, made empty on first use.
    fn model_slot(&mut self, id: &ModelId) -> usize {
        if let Some(i) = self.model_index.get(id) {
            return *i;
        }
        let m = Model::new(
            id.clone(),
            self.model_graph(id),
            self.inferred_graph(id),
            self.reasoner.materialize(&[]),
        );
        self.models.push(m);
        let i = self.models.len() - 1;
        self.model_index.insert(id.clone(), i);
        i
    }

    fn compact_model(&mut self, mi: usize) -> Result<(), KbError> {
        let dir = self.dir.join(MODELS);
        let m = &mut self.models[mi];
        let (snapshot, journal) = model::paths(&dir, &m.id);
        model::write_snapshot(&snapshot, &self.terms, &m.asserted)?;
        m.journal = None;
        fsio::write_atomic(&journal, b"")?;
        m.journal_lines = 0;
        Ok(())
    }

    /// Folds every model's journal into its snapshot.
    pub fn compact(&mut self) -> Result<(), KbError> {
        for mi in 0..self.models.len() {
            self.compact_model(mi)?;
        }
        Ok(())
    }

    /// Makes every model journal durable (fsync). Model changes are always
    /// handed to the operating system before an operation returns; this
    /// also survives a power cut.
    pub fn sync_to_disk(&mut self) -> Result<(), KbError> {
        let dir = self.dir.join(MODELS);
        for m in &mut self.models {
            if let Some(j) = &m.journal {
                j.sync_all()
                    .map_err(KbError::io(model::paths(&dir, &m.id).1))?;
            }
        }
        Ok(())
    }

    // ----- the ORO operations ---------------------------------------------

    /// Adds statements to a model in a memory profile; re-adding a fact
    /// never shortens its life.
    pub fn add(
        &mut self,
        model: &ModelId,
        statements: &[&str],
        profile: Profile,
    ) -> Result<Change, KbError> {
        let triples = self.parse_ground(statements)?;
        self.add_triples(model, &triples, profile)
    }

    /// [`Kb::add`] for triples already parsed.
    pub fn add_triples(
        &mut self,
        model: &ModelId,
        triples: &[Triple],
        profile: Profile,
    ) -> Result<Change, KbError> {
        self.expire_due()?;
        let mi = self.model_slot(model);
        let facts: Vec<Fact> = triples.iter().map(|t| self.terms.fact_of(t)).collect();
        let delta = self.mutate(mi, Vec::new(), facts, profile);
        self.commit(mi, delta)
    }

    /// Adds statements unless they would contradict a functional property
    /// or the ontology (disjoint classes, a property's range) in that model;
    /// a refused call changes nothing.
    pub fn safe_add(
        &mut self,
        model: &ModelId,
        statements: &[&str],
        profile: Profile,
    ) -> Result<Change, KbError> {
        let triples = self.parse_ground(statements)?;
        self.expire_due()?;
        let mi = self.model_slot(model);
        let facts: Vec<Fact> = triples.iter().map(|t| self.terms.fact_of(t)).collect();
        let delta = self.mutate(mi, Vec::new(), facts, profile);
        let mut check: Vec<Fact> = delta.asserted.clone();
        check.extend(delta.entered.iter().copied());
        if let Some(contradiction) = self.contradiction(mi, &check) {
            self.rollback(mi, delta);
            return Err(KbError::Contradiction {
                model: model.to_string(),
                contradiction: Box::new(contradiction),
            });
        }
        self.commit(mi, delta)
    }

    /// Removes statements from a model. A statement with variables removes
    /// every asserted fact it matches (`<tom> kb:looksAt ?x`).
    pub fn remove(&mut self, model: &ModelId, statements: &[&str]) -> Result<Change, KbError> {
        let patterns = statements
            .iter()
            .map(|s| self.syntax.pattern(s))
            .collect::<Result<Vec<_>, _>>()?;
        self.expire_due()?;
        let Some(&mi) = self.model_index.get(model) else {
            return Ok(Change::default());
        };
        let mut gone = Vec::new();
        for p in &patterns {
            gone.extend(self.matching_asserted(mi, p));
        }
        let delta = self.mutate(mi, gone, Vec::new(), Profile::LongTerm);
        self.commit(mi, delta)
    }

    /// Replaces the values of a functional property: for each statement
    /// `s p o`, every asserted `s p ?` goes and `s p o` is added.
    pub fn update(
        &mut self,
        model: &ModelId,
        statements: &[&str],
        profile: Profile,
    ) -> Result<Change, KbError> {
        let triples = self.parse_ground(statements)?;
        self.expire_due()?;
        let mi = self.model_slot(model);
        let facts: Vec<Fact> = triples.iter().map(|t| self.terms.fact_of(t)).collect();
        let mut gone = Vec::new();
        for f in &facts {
            let pattern = [Some(f[0]), Some(f[1]), None];
            gone.extend(
                self.matching_ids(mi, pattern)
                    .into_iter()
                    .filter(|g| !facts.contains(g)),
            );
        }
        let delta = self.mutate(mi, gone, facts, profile);
        self.commit(mi, delta)
    }

    /// Finds the bindings of `vars` (all variables when empty) that satisfy
    /// every pattern and filter in a model, with its inferences and the
    /// ontology: `find(&me, &["?x"], &["?x kb:isOn <table>"], &[])`,
    /// filters such as `weight < 150`.
    pub fn find(
        &mut self,
        model: &ModelId,
        vars: &[&str],
        patterns: &[&str],
        filters: &[&str],
    ) -> Result<Vec<Binding>, KbError> {
        self.expire_due()?;
        let (text, _) = self.syntax.select(vars, patterns, filters)?;
        let query = self.prepare(&text)?;
        let dataset = self.dataset(model);
        run_select(&self.store, query, dataset, &text)
    }

    /// Whether every pattern holds in a model.
    pub fn exists(&mut self, model: &ModelId, patterns: &[&str]) -> Result<bool, KbError> {
        Ok(!self.find(model, &[], patterns, &[])?.is_empty())
    }

    /// A SPARQL query over the whole base: the default graph is the union
    /// of every graph (items, models, inferences, ontology); each is also a
    /// named graph. The kb:, rdf:, rdfs:, owl:, xsd: and prov: prefixes are
    /// predeclared.
    pub fn query(&mut self, sparql: &str) -> Result<QueryResults<'static>, KbError> {
        self.expire_due()?;
        let mut q = self.prepare(sparql)?;
        q.dataset_mut().set_default_graph_as_union();
        q.on_store(&self.store)
            .execute()
            .map_err(|e| KbError::Query {
                query: sparql.to_owned(),
                message: e.to_string(),
            })
    }

    /// A SPARQL query whose default graph is one model: its facts, its
    /// inferences and the ontology.
    pub fn query_model(
        &mut self,
        model: &ModelId,
        sparql: &str,
    ) -> Result<QueryResults<'static>, KbError> {
        self.expire_due()?;
        let mut q = self.prepare(sparql)?;
        q.dataset_mut().set_default_graph(self.dataset(model));
        q.on_store(&self.store)
            .execute()
            .map_err(|e| KbError::Query {
                query: sparql.to_owned(),
                message: e.to_string(),
            })
    }

    /// Calls `callback` when `patterns` become true, false, or either in a
    /// model, through inference too. The current state is recorded and
    /// fires nothing.
    pub fn subscribe(
        &mut self,
        model: &ModelId,
        patterns: &[&str],
        kind: EventKind,
        trigger: Trigger,
        callback: Callback,
    ) -> Result<SubscriptionId, KbError> {
        self.expire_due()?;
        let (text, parsed) = self.syntax.select(&[], patterns, &[])?;
        let query = self.prepare(&text)?;
        let mut predicates = Some(HashSet::new());
        for [_, p, _] in parsed.iter() {
            match (p, predicates.as_mut()) {
                (Tok::Term(t), Some(set)) => {
                    set.insert(self.terms.intern(t));
                }
                _ => predicates = None,
            }
        }
        self.model_slot(model);
        let state = run_select(&self.store, query.clone(), self.dataset(model), &text)?
            .into_iter()
            .collect();
        let id = SubscriptionId(self.next_subscription);
        self.next_subscription += 1;
        self.subscriptions.push(Subscription {
            id,
            model: model.clone(),
            query,
            patterns: parsed,
            predicates,
            kind,
            trigger,
            state,
            callback,
        });
        Ok(id)
    }

    /// Stops a subscription; false when it was not active.
    pub fn unsubscribe(&mut self, id: SubscriptionId) -> bool {
        let before = self.subscriptions.len();
        self.subscriptions.retain(|s| s.id != id);
        before != self.subscriptions.len()
    }

    /// Expires facts whose memory profile ran out (their consequences and
    /// "became false" events follow). Call it periodically (e.g. at 10 Hz);
    /// every other operation expires facts lazily too. Reasoning needs no
    /// tick: every change is reasoned over in full before it returns.
    pub fn tick(&mut self) -> Result<(), KbError> {
        self.expire_due()
    }

    /// How many facts a model asserts and how many its reasoning adds.
    pub fn model_size(&self, model: &ModelId) -> (usize, usize) {
        self.model_index.get(model).map_or((0, 0), |&mi| {
            let m = &self.models[mi];
            (
                m.asserted.len(),
                m.closure.len()
                    - m.closure
                        .iter()
                        .filter(|f| m.asserted.contains_key(*f))
                        .count(),
            )
        })
    }

    // ----- internals --------------------------------------------------------

    fn parse_ground(&self, statements: &[&str]) -> Result<Vec<Triple>, KbError> {
        statements.iter().map(|s| self.syntax.triple(s)).collect()
    }

    fn evaluator(&self) -> SparqlEvaluator {
        let mut e = SparqlEvaluator::new();
        if let Ok(with_base) = e.clone().with_base_iri(self.config.entity_base.as_str()) {
            e = with_base;
        }
        for (p, ns) in PREFIXES {
            e = e
                .with_prefix(p, ns)
                .expect("the predeclared prefixes are valid IRIs");
        }
        e
    }

    fn prepare(&self, text: &str) -> Result<PreparedSparqlQuery, KbError> {
        self.evaluator()
            .parse_query(text)
            .map_err(|e| KbError::Query {
                query: text.to_owned(),
                message: e.to_string(),
            })
    }

    /// The default graph of a model's queries.
    fn dataset(&self, model: &ModelId) -> Vec<GraphName> {
        let mut graphs = vec![
            GraphName::NamedNode(self.model_graph(model)),
            GraphName::NamedNode(self.inferred_graph(model)),
        ];
        graphs.extend(self.tbox_graphs.iter().cloned().map(GraphName::NamedNode));
        graphs
    }

    fn view(&self, mi: usize) -> View<'_> {
        View {
            base: &self.base,
            local: &self.models[mi].closure,
        }
    }

    /// Asserted facts of a model matching a pattern.
    fn matching_asserted(&self, mi: usize, pattern: &[Tok; 3]) -> Vec<Fact> {
        let mut ids = [None; 3];
        for (i, t) in pattern.iter().enumerate() {
            if let Tok::Term(term) = t {
                match self.terms.get(term) {
                    Some(id) => ids[i] = Some(id),
                    None => return Vec::new(),
                }
            }
        }
        self.matching_ids(mi, ids)
    }

    fn matching_ids(&self, mi: usize, [s, p, o]: [Option<Id>; 3]) -> Vec<Fact> {
        let m = &self.models[mi];
        m.asserted
            .keys()
            .filter(|f| {
                s.is_none_or(|x| f[0] == x)
                    && p.is_none_or(|x| f[1] == x)
                    && o.is_none_or(|x| f[2] == x)
            })
            .copied()
            .collect()
    }

    /// Applies retractions then assertions to a model's memory (not the
    /// store, files or subscribers): reversible with [`Kb::rollback`].
    fn mutate(
        &mut self,
        mi: usize,
        retract: Vec<Fact>,
        assert: Vec<Fact>,
        profile: Profile,
    ) -> Delta {
        let now = self.clock.now_ms();
        let mut delta = Delta::default();
        let m = &mut self.models[mi];
        for f in retract {
            if let Some(meta) = m.asserted.remove(&f) {
                delta.retracted.push((f, meta));
            }
        }
        if !delta.retracted.is_empty() {
            let gone: Vec<Fact> = delta.retracted.iter().map(|(f, _)| *f).collect();
            delta.left = self.reason_remove(mi, &gone);
        }
        let m = &mut self.models[mi];
        let new_meta = Meta {
            profile,
            added_ms: now,
        };
        let mut fresh = Vec::new();
        for f in assert {
            match m.asserted.get(&f).copied() {
                Some(old) => {
                    let meta = old.max(new_meta);
                    if meta != old {
                        m.asserted.insert(f, meta);
                        delta.refreshed.push((f, old));
                        if let Some(t) = meta.expires_at() {
                            self.expiry.push(Reverse((t, mi, f)));
                        }
                    }
                }
                None => {
                    m.asserted.insert(f, new_meta);
                    delta.asserted.push(f);
                    fresh.push(f);
                    if let Some(t) = new_meta.expires_at() {
                        self.expiry.push(Reverse((t, mi, f)));
                    }
                }
            }
        }
        if !fresh.is_empty() {
            delta.entered = self.reason_add(mi, &fresh);
        }
        delta
    }

    /// Asserts facts (already in the model's asserted map) in its
    /// reasoning; returns the facts that entered its closure.
    fn reason_add(&mut self, mi: usize, facts: &[Fact]) -> Vec<Fact> {
        let triples: Vec<Triple> = facts.iter().filter_map(|f| self.terms.triple(*f)).collect();
        let m = &mut self.models[mi];
        let d = m.reasoning.add(&triples);
        let mut entered = Vec::new();
        for f in facts {
            if m.closure.insert(*f) {
                entered.push(*f);
            }
        }
        for t in &d.inferred {
            let f = self.terms.fact_of(t);
            if !self.base.contains(&f) && m.closure.insert(f) {
                entered.push(f);
            }
        }
        entered
    }

    /// Retracts facts (already gone from the model's asserted map) from
    /// its reasoning; returns the facts that left its closure.
    fn reason_remove(&mut self, mi: usize, facts: &[Fact]) -> Vec<Fact> {
        let triples: Vec<Triple> = facts.iter().filter_map(|f| self.terms.triple(*f)).collect();
        let m = &mut self.models[mi];
        let d = m.reasoning.remove(&triples);
        let still: HashSet<Fact> = d.inferred.iter().map(|t| self.terms.fact_of(t)).collect();
        let mut gone: Vec<Fact> = facts
            .iter()
            .copied()
            .filter(|f| !still.contains(f) || self.base.contains(f))
            .collect();
        gone.extend(d.lost.iter().map(|t| self.terms.fact_of(t)));
        let mut left = Vec::new();
        for f in gone {
            if !m.asserted.contains_key(&f) && m.closure.remove(&f) && !self.base.contains(&f) {
                left.push(f);
            }
        }
        left
    }

    /// Undoes a [`Kb::mutate`] that has not been committed.
    fn rollback(&mut self, mi: usize, delta: Delta) {
        let m = &mut self.models[mi];
        for (f, old) in &delta.refreshed {
            m.asserted.insert(*f, *old);
        }
        for f in &delta.asserted {
            m.asserted.remove(f);
        }
        self.reason_remove(mi, &delta.asserted);
        let m = &mut self.models[mi];
        let back: Vec<Fact> = delta
            .retracted
            .iter()
            .map(|(f, meta)| {
                m.asserted.insert(*f, *meta);
                *f
            })
            .collect();
        self.reason_add(mi, &back);
    }

    /// Writes a mutation through: the store's graphs, the model's journal,
    /// then the subscribers.
    fn commit(&mut self, mi: usize, delta: Delta) -> Result<Change, KbError> {
        let mut touched: Vec<Fact> = Vec::new();
        touched.extend(delta.retracted.iter().map(|(f, _)| *f));
        touched.extend(delta.left.iter().copied());
        touched.extend(delta.asserted.iter().copied());
        touched.extend(delta.entered.iter().copied());
        if touched.is_empty() && delta.refreshed.is_empty() {
            return Ok(Change::default());
        }
        let m = &self.models[mi];
        let mut tx = self.store.start_transaction()?;
        for f in &touched {
            let (Some(qa), Some(qi)) = (
                self.terms.quad(*f, m.graph.as_ref()),
                self.terms.quad(*f, m.inferred.as_ref()),
            ) else {
                continue;
            };
            let asserted = m.asserted.contains_key(f);
            let held = m.closure.contains(f);
            if asserted {
                tx.insert(qa);
            } else {
                tx.remove(qa);
            }
            if held && !asserted {
                tx.insert(qi);
            } else {
                tx.remove(qi);
            }
        }
        tx.commit()?;
        // Journal: what is asserted now, with its meta, and what went.
        let mut records = String::new();
        for (f, _) in &delta.retracted {
            if !m.asserted.contains_key(f) {
                records.push_str(&format!(
                    "D {} {} {} .\n",
                    self.terms.term(f[0]),
                    self.terms.term(f[1]),
                    self.terms.term(f[2])
                ));
            }
        }
        for f in delta
            .asserted
            .iter()
            .chain(delta.refreshed.iter().map(|(f, _)| f))
        {
            if let Some(meta) = m.asserted.get(f) {
                records.push_str("A ");
                records.push_str(&model::fact_line(&self.terms, *f, *meta));
                records.push('\n');
            }
        }
        let change = Change {
            asserted: self.triples(
                delta
                    .asserted
                    .iter()
                    .filter(|f| m.asserted.contains_key(*f)),
            ),
            retracted: self.triples(
                delta
                    .retracted
                    .iter()
                    .map(|(f, _)| f)
                    .filter(|f| !m.asserted.contains_key(*f)),
            ),
            inferred: self.triples(
                delta
                    .entered
                    .iter()
                    .filter(|f| !m.asserted.contains_key(*f)),
            ),
            lost: self.triples(delta.left.iter()),
        };
        let lines = records.lines().count();
        self.append_journal(mi, &records, lines)?;
        let mut predicates = HashSet::new();
        for f in &touched {
            predicates.insert(f[1]);
        }
        let additions_only = delta.retracted.is_empty() && delta.left.is_empty();
        let added: Vec<Fact> = delta
            .asserted
            .iter()
            .chain(&delta.entered)
            .copied()
            .collect();
        self.fire_events(
            mi,
            Some(&predicates),
            additions_only.then_some(added.as_slice()),
        )?;
        Ok(change)
    }

    fn triples<'a>(&self, facts: impl Iterator<Item = &'a Fact>) -> Vec<Triple> {
        let mut out: Vec<Triple> = facts.filter_map(|f| self.terms.triple(*f)).collect();
        out.sort_by_cached_key(ToString::to_string);
        out
    }

    fn append_journal(&mut self, mi: usize, records: &str, lines: usize) -> Result<(), KbError> {
        if records.is_empty() {
            return Ok(());
        }
        let dir = self.dir.join(MODELS);
        let m = &mut self.models[mi];
        let (_, path) = model::paths(&dir, &m.id);
        if m.journal.is_none() {
            std::fs::create_dir_all(&dir).map_err(KbError::io(&dir))?;
            m.journal = Some(fsio::open_append(&path)?);
        }
        let journal = m.journal.as_mut().expect("opened just above");
        model::append(journal, &path, records)?;
        m.journal_lines += lines;
        if m.journal_lines > 10_000.max(2 * m.asserted.len()) {
            self.compact_model(mi)?;
        }
        Ok(())
    }

    /// Re-evaluates a model's subscriptions touched by `predicates` (all of
    /// them with `None`) and calls the subscribers. With `added`, the change
    /// only added these facts, and subscriptions are evaluated around them.
    fn fire_events(
        &mut self,
        mi: usize,
        predicates: Option<&HashSet<Id>>,
        added: Option<&[Fact]>,
    ) -> Result<(), KbError> {
        if self.subscriptions.is_empty() {
            return Ok(());
        }
        let model = self.models[mi].id.clone();
        let dataset = self.dataset(&model);
        let mut spent = Vec::new();
        for sub in &mut self.subscriptions {
            if sub.model != model || predicates.is_some_and(|p| !sub.touched_by(p)) {
                continue;
            }
            let (events, done) = match added {
                Some(facts) => {
                    let mut found = Vec::new();
                    for pattern in &sub.patterns {
                        for f in facts {
                            let Some(bound) = unify(pattern, *f, &self.terms) else {
                                continue;
                            };
                            let mut q = sub.query.clone();
                            for (var, term) in &bound {
                                q = q.substitute_variable(
                                    oxigraph::sparql::Variable::new_unchecked(var.as_str()),
                                    term.clone(),
                                );
                            }
                            for mut b in
                                run_select(&self.store, q, dataset.clone(), "subscription")?
                            {
                                b.extend(bound.iter().map(|(k, v)| (k.clone(), v.clone())));
                                found.push(b);
                            }
                        }
                    }
                    sub.gain(found)
                }
                None => {
                    let now: HashSet<Binding> = run_select(
                        &self.store,
                        sub.query.clone(),
                        dataset.clone(),
                        "subscription",
                    )?
                    .into_iter()
                    .collect();
                    sub.advance(now)
                }
            };
            for e in &events {
                (sub.callback)(e);
            }
            if done {
                spent.push(sub.id);
            }
        }
        self.subscriptions.retain(|s| !spent.contains(&s.id));
        Ok(())
    }

    /// Retracts every fact whose memory profile has run out.
    fn expire_due(&mut self) -> Result<(), KbError> {
        let now = self.clock.now_ms();
        let mut due: BTreeMap<usize, Vec<Fact>> = BTreeMap::new();
        while let Some(Reverse((t, mi, f))) = self.expiry.peek().copied() {
            if t > now {
                break;
            }
            self.expiry.pop();
            let current = self.models[mi].asserted.get(&f).and_then(Meta::expires_at);
            if current == Some(t) {
                due.entry(mi).or_default().push(f);
            }
        }
        for (mi, facts) in due {
            let delta = self.mutate(mi, facts, Vec::new(), Profile::LongTerm);
            self.commit(mi, delta)?;
        }
        Ok(())
    }

    /// The first contradiction among `facts` in a model's closure.
    fn contradiction(&self, mi: usize, facts: &[Fact]) -> Option<Contradiction> {
        let v = &self.vocab;
        let view = self.view(mi);
        let term = |id: Id| self.terms.term(id).clone();
        for &[s, p, o] in facts {
            if view.contains(&[p, v.type_, v.functional]) {
                let values: BTreeSet<Id> = view.objects(s, p).collect();
                if values.len() > 1 {
                    let mut values: Vec<Term> = values.into_iter().map(term).collect();
                    values.sort_by_cached_key(ToString::to_string);
                    return Some(Contradiction::Functional {
                        subject: term(s),
                        property: term(p),
                        values,
                    });
                }
            }
            if p == v.type_ {
                if o == v.nothing {
                    return Some(Contradiction::Unsatisfiable { subject: term(s) });
                }
                for d in view.objects(s, v.type_) {
                    if view.contains(&[o, v.disjoint_with, d])
                        || view.contains(&[d, v.disjoint_with, o])
                    {
                        return Some(Contradiction::Disjoint {
                            subject: term(s),
                            class: term(o),
                            other: term(d),
                        });
                    }
                }
            }
            for r in view.objects(p, v.range) {
                if !self.in_range(o, r) {
                    return Some(Contradiction::Range {
                        subject: term(s),
                        property: term(p),
                        value: term(o),
                        range: term(r),
                    });
                }
            }
        }
        None
    }

    /// Whether a value fits a declared range: datatypes (xsd:*, rdfs:Literal)
    /// take literals of that type, classes take resources (their
    /// membership is checked through disjointness).
    fn in_range(&self, value: Id, range: Id) -> bool {
        let Term::NamedNode(r) = self.terms.term(range) else {
            return true;
        };
        let is_datatype = r.as_str().starts_with(xsd::NS)
            || r.as_str() == "http://www.w3.org/2000/01/rdf-schema#Literal";
        match self.terms.term(value) {
            Term::Literal(l) => {
                if !is_datatype {
                    return false;
                }
                r.as_str() == "http://www.w3.org/2000/01/rdf-schema#Literal"
                    || l.datatype() == r.as_ref()
            }
            _ => !is_datatype,
        }
    }

    /// One term in statement syntax (`<banana01>`, `kb:Banana`).
    fn parse_term(&self, text: &str) -> Result<Term, KbError> {
        match self.syntax.pattern(&format!("{text} <urn:p> <urn:o>"))? {
            [Tok::Term(t), _, _] => Ok(t),
            _ => Err(KbError::Statement {
                statement: text.to_owned(),
                column: 1,
                message: "expected a term, not a variable".into(),
            }),
        }
    }
}

/// The variable bindings that make a pattern equal to a fact, if any.
fn unify(pattern: &[Tok; 3], f: Fact, terms: &Interner) -> Option<Vec<(String, Term)>> {
    let mut bound: Vec<(String, Term)> = Vec::new();
    for (tok, id) in pattern.iter().zip(f) {
        let term = terms.term(id);
        match tok {
            Tok::Term(t) if t == term => {}
            Tok::Term(_) => return None,
            Tok::Var(v) => match bound.iter().find(|(name, _)| name == v) {
                Some((_, t)) if t != term => return None,
                Some(_) => {}
                None => bound.push((v.clone(), term.clone())),
            },
        }
    }
    Some(bound)
}

fn write_config(path: &Path, config: &KbConfig) -> Result<(), KbError> {
    // The file may hold the robot's token.
    Ok(fsio::write_atomic_private(
        path,
        config.to_toml().as_bytes(),
    )?)
}

/// Commits a batch. `Err`: nothing changed. `Ok(Some(e))`: the batch
/// happened (its journal finishes it at the next commit or open) but could
/// not be completed now; the caller updates memory to match, then returns
/// `e`.
fn land(batch: Batch) -> Result<Option<KbError>, KbError> {
    match batch.commit() {
        Ok(()) => Ok(None),
        Err(e) if e.committed() => Ok(Some(e.into())),
        Err(e) => Err(e.into()),
    }
}

/// Runs a SELECT over a dataset and collects its solutions.
fn run_select(
    store: &Store,
    mut query: PreparedSparqlQuery,
    dataset: Vec<GraphName>,
    text: &str,
) -> Result<Vec<Binding>, KbError> {
    query.dataset_mut().set_default_graph(dataset);
    let failed = |e: &dyn fmt::Display| KbError::Query {
        query: text.to_owned(),
        message: e.to_string(),
    };
    match query.on_store(store).execute().map_err(|e| failed(&e))? {
        QueryResults::Solutions(solutions) => {
            let mut out = Vec::new();
            for s in solutions {
                let s = s.map_err(|e| failed(&e))?;
                out.push(
                    s.iter()
                        .map(|(v, t)| (v.as_str().to_owned(), t.clone()))
                        .collect(),
                );
            }
            Ok(out)
        }
        _ => Err(failed(&"expected a SELECT query")),
    }
}
