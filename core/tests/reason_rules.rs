//! Reasoning on small hand-checked graphs: one case per entailment robots
//! rely on, each stating triples that must and must not be inferred.

use fleetkb_core::rdf_input::{RdfSyntax, parse_triples};
use fleetkb_core::reason::{Reasoner, infer};
use oxigraph::model::Triple;

const PREFIXES: &str = "@prefix kb: <https://w3id.org/fleetkb#> .
@prefix oro: <http://kb.openrobots.org#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix ex: <http://x/> .
";

fn triples(ttl: &str) -> Vec<Triple> {
    parse_triples(
        format!("{PREFIXES}{ttl}").as_bytes(),
        RdfSyntax::Turtle,
        None,
    )
    .expect("valid Turtle")
}

/// N-Triples lines of `triples`, for comparing with expectations.
fn lines(ts: &[Triple]) -> Vec<String> {
    ts.iter().map(|t| format!("{t} .")).collect()
}

/// Expected triples written in Turtle, as N-Triples lines.
fn expect(ttl: &str) -> Vec<String> {
    lines(&triples(ttl))
}

/// The one check: reasoning over `input` infers every triple of `must` and
/// none of `must_not`.
fn check(input: &str, must: &str, must_not: &str) {
    let inferred = lines(&infer(&triples(input)));
    for t in expect(must) {
        assert!(
            inferred.contains(&t),
            "missing {t}\ninferred:\n{}",
            inferred.join("\n")
        );
    }
    for t in expect(must_not) {
        assert!(!inferred.contains(&t), "unexpected {t}");
    }
}

#[test]
fn each_entailment_on_a_small_graph() {
    // (what, input, must be inferred, must not be inferred)
    let cases = [
        (
            "subclass chain and type inheritance",
            "ex:Mug rdfs:subClassOf ex:Tableware . ex:Tableware rdfs:subClassOf ex:Artifact . ex:m a ex:Mug .",
            "ex:m a ex:Tableware , ex:Artifact . ex:Mug rdfs:subClassOf ex:Artifact .",
            "ex:Artifact rdfs:subClassOf ex:Mug . ex:m a owl:Thing .",
        ),
        (
            "subproperty chain",
            "ex:isOn rdfs:subPropertyOf ex:isAt . ex:isAt rdfs:subPropertyOf ex:near . ex:cup ex:isOn ex:table .",
            "ex:cup ex:isAt ex:table . ex:cup ex:near ex:table . ex:isOn rdfs:subPropertyOf ex:near .",
            "ex:table ex:isOn ex:cup .",
        ),
        (
            "domain and range",
            "ex:looksAt rdfs:domain ex:Agent ; rdfs:range ex:Thing . ex:tom ex:looksAt ex:cup .",
            "ex:tom a ex:Agent . ex:cup a ex:Thing .",
            "ex:cup a ex:Agent . ex:tom a ex:Thing .",
        ),
        (
            "equivalent classes both ways (seed 000: prepare a glass is like serve water)",
            "ex:PrepareAGlass owl:equivalentClass ex:ServeWater . ex:r1 a ex:PrepareAGlass . ex:r2 a ex:ServeWater .",
            "ex:r1 a ex:ServeWater . ex:r2 a ex:PrepareAGlass .",
            "",
        ),
        (
            "inverse properties",
            "ex:isIn owl:inverseOf ex:contains . ex:tape ex:isIn ex:box . ex:crate ex:contains ex:toy .",
            "ex:box ex:contains ex:tape . ex:toy ex:isIn ex:crate .",
            "ex:tape ex:contains ex:box .",
        ),
        (
            "symmetric property",
            "ex:isNextTo a owl:SymmetricProperty . ex:toolbox ex:isNextTo ex:videoTape1 .",
            "ex:videoTape1 ex:isNextTo ex:toolbox .",
            "ex:toolbox ex:isNextTo ex:toolbox .",
        ),
        (
            "transitive property",
            "ex:dependsOn a owl:TransitiveProperty . ex:s3 ex:dependsOn ex:s2 . ex:s2 ex:dependsOn ex:s1 .",
            "ex:s3 ex:dependsOn ex:s1 .",
            "ex:s1 ex:dependsOn ex:s3 .",
        ),
        (
            "focusesOn from looksAt and pointsAt (seed 001), through subproperties too",
            "kb:focusesOn kb:propertyConjunctionOf kb:looksAt , kb:pointsAt .
             ex:staresAt rdfs:subPropertyOf kb:looksAt .
             ex:tom kb:looksAt ex:cup ; kb:pointsAt ex:cup , ex:box ; kb:looksAt ex:book .
             ex:jerry ex:staresAt ex:tape ; kb:pointsAt ex:tape .",
            "ex:tom kb:focusesOn ex:cup . ex:jerry kb:focusesOn ex:tape .",
            "ex:tom kb:focusesOn ex:box . ex:tom kb:focusesOn ex:book .",
        ),
        (
            "rule conclusions feed the OWL closure again",
            "kb:focusesOn kb:propertyConjunctionOf kb:looksAt , kb:pointsAt ; owl:inverseOf kb:isFocusOf .
             ex:tom kb:looksAt ex:cup ; kb:pointsAt ex:cup .",
            "ex:cup kb:isFocusOf ex:tom .",
            "",
        ),
    ];
    for (what, input, must, must_not) in cases {
        eprintln!("case: {what}");
        check(input, must, must_not);
    }
}

