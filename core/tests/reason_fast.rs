//! The reasoner's fast path (instance data over the compiled ontology)
//! against the full `reasonable` pass: the same inferred triples and the
//! same diagnostics, on the bundled ontology and on an upper-ontology
//! fragment written here in DUL's style, on generated scenes and on data
//! touching every class and property of the ontology; and the incremental
//! materialization against reasoning from scratch. The same comparison on
//! the real ORO + SOMA + DUL is in the conformance suite
//! (`testsuite/tests/reason_ontologies.rs`).

use fleetkb_core::rdf_input::{RdfSyntax, parse_triples};
use fleetkb_core::reason::Reasoner;
use oxigraph::model::Triple;
use std::collections::HashSet;

mod support {
    pub mod reason_scene;
}
use support::reason_scene::{check, everything, scene};

fn turtle(ttl: &str) -> Vec<Triple> {
    let doc = format!(
        "@prefix kb: <https://w3id.org/fleetkb#> .
         @prefix oro: <http://kb.openrobots.org#> .
         @prefix owl: <http://www.w3.org/2002/07/owl#> .
         @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
         @prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
         @prefix ex: <http://x/> .
         {ttl}"
    );
    parse_triples(doc.as_bytes(), RdfSyntax::Turtle, None).expect("valid Turtle")
}

#[test]
fn the_fast_path_agrees_with_the_full_pass_on_the_bundled_ontology() {
    let reasoner = Reasoner::bundled();
    let cases = [
        ("no data", ""),
        (
            "moving to London (seed 001)",
            "ex:table a kb:Table . ex:tom a kb:Human . ex:jerry a kb:Human .
             ex:cardBoardBox a kb:Cardboardbox . ex:toolbox a kb:Toolbox .
             ex:videoTape1 a kb:VideoTape ; rdfs:label \"Lord of the Robots\" .
             ex:cardBoardBox kb:isOn ex:table . ex:toolbox kb:isOn ex:table .
             ex:toolbox kb:isNextTo ex:videoTape1 . ex:videoTape1 kb:isOn ex:table .
             ex:videoTape2 kb:isIn ex:cardBoardBox .
             ex:tom kb:looksAt ex:videoTape1 ; kb:pointsAt ex:videoTape1 .",
        ),
        (
            "a functional property with two values",
            "ex:cup kb:isOn ex:table , ex:shelf . ex:table a kb:Table . ex:shelf a kb:Shelf .",
        ),
        (
            "disjoint relative locations",
            "ex:cup kb:isNear ex:tom ; kb:isFar ex:tom ; kb:isLeftOf ex:tom . ex:tom a kb:Human .",
        ),
        (
            "literals: ill-formed integers, range clashes",
            "ex:s1 kb:order \"x\"^^xsd:integer . ex:s2 kb:order \"3\" . ex:s3 kb:order ex:three .
             ex:s4 kb:order 4 .",
        ),
        (
            "data that restates inferred triples",
            "ex:m a kb:Mug , kb:Artifact . kb:Mug rdfs:label \"mug\"@en .",
        ),
    ];
    for (what, ttl) in cases {
        check(what, reasoner, &turtle(ttl));
    }
    check("generated scene", reasoner, &scene(300));
    check(
        "every class and property",
        reasoner,
        &everything(reasoner.tbox(), 3, 40, 7),
    );
}

