//! Issue 10.10, "errors and logs a person can use", in the hub's log: an
//! ontology whose properties give literals a class (SOMA's `symbol` with
//! `rdfs:range xsd:string` made ~119 `ERROR reasonable::reasoner: Cannot
//! have literal as subject` lines a pass, naming nothing) logs no ERROR
//! line, and one line per item naming it and the count, however many
//! passes run.

mod hub_support;

use hub_support::{request, write_fleet};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const ONTOLOGY: &str = "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
@prefix : <http://example.org/time#> .
:symbol rdfs:range xsd:string .
:before :symbol \"<\" .
:after :symbol \">\" .
:meets :symbol \"m\" .
:owner rdfs:range :Agent .
:before :owner \"a literal where an agent belongs\" .
";

#[test]
fn literals_the_reasoner_cannot_use_are_logged_once_per_item_and_never_as_errors() {
    let dir = tempfile::tempdir().expect("temp dir");
    write_fleet(&dir.path().join("fleets"), 1);
    let mut child = Command::new(env!("CARGO_BIN_EXE_fleetkb"))
        .args(["hub", "serve", "--listen", "127.0.0.1:0", "--data"])
        .arg(dir.path().join("data"))
        .arg("--fleets")
        .arg(dir.path().join("fleets"))
        // Debug for the inference thread only, so each pass is seen.
        .env("RUST_LOG", "info,fleetkb_hub::infer=debug")
        .env_remove("FLEETKB_LOG")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the fleetkb binary starts");
    let addr = hub_support::read_listen_addr(child.stdout.take().expect("stdout"));
    let (tx, rx) = mpsc::channel::<String>();
    let stderr = child.stderr.take().expect("stderr");
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut seen: Vec<String> = Vec::new();
    // Waits (polling the log, not timing anything) until `n` lines match.
    let wait_for = |what: &str, n: usize, seen: &mut Vec<String>| {
        let deadline = Instant::now() + Duration::from_secs(120);
        while seen.iter().filter(|l| l.contains(what)).count() < n {
            match rx.recv_timeout(Duration::from_millis(200)) {
                Ok(line) => seen.push(line),
                Err(_) if Instant::now() > deadline => {
                    panic!("no {n} log lines with {what:?}:\n{}", seen.join("\n"))
                }
                Err(_) => {}
            }
        }
    };
    let put = |path: &str, body: &str| {
        let a = request(
            &addr,
            "PUT",
            path,
            Some("tok-op"),
            &[("Content-Type", "text/turtle")],
            body.as_bytes(),
        )
        .expect("put");
        assert!(a.status == 200 || a.status == 201, "{path}: {}", a.body);
    };
    put("/fleets/lab/items/ontology/time", ONTOLOGY);
    wait_for("reasoning skips", 1, &mut seen);
    // That pass ends; then another over the same item says nothing more.
    let count = |seen: &Vec<String>| seen.iter().filter(|l| l.contains("inference pass")).count();
    let n = count(&seen);
    wait_for("inference pass", n + 1, &mut seen);
    let passes = count(&seen);
    put(
        "/fleets/lab/items/objects/cup",
        "<http://example.org/cup> a <https://w3id.org/fleetkb#ObjectSignature> ; \
         <https://w3id.org/fleetkb#describes> <https://w3id.org/fleetkb#Cup> .",
    );
    wait_for("inference pass", passes + 1, &mut seen);
    let _ = child.kill();
    let _ = child.wait();
    reader.join().expect("reader");
    seen.extend(rx.try_iter());

    let log = seen.join("\n");
    assert!(
        !seen.iter().any(|l| l.contains("ERROR")),
        "no ERROR line:\n{log}"
    );
    let reports: Vec<&String> = seen
        .iter()
        .filter(|l| l.contains("reasoning skips"))
        .collect();
    assert_eq!(reports.len(), 1, "once per item:\n{log}");
    let line = reports[0];
    // A literal where a resource is expected is a warning; it names the
    // fleet, the item, the count and the properties.
    for part in [
        "WARN",
        "fleet=lab",
        "item=ontology/time",
        "literals=4",
        "<http://example.org/time#symbol> (3)",
        "<http://example.org/time#owner> (1)",
    ] {
        assert!(line.contains(part), "{part:?} in {line}");
    }
}
