//! The fleet repository on disk: the only module that touches git2.
//!
//! One bare repository per fleet, `{data}/{fleet}.git`. Durability is the
//! thing to know before changing anything here: the writer creates a batch's
//! objects in an in-memory object database (libgit2's mempack), then
//! [`RepoWriter::flush`] writes them as one pack, fsyncs pack, index and
//! folder, and only then replaces `packed-refs` (written to a lock file,
//! fsynced, renamed, folder fsynced). Refs are only ever kept in
//! `packed-refs`, never as loose files, so one rename publishes a whole
//! batch of ref moves atomically, and a crash at any point leaves either the
//! old refs or the new ones, each pointing at objects that are on disk.

use git2::{FileMode, ObjectType, Oid, Repository, Signature, Time};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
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
    #[error("repository {path} is damaged: {message}")]
    Damaged { path: PathBuf, message: String },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RepoError + '_ {
    move |source| RepoError::Io {
        path: path.to_owned(),
        source,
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

/// Opens a fleet repository, creating an empty bare one (HEAD on `main`, no
/// refs yet) when the folder does not exist.
pub fn open_or_init(path: &Path) -> Result<(Repository, bool), RepoError> {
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
    Ok(Repository::open_bare(path)?)
}

/// The refs as the repository has them on disk: `refs/heads/main` and every
/// `refs/robots/*`.
pub fn read_refs(repo: &Repository) -> Result<BTreeMap<String, Oid>, RepoError> {
    let mut out = BTreeMap::new();
    for r in repo.references()? {
        let r = r?;
        if let (Ok(name), Some(target)) = (r.name(), r.target()) {
            if name == MAIN_REF || name.starts_with("refs/robots/") {
                out.insert(name.to_owned(), target);
            }
        }
    }
    Ok(out)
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

/// The writer's handle: creates objects in memory and makes them durable
/// in [`RepoWriter::flush`]. Lives on the fleet's writer thread only.
pub struct RepoWriter<'r> {
    repo: &'r Repository,
    odb: &'r git2::Odb<'r>,
    mempack: git2::Mempack<'r>,
    path: PathBuf,
    pending_objects: usize,
}

impl std::fmt::Debug for RepoWriter<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RepoWriter")
            .field("path", &self.path)
            .finish()
    }
}

impl<'r> RepoWriter<'r> {
    /// A writer over `repo`, whose object database is `odb`.
    pub fn new(repo: &'r Repository, odb: &'r git2::Odb<'r>) -> Result<Self, RepoError> {
        let mempack = odb.add_new_mempack_backend(1000)?;
        Ok(RepoWriter {
            repo,
            odb,
            mempack,
            path: repo.path().to_owned(),
            pending_objects: 0,
        })
    }

    /// The repository.
    pub fn repo(&self) -> &Repository {
        self.repo
    }

    /// Stores a blob (in memory until the next flush).
    pub fn blob(&mut self, data: &[u8]) -> Result<Oid, RepoError> {
        self.pending_objects += 1;
        Ok(self.repo.blob(data)?)
    }

    /// The empty tree.
    pub fn empty_tree(&mut self) -> Result<Oid, RepoError> {
        self.pending_objects += 1;
        Ok(self.repo.treebuilder(None)?.write()?)
    }

    /// `base` with each path set to its blob, or removed for `None`.
    pub fn update_tree(
        &mut self,
        base: Oid,
        changes: &[(String, Option<Oid>)],
    ) -> Result<Oid, RepoError> {
        if changes.is_empty() {
            return Ok(base);
        }
        let base = self.repo.find_tree(base)?;
        let mut update = git2::build::TreeUpdateBuilder::new();
        for (path, blob) in changes {
            match blob {
                Some(id) => update.upsert(path.as_str(), *id, FileMode::Blob),
                None => update.remove(path.as_str()),
            };
        }
        self.pending_objects += 2;
        Ok(update.create_updated(self.repo, &base)?)
    }

    /// Creates a commit without moving any ref.
    pub fn commit(
        &mut self,
        tree: Oid,
        parents: &[Oid],
        author: &Author,
        message: &str,
    ) -> Result<Oid, RepoError> {
        let sig = Signature::new(&author.name, &author.email, &Time::new(author.time, 0))?;
        let committer = Signature::new("fleetkb-hub", "hub@fleetkb.invalid", &Time::new(author.time, 0))?;
        let tree = self.repo.find_tree(tree)?;
        let parents: Vec<git2::Commit<'_>> = parents
            .iter()
            .map(|p| self.repo.find_commit(*p))
            .collect::<Result<_, _>>()?;
        let parent_refs: Vec<&git2::Commit<'_>> = parents.iter().collect();
        self.pending_objects += 1;
        Ok(self
            .repo
            .commit(None, &sig, &committer, message, &tree, &parent_refs)?)
    }

