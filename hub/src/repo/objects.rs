//! Git objects as the writer makes them: ids, and tree objects it can
//! search and splice without going through libgit2.

use git2::Oid;
use std::sync::Arc;

/// Git object types as pack entries number them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    Commit = 1,
    Tree = 2,
    Blob = 3,
}

impl Kind {
    pub(super) fn name(self) -> &'static str {
        match self {
            Kind::Commit => "commit",
            Kind::Tree => "tree",
            Kind::Blob => "blob",
        }
    }
}

/// The id git gives an object: SHA-1 of `{kind} {len}\0{data}`.
pub(super) fn object_id(kind: Kind, data: &[u8]) -> Oid {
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
pub(super) struct TreeObj {
    pub(super) bytes: Arc<[u8]>,
    /// Per entry: start offset and the offset of the NUL after its name;
    /// the entry's 20-byte id follows the NUL.
    pub(super) entries: Arc<[(u32, u32)]>,
}

pub(super) const BLOB_MODE: &[u8] = b"100644";
pub(super) const TREE_MODE: &[u8] = b"40000";

impl TreeObj {
    pub(super) fn parse(bytes: Arc<[u8]>) -> Option<TreeObj> {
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

    pub(super) fn len(&self) -> usize {
        self.entries.len()
    }

    pub(super) fn entry(&self, i: usize) -> &[u8] {
        let (start, nul) = self.entries[i];
        &self.bytes[start as usize..nul as usize + 21]
    }

    pub(super) fn name(&self, i: usize) -> &[u8] {
        let (start, nul) = self.entries[i];
        let e = &self.bytes[start as usize..nul as usize];
        let space = e.iter().position(|b| *b == b' ').unwrap_or(0);
        &e[space + 1..]
    }

    pub(super) fn is_tree(&self, i: usize) -> bool {
        let (start, _) = self.entries[i];
        self.bytes[start as usize..].starts_with(b"40000 ")
    }

    pub(super) fn id(&self, i: usize) -> Oid {
        let (_, nul) = self.entries[i];
        let at = nul as usize + 1;
        Oid::from_bytes(&self.bytes[at..at + 20]).expect("20 bytes")
    }

    /// Compares entry `i` with `(name, is_tree)` in git's tree order
    /// (a tree sorts as if its name ended in `/`).
    pub(super) fn cmp_entry(&self, i: usize, name: &[u8], is_tree: bool) -> std::cmp::Ordering {
        git_order(self.name(i), self.is_tree(i), name, is_tree)
    }

    /// The index of the entry called `name`, of either type.
    pub(super) fn find(&self, name: &[u8]) -> Option<usize> {
        [false, true].into_iter().find_map(|is_tree| {
            let i = self.partition(name, is_tree);
            (i < self.len() && self.name(i) == name && self.is_tree(i) == is_tree).then_some(i)
        })
    }

    /// How many entries sort before `(name, is_tree)`.
    pub(super) fn partition(&self, name: &[u8], is_tree: bool) -> usize {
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

pub(super) fn git_order(a: &[u8], a_tree: bool, b: &[u8], b_tree: bool) -> std::cmp::Ordering {
    let a_end: &[u8] = if a_tree { b"/" } else { b"" };
    let b_end: &[u8] = if b_tree { b"/" } else { b"" };
    a.iter().chain(a_end).cmp(b.iter().chain(b_end))
}
