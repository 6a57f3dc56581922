//! SIGKILL while the writer flushes batches and repacks (a low threshold, so
//! repacks are frequent): after every kill the repository is `git fsck
//! --full` clean, every object of main's and the robots' history is
//! readable, and main holds the last batch the writer acknowledged.
//!
//! The writer is this test binary run again as a child (the test below,
//! with `FLEETKB_REPACK_CHILD` naming the repository); without that
//! variable the child test does nothing.

use fleetkb_hub::repo::{self, Author, MAIN_REF, RepoWriter, robot_ref};
use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;

const CHILD_ENV: &str = "FLEETKB_REPACK_CHILD";

/// The child: flushes small batches forever, repacking above 6 packs, and
/// prints main's commit after each flush returns (it is durable then).
#[test]
fn repack_crash_child() {
    let Some(path) = std::env::var_os(CHILD_ENV) else {
        return;
    };
    let path = std::path::PathBuf::from(path);
    let (r, _) = repo::open_or_init(&path).expect("repository");
    let mut w = RepoWriter::new(&r).expect("writer");
    let mut refs = repo::read_refs(&r).expect("refs");
    let mut head = refs.get(MAIN_REF).copied();
    let mut tree = match head {
        Some(h) => r.find_commit(h).expect("head").tree_id(),
        None => w.empty_tree().expect("empty tree"),
    };
    let author = Author {
        name: "r1".into(),
        email: "r1@x.invalid".into(),
        time: 1_700_000_000,
    };
    let start = std::process::id() as usize * 1000;
    for n in start.. {
        let blob = w
            .blob(format!("<http://x/{n}> <http://x/p> \"{n}\" .\n").as_bytes())
            .expect("blob");
        let shared = w
            .blob(format!("shared {}\n", n % 4).as_bytes())
            .expect("blob");
        tree = w
            .update_tree(
                tree,
                &[
                    (format!("experiences/e-{}.nt", n % 300), Some(blob)),
                    (format!("actions/a-{}.nt", n % 5), Some(shared)),
                ],
            )
            .expect("tree");
        let parents: Vec<_> = head.into_iter().collect();
        let c = w
            .commit(tree, &parents, &author, &format!("c{n}\n"))
            .expect("commit");
        head = Some(c);
        refs.insert(MAIN_REF.to_owned(), c);
        refs.insert(robot_ref(&format!("r{}", n % 3)), c);
        w.flush(&refs).expect("flush");
        println!("acked {c}");
        w.repack_if_needed(6).expect("repack");
    }
}

fn next(seed: &mut u64) -> u64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    *seed >> 33
}

fn git_ok(dir: &Path, args: &[&str]) {
    let Ok(out) = std::process::Command::new("git")
        .args(args)
        .env("GIT_CONFIG_GLOBAL", "/dev/null")
        .env("GIT_CONFIG_NOSYSTEM", "1")
        .current_dir(dir)
        .output()
    else {
        return;
    };
    assert!(
        out.status.success(),
        "git {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn sigkill_during_repacks_leaves_a_valid_repository_and_every_acked_batch() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("f.git");
    let exe = std::env::current_exe().expect("test binary");
    let mut seed = 7u64;
    let mut last_acked: Option<git2::Oid> = None;
    for round in 0..8 {
        let mut child = std::process::Command::new(&exe)
            .args([
                "--exact",
                "repack_crash_child",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(CHILD_ENV, &path)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("child starts");
        let acked: Arc<Mutex<Vec<git2::Oid>>> = Arc::default();
        let out = child.stdout.take().expect("stdout");
        let reader = {
            let acked = Arc::clone(&acked);
            std::thread::spawn(move || {
                for line in std::io::BufReader::new(out).lines() {
                    let Ok(line) = line else { break };
                    if let Some(id) = line.strip_prefix("acked ") {
                        let id = git2::Oid::from_str(id.trim()).expect("commit id");
                        acked.lock().expect("acked").push(id);
                    }
                }
            })
        };
        // Let it write at least a few batches (and so repack), then kill.
        let wait = Duration::from_millis(150 + next(&mut seed) % 400);
        std::thread::sleep(wait);
        child.kill().expect("SIGKILL");
        child.wait().expect("reaped");
        reader.join().expect("reader");
        let acked = acked.lock().expect("acked").clone();
        if let Some(a) = acked.last() {
            last_acked = Some(*a);
        }
        let r = repo::open(&path).expect("repository opens after a kill");
        let refs: BTreeMap<String, git2::Oid> = repo::read_refs(&r).expect("refs");
        let main = refs.get(MAIN_REF).copied();
        if let Some(a) = last_acked {
            let main = main.expect("main exists once a batch was acked");
            assert!(
                main == a || r.graph_descendant_of(main, a).expect("graph"),
                "round {round}: main {main} lost acked {a}"
            );
        }
        // Every commit, tree and blob of every ref's history reads back.
        let tips: Vec<git2::Oid> = refs.values().copied().collect();
        let odb = r.odb().expect("odb");
        for c in repo::history(&r, &tips).expect("history") {
            let tree = r.find_tree(c.tree).expect("tree");
            tree.walk(git2::TreeWalkMode::PreOrder, |_, e| {
                odb.read(e.id()).expect("entry readable");
                git2::TreeWalkResult::Ok
            })
            .expect("walk");
        }
        git_ok(&path, &["fsck", "--full", "--strict", "--no-dangling"]);
        let packs = std::fs::read_dir(path.join("objects/pack"))
            .expect("pack folder")
            .filter_map(Result::ok)
            .filter(|e| e.file_name().to_string_lossy().ends_with(".idx"))
            .count();
        assert!(packs <= 40, "round {round}: {packs} packs");
    }
    assert!(last_acked.is_some(), "the child never acknowledged a batch");
}
