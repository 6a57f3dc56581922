//! `--federation`: `fleetkb hub follow` measured (SPEC section 12). An
//! upstream and two read replicas run in this process on loopback, over
//! real HTTP, git fetches and event streams.
//!
//! - replica lag: pushes arrive at the upstream at a fixed rate (100/s,
//!   each on its own schedule, so a slow one does not slow the rate); the
//!   lag of a push is the time from its acknowledgement to the commit
//!   event of the same commit on a replica, whose events are sent only
//!   once main there has moved to it. p50 and p99 over every push; then
//!   `--history N` more commits are made upstream (64 pushes in flight)
//!   and the lag measured again, with the ratio large over small history
//!   (a replica's fast-forward costs the new commits, not the history).
//! - query throughput: clients run the same SPARQL query for a fixed
//!   time against the upstream alone, then spread over the upstream and
//!   both replicas; the ratio is the second over the first.

use crate::{http, percentile, serve_options, setup};
use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::Mutex;

/// Sizes of a run.
pub struct Plan {
    pub pushes: usize,
    pub rate: f64,
    pub clients: usize,
    pub query_for: Duration,
    /// Commits made upstream before the lag is measured a second time
    /// (0: measured once, on the fresh fleet).
    pub history: usize,
}

/// A hub running in this process; dropping `stop` ends it.
struct Running {
    addr: SocketAddr,
    stop: tokio::sync::oneshot::Sender<()>,
    task: tokio::task::JoinHandle<()>,
}

