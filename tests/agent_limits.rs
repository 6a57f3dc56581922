//! Issue 10.3, "one robot's item must not break every robot", from the
//! robot's side: an item larger than the agent holds (from a hub configured
//! with a larger `--max-literal`, or a file already in the KB folder) is
//! skipped and reported (stderr, `agent sync` and `agent status` JSON);
//! every other command and item keeps working, and once the hub's item is
//! back within the limit the next sync brings it.

mod hub_support;

use hub_support::{HubProcess, fleetkb, init_kb, request, start_hub_with, text, write_fleet};
use std::path::Path;
use std::process::Output;

const MIB: usize = 1 << 20;

struct Fixture {
    _tmp: tempfile::TempDir,
    root: std::path::PathBuf,
    hub: HubProcess,
}

impl Fixture {
    /// A hub whose items may hold literals of 4 MiB, four times what an
    /// agent holds.
    fn new() -> Self {
        let tmp = tempfile::tempdir().expect("temp dir");
        let root = tmp.path().to_owned();
        write_fleet(&root.join("fleets"), 2);
        let hub = start_hub_with(
            &root.join("data"),
            &root.join("fleets"),
            &["--max-literal", "4194304", "--max-body", "33554432"],
        );
        Fixture {
            _tmp: tmp,
            root,
            hub,
        }
    }

    fn init(&self, robot: &str) -> String {
        init_kb(&self.root, &format!("http://{}", self.hub.addr), robot)
    }

    /// The operator puts `objects/{id}` with an `rdfs:comment` of `bytes`.
    fn put_object(&self, id: &str, bytes: usize) {
        let nt = object(id, bytes);
        let a = request(
            &self.hub.addr,
            "PUT",
            &format!("/fleets/lab/items/objects/{id}"),
            Some("tok-op"),
            &[("Content-Type", "application/n-triples")],
            nt.as_bytes(),
        )
        .expect("put");
        assert!(
            a.status == 200 || a.status == 201,
            "{}: {}",
            a.status,
            a.body
        );
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        let _ = self.hub.child.kill();
        let _ = self.hub.child.wait();
    }
}

/// An object signature with a comment of `bytes` bytes.
fn object(id: &str, bytes: usize) -> String {
    let s = format!("<http://example.org/{id}>");
    format!(
        "{s} <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <https://w3id.org/fleetkb#ObjectSignature> .\n\
         {s} <https://w3id.org/fleetkb#describes> <https://w3id.org/fleetkb#Cup> .\n\
         {s} <http://www.w3.org/2000/01/rdf-schema#comment> \"{}\" .\n",
        "x".repeat(bytes)
    )
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", text(o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("JSON ({e}): {}", text(o)))
}

fn sync(kb: &str) -> (Output, serde_json::Value) {
    let o = fleetkb(&["agent", "sync", "--kb", kb]);
    let v = json(&o);
    (o, v)
}

/// The objects the KB answers a query about.
fn objects(kb: &str) -> Vec<String> {
    let q = "SELECT ?o WHERE { GRAPH ?g { ?o a <https://w3id.org/fleetkb#ObjectSignature> } } ORDER BY ?o";
    let v = json(&fleetkb(&["agent", "query", "--kb", kb, q]));
    v["results"]["bindings"]
        .as_array()
        .expect("bindings")
        .iter()
        .map(|b| b["o"]["value"].as_str().expect("IRI").to_owned())
        .collect()
}

fn skipped(v: &serde_json::Value) -> Vec<(String, String)> {
    v["skipped"]
        .as_array()
        .expect("skipped")
        .iter()
        .map(|s| {
            (
                s["item"].as_str().expect("item").to_owned(),
                s["from"].as_str().expect("from").to_owned(),
            )
        })
        .collect()
}

#[test]
fn an_agent_pulling_an_over_limit_item_keeps_answering_query_and_status() {
    let f = Fixture::new();
    f.put_object("cup", 10);
    f.put_object("big", 2 * MIB);
    let r1 = f.init("r1");

    let (o, summary) = sync(&r1);
    assert_eq!(
        skipped(&summary),
        [("objects/big".to_owned(), "hub".to_owned())]
    );
    let reason = summary["skipped"][0]["reason"].as_str().expect("reason");
    assert!(
        reason.contains("2097152") && reason.contains("1048576"),
        "{reason}"
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("item objects/big skipped"), "{stderr}");

    // Every other command works; the cup is there, the big item is not.
    assert_eq!(objects(&r1), ["http://example.org/cup"]);
    let status = json(&fleetkb(&["agent", "status", "--kb", &r1]));
    assert_eq!(
        skipped(&status),
        [("objects/big".to_owned(), "hub".to_owned())]
    );
    let (_, again) = sync(&r1);
    assert_eq!(skipped(&again).len(), 1, "still skipped, still said");
    let ttl = f.root.join("mug.ttl");
    std::fs::write(
        &ttl,
        "<http://example.org/mug> a <https://w3id.org/fleetkb#ObjectSignature> ; \
         <https://w3id.org/fleetkb#describes> <https://w3id.org/fleetkb#Mug> .",
    )
    .expect("write");
    let o = fleetkb(&[
        "agent",
        "put",
        "--kb",
        &r1,
        "objects",
        "mug",
        &ttl.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (_, pushed) = sync(&r1);
    assert_eq!(pushed["pushed"], 1, "{pushed}");

    // The hub's item shrinks: the next sync fetches it whole and keeps it.
    f.put_object("big", 100);
    let (_, fixed) = sync(&r1);
    assert_eq!(skipped(&fixed), []);
    assert_eq!(
        objects(&r1),
        [
            "http://example.org/big",
            "http://example.org/cup",
            "http://example.org/mug"
        ]
    );
}

#[test]
fn an_over_limit_file_already_in_the_kb_is_skipped_not_fatal() {
    let f = Fixture::new();
    f.put_object("cup", 10);
    let r2 = f.init("r2");
    sync(&r2);
    // A file an older agent wrote, or a hand copy: larger than the agent
    // holds. Before, every command exited 2 until it was deleted by hand.
    let file = Path::new(&r2).join("synced/objects/huge.nt");
    std::fs::write(&file, object("huge", 2 * MIB)).expect("write");
    let o = fleetkb(&["agent", "query", "--kb", &r2, "ASK { ?s ?p ?o }"]);
    assert!(o.status.success(), "{}", text(&o));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("item objects/huge skipped") && stderr.contains("not loaded"),
        "{stderr}"
    );
    assert_eq!(objects(&r2), ["http://example.org/cup"]);
    let status = json(&fleetkb(&["agent", "status", "--kb", &r2]));
    assert_eq!(
        skipped(&status),
        [("objects/huge".to_owned(), "synced".to_owned())]
    );
    // The next sync asks the hub, which has no such item: the file goes,
    // and so does the warning.
    let (_, summary) = sync(&r2);
    assert_eq!(skipped(&summary), []);
    assert!(!file.exists());
    let o = fleetkb(&["agent", "status", "--kb", &r2]);
    assert!(
        !String::from_utf8_lossy(&o.stderr).contains("skipped"),
        "{}",
        text(&o)
    );
}
