//! `--scale`: what one push costs on a small fleet and on a large one, as a
//! robot sees it: the real router on a loopback socket, one keep-alive
//! connection per robot, `POST /fleets/bench/changes` with an RDF Patch of
//! one new 20-triple experience, each robot basing its next push on the
//! head its last one returned. Per fleet size: sequential pushes from one
//! robot (latency, and the bytes they add to the repository), then 64
//! robots at once; then the large fleet's figures as ratios to the small
//! one's. The inference thread runs meanwhile, as in a served hub.
//!
//! The fleet is grown to its size first through `Fleet::push` in pushes
//! of 5,000 items ([`crate::fill`]), not over HTTP.

use crate::http1::Connection;
use crate::{BASE, experience, fill, percentile, setup};
use fleetkb_core::ids::commit_iri;
use fleetkb_core::patch::Patch;
use fleetkb_hub::config::load_fleets;
use fleetkb_hub::fleet::FleetOptions;
use fleetkb_hub::http::Hub;
use std::net::SocketAddr;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// One rate measurement: pushes per second, p50 and p99 latency.
#[derive(Debug, Clone, Copy)]
struct Rate {
    per_s: f64,
    p50: Duration,
    p99: Duration,
}

/// The figures of one fleet size.
struct Figures {
    triples: usize,
    fill: Duration,
    one: Rate,
    /// Bytes the sequential pushes added under `objects/`, per push.
    growth: f64,
    many: Rate,
}

/// The sizes of one run.
pub struct Plan {
    pub small: usize,
    pub large: usize,
    pub sequential: usize,
    pub robots: usize,
    pub per_robot: usize,
}

/// Total bytes of the files under `dir`.
fn dir_bytes(dir: &Path) -> u64 {
    let mut total = 0;
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            match e.metadata() {
                Ok(m) if m.is_dir() => stack.push(e.path()),
                Ok(m) => total += m.len(),
                Err(_) => {}
            }
        }
    }
    total
}

/// Pushes one new experience per call over `conn`; returns main's head.
async fn push(
    conn: &mut Connection,
    robot: &str,
    n: usize,
    prev: &str,
    latencies: &mut Vec<Duration>,
) -> String {
    let patch = Patch {
        id: Some(format!("urn:scale:{robot}:{n}")),
        prev: Some(commit_iri(prev)),
        headers: Vec::new(),
        changes: experience(robot, n, 20),
    };
    let body = patch.to_text();
    let auth = format!("Bearer tok-{robot}");
    let t = Instant::now();
    let (status, answer) = conn
        .request(
            "POST",
            "/fleets/bench/changes",
            &[
                ("authorization", &auth),
                ("content-type", "application/rdf-patch"),
            ],
            body.as_bytes(),
        )
        .await
        .expect("the hub answers");
    latencies.push(t.elapsed());
    assert_eq!(status, 201, "{}", String::from_utf8_lossy(&answer));
    let json: serde_json::Value = serde_json::from_slice(&answer).expect("JSON answer");
    json["head"].as_str().expect("head").to_owned()
}

fn rate(mut latencies: Vec<Duration>, elapsed: Duration) -> Rate {
    latencies.sort();
    Rate {
        per_s: latencies.len() as f64 / elapsed.as_secs_f64(),
        p50: percentile(&latencies, 0.5),
        p99: percentile(&latencies, 0.99),
    }
}

async fn one_size(triples: usize, plan: &Plan) -> Figures {
    let s = setup(plan.robots);
    let configs = load_fleets(&s.fleets).expect("configs");
    let hub = Arc::new(Hub::open(configs, &s.data, 1 << 20, FleetOptions::default()).expect("hub"));
    let fleet = hub.fleets.get("bench").expect("fleet");
    let caller = hub.tokens().lookup("tok-r0").expect("member").clone();
    let t = Instant::now();
    let mut head = fill(&fleet, &caller, triples).await.to_string();
    let fill_time = t.elapsed();
    // The first pass over the grown fleet is not a push's cost.
    fleet.wait_inferred(Duration::from_secs(1800));
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr: SocketAddr = listener.local_addr().expect("address");
    let app = fleetkb_hub::http::app(Arc::clone(&hub));
    let server = tokio::spawn(async move { axum::serve(listener, app).await });

    let objects = fleet.path().join("objects");
    let before = dir_bytes(&objects);
    let mut conn = Connection::open(addr).await.expect("connect");
    let mut lat = Vec::with_capacity(plan.sequential);
    let t = Instant::now();
    for n in 0..plan.sequential {
        head = push(&mut conn, "r0", n, &head, &mut lat).await;
    }
    let one = rate(lat, t.elapsed());
    let growth = dir_bytes(&objects).saturating_sub(before) as f64 / plan.sequential as f64;

    let t = Instant::now();
    let mut tasks = Vec::new();
    for r in 0..plan.robots {
        let start = head.clone();
        let per = plan.per_robot;
        tasks.push(tokio::spawn(async move {
            let robot = format!("r{r}");
            let mut conn = Connection::open(addr).await.expect("connect");
            let mut lat = Vec::with_capacity(per);
            let mut prev = start;
            for n in 0..per {
                // r0 pushed 0..sequential already.
                prev = push(&mut conn, &robot, 1_000_000 + n, &prev, &mut lat).await;
            }
            lat
        }));
    }
    let mut lat = Vec::new();
    for task in tasks {
        lat.extend(task.await.expect("robot"));
    }
    let many = rate(lat, t.elapsed());
    server.abort();
    let _ = server.await;
    hub.shutdown();
    Figures {
        triples,
        fill: fill_time,
        one,
        growth,
        many,
    }
}

fn line(f: &Figures, plan: &Plan) {
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "  fleet of {:>8} triples (grown in {:>5.1} s) | 1 robot x {}: {:>6.0} pushes/s p50 {:>7.2} ms p99 {:>7.2} ms, {:>7.1} KiB added/push | {} robots x {}: {:>6.0} pushes/s p50 {:>7.2} ms p99 {:>7.2} ms",
        f.triples,
        f.fill.as_secs_f64(),
        plan.sequential,
        f.one.per_s,
        ms(f.one.p50),
        ms(f.one.p99),
        f.growth / 1024.0,
        plan.robots,
        plan.per_robot,
        f.many.per_s,
        ms(f.many.p50),
        ms(f.many.p99),
    );
}

/// Runs both sizes and prints their figures and ratios.
pub async fn bench(plan: Plan) {
    println!(
        "push cost vs fleet size, over HTTP ({} graph base, 20-triple experiences, inference running):",
        BASE
    );
    let small = one_size(plan.small, &plan).await;
    line(&small, &plan);
    let large = one_size(plan.large, &plan).await;
    line(&large, &plan);
    let slow = |a: Duration, b: Duration| a.as_secs_f64() / b.as_secs_f64().max(1e-9);
    println!(
        "  {} vs {} triples: 1 robot {:.2}x the time per push (p50 {:.2}x), {} robots {:.2}x (p50 {:.2}x); target <= 1.25x",
        plan.large,
        plan.small,
        small.one.per_s / large.one.per_s,
        slow(large.one.p50, small.one.p50),
        plan.robots,
        small.many.per_s / large.many.per_s,
        slow(large.many.p50, small.many.p50),
    );
    println!(
        "  repository growth per sequential push at {} triples: {:.1} KiB (target <= 64 KiB; {:.1} KiB at {})",
        plan.large,
        large.growth / 1024.0,
        small.growth / 1024.0,
        plan.small
    );
}
