//! A full disk is survived (issue 10.5), on a real, small file system: a
//! tmpfs mounted for the test (it runs as root here and in CI; where
//! mounting is refused the test says why and does nothing).
//!
//! On a full disk a push answers 507 with a JSON error and changes
//! nothing, and no temporary file stays behind; with room for pushes but
//! not for a repack, pushes go on and the repack waits instead of filling
//! the disk; once space is freed, pushes and the repack resume without a
//! restart, and every acknowledged push is there, before and after one.

mod common;

use common::*;
use fleetkb_hub::fleet::FleetError;
use fleetkb_hub::repo::REPACK_THRESHOLD;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A tmpfs of a given size, unmounted when dropped.
struct Tmpfs {
    dir: tempfile::TempDir,
}

impl Tmpfs {
    fn mount(size: &str) -> Result<Tmpfs, String> {
        let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
        let out = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir.path())
            .output()
            .map_err(|e| format!("cannot run mount: {e}"))?;
        if !out.status.success() {
            return Err(format!(
                "mount -t tmpfs was refused: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
        Ok(Tmpfs { dir })
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount")
            .arg("-l")
            .arg(self.dir.path())
            .status();
    }
}

fn free(path: &Path) -> u64 {
    let s = rustix::fs::statvfs(path).expect("statvfs");
    s.f_bavail * s.f_frsize
}

/// Fills the file system until at most `leave` bytes are free.
fn fill(path: &Path, name: &str, leave: u64) -> PathBuf {
    let file = path.join(name);
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&file)
        .expect("filler");
    let chunk = vec![0u8; 4096];
    while free(path) > leave {
        if f.write_all(&chunk).and_then(|()| f.sync_all()).is_err() {
            break;
        }
    }
    file
}

/// Files in the pack folder that are not a pack or its index, and empty
/// files of any name.
fn leftovers(repo: &Path) -> Vec<String> {
    std::fs::read_dir(repo.join("objects/pack"))
        .expect("pack folder")
        .filter_map(Result::ok)
        .filter(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            let pack = n.starts_with("pack-") && (n.ends_with(".pack") || n.ends_with(".idx"));
            !pack || e.metadata().map_or(true, |m| m.len() == 0)
        })
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .chain(
            repo.join("packed-refs.lock")
                .exists()
                .then(|| "packed-refs.lock".to_owned()),
        )
        .collect()
}

fn pack_count(repo: &Path) -> usize {
    std::fs::read_dir(repo.join("objects/pack"))
        .expect("pack folder")
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().ends_with(".idx"))
        .count()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_disk_answers_507_leaves_nothing_and_recovers_without_a_restart() {
    let fs = match Tmpfs::mount("32m") {
        Ok(fs) => fs,
        Err(reason) => {
            eprintln!("skipped: {reason}");
            return;
        }
    };
    write_fleets(fs.path(), 1);
    let hub = open_hub(fs.path(), 64 * 1024);
    let t = TestHub {
        dir: tempfile::tempdir().expect("temp dir"),
        app: app_of(&hub),
        hub,
    };
    let fleet = t.fleet();
    let repo = fleet.path().to_owned();
    let mut acked: Vec<(String, git2::Oid)> = Vec::new();
    let mut prev = fleet.head().expect("seeded");
    let mut n = 0;
    let push = |fleet: &std::sync::Arc<fleetkb_hub::fleet::Fleet>, prev: git2::Oid, n: usize| {
        let path = format!("experiences/e-{n}");
        let changes = [create(&path, &path), vec![add(&path, &path, "x")]].concat();
        let caller = t.caller("r1");
        let fleet = fleet.clone();
        async move {
            let out = fleet
                .push(&caller, format!("urn:disk:{n}"), prev, changes)
                .await;
            (path, out)
        }
    };

    // 1. The disk is full: 507 over HTTP, an error naming it in Rust, no
    // temporary file left, nothing changed.
    let filler = fill(fs.path(), "filler", 0);
    let head = fleet.head();
    let put = t
        .call(
            "PUT",
            "/fleets/lab/items/experiences/full",
            Some("tok-r1"),
            &[("content-type", "application/n-triples")],
            valid_ntriples("experiences/full", "full"),
        )
        .await;
    assert_eq!(put.status, 507, "{}", put.text());
    assert_eq!(put.json()["error"], "insufficient_storage");
    assert!(
        put.json()["message"]
            .as_str()
            .is_some_and(|m| m.contains("disk is full")),
        "{}",
        put.text()
    );
    for _ in 0..3 {
        let (_, out) = push(&fleet, prev, n).await;
        n += 1;
        assert!(
            matches!(out, Err(FleetError::DiskFull)),
            "a push on a full disk: {out:?}"
        );
    }
    assert_eq!(fleet.head(), head, "a refused write changes nothing");
    assert_eq!(leftovers(&repo), Vec::<String>::new());

    // 2. Room for pushes but not for a repack: pushes go on past the
    // threshold, the repack waits and leaves the disk as it was.
    std::fs::remove_file(&filler).expect("free the disk");
    let filler = fill(fs.path(), "filler", 1200 << 10);
    while pack_count(&repo) <= REPACK_THRESHOLD + 2 {
        let (path, out) = push(&fleet, prev, n).await;
        n += 1;
        let out = out.unwrap_or_else(|e| panic!("push {n} with room: {e:?}"));
        prev = fleet.known_commit(&out.head).expect("head");
        acked.push((path, prev));
    }
    assert!(
        pack_count(&repo) > REPACK_THRESHOLD,
        "no repack without room"
    );
    assert_eq!(leftovers(&repo), Vec::<String>::new());

    // 3. Space returns: pushes succeed at once and the repack resumes
    // after its back-off, with no restart.
    std::fs::remove_file(&filler).expect("free the disk");
    let deadline = Instant::now() + Duration::from_secs(120);
    while pack_count(&repo) > REPACK_THRESHOLD {
        assert!(
            Instant::now() < deadline,
            "the repack never resumed ({} packs)",
            pack_count(&repo)
        );
        let (path, out) = push(&fleet, prev, n).await;
        n += 1;
        let out = out.unwrap_or_else(|e| panic!("push {n} after space returned: {e:?}"));
        prev = fleet.known_commit(&out.head).expect("head");
        acked.push((path, prev));
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    // A fold may still run on its own thread (with its temporary files):
    // stop the writers, each waits for its fold, then look.
    t.hub.shutdown();
    assert_eq!(leftovers(&repo), Vec::<String>::new());
    let out = git(&repo, &["fsck", "--full", "--strict"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for (path, commit) in &acked {
        fleet
            .item(&item(path), Some(*commit))
            .unwrap_or_else(|e| panic!("{path} at {commit}: {e:?}"));
        item_text(&fleet, path);
    }

    // 4. A restart finds every acknowledged push.
    let head = fleet.head();
    drop(fleet);
    t.hub.shutdown();
    let TestHub { hub, app, .. } = t;
    drop(app);
    drop(hub);
    let hub = open_hub(fs.path(), 64 * 1024);
    let fleet = hub.fleets.get("lab").expect("lab");
    assert_eq!(fleet.head(), head);
    for (path, _) in &acked {
        item_text(&fleet, path);
    }
    hub.shutdown();
}
