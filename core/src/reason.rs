//! Reasoning: the entailments robots rely on, kept apart from what was
//! asserted.
//!
//! STUB: interface fixed, implementation owned by the semantics work.

use oxigraph::model::Triple;

/// The triples entailed by `asserted` (ontology and data together) that are
/// not themselves asserted.
pub fn infer(_asserted: &[Triple]) -> Vec<Triple> {
    Vec::new()
}
