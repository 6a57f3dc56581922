//! Benchmark: one `SyncClient::sync` of 100 staged changes (100 new
//! `objects` items) to a real hub process on loopback, push and pull
//! together, timed in-process (median and best of several rounds, a fresh
//! batch of 100 each round). Target: under 100 ms. Baseline, measured in
//! the same run against the same hub: the bare push of an equal patch (100
//! new items) with `HubClient::push`, i.e. the HTTP round trip and the
//! hub's commit with none of the robot's own work.
//!
//! Run: `cargo bench --bench agent_sync` (add `-- --smoke` for 3 rounds).

#[path = "../tests/hub_support/mod.rs"]
mod hub_support;

use fleetkb_agent::kb::{Kb, KbConfig, SystemClock};
use fleetkb_agent::sync::SyncClient;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{FleetId, GraphBase, ItemId, ItemKind, ItemRef, MemberId, commit_iri};
use fleetkb_core::patch::{Dataset, Patch, diff};
use fleetkb_core::rdf_input::RdfSyntax;
use std::sync::Arc;
use std::time::{Duration, Instant};

const CHANGES: usize = 100;

fn item(round: usize, i: usize) -> CanonicalGraph {
    let ttl = format!(
        "@prefix kb: <https://w3id.org/fleetkb#> .\n\
         @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n\
         <https://kb.example.org/lab/objects/sig-{round}-{i}> a kb:ObjectSignature ;\n\
           kb:describes <https://kb.example.org/lab/objects/thing-{round}-{i}> ;\n\
           rdfs:label \"thing {round} {i}\"@en .\n"
    );
    CanonicalGraph::parse(ttl.as_bytes(), RdfSyntax::Turtle, "urn:x:").expect("bench item parses")
}

fn main() {
    let smoke = std::env::args().any(|a| a == "--smoke");
    let rounds = if smoke { 3 } else { 15 };
    let tmp = tempfile::tempdir().expect("temp dir");
    let fleets = tmp.path().join("fleets");
    hub_support::write_fleet(&fleets, 1);
    let mut hub = hub_support::start_hub(&tmp.path().join("data"), &fleets);
    let mut config = KbConfig::new(
        &format!("http://{}", hub.addr),
        FleetId::new("lab").expect("fleet"),
        MemberId::new("r1").expect("robot"),
    );
    config.token = Some("tok-r1".into());
    let dir = tmp.path().join("kb");
    Kb::create(&dir, &config).expect("create KB");
    let mut kb = Kb::open(&dir, Arc::new(SystemClock)).expect("open KB");
    let client = SyncClient::new(kb.config()).expect("client");
    client.sync(&mut kb).expect("first sync");
    let mut times = Vec::new();
    let mut bare = Vec::new();
    let base = GraphBase::new("https://kb.example.org/lab/").expect("graph base");
    for round in 0..rounds {
        for i in 0..CHANGES {
            let id = ItemId::new(&format!("bench-{round}-{i}")).expect("id");
            kb.stage_put(ItemKind::Objects, &id, item(round, i))
                .expect("valid bench item");
        }
        let start = Instant::now();
        let summary = client.sync(&mut kb).expect("sync");
        times.push(start.elapsed());
        assert_eq!(summary.pushed, CHANGES);
        assert!(kb.staged().is_empty());
        // Baseline: the same amount of change, pushed bare.
        let head = summary.head.clone();
        let new: Dataset = (0..CHANGES)
            .map(|i| {
                let id = ItemId::new(&format!("bare-{round}-{i}")).expect("id");
                let graph = base.item_graph(&ItemRef::new(ItemKind::Objects, id));
                (graph, item(rounds + round, i))
            })
            .collect();
        let patch = Patch {
            id: Some(format!("urn:fleetkb:bench:bare-{round}")),
            prev: Some(commit_iri(&head)),
            headers: Vec::new(),
            changes: diff(&Dataset::new(), &new),
        };
        let text = patch.to_text();
        let start = Instant::now();
        client.hub().push(&text).expect("bare push");
        bare.push(start.elapsed());
        // The robot takes the bare items now, outside the timed sync.
        client.sync(&mut kb).expect("sync past the bare push");
    }
    let _ = hub.child.kill();
    let _ = hub.child.wait();
    times.sort();
    bare.sort();
    let median = times[times.len() / 2];
    let best = times[0];
    let bare_median = bare[bare.len() / 2];
    let ms = |d: Duration| d.as_secs_f64() * 1000.0;
    println!(
        "agent sync of {CHANGES} staged changes: median {:.1} ms, best {:.1} ms over {rounds} rounds (target < 100 ms)",
        ms(median),
        ms(best)
    );
    println!(
        "baseline: bare push of an equal patch: median {:.1} ms, best {:.1} ms; ratio sync / bare push {:.2}x",
        ms(bare_median),
        ms(bare[0]),
        ms(median) / ms(bare_median)
    );
}
