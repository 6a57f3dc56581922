//! Stores of past commits for `?commit=C` queries: built from
//! [`Fleet::tree_at`], with that commit's own inferences, and cached (the
//! last [`CACHED`] used, across fleets).
//!
//! A commit's content never changes, so a cached store is never stale;
//! it holds no live graphs, which are not versioned.
//!
//! The one thing to know before changing it: a cold build costs a full
//! store and a reasoning pass, so it is bounded three ways. Requests for
//! the same commit share one build (single flight: later ones wait for
//! it, within their own deadline); at most [`MAX_BUILDS`] different
//! commits are built at once, and a request for another one is answered
//! `unavailable` 503 with `Retry-After` at once; a build that outlives its
//! request's deadline still finishes and is cached, so the retry is warm.

use super::protocol::Deadline;
use super::reasoning;
use crate::fleet::{Fleet, FleetError};
use crate::http::ApiError;
use git2::Oid;
use oxigraph::model::{GraphName, NamedNode, Quad};
use oxigraph::store::Store;
use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

/// How many past-commit stores are kept.
pub const CACHED: usize = 4;

/// How many past-commit stores may be built at once.
pub const MAX_BUILDS: usize = 2;

/// Seconds a client is told to wait when [`MAX_BUILDS`] are running.
pub const RETRY_AFTER_SECONDS: u64 = 2;

type Key = (String, Oid);

/// One build in flight, which requests for the same commit wait on.
#[derive(Default)]
struct Flight {
    done: Mutex<Option<Result<Store, String>>>,
    ready: Condvar,
}

#[derive(Default)]
struct Inner {
    /// Recently used stores, most recent last.
    entries: VecDeque<(Key, Store)>,
    building: HashMap<Key, Arc<Flight>>,
}

/// Recently used stores of past commits and the builds in flight.
#[derive(Default)]
pub struct SnapshotCache {
    inner: Mutex<Inner>,
}

impl std::fmt::Debug for SnapshotCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let inner = self.lock();
        f.debug_struct("SnapshotCache")
            .field("stores", &inner.entries.len())
            .field("building", &inner.building.len())
            .finish()
    }
}

enum Role {
    Cached(Store),
    Wait(Arc<Flight>),
    Build(Arc<Flight>),
}

impl SnapshotCache {
    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// How many builds run now.
    pub fn building(&self) -> usize {
        self.lock().building.len()
    }

    /// The store of `fleet` at `commit`, built on first use, within the
    /// request's deadline.
    pub fn store_at(
        &self,
        fleet: &Fleet,
        commit: Oid,
        deadline: &Deadline,
    ) -> Result<Store, ApiError> {
        let key = (fleet.config.name.to_string(), commit);
        let role = {
            let mut inner = self.lock();
            if let Some(pos) = inner.entries.iter().position(|(k, _)| *k == key) {
                let entry = inner
                    .entries
                    .remove(pos)
                    .expect("the position was just found");
                let store = entry.1.clone();
                inner.entries.push_back(entry);
                Role::Cached(store)
            } else if let Some(flight) = inner.building.get(&key) {
                Role::Wait(Arc::clone(flight))
            } else if inner.building.len() >= MAX_BUILDS {
                return Err(ApiError::unavailable(
                    format!(
                        "{MAX_BUILDS} stores of past commits are being built; query commit {commit} again shortly"
                    ),
                    RETRY_AFTER_SECONDS,
                ));
            } else {
                let flight = Arc::new(Flight::default());
                inner.building.insert(key.clone(), Arc::clone(&flight));
                Role::Build(flight)
            }
        };
        match role {
            Role::Cached(store) => Ok(store),
            Role::Wait(flight) => wait(&flight, deadline),
            Role::Build(flight) => {
                // A panic must not keep the slot taken for good.
                let built = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    build(fleet, commit).map_err(|e| e.to_string())
                }))
                .unwrap_or_else(|_| Err("building the store panicked".to_owned()));
                let mut inner = self.lock();
                inner.building.remove(&key);
                if let Ok(store) = &built {
                    inner.entries.push_back((key, store.clone()));
                    while inner.entries.len() > CACHED {
                        inner.entries.pop_front();
                    }
                }
                drop(inner);
                *flight.done.lock().unwrap_or_else(|e| e.into_inner()) = Some(built.clone());
                flight.ready.notify_all();
                built.map_err(|e| ApiError::from(FleetError::Store(e)))
            }
        }
    }
}

/// Waits for another request's build of the same commit.
fn wait(flight: &Flight, deadline: &Deadline) -> Result<Store, ApiError> {
    let mut done = flight.done.lock().unwrap_or_else(|e| e.into_inner());
    loop {
        if let Some(result) = done.as_ref() {
            return result
                .clone()
                .map_err(|e| ApiError::from(FleetError::Store(e)));
        }
        deadline.check()?;
        let left = deadline.at.saturating_duration_since(Instant::now());
        done = flight
            .ready
            .wait_timeout(done, left)
            .unwrap_or_else(|e| e.into_inner())
            .0;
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
