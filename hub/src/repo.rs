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
//! ([`RepoWriter::repack_if_needed`], above [`REPACK_THRESHOLD`] packs).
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

use git2::{ObjectType, Oid, Repository, Signature, Time};
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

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
        if let (Ok(name), Some(target)) = (r.name(), r.target())
            && (name == MAIN_REF || name.starts_with("refs/robots/"))
        {
            out.insert(name.to_owned(), target);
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

/// Git object types as pack entries number them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Commit = 1,
    Tree = 2,
    Blob = 3,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Commit => "commit",
            Kind::Tree => "tree",
            Kind::Blob => "blob",
        }
    }
}

/// The id git gives an object: SHA-1 of `{kind} {len}\0{data}`.
fn object_id(kind: Kind, data: &[u8]) -> Oid {
    use sha2::Digest;
    let mut h = sha1::Sha1::new();
    h.update(kind.name().as_bytes());
    h.update(b" ");
    h.update(data.len().to_string().as_bytes());
    h.update([0u8]);
    h.update(data);
    Oid::from_bytes(&h.finalize()).expect("a SHA-1 digest is 20 bytes")
}

/// A tree object's bytes and where each entry starts, so that a tree of
/// many entries can be looked up by binary search and rewritten by copying
/// the unchanged runs.
#[derive(Debug, Clone)]
struct TreeObj {
    bytes: Arc<[u8]>,
    /// Per entry: start offset and the offset of the NUL after its name;
    /// the entry's 20-byte id follows the NUL.
    entries: Arc<[(u32, u32)]>,
}

const BLOB_MODE: &[u8] = b"100644";
const TREE_MODE: &[u8] = b"40000";

impl TreeObj {
    fn parse(bytes: Arc<[u8]>) -> Option<TreeObj> {
        let mut entries = Vec::new();
        let mut at = 0;
        while at < bytes.len() {
            let nul = at + bytes[at..].iter().position(|b| *b == 0)?;
            if nul + 21 > bytes.len() || !bytes[at..nul].contains(&b' ') {
                return None;
            }
            entries.push((u32::try_from(at).ok()?, u32::try_from(nul).ok()?));
            at = nul + 21;
        }
        Some(TreeObj {
            bytes,
            entries: entries.into(),
        })
    }

    fn len(&self) -> usize {
        self.entries.len()
    }

    fn entry(&self, i: usize) -> &[u8] {
        let (start, nul) = self.entries[i];
        &self.bytes[start as usize..nul as usize + 21]
    }

    fn name(&self, i: usize) -> &[u8] {
        let (start, nul) = self.entries[i];
        let e = &self.bytes[start as usize..nul as usize];
        let space = e.iter().position(|b| *b == b' ').unwrap_or(0);
        &e[space + 1..]
    }

    fn is_tree(&self, i: usize) -> bool {
        let (start, _) = self.entries[i];
        self.bytes[start as usize..].starts_with(b"40000 ")
    }

    fn id(&self, i: usize) -> Oid {
        let (_, nul) = self.entries[i];
        let at = nul as usize + 1;
        Oid::from_bytes(&self.bytes[at..at + 20]).expect("20 bytes")
    }

    /// Compares entry `i` with `(name, is_tree)` in git's tree order
    /// (a tree sorts as if its name ended in `/`).
    fn cmp_entry(&self, i: usize, name: &[u8], is_tree: bool) -> std::cmp::Ordering {
        git_order(self.name(i), self.is_tree(i), name, is_tree)
    }

    /// The index of the entry called `name`, of either type.
    fn find(&self, name: &[u8]) -> Option<usize> {
        [false, true].into_iter().find_map(|is_tree| {
            let i = self.partition(name, is_tree);
            (i < self.len() && self.name(i) == name && self.is_tree(i) == is_tree).then_some(i)
        })
    }

