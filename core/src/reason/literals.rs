//! Triples whose literal value OWL 2 RL would make the subject of a
//! conclusion: `x p "v"` where `p` (or a property above it) has an
//! `rdfs:range` (`prp-rng`: `"v" a C`), an inverse (`prp-inv`: `"v" q x`),
//! is symmetric (`prp-symp`) or is `owl:sameAs` (`eq-sym`). RDF cannot state
//! anything about a literal, so `reasonable` drops each such conclusion
//! (logging one `ERROR ... Cannot have literal as subject` per triple and
//! pass, naming nothing); the binaries silence that log and report these
//! causes instead, once per item, naming it.
//!
//! The one thing to know: this names causes, it does not re-derive what
//! `reasonable` dropped (one cause can drop several conclusions: a class and
//! its superclasses). A datatype range (`xsd:string`, `rdfs:Literal`, a
//! declared `rdfs:Datatype`) on a literal is correct OWL and loses nothing
//! a query could ask; every other cause is a literal where the ontology
//! expects a resource.

use crate::vocab::{owl, rdf, rdfs};
use oxigraph::model::{NamedNode, NamedOrBlankNode, Term, Triple};
use std::collections::{BTreeMap, BTreeSet, HashSet};

const OWL_SAME_AS: &str = "http://www.w3.org/2002/07/owl#sameAs";
const OWL_EQUIVALENT_PROPERTY: &str = "http://www.w3.org/2002/07/owl#equivalentProperty";
const RDFS_DATATYPE: &str = "http://www.w3.org/2000/01/rdf-schema#Datatype";
const RDFS_LITERAL: &str = "http://www.w3.org/2000/01/rdf-schema#Literal";

/// Why a literal would become a subject.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LiteralCause {
    /// A datatype range: correct, nothing lost.
    DatatypeRange,
    /// A class range: a literal where a resource is expected.
    ClassRange,
    /// An inverse property.
    Inverse,
    /// A symmetric property.
    Symmetric,
    /// `owl:sameAs` with a literal.
    SameAs,
}

impl LiteralCause {
    /// Whether the ontology or data is wrong (a literal where a resource
    /// is expected), rather than a datatype range doing its job.
    pub fn is_misuse(self) -> bool {
        self != LiteralCause::DatatypeRange
    }

    /// The OWL construct, for messages.
    pub fn name(self) -> &'static str {
        match self {
            LiteralCause::DatatypeRange => "a datatype rdfs:range",
            LiteralCause::ClassRange => "a class rdfs:range",
            LiteralCause::Inverse => "owl:inverseOf",
            LiteralCause::Symmetric => "owl:SymmetricProperty",
            LiteralCause::SameAs => "owl:sameAs",
        }
    }
}

/// One triple of the input whose literal object the reasoner cannot use
/// as a subject.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiteralSubject {
    /// Which of the slices passed in holds the triple, and where.
    pub part: usize,
    pub index: usize,
    /// Its predicate.
    pub property: NamedNode,
    /// The strongest cause (a misuse before a datatype range).
    pub cause: LiteralCause,
}

