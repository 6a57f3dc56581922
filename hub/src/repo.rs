//! The fleet repository on disk: the only module that touches git2.
//!
//! One bare repository per fleet, `{data}/{fleet}.git`. Durability is the
//! thing to know before changing anything here: the writer makes a batch's
//! objects in memory ([`RepoWriter`] formats and hashes them itself), then
//! [`RepoWriter::flush`] writes them as one pack with its index, fsyncs
//! both and the folder, and only then replaces `packed-refs` (written to a lock file,
//! fsynced, renamed, folder fsynced). Refs are only ever kept in
//! `packed-refs`, never as loose files, so one rename publishes a whole
//! batch of ref moves atomically, and a crash at any point leaves either the
//! old refs or the new ones, each pointing at objects that are on disk.
//!
//! Every batch adds a pack, so the writer folds packs together
//! ([`RepoWriter::repack_in_background`], above [`REPACK_THRESHOLD`] packs),
//! on a thread of its own that touches only the packs it folds and its own
//! temporary files, so pushes go on meanwhile.
//! Its invariants: every object stays reachable at every instant (the new
//! pack and its index are fsynced, renamed and the folder fsynced before any
//! old pack is removed, index first); a crash at any point leaves a valid
//! repository (at worst a duplicate pack, folded by the next repack, or an
//! unindexed pack or temporary file, which nothing reads and the next
//! writer start or repack removes; temporary names never end in `.idx`,
//! since git reads every `*.idx` file of the folder as an index);
//! refs are not touched, so no acknowledged push is lost. Readers with their
//! own handles never fail a lookup: libgit2 re-scans the pack folder on a
//! miss, and a pack it has open stays readable after its unlink.

mod deltas;
pub mod fetch;
mod lock;
mod objects;
mod pack;
mod refs;
mod repack;
mod storage;
mod writer;

pub use lock::DataLock;
pub use refs::read_refs;
pub use repack::{REPACK_THRESHOLD, RepackStats};
pub use storage::{MemStorage, Storage};
pub use writer::RepoWriter;

use git2::{ObjectType, Oid, Repository};
use std::path::{Path, PathBuf};

/// A git or file-system failure in the fleet repository.
#[derive(Debug, thiserror::Error)]
pub enum RepoError {
    #[error("git: {0}")]
    Git(#[from] git2::Error),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file system is full (or the quota spent): nothing was written.
    #[error("{path}: the disk is full ({source}); nothing of the write was kept")]
    DiskFull {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("repository {path} is damaged: {message}")]
    Damaged { path: PathBuf, message: String },
    /// Another process holds the data folder.
    #[error(
        "the data folder {path} is in use by another hub ({holder}); stop that hub, or give this one another --data"
    )]
    Locked { path: PathBuf, holder: String },
    /// `packed-refs.lock` exists while the hub runs: someone else writes refs.
    #[error(
        "{path} exists: another program (a git command?) is writing this repository's refs; the hub wrote nothing. If no git command runs there, delete the file"
    )]
    RefsLocked { path: PathBuf },
    /// A loose ref file that would move one of the hub's refs.
    #[error(
        "{path}: this ref file, written outside the hub (e.g. by `git update-ref`), points {name} at {loose}, which {relation} the hub's {packed}; the hub only takes history it wrote itself. Delete the file to keep {packed}"
    )]
    LooseRef {
        path: PathBuf,
        name: String,
        loose: String,
        packed: String,
        relation: &'static str,
    },
    /// Not enough free space to fold packs; nothing was written.
    #[error(
        "{path}: a repack needs {needed} bytes free and the disk has {free}; it waits for space"
    )]
    NoRoomToRepack {
        path: PathBuf,
        needed: u64,
        free: u64,
    },
}

impl RepoError {
    /// Whether the disk (or quota) is full: the write may succeed once
    /// space is freed, and changed nothing.
    pub fn is_disk_full(&self) -> bool {
        matches!(
            self,
            RepoError::DiskFull { .. } | RepoError::NoRoomToRepack { .. }
        )
    }
}

