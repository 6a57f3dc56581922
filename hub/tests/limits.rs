//! Issue 10.3, "one robot's item must not break every robot": one item
//! limit (`fleetkb_core::limits`, the hub's `--max-literal`) on every write
//! path. An oversized literal is refused with 413 `item_too_large` naming
//! the item and the limit, and nothing is committed; a literal within the
//! limit goes in however it is written.

mod common;

use common::*;
use fleetkb_core::limits::InputLimits;
use fleetkb_core::patch::{Change, Op};
use fleetkb_hub::config::load_fleets;
use fleetkb_hub::fleet::FleetOptions;
use fleetkb_hub::http::{Hub, app};
use oxigraph::model::{GraphName, Literal, NamedNode, Quad};
use serde_json::json;
use std::sync::Arc;

const MIB: usize = 1 << 20;

/// A test hub whose bodies may be 16 MiB (so the item limit, not the body
/// limit, is what a 2 MiB literal meets) with these item limits.
fn hub_with(limits: InputLimits) -> TestHub {
    let dir = tempfile::tempdir().expect("temp dir");
    write_fleets(dir.path(), 2);
    let configs = load_fleets(&dir.path().join("fleets")).expect("configs");
    let options = FleetOptions {
        clock: fixed_clock,
        limits,
        ..FleetOptions::default()
    };
    let hub =
        Arc::new(Hub::open(configs, &dir.path().join("data"), 16 * MIB, options).expect("opens"));
    let app = app(Arc::clone(&hub));
    TestHub { dir, hub, app }
}

/// Adds `<ex:cup> rdfs:comment "{value}"` to `objects/cup`.
fn comment(value: &str) -> Change {
    Change {
        op: Op::Add,
        quad: Quad::new(
            ex("cup"),
            NamedNode::new(fleetkb_core::vocab::rdfs::COMMENT).expect("iri"),
            Literal::new_simple_literal(value),
            GraphName::NamedNode(NamedNode::new(graph_of("objects/cup")).expect("iri")),
        ),
    }
}

/// The answer is `item_too_large` about `item`, naming the limit.
fn assert_too_large(r: &Reply, item: &str, what: &str) {
    assert_eq!(r.status.as_u16(), 413, "{what}: {}", r.text());
    let body = r.json();
    assert_eq!(body["error"], json!("item_too_large"), "{what}");
    let detail = &body["details"][0];
    assert_eq!(detail["item"], json!(item), "{what}: {body}");
    assert_eq!(detail["limit"], json!(MIB), "{what}");
    let message = body["message"].as_str().expect("message");
    assert!(
        message.contains(item) && message.contains("1048576"),
        "{what}: {message}"
    );
}

#[tokio::test]
async fn a_2_mib_literal_is_refused_on_every_write_path_naming_the_item() {
    let t = hub_with(InputLimits::DEFAULT);
    let root = t.head();
    let big = "x".repeat(2 * MIB);
    let log_before = t
        .call("GET", "/fleets/lab/log", Some("tok-op"), &[], "")
        .await
        .json();

    // RDF Patch: the change that adds it is named; nothing is committed.
    let mut changes = create("objects/cup", "cup");
    changes.push(comment(&big));
    let r = t
        .post_patch("r1", patch_text("urn:uuid:big", &root, changes.clone()))
        .await;
    assert_too_large(&r, "objects/cup", "patch");
    assert_eq!(
        r.json()["details"][0]["at"],
        json!(format!("change {}", changes.len()))
    );
    assert_eq!(r.json()["details"][0]["bytes"], json!(2 * MIB));
    assert_eq!(t.head(), root, "nothing committed");
    assert!(item_text(&t.fleet(), "objects/cup").is_empty());

    // Turtle (and every RDF syntax) PUT, with the literal's position.
    let ttl = format!(
        "<http://example.org/cup> a <https://w3id.org/fleetkb#ObjectSignature> ;\n  \
         <https://w3id.org/fleetkb#describes> <https://w3id.org/fleetkb#Cup> ;\n  \
         <http://www.w3.org/2000/01/rdf-schema#comment> \"{big}\" ."
    );
    let r = t
        .call(
            "PUT",
            "/fleets/lab/items/objects/cup",
            Some("tok-r1"),
            &[("content-type", "text/turtle")],
            ttl.clone(),
        )
        .await;
    assert_too_large(&r, "objects/cup", "Turtle PUT");
    assert_eq!(r.json()["details"][0]["line"], json!(3));

    // The Graph Store Protocol.
    let r = t
        .call(
            "PUT",
            &format!(
                "/fleets/lab/store?graph={}",
                graph_of("objects/cup").replace(':', "%3A")
            ),
            Some("tok-op"),
            &[("content-type", "text/turtle")],
            ttl,
        )
        .await;
    assert_too_large(&r, "objects/cup", "Graph Store PUT");

    // SPARQL Update.
    let update = format!(
        "INSERT DATA {{ GRAPH <{}> {{ <http://example.org/cup> a kb:ObjectSignature ; \
         kb:describes kb:Cup ; rdfs:comment \"{big}\" }} }}",
        graph_of("objects/cup")
    );
    let r = t
        .call(
            "POST",
            "/fleets/lab/update",
            Some("tok-op"),
            &[("content-type", "application/sparql-update")],
            update,
        )
        .await;
    assert_too_large(&r, "objects/cup", "SPARQL Update");

    // A robot's live graph.
    let r = t
        .call(
            "PUT",
            "/fleets/lab/live/r1",
            Some("tok-r1"),
            &[("content-type", "text/turtle")],
            format!("<http://example.org/r1> <http://example.org/says> \"{big}\" ."),
        )
        .await;
    assert_too_large(&r, "live/r1", "live graph");

    assert_eq!(t.head(), root, "no write path committed anything");
    let log_after = t
        .call("GET", "/fleets/lab/log", Some("tok-op"), &[], "")
        .await
        .json();
    assert_eq!(log_after, log_before);
}