    /// How many entries sort before `(name, is_tree)`.
    fn partition(&self, name: &[u8], is_tree: bool) -> usize {
        let (mut lo, mut hi) = (0, self.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            if self.cmp_entry(mid, name, is_tree) == std::cmp::Ordering::Less {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

fn git_order(a: &[u8], a_tree: bool, b: &[u8], b_tree: bool) -> std::cmp::Ordering {
    let a_end: &[u8] = if a_tree { b"/" } else { b"" };
    let b_end: &[u8] = if b_tree { b"/" } else { b"" };
    a.iter().chain(a_end).cmp(b.iter().chain(b_end))
}

/// One object made since the last flush.
#[derive(Debug)]
struct Pending {
    id: Oid,
    kind: Kind,
    data: Arc<[u8]>,
    /// For trees: the folder they are (`""` for a root), so that the pack
    /// can store a folder's later versions as deltas against its first.
    folder: Option<String>,
}

/// Trees the writer has made or read, by id, up to a byte budget.
#[derive(Debug, Default)]
struct TreeCache {
    trees: HashMap<Oid, TreeObj>,
    order: VecDeque<Oid>,
    bytes: usize,
}

/// Bytes of tree objects the writer keeps at hand (the bases of the next
/// commits are nearly always among the latest trees).
const TREE_CACHE_BYTES: usize = 256 << 20;

impl TreeCache {
    fn get(&self, id: &Oid) -> Option<TreeObj> {
        self.trees.get(id).cloned()
    }

    fn put(&mut self, id: Oid, tree: TreeObj) {
        if self.trees.contains_key(&id) {
            return;
        }
        self.bytes += tree.bytes.len();
        self.trees.insert(id, tree);
        self.order.push_back(id);
        while self.bytes > TREE_CACHE_BYTES && self.order.len() > 1 {
            if let Some(old) = self.order.pop_front()
                && let Some(t) = self.trees.remove(&old)
            {
                self.bytes -= t.bytes.len();
            }
        }
    }
}

/// The writer's handle: makes objects in memory and makes them durable in
/// [`RepoWriter::flush`]. Lives on the fleet's writer thread only.
///
/// It does not go through libgit2 to make objects: with one flat folder of
/// items a commit's tree is large, and libgit2 would read it back, verify
/// its hash, sort and re-hash it for every commit, then index the pack by
/// hashing every object again. Here a new tree is the base tree's bytes
/// with the changed entries spliced in, hashed once, and the batch's pack
/// and its index are written directly, later versions of a folder stored
/// as deltas against its first version in the pack.
pub struct RepoWriter<'r> {
    repo: &'r Repository,
    /// A handle opened after the last repack: `repo` keeps the removed
    /// packs open (and their disk space held), so reads go through this.
    fresh: Option<Repository>,
    /// Packs in the folder (index files), counted at start and kept since.
    packs: usize,
    path: PathBuf,
    /// Objects created since the last flush, in creation order.
    pending: Vec<Pending>,
    by_id: HashMap<Oid, usize>,
    trees: TreeCache,
}

impl std::fmt::Debug for RepoWriter<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RepoWriter")
            .field("path", &self.path)
            .field("pending", &self.pending.len())
            .finish()
    }
}

/// One change of [`RepoWriter::update_tree`] at one folder level.
enum Edit<'a> {
    Set(Oid),
    Remove,
    /// Changes below a sub-folder: paths relative to it.
    Sub(Vec<(&'a str, Option<Oid>)>),
}

impl<'r> RepoWriter<'r> {
    /// A writer over `repo`.
    pub fn new(repo: &'r Repository) -> Result<Self, RepoError> {
        let path = repo.path().to_owned();
        let dir = path.join("objects").join("pack");
        // Leftovers of a crash mid-write: nothing reads them (the writer is
        // the only one who makes them, and it is starting).
        if dir.exists() {
            for orphan in orphan_files(&dir)? {
                std::fs::remove_file(&orphan).map_err(io_err(&orphan))?;
            }
        }
        let packs = list_packs(&dir)?.len();
        Ok(RepoWriter {
            repo,
            fresh: None,
            packs,
            path,
            pending: Vec::new(),
            by_id: HashMap::new(),
            trees: TreeCache::default(),
        })
    }

    /// The repository (a handle that sees the packs as they are now).
    pub fn repo(&self) -> &Repository {
        self.fresh.as_ref().unwrap_or(self.repo)
    }

    fn add(&mut self, kind: Kind, data: Arc<[u8]>, folder: Option<String>) -> Oid {
        let id = object_id(kind, &data);
        if !self.by_id.contains_key(&id) {
            self.by_id.insert(id, self.pending.len());
            self.pending.push(Pending {
                id,
                kind,
                data,
                folder,
            });
        }
        id
    }

    /// Stores a blob (in memory until the next flush).
    pub fn blob(&mut self, data: &[u8]) -> Result<Oid, RepoError> {
        Ok(self.add(Kind::Blob, data.into(), None))
    }

    /// A blob's bytes, whether made since the last flush or on disk.
    pub fn read_blob(&self, id: Oid) -> Result<Vec<u8>, RepoError> {
        match self.by_id.get(&id) {
            Some(i) => Ok(self.pending[*i].data.to_vec()),
            None => read_blob(self.repo(), id),
        }
    }

    /// The empty tree.
    pub fn empty_tree(&mut self) -> Result<Oid, RepoError> {
        Ok(self.put_tree(Vec::new(), ""))
    }

    fn put_tree(&mut self, bytes: Vec<u8>, folder: &str) -> Oid {
        let bytes: Arc<[u8]> = bytes.into();
        let id = self.add(Kind::Tree, Arc::clone(&bytes), Some(folder.to_owned()));
        if let Some(tree) = TreeObj::parse(bytes) {
            self.trees.put(id, tree);
        }
        id
    }

    fn tree(&mut self, id: Oid) -> Result<TreeObj, RepoError> {
        if let Some(t) = self.trees.get(&id) {
            return Ok(t);
        }
        let bytes: Arc<[u8]> = match self.by_id.get(&id) {
            Some(i) => Arc::clone(&self.pending[*i].data),
            None => {
                let odb = self.repo().odb()?;
                let object = odb.read(id)?;
                if object.kind() != ObjectType::Tree {
                    return Err(self.damaged(format!("{id} is not a tree")));
                }
                object.data().into()
            }
        };
        let tree = TreeObj::parse(bytes)
            .ok_or_else(|| self.damaged(format!("tree {id} does not parse")))?;
        self.trees.put(id, tree.clone());
        Ok(tree)
    }

    fn damaged(&self, message: String) -> RepoError {
        RepoError::Damaged {
            path: self.path.clone(),
            message,
        }
    }

    /// `base` with each path set to its blob, or removed for `None`; a
    /// folder left empty disappears, as git keeps no empty trees.
    pub fn update_tree(
        &mut self,
        base: Oid,
        changes: &[(String, Option<Oid>)],
    ) -> Result<Oid, RepoError> {
        if changes.is_empty() {
            return Ok(base);
        }
        let changes: Vec<(&str, Option<Oid>)> =
            changes.iter().map(|(p, b)| (p.as_str(), *b)).collect();
        Ok(self
            .update_folder(Some(base), &changes, "")?
            .unwrap_or_else(|| self.put_tree(Vec::new(), "")))
    }

    /// The new tree of `folder` (`None`: it became empty).
    fn update_folder(
        &mut self,
        base: Option<Oid>,
        changes: &[(&str, Option<Oid>)],
        folder: &str,
    ) -> Result<Option<Oid>, RepoError> {
        let empty = TreeObj {
            bytes: Arc::from(Vec::new()),
            entries: Arc::from(Vec::new()),
        };
        let old = match base {
            Some(b) => self.tree(b)?,
            None => empty,
        };
        // The edits of this level, last change of a name winning.
        let mut edits: BTreeMap<&str, Edit<'_>> = BTreeMap::new();
        for (path, blob) in changes {
            match path.split_once('/') {
                Some((dir, rest)) => {
                    match edits.entry(dir).or_insert_with(|| Edit::Sub(Vec::new())) {
                        Edit::Sub(v) => v.push((rest, *blob)),
                        e => *e = Edit::Sub(vec![(rest, *blob)]),
                    }
                }
                None => {
                    edits.insert(path, blob.map_or(Edit::Remove, Edit::Set));
                }
            }
        }
        // New entries, in git order, and the old entries they replace.
        let mut replaced: Vec<usize> = Vec::new();
        let mut added: Vec<(Vec<u8>, bool, Oid)> = Vec::new();
        for (name, edit) in edits {
            let existing = old.find(name.as_bytes());
            if let Some(i) = existing {
                replaced.push(i);
            }
            match edit {
                Edit::Set(id) => added.push((name.as_bytes().to_vec(), false, id)),
                Edit::Remove => {}
                Edit::Sub(sub) => {
                    let sub_base = existing.filter(|i| old.is_tree(*i)).map(|i| old.id(i));
                    let path = if folder.is_empty() {
                        name.to_owned()
                    } else {
                        format!("{folder}/{name}")
                    };
                    if let Some(id) = self.update_folder(sub_base, &sub, &path)? {
                        added.push((name.as_bytes().to_vec(), true, id));
                    }
                }
            }
        }
        replaced.sort_unstable();
        added.sort_by(|a, b| git_order(&a.0, a.1, &b.0, b.1));
        let mut out = Vec::with_capacity(old.bytes.len() + added.len() * 64);
        let mut next = 0; // next old entry to copy
        let mut skip = replaced.iter().peekable();
        let mut copy_until = |out: &mut Vec<u8>, end: usize, next: &mut usize| {
            while *next < end {
                // Copy the run of kept entries up to the next replaced one.
                let stop = match skip.peek() {
                    Some(&&r) if r < end => r,
                    _ => end,
                };
                if *next < stop {
                    let from = old.entries[*next].0 as usize;
                    let to = old.entries[stop - 1].1 as usize + 21;
                    out.extend_from_slice(&old.bytes[from..to]);
                }
                *next = stop;
                if let Some(&&r) = skip.peek()
                    && r == stop
                    && r < end
                {
                    skip.next();
                    *next = r + 1;
                }
            }
        };
        for (name, is_tree, id) in &added {
            let at = old.partition(name, *is_tree);
            copy_until(&mut out, at, &mut next);
            out.extend_from_slice(if *is_tree { TREE_MODE } else { BLOB_MODE });
            out.push(b' ');
            out.extend_from_slice(name);
            out.push(0);
            out.extend_from_slice(id.as_bytes());
        }
        copy_until(&mut out, old.len(), &mut next);
        if out.is_empty() && !folder.is_empty() {
            return Ok(None);
        }
        if base.is_some() && out.as_slice() == &*old.bytes {
            return Ok(base);
        }
        Ok(Some(self.put_tree(out, folder)))
    }

    /// Creates a commit without moving any ref.
    pub fn commit(
        &mut self,
        tree: Oid,
        parents: &[Oid],
        author: &Author,
        message: &str,
    ) -> Result<Oid, RepoError> {
        // Signature checks the name and email as libgit2 would.
        Signature::new(&author.name, &author.email, &Time::new(author.time, 0))?;
        let mut text = format!("tree {tree}\n");
        for p in parents {
            text.push_str(&format!("parent {p}\n"));
        }
        text.push_str(&format!(
            "author {} <{}> {} +0000\ncommitter fleetkb-hub <hub@fleetkb.invalid> {} +0000\n\n{message}",
            author.name, author.email, author.time, author.time
        ));
        Ok(self.add(Kind::Commit, text.into_bytes().into(), None))
    }

    /// Makes every object created since the last flush durable as one pack,
    /// then publishes `refs` (the complete set of refs) durably.
    pub fn flush(&mut self, refs: &BTreeMap<String, Oid>) -> Result<(), RepoError> {
        if !self.pending.is_empty() {
            self.write_pack()?;
        }
        write_packed_refs(&self.path, refs)
    }

    /// Drops the objects created since the last flush (a failed batch).
    pub fn discard(&mut self) -> Result<(), RepoError> {
        for p in self.pending.drain(..) {
            if p.kind == Kind::Tree
                && let Some(t) = self.trees.trees.remove(&p.id)
            {
                self.trees.bytes -= t.bytes.len();
                self.trees.order.retain(|id| *id != p.id);
            }
        }
        self.by_id.clear();
        Ok(())
    }

    /// Writes the pending objects as one pack with its index, fsyncs both
    /// and the folder. Objects are zlib "stored" (no compression: CPU is
    /// what a push waits for); a folder's later trees are deltas against
    /// its first tree in the pack, so a commit costs the entries it
    /// changed, not the folder's size.
    fn write_pack(&mut self) -> Result<(), RepoError> {
        let count = u32::try_from(self.pending.len())
            .map_err(|_| self.damaged("too many objects in one batch".into()))?;
        let mut pack = Vec::with_capacity(64 * 1024);
        pack.extend_from_slice(b"PACK");
        pack.extend_from_slice(&2u32.to_be_bytes());
        pack.extend_from_slice(&count.to_be_bytes());
        let mut index: Vec<(Oid, u32, u64)> = Vec::with_capacity(self.pending.len());
        // The first tree of each folder in this pack: its offset and tree.
        let mut firsts: HashMap<&str, (u64, TreeObj)> = HashMap::new();
        let mut delta = Vec::new();
        for p in &self.pending {
            let start = pack.len() as u64;
            let mut stored = false;
            if let (Kind::Tree, Some(folder)) = (p.kind, p.folder.as_deref()) {
                match firsts.get(folder) {
                    Some((base_at, base)) if p.data.len() > 512 => {
                        let target = TreeObj::parse(Arc::clone(&p.data))
                            .ok_or_else(|| self.damaged(format!("tree {} does not parse", p.id)))?;
                        delta.clear();
                        tree_delta(base, &target, &mut delta);
                        if delta.len() < p.data.len() / 2 {
                            pack_object_header(&mut pack, 6, delta.len() as u64);
                            ofs_delta_offset(&mut pack, start - base_at);
                            zlib_stored(&mut pack, &delta);
                            stored = true;
                        }
                    }
                    Some(_) => {}
                    None => {
                        if let Some(t) = TreeObj::parse(Arc::clone(&p.data)) {
                            firsts.insert(folder, (start, t));
                        }
                    }
                }
            }
            if !stored {
                pack_object_header(&mut pack, p.kind as u8, p.data.len() as u64);
                zlib_stored(&mut pack, &p.data);
            }
            index.push((p.id, crc32(&pack[start as usize..]), start));
        }
        let checksum: [u8; 20] = {
            use sha2::Digest;
            sha1::Sha1::digest(&pack).into()
        };
        pack.extend_from_slice(&checksum);
        let idx = pack_index(&mut index, &checksum);
        let name = crate::config::hex(&checksum);
        let dir = self.path.join("objects").join("pack");
        let mut files = Vec::new();
        for (ext, bytes) in [("pack", &pack), ("idx", &idx)] {
            // Not `*.idx`: git reads every such file as an index, and a
            // crash mid-write would leave a truncated one that fails fsck.
            let tmp = dir.join(format!("tmp_{ext}_{name}"));
            let mut f = File::create(&tmp).map_err(io_err(&tmp))?;
            f.write_all(bytes).map_err(io_err(&tmp))?;
            f.sync_all().map_err(io_err(&tmp))?;
            files.push((tmp, dir.join(format!("pack-{name}.{ext}"))));
        }
        // The pack before its index: readers find packs by their index.
        for (tmp, target) in files {
            std::fs::rename(&tmp, &target).map_err(io_err(&target))?;
        }
        sync_dir(&dir)?;
        self.pending.clear();
        self.by_id.clear();
        self.packs += 1;
        Ok(())
    }

    /// Packs in the repository, as this writer counts them.
    pub fn pack_count(&self) -> usize {
        self.packs
    }

    /// Folds packs together when there are more than `threshold` of them;
    /// call between batches (objects made since the last flush are not in
    /// any pack yet, so nothing happens while there are some).
    pub fn repack_if_needed(&mut self, threshold: usize) -> Result<Option<RepackStats>, RepoError> {
        if self.packs <= threshold.max(1) || !self.pending.is_empty() {
            return Ok(None);
        }
        self.repack(RepackStop::Done).map(Some)
    }

    /// Folds the small packs (all of them but a geometric run of large ones)
    /// into one new pack, durably, then removes them. Entries are copied as
    /// they are stored (deltas keep their base, at its new place), so a
    /// repack costs a copy of the folded bytes, not a recompression.
    /// `stop` ends it early, as a crash would (for tests).
    fn repack(&mut self, stop: RepackStop) -> Result<RepackStats, RepoError> {
        let started = std::time::Instant::now();
        let dir = self.path.join("objects").join("pack");
        let mut packs = list_packs(&dir)?;
        // Leftovers of an interrupted write or repack: unindexed, unread.
        for orphan in orphan_files(&dir)? {
            std::fs::remove_file(&orphan).map_err(io_err(&orphan))?;
        }
        let fold = packs_to_fold(&mut packs);
        let mut indexes = Vec::with_capacity(fold.len());
        let mut unique: HashMap<Oid, ()> = HashMap::new();
        for p in &fold {
            let idx = read_pack_index(&p.idx)?;
            for (id, _, _) in &idx {
                unique.insert(*id, ());
            }
            indexes.push(idx);
        }
        let count = u32::try_from(unique.len())
            .map_err(|_| self.damaged("too many objects to repack".into()))?;
        drop(unique);
        let tmp_pack = dir.join("tmp_repack_pack");
        let mut out = PackOut::create(&tmp_pack)?;
        let mut header = Vec::with_capacity(12);
        header.extend_from_slice(b"PACK");
        header.extend_from_slice(&2u32.to_be_bytes());
        header.extend_from_slice(&count.to_be_bytes());
        out.write(&header)?;
        // Per object written: its offset in the new pack and delta depth.
        let mut written: HashMap<Oid, (u64, u32)> = HashMap::with_capacity(count as usize);
        let mut index: Vec<(Oid, u32, u64)> = Vec::with_capacity(count as usize);
        let mut entry = Vec::new();
        for (p, idx) in fold.iter().zip(indexes) {
            self.copy_pack(p, idx, &mut out, &mut written, &mut index, &mut entry)?;
        }
        if index.len() != count as usize {
            return Err(self.damaged(format!("repack wrote {} objects of {count}", index.len())));
        }
        let (checksum, bytes) = out.finish()?;
        let idx_bytes = pack_index(&mut index, &checksum);
        let name = crate::config::hex(&checksum);
        let tmp_idx = dir.join("tmp_repack_idx");
        {
            let mut f = File::create(&tmp_idx).map_err(io_err(&tmp_idx))?;
            f.write_all(&idx_bytes).map_err(io_err(&tmp_idx))?;
            f.sync_all().map_err(io_err(&tmp_idx))?;
        }
        if stop == RepackStop::BeforeRename {
            return Ok(RepackStats::default());
        }
        let new_pack = dir.join(format!("pack-{name}.pack"));
        std::fs::rename(&tmp_pack, &new_pack).map_err(io_err(&new_pack))?;
        if stop == RepackStop::BetweenRenames {
            return Ok(RepackStats::default());
        }
        let new_idx = dir.join(format!("pack-{name}.idx"));
        std::fs::rename(&tmp_idx, &new_idx).map_err(io_err(&new_idx))?;
        // The new pack is durable before any old one goes.
        sync_dir(&dir)?;
        let mut removed = 0;
        for p in &fold {
            if p.pack == new_pack {
                continue;
            }
            if stop == RepackStop::MidRemoval && removed * 2 >= fold.len() {
                return Ok(RepackStats::default());
            }
            // The index first: a reader that has not loaded it never sees
            // the pack; one that has either has the pack open or skips it.
            for f in [&p.idx, &p.pack] {
                std::fs::remove_file(f).map_err(io_err(f))?;
            }
            removed += 1;
        }
        sync_dir(&dir)?;
        self.packs = list_packs(&dir)?.len();
        self.fresh = Some(Repository::open_bare(&self.path)?);
        Ok(RepackStats {
            folded: fold.len(),
            objects: count as usize,
            bytes,
            packs_after: self.packs,
            elapsed: started.elapsed(),
        })
    }

    /// Copies one pack's entries into the new pack, skipping objects it
    /// already has and re-pointing each delta at its base's new offset.
    fn copy_pack(
        &self,
        p: &PackFiles,
        mut idx: Vec<(Oid, u32, u64)>,
        out: &mut PackOut,
        written: &mut HashMap<Oid, (u64, u32)>,
        index: &mut Vec<(Oid, u32, u64)>,
        entry: &mut Vec<u8>,
    ) -> Result<(), RepoError> {
        use std::io::Read;
        idx.sort_unstable_by_key(|e| e.2);
        let file = File::open(&p.pack).map_err(io_err(&p.pack))?;
        let len = file.metadata().map_err(io_err(&p.pack))?.len();
        let mut r = std::io::BufReader::with_capacity(1 << 20, file);
        let mut head = [0u8; 12];
        r.read_exact(&mut head).map_err(io_err(&p.pack))?;
        let damaged = |m: String| RepoError::Damaged {
            path: p.pack.clone(),
            message: m,
        };
        if &head[..4] != b"PACK"
            || u32::from_be_bytes([head[8], head[9], head[10], head[11]]) as usize != idx.len()
        {
            return Err(damaged("pack header does not match its index".into()));
        }
        let at_offset: HashMap<u64, Oid> = idx.iter().map(|(id, _, off)| (*off, *id)).collect();
        let mut pos = 12u64;
        for (i, (id, crc, off)) in idx.iter().enumerate() {
            let end = idx.get(i + 1).map_or(len.saturating_sub(20), |e| e.2);
            if *off != pos || end <= *off {
                return Err(damaged(format!(
                    "entry {id} at {off} is not where expected"
                )));
            }
            entry.resize((end - off) as usize, 0);
            r.read_exact(entry).map_err(io_err(&p.pack))?;
            pos = end;
            if crc32(entry) != *crc {
                return Err(damaged(format!("entry {id} fails its CRC")));
            }
            if written.contains_key(id) {
                continue;
            }
            let start = out.pos;
            let (kind, header_len) =
                entry_header(entry).ok_or_else(|| damaged(format!("entry {id} has no header")))?;
            if (1..=4).contains(&kind) {
                // A whole object: copied byte for byte, CRC unchanged.
                out.write(entry)?;
                index.push((*id, *crc, start));
                written.insert(*id, (start, 0));
                continue;
            }
            if kind == 6 {
                let (ofs, ofs_len) = ofs_delta_base(&entry[header_len..])
                    .ok_or_else(|| damaged(format!("entry {id} has a bad delta offset")))?;
                let base = off
                    .checked_sub(ofs)
                    .and_then(|b| at_offset.get(&b))
                    .and_then(|b| written.get(b));
                if let Some(&(base_at, base_depth)) = base
                    && base_depth < MAX_DELTA_DEPTH
                {
                    let mut head = entry[..header_len].to_vec();
                    ofs_delta_offset(&mut head, start - base_at);
                    let data = &entry[header_len + ofs_len..];
                    out.write(&head)?;
                    out.write(data)?;
                    index.push((*id, crc32_continue(crc32(&head), data), start));
                    written.insert(*id, (start, base_depth + 1));
                    continue;
                }
            }
            // A REF_DELTA, or a chain grown too deep: stored whole.
            let odb = self.repo().odb()?;
            let object = odb.read(*id)?;
            let kind = match object.kind() {
                ObjectType::Commit => 1,
                ObjectType::Tree => 2,
                ObjectType::Blob => 3,
                ObjectType::Tag => 4,
                other => return Err(damaged(format!("{id} is a {other}"))),
            };
            let mut whole = Vec::with_capacity(object.len() + 32);
            pack_object_header(&mut whole, kind, object.len() as u64);
            zlib_stored(&mut whole, object.data());
            out.write(&whole)?;
            index.push((*id, crc32(&whole), start));
            written.insert(*id, (start, 0));
        }
        Ok(())
    }
}

/// Pack count above which the writer folds packs together: every object
/// lookup searches each pack's index in turn, so reads, restart and clones
/// slow down with the count; a repack costs a copy of the folded packs.
pub const REPACK_THRESHOLD: usize = 64;

/// Longest delta chain a repack makes (a delta whose base is itself a
/// delta, when an object was in two packs); longer ones are stored whole.
const MAX_DELTA_DEPTH: u32 = 16;

/// Where a repack stops, as a crash would there (tests only).
#[cfg_attr(not(test), allow(dead_code))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RepackStop {
    BeforeRename,
    BetweenRenames,
    MidRemoval,
    Done,
}

/// What one repack did.
#[derive(Debug, Clone, Default)]
pub struct RepackStats {
    /// Packs folded into the new one.
    pub folded: usize,
    /// Objects in the new pack.
    pub objects: usize,
    /// Bytes of the new pack.
    pub bytes: u64,
    /// Packs in the folder afterwards.
    pub packs_after: usize,
    pub elapsed: std::time::Duration,
}

/// One pack on disk: its two files and the pack's size.
#[derive(Debug, Clone)]
struct PackFiles {
    pack: PathBuf,
    idx: PathBuf,
    size: u64,
}

/// The packs of a pack folder that have both files (a `.keep` one excluded,
/// as git does), smallest first.
fn list_packs(dir: &Path) -> Result<Vec<PackFiles>, RepoError> {
    let mut out = Vec::new();
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(io_err(dir)(e)),
    };
    for e in entries {
        let e = e.map_err(io_err(dir))?;
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(stem) = name.strip_suffix(".idx").filter(|s| s.starts_with("pack-")) else {
            continue;
        };
        let pack = dir.join(format!("{stem}.pack"));
        if dir.join(format!("{stem}.keep")).exists() {
            continue;
        }
        if let Ok(meta) = std::fs::metadata(&pack) {
            out.push(PackFiles {
                pack,
                idx: e.path(),
                size: meta.len(),
            });
        }
    }
    out.sort_by(|a, b| a.size.cmp(&b.size).then_with(|| a.pack.cmp(&b.pack)));
    Ok(out)
}

