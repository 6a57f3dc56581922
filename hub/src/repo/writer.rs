//! The writer's handle: objects made in memory, made durable as one pack
//! per batch.

use super::objects::{Kind, TreeObj, Trees, commit_bytes, object_id, update_tree};
use super::pack::{
    PUSH_LEVEL, crc32, list_packs, ofs_delta_offset, orphan_files, pack_index, pack_object_header,
    sync_dir, tree_delta, write_temp, zlib,
};
use super::refs::write_packed_refs;
use super::repack::RepackStats;
use super::{Author, RepoError, io_err, read_blob};
use git2::{ObjectType, Oid, Repository};
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::PathBuf;
use std::sync::Arc;

/// One object made since the last flush.
#[derive(Debug)]
pub(super) struct Pending {
    pub(super) id: Oid,
    pub(super) kind: Kind,
    data: Arc<[u8]>,
    /// For trees: the folder they are (`""` for a root), so that the pack
    /// can store a folder's later versions as deltas against its first.
    folder: Option<String>,
}

/// Trees the writer has made or read, by id, up to a byte budget.
#[derive(Debug, Default)]
pub(super) struct TreeCache {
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
    /// The handle reads go through, opened by the writer itself and
    /// replaced after each repack: a handle keeps the packs it has read
    /// open, and a removed pack's disk space is only freed when the last
    /// handle on it closes.
    pub(super) handle: Repository,
    /// The caller's handle, only borrowed (never read through, see `handle`).
    pub(super) _caller: std::marker::PhantomData<&'r Repository>,
    /// Sizes of the packs in the folder, counted at start and kept since.
    pub(super) pack_sizes: Vec<u64>,
    pub(super) path: PathBuf,
    /// Objects created since the last flush, in creation order.
    pub(super) pending: Vec<Pending>,
    pub(super) by_id: HashMap<Oid, usize>,
    pub(super) trees: TreeCache,
    /// When the repack may next be tried, after failures (see
    /// [`RepoWriter::repack_if_needed`]).
    pub(super) repack_backoff: super::repack::Backoff,
    /// Since when writes have failed for a full disk (logged once).
    pub(super) disk_full_since: Option<std::time::Instant>,
    /// The repack running on its own thread, if any
    /// ([`RepoWriter::repack_in_background`]).
    pub(super) background: Option<std::thread::JoinHandle<Result<RepackStats, RepoError>>>,
}

impl Drop for RepoWriter<'_> {
    /// A writer that goes (the hub stops, or its thread panicked and is
    /// restarted) waits for its repack first: the next writer's start
    /// removes unindexed packs and temporary files, which a running repack
    /// may be about to rename.
    fn drop(&mut self) {
        self.wait_for_repack();
    }
}

impl std::fmt::Debug for RepoWriter<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RepoWriter")
            .field("path", &self.path)
            .field("pending", &self.pending.len())
            .finish()
    }
}

