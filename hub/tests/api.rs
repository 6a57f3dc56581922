//! The HTTP API walked for each role, and a corpus of bad requests each
//! answered with its documented error and no change of state.

mod common;

use common::*;
use serde_json::json;

const TTL: &str = "@prefix kb: <https://w3id.org/fleetkb#> .\n\
    <http://example.org/put> a kb:Action ; <http://www.w3.org/2000/01/rdf-schema#label> \"put\" ;\n\
      kb:parameter [ kb:name \"object\" ; kb:thematicRole kb:actsOnObject ] .\n";

#[tokio::test]
async fn api_walk_for_robot_operator_and_reader() {
    let t = TestHub::new(2);
    assert_eq!(t.call("GET", "/healthz", None, &[], "").await.status, 200);
    let fleets = t.call("GET", "/fleets", Some("tok-viewer"), &[], "").await;
    assert_eq!(
        fleets.json(),
        json!([{"name": "lab", "graph_base": GRAPH_BASE, "description": ""}])
    );
    let summary = t
        .call("GET", "/fleets/lab", Some("tok-viewer"), &[], "")
        .await
        .json();
    assert_eq!(summary["graph_base"], json!(GRAPH_BASE));
    assert_eq!(summary["head"], json!(t.head()));
    assert_eq!(summary["counts"]["actions"], json!(0));
    assert_eq!(summary["members"].as_array().map(Vec::len), Some(4));

    // A robot creates an item; Turtle in, blank nodes skolemized.
    let ttl = [("content-type", "text/turtle")];
    let put = t
        .call(
            "PUT",
            "/fleets/lab/items/actions/put",
            Some("tok-r1"),
            &ttl,
            TTL,
        )
        .await;
    assert_eq!(put.status, 201, "{}", put.text());
    let tag = put.header("etag").expect("etag");
    assert_eq!(put.json()["head"], json!(t.head()));
    let nt = t
        .call(
            "GET",
            "/fleets/lab/items/actions/put",
            Some("tok-viewer"),
            &[("accept", "application/n-triples")],
            "",
        )
        .await;
    assert_eq!(nt.status, 200);
    assert_eq!(nt.header("etag"), Some(tag.clone()));
    // The blank parameter is keyed by its name under the action.
    assert!(
        nt.text().contains("<http://example.org/put#param-object>"),
        "{}",
        nt.text()
    );
    assert!(!nt.text().contains("_:"));
    let turtle = t
        .call(
            "GET",
            "/fleets/lab/items/actions/put",
            Some("tok-viewer"),
            &[],
            "",
        )
        .await;
    assert_eq!(
        turtle.header("content-type").as_deref(),
        Some("text/turtle")
    );
    assert!(turtle.text().contains("kb:"));
    let jsonld = t
        .call(
            "GET",
            "/fleets/lab/items/actions/put",
            Some("tok-viewer"),
            &[("accept", "application/ld+json")],
            "",
        )
        .await;
    assert_eq!(
        jsonld.header("content-type").as_deref(),
        Some("application/ld+json")
    );
    assert!(jsonld.json().is_array() || jsonld.json().is_object());

    let items = t
        .call(
            "GET",
            "/fleets/lab/items?kind=actions",
            Some("tok-viewer"),
            &[],
            "",
        )
        .await
        .json();
    assert_eq!(
        items,
        json!([{"kind": "actions", "id": "put", "graph": graph_of("actions/put")}])
    );
    assert_eq!(
        t.call(
            "GET",
            "/fleets/lab/items?kind=plans",
            Some("tok-viewer"),
            &[],
            ""
        )
        .await
        .json(),
        json!([])
    );

    // The operator replaces it with the right ETag; a stale one is refused.
    let first_commit = t.head();
    let v2 = "<http://example.org/put> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <https://w3id.org/fleetkb#Action> .\n\
        <http://example.org/put> <http://www.w3.org/2000/01/rdf-schema#label> \"put down\" .\n";
    let nt_ct = [
        ("content-type", "application/n-triples"),
        ("if-match", tag.as_str()),
    ];
    let r = t
        .call(
            "PUT",
            "/fleets/lab/items/actions/put",
            Some("tok-op"),
            &nt_ct,
            v2,
        )
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let stale = t
        .call(
            "PUT",
            "/fleets/lab/items/actions/put",
            Some("tok-op"),
            &nt_ct,
            v2,
        )
        .await;
    assert_eq!(stale.status, 412);
    assert_eq!(stale.json()["error"], json!("precondition_failed"));
    // The old version stays readable at its commit.
    let old = t
        .call(
            "GET",
            &format!("/fleets/lab/items/actions/put?commit={first_commit}"),
            Some("tok-r2"),
            &[("accept", "application/n-triples")],
            "",
        )
        .await;
    assert_eq!(old.header("etag"), Some(tag.clone()));

    let log = t
        .call(
            "GET",
            "/fleets/lab/log?limit=2",
            Some("tok-viewer"),
            &[],
            "",
        )
        .await
        .json();
    assert_eq!(log.as_array().map(Vec::len), Some(2));
    assert_eq!(log[0]["author"], json!("op"));
    assert_eq!(log[0]["message"], json!("put actions/put"));
    assert_eq!(log[1]["author"], json!("r1"));
    assert_eq!(log[0]["parents"][0], log[1]["id"]);
    assert_eq!(log[1]["added"], json!(5));
    assert_eq!(log[0]["time"], json!("2023-11-14T22:13:20Z"));

    // The reader may not write; the robot deletes.
    let denied = t
        .call(
            "DELETE",
            "/fleets/lab/items/actions/put",
            Some("tok-viewer"),
            &[],
            "",
        )
        .await;
    assert_eq!(denied.status, 403);
    assert_eq!(denied.json()["error"], json!("forbidden"));
    let del = t
        .call(
            "DELETE",
            "/fleets/lab/items/actions/put",
            Some("tok-r2"),
            &[],
            "",
        )
        .await;
    assert_eq!(del.status, 200);
    let gone = t
        .call(
            "GET",
            "/fleets/lab/items/actions/put",
            Some("tok-r2"),
            &[],
            "",
        )
        .await;
    assert_eq!(gone.status, 404);
    assert_eq!(gone.json()["error"], json!("not_found"));

    // Live graphs: a robot writes only its own; they are in the store.
    let live = t
        .call(
            "PUT",
            "/fleets/lab/live/r1?ttl=30",
            Some("tok-r1"),
            &ttl,
            "<http://example.org/cup> <https://w3id.org/fleetkb#isOn> <http://example.org/table> .",
        )
        .await;
    assert_eq!(live.status, 200, "{}", live.text());
    assert_eq!(live.json()["graph"], json!(format!("{GRAPH_BASE}live/r1")));
    for (token, robot) in [("tok-r2", "r1"), ("tok-op", "r1"), ("tok-viewer", "viewer")] {
        let r = t
            .call(
                "PUT",
                &format!("/fleets/lab/live/{robot}"),
                Some(token),
                &ttl,
                "",
            )
            .await;
        assert_eq!(r.status, 403, "{token} on {robot}");
    }
    let g = oxigraph::model::NamedNode::new(format!("{GRAPH_BASE}live/r1")).expect("iri");
    assert!(
        t.fleet()
            .store()
            .contains_named_graph(g.as_ref())
            .expect("store")
    );
    let metrics = t.call("GET", "/metrics", Some("tok-viewer"), &[], "").await;
    assert!(metrics.text().contains("fleetkb_http_requests_total"));
    assert!(
        metrics
            .text()
            .contains("fleetkb_merge_conflicts_total{fleet=\"lab\"} 0")
    );
}