/// Files no reader uses: `pack-*.pack` without an index, and this module's
/// temporary files (only the writer thread makes either).
fn orphan_files(dir: &Path) -> Result<Vec<PathBuf>, RepoError> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io_err(dir))? {
        let e = e.map_err(io_err(dir))?;
        let name = e.file_name().to_string_lossy().into_owned();
        let unindexed = name
            .strip_suffix(".pack")
            .filter(|s| s.starts_with("pack-"))
            .is_some_and(|stem| !dir.join(format!("{stem}.idx")).exists());
        let ours = ["tmp_pack_", "tmp_idx_", "tmp_repack_"]
            .iter()
            .any(|p| name.starts_with(p));
        // What hub versions before these names left: `tmp_{sha}.{ext}`.
        let legacy =
            name.starts_with("tmp_") && (name.ends_with(".pack") || name.ends_with(".idx"));
        if unindexed || ours || legacy {
            out.push(e.path());
        }
    }
    Ok(out)
}

/// The packs to fold, smallest first: all but the large ones that form a
/// geometric run (each at least twice the size of everything smaller), so
/// a repack copies recent small packs, not the whole history every time.
/// At least two packs are folded.
fn packs_to_fold(packs: &mut Vec<PackFiles>) -> Vec<PackFiles> {
    let mut acc = 0u64;
    let mut k = 0;
    while k < packs.len() && (k < 2 || packs[k].size < 2 * acc) {
        acc += packs[k].size;
        k += 1;
    }
    packs.drain(..k).collect()
}

