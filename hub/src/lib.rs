//! The fleetkb hub: one git repository per fleet, sync with three-way merge,
//! conflict records, live graphs, auth and the HTTP API
//! ([docs/reference/http-api.md](../../docs/reference/http-api.md)).
//!
//! Only [`repo`] touches git2, and only a fleet's writer thread writes to
//! its repository; everything HTTP handlers read comes from in-memory
//! indexes that the writer publishes after a batch is durable.

// `deny`, not `forbid`: the one exception is `repo::fetch::set_timeouts`
// (libgit2's timeouts have only `unsafe` setters).
#![deny(unsafe_code)]

pub mod auth;
pub mod config;
pub mod connections;
pub mod console;
pub mod fleet;
pub mod follow;
pub mod git_http;
pub(crate) mod history;
pub mod http;
pub mod index;
pub mod infer;
pub mod layout;
pub mod metrics;
pub mod openapi;
pub mod pulls;
pub mod reload;
pub mod repo;
pub mod server;
pub mod snapshot;
pub mod sparql;
pub mod supervisor;
pub mod writer;
