//! What the agent's latency benchmarks share: the size a run is asked for
//! (an environment variable, so a smoke run is one variable away), a fresh
//! knowledge base in a temporary folder, loading facts in batches, and the
//! percentiles and units every report prints. Each benchmark includes this
//! file with `mod support;`; cargo does not take a folder's `mod.rs` for a
//! benchmark of its own.

#![allow(dead_code)] // each benchmark uses its own part of it

use fleetkb_agent::kb::{Clock, Kb, KbConfig, ModelId, Profile};
use fleetkb_core::ids::{FleetId, MemberId};
use std::sync::Arc;
use std::time::Duration;

/// The size named by `var`, or `default` when it is unset or not a number.
pub fn size_from_env(var: &str, default: usize) -> usize {
    std::env::var(var)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A knowledge base created in a temporary folder for robot `jido` of fleet
/// `demo`, opened on `clock`. The folder lives as long as the returned guard.
pub fn fresh_kb(clock: Arc<dyn Clock>) -> (tempfile::TempDir, Kb) {
    let dir = tempfile::tempdir().expect("temp dir");
    let config = KbConfig::new(
        "http://127.0.0.1:1",
        FleetId::new("demo").expect("valid fleet"),
        MemberId::new("jido").expect("valid robot"),
    );
    Kb::create(dir.path(), &config).expect("create");
    let kb = Kb::open(dir.path(), clock).expect("open");
    (dir, kb)
}

/// Adds `statements` to `model` in batches of 5,000, as a robot would load a
/// large base.
pub fn add_in_batches(kb: &mut Kb, model: &ModelId, statements: &[String]) {
    for chunk in statements.chunks(5_000) {
        let refs: Vec<&str> = chunk.iter().map(String::as_str).collect();
        kb.add(model, &refs, Profile::LongTerm).expect("load");
    }
}

/// The 50th, 90th and 99th percentiles of a sample.
#[derive(Debug, Clone, Copy)]
pub struct Percentiles {
    pub p50: Duration,
    pub p90: Duration,
    pub p99: Duration,
}

impl Percentiles {
    pub fn of(mut samples: Vec<Duration>) -> Self {
        samples.sort();
        let at = |q: f64| samples[((samples.len() as f64 - 1.0) * q).round() as usize];
        Self {
            p50: at(0.5),
            p90: at(0.9),
            p99: at(0.99),
        }
    }
}

pub fn us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

pub fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}
