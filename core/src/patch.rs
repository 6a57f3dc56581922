//! RDF Patch (Apache Jena RDF Delta): reading, writing, diffing and applying.
//!
//! STUB: interface fixed, implementation owned by the core-rdf work.

use crate::canonical::CanonicalGraph;
use oxigraph::model::Quad;
use std::collections::BTreeMap;

/// A dataset of item graphs: graph IRI to its canonical triples.
pub type Dataset = BTreeMap<String, CanonicalGraph>;

/// Whether a change adds or deletes its quad.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Op {
    Add,
    Delete,
}

/// One `A` or `D` line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Change {
    pub op: Op,
    pub quad: Quad,
}

/// A parsed patch: the `H id` and `H prev` headers, other headers, changes.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Patch {
    /// `H id <iri>`: the client-chosen unique id, as the IRI string.
    pub id: Option<String>,
    /// `H prev <iri>`: the base version, as the IRI string.
    pub prev: Option<String>,
    /// Every other header, name and value as written.
    pub headers: Vec<(String, String)>,
    pub changes: Vec<Change>,
}

/// Why a patch could not be read, with its 1-based line and column.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}, column {column}: {message}")]
pub struct PatchError {
    pub line: u64,
    pub column: u64,
    pub message: String,
}

impl Patch {
    /// Parses RDF Patch text.
    pub fn parse(_text: &str) -> Result<Patch, PatchError> {
        Err(PatchError {
            line: 1,
            column: 1,
            message: "RDF Patch reading is not implemented yet".into(),
        })
    }

    /// Writes the patch as RDF Patch text, one transaction.
    pub fn to_text(&self) -> String {
        String::new()
    }
}

/// The changes that turn `old` into `new`: deletions, then additions.
pub fn diff(_old: &Dataset, _new: &Dataset) -> Vec<Change> {
    Vec::new()
}

/// Applies changes to a dataset, skolemizing blank nodes of added quads
/// under `genid_prefix`; a deletion of an absent triple is a no-op.
pub fn apply(old: &Dataset, _changes: &[Change], _genid_prefix: &str) -> Dataset {
    old.clone()
}
