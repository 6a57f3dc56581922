//! Reasoning on the real ontologies in `../shared/data/ontologies/`: ORO
//! (common sense and 2.5.0), SOMA (core and HOME) and DUL together with the bundled
//! ontology. The closure must terminate and hold what a person expects.

use fleetkb_core::ontology::Ontology;
use fleetkb_core::rdf_input::{RdfSyntax, parse_triples};
use fleetkb_core::reason::Reasoner;
use oxigraph::model::Triple;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data/ontologies");
const FILES: [&str; 5] = [
    "oro/commonsense.oro.owl",
    "oro/oro-2.5.0.owl",
    "soma/SOMA.owl",
    "soma/SOMA-HOME.owl",
    "soma/DUL.owl",
];

fn real_tbox() -> Vec<Triple> {
    let mut tbox = Ontology::bundled().triples().to_vec();
    for f in FILES {
        let path = format!("{DATA}/{f}");
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        tbox.extend(
            parse_triples(&bytes, RdfSyntax::RdfXml, None)
                .unwrap_or_else(|e| panic!("{path}: {e}")),
        );
    }
    tbox
}

fn data(ttl: &str) -> Vec<Triple> {
    let doc = format!(
        "@prefix kb: <https://w3id.org/fleetkb#> .
         @prefix soma: <http://www.ease-crc.org/ont/SOMA.owl#> .
         @prefix ex: <http://x/> .
         {ttl}"
    );
    parse_triples(doc.as_bytes(), RdfSyntax::Turtle, None).expect("valid Turtle")
}

fn has(triples: &[Triple], s: &str, p: &str, o: &str) -> bool {
    triples.iter().any(|t| {
        t.subject.to_string() == s && t.predicate.as_str() == p && t.object.to_string() == o
    })
}

const TYPE: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";
const SUB_CLASS_OF: &str = "http://www.w3.org/2000/01/rdf-schema#subClassOf";

#[test]
fn closure_of_oro_soma_and_dul_with_the_bundled_ontology() {
    let tbox = real_tbox();
    let reasoner = Reasoner::new(tbox.clone());
    let inference = reasoner.infer(&data(
        "ex:rosiesMug a kb:Mug .
         ex:cup1 a soma:Cup .
         ex:tom a kb:Human ; kb:looksAt ex:rosiesMug ; kb:pointsAt ex:rosiesMug .
         ex:tape kb:isIn ex:box .",
    ));
    let t = &inference.triples;
    assert!(t.len() > 1000, "a real closure is large: {}", t.len());

    // A Mug is an Artifact, in our terms and in ORO's.
    for class in [
        "<https://w3id.org/fleetkb#Artifact>",
        "<https://w3id.org/fleetkb#Tableware>",
        "<http://kb.openrobots.org#Tableware>",
        "<http://kb.openrobots.org#Artifact>",
    ] {
        assert!(
            has(t, "<http://x/rosiesMug>", TYPE, class),
            "rosiesMug a {class}"
        );
        assert!(
            has(t, "<https://w3id.org/fleetkb#Mug>", SUB_CLASS_OF, class),
            "Mug ⊑ {class}"
        );
    }
    // SOMA's cup is a DUL physical object.
    assert!(has(
        t,
        "<http://x/cup1>",
        TYPE,
        "<http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#PhysicalObject>"
    ));
    // The agent focuses on the mug; ORO's inverse isFocusOf holds too.
    assert!(has(
        t,
        "<http://x/tom>",
        "https://w3id.org/fleetkb#focusesOn",
        "<http://x/rosiesMug>"
    ));
    assert!(has(
        t,
        "<http://x/rosiesMug>",
        "http://kb.openrobots.org#isFocusOf",
        "<http://x/tom>"
    ));
    assert!(has(
        t,
        "<http://x/box>",
        "https://w3id.org/fleetkb#contains",
        "<http://x/tape>"
    ));

    // Only new triples, and the same result on a second run.
    let asserted: std::collections::HashSet<&Triple> = tbox.iter().collect();
    assert!(t.iter().all(|x| !asserted.contains(x)));
    let again = reasoner.infer(&data(
        "ex:rosiesMug a kb:Mug .
         ex:cup1 a soma:Cup .
         ex:tom a kb:Human ; kb:looksAt ex:rosiesMug ; kb:pointsAt ex:rosiesMug .
         ex:tape kb:isIn ex:box .",
    ));
    assert_eq!(&again.triples, t);
}
