//! Benchmark of dialogue grounding (issue 13): with 1,000 objects in the
//! speaker's model (types, colours, supports, visibility) on the bundled
//! ontology, the latency of a grounded utterance from text to answer:
//! a statement, an order (a desire stated in two models), a where- and a
//! what-question, each resolving one object among the 1,000. Prints
//! p50/p90/p99 against the budget (p50 <= 10 ms) and the ratio to a
//! baseline measured in the same run: the one `find` that the group's
//! description costs on the same knowledge base.
//!
//! `DIALOGUE_BENCH_OBJECTS=100 cargo bench -p fleetkb-agent --bench dialogue`
//! runs a quick smoke version.

use fleetkb_agent::dialogue::Dialogue;
mod support;

use fleetkb_agent::kb::{ManualClock, ModelId, Profile};
use std::sync::Arc;
use std::time::{Duration, Instant};
use support::{Percentiles, fresh_kb, ms, size_from_env};

const CLASSES: [&str; 8] = [
    "Mug",
    "Cup",
    "Plate",
    "Apple",
    "VideoTape",
    "Box",
    "Bottle",
    "Book",
];
const COLOURS: [&str; 4] = ["red", "blue", "white", "black"];

fn report(name: &str, samples: Vec<Duration>, baseline: Duration) -> Duration {
    let Percentiles { p50, p90, p99 } = Percentiles::of(samples);
    let verdict = if ms(p50) <= 10.0 { "ok" } else { "OVER" };
    println!(
        "{name:<44} p50 {:>7.2} ms  p90 {:>7.2} ms  p99 {:>7.2} ms  x{:>5.1} baseline  (budget p50 <= 10 ms: {verdict})",
        ms(p50),
        ms(p90),
        ms(p99),
        p50.as_secs_f64() / baseline.as_secs_f64().max(1e-9),
    );
    p50
}

fn main() {
    let objects = size_from_env("DIALOGUE_BENCH_OBJECTS", 1000);
    let rounds = if objects < 1000 { 20 } else { 200 };
    let (_dir, mut kb) = fresh_kb(Arc::new(ManualClock::new(0)));
    let tom = ModelId::new("tom").expect("model");
    let mut facts = vec!["<tom> a kb:Human".to_owned()];
    for t in 0..10 {
        facts.push(format!("<table{t}> a kb:Table"));
    }
    for i in 0..objects {
        let o = format!("<obj{i}>");
        facts.push(format!("{o} a kb:{}", CLASSES[i % CLASSES.len()]));
        facts.push(format!(
            "{o} kb:hasColor kb:{}",
            COLOURS[(i / 8) % COLOURS.len()]
        ));
        facts.push(format!("{o} kb:isOn <table{}>", i % 10));
        facts.push(format!("{o} kb:isVisible {}", i % 7 != 0));
    }
    // The ones the utterances are about: unique by class or colour.
    facts.extend(
        [
            "<banana1> a kb:Banana",
            "<banana1> kb:hasColor kb:green",
            "<banana1> kb:isOn <table3>",
            "<banana1> kb:isVisible true",
            "<tray> a kb:Plate",
            "<tray> kb:hasColor kb:yellow",
            "<tape9> a kb:VideoTape",
            "<tape9> kb:hasColor kb:green",
            "<tape9> kb:isOn <tray>",
        ]
        .map(str::to_owned),
    );
    let refs: Vec<&str> = facts.iter().map(String::as_str).collect();
    let t = Instant::now();
    kb.add(&tom, &refs, Profile::LongTerm).expect("facts");
    println!(
        "speaker's model: {} objects, {} facts asserted, loaded in {:.0} ms",
        objects,
        facts.len(),
        ms(t.elapsed())
    );

    // Baseline: the description's one query, on the same knowledge base.
    let mut base = Vec::new();
    for _ in 0..rounds {
        let t = Instant::now();
        let found = kb
            .find(
                &tom,
                &["?x"],
                &["?x a kb:Banana", "?x kb:hasColor kb:green"],
                &[],
            )
            .expect("find");
        base.push(t.elapsed());
        assert_eq!(found.len(), 1);
    }
    let baseline = Percentiles::of(base.clone()).p50;
    report(
        "baseline: find ?x a Banana ; hasColor green",
        base,
        baseline,
    );

    let mut dialogue = Dialogue::new();
    for (text, expected) in [
        ("The green banana is big.", "Ok."),
        ("Give me the green banana.", "I will."),
        (
            "Where is the green banana?",
            "The green banana is on the table.",
        ),
        ("What is on the yellow plate?", "The video tape."),
    ] {
        let mut samples = Vec::new();
        for _ in 0..rounds {
            let t = Instant::now();
            let reply = dialogue.say(&mut kb, "tom", text, "en").expect("say");
            samples.push(t.elapsed());
            assert_eq!(reply.text(), expected, "{text}");
        }
        report(&format!("say {text:?}"), samples, baseline);
    }
}
