//! Issue 10, points 1, 2 and 7: history that user text cannot forge, push
//! ids that never silently drop a push, and resolutions that never silently
//! revert a later decision. Each test is named after what it prevents and
//! drives the real hub (HTTP router, writer, git repository, restart).

mod common;

use common::*;
use fleetkb_core::patch::{Change, Op};
use oxigraph::model::{GraphName, NamedNode, Quad};
use serde_json::{Value, json};

const JSON: [(&str, &str); 1] = [("content-type", "application/json")];
const MISSING_BLOB: &str = "0123456789abcdef0123456789abcdef01234567";

/// `<ex:{s}> kb:describes kb:{class}` in an object item.
fn describes(op: Op, item: &str, s: &str, class: &str) -> Change {
    Change {
        op,
        quad: Quad::new(
            ex(s),
            NamedNode::new("https://w3id.org/fleetkb#describes").expect("iri"),
            NamedNode::new(format!("https://w3id.org/fleetkb#{class}")).expect("iri"),
            GraphName::NamedNode(NamedNode::new(graph_of(item)).expect("iri")),
        ),
    }
}

/// Moves `objects/cup` from `kb:Cup` (what [`create`] gives it) to `class`.
fn set_class(class: &str) -> Vec<Change> {
    vec![
        describes(Op::Delete, "objects/cup", "cup", "Cup"),
        describes(Op::Add, "objects/cup", "cup", class),
    ]
}

/// A fleet with `objects/victim` on main and an open conflict on
/// `objects/cup`; returns the hub, the conflict id and the commit after
/// the victim was pushed (a robot's base).
async fn fleet_with_a_conflict() -> (TestHub, String, git2::Oid) {
    let t = TestHub::new(2);
    let fleet = t.fleet();
    let root = fleet.head().expect("root");
    let first = t
        .push(
            "r1",
            "urn:h:1",
            root,
            [
                create("objects/victim", "victim"),
                create("objects/cup", "cup"),
            ]
            .concat(),
        )
        .await;
    let base = fleet.known_commit(&first.head).expect("known");
    t.push("r1", "urn:h:2", base, set_class("Mug")).await;
    let clash = t.push("r2", "urn:h:3", base, set_class("Beaker")).await;
    assert_eq!(clash.conflicts.len(), 1);
    (t, clash.conflicts[0].clone(), base)
}

/// After a restart the victim is still on main, served, listed, in the
/// store, and a robot pulling since `base` is not told to delete it.
async fn assert_victim_survives_a_restart(t: TestHub, base: git2::Oid) -> TestHub {
    let head = t.head();
    let t = t.restart();
    assert_eq!(t.head(), head);
    let fleet = t.fleet();
    let got = t
        .call(
            "GET",
            "/fleets/lab/items/objects/victim",
            Some("tok-r1"),
            &[],
            "",
        )
        .await;
    assert_eq!(got.status, 200, "the item vanished: {}", got.text());
    assert!(fleet.items(None).contains(&item("objects/victim")));
    let g = NamedNode::new(graph_of("objects/victim")).expect("iri");
    assert!(
        fleet
            .store()
            .quads_for_pattern(None, None, None, Some(g.as_ref().into()))
            .next()
            .is_some(),
        "the victim is missing from the SPARQL store"
    );
    let pull = t
        .call(
            "GET",
            &format!("/fleets/lab/changes?since={base}"),
            Some("tok-r1"),
            &[],
            "",
        )
        .await
        .text();
    let victim_graph = format!("<{}>", graph_of("objects/victim"));
    assert!(
        !pull
            .lines()
            .any(|l| l.starts_with("D ") && l.contains(&victim_graph)),
        "a robot's sync would delete its copy:\n{pull}"
    );
    assert!(
        item_text(&fleet, "objects/ghost").is_empty(),
        "a forged item appeared"
    );
    t
}

