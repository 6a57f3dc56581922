//! Hub benchmark: durable push throughput and latency at 1, 16 and 64
//! concurrent robots, `changes?since` cost on a small and a large fleet, and
//! restart time of a large fleet. Prints figures and ratios from one run.
//! `--packs` instead measures reads, restart and `git clone` against the
//! number of pushes a fleet has taken one batch (one pack) at a time.
//! `--storage` edits one 1 MB item 1,000 times (a push each) and compares
//! the repository's size with `git gc --aggressive` and libgit2's
//! `PackBuilder` on the same history.
//! `--scale` measures what a push costs on a small and on a large fleet,
//! over real HTTP (see [`scale_bench`]): latency, throughput at 1 and 64
//! robots and bytes added to the repository per push, with the ratios.
//!
//! `--federation` runs an upstream and two read replicas (`hub follow`)
//! and measures the replicas' lag at 100 pushes/s and query throughput of
//! one hub against three (see `federation.rs`).
//!
//! `--hostile` instead runs the real hub on loopback and measures push
//! latency over HTTP alone and then while a long SPARQL update, a runaway
//! `ORDER BY`, cold `?commit=` queries and idle connections press on it
//! (issue 10.4), and prints the ratio.
//!
//! Pushes go through `Fleet::push` (the same path as `POST /changes` after
//! parsing) with real fsyncs on a temporary folder. `--smoke` shrinks every
//! size so that a test can run it; its figures mean nothing.

use fleetkb_core::patch::{Change, Op};
use fleetkb_core::vocab;
use fleetkb_hub::auth::{Caller, Tokens};
use fleetkb_hub::config::{NewMember, add_member_with_token, load_fleets};
use fleetkb_hub::fleet::{Fleet, FleetOptions};
use fleetkb_hub::metrics::Metrics;
use oxigraph::model::{GraphName, Literal, NamedNode, Quad, Term};
use std::sync::Arc;
use std::time::{Duration, Instant};

mod federation;
mod footprint;
mod http1;
mod scale;

const BASE: &str = "https://kb.example.org/bench/";

/// A valid experience item of `triples` (at least 8) triples: the six
/// spine triples of a `kb:Situation`, participants typed with ontology
/// classes (so the reasoner has work), and comments.
fn experience(robot: &str, n: usize, triples: usize) -> Vec<Change> {
    let graph = NamedNode::new(format!("{BASE}experiences/{robot}-{n}")).expect("iri");
    let subject = NamedNode::new(format!("http://example.org/run/{robot}/{n}")).expect("iri");
    let kb = |l: &str| NamedNode::new(format!("{}{l}", vocab::kb::NS)).expect("iri");
    let iri = |s: &str| NamedNode::new(s).expect("iri");
    let at = Literal::new_typed_literal("2025-01-01T12:00:00Z", iri(vocab::xsd::DATE_TIME));
    let robot_iri = NamedNode::new(format!("http://example.org/robot/{robot}")).expect("iri");
    let mut out: Vec<(NamedNode, NamedNode, Term)> = vec![
        (
            subject.clone(),
            iri(vocab::rdf::TYPE),
            kb("Situation").into(),
        ),
        (subject.clone(), kb("skill"), kb("grasp").into()),
        (subject.clone(), kb("performedBy"), robot_iri.into()),
        (subject.clone(), kb("outcome"), kb("Success").into()),
        (
            subject.clone(),
            iri(vocab::prov::GENERATED_AT_TIME),
            at.into(),
        ),
    ];
    let mut i = 0;
    while out.len() < triples {
        let object =
            NamedNode::new(format!("http://example.org/obj/{robot}/{n}/{i}")).expect("iri");
        out.push((subject.clone(), kb("participant"), object.clone().into()));
        if out.len() < triples {
            let class = if i % 2 == 0 { "Mug" } else { "Plate" };
            out.push((object, iri(vocab::rdf::TYPE), kb(class).into()));
        }
        if out.len() < triples {
            let note = Literal::new_simple_literal(format!("{robot} {n} {i}"));
            out.push((subject.clone(), iri(vocab::rdfs::COMMENT), note.into()));
        }
        i += 1;
    }
    out.into_iter()
        .map(|(s, p, o)| Change {
            op: Op::Add,
            quad: Quad::new(s, p, o, GraphName::NamedNode(graph.clone())),
        })
        .collect()
}

struct Setup {
    _dir: tempfile::TempDir,
    data: std::path::PathBuf,
    fleets: std::path::PathBuf,
}

