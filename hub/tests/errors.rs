//! Issue 10.10, "errors and logs a person can use": every error names what
//! it is about, in the API's JSON; tokens are read as HTTP reads them; the
//! metrics tell a fleet's figures only to its members and stay bounded.

mod common;

use common::*;
use fleetkb_core::patch::Op;
use fleetkb_hub::config::load_fleets;
use fleetkb_hub::fleet::FleetOptions;
use fleetkb_hub::http::Hub;
use serde_json::json;

#[tokio::test]
async fn a_path_that_is_not_utf8_gets_the_json_error_of_the_api() {
    let t = TestHub::new(1);
    for path in [
        "/fleets/lab/items/objects/%FF",
        "/fleets/lab/items/%C3%28/x",
        "/fleets/%FFlab",
        "/fleets/lab/conflicts/%80/resolve",
    ] {
        let r = t.call("GET", path, Some("tok-r1"), &[], "").await;
        assert_eq!(r.status, 400, "{path}: {}", r.text());
        assert_eq!(
            r.header("content-type").as_deref(),
            Some("application/json"),
            "{path}"
        );
        let body = r.json();
        assert_eq!(body["error"], json!("bad_request"), "{path}");
        assert!(
            body["message"]
                .as_str()
                .is_some_and(|m| m.contains("UTF-8")),
            "{path}: {body}"
        );
    }
    // Percent-encoded UTF-8 is fine.
    let r = t
        .call(
            "GET",
            "/fleets/lab/items/objects/caf%C3%A9",
            Some("tok-r1"),
            &[],
            "",
        )
        .await;
    assert_eq!(r.json()["error"], json!("bad_request"), "{}", r.text());
    assert!(!r.text().contains("UTF-8"), "{}", r.text());
}

#[tokio::test]
async fn the_bearer_scheme_is_case_insensitive() {
    let t = TestHub::new(1);
    for scheme in ["Bearer", "bearer", "BEARER", "bEaReR"] {
        let auth = format!("{scheme} tok-r1");
        let r = t
            .call("GET", "/fleets/lab", None, &[("authorization", &auth)], "")
            .await;
        assert_eq!(r.status, 200, "{scheme}: {}", r.text());
    }
    for bad in ["Basic tok-r1", "Bearertok-r1", "Bearer ", "tok-r1"] {
        let r = t
            .call("GET", "/fleets/lab", None, &[("authorization", bad)], "")
            .await;
        assert_eq!(r.status, 401, "{bad:?}: {}", r.text());
    }
}

#[tokio::test]
async fn metrics_show_a_fleets_figures_only_to_its_members() {
    let t = TestHub::new(1);
    let root = t.fleet().head().expect("root");
    t.push("r1", "urn:m:1", root, create("objects/cup", "cup"))
        .await;
    let lab = t.call("GET", "/metrics", Some("tok-viewer"), &[], "").await;
    assert_eq!(lab.status, 200);
    let text = lab.text();
    assert!(
        text.contains("fleetkb_pushes_total{fleet=\"lab\"} 1"),
        "{text}"
    );
    assert!(text.contains("fleetkb_push_duration_seconds_count{fleet=\"lab\"} 1"));
    assert!(!text.contains("fleet=\"other\""), "{text}");
    // A member of another fleet sees its own fleet, never lab's.
    let other = t
        .call("GET", "/metrics", Some("tok-x1"), &[], "")
        .await
        .text();
    assert!(
        other.contains("fleetkb_pushes_total{fleet=\"other\"} 0"),
        "{other}"
    );
    assert!(!other.contains("fleet=\"lab\""), "{other}");
    // Anyone gets the hub-wide figures, no fleet's.
    let anonymous = t.call("GET", "/metrics", None, &[], "").await;
    assert_eq!(anonymous.status, 200);
    let text = anonymous.text();
    assert!(text.contains("fleetkb_http_requests_total{method=\"GET\",status=\"200\"}"));
    assert!(!text.contains("fleet="), "{text}");
    assert!(!text.contains("fleetkb_pushes_total"), "{text}");
    // A token that is given must be one.
    let wrong = t.call("GET", "/metrics", Some("tok-nobody"), &[], "").await;
    assert_eq!(wrong.status, 401);
}