/// Whether an I/O error means the disk or the quota is full (ENOSPC,
/// EDQUOT, EFBIG).
fn disk_full(e: &std::io::Error) -> bool {
    use std::io::ErrorKind;
    matches!(
        e.kind(),
        ErrorKind::StorageFull | ErrorKind::QuotaExceeded | ErrorKind::FileTooLarge
    )
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RepoError + '_ {
    move |source| {
        if disk_full(&source) {
            RepoError::DiskFull {
                path: path.to_owned(),
                source,
            }
        } else {
            RepoError::Io {
                path: path.to_owned(),
                source,
            }
        }
    }
}

/// The ref of the fleet's agreed knowledge.
pub const MAIN_REF: &str = "refs/heads/main";

/// The ref of one robot's last pushed commit.
pub fn robot_ref(robot: &str) -> String {
    format!("refs/robots/{robot}")
}

/// Who made a commit and when (seconds since the epoch).
#[derive(Debug, Clone)]
pub struct Author {
    pub name: String,
    pub email: String,
    pub time: i64,
}

/// libgit2 re-hashes (collision-detecting SHA-1) every object it reads
/// unless told not to; git itself does not (it verifies at `fsck` and when
/// it receives a pack). The hub's repack reads every object it folds, so
/// this was a tenth of the push path's CPU (perf, fleetkb-bench). Entries
/// a repack copies are still checked against their index's CRC-32.
fn skip_hash_verification_on_read() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| git2::opts::strict_hash_verification(false));
}

/// Opens a fleet repository, creating an empty bare one (HEAD on `main`, no
/// refs yet) when the folder does not exist.
pub fn open_or_init(path: &Path) -> Result<(Repository, bool), RepoError> {
    skip_hash_verification_on_read();
    if path.join("HEAD").exists() {
        return Ok((Repository::open_bare(path)?, false));
    }
    let repo = Repository::init_opts(
        path,
        git2::RepositoryInitOptions::new()
            .bare(true)
            .mkpath(true)
            .initial_head("main"),
    )?;
    Ok((repo, true))
}

/// Opens an existing fleet repository for reading.
pub fn open(path: &Path) -> Result<Repository, RepoError> {
    skip_hash_verification_on_read();
    Ok(Repository::open_bare(path)?)
}

/// One commit as read back at start.
#[derive(Debug, Clone)]
pub struct CommitInfo {
    pub id: Oid,
    pub parents: Vec<Oid>,
    pub tree: Oid,
    pub author: String,
    pub time: i64,
    pub message: String,
}

/// Reads one commit.
pub fn commit_info(repo: &Repository, id: Oid) -> Result<CommitInfo, RepoError> {
    let c = repo.find_commit(id)?;
    Ok(CommitInfo {
        id,
        parents: c.parent_ids().collect(),
        tree: c.tree_id(),
        author: c.author().name().unwrap_or("").to_owned(),
        time: c.time().seconds(),
        message: String::from_utf8_lossy(c.message_bytes()).into_owned(),
    })
}

/// Every commit reachable from `tips`, parents before children.
pub fn history(repo: &Repository, tips: &[Oid]) -> Result<Vec<CommitInfo>, RepoError> {
    let mut walk = repo.revwalk()?;
    walk.set_sorting(git2::Sort::TOPOLOGICAL | git2::Sort::REVERSE)?;
    for tip in tips {
        walk.push(*tip)?;
    }
    let mut out = Vec::new();
    for id in walk {
        out.push(commit_info(repo, id?)?);
    }
    Ok(out)
}

/// The commits reachable from `tip` but not from `known`, parents before
/// children: what a fetch brought on top of a main already indexed.
pub fn history_after(
    repo: &Repository,
    tip: Oid,
    known: Oid,
) -> Result<Vec<CommitInfo>, RepoError> {
    let mut walk = repo.revwalk()?;
    walk.set_sorting(git2::Sort::TOPOLOGICAL | git2::Sort::REVERSE)?;
    walk.push(tip)?;
    walk.hide(known)?;
    walk.map(|id| commit_info(repo, id?)).collect()
}

