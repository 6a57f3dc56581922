//! Issue 18: a fleet repository written with the earlier flat layout
//! (`{kind}/{id}.nt`) is moved to `{kind}/{shard}/{id}.nt` by one commit
//! when the hub opens it, losing no item, keeping history readable, and
//! leaving old or new (never a mix) when the hub is killed meanwhile.
//!
//! The old repository is made here with the `git` command line, as any git
//! tool could have written it (no trailers: the hub indexes it from its
//! trees). The kill test runs this binary again as a child (the test
//! `layout_child`, with `FLEETKB_LAYOUT_CHILD` naming the hub folder);
//! without that variable the child test does nothing.

mod common;

use common::*;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemKind, ItemRef, RepoLayout};
use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::Duration;

const CHILD_ENV: &str = "FLEETKB_LAYOUT_CHILD";

fn git(dir: &Path, args: &[&str]) -> Output {
    Command::new("git")
        .args(args)
        .current_dir(dir)
        .env("GIT_CONFIG_GLOBAL", "/dev/null")
        .env("GIT_CONFIG_NOSYSTEM", "1")
        .env("GIT_AUTHOR_NAME", "fleetkb-hub")
        .env("GIT_AUTHOR_EMAIL", "hub@fleetkb.invalid")
        .env("GIT_COMMITTER_NAME", "fleetkb-hub")
        .env("GIT_COMMITTER_EMAIL", "hub@fleetkb.invalid")
        .env("GIT_AUTHOR_DATE", "2026-12-01T10:00:00Z")
        .env("GIT_COMMITTER_DATE", "2026-12-01T10:00:00Z")
        .output()
        .expect("git runs")
}

