//! Refs on disk: the hub keeps its refs (`refs/heads/main`,
//! `refs/robots/*`) only in `packed-refs`, never as loose files.
//!
//! `packed-refs` is replaced through `packed-refs.lock`, created
//! exclusively as git does: a lock the hub did not make means another
//! program writes refs, and the write is refused rather than racing it. A
//! loose ref file under the hub's names can only come from a git tool, and
//! git prefers it to `packed-refs`; at start [`read_refs`] folds such a
//! file away when it would roll the ref back (or equals it), and refuses to
//! start when it would move the ref anywhere else.

use super::pack::{TempFile, sync_dir};
use super::{MAIN_REF, RepoError, io_err};
use git2::{Oid, Repository};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Whether a ref name is one of the hub's.
fn is_hub_ref(name: &str) -> bool {
    name == MAIN_REF || name.starts_with("refs/robots/")
}

/// Replaces `packed-refs` with `refs` (the complete set of the hub's refs)
/// and the refs of others it holds (an operator's tags and branches, which
/// `git gc` or `git pack-refs` packed there), kept as they are, with their
/// peeled lines; durably: lock file (created exclusively; removed again on
/// any failure), fsync, rename, fsync of the folder. The file is read after
/// the lock is taken, so no other program's write is lost.
pub(super) fn write_packed_refs(
    git_dir: &Path,
    refs: &BTreeMap<String, Oid>,
) -> Result<(), RepoError> {
    let lock = git_dir.join("packed-refs.lock");
    let target = git_dir.join("packed-refs");
    let mut f = match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&lock)
    {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            return Err(RepoError::RefsLocked { path: lock });
        }
        Err(e) => return Err(io_err(&lock)(e)),
    };
    let temp = TempFile::adopt(lock.clone());
    let mut lines: BTreeMap<&str, String> = refs
        .iter()
        .map(|(name, id)| (name.as_str(), format!("{id} {name}\n")))
        .collect();
    let old = match std::fs::read_to_string(git_dir.join("packed-refs")) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => return Err(io_err(&git_dir.join("packed-refs"))(e)),
    };
    let mut kept: Option<&str> = None;
    for line in old.lines() {
        if let Some(peeled) = line.strip_prefix('^') {
            // The peeled id of the ref line before it, if that one is kept.
            if let Some(text) = kept.and_then(|name| lines.get_mut(name)) {
                text.push_str(&format!("^{peeled}\n"));
            }
            continue;
        }
        kept = line
            .split_once(' ')
            .map(|(_, name)| name)
            .filter(|name| !line.starts_with('#') && !is_hub_ref(name));
        if let Some(name) = kept {
            lines.insert(name, format!("{line}\n"));
        }
    }
    // The peeling the old file promised holds for the refs kept from it.
    let header = match old
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("# pack-refs with:"))
    {
        Some(traits) if lines.len() > refs.len() => {
            let has = |t: &str| traits.split_whitespace().any(|w| w == t);
            match (has("peeled"), has("fully-peeled")) {
                (_, true) => "# pack-refs with: peeled fully-peeled sorted \n",
                (true, false) => "# pack-refs with: peeled sorted \n",
                _ => "# pack-refs with: sorted \n",
            }
        }
        Some(_) | None if lines.len() > refs.len() => "# pack-refs with: sorted \n",
        _ => "# pack-refs with: peeled fully-peeled sorted \n",
    };
    let mut text = String::from(header);
    text.extend(lines.into_values());
    f.write_all(text.as_bytes()).map_err(io_err(&lock))?;
    f.sync_all().map_err(io_err(&lock))?;
    drop(f);
    temp.rename_to(&target)?;
    sync_dir(git_dir)
}

/// Removes a `packed-refs.lock` left behind when the writer starts (a
/// crash mid-write, or a git command killed while it held it), saying so:
/// nothing else writes the hub's refs while its data folder is locked.
pub(super) fn clear_stale_lock(git_dir: &Path) -> Result<(), RepoError> {
    let lock = git_dir.join("packed-refs.lock");
    let Ok(meta) = std::fs::metadata(&lock) else {
        return Ok(());
    };
    let age = meta
        .modified()
        .ok()
        .and_then(|m| m.elapsed().ok())
        .map_or_else(
            || "of unknown age".to_owned(),
            |d| format!("{} s old", d.as_secs()),
        );
    tracing::warn!(file = %lock.display(), bytes = meta.len(), age = %age, "a stale packed-refs.lock was left by a crash or a killed git command; removing it (the refs in packed-refs stand)");
    match std::fs::remove_file(&lock) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io_err(&lock)(e)),
    }
}

