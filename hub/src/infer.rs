//! The fleet's inferred graph `{graph_base}inferred` (docs/reference/vocabulary.md):
//! what the reasoner entails from main's items, kept in the SPARQL store by
//! one background thread per fleet.
//!
//! The one thing to know before changing it: the inferred graph lags main.
//! The writer acknowledges a push once it is durable and published, then
//! only *signals* this thread with what the batch changed ([`Changes`]);
//! the thread coalesces every signal that came in meanwhile. When they
//! only added and removed triples of non-ontology items (a robot's new
//! experience, an edit, a deleted item: every usual push), it applies them
//! in order to the materialization it keeps
//! (`fleetkb_core::reason::Materialization`, over the fleet's ontology):
//! additions semi-naively, removals by delete and rederive, and writes
//! only what changed in what they entail: a cost of the change, not of the
//! fleet. Anything else (an ontology item changed, the first pass, a
//! failed pass) is one full pass over the store's item graphs as they are
//! at that moment with `fleetkb_core::reason::Reasoner`, which costs about
//! 6 µs a triple (seconds at a million triples). Either way the
//! result is swapped in with one store transaction (only the triples that
//! changed). Passes are paced: after a pass of T the next starts no sooner
//! than `max(2T, 20 ms)` later, so reasoning takes at most a third of a
//! core and never the writer's. Nothing inferred is ever written to git:
//! after a restart the first pass recomputes it from main.
//!
//! Reasoning is the one rule set hub and agent share
//! (`fleetkb_core::reason`). What the reasoner cannot conclude (facts
//! about a literal value, which `reasonable` drops with an unnamed ERROR
//! line each, silenced by the binary) is logged here instead, by each full
//! pass: once per item and content, naming the item, at WARN when a
//! literal sits where a resource is expected, else at INFO.

use fleetkb_core::ids::{GraphBase, ItemKind, ItemRef};
use fleetkb_core::reason::{LiteralCause, Materialization, Reasoner, literal_subjects};
use oxigraph::model::{GraphNameRef, NamedNode, NamedOrBlankNode, Quad, Triple};
use oxigraph::store::Store;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::sync::{Arc, Condvar, Mutex, mpsc};
use std::time::{Duration, Instant};

/// Shortest pause between two passes.
const MIN_GAP: Duration = Duration::from_millis(20);

/// How far the inferred graph has caught up.
#[derive(Debug, Default)]
struct Progress {
    /// Signals sent (one per published batch that changed items).
    requested: u64,
    /// The highest signal whose state a finished pass covered.
    done: u64,
    /// Triples in the inferred graph after the last pass.
    triples: usize,
    /// Reasoner diagnostics of the last pass.
    diagnostics: usize,
    stopped: bool,
}

/// What one published batch changed in the store's item graphs.
#[derive(Debug, Default)]
pub struct Changes {
    /// Triples now in non-ontology item graphs that were not in the graph
    /// that now holds them (they may have been in another one: adding an
    /// asserted triple changes nothing).
    pub added: Vec<Triple>,
    /// Triples that were in a non-ontology item graph and are now in none.
    pub removed: Vec<Triple>,
    /// An ontology item changed: only a full pass is sound then.
    pub full: bool,
}

impl Changes {
    /// Changes that need a full pass.
    pub fn full() -> Changes {
        Changes {
            full: true,
            ..Changes::default()
        }
    }
}

/// The handle the fleet keeps on its inference thread.
#[derive(Debug)]
pub struct Inferencer {
    progress: Arc<(Mutex<Progress>, Condvar)>,
    tx: Mutex<Option<mpsc::Sender<(u64, Changes)>>>,
    handle: Mutex<Option<std::thread::JoinHandle<()>>>,
}

/// What a pass needs to know about the fleet.
struct Job {
    store: Store,
    graph_base: GraphBase,
    inferred: NamedNode,
    fleet: String,
}

impl Inferencer {
    /// Starts the thread and asks for a first pass (main as loaded).
    pub fn start(fleet: &str, store: Store, graph_base: GraphBase) -> std::io::Result<Inferencer> {
        let progress: Arc<(Mutex<Progress>, Condvar)> = Arc::default();
        let (tx, rx) = mpsc::channel();
        let job = Job {
            inferred: NamedNode::new_unchecked(graph_base.inferred_graph()),
            store,
            graph_base,
            fleet: fleet.to_owned(),
        };
        let for_thread = Arc::clone(&progress);
        let handle = std::thread::Builder::new()
            .name(format!("infer-{fleet}"))
            .spawn(move || run(job, rx, for_thread))?;
        let inferencer = Inferencer {
            progress,
            tx: Mutex::new(Some(tx)),
            handle: Mutex::new(Some(handle)),
        };
        inferencer.changed(Changes::full());
        Ok(inferencer)
    }

