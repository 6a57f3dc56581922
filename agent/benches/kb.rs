//! Benchmark of the robot's local knowledge base (issue 4): on a base of
//! 100,000 asserted facts with reasoning, the latency of a two-pattern
//! find, of a SPARQL query, and of adding a fact and seeing its inferences
//! and events. Prints p50/p90/p99 and ratios against a baseline measured
//! in the same run: the same two-pattern query on a bare oxigraph store
//! holding the same facts without the knowledge base around it.
//!
//! `KB_BENCH_FACTS=2000 cargo bench -p fleetkb-agent --bench kb` runs a
//! quick smoke version.

mod support;

use fleetkb_agent::kb::{EventKind, Kb, ManualClock, Profile, Trigger};
use oxigraph::model::{GraphName, NamedNode, Quad};
use oxigraph::sparql::{QueryResults, SparqlEvaluator};
use oxigraph::store::Store;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use support::{Percentiles, add_in_batches, fresh_kb, size_from_env, us};

const KB: &str = "https://w3id.org/fleetkb#";
const BASE: &str = "https://kb.example.org/demo/";
const CLASSES: [&str; 8] = [
    "Mug",
    "Cup",
    "Plate",
    "Banana",
    "Apple",
    "VideoTape",
    "Box",
    "Bottle",
];
const COLOURS: [&str; 5] = ["red", "green", "blue", "yellow", "white"];

fn tbox() -> String {
    format!(
        "@prefix kb: <{KB}> . @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
         @prefix owl: <http://www.w3.org/2002/07/owl#> .
         kb:Tableware rdfs:subClassOf kb:Artifact . kb:Artifact rdfs:subClassOf kb:PhysicalObject .
         kb:Mug rdfs:subClassOf kb:Tableware . kb:Cup rdfs:subClassOf kb:Tableware .
         kb:Plate rdfs:subClassOf kb:Tableware . kb:Bottle rdfs:subClassOf kb:Tableware .
         kb:Fruit rdfs:subClassOf kb:Food . kb:Food rdfs:subClassOf kb:PhysicalObject .
         kb:Banana rdfs:subClassOf kb:Fruit . kb:Apple rdfs:subClassOf kb:Fruit .
         kb:VideoTape rdfs:subClassOf kb:Artifact . kb:Box rdfs:subClassOf kb:Artifact .
         kb:Table rdfs:subClassOf kb:Artifact .
         kb:isNextTo a owl:SymmetricProperty . kb:isOn rdfs:range kb:PhysicalObject .
         kb:isVisible a owl:FunctionalProperty ."
    )
}

/// Five facts per object: type, isOn, hasColor, weight, isVisible; and an
/// isNextTo every tenth object.
fn statements(objects: usize, tables: usize) -> Vec<String> {
    let mut out = Vec::with_capacity(objects * 5);
    for i in 0..objects {
        let o = format!("<obj{i}>");
        out.push(format!("{o} a kb:{}", CLASSES[i % CLASSES.len()]));
        out.push(format!("{o} kb:isOn <table{}>", i % tables));
        out.push(format!(
            "{o} kb:hasColor kb:{}",
            COLOURS[(i / 3) % COLOURS.len()]
        ));
        out.push(format!("{o} kb:weight {}", 50 + (i * 37) % 400));
        out.push(format!("{o} kb:isVisible {}", i % 4 != 0));
        if i % 10 == 0 && i + 1 < objects {
            out.push(format!("{o} kb:isNextTo <obj{}>", i + 1));
        }
    }
    out
}

fn report(name: &str, samples: Vec<Duration>, budget_ms: f64) -> Duration {
    let Percentiles { p50, p90, p99 } = Percentiles::of(samples);
    let verdict = if us(p50) < budget_ms * 1000.0 {
        "ok"
    } else {
        "OVER BUDGET"
    };
    println!(
        "{name:<48} p50 {:>9.1} us  p90 {:>9.1} us  p99 {:>9.1} us  (budget p50 < {budget_ms} ms: {verdict})",
        us(p50),
        us(p90),
        us(p99)
    );
    p50
}