#[tokio::test]
async fn a_resolution_with_a_2_mib_literal_is_refused_naming_the_item() {
    let t = hub_with(InputLimits::DEFAULT);
    let root = t.fleet().head().expect("root");
    let first = t
        .push("r1", "urn:h:1", root, create("objects/cup", "cup"))
        .await;
    let base = t.fleet().known_commit(&first.head).expect("known");
    // Two robots set the functional kb:describes apart: a conflict.
    let describes = |op: Op, class: &str| Change {
        op,
        quad: Quad::new(
            ex("cup"),
            NamedNode::new("https://w3id.org/fleetkb#describes").expect("iri"),
            NamedNode::new(format!("https://w3id.org/fleetkb#{class}")).expect("iri"),
            GraphName::NamedNode(NamedNode::new(graph_of("objects/cup")).expect("iri")),
        ),
    };
    let set = |class: &str| vec![describes(Op::Delete, "Cup"), describes(Op::Add, class)];
    t.push("r1", "urn:h:2", base, set("Mug")).await;
    let clash = t.push("r2", "urn:h:3", base, set("Beaker")).await;
    let id = clash.conflicts.first().expect("a conflict").clone();
    let head = t.head();
    let big = "x".repeat(2 * MIB);
    let ttl = format!(
        "<http://example.org/cup> a <https://w3id.org/fleetkb#ObjectSignature> ; \
         <https://w3id.org/fleetkb#describes> <https://w3id.org/fleetkb#Mug> ; \
         <http://www.w3.org/2000/01/rdf-schema#comment> \"{big}\" ."
    );
    let r = t
        .call(
            "POST",
            &format!("/fleets/lab/conflicts/{id}/resolve"),
            Some("tok-op"),
            &[("content-type", "application/json")],
            json!({ "turtle": ttl }).to_string(),
        )
        .await;
    assert_too_large(&r, "objects/cup", "resolution");
    assert_eq!(t.head(), head, "nothing committed");
    let open = t
        .call("GET", "/fleets/lab/conflicts", Some("tok-op"), &[], "")
        .await
        .json();
    assert_eq!(open[0]["id"], json!(id), "the conflict is still open");
}

#[tokio::test]
async fn a_literal_within_the_limit_goes_in_however_it_is_written() {
    let t = hub_with(InputLimits::DEFAULT);
    // Exactly the limit, by patch; newlines are twice as long escaped
    // (the patch's text, the stored file) as they are in the value.
    let exact = "x".repeat(MIB);
    let newlines = "\n".repeat(MIB / 2 + 1000);
    let mut changes = create("objects/cup", "cup");
    changes.push(comment(&exact));
    changes.push(comment(&newlines));
    let r = t
        .post_patch("r1", patch_text("urn:uuid:exact", &t.head(), changes))
        .await;
    assert_eq!(r.status, 201, "{}", r.text());
    // The stored item reads back, and goes in again as Turtle and through
    // the Graph Store Protocol's merge with the stored version.
    let nt = item_text(&t.fleet(), "objects/cup");
    assert!(
        nt.len() > 2 * MIB,
        "escaped in the file: {} bytes",
        nt.len()
    );
    let r = t
        .call(
            "PUT",
            "/fleets/lab/items/objects/cup",
            Some("tok-r1"),
            &[("content-type", "application/n-triples")],
            nt.clone(),
        )
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let r = t
        .call(
            "POST",
            &format!(
                "/fleets/lab/store?graph={}",
                graph_of("objects/cup").replace(':', "%3A")
            ),
            Some("tok-op"),
            &[("content-type", "text/turtle")],
            "<http://example.org/cup> <http://www.w3.org/2000/01/rdf-schema#label> \"cup too\" .",
        )
        .await;
    assert!(r.status.is_success(), "{}", r.text());
}

#[tokio::test]
async fn a_hub_configured_larger_takes_larger_literals() {
    let t = hub_with(InputLimits::with_max_literal_bytes(4 * MIB));
    let mut changes = create("objects/cup", "cup");
    changes.push(comment(&"x".repeat(2 * MIB)));
    let r = t
        .post_patch("r1", patch_text("urn:uuid:big", &t.head(), changes))
        .await;
    assert_eq!(r.status, 201, "{}", r.text());
    let changes = vec![comment(&"x".repeat(4 * MIB + 1))];
    let r = t
        .post_patch("r1", patch_text("urn:uuid:bigger", &t.head(), changes))
        .await;
    assert_eq!(r.status.as_u16(), 413, "{}", r.text());
    assert_eq!(r.json()["details"][0]["limit"], json!(4 * MIB));
}
