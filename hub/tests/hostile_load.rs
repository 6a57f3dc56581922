//! Issue 10.4: one client must not stall or exhaust the fleet. The real hub
//! on 127.0.0.1:0 takes robot pushes while a long SPARQL update, a runaway
//! ORDER BY, a cold `?commit=` query and thousands of idle connections are
//! in flight: every push is acknowledged and on main, `/healthz` answers,
//! the runaway query gets its 503 and really stops (the running-evaluation
//! gauge returns to 0). Outcomes only, never wall time.

mod common;

use common::*;
use fleetkb_hub::connections::ConnLimits;
use fleetkb_hub::sparql::SparqlLimits;
use std::time::Duration;

/// Idle connections the test holds open (client ends; the hub closes
/// its ends of the idlest when it needs room).
const IDLE: usize = 10_000;
const PUSHES: usize = 20;

/// Raises this process's soft descriptor limit to its hard limit with
/// `prlimit` (no unsafe code needed); returns the soft limit now.
fn raise_fd_limit() -> usize {
    let soft = || -> Option<(usize, String)> {
        let text = std::fs::read_to_string("/proc/self/limits").ok()?;
        let line = text.lines().find(|l| l.starts_with("Max open files"))?;
        let mut parts = line.split_whitespace().skip(3);
        let soft = parts.next()?.parse().ok()?;
        Some((soft, parts.next()?.to_owned()))
    };
    if let Some((_, hard)) = soft() {
        let _ = std::process::Command::new("prlimit")
            .args([
                "--pid",
                &std::process::id().to_string(),
                &format!("--nofile={hard}:{hard}"),
            ])
            .status();
    }
    soft().map(|(s, _)| s).unwrap_or(1024)
}

fn client() -> reqwest::Client {
    // A fresh connection per request: the hub may close pooled idle ones
    // to make room, which is not what this test is about.
    reqwest::Client::builder()
        .pool_max_idle_per_host(0)
        .build()
        .expect("client")
}

async fn text(r: reqwest::Response) -> (u16, String) {
    let status = r.status().as_u16();
    (status, r.text().await.unwrap_or_default())
}

async fn running(c: &reqwest::Client, base: &str) -> u64 {
    let (_, body) = text(
        c.get(format!("{base}/metrics"))
            .bearer_auth("tok-viewer")
            .send()
            .await
            .expect("metrics"),
    )
    .await;
    body.lines()
        .find_map(|l| l.strip_prefix("fleetkb_sparql_running "))
        .and_then(|v| v.trim().parse().ok())
        .expect("the running-evaluation gauge")
}