async fn start(
    data: std::path::PathBuf,
    fleets: std::path::PathBuf,
    follow: Option<fleetkb_hub::follow::FollowOptions>,
) -> Running {
    let s = crate::Setup {
        _dir: tempfile::tempdir().expect("temp dir"),
        data,
        fleets,
    };
    let options = serve_options(&s, Duration::from_secs(30));
    let extras = fleetkb_hub::server::ServeExtras {
        follow,
        ..Default::default()
    };
    let (ready_tx, ready_rx) = tokio::sync::oneshot::channel();
    let (stop, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let task = tokio::spawn(async move {
        let r = fleetkb_hub::server::serve_with(
            options,
            extras,
            move |a| {
                let _ = ready_tx.send(a);
            },
            async move {
                let _ = stop_rx.await;
            },
        )
        .await;
        if let Err(e) = r {
            eprintln!("hub failed: {e}");
        }
    });
    let addr = ready_rx.await.expect("hub ready");
    Running { addr, stop, task }
}

/// Records when each commit event arrives on a hub's event stream.
async fn watch(addr: SocketAddr, seen: Arc<Mutex<HashMap<String, Instant>>>) {
    let client = reqwest::Client::new();
    let Ok(mut r) = client
        .get(format!("http://{addr}/fleets/bench/events"))
        .bearer_auth("tok-r0")
        .send()
        .await
    else {
        return;
    };
    let mut line = Vec::new();
    while let Ok(Some(chunk)) = r.chunk().await {
        for b in chunk {
            if b != b'\n' {
                line.push(b);
                continue;
            }
            if let Some(data) = line.strip_prefix(b"data:")
                && let Ok(v) = serde_json::from_slice::<serde_json::Value>(data)
                && let Some(c) = v["commit"].as_str()
            {
                seen.lock().await.insert(c.to_owned(), Instant::now());
            }
            line.clear();
        }
    }
}

async fn head(addr: SocketAddr) -> String {
    let (_, summary) = http(addr, "GET", "/fleets/bench", "tok-r0", "text/plain", "").await;
    serde_json::from_str::<serde_json::Value>(&summary).expect("summary")["head"]
        .as_str()
        .expect("head")
        .to_owned()
}

/// Queries per second of `clients` running the query for `span` against
/// the hubs in turn.
async fn query_rate(hubs: &[SocketAddr], clients: usize, span: Duration) -> f64 {
    let query = "SELECT (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } }";
    let body = query.to_owned();
    let end = Instant::now() + span;
    let mut tasks = Vec::new();
    for c in 0..clients {
        let addr = hubs[c % hubs.len()];
        let body = body.clone();
        tasks.push(tokio::spawn(async move {
            let mut n = 0u64;
            while Instant::now() < end {
                let (status, text) = http(
                    addr,
                    "POST",
                    "/fleets/bench/sparql",
                    "tok-r0",
                    "application/sparql-query",
                    &body,
                )
                .await;
                assert_eq!(status, 200, "query: {text}");
                n += 1;
            }
            n
        }));
    }
    let mut total = 0;
    for t in tasks {
        total += t.await.expect("client");
    }
    total as f64 / span.as_secs_f64()
}

/// Lag figures of one run of pushes.
struct Lag {
    p50: Duration,
    p99: Duration,
    max: Duration,
    missing: usize,
    acked_in: Duration,
}

/// Pushes `plan.pushes` experiences (items from `first`) to the upstream
/// at `plan.rate`, each on its own schedule, and measures when each
/// commit's event arrives on the replica at `replica`.
async fn measure_lag(
    upstream: SocketAddr,
    replica: SocketAddr,
    plan: &Plan,
    tag: &str,
    first: usize,
) -> Lag {
    let seen = Arc::new(Mutex::new(HashMap::new()));
    let watcher = tokio::spawn(watch(replica, Arc::clone(&seen)));
    // The watcher's event stream is up before the first push.
    tokio::time::sleep(Duration::from_millis(300)).await;
    let base = head(upstream).await;
    let started = Instant::now();
    let interval = Duration::from_secs_f64(1.0 / plan.rate);
    let mut pushes = Vec::new();
    for i in 0..plan.pushes {
        let at = started + interval * i as u32;
        tokio::time::sleep_until(at.into()).await;
        let (base, id) = (base.clone(), format!("{tag}:{i}"));
        pushes.push(tokio::spawn(async move {
            let (status, text) = crate::http_push(upstream, &id, &base, first + i).await;
            assert_eq!(status, 201, "push {id}: {text}");
            let acked = Instant::now();
            let head = serde_json::from_str::<serde_json::Value>(&text).expect("outcome")["head"]
                .as_str()
                .expect("head")
                .to_owned();
            (head, acked)
        }));
    }
    let mut acked = Vec::new();
    for p in pushes {
        acked.push(p.await.expect("push"));
    }
    let acked_in = started.elapsed();
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let s = seen.lock().await;
        if acked.iter().all(|(h, _)| s.contains_key(h)) || Instant::now() > deadline {
            break;
        }
        drop(s);
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let s = seen.lock().await;
    let mut lags: Vec<Duration> = acked
        .iter()
        .filter_map(|(h, t)| s.get(h).map(|r| r.saturating_duration_since(*t)))
        .collect();
    drop(s);
    watcher.abort();
    lags.sort();
    Lag {
        p50: percentile(&lags, 0.5),
        p99: percentile(&lags, 0.99),
        max: lags.last().copied().unwrap_or_default(),
        missing: acked.len() - lags.len(),
        acked_in,
    }
}

fn print_lag(plan: &Plan, history: usize, l: &Lag) {
    println!(
        "replica lag at {:.0} pushes/s, {history} commits of history ({} pushes of 20-triple experiences, all acknowledged in {:.1} s): p50 {:.1} ms  p99 {:.1} ms  max {:.1} ms{}",
        plan.rate,
        plan.pushes,
        l.acked_in.as_secs_f64(),
        l.p50.as_secs_f64() * 1e3,
        l.p99.as_secs_f64() * 1e3,
        l.max.as_secs_f64() * 1e3,
        if l.missing > 0 {
            format!("  ({} never seen)", l.missing)
        } else {
            String::new()
        }
    );
}

/// Makes `n` more commits on the upstream (64 pushes in flight, items
/// from `first`), as fast as it takes them.
async fn fill(upstream: SocketAddr, n: usize, first: usize) {
    let base = head(upstream).await;
    let slots = Arc::new(tokio::sync::Semaphore::new(64));
    let mut tasks = Vec::with_capacity(n);
    for i in 0..n {
        let slot = Arc::clone(&slots).acquire_owned().await.expect("semaphore");
        let base = base.clone();
        tasks.push(tokio::spawn(async move {
            let (status, text) =
                crate::http_push(upstream, &format!("history:{i}"), &base, first + i).await;
            assert_eq!(status, 201, "history push {i}: {text}");
            drop(slot);
        }));
    }
    for t in tasks {
        t.await.expect("history push");
    }
}

/// Waits until every replica's main is the upstream's; whether it is.
async fn replicas_equal(upstream: SocketAddr, replicas: &[Running], wait: Duration) -> bool {
    let target = head(upstream).await;
    let deadline = Instant::now() + wait;
    loop {
        let mut ok = true;
        for r in replicas {
            ok &= head(r.addr).await == target;
        }
        if ok || Instant::now() > deadline {
            return ok;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

pub async fn bench(plan: Plan) {
    let s = setup(1);
    let fleets = s.fleets.clone();
    let upstream = start(s.data.clone(), fleets.clone(), None).await;
    let url = format!("http://{}", upstream.addr);
    let mut replicas = Vec::new();
    for i in 0..2 {
        let follow = fleetkb_hub::follow::FollowOptions {
            upstream: url.clone(),
            fleet: "bench".into(),
            token: "tok-r0".into(),
            mode: fleetkb_hub::follow::Mode::Replica,
            poll: Duration::from_secs(1),
            timeout: Duration::from_secs(30),
        };
        let data = s.data.parent().expect("dir").join(format!("replica-{i}"));
        replicas.push(start(data, fleets.clone(), Some(follow)).await);
    }
    // Main's commits before each run: the seed, then every push made.
    let small_history = 1;
    let small = measure_lag(upstream.addr, replicas[0].addr, &plan, "fed", 0).await;
    print_lag(&plan, small_history, &small);
    let equal = replicas_equal(upstream.addr, &replicas, Duration::from_secs(30)).await;
    println!("replicas' main equals the upstream's: {equal}");
    let one = query_rate(&[upstream.addr], plan.clients, plan.query_for).await;
    let mut all = vec![upstream.addr];
    all.extend(replicas.iter().map(|r| r.addr));
    let three = query_rate(&all, plan.clients, plan.query_for).await;
    println!(
        "SPARQL COUNT over the fleet, {} clients: one hub {one:.0} queries/s; upstream + 2 replicas {three:.0} queries/s ({:.2}x)",
        plan.clients,
        three / one
    );
    if plan.history > 0 {
        let filling = Instant::now();
        fill(upstream.addr, plan.history, 1_000_000).await;
        let filled_in = filling.elapsed();
        let caught_up = replicas_equal(upstream.addr, &replicas, Duration::from_secs(600)).await;
        println!(
            "history: {} pushes made upstream in {:.1} s; replicas caught up {caught_up} after {:.1} s",
            plan.history,
            filled_in.as_secs_f64(),
            filling.elapsed().as_secs_f64()
        );
        let large_history = small_history + plan.pushes + plan.history;
        let large = measure_lag(
            upstream.addr,
            replicas[0].addr,
            &plan,
            "fed-large",
            2_000_000,
        )
        .await;
        print_lag(&plan, large_history, &large);
        let ratio = |a: Duration, b: Duration| a.as_secs_f64() / b.as_secs_f64().max(1e-9);
        println!(
            "replica lag, {large_history} vs {small_history} commits of history: p50 {:.2}x  p99 {:.2}x",
            ratio(large.p50, small.p50),
            ratio(large.p99, small.p99)
        );
    }
    for h in replicas.into_iter().chain([upstream]) {
        let _ = h.stop.send(());
        let _ = h.task.await;
    }
}