/// The triples of `parts` (the ontology and the data, say, reasoned over
/// together) whose literal object OWL 2 RL would turn into a subject.
pub fn literal_subjects<'a>(parts: &[&'a [Triple]]) -> Vec<LiteralSubject> {
    let all = || parts.iter().flat_map(|p| p.iter());
    let mut up: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    let mut ranges: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    let mut datatypes: HashSet<&str> = HashSet::new();
    let mut special: BTreeMap<&str, LiteralCause> = BTreeMap::new();
    special.insert(OWL_SAME_AS, LiteralCause::SameAs);
    for t in all() {
        let (NamedOrBlankNode::NamedNode(s), Term::NamedNode(o)) = (&t.subject, &t.object) else {
            continue;
        };
        let (s, o) = (s.as_str(), o.as_str());
        match t.predicate.as_str() {
            rdfs::SUB_PROPERTY_OF => {
                up.entry(s).or_default().insert(o);
            }
            OWL_EQUIVALENT_PROPERTY => {
                up.entry(s).or_default().insert(o);
                up.entry(o).or_default().insert(s);
            }
            rdfs::RANGE => ranges.entry(s).or_default().push(o),
            owl::INVERSE_OF => {
                special.entry(s).or_insert(LiteralCause::Inverse);
                special.entry(o).or_insert(LiteralCause::Inverse);
            }
            rdf::TYPE if o == owl::SYMMETRIC_PROPERTY => {
                special.insert(s, LiteralCause::Symmetric);
            }
            rdf::TYPE if o == RDFS_DATATYPE => {
                datatypes.insert(s);
            }
            _ => {}
        }
    }
    let is_datatype = |c: &str| {
        c.starts_with(crate::vocab::xsd::NS)
            || c.starts_with(rdf::NS)
            || c == RDFS_LITERAL
            || datatypes.contains(c)
    };
    // The strongest cause per property, through its superproperties.
    let mut memo: BTreeMap<&str, Option<LiteralCause>> = BTreeMap::new();
    let mut cause_of = |p: &'a str| -> Option<LiteralCause> {
        if let Some(c) = memo.get(p) {
            return *c;
        }
        let mut seen: BTreeSet<&str> = BTreeSet::new();
        let mut stack = vec![p];
        let mut best: Option<LiteralCause> = None;
        while let Some(q) = stack.pop() {
            if !seen.insert(q) {
                continue;
            }
            let mut here: Vec<LiteralCause> = special.get(q).copied().into_iter().collect();
            here.extend(ranges.get(q).into_iter().flatten().map(|c| {
                if is_datatype(c) {
                    LiteralCause::DatatypeRange
                } else {
                    LiteralCause::ClassRange
                }
            }));
            best = here.into_iter().chain(best).max();
            stack.extend(up.get(q).into_iter().flatten().copied());
        }
        memo.insert(p, best);
        best
    };
    let mut out = Vec::new();
    for (part, triples) in parts.iter().enumerate() {
        for (index, t) in triples.iter().enumerate() {
            if !matches!(t.object, Term::Literal(_)) {
                continue;
            }
            if let Some(cause) = cause_of(t.predicate.as_str()) {
                out.push(LiteralSubject {
                    part,
                    index,
                    property: t.predicate.clone(),
                    cause,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rdf_input::{RdfSyntax, parse_triples};

    fn ttl(text: &str) -> Vec<Triple> {
        let doc = format!(
            "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
             @prefix owl: <http://www.w3.org/2002/07/owl#> .
             @prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
             @prefix : <http://x/> .
             {text}"
        );
        parse_triples(doc.as_bytes(), RdfSyntax::Turtle, None).expect("valid Turtle")
    }

    #[test]
    fn names_each_literal_the_closure_would_make_a_subject_and_why() {
        let schema = ttl(":symbol rdfs:range xsd:string .
             :label2 rdfs:subPropertyOf :symbol .
             :near a owl:SymmetricProperty .
             :holds owl:inverseOf :heldBy .
             :owner rdfs:range :Agent .");
        let data = ttl(
            ":a :symbol \"<\" ; :label2 \"x\" ; :near \"n\" ; :heldBy \"h\" ;
                :owner \"bob\" ; :plain \"untouched\" ; :near :b .",
        );
        let found = literal_subjects(&[&schema, &data]);
        let mut causes: Vec<(String, LiteralCause)> = found
            .iter()
            .map(|f| {
                assert_eq!(f.part, 1, "only the data holds literals");
                (f.property.as_str().to_owned(), f.cause)
            })
            .collect();
        causes.sort();
        assert_eq!(
            causes,
            [
                ("http://x/heldBy".to_owned(), LiteralCause::Inverse),
                ("http://x/label2".to_owned(), LiteralCause::DatatypeRange),
                ("http://x/near".to_owned(), LiteralCause::Symmetric),
                ("http://x/owner".to_owned(), LiteralCause::ClassRange),
                ("http://x/symbol".to_owned(), LiteralCause::DatatypeRange),
            ]
        );
        assert!(!LiteralCause::DatatypeRange.is_misuse());
        assert!(LiteralCause::ClassRange.is_misuse());
    }
}
