//! The Python SPARQL clients people reach for first, SPARQLWrapper and
//! rdflib's `SPARQLStore`, against a real hub (`hub serve`'s own code) on
//! 127.0.0.1:0, as they come: SPARQLWrapper adds `format`, `output` and
//! `results` to every query and sends lists in `Accept`; `SPARQLStore`
//! sends `default-graph-uri` for a named rdflib graph. The checks live in
//! `testsuite/python/sparql_clients.py`; this test starts the hub with a
//! reader and an operator, hands the script the core's valid action
//! fixtures to put, and fails with the script's output when a check fails.

use fleetkb_hub::config::{NewMember, add_member_with_token};
use fleetkb_hub::server::{ServeOptions, serve};
use fleetkb_hub::sparql::SparqlLimits;
use fleetkb_testsuite::python_modules;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::Command;

const READER: &str = "tok-python-reader";
const OPERATOR: &str = "tok-python-operator";

/// A hub serving fleet `lab` from a temporary folder, stopped on drop.
struct Hub {
    addr: SocketAddr,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
    _dir: tempfile::TempDir,
}

impl Hub {
    fn start() -> Hub {
        let dir = tempfile::tempdir().expect("temp dir");
        let fleets = dir.path().join("fleets");
        std::fs::create_dir_all(&fleets).expect("fleets folder");
        for (id, role, token) in [("viewer", "reader", READER), ("op", "operator", OPERATOR)] {
            let member = NewMember {
                fleet: "lab",
                id,
                role,
                platform: None,
            };
            add_member_with_token(&fleets, &member, token).expect("member added");
        }
        let options = ServeOptions {
            listen: "127.0.0.1:0".into(),
            data: dir.path().join("data"),
            fleets,
            max_body: 16 * 1024 * 1024,
            limits: fleetkb_core::limits::InputLimits::DEFAULT,
            sparql: SparqlLimits::default(),
            connections: fleetkb_hub::connections::ConnLimits::DEFAULT,
            write_queue: fleetkb_hub::supervisor::DEFAULT_QUEUE,
        };
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::spawn(move || {
            let runtime = tokio::runtime::Runtime::new().expect("tokio runtime");
            let result = runtime.block_on(serve(
                options,
                move |addr| {
                    let _ = ready_tx.send(addr);
                },
                async move {
                    let _ = stop_rx.await;
                },
            ));
            if let Err(e) = result {
                panic!("the hub failed: {e}");
            }
        });
        let addr = ready_rx
            .recv()
            .expect("the hub reports its address once it listens");
        Hub {
            addr,
            stop: Some(stop_tx),
            thread: Some(thread),
            _dir: dir,
        }
    }
}

impl Drop for Hub {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the workspace")
        .to_owned()
}

#[test]
fn sparqlwrapper_and_rdflib_sparqlstore_query_the_hub_as_they_come() {
    let test = "sparqlwrapper_and_rdflib_sparqlstore_query_the_hub_as_they_come";
    if !python_modules(test, &["SPARQLWrapper", "rdflib"]) {
        return;
    }
    let hub = Hub::start();
    let script = workspace().join("testsuite/python/sparql_clients.py");
    let items = workspace().join("core/tests/fixtures/valid/actions");
    let output = Command::new("python3")
        .arg(&script)
        .arg(format!("http://{}/fleets/lab", hub.addr))
        .args([READER, OPERATOR])
        .arg(&items)
        .output()
        .expect("python3 runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "the Python clients failed against the hub:\n{stdout}\n{stderr}"
    );
    // Every check ran: the script's last line counts them.
    let last = stdout.lines().last().unwrap_or_default();
    assert!(last.ends_with(" passed, 0 failed"), "{stdout}\n{stderr}");
    let passed: usize = last
        .split(' ')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    assert!(passed >= 12, "only {passed} checks ran:\n{stdout}");
}