fn ok(dir: &Path, args: &[&str]) -> String {
    let out = git(dir, args);
    assert!(
        out.status.success(),
        "git {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Writes fleet files for `lab` under `dir` and, as `data/lab.git`, a bare
/// repository in the flat layout: a seed commit with the bundled ontology,
/// then one adding `objects` and `experiences` items (`items` of each),
/// with `refs/robots/r1` at the seed. Returns main's head.
fn flat_fleet(dir: &Path, items: usize) -> String {
    write_fleets(dir, 2);
    let work = dir.join("work");
    std::fs::create_dir_all(&work).expect("work");
    ok(&work, &["init", "-q", "-b", "main"]);
    let genid = format!("{GRAPH_BASE}.well-known/genid/");
    let put = |item: &ItemRef, graph: &CanonicalGraph| {
        let path = work.join(item.flat_repo_path());
        std::fs::create_dir_all(path.parent().expect("folder")).expect("mkdir");
        std::fs::write(path, graph.to_ntriples()).expect("write item");
    };
    for (id, graph) in fleetkb_core::ontology::Ontology::bundled().items() {
        put(&ItemRef::new(ItemKind::Ontology, id), &graph);
    }
    ok(&work, &["add", "-A"]);
    ok(&work, &["commit", "-q", "-m", "seed fleet lab"]);
    let seed = ok(&work, &["rev-parse", "HEAD"]).trim().to_owned();
    for kind in ["objects", "experiences"] {
        for n in 0..items {
            let name = format!("{kind}/i-{n}");
            let item = ItemRef::from_repo_path(&format!("{name}.nt")).expect("item");
            let graph = CanonicalGraph::from_triples(valid_triples(&name, &name), &genid);
            put(&item, &graph);
        }
    }
    ok(&work, &["add", "-A"]);
    ok(&work, &["commit", "-q", "-m", "items"]);
    let data = dir.join("data");
    std::fs::create_dir_all(&data).expect("data");
    ok(
        &data,
        &[
            "clone",
            "-q",
            "--bare",
            work.to_str().expect("utf-8"),
            "lab.git",
        ],
    );
    let bare = data.join("lab.git");
    ok(&bare, &["update-ref", "refs/robots/r1", &seed]);
    // As the hub writes refs: all of them in packed-refs.
    ok(&bare, &["pack-refs", "--all", "--prune"]);
    std::fs::remove_dir_all(&work).expect("remove work tree");
    ok(&bare, &["rev-parse", "main"]).trim().to_owned()
}

/// Main's item files by item: (layout, blob), read with the git CLI.
fn main_items(bare: &Path) -> BTreeMap<ItemRef, (RepoLayout, String)> {
    items_at(bare, "main")
}

fn blobs(items: &BTreeMap<ItemRef, (RepoLayout, String)>) -> BTreeMap<ItemRef, String> {
    items
        .iter()
        .map(|(i, (_, b))| (i.clone(), b.clone()))
        .collect()
}

#[tokio::test]
async fn a_flat_repository_is_moved_by_one_commit_and_loses_no_item() {
    let dir = tempfile::tempdir().expect("temp dir");
    let old_head = flat_fleet(dir.path(), 30);
    let bare = dir.path().join("data/lab.git");
    let before = main_items(&bare);
    assert!(before.values().all(|(l, _)| *l == RepoLayout::Flat));

    let hub = open_hub(dir.path(), 64 * 1024);
    let t = TestHub {
        app: app_of(&hub),
        hub,
        dir,
    };
    let fleet = t.fleet();
    let head = t.head();
    assert_ne!(head, old_head, "the move is a commit");
    assert_eq!(
        ok(&bare, &["rev-parse", "main^"]).trim(),
        old_head,
        "one commit on top of the old head"
    );
    let who = ok(&bare, &["log", "-1", "--format=%an <%ae>%n%s", "main"]);
    assert!(
        who.starts_with("fleetkb-hub <hub@fleetkb.invalid>"),
        "{who}"
    );
    assert!(who.contains("sharded layout"), "{who}");

    // Every item moved, with the same bytes, and nothing else.
    let after = main_items(&bare);
    assert!(
        after.values().all(|(l, _)| *l == RepoLayout::Sharded),
        "{after:?}"
    );
    assert_eq!(blobs(&after), blobs(&before));
    let diff = ok(
        &bare,
        &["diff", "--find-renames", "--name-status", "main^", "main"],
    );
    assert!(
        diff.lines().all(|l| l.starts_with("R100")),
        "only renames: {diff}"
    );
    assert!(
        git(&bare, &["fsck", "--full", "--no-dangling"])
            .status
            .success()
    );

    // The hub serves, lists and queries every item.
    assert_eq!(fleet.items(None).len(), before.len());
    for item in before.keys() {
        let (_, bytes) = fleet.item(item, None).expect("item on main");
        assert!(!bytes.is_empty());
    }
    let old = fleet.known_commit(&old_head).expect("old head is history");
    let dataset = fleet
        .tree_at(old)
        .expect("an old commit reads in its layout");
    assert_eq!(dataset.len(), before.len());

    // A robot whose base predates the move still pushes; its own commit
    // holds the item once, at its sharded path.
    let out = t
        .push(
            "r1",
            "urn:layout:1",
            old,
            vec![add("objects/i-3", "objects/i-3", "moved")],
        )
        .await;
    assert!(out.conflicts.is_empty());
    let own = items_at(&bare, &out.commit);
    let item = ItemRef::from_repo_path("objects/i-3.nt").expect("item");
    assert_eq!(own.get(&item).map(|(l, _)| *l), Some(RepoLayout::Sharded));
    let (_, bytes) = fleet.item(&item, None).expect("item");
    assert!(String::from_utf8_lossy(&bytes).contains("\"moved\""));

    // Opening again moves nothing.
    let head = t.head();
    let t = t.restart();
    assert_eq!(t.head(), head);
    let log = ok(&bare, &["log", "--format=%s", "main"]);
    assert_eq!(log.matches("sharded layout").count(), 1, "{log}");
    assert_eq!(t.fleet().items(None).len(), before.len());
}

/// The item files of a commit's tree, by the git CLI: (layout, blob).
fn items_at(bare: &Path, commit: &str) -> BTreeMap<ItemRef, (RepoLayout, String)> {
    let listing = ok(bare, &["ls-tree", "-r", commit]);
    let mut out = BTreeMap::new();
    for line in listing.lines() {
        let (meta, path) = line.split_once('\t').expect("ls-tree line");
        let blob = meta.split_whitespace().nth(2).expect("blob id").to_owned();
        if let Some((item, layout)) = ItemRef::locate_repo_path(path) {
            let before = out.insert(item.clone(), (layout, blob));
            assert!(before.is_none(), "{item} is in {commit} twice");
        }
    }
    out
}

/// The child: opens the hub on the folder (which moves the repository),
/// saying so on stdout first, then stops.
#[test]
fn layout_child() {
    let Some(dir) = std::env::var_os(CHILD_ENV) else {
        return;
    };
    println!("opening");
    let hub = open_hub(Path::new(&dir), 64 * 1024);
    hub.shutdown();
    println!("opened");
}

#[test]
fn killing_the_hub_during_the_move_leaves_old_or_new_never_a_mix() {
    let template = tempfile::tempdir().expect("temp dir");
    flat_fleet(template.path(), 1_000);
    let before = blobs(&main_items(&template.path().join("data/lab.git")));
    let mut seen = BTreeMap::<&str, usize>::new();
    // Round 0 runs the child to its end, and how long that took spreads
    // the kills of the other rounds over the first 40% of an open, where
    // the move is (it comes before the index and the store are built).
    let mut whole = Duration::ZERO;
    for round in 0..7u32 {
        let dir = tempfile::tempdir().expect("temp dir");
        let status = Command::new("cp")
            .arg("-a")
            .arg(format!("{}/.", template.path().display()))
            .arg(dir.path())
            .status()
            .expect("cp");
        assert!(status.success());
        let mut child = Command::new(std::env::current_exe().expect("test binary"))
            .args(["--exact", "layout_child", "--nocapture", "--test-threads=1"])
            .env(CHILD_ENV, dir.path())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("child");
        let stdout = child.stdout.take().expect("stdout");
        let mut lines = std::io::BufReader::new(stdout).lines();
        let ready = lines
            .by_ref()
            .any(|l| l.is_ok_and(|l| l.ends_with("opening")));
        assert!(ready, "the child never started");
        let started = std::time::Instant::now();
        if round == 0 {
            let _ = child.wait();
            whole = started.elapsed();
        } else {
            std::thread::sleep(whole * (round - 1) / 15);
            let _ = child.kill();
            let _ = child.wait();
        }
        let bare = dir.path().join("data/lab.git");
        let items = main_items(&bare);
        let flat = items
            .values()
            .filter(|(l, _)| *l == RepoLayout::Flat)
            .count();
        assert!(
            flat == 0 || flat == items.len(),
            "round {round}: {flat} of {} items flat: a mix",
            items.len()
        );
        assert_eq!(
            blobs(&items),
            before,
            "round {round}: items lost or changed"
        );
        assert!(
            git(&bare, &["fsck", "--full", "--no-dangling"])
                .status
                .success(),
            "round {round}: fsck"
        );
        *seen
            .entry(if flat == 0 { "moved" } else { "old" })
            .or_default() += 1;
        // Whatever the kill left, the next open finishes the move.
        let hub = open_hub(dir.path(), 64 * 1024);
        assert_eq!(
            hub.fleets.get("lab").expect("lab").items(None).len(),
            before.len()
        );
        hub.shutdown();
        let items = main_items(&bare);
        assert!(items.values().all(|(l, _)| *l == RepoLayout::Sharded));
        assert_eq!(blobs(&items), before);
        let log = ok(&bare, &["log", "--format=%s", "main"]);
        assert_eq!(log.matches("sharded layout").count(), 1, "{log}");
    }
    println!("open without a kill took {whole:?}; the kills left the repository: {seen:?}");
}
