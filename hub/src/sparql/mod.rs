//! SPARQL over a fleet (docs/reference/http-api.md): the SPARQL 1.1 Protocol query
//! endpoint, SPARQL 1.1 Update committed as one commit, and the Graph Store
//! HTTP Protocol over item graphs.
//!
//! The one thing to know before changing it: every write here goes through
//! [`Fleet::edit`](crate::fleet::Fleet::edit), never straight into the
//! store. An update is first evaluated inside an oxigraph transaction on the
//! fleet's store that is always rolled back; the item graphs it touched are
//! read back from that transaction and handed to the writer as one edit, so
//! the store changes only when the commit is durable, and a rejected update
//! (bad syntax, foreign graph, invalid item, timeout) changes nothing.
//!
//! Dataset: the store holds only item graphs, `{graph_base}inferred` and
//! `{graph_base}live/*`, so the default graph is oxigraph's union of all
//! graphs and every graph is also a named graph. `?commit=C` queries a
//! store built from that commit's tree (item graphs and their inferences,
//! no live graphs), a few kept in [`SparqlState`]'s cache.
//!
//! Limits ([`SparqlLimits`]): a query (or an update's `WHERE`) that runs
//! past `query_timeout` is cancelled through oxigraph's cancellation token
//! and answered `query_timeout` 503; a result with more than `max_results`
//! rows (solutions or triples) is refused with `bad_request` 400 and
//! `details: [{"max_results": N}]`, never silently truncated.

pub mod gsp;
pub mod guard;
pub mod protocol;
pub mod query;
pub mod reasoning;
pub mod snapshot;
pub mod update;

use crate::http::AppState;
use axum::Router;
use axum::routing::{get, post};
use std::time::Duration;

/// How long and how large a query may be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SparqlLimits {
    /// Wall time a query (or an update's evaluation) may take.
    pub query_timeout: Duration,
    /// Most solutions (SELECT) or triples (CONSTRUCT, DESCRIBE) a result may hold.
    pub max_results: usize,
    /// Most solutions an `ORDER BY` may sort, or an update's `WHERE` may
    /// give (both are held in memory whole); see [`guard`].
    pub max_sorted: usize,
}

impl SparqlLimits {
    /// The documented defaults: 30 seconds, 100,000 results, 1,000,000
    /// solutions sorted.
    pub const DEFAULT: SparqlLimits = SparqlLimits {
        query_timeout: Duration::from_secs(30),
        max_results: 100_000,
        max_sorted: 1_000_000,
    };
}

impl Default for SparqlLimits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// What the SPARQL endpoints keep in the hub: the limits, the stores of
/// past commits, and which head each fleet's inferred graph was made for.
#[derive(Debug, Default)]
pub struct SparqlState {
    pub limits: SparqlLimits,
    pub(crate) snapshots: snapshot::SnapshotCache,
    /// Evaluations running now (queries and updates' `WHERE`s).
    pub running: guard::Running,
}

impl SparqlState {
    /// State with the given limits.
    pub fn new(limits: SparqlLimits) -> Self {
        SparqlState {
            limits,
            ..SparqlState::default()
        }
    }
}

/// The SPARQL routes, merged into [`crate::http::app`].
pub fn routes() -> Router<AppState> {
    Router::new()
        .route(
            "/fleets/{fleet}/sparql",
            get(query::query_get).post(query::query_post),
        )
        .route("/fleets/{fleet}/update", post(update::update_post))
        .route(
            "/fleets/{fleet}/store",
            get(gsp::store_get)
                .put(gsp::store_put)
                .post(gsp::store_post)
                .delete(gsp::store_delete),
        )
}