#[tokio::test]
async fn live_graphs_expire() {
    let t = TestHub::new(1);
    let fleet = t.fleet();
    let robot = fleetkb_core::ids::MemberId::new("r1").expect("id");
    let triple = oxigraph::model::Triple::new(
        oxigraph::model::NamedNode::new("http://example.org/a").expect("iri"),
        oxigraph::model::NamedNode::new("http://example.org/b").expect("iri"),
        oxigraph::model::NamedNode::new("http://example.org/c").expect("iri"),
    );
    fleet
        .put_live(&robot, vec![triple], std::time::Duration::ZERO)
        .expect("put");
    let live = oxigraph::model::NamedNode::new(format!("{GRAPH_BASE}live/r1")).expect("iri");
    let in_live = |f: &fleetkb_hub::fleet::Fleet| {
        f.store()
            .quads_for_pattern(None, None, None, Some(live.as_ref().into()))
            .count()
    };
    // The inferred graph settles first, so the store only changes by what
    // the test does.
    assert!(fleet.wait_inferred(std::time::Duration::from_secs(30)));
    let before = fleet.store().len().expect("len");
    assert_eq!(in_live(&fleet), 1);
    assert_eq!(fleet.expire_live().expect("expire"), 1);
    assert_eq!(in_live(&fleet), 0);
    assert_eq!(fleet.store().len().expect("len"), before - 1);
}