/// The hub's refs as `packed-refs` holds them (peeled lines and other refs
/// skipped).
fn read_packed(git_dir: &Path) -> Result<BTreeMap<String, Oid>, RepoError> {
    let path = git_dir.join("packed-refs");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeMap::new()),
        Err(e) => return Err(io_err(&path)(e)),
    };
    let mut out = BTreeMap::new();
    for (n, line) in text.lines().enumerate() {
        if line.starts_with('#') || line.starts_with('^') || line.is_empty() {
            continue;
        }
        let damaged = || RepoError::Damaged {
            path: path.clone(),
            message: format!("line {} of packed-refs is not `<id> <ref>`", n + 1),
        };
        let (id, name) = line.split_once(' ').ok_or_else(damaged)?;
        let id = Oid::from_str(id).map_err(|_| damaged())?;
        if is_hub_ref(name) {
            out.insert(name.to_owned(), id);
        }
    }
    Ok(out)
}

/// Loose ref files under the hub's names: `refs/heads/main` and every
/// file below `refs/robots/`.
fn loose_files(git_dir: &Path) -> Result<Vec<(String, PathBuf)>, RepoError> {
    let mut out = Vec::new();
    let main = git_dir.join(MAIN_REF);
    if main.is_file() {
        out.push((MAIN_REF.to_owned(), main));
    }
    let mut stack = vec![("refs/robots".to_owned(), git_dir.join("refs/robots"))];
    while let Some((name, dir)) = stack.pop() {
        let entries = match std::fs::read_dir(&dir) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(io_err(&dir)(e)),
        };
        for e in entries {
            let e = e.map_err(io_err(&dir))?;
            let child = format!("{name}/{}", e.file_name().to_string_lossy());
            if e.path().is_dir() {
                stack.push((child, e.path()));
            } else if !child.ends_with(".lock") {
                out.push((child, e.path()));
            }
        }
    }
    Ok(out)
}

