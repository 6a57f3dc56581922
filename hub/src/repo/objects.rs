//! Git objects as the writer makes them: ids, and tree objects it can
//! search and splice without going through libgit2.

use super::{Author, RepoError};
use git2::{Oid, Signature, Time};
use std::collections::BTreeMap;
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

/// Where tree edits find the trees they start from and put the trees they
/// make (the writer's pending objects and cache, or the in-memory storage).
pub(super) trait Trees {
    fn tree(&mut self, id: Oid) -> Result<TreeObj, RepoError>;
    /// Stores a tree's bytes; `folder` is its path (`""` for a root).
    fn put_tree(&mut self, bytes: Vec<u8>, folder: &str) -> Oid;
}

/// One change of [`update_tree`] at one folder level.
enum Edit<'a> {
    Set(Oid),
    Remove,
    /// Changes below a sub-folder: paths relative to it.
    Sub(Vec<(&'a str, Option<Oid>)>),
}

/// `base` with each path set to its blob, or removed for `None`; a
/// folder left empty disappears, as git keeps no empty trees.
pub(super) fn update_tree(
    s: &mut impl Trees,
    base: Oid,
    changes: &[(String, Option<Oid>)],
) -> Result<Oid, RepoError> {
    if changes.is_empty() {
        return Ok(base);
    }
    let changes: Vec<(&str, Option<Oid>)> = changes.iter().map(|(p, b)| (p.as_str(), *b)).collect();
    Ok(update_folder(s, Some(base), &changes, "")?.unwrap_or_else(|| s.put_tree(Vec::new(), "")))
}

/// The new tree of `folder` (`None`: it became empty).
fn update_folder(
    s: &mut impl Trees,
    base: Option<Oid>,
    changes: &[(&str, Option<Oid>)],
    folder: &str,
) -> Result<Option<Oid>, RepoError> {
    let empty = TreeObj {
        bytes: Arc::from(Vec::new()),
        entries: Arc::from(Vec::new()),
    };
    let old = match base {
        Some(b) => s.tree(b)?,
        None => empty,
    };
    // The edits of this level, last change of a name winning.
    let mut edits: BTreeMap<&str, Edit<'_>> = BTreeMap::new();
    for (path, blob) in changes {
        match path.split_once('/') {
            Some((dir, rest)) => match edits.entry(dir).or_insert_with(|| Edit::Sub(Vec::new())) {
                Edit::Sub(v) => v.push((rest, *blob)),
                e => *e = Edit::Sub(vec![(rest, *blob)]),
            },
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
                if let Some(id) = update_folder(s, sub_base, &sub, &path)? {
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
    Ok(Some(s.put_tree(out, folder)))
}

/// A commit object's bytes (libgit2's checks of the name and email).
pub(super) fn commit_bytes(
    tree: Oid,
    parents: &[Oid],
    author: &Author,
    message: &str,
) -> Result<Vec<u8>, RepoError> {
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
    Ok(text.into_bytes())
}