fn setup(robots: usize) -> Setup {
    let dir = tempfile::tempdir().expect("temp dir");
    let fleets = dir.path().join("fleets");
    std::fs::create_dir_all(&fleets).expect("fleets");
    std::fs::write(
        fleets.join("bench.toml"),
        format!("name = \"bench\"\ngraph_base = \"{BASE}\"\n"),
    )
    .expect("config");
    for i in 0..robots {
        let id = format!("r{i}");
        let new = NewMember {
            fleet: "bench",
            id: &id,
            role: "robot",
            platform: None,
        };
        add_member_with_token(&fleets, &new, &format!("tok-{id}")).expect("member");
    }
    let data = dir.path().join("data");
    Setup {
        _dir: dir,
        data,
        fleets,
    }
}

fn open(s: &Setup) -> (Arc<Fleet>, Tokens) {
    let configs = load_fleets(&s.fleets).expect("configs");
    let tokens = Tokens::new(&configs);
    let config = configs.into_iter().next().expect("one fleet");
    let fleet = Fleet::open(
        config,
        &s.data,
        Arc::new(Metrics::default()),
        FleetOptions::default(),
    )
    .expect("fleet");
    (fleet, tokens)
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    if sorted.is_empty() {
        return Duration::ZERO;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

async fn pushes(robots: usize, per_robot: usize) -> (f64, Duration, Duration) {
    let s = setup(robots);
    let (fleet, tokens) = open(&s);
    let root = fleet.head().expect("root");
    let started = Instant::now();
    let mut tasks = Vec::new();
    for r in 0..robots {
        let fleet = fleet.clone();
        let caller = tokens.lookup(&format!("tok-r{r}")).expect("member").clone();
        tasks.push(tokio::spawn(async move {
            let mut lat = Vec::with_capacity(per_robot);
            let mut prev = root;
            for n in 0..per_robot {
                let t = Instant::now();
                let out = fleet
                    .push(
                        &caller,
                        format!("urn:bench:{r}:{n}"),
                        prev,
                        experience(caller.member.as_str(), n, 20),
                    )
                    .await
                    .expect("push");
                lat.push(t.elapsed());
                prev = fleet.known_commit(&out.head).expect("head");
            }
            lat
        }));
    }
    let mut all = Vec::new();
    for t in tasks {
        all.extend(t.await.expect("task"));
    }
    let secs = started.elapsed().as_secs_f64();
    all.sort();
    fleet.shutdown();
    (
        all.len() as f64 / secs,
        percentile(&all, 0.5),
        percentile(&all, 0.99),
    )
}

/// Grows a fleet by about `triples` triples of 20-triple experience items,
/// in pushes of 5,000 items (through `Fleet::push`, not HTTP: 50,000
/// HTTP pushes would take longer than the measurement); returns main's head.
async fn fill(fleet: &Arc<Fleet>, caller: &Caller, triples: usize) -> git2::Oid {
    let items = triples / 20;
    let chunk = 5_000;
    let mut n = 0;
    let mut prev = fleet.head().expect("root");
    while n < items {
        let mut changes = Vec::new();
        for i in n..(n + chunk).min(items) {
            changes.extend(experience("bulk", i, 20));
        }
        n = (n + chunk).min(items);
        let out = fleet
            .push(caller, format!("urn:bulk:{n}"), prev, changes)
            .await
            .expect("bulk");
        prev = fleet.known_commit(&out.head).expect("head");
    }
    prev
}

/// A fleet of about `triples` triples in 20-triple items, then 5 pushes of
/// 20 triples; returns the time of `changes_since` over those 100 triples
/// and the restart time.
async fn large(triples: usize, rounds: usize) -> (Duration, Duration) {
    let s = setup(1);
    let (fleet, tokens) = open(&s);
    let caller = tokens.lookup("tok-r0").expect("member").clone();
    let mut prev = fill(&fleet, &caller, triples).await;
    let since = prev;
    for i in 0..5 {
        let out = fleet
            .push(
                &caller,
                format!("urn:late:{i}"),
                prev,
                experience("late", i, 20),
            )
            .await
            .expect("late");
        prev = fleet.known_commit(&out.head).expect("head");
    }
    let mut best = Duration::MAX;
    for _ in 0..rounds {
        let t = Instant::now();
        let text = fleet.changes_since(Some(since)).expect("changes");
        best = best.min(t.elapsed());
        assert_eq!(text.lines().filter(|l| l.starts_with("A ")).count(), 100);
    }
    fleet.shutdown();
    drop(fleet);
    let t = Instant::now();
    let (fleet, _) = open(&s);
    let restart = t.elapsed();
    assert_eq!(fleet.head(), Some(prev));
    fleet.shutdown();
    (best, restart)
}

/// Items the `--packs` pushes cycle over, so that trees stay small and the
/// pack count, not the fleet's size, is what grows.
const SLOTS: usize = 200;

/// Push `n` of the `--packs` scenario: slot `n % SLOTS` replaced by a new
/// 8-triple experience (its previous content deleted).
fn slot_push(n: usize) -> Vec<Change> {
    let slot = n % SLOTS;
    let graph = NamedNode::new(format!("{BASE}experiences/slot-{slot}")).expect("iri");
    let regraph = |changes: Vec<Change>, op: Op| -> Vec<Change> {
        changes
            .into_iter()
            .map(|c| Change {
                op,
                quad: Quad::new(
                    c.quad.subject,
                    c.quad.predicate,
                    c.quad.object,
                    GraphName::NamedNode(graph.clone()),
                ),
            })
            .collect()
    };
    let mut out = Vec::new();
    if n >= SLOTS {
        out.extend(regraph(experience("r0", n - SLOTS, 8), Op::Delete));
    }
    out.extend(regraph(experience("r0", n, 8), Op::Add));
    out
}

fn pack_count(repo: &std::path::Path) -> usize {
    std::fs::read_dir(repo.join("objects/pack"))
        .map(|d| {
            d.filter_map(Result::ok)
                .filter(|e| e.file_name().to_string_lossy().ends_with(".idx"))
                .count()
        })
        .unwrap_or(0)
}

/// Figures of one `--packs` run.
struct PackFigures {
    pushes: usize,
    packs: usize,
    push_s: f64,
    head_reads: Duration,
    old_reads: Duration,
    restart: Duration,
    clone: Duration,
}

/// `pushes` sequential single-item pushes (each its own batch and pack),
/// then: `reads` items read through `Fleet::item` at main (the path of
/// `GET /items/...`) and at commits spread over the history (`?commit=`)
/// on a freshly opened fleet, the time of that `Fleet::open`, and `git
/// clone --no-local` of the repository.
async fn packs_run(pushes: usize, reads: usize) -> PackFigures {
    let s = setup(1);
    let (fleet, tokens) = open(&s);
    let caller = tokens.lookup("tok-r0").expect("member").clone();
    let mut prev = fleet.head().expect("root");
    let mut commits = Vec::with_capacity(pushes);
    let started = Instant::now();
    for n in 0..pushes {
        let out = fleet
            .push(&caller, format!("urn:packs:{n}"), prev, slot_push(n))
            .await
            .expect("push");
        prev = fleet.known_commit(&out.head).expect("head");
        commits.push(prev);
    }
    let push_s = started.elapsed().as_secs_f64();
    let path = fleet.path().to_owned();
    fleet.shutdown();
    drop(fleet);
    let packs = pack_count(&path);
    let t = Instant::now();
    let (fleet, _) = open(&s);
    let restart = t.elapsed();
    assert_eq!(fleet.head(), Some(prev));
    let base = fleet.config.graph_base.clone();
    let slot_item = |n: usize| {
        base.item_of_graph(&format!("{BASE}experiences/slot-{}", n % SLOTS))
            .expect("item")
    };
    let t = Instant::now();
    for k in 0..reads {
        let item = slot_item(k % pushes.min(SLOTS));
        fleet.item(&item, None).expect("read at main");
    }
    let head_reads = t.elapsed();
    let t = Instant::now();
    for k in 0..reads {
        let n = k * pushes / reads;
        fleet
            .item(&slot_item(n), Some(commits[n]))
            .expect("read at an old commit");
    }
    let old_reads = t.elapsed();
    fleet.shutdown();
    drop(fleet);
    let clone_dir = tempfile::tempdir().expect("temp dir");
    let t = Instant::now();
    let status = std::process::Command::new("git")
        .args(["clone", "--quiet", "--bare", "--no-local"])
        .arg(&path)
        .arg(clone_dir.path().join("c.git"))
        .env("GIT_CONFIG_GLOBAL", "/dev/null")
        .env("GIT_CONFIG_NOSYSTEM", "1")
        .status();
    let clone = t.elapsed();
    let clone = match status {
        Ok(st) if st.success() => clone,
        _ => Duration::ZERO,
    };
    PackFigures {
        pushes,
        packs,
        push_s,
        head_reads,
        old_reads,
        restart,
        clone,
    }
}

/// One repack of a fleet's packs, as the writer does at the threshold:
/// `pushes` single-push packs (the seed's among them) folded through
/// `RepoWriter::repack_if_needed`.
async fn repack_once(pushes: usize) -> Option<fleetkb_hub::repo::RepackStats> {
    let s = setup(1);
    let (fleet, tokens) = open(&s);
    let caller = tokens.lookup("tok-r0").expect("member").clone();
    let mut prev = fleet.head().expect("root");
    for n in 0..pushes.saturating_sub(1) {
        let out = fleet
            .push(&caller, format!("urn:repack:{n}"), prev, slot_push(n))
            .await
            .expect("push");
        prev = fleet.known_commit(&out.head).expect("head");
    }
    let path = fleet.path().to_owned();
    fleet.shutdown();
    drop(fleet);
    let repo = fleetkb_hub::repo::open(&path).expect("repo");
    let mut w = fleetkb_hub::repo::RepoWriter::new(&repo).expect("writer");
    let threshold = w.pack_count().saturating_sub(1);
    w.repack_if_needed(threshold).expect("repack")
}

async fn packs_bench(smoke: bool) {
    let sizes: &[usize] = if smoke {
        &[10, 40]
    } else {
        &[100, 1_000, 10_000]
    };
    let reads = if smoke { 10 } else { 200 };
    println!(
        "reads, restart and clone vs pack count ({reads} item reads; ratios to the first row):"
    );
    let mut first: Option<PackFigures> = None;
    for &n in sizes {
        let f = packs_run(n, reads).await;
        let b = first.as_ref().unwrap_or(&f);
        let ratio = |a: Duration, b: Duration| a.as_secs_f64() / b.as_secs_f64().max(1e-9);
        println!(
            "  {:>6} pushes {:>6} packs | pushes {:>6.0}/s | {reads} reads at main {:>8.2} ms ({:>5.1}x) | at old commits {:>8.2} ms ({:>5.1}x) | restart {:>8.3} s ({:>5.1}x) | git clone {:>7.3} s ({:>5.1}x)",
            f.pushes,
            f.packs,
            f.pushes as f64 / f.push_s,
            f.head_reads.as_secs_f64() * 1e3,
            ratio(f.head_reads, b.head_reads),
            f.old_reads.as_secs_f64() * 1e3,
            ratio(f.old_reads, b.old_reads),
            f.restart.as_secs_f64(),
            ratio(f.restart, b.restart),
            f.clone.as_secs_f64(),
            ratio(f.clone, b.clone),
        );
        if first.is_none() {
            first = Some(f);
        }
    }
    let n = if smoke {
        8
    } else {
        fleetkb_hub::repo::REPACK_THRESHOLD
    };
    match repack_once(n).await {
        Some(r) => println!(
            "one repack, {} packs of single pushes: {:.1} ms ({} objects, {} KiB; {} pack(s) left)",
            r.folded,
            r.elapsed.as_secs_f64() * 1e3,
            r.objects,
            r.bytes / 1024,
            r.packs_after
        ),
        None => println!("one repack: nothing to fold"),
    }
}

fn folder_bytes(dir: &std::path::Path) -> u64 {
    let mut total = 0;
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            match e.metadata() {
                Ok(m) if m.is_dir() => stack.push(e.path()),
                Ok(m) => total += m.len(),
                Err(_) => {}
            }
        }
    }
    total
}

