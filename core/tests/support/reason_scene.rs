//! The reasoning workload shared by `tests/reason_fast.rs` and
//! `benches/reason.rs`: the bundled ontology with ORO and SOMA/DUL, and a
//! generated scene of common-sense objects, so the benchmark measures
//! exactly what the test checks.

#![allow(dead_code)]

use fleetkb_core::ontology::Ontology;
use fleetkb_core::rdf_input::{RdfSyntax, parse_triples};
use oxigraph::model::{Literal, NamedNode, Triple};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data/ontologies");
const FILES: [&str; 5] = [
    "oro/commonsense.oro.owl",
    "oro/oro-2.5.0.owl",
    "soma/SOMA.owl",
    "soma/SOMA-HOME.owl",
    "soma/DUL.owl",
];
const KB: &str = "https://w3id.org/fleetkb#";
pub const EX: &str = "http://example.org/scene/";
const TYPE: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";

pub fn iri(s: String) -> NamedNode {
    NamedNode::new(s).expect("generated IRIs are valid")
}

/// The bundled ontology plus ORO and SOMA/DUL from `../shared/data`.
pub fn real_tbox() -> Vec<Triple> {
    let mut out = Ontology::bundled().triples().to_vec();
    for f in FILES {
        let path = format!("{DATA}/{f}");
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        out.extend(parse_triples(&bytes, RdfSyntax::RdfXml, None).expect("ontology parses"));
    }
    out
}

/// A scene of `n` objects of common-sense classes on tables, next to each
/// other, with people looking and pointing at some of them.
pub fn scene(n: usize) -> Vec<Triple> {
    const CLASSES: [&str; 8] = [
        "Mug",
        "Banana",
        "VideoTape",
        "Box",
        "Cup",
        "Bottle",
        "Can",
        "Book",
    ];
    let ty = iri(TYPE.to_owned());
    let kb = |l: &str| iri(format!("{KB}{l}"));
    let mut out = Vec::with_capacity(n * 4);
    let tables = n / 50 + 1;
    for t in 0..tables {
        out.push(Triple::new(
            iri(format!("{EX}table{t}")),
            ty.clone(),
            kb("Table"),
        ));
    }
    for i in 0..n {
        let o = iri(format!("{EX}obj{i}"));
        out.push(Triple::new(
            o.clone(),
            ty.clone(),
            kb(CLASSES[i % CLASSES.len()]),
        ));
        out.push(Triple::new(
            o.clone(),
            kb("isOn"),
            iri(format!("{EX}table{}", i % tables)),
        ));
        if i > 0 {
            out.push(Triple::new(
                o.clone(),
                kb("isNextTo"),
                iri(format!("{EX}obj{}", i - 1)),
            ));
        }
        if i % 10 == 0 {
            let h = iri(format!("{EX}human{}", i / 10));
            out.push(Triple::new(h.clone(), ty.clone(), kb("Human")));
            out.push(Triple::new(h.clone(), kb("looksAt"), o.clone()));
            out.push(Triple::new(h.clone(), kb("pointsAt"), o.clone()));
            out.push(Triple::new(o.clone(), kb("isVisible"), Literal::from(true)));
        }
    }
    out
}
