//! The `{graph_base}inferred` graph of historical stores
//! ([`super::snapshot`], `?commit=C`): what `fleetkb_core::reason::infer`
//! entails from that commit's own items.
//!
//! The live store's inferred graph is not made here: the fleet's background
//! inferencer ([`crate::infer`]) keeps it, so no query waits for reasoning.

use crate::fleet::{Fleet, FleetError};
use oxigraph::model::{GraphNameRef, NamedNode, Quad, Triple};
use oxigraph::store::Store;
use std::collections::HashSet;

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
