//! The SHACL engine on shapes of its own: each supported constraint and
//! target, refusal of unsupported SHACL, and how the merge reads violations.

use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::ItemKind;
use fleetkb_core::merge::{ConflictReason, ItemMerge, MergeRules, merge_item};
use fleetkb_core::ontology::Ontology;
use fleetkb_core::rdf_input::RdfSyntax;
use fleetkb_core::shacl::{Shapes, ShapesError, validate_graph};
use fleetkb_core::validate::validate_item;

const PREFIXES: &str = "@prefix kb: <https://w3id.org/fleetkb#> .
@prefix sh: <http://www.w3.org/ns/shacl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
@prefix ex: <http://x/> .
";
const GENID: &str = "http://x/.well-known/genid/";

fn graph(ttl: &str) -> CanonicalGraph {
    CanonicalGraph::parse(
        format!("{PREFIXES}{ttl}").as_bytes(),
        RdfSyntax::Turtle,
        GENID,
    )
    .expect("valid Turtle")
}

fn shapes(ttl: &str) -> Result<Shapes, ShapesError> {
    Shapes::parse_turtle(&format!("{PREFIXES}{ttl}"))
}

/// Validates `data` against `shape` and returns (component, message) pairs.
fn check(shape: &str, data: &str) -> Vec<(&'static str, String)> {
    let shapes = shapes(shape).expect("supported shapes");
    validate_graph(&shapes, Ontology::bundled(), &graph(data))
        .into_iter()
        .map(|v| (v.component, v.message))
        .collect()
}

#[test]
fn each_constraint_reports_what_it_checks() {
    // (shapes, data, expected components in sorted violation order)
    let cases: &[(&str, &str, &[&str])] = &[
        // sh:class follows the ontology's subclass closure: a Mug is a Tableware.
        (
            "ex:S sh:targetNode ex:shelf ; sh:property [ sh:path ex:holds ; sh:class kb:Tableware ] .",
            "ex:shelf ex:holds ex:m , ex:b . ex:m a kb:Mug . ex:b a kb:Banana .",
            &["class"],
        ),
        // ... and the item's own rdfs:subClassOf.
        (
            "ex:S sh:targetNode ex:shelf ; sh:property [ sh:path ex:holds ; sh:class kb:Tableware ] .",
            "ex:shelf ex:holds ex:t . ex:t a ex:Teapot . ex:Teapot rdfs:subClassOf kb:Cup .",
            &[],
        ),
        (
            "ex:S sh:targetSubjectsOf ex:colour ; sh:property [ sh:path ex:colour ; sh:hasValue kb:yellow ] .",
            "ex:b1 ex:colour kb:yellow . ex:b2 ex:colour kb:green .",
            &["hasValue"],
        ),
        // sh:node reports the nested node's own violation.
        (
            "ex:S sh:targetClass kb:Action ; sh:property [ sh:path kb:hasStep ; sh:node ex:Step ] .
             ex:Step rdfs:label \"step\" ; sh:property [ sh:path kb:order ; sh:minCount 1 ] .",
            "ex:a a kb:CompositeAction ; kb:hasStep ex:s1 , ex:s2 . ex:s1 kb:order 1 .",
            &["minCount"],
        ),
        // Inverse paths: every role must be the performer of some step.
        (
            "ex:S sh:targetObjectsOf kb:hasRole ; sh:property [ sh:path [ sh:inversePath kb:performedBy ] ; sh:minCount 1 ] .",
            "ex:p kb:hasRole ex:r1 , ex:r2 . ex:s kb:performedBy ex:r1 .",
            &["minCount"],
        ),
        // Node-level constraints apply to the focus itself.
        (
            "ex:S sh:targetObjectsOf ex:colour ; sh:in ( kb:red kb:green ) .",
            "ex:b1 ex:colour kb:red . ex:b2 ex:colour kb:blue .",
            &["in"],
        ),
        (
            "ex:S sh:targetNode ex:a ; sh:property [ sh:path ex:n ; sh:datatype xsd:boolean ; sh:maxCount 1 ] .",
            "ex:a ex:n true , \"maybe\"^^xsd:boolean .",
            &["datatype", "maxCount"],
        ),
        // A shape that refers to itself terminates.
        (
            "ex:S sh:targetNode ex:a ; sh:property [ sh:path ex:next ; sh:node ex:S ] .",
            "ex:a ex:next ex:b . ex:b ex:next ex:a .",
            &[],
        ),
    ];
    for (shape, data, expected) in cases {
        let got = check(shape, data);
        let components: Vec<&str> = got.iter().map(|(c, _)| *c).collect();
        assert_eq!(&components, expected, "{shape}\n{data}\n{got:#?}");
    }
}