    /// Tells the thread that main's items changed in the store, and how.
    pub fn changed(&self, changes: Changes) {
        let seq = {
            let mut p = lock(&self.progress.0);
            p.requested += 1;
            p.requested
        };
        if let Some(tx) = lock(&self.tx).as_ref() {
            let _ = tx.send((seq, changes));
        }
    }

    /// Waits until a pass has covered every change signalled so far, or
    /// the timeout passes; true when caught up.
    pub fn wait_current(&self, timeout: Duration) -> bool {
        let (mutex, cvar) = &*self.progress;
        let deadline = Instant::now() + timeout;
        let mut p = lock(mutex);
        let target = p.requested;
        while p.done < target && !p.stopped {
            let now = Instant::now();
            if now >= deadline {
                return false;
            }
            p = cvar
                .wait_timeout(p, deadline - now)
                .map(|(g, _)| g)
                .unwrap_or_else(|e| e.into_inner().0);
        }
        p.done >= target
    }

    /// Triples in the inferred graph, and reasoner diagnostics: those of
    /// the last full pass plus those additions found since.
    pub fn stats(&self) -> (usize, usize) {
        let p = lock(&self.progress.0);
        (p.triples, p.diagnostics)
    }

    /// Stops the thread after the pass it may be running.
    pub fn shutdown(&self) {
        lock(&self.tx).take();
        if let Some(h) = lock(&self.handle).take()
            && h.join().is_err()
        {
            tracing::error!("inference thread panicked");
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn run(job: Job, rx: mpsc::Receiver<(u64, Changes)>, progress: Arc<(Mutex<Progress>, Condvar)>) {
    // Triples in the inferred graph (the graph itself is only in the store).
    let mut count: usize = 0;
    // Kept between passes when the fleet reasons with the bundled ontology.
    let mut kept: Option<Materialization> = None;
    let mut reported: HashMap<ItemRef, String> = HashMap::new();
    let mut next_start = Instant::now();
    while let Ok((mut seq, first)) = rx.recv() {
        // Pace, then coalesce everything signalled meanwhile.
        let now = Instant::now();
        if next_start > now {
            std::thread::sleep(next_start - now);
        }
        let mut full = first.full;
        let mut steps = vec![first];
        while let Ok((s, c)) = rx.try_recv() {
            seq = seq.max(s);
            full |= c.full;
            steps.push(c);
        }
        let started = Instant::now();
        let outcome = match kept.as_mut() {
            Some(m) if !full => change_pass(&job, &mut count, m, &steps),
            _ => full_pass(&job, &mut count, &mut kept, &mut reported),
        };
        match outcome {
            Ok(diagnostics) => {
                let mut p = lock(&progress.0);
                p.done = p.done.max(seq);
                p.triples = count;
                p.diagnostics = match diagnostics {
                    Diagnostics::Total(n) => n,
                    Diagnostics::Changed { found, resolved } => {
                        (p.diagnostics + found).saturating_sub(resolved)
                    }
                };
            }
            Err(e) => {
                // The next signal makes a full pass from the store.
                kept = None;
                tracing::error!(fleet = %job.fleet, error = %e, "inference pass failed; the inferred graph keeps its previous content");
            }
        }
        progress.1.notify_all();
        let took = started.elapsed();
        let (added, removed) = steps
            .iter()
            .fold((0, 0), |(a, r), c| (a + c.added.len(), r + c.removed.len()));
        tracing::debug!(fleet = %job.fleet, micros = took.as_micros() as u64, full, added, removed, triples = count, "inference pass");
        next_start = Instant::now() + (took * 2).max(MIN_GAP);
    }
    let mut p = lock(&progress.0);
    p.stopped = true;
    progress.1.notify_all();
}

/// Reasoner diagnostics a pass reports: all of them, or how many it found
/// and resolved.
enum Diagnostics {
    Total(usize),
    Changed { found: usize, resolved: usize },
}

/// A full pass: reason over the store's item graphs and swap the inferred
/// graph to the result. The materialization is
/// kept for the additions that follow.
fn full_pass(
    job: &Job,
    count: &mut usize,
    kept: &mut Option<Materialization>,
    reported: &mut HashMap<ItemRef, String>,
) -> Result<Diagnostics, String> {
    *kept = None;
    let mut ontology: Vec<Triple> = Vec::new();
    let mut data: Vec<Triple> = Vec::new();
    // Which item each triple came from: (ontology?, end index, item).
    let mut spans: Vec<(bool, usize, ItemRef)> = Vec::new();
    for graph in job.store.named_graphs() {
        let graph = graph.map_err(|e| e.to_string())?;
        let NamedOrBlankNode::NamedNode(g) = &graph else {
            continue;
        };
        let Ok(item) = job.graph_base.item_of_graph(g.as_str()) else {
            continue;
        };
        let is_ontology = item.kind == ItemKind::Ontology;
        let into = if is_ontology {
            &mut ontology
        } else {
            &mut data
        };
        for quad in
            job.store
                .quads_for_pattern(None, None, None, Some(GraphNameRef::NamedNode(g.as_ref())))
        {
            let Quad {
                subject,
                predicate,
                object,
                ..
            } = quad.map_err(|e| e.to_string())?;
            into.push(Triple::new(subject, predicate, object));
        }
        spans.push((is_ontology, into.len(), item));
    }
    report_literal_subjects(job, &ontology, &data, &spans, reported);
    drop(spans);
    let m = reasoner_for(&ontology).materialize(&data);
    drop(data);
    let g = GraphNameRef::NamedNode(job.inferred.as_ref());
    let mut tx = job.store.start_transaction().map_err(|e| e.to_string())?;
    let empty = job
        .store
        .quads_for_pattern(None, None, None, Some(g))
        .next()
        .is_none();
    let diagnostics = if empty {
        // The usual full pass, the first after start: the inferred triples
        // go from the materialization to the store one at a time (listing
        // them all first would hold millions of triples at once).
        let mut n = 0;
        m.for_each_inferred(|t| {
            tx.insert(t.as_ref().in_graph(g));
            n += 1;
        });
        *count = n;
        m.diagnostics().len()
    } else {
        let inference = m.inference();
        let new: HashSet<&Triple> = inference.triples.iter().collect();
        // Only what changed, so unchanged quads keep their store entries.
        let stale: Vec<Quad> = job
            .store
            .quads_for_pattern(None, None, None, Some(g))
            .filter(|q| {
                q.as_ref().is_ok_and(|q| {
                    !new.contains(&Triple::new(
                        q.subject.clone(),
                        q.predicate.clone(),
                        q.object.clone(),
                    ))
                })
            })
            .collect::<Result<_, _>>()
            .map_err(|e| e.to_string())?;
        for q in &stale {
            tx.remove(q.as_ref());
        }
        for t in &inference.triples {
            let q = t.as_ref().in_graph(g);
            if !job.store.contains(q).map_err(|e| e.to_string())? {
                tx.insert(q);
            }
        }
        *count = inference.triples.len();
        inference.diagnostics.len()
    };
    tx.commit().map_err(|e| e.to_string())?;
    *kept = Some(m);
    Ok(Diagnostics::Total(diagnostics))
}

/// A pass over the kept materialization: each batch's removals, then its
/// additions, in the order they were published (a batch's two lists are
/// disjoint; a later batch may undo an earlier one). Only what changed in
/// the inferred graph is written, in one transaction.
fn change_pass(
    job: &Job,
    count: &mut usize,
    m: &mut Materialization,
    steps: &[Changes],
) -> Result<Diagnostics, String> {
    let mut edit = GraphEdit {
        store: &job.store,
        graph: GraphNameRef::NamedNode(job.inferred.as_ref()),
        into: HashSet::new(),
        out: HashSet::new(),
    };
    let (mut found, mut resolved) = (0, 0);
    for step in steps {
        if !step.removed.is_empty() {
            let delta = m.remove(&step.removed);
            edit.apply(&delta.lost, &delta.inferred)?;
            found += delta.diagnostics.len();
            resolved += delta.resolved.len();
        }
        if !step.added.is_empty() {
            let delta = m.add(&step.added);
            edit.apply(&delta.now_asserted, &delta.inferred)?;
            found += delta.diagnostics.len();
        }
    }
    if !edit.into.is_empty() || !edit.out.is_empty() {
        let g = edit.graph;
        let mut tx = job.store.start_transaction().map_err(|e| e.to_string())?;
        for t in &edit.out {
            tx.remove(t.as_ref().in_graph(g));
        }
        for t in &edit.into {
            tx.insert(t.as_ref().in_graph(g));
        }
        tx.commit().map_err(|e| e.to_string())?;
        *count = (*count + edit.into.len()).saturating_sub(edit.out.len());
    }
    Ok(Diagnostics::Changed { found, resolved })
}

/// What a [`change_pass`] does to the inferred graph in the store, netted
/// over its steps. The graph is not copied in memory: whether it holds a
/// triple is the store's answer, corrected by what this edit did.
struct GraphEdit<'a> {
    store: &'a Store,
    graph: GraphNameRef<'a>,
    /// To insert (not in the store's graph).
    into: HashSet<Triple>,
    /// To remove (in the store's graph).
    out: HashSet<Triple>,
}

impl GraphEdit<'_> {
    /// Takes `gone` out of the inferred graph and puts `came` into it.
    fn apply(&mut self, gone: &[Triple], came: &[Triple]) -> Result<(), String> {
        for t in gone {
            if !self.into.remove(t) && self.stored(t)? {
                self.out.insert(t.clone());
            }
        }
        for t in came {
            if !self.out.remove(t) && !self.stored(t)? {
                self.into.insert(t.clone());
            }
        }
        Ok(())
    }

    fn stored(&self, t: &Triple) -> Result<bool, String> {
        self.store
            .contains(t.as_ref().in_graph(self.graph))
            .map_err(|e| e.to_string())
    }
}

/// Logs, once per item and content, the literals the reasoner cannot use
/// as subjects (see `fleetkb_core::reason::literal_subjects`).
fn report_literal_subjects(
    job: &Job,
    ontology: &[Triple],
    data: &[Triple],
    spans: &[(bool, usize, ItemRef)],
    reported: &mut HashMap<ItemRef, String>,
) {
    let mut by_item: BTreeMap<&ItemRef, (usize, LiteralCause, BTreeMap<&str, usize>)> =
        BTreeMap::new();
    let found = literal_subjects(&[ontology, data]);
    for f in &found {
        let is_ontology = f.part == 0;
        // Spans of one part are in order: the first that ends past it.
        let Some((_, _, item)) = spans
            .iter()
            .find(|(o, end, _)| *o == is_ontology && f.index < *end)
        else {
            continue;
        };
        let entry =
            by_item
                .entry(item)
                .or_insert((0, LiteralCause::DatatypeRange, BTreeMap::new()));
        entry.0 += 1;
        entry.1 = entry.1.max(f.cause);
        *entry.2.entry(f.property.as_str()).or_default() += 1;
    }
    let mut now: HashMap<ItemRef, String> = HashMap::new();
    for (item, (count, worst, properties)) in by_item {
        let list: Vec<String> = properties
            .iter()
            .map(|(p, n)| format!("<{p}> ({n})"))
            .collect();
        let line = list.join(", ");
        if reported.get(item) != Some(&line) {
            let item_name = item.to_string();
            if worst.is_misuse() {
                tracing::warn!(fleet = %job.fleet, item = %item_name, literals = count, properties = %line,
                    "reasoning skips what OWL 2 RL concludes about {count} literal value(s) of this item: a literal where a resource is expected ({}); RDF cannot state facts about a literal", worst.name());
            } else {
                tracing::info!(fleet = %job.fleet, item = %item_name, literals = count, properties = %line,
                    "reasoning skips the class a datatype range gives {count} literal value(s) of this item (RDF cannot state facts about a literal; nothing a query can ask is lost)");
            }
        }
        now.insert(item.clone(), line);
    }
    *reported = now;
}

/// The bundled reasoner when main's ontology items are the bundled ones
/// (the usual case), else one over the fleet's own ontology.
fn reasoner_for(ontology: &[Triple]) -> std::borrow::Cow<'static, Reasoner> {
    let bundled = Reasoner::bundled();
    let tbox: HashSet<&Triple> = bundled.tbox().iter().collect();
    let same = ontology.len() == tbox.len() && ontology.iter().all(|t| tbox.contains(t));
    if same {
        std::borrow::Cow::Borrowed(bundled)
    } else {
        std::borrow::Cow::Owned(Reasoner::new(ontology.to_vec()))
    }
}
