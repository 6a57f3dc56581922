//! The operator's console in a real browser: Debian's headless Chromium,
//! driven through playwright's Python client (`testsuite/python/
//! console_browser.py`), against a real hub on 127.0.0.1:0. The fleet holds
//! a real conflict: two robots pushed different `prov:generatedAtTime`
//! values (a functional property) for the same experience from the same
//! base. The script signs in, looks at every view, resolves the conflict by
//! clicking while a second operator's tab watches, and this test then asks
//! the API that main changed to the robot's side. Every view is also
//! audited with axe-core (no serious or critical violation) and its
//! pictures are read back: the plan's steps, roles and edges, where the
//! scene puts each object, and the success rates. Screenshots of each view
//! and the axe report (`axe.json`) are kept in `target/console-screenshots/`,
//! the test's output folder, which `.ci/run` names at the end.

#[path = "support/loopback_hub.rs"]
mod loopback_hub;

use fleetkb_testsuite::{python_modules, skip, workspace_root};
use loopback_hub::{Hub, Member, python_checks};
use serde_json::Value;
use std::path::PathBuf;

const OPERATOR: &str = "tok-console-op";
const OPERATOR2: &str = "tok-console-op2";
const PANDA: &str = "tok-console-panda";
const ICUB: &str = "tok-console-icub";
const CHROMIUM: &str = "/usr/bin/chromium";

const XSD_TIME: &str = "http://www.w3.org/2001/XMLSchema#dateTime";
const GENERATED: &str = "http://www.w3.org/ns/prov#generatedAtTime";

/// An experience with a time, a grasp and an outcome, under `base`.
fn experience(base: &str) -> String {
    format!(
        "@prefix kb: <https://w3id.org/fleetkb#> .\n\
         @prefix prov: <http://www.w3.org/ns/prov#> .\n\
         @prefix xsd: <http://www.w3.org/2001/XMLSchema#> .\n\
         <{base}experiences/cup-grasp#attempt> a kb:Situation ;\n\
           kb:skill kb:grasp ; kb:participant <{base}objects/cup> ;\n\
           kb:performedBy <{base}robots/panda-1> ;\n\
           kb:graspType kb:topGrasp ; kb:outcome kb:Success ;\n\
           prov:generatedAtTime \"2026-01-01T10:00:00Z\"^^xsd:dateTime .\n"
    )
}

/// What panda-1 perceives now: itself, a person, a cup in front of it.
fn scene(base: &str) -> String {
    format!(
        "@prefix kb: <https://w3id.org/fleetkb#> .\n\
         @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n\
         <{base}robots/panda-1> a kb:Robot ; rdfs:label \"panda-1\" ;\n\
           kb:sees <{base}objects/cup> ; kb:canReach <{base}objects/cup> .\n\
         <{base}people/ann> a kb:Human ; rdfs:label \"Ann\" ; kb:looksAt <{base}objects/cup> .\n\
         <{base}objects/cup> rdfs:label \"cup\" ; kb:isInFrontOf <{base}robots/panda-1> ;\n\
           kb:isOn <{base}objects/table> .\n\
         <{base}objects/table> rdfs:label \"table\" ; kb:isLeftOf <{base}robots/panda-1> .\n"
    )
}

/// A push changing the experience's time from the base's to `time`.
fn retime(id: &str, base_commit: &str, base: &str, time: &str) -> String {
    let s = format!("<{base}experiences/cup-grasp#attempt>");
    let g = format!("<{base}experiences/cup-grasp>");
    format!(
        "H id <urn:uuid:{id}> .\nH prev <urn:fleetkb:commit:{base_commit}> .\nTX .\n\
         D {s} <{GENERATED}> \"2026-01-01T10:00:00Z\"^^<{XSD_TIME}> {g} .\n\
         A {s} <{GENERATED}> \"{time}\"^^<{XSD_TIME}> {g} .\nTC .\n"
    )
}

struct Api {
    client: reqwest::Client,
    root: String,
}

impl Api {
    async fn send(&self, req: reqwest::RequestBuilder, token: &str, what: &str) -> Value {
        let res = req
            .bearer_auth(token)
            .send()
            .await
            .unwrap_or_else(|e| panic!("{what}: {e}"));
        let status = res.status();
        let text = res.text().await.expect("a body");
        assert!(status.is_success(), "{what}: {status} {text}");
        serde_json::from_str(&text).unwrap_or(Value::String(text))
    }

    async fn put(&self, path: &str, token: &str, ctype: &str, body: String) -> Value {
        let req = self
            .client
            .put(format!("{}{path}", self.root))
            .header("content-type", ctype)
            .body(body);
        self.send(req, token, &format!("PUT {path}")).await
    }

    async fn push(&self, token: &str, patch: String) -> Value {
        let req = self
            .client
            .post(format!("{}/changes", self.root))
            .header("content-type", "application/rdf-patch")
            .body(patch);
        self.send(req, token, "POST /changes").await
    }

