//! Benchmark of the semantics layer: the reasoning closure of ORO + SOMA
//! (+ DUL) + the bundled ontology + N instances, and validation of a large
//! item, each printed with a ratio against a baseline measured in the same
//! run.
//!
//! `cargo bench -p fleetkb-core --bench reason` runs the full sizes
//! (10,000 instances, a 200,000-triple plan). Run any other way (as
//! `cargo test --benches` does, without `--bench`) it runs a smoke pass with
//! small sizes, so the code is exercised in tests without costing time.
//! Figures: the closure is compared with `reasonable` on the TBox alone
//! (what the instances add) and with one full `reasonable` pass over TBox
//! and instances (what it cost before the TBox was compiled); adding one
//! fact to a materialized base of ~100,000 facts is timed fact by fact;
//! validation is compared with parsing the same canonical lines back into
//! triples (what the hub does anyway on every push) and with merely
//! splitting them into terms (the least any validator does).
//!
//! The ontologies are the corpus's (`FLEETKB_TEST_DATA`, else
//! `../shared/data`; `testsuite/fetch-corpus.sh` fetches them): without
//! them the benchmark stops at once and says where it looked.

use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::ItemKind;
use fleetkb_core::reason::Reasoner;
use fleetkb_core::validate::validate_item;
use oxigraph::model::{Literal, NamedNode, Triple};
use std::time::{Duration, Instant};

#[path = "../tests/support/reason_scene.rs"]
mod reason_scene;
use reason_scene::{EX, iri, real_tbox, scene};

const KB: &str = "https://w3id.org/fleetkb#";
const RDF_TYPE: &str = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";

fn kb(local: &str) -> NamedNode {
    iri(format!("{KB}{local}"))
}

/// A plan item of about `target` triples: one root, two roles, steps of
/// five triples each.
fn big_plan(target: usize) -> CanonicalGraph {
    let base = "https://kb.example.org/demo/plans/big";
    let ty = iri(RDF_TYPE.to_owned());
    let root = iri(base.to_owned());
    let mut out = vec![
        Triple::new(root.clone(), ty, kb("SharedPlan")),
        Triple::new(
            root.clone(),
            iri("http://www.w3.org/2000/01/rdf-schema#label".to_owned()),
            Literal::new_simple_literal("big plan"),
        ),
    ];
    for r in ["robert", "larry"] {
        let role = iri(format!("{base}#{r}"));
        out.push(Triple::new(root.clone(), kb("hasRole"), role.clone()));
        out.push(Triple::new(
            role,
            kb("name"),
            Literal::new_simple_literal(r),
        ));
    }
    let steps = target.saturating_sub(out.len()) / 5;
    for i in 0..steps {
        let s = iri(format!("{base}#s{i}"));
        out.push(Triple::new(root.clone(), kb("hasStep"), s.clone()));
        out.push(Triple::new(s.clone(), kb("order"), Literal::from(i as i64)));
        out.push(Triple::new(s.clone(), kb("invokes"), kb("grasp")));
        let who = if i % 2 == 0 { "robert" } else { "larry" };
        out.push(Triple::new(
            s.clone(),
            kb("performedBy"),
            iri(format!("{base}#{who}")),
        ));
        if i > 0 {
            out.push(Triple::new(
                s,
                kb("dependsOn"),
                iri(format!("{base}#s{}", i - 1)),
            ));
        }
    }
    CanonicalGraph::from_triples(out, "https://kb.example.org/demo/.well-known/genid/")
}

/// The median of `runs` timings of `f`.
fn median(runs: usize, mut f: impl FnMut()) -> Duration {
    let mut times: Vec<Duration> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed()
        })
        .collect();
    times.sort();
    times[times.len() / 2]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

