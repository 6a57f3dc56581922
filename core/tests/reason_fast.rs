//! The reasoner's fast path (instance data over the compiled ontology)
//! against the full `reasonable` pass: the same inferred triples and the
//! same diagnostics, on the bundled ontology and on ORO + SOMA + DUL, on
//! generated scenes and on data touching every class and property of the
//! ontology; and the incremental materialization against reasoning from
//! scratch.

use fleetkb_core::rdf_input::{RdfSyntax, parse_triples};
use fleetkb_core::reason::{Inference, Reasoner};
use oxigraph::model::{Literal, NamedNode, NamedOrBlankNode, Term, Triple};
use std::collections::{BTreeSet, HashSet};

mod support {
    pub mod reason_scene;
}
use support::reason_scene::{EX, iri, real_tbox, scene};

const TYPE: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";
const XSD: &str = "http://www.w3.org/2001/XMLSchema#";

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

/// A deterministic pseudo-random sequence (64-bit LCG).
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 33) as usize) % n.max(1)
    }
}

/// Data touching every named class and property of `tbox`: one instance
/// per class, and for every property triples between random instances and
/// a few literals (well-formed and not), so that domains, ranges, inverses,
/// restrictions and disjointness all get exercised. The property triples
/// link only `linked` of the instances: in DUL nearly every property is
/// below `dul:associatedWith`, symmetric and transitive, so linked
/// instances close into a clique (n² triples, n³ work for any engine).
fn everything(tbox: &[Triple], per_property: usize, linked: usize, seed: u64) -> Vec<Triple> {
    let mut classes: BTreeSet<&str> = BTreeSet::new();
    let mut props: BTreeSet<&str> = BTreeSet::new();
    for t in tbox {
        let (NamedOrBlankNode::NamedNode(s), Term::NamedNode(o)) = (&t.subject, &t.object) else {
            continue;
        };
        if t.predicate.as_str() == TYPE {
            match o.as_str().rsplit('#').next() {
                Some("Class") => {
                    classes.insert(s.as_str());
                }
                Some(
                    "ObjectProperty" | "DatatypeProperty" | "TransitiveProperty"
                    | "SymmetricProperty" | "FunctionalProperty",
                ) => {
                    props.insert(s.as_str());
                }
                _ => {}
            }
        }
    }
    let ty = iri(TYPE.to_owned());
    let mut rng = Lcg(seed);
    let mut out = Vec::new();
    let instances: Vec<NamedNode> = classes
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let x = iri(format!("{EX}x{i}"));
            out.push(Triple::new(x.clone(), ty.clone(), iri((*c).to_owned())));
            x
        })
        .collect();
    let literals = [
        Literal::new_typed_literal("12", iri(format!("{XSD}integer"))),
        Literal::new_typed_literal("1.5", iri(format!("{XSD}integer"))),
        Literal::new_typed_literal("99999999999", iri(format!("{XSD}int"))),
        Literal::new_simple_literal("text"),
        Literal::new_language_tagged_literal("mot", "fr").expect("valid tag"),
        Literal::from(true),
    ];
    let step = (instances.len() / linked.max(1)).max(1);
    let linked: Vec<&NamedNode> = instances.iter().step_by(step).collect();
    for p in &props {
        let p = iri((*p).to_owned());
        for _ in 0..per_property {
            let s = linked[rng.below(linked.len())].clone();
            let o: Term = if rng.below(5) == 0 {
                literals[rng.below(literals.len())].clone().into()
            } else {
                linked[rng.below(linked.len())].clone().into()
            };
            out.push(Triple::new(s, p.clone(), o));
        }
    }
    out
}

fn show(ts: &[Triple]) -> String {
    ts.iter()
        .take(20)
        .map(|t| format!("  {t} ."))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The one comparison: equal triples and equal diagnostics, with the
/// differences printed when they are not.
fn assert_same(what: &str, fast: &Inference, full: &Inference) {
    let f: HashSet<&Triple> = fast.triples.iter().collect();
    let g: HashSet<&Triple> = full.triples.iter().collect();
    let only_fast: Vec<Triple> = f.difference(&g).map(|t| (*t).clone()).collect();
    let only_full: Vec<Triple> = g.difference(&f).map(|t| (*t).clone()).collect();
    assert!(
        only_fast.is_empty() && only_full.is_empty(),
        "{what}: {} triples only in the fast path:\n{}\n{} only in the full pass:\n{}",
        only_fast.len(),
        show(&only_fast),
        only_full.len(),
        show(&only_full)
    );
    assert_eq!(fast.triples, full.triples, "{what}: same order");
    assert_eq!(fast.diagnostics, full.diagnostics, "{what}: diagnostics");
}

fn check(what: &str, reasoner: &Reasoner, data: &[Triple]) -> Inference {
    let fast = reasoner
        .infer_fast(data)
        .unwrap_or_else(|| panic!("{what}: instance data takes the fast path"));
    let full = reasoner.infer_full(data);
    assert_same(what, &fast, &full);
    fast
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

#[test]
fn the_fast_path_agrees_with_the_full_pass_on_oro_soma_and_dul() {
    let tbox = real_tbox();
    let reasoner = Reasoner::new(tbox.clone());
    let scene = check("scene of 2,000 objects", &reasoner, &scene(2_000));
    assert!(scene.triples.len() > 50_000, "{}", scene.triples.len());
    for seed in [1, 2] {
        let data = everything(&tbox, 2, 120, seed);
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

    // Adding schema recomputes, and still agrees.
    let schema = turtle("ex:Teapot rdfs:subClassOf kb:Cup . ex:t a ex:Teapot .");
    let delta = m.add(&schema);
    assert!(delta.recomputed && !m.is_incremental());
    assert!(
        delta
            .inferred
            .iter()
            .any(|t| t.to_string().contains("<http://x/t> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <https://w3id.org/fleetkb#Tableware>"))
    );
}

#[test]
fn each_compiled_rule_agrees_with_the_full_pass() {
    // (rule, ontology, instance data); each case must infer something or
    // report something, and both paths must agree.
    let cases = [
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
    ];
    for (rule, tbox, data) in cases {
        let reasoner = Reasoner::new(turtle(&format!(
            "@prefix rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#> . {tbox}"
        )));
        let data = turtle(data);
        let alone = reasoner.infer_full(&[]);
        let inference = check(rule, &reasoner, &data);
        assert!(
            inference.triples.len() > alone.triples.len()
                || inference.diagnostics.len() > alone.diagnostics.len(),
            "{rule}: the data entails something"
        );
    }
}
