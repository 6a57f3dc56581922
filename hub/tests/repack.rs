//! A fleet taking pushes one batch at a time folds its packs: the pack count
//! stays bounded, reads through the fleet (pooled reader handles) never fail
//! while the writer repacks, and afterwards every acknowledged item is
//! there, `git fsck --full` is clean and `git clone` works, before and after
//! a restart.

mod common;

use common::*;
use fleetkb_hub::repo::REPACK_THRESHOLD;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

fn pack_count(repo: &std::path::Path) -> usize {
    std::fs::read_dir(repo.join("objects/pack"))
        .expect("pack folder")
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().ends_with(".idx"))
        .count()
}

fn assert_git(dir: &std::path::Path, args: &[&str]) {
    let out = git(dir, args);
    assert!(
        out.status.success(),
        "git {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_hundred_pushes_keep_packs_bounded_and_reads_never_fail() {
    const PUSHES: usize = 200;
    let t = TestHub::new(1);
    let fleet = t.fleet();
    let path = fleet.path().to_owned();
    // Acknowledged writes: (item path, commit it was made in, its text).
    let acked: Arc<Mutex<Vec<(String, git2::Oid)>>> = Arc::default();
    let stop = Arc::new(AtomicBool::new(false));
    let mut readers = Vec::new();
    for r in 0..2 {
        let (fleet, acked, stop) = (fleet.clone(), Arc::clone(&acked), Arc::clone(&stop));
        readers.push(std::thread::spawn(move || {
            let mut reads = 0usize;
            let mut k = r;
            while !stop.load(Ordering::Acquire) {
                let pick = {
                    let a = acked.lock().expect("acked");
                    (!a.is_empty()).then(|| a[k % a.len()].clone())
                };
                let Some((path, commit)) = pick else {
                    std::thread::yield_now();
                    continue;
                };
                // At main and at the commit that made it (an older pack).
                fleet
                    .item(&item(&path), None)
                    .unwrap_or_else(|e| panic!("read {path} at main: {e:?}"));
                fleet
                    .item(&item(&path), Some(commit))
                    .unwrap_or_else(|e| panic!("read {path} at {commit}: {e:?}"));
                reads += 2;
                k += 13;
            }
            reads
        }));
    }
    let mut prev = fleet.head().expect("root");
    let mut max_packs = 0;
    for n in 0..PUSHES {
        let path = format!("experiences/e-{n}");
        let out = t
            .push(
                "r1",
                &format!("urn:repack:{n}"),
                prev,
                [create(&path, &path), vec![add(&path, &path, "x")]].concat(),
            )
            .await;
        prev = fleet.known_commit(&out.head).expect("head known");
        acked.lock().expect("acked").push((path, prev));
        max_packs = max_packs.max(pack_count(fleet.path()));
    }
    stop.store(true, Ordering::Release);
    for r in readers {
        assert!(r.join().expect("a reader never fails") > 0);
    }
    // The fold runs beside the writer, which keeps adding packs meanwhile
    // and waits for it only above twice the threshold.
    assert!(
        max_packs <= 2 * REPACK_THRESHOLD + 1,
        "{max_packs} packs after {PUSHES} single-push batches"
    );
    // The fold runs on a thread of its own and removes the packs it folded;
    // fsck lists the packs, then opens each index, so it looks at a quiet
    // repository: the writers stopped, each after waiting for its fold.
    t.hub.shutdown();
    assert_git(&path, &["fsck", "--full", "--strict"]);
    let clone = t.dir.path().join("clone.git");
    assert_git(
        t.dir.path(),
        &[
            "clone",
            "--quiet",
            "--bare",
            "--no-local",
            path.to_str().expect("utf-8 path"),
            clone.to_str().expect("utf-8 path"),
        ],
    );
    assert_git(&clone, &["fsck", "--full", "--strict"]);
    let expected: Vec<(String, String)> = (0..PUSHES)
        .map(|n| {
            let p = format!("experiences/e-{n}");
            let text = item_text(&fleet, &p);
            assert!(text.contains("\"x\""), "{p}: {text}");
            (p, text)
        })
        .collect();
    let head = t.head();
    drop(fleet);
    let t = t.restart();
    assert_eq!(t.head(), head);
    let fleet = t.fleet();
    for (p, text) in &expected {
        assert_eq!(&item_text(&fleet, p), text, "{p} after restart");
    }
}