/// One bad request: what is sent and the error it must get.
struct Case {
    name: &'static str,
    method: &'static str,
    path: String,
    token: Option<&'static str>,
    headers: Vec<(&'static str, &'static str)>,
    body: Vec<u8>,
    status: u16,
    code: &'static str,
}

fn case(
    name: &'static str,
    method: &'static str,
    path: &str,
    token: Option<&'static str>,
    status: u16,
    code: &'static str,
) -> Case {
    Case {
        name,
        method,
        path: path.to_owned(),
        token,
        headers: Vec::new(),
        body: Vec::new(),
        status,
        code,
    }
}

impl Case {
    fn with(mut self, headers: &[(&'static str, &'static str)], body: impl Into<Vec<u8>>) -> Case {
        self.headers = headers.to_vec();
        self.body = body.into();
        self
    }
}

#[tokio::test]
async fn bad_requests_get_their_documented_error_and_change_nothing() {
    let t = TestHub::new(1);
    let ttl = [("content-type", "text/turtle")];
    let put = t
        .call(
            "PUT",
            "/fleets/lab/items/actions/put",
            Some("tok-r1"),
            &ttl,
            TTL,
        )
        .await;
    assert_eq!(put.status, 201);
    let patch = [("content-type", "application/rdf-patch")];
    let json_ct = [("content-type", "application/json")];
    let huge = vec![b'#'; 64 * 1024 + 1];
    let item = "/fleets/lab/items/actions/put";
    let cases = vec![
        case("no token", "GET", "/fleets/lab", None, 401, "unauthorized"),
        case(
            "unknown token",
            "GET",
            "/fleets/lab",
            Some("tok-nobody"),
            401,
            "unauthorized",
        ),
        case(
            "unknown token on metrics",
            "GET",
            "/metrics",
            Some("tok-nobody"),
            401,
            "unauthorized",
        ),
        case(
            "other fleet",
            "GET",
            "/fleets/other",
            Some("tok-r1"),
            403,
            "forbidden",
        ),
        case(
            "other fleet's items",
            "GET",
            item,
            Some("tok-x1"),
            403,
            "forbidden",
        ),
        case(
            "unknown fleet",
            "GET",
            "/fleets/nope",
            Some("tok-r1"),
            404,
            "not_found",
        ),
        case(
            "unknown path",
            "GET",
            "/nothing/here",
            Some("tok-r1"),
            404,
            "not_found",
        ),
        case(
            "wrong method",
            "PATCH",
            item,
            Some("tok-r1"),
            400,
            "bad_request",
        ),
        case(
            "reader push",
            "POST",
            "/fleets/lab/changes",
            Some("tok-viewer"),
            403,
            "forbidden",
        )
        .with(&patch, "TX .\nTC .\n"),
        case(
            "reader put",
            "PUT",
            item,
            Some("tok-viewer"),
            403,
            "forbidden",
        )
        .with(&ttl, TTL),
        case(
            "robot resolve",
            "POST",
            "/fleets/lab/conflicts/000001/resolve",
            Some("tok-r1"),
            403,
            "forbidden",
        )
        .with(&json_ct, r#"{"take":"ours"}"#),
        case(
            "unknown conflict",
            "GET",
            "/fleets/lab/conflicts/000042",
            Some("tok-r1"),
            404,
            "not_found",
        ),
        case(
            "bad conflict state",
            "GET",
            "/fleets/lab/conflicts?state=closed",
            Some("tok-r1"),
            400,
            "bad_request",
        ),
        case(
            "bad kind",
            "GET",
            "/fleets/lab/items/widgets/put",
            Some("tok-r1"),
            400,
            "bad_request",
        ),
        case(
            "bad item id",
            "GET",
            "/fleets/lab/items/actions/a..b",
            Some("tok-r1"),
            400,
            "bad_request",
        ),
        case(
            "bad kind filter",
            "GET",
            "/fleets/lab/items?kind=widgets",
            Some("tok-r1"),
            400,
            "bad_request",
        ),
        case(
            "unknown parameter",
            "GET",
            "/fleets/lab/items?colour=red",
            Some("tok-r1"),
            400,
            "bad_request",
        ),
        case(
            "absent item",
            "GET",
            "/fleets/lab/items/actions/nothing",
            Some("tok-r1"),
            404,
            "not_found",
        ),
        case(
            "unknown commit",
            "GET",
            "/fleets/lab/items/actions/put?commit=0123456789abcdef0123456789abcdef01234567",
            Some("tok-r1"),
            404,
            "unknown_commit",
        ),
        case(
            "short commit",
            "GET",
            "/fleets/lab/items/actions/put?commit=0123",
            Some("tok-r1"),
            404,
            "unknown_commit",
        ),
        case(
            "bad log limit",
            "GET",
            "/fleets/lab/log?limit=0",
            Some("tok-r1"),
            400,
            "bad_request",
        ),
        case(
            "changes unknown",
            "GET",
            "/fleets/lab/changes?since=ffffffffffffffffffffffffffffffffffffffff",
            Some("tok-r1"),
            404,
            "unknown_commit",
        ),
        case(
            "put no content type",
            "PUT",
            item,
            Some("tok-r1"),
            415,
            "unsupported_media_type",
        )
        .with(&[], TTL),
        case(
            "put wrong content type",
            "PUT",
            item,
            Some("tok-r1"),
            415,
            "unsupported_media_type",
        )
        .with(&[("content-type", "application/pdf")], TTL),
        case(
            "put bad turtle",
            "PUT",
            item,
            Some("tok-r1"),
            400,
            "parse_error",
        )
        .with(&ttl, "<http://x/a> <http://x/b> ."),
        case(
            "put bad iri",
            "PUT",
            item,
            Some("tok-r1"),
            400,
            "parse_error",
        )
        .with(&ttl, "<not an iri> <http://x/b> <http://x/c> ."),
        case(
            "put named graph",
            "PUT",
            item,
            Some("tok-r1"),
            400,
            "parse_error",
        )
        .with(
            &[("content-type", "application/n-triples")],
            "<http://x/a> <http://x/b> <http://x/c> <http://x/g> .",
        ),
        case(
            "put empty item",
            "PUT",
            item,
            Some("tok-r1"),
            400,
            "bad_request",
        )
        .with(&ttl, "# nothing\n"),
        case(
            "put huge",
            "PUT",
            item,
            Some("tok-r1"),
            413,
            "payload_too_large",
        )
        .with(&ttl, huge.clone()),
        case(
            "put bad etag",
            "PUT",
            item,
            Some("tok-r1"),
            412,
            "precondition_failed",
        )
        .with(
            &[("content-type", "text/turtle"), ("if-match", "\"abc\"")],
            TTL,
        ),
        case(
            "put stale etag",
            "PUT",
            item,
            Some("tok-r1"),
            412,
            "precondition_failed",
        )
        .with(
            &[
                ("content-type", "text/turtle"),
                ("if-match", "\"0123456789abcdef0123456789abcdef01234567\""),
            ],
            TTL,
        ),
        case(
            "put if-match on absent",
            "PUT",
            "/fleets/lab/items/actions/new",
            Some("tok-r1"),
            412,
            "precondition_failed",
        )
        .with(&[("content-type", "text/turtle"), ("if-match", "*")], TTL),
        case(
            "delete absent",
            "DELETE",
            "/fleets/lab/items/actions/nothing",
            Some("tok-r1"),
            404,
            "not_found",
        ),
        case(
            "delete stale",
            "DELETE",
            item,
            Some("tok-r1"),
            412,
            "precondition_failed",
        )
        .with(
            &[("if-match", "\"0123456789abcdef0123456789abcdef01234567\"")],
            "",
        ),
        case(
            "push no content type",
            "POST",
            "/fleets/lab/changes",
            Some("tok-r1"),
            415,
            "unsupported_media_type",
        )
        .with(&[], "TX .\nTC .\n"),
        case(
            "push turtle",
            "POST",
            "/fleets/lab/changes",
            Some("tok-r1"),
            415,
            "unsupported_media_type",
        )
        .with(&ttl, TTL),
        case(
            "push huge",
            "POST",
            "/fleets/lab/changes",
            Some("tok-r1"),
            413,
            "payload_too_large",
        )
        .with(&patch, huge.clone()),
        case(
            "push not utf-8",
            "POST",
            "/fleets/lab/changes",
            Some("tok-r1"),
            400,
            "parse_error",
        )
        .with(&patch, vec![0xff, 0xfe, b'\n']),
        case(
            "push malformed",
            "POST",
            "/fleets/lab/changes",
            Some("tok-r1"),
            400,
            "parse_error",
        )
        .with(&patch, "Q <a> <b> .\n"),
        case(
            "live bad ttl",
            "PUT",
            "/fleets/lab/live/r1?ttl=-5",
            Some("tok-r1"),
            400,
            "bad_request",
        )
        .with(&ttl, TTL),
        case(
            "live huge",
            "PUT",
            "/fleets/lab/live/r1",
            Some("tok-r1"),
            413,
            "payload_too_large",
        )
        .with(&ttl, huge.clone()),
        case(
            "live bad turtle",
            "PUT",
            "/fleets/lab/live/r1",
            Some("tok-r1"),
            400,
            "parse_error",
        )
        .with(&ttl, "<a"),
        case(
            "events other fleet",
            "GET",
            "/fleets/lab/events",
            Some("tok-x1"),
            403,
            "forbidden",
        ),
    ];
    let fleet = t.fleet();
    for c in cases {
        assert!(fleet.wait_inferred(std::time::Duration::from_secs(30)));
        let head = t.head();
        let items = fleet.items(None);
        let store_len = fleet.store().len().expect("store");
        let headers: Vec<(&str, &str)> = c.headers.clone();
        let r = t
            .call(c.method, &c.path, c.token, &headers, c.body.clone())
            .await;
        assert_eq!(r.status.as_u16(), c.status, "{}: {}", c.name, r.text());
        let body = r.json();
        assert_eq!(body["error"], json!(c.code), "{}: {body}", c.name);
        assert!(
            body["message"].as_str().is_some_and(|m| !m.is_empty()),
            "{}",
            c.name
        );
        assert!(body["details"].is_array(), "{}", c.name);
        if c.code == "parse_error" && c.name != "push not utf-8" {
            assert!(body["details"][0]["line"].is_u64(), "{}: {body}", c.name);
        }
        assert_eq!(t.head(), head, "{} changed main", c.name);
        assert_eq!(fleet.items(None), items, "{} changed items", c.name);
        assert!(fleet.wait_inferred(std::time::Duration::from_secs(30)));
        assert_eq!(
            fleet.store().len().expect("store"),
            store_len,
            "{} changed the store",
            c.name
        );
    }
}

#[tokio::test]
async fn pushes_over_http_with_rdf_patch_text() {
    let t = TestHub::new(1);
    let patch = [("content-type", "application/rdf-patch")];
    let head = t.head();
    let body = patch_text("urn:uuid:1", &head, create("actions/put", "put"));
    let r = t
        .call(
            "POST",
            "/fleets/lab/changes",
            Some("tok-r1"),
            &patch,
            body.clone(),
        )
        .await;
    assert_eq!(r.status, 201, "{}", r.text());
    let first = r.json();
    assert_eq!(first["merged"], json!(false));
    assert_eq!(first["conflicts"], json!([]));
    assert_eq!(first["head"], json!(t.head()));
    assert_eq!(first["commit"], first["head"]);
    assert_eq!(
        item_text(&t.fleet(), "actions/put"),
        valid_ntriples("actions/put", "put")
            .lines()
            .map(|l| format!("{l}\n"))
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect::<String>()
    );
    let again = t
        .call("POST", "/fleets/lab/changes", Some("tok-r1"), &patch, body)
        .await;
    assert_eq!(again.status, 201);
    assert_eq!(again.json(), first);

    // Main moves on; a push from the older head merges next to it.
    let h1 = t.head();
    let cup = patch_text("urn:uuid:cup", &h1, create("objects/cup", "cup"));
    let r = t
        .call("POST", "/fleets/lab/changes", Some("tok-r1"), &patch, cup)
        .await;
    assert_eq!(r.status, 201, "{}", r.text());
    let stale = patch_text(
        "urn:uuid:merge",
        &h1,
        vec![add("actions/put", "put", "place")],
    );
    let r = t
        .call("POST", "/fleets/lab/changes", Some("tok-r1"), &patch, stale)
        .await;
    assert_eq!(r.status, 201, "{}", r.text());
    assert_eq!(r.json()["merged"], json!(true));
    assert_eq!(r.json()["head"], json!(t.head()));
    assert!(item_text(&t.fleet(), "actions/put").contains("\"place\""));
    assert!(!item_text(&t.fleet(), "objects/cup").is_empty());

    // What the hub serves as changes reads back with the same reader.
    let since = t
        .call(
            "GET",
            &format!("/fleets/lab/changes?since={head}"),
            Some("tok-r1"),
            &[],
            "",
        )
        .await;
    let served =
        fleetkb_core::patch::Patch::parse(&since.text()).expect("the hub writes RDF Patch");
    assert_eq!(served.prev, Some(fleetkb_core::ids::commit_iri(&head)));
    assert_eq!(served.id, Some(fleetkb_core::ids::commit_iri(&t.head())));
    assert!(
        served
            .changes
            .iter()
            .all(|c| c.op == fleetkb_core::patch::Op::Add)
    );

    let head = t.head();
    let bad_item = patch_text(
        "urn:uuid:6",
        &head,
        vec![add("actions/bare", "bare", "no root")],
    );
    let cases = [
        ("no id", format!("H prev <urn:fleetkb:commit:{head}> .\nTX .\nTC .\n"), 400, "bad_request"),
        ("no prev", "H id <urn:uuid:2> .\nTX .\nTC .\n".to_owned(), 400, "bad_request"),
        ("prev not a commit", "H id <urn:uuid:3> .\nH prev <http://x/y> .\nTX .\nTC .\n".to_owned(), 400, "bad_request"),
        ("unknown prev", "H id <urn:uuid:4> .\nH prev <urn:fleetkb:commit:0123456789abcdef0123456789abcdef01234567> .\nTX .\nTC .\n".to_owned(), 404, "unknown_commit"),
        ("foreign graph", format!("H id <urn:uuid:5> .\nH prev <urn:fleetkb:commit:{head}> .\nTX .\nA <http://x/a> <http://x/b> <http://x/c> <http://x/g> .\nTC .\n"), 400, "bad_request"),
        ("invalid item", bad_item, 422, "invalid_item"),
        ("bad row", format!("H id <urn:uuid:7> .\nH prev <urn:fleetkb:commit:{head}> .\nTX .\nA <http://x/a> <http://x/b> .\nTC .\n"), 400, "parse_error"),
    ];
    for (name, body, status, code) in cases {
        let before = t.head();
        let r = t
            .call("POST", "/fleets/lab/changes", Some("tok-r1"), &patch, body)
            .await;
        assert_eq!(r.status.as_u16(), status, "{name}: {}", r.text());
        assert_eq!(r.json()["error"], json!(code), "{name}");
        assert_eq!(t.head(), before, "{name}");
    }
}

#[tokio::test]
async fn the_console_page_is_for_browsers_and_holds_no_fleet_data() {
    let t = TestHub::new(1);
    let page = t.call("GET", "/", None, &[], "").await;
    assert_eq!(page.status, 200);
    assert_eq!(
        page.header("content-type").as_deref(),
        Some("text/html; charset=utf-8")
    );
    let csp = page.header("content-security-policy").expect("a CSP");
    assert!(csp.contains("connect-src 'self'"), "{csp}");
    assert!(csp.contains("script-src 'self'"), "{csp}");
    assert!(
        !csp.contains("unsafe-inline"),
        "no inline script or style: {csp}"
    );
    let html = page.text();
    assert!(html.contains("/console.js"), "the page loads its script");
    let script = t.call("GET", "/console.js", None, &[], "").await;
    assert_eq!(script.status, 200);
    assert_eq!(
        script.header("content-type").as_deref(),
        Some("text/javascript; charset=utf-8")
    );
    let js = script.text();
    assert!(
        js.contains("/sparql"),
        "the script queries the SPARQL endpoint"
    );
    let style = t.call("GET", "/console.css", None, &[], "").await;
    assert_eq!(style.status, 200);
    // Served without a token, so nothing of any fleet is in them.
    for (name, text) in [("page", &html), ("script", &js), ("style", &style.text())] {
        assert!(
            !text.contains(GRAPH_BASE),
            "no fleet's graph base in the {name}"
        );
        assert!(!text.contains(&t.head()), "no commit in the {name}");
    }
}

#[tokio::test]
async fn robots_report_their_last_push_and_sync_how_far_main_moved_since_and_whether_they_are_live()
{
    let t = TestHub::new(2);
    let robots = || t.call("GET", "/fleets/lab/robots", Some("tok-viewer"), &[], "");
    let of = |list: &serde_json::Value, id: &str| {
        list.as_array()
            .expect("a list")
            .iter()
            .find(|r| r["id"] == id)
            .cloned()
            .unwrap_or_else(|| panic!("{id} listed: {list}"))
    };
    let before = robots().await.json();
    assert_eq!(
        before.as_array().map(Vec::len),
        Some(2),
        "robots only: {before}"
    );
    for id in ["r1", "r2"] {
        let r = of(&before, id);
        assert_eq!(r["last_push"], json!(null), "{r}");
        assert_eq!(r["behind"], json!(null), "{r}");
        assert_eq!(r["live_for"], json!(null), "{r}");
    }
    let c0 = t.fleet().head().expect("head");
    // r1's push lands on main as is; r2's, from the same base, is merged.
    let first = t
        .push("r1", "urn:p:1", c0, create("objects/cup", "cup"))
        .await;
    let after_first = robots().await.json();
    assert_eq!(of(&after_first, "r1")["last_push"], json!(first.commit));
    assert_eq!(of(&after_first, "r1")["behind"], json!(0));
    let second = t
        .push("r2", "urn:p:2", c0, create("objects/plate", "plate"))
        .await;
    assert!(second.merged);
    let after = robots().await.json();
    assert_eq!(of(&after, "r1")["behind"], json!(1), "{after}");
    assert_eq!(of(&after, "r2")["behind"], json!(0), "{after}");
    assert_eq!(of(&after, "r2")["last_push"], json!(second.commit));
    assert!(of(&after, "r2")["last_push_time"].is_string(), "{after}");
    assert_eq!(of(&after, "r1")["last_sync"], json!(null), "{after}");
    // r1 pulls: its last sync is main's head, and it is behind by nothing.
    let pulled = t
        .call("GET", "/fleets/lab/changes", Some("tok-r1"), &[], "")
        .await;
    assert_eq!(pulled.status, 200, "{}", pulled.text());
    let synced = robots().await.json();
    let r1 = of(&synced, "r1");
    assert_eq!(r1["last_sync"], json!(second.head), "{synced}");
    assert!(r1["last_sync_time"].is_string(), "{synced}");
    assert_eq!(r1["behind"], json!(0), "{synced}");
    assert_eq!(of(&synced, "r2")["last_sync"], json!(null), "{synced}");
    // An operator's read is not a robot's sync.
    t.call("GET", "/fleets/lab/changes", Some("tok-viewer"), &[], "")
        .await;
    assert_eq!(of(&robots().await.json(), "r2")["last_sync"], json!(null));
    let live = t
        .call(
            "PUT",
            "/fleets/lab/live/r1?ttl=30",
            Some("tok-r1"),
            &[("content-type", "text/turtle")],
            "<http://example.org/a> <http://example.org/b> <http://example.org/c> .",
        )
        .await;
    assert_eq!(live.status, 200, "{}", live.text());
    let now = robots().await.json();
    let live_for = of(&now, "r1")["live_for"].as_u64().expect("r1 is live");
    assert!((1..=30).contains(&live_for), "{now}");
    assert_eq!(of(&now, "r2")["live_for"], json!(null), "{now}");
    let unknown = t
        .call("GET", "/fleets/lab/robots?x=1", Some("tok-viewer"), &[], "")
        .await;
    assert_eq!(unknown.status, 400);
}

#[tokio::test]
async fn a_robots_last_sync_survives_a_restart() {
    let t = TestHub::new(1);
    let c0 = t.fleet().head().expect("head");
    t.push("r1", "urn:p:1", c0, create("objects/cup", "cup"))
        .await;
    let pulled = t
        .call("GET", "/fleets/lab/changes", Some("tok-r1"), &[], "")
        .await;
    assert_eq!(pulled.status, 200, "{}", pulled.text());
    let head = t.head();
    let t = t.restart();
    let robots = t
        .call("GET", "/fleets/lab/robots", Some("tok-viewer"), &[], "")
        .await
        .json();
    assert_eq!(robots[0]["id"], "r1", "{robots}");
    assert_eq!(robots[0]["last_sync"], json!(head), "{robots}");
}
