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
    /// The time the first full inference pass over the grown fleet took.
    first_pass: Duration,
    /// Memory, restart and bulk load (the large fleet only).
    footprint: Option<Footprint>,
    /// The repository's objects after the pushes, and a `git gc
    /// --aggressive` copy's (the large fleet only; `None` without git).
    gc: Option<(u64, u64)>,
}

/// What the children of [`crate::footprint`] measured on the large fleet.
struct Footprint {
    /// The hub's quads (items and inferred graph) and bare Oxigraph's.
    quads: u64,
    bare_load: Duration,
    bare_rss_kib: u64,
    /// Restart with the store rebuilt from git.
    first_query: Duration,
    settled: Duration,
    /// Of the restart from git: the index rebuild, then the store fill.
    index_ms: u64,
    store_ms: u64,
    /// Restart from the snapshot the previous shutdown saved: first
    /// query, index rebuild, store fill, RSS once inferred.
    snap_first_query: Duration,
    snap_index_ms: u64,
    snap_store_ms: u64,
    snap_rss_kib: u64,
    hub_rss_kib: u64,
    hub_rss_after_kib: u64,
    pushes_after: usize,
}

/// The sizes of one run.
pub struct Plan {
    pub small: usize,
    pub large: usize,
    pub sequential: usize,
    pub robots: usize,
    pub per_robot: usize,
    /// Whether to measure memory, restart and bulk ingest (`--no-footprint`
    /// skips them, for the push figures and the repository alone).
    pub footprint: bool,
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

async fn one_size(triples: usize, plan: &Plan, footprint: bool) -> Figures {
    let s = setup(plan.robots);
    let configs = load_fleets(&s.fleets).expect("configs");
    let hub = Arc::new(Hub::open(configs, &s.data, 1 << 20, FleetOptions::default()).expect("hub"));
    let fleet = hub.fleets.get("bench").expect("fleet");
    let caller = hub.tokens().lookup("tok-r0").expect("member").clone();
    let t = Instant::now();
    let mut head = fill(&fleet, &caller, triples).await.to_string();
    let fill_time = t.elapsed();
    // The first pass over the grown fleet is not a push's cost.
    let t = Instant::now();
    fleet.wait_inferred(Duration::from_secs(1800));
    let first_pass = t.elapsed();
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
    let dump = s.data.with_file_name("store.nq");
    if footprint && plan.footprint {
        fleet.wait_inferred(Duration::from_secs(1800));
        let file = std::io::BufWriter::new(std::fs::File::create(&dump).expect("dump file"));
        fleet
            .store()
            .dump_to_writer(oxigraph::io::RdfFormat::NQuads, file)
            .expect("dump");
    }
    let gc = footprint
        .then(|| crate::gc_copy_bytes(fleet.path()).map(|(g, _)| (dir_bytes(&objects), g)))
        .flatten();
    if footprint && let Some(keep) = std::env::var_os("FLEETKB_SCALE_KEEP") {
        // For a look at the repository afterwards (`git verify-pack -v`).
        let _ = std::process::Command::new("cp")
            .arg("-a")
            .arg(fleet.path())
            .arg(&keep)
            .status();
    }
    drop(fleet);
    hub.shutdown();
    drop(hub);
    Figures {
        gc,
        triples,
        fill: fill_time,
        one,
        growth,
        many,
        first_pass,
        footprint: (footprint && plan.footprint)
            .then(|| measure_footprint(&s, &dump, plan.sequential)),
    }
}

/// Bare Oxigraph on the dump, then the hub reopened on the data folder.
fn measure_footprint(s: &crate::Setup, dump: &Path, pushes: usize) -> Footprint {
    let path = |p: &Path| p.to_str().expect("UTF-8 temporary path").to_owned();
    let bare = crate::footprint::child(&["--bare-store", &path(dump)]);
    let pushes_arg = pushes.to_string();
    let reopen = |pushes: &str, from: &str| {
        crate::footprint::child(&["--reopen", &path(&s.data), &path(&s.fleets), pushes, from])
    };
    let hub = reopen(&pushes_arg, "git");
    // The first child's shutdown saved a snapshot at its head.
    let snap = reopen("0", "snapshot");
    let ms = |m: &std::collections::HashMap<String, u64>, k: &str| Duration::from_millis(m[k]);
    assert_eq!(bare["quads"], hub["quads"], "the same quads");
    Footprint {
        index_ms: hub["index_ms"],
        store_ms: hub["store_ms"],
        snap_first_query: ms(&snap, "first_query_ms"),
        snap_index_ms: snap["index_ms"],
        snap_store_ms: snap["store_ms"],
        snap_rss_kib: snap["rss_settled_kib"],
        quads: bare["quads"],
        bare_load: ms(&bare, "load_ms"),
        bare_rss_kib: bare["rss_kib"],
        first_query: ms(&hub, "first_query_ms"),
        settled: ms(&hub, "settled_ms"),
        hub_rss_kib: hub["rss_settled_kib"],
        hub_rss_after_kib: hub["rss_after_kib"],
        pushes_after: pushes,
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
    let small = one_size(plan.small, &plan, false).await;
    line(&small, &plan);
    let large = one_size(plan.large, &plan, true).await;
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
    if let Some((ours, gc)) = large.gc {
        println!(
            "  repository at {} triples after the pushes: {:.1} MiB, git gc --aggressive {:.1} MiB: {:.2}x",
            plan.large,
            ours as f64 / (1 << 20) as f64,
            gc as f64 / (1 << 20) as f64,
            ours as f64 / gc.max(1) as f64
        );
    }
    if let Some(f) = &large.footprint {
        footprint_lines(f, &large);
    }
}

fn footprint_lines(f: &Footprint, large: &Figures) {
    let mib = |kib: u64| kib as f64 / 1024.0;
    println!(
        "  memory at {} quads: hub {:.0} MiB RSS once inferred, {:.0} MiB after {} more pushes ({:+.0} MiB); bare Oxigraph {:.0} MiB: {:.2}x (target <= 1.5x, flat under pushes)",
        f.quads,
        mib(f.hub_rss_kib),
        mib(f.hub_rss_after_kib),
        f.pushes_after,
        mib(f.hub_rss_after_kib) - mib(f.hub_rss_kib),
        mib(f.bare_rss_kib),
        f.hub_rss_kib as f64 / f.bare_rss_kib.max(1) as f64,
    );
    println!(
        "  restart, store rebuilt from git: first query answered {:.3} s after open (index {:.3} s, store {:.3} s), inferred graph complete at {:.3} s",
        f.first_query.as_secs_f64(),
        f.index_ms as f64 / 1e3,
        f.store_ms as f64 / 1e3,
        f.settled.as_secs_f64(),
    );
    println!(
        "  restart, store from its snapshot: first query answered {:.3} s after open (index {:.3} s, store {:.3} s; target <= 1 s): {:.2}x the rebuild; {:.0} MiB RSS once inferred",
        f.snap_first_query.as_secs_f64(),
        f.snap_index_ms as f64 / 1e3,
        f.snap_store_ms as f64 / 1e3,
        f.snap_first_query.as_secs_f64() / f.first_query.as_secs_f64().max(1e-9),
        mib(f.snap_rss_kib),
    );
    let hub_rate = large.triples as f64 / large.fill.as_secs_f64().max(1e-9);
    let with_pass = large.triples as f64 / (large.fill + large.first_pass).as_secs_f64().max(1e-9);
    let bare_rate = f.quads as f64 / f.bare_load.as_secs_f64().max(1e-9);
    println!(
        "  bulk ingest: hub {:.0} triples/s through Fleet::push in 5,000-item pushes ({:.0}/s counting the first inference pass of {:.1} s); bare Oxigraph bulk load {:.0} quads/s: {:.2}x the time per triple ({:.2}x with the pass; target <= 1.5x)",
        hub_rate,
        with_pass,
        large.first_pass.as_secs_f64(),
        bare_rate,
        bare_rate / hub_rate,
        bare_rate / with_pass,
    );
}