/// A version 2 pack index's entries: `(id, crc32, offset)`, in id order.
fn read_pack_index(path: &Path) -> Result<Vec<(Oid, u32, u64)>, RepoError> {
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    let damaged = |m: &str| RepoError::Damaged {
        path: path.to_owned(),
        message: m.to_owned(),
    };
    let be32 = |at: usize| -> Option<u32> {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    };
    if bytes.get(..4) != Some(&[0xff, b't', b'O', b'c'][..]) || be32(4) != Some(2) {
        return Err(damaged("not a version 2 pack index"));
    }
    let n = be32(8 + 255 * 4).ok_or_else(|| damaged("truncated fan-out"))? as usize;
    let ids = 8 + 1024;
    let crcs = ids + 20 * n;
    let offs = crcs + 4 * n;
    let large = offs + 4 * n;
    if bytes.len() < large + 40 {
        return Err(damaged("truncated index"));
    }
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let id = Oid::from_bytes(&bytes[ids + 20 * i..ids + 20 * i + 20])?;
        let crc = be32(crcs + 4 * i).ok_or_else(|| damaged("truncated"))?;
        let off = be32(offs + 4 * i).ok_or_else(|| damaged("truncated"))?;
        let off = if off & 0x8000_0000 == 0 {
            u64::from(off)
        } else {
            let at = large + 8 * (off & 0x7fff_ffff) as usize;
            let b = bytes
                .get(at..at + 8)
                .ok_or_else(|| damaged("bad large offset"))?;
            u64::from_be_bytes(b.try_into().expect("8 bytes"))
        };
        out.push((id, crc, off));
    }
    Ok(out)
}

