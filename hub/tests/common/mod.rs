//! Shared test fixtures: a hub on temporary folders with known tokens, and a
//! one-call HTTP helper over `tower::ServiceExt::oneshot`.

#![allow(dead_code)]

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode};
use fleetkb_core::ids::ItemRef;
use fleetkb_core::patch::{Change, Op, Patch};
use fleetkb_core::vocab::{self, xsd};
use fleetkb_hub::auth::Caller;
use fleetkb_hub::config::{NewMember, add_member_with_token, load_fleets};
use fleetkb_hub::connections::ConnLimits;
use fleetkb_hub::fleet::{Fleet, FleetOptions};
use fleetkb_hub::http::{Hub, app};
use fleetkb_hub::server::{ServeOptions, serve};
use fleetkb_hub::sparql::SparqlLimits;
use oxigraph::model::{GraphName, Literal, NamedNode, Quad, Term, Triple};
use std::net::SocketAddr;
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
        self.hub.fleets.get("lab").expect("lab fleet")
    }

    pub fn caller(&self, member: &str) -> Caller {
        self.hub
            .tokens()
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

    /// `member` POSTs the RDF Patch `text` to `/fleets/lab/changes`.
    pub async fn post_patch(&self, member: &str, text: String) -> Reply {
        self.call(
            "POST",
            "/fleets/lab/changes",
            Some(&format!("tok-{member}")),
            &[("content-type", "application/rdf-patch")],
            text,
        )
        .await
    }

    /// `member` pushes `changes` based on `prev`; panics unless accepted.
    pub async fn push(
        &self,
        member: &str,
        id: &str,
        prev: git2::Oid,
        changes: Vec<Change>,
    ) -> fleetkb_hub::index::PushOutcome {
        self.fleet()
            .push(&self.caller(member), id.to_owned(), prev, changes)
            .await
            .unwrap_or_else(|e| panic!("push {id} by {member}: {e:?}"))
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
            ex(s),
            NamedNode::new(format!("https://w3id.org/fleetkb#{p}")).expect("iri"),
            Literal::new_simple_literal(o),
            GraphName::NamedNode(NamedNode::new(graph_of(item)).expect("iri")),
        ),
    }
}

/// `http://example.org/{local}`.
pub fn ex(local: &str) -> NamedNode {
    NamedNode::new(format!("http://example.org/{local}")).expect("iri")
}

fn kb(local: &str) -> NamedNode {
    NamedNode::new(format!("{}{local}", vocab::kb::NS)).expect("iri")
}

/// A change adding `<s> rdfs:label "o"` to an item (labels are 0..n on
/// every kind and not functional, so labels from two sides merge cleanly).
pub fn add(item: &str, s: &str, o: &str) -> Change {
    label(Op::Add, item, s, o)
}

/// A change adding or deleting `<s> rdfs:label "o"` in an item's graph.
pub fn label(op: Op, item: &str, s: &str, o: &str) -> Change {
    Change {
        op,
        quad: Quad::new(
            ex(s),
            NamedNode::new(vocab::rdfs::LABEL).expect("iri"),
            Literal::new_simple_literal(o),
            GraphName::NamedNode(NamedNode::new(graph_of(item)).expect("iri")),
        ),
    }
}