/// The bytes under `objects/` of a bare clone of the repository at `path`
/// after `git gc --aggressive --prune=now`, and the seconds clone and gc
/// took; `None` without a working `git`.
fn gc_copy_bytes(path: &std::path::Path) -> Option<(u64, f64)> {
    let copy = tempfile::tempdir().expect("temp dir");
    let gc_repo = copy.path().join("gc.git");
    let git = |dir: &std::path::Path, args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .current_dir(dir)
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .env("GIT_CONFIG_NOSYSTEM", "1")
            .status()
            .is_ok_and(|s| s.success())
    };
    let t = Instant::now();
    let from = path.to_str().expect("utf-8 path");
    let ok = git(
        copy.path(),
        &["clone", "--quiet", "--bare", "--no-local", from, "gc.git"],
    ) && git(&gc_repo, &["gc", "--quiet", "--aggressive", "--prune=now"]);
    ok.then(|| {
        (
            folder_bytes(&gc_repo.join("objects")),
            t.elapsed().as_secs_f64(),
        )
    })
}

fn mib(bytes: u64) -> String {
    format!("{:.2} MiB", bytes as f64 / (1 << 20) as f64)
}

/// `--storage`: one item of `triples` triples (about 1 MB of N-Triples)
/// created, then edited `edits` times, one triple changed per push; the
/// repository's objects against `git gc --aggressive` and libgit2's
/// `PackBuilder` over the same history, and what the objects cost
/// uncompressed and without deltas (how the hub stored them before).
async fn storage_bench(smoke: bool) {
    let arg = |name: &str| {
        let args: Vec<String> = std::env::args().collect();
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse::<usize>().ok())
    };
    let (edits, triples) = if smoke { (30, 400) } else { (1_000, 8_000) };
    // `--edits N`, `--triples N`: another history of the same shape.
    let (edits, triples) = (
        arg("--edits").unwrap_or(edits),
        arg("--triples").unwrap_or(triples),
    );
    let s = setup(1);
    let (fleet, tokens) = open(&s);
    let caller = tokens.lookup("tok-r0").expect("member").clone();
    let graph = NamedNode::new(format!("{BASE}experiences/big")).expect("iri");
    let regraph = |c: Change| Change {
        op: c.op,
        quad: Quad::new(
            c.quad.subject,
            c.quad.predicate,
            c.quad.object,
            GraphName::NamedNode(graph.clone()),
        ),
    };
    let subject = NamedNode::new("http://example.org/run/big").expect("iri");
    let note = |k: usize| Change {
        op: Op::Add,
        quad: Quad::new(
            subject.clone(),
            NamedNode::new(vocab::rdfs::COMMENT).expect("iri"),
            Literal::new_simple_literal(format!("edit {k}")),
            GraphName::NamedNode(graph.clone()),
        ),
    };
    let mut first: Vec<Change> = experience("r0", 0, triples)
        .into_iter()
        .map(regraph)
        .collect();
    first.push(note(0));
    let mut prev = fleet.head().expect("root");
    let started = Instant::now();
    let out = fleet
        .push(&caller, "urn:storage:0".into(), prev, first)
        .await
        .expect("create");
    prev = fleet.known_commit(&out.head).expect("head");
    let first_commit = prev;
    for k in 1..=edits {
        let mut old = note(k - 1);
        old.op = Op::Delete;
        let out = fleet
            .push(
                &caller,
                format!("urn:storage:{k}"),
                prev,
                vec![old, note(k)],
            )
            .await
            .expect("edit");
        prev = fleet.known_commit(&out.head).expect("head");
    }
    let push_rate = (edits + 1) as f64 / started.elapsed().as_secs_f64();
    let item = fleet
        .config
        .graph_base
        .item_of_graph(graph.as_str())
        .expect("item");
    let size = fleet.item(&item, None).expect("item").1.len();
    let path = fleet.path().to_owned();
    fleet.shutdown();
    drop(fleet);
    let ours = folder_bytes(&path.join("objects"));
    let packs = pack_count(&path);
    // Restart, and reads at main and at the first version.
    let t = Instant::now();
    let (fleet, _) = open(&s);
    let restart = t.elapsed();
    let t = Instant::now();
    fleet.item(&item, None).expect("read at main");
    let read_main = t.elapsed();
    let t = Instant::now();
    fleet
        .item(&item, Some(first_commit))
        .expect("read at the first version");
    let read_old = t.elapsed();
    fleet.shutdown();
    drop(fleet);
    // The objects as they are, uncompressed and without deltas.
    let repo = git2::Repository::open_bare(&path).expect("repo");
    let mut raw = 0u64;
    repo.odb()
        .expect("odb")
        .foreach(|id| {
            if let Ok((len, _)) = repo.odb().and_then(|o| o.read_header(*id)) {
                raw += len as u64 + 32;
            }
            true
        })
        .expect("objects");
    // libgit2's own packer over the same history.
    let t = Instant::now();
    let mut pb = repo.packbuilder().expect("packbuilder");
    let mut walk = repo.revwalk().expect("walk");
    for r in fleetkb_hub::repo::read_refs(&repo).expect("refs").values() {
        walk.push(*r).expect("push");
    }
    pb.insert_walk(&mut walk).expect("insert");
    let mut buf = git2::Buf::new();
    pb.write_buf(&mut buf).expect("pack");
    let libgit2 = buf.len() as u64;
    let libgit2_s = t.elapsed().as_secs_f64();
    drop(pb);
    drop(walk);
    drop(repo);
    let (gc, gc_s) = match gc_copy_bytes(&path) {
        Some((bytes, s)) => (Some(bytes), s),
        None => (None, 0.0),
    };
    println!(
        "storage after {edits} edits of a {} item (one push each; {push_rate:.0} pushes/s):",
        mib(size as u64)
    );
    match gc {
        Some(gc) => println!(
            "  fleetkb {} in {packs} pack(s) | git gc --aggressive {} ({gc_s:.1} s): {:.2}x (target <= 2x)",
            mib(ours),
            mib(gc),
            ours as f64 / gc.max(1) as f64
        ),
        None => println!(
            "  fleetkb {} in {packs} pack(s) | git gc --aggressive: git not available",
            mib(ours)
        ),
    }
    println!(
        "  libgit2 PackBuilder {} ({libgit2_s:.1} s): {:.2}x | uncompressed, no deltas (as the hub stored objects before) {}: {:.1}x",
        mib(libgit2),
        ours as f64 / libgit2.max(1) as f64,
        mib(raw),
        ours as f64 / raw.max(1) as f64
    );
    println!(
        "  restart {:.3} s | read at main {:.2} ms | at the first version {:.2} ms",
        restart.as_secs_f64(),
        read_main.as_secs_f64() * 1e3,
        read_old.as_secs_f64() * 1e3
    );
}