#[test]
fn output_is_only_new_triples_sorted_and_the_same_every_run() {
    let input = triples(
        "ex:A rdfs:subClassOf ex:B . ex:B rdfs:subClassOf ex:C . ex:x a ex:A . ex:y a ex:B .
         ex:p a owl:SymmetricProperty . ex:x ex:p ex:y . ex:y ex:p ex:x .",
    );
    let first = infer(&input);
    assert_eq!(first, infer(&input));
    let got = lines(&first);
    let mut sorted = got.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(got, sorted, "sorted and unique");
    for asserted in lines(&input) {
        assert!(
            !got.contains(&asserted),
            "asserted triple {asserted} returned"
        );
    }
    assert!(
        got.iter()
            .all(|l| !l.contains("owl#Thing") && !l.contains("_:")),
        "{got:?}"
    );
    assert!(infer(&[]).is_empty());
}

#[test]
fn a_second_value_of_a_functional_property_is_a_diagnostic_not_an_identity() {
    let data =
        triples("ex:cup kb:isOn ex:table , ex:shelf . ex:table a kb:Table . ex:shelf a kb:Shelf .");
    let inference = Reasoner::bundled().infer(&data);
    let all = lines(&inference.triples);
    assert!(
        all.iter().all(|l| !l.contains("sameAs")),
        "no owl:sameAs from a functional property"
    );
    assert!(
        !all.contains(&expect("ex:table a kb:Shelf .")[0]),
        "the table did not become a shelf"
    );
    let fp: Vec<_> = inference
        .diagnostics
        .iter()
        .filter(|d| d.rule == "prp-fp")
        .collect();
    assert_eq!(fp.len(), 1, "{:?}", inference.diagnostics);
    assert!(
        fp[0]
            .message
            .contains("<http://x/cup> has 2 values for <https://w3id.org/fleetkb#isOn>")
    );
}

#[test]
fn disjoint_relative_locations_are_reported() {
    let data = triples(
        "ex:cup kb:isNear ex:tom ; kb:isFar ex:tom ; kb:isLeftOf ex:tom . ex:tom a kb:Human .",
    );
    let inference = Reasoner::bundled().infer(&data);
    let rules: Vec<&str> = inference
        .diagnostics
        .iter()
        .map(|d| d.rule.as_str())
        .collect();
    assert_eq!(rules, ["prp-pdw"], "{:?}", inference.diagnostics);
    // A class range is not a datatype: no spurious range clash for kb:isLeftOf.
    assert!(
        inference
            .diagnostics
            .iter()
            .all(|d| !d.message.contains("range clash"))
    );
}

#[test]
fn moving_to_london_with_the_bundled_ontology() {
    // Seed 001, section 5.3.1: the facts SPARK sends to ORO.
    let data = triples(
        "ex:table a kb:Table . ex:tom a kb:Human . ex:jerry a kb:Human .
         ex:cardBoardBox a kb:Cardboardbox . ex:toolbox a kb:Toolbox .
         ex:videoTape1 a kb:VideoTape ; rdfs:label \"Lord of the Robots\" .
         ex:videoTape2 a kb:VideoTape ; rdfs:label \"Jido-E\" .
         ex:cardBoardBox kb:isOn ex:table . ex:toolbox kb:isOn ex:table .
         ex:toolbox kb:isNextTo ex:videoTape1 . ex:videoTape1 kb:isOn ex:table .
         ex:videoTape2 kb:isIn ex:cardBoardBox .
         ex:tom kb:looksAt ex:videoTape1 ; kb:pointsAt ex:videoTape1 .",
    );
    let inferred = lines(&Reasoner::bundled().infer(&data).triples);
    for t in expect(
        "ex:videoTape1 a kb:Tape , kb:Artifact , oro:VideoTape .
         ex:cardBoardBox a kb:Box , kb:Container , oro:Cardboardbox .
         ex:videoTape1 kb:isNextTo ex:toolbox .
         ex:cardBoardBox kb:contains ex:videoTape2 .
         ex:videoTape2 kb:isAt ex:cardBoardBox .
         ex:tom a kb:Agent , oro:Human .
         ex:tom kb:focusesOn ex:videoTape1 . ex:videoTape1 kb:isFocusOf ex:tom .
         ex:tom oro:focusesOn ex:videoTape1 .",
    ) {
        assert!(inferred.contains(&t), "missing {t}");
    }
    assert!(!inferred.contains(&expect("ex:videoTape2 a kb:Box .")[0]));
}

#[test]
fn the_bundled_reasoner_infers_the_ontology_closure_without_data() {
    let inferred = lines(&Reasoner::bundled().infer(&[]).triples);
    for t in expect(
        "kb:Mug rdfs:subClassOf kb:Artifact , kb:Tableware , oro:Tableware .
         kb:Banana rdfs:subClassOf kb:Food .
         kb:RoundPeg rdfs:subClassOf kb:CranfieldPart .",
    ) {
        assert!(inferred.contains(&t), "missing {t}");
    }
}
