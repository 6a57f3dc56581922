//! The ORO operations of the local knowledge base on the scenarios of seed
//! 001: the bananas (discrimination, label lookup), the video tapes of
//! "Moving to London" (per-agent models that contradict each other), the
//! Naming dialogue ("Mug is a Tableware"), plus find with filters, safe add
//! and update.
//!
//! The tests load a small TBox of their own through `extend_ontology`, so
//! they hold with the bundled ontology empty or complete; assertions that
//! the bundled ontology could extend (more superclasses, `oro:` equivalents)
//! check membership rather than whole lists.

use fleetkb_agent::kb::{
    Contradiction, Kb, KbConfig, KbError, ManualClock, ModelId, Profile, ResourceKind,
};
use fleetkb_core::ids::{FleetId, MemberId};
use oxigraph::model::Term;
use std::sync::Arc;

const TBOX: &str = r#"
@prefix kb: <https://w3id.org/fleetkb#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
kb:Artifact a owl:Class .
kb:Food a owl:Class .
kb:Fruit rdfs:subClassOf kb:Food .
kb:Banana rdfs:subClassOf kb:Fruit ; rdfs:label "banana"@en , "banane"@fr , "plátano"@es .
kb:Tableware rdfs:subClassOf kb:Artifact ; rdfs:label "tableware"@en , "vaisselle"@fr .
kb:Mug a owl:Class ; rdfs:label "mug"@en .
kb:Computer rdfs:subClassOf kb:Artifact .
kb:VideoTape rdfs:subClassOf kb:Artifact ; rdfs:label "video tape"@en .
kb:Box rdfs:subClassOf kb:Artifact .
kb:Table rdfs:subClassOf kb:Artifact .
kb:Human rdfs:subClassOf kb:Agent .
kb:Color a owl:Class .
kb:yellow a kb:Color . kb:green a kb:Color .
kb:hasColor a owl:ObjectProperty ; rdfs:range kb:Color ; rdfs:label "has colour"@en .
kb:isVisible a owl:DatatypeProperty , owl:FunctionalProperty ; rdfs:range xsd:boolean .
kb:isNextTo a owl:ObjectProperty , owl:SymmetricProperty .
kb:weight a owl:DatatypeProperty .
<http://example.org/test#Vehicle> owl:disjointWith kb:Food .
"#;

fn kb_with(clock: &ManualClock) -> (tempfile::TempDir, Kb) {
    let dir = tempfile::tempdir().expect("temp dir");
    let config = KbConfig::new(
        "http://127.0.0.1:7878",
        FleetId::new("demo").expect("valid fleet"),
        MemberId::new("jido").expect("valid robot"),
    );
    Kb::create(dir.path(), &config).expect("create kb");
    let mut kb = Kb::open(dir.path(), Arc::new(clock.clone())).expect("open kb");
    kb.extend_ontology(TBOX).expect("test tbox");
    (dir, kb)
}

fn model(id: &str) -> ModelId {
    ModelId::new(id).expect("valid model id")
}

fn iri(s: &str) -> Term {
    let full = if let Some(local) = s.strip_prefix("kb:") {
        format!("https://w3id.org/fleetkb#{local}")
    } else {
        format!("https://kb.example.org/demo/{s}")
    };
    Term::NamedNode(oxigraph::model::NamedNode::new(full).expect("valid iri"))
}

/// The values of one variable over the bindings, as sorted local names.
fn names(bindings: &[fleetkb_agent::kb::Binding], var: &str) -> Vec<String> {
    let mut out: Vec<String> = bindings
        .iter()
        .filter_map(|b| b.get(var))
        .map(local)
        .collect();
    out.sort();
    out
}

fn local(t: &Term) -> String {
    match t {
        Term::NamedNode(n) => n
            .as_str()
            .rsplit(['/', '#'])
            .next()
            .unwrap_or_default()
            .to_owned(),
        other => other.to_string(),
    }
}

