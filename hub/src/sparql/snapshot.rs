//! Stores of past commits for `?commit=C` queries: built from
//! [`Fleet::tree_at`], with that commit's own inferences, and cached (the
//! last [`CACHED`] used, across fleets).
//!
//! A commit's content never changes, so a cached store is never stale;
//! it holds no live graphs, which are not versioned.

use super::reasoning;
use crate::fleet::{Fleet, FleetError};
use git2::Oid;
use oxigraph::model::{GraphName, NamedNode, Quad};
use oxigraph::store::Store;
use std::collections::VecDeque;
use std::sync::Mutex;

/// How many past-commit stores are kept.
pub const CACHED: usize = 4;

/// Recently used stores of past commits, most recent last.
#[derive(Default)]
pub struct SnapshotCache {
    entries: Mutex<VecDeque<(String, Oid, Store)>>,
}

impl std::fmt::Debug for SnapshotCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.entries.lock().map(|e| e.len()).unwrap_or(0);
        f.debug_struct("SnapshotCache").field("stores", &n).finish()
    }
}

impl SnapshotCache {
    /// The store of `fleet` at `commit`, built on first use.
    pub fn store_at(&self, fleet: &Fleet, commit: Oid) -> Result<Store, FleetError> {
        let name = fleet.config.name.to_string();
        {
            let mut entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(pos) = entries
                .iter()
                .position(|(f, c, _)| *f == name && *c == commit)
            {
                let entry = entries.remove(pos).expect("the position was just found");
                let store = entry.2.clone();
                entries.push_back(entry);
                return Ok(store);
            }
        }
        let store = build(fleet, commit)?;
        let mut entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
        entries.push_back((name, commit, store.clone()));
        while entries.len() > CACHED {
            entries.pop_front();
        }
        Ok(store)
    }
}

fn build(fleet: &Fleet, commit: Oid) -> Result<Store, FleetError> {
    let store_err = |e: oxigraph::store::StorageError| FleetError::Store(e.to_string());
    let dataset = fleet.tree_at(commit)?;
    let store = Store::new().map_err(store_err)?;
    let mut asserted = Vec::new();
    {
        let mut tx = store.start_transaction().map_err(store_err)?;
        for (graph, content) in &dataset {
            let g = GraphName::NamedNode(
                NamedNode::new(graph.as_str()).map_err(|e| FleetError::Store(e.to_string()))?,
            );
            for t in content.triples() {
                tx.insert(&Quad::new(
                    t.subject.clone(),
                    t.predicate.clone(),
                    t.object.clone(),
                    g.clone(),
                ));
                asserted.push(t);
            }
        }
        tx.commit().map_err(store_err)?;
    }
    reasoning::write_inferred(&store, &fleet.config.graph_base.inferred_graph(), &asserted)?;
    Ok(store)
}