fn main() {
    let full = std::env::args().any(|a| a == "--bench");
    let (n, n_base, adds, plan_triples, runs) = if full {
        (10_000, 29_500, 301, 200_000, 5)
    } else {
        (200, 600, 9, 2_000, 1)
    };
    println!(
        "fleetkb-core semantics bench ({} mode)",
        if full { "full" } else { "smoke" }
    );

    let ontologies = fleetkb_testsuite::find_corpus_dir("ontologies").unwrap_or_else(|e| {
        eprintln!("fleetkb-core semantics bench: {e}");
        std::process::exit(2)
    });
    let tbox = real_tbox(&ontologies);
    let data = scene(n);
    let reasoner = Reasoner::new(tbox.clone());

    // The first call closes the TBox with `reasonable` and compiles it.
    let start = Instant::now();
    let _ = reasoner.infer(&[]);
    let compile = start.elapsed();
    let mut tbox_inferred = 0;
    let baseline = median(runs, || {
        tbox_inferred = reasoner.infer_full(&[]).triples.len();
    });
    let mut inference = Default::default();
    let closure = median(runs, || {
        inference = reasoner.infer(&data);
    });
    let inference: fleetkb_core::reason::Inference = inference;
    let mut reference = Default::default();
    let full = median(runs.min(3), || {
        reference = reasoner.infer_full(&data);
    });
    assert_eq!(
        inference, reference,
        "the fast path agrees with the full pass"
    );
    // Sanity: the closure holds the expected entailments.
    let focus = inference
        .triples
        .iter()
        .filter(|t| t.predicate.as_str() == format!("{KB}focusesOn"))
        .count();
    assert_eq!(focus, n.div_ceil(10), "one focusesOn per human");
    println!(
        "reasoning: TBox {} triples + {} instance triples ({} instances) -> {} inferred, {} diagnostics",
        tbox.len(),
        data.len(),
        n,
        inference.triples.len(),
        inference.diagnostics.len()
    );
    println!(
        "reasoning: closure {:.1} ms; baseline TBox alone {:.1} ms ({} inferred); ratio {:.2}x",
        ms(closure),
        ms(baseline),
        tbox_inferred,
        closure.as_secs_f64() / baseline.as_secs_f64().max(1e-9)
    );
    println!(
        "reasoning: one full reasonable pass over TBox + instances {:.1} ms ({:.2}x baseline); fast path {:.1}x faster; TBox compiled once in {:.1} ms",
        ms(full),
        full.as_secs_f64() / baseline.as_secs_f64().max(1e-9),
        full.as_secs_f64() / closure.as_secs_f64().max(1e-9),
        ms(compile)
    );

    // Incremental: one fact added to a materialized base of ~100,000 facts.
    let base = scene(n_base);
    let start = Instant::now();
    let mut m = reasoner.materialize(&base);
    let materialize = start.elapsed();
    assert!(m.is_incremental());
    let mut times: Vec<Duration> = Vec::new();
    let mut inferred = 0;
    for i in 0..adds {
        let fact = nth_fact(i);
        let start = Instant::now();
        let delta = m.add(std::slice::from_ref(&fact));
        times.push(start.elapsed());
        assert!(!delta.recomputed);
        inferred += delta.inferred.len();
    }
    times.sort();
    println!(
        "incremental: {} facts materialized in {:.1} ms; adding one fact: median {:.3} ms, max {:.3} ms ({} adds, {:.1} inferred each); ratio to a fresh closure {:.5}x",
        base.len(),
        ms(materialize),
        ms(times[times.len() / 2]),
        ms(times[times.len() - 1]),
        adds,
        inferred as f64 / adds as f64,
        times[times.len() / 2].as_secs_f64() / closure.as_secs_f64().max(1e-9)
    );

    // And removing each again (delete and rederive), latest first.
    let mut removed_times: Vec<Duration> = Vec::new();
    let mut lost = 0;
    for i in (0..adds).rev() {
        let fact = nth_fact(i);
        let start = Instant::now();
        let delta = m.remove(std::slice::from_ref(&fact));
        removed_times.push(start.elapsed());
        assert!(!delta.recomputed);
        lost += delta.lost.len();
    }
    removed_times.sort();
    println!(
        "incremental: removing one fact again: median {:.3} ms, max {:.3} ms ({:.1} inferences withdrawn each; {} withdrawn, {} added)",
        ms(removed_times[removed_times.len() / 2]),
        ms(removed_times[removed_times.len() - 1]),
        lost as f64 / adds as f64,
        lost,
        inferred
    );

    let plan = big_plan(plan_triples);
    let mut violations = 0;
    let validate = median(runs, || {
        violations = validate_item(ItemKind::Plans, &plan).len();
    });
    assert_eq!(violations, 0, "the generated plan is valid");
    let mut parsed = 0;
    let parse = median(runs, || {
        parsed = plan.triples().len();
    });
    // The least any validator does: find the three terms of every line.
    let mut terms = 0;
    let split = median(runs, || {
        terms = plan
            .lines()
            .iter()
            .map(|l| l.splitn(3, ' ').count())
            .sum::<usize>();
    });
    assert_eq!(terms, 3 * plan.len());
    println!(
        "validation: {} triples in {:.1} ms ({:.0} triples/ms); baseline parsing the same lines {:.1} ms ({} triples); ratio {:.2}x",
        plan.len(),
        ms(validate),
        plan.len() as f64 / ms(validate).max(1e-9),
        ms(parse),
        parsed,
        validate.as_secs_f64() / parse.as_secs_f64().max(1e-9)
    );
    println!(
        "validation: baseline splitting the same lines into terms {:.1} ms; ratio {:.2}x",
        ms(split),
        validate.as_secs_f64() / split.as_secs_f64().max(1e-9)
    );
}

/// The `i`th fact the incremental run adds (and later removes): a new
/// mug, something on a table, or a person pointing, in turn.
fn nth_fact(i: usize) -> Triple {
    let x = iri(format!("{EX}new{i}"));
    match i % 3 {
        0 => Triple::new(x, iri(RDF_TYPE.to_owned()), kb("Mug")),
        1 => Triple::new(x, kb("isOn"), iri(format!("{EX}table{i}"))),
        _ => Triple::new(
            iri(format!("{EX}human{i}")),
            kb("pointsAt"),
            iri(format!("{EX}obj{i}")),
        ),
    }
}
