//! Facts to RDF: oxrdf quads in each agent's model graph and an N-Quads
//! writer with a deterministic order.
//!
//! The order is the sort order of the N-Quads lines themselves, so output
//! is byte-identical for the same world whatever the iteration order of the
//! code that produced the facts.

use oxigraph::model::{GraphName, Literal, NamedNode, Quad, Term};
use std::io::Write;

/// The object of a fact.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Value {
    /// An IRI.
    Iri(String),
    /// An `xsd:boolean` literal.
    Bool(bool),
}

/// One fact in one agent's model.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Fact {
    /// The model's graph IRI.
    pub graph: String,
    /// Subject IRI.
    pub subject: String,
    /// Predicate IRI.
    pub predicate: String,
    /// Object.
    pub object: Value,
}

/// Why a fact is not valid RDF (an IRI the world checks should have caught).
#[derive(Debug, thiserror::Error)]
#[error("not an IRI: `{iri}`: {source}")]
pub struct OutputError {
    /// The faulty IRI.
    pub iri: String,
    /// oxrdf's reason.
    pub source: oxigraph::model::IriParseError,
}

fn iri(s: &str) -> Result<NamedNode, OutputError> {
    NamedNode::new(s).map_err(|source| OutputError {
        iri: s.to_owned(),
        source,
    })
}

/// Facts as quads, sorted by their N-Quads text and without duplicates.
pub fn to_quads(facts: &[Fact]) -> Result<Vec<Quad>, OutputError> {
    let mut quads = Vec::with_capacity(facts.len());
    for f in facts {
        let object: Term = match &f.object {
            Value::Iri(o) => iri(o)?.into(),
            Value::Bool(b) => Literal::from(*b).into(),
        };
        quads.push(Quad::new(
            iri(&f.subject)?,
            iri(&f.predicate)?,
            object,
            GraphName::NamedNode(iri(&f.graph)?),
        ));
    }
    let mut keyed: Vec<(String, Quad)> = quads.into_iter().map(|q| (q.to_string(), q)).collect();
    keyed.sort_by(|a, b| a.0.cmp(&b.0));
    keyed.dedup_by(|a, b| a.0 == b.0);
    Ok(keyed.into_iter().map(|(_, q)| q).collect())
}

/// One N-Quads line (with the final ` .` and no newline).
pub fn nquad_line(q: &Quad) -> String {
    format!("{q} .")
}

/// Writes quads as N-Quads, one per line.
pub fn write_nquads(mut out: impl Write, quads: &[Quad]) -> std::io::Result<()> {
    for q in quads {
        writeln!(out, "{}", nquad_line(q))?;
    }
    Ok(())
}