/// An upper-ontology fragment in the style of DUL and SOMA, written here
/// and tied to the bundled ontology: a symmetric, transitive super-property
/// that ordinary relations fall under (DUL's `associatedWith`), inverses,
/// a class defined by a restriction, disjoint top classes and domains and
/// ranges that random data breaks.
const UPPER: &str = "@prefix dul: <http://example.org/dul#> .
    kb:Artifact owl:equivalentClass dul:PhysicalArtifact .
    dul:PhysicalArtifact rdfs:subClassOf dul:PhysicalObject .
    dul:PhysicalObject rdfs:subClassOf dul:Object .
    dul:Object rdfs:subClassOf dul:Entity .
    dul:Event rdfs:subClassOf dul:Entity .
    dul:Quality rdfs:subClassOf dul:Entity .
    dul:Object owl:disjointWith dul:Event , dul:Quality .
    dul:Event owl:disjointWith dul:Quality .
    kb:Human rdfs:subClassOf dul:PhysicalAgent .
    dul:PhysicalAgent rdfs:subClassOf dul:Agent , dul:PhysicalObject .
    dul:associatedWith a owl:ObjectProperty , owl:SymmetricProperty , owl:TransitiveProperty .
    dul:hasLocation a owl:ObjectProperty ; rdfs:subPropertyOf dul:associatedWith ;
        owl:inverseOf dul:isLocationOf .
    kb:isOn rdfs:subPropertyOf dul:hasLocation .
    dul:hasPart a owl:ObjectProperty , owl:TransitiveProperty ; owl:inverseOf dul:isPartOf .
    dul:hasParticipant a owl:ObjectProperty ; rdfs:domain dul:Event ; rdfs:range dul:Object .
    dul:hasQuality a owl:ObjectProperty ; rdfs:domain dul:Entity ; rdfs:range dul:Quality .
    dul:hasDataValue a owl:DatatypeProperty ; rdfs:range xsd:integer .
    dul:Container owl:equivalentClass [ a owl:Restriction ;
        owl:onProperty kb:contains ; owl:someValuesFrom dul:PhysicalObject ] .";

#[test]
fn the_fast_path_agrees_with_the_full_pass_on_an_upper_ontology_fragment() {
    let mut tbox = Reasoner::bundled().tbox().to_vec();
    tbox.extend(turtle(UPPER));
    let reasoner = Reasoner::new(tbox.clone());
    let inference = check("scene of 300 objects", &reasoner, &scene(300));
    let has = |s: &str, p: &str, o: &str| {
        inference.triples.iter().any(|t| {
            t.subject.to_string() == s && t.predicate.as_str() == p && t.object.to_string() == o
        })
    };
    // obj0 is a Mug, so a DUL physical object; obj0 and obj7 are on the
    // same table (300 objects on 7 tables), so associated both ways.
    assert!(has(
        "<http://example.org/scene/obj0>",
        "http://www.w3.org/1999/02/22-rdf-syntax-ns#type",
        "<http://example.org/dul#PhysicalObject>"
    ));
    for (a, b) in [("obj0", "obj7"), ("obj7", "obj0")] {
        assert!(has(
            &format!("<http://example.org/scene/{a}>"),
            "http://example.org/dul#associatedWith",
            &format!("<http://example.org/scene/{b}>"),
        ));
    }
    for seed in [1, 2] {
        let data = everything(&tbox, 3, 60, seed);
        let inference = check(
            &format!("every class and property, seed {seed}"),
            &reasoner,
            &data,
        );
        assert!(
            !inference.diagnostics.is_empty(),
            "random data breaks some disjointness"
        );
    }
}

#[test]
fn data_that_changes_the_ontology_takes_the_full_pass() {
    let reasoner = Reasoner::bundled();
    for (what, ttl) in [
        (
            "a subclass axiom",
            "ex:Teapot rdfs:subClassOf kb:Cup . ex:t a ex:Teapot .",
        ),
        (
            "a subproperty axiom",
            "ex:holds rdfs:subPropertyOf kb:contains . ex:b ex:holds ex:c .",
        ),
        (
            "a transitive property",
            "ex:p a owl:TransitiveProperty . ex:a ex:p ex:b . ex:b ex:p ex:c .",
        ),
        ("owl:sameAs", "ex:a owl:sameAs ex:b . ex:a a kb:Mug ."),
        (
            "a conjunction rule",
            "ex:grabs kb:propertyConjunctionOf kb:looksAt , kb:reaches .",
        ),
        (
            "a functional declaration",
            "ex:p a owl:FunctionalProperty . ex:a ex:p ex:b , ex:c .",
        ),
    ] {
        let data = turtle(ttl);
        assert!(reasoner.infer_fast(&data).is_none(), "{what}");
        assert_eq!(reasoner.infer(&data), reasoner.infer_full(&data), "{what}");
    }
}

