//! The sync client without a hub: an unreachable hub is reported as such,
//! a bad URL is refused, and nothing staged is touched.

use fleetkb_agent::kb::{Kb, KbConfig, ManualClock};
use fleetkb_agent::sync::{SyncClient, SyncError, SyncSummary, Timeouts};
use fleetkb_core::ids::{FleetId, MemberId};
use std::sync::Arc;
use std::time::Duration;

fn config(url: &str) -> KbConfig {
    KbConfig::new(
        url,
        FleetId::new("lab").expect("fleet id"),
        MemberId::new("r1").expect("member id"),
    )
}

#[test]
fn an_unreachable_hub_is_reported_and_changes_nothing() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dead = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let url = format!("http://{}", dead.local_addr().expect("addr"));
    drop(dead);
    let cfg = config(&url);
    Kb::create(tmp.path(), &cfg).expect("create");
    let mut kb = Kb::open(tmp.path(), Arc::new(ManualClock::new(0))).expect("open");
    let timeouts = Timeouts {
        connect: Duration::from_millis(500),
        request: Duration::from_secs(2),
    };
    let client = SyncClient::with_timeouts(kb.config(), timeouts).expect("client");
    let err = client.sync(&mut kb).expect_err("no hub");
    assert!(err.is_unreachable(), "{err}");
    assert_eq!(kb.config().base_commit, None);
    assert!(!tmp.path().join("sync/outbox.patch").exists());
}

#[test]
fn bad_hub_urls_are_refused() {
    for url in ["ftp://hub", "not a url", ""] {
        let err = SyncClient::new(&config(url)).expect_err(url);
        assert!(matches!(err, SyncError::Client(_)), "{url}: {err}");
    }
}

#[test]
fn the_summary_has_the_documented_json_shape() {
    let s = SyncSummary {
        pushed: 2,
        pulled: 1,
        head: "a".repeat(40),
        conflicts: vec!["000001".into()],
        skipped: Vec::new(),
    };
    let v = serde_json::to_value(&s).expect("json");
    let mut keys: Vec<&str> = v
        .as_object()
        .expect("object")
        .keys()
        .map(String::as_str)
        .collect();
    keys.sort_unstable();
    assert_eq!(keys, ["conflicts", "head", "pulled", "pushed", "skipped"]);
}