/// A pack entry's type and the length of its type-and-size header.
fn entry_header(entry: &[u8]) -> Option<(u8, usize)> {
    let kind = (entry.first()? >> 4) & 7;
    let len = entry.iter().position(|b| b & 0x80 == 0)? + 1;
    Some((kind, len))
}

/// An `OFS_DELTA`'s distance back to its base, and the encoding's length.
fn ofs_delta_base(bytes: &[u8]) -> Option<(u64, usize)> {
    let mut i = 0;
    let mut c = *bytes.first()?;
    let mut ofs = u64::from(c & 127);
    while c & 128 != 0 {
        i += 1;
        c = *bytes.get(i)?;
        ofs = ofs.checked_add(1)?.checked_shl(7)? | u64::from(c & 127);
    }
    Some((ofs, i + 1))
}

/// A pack being written: a file, its SHA-1 so far, and its length.
struct PackOut {
    path: PathBuf,
    file: std::io::BufWriter<File>,
    hash: sha1::Sha1,
    pos: u64,
}

impl PackOut {
    fn create(path: &Path) -> Result<PackOut, RepoError> {
        use sha2::Digest;
        let file = File::create(path).map_err(io_err(path))?;
        Ok(PackOut {
            path: path.to_owned(),
            file: std::io::BufWriter::with_capacity(1 << 20, file),
            hash: sha1::Sha1::new(),
            pos: 0,
        })
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), RepoError> {
        use sha2::Digest;
        self.hash.update(bytes);
        self.file.write_all(bytes).map_err(io_err(&self.path))?;
        self.pos += bytes.len() as u64;
        Ok(())
    }

    /// Appends the checksum and fsyncs; the checksum and the pack's length.
    fn finish(self) -> Result<([u8; 20], u64), RepoError> {
        use sha2::Digest;
        let checksum: [u8; 20] = self.hash.finalize().into();
        let mut file = self.file;
        file.write_all(&checksum).map_err(io_err(&self.path))?;
        let file = file
            .into_inner()
            .map_err(|e| io_err(&self.path)(e.into_error()))?;
        file.sync_all().map_err(io_err(&self.path))?;
        Ok((checksum, self.pos + 20))
    }
}