fn contradiction<T>(r: &Result<T, KbError>) -> Option<&Contradiction> {
    match r {
        Err(KbError::Contradiction { contradiction, .. }) => Some(contradiction),
        _ => None,
    }
}

/// (label, language, expected (local name, kind) pairs)
type LookupCase<'a> = (&'a str, Option<&'a str>, &'a [(&'a str, ResourceKind)]);

fn locals(terms: &[Term]) -> Vec<String> {
    terms.iter().map(local).collect()
}

#[test]
fn the_banana_is_yellow_or_green_and_banane_finds_the_class() {
    let clock = ManualClock::new(1_000);
    let (_dir, mut kb) = kb_with(&clock);
    let me = kb.me();
    kb.add(
        &me,
        &[
            "<banana01> a kb:Banana",
            "<banana01> kb:hasColor kb:yellow",
            "<banana02> a kb:Banana",
            "<banana02> kb:hasColor kb:green",
        ],
        Profile::LongTerm,
    )
    .expect("add bananas");

    // "The banana is good": two candidates.
    let found = kb
        .find(&me, &["?obj"], &["?obj a kb:Banana"], &[])
        .expect("find");
    assert_eq!(names(&found, "obj"), ["banana01", "banana02"]);

    // discriminate([banana01, banana02]) -> "Is it yellow or green?"
    let d = kb
        .best_discriminant(&me, &["<banana01>", "<banana02>"])
        .expect("discriminate")
        .expect("a discriminant exists");
    assert_eq!(d.property, iri("kb:hasColor"));
    assert!(d.complete);
    assert_eq!(
        d.values,
        vec![
            (iri("banana01"), vec![iri("kb:yellow")]),
            (iri("banana02"), vec![iri("kb:green")]),
        ]
    );

    // "The green banana is good" -> banana02.
    let found = kb
        .find(
            &me,
            &["?obj"],
            &["?obj a kb:Banana", "?obj kb:hasColor kb:green"],
            &[],
        )
        .expect("find");
    assert_eq!(names(&found, "obj"), ["banana02"]);

    // Label lookup by language.
    let cases: &[LookupCase] = &[
        ("banane", Some("fr"), &[("Banana", ResourceKind::Class)]),
        ("Banane", None, &[("Banana", ResourceKind::Class)]),
        ("plátano", Some("es"), &[("Banana", ResourceKind::Class)]),
        ("banane", Some("en"), &[]),
        (
            "has colour",
            Some("en"),
            &[("hasColor", ResourceKind::Property)],
        ),
    ];
    for (label, lang, expected) in cases {
        let got: Vec<(String, ResourceKind)> = kb
            .lookup(&me, label, *lang)
            .expect("lookup")
            .iter()
            .map(|f| (local(&f.resource), f.kind))
            .filter(|(name, _)| expected.iter().any(|(e, _)| e == name) || expected.is_empty())
            .collect();
        let want: Vec<(String, ResourceKind)> = expected
            .iter()
            .map(|(n, k)| ((*n).to_owned(), *k))
            .collect();
        assert_eq!(got, want, "lookup {label:?} @{lang:?}");
    }
    // An instance found by its label is an instance.
    kb.add(
        &me,
        &["<banana01> rdfs:label \"Rosie's banana\"@en"],
        Profile::LongTerm,
    )
    .expect("label");
    let found = kb
        .lookup(&me, "rosie's banana", Some("en"))
        .expect("lookup");
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].kind, ResourceKind::Instance);

    // Classes of an instance include inherited ones.
    let classes = locals(&kb.classes_of(&me, "<banana01>").expect("classes"));
    for c in ["Banana", "Fruit", "Food"] {
        assert!(classes.contains(&c.to_owned()), "{c} in {classes:?}");
    }
    let ancestors = kb
        .common_ancestors(&me, "<banana01>", "<banana02>")
        .expect("ancestors");
    assert!(ancestors.contains(&iri("kb:Banana")), "{ancestors:?}");
    assert!(
        !ancestors.contains(&iri("kb:Food")),
        "only the most specific: {ancestors:?}"
    );
}