/// Whether the message of `tip` or of one of its ancestors satisfies
/// `test`; the walk stops at the first that does.
pub fn any_ancestor(
    repo: &Repository,
    tip: Oid,
    mut test: impl FnMut(&str) -> bool,
) -> Result<bool, RepoError> {
    let mut walk = repo.revwalk()?;
    walk.push(tip)?;
    for id in walk {
        if test(repo.find_commit(id?)?.message().unwrap_or("")) {
            return Ok(true);
        }
    }
    Ok(false)
}

/// A blob's bytes.
pub fn read_blob(repo: &Repository, id: Oid) -> Result<Vec<u8>, RepoError> {
    Ok(repo.find_blob(id)?.content().to_vec())
}

/// The blob at `path` in a tree, if there is one.
pub fn blob_at(repo: &Repository, tree: Oid, path: &str) -> Result<Option<Oid>, RepoError> {
    let tree = repo.find_tree(tree)?;
    match tree.get_path(Path::new(path)) {
        Ok(entry) if entry.kind() == Some(ObjectType::Blob) => Ok(Some(entry.id())),
        Ok(_) => Ok(None),
        Err(e) if e.code() == git2::ErrorCode::NotFound => Ok(None),
        Err(e) => Err(e.into()),
    }
}

/// The blobs directly inside `folder` of a tree: file name to blob.
pub fn list_folder(
    repo: &Repository,
    tree: Oid,
    folder: &str,
) -> Result<Vec<(String, Oid)>, RepoError> {
    let root = repo.find_tree(tree)?;
    let sub = match root.get_path(Path::new(folder)) {
        Ok(entry) if entry.kind() == Some(ObjectType::Tree) => repo.find_tree(entry.id())?,
        Ok(_) => return Ok(Vec::new()),
        Err(e) if e.code() == git2::ErrorCode::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e.into()),
    };
    Ok(sub
        .iter()
        .filter_map(|e| {
            let name = e.name().ok()?.to_owned();
            Some((name, e.id(), e.kind()))
        })
        .map(|(n, id, kind)| (n, id, kind == Some(ObjectType::Tree)))
        .map(|(n, id, is_tree)| (if is_tree { format!("{n}/") } else { n }, id))
        .collect())
}

/// Every blob under the given top-level folders of a tree, with its path
/// (`{folder}/.../{name}`).
pub fn tree_blobs(
    repo: &Repository,
    tree: Oid,
    folders: &[&str],
) -> Result<Vec<(String, Oid)>, RepoError> {
    let root = repo.find_tree(tree)?;
    let mut out = Vec::new();
    for folder in folders {
        let sub = match root.get_path(Path::new(folder)) {
            Ok(entry) if entry.kind() == Some(ObjectType::Tree) => repo.find_tree(entry.id())?,
            Ok(_) => continue,
            Err(e) if e.code() == git2::ErrorCode::NotFound => continue,
            Err(e) => return Err(e.into()),
        };
        sub.walk(git2::TreeWalkMode::PreOrder, |dir, entry| {
            if entry.kind() == Some(ObjectType::Blob)
                && let Ok(name) = entry.name()
            {
                out.push((format!("{folder}/{dir}{name}"), entry.id()));
            }
            git2::TreeWalkResult::Ok
        })?;
    }
    Ok(out)
}

/// The blobs that differ from `old` (`None`: the empty tree) to `new`:
/// path and new blob (`None`: removed). Whole sub-trees that did not change
/// are skipped by id, so this costs what changed.
pub fn diff_blobs(
    repo: &Repository,
    old: Option<Oid>,
    new: Oid,
) -> Result<Vec<(String, Option<Oid>)>, RepoError> {
    let old = old.map(|o| repo.find_tree(o)).transpose()?;
    let new = repo.find_tree(new)?;
    let diff = repo.diff_tree_to_tree(old.as_ref(), Some(&new), None)?;
    let mut out = Vec::new();
    for delta in diff.deltas() {
        let removed = delta.status() == git2::Delta::Deleted;
        let file = if removed {
            delta.old_file()
        } else {
            delta.new_file()
        };
        let Some(path) = file.path().and_then(|p| p.to_str()) else {
            continue;
        };
        out.push((path.to_owned(), (!removed).then(|| file.id())));
    }
    Ok(out)
}