/// One HTTP/1.1 request on a fresh connection; the status and body.
async fn http(
    addr: std::net::SocketAddr,
    method: &str,
    path: &str,
    token: &str,
    content_type: &str,
    body: &str,
) -> (u16, String) {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let Ok(mut s) = tokio::net::TcpStream::connect(addr).await else {
        return (0, "connect failed".into());
    };
    let head = format!(
        "{method} {path} HTTP/1.1\r\nhost: bench\r\nconnection: close\r\nauthorization: Bearer {token}\r\ncontent-type: {content_type}\r\ncontent-length: {}\r\n\r\n",
        body.len()
    );
    if s.write_all(head.as_bytes()).await.is_err() || s.write_all(body.as_bytes()).await.is_err() {
        return (0, "write failed".into());
    }
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out).await;
    let text = String::from_utf8_lossy(&out).into_owned();
    let status = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_owned())
        .unwrap_or_default();
    (status, body)
}

fn patch_of(id: &str, prev: &str, changes: Vec<Change>) -> String {
    fleetkb_core::patch::Patch {
        id: Some(id.to_owned()),
        prev: Some(fleetkb_core::ids::commit_iri(prev)),
        headers: Vec::new(),
        changes,
    }
    .to_text()
}

/// Robot r0's push of its experience `n` as `POST /changes`, with
/// `H id <urn:bench:{id}>` on `head`: status and body.
async fn http_push(addr: std::net::SocketAddr, id: &str, head: &str, n: usize) -> (u16, String) {
    let body = patch_of(&format!("urn:bench:{id}"), head, experience("r0", n, 20));
    http(
        addr,
        "POST",
        "/fleets/bench/changes",
        "tok-r0",
        "application/rdf-patch",
        &body,
    )
    .await
}

