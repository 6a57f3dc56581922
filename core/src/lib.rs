//! The fleet knowledge model shared by the hub and the agent: identifiers,
//! vocabulary, canonical N-Triples, RDF input, RDF Patch, three-way merge,
//! validation against the shapes, and reasoning.
//!
//! This crate does no network or git I/O and links neither axum, reqwest,
//! tokio nor git2; callers pass bytes and values in and get values out.

pub mod canonical;
mod fxhash;
pub mod ids;
pub mod items;
pub mod limits;
pub mod merge;
pub mod ontology;
pub mod patch;
pub mod progress;
pub mod rdf_input;
pub mod reason;
pub mod shacl;
pub mod time;
pub mod validate;
pub mod vocab;
