//! Prometheus metrics of the hub, rendered by hand in the text exposition
//! format at `GET /metrics`.
//!
//! Counters and histograms are plain atomics so that recording never takes
//! a lock on the request path; the SPARQL module records query latency
//! through [`Metrics::observe_query`].

use crate::index::PushOutcome;
use std::collections::BTreeMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

const BUCKETS: [f64; 12] = [
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 10.0,
];

/// A latency histogram with fixed buckets (seconds).
#[derive(Debug, Default)]
pub struct Histogram {
    counts: [AtomicU64; 12],
    count: AtomicU64,
    sum_micros: AtomicU64,
}

impl Histogram {
    /// Records one observation.
    pub fn observe(&self, d: Duration) {
        let secs = d.as_secs_f64();
        for (i, b) in BUCKETS.iter().enumerate() {
            if secs <= *b {
                self.counts[i].fetch_add(1, Ordering::Relaxed);
            }
        }
        self.count.fetch_add(1, Ordering::Relaxed);
        self.sum_micros
            .fetch_add(d.as_micros() as u64, Ordering::Relaxed);
    }

    fn render(&self, name: &str, help: &str, out: &mut String) {
        out.push_str(&format!("# HELP {name} {help}\n# TYPE {name} histogram\n"));
        for (i, b) in BUCKETS.iter().enumerate() {
            out.push_str(&format!(
                "{name}_bucket{{le=\"{b}\"}} {}\n",
                self.counts[i].load(Ordering::Relaxed)
            ));
        }
        let count = self.count.load(Ordering::Relaxed);
        out.push_str(&format!("{name}_bucket{{le=\"+Inf\"}} {count}\n"));
        out.push_str(&format!(
            "{name}_sum {}\n{name}_count {count}\n",
            self.sum_micros.load(Ordering::Relaxed) as f64 / 1e6
        ));
    }
}

/// The hub's metrics.
#[derive(Debug, Default)]
pub struct Metrics {
    /// Requests by (method, status).
    requests: Mutex<BTreeMap<(String, u16), u64>>,
    pushes: AtomicU64,
    pushes_merged: AtomicU64,
    conflicts: AtomicU64,
    push_latency: Histogram,
    query_latency: Histogram,
}

impl Metrics {
    /// Counts one answered request.
    pub fn count_request(&self, method: &str, status: u16) {
        let mut m = self.requests.lock().unwrap_or_else(|e| e.into_inner());
        *m.entry((method.to_owned(), status)).or_default() += 1;
    }

    /// Records a push's latency and outcome.
    pub fn observe_push(&self, d: Duration, outcome: Option<&PushOutcome>) {
        self.push_latency.observe(d);
        if let Some(o) = outcome {
            self.pushes.fetch_add(1, Ordering::Relaxed);
            if o.merged {
                self.pushes_merged.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Counts merge conflicts recorded.
    pub fn count_conflicts(&self, n: u64) {
        self.conflicts.fetch_add(n, Ordering::Relaxed);
    }

    /// Records a SPARQL query's latency.
    pub fn observe_query(&self, d: Duration) {
        self.query_latency.observe(d);
    }

    /// The text exposition format.
    pub fn render(&self) -> String {
        let mut out = String::new();
        out.push_str("# HELP fleetkb_http_requests_total HTTP requests answered.\n# TYPE fleetkb_http_requests_total counter\n");
        for ((method, status), n) in self
            .requests
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
        {
            out.push_str(&format!(
                "fleetkb_http_requests_total{{method=\"{method}\",status=\"{status}\"}} {n}\n"
            ));
        }
        for (name, help, v) in [
            ("fleetkb_pushes_total", "Pushes accepted.", &self.pushes),
            ("fleetkb_pushes_merged_total", "Pushes that needed a three-way merge.", &self.pushes_merged),
            ("fleetkb_merge_conflicts_total", "Conflict records created by merges.", &self.conflicts),
        ] {
            out.push_str(&format!(
                "# HELP {name} {help}\n# TYPE {name} counter\n{name} {}\n",
                v.load(Ordering::Relaxed)
            ));
        }
        self.push_latency.render(
            "fleetkb_push_duration_seconds",
            "Time from receiving a push to its durable acknowledgement.",
            &mut out,
        );
        self.query_latency.render(
            "fleetkb_query_duration_seconds",
            "SPARQL query latency.",
            &mut out,
        );
        out
    }
}