#[test]
fn moving_to_london_models_hold_contradictory_beliefs() {
    let clock = ManualClock::new(1_000);
    let (_dir, mut kb) = kb_with(&clock);
    let me = kb.me();
    let tom = model("tom");
    let shared = [
        "<table> a kb:Table",
        "<tom> a kb:Human",
        "<cardBoardBox> a kb:Box",
        "<toolbox> a kb:Box",
        "<videoTape1> a kb:VideoTape",
        "<videoTape2> a kb:VideoTape",
        "<videoTape2> rdfs:label \"Jido-E\"",
        "<videoTape1> rdfs:label \"Lord of the Robots\"",
        "<cardBoardBox> kb:isOn <table>",
        "<toolbox> kb:isOn <table>",
        "<toolbox> kb:isNextTo <videoTape1>",
        "<videoTape1> kb:isOn <table>",
        "<videoTape2> kb:isIn <cardBoardBox>",
    ];
    for m in [&me, &tom] {
        kb.add(m, &shared, Profile::LongTerm)
            .expect("initial situation");
        kb.add(m, &["<videoTape1> kb:isVisible true"], Profile::LongTerm)
            .expect("visible");
    }
    kb.add(&me, &["<videoTape2> kb:isVisible true"], Profile::LongTerm)
        .expect("robot sees tape 2");
    kb.add(
        &tom,
        &["<videoTape2> kb:isVisible false"],
        Profile::LongTerm,
    )
    .expect("tom does not");

    // "Jido, can you give me the video tape": ambiguous for the robot...
    let tapes = ["?obj a kb:VideoTape", "?obj kb:isVisible true"];
    let mine = kb.find(&me, &["?obj"], &tapes, &[]).expect("find");
    assert_eq!(names(&mine, "obj"), ["videoTape1", "videoTape2"]);
    // ...but not from Tom's perspective.
    let his = kb.find(&tom, &["?obj"], &tapes, &[]).expect("find");
    assert_eq!(names(&his, "obj"), ["videoTape1"]);

    // isNextTo is symmetric: "The other video tape is on the table and next to the toolbox."
    let next = kb
        .find(&me, &["?x"], &["<videoTape1> kb:isNextTo ?x"], &[])
        .expect("find");
    assert_eq!(names(&next, "x"), ["toolbox"]);

    // "What's in the box?" answered with the label.
    let inside = kb
        .find(
            &me,
            &["?label"],
            &["?obj kb:isIn <cardBoardBox>", "?obj rdfs:label ?label"],
            &[],
        )
        .expect("find");
    assert_eq!(
        inside[0].get("label").map(ToString::to_string).as_deref(),
        Some("\"Jido-E\"")
    );
    // The tapes are told apart by label ("Jido-E or Lord of the Robots?").
    let d = kb
        .best_discriminant(&me, &["<videoTape1>", "<videoTape2>"])
        .expect("discriminate")
        .expect("some property");
    assert!(d.complete, "{d:?}");

    // A second isVisible value in one model is refused by safe_add...
    let refused = kb.safe_add(&tom, &["<videoTape2> kb:isVisible true"], Profile::LongTerm);
    match contradiction(&refused) {
        Some(Contradiction::Functional {
            property, values, ..
        }) => {
            assert_eq!(*property, iri("kb:isVisible"));
            assert_eq!(values.len(), 2);
        }
        other => panic!("expected a functional-property refusal, got {other:?}"),
    }
    // ...and changes nothing.
    let his = kb.find(&tom, &["?obj"], &tapes, &[]).expect("find");
    assert_eq!(names(&his, "obj"), ["videoTape1"]);
    // update replaces the value: Tom now sees it.
    kb.update(&tom, &["<videoTape2> kb:isVisible true"], Profile::LongTerm)
        .expect("update");
    let his = kb.find(&tom, &["?obj"], &tapes, &[]).expect("find");
    assert_eq!(names(&his, "obj"), ["videoTape1", "videoTape2"]);
    let values = kb
        .find(&tom, &["?v"], &["<videoTape2> kb:isVisible ?v"], &[])
        .expect("find");
    assert_eq!(values.len(), 1, "update leaves one value");
    // The robot's model was never touched by Tom's.
    assert_eq!(kb.models(), vec![me.clone(), tom.clone()]);
}