    /// Makes every object created since the last flush durable as one pack,
    /// then publishes `refs` (the complete set of refs) durably.
    pub fn flush(&mut self, refs: &BTreeMap<String, Oid>) -> Result<(), RepoError> {
        if self.pending_objects > 0 {
            self.write_pack()?;
        }
        write_packed_refs(&self.path, refs)
    }

    /// Drops the objects created since the last flush (a failed batch).
    pub fn discard(&mut self) -> Result<(), RepoError> {
        self.pending_objects = 0;
        Ok(self.mempack.reset()?)
    }

    fn write_pack(&mut self) -> Result<(), RepoError> {
        let mut buf = git2::Buf::new();
        self.mempack.dump(self.repo, &mut buf)?;
        let pack: &[u8] = &buf;
        if pack.len() < 32 {
            return Err(RepoError::Damaged {
                path: self.path.clone(),
                message: "mempack produced no pack".into(),
            });
        }
        let checksum = crate::config::hex(&pack[pack.len() - 20..]);
        {
            let mut writer = self.odb.packwriter()?;
            writer.write_all(pack).map_err(io_err(&self.path))?;
            writer.commit()?;
        }
        let dir = self.path.join("objects").join("pack");
        for ext in ["pack", "idx"] {
            let file = dir.join(format!("pack-{checksum}.{ext}"));
            File::open(&file)
                .and_then(|f| f.sync_all())
                .map_err(io_err(&file))?;
        }
        sync_dir(&dir)?;
        self.mempack.reset()?;
        self.pending_objects = 0;
        self.odb.refresh()?;
        Ok(())
    }
}

fn sync_dir(dir: &Path) -> Result<(), RepoError> {
    File::open(dir)
        .and_then(|f| f.sync_all())
        .map_err(io_err(dir))
}

/// Replaces `packed-refs` with exactly `refs`, durably: lock file, fsync,
/// rename, fsync of the folder.
fn write_packed_refs(git_dir: &Path, refs: &BTreeMap<String, Oid>) -> Result<(), RepoError> {
    let mut text = String::from("# pack-refs with: peeled fully-peeled sorted \n");
    for (name, id) in refs {
        text.push_str(&format!("{id} {name}\n"));
    }
    let lock = git_dir.join("packed-refs.lock");
    let target = git_dir.join("packed-refs");
    {
        let mut f = File::create(&lock).map_err(io_err(&lock))?;
        f.write_all(text.as_bytes()).map_err(io_err(&lock))?;
        f.sync_all().map_err(io_err(&lock))?;
    }
    std::fs::rename(&lock, &target).map_err(io_err(&target))?;
    sync_dir(git_dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flushed_batch_is_readable_by_another_handle_and_fsck_clean() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("f.git");
        let (repo, created) = open_or_init(&path).expect("init");
        assert!(created);
        let odb = repo.odb().expect("odb");
        let mut w = RepoWriter::new(&repo, &odb).expect("writer");
        let empty = w.empty_tree().expect("tree");
        let blob = w.blob(b"<http://x/a> <http://x/p> <http://x/b> .\n").expect("blob");
        let tree = w
            .update_tree(empty, &[("actions/a.nt".into(), Some(blob))])
            .expect("tree");
        let author = Author {
            name: "r1".into(),
            email: "r1@x.invalid".into(),
            time: 1_700_000_000,
        };
        let c1 = w.commit(tree, &[], &author, "first").expect("commit");
        let mut refs = BTreeMap::new();
        refs.insert(MAIN_REF.to_owned(), c1);
        w.flush(&refs).expect("flush");
        let blob2 = w.blob(b"x\n").expect("blob");
        let tree2 = w
            .update_tree(tree, &[("actions/b.nt".into(), Some(blob2)), ("actions/a.nt".into(), None)])
            .expect("tree");
        let c2 = w.commit(tree2, &[c1], &author, "second").expect("commit");
        refs.insert(MAIN_REF.to_owned(), c2);
        refs.insert(robot_ref("r1"), c2);
        w.flush(&refs).expect("flush");

        let other = open(&path).expect("open");
        assert_eq!(read_refs(&other).expect("refs"), refs);
        let hist = history(&other, &[c2]).expect("history");
        assert_eq!(hist.iter().map(|c| c.id).collect::<Vec<_>>(), vec![c1, c2]);
        assert_eq!(blob_at(&other, tree2, "actions/b.nt").expect("lookup"), Some(blob2));
        assert_eq!(blob_at(&other, tree2, "actions/a.nt").expect("lookup"), None);
        assert!(!path.join("refs/heads/main").exists(), "refs stay packed");
        if let Ok(out) = std::process::Command::new("git")
            .args(["fsck", "--strict"])
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .env("GIT_CONFIG_NOSYSTEM", "1")
            .current_dir(&path)
            .output()
        {
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        }
    }
}