#[test]
fn adding_facts_one_by_one_gives_what_reasoning_from_scratch_gives() {
    let reasoner = Reasoner::bundled();
    let all = scene(120);
    let (first, rest) = all.split_at(60);
    let mut m = reasoner.materialize(first);
    assert!(m.is_incremental());
    let mut seen: HashSet<Triple> = m.inference().triples.into_iter().collect();
    for (i, t) in rest.iter().enumerate() {
        let delta = m.add(std::slice::from_ref(t));
        assert!(!delta.recomputed);
        for x in &delta.inferred {
            assert!(seen.insert(x.clone()), "{x} reported twice");
        }
        for x in &delta.now_asserted {
            assert!(seen.remove(x), "{x} was not inferred before");
        }
        if i % 20 == 0 {
            let now = m.inference();
            assert_eq!(
                now,
                reasoner.infer(&all[..61 + i]),
                "after {} facts",
                61 + i
            );
            assert_eq!(seen, now.triples.iter().cloned().collect(), "deltas add up");
        }
    }
    let end = m.inference();
    assert_eq!(end, reasoner.infer_full(&all));
    assert_eq!(seen, end.triples.into_iter().collect::<HashSet<_>>());

    // A fact that was inferred becomes asserted; a second value of a
    // functional property is reported with both values.
    let delta = m.add(&turtle(
        "<http://example.org/scene/obj1> kb:isNextTo <http://example.org/scene/obj2> .
         <http://example.org/scene/obj1> kb:isOn <http://example.org/scene/table9> .",
    ));
    assert_eq!(delta.now_asserted.len(), 1, "{:?}", delta.now_asserted);
    assert_eq!(delta.diagnostics.len(), 1, "{:?}", delta.diagnostics);
    assert!(delta.diagnostics[0].message.contains("has 2 values"));

    // Adding schema compiles it with the ontology, and stays incremental.
    let schema = turtle("ex:Teapot rdfs:subClassOf kb:Cup . ex:t a ex:Teapot .");
    let delta = m.add(&schema);
    assert!(delta.recomputed && m.is_incremental());
    assert!(
        delta
            .inferred
            .iter()
            .any(|t| t.to_string().contains("<http://x/t> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <https://w3id.org/fleetkb#Tableware>"))
    );
}

