//! Store snapshots (`hub/src/snapshot.rs`) are a cache, never a source:
//! a restart loads the snapshot its shutdown saved and answers exactly as
//! a rebuild from git does; a snapshot behind main is brought up to date
//! from git; a corrupt one, or one of a commit that is not main's (or
//! not the one it claims), is never used.

mod common;

use common::{TestHub, create, open_hub, whole};
use fleetkb_core::patch::Op;
use fleetkb_hub::fleet::Fleet;
use fleetkb_hub::snapshot;
use git2::Oid;
use std::collections::BTreeSet;
use std::path::Path;
use std::time::Duration;

/// Every quad of the store (item graphs and the inferred graph, once the
/// inference thread has caught up), as N-Quads lines.
fn answers(fleet: &Fleet) -> BTreeSet<String> {
    assert!(fleet.wait_inferred(Duration::from_secs(60)), "inferred");
    fleet
        .store()
        .iter()
        .map(|q| q.expect("quad").to_string())
        .collect()
}

/// Five items pushed by r1, then one edited and one deleted.
async fn pushed_hub() -> TestHub {
    let t = TestHub::new(1);
    let mut head = t.fleet().head().expect("root");
    for n in 0..5 {
        let out = t
            .push(
                "r1",
                &format!("urn:p:{n}"),
                head,
                create(&format!("experiences/e{n}"), &format!("e{n}")),
            )
            .await;
        head = Oid::from_str(&out.head).expect("oid");
    }
    let mut changes = whole(Op::Delete, "experiences/e1", "e1");
    changes.push(common::add("experiences/e2", "e2", "edited"));
    t.push("r1", "urn:p:edit", head, changes).await;
    t
}

/// Shuts the hub down (which saves a snapshot at main), lets `tamper`
/// change the fleet's repository folder, and opens the hub again.
fn reopen(t: TestHub, tamper: impl FnOnce(&Path)) -> TestHub {
    t.hub.shutdown();
    let TestHub { dir, hub, app } = t;
    drop(app);
    drop(hub);
    tamper(&dir.path().join("data/lab.git"));
    let hub = open_hub(dir.path(), 64 * 1024);
    let app = common::app_of(&hub);
    TestHub { dir, hub, app }
}

fn only_snapshot(repo: &Path) -> std::path::PathBuf {
    let present = snapshot::present(repo);
    assert_eq!(present.len(), 1, "one snapshot: {present:?}");
    present[0].1.clone()
}

/// What a rebuild from git answers: the snapshots removed first.
fn rebuilt(t: TestHub) -> (TestHub, BTreeSet<String>) {
    let t = reopen(t, |repo| {
        std::fs::remove_dir_all(snapshot::folder(repo)).expect("remove snapshots")
    });
    assert_eq!(t.fleet().restored.snapshot, None);
    let a = answers(&t.fleet());
    (t, a)
}

#[tokio::test]
async fn a_restart_after_pushes_loads_the_snapshot_and_answers_as_a_rebuild_from_git() {
    let t = pushed_hub().await;
    let before = answers(&t.fleet());
    let head = t.fleet().head();
    let t = reopen(t, |_| {});
    let fleet = t.fleet();
    assert_eq!(fleet.restored.snapshot, head, "loaded from the snapshot");
    assert_eq!(fleet.restored.from_git, 0, "nothing read from git");
    assert_eq!(answers(&fleet), before);
    drop(fleet);
    let (_, from_git) = rebuilt(t);
    assert_eq!(from_git, before);
}

#[tokio::test]
async fn a_snapshot_behind_main_is_brought_up_to_date_from_git() {
    let t = pushed_hub().await;
    // A snapshot at the current head, kept aside.
    let t = reopen(t, |_| {});
    let old_head = t.fleet().head().expect("head");
    let kept = std::fs::read(only_snapshot(&t.dir.path().join("data/lab.git"))).expect("read");
    let mut changes = whole(Op::Delete, "experiences/e3", "e3");
    changes.extend(create("experiences/late", "late"));
    changes.push(common::add("experiences/e0", "e0", "edited later"));
    t.push("r1", "urn:p:late", old_head, changes).await;
    let now = answers(&t.fleet());
    // Main moved on; only the old snapshot is there at the next start.
    let t = reopen(t, |repo| {
        std::fs::remove_dir_all(snapshot::folder(repo)).expect("remove");
        std::fs::create_dir_all(snapshot::folder(repo)).expect("folder");
        std::fs::write(
            snapshot::folder(repo).join(format!("store-{old_head}.bin")),
            &kept,
        )
        .expect("write");
    });
    let fleet = t.fleet();
    assert_eq!(fleet.restored.snapshot, Some(old_head));
    assert_eq!(fleet.restored.from_git, 3, "the three items changed since");
    assert_eq!(answers(&fleet), now);
    drop(fleet);
    let (_, from_git) = rebuilt(t);
    assert_eq!(from_git, now);
}

/// A tampering of the saved snapshot, given the repository folder, the
/// snapshot file and main's first commit.
type Tamper = fn(&Path, &Path, Oid);

#[tokio::test]
async fn a_corrupt_or_foreign_snapshot_is_never_used_and_the_store_is_rebuilt_from_git() {
    let cases: &[(&str, Tamper)] = &[
        ("a flipped byte", |_, file, _| {
            let mut b = std::fs::read(file).expect("read");
            let i = b.len() / 2;
            b[i] ^= 0x40;
            std::fs::write(file, b).expect("write");
        }),
        ("truncated", |_, file, _| {
            let b = std::fs::read(file).expect("read");
            std::fs::write(file, &b[..b.len() - 100]).expect("write");
        }),
        ("empty", |_, file, _| {
            std::fs::write(file, b"").expect("write");
        }),
        (
            "named after a commit not in the repository",
            |repo, file, _| {
                let other = snapshot::folder(repo).join(format!("store-{}.bin", "ab".repeat(20)));
                std::fs::rename(file, other).expect("rename");
            },
        ),
        (
            "an older main commit's name on main's snapshot",
            |repo, file, root| {
                let other = snapshot::folder(repo).join(format!("store-{root}.bin"));
                std::fs::rename(file, other).expect("rename");
            },
        ),
    ];
    for (what, tamper) in cases {
        let t = pushed_hub().await;
        let (t, expected) = rebuilt(t);
        let root = t.fleet().index().main[0].id;
        let t = reopen(t, |repo| tamper(repo, &only_snapshot(repo), root));
        let fleet = t.fleet();
        assert_eq!(
            fleet.restored.snapshot, None,
            "{what}: the snapshot was used"
        );
        assert_eq!(answers(&fleet), expected, "{what}: answers differ");
    }
}