/// `n` pushes of one robot over HTTP, one after the other: p50 and p99.
async fn http_pushes(
    addr: std::net::SocketAddr,
    head: &str,
    tag: &str,
    n: usize,
) -> (Duration, Duration, usize) {
    let mut lat = Vec::with_capacity(n);
    let mut failed = 0;
    for i in 0..n {
        let t = Instant::now();
        let (status, _) =
            http_push(addr, &format!("{tag}:{i}"), head, i + 1_000_000 * tag.len()).await;
        lat.push(t.elapsed());
        if status != 201 {
            failed += 1;
        }
    }
    lat.sort();
    (percentile(&lat, 0.5), percentile(&lat, 0.99), failed)
}

fn serve_options(s: &Setup, query_timeout: Duration) -> fleetkb_hub::server::ServeOptions {
    fleetkb_hub::server::ServeOptions {
        listen: "127.0.0.1:0".into(),
        data: s.data.clone(),
        fleets: s.fleets.clone(),
        max_body: 16 * 1024 * 1024,
        sparql: fleetkb_hub::sparql::SparqlLimits {
            query_timeout,
            ..fleetkb_hub::sparql::SparqlLimits::default()
        },
        connections: fleetkb_hub::connections::ConnLimits::DEFAULT,
        write_queue: fleetkb_hub::supervisor::DEFAULT_QUEUE,
        limits: fleetkb_core::limits::InputLimits::DEFAULT,
    }
}

