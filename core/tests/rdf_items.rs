//! Typed items: the one-root rule, and structs that round-trip through
//! canonical graphs for every kind.

use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::ItemKind;
use fleetkb_core::items::{
    Action, ActionStep, Item, ItemError, Label, ObjectSignature, Outcome, Parameter,
    PerceptualSignature, PlanStep, Role, Shape, SharedPlan, Situation, Trigger, item_root,
    nested_iri,
};
use fleetkb_core::rdf_input::RdfSyntax;
use oxigraph::model::{Literal, NamedNode, Term};

const GENID: &str = "https://kb.example.org/demo/.well-known/genid/";
const PREFIXES: &str = "@prefix kb: <https://w3id.org/fleetkb#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix prov: <http://www.w3.org/ns/prov#> .
@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
@prefix a: <https://kb.example.org/demo/actions/> .
";

fn graph(ttl: &str) -> CanonicalGraph {
    CanonicalGraph::parse(
        format!("{PREFIXES}{ttl}").as_bytes(),
        RdfSyntax::Turtle,
        GENID,
    )
    .unwrap_or_else(|e| panic!("valid turtle: {e}\n{ttl}"))
}

fn iri(s: &str) -> NamedNode {
    NamedNode::new(s).expect("valid IRI")
}

fn kb(local: &str) -> NamedNode {
    iri(&format!("https://w3id.org/fleetkb#{local}"))
}

/// The root `item_root` finds, or a fragment of its error message.
fn check(kind: ItemKind, ttl: &str, expected: Result<&str, &str>) {
    let got = item_root(kind, &graph(ttl));
    match (got, expected) {
        (Ok(root), Ok(want)) => assert_eq!(root.as_str(), want, "{ttl}"),
        (Err(e), Err(fragment)) => {
            assert!(e.to_string().contains(fragment), "{e:?} lacks {fragment:?}")
        }
        (got, want) => panic!("{ttl}: got {got:?}, expected {want:?}"),
    }
}

#[test]
fn an_item_has_exactly_one_root() {
    let put = "https://kb.example.org/demo/actions/put";
    check(ItemKind::Actions, "a:put a kb:Action .", Ok(put));
    check(ItemKind::Actions, "a:put a kb:CompositeAction .", Ok(put));
    check(
        ItemKind::Actions,
        "a:put a kb:AtomicAction, kb:Action .",
        Ok(put),
    );
    check(
        ItemKind::Actions,
        "a:put rdfs:label \"put\" .",
        Err(
            "the item has no root: no resource is typed kb:Action (or kb:AtomicAction, kb:CompositeAction)",
        ),
    );
    check(
        ItemKind::Actions,
        "a:put a kb:Action . a:take a kb:AtomicAction .",
        Err(
            "the item has 2 roots (<https://kb.example.org/demo/actions/put>, <https://kb.example.org/demo/actions/take>)",
        ),
    );
    check(
        ItemKind::Plans,
        "a:p a kb:SharedPlan .",
        Ok("https://kb.example.org/demo/actions/p"),
    );
    check(
        ItemKind::Plans,
        "a:p a kb:Action .",
        Err("no resource is typed kb:SharedPlan"),
    );
    check(
        ItemKind::Objects,
        "a:o a kb:ObjectSignature .",
        Ok("https://kb.example.org/demo/actions/o"),
    );
    check(
        ItemKind::Ontology,
        "a:p a kb:SharedPlan .",
        Err("ontology items have no root"),
    );
}

#[test]
fn a_blank_root_is_a_skolem_root() {
    let root = item_root(ItemKind::Experiences, &graph("[] a kb:Situation .")).expect("one root");
    assert!(root.as_str().starts_with(GENID), "{root}");
}

fn put_action() -> Action {
    let put = iri("https://kb.example.org/demo/actions/put");
    Action {
        iri: put.clone(),
        labels: vec![Label::tagged("poser", "fr"), Label::plain("put")],
        synonyms: vec![Label::plain("place"), Label::plain("set down")],
        parameters: vec![
            Parameter {
                name: "object".into(),
                thematic_role: kb("actsOnObject"),
                expects_type: Some(kb("Artifact")),
            },
            Parameter {
                name: "target location".into(),
                thematic_role: kb("location"),
                expects_type: None,
            },
        ],
        steps: vec![
            ActionStep {
                order: 1,
                invokes: iri("https://kb.example.org/demo/actions/grasp"),
            },
            ActionStep {
                order: 2,
                invokes: iri("https://kb.example.org/demo/actions/release"),
            },
        ],
        preconditions: vec![Literal::new_simple_literal("(reachable ?object)").into()],
        effects: vec![kb("isOn").into()],
        triggers: vec![
            Trigger {
                verb: Literal::new_simple_literal("put").into(),
                target: Some(Literal::new_simple_literal("cup").into()),
            },
            Trigger {
                verb: Literal::new_simple_literal("set").into(),
                target: None,
            },
        ],
        composite: true,
        other: CanonicalGraph::empty(),
    }
}