#[test]
fn naming_dialogue_mug_is_a_tableware() {
    let clock = ManualClock::new(1_000);
    let (_dir, mut kb) = kb_with(&clock);
    let me = kb.me();
    // rosie: What is the name of the white cluster on the table?  human: "Rosie's mug"
    kb.add(
        &me,
        &["<obj01> rdfs:label \"Rosie's mug\""],
        Profile::LongTerm,
    )
    .expect("label");
    // What kind of object is "Rosie's mug"?  human: Mug
    kb.add(&me, &["<obj01> a kb:Mug"], Profile::LongTerm)
        .expect("type");
    // What is a Mug?  human: Tableware
    let change = kb
        .safe_add(
            &me,
            &["kb:Mug rdfs:subClassOf kb:Tableware"],
            Profile::LongTerm,
        )
        .expect("Mug is a Tableware");
    assert_eq!(change.asserted.len(), 1);
    let instances = kb.instances_of(&me, "kb:Tableware").expect("instances");
    assert!(instances.contains(&iri("obj01")), "{instances:?}");
    let classes = locals(&kb.classes_of(&me, "<obj01>").expect("classes"));
    for c in ["Mug", "Tableware", "Artifact"] {
        assert!(classes.contains(&c.to_owned()), "{c} in {classes:?}");
    }
    // "my laptop" is a Computer, a Computer is an Artifact.
    kb.add(
        &me,
        &["<obj02> rdfs:label \"my laptop\"", "<obj02> a kb:Computer"],
        Profile::LongTerm,
    )
    .expect("laptop");
    // The odd objects: neither Tableware nor Food.
    let odd = kb
        .find(
            &me,
            &["?x"],
            &["?x a kb:Artifact", "?x rdfs:label ?name"],
            &["NOT EXISTS { ?x a kb:Tableware } && NOT EXISTS { ?x a kb:Food }"],
        )
        .expect("find odd objects");
    assert_eq!(names(&odd, "x"), ["obj02"]);
    let ancestors = kb
        .common_ancestors(&me, "<obj01>", "<obj02>")
        .expect("ancestors");
    assert!(ancestors.contains(&iri("kb:Artifact")), "{ancestors:?}");
    assert!(!ancestors.contains(&iri("kb:Tableware")), "{ancestors:?}");
    let class_ancestors = kb
        .common_ancestors(&me, "kb:Mug", "kb:Computer")
        .expect("ancestors");
    assert!(
        class_ancestors.contains(&iri("kb:Artifact")),
        "{class_ancestors:?}"
    );
}

