//! Canonical N-Triples: the one byte-exact form of an item's triples that the
//! fleet repository stores and the merge compares (SPEC.md section 3).
//!
//! A [`CanonicalGraph`] is a sorted, duplicate-free list of N-Triples lines
//! with no blank nodes. Blank nodes are replaced by skolem IRIs whose names
//! are hashes of the node's neighbourhood, so the same input gives the same
//! file on every run and machine, and the same `[ ... ]` written in base,
//! ours and theirs of a merge gets the same IRI on all three sides. Every
//! constructor upholds the invariant; nothing may push an unsorted line.

use oxigraph::model::{BlankNode, NamedNode, NamedOrBlankNode, Term, Triple};
use sha2::{Digest, Sha256};
use std::collections::HashMap;

/// An item's triples in canonical form: sorted, unique N-Triples lines.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash)]
pub struct CanonicalGraph {
    /// Each line is `<s> <p> o .` without the newline.
    lines: Vec<String>,
}

impl CanonicalGraph {
    /// The empty graph (the file of an absent item is empty).
    pub fn empty() -> Self {
        Self::default()
    }

    /// Canonicalizes triples, skolemizing blank nodes under `genid_prefix`
    /// (normally [`crate::ids::GraphBase::genid_prefix`]).
    pub fn from_triples(triples: impl IntoIterator<Item = Triple>, genid_prefix: &str) -> Self {
        let triples: Vec<Triple> = triples.into_iter().collect();
        let has_blank = triples.iter().any(|t| {
            matches!(t.subject, NamedOrBlankNode::BlankNode(_))
                || matches!(t.object, Term::BlankNode(_))
        });
        let triples = if has_blank {
            skolemize(triples, genid_prefix)
        } else {
            triples
        };
        let lines = triples.iter().map(line_of).collect();
        Self::from_lines(lines)
    }

    /// Reads a document of any supported syntax into canonical form.
    pub fn parse(
        data: &[u8],
        syntax: crate::rdf_input::RdfSyntax,
        genid_prefix: &str,
    ) -> Result<Self, crate::rdf_input::RdfInputError> {
        let triples = crate::rdf_input::parse_triples(data, syntax, None)?;
        Ok(Self::from_triples(triples, genid_prefix))
    }

    /// Sorts and deduplicates lines that are already valid N-Triples lines
    /// without blank nodes; the caller guarantees the lines' validity.
    pub(crate) fn from_lines(mut lines: Vec<String>) -> Self {
        lines.sort_unstable();
        lines.dedup();
        Self { lines }
    }

    /// Wraps lines the caller has already sorted and deduplicated.
    pub(crate) fn from_sorted_unique_lines(lines: Vec<String>) -> Self {
        debug_assert!(lines.windows(2).all(|w| w[0] < w[1]));
        Self { lines }
    }

    /// The canonical lines, sorted.
    pub fn lines(&self) -> &[String] {
        &self.lines
    }

    /// Number of triples.
    pub fn len(&self) -> usize {
        self.lines.len()
    }

    /// True when the graph has no triples.
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }

    /// Whether the graph holds this canonical line.
    pub fn contains_line(&self, line: &str) -> bool {
        self.lines
            .binary_search_by(|l| l.as_str().cmp(line))
            .is_ok()
    }

    /// The file text: one line per triple, each ending in a newline.
    pub fn to_ntriples(&self) -> String {
        let mut out = String::with_capacity(self.lines.iter().map(|l| l.len() + 1).sum());
        for line in &self.lines {
            out.push_str(line);
            out.push('\n');
        }
        out
    }

    /// The triples as oxrdf values.
    pub fn triples(&self) -> Vec<Triple> {
        crate::rdf_input::parse_canonical_lines(&self.lines)
    }

    /// Lines in `self` but not in `other`, in order (a linear merge walk).
    pub fn minus<'a>(&'a self, other: &CanonicalGraph) -> Vec<&'a str> {
        let mut out = Vec::new();
        let mut j = 0;
        for line in &self.lines {
            while j < other.lines.len() && other.lines[j] < *line {
                j += 1;
            }
            if j >= other.lines.len() || other.lines[j] != *line {
                out.push(line.as_str());
            }
        }
        out
    }
}

/// The canonical N-Triples line of one triple without blank nodes.
pub fn line_of(triple: &Triple) -> String {
    format!("{triple} .")
}

