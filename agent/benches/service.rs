//! Benchmark of `agent serve`'s KB-API socket (issue 12): at 100,000
//! asserted facts, the latency of a find sent over the socket in the
//! framing pykb uses (through the Rust client, `service::KbApiClient`),
//! against the same find called on the library in the same run (the
//! baseline: what the socket, the framing and the ORO names add); the
//! latency from sending an `add` to its event arriving on another
//! connection when the event needs inference; and adding 10,000 facts
//! one call each. Prints p50/p90/p99, ratios and the budgets of the issue
//! (find p50 <= 1 ms, add-to-event <= 5 ms).
//!
//! KnowledgeCore driven by pykb in the same run is
//! `agent/benches/kb_api_vs_knowledgecore.py` (docs/benchmarks.md); the
//! issue's figures for it are printed here for orientation only.
//! `SERVICE_BENCH_FACTS=5000 cargo bench -p
//! fleetkb-agent --bench service` runs a quick smoke version.

mod support;

use fleetkb_agent::kb::SystemClock;
use fleetkb_agent::service::{Holder, KbApiClient, KbLock, Service, ServiceOptions};
use serde_json::json;
use std::sync::Arc;
use std::time::{Duration, Instant};
use support::{Percentiles, add_in_batches, fresh_kb, size_from_env, us};

const CLASSES: [&str; 6] = ["Mug", "Cup", "Plate", "Banana", "Apple", "Box"];

/// Four facts per object (type, isOn, hasColor, isVisible), in the KB's
/// statement syntax.
fn statements(objects: usize, tables: usize) -> Vec<String> {
    let mut out = Vec::with_capacity(objects * 4);
    for i in 0..objects {
        let o = format!("<obj{i}>");
        out.push(format!("{o} a kb:{}", CLASSES[i % CLASSES.len()]));
        out.push(format!("{o} kb:isOn <table{}>", i % tables));
        out.push(format!(
            "{o} kb:hasColor kb:{}",
            ["red", "blue", "green"][i % 3]
        ));
        out.push(format!("{o} kb:isVisible {}", i % 4 != 0));
    }
    out
}

fn report(name: &str, samples: Vec<Duration>, budget_ms: Option<f64>) -> Duration {
    let Percentiles { p50, p90, p99 } = Percentiles::of(samples);
    let verdict = match budget_ms {
        Some(b) if us(p50) <= b * 1000.0 => format!("  (budget p50 <= {b} ms: ok)"),
        Some(b) => format!("  (budget p50 <= {b} ms: OVER BUDGET)"),
        None => String::new(),
    };
    println!(
        "{name:<52} p50 {:>8.1} us  p90 {:>8.1} us  p99 {:>8.1} us{verdict}",
        us(p50),
        us(p90),
        us(p99)
    );
    p50
}

fn main() {
    let facts = size_from_env("SERVICE_BENCH_FACTS", 100_000);
    let objects = (facts / 4).max(10);
    let tables = (objects / 20).max(1);
    let iterations = 1000;

    let (dir, mut kb) = fresh_kb(Arc::new(SystemClock));
    let me = kb.me();
    let all = statements(objects, tables);
    let start = Instant::now();
    add_in_batches(&mut kb, &me, &all);
    let (asserted, inferred) = kb.model_size(&me);
    println!(
        "model: {asserted} asserted facts, {inferred} inferred (bundled ontology), loaded in {:.2} s",
        start.elapsed().as_secs_f64()
    );

    // Baseline: the same find on the library, in this process.
    let mut samples = Vec::with_capacity(iterations);
    for i in 0..iterations {
        let on = format!("?x kb:isOn <table{}>", i % tables);
        let t = Instant::now();
        kb.find(&me, &["x"], &[&on, "?x a kb:Tableware"], &[])
            .expect("find");
        samples.push(t.elapsed());
    }
    let library = report(
        "library find: ?x isOn tableN . ?x a Tableware",
        samples,
        None,
    );

    let lock = KbLock::acquire(dir.path(), &Holder::serving()).expect("lock");
    let service = Service::start(
        kb,
        lock,
        ServiceOptions {
            kb_api: Some("127.0.0.1:0".into()),
            sync_every: None,
            ..ServiceOptions::default()
        },
    )
    .expect("service");
    let addr = service.kb_api_addr().expect("socket");
    let mut client = KbApiClient::connect(addr).expect("connect");

    let mut samples = Vec::with_capacity(iterations);
    let mut hits = 0;
    for i in 0..iterations {
        let patterns = json!([
            format!("?x isOn table{}", i % tables),
            "?x rdf:type Tableware"
        ]);
        let t = Instant::now();
        let found = client
            .call("find", &[patterns, json!(["?x"])])
            .expect("find");
        samples.push(t.elapsed());
        hits += found.as_array().map_or(0, Vec::len);
    }
    println!(
        "  (each find returned {:.1} bindings on average; Tableware comes from inference)",
        hits as f64 / iterations as f64
    );
    let socket = report(
        "socket find (KB-API framing, ORO names)",
        samples,
        Some(1.0),
    );
    println!(
        "  socket / library: {:.2}x",
        socket.as_secs_f64() / library.as_secs_f64()
    );

    // Add-to-event: an add on one connection, the event on another.
    let mut subscriber = KbApiClient::connect(addr).expect("connect");
    subscriber
        .call("subscribe", &[json!(["?x rdf:type Tableware"])])
        .expect("subscribe");
    let rounds = 200;
    let mut samples = Vec::with_capacity(rounds);
    for i in 0..rounds {
        let t = Instant::now();
        client
            .send_raw(
                fleetkb_agent::service::protocol::encode_request(
                    "add",
                    &[json!([format!("newcup{i} rdf:type Mug")])],
                )
                .as_bytes(),
            )
            .expect("send");
        let event = subscriber
            .next_event(Duration::from_secs(30))
            .expect("read")
            .expect("an event");
        samples.push(t.elapsed());
        assert_eq!(event.1, json!([{"x": format!("newcup{i}")}]));
        client.answer().expect("add answered");
    }
    report(
        "add -> event through inference (Mug is Tableware)",
        samples,
        Some(5.0),
    );

    // Bulk: 10,000 facts, one add call each.
    let n = 10_000.min(facts);
    let t = Instant::now();
    for i in 0..n {
        client
            .call(
                "add",
                &[json!([format!("bulk{i} isOn table{}", i % tables)])],
            )
            .expect("add");
    }
    let bulk = t.elapsed();
    println!(
        "{n} facts added one call each over the socket: {:.2} s ({:.0} us per call)",
        bulk.as_secs_f64(),
        us(bulk) / n as f64
    );
    println!(
        "KnowledgeCore 2.8.10 through pykb at 10k facts, as the issue measured it elsewhere (not in this run): find p50 6.3 ms, event ~52 ms, 10k adds 4.5 s"
    );
    service.shutdown().expect("stop");
}
