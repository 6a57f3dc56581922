//! Prometheus metrics of the hub, rendered by hand in the text exposition
//! format at `GET /metrics`.
//!
//! Counters and histograms are plain atomics so that recording never takes
//! a lock on the request path; the SPARQL module records query latency
//! through [`Metrics::observe_query`].
//!
//! Two things to know before adding a figure. Hub-wide figures (requests,
//! query latency) are shown to anyone; a fleet's figures ([`FleetMetrics`]:
//! pushes, merges, conflicts, push latency) only to that fleet's members,
//! labelled `fleet="..."`. And no label takes a value a client chose: the
//! method is one of the standard ones or `other`, and past
//! [`MAX_REQUEST_SERIES`] request series the rest add up in one
//! `method="other",status="other"` series, so the map stays bounded.

use crate::index::PushOutcome;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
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

    fn render(&self, name: &str, help: &str, label: Option<&str>, out: &mut String) {
        out.push_str(&format!("# HELP {name} {help}\n# TYPE {name} histogram\n"));
        let (with, alone) = match label {
            Some(l) => (format!("{l},"), format!("{{{l}}}")),
            None => (String::new(), String::new()),
        };
        for (i, b) in BUCKETS.iter().enumerate() {
            out.push_str(&format!(
                "{name}_bucket{{{with}le=\"{b}\"}} {}\n",
                self.counts[i].load(Ordering::Relaxed)
            ));
        }
        let count = self.count.load(Ordering::Relaxed);
        out.push_str(&format!("{name}_bucket{{{with}le=\"+Inf\"}} {count}\n"));
        out.push_str(&format!(
            "{name}_sum{alone} {}\n{name}_count{alone} {count}\n",
            self.sum_micros.load(Ordering::Relaxed) as f64 / 1e6
        ));
    }
}

/// Most (method, status) request series kept apart; later ones are added
/// to one `other` series.
pub const MAX_REQUEST_SERIES: usize = 64;

/// The methods counted under their own name; any other is `other`.
const METHODS: [&str; 9] = [
    "GET", "HEAD", "POST", "PUT", "DELETE", "PATCH", "OPTIONS", "CONNECT", "TRACE",
];

/// The hub's metrics: hub-wide figures, and each fleet's.
#[derive(Debug, Default)]
pub struct Metrics {
    /// Requests by (method, status); status 0 is the overflow series.
    requests: Mutex<BTreeMap<(&'static str, u16), u64>>,
    query_latency: Histogram,
    /// One entry per fleet the hub opened (names from the operator's
    /// fleet files, never from a request).
    fleets: Mutex<BTreeMap<String, Arc<FleetMetrics>>>,
}

/// One fleet's figures, shown only to its members.
#[derive(Debug, Default)]
pub struct FleetMetrics {
    pushes: AtomicU64,
    pushes_merged: AtomicU64,
    conflicts: AtomicU64,
    push_latency: Histogram,
}

impl FleetMetrics {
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

    fn render(&self, fleet: &str, out: &mut String) {
        let label = format!("fleet=\"{}\"", escape_label(fleet));
        for (name, help, v) in [
            ("fleetkb_pushes_total", "Pushes accepted.", &self.pushes),
            (
                "fleetkb_pushes_merged_total",
                "Pushes that needed a three-way merge.",
                &self.pushes_merged,
            ),
            (
                "fleetkb_merge_conflicts_total",
                "Conflict records created by merges.",
                &self.conflicts,
            ),
        ] {
            out.push_str(&format!(
                "# HELP {name} {help}\n# TYPE {name} counter\n{name}{{{label}}} {}\n",
                v.load(Ordering::Relaxed)
            ));
        }
        self.push_latency.render(
            "fleetkb_push_duration_seconds",
            "Time from receiving a push to its durable acknowledgement.",
            Some(&label),
            out,
        );
    }
}

/// A label value with `\`, `"` and newlines escaped as the format asks.
fn escape_label(v: &str) -> String {
    v.replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

impl Metrics {
    /// Counts one answered request.
    pub fn count_request(&self, method: &str, status: u16) {
        let method = METHODS
            .iter()
            .find(|m| **m == method)
            .copied()
            .unwrap_or("other");
        let status = if (100..=599).contains(&status) {
            status
        } else {
            0
        };
        let mut m = self.requests.lock().unwrap_or_else(|e| e.into_inner());
        let key = if m.contains_key(&(method, status)) || m.len() < MAX_REQUEST_SERIES {
            (method, status)
        } else {
            ("other", 0)
        };
        *m.entry(key).or_default() += 1;
    }

    /// The figures of fleet `name`, made on first use (when the fleet opens).
    pub fn fleet(&self, name: &str) -> Arc<FleetMetrics> {
        let mut f = self.fleets.lock().unwrap_or_else(|e| e.into_inner());
        Arc::clone(f.entry(name.to_owned()).or_default())
    }

    /// Records a SPARQL query's latency.
    pub fn observe_query(&self, d: Duration) {
        self.query_latency.observe(d);
    }

    /// The text exposition format: the hub-wide figures, and those of
    /// `fleet` when the caller is one of its members.
    pub fn render(&self, fleet: Option<&str>) -> String {
        let mut out = String::new();
        out.push_str("# HELP fleetkb_http_requests_total HTTP requests answered.\n# TYPE fleetkb_http_requests_total counter\n");
        for ((method, status), n) in self
            .requests
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
        {
            let status = match status {
                0 => "other".to_owned(),
                s => s.to_string(),
            };
            out.push_str(&format!(
                "fleetkb_http_requests_total{{method=\"{method}\",status=\"{status}\"}} {n}\n"
            ));
        }
        self.query_latency.render(
            "fleetkb_query_duration_seconds",
            "SPARQL query latency.",
            None,
            &mut out,
        );
        if let Some(name) = fleet {
            let figures = self
                .fleets
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .get(name)
                .cloned();
            if let Some(f) = figures {
                f.render(name, &mut out);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chosen_methods_and_many_statuses_stay_in_a_bounded_map() {
        let m = Metrics::default();
        for i in 0..10_000u16 {
            m.count_request(&format!("X-{i}"), 200);
            m.count_request("GET", 100 + i % 500);
        }
        let text = m.render(None);
        let series = text
            .lines()
            .filter(|l| l.starts_with("fleetkb_http_requests_total{"))
            .count();
        assert!(series <= MAX_REQUEST_SERIES + 1, "{series} series");
        assert!(!text.contains("X-1"), "a client's method is never a label");
        assert!(text.contains("method=\"other\",status=\"200\"} 10000"));
        assert!(text.contains("method=\"other\",status=\"other\"}"));
    }

    #[test]
    fn a_fleets_figures_show_only_when_asked_for_by_name() {
        let m = Metrics::default();
        m.fleet("alpha").count_conflicts(3);
        m.fleet("beta").count_conflicts(5);
        let alpha = m.render(Some("alpha"));
        assert!(alpha.contains("fleetkb_merge_conflicts_total{fleet=\"alpha\"} 3"));
        assert!(!alpha.contains("beta"));
        assert!(!m.render(None).contains("fleetkb_merge_conflicts_total"));
    }
}
