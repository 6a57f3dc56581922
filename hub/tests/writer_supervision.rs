//! Issue 10.4 (g): the writer's queue is bounded and its thread
//! supervised. A panicking writer is started again and pushes go on; one
//! that keeps failing is reported by `/healthz` and writes answer 503
//! `unavailable` instead of 500; a full queue answers 503 with
//! `Retry-After` at once.

mod common;

use axum::http::StatusCode;
use common::*;
use fleetkb_hub::fleet::{FleetError, FleetOptions};
use fleetkb_hub::http::{ApiError, Hub, app};
use fleetkb_hub::supervisor::WriterHealth;
use std::sync::Arc;
use std::time::Duration;

async fn wait_for(what: &str, mut done: impl FnMut() -> bool) {
    for _ in 0..600 {
        if done() {
            return;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("never happened: {what}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_writer_that_panics_is_restarted_and_pushes_go_on() {
    let t = TestHub::new(1);
    let fleet = t.fleet();
    fleet.crash_writer().expect("queued");
    wait_for("the writer restarted", || {
        fleet.supervisor.restarts() == 1 && fleet.supervisor.health() == WriterHealth::Running
    })
    .await;
    let head = fleet.head().expect("head");
    t.push(
        "r1",
        "urn:after-crash",
        head,
        create("experiences/after", "after"),
    )
    .await;
    assert!(!item_text(&fleet, "experiences/after").is_empty());
    let r = t.call("GET", "/healthz", None, &[], "").await;
    assert_eq!((r.status, r.text().as_str()), (StatusCode::OK, "ok\n"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_writer_that_keeps_failing_makes_healthz_unhealthy_and_writes_503() {
    let t = TestHub::new(1);
    let fleet = t.fleet();
    // One crash per run: jobs queued together would go in one batch.
    for n in 1..=fleetkb_hub::supervisor::GIVE_UP_AFTER {
        let _ = fleet.crash_writer();
        wait_for("the writer failed again", || {
            fleet.supervisor.restarts() >= u64::from(n)
                || matches!(fleet.supervisor.health(), WriterHealth::Down { .. })
        })
        .await;
        wait_for("the writer runs or is down", || {
            !matches!(fleet.supervisor.health(), WriterHealth::Restarting { .. })
        })
        .await;
    }
    wait_for("the writer is down", || {
        matches!(fleet.supervisor.health(), WriterHealth::Down { .. })
    })
    .await;
    let r = t.call("GET", "/healthz", None, &[], "").await;
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE);
    assert!(r.text().contains("fleet lab: writer down"), "{}", r.text());
    let head = fleet.head().expect("head").to_string();
    let r = t
        .post_patch(
            "r1",
            patch_text("urn:while-down", &head, create("experiences/down", "down")),
        )
        .await;
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE, "{}", r.text());
    assert_eq!(r.json()["error"], "unavailable");
    assert!(r.header("retry-after").is_some());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_write_queue_answers_503_with_retry_after_at_once() {
    let dir = tempfile::tempdir().expect("temp dir");
    write_fleets(dir.path(), 1);
    let configs = fleetkb_hub::config::load_fleets(&dir.path().join("fleets")).expect("configs");
    let options = FleetOptions {
        clock: fixed_clock,
        queue: 2,
        ..FleetOptions::default()
    };
    let hub =
        Arc::new(Hub::open(configs, &dir.path().join("data"), 64 * 1024, options).expect("hub"));
    let fleet = hub.fleets.get("lab").expect("lab");
    // The first crash pauses the writer; the queue of 2 then fills.
    let mut busy = None;
    for _ in 0..10 {
        if let Err(e) = fleet.crash_writer() {
            busy = Some(e);
            break;
        }
    }
    let busy = busy.expect("the queue filled");
    assert!(matches!(busy, FleetError::Busy { .. }), "{busy}");
    let api = ApiError::from(busy);
    assert_eq!(api.status, StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(api.code, "unavailable");
    assert_eq!(
        api.retry_after,
        Some(fleetkb_hub::supervisor::RETRY_AFTER_SECONDS)
    );
    drop(app(Arc::clone(&hub)));
}