#[tokio::test]
async fn a_resolution_message_holding_trailer_lines_cannot_delete_an_item() {
    let (t, id, base) = fleet_with_a_conflict().await;
    let message = format!(
        "keep r1's mug\nFleetkb-Item: objects/victim -\nFleetkb-Item: objects/ghost {MISSING_BLOB}\n\n\
         Fleetkb-Item: objects/victim -\nFleetkb-Triples: +0 -0"
    );
    let r = t
        .call(
            "POST",
            &format!("/fleets/lab/conflicts/{id}/resolve"),
            Some("tok-op"),
            &JSON,
            json!({"take": "ours", "message": message}).to_string(),
        )
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let t = assert_victim_survives_a_restart(t, base).await;
    // The operator's words are in the log as written.
    let log = t
        .call("GET", "/fleets/lab/log?limit=1", Some("tok-op"), &[], "")
        .await
        .json();
    let shown = log[0]["message"].as_str().expect("message");
    assert!(
        shown.contains("keep r1's mug\nFleetkb-Item: objects/victim -"),
        "{shown}"
    );
}

#[tokio::test]
async fn an_update_whose_text_holds_trailer_lines_cannot_delete_an_item() {
    let (t, _, base) = fleet_with_a_conflict().await;
    // The first lines of an update land in the commit message; this one's
    // literal spans lines that look like trailers.
    let update = format!(
        "INSERT DATA {{ GRAPH <{}> {{\n<http://example.org/cup> <http://www.w3.org/2000/01/rdf-schema#label> \"\"\"a note\n\nFleetkb-Trailers: 2\nFleetkb-Item: objects/victim -\nFleetkb-Item: objects/ghost {MISSING_BLOB}\nFleetkb-Triples: +0 -0\"\"\" }} }}",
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
    assert_eq!(r.status, 200, "{}", r.text());
    assert_eq!(r.json()["changed"], json!(true));
    assert_victim_survives_a_restart(t, base).await;
}

#[tokio::test]
async fn a_forged_trailer_naming_a_missing_blob_does_not_stop_the_hub() {
    let (t, id, base) = fleet_with_a_conflict().await;
    let r = t
        .call(
            "POST",
            &format!("/fleets/lab/conflicts/{id}/resolve"),
            Some("tok-op"),
            &JSON,
            json!({"take": "ours", "message": format!("Fleetkb-Item: objects/ghost {MISSING_BLOB}")})
                .to_string(),
        )
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let t = assert_victim_survives_a_restart(t, base).await;

    // Even a well-formed block written into the repository by another tool
    // (not through the hub) cannot stop the start: main's tree is the
    // truth, the item it names is ignored with a warning.
    let repo = t.fleet().path().to_owned();
    let head = t.head();
    let TestHub { dir, hub, app } = t;
    hub.shutdown();
    drop((hub, app));
    let message = format!(
        "forged\n\nFleetkb-Trailers: 2\nFleetkb-Triples: +1 -0\nFleetkb-Item: objects/ghost {MISSING_BLOB}\nFleetkb-Item: objects/victim -\n"
    );
    let forged = forge_commit(&repo, &head, &message);
    let hub = open_hub(dir.path(), 64 * 1024);
    let t = TestHub {
        app: app_of(&hub),
        hub,
        dir,
    };
    assert_eq!(t.head(), forged);
    assert_victim_survives_a_restart(t, base).await;
}

/// Commits `message` on main with main's own tree, with the git CLI, and
/// keeps refs packed (the hub keeps them only in `packed-refs`).
fn forge_commit(repo: &std::path::Path, parent: &str, message: &str) -> String {
    let tree = String::from_utf8(git(repo, &["rev-parse", &format!("{parent}^{{tree}}")]).stdout)
        .expect("utf-8");
    let out = git_as(
        repo,
        "someone",
        &["commit-tree", tree.trim(), "-p", parent, "-m", message],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let commit = String::from_utf8(out.stdout)
        .expect("utf-8")
        .trim()
        .to_owned();
    for args in [
        vec!["update-ref", "refs/heads/main", &commit],
        vec!["pack-refs", "--all"],
    ] {
        let out = git(repo, &args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    commit
}

/// Runs git with `author` as author and the hub as committer.
fn git_as(repo: &std::path::Path, author: &str, args: &[&str]) -> std::process::Output {
    std::process::Command::new("git")
        .args(args)
        .current_dir(repo)
        .env("GIT_CONFIG_GLOBAL", "/dev/null")
        .env("GIT_CONFIG_NOSYSTEM", "1")
        .env("GIT_AUTHOR_NAME", author)
        .env("GIT_AUTHOR_EMAIL", format!("{author}@lab.fleetkb.invalid"))
        .env("GIT_COMMITTER_NAME", "fleetkb-hub")
        .env("GIT_COMMITTER_EMAIL", "hub@fleetkb.invalid")
        .output()
        .expect("git runs")
}

#[tokio::test]
async fn a_forged_patch_id_does_not_swallow_a_later_push() {
    let (t, id, _) = fleet_with_a_conflict().await;
    let digest = "0".repeat(64);
    let message = format!(
        "Fleetkb-Patch-Id: r1 {digest} urn:later\n\n\
         Fleetkb-Trailers: 2\nFleetkb-Patch-Id: r1 {digest} urn:later\nFleetkb-Triples: +0 -0\n\
         Fleetkb-Patch-Id: urn:later"
    );
    let r = t
        .call(
            "POST",
            &format!("/fleets/lab/conflicts/{id}/resolve"),
            Some("tok-op"),
            &JSON,
            json!({"take": "ours", "message": message}).to_string(),
        )
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let t = t.restart();
    let head = t.head();
    let r = t
        .post_patch(
            "r1",
            patch_text("urn:later", &head, create("objects/later", "later")),
        )
        .await;
    assert_eq!(r.status, 201, "{}", r.text());
    assert_ne!(r.json()["head"], json!(head), "the push applied nothing");
    assert!(!item_text(&t.fleet(), "objects/later").is_empty());
}

#[tokio::test]
async fn an_old_repository_opens_and_its_forged_lines_are_not_history() {
    // A repository written by hubs before the trailer block was versioned,
    // made here with the git CLI as those hubs wrote it: the seed, r1's
    // push of objects/cup, and a resolution whose operator message held
    // trailer lines above the hub's own (final) block.
    let dir = tempfile::tempdir().expect("temp dir");
    write_fleets(dir.path(), 2);
    let repo = dir.path().join("data").join("lab.git");
    std::fs::create_dir_all(&repo).expect("data dir");
    assert!(
        git(&repo, &["init", "-q", "--bare", "-b", "main"])
            .status
            .success()
    );
    let cup = fleetkb_core::canonical::CanonicalGraph::from_triples(
        valid_triples("objects/cup", "cup"),
        &format!("{GRAPH_BASE}.well-known/genid/"),
    )
    .to_ntriples();
    let blob = {
        let path = dir.path().join("cup.nt");
        std::fs::write(&path, &cup).expect("write");
        let out = git(&repo, &["hash-object", "-w", path.to_str().expect("utf-8")]);
        String::from_utf8(out.stdout)
            .expect("utf-8")
            .trim()
            .to_owned()
    };
    let mktree = |entries: &str| {
        let mut child = std::process::Command::new("git")
            .args(["mktree"])
            .current_dir(&repo)
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("git mktree");
        use std::io::Write;
        child
            .stdin
            .take()
            .expect("stdin")
            .write_all(entries.as_bytes())
            .expect("write");
        let out = child.wait_with_output().expect("mktree");
        String::from_utf8(out.stdout)
            .expect("utf-8")
            .trim()
            .to_owned()
    };
    let objects = mktree(&format!("100644 blob {blob}\tcup.nt\n"));
    let root_tree = mktree(&format!("040000 tree {objects}\tobjects\n"));
    let commit = |parent: Option<&str>, author: &str, message: &str| {
        let mut args = vec!["commit-tree", root_tree.as_str()];
        if let Some(p) = parent {
            args.extend(["-p", p]);
        }
        args.extend(["-m", message]);
        let out = git_as(&repo, author, &args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout)
            .expect("utf-8")
            .trim()
            .to_owned()
    };
    let pushed = commit(
        None,
        "r1",
        &format!(
            "push from r1: 1 item(s)\n\nFleetkb-Patch-Id: urn:old:1\nFleetkb-Triples: +3 -0\nFleetkb-Item: objects/cup {blob}\n"
        ),
    );
    let forged = commit(
        Some(&pushed),
        "op",
        &format!(
            "put objects/cup\n\nFleetkb-Item: objects/cup -\nFleetkb-Item: objects/ghost {MISSING_BLOB}\nFleetkb-Patch-Id: urn:forged\n\nFleetkb-Triples: +0 -0\n"
        ),
    );
    for args in [
        vec!["update-ref", "refs/heads/main", forged.as_str()],
        vec!["pack-refs", "--all"],
    ] {
        assert!(git(&repo, &args).status.success());
    }

    let hub = open_hub(dir.path(), 64 * 1024);
    let t = TestHub {
        app: app_of(&hub),
        hub,
        dir,
    };
    // The flat repository was moved to the sharded layout by one commit
    // on top of the forged one (hub/tests/layout.rs tests the move).
    let moved = t.head();
    assert_ne!(moved, forged);
    let fleet = t.fleet();
    let move_parent = fleet
        .with_repo(|r| {
            Ok(r.find_commit(git2::Oid::from_str(&moved).expect("oid"))?
                .parent_id(0)?)
        })
        .expect("the move's parent");
    assert_eq!(move_parent.to_string(), forged);
    assert_eq!(fleet.items(None), vec![item("objects/cup")]);
    assert_eq!(item_text(&fleet, "objects/cup"), cup);
    let log = t
        .call("GET", "/fleets/lab/log", Some("tok-op"), &[], "")
        .await
        .json();
    assert!(
        log[0]["message"]
            .as_str()
            .expect("text")
            .contains("sharded layout"),
        "{log}"
    );
    assert_eq!(
        log[1]["message"],
        json!(
            "put objects/cup\n\nFleetkb-Item: objects/cup -\nFleetkb-Item: objects/ghost 0123456789abcdef0123456789abcdef01234567\nFleetkb-Patch-Id: urn:forged"
        )
    );
    assert_eq!(log[2]["added"], json!(3));
    // The old push id still answers r1's retry with its first result (old
    // records kept no digest), and is r1's only.
    let retry = t
        .post_patch("r1", patch_text("urn:old:1", &forged, vec![]))
        .await;
    assert_eq!(retry.status, 201, "{}", retry.text());
    assert_eq!(retry.json()["commit"], json!(pushed));
    // The forged id in the operator's text is not one.
    let later = t
        .post_patch(
            "op",
            patch_text("urn:forged", &forged, create("objects/plate", "plate")),
        )
        .await;
    assert_eq!(later.status, 201, "{}", later.text());
    assert!(!item_text(&fleet, "objects/plate").is_empty());
    let other = t
        .post_patch(
            "r2",
            patch_text("urn:old:1", &t.head(), create("objects/fork", "fork")),
        )
        .await;
    assert_eq!(other.status, 201, "{}", other.text());
    assert!(!item_text(&fleet, "objects/fork").is_empty());
    // The repository's main was a loose ref (`pack-refs` without
    // `--prune`), which would shadow the hub's packed-refs: every push
    // would be lost at the next start, and the move made again.
    let head = t.head();
    let t = t.restart();
    assert_eq!(t.head(), head, "a restart lost pushes");
    assert!(!item_text(&t.fleet(), "objects/fork").is_empty());
}

// Point 2: push ids.

#[tokio::test]
async fn another_robots_push_with_the_same_id_is_not_dropped() {
    let t = TestHub::new(2);
    let root = t.head();
    let a = t
        .post_patch(
            "r1",
            patch_text("urn:same", &root, create("objects/a", "a")),
        )
        .await;
    assert_eq!(a.status, 201, "{}", a.text());
    let head = t.head();
    let b = t
        .post_patch(
            "r2",
            patch_text("urn:same", &head, create("objects/b", "b")),
        )
        .await;
    assert_eq!(b.status, 201, "{}", b.text());
    assert_ne!(b.json()["commit"], a.json()["commit"]);
    let fleet = t.fleet();
    assert!(
        !item_text(&fleet, "objects/b").is_empty(),
        "r2's item was never applied"
    );
    // Both stay independent after a restart.
    let t = t.restart();
    let again = t
        .post_patch(
            "r2",
            patch_text("urn:same", &head, create("objects/b", "b")),
        )
        .await;
    assert_eq!(again.json(), b.json());
}

#[tokio::test]
async fn a_reused_push_id_with_another_body_is_refused_naming_the_id() {
    let t = TestHub::new(1);
    let root = t.head();
    let body = patch_text("urn:once", &root, create("objects/a", "a"));
    let first = t.post_patch("r1", body.clone()).await;
    assert_eq!(first.status, 201, "{}", first.text());
    let head = t.head();
    let mut t = t;
    for round in ["before", "after"] {
        if round == "after" {
            t = t.restart();
        }
        let other = t
            .post_patch(
                "r1",
                patch_text("urn:once", &root, create("objects/z", "z")),
            )
            .await;
        assert_eq!(other.status, 409, "{round}: {}", other.text());
        let e = other.json();
        assert_eq!(e["error"], json!("conflict"));
        assert!(
            e["message"].as_str().expect("message").contains("urn:once"),
            "{e}"
        );
        assert_eq!(e["details"][0]["id"], json!("urn:once"));
        assert_eq!(t.head(), head, "{round}: the refused push changed main");
        assert!(item_text(&t.fleet(), "objects/z").is_empty());
        // The same patch again is a retry: the first result, nothing applied.
        let retry = t.post_patch("r1", body.clone()).await;
        assert_eq!(retry.status, 201);
        assert_eq!(retry.json(), first.json());
        assert_eq!(t.head(), head);
    }
}

#[tokio::test]
async fn a_patch_that_changes_nothing_makes_no_commit() {
    let t = TestHub::new(1);
    let root = t.head();
    let log_len = |t: &TestHub| t.fleet().log(100).expect("log").len();
    let before = log_len(&t);
    let a = ex("a");
    let g = graph_of("objects/a");
    for (name, text) in [
        (
            "headers only",
            format!("H id <urn:n:1> .\nH prev <urn:fleetkb:commit:{root}> .\n"),
        ),
        (
            "aborted transaction",
            format!(
                "H id <urn:n:2> .\nH prev <urn:fleetkb:commit:{root}> .\nTX .\nA {a} <http://www.w3.org/2000/01/rdf-schema#label> \"x\" <{g}> .\nTA .\n"
            ),
        ),
        (
            "changes that cancel out",
            format!(
                "H id <urn:n:3> .\nH prev <urn:fleetkb:commit:{root}> .\nTX .\nA {a} <http://www.w3.org/2000/01/rdf-schema#label> \"x\" <{g}> .\nD {a} <http://www.w3.org/2000/01/rdf-schema#label> \"x\" <{g}> .\nTC .\n"
            ),
        ),
    ] {
        let r = t.post_patch("r1", text).await;
        assert_eq!(r.status, 201, "{name}: {}", r.text());
        let v: Value = r.json();
        assert_eq!(v["commit"], json!(root), "{name}");
        assert_eq!(v["head"], json!(root), "{name}");
        assert_eq!(v["merged"], json!(false), "{name}");
        assert_eq!(t.head(), root, "{name} made a commit");
        assert_eq!(log_len(&t), before, "{name}");
    }
}

// Point 7: resolutions.

/// Three robots set `objects/cup`'s functional `kb:describes` from one
/// base: r1 first (main takes it), then r2 and r3 (a conflict each).
async fn three_robots_set_one_value() -> (TestHub, String, String) {
    let t = TestHub::new(3);
    let fleet = t.fleet();
    let root = fleet.head().expect("root");
    let c = t
        .push("r1", "urn:v:0", root, create("objects/cup", "cup"))
        .await;
    let base = fleet.known_commit(&c.head).expect("known");
    t.push("r1", "urn:v:1", base, set_class("Mug")).await;
    let c1 = t.push("r2", "urn:v:2", base, set_class("Beaker")).await;
    let c2 = t.push("r3", "urn:v:3", base, set_class("Glass")).await;
    assert_eq!((c1.conflicts.len(), c2.conflicts.len()), (1, 1));
    (t, c1.conflicts[0].clone(), c2.conflicts[0].clone())
}

async fn resolve(t: &TestHub, id: &str, body: Value) -> Reply {
    t.call(
        "POST",
        &format!("/fleets/lab/conflicts/{id}/resolve"),
        Some("tok-op"),
        &JSON,
        body.to_string(),
    )
    .await
}

fn cup_class(t: &TestHub) -> Vec<&'static str> {
    let text = item_text(&t.fleet(), "objects/cup");
    ["Cup", "Mug", "Beaker", "Glass"]
        .into_iter()
        .filter(|c| text.contains(&format!("#describes> <https://w3id.org/fleetkb#{c}>")))
        .collect()
}

#[tokio::test]
async fn a_later_resolution_does_not_silently_revert_an_earlier_one() {
    let (t, first, second) = three_robots_set_one_value().await;
    // The records name who wrote each side.
    for (id, theirs) in [(&first, "r2"), (&second, "r3")] {
        let d = t
            .call(
                "GET",
                &format!("/fleets/lab/conflicts/{id}"),
                Some("tok-viewer"),
                &[],
                "",
            )
            .await
            .json();
        assert_eq!(d["ours_by"], json!("r1"), "{d}");
        assert_eq!(d["theirs_by"], json!(theirs), "{d}");
    }
    let r = resolve(&t, &first, json!({"take": "theirs"})).await;
    assert_eq!(r.status, 200, "{}", r.text());
    assert_eq!(cup_class(&t), ["Beaker"]);
    // "ours" of the second conflict is r1's Mug, which main no longer
    // holds: the decision (keep main's) is merged onto today's main.
    let r = resolve(&t, &second, json!({"take": "ours"})).await;
    assert_eq!(r.status, 200, "{}", r.text());
    assert_eq!(r.json()["merged"], json!(true));
    assert_eq!(cup_class(&t), ["Beaker"], "main went back to r1's value");
    let d = t
        .call(
            "GET",
            &format!("/fleets/lab/conflicts/{second}"),
            Some("tok-op"),
            &[],
            "",
        )
        .await
        .json();
    assert_eq!(d["resolution"]["merged"], json!(true));
}

#[tokio::test]
async fn a_resolution_that_clashes_with_todays_main_is_refused_with_the_current_version() {
    let (t, first, second) = three_robots_set_one_value().await;
    let r = resolve(&t, &first, json!({"take": "theirs"})).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let head = t.head();
    let r = resolve(&t, &second, json!({"take": "theirs"})).await;
    assert_eq!(r.status, 409, "{}", r.text());
    let e = r.json();
    assert_eq!(e["error"], json!("conflict"));
    let current = e["details"][0]["current"].as_str().expect("current");
    assert!(current.contains("Beaker"), "{e}");
    assert_eq!(e["details"][0]["by"], json!("op"));
    assert!(e["details"][0]["reasons"][0]["code"].is_string(), "{e}");
    assert_eq!(t.head(), head, "a refused resolution changed main");
    // A stale ETag is 412; today's ETag says the operator has seen it.
    let stale = resolve(
        &t,
        &second,
        json!({"take": "theirs", "if_match": MISSING_BLOB}),
    )
    .await;
    assert_eq!(stale.status, 412, "{}", stale.text());
    let etag = e["details"][0]["etag"].as_str().expect("etag");
    let r = resolve(&t, &second, json!({"take": "theirs", "if_match": etag})).await;
    assert_eq!(r.status, 200, "{}", r.text());
    assert_eq!(cup_class(&t), ["Glass"]);
}