/// A git delta turning `base` into `target`: runs of entries both trees
/// hold are copied from the base, the others inserted.
fn tree_delta(base: &TreeObj, target: &TreeObj, out: &mut Vec<u8>) {
    push_varint(out, base.bytes.len() as u64);
    push_varint(out, target.bytes.len() as u64);
    let mut insert: Vec<u8> = Vec::new();
    let (mut i, mut j) = (0, 0);
    while j < target.len() {
        while i < base.len()
            && base.cmp_entry(i, target.name(j), target.is_tree(j)) == std::cmp::Ordering::Less
        {
            i += 1;
        }
        if i < base.len() && base.entry(i) == target.entry(j) {
            flush_insert(out, &mut insert);
            let from = base.entries[i].0 as usize;
            let mut to = base.entries[i].1 as usize + 21;
            i += 1;
            j += 1;
            while i < base.len() && j < target.len() && base.entry(i) == target.entry(j) {
                to = base.entries[i].1 as usize + 21;
                i += 1;
                j += 1;
            }
            push_copy(out, from, to - from);
        } else {
            insert.extend_from_slice(target.entry(j));
            j += 1;
        }
    }
    flush_insert(out, &mut insert);
}

fn push_varint(out: &mut Vec<u8>, mut n: u64) {
    loop {
        let byte = (n & 0x7f) as u8;
        n >>= 7;
        if n == 0 {
            out.push(byte);
            return;
        }
        out.push(byte | 0x80);
    }
}

fn flush_insert(out: &mut Vec<u8>, insert: &mut Vec<u8>) {
    for chunk in insert.chunks(127) {
        out.push(chunk.len() as u8);
        out.extend_from_slice(chunk);
    }
    insert.clear();
}

/// Copy instructions for `len` bytes at `offset` of the base.
fn push_copy(out: &mut Vec<u8>, mut offset: usize, mut len: usize) {
    while len > 0 {
        let n = len.min(0xff_ffff);
        let mut op = 0x80u8;
        let mut args = Vec::with_capacity(7);
        for (k, byte) in (offset as u32).to_le_bytes().into_iter().enumerate() {
            if byte != 0 {
                op |= 1 << k;
                args.push(byte);
            }
        }
        for (k, byte) in (n as u32).to_le_bytes().into_iter().take(3).enumerate() {
            if byte != 0 {
                op |= 0x10 << k;
                args.push(byte);
            }
        }
        out.push(op);
        out.extend_from_slice(&args);
        offset += n;
        len -= n;
    }
}

/// The distance back to an `OFS_DELTA`'s base, as git encodes it.
fn ofs_delta_offset(out: &mut Vec<u8>, mut ofs: u64) {
    let mut buf = [0u8; 10];
    let mut pos = buf.len() - 1;
    buf[pos] = (ofs & 127) as u8;
    ofs >>= 7;
    while ofs > 0 {
        ofs -= 1;
        pos -= 1;
        buf[pos] = 128 | (ofs & 127) as u8;
        ofs >>= 7;
    }
    out.extend_from_slice(&buf[pos..]);
}

/// A version 2 pack index of `(id, crc32, offset)` entries.
fn pack_index(entries: &mut [(Oid, u32, u64)], pack_checksum: &[u8; 20]) -> Vec<u8> {
    use sha2::Digest;
    entries.sort_unstable_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    let mut out = Vec::with_capacity(1100 + entries.len() * 28);
    out.extend_from_slice(&[0xff, b't', b'O', b'c']);
    out.extend_from_slice(&2u32.to_be_bytes());
    let mut fanout = [0u32; 256];
    for (id, _, _) in entries.iter() {
        fanout[id.as_bytes()[0] as usize] += 1;
    }
    let mut total = 0;
    for n in fanout {
        total += n;
        out.extend_from_slice(&total.to_be_bytes());
    }
    for (id, _, _) in entries.iter() {
        out.extend_from_slice(id.as_bytes());
    }
    for (_, crc, _) in entries.iter() {
        out.extend_from_slice(&crc.to_be_bytes());
    }
    let mut large = Vec::new();
    for (_, _, offset) in entries.iter() {
        if *offset < 0x8000_0000 {
            out.extend_from_slice(&(*offset as u32).to_be_bytes());
        } else {
            out.extend_from_slice(&(0x8000_0000 | large.len() as u32).to_be_bytes());
            large.push(*offset);
        }
    }
    for offset in large {
        out.extend_from_slice(&offset.to_be_bytes());
    }
    out.extend_from_slice(pack_checksum);
    let own: [u8; 20] = sha1::Sha1::digest(&out).into();
    out.extend_from_slice(&own);
    out
}

/// CRC-32 (IEEE), as pack indexes record per entry.
fn crc32(data: &[u8]) -> u32 {
    crc32_continue(0, data)
}

/// The CRC-32 of `crc`'s bytes followed by `data`.
fn crc32_continue(crc: u32, data: &[u8]) -> u32 {
    static TABLE: std::sync::OnceLock<[u32; 256]> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let mut t = [0u32; 256];
        for (i, slot) in t.iter_mut().enumerate() {
            let mut c = i as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
            *slot = c;
        }
        t
    });
    let mut c = !crc;
    for b in data {
        c = table[((c ^ u32::from(*b)) & 0xff) as usize] ^ (c >> 8);
    }
    !c
}

/// A pack entry's header: type and inflated size, little-endian base 128.
fn pack_object_header(out: &mut Vec<u8>, kind: u8, size: u64) {
    let mut byte = (kind << 4) | (size & 0x0f) as u8;
    let mut rest = size >> 4;
    while rest > 0 {
        out.push(byte | 0x80);
        byte = (rest & 0x7f) as u8;
        rest >>= 7;
    }
    out.push(byte);
}

