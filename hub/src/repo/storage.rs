//! What the writer needs of a repository, as one small trait: objects
//! (blobs, commits), trees edited by path, and making a batch durable (one
//! pack, then the refs). [`RepoWriter`] is the git implementation;
//! [`MemStorage`] keeps everything in memory and makes the same object ids,
//! so the writer's logic is tested against both.

use super::objects::{Kind, TreeObj, Trees, commit_bytes, object_id, update_tree};
use super::{Author, RepackStats, RepoError, RepoWriter};
use git2::Oid;
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

/// A fleet repository as the writer uses it. Objects made since the last
/// [`Storage::flush`] are readable at once, and durable only after it.
pub trait Storage {
    /// Stores a blob.
    fn blob(&mut self, data: &[u8]) -> Result<Oid, RepoError>;
    /// A blob's bytes, whether made since the last flush or earlier.
    fn read_blob(&self, id: Oid) -> Result<Vec<u8>, RepoError>;
    /// The empty tree.
    fn empty_tree(&mut self) -> Result<Oid, RepoError>;
    /// `base` with each path set to its blob, or removed for `None`; a
    /// folder left empty disappears.
    fn update_tree(
        &mut self,
        base: Oid,
        changes: &[(String, Option<Oid>)],
    ) -> Result<Oid, RepoError>;
    /// Creates a commit without moving any ref.
    fn commit(
        &mut self,
        tree: Oid,
        parents: &[Oid],
        author: &Author,
        message: &str,
    ) -> Result<Oid, RepoError>;
    /// Makes every object made since the last flush durable, then `refs`
    /// (the complete set of refs). On failure the refs are as they were.
    fn flush(&mut self, refs: &BTreeMap<String, Oid>) -> Result<(), RepoError>;
    /// Drops the objects made since the last flush (a failed batch).
    fn discard(&mut self);
    /// Housekeeping between batches (folding packs): `Ok(Some)` when some
    /// finished, which replaced files readers may hold open.
    fn maintain(&mut self) -> Result<Option<RepackStats>, RepoError>;
    /// Whether housekeeping is under way and [`Storage::maintain`] should
    /// be called again soon, even without new writes.
    fn busy(&self) -> bool;
}

impl Storage for RepoWriter<'_> {
    fn blob(&mut self, data: &[u8]) -> Result<Oid, RepoError> {
        RepoWriter::blob(self, data)
    }

    fn read_blob(&self, id: Oid) -> Result<Vec<u8>, RepoError> {
        RepoWriter::read_blob(self, id)
    }

    fn empty_tree(&mut self) -> Result<Oid, RepoError> {
        RepoWriter::empty_tree(self)
    }

    fn update_tree(
        &mut self,
        base: Oid,
        changes: &[(String, Option<Oid>)],
    ) -> Result<Oid, RepoError> {
        RepoWriter::update_tree(self, base, changes)
    }

    fn commit(
        &mut self,
        tree: Oid,
        parents: &[Oid],
        author: &Author,
        message: &str,
    ) -> Result<Oid, RepoError> {
        RepoWriter::commit(self, tree, parents, author, message)
    }

    fn flush(&mut self, refs: &BTreeMap<String, Oid>) -> Result<(), RepoError> {
        RepoWriter::flush(self, refs)
    }

    fn discard(&mut self) {
        let _ = RepoWriter::discard(self);
    }

    fn maintain(&mut self) -> Result<Option<RepackStats>, RepoError> {
        self.repack_in_background(super::REPACK_THRESHOLD)
    }

    fn busy(&self) -> bool {
        self.repacking()
    }
}

/// A repository held in memory: objects by id (git's ids), the refs of the
/// last flush, and how many flushes there were. Nothing is durable; a
/// flush can be made to fail, as a full disk would.
#[derive(Debug, Default)]
pub struct MemStorage {
    objects: HashMap<Oid, (Kind, Arc<[u8]>)>,
    /// Objects made since the last flush, for [`Storage::discard`].
    pending: Vec<Oid>,
    refs: BTreeMap<String, Oid>,
    flushes: usize,
    /// Whether the next flushes fail.
    pub fail_flush: bool,
}

impl MemStorage {
    /// The refs as the last successful flush left them.
    pub fn refs(&self) -> &BTreeMap<String, Oid> {
        &self.refs
    }

    /// Successful flushes so far.
    pub fn flushes(&self) -> usize {
        self.flushes
    }

    fn add(&mut self, kind: Kind, data: Arc<[u8]>) -> Oid {
        let id = object_id(kind, &data);
        if let std::collections::hash_map::Entry::Vacant(e) = self.objects.entry(id) {
            e.insert((kind, data));
            self.pending.push(id);
        }
        id
    }

    fn missing(id: Oid, what: &str) -> RepoError {
        RepoError::Damaged {
            path: "memory".into(),
            message: format!("no {what} {id}"),
        }
    }
}

impl Trees for MemStorage {
    fn tree(&mut self, id: Oid) -> Result<TreeObj, RepoError> {
        match self.objects.get(&id) {
            Some((Kind::Tree, data)) => {
                TreeObj::parse(Arc::clone(data)).ok_or_else(|| Self::missing(id, "parsable tree"))
            }
            _ => Err(Self::missing(id, "tree")),
        }
    }

    fn put_tree(&mut self, bytes: Vec<u8>, _folder: &str) -> Oid {
        self.add(Kind::Tree, bytes.into())
    }
}

impl Storage for MemStorage {
    fn blob(&mut self, data: &[u8]) -> Result<Oid, RepoError> {
        Ok(self.add(Kind::Blob, data.into()))
    }

    fn read_blob(&self, id: Oid) -> Result<Vec<u8>, RepoError> {
        match self.objects.get(&id) {
            Some((Kind::Blob, data)) => Ok(data.to_vec()),
            _ => Err(Self::missing(id, "blob")),
        }
    }

    fn empty_tree(&mut self) -> Result<Oid, RepoError> {
        Ok(self.put_tree(Vec::new(), ""))
    }

    fn update_tree(
        &mut self,
        base: Oid,
        changes: &[(String, Option<Oid>)],
    ) -> Result<Oid, RepoError> {
        update_tree(self, base, changes)
    }

    fn commit(
        &mut self,
        tree: Oid,
        parents: &[Oid],
        author: &Author,
        message: &str,
    ) -> Result<Oid, RepoError> {
        let text = commit_bytes(tree, parents, author, message)?;
        Ok(self.add(Kind::Commit, text.into()))
    }

    fn flush(&mut self, refs: &BTreeMap<String, Oid>) -> Result<(), RepoError> {
        if self.fail_flush {
            return Err(RepoError::DiskFull {
                path: "memory".into(),
                source: std::io::Error::new(std::io::ErrorKind::StorageFull, "fail_flush is set"),
            });
        }
        self.pending.clear();
        self.refs = refs.clone();
        self.flushes += 1;
        Ok(())
    }

    fn discard(&mut self) {
        for id in self.pending.drain(..) {
            self.objects.remove(&id);
        }
    }

    fn maintain(&mut self) -> Result<Option<RepackStats>, RepoError> {
        Ok(None)
    }

    fn busy(&self) -> bool {
        false
    }
}