#[tokio::test]
async fn the_metrics_map_stays_bounded_whatever_clients_send() {
    let t = TestHub::new(1);
    for i in 0..300 {
        let method = format!("M{i}");
        t.call(&method, "/healthz", None, &[], "").await;
        t.call("GET", &format!("/robot-{i}/x"), Some("tok-r1"), &[], "")
            .await;
    }
    let text = t.call("GET", "/metrics", None, &[], "").await.text();
    let series = text
        .lines()
        .filter(|l| l.starts_with("fleetkb_http_requests_total{"))
        .count();
    assert!(
        series <= fleetkb_hub::metrics::MAX_REQUEST_SERIES + 1,
        "{series}"
    );
    assert!(!text.contains("M1"), "no method a client chose is a label");
    assert!(!text.contains("robot-"), "no path is a label");
    assert!(
        text.contains("method=\"other\",status=\"400\"} 300"),
        "{text}"
    );
}

#[tokio::test]
async fn an_invalid_resolution_names_its_item() {
    let t = TestHub::new(2);
    let root = t.fleet().head().expect("root");
    let first = t
        .push("r1", "urn:r:1", root, create("objects/cup", "cup"))
        .await;
    let base = t.fleet().known_commit(&first.head).expect("known");
    // Two robots change the functional kb:describes apart: a conflict.
    let describes = |op: Op, class: &str| fleetkb_core::patch::Change {
        op,
        quad: oxigraph::model::Quad::new(
            ex("cup"),
            oxigraph::model::NamedNode::new("https://w3id.org/fleetkb#describes").expect("iri"),
            oxigraph::model::NamedNode::new(format!("https://w3id.org/fleetkb#{class}"))
                .expect("iri"),
            oxigraph::model::GraphName::NamedNode(
                oxigraph::model::NamedNode::new(graph_of("objects/cup")).expect("iri"),
            ),
        ),
    };
    t.push(
        "r1",
        "urn:r:2",
        base,
        vec![describes(Op::Delete, "Cup"), describes(Op::Add, "Mug")],
    )
    .await;
    let clash = t
        .push(
            "r2",
            "urn:r:3",
            base,
            vec![describes(Op::Delete, "Cup"), describes(Op::Add, "Beaker")],
        )
        .await;
    let id = clash.conflicts.first().expect("a conflict").clone();
    // An edited version without the item's type breaks the shapes.
    let r = t
        .call(
            "POST",
            &format!("/fleets/lab/conflicts/{id}/resolve"),
            Some("tok-op"),
            &[("content-type", "application/json")],
            json!({"turtle": "<http://example.org/cup> <http://www.w3.org/2000/01/rdf-schema#label> \"cup\" ."}).to_string(),
        )
        .await;
    assert_eq!(r.status, 422, "{}", r.text());
    let body = r.json();
    assert_eq!(body["error"], json!("invalid_item"));
    assert!(
        body["message"]
            .as_str()
            .is_some_and(|m| m.contains("objects/cup") && !m.contains('?')),
        "{body}"
    );
    assert_eq!(body["details"][0]["item"], json!("objects/cup"), "{body}");
}

#[test]
fn a_damaged_repository_at_start_names_the_fleet_and_its_path() {
    let dir = tempfile::tempdir().expect("temp dir");
    write_fleets(dir.path(), 1);
    let open = || {
        let configs = load_fleets(&dir.path().join("fleets")).expect("configs");
        Hub::open(
            configs,
            &dir.path().join("data"),
            64 * 1024,
            FleetOptions::default(),
        )
    };
    let hub = open().expect("a fresh hub starts");
    hub.shutdown();
    drop(hub);
    let repo = dir.path().join("data").join("lab.git");
    for (damage, file) in [
        ("a corrupt packed-refs", repo.join("packed-refs")),
        ("a missing pack", repo.join("objects").join("pack")),
    ] {
        let keep = dir.path().join("keep");
        let _ = std::fs::remove_dir_all(&keep);
        copy_dir(&repo, &keep);
        if file.is_dir() {
            for entry in std::fs::read_dir(&file).expect("pack dir") {
                std::fs::remove_file(entry.expect("entry").path()).expect("remove pack");
            }
        } else {
            std::fs::write(&file, "garbage\n").expect("damage");
        }
        let err = open().expect_err(damage).to_string();
        assert!(
            err.contains("fleet lab") && err.contains(&repo.display().to_string()),
            "{damage}: {err}"
        );
        std::fs::remove_dir_all(&repo).expect("remove");
        copy_dir(&keep, &repo);
    }
}

fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for entry in std::fs::read_dir(from).expect("read dir") {
        let entry = entry.expect("entry");
        let target = to.join(entry.file_name());
        if entry.file_type().expect("type").is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).expect("copy");
        }
    }
}
