//! Shared test fixtures: a hub on temporary folders with known tokens, and a
//! one-call HTTP helper over `tower::ServiceExt::oneshot`.

#![allow(dead_code)]

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode};
use fleetkb_core::ids::ItemRef;
use fleetkb_core::patch::{Change, Op};
use fleetkb_hub::auth::Caller;
use fleetkb_hub::config::{NewMember, add_member_with_token, load_fleets};
use fleetkb_hub::fleet::{Fleet, FleetOptions};
use fleetkb_hub::http::{Hub, app};
use oxigraph::model::{GraphName, Literal, NamedNode, Quad};
use std::sync::Arc;
use tower::ServiceExt;

pub const GRAPH_BASE: &str = "https://kb.example.org/lab/";

pub fn fixed_clock() -> i64 {
    1_700_000_000
}

/// A hub with fleet `lab` (robots r1..rN, operator `op`, reader `viewer`)
/// and fleet `other` (robot `x1`); the token of member m is `tok-{m}`.
pub struct TestHub {
    pub dir: tempfile::TempDir,
    pub hub: Arc<Hub>,
    pub app: Router,
}

pub fn write_fleets(dir: &std::path::Path, robots: usize) {
    let fleets = dir.join("fleets");
    std::fs::create_dir_all(&fleets).expect("fleets dir");
    std::fs::write(
        fleets.join("lab.toml"),
        format!("name = \"lab\"\ngraph_base = \"{GRAPH_BASE}\"\n"),
    )
    .expect("write lab.toml");
    let mut members: Vec<(String, &str)> =
        (1..=robots).map(|i| (format!("r{i}"), "robot")).collect();
    members.push(("op".into(), "operator"));
    members.push(("viewer".into(), "reader"));
    for (id, role) in &members {
        let new = NewMember {
            fleet: "lab",
            id,
            role,
            platform: None,
        };
        add_member_with_token(&fleets, &new, &format!("tok-{id}")).expect("add member");
    }
    let new = NewMember {
        fleet: "other",
        id: "x1",
        role: "robot",
        platform: None,
    };
    add_member_with_token(&fleets, &new, "tok-x1").expect("add member");
}

pub fn open_hub(dir: &std::path::Path, max_body: usize) -> Arc<Hub> {
    let configs = load_fleets(&dir.join("fleets")).expect("configs");
    let options = FleetOptions {
        clock: fixed_clock,
        ..FleetOptions::default()
    };
    Arc::new(Hub::open(configs, &dir.join("data"), max_body, options).expect("hub opens"))
}

impl TestHub {
    pub fn new(robots: usize) -> TestHub {
        let dir = tempfile::tempdir().expect("temp dir");
        write_fleets(dir.path(), robots);
        let hub = open_hub(dir.path(), 64 * 1024);
        let app = app(Arc::clone(&hub));
        TestHub { dir, hub, app }
    }

    pub fn fleet(&self) -> Arc<Fleet> {
        Arc::clone(self.hub.fleets.get("lab").expect("lab fleet"))
    }

    pub fn caller(&self, member: &str) -> Caller {
        self.hub
            .tokens
            .lookup(&format!("tok-{member}"))
            .expect("member")
            .clone()
    }

    /// Stops the writers and opens the same folders again.
    pub fn restart(self) -> TestHub {
        self.hub.shutdown();
        let TestHub { dir, hub, app } = self;
        drop(app);
        drop(hub);
        let hub = open_hub(dir.path(), 64 * 1024);
        let app = app_of(&hub);
        TestHub { dir, hub, app }
    }

    pub async fn call(
        &self,
        method: &str,
        path: &str,
        token: Option<&str>,
        headers: &[(&str, &str)],
        body: impl Into<Body>,
    ) -> Reply {
        call(&self.app, method, path, token, headers, body).await
    }

    pub fn head(&self) -> String {
        self.fleet().head().expect("head").to_string()
    }
}

pub fn app_of(hub: &Arc<Hub>) -> Router {
    app(Arc::clone(hub))
}

/// An answered request.
#[derive(Debug)]
pub struct Reply {
    pub status: StatusCode,
    pub headers: axum::http::HeaderMap,
    pub body: Vec<u8>,
}

impl Reply {
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&self.body)))
    }
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
    pub fn header(&self, name: &str) -> Option<String> {
        self.headers
            .get(name)
            .and_then(|v| v.to_str().ok())
            .map(str::to_owned)
    }
}

pub async fn call(
    app: &Router,
    method: &str,
    path: &str,
    token: Option<&str>,
    headers: &[(&str, &str)],
    body: impl Into<Body>,
) -> Reply {
    let mut req = Request::builder().method(method).uri(path);
    if let Some(t) = token {
        req = req.header("authorization", format!("Bearer {t}"));
    }
    for (k, v) in headers {
        req = req.header(*k, *v);
    }
    let req = req.body(body.into()).expect("request");
    let res = app.clone().oneshot(req).await.expect("infallible router");
    let status = res.status();
    let headers = res.headers().clone();
    let body = axum::body::to_bytes(res.into_body(), usize::MAX)
        .await
        .expect("body")
        .to_vec();
    Reply {
        status,
        headers,
        body,
    }
}

pub fn graph_of(item: &str) -> String {
    format!("{GRAPH_BASE}{item}")
}

/// A change adding or deleting `<s> <p> "o"` in an item's graph.
pub fn change(op: Op, item: &str, s: &str, p: &str, o: &str) -> Change {
    Change {
        op,
        quad: Quad::new(
            NamedNode::new(format!("http://example.org/{s}")).expect("iri"),
            NamedNode::new(format!("https://w3id.org/fleetkb#{p}")).expect("iri"),
            Literal::new_simple_literal(o),
            GraphName::NamedNode(NamedNode::new(graph_of(item)).expect("iri")),
        ),
    }
}

pub fn add(item: &str, s: &str, o: &str) -> Change {
    change(Op::Add, item, s, "name", o)
}

pub fn item(path: &str) -> ItemRef {
    let (k, i) = path.split_once('/').expect("kind/id");
    ItemRef::parse(k, i).expect("item")
}

/// Whether the core's RDF Patch reader has landed (it is a stub on this
/// branch); HTTP push tests check the wire format only when it has.
pub fn patch_reader_ready() -> bool {
    fleetkb_core::patch::Patch::parse("H id <urn:x:1> .\nTX .\nTC .\n").is_ok()
}

/// The canonical N-Triples of an item on main, or "" when absent.
pub fn item_text(fleet: &Fleet, path: &str) -> String {
    match fleet.item(&item(path), None) {
        Ok((_, bytes)) => String::from_utf8(bytes).expect("utf-8"),
        Err(_) => String::new(),
    }
}

pub fn git(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new("git")
        .args(args)
        .current_dir(dir)
        .env("GIT_CONFIG_GLOBAL", "/dev/null")
        .env("GIT_CONFIG_NOSYSTEM", "1")
        .output()
        .expect("git runs")
}