async fn hostile_bench(smoke: bool) {
    let (pushes_n, idle_n, timeout) = if smoke {
        (5, 50, Duration::from_secs(1))
    } else {
        (60, 2000, Duration::from_secs(5))
    };
    let s = setup(1);
    for (id, role) in [("op", "operator"), ("viewer", "reader")] {
        let new = NewMember {
            fleet: "bench",
            id,
            role,
            platform: None,
        };
        add_member_with_token(&s.fleets, &new, &format!("tok-{id}")).expect("member");
    }
    let options = serve_options(&s, timeout);
    let (ready_tx, ready_rx) = tokio::sync::oneshot::channel();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(fleetkb_hub::server::serve(
        options,
        move |a| {
            let _ = ready_tx.send(a);
        },
        async move {
            let _ = stop_rx.await;
        },
    ));
    let addr = ready_rx.await.expect("hub ready");
    let big: String = (0..1000)
        .map(|i| format!("<http://x/s{i}> <http://x/p> \"{i}\" .\n"))
        .collect();
    let (status, body) = http(
        addr,
        "PUT",
        "/fleets/bench/items/ontology/big",
        "tok-op",
        "application/n-triples",
        &big,
    )
    .await;
    assert!(status < 300, "{status} {body}");
    let (_, summary) = http(addr, "GET", "/fleets/bench", "tok-r0", "text/plain", "").await;
    let head = serde_json::from_str::<serde_json::Value>(&summary).expect("summary")["head"]
        .as_str()
        .expect("head")
        .to_owned();
    let (_, log) = http(addr, "GET", "/fleets/bench/log", "tok-r0", "text/plain", "").await;
    let log: serde_json::Value = serde_json::from_str(&log).expect("log");
    let seed = log
        .as_array()
        .or_else(|| log["commits"].as_array())
        .and_then(|c| c.last())
        .and_then(|c| c["id"].as_str())
        .expect("seed")
        .to_owned();

    let (base50, base99, base_failed) = http_pushes(addr, &head, "quiet", pushes_n).await;

    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let graph = format!("{BASE}ontology/big");
    let loads: Vec<(&str, &str, String, &str)> = vec![
        (
            "/fleets/bench/update",
            "tok-op",
            format!(
                "INSERT {{ GRAPH <{graph}> {{ ?a <http://x/q> ?i }} }} WHERE {{ GRAPH <{graph}> {{ ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }} }}"
            ),
            "application/sparql-update",
        ),
        (
            "/fleets/bench/sparql",
            "tok-viewer",
            format!(
                "SELECT ?x WHERE {{ GRAPH <{graph}> {{ ?a ?b ?c . ?d ?e ?f }} BIND(SHA512(CONCAT(STR(?c), STR(?f))) AS ?x) }} ORDER BY ?x"
            ),
            "application/sparql-query",
        ),
    ];
    let mut hostile = Vec::new();
    for (path, token, text, ctype) in loads {
        let stop = Arc::clone(&stop);
        hostile.push(tokio::spawn(async move {
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                http(addr, "POST", path, token, ctype, &text).await;
            }
        }));
    }
    {
        let stop = Arc::clone(&stop);
        let seed = seed.clone();
        hostile.push(tokio::spawn(async move {
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let path =
                    format!("/fleets/bench/sparql?commit={seed}&query=ASK%7B%3Fs%20%3Fp%20%3Fo%7D");
                http(addr, "GET", &path, "tok-viewer", "text/plain", "").await;
            }
        }));
    }
    let mut idle = Vec::new();
    for _ in 0..idle_n {
        if let Ok(c) = tokio::net::TcpStream::connect(addr).await {
            idle.push(c);
        }
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    let (load50, load99, load_failed) = http_pushes(addr, &head, "hostile", pushes_n).await;
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    drop(idle);
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "push latency over HTTP, {pushes_n} pushes of one robot ({} idle connections, update and sort timeout {} s):",
        idle_n,
        timeout.as_secs()
    );
    println!(
        "  quiet hub:    p50 {:>8.2} ms  p99 {:>8.2} ms  ({base_failed} not acknowledged)",
        ms(base50),
        ms(base99)
    );
    println!(
        "  hostile load: p50 {:>8.2} ms  p99 {:>8.2} ms  ({load_failed} not acknowledged)",
        ms(load50),
        ms(load99)
    );
    println!(
        "  ratio hostile/quiet: p50 {:.1}x  p99 {:.1}x",
        ms(load50) / ms(base50).max(1e-9),
        ms(load99) / ms(base99).max(1e-9)
    );
    for h in hostile {
        let _ = h.await;
    }
    let _ = stop_tx.send(());
    let _ = server.await;
}