#[test]
fn nested_violations_name_the_nested_node_and_the_shape_noun() {
    let got = check(
        "ex:S sh:targetClass kb:Action ; sh:property [ sh:path kb:hasStep ; sh:node ex:Step ] .
         ex:Step rdfs:label \"step\" ; sh:property [ sh:path kb:order ; sh:minCount 1 ; sh:message \"steps are ordered\" ] .",
        "ex:a a kb:Action ; kb:hasStep ex:s2 .",
    );
    assert_eq!(
        got,
        [(
            "minCount",
            "step <http://x/s2> has no kb:order; steps are ordered".to_owned()
        )]
    );
}

#[test]
fn unsupported_shacl_is_refused_not_ignored() {
    for (shape, says) in [
        (
            "ex:S sh:targetNode ex:a ; sh:property [ sh:path ex:p ; sh:pattern \"^a\" ] .",
            "sh:pattern",
        ),
        (
            "ex:S sh:targetNode ex:a ; sh:property [ sh:path ( ex:p ex:q ) ; sh:minCount 1 ] .",
            "path",
        ),
        (
            "ex:S sh:targetNode ex:a ; sh:property [ sh:path ex:p ; sh:minCount \"one\" ] .",
            "count",
        ),
    ] {
        let err = shapes(shape).expect_err("unsupported");
        assert!(err.to_string().contains(says), "{err}");
    }
    assert!(matches!(
        Shapes::parse_turtle("not turtle"),
        Err(ShapesError::Parse(_))
    ));
}

fn plan(step_lines: &str) -> CanonicalGraph {
    graph(&format!(
        "ex:plan a kb:SharedPlan ; rdfs:label \"p\" ; kb:hasRole ex:r ; kb:hasStep ex:s1 .
         ex:r kb:name \"robert\" .
         ex:s1 kb:invokes kb:grasp ; kb:performedBy ex:r ; {step_lines} ."
    ))
}

#[test]
fn the_merge_turns_two_values_of_a_single_valued_property_into_a_conflict() {
    let base = plan("kb:order 1");
    let ours = plan("kb:order 2");
    let theirs = plan("kb:order 3");
    assert!(validate_item(ItemKind::Plans, &ours).is_empty());
    let merged = merge_item(
        Some(ItemKind::Plans),
        Some(&base),
        Some(&ours),
        Some(&theirs),
        &MergeRules::bundled(),
    );
    let ItemMerge::Conflict { reasons, .. } = merged else {
        panic!("expected a conflict, got {merged:?}");
    };
    assert!(
        reasons
            .iter()
            .any(|r| matches!(r, ConflictReason::SingleValued { violation } if violation.component == "maxCount")),
        "{reasons:?}"
    );
    // kb:order is also declared functional: the clash is reported once,
    // with the shape's sentence.
    assert_eq!(reasons.len(), 1, "{reasons:?}");
}

#[test]
fn the_merge_accepts_independent_valid_changes() {
    let base = plan("kb:order 1");
    let ours = plan("kb:order 1 ; kb:argument ex:box");
    let theirs = plan("kb:order 1 ; kb:dependsOn ex:s0");
    let merged = merge_item(
        Some(ItemKind::Plans),
        Some(&base),
        Some(&ours),
        Some(&theirs),
        &MergeRules::bundled(),
    );
    assert!(matches!(merged, ItemMerge::Clean(Some(_))), "{merged:?}");
}