/// The rule table, one case per rule: (rule, ontology, instance data).
/// Each case must infer something or report something.
const RULE_CASES: [(&str, &str, &str); 14] = [
        (
            "cls-hv1, cls-hv2",
            "ex:Red owl:onProperty ex:colour ; owl:hasValue ex:red .",
            "ex:a a ex:Red . ex:b ex:colour ex:red .",
        ),
        (
            "cls-avf",
            "ex:Crate owl:onProperty ex:holds ; owl:allValuesFrom ex:Toy .",
            "ex:c a ex:Crate ; ex:holds ex:t1 . ex:d ex:holds ex:t2 . ex:d a ex:Crate .",
        ),
        (
            "cls-svf1, cls-svf2",
            "ex:Parent owl:onProperty ex:hasChild ; owl:someValuesFrom ex:Person .
             ex:HasAny owl:onProperty ex:owns ; owl:someValuesFrom owl:Thing .",
            "ex:p ex:hasChild ex:k . ex:k a ex:Person . ex:q ex:owns ex:x .",
        ),
        (
            "cls-int1, cls-int2",
            "ex:RedMug owl:intersectionOf ( ex:Mug ex:RedThing ) .",
            "ex:m a ex:Mug , ex:RedThing . ex:n a ex:RedMug .",
        ),
        (
            "cls-uni",
            "ex:Dish owl:unionOf ( ex:Plate ex:Bowl ) .",
            "ex:p a ex:Plate . ex:b a ex:Bowl .",
        ),
        (
            "restrictions through equivalence and subclass",
            "ex:Holder owl:equivalentClass [ owl:onProperty ex:holds ; owl:someValuesFrom ex:Toy ] .
             ex:Holder rdfs:subClassOf ex:Container .",
            "ex:box ex:holds ex:ball . ex:ball a ex:Toy .",
        ),
        (
            "prp-dom, prp-rng, prp-inv, prp-symp, prp-trp, prp-spo1, prp-eqp",
            "ex:isIn rdfs:domain ex:Thing ; rdfs:range ex:Place ; owl:inverseOf ex:contains ;
               rdfs:subPropertyOf ex:isAt .
             ex:isAt a owl:TransitiveProperty . ex:near a owl:SymmetricProperty .
             ex:isAt owl:equivalentProperty ex:locatedAt .",
            "ex:a ex:isIn ex:b . ex:b ex:isIn ex:c . ex:c ex:isAt ex:d . ex:a ex:near ex:z .",
        ),
        (
            "cax-dw, cls-nothing2",
            "ex:Cat owl:disjointWith ex:Dog . ex:Ghost rdfs:subClassOf owl:Nothing .",
            "ex:x a ex:Cat , ex:Dog . ex:g a ex:Ghost .",
        ),
        (
            "prp-pdw, prp-irp, prp-asyp",
            "ex:left owl:propertyDisjointWith ex:right . ex:parentOf a owl:IrreflexiveProperty .
             ex:above a owl:AsymmetricProperty .",
            "ex:a ex:left ex:b ; ex:right ex:b . ex:p ex:parentOf ex:p .
             ex:u ex:above ex:v . ex:v ex:above ex:u .",
        ),
        (
            "functional and inverse functional properties",
            "ex:isOn a owl:FunctionalProperty . ex:serial a owl:InverseFunctionalProperty .",
            "ex:cup ex:isOn ex:t1 , ex:t2 . ex:r1 ex:serial \"42\" . ex:r2 ex:serial \"42\" .",
        ),
        (
            "datatype ranges and ill-formed literals",
            "ex:count rdfs:range xsd:integer . ex:word rdfs:range xsd:string .
             ex:tag rdfs:range rdf:langString . ex:when rdfs:range xsd:dateTime .",
            "ex:a ex:count 3 , \"x\"^^xsd:integer , \"4\"^^xsd:int , ex:node ; ex:word \"w\" , \"w\"@en ;
               ex:tag \"t\"@fr , \"t\" ; ex:when ex:noon . ex:b ex:size \"1.5\"^^xsd:int .",
        ),
        (
            "conjunction rules through subproperties and inverses",
            "ex:focus kb:propertyConjunctionOf ex:looks , ex:points . ex:stares rdfs:subPropertyOf ex:looks .
             ex:pointedBy owl:inverseOf ex:points .",
            "ex:tom ex:stares ex:cup . ex:cup ex:pointedBy ex:tom .",
        ),
        (
            "schema in the data: a subclass, an inverse, a transitive property",
            "ex:Mug rdfs:subClassOf ex:Cup .",
            "ex:Mug rdfs:subClassOf ex:Tableware . ex:m1 a ex:Mug . ex:holds owl:inverseOf ex:heldBy .
             ex:r ex:holds ex:m1 . ex:isAt a owl:TransitiveProperty . ex:a ex:isAt ex:b . ex:b ex:isAt ex:c .",
        ),
        (
            "kb:dependsOn is not closed (queries use kb:dependsOn+)",
            "kb:dependsOn a owl:TransitiveProperty ; rdfs:domain kb:Step .",
            "ex:s3 kb:dependsOn ex:s2 . ex:s2 kb:dependsOn ex:s1 .",
        ),
    ];

fn rule_reasoner(tbox: &str) -> Reasoner {
    Reasoner::new(turtle(&format!(
        "@prefix rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#> . {tbox}"
    )))
}