fn big_item(n: usize) -> String {
    (0..n)
        .map(|i| format!("<http://x/s{i}> <http://x/p> \"{i}\" .\n"))
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn pushes_are_acknowledged_while_a_long_update_a_runaway_sort_a_cold_commit_query_and_idle_sockets_press_on_the_hub()
 {
    let limit = raise_fd_limit();
    // Client ends stay open; the hub's ends are bounded by its limit.
    let idle = IDLE.min(limit.saturating_sub(1500));
    if idle < IDLE {
        eprintln!("descriptor limit {limit}: holding {idle} idle connections instead of {IDLE}");
    }
    let hub = start(
        SparqlLimits {
            query_timeout: Duration::from_secs(2),
            max_sorted: 50_000_000,
            ..SparqlLimits::DEFAULT
        },
        ConnLimits {
            max_connections: 256,
            ..ConnLimits::DEFAULT
        },
    )
    .await;
    let base = format!("http://{}", hub.addr);
    let c = client();
    let big = format!("{GRAPH_BASE}ontology/big");
    let (status, body) = text(
        c.put(format!("{base}/fleets/lab/items/ontology/big"))
            .bearer_auth("tok-op")
            .header("content-type", "application/n-triples")
            .body(big_item(1000))
            .send()
            .await
            .expect("put"),
    )
    .await;
    assert!(status < 300, "{status} {body}");
    let seed = {
        let (_, body) = text(
            c.get(format!("{base}/fleets/lab/log"))
                .bearer_auth("tok-viewer")
                .send()
                .await
                .expect("log"),
        )
        .await;
        let log: serde_json::Value = serde_json::from_str(&body).expect("log json");
        let commits = log
            .as_array()
            .or_else(|| log["commits"].as_array())
            .expect("commits");
        commits.last().expect("the seed commit")["id"]
            .as_str()
            .expect("id")
            .to_owned()
    };

    // 1. Idle connections: opened and never written to.
    let mut sockets = Vec::with_capacity(idle);
    for _ in 0..idle {
        match tokio::net::TcpStream::connect(hub.addr).await {
            Ok(s) => sockets.push(s),
            Err(e) => panic!("connect {}: {e}", sockets.len()),
        }
    }

    // 2. A long update, a runaway sort and a cold commit query, in flight.
    let update = {
        let c = c.clone();
        let url = format!("{base}/fleets/lab/update");
        let text_ = format!(
            "INSERT {{ GRAPH <{big}> {{ ?a <http://x/q> ?i }} }} WHERE {{ GRAPH <{big}> {{ ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }} }}"
        );
        tokio::spawn(async move {
            text(
                c.post(url)
                    .bearer_auth("tok-op")
                    .header("content-type", "application/sparql-update")
                    .body(text_)
                    .send()
                    .await
                    .expect("update"),
            )
            .await
        })
    };
    let sort = {
        let c = c.clone();
        let url = format!("{base}/fleets/lab/sparql");
        let q = format!(
            "SELECT ?x WHERE {{ GRAPH <{big}> {{ ?a ?b ?c . ?d ?e ?f }} BIND(SHA512(CONCAT(STR(?c), STR(?f))) AS ?x) }} ORDER BY ?x"
        );
        tokio::spawn(async move {
            text(
                c.post(url)
                    .bearer_auth("tok-viewer")
                    .header("content-type", "application/sparql-query")
                    .body(q)
                    .send()
                    .await
                    .expect("sort"),
            )
            .await
        })
    };
    let cold = {
        let c = c.clone();
        let url = format!(
            "{base}/fleets/lab/sparql?commit={seed}&query={}",
            "ASK%20%7B%20%3Fs%20%3Fp%20%3Fo%20%7D"
        );
        tokio::spawn(async move {
            text(
                c.get(url)
                    .bearer_auth("tok-viewer")
                    .header("accept", "application/sparql-results+json")
                    .send()
                    .await
                    .expect("cold"),
            )
            .await
        })
    };

    // 3. A robot pushes meanwhile; every push is acknowledged.
    let head = {
        let (_, body) = text(
            c.get(format!("{base}/fleets/lab"))
                .bearer_auth("tok-r1")
                .send()
                .await
                .expect("fleet"),
        )
        .await;
        let v: serde_json::Value = serde_json::from_str(&body).expect("fleet json");
        v["head"].as_str().expect("head").to_owned()
    };
    for n in 0..PUSHES {
        let item = format!("experiences/hostile-{n}");
        let body = patch_text(&format!("urn:hostile:{n}"), &head, create(&item, &item));
        let (status, text_) = text(
            c.post(format!("{base}/fleets/lab/changes"))
                .bearer_auth("tok-r1")
                .header("content-type", "application/rdf-patch")
                .body(body)
                .send()
                .await
                .expect("push"),
        )
        .await;
        assert_eq!(status, 201, "push {n}: {text_}");
    }
    let (status, body) = text(
        c.get(format!("{base}/healthz"))
            .send()
            .await
            .expect("healthz"),
    )
    .await;
    assert_eq!((status, body.as_str()), (200, "ok\n"), "healthz under load");

    let (status, body) = update.await.expect("update task");
    assert_eq!(status, 503, "the long update stops at its limit: {body}");
    assert!(body.contains("query_timeout"), "{body}");
    let (status, body) = sort.await.expect("sort task");
    assert_eq!(status, 503, "the runaway sort stops at its limit: {body}");
    assert!(body.contains("query_timeout"), "{body}");
    let (status, body) = cold.await.expect("cold task");
    assert!(
        status == 200 || body.contains("query_timeout"),
        "the cold commit query answers: {status} {body}"
    );

    // The stopped evaluations really stopped: no thread still sorts.
    let mut polls = 0;
    while running(&c, &base).await > 0 {
        polls += 1;
        assert!(polls < 600, "a stopped evaluation kept running");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    // Every acknowledged push is on main.
    for n in 0..PUSHES {
        let (status, body) = text(
            c.get(format!("{base}/fleets/lab/items/experiences/hostile-{n}"))
                .bearer_auth("tok-viewer")
                .send()
                .await
                .expect("get"),
        )
        .await;
        assert_eq!(status, 200, "push {n} is on main: {body}");
    }
    drop(sockets);
    let Served { mut stop, task, .. } = hub;
    let _ = stop.take().expect("stop").send(());
    task.await.expect("the hub stops");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_connection_sending_a_body_too_slowly_is_cut_off_with_408() {
    use tokio::io::AsyncWriteExt;
    let hub = start(
        SparqlLimits::DEFAULT,
        ConnLimits {
            body_timeout: Duration::from_millis(300),
            ..ConnLimits::DEFAULT
        },
    )
    .await;
    let mut s = tokio::net::TcpStream::connect(hub.addr)
        .await
        .expect("connect");
    s.write_all(
        b"POST /fleets/lab/changes HTTP/1.1\r\nhost: x\r\nauthorization: Bearer tok-r1\r\ncontent-type: application/rdf-patch\r\ncontent-length: 1000\r\n\r\nTX .\n",
    )
    .await
    .expect("write");
    let mut answer = Vec::new();
    let _ = tokio::io::AsyncReadExt::read_to_end(&mut s, &mut answer).await;
    let answer = String::from_utf8_lossy(&answer);
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(answer.contains("request_timeout"), "{answer}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn healthz_answers_when_every_connection_is_busy() {
    use tokio::io::AsyncWriteExt;
    let hub = start(
        SparqlLimits::DEFAULT,
        ConnLimits {
            max_connections: 4,
            header_timeout: Duration::from_secs(30),
            ..ConnLimits::DEFAULT
        },
    )
    .await;
    // Four connections, each with a request in flight (a body that never
    // finishes within the test), so none is idle.
    let mut busy = Vec::new();
    for _ in 0..4 {
        let mut s = tokio::net::TcpStream::connect(hub.addr)
            .await
            .expect("connect");
        s.write_all(
            b"POST /fleets/lab/changes HTTP/1.1\r\nhost: x\r\nauthorization: Bearer tok-r1\r\ncontent-type: application/rdf-patch\r\ncontent-length: 100\r\n\r\nT",
        )
        .await
        .expect("write");
        busy.push(s);
    }
    tokio::time::sleep(Duration::from_millis(200)).await;
    let c = client();
    let base = format!("http://{}", hub.addr);
    let r = c
        .get(format!("{base}/healthz"))
        .send()
        .await
        .expect("healthz");
    assert_eq!(r.status().as_u16(), 200);
    let r = c
        .get(format!("{base}/fleets"))
        .bearer_auth("tok-r1")
        .send()
        .await
        .expect("fleets");
    assert_eq!(r.status().as_u16(), 503);
    assert!(r.headers().contains_key("retry-after"));
    drop(busy);
}