/// `data` as a zlib stream of stored (uncompressed) deflate blocks.
fn zlib_stored(out: &mut Vec<u8>, data: &[u8]) {
    out.extend_from_slice(&[0x78, 0x01]);
    let mut chunks = data.chunks(65_535).peekable();
    if chunks.peek().is_none() {
        out.extend_from_slice(&[1, 0, 0, 0xff, 0xff]);
    }
    while let Some(chunk) = chunks.next() {
        out.push(u8::from(chunks.peek().is_none()));
        let len = chunk.len() as u16;
        out.extend_from_slice(&len.to_le_bytes());
        out.extend_from_slice(&(!len).to_le_bytes());
        out.extend_from_slice(chunk);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for chunk in data.chunks(5552) {
        for x in chunk {
            a += u32::from(*x);
            b += a;
        }
        a %= 65_521;
        b %= 65_521;
    }
    out.extend_from_slice(&((b << 16) | a).to_be_bytes());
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

/// Folds loose `refs/heads/main` and `refs/robots/*` files (a repository
/// written by git tools) into `packed-refs`, durably, then removes them: a
/// loose ref shadows `packed-refs`, where the writer publishes, so a push
/// would seem lost at the next start. True when there were any.
pub fn pack_loose_refs(repo: &Repository) -> Result<bool, RepoError> {
    let git_dir = repo.path();
    let mut loose = Vec::new();
    let main = git_dir.join(MAIN_REF);
    if main.is_file() {
        loose.push(main);
    }
    let robots = git_dir.join("refs/robots");
    if robots.is_dir() {
        for e in std::fs::read_dir(&robots).map_err(io_err(&robots))? {
            let e = e.map_err(io_err(&robots))?;
            if e.path().is_file() {
                loose.push(e.path());
            }
        }
    }
    if loose.is_empty() {
        return Ok(false);
    }
    write_packed_refs(git_dir, &read_refs(repo)?)?;
    for path in &loose {
        std::fs::remove_file(path).map_err(io_err(path))?;
    }
    for dir in [git_dir.join("refs/heads"), robots] {
        if dir.is_dir() {
            sync_dir(&dir)?;
        }
    }
    Ok(true)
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
        let mut w = RepoWriter::new(&repo).expect("writer");
        let empty = w.empty_tree().expect("tree");
        let blob = w
            .blob(b"<http://x/a> <http://x/p> <http://x/b> .\n")
            .expect("blob");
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
            .update_tree(
                tree,
                &[
                    ("actions/b.nt".into(), Some(blob2)),
                    ("actions/a.nt".into(), None),
                ],
            )
            .expect("tree");
        let c2 = w.commit(tree2, &[c1], &author, "second").expect("commit");
        refs.insert(MAIN_REF.to_owned(), c2);
        refs.insert(robot_ref("r1"), c2);
        w.flush(&refs).expect("flush");

        let other = open(&path).expect("open");
        assert_eq!(read_refs(&other).expect("refs"), refs);
        let hist = history(&other, &[c2]).expect("history");
        assert_eq!(hist.iter().map(|c| c.id).collect::<Vec<_>>(), vec![c1, c2]);
        assert_eq!(
            blob_at(&other, tree2, "actions/b.nt").expect("lookup"),
            Some(blob2)
        );
        assert_eq!(
            blob_at(&other, tree2, "actions/a.nt").expect("lookup"),
            None
        );
        assert!(!path.join("refs/heads/main").exists(), "refs stay packed");
        if let Ok(out) = std::process::Command::new("git")
            .args(["fsck", "--strict"])
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .env("GIT_CONFIG_NOSYSTEM", "1")
            .current_dir(&path)
            .output()
        {
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }

    /// The same tree edits through libgit2's own `TreeUpdateBuilder`.
    fn libgit2_tree(repo: &Repository, base: Oid, changes: &[(String, Option<Oid>)]) -> Oid {
        let base = repo.find_tree(base).expect("base tree");
        let mut update = git2::build::TreeUpdateBuilder::new();
        for (path, blob) in changes {
            match blob {
                Some(id) => update.upsert(path.as_str(), *id, git2::FileMode::Blob),
                // libgit2 refuses to remove what is absent; ours ignores it.
                None if base.get_path(Path::new(path)).is_err() => &mut update,
                None => update.remove(path.as_str()),
            };
        }
        update.create_updated(repo, &base).expect("libgit2 tree")
    }

    #[test]
    fn trees_and_deltas_match_what_libgit2_and_git_make() {
        let dir = tempfile::tempdir().expect("temp dir");
        let (repo, _) = open_or_init(&dir.path().join("f.git")).expect("init");
        let oracle = Repository::init_bare(dir.path().join("oracle.git")).expect("oracle");
        let mut w = RepoWriter::new(&repo).expect("writer");
        let author = Author {
            name: "r1".into(),
            email: "r1@x.invalid".into(),
            time: 1_700_000_000,
        };
        let mut tree = w.empty_tree().expect("empty");
        let mut oracle_tree = oracle
            .treebuilder(None)
            .expect("tb")
            .write()
            .expect("empty");
        assert_eq!(tree, oracle_tree);
        let mut parents = Vec::new();
        let mut steps: Vec<Vec<(String, Option<Oid>)>> = Vec::new();
        // A big flat folder (deltas), nested conflict folders, replacements,
        // removals that empty a folder, names that sort around `/`.
        for round in 0..6 {
            let mut changes = Vec::new();
            for i in 0..40 {
                let data = format!("<http://x/{round}-{i}> <http://x/p> \"{i}\" .\n");
                let blob = w.blob(data.as_bytes()).expect("blob");
                oracle.blob(data.as_bytes()).expect("oracle blob");
                changes.push((
                    format!("experiences/e-{}.nt", (round * 7 + i) % 90),
                    Some(blob),
                ));
            }
            let record = w
                .blob(format!("{{\"round\": {round}}}").as_bytes())
                .expect("blob");
            oracle
                .blob(format!("{{\"round\": {round}}}").as_bytes())
                .expect("blob");
            changes.push((format!("conflicts/{round:06}/record.json"), Some(record)));
            changes.push(("actions/a.b.nt".into(), Some(record)));
            changes.push(("actions/a.nt".into(), Some(record)));
            changes.push(("actions/a-b.nt".into(), Some(record)));
            if round % 2 == 1 {
                changes.push(("experiences/e-3.nt".into(), None));
                changes.push(("actions/a.b.nt".into(), None));
                changes.push((format!("conflicts/{:06}/record.json", round - 1), None));
            }
            if round == 5 {
                for n in 0..6 {
                    changes.push((format!("conflicts/{n:06}/record.json"), None));
                }
            }
            // One change per path (libgit2 refuses duplicates; the last wins).
            let unique: BTreeMap<String, Option<Oid>> = changes.into_iter().collect();
            steps.push(unique.into_iter().collect());
        }
        for (n, changes) in steps.iter().enumerate() {
            tree = w.update_tree(tree, changes).expect("update");
            oracle_tree = libgit2_tree(&oracle, oracle_tree, changes);
            assert_eq!(tree, oracle_tree, "step {n}");
            let c = w.commit(tree, &parents, &author, "step\n").expect("commit");
            parents = vec![c];
            // Flush every other step so that deltas span one pack only.
            if n % 2 == 1 {
                let mut refs = BTreeMap::new();
                refs.insert(MAIN_REF.to_owned(), c);
                w.flush(&refs).expect("flush");
            }
        }
        assert!(
            blob_at(&repo, tree, "conflicts/000000/record.json")
                .expect("lookup")
                .is_none()
        );
        let other = open(&dir.path().join("f.git")).expect("open");
        let listed = list_folder(&other, tree, "experiences").expect("list");
        let expected = list_folder(&oracle, oracle_tree, "experiences").expect("list");
        assert_eq!(listed, expected);
        assert!(listed.len() > 60);
        if let Ok(out) = std::process::Command::new("git")
            .args(["fsck", "--strict", "--full"])
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .env("GIT_CONFIG_NOSYSTEM", "1")
            .current_dir(dir.path().join("f.git"))
            .output()
        {
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }

    fn git_ok(dir: &Path, args: &[&str]) {
        if let Ok(out) = std::process::Command::new("git")
            .args(args)
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .env("GIT_CONFIG_NOSYSTEM", "1")
            .current_dir(dir)
            .output()
        {
            assert!(
                out.status.success(),
                "git {args:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }

    /// `packs` flushes of two commits each: a growing folder (so the second
    /// tree of a pack is a delta), blobs that recur in many packs, and a
    /// revert that makes a tree recur. Returns the refs.
    fn many_packs(
        w: &mut RepoWriter<'_>,
        packs: usize,
        repack_at: Option<usize>,
    ) -> BTreeMap<String, Oid> {
        let author = Author {
            name: "r1".into(),
            email: "r1@x.invalid".into(),
            time: 1_700_000_000,
        };
        let mut tree = w.empty_tree().expect("empty");
        let mut parents = Vec::new();
        let mut refs = BTreeMap::new();
        for p in 0..packs {
            for half in 0..2 {
                let n = p * 2 + half;
                let fresh = w
                    .blob(format!("<http://x/{n}> <http://x/p> \"{n}\" .\n").as_bytes())
                    .expect("blob");
                let shared = w
                    .blob(format!("shared {}\n", n % 5).as_bytes())
                    .expect("blob");
                let mut changes = vec![
                    (format!("experiences/e-{n:05}.nt"), Some(fresh)),
                    (format!("actions/a-{}.nt", n % 7), Some(shared)),
                ];
                if n % 9 == 8 {
                    // Undo the previous commit's new item: a recurring tree.
                    changes.push((format!("experiences/e-{:05}.nt", n - 1), None));
                }
                tree = w.update_tree(tree, &changes).expect("tree");
                let c = w
                    .commit(tree, &parents, &author, &format!("c{n}\n"))
                    .expect("commit");
                parents = vec![c];
                refs.insert(MAIN_REF.to_owned(), c);
                refs.insert(robot_ref(&format!("r{}", n % 3)), c);
            }
            w.flush(&refs).expect("flush");
            if let Some(t) = repack_at {
                w.repack_if_needed(t).expect("repack");
            }
        }
        refs
    }

    /// Every object id in the folder's pack indexes.
    fn all_ids(path: &Path) -> std::collections::BTreeSet<Oid> {
        let mut out = std::collections::BTreeSet::new();
        for p in list_packs(&path.join("objects/pack")).expect("packs") {
            out.extend(
                read_pack_index(&p.idx)
                    .expect("idx")
                    .into_iter()
                    .map(|e| e.0),
            );
        }
        out
    }

    /// Each object readable through a new handle, its bytes hashing to its id.
    fn check_readable(path: &Path, ids: &std::collections::BTreeSet<Oid>) {
        let repo = open(path).expect("open");
        let odb = repo.odb().expect("odb");
        for id in ids {
            let o = odb.read(*id).expect("object readable");
            let kind = match o.kind() {
                ObjectType::Commit => Kind::Commit,
                ObjectType::Tree => Kind::Tree,
                ObjectType::Blob => Kind::Blob,
                other => panic!("unexpected {other}"),
            };
            assert_eq!(object_id(kind, o.data()), *id);
        }
    }

    #[test]
    fn a_repack_stopped_anywhere_leaves_every_object_refs_and_fsck_intact() {
        for stop in [
            RepackStop::BeforeRename,
            RepackStop::BetweenRenames,
            RepackStop::MidRemoval,
            RepackStop::Done,
        ] {
            let dir = tempfile::tempdir().expect("temp dir");
            let path = dir.path().join("f.git");
            let (repo, _) = open_or_init(&path).expect("init");
            let mut w = RepoWriter::new(&repo).expect("writer");
            let refs = many_packs(&mut w, 12, None);
            let ids = all_ids(&path);
            assert_eq!(w.pack_count(), 12);
            w.repack(stop).expect("repack");
            // As after a crash: a new process, a new handle.
            check_readable(&path, &ids);
            assert_eq!(
                read_refs(&open(&path).expect("open")).expect("refs"),
                refs,
                "{stop:?}"
            );
            git_ok(&path, &["fsck", "--full", "--strict", "--no-dangling"]);
            // The next repack folds whatever the stop left.
            let mut w = RepoWriter::new(&repo).expect("writer");
            w.repack(RepackStop::Done).expect("repack again");
            assert_eq!(
                list_packs(&path.join("objects/pack")).expect("packs").len(),
                1,
                "{stop:?}"
            );
            assert_eq!(all_ids(&path), ids, "{stop:?}");
            check_readable(&path, &ids);
            git_ok(&path, &["fsck", "--full", "--strict", "--no-dangling"]);
            let leftovers: Vec<_> = std::fs::read_dir(path.join("objects/pack"))
                .expect("dir")
                .filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| !n.starts_with("pack-"))
                .collect();
            assert!(leftovers.is_empty(), "{stop:?}: {leftovers:?}");
        }
    }

    #[test]
    fn pack_count_stays_bounded_and_a_clone_works() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("f.git");
        let (repo, _) = open_or_init(&path).expect("init");
        let mut w = RepoWriter::new(&repo).expect("writer");
        let mut max = 0;
        let mut refs = BTreeMap::new();
        for _ in 0..4 {
            refs = many_packs(&mut w, 50, Some(REPACK_THRESHOLD));
            max = max.max(w.pack_count());
        }
        let packs = list_packs(&path.join("objects/pack")).expect("packs").len();
        assert_eq!(packs, w.pack_count());
        assert!(max <= REPACK_THRESHOLD + 1, "{max} packs");
        assert!(packs < 200, "{packs} packs after 200 flushes");
        check_readable(&path, &all_ids(&path));
        // Reads through the writer see the repacked objects.
        let head = refs[MAIN_REF];
        let tree = w.repo().find_commit(head).expect("head").tree_id();
        assert!(
            blob_at(w.repo(), tree, "actions/a-0.nt")
                .expect("lookup")
                .is_some()
        );
        git_ok(&path, &["fsck", "--full", "--strict"]);
        // The folded packs kept their deltas (git checks each entry too).
        let biggest = list_packs(&path.join("objects/pack"))
            .expect("packs")
            .pop()
            .expect("a pack");
        if let Ok(out) = std::process::Command::new("git")
            .arg("verify-pack")
            .arg("-v")
            .arg(&biggest.idx)
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .output()
        {
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(text.contains("chain length = 1:"), "{text}");
        }
        git_ok(
            dir.path(),
            &["clone", "--quiet", "--bare", "--no-local", "f.git", "c.git"],
        );
        git_ok(&dir.path().join("c.git"), &["fsck", "--full", "--strict"]);
    }

    #[test]
    fn readers_with_their_own_handles_never_miss_during_repacks() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("f.git");
        let (repo, _) = open_or_init(&path).expect("init");
        let mut w = RepoWriter::new(&repo).expect("writer");
        many_packs(&mut w, 30, None);
        let ids: Vec<Oid> = all_ids(&path).into_iter().collect();
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let mut readers = Vec::new();
        for t in 0..3 {
            let (path, ids, stop) = (path.clone(), ids.clone(), Arc::clone(&stop));
            readers.push(std::thread::spawn(move || {
                // Handles opened before the repack, used throughout.
                let repo = open(&path).expect("open");
                let mut reads = 0u64;
                let mut k = t;
                while !stop.load(std::sync::atomic::Ordering::Acquire)
                    || reads < 3 * ids.len() as u64
                {
                    let id = ids[k % ids.len()];
                    repo.odb()
                        .expect("odb")
                        .read(id)
                        .unwrap_or_else(|e| panic!("{id} missed during a repack: {e}"));
                    k += 7;
                    reads += 1;
                }
                reads
            }));
        }
        for _ in 0..5 {
            // More packs, then fold them, while the readers read.
            many_packs(&mut w, 8, None);
            w.repack(RepackStop::Done).expect("repack");
        }
        stop.store(true, std::sync::atomic::Ordering::Release);
        for r in readers {
            assert!(r.join().expect("reader") > 0);
        }
    }
}
