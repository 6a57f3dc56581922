//! The agent's sync against a real hub process on loopback: two robots,
//! offline and back, a clash and its resolution, a sync killed midway and
//! restarted, a retried push applied once, and bad hubs and tokens.

mod hub_support;

use fleetkb_agent::kb::{Kb, SystemClock};
use hub_support::{HubProcess, fleetkb, init_kb, request, start_hub, text, write_fleet};
use std::io::{Read, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

const FIXTURES: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/merge/colour_set_both_ways_breaks_a_functional_property"
);

fn fixture(name: &str) -> PathBuf {
    Path::new(FIXTURES).join(name)
}

struct Fixture {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    hub: HubProcess,
}

impl Fixture {
    fn new() -> Self {
        let tmp = tempfile::tempdir().expect("temp dir");
        let root = tmp.path().to_owned();
        write_fleet(&root.join("fleets"), 2);
        let hub = start_hub(&root.join("data"), &root.join("fleets"));
        Fixture {
            _tmp: tmp,
            root,
            hub,
        }
    }

    fn url(&self) -> String {
        format!("http://{}", self.hub.addr)
    }

    fn init(&self, robot: &str) -> String {
        init_kb(&self.root, &self.url(), robot)
    }

    fn restart_hub(&mut self) {
        self.hub.child.kill().expect("kill the hub");
        self.hub.child.wait().expect("the hub stops");
        self.hub = start_hub(&self.root.join("data"), &self.root.join("fleets"));
    }

    fn log_len(&self) -> usize {
        let a = request(
            &self.hub.addr,
            "GET",
            "/fleets/lab/log?limit=1000",
            Some("tok-op"),
            &[],
            b"",
        )
        .expect("log");
        assert_eq!(a.status, 200, "{}", a.body);
        let v: serde_json::Value = serde_json::from_str(&a.body).expect("log JSON");
        v.as_array().expect("log array").len()
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        let _ = self.hub.child.kill();
        let _ = self.hub.child.wait();
    }
}

fn sync(kb: &str) -> (Output, serde_json::Value) {
    let o = fleetkb(&["agent", "sync", "--kb", kb]);
    let v = serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null);
    (o, v)
}

fn status(kb: &str) -> serde_json::Value {
    let o = fleetkb(&["agent", "status", "--kb", kb]);
    assert!(o.status.success(), "{}", text(&o));
    serde_json::from_slice(&o.stdout).expect("status JSON")
}

fn put(kb: &str, file: &Path) -> Output {
    fleetkb(&[
        "agent",
        "put",
        "--kb",
        kb,
        "objects",
        "tape",
        &file.display().to_string(),
    ])
}

