//! The writer's one way out: a durable batch handed to [`Publisher`],
//! which updates the store, then the index, then sends the events, signals
//! the inference thread and answers each job. Readers never see a commit
//! before it is durable, and see a batch's store changes before its index
//! entries.

use super::batch::Batch;
use crate::fleet::{Event, Fleet};
use crate::index::Index;
use crate::infer::{Changes, Inferencer};
use crate::metrics::FleetMetrics;
use fleetkb_core::ids::{GraphBase, ItemKind};
use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::{GraphName, GraphNameRef, NamedNode, Triple};
use oxigraph::store::Store;
use std::collections::{HashMap, HashSet};
use std::sync::RwLock;

/// What a published batch reaches: the fleet's store, index, event stream,
/// inference thread, figures and reader pool; nothing else of the fleet.
pub struct Publisher<'a> {
    name: &'a str,
    graph_base: &'a GraphBase,
    store: &'a Store,
    index: &'a RwLock<Index>,
    events: &'a tokio::sync::broadcast::Sender<Event>,
    inferencer: &'a Inferencer,
    metrics: &'a FleetMetrics,
    fleet: &'a Fleet,
}

impl<'a> Publisher<'a> {
    pub fn of(fleet: &'a Fleet) -> Publisher<'a> {
        Publisher {
            name: fleet.config.name.as_str(),
            graph_base: &fleet.config.graph_base,
            store: &fleet.store,
            index: &fleet.index,
            events: &fleet.events,
            inferencer: &fleet.inferencer,
            metrics: &fleet.metrics,
            fleet,
        }
    }

    /// The index as last published (a failed batch starts again from it).
    pub(super) fn index(&self) -> Index {
        self.index.read().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// The functional properties the fleet's published ontology declares.
    pub(super) fn functional(&self) -> HashSet<String> {
        functional(self.store, self.graph_base)
    }

    /// Publishes a durable batch and answers its jobs.
    pub(super) fn publish(&self, batch: Batch) {
        let changes = update_store(self.store, self.graph_base, &batch.store).unwrap_or_else(|e| {
            tracing::error!(fleet = %self.name, error = %e, "store update failed");
            Changes::full()
        });
        if !batch.store.is_empty() {
            self.inferencer.changed(changes);
        }
        {
            let mut ix = self.index.write().unwrap_or_else(|e| e.into_inner());
            for u in &batch.updates {
                u.apply(&mut ix);
            }
        }
        self.metrics.count_conflicts(batch.conflicts);
        for e in batch.events {
            let _ = self.events.send(e);
        }
        for r in batch.replies {
            r.send(None);
        }
    }

    /// Packs were replaced: pooled reader handles are dropped (they keep
    /// the removed files open).
    pub(super) fn packs_replaced(&self) {
        self.fleet.packs_replaced();
    }
}

/// Replaces each changed item graph in the store, in one transaction, and
/// tells what changed for the inference thread: the triples added to and
/// removed from non-ontology items, or that only a full pass will do (an
/// ontology item changed). Reading a graph's old triples, and asking the
/// store whether a triple taken out of one item is still in another, costs
/// the change, not the fleet.
fn update_store(
    store: &Store,
    graph_base: &GraphBase,
    changes: &[(String, Option<String>)],
) -> Result<Changes, String> {
    let mut out = Changes::default();
    if changes.is_empty() {
        return Ok(out);
    }
    // A graph's content as of this batch so far (an item may change twice).
    let mut latest: HashMap<&str, HashSet<Triple>> = HashMap::new();
    let mut taken_out: HashSet<Triple> = HashSet::new();
    let mut tx = store.start_transaction().map_err(|e| e.to_string())?;
    for (graph, content) in changes {
        let g = NamedNode::new_unchecked(graph.clone());
        let old = match latest.remove(graph.as_str()) {
            Some(old) => old,
            None => store
                .quads_for_pattern(None, None, None, Some(GraphNameRef::NamedNode(g.as_ref())))
                .map(|q| q.map(Triple::from).map_err(|e| e.to_string()))
                .collect::<Result<_, _>>()?,
        };
        let mut new = HashSet::new();
        if let Some(text) = content {
            // The writer's own canonical N-Triples, checked when it was
            // pushed: parsed leniently, as a start parses stored blobs.
            let parser = RdfParser::from_format(RdfFormat::NTriples).lenient();
            for quad in parser.for_slice(text.as_bytes()) {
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
        .filter(|t| !in_an_item(store, graph_base, t))
        .collect();
    Ok(out)
}

/// Whether a non-ontology item graph of the store holds `t`.
fn in_an_item(store: &Store, graph_base: &GraphBase, t: &Triple) -> bool {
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

/// The functional properties the fleet's ontology items on main declare
/// (read from the published store, one index lookup): a fleet that
/// versions its ontology merges by its own, not the bundled one.
pub(super) fn functional(store: &Store, graph_base: &GraphBase) -> HashSet<String> {
    use fleetkb_core::vocab::{owl, rdf};
    use oxigraph::model::{GraphName, NamedNodeRef, NamedOrBlankNode};
    let rdf_type = NamedNodeRef::new_unchecked(rdf::TYPE);
    let functional = NamedNodeRef::new_unchecked(owl::FUNCTIONAL_PROPERTY);
    let quads = store.quads_for_pattern(None, Some(rdf_type), Some(functional.into()), None);
    let mut out = HashSet::new();
    for quad in quads.flatten() {
        if let (GraphName::NamedNode(g), NamedOrBlankNode::NamedNode(s)) =
            (&quad.graph_name, &quad.subject)
            && graph_base
                .item_of_graph(g.as_str())
                .is_ok_and(|i| i.kind == ItemKind::Ontology)
        {
            out.insert(s.as_str().to_owned());
        }
    }
    out
}