/// The triples of the smallest item of `item`'s kind that conforms to its
/// shapes (`schemas/*.ttl`), with root `<http://example.org/{s}>` labelled
/// `s`; nested nodes are IRIs under the root so that tests can delete them.
pub fn valid_triples(item: &str, s: &str) -> Vec<Triple> {
    let (kind, _) = item.split_once('/').expect("kind/id");
    let root = ex(s);
    let t = |s: &NamedNode, p: NamedNode, o: Term| Triple::new(s.clone(), p, o);
    let a = NamedNode::new(vocab::rdf::TYPE).expect("iri");
    let mut out = vec![t(
        &root,
        NamedNode::new(vocab::rdfs::LABEL).expect("iri"),
        Literal::new_simple_literal(s).into(),
    )];
    match kind {
        "actions" => out.push(t(&root, a, kb("Action").into())),
        "objects" => {
            out.push(t(&root, a, kb("ObjectSignature").into()));
            out.push(t(&root, kb("describes"), kb("Cup").into()));
        }
        "plans" => {
            let role = ex(&format!("{s}/role"));
            let step = ex(&format!("{s}/step"));
            out.push(t(&root, a, kb("SharedPlan").into()));
            out.push(t(&root, kb("hasRole"), role.clone().into()));
            out.push(t(
                &role,
                kb("name"),
                Literal::new_simple_literal("carrier").into(),
            ));
            out.push(t(&root, kb("hasStep"), step.clone().into()));
            out.push(t(
                &step,
                kb("order"),
                Literal::new_typed_literal("1", NamedNode::new(xsd::INTEGER).expect("iri")).into(),
            ));
            out.push(t(&step, kb("invokes"), kb("grasp").into()));
            out.push(t(&step, kb("performedBy"), role.into()));
        }
        "experiences" => {
            out.push(t(&root, a, kb("Situation").into()));
            out.push(t(&root, kb("skill"), kb("grasp").into()));
            out.push(t(&root, kb("performedBy"), ex("robot").into()));
            out.push(t(&root, kb("participant"), ex("cup").into()));
            out.push(t(&root, kb("outcome"), kb("Success").into()));
            out.push(t(
                &root,
                NamedNode::new(vocab::prov::GENERATED_AT_TIME).expect("iri"),
                Literal::new_typed_literal(
                    "2023-11-14T22:13:20Z",
                    NamedNode::new(xsd::DATE_TIME).expect("iri"),
                )
                .into(),
            ));
        }
        other => panic!("no valid fixture for kind {other}"),
    }
    out
}

/// The changes that create (`Op::Add`) or remove (`Op::Delete`) the item
/// of [`valid_triples`].
pub fn whole(op: Op, item: &str, s: &str) -> Vec<Change> {
    let graph = GraphName::NamedNode(NamedNode::new(graph_of(item)).expect("iri"));
    valid_triples(item, s)
        .into_iter()
        .map(|t| Change {
            op,
            quad: t.in_graph(graph.clone()),
        })
        .collect()
}

/// The changes that create a valid item with root `<ex:{s}>`.
pub fn create(item: &str, s: &str) -> Vec<Change> {
    whole(Op::Add, item, s)
}

/// [`valid_triples`] as an N-Triples document (for PUT bodies).
pub fn valid_ntriples(item: &str, s: &str) -> String {
    valid_triples(item, s)
        .iter()
        .map(|t| format!("{t} .\n"))
        .collect()
}

/// A patch's text, built with the core's writer.
pub fn patch_text(id: &str, prev: &str, changes: Vec<Change>) -> String {
    Patch {
        id: Some(id.to_owned()),
        prev: Some(fleetkb_core::ids::commit_iri(prev)),
        headers: Vec::new(),
        changes,
    }
    .to_text()
}

pub fn item(path: &str) -> ItemRef {
    let (k, i) = path.split_once('/').expect("kind/id");
    ItemRef::parse(k, i).expect("item")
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

/// The real hub on 127.0.0.1:0 over fleets `lab` (robots r1, r2) and
/// `other` (see [`write_fleets`]); dropping `stop` stops it.
pub struct Served {
    pub addr: SocketAddr,
    pub stop: Option<tokio::sync::oneshot::Sender<()>>,
    pub task: tokio::task::JoinHandle<()>,
    pub dir: tempfile::TempDir,
}

pub async fn start(sparql: SparqlLimits, connections: ConnLimits) -> Served {
    let dir = tempfile::tempdir().expect("temp dir");
    write_fleets(dir.path(), 2);
    let options = ServeOptions {
        listen: "127.0.0.1:0".into(),
        data: dir.path().join("data"),
        fleets: dir.path().join("fleets"),
        max_body: 16 * 1024 * 1024,
        sparql,
        connections,
        write_queue: fleetkb_hub::supervisor::DEFAULT_QUEUE,
        limits: fleetkb_core::limits::InputLimits::DEFAULT,
    };
    let (ready_tx, ready_rx) = tokio::sync::oneshot::channel();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let task = tokio::spawn(async move {
        serve(
            options,
            move |a| {
                let _ = ready_tx.send(a);
            },
            async move {
                let _ = stop_rx.await;
            },
        )
        .await
        .expect("the hub serves");
    });
    let addr = ready_rx.await.expect("the hub is ready");
    Served {
        addr,
        stop: Some(stop_tx),
        task,
        dir,
    }
}