    async fn get(&self, path: &str, accept: &str) -> Value {
        self.get_as(OPERATOR, path, accept).await
    }

    async fn get_as(&self, token: &str, path: &str, accept: &str) -> Value {
        let req = self
            .client
            .get(format!("{}{path}", self.root))
            .header("accept", accept);
        self.send(req, token, &format!("GET {path}")).await
    }
}

fn screenshots() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("target"))
        .join("console-screenshots")
}

#[test]
fn an_operator_resolves_a_real_conflict_by_clicking_in_chromium_and_main_changes() {
    let test = "an_operator_resolves_a_real_conflict_by_clicking_in_chromium_and_main_changes";
    if !python_modules(test, &["playwright", "axe_playwright_python"]) {
        return;
    }
    if !std::path::Path::new(CHROMIUM).exists() {
        skip(
            test,
            "Debian's chromium at /usr/bin/chromium (apt-get install chromium)",
        );
        return;
    }
    let member = |id, role, token, platform| Member {
        id,
        role,
        token,
        platform,
    };
    let hub = Hub::start(&[
        member("op", "operator", OPERATOR, None),
        member("op2", "operator", OPERATOR2, None),
        member("panda-1", "robot", PANDA, Some("panda")),
        member("icub-1", "robot", ICUB, Some("icub")),
    ]);
    let api = Api {
        client: reqwest::Client::new(),
        root: hub.fleet_url(),
    };
    let runtime = tokio::runtime::Runtime::new().expect("tokio runtime");
    let (conflict, before) = runtime.block_on(async {
        let base = api.get("", "application/json").await["graph_base"]
            .as_str()
            .expect("a graph base")
            .to_owned();
        let fixtures = workspace_root().join("core/tests/fixtures/valid");
        for (item, file) in [
            ("plans/cranfield", "plans/cranfield.ttl"),
            (
                "experiences/can-side-grasp",
                "experiences/can-side-grasp.ttl",
            ),
            ("experiences/can-top-grasp", "experiences/can-top-grasp.ttl"),
        ] {
            let ttl = std::fs::read_to_string(fixtures.join(file)).expect("a fixture");
            api.put(&format!("/items/{item}"), OPERATOR, "text/turtle", ttl)
                .await;
        }
        let made = api
            .put(
                "/items/experiences/cup-grasp",
                OPERATOR,
                "text/turtle",
                experience(&base),
            )
            .await;
        let base_commit = made["head"].as_str().expect("a head").to_owned();
        api.put("/live/panda-1?ttl=600", PANDA, "text/turtle", scene(&base))
            .await;
        api.push(
            PANDA,
            retime("c0-1", &base_commit, &base, "2026-01-01T10:00:05Z"),
        )
        .await;
        let clash = api
            .push(
                ICUB,
                retime("c0-2", &base_commit, &base, "2026-01-01T10:00:07Z"),
            )
            .await;
        let conflict = clash["conflicts"][0]
            .as_str()
            .unwrap_or_else(|| panic!("the second push opened a conflict: {clash}"))
            .to_owned();
        // panda-1 syncs (pulls main), icub-1 never does: the overview
        // shows one last sync and one "never synced".
        api.get_as(PANDA, "/changes", "application/rdf-patch").await;
        let head = api.get("", "application/json").await["head"].clone();
        (conflict, head)
    });

    let dir = screenshots();
    let _ = std::fs::remove_dir_all(&dir);
    let script = workspace_root().join("testsuite/python/console_browser.py");
    let url = format!("http://{}", hub.addr);
    let args = [
        url.as_ref(),
        OPERATOR.as_ref(),
        OPERATOR2.as_ref(),
        conflict.as_ref(),
        dir.as_os_str(),
    ];
    python_checks(&script, &args, "the console failed in Chromium");

    // Main changed, to the robot's side, by the operator's click.
    runtime.block_on(async {
        let record = api
            .get(&format!("/conflicts/{conflict}"), "application/json")
            .await;
        assert_eq!(record["state"], "resolved", "{record}");
        assert_eq!(record["resolution"]["take"], "theirs", "{record}");
        assert_eq!(record["resolution"]["by"], "op", "{record}");
        let head = api.get("", "application/json").await["head"].clone();
        assert_ne!(head, before, "main moved");
        assert_eq!(Some(&head), record.get("resolved_in"), "{record}");
        let item = api
            .get("/items/experiences/cup-grasp", "application/n-triples")
            .await;
        let nt = item.as_str().expect("N-Triples");
        assert!(nt.contains("2026-01-01T10:00:07Z"), "{nt}");
        assert!(!nt.contains("2026-01-01T10:00:05Z"), "{nt}");
    });
    for view in ["02-overview", "12-conflict", "14-resolved", "06-plan"] {
        assert!(
            dir.join(format!("{view}.png")).is_file(),
            "screenshot {view} kept in {}",
            dir.display()
        );
    }
}