#[test]
fn find_takes_partial_statements_and_filters() {
    let clock = ManualClock::new(1_000);
    let (_dir, mut kb) = kb_with(&clock);
    let me = kb.me();
    kb.add(
        &me,
        &[
            "<a> kb:weight 120",
            "<b> kb:weight 150",
            "<c> kb:weight 90.5",
            "<a> kb:isOn <table>",
            "<b> kb:isOn <table>",
            "<c> kb:isOn <shelf>",
        ],
        Profile::LongTerm,
    )
    .expect("add");
    let cases: &[(&[&str], &[&str], &[&str])] = &[
        (&["?x kb:isOn <table>"], &[], &["a", "b"]),
        (&["?x kb:weight ?w"], &["w < 150"], &["a", "c"]),
        (&["?x kb:weight ?w"], &["?w < 150"], &["a", "c"]),
        (
            &["?x kb:isOn <table>", "?x kb:weight ?w"],
            &["weight_ok(w)"],
            &[],
        ),
        (
            &["?x kb:isOn <table>", "?x kb:weight ?w"],
            &["w >= 150"],
            &["b"],
        ),
        (&["?x kb:isOn ?y"], &["?y = <shelf>"], &["c"]),
    ];
    for (patterns, filters, expected) in cases {
        let got = kb.find(&me, &["?x"], patterns, filters);
        match got {
            Ok(b) => assert_eq!(names(&b, "x"), *expected, "{patterns:?} {filters:?}"),
            Err(KbError::Query { .. }) if expected.is_empty() => {}
            Err(e) => panic!("{patterns:?} {filters:?}: {e}"),
        }
    }
    // A ground pattern tells whether a fact holds.
    assert!(kb.exists(&me, &["<a> kb:isOn <table>"]).expect("exists"));
    assert!(!kb.exists(&me, &["<c> kb:isOn <table>"]).expect("exists"));
    // Bad statements are errors that say why, not empty results.
    for bad in ["?x isOn <table>", "?x kb:isOn", "?x unknown:p ?y"] {
        assert!(
            matches!(
                kb.find(&me, &[], &[bad], &[]),
                Err(KbError::Statement { .. })
            ),
            "{bad}"
        );
    }
    // Pattern removal: every asserted fact it matches.
    kb.remove(&me, &["?x kb:isOn <table>"]).expect("remove");
    let left = kb
        .find(&me, &["?x"], &["?x kb:isOn ?y"], &[])
        .expect("find");
    assert_eq!(names(&left, "x"), ["c"]);
}

#[test]
fn safe_add_refuses_what_the_ontology_forbids() {
    let clock = ManualClock::new(1_000);
    let (_dir, mut kb) = kb_with(&clock);
    let me = kb.me();
    kb.add(&me, &["<banana01> a kb:Banana"], Profile::LongTerm)
        .expect("add");
    // A Vehicle is disjoint with Food; a Banana is a Food by inheritance.
    let refused = kb.safe_add(
        &me,
        &["<banana01> a <http://example.org/test#Vehicle>"],
        Profile::LongTerm,
    );
    assert!(
        matches!(
            contradiction(&refused),
            Some(Contradiction::Disjoint { .. })
        ),
        "{refused:?}"
    );
    // isVisible ranges over booleans.
    let refused = kb.safe_add(&me, &["<banana01> kb:isVisible \"yes\""], Profile::LongTerm);
    assert!(
        matches!(contradiction(&refused), Some(Contradiction::Range { .. })),
        "{refused:?}"
    );
    // Nothing of the refused statements stayed, inferred or asserted.
    let classes = locals(&kb.classes_of(&me, "<banana01>").expect("classes"));
    assert!(!classes.contains(&"Vehicle".to_owned()), "{classes:?}");
    assert!(
        kb.find(&me, &[], &["<banana01> kb:isVisible ?v"], &[])
            .expect("find")
            .is_empty()
    );
    // A consistent safe add goes through; plain add does not check.
    kb.safe_add(&me, &["<banana01> kb:isVisible true"], Profile::LongTerm)
        .expect("consistent");
    kb.add(&me, &["<banana01> kb:isVisible false"], Profile::LongTerm)
        .expect("plain add stores contradictions");
    let values = kb
        .find(&me, &["?v"], &["<banana01> kb:isVisible ?v"], &[])
        .expect("find");
    assert_eq!(values.len(), 2);
}