#[test]
fn actions_round_trip_and_nested_nodes_get_our_iris() {
    let action = put_action();
    let g = action.to_graph(GENID);
    assert!(g.contains_line(
        "<https://kb.example.org/demo/actions/put#param-target%20location> <https://w3id.org/fleetkb#name> \"target location\" ."
    ));
    assert!(g.contains_line(
        "<https://kb.example.org/demo/actions/put> <https://w3id.org/fleetkb#hasStep> <https://kb.example.org/demo/actions/put#step-2> ."
    ));
    assert!(g.contains_line(
        "<https://kb.example.org/demo/actions/put#trigger-put-cup> <https://w3id.org/fleetkb#target> \"cup\" ."
    ));
    assert_eq!(Action::from_graph(&g), Ok(action.clone()));
    let item = Item::from_graph(ItemKind::Actions, &g).expect("an action");
    assert_eq!(item.kind(), ItemKind::Actions);
    assert_eq!(item.to_graph(GENID), g);
}

#[test]
fn user_turtle_with_blank_nodes_and_extra_triples_reads_and_keeps_the_extras() {
    let g = graph(
        "a:take a kb:AtomicAction , <http://example.org/soma#PickingUp> ;
            rdfs:label \"take\"@en ; rdfs:comment \"pick it up\" ;
            kb:synonym \"pick\" ;
            kb:parameter [ kb:name \"object\" ; kb:thematicRole kb:actsOnObject ] ;
            kb:trigger [ kb:verb \"take\" ; kb:target \"cup\" ] .",
    );
    let a = Action::from_graph(&g).expect("an action");
    assert!(!a.composite);
    assert_eq!(a.labels, vec![Label::tagged("take", "en")]);
    assert_eq!(a.parameters[0].name, "object");
    assert_eq!(a.other.len(), 2, "{:?}", a.other);
    let written = a.to_graph(GENID);
    assert!(written.contains_line(
        "<https://kb.example.org/demo/actions/take> <http://www.w3.org/2000/01/rdf-schema#comment> \"pick it up\" ."
    ));
    assert!(
        !written.to_ntriples().contains(GENID),
        "nested nodes get our IRIs"
    );
    assert_eq!(Action::from_graph(&written), Ok(a.clone()));
    // Our own output round-trips byte for byte.
    assert_eq!(
        Action::from_graph(&written).expect("ours").to_graph(GENID),
        written
    );
}

#[test]
fn objects_round_trip_with_shape_and_signatures() {
    let cup = iri("https://kb.example.org/demo/objects/cup");
    for shape in [
        Some(Shape::Box {
            x: 0.1,
            y: 0.2,
            z: 1.5e-3,
        }),
        Some(Shape::Cylinder {
            radius: 0.04,
            height: 0.1,
        }),
        Some(Shape::Sphere { radius: 1.0 }),
        None,
    ] {
        let o = ObjectSignature {
            iri: cup.clone(),
            describes: kb("Cup"),
            labels: vec![Label::tagged("cup", "en"), Label::tagged("tasse", "fr")],
            shape,
            signatures: vec![
                PerceptualSignature {
                    sensor: "camera".into(),
                    code: "aruco-17".into(),
                },
                PerceptualSignature {
                    sensor: "camera".into(),
                    code: "yolo:cup".into(),
                },
            ],
            other: CanonicalGraph::empty(),
        };
        let g = o.to_graph(GENID);
        assert_eq!(
            ObjectSignature::from_graph(&g),
            Ok(o),
            "{}",
            g.to_ntriples()
        );
    }
}

#[test]
fn plans_round_trip_with_their_own_step_and_role_iris() {
    let p = iri("https://kb.example.org/demo/plans/serve");
    let human = Role::new(&p, "human");
    let robot = Role::new(&p, "robot");
    assert_eq!(
        human.iri.as_str(),
        "https://kb.example.org/demo/plans/serve#role-human"
    );
    let s1 = PlanStep::iri_for(&p, 1);
    let plan = SharedPlan {
        iri: p.clone(),
        labels: vec![Label::plain("serve water")],
        roles: vec![human.clone(), robot.clone()],
        steps: vec![
            PlanStep {
                iri: s1.clone(),
                order: 1,
                invokes: iri("https://kb.example.org/demo/actions/grasp"),
                performed_by: robot.iri.clone(),
                arguments: vec![iri("http://example.org/scene/bottle").into()],
                depends_on: vec![],
            },
            PlanStep {
                iri: PlanStep::iri_for(&p, 2),
                order: 2,
                invokes: iri("https://kb.example.org/demo/actions/give"),
                performed_by: robot.iri.clone(),
                arguments: vec![
                    iri("http://example.org/scene/bottle").into(),
                    iri("http://example.org/scene/tom").into(),
                ],
                depends_on: vec![s1],
            },
        ],
        other: CanonicalGraph::empty(),
    };
    let g = plan.to_graph(GENID);
    assert_eq!(SharedPlan::from_graph(&g), Ok(plan));
}

#[test]
fn situations_round_trip_and_bad_values_are_named() {
    let s = Situation {
        iri: iri("https://kb.example.org/demo/experiences/e1"),
        skill: iri("https://kb.example.org/demo/actions/grasp"),
        performed_by: iri("https://kb.example.org/demo/robots/panda-1"),
        participants: vec![
            iri("http://example.org/scene/can"),
            iri("http://example.org/scene/drawer"),
        ],
        outcome: Outcome::Failure,
        generated_at: "2024-05-01T10:00:00Z".into(),
        other: CanonicalGraph::empty(),
    };
    let g = s.to_graph(GENID);
    assert!(g.contains_line(
        "<https://kb.example.org/demo/experiences/e1> <http://www.w3.org/ns/prov#generatedAtTime> \"2024-05-01T10:00:00Z\"^^<http://www.w3.org/2001/XMLSchema#dateTime> ."
    ));
    assert_eq!(Situation::from_graph(&g), Ok(s));
}

/// A fragment of the error `from_graph` gives for a kind's Turtle.
fn check_bad(kind: ItemKind, ttl: &str, fragment: &str) {
    let err = Item::from_graph(kind, &graph(ttl)).expect_err("a bad item");
    assert!(
        err.to_string().contains(fragment),
        "{err} lacks {fragment:?}"
    );
}

#[test]
fn values_the_struct_cannot_hold_are_errors_naming_node_and_property() {
    check_bad(
        ItemKind::Actions,
        "a:put a kb:Action ; kb:parameter a:p . a:p kb:name \"x\", \"y\" ; kb:thematicRole kb:location .",
        "<https://kb.example.org/demo/actions/p> has 2 values of <https://w3id.org/fleetkb#name>",
    );
    check_bad(
        ItemKind::Actions,
        "a:put a kb:CompositeAction ; kb:hasStep a:s . a:s kb:order \"first\" ; kb:invokes a:grasp .",
        "<https://kb.example.org/demo/actions/s> <https://w3id.org/fleetkb#order> is \"first\", but it must be an integer",
    );
    check_bad(
        ItemKind::Actions,
        "a:put a kb:CompositeAction ; kb:hasStep a:s . a:s kb:order 1 .",
        "<https://kb.example.org/demo/actions/s> has no <https://w3id.org/fleetkb#invokes>",
    );
    check_bad(
        ItemKind::Experiences,
        "a:e a kb:Situation ; kb:skill a:grasp ; kb:performedBy a:r ; kb:outcome kb:Maybe ; prov:generatedAtTime \"2024-01-01T00:00:00Z\"^^xsd:dateTime .",
        "must be kb:Success or kb:Failure",
    );
    check_bad(
        ItemKind::Experiences,
        "a:e a kb:Situation ; kb:performedBy a:r ; kb:outcome kb:Success .",
        "has no <https://w3id.org/fleetkb#skill>",
    );
    check_bad(
        ItemKind::Objects,
        "a:o a kb:ObjectSignature .",
        "has no <https://w3id.org/fleetkb#describes>",
    );
    check_bad(
        ItemKind::Plans,
        "a:p a kb:SharedPlan . a:q a kb:SharedPlan .",
        "2 roots",
    );
    assert_eq!(
        Item::from_graph(ItemKind::Ontology, &CanonicalGraph::empty()),
        Err(ItemError::Ontology)
    );
}

#[test]
fn nested_iris_escape_keys_and_respect_an_existing_fragment() {
    let root = iri("https://kb.example.org/demo/actions/put");
    assert_eq!(
        nested_iri(&root, "param", "a b/é").as_str(),
        "https://kb.example.org/demo/actions/put#param-a%20b%2F%C3%A9"
    );
    let hashed = iri("http://x/onto#put");
    assert_eq!(
        nested_iri(&hashed, "step", "1").as_str(),
        "http://x/onto#put-step-1"
    );
    assert_eq!(
        nested_iri(&root, "shape", "").as_str(),
        "https://kb.example.org/demo/actions/put#shape"
    );
    let _: Term = root.into();
}
