//! The `{graph_base}inferred` graph: what `fleetkb_core::reason::infer`
//! entails from the item graphs, kept current for every head a query sees.
//!
//! It is refreshed lazily, before a query or update reads the head store,
//! whenever the published head differs from the head it was last made for.
//! So commits never wait for the reasoner, several commits in a row cost
//! one refresh, and no query ever reads inferences of an older head than
//! the one it reads item graphs of. Live graphs are not reasoned over
//! (they are unversioned and expire); historical stores
//! ([`super::snapshot`]) get their own inferences from their own items.

use crate::fleet::{Fleet, FleetError};
use git2::Oid;
use oxigraph::model::{GraphNameRef, NamedNode, Quad, Triple};
use oxigraph::store::Store;
use std::collections::{HashMap, HashSet};
use std::sync::Mutex;

/// The head each fleet's inferred graph was made for.
#[derive(Debug, Default)]
pub struct Reasoned {
    heads: Mutex<HashMap<String, Oid>>,
}

/// The triples of the item graphs of `store` (every named graph the
/// fleet's graph base maps to an item).
pub fn asserted_triples(store: &Store, fleet: &Fleet) -> Result<Vec<Triple>, FleetError> {
    let base = &fleet.config.graph_base;
    let mut out = Vec::new();
    let graphs: Vec<NamedNode> = store
        .named_graphs()
        .filter_map(|g| match g {
            Ok(oxigraph::model::NamedOrBlankNode::NamedNode(n))
                if base.item_of_graph(n.as_str()).is_ok() =>
            {
                Some(Ok(n))
            }
            Ok(_) => None,
            Err(e) => Some(Err(e)),
        })
        .collect::<Result<_, _>>()
        .map_err(store_err)?;
    for g in graphs {
        for q in
            store.quads_for_pattern(None, None, None, Some(GraphNameRef::NamedNode(g.as_ref())))
        {
            let q = q.map_err(store_err)?;
            out.push(Triple::new(q.subject, q.predicate, q.object));
        }
    }
    Ok(out)
}

fn store_err(e: impl std::fmt::Display) -> FleetError {
    FleetError::Store(e.to_string())
}

/// Replaces the inferred graph of `store` with what `asserted` entails,
/// writing only when it changed.
pub fn write_inferred(store: &Store, graph: &str, asserted: &[Triple]) -> Result<(), FleetError> {
    let graph = NamedNode::new(graph).map_err(store_err)?;
    let inferred: HashSet<Triple> = fleetkb_core::reason::infer(asserted).into_iter().collect();
    let current: HashSet<Triple> = store
        .quads_for_pattern(None, None, None, Some(graph.as_ref().into()))
        .map(|q| q.map(|q| Triple::new(q.subject, q.predicate, q.object)))
        .collect::<Result<_, _>>()
        .map_err(store_err)?;
    if inferred == current {
        return Ok(());
    }
    let mut tx = store.start_transaction().map_err(store_err)?;
    tx.clear_graph(graph.as_ref()).map_err(store_err)?;
    for t in inferred {
        tx.insert(&Quad::new(t.subject, t.predicate, t.object, graph.clone()));
    }
    tx.commit().map_err(store_err)
}

/// Brings the fleet's inferred graph up to its published head.
pub fn ensure_current(reasoned: &Reasoned, fleet: &Fleet) -> Result<(), FleetError> {
    let Some(head) = fleet.head() else {
        return Ok(());
    };
    let name = fleet.config.name.to_string();
    // Holding the lock while reasoning makes concurrent queries wait for
    // one refresh instead of each running its own.
    let mut heads = reasoned.heads.lock().unwrap_or_else(|e| e.into_inner());
    if heads.get(&name) == Some(&head) {
        return Ok(());
    }
    let asserted = asserted_triples(fleet.store(), fleet)?;
    write_inferred(
        fleet.store(),
        &fleet.config.graph_base.inferred_graph(),
        &asserted,
    )?;
    heads.insert(name, head);
    Ok(())
}