/// The colours the robot sees for the tape, sorted.
fn colours(kb: &str) -> Vec<String> {
    let q = "SELECT ?c WHERE { <https://kb.example.org/demo/objects/tape-1> <https://w3id.org/fleetkb#hasColor> ?c } ORDER BY ?c";
    let o = fleetkb(&["agent", "query", "--kb", kb, q]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("SPARQL JSON");
    v["results"]["bindings"]
        .as_array()
        .expect("bindings")
        .iter()
        .map(|b| b["c"]["value"].as_str().expect("IRI").to_owned())
        .collect()
}

fn set_hub_url(kb: &str, url: &str) {
    let mut k = Kb::open(Path::new(kb), Arc::new(SystemClock)).expect("open KB");
    let mut c = k.config().clone();
    c.hub_url = url.to_owned();
    k.set_config(c).expect("write kb.toml");
}

fn staged_count(kb: &str) -> usize {
    status(kb)["staged"].as_array().expect("staged").len()
}

const BLACK: &str = "https://w3id.org/fleetkb#Black";
const WHITE: &str = "https://w3id.org/fleetkb#White";

#[test]
fn two_robots_share_a_clash_is_held_until_resolved() {
    let f = Fixture::new();
    let r1 = f.init("r1");
    let r2 = f.init("r2");
    let o = put(&r1, &fixture("base.ttl"));
    assert!(o.status.success(), "{}", text(&o));
    let (o, v) = sync(&r1);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(v["pushed"], 1, "{v}");
    assert_eq!(staged_count(&r1), 0);
    let (o, v) = sync(&r2);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(v["head"], status(&r1)["base_commit"], "{v}");
    assert_eq!(colours(&r2), Vec::<String>::new());

    // Both set a colour from the same base: r1 first, then r2 clashes.
    assert!(put(&r1, &fixture("ours.ttl")).status.success());
    assert!(put(&r2, &fixture("theirs.ttl")).status.success());
    let (o, _) = sync(&r1);
    assert!(o.status.success(), "{}", text(&o));
    let (o, v) = sync(&r2);
    assert!(o.status.success(), "{}", text(&o));
    let conflicts = v["conflicts"].as_array().expect("conflicts").clone();
    assert_eq!(conflicts.len(), 1, "{v}");
    let id = conflicts[0].as_str().expect("id").to_owned();
    // r2 keeps its own version while the conflict is open, and does not
    // push it again.
    assert_eq!(colours(&r2), vec![WHITE.to_owned()]);
    assert_eq!(colours(&r1), vec![BLACK.to_owned()]);
    let (o, v) = sync(&r2);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(v["pushed"], 0, "{v}");
    assert_eq!(v["conflicts"].as_array().map(Vec::len), Some(1));
    assert_eq!(status(&r2)["conflicts"][0]["item"], "objects/tape");

    // The operator takes r2's side; r2 then takes the decision.
    let a = request(
        &f.hub.addr,
        "POST",
        &format!("/fleets/lab/conflicts/{id}/resolve"),
        Some("tok-op"),
        &[("Content-Type", "application/json")],
        br#"{"take": "theirs"}"#,
    )
    .expect("resolve");
    assert_eq!(a.status, 200, "{}", a.body);
    let (o, v) = sync(&r2);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(v["conflicts"].as_array().map(Vec::len), Some(0), "{v}");
    assert_eq!(staged_count(&r2), 0);
    assert_eq!(colours(&r2), vec![WHITE.to_owned()]);
    let (o, _) = sync(&r1);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(colours(&r1), vec![WHITE.to_owned()]);
}

#[test]
fn offline_sync_exits_3_keeps_changes_and_sends_them_later() {
    let mut f = Fixture::new();
    let r1 = f.init("r1");
    let (o, _) = sync(&r1);
    assert!(o.status.success(), "{}", text(&o));
    // A port nothing listens on.
    let dead = TcpListener::bind("127.0.0.1:0").expect("bind");
    let dead_url = format!("http://{}", dead.local_addr().expect("addr"));
    drop(dead);
    set_hub_url(&r1, &dead_url);
    assert!(put(&r1, &fixture("base.ttl")).status.success());
    let (o, _) = sync(&r1);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot be reached"));
    assert_eq!(staged_count(&r1), 1);
    f.restart_hub();
    set_hub_url(&r1, &f.url());
    let before = f.log_len();
    let (o, v) = sync(&r1);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(v["pushed"], 1, "{v}");
    assert_eq!(staged_count(&r1), 0);
    assert_eq!(f.log_len(), before + 1);
}

/// A server that accepts connections, reads the request and never answers.
fn stalled_server() -> (String, std::thread::JoinHandle<()>) {
    let l = TcpListener::bind("127.0.0.1:0").expect("bind");
    let addr = l.local_addr().expect("addr").to_string();
    let h = std::thread::spawn(move || {
        if let Ok((mut s, _)) = l.accept() {
            let mut buf = [0u8; 4096];
            let _ = s.set_read_timeout(Some(Duration::from_secs(10)));
            let _ = s.read(&mut buf);
            std::thread::sleep(Duration::from_secs(10));
        }
    });
    (format!("http://{addr}"), h)
}

#[test]
fn a_sync_killed_midway_resends_the_same_id_and_applies_once() {
    let f = Fixture::new();
    let r1 = f.init("r1");
    let (o, _) = sync(&r1);
    assert!(o.status.success(), "{}", text(&o));
    let (stalled, _h) = stalled_server();
    set_hub_url(&r1, &stalled);
    assert!(put(&r1, &fixture("base.ttl")).status.success());
    let mut child = Command::new(env!("CARGO_BIN_EXE_fleetkb"))
        .args(["agent", "sync", "--kb", &r1])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn sync");
    let outbox = Path::new(&r1).join("sync/outbox.patch");
    let start = Instant::now();
    while !outbox.exists() && start.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(outbox.exists(), "the push is written before it is sent");
    child.kill().expect("kill the sync");
    child.wait().expect("reaped");
    assert_eq!(staged_count(&r1), 1);
    assert_eq!(status(&r1)["push_in_flight"], true);

    // The hub got the push after all (the answer was lost): send it as is.
    let patch = std::fs::read(&outbox).expect("outbox");
    let before = f.log_len();
    let a = request(
        &f.hub.addr,
        "POST",
        "/fleets/lab/changes",
        Some("tok-r1"),
        &[("Content-Type", "application/rdf-patch")],
        &patch,
    )
    .expect("push");
    assert_eq!(a.status, 201, "{}", a.body);
    let first: serde_json::Value = serde_json::from_str(&a.body).expect("JSON");
    assert_eq!(f.log_len(), before + 1);

    set_hub_url(&r1, &f.url());
    let (o, v) = sync(&r1);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(v["pushed"], 1, "{v}");
    assert_eq!(v["head"], first["head"], "{v}");
    assert_eq!(f.log_len(), before + 1, "the retried push is applied once");
    assert_eq!(staged_count(&r1), 0);
    assert!(!outbox.exists());
}

/// A server that answers every request with `response`.
fn canned_server(response: &'static str) -> String {
    let l = TcpListener::bind("127.0.0.1:0").expect("bind");
    let addr = l.local_addr().expect("addr").to_string();
    std::thread::spawn(move || {
        for s in l.incoming().take(8) {
            let Ok(mut s) = s else { continue };
            let mut buf = [0u8; 8192];
            let _ = s.set_read_timeout(Some(Duration::from_secs(2)));
            let _ = s.read(&mut buf);
            let _ = s.write_all(response.as_bytes());
        }
    });
    format!("http://{addr}")
}

#[test]
fn bad_hubs_tokens_and_items_lose_nothing() {
    let f = Fixture::new();
    let r1 = f.init("r1");
    let (o, _) = sync(&r1);
    assert!(o.status.success(), "{}", text(&o));
    assert!(put(&r1, &fixture("base.ttl")).status.success());

    let cases: [(&str, &str); 2] = [
        (
            "garbage 201",
            "HTTP/1.1 201 Created\r\nContent-Length: 9\r\nConnection: close\r\n\r\nnot json!",
        ),
        (
            "garbage 400",
            "HTTP/1.1 400 Bad Request\r\nContent-Length: 5\r\nConnection: close\r\n\r\n<html",
        ),
    ];
    for (name, response) in cases {
        set_hub_url(&r1, &canned_server(response));
        let (o, _) = sync(&r1);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("garbage"),
            "{name}: {}",
            text(&o)
        );
        assert_eq!(staged_count(&r1), 1, "{name}");
    }

    // A wrong token.
    set_hub_url(&r1, &f.url());
    let mut k = Kb::open(Path::new(&r1), Arc::new(SystemClock)).expect("open");
    let mut c = k.config().clone();
    c.token = Some("wrong".into());
    k.set_config(c).expect("config");
    drop(k);
    let (o, _) = sync(&r1);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("unauthorized"),
        "{}",
        text(&o)
    );
    assert_eq!(staged_count(&r1), 1);

    // An invalid item is refused at put; nothing more is staged.
    let bad = f.root.join("bad.ttl");
    std::fs::write(
        &bad,
        "@prefix kb: <https://w3id.org/fleetkb#> .\n<urn:x> a kb:ObjectSignature .\n",
    )
    .expect("write");
    let o = fleetkb(&[
        "agent",
        "put",
        "--kb",
        &r1,
        "objects",
        "bad",
        &bad.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert_eq!(staged_count(&r1), 1);

    // Not a KB folder.
    let o = fleetkb(&[
        "agent",
        "status",
        "--kb",
        &f.root.join("nope").display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn a_commit_event_from_the_hub_triggers_a_pull() {
    use fleetkb_agent::sync::SyncClient;
    let f = Fixture::new();
    let r1 = f.init("r1");
    let r2 = f.init("r2");
    let (o, _) = sync(&r2);
    assert!(o.status.success(), "{}", text(&o));
    let kb2 = Kb::open(Path::new(&r2), Arc::new(SystemClock)).expect("open r2");
    let client = SyncClient::new(kb2.config()).expect("client");
    drop(kb2);
    // Nothing happens: the wait ends with `false` at its deadline.
    assert!(
        !client
            .wait_for_commit(Duration::from_millis(300))
            .expect("events")
    );
    let waiter = std::thread::spawn(move || {
        let came = client
            .wait_for_commit(Duration::from_secs(20))
            .expect("events");
        let mut kb2 = Kb::open(Path::new(&r2), Arc::new(SystemClock)).expect("open r2");
        let summary = client.sync(&mut kb2).expect("sync r2");
        (came, summary)
    });
    std::thread::sleep(Duration::from_millis(300));
    assert!(put(&r1, &fixture("base.ttl")).status.success());
    let (o, v) = sync(&r1);
    assert!(o.status.success(), "{}", text(&o));
    let (came, summary) = waiter.join().expect("waiter");
    assert!(came, "the commit event arrived");
    assert_eq!(summary.pulled, 1);
    assert_eq!(summary.head, v["head"].as_str().expect("head"));
}

/// `agent query` with an ASK, through the real binary.
fn ask(kb: &str, q: &str) -> bool {
    let o = fleetkb(&["agent", "query", "--kb", kb, q]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("SPARQL JSON");
    v["boolean"].as_bool().expect("an ASK answer")
}

/// Issue 11, point 4: a robot stages `Mug rdfs:subClassOf Tableware` and an
/// object typing `m1` a Mug; `agent query "ASK { m1 a Tableware }"` was
/// false before and after sync, since the agent never reasoned over items.
/// Items are reasoned over with the rule set the hub uses, schema triples
/// in items included, and follow every change.
#[test]
fn a_class_staged_in_an_item_is_reasoned_over_locally_before_and_after_sync() {
    let f = Fixture::new();
    let r1 = f.init("r1");
    let put_item = |id: &str, body: &str| {
        let file = f.root.join(format!("{id}.ttl"));
        std::fs::write(
            &file,
            format!(
                "@prefix kb: <https://w3id.org/fleetkb#> .
                 @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
                 @prefix o: <https://kb.example.org/demo/objects/> .
                 @prefix my: <https://kb.example.org/demo/classes#> .
                 {body}"
            ),
        )
        .expect("write");
        let o = fleetkb(&[
            "agent",
            "put",
            "--kb",
            &r1,
            "objects",
            id,
            &file.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
    };
    let tableware = |x: &str| {
        ask(
            &r1,
            &format!(
                "ASK {{ <https://kb.example.org/demo/objects/{x}> a <https://kb.example.org/demo/classes#Tableware> }}"
            ),
        )
    };
    put_item(
        "mug",
        "o:mug-sig a kb:ObjectSignature ; kb:describes o:m1 ; rdfs:label \"mug\"@en .
         my:Mug rdfs:subClassOf my:Tableware .
         o:m1 a my:Mug .",
    );
    assert!(
        tableware("m1"),
        "staged: the item's own class hierarchy applies"
    );
    let (o, _) = sync(&r1);
    assert!(o.status.success(), "{}", text(&o));
    assert!(tableware("m1"), "after sync");
    // Another item's object is typed through the first item's schema.
    put_item(
        "cup2",
        "o:cup2-sig a kb:ObjectSignature ; kb:describes o:c2 ; rdfs:label \"cup\"@en .
         o:c2 a my:Mug .",
    );
    assert!(tableware("c2"), "schema of one item, data of another");
    // The schema triple goes: what rested on it goes with it.
    put_item(
        "mug",
        "o:mug-sig a kb:ObjectSignature ; kb:describes o:m1 ; rdfs:label \"mug\"@en .
         o:m1 a my:Mug .",
    );
    assert!(
        !tableware("m1") && !tableware("c2"),
        "retracted with the schema"
    );
    let (o, _) = sync(&r1);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!tableware("c2"), "and after sync");
}