impl<'r> RepoWriter<'r> {
    /// A writer over `repo`. Only one may exist per repository (the data
    /// folder's lock, [`super::DataLock`], sees to it across processes).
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
        super::refs::clear_stale_lock(&path)?;
        let pack_sizes = list_packs(&dir)?.iter().map(|p| p.size).collect();
        Ok(RepoWriter {
            handle: Repository::open_bare(&path)?,
            _caller: std::marker::PhantomData,
            pack_sizes,
            path,
            pending: Vec::new(),
            by_id: HashMap::new(),
            trees: TreeCache::default(),
            repack_backoff: super::repack::Backoff::default(),
            disk_full_since: None,
            background: None,
        })
    }

    /// The repository (a handle that sees the packs as they are now).
    pub fn repo(&self) -> &Repository {
        &self.handle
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
        Ok(self.put_tree_bytes(Vec::new(), ""))
    }

    fn put_tree_bytes(&mut self, bytes: Vec<u8>, folder: &str) -> Oid {
        let bytes: Arc<[u8]> = bytes.into();
        let id = self.add(Kind::Tree, Arc::clone(&bytes), Some(folder.to_owned()));
        if let Some(tree) = TreeObj::parse(bytes) {
            self.trees.put(id, tree);
        }
        id
    }

    fn read_tree(&mut self, id: Oid) -> Result<TreeObj, RepoError> {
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

    pub(super) fn damaged(&self, message: String) -> RepoError {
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
        update_tree(self, base, changes)
    }

    /// Creates a commit without moving any ref.
    pub fn commit(
        &mut self,
        tree: Oid,
        parents: &[Oid],
        author: &Author,
        message: &str,
    ) -> Result<Oid, RepoError> {
        let text = commit_bytes(tree, parents, author, message)?;
        Ok(self.add(Kind::Commit, text.into(), None))
    }

    /// Makes every object created since the last flush durable as one pack,
    /// then publishes `refs` (the complete set of refs) durably.
    ///
    /// A failure leaves no file behind (temporary files are removed) and
    /// the refs as they were; a full disk is [`RepoError::is_disk_full`],
    /// logged once until a flush succeeds again.
    pub fn flush(&mut self, refs: &BTreeMap<String, Oid>) -> Result<(), RepoError> {
        let result = if self.pending.is_empty() {
            Ok(())
        } else {
            self.write_pack()
        }
        .and_then(|()| write_packed_refs(&self.path, refs));
        match (&result, self.disk_full_since) {
            (Err(e), None) if e.is_disk_full() => {
                tracing::error!(repository = %self.path.display(), error = %e, "the disk is full: writes are refused (507) until space is freed; nothing acknowledged is lost");
                self.disk_full_since = Some(std::time::Instant::now());
            }
            (Ok(()), Some(since)) => {
                tracing::info!(repository = %self.path.display(), after_s = since.elapsed().as_secs(), "the disk has room again: writes resume");
                self.disk_full_since = None;
            }
            _ => {}
        }
        result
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
    /// and the folder. Objects are compressed at zlib's fastest level (CPU
    /// is what a push waits for); a folder's later trees are deltas against
    /// its first tree in the pack, so a commit costs the entries it
    /// changed, not the folder's size. Blobs become deltas of their earlier
    /// versions when packs are folded ([`super::repack`]).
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
                            zlib(&mut pack, &delta, PUSH_LEVEL);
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
                zlib(&mut pack, &p.data, PUSH_LEVEL);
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
        // Not `*.idx`: git reads every such file as an index, and a crash
        // mid-write would leave a truncated one that fails fsck. A failure
        // removes both (the guards' drop).
        let tmp_pack = write_temp(dir.join(format!("tmp_pack_{name}")), &pack)?;
        let tmp_idx = write_temp(dir.join(format!("tmp_idx_{name}")), &idx)?;
        // The pack before its index: readers find packs by their index.
        tmp_pack.rename_to(&dir.join(format!("pack-{name}.pack")))?;
        let renamed = tmp_idx.rename_to(&dir.join(format!("pack-{name}.idx")));
        if let Err(e) = renamed {
            // An unindexed pack is an orphan; take its space back now.
            let _ = std::fs::remove_file(dir.join(format!("pack-{name}.pack")));
            return Err(e);
        }
        sync_dir(&dir)?;
        self.pending.clear();
        self.by_id.clear();
        self.pack_sizes.push(pack.len() as u64);
        Ok(())
    }

    /// Packs in the repository, as this writer counts them.
    pub fn pack_count(&self) -> usize {
        self.pack_sizes.len()
    }
}

impl Trees for RepoWriter<'_> {
    fn tree(&mut self, id: Oid) -> Result<TreeObj, RepoError> {
        self.read_tree(id)
    }

    fn put_tree(&mut self, bytes: Vec<u8>, folder: &str) -> Oid {
        self.put_tree_bytes(bytes, folder)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{
        MAIN_REF, blob_at, history, list_folder, open, open_or_init, read_refs, robot_ref,
    };
    use super::*;
    use std::path::Path;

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
}
