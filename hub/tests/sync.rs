//! The push pipeline, merge, conflicts, resolution, events, idempotency,
//! seeding and restart, driven through `Fleet` with patches built as values
//! and checked through the HTTP API (`api.rs` pushes RDF Patch text).

mod common;

use common::*;
use fleetkb_core::ids::ItemRef;
use fleetkb_core::patch::Op;
use serde_json::json;

#[tokio::test]
async fn fast_forward_merge_and_conflict_then_resolution() {
    let t = TestHub::new(2);
    let fleet = t.fleet();
    let mut events = fleet.subscribe();
    let root = fleet.head().expect("seeded main");
    let (r1, r2, op) = (t.caller("r1"), t.caller("r2"), t.caller("op"));

    // r1 fast-forwards main with two items.
    let first = fleet
        .push(
            &r1,
            "urn:p:1".into(),
            root,
            [create("actions/put", "put"), create("objects/cup", "cup")].concat(),
        )
        .await
        .expect("push 1");
    assert!(!first.merged);
    assert_eq!(first.commit, first.head);
    let c1 = fleet.known_commit(&first.head).expect("known");

    // r2 pushes from c1 while r1 moves main again: a clean merge.
    let second = fleet
        .push(
            &r1,
            "urn:p:2".into(),
            c1,
            vec![add("actions/put", "put", "place")],
        )
        .await
        .expect("push 2");
    assert!(!second.merged);
    let third = fleet
        .push(
            &r2,
            "urn:p:3".into(),
            c1,
            [
                vec![add("actions/put", "put", "deposit")],
                create("plans/tidy", "tidy"),
            ]
            .concat(),
        )
        .await
        .expect("push 3");
    assert!(third.merged);
    assert!(third.conflicts.is_empty());
    assert_ne!(third.commit, third.head);
    let put = item_text(&fleet, "actions/put");
    for word in ["\"put\"", "\"place\"", "\"deposit\""] {
        assert!(
            put.contains(word),
            "{word} missing from merged item:\n{put}"
        );
    }
    assert!(!item_text(&fleet, "plans/tidy").is_empty());

    // A retry returns the first result and applies nothing twice; the
    // same id with another patch is refused (issue 10: never dropped).
    let head_before = t.head();
    let third_changes = [
        vec![add("actions/put", "put", "deposit")],
        create("plans/tidy", "tidy"),
    ]
    .concat();
    let again = fleet
        .push(&r2, "urn:p:3".into(), c1, third_changes)
        .await
        .expect("retry");
    assert_eq!(again, third);
    let reused = fleet
        .push(&r2, "urn:p:3".into(), c1, create("objects/never", "x"))
        .await;
    assert!(
        matches!(
            reused,
            Err(fleetkb_hub::fleet::FleetError::PatchIdReused { .. })
        ),
        "{reused:?}"
    );
    assert_eq!(t.head(), head_before);
    assert_eq!(item_text(&fleet, "objects/never"), "");

    // r1 deletes the cup while r2, from the same base, changes it: conflict.
    let c3 = fleet.known_commit(&third.head).expect("known");
    let del = fleet
        .push(
            &r1,
            "urn:p:4".into(),
            c3,
            whole(Op::Delete, "objects/cup", "cup"),
        )
        .await
        .expect("push 4");
    assert!(!del.merged);
    let clash = fleet
        .push(
            &r2,
            "urn:p:5".into(),
            c3,
            [
                vec![add("objects/cup", "cup", "mug")],
                create("objects/plate", "plate"),
            ]
            .concat(),
        )
        .await
        .expect("push 5 is taken despite the conflict");
    assert!(clash.merged);
    assert_eq!(clash.conflicts.len(), 1);
    // The non-conflicting rest is taken; main keeps its (deleted) cup.
    assert!(!item_text(&fleet, "objects/plate").is_empty());
    assert_eq!(item_text(&fleet, "objects/cup"), "");
    // The robot's commit holds its version.
    let robot_commit = fleet
        .known_commit(&clash.commit)
        .expect("robot commit known");
    let (_, theirs) = fleet
        .item(&item("objects/cup"), Some(robot_commit))
        .expect("theirs kept");
    assert!(String::from_utf8_lossy(&theirs).contains("mug"));

    let id = clash.conflicts[0].clone();
    let listed = t
        .call("GET", "/fleets/lab/conflicts", Some("tok-viewer"), &[], "")
        .await;
    assert_eq!(listed.status, 200);
    let listed = listed.json();
    assert_eq!(listed.as_array().map(Vec::len), Some(1));
    assert_eq!(listed[0]["id"], json!(id));
    assert_eq!(listed[0]["reasons"][0]["code"], json!("delete_vs_change"));
    assert_eq!(listed[0]["robot"], json!("r2"));

    let detail = t
        .call(
            "GET",
            &format!("/fleets/lab/conflicts/{id}"),
            Some("tok-r1"),
            &[],
            "",
        )
        .await;
    assert_eq!(detail.status, 200);
    let detail = detail.json();
    assert!(detail["base"].as_str().expect("base").contains("\"cup\""));
    assert_eq!(detail["ours"], json!(""));
    assert!(detail["theirs"].as_str().expect("theirs").contains("mug"));
    assert_eq!(detail["commits"]["theirs"], json!(clash.commit));
    let summary = t
        .call("GET", "/fleets/lab", Some("tok-r1"), &[], "")
        .await
        .json();
    assert_eq!(summary["open_conflicts"], json!(1));

    // Robots may not resolve; the operator takes theirs.
    let path = format!("/fleets/lab/conflicts/{id}/resolve");
    let ct = [("content-type", "application/json")];
    let denied = t
        .call("POST", &path, Some("tok-r1"), &ct, r#"{"take":"theirs"}"#)
        .await;
    assert_eq!(denied.status, 403);
    let ok = t
        .call(
            "POST",
            &path,
            Some("tok-op"),
            &ct,
            r#"{"take":"theirs","message":"keep the mug"}"#,
        )
        .await;
    assert_eq!(ok.status, 200, "{}", ok.text());
    assert_eq!(ok.json()["head"], json!(t.head()));
    assert!(item_text(&fleet, "objects/cup").contains("mug"));
    let twice = t
        .call("POST", &path, Some("tok-op"), &ct, r#"{"take":"ours"}"#)
        .await;
    assert_eq!(twice.status, 409);
    assert_eq!(twice.json()["error"], json!("conflict"));
    let open = t
        .call(
            "GET",
            "/fleets/lab/conflicts?state=open",
            Some("tok-op"),
            &[],
            "",
        )
        .await
        .json();
    assert_eq!(open, json!([]));
    let resolved = t
        .call(
            "GET",
            "/fleets/lab/conflicts?state=resolved",
            Some("tok-op"),
            &[],
            "",
        )
        .await
        .json();
    assert_eq!(resolved[0]["state"], json!("resolved"));

    // Events: a commit per main commit, the conflict and the resolution.
    let mut kinds = Vec::new();
    while let Ok(e) = events.try_recv() {
        kinds.push(e.kind);
    }
    assert_eq!(kinds.iter().filter(|k| **k == "conflict").count(), 1);
    assert_eq!(kinds.iter().filter(|k| **k == "resolved").count(), 1);
    assert_eq!(kinds.iter().filter(|k| **k == "commit").count(), 6);

    // Everything survives a restart: head, items, conflicts, patch ids.
    let head = t.head();
    let t = t.restart();
    let fleet = t.fleet();
    assert_eq!(t.head(), head);
    assert!(item_text(&fleet, "objects/cup").contains("mug"));
    let all = t
        .call(
            "GET",
            "/fleets/lab/conflicts?state=all",
            Some("tok-op"),
            &[],
            "",
        )
        .await
        .json();
    assert_eq!(all[0]["state"], json!("resolved"));
    let detail = t
        .call(
            "GET",
            &format!("/fleets/lab/conflicts/{id}"),
            Some("tok-op"),
            &[],
            "",
        )
        .await
        .json();
    assert_eq!(detail["resolution"]["take"], json!("theirs"));
    assert_eq!(detail["resolved_in"], json!(ok.json()["commit"]));
    let retry = fleet
        .push(
            &t.caller("r2"),
            "urn:p:5".into(),
            c3,
            [
                vec![add("objects/cup", "cup", "mug")],
                create("objects/plate", "plate"),
            ]
            .concat(),
        )
        .await
        .expect("retry after restart");
    assert_eq!(retry, clash);
    assert_eq!(t.head(), head);
    drop(op);
}

#[tokio::test]
async fn resolution_with_an_edited_item_and_bad_resolutions() {
    let t = TestHub::new(2);
    let fleet = t.fleet();
    let root = fleet.head().expect("root");
    let (r1, r2) = (t.caller("r1"), t.caller("r2"));
    let c = fleet
        .push(&r1, "urn:a".into(), root, create("objects/cup", "cup"))
        .await
        .expect("push");
    let c = fleet.known_commit(&c.head).expect("known");
    fleet
        .push(
            &r1,
            "urn:b".into(),
            c,
            whole(Op::Delete, "objects/cup", "cup"),
        )
        .await
        .expect("delete");
    let clash = fleet
        .push(
            &r2,
            "urn:c".into(),
            c,
            vec![add("objects/cup", "cup", "mug")],
        )
        .await
        .expect("change");
    let id = &clash.conflicts[0];
    let path = format!("/fleets/lab/conflicts/{id}/resolve");
    let ct = [("content-type", "application/json")];
    let head = t.head();
    for (body, status, code) in [
        (r#"{"take":"mine"}"#, 400, "bad_request"),
        (r#"{"take":"ours","turtle":""}"#, 400, "bad_request"),
        (r#"{}"#, 400, "bad_request"),
        (r#"not json"#, 400, "bad_request"),
        (
            r#"{"turtle":"<http://x/a> <http://x/b> ."}"#,
            400,
            "parse_error",
        ),
        (
            r#"{"turtle":"<http://x/a> <http://x/b> <http://x/c> ."}"#,
            422,
            "invalid_item",
        ),
    ] {
        let r = t.call("POST", &path, Some("tok-op"), &ct, body).await;
        assert_eq!(r.status, status, "{body}: {}", r.text());
        assert_eq!(r.json()["error"], json!(code), "{body}");
        assert_eq!(t.head(), head, "{body} changed main");
    }
    let r = t
        .call(
            "POST",
            &path,
            Some("tok-op"),
            &[("content-type", "text/plain")],
            r#"{"take":"ours"}"#,
        )
        .await;
    assert_eq!(r.status, 415);
    let missing = t
        .call(
            "POST",
            "/fleets/lab/conflicts/999999/resolve",
            Some("tok-op"),
            &ct,
            r#"{"take":"ours"}"#,
        )
        .await;
    assert_eq!(missing.status, 404);
    let edited = json!({"turtle": "@prefix kb: <https://w3id.org/fleetkb#> .\n\
        <http://example.org/cup> a kb:ObjectSignature ; kb:describes kb:Beaker ;\n\
          <http://www.w3.org/2000/01/rdf-schema#label> \"beaker\" ."})
    .to_string();
    let r = t.call("POST", &path, Some("tok-op"), &ct, edited).await;
    assert_eq!(r.status, 200, "{}", r.text());
    assert!(item_text(&fleet, "objects/cup").contains("beaker"));
}

#[tokio::test]
async fn changes_since_lists_only_what_changed_deletions_first() {
    let t = TestHub::new(2);
    let fleet = t.fleet();
    let root = fleet.head().expect("root");
    let r1 = t.caller("r1");
    let a = fleet
        .push(
            &r1,
            "urn:1".into(),
            root,
            [
                create("actions/a", "a"),
                vec![add("actions/a", "a", "one")],
                create("actions/b", "b"),
            ]
            .concat(),
        )
        .await
        .expect("push");
    let ca = fleet.known_commit(&a.head).expect("known");
    let b = fleet
        .push(
            &r1,
            "urn:2".into(),
            ca,
            vec![
                label(Op::Delete, "actions/a", "a", "one"),
                add("actions/a", "a", "two"),
            ],
        )
        .await
        .expect("push");
    let r = t
        .call(
            "GET",
            &format!("/fleets/lab/changes?since={}", a.head),
            Some("tok-viewer"),
            &[],
            "",
        )
        .await;
    assert_eq!(r.status, 200);
    assert_eq!(
        r.header("content-type").as_deref(),
        Some("application/rdf-patch")
    );
    let g = graph_of("actions/a");
    let expected = format!(
        "H id <urn:fleetkb:commit:{}> .\nH prev <urn:fleetkb:commit:{}> .\nTX .\n\
         D <http://example.org/a> <http://www.w3.org/2000/01/rdf-schema#label> \"one\" <{g}> .\n\
         A <http://example.org/a> <http://www.w3.org/2000/01/rdf-schema#label> \"two\" <{g}> .\nTC .\n",
        b.head, a.head
    );
    assert_eq!(r.text(), expected);
    // The IRI form of a commit works too; from empty lists every item.
    let iri = format!("urn:fleetkb:commit:{}", a.head);
    let r = t
        .call(
            "GET",
            &format!("/fleets/lab/changes?since={iri}"),
            Some("tok-viewer"),
            &[],
            "",
        )
        .await;
    assert_eq!(r.text(), expected);
    let all = t
        .call("GET", "/fleets/lab/changes", Some("tok-viewer"), &[], "")
        .await
        .text();
    assert!(!all.contains("H prev"));
    // Every line of every item on main (the seeded ontology included).
    let lines: usize = fleet
        .items(None)
        .iter()
        .map(|i| item_text(&fleet, &i.to_string()).lines().count())
        .sum();
    assert_eq!(all.lines().filter(|l| l.starts_with("A ")).count(), lines);
    assert!(all.contains(&format!("<{}> .\n", graph_of("actions/b"))));
    // Since head: an empty transaction.
    let none = t
        .call(
            "GET",
            &format!("/fleets/lab/changes?since={}", b.head),
            Some("tok-viewer"),
            &[],
            "",
        )
        .await
        .text();
    assert_eq!(
        none.lines()
            .filter(|l| l.starts_with('A') || l.starts_with('D'))
            .count(),
        0
    );
    for bad in [
        "0123456789abcdef0123456789abcdef01234567",
        "nope",
        "urn:fleetkb:commit:zz",
    ] {
        let r = t
            .call(
                "GET",
                &format!("/fleets/lab/changes?since={bad}"),
                Some("tok-viewer"),
                &[],
                "",
            )
            .await;
        assert_eq!(r.status, 404, "{bad}");
        assert_eq!(r.json()["error"], json!("unknown_commit"));
    }
}

#[tokio::test]
async fn bad_pushes_change_nothing() {
    let t = TestHub::new(1);
    let fleet = t.fleet();
    let root = fleet.head().expect("root");
    let r1 = t.caller("r1");
    let foreign = |g: &str| {
        let mut c = add("actions/a", "a", "a");
        c.quad.graph_name =
            oxigraph::model::GraphName::NamedNode(oxigraph::model::NamedNode::new(g).expect("iri"));
        c
    };
    let mut default_graph = add("actions/a", "a", "a");
    default_graph.quad.graph_name = oxigraph::model::GraphName::DefaultGraph;
    let mut blank_delete = change(Op::Delete, "actions/a", "a", "name", "a");
    blank_delete.quad.subject = oxigraph::model::BlankNode::default().into();
    let unknown = git2::Oid::from_str("0123456789abcdef0123456789abcdef01234567").expect("oid");
    let cases: Vec<(&str, git2::Oid, Vec<fleetkb_core::patch::Change>)> = vec![
        (
            "foreign graph",
            root,
            vec![
                add("actions/ok", "a", "a"),
                foreign("https://kb.example.org/other/actions/a"),
            ],
        ),
        (
            "inferred graph",
            root,
            vec![foreign(&format!("{GRAPH_BASE}inferred"))],
        ),
        (
            "unknown kind",
            root,
            vec![foreign(&format!("{GRAPH_BASE}widgets/a"))],
        ),
        (
            "bad item id",
            root,
            vec![foreign(&format!("{GRAPH_BASE}actions/a..b"))],
        ),
        ("default graph", root, vec![default_graph]),
        ("blank deletion", root, vec![blank_delete]),
        ("unknown commit", unknown, create("actions/a", "a")),
        (
            "invalid item",
            root,
            [
                create("actions/ok", "ok"),
                vec![add("actions/bare", "bare", "no root")],
            ]
            .concat(),
        ),
    ];
    for (name, prev, changes) in cases {
        let head = t.head();
        let r = fleet
            .push(
                &r1,
                format!("urn:bad:{}", name.replace(' ', "-")),
                prev,
                changes,
            )
            .await;
        assert!(r.is_err(), "{name} was accepted");
        if name == "invalid item" {
            match &r {
                Err(fleetkb_hub::fleet::FleetError::Invalid(items)) => {
                    let names: Vec<&str> = items.iter().map(|(i, _)| i.as_str()).collect();
                    assert_eq!(names, ["actions/bare"], "only the bad item is named");
                    assert_eq!(items[0].1[0].component, "root");
                }
                other => panic!("an invalid item must be refused as invalid, not {other:?}"),
            }
        }
        assert_eq!(t.head(), head, "{name} changed main");
        assert!(
            fleet
                .index()
                .applied("r1", &format!("urn:bad:{}", name.replace(' ', "-")))
                .is_none(),
            "{name} recorded"
        );
    }
    // Only the seeded ontology items are there.
    assert_eq!(
        fleet.items(None),
        vec![item("ontology/commonsense"), item("ontology/fleetkb")]
    );
}

#[tokio::test]
async fn a_fleet_repository_clones_with_git_and_shows_items_and_history() {
    if git(std::path::Path::new("."), &["--version"]).status.code() != Some(0) {
        panic!("git is needed for this test");
    }
    let t = TestHub::new(2);
    let fleet = t.fleet();
    let root = fleet.head().expect("root");
    let p = t
        .push("r1", "urn:g:1", root, create("actions/put", "put"))
        .await;
    t.push("r2", "urn:g:2", root, create("objects/cup", "cup"))
        .await;
    let out = git(fleet.path(), &["fsck", "--strict"]);
    assert!(
        out.status.success(),
        "fsck: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let clone = t.dir.path().join("clone");
    let out = git(
        t.dir.path(),
        &[
            "clone",
            "-q",
            fleet.path().to_str().expect("utf-8 path"),
            clone.to_str().expect("utf-8"),
        ],
    );
    assert!(
        out.status.success(),
        "clone: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Items are where the layout of docs/reference/repository.md puts them.
    let put = std::fs::read_to_string(clone.join("actions/37/put.nt")).expect("item file in clone");
    assert_eq!(put, item_text(&fleet, "actions/put"));
    assert!(put.ends_with(" .\n"));
    let cup = ItemRef::parse("objects", "cup").expect("item").repo_path();
    assert!(clone.join(cup).exists());
    assert!(!clone.join("objects/cup.nt").exists(), "no flat files");
    let log =
        String::from_utf8_lossy(&git(&clone, &["log", "--format=%an %s"]).stdout).into_owned();
    assert!(log.contains("r1 push from r1"), "{log}");
    assert!(log.contains("r2 merge push from r2"), "{log}");
    let robots = String::from_utf8_lossy(
        &git(
            fleet.path(),
            &[
                "for-each-ref",
                "--format=%(refname) %(objectname)",
                "refs/robots",
            ],
        )
        .stdout,
    )
    .into_owned();
    assert!(
        robots.contains(&format!("refs/robots/r1 {}", p.commit)),
        "{robots}"
    );
}

#[tokio::test]
async fn a_new_fleet_is_seeded_with_the_bundled_ontology_and_keeps_it_across_restarts() {
    let t = TestHub::new(1);
    let fleet = t.fleet();
    let seeded = fleetkb_core::ontology::Ontology::bundled().items();
    assert_eq!(seeded.len(), 2);
    let check = |t: &TestHub| {
        let fleet = t.fleet();
        assert_eq!(
            fleet.items(Some(fleetkb_core::ids::ItemKind::Ontology)),
            vec![item("ontology/commonsense"), item("ontology/fleetkb")]
        );
        for (id, graph) in &seeded {
            let path = format!("ontology/{id}");
            assert_eq!(item_text(&fleet, &path), graph.to_ntriples(), "{path}");
            let g = oxigraph::model::NamedNode::new(graph_of(&path)).expect("iri");
            let in_store = fleet
                .store()
                .quads_for_pattern(None, None, None, Some(g.as_ref().into()))
                .count();
            assert_eq!(in_store, graph.len(), "{path} in the store");
        }
        assert_eq!(fleet.counts()["ontology"], 2);
    };
    check(&t);
    let summary = t
        .call("GET", "/fleets/lab", Some("tok-viewer"), &[], "")
        .await
        .json();
    assert_eq!(summary["counts"]["ontology"], json!(2));
    let log = t
        .call("GET", "/fleets/lab/log", Some("tok-viewer"), &[], "")
        .await
        .json();
    assert_eq!(log.as_array().map(Vec::len), Some(1));
    let triples: usize = seeded.iter().map(|(_, g)| g.len()).sum();
    assert_eq!(log[0]["added"], json!(triples));
    assert_eq!(log[0]["parents"], json!([]));
    // An item of another kind can use the ontology's terms, and the seed
    // is in the repository as plain files.
    let root = fleet.head().expect("root");
    t.push("r1", "urn:s:1", root, create("objects/cup", "cup"))
        .await;
    let out = git(
        fleet.path(),
        &["ls-tree", "-r", "--name-only", "main", "ontology"],
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        "ontology/22/commonsense.nt\nontology/a6/fleetkb.nt\n"
    );
    let t = t.restart();
    check(&t);
    assert_eq!(t.fleet().items(None).len(), 3);
}

#[tokio::test]
async fn blank_nodes_get_the_same_skolem_iris_as_the_cores_patch_apply() {
    use oxigraph::model::{BlankNode, GraphName, Literal, NamedNode, Quad};
    let t = TestHub::new(1);
    let fleet = t.fleet();
    let root = fleet.head().expect("root");
    let g = GraphName::NamedNode(NamedNode::new(graph_of("actions/put")).expect("iri"));
    let kb = |l: &str| NamedNode::new(format!("https://w3id.org/fleetkb#{l}")).expect("iri");
    let param = BlankNode::new("p").expect("label");
    let mut changes = create("actions/put", "put");
    for quad in [
        Quad::new(ex("put"), kb("parameter"), param.clone(), g.clone()),
        Quad::new(
            param.clone(),
            kb("name"),
            Literal::new_simple_literal("object"),
            g.clone(),
        ),
        Quad::new(param, kb("thematicRole"), kb("actsOnObject"), g.clone()),
    ] {
        changes.push(fleetkb_core::patch::Change { op: Op::Add, quad });
    }
    let genid = format!("{GRAPH_BASE}.well-known/genid/");
    let expected = fleetkb_core::patch::apply(&Default::default(), &changes, &genid);
    fleet
        .push(&t.caller("r1"), "urn:b:1".into(), root, changes)
        .await
        .expect("push");
    let text = item_text(&fleet, "actions/put");
    // The blank parameter is keyed by its name under the action.
    assert!(
        text.contains("<http://example.org/put#param-object>"),
        "{text}"
    );
    assert!(!text.contains("_:"), "{text}");
    assert_eq!(text, expected[&graph_of("actions/put")].to_ntriples());
}

#[tokio::test]
async fn the_inferred_graph_follows_main_and_is_rebuilt_after_a_restart() {
    use oxigraph::model::{GraphNameRef, NamedNode, NamedNodeRef};
    let t = TestHub::new(1);
    let fleet = t.fleet();
    let root = fleet.head().expect("root");
    let inferred = NamedNode::new(format!("{GRAPH_BASE}inferred")).expect("iri");
    let a = NamedNode::new(fleetkb_core::vocab::rdf::TYPE).expect("iri");
    let artifact = NamedNode::new("https://w3id.org/fleetkb#Artifact").expect("iri");
    let mug = ex("mug-1");
    let says_artifact = |fleet: &fleetkb_hub::fleet::Fleet| {
        assert!(
            fleet.wait_inferred(std::time::Duration::from_secs(30)),
            "the inferred graph catches up"
        );
        fleet
            .store()
            .contains(oxigraph::model::QuadRef::new(
                mug.as_ref(),
                a.as_ref(),
                artifact.as_ref(),
                GraphNameRef::NamedNode(inferred.as_ref()),
            ))
            .expect("store")
    };
    assert!(!says_artifact(&fleet));
    // An experience whose participant is a kb:Mug: the mug is an artifact.
    let typed = |op| fleetkb_core::patch::Change {
        op,
        quad: oxigraph::model::Quad::new(
            mug.clone(),
            a.clone(),
            NamedNode::new("https://w3id.org/fleetkb#Mug").expect("iri"),
            oxigraph::model::GraphName::NamedNode(
                NamedNode::new(graph_of("experiences/run-1")).expect("iri"),
            ),
        ),
    };
    let pushed = fleet
        .push(
            &t.caller("r1"),
            "urn:i:1".into(),
            root,
            [create("experiences/run-1", "run-1"), vec![typed(Op::Add)]].concat(),
        )
        .await
        .expect("push");
    assert!(
        says_artifact(&fleet),
        "a kb:Mug is inferred to be a kb:Artifact"
    );
    // Asserted triples are not repeated in the inferred graph.
    let asserted_type = oxigraph::model::QuadRef::new(
        mug.as_ref(),
        a.as_ref(),
        NamedNodeRef::new("https://w3id.org/fleetkb#Mug").expect("iri"),
        GraphNameRef::NamedNode(inferred.as_ref()),
    );
    assert!(!fleet.store().contains(asserted_type).expect("store"));
    // The inferred graph is not an item and is not in git.
    assert!(
        fleet
            .items(None)
            .iter()
            .all(|i| i.id.as_str() != "inferred")
    );

    let t = t.restart();
    let fleet = t.fleet();
    assert!(says_artifact(&fleet), "rebuilt from main at start");
    let head = fleet.known_commit(&pushed.head).expect("known");
    fleet
        .push(
            &t.caller("r1"),
            "urn:i:2".into(),
            head,
            vec![typed(Op::Delete)],
        )
        .await
        .expect("push");
    assert!(!says_artifact(&fleet), "retracted with its premise");
}

/// Issue 10, point 4(e): a 1,500-link `kb:dependsOn` chain made 1.1 M
/// inferred triples, 67 s of reasoning and +560 MB. `kb:dependsOn` is not
/// closed by materialization (`fleetkb_core::reason::PATH_ONLY`): the push
/// is acknowledged, the inferred graph stays linear in the chain, and a
/// property path still answers the whole closure.
#[tokio::test]
async fn a_long_depends_on_chain_is_not_closed_into_a_quadratic_inferred_graph() {
    use oxigraph::model::{GraphName, GraphNameRef, Literal, NamedNode, Quad};
    let t = TestHub::new(1);
    let fleet = t.fleet();
    let root = fleet.head().expect("root");
    let graph = GraphName::NamedNode(NamedNode::new(graph_of("plans/chain")).expect("iri"));
    let kb = |l: &str| NamedNode::new(format!("https://w3id.org/fleetkb#{l}")).expect("iri");
    let mut changes = create("plans/chain", "chain");
    let links = 1_500;
    let mut previous = ex("chain/step");
    for i in 0..links {
        let step = ex(&format!("chain/s{i}"));
        for (s, p, o) in [
            (ex("chain"), kb("hasStep"), step.clone().into()),
            (
                step.clone(),
                kb("order"),
                Literal::from(i as i64 + 2).into(),
            ),
            (step.clone(), kb("invokes"), kb("grasp").into()),
            (step.clone(), kb("performedBy"), ex("chain/role").into()),
            (step.clone(), kb("dependsOn"), previous.clone().into()),
        ] {
            let o: oxigraph::model::Term = o;
            changes.push(fleetkb_core::patch::Change {
                op: Op::Add,
                quad: Quad::new(s, p, o, graph.clone()),
            });
        }
        previous = step;
    }
    let pushed = fleet
        .push(&t.caller("r1"), "urn:chain:1".into(), root, changes)
        .await
        .expect("the push is acknowledged");
    assert_eq!(pushed.head.len(), 40, "{pushed:?}");
    assert!(
        fleet.wait_inferred(std::time::Duration::from_secs(120)),
        "the inferred graph catches up"
    );
    let inferred = NamedNode::new(format!("{GRAPH_BASE}inferred")).expect("iri");
    let in_inferred = |p: Option<&NamedNode>| {
        fleet
            .store()
            .quads_for_pattern(
                None,
                p.map(NamedNode::as_ref),
                None,
                Some(GraphNameRef::NamedNode(inferred.as_ref())),
            )
            .count()
    };
    let total = in_inferred(None);
    eprintln!("a {links}-link kb:dependsOn chain: {total} inferred triples");
    assert!(
        total < 10 * links,
        "linear in the chain, not quadratic: {total}"
    );
    assert_eq!(in_inferred(Some(&kb("dependsOn"))), 0, "not closed");
    // The closure, on demand.
    let query = format!(
        "SELECT (COUNT(?x) AS ?n) WHERE {{ GRAPH <{}> {{ <{}> <{}>+ ?x }} }}",
        graph_of("plans/chain"),
        ex(&format!("chain/s{}", links - 1)).as_str(),
        kb("dependsOn").as_str()
    );
    let results = oxigraph::sparql::SparqlEvaluator::new()
        .parse_query(&query)
        .expect("query")
        .on_store(fleet.store())
        .execute()
        .expect("runs");
    let oxigraph::sparql::QueryResults::Solutions(mut rows) = results else {
        panic!("solutions");
    };
    let row = rows.next().expect("one row").expect("row");
    assert_eq!(
        row.get("n").map(ToString::to_string),
        Some(format!(
            "\"{links}\"^^<http://www.w3.org/2001/XMLSchema#integer>"
        )),
        "every earlier step through the path"
    );
}

/// Issue 18: additions are reasoned over incrementally (only what they
/// entail is computed); the inferred graph must still be exactly what a
/// full pass over main gives, which a restart computes.
#[tokio::test]
async fn incrementally_inferred_triples_are_what_a_full_pass_gives() {
    use oxigraph::model::{NamedNode, Quad};
    let t = TestHub::new(2);
    let fleet = t.fleet();
    let kb = |l: &str| NamedNode::new(format!("https://w3id.org/fleetkb#{l}")).expect("iri");
    let a = NamedNode::new(fleetkb_core::vocab::rdf::TYPE).expect("iri");
    let snapshot = |fleet: &fleetkb_hub::fleet::Fleet| {
        assert!(fleet.wait_inferred(std::time::Duration::from_secs(30)));
        inferred_lines(fleet)
    };
    let mut prev = fleet.head().expect("root");
    for (n, (robot, class)) in [("r1", "Mug"), ("r2", "Plate"), ("r1", "Cup"), ("r2", "Mug")]
        .into_iter()
        .enumerate()
    {
        let item = format!("experiences/run-{n}");
        let thing = ex(&format!("thing-{n}"));
        let graph =
            oxigraph::model::GraphName::NamedNode(NamedNode::new(graph_of(&item)).expect("iri"));
        let mut changes = create(&item, &format!("run-{n}"));
        for (s, p, o) in [
            (thing.clone(), a.clone(), kb(class)),
            (ex(&format!("run-{n}")), kb("participant"), thing.clone()),
        ] {
            changes.push(fleetkb_core::patch::Change {
                op: Op::Add,
                quad: Quad::new(s, p, o, graph.clone()),
            });
        }
        let out = fleet
            .push(&t.caller(robot), format!("urn:inc:{n}"), prev, changes)
            .await
            .expect("push");
        prev = fleet.known_commit(&out.head).expect("head");
        // Wait between pushes, so that each is its own incremental pass.
        snapshot(&fleet);
    }
    let incremental = snapshot(&fleet);
    let artifact = format!(
        "<http://example.org/thing-0> <{}> <https://w3id.org/fleetkb#Artifact>",
        fleetkb_core::vocab::rdf::TYPE
    );
    assert!(
        incremental.iter().any(|l| l.starts_with(&artifact)),
        "{incremental:#?}"
    );
    let t = t.restart();
    assert_eq!(snapshot(&t.fleet()), incremental);
}

/// Issue 18: a push that removes triples (an edit, a deleted item) is
/// reasoned over incrementally too (delete and rederive); after every push
/// of every case the inferred graph must be exactly what a full pass over
/// main's items gives. Each push is lines `{op} {run} {s} {p} {o}` (`+`
/// adds, `-` deletes a triple of experience `run`; `a` is rdf:type, other
/// predicates and capitalized objects are `kb:` terms, the rest
/// `http://example.org/`), or `new {run}` / `drop {run}` for a whole item.
#[tokio::test]
async fn inferred_triples_after_removals_are_what_a_full_pass_gives() {
    let cases: &[(&str, &[&[&str]])] = &[
        (
            "a type removed takes what it entailed with it",
            &[
                &["new r0", "+ r0 t0 a Mug", "+ r0 r0 participant t0"],
                &["- r0 t0 a Mug"],
            ],
        ),
        (
            "an edit replaces a class in one push",
            &[
                &["new r0", "+ r0 t0 a Mug"],
                &["- r0 t0 a Mug", "+ r0 t0 a Plate"],
            ],
        ),
        (
            "a deleted item takes its entailments with it",
            &[
                &["new r0", "+ r0 t0 a Cup", "+ r0 r0 participant t0"],
                &["new r1", "+ r1 t1 a Mug"],
                &["drop r0", "- r0 t0 a Cup", "- r0 r0 participant t0"],
            ],
        ),
        (
            "a triple another item still asserts stays asserted",
            &[
                &["new r0", "+ r0 t0 a Mug"],
                &["new r1", "+ r1 t0 a Mug"],
                &["- r0 t0 a Mug"],
                &["- r1 t0 a Mug"],
            ],
        ),
        (
            "a removed triple that still follows becomes inferred",
            &[
                &["new r0", "+ r0 t0 a Mug", "+ r0 t0 a Artifact"],
                &["- r0 t0 a Artifact"],
                &["+ r0 t0 a Artifact"],
            ],
        ),
        (
            "a triple moved between items in one push",
            &[
                &["new r0", "new r1", "+ r0 t0 a Mug"],
                &["- r0 t0 a Mug", "+ r1 t0 a Mug"],
                &["- r1 t0 a Mug", "+ r1 t0 a Plate"],
            ],
        ),
    ];
    for (name, pushes) in cases {
        let t = TestHub::new(1);
        let fleet = t.fleet();
        let mut prev = fleet.head().expect("root");
        for (n, lines) in pushes.iter().enumerate() {
            let changes = lines.iter().flat_map(|l| removal_case_line(l)).collect();
            let out = fleet
                .push(&t.caller("r1"), format!("urn:rm:{n}"), prev, changes)
                .await
                .unwrap_or_else(|e| panic!("{name}: push {n}: {e}"));
            prev = fleet.known_commit(&out.head).expect("head");
            assert!(fleet.wait_inferred(std::time::Duration::from_secs(30)));
            assert_eq!(
                inferred_lines(&fleet),
                full_pass_lines(&fleet),
                "{name}: after push {n}"
            );
        }
    }
}

/// One line of a removal case as changes (see the test above).
fn removal_case_line(line: &str) -> Vec<fleetkb_core::patch::Change> {
    use oxigraph::model::{GraphName, NamedNode, Quad};
    let words: Vec<&str> = line.split(' ').collect();
    let item = |run: &str| format!("experiences/{run}");
    match words.as_slice() {
        ["new", run] => create(&item(run), run),
        ["drop", run] => whole(Op::Delete, &item(run), run),
        [op, run, s, p, o] => {
            let kb =
                |l: &str| NamedNode::new(format!("https://w3id.org/fleetkb#{l}")).expect("iri");
            let predicate = match *p {
                "a" => NamedNode::new(fleetkb_core::vocab::rdf::TYPE).expect("iri"),
                p => kb(p),
            };
            let object = if o.starts_with(char::is_uppercase) {
                kb(o)
            } else {
                ex(o)
            };
            let graph = GraphName::NamedNode(NamedNode::new(graph_of(&item(run))).expect("iri"));
            vec![fleetkb_core::patch::Change {
                op: if *op == "+" { Op::Add } else { Op::Delete },
                quad: Quad::new(ex(s), predicate, object, graph),
            }]
        }
        _ => panic!("bad case line {line:?}"),
    }
}

/// The fleet's inferred graph as sorted N-Triples lines.
fn inferred_lines(fleet: &fleetkb_hub::fleet::Fleet) -> Vec<String> {
    use oxigraph::model::{GraphNameRef, NamedNode};
    let inferred = NamedNode::new(format!("{GRAPH_BASE}inferred")).expect("iri");
    let mut lines: Vec<String> = fleet
        .store()
        .quads_for_pattern(
            None,
            None,
            None,
            Some(GraphNameRef::NamedNode(inferred.as_ref())),
        )
        .map(|q| oxigraph::model::Triple::from(q.expect("store")).to_string())
        .collect();
    lines.sort();
    lines
}

/// What a full pass of the bundled reasoner infers from main's
/// non-ontology items as they are in the store, as sorted lines.
fn full_pass_lines(fleet: &fleetkb_hub::fleet::Fleet) -> Vec<String> {
    use oxigraph::model::{GraphName, Triple};
    let graph_base = fleet.current_config().graph_base.clone();
    let data: Vec<Triple> = fleet
        .store()
        .iter()
        .map(|q| q.expect("store"))
        .filter(|q| match &q.graph_name {
            GraphName::NamedNode(g) => graph_base
                .item_of_graph(g.as_str())
                .is_ok_and(|i| i.kind != fleetkb_core::ids::ItemKind::Ontology),
            _ => false,
        })
        .map(Triple::from)
        .collect();
    let mut lines: Vec<String> = fleetkb_core::reason::Reasoner::bundled()
        .infer(&data)
        .triples
        .iter()
        .map(ToString::to_string)
        .collect();
    lines.sort();
    lines
}