/// The refs the hub starts from: `refs/heads/main` and every
/// `refs/robots/*` in `packed-refs`. A loose file for one of them (a git
/// tool's) that equals the packed ref or points at one of its ancestors
/// (it would roll the ref back) is removed, with a warning; a loose ref
/// `packed-refs` lacks altogether (a repository written by git tools, or
/// by a hub from before refs were packed) is adopted: written into
/// `packed-refs`, durably, then its file removed, since a loose file would
/// shadow what the writer publishes there. One that points anywhere else
/// is an error naming it, and nothing changes.
pub fn read_refs(repo: &Repository) -> Result<BTreeMap<String, Oid>, RepoError> {
    let git_dir = repo.path();
    let mut packed = read_packed(git_dir)?;
    let mut stale = Vec::new();
    let mut adopted = Vec::new();
    for (name, path) in loose_files(git_dir)? {
        let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
        let loose = Oid::from_str(text.trim()).ok();
        let packed_id = packed.get(&name).copied();
        if let (Some(l), None) = (loose, packed_id)
            && repo.find_commit(l).is_ok()
        {
            adopted.push((name, path, l));
            continue;
        }
        let relation = match (loose, packed_id) {
            (Some(l), Some(p)) if l == p => None,
            (Some(l), Some(p)) if repo.graph_descendant_of(p, l).unwrap_or(false) => None,
            (Some(_), Some(_)) => Some("is not an ancestor of"),
            (Some(_), None) => Some("is unknown to"),
            (None, _) => Some("(not a commit id) would replace"),
        };
        if let Some(relation) = relation {
            return Err(RepoError::LooseRef {
                path,
                name,
                loose: text.trim().to_owned(),
                packed: packed_id.map_or_else(|| "(none)".to_owned(), |p| p.to_string()),
                relation,
            });
        }
        stale.push((name, path, loose, packed_id));
    }
    if !adopted.is_empty() {
        for (name, _, id) in &adopted {
            packed.insert(name.clone(), *id);
        }
        write_packed_refs(git_dir, &packed)?;
        for (name, path, id) in adopted {
            tracing::info!(file = %path.display(), r#ref = %name, id = %id, "a loose ref packed-refs lacked is adopted into packed-refs, where the hub keeps its refs");
            std::fs::remove_file(&path).map_err(io_err(&path))?;
        }
    }
    for (name, path, loose, packed_id) in stale {
        tracing::warn!(file = %path.display(), r#ref = %name, loose = ?loose, kept = ?packed_id, "a loose ref file written outside the hub would have rolled the ref back; removed it, the hub's ref stands");
        std::fs::remove_file(&path).map_err(io_err(&path))?;
    }
    Ok(packed)
}

#[cfg(test)]
mod tests {
    use super::super::{Author, RepoWriter, open, open_or_init, robot_ref};
    use super::*;

    /// A repository whose main has two commits (`first`, then `second`).
    fn two_commits(dir: &Path) -> (PathBuf, Oid, Oid) {
        let path = dir.join("f.git");
        let (repo, _) = open_or_init(&path).expect("init");
        let mut w = RepoWriter::new(&repo).expect("writer");
        let author = Author {
            name: "r1".into(),
            email: "r1@x.invalid".into(),
            time: 1_700_000_000,
        };
        let tree = w.empty_tree().expect("tree");
        let first = w.commit(tree, &[], &author, "first\n").expect("commit");
        let second = w
            .commit(tree, &[first], &author, "second\n")
            .expect("commit");
        let mut refs = BTreeMap::new();
        refs.insert(MAIN_REF.to_owned(), second);
        refs.insert(robot_ref("r1"), first);
        w.flush(&refs).expect("flush");
        (path, first, second)
    }

    #[test]
    fn a_loose_ref_written_by_git_never_rolls_main_back() {
        let dir = tempfile::tempdir().expect("temp dir");
        let (path, first, second) = two_commits(dir.path());
        // What `git update-ref refs/heads/main <old>` leaves.
        std::fs::write(path.join(MAIN_REF), format!("{first}\n")).expect("loose ref");
        let repo = open(&path).expect("open");
        assert_eq!(repo.refname_to_id(MAIN_REF).expect("git's view"), first);
        let refs = read_refs(&repo).expect("refs");
        assert_eq!(refs[MAIN_REF], second, "main stays where the hub put it");
        assert!(
            !path.join(MAIN_REF).exists(),
            "the loose file is folded away"
        );
        let repo = open(&path).expect("open");
        assert_eq!(repo.refname_to_id(MAIN_REF).expect("git's view"), second);
    }

    #[test]
    fn a_loose_ref_packed_refs_lacks_is_adopted_into_packed_refs() {
        // A repository written by git tools (or a hub from before refs were
        // packed): its loose ref is the only record of that ref.
        let dir = tempfile::tempdir().expect("temp dir");
        let (path, first, _) = two_commits(dir.path());
        let file = path.join("refs/robots/r2");
        std::fs::create_dir_all(file.parent().expect("parent")).expect("dir");
        std::fs::write(&file, format!("{first}\n")).expect("loose ref");
        let refs = read_refs(&open(&path).expect("open")).expect("adopted");
        assert_eq!(refs.get(&robot_ref("r2")), Some(&first));
        assert!(!file.exists(), "the loose file is folded into packed-refs");
        let again = read_refs(&open(&path).expect("open")).expect("refs");
        assert_eq!(again.get(&robot_ref("r2")), Some(&first), "durably");
    }

    #[test]
    fn a_loose_ref_moving_a_hub_ref_elsewhere_stops_the_start_naming_it() {
        let dir = tempfile::tempdir().expect("temp dir");
        let (path, _, second) = two_commits(dir.path());
        // A robot ref moved past the hub's (a descendant it never wrote).
        let file = path.join("refs/robots/r1");
        std::fs::create_dir_all(file.parent().expect("parent")).expect("dir");
        std::fs::write(&file, format!("{second}\n")).expect("loose ref");
        let err = read_refs(&open(&path).expect("open")).expect_err("refused");
        let text = err.to_string();
        assert!(text.contains("refs/robots/r1"), "{text}");
        assert!(text.contains(&second.to_string()), "{text}");
        assert!(file.exists(), "nothing is changed");
        std::fs::write(&file, "not an id\n").expect("loose ref");
        assert!(read_refs(&open(&path).expect("open")).is_err());
    }

    /// `git` in `dir` without the user's configuration; its stdout, or
    /// `None` when no git is installed.
    fn git(dir: &Path, args: &[&str]) -> Option<String> {
        let out = std::process::Command::new("git")
            .args(["-c", "user.name=op", "-c", "user.email=op@x.invalid"])
            .args(args)
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .env("GIT_CONFIG_NOSYSTEM", "1")
            .current_dir(dir)
            .output()
            .ok()?;
        assert!(
            out.status.success(),
            "git {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        Some(String::from_utf8_lossy(&out.stdout).into_owned())
    }

    #[test]
    fn refs_an_operator_packed_survive_the_hubs_ref_writes() {
        let dir = tempfile::tempdir().expect("temp dir");
        let (path, first, second) = two_commits(dir.path());
        let (one, two) = (first.to_string(), second.to_string());
        // An annotated tag and a branch of an operator's, packed by
        // `git pack-refs --all` (as `git gc` does) beside the hub's refs.
        let Some(_) = git(&path, &["tag", "-a", "-m", "release", "v1", &one]) else {
            return;
        };
        git(&path, &["update-ref", "refs/heads/ops", &two]);
        git(&path, &["pack-refs", "--all"]);
        let theirs = |path: &Path| {
            git(path, &["show-ref", "-d"])
                .expect("git")
                .lines()
                .filter(|l| !l.contains("refs/robots/") && !l.contains(MAIN_REF))
                .map(str::to_owned)
                .collect::<Vec<_>>()
        };
        let before = theirs(&path);
        assert_eq!(before.len(), 3, "{before:?}");
        // The hub moves its refs twice (a flush, then a start's adoption).
        let repo = open(&path).expect("open");
        let mut w = RepoWriter::new(&repo).expect("writer");
        let mut refs = BTreeMap::new();
        refs.insert(MAIN_REF.to_owned(), first);
        refs.insert(robot_ref("r9"), second);
        w.flush(&refs).expect("flush");
        assert_eq!(theirs(&path), before, "the operator's refs are kept");
        let file = path.join("refs/robots/r3");
        std::fs::create_dir_all(file.parent().expect("parent")).expect("dir");
        std::fs::write(&file, format!("{second}\n")).expect("loose ref");
        let read = read_refs(&open(&path).expect("open")).expect("refs");
        assert_eq!(read.get(&robot_ref("r3")), Some(&second));
        assert!(!read.contains_key("refs/heads/ops"), "not the hub's");
        assert_eq!(theirs(&path), before);
        let main = git(&path, &["rev-parse", MAIN_REF]).expect("git");
        assert_eq!(main.trim(), one, "the hub's write stands");
        git(&path, &["fsck", "--strict", "--no-dangling"]);
    }

    #[test]
    fn packed_refs_lock_is_created_exclusively_and_a_stale_one_cleared_at_start() {
        let dir = tempfile::tempdir().expect("temp dir");
        let (path, first, second) = two_commits(dir.path());
        let lock = path.join("packed-refs.lock");
        std::fs::write(&lock, "held by a git command\n").expect("lock");
        let mut refs = BTreeMap::new();
        refs.insert(MAIN_REF.to_owned(), first);
        let err = write_packed_refs(&path, &refs).expect_err("refused");
        assert!(matches!(err, RepoError::RefsLocked { .. }), "{err}");
        assert_eq!(
            std::fs::read_to_string(&lock).expect("lock kept"),
            "held by a git command\n"
        );
        assert_eq!(
            read_refs(&open(&path).expect("open")).expect("refs")[MAIN_REF],
            second
        );
        // A writer starting finds it stale (the data folder is its own).
        let repo = open(&path).expect("open");
        let mut w = RepoWriter::new(&repo).expect("writer");
        assert!(!lock.exists());
        w.flush(&refs).expect("flush");
        assert_eq!(
            read_refs(&open(&path).expect("open")).expect("refs")[MAIN_REF],
            first
        );
    }
}
