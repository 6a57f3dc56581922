//! The Python SPARQL clients people reach for first, SPARQLWrapper and
//! rdflib's `SPARQLStore`, against a real hub (`hub serve`'s own code) on
//! 127.0.0.1:0, as they come: SPARQLWrapper adds `format`, `output` and
//! `results` to every query and sends lists in `Accept`; `SPARQLStore`
//! sends `default-graph-uri` for a named rdflib graph. The checks live in
//! `testsuite/python/sparql_clients.py`; this test starts the hub with a
//! reader and an operator, hands the script the core's valid action
//! fixtures to put, and fails with the script's output when a check fails.

#[path = "support/loopback_hub.rs"]
mod loopback_hub;

use fleetkb_testsuite::python_modules;
use loopback_hub::{Hub, Member, python_checks};
use std::path::{Path, PathBuf};

const READER: &str = "tok-python-reader";
const OPERATOR: &str = "tok-python-operator";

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
    let hub = Hub::start(&[
        Member {
            id: "viewer",
            role: "reader",
            token: READER,
            platform: None,
        },
        Member {
            id: "op",
            role: "operator",
            token: OPERATOR,
            platform: None,
        },
    ]);
    let script = workspace().join("testsuite/python/sparql_clients.py");
    let items = workspace().join("core/tests/fixtures/valid/actions");
    let url = hub.fleet_url();
    let args = [
        url.as_ref(),
        READER.as_ref(),
        OPERATOR.as_ref(),
        items.as_os_str(),
    ];
    let passed = python_checks(&script, &args, "the Python clients failed against the hub");
    assert!(passed >= 12, "only {passed} checks ran");
}