fn main() {
    let smoke = std::env::args().any(|a| a == "--smoke");
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .expect("runtime");
    runtime.block_on(async {
        let args: Vec<String> = std::env::args().collect();
        // The children `--scale` runs (see `footprint.rs`).
        match args.get(1..).unwrap_or_default() {
            [mode, file] if mode == "--bare-store" => return footprint::bare_store(file.as_ref()),
            [mode, data, fleets, pushes, from] if mode == "--reopen" => {
                let pushes = pushes.parse().expect("--reopen takes a number of pushes");
                return footprint::reopen(data.as_ref(), fleets.as_ref(), pushes, from).await;
            }
            _ => {}
        }
        if std::env::args().any(|a| a == "--scale") {
            // `--large N` picks the large fleet's size (triples).
            let args: Vec<String> = std::env::args().collect();
            let large = args
                .iter()
                .position(|a| a == "--large")
                .and_then(|i| args.get(i + 1))
                .map(|v| v.parse().expect("--large takes a number of triples"));
            // `--no-footprint`: the push figures and the repository only.
            let footprint = !args.iter().any(|a| a == "--no-footprint");
            let plan = if smoke {
                scale::Plan { small: 2_000, large: large.unwrap_or(10_000), sequential: 5, robots: 4, per_robot: 3, footprint }
            } else {
                scale::Plan { small: 10_000, large: large.unwrap_or(1_000_000), sequential: 100, robots: 64, per_robot: 20, footprint }
            };
            scale::bench(plan).await;
            return;
        }
        if std::env::args().any(|a| a == "--federation") {
            // `--history N`: commits made upstream before the second lag run.
            let history = args
                .iter()
                .position(|a| a == "--history")
                .and_then(|i| args.get(i + 1))
                .map(|v| v.parse().expect("--history takes a number of commits"));
            let plan = if smoke {
                federation::Plan { pushes: 20, rate: 100.0, clients: 2, query_for: Duration::from_millis(300), history: history.unwrap_or(200) }
            } else {
                federation::Plan { pushes: 1000, rate: 100.0, clients: 8, query_for: Duration::from_secs(5), history: history.unwrap_or(20_000) }
            };
            federation::bench(plan).await;
            return;
        }
        if std::env::args().any(|a| a == "--packs") {
            packs_bench(smoke).await;
            return;
        }
        if std::env::args().any(|a| a == "--storage") {
            storage_bench(smoke).await;
            return;
        }
        if std::env::args().any(|a| a == "--hostile") {
            hostile_bench(smoke).await;
            return;
        }
        let only_pushes = std::env::args().any(|a| a == "--pushes");
        let only_restart = std::env::args().any(|a| a == "--restart");
        let levels: &[(usize, usize)] = if only_restart { &[] } else if only_pushes { &[(64, 30)] } else if smoke { &[(1, 5), (4, 5)] } else { &[(1, 200), (16, 60), (64, 30)] };
        let mut base = None;
        println!("durable pushes of 20-triple experiences:");
        for &(robots, per) in levels {
            let (rate, p50, p99) = pushes(robots, per).await;
            let ratio = rate / *base.get_or_insert(rate);
            println!(
                "  {robots:>3} robots x {per:>3}: {rate:>8.0} pushes/s  p50 {:>7.2} ms  p99 {:>7.2} ms  ({ratio:.1}x the 1-robot rate)",
                p50.as_secs_f64() * 1e3,
                p99.as_secs_f64() * 1e3
            );
        }
        if only_pushes {
            return;
        }
        if std::env::args().any(|a| a == "--restart") {
            let (_, r) = large(1_000_000, 1).await;
            println!("restart until the fleet answers:\n  1000000 triples: {:>8.3} s", r.as_secs_f64());
            return;
        }
        let (small, large_n) = if smoke { (2_000, 10_000) } else { (10_000, 1_000_000) };
        let (c_small, r_small) = large(small, 5).await;
        let (c_large, r_large) = large(large_n, 5).await;
        println!("changes?since over 100 changed triples:");
        println!("  fleet of {small:>9} triples: {:>8.3} ms", c_small.as_secs_f64() * 1e3);
        println!(
            "  fleet of {large_n:>9} triples: {:>8.3} ms  ({:.2}x the small fleet; target <= 2x)",
            c_large.as_secs_f64() * 1e3,
            c_large.as_secs_f64() / c_small.as_secs_f64().max(1e-9)
        );
        println!("restart until the fleet answers:");
        println!("  {small:>9} triples: {:>8.3} s", r_small.as_secs_f64());
        println!("  {large_n:>9} triples: {:>8.3} s  (target < 10 s)", r_large.as_secs_f64());
    });
}