fn main() {
    let facts_wanted = size_from_env("KB_BENCH_FACTS", 100_000);
    let objects = (facts_wanted * 10 / 51).max(10);
    let tables = (objects / 20).max(1);
    let iterations = 1000;

    let clock = ManualClock::new(1_700_000_000_000);
    let (dir, mut kb) = fresh_kb(Arc::new(clock.clone()));
    kb.extend_ontology(&tbox()).expect("tbox");
    let me = kb.me();

    let all = statements(objects, tables);
    let start = Instant::now();
    add_in_batches(&mut kb, &me, &all);
    let load = start.elapsed();
    let (asserted, inferred) = kb.model_size(&me);
    println!(
        "local base: {asserted} asserted facts, {inferred} inferred, loaded in {:.2} s ({:.1} us per fact)",
        load.as_secs_f64(),
        us(load) / asserted as f64
    );
    let start = Instant::now();
    drop(kb);
    let mut kb = Kb::open(dir.path(), Arc::new(clock.clone())).expect("reopen");
    println!(
        "reopen (snapshot + journal, re-reasoning): {:.2} s",
        start.elapsed().as_secs_f64()
    );

    // 1. find with two patterns.
    let mut samples = Vec::with_capacity(iterations);
    let mut hits = 0;
    for i in 0..iterations {
        let on = format!("?x kb:isOn <table{}>", i % tables);
        let start = Instant::now();
        let found = kb
            .find(&me, &["?x"], &[&on, "?x a kb:Tableware"], &[])
            .expect("find");
        samples.push(start.elapsed());
        hits += found.len();
    }
    println!(
        "  (find returned {:.1} bindings on average; Tableware comes from inference)",
        hits as f64 / iterations as f64
    );
    let find_p50 = report("find: ?x isOn <tableN> . ?x a Tableware", samples, 1.0);

    // 1b. find with a filter.
    let mut samples = Vec::with_capacity(iterations);
    for i in 0..iterations {
        let on = format!("?x kb:isOn <table{}>", i % tables);
        let start = Instant::now();
        kb.find(&me, &["?x"], &[&on, "?x kb:weight ?w"], &["w < 150"])
            .expect("find");
        samples.push(start.elapsed());
    }
    report(
        "find: ?x isOn <tableN> . ?x weight ?w, w < 150",
        samples,
        1.0,
    );

    // 2. SPARQL over the model.
    let mut samples = Vec::with_capacity(iterations);
    for i in 0..iterations {
        let q = format!(
            "SELECT ?x ?c WHERE {{ ?x kb:isOn <{BASE}table{}> . ?x kb:hasColor ?c }}",
            i % tables
        );
        let start = Instant::now();
        match kb.query_model(&me, &q).expect("query") {
            QueryResults::Solutions(s) => {
                let _ = s.count();
            }
            _ => unreachable!("select"),
        }
        samples.push(start.elapsed());
    }
    report("SPARQL (model dataset): isOn . hasColor", samples, 1.0);

    // 2b. SPARQL over the whole base (union default graph).
    let mut samples = Vec::with_capacity(iterations);
    for i in 0..iterations {
        let q = format!(
            "SELECT ?x WHERE {{ ?x kb:isOn <{BASE}table{}> . ?x a kb:Food }}",
            i % tables
        );
        let start = Instant::now();
        match kb.query(&q).expect("query") {
            QueryResults::Solutions(s) => {
                let _ = s.count();
            }
            _ => unreachable!("select"),
        }
        samples.push(start.elapsed());
    }
    report("SPARQL (union of all graphs): isOn . a Food", samples, 1.0);

    // 3. Add a fact, see its inferences and events. Ten subscriptions on
    // different patterns; the one on Tableware fires through inference.
    let fired = Arc::new(AtomicUsize::new(0));
    for p in [
        "kb:looksAt",
        "kb:pointsAt",
        "kb:canReach",
        "kb:isIn",
        "kb:isNear",
        "kb:isFar",
        "kb:isBehind",
        "kb:isLeftOf",
        "kb:isRightOf",
    ] {
        kb.subscribe(
            &me,
            &[&format!("?a {p} ?b")],
            EventKind::BecomesTrue,
            Trigger::Repeat,
            Box::new(|_| {}),
        )
        .expect("subscribe");
    }
    let counter = Arc::clone(&fired);
    kb.subscribe(
        &me,
        &["?x a kb:Tableware", "?x kb:isOn <newtable>"],
        EventKind::BecomesTrue,
        Trigger::Repeat,
        Box::new(move |_| {
            counter.fetch_add(1, Ordering::SeqCst);
        }),
    )
    .expect("subscribe");
    let mut samples = Vec::with_capacity(iterations);
    let mut inferred_seen = 0;
    for i in 0..iterations {
        let o = format!("<new{i}>");
        kb.add(
            &me,
            &[&format!("{o} kb:isOn <newtable>")],
            Profile::ShortTerm,
        )
        .expect("add");
        let start = Instant::now();
        let change = kb
            .add(&me, &[&format!("{o} a kb:Mug")], Profile::ShortTerm)
            .expect("add");
        samples.push(start.elapsed());
        inferred_seen += change.inferred.len();
    }
    println!(
        "  ({:.1} inferred facts per add; {} events fired through inference for {iterations} adds)",
        inferred_seen as f64 / iterations as f64,
        fired.load(Ordering::SeqCst)
    );
    let add_p50 = report("add <newN> a Mug + inferences + events", samples, 5.0);

    // 3b. Expiry of those facts (consequences and events follow).
    clock.advance(Duration::from_secs(11));
    let start = Instant::now();
    kb.tick().expect("tick");
    println!(
        "tick expiring {} short-term facts with their inferences: {:.1} ms",
        2 * iterations,
        start.elapsed().as_secs_f64() * 1e3
    );

    // 3c. Remove a fact (delete and rederive).
    let mut samples = Vec::with_capacity(200);
    for i in 0..200 {
        let s = format!("<obj{}> kb:isOn <table{}>", i * 7, (i * 7) % tables);
        let start = Instant::now();
        kb.remove(&me, &[&s]).expect("remove");
        samples.push(start.elapsed());
    }
    report("remove <objN> isOn <tableN> (DRed)", samples, 5.0);

    // Baseline: the same two-pattern query on a bare store with the
    // closure in one graph, no knowledge base around it.
    let store = Store::new().expect("store");
    let g = GraphName::NamedNode(NamedNode::new_unchecked(format!("{BASE}bare")));
    let mut quads = Vec::new();
    let closure = kb
        .query_model(&me, "CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }")
        .expect("construct");
    if let QueryResults::Graph(triples) = closure {
        for t in triples {
            let t = t.expect("triple");
            quads.push(Quad::new(t.subject, t.predicate, t.object, g.clone()));
        }
    }
    store.extend(quads).expect("bare load");
    let mut samples = Vec::with_capacity(iterations);
    for i in 0..iterations {
        let q = format!(
            "SELECT ?x WHERE {{ ?x <{KB}isOn> <{BASE}table{}> . ?x a <{KB}Tableware> }}",
            i % tables
        );
        let start = Instant::now();
        let mut prepared = SparqlEvaluator::new().parse_query(&q).expect("parse");
        prepared.dataset_mut().set_default_graph(vec![g.clone()]);
        match prepared.on_store(&store).execute().expect("run") {
            QueryResults::Solutions(s) => {
                let _ = s.count();
            }
            _ => unreachable!("select"),
        }
        samples.push(start.elapsed());
    }
    let bare_p50 = report(
        "baseline: same query on a bare oxigraph store",
        samples,
        1.0,
    );
    println!(
        "ratios: find / bare query = {:.2}; add+events / find = {:.2}",
        us(find_p50) / us(bare_p50),
        us(add_p50) / us(find_p50)
    );
}