#[test]
fn removal_takes_away_inferences_that_no_longer_hold() {
    let clock = ManualClock::new(1_000);
    let (_dir, mut kb) = kb_with(&clock);
    let me = kb.me();
    let t = "<http://example.org/test#";
    kb.add(
        &me,
        &[
            &format!("{t}Gadget> rdfs:subClassOf {t}Thing>"),
            &format!("{t}Widget> rdfs:subClassOf {t}Gadget>"),
            &format!("<w1> a {t}Widget>"),
            &format!("<w1> a {t}Gadget>"),
            "<a> kb:isNextTo <b>",
        ],
        Profile::LongTerm,
    )
    .expect("add");
    let thing = format!("{t}Thing>");
    assert_eq!(
        locals(&kb.instances_of(&me, &thing).expect("instances")),
        ["w1"]
    );
    // w1 is still a Gadget (asserted) after the Widget link goes, so still a Thing.
    kb.remove(&me, &[&format!("{t}Widget> rdfs:subClassOf {t}Gadget>")])
        .expect("remove");
    assert_eq!(
        locals(&kb.instances_of(&me, &thing).expect("instances")),
        ["w1"]
    );
    let change = kb
        .remove(&me, &[&format!("<w1> a {t}Gadget>")])
        .expect("remove");
    assert!(kb.instances_of(&me, &thing).expect("instances").is_empty());
    assert_eq!(change.retracted.len(), 1);
    assert!(
        change.lost.iter().any(|t| t.to_string().contains("Thing")),
        "{change:?}"
    );
    // Symmetric pairs go together.
    assert!(kb.exists(&me, &["<b> kb:isNextTo <a>"]).expect("exists"));
    kb.remove(&me, &["<a> kb:isNextTo <b>"]).expect("remove");
    assert!(!kb.exists(&me, &["<b> kb:isNextTo <a>"]).expect("exists"));
    assert!(!kb.exists(&me, &["<a> kb:isNextTo <b>"]).expect("exists"));
}

#[test]
fn sparql_sees_every_model_and_each_one_apart() {
    let clock = ManualClock::new(1_000);
    let (_dir, mut kb) = kb_with(&clock);
    let me = kb.me();
    let tom = model("tom");
    kb.add(
        &me,
        &["<vt2> kb:isVisible true", "<vt2> a kb:VideoTape"],
        Profile::LongTerm,
    )
    .expect("add");
    kb.add(&tom, &["<vt2> kb:isVisible false"], Profile::LongTerm)
        .expect("add");
    let count = |kb: &mut Kb, q: &str| -> usize {
        match kb.query(q).expect("query") {
            oxigraph::sparql::QueryResults::Solutions(s) => s.count(),
            _ => panic!("select"),
        }
    };
    assert_eq!(
        count(
            &mut kb,
            "SELECT ?v WHERE { <https://kb.example.org/demo/vt2> kb:isVisible ?v }"
        ),
        2
    );
    let in_tom = format!(
        "SELECT ?v WHERE {{ GRAPH {} {{ ?x kb:isVisible ?v }} }}",
        kb.model_graph(&tom)
    );
    assert_eq!(count(&mut kb, &in_tom), 1);
    // Inferred types are in the model's inferred graph, not its own.
    let inferred = format!(
        "ASK {{ GRAPH {} {{ <https://kb.example.org/demo/vt2> a kb:Artifact }} }}",
        kb.inferred_graph(&me)
    );
    assert!(matches!(
        kb.query(&inferred).expect("ask"),
        oxigraph::sparql::QueryResults::Boolean(true)
    ));
    match kb
        .query_model(&tom, "SELECT ?v WHERE { ?x kb:isVisible ?v }")
        .expect("query")
    {
        oxigraph::sparql::QueryResults::Solutions(s) => assert_eq!(s.count(), 1),
        _ => panic!("select"),
    }
    assert!(matches!(
        kb.query("SELECT ?x WHERE { ?x }"),
        Err(KbError::Query { .. })
    ));
}

#[test]
fn a_knowledge_base_can_move_to_another_thread() {
    fn assert_send<T: Send>() {}
    assert_send::<Kb>();
    let clock = ManualClock::new(0);
    let (_dir, mut kb) = kb_with(&clock);
    let handle = std::thread::spawn(move || {
        let me = kb.me();
        kb.add(&me, &["<a> kb:isOn <table>"], Profile::LongTerm)
            .expect("add");
        kb.exists(&me, &["<a> kb:isOn <table>"]).expect("exists")
    });
    assert!(handle.join().expect("thread"));
}
