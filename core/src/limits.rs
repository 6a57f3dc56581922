//! The one bound on what an item may hold, defined once for the hub and the
//! agent: how long a literal or an IRI may be, and how deep a document may
//! nest.
//!
//! Every path that takes an item in applies the same [`InputLimits`]: on
//! the hub a Turtle PUT, an RDF Patch push, a SPARQL Update, a Graph Store
//! write, a resolution and a live graph (`hub serve --max-literal`); on the
//! agent what it stages, pulls and reads back from its folder (the default
//! here). The one thing to know before changing it: a literal is measured
//! as the UTF-8 bytes of its lexical form (no quotes, escapes decoded) and
//! an IRI without its `<>`, the same number in Turtle, N-Triples, RDF
//! Patch and a stored file, so a literal one path accepts is never refused
//! by another with the same limits (the parsers' pre-scan counts the same
//! way, [`crate::rdf_input`]).

use crate::canonical::CanonicalGraph;
use oxigraph::model::{NamedOrBlankNode, Quad, Term, Triple};

/// The longest literal or IRI an item may hold unless configured
/// otherwise: 1 MiB.
pub const DEFAULT_MAX_LITERAL_BYTES: usize = 1 << 20;

/// Bounds on what one document or item may contain; input beyond them is
/// refused before it can exhaust memory or stack, or break a robot that
/// reads it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputLimits {
    /// Longest literal (lexical form) or IRI, in UTF-8 bytes; in RDF/XML
    /// also the longest text, attribute value or entity expansion.
    pub max_literal_bytes: usize,
    /// Deepest nesting of Turtle `[ ]` and `( )`, JSON arrays and objects,
    /// and XML elements.
    pub max_depth: usize,
}

impl InputLimits {
    /// The limits everything applies unless configured otherwise: literals
    /// up to [`DEFAULT_MAX_LITERAL_BYTES`], nesting up to 64 levels.
    pub const DEFAULT: InputLimits = InputLimits {
        max_literal_bytes: DEFAULT_MAX_LITERAL_BYTES,
        max_depth: 64,
    };

    /// No limits at all; only for trusted input such as the bundled files.
    pub const UNLIMITED: InputLimits = InputLimits {
        max_literal_bytes: usize::MAX,
        max_depth: usize::MAX,
    };

    /// The default limits with another longest literal.
    pub const fn with_max_literal_bytes(max_literal_bytes: usize) -> Self {
        InputLimits {
            max_literal_bytes,
            ..Self::DEFAULT
        }
    }

    /// Checks one term: a literal's lexical form or an IRI.
    pub fn check_term(&self, term: &Term) -> Result<(), OverLimit> {
        let (what, bytes) = match term {
            Term::Literal(l) => ("a literal", l.value().len()),
            Term::NamedNode(n) => ("an IRI", n.as_str().len()),
            _ => return Ok(()),
        };
        self.check_len(what, bytes)
    }

    /// Checks every term of a triple.
    pub fn check_triple(&self, t: &Triple) -> Result<(), OverLimit> {
        if let NamedOrBlankNode::NamedNode(s) = &t.subject {
            self.check_len("an IRI", s.as_str().len())?;
        }
        self.check_len("an IRI", t.predicate.as_str().len())?;
        self.check_term(&t.object)
    }

    /// Checks every term of a quad but its graph name.
    pub fn check_quad(&self, q: &Quad) -> Result<(), OverLimit> {
        if let NamedOrBlankNode::NamedNode(s) = &q.subject {
            self.check_len("an IRI", s.as_str().len())?;
        }
        self.check_len("an IRI", q.predicate.as_str().len())?;
        self.check_term(&q.object)
    }

    /// Checks every triple of an item. Cheap for items within the limit:
    /// a line no longer than the limit cannot hold a longer term (escapes
    /// only lengthen a line), so only longer lines are parsed.
    pub fn check_graph(&self, graph: &CanonicalGraph) -> Result<(), OverLimit> {
        if self.max_literal_bytes == usize::MAX {
            return Ok(());
        }
        let long: Vec<String> = graph
            .lines()
            .iter()
            .filter(|l| l.len() > self.max_literal_bytes)
            .cloned()
            .collect();
        if long.is_empty() {
            return Ok(());
        }
        crate::rdf_input::parse_canonical_lines(&long)
            .iter()
            .try_for_each(|t| self.check_triple(t))
    }

    fn check_len(&self, what: &'static str, bytes: usize) -> Result<(), OverLimit> {
        if bytes > self.max_literal_bytes {
            return Err(OverLimit {
                what,
                bytes: Some(bytes),
                limit: self.max_literal_bytes,
            });
        }
        Ok(())
    }
}

impl Default for InputLimits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// A literal, IRI or text longer than [`InputLimits::max_literal_bytes`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{what}{} is longer than the limit of {limit} bytes",
    bytes.map(|b| format!(" of {b} bytes")).unwrap_or_default()
)]
pub struct OverLimit {
    /// What is too long: "a literal", "an IRI", "a string", ...
    pub what: &'static str,
    /// Its length in bytes, when known (a pre-scan may stop counting at
    /// the limit).
    pub bytes: Option<usize>,
    /// The limit it breaks.
    pub limit: usize,
}

#[cfg(test)]
mod tests {
    use super::*;
    use oxigraph::model::{Literal, NamedNode};

    fn triple(value: &str) -> Triple {
        Triple::new(
            NamedNode::new_unchecked("http://x/s"),
            NamedNode::new_unchecked("http://x/p"),
            Literal::new_simple_literal(value),
        )
    }

    #[test]
    fn a_literal_is_measured_by_its_value_not_its_escaped_line() {
        let limits = InputLimits::with_max_literal_bytes(10);
        // Ten newlines are 20 bytes escaped in the line, 10 in the value.
        let ten = "\n".repeat(10);
        let g = CanonicalGraph::from_triples(vec![triple(&ten)], "urn:g:");
        assert!(g.lines()[0].len() > 20);
        assert_eq!(limits.check_graph(&g), Ok(()));
        let eleven = "\n".repeat(11);
        let g = CanonicalGraph::from_triples(vec![triple(&eleven)], "urn:g:");
        let over = limits.check_graph(&g).expect_err("over the limit");
        assert_eq!(
            over.to_string(),
            "a literal of 11 bytes is longer than the limit of 10 bytes"
        );
    }

    #[test]
    fn long_iris_count_as_well() {
        let limits = InputLimits::with_max_literal_bytes(20);
        let t = Triple::new(
            NamedNode::new_unchecked(format!("http://x/{}", "s".repeat(20))),
            NamedNode::new_unchecked("http://x/p"),
            Literal::new_simple_literal("v"),
        );
        assert_eq!(
            limits.check_triple(&t).expect_err("long IRI").what,
            "an IRI"
        );
        assert_eq!(InputLimits::UNLIMITED.check_triple(&t), Ok(()));
    }
}
