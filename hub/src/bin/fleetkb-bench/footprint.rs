//! `--scale`'s memory, restart and bulk-load figures (issue 18, goals 3-5),
//! each measured in a fresh child process of this binary so that no heap
//! the parent kept from growing the fleet is counted:
//!
//! - `--bare-store FILE`: bare Oxigraph, an in-memory `Store` bulk-loaded
//!   from the N-Quads dump of the hub's store (the same quads: items and
//!   the inferred graph); prints its load time and RSS.
//! - `--reopen DATA FLEETS PUSHES FROM`: the hub reopened on the grown
//!   fleet's data folder as `hub serve` opens it, its store rebuilt from
//!   git (`FROM` = `git`) or loaded from the snapshot the last shutdown
//!   saved (`snapshot`); prints the time until a first SPARQL query is
//!   answered and how it splits (index, store), the RSS once the inferred
//!   graph has caught up, and the RSS after `PUSHES` more 20-triple
//!   pushes (flat under pushes, or what grows).
//!
//! Each child prints one line of `key=value` words that the parent reads.

use crate::experience;
use fleetkb_hub::config::load_fleets;
use fleetkb_hub::fleet::FleetOptions;
use fleetkb_hub::http::Hub;
use oxigraph::io::RdfFormat;
use oxigraph::sparql::{QueryResults, SparqlEvaluator};
use oxigraph::store::Store;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// This process's resident set in KiB (`VmRSS` of `/proc/self/status`).
pub fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        })
        .unwrap_or(0)
}

/// The child mode `--bare-store FILE`.
pub fn bare_store(file: &Path) {
    let started = Instant::now();
    let store = Store::new().expect("store");
    let bytes = std::fs::read(file).expect("dump");
    let mut loader = store.bulk_loader();
    loader
        .load_from_slice(RdfFormat::NQuads, &bytes)
        .expect("load");
    loader.commit().expect("commit");
    drop(bytes);
    let load = started.elapsed();
    let quads = store.len().expect("len");
    println!(
        "quads={quads} load_ms={} rss_kib={}",
        load.as_millis(),
        rss_kib()
    );
}

/// Counts the store's quads with SPARQL: the "first answered query".
fn count(store: &Store) -> usize {
    let results = SparqlEvaluator::new()
        .parse_query("SELECT (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } }")
        .expect("query")
        .on_store(store)
        .execute()
        .expect("evaluate");
    let QueryResults::Solutions(mut rows) = results else {
        panic!("a SELECT answers solutions");
    };
    let row = rows.next().expect("one row").expect("row");
    row.get("n")
        .and_then(|t| match t {
            oxigraph::model::Term::Literal(l) => l.value().parse().ok(),
            _ => None,
        })
        .expect("a count")
}

/// The child mode `--reopen DATA FLEETS PUSHES FROM`: `FROM` is `git`
/// (the store snapshots are removed first: the store is rebuilt from the
/// repository) or `snapshot` (the one the last shutdown saved).
pub async fn reopen(data: &Path, fleets: &Path, pushes: usize, from: &str) {
    if from == "git" {
        let _ = std::fs::remove_dir_all(fleetkb_hub::snapshot::folder(&data.join("bench.git")));
    }
    let started = Instant::now();
    let configs = load_fleets(fleets).expect("configs");
    let hub = Arc::new(Hub::open(configs, data, 1 << 20, FleetOptions::default()).expect("hub"));
    let fleet = hub.fleets.get("bench").expect("fleet");
    count(fleet.store());
    let first_query = started.elapsed();
    let restored = fleet.restored.clone();
    assert_eq!(
        restored.snapshot.is_some(),
        from == "snapshot",
        "{restored:?}"
    );
    fleet.wait_inferred(Duration::from_secs(1800));
    let settled = started.elapsed();
    let quads = fleet.store().len().expect("len");
    let rss_settled = rss_kib();
    let caller = hub.tokens().lookup("tok-r0").expect("member").clone();
    let mut prev = fleet.head().expect("main");
    for n in 0..pushes {
        let out = fleet
            .push(
                &caller,
                format!("urn:reopen:{n}"),
                prev,
                experience("late", n, 20),
            )
            .await
            .expect("push");
        prev = fleet.known_commit(&out.head).expect("head");
    }
    fleet.wait_inferred(Duration::from_secs(1800));
    let rss_after = rss_kib();
    hub.shutdown();
    println!(
        "quads={quads} first_query_ms={} settled_ms={} rss_settled_kib={rss_settled} rss_after_kib={rss_after} index_ms={} store_ms={} store_quads={} from_git={}",
        first_query.as_millis(),
        settled.as_millis(),
        restored.index_ms,
        restored.ms,
        restored.quads,
        restored.from_git,
    );
}

/// Runs this binary with `args` and reads the `key=value` words of its
/// last output line.
pub fn child(args: &[&str]) -> HashMap<String, u64> {
    let exe = std::env::current_exe().expect("own path");
    let out = std::process::Command::new(exe)
        .args(args)
        .output()
        .expect("run a child");
    assert!(
        out.status.success(),
        "child {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .last()
        .unwrap_or("")
        .split_whitespace()
        .filter_map(|w| w.split_once('='))
        .filter_map(|(k, v)| Some((k.to_owned(), v.parse().ok()?)))
        .collect()
}