/// Replaces every blank node with a skolem IRI named by a hash of its
/// neighbourhood, refined a few rounds so that nested `[ ... ]` nodes are
/// told apart by what hangs below and above them.
fn skolemize(triples: Vec<Triple>, genid_prefix: &str) -> Vec<Triple> {
    const ROUNDS: usize = 4;
    let mut labels: HashMap<BlankNode, [u8; 32]> = HashMap::new();
    for t in &triples {
        for b in blanks_of(t) {
            labels.entry(b.clone()).or_insert([0; 32]);
        }
    }
    for _ in 0..ROUNDS {
        let mut signatures: HashMap<&BlankNode, Vec<String>> = HashMap::new();
        for t in &triples {
            let subject = term_sig(&t.subject.clone().into(), &labels);
            let object = term_sig(&t.object, &labels);
            if let NamedOrBlankNode::BlankNode(b) = &t.subject {
                if let Some((key, _)) = labels.get_key_value(b) {
                    signatures
                        .entry(key)
                        .or_default()
                        .push(format!("> {} {}", t.predicate, object));
                }
            }
            if let Term::BlankNode(b) = &t.object {
                if let Some((key, _)) = labels.get_key_value(b) {
                    signatures
                        .entry(key)
                        .or_default()
                        .push(format!("< {} {}", subject, t.predicate));
                }
            }
        }
        let next: HashMap<BlankNode, [u8; 32]> = signatures
            .into_iter()
            .map(|(b, mut sig)| {
                sig.sort_unstable();
                let mut h = Sha256::new();
                for s in &sig {
                    h.update(s.as_bytes());
                    h.update(b"\n");
                }
                (b.clone(), h.finalize().into())
            })
            .collect();
        labels = next;
    }
    let iri_of = |b: &BlankNode| -> NamedNode {
        let hash = labels.get(b).copied().unwrap_or([0; 32]);
        let hex: String = hash[..16].iter().map(|x| format!("{x:02x}")).collect();
        NamedNode::new_unchecked(format!("{genid_prefix}{hex}"))
    };
    triples
        .into_iter()
        .map(|t| {
            let subject = match t.subject {
                NamedOrBlankNode::BlankNode(b) => NamedOrBlankNode::NamedNode(iri_of(&b)),
                s => s,
            };
            let object = match t.object {
                Term::BlankNode(b) => Term::NamedNode(iri_of(&b)),
                o => o,
            };
            Triple::new(subject, t.predicate, object)
        })
        .collect()
}

fn blanks_of(t: &Triple) -> impl Iterator<Item = &BlankNode> {
    let s = match &t.subject {
        NamedOrBlankNode::BlankNode(b) => Some(b),
        _ => None,
    };
    let o = match &t.object {
        Term::BlankNode(b) => Some(b),
        _ => None,
    };
    s.into_iter().chain(o)
}

fn term_sig(term: &Term, labels: &HashMap<BlankNode, [u8; 32]>) -> String {
    match term {
        Term::BlankNode(b) => {
            let h = labels.get(b).copied().unwrap_or([0; 32]);
            let hex: String = h[..8].iter().map(|x| format!("{x:02x}")).collect();
            format!("_:{hex}")
        }
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rdf_input::{RdfSyntax, parse_triples};

    const GENID: &str = "https://kb.example.org/demo/.well-known/genid/";

    fn canon(ttl: &str) -> CanonicalGraph {
        let triples = parse_triples(ttl.as_bytes(), RdfSyntax::Turtle, None).expect("valid turtle");
        CanonicalGraph::from_triples(triples, GENID)
    }

    #[test]
    fn canonical_form_is_sorted_unique_and_blank_free() {
        let g = canon(
            "@prefix kb: <https://w3id.org/fleetkb#> .
             <http://x/b> kb:name \"b\" . <http://x/a> kb:name \"a\" . <http://x/a> kb:name \"a\" .
             <http://x/a> kb:parameter [ kb:name \"object\" ] .",
        );
        assert_eq!(g.len(), 4);
        assert!(g.lines().windows(2).all(|w| w[0] < w[1]));
        assert!(!g.to_ntriples().contains("_:"));
        assert!(g.to_ntriples().contains(GENID));
        assert!(g.to_ntriples().ends_with(".\n"));
    }

    #[test]
    fn the_same_blank_structure_gets_the_same_skolem_iri_every_time() {
        let ttl = "@prefix kb: <https://w3id.org/fleetkb#> .
            <http://x/put> kb:hasStep [ kb:order 1 ; kb:invokes <http://x/grasp> ] ,
                                      [ kb:order 2 ; kb:invokes <http://x/release> ] .";
        let first = canon(ttl);
        let reordered = canon(
            "@prefix kb: <https://w3id.org/fleetkb#> .
            <http://x/put> kb:hasStep [ kb:invokes <http://x/release> ; kb:order 2 ] .
            <http://x/put> kb:hasStep [ kb:invokes <http://x/grasp> ; kb:order 1 ] .",
        );
        assert_eq!(first, reordered);
        // Two distinct steps stay two distinct nodes.
        let steps: std::collections::BTreeSet<&str> = first
            .lines()
            .iter()
            .filter(|l| l.contains("hasStep"))
            .map(|l| l.rsplit_once(' ').map_or("", |x| x.0))
            .collect();
        assert_eq!(steps.len(), 2);
    }

    #[test]
    fn minus_walks_both_sorted_lists() {
        let a = canon("<http://x/a> <http://x/p> 1 , 2 , 3 .");
        let b = canon("<http://x/a> <http://x/p> 2 , 4 .");
        let only_a = a.minus(&b);
        assert_eq!(only_a.len(), 2);
        assert!(only_a.iter().all(|l| !b.contains_line(l)));
    }
}