#[test]
fn each_compiled_rule_agrees_with_the_full_pass() {
    // Both paths must agree on every rule.
    for (rule, tbox, data) in RULE_CASES {
        let reasoner = rule_reasoner(tbox);
        let data = turtle(data);
        let alone = reasoner.infer_full(&[]);
        let inference = match reasoner.infer_fast(&data) {
            Some(_) => check(rule, &reasoner, &data),
            None => {
                // Schema in the data: compiled with the ontology.
                let inference = reasoner.infer(&data);
                assert_eq!(inference, reasoner.infer_full(&data), "{rule}");
                inference
            }
        };
        assert!(
            inference.triples.len() > alone.triples.len()
                || inference.diagnostics.len() > alone.diagnostics.len(),
            "{rule}: the data entails something"
        );
    }
}

/// The rule table, incrementally: for every rule and every fact of its
/// case, adding the fact to the rest gives what reasoning over all of it
/// from scratch gives, and removing it again gives back the closure
/// (triples and diagnostics) from before, exactly. What one step changed
/// is what the deltas say.
#[test]
fn adding_then_removing_a_fact_gives_back_the_closure_for_every_rule() {
    for (rule, tbox, data) in RULE_CASES {
        let reasoner = rule_reasoner(tbox);
        let data = turtle(data);
        let all = reasoner.infer_full(&data);
        for (i, fact) in data.iter().enumerate() {
            let mut rest = data.clone();
            rest.remove(i);
            let without = reasoner.infer_full(&rest);
            let mut m = reasoner.materialize(&rest);
            assert_eq!(m.inference(), without, "{rule}: without {fact}");
            streamed_is_listed(&m, rule);
            let added = m.add(std::slice::from_ref(fact));
            assert_eq!(m.inference(), all, "{rule}: after adding {fact}");
            check_delta(&without, &all, &added, rule, fact);
            streamed_is_listed(&m, rule);
            let removed = m.remove(std::slice::from_ref(fact));
            assert_eq!(m.inference(), without, "{rule}: after removing {fact}");
            check_delta(&all, &without, &removed, rule, fact);
            streamed_is_listed(&m, rule);
            assert!(m.is_incremental(), "{rule}: stays incremental");
        }
    }
}

/// `for_each_inferred` streams exactly what `inference` lists, once each
/// (the hub writes a full pass's result from it).
fn streamed_is_listed(m: &fleetkb_core::reason::Materialization, rule: &str) {
    let mut streamed = Vec::new();
    m.for_each_inferred(|t| streamed.push(t.to_string()));
    streamed.sort();
    let mut listed: Vec<String> = m
        .inference()
        .triples
        .iter()
        .map(ToString::to_string)
        .collect();
    listed.sort();
    assert_eq!(streamed, listed, "{rule}: streamed inference");
    assert_eq!(
        m.diagnostics(),
        m.inference().diagnostics,
        "{rule}: diagnostics"
    );
}

/// The delta of one step is the difference between the two inferences.
fn check_delta(
    before: &fleetkb_core::reason::Inference,
    after: &fleetkb_core::reason::Inference,
    delta: &fleetkb_core::reason::Delta,
    rule: &str,
    fact: &Triple,
) {
    let old: HashSet<&Triple> = before.triples.iter().collect();
    let new: HashSet<&Triple> = after.triples.iter().collect();
    let gained: HashSet<&Triple> = new.difference(&old).copied().collect();
    let lost: HashSet<&Triple> = old.difference(&new).copied().collect();
    let said_gained: HashSet<&Triple> = delta.inferred.iter().collect();
    let said_lost: HashSet<&Triple> = delta.lost.iter().chain(&delta.now_asserted).collect();
    assert_eq!(said_gained, gained, "{rule}: gained with {fact}");
    assert_eq!(said_lost, lost, "{rule}: lost with {fact}");
    for d in &delta.diagnostics {
        assert!(after.diagnostics.contains(d), "{rule}: {d} is reported");
    }
    for d in &delta.resolved {
        assert!(!after.diagnostics.contains(d), "{rule}: {d} is resolved");
    }
}
