//! Store snapshots: main's item graphs as they were at one commit, saved
//! next to the repository (`{fleet}.git/fleetkb/store-{commit}.bin`, not in
//! git) so that a restart loads the SPARQL store without reading and
//! parsing every item blob.
//!
//! The one thing to know: a snapshot is never trusted over git. The index
//! is always rebuilt from the repository; a snapshot is used only when its
//! commit is on main's first-parent chain and its digest of the items it
//! holds (item and blob, for every item at that commit) equals the one the
//! index computes from git for that commit, and its checksum holds. The
//! items main changed since that commit are then read from git and
//! replace their graphs. Anything else (missing, corrupt, another fleet's
//! or history's commit) is logged and the store is rebuilt from git.
//!
//! The format is ours (oxigraph 0.5 has no binary dump of its in-memory
//! store, and N-Quads costs a full parse per load): little-endian,
//!
//! ```text
//! "FKBSNAP1" | commit (20 bytes) | items digest (32) | terms: u32 | quads: u32
//! terms:  kind u8 (0 IRI, 1 blank, 2 simple literal, 3 language, 4 typed)
//!         then one string (u32 length, UTF-8), two for kinds 3 and 4
//! quads:  subject, predicate, object, graph: u32 term numbers each
//! SHA-256 of everything above (32)
//! ```
//!
//! so a load is one read, one hash and one pass that hands oxigraph
//! borrowed terms: no allocation per quad, no parse.

use crate::index::Index;
use fleetkb_core::ids::{GraphBase, ItemRef};
use git2::Oid;
use oxigraph::model::{
    BlankNodeRef, GraphNameRef, LiteralRef, NamedNodeRef, NamedOrBlankNode, NamedOrBlankNodeRef,
    QuadRef, Term, TermRef,
};
use oxigraph::store::{QuadIter, Store};
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::io::Write;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"FKBSNAP1";
const HEADER: usize = 8 + 20 + 32 + 4 + 4;

/// Why a snapshot was not written or not used.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    #[error("snapshot {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("snapshot {}: {why}", path.display())]
    Corrupt { path: PathBuf, why: String },
    #[error("the store holds a term a snapshot cannot keep: {0}")]
    Unsupported(String),
    #[error("store: {0}")]
    Store(String),
}

/// The folder a fleet's snapshots live in.
pub fn folder(repo: &Path) -> PathBuf {
    repo.join("fleetkb")
}

fn file_name(commit: Oid) -> String {
    format!("store-{commit}.bin")
}

/// The snapshots present, by commit (unreadable names are skipped).
pub fn present(repo: &Path) -> Vec<(Oid, PathBuf)> {
    let Ok(entries) = std::fs::read_dir(folder(repo)) else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let hex = name.strip_prefix("store-")?.strip_suffix(".bin")?;
            Some((Oid::from_str(hex).ok()?, e.path()))
        })
        .collect()
}

/// The digest a snapshot of `items` carries: SHA-256 over
/// `{item} {blob}\n` in item order.
pub fn items_digest<'a>(items: impl IntoIterator<Item = (&'a ItemRef, Oid)>) -> [u8; 32] {
    let mut h = Sha256::new();
    for (item, blob) in items {
        h.update(format!("{item} {blob}\n").as_bytes());
    }
    h.finalize().into()
}

/// The items main held at `commit` (known to the index, on main), with
/// their blobs; what main changed since is in [`Index::changed_since`].
pub fn items_at(index: &Index, commit: Oid) -> Option<BTreeMap<ItemRef, Oid>> {
    let changed = index.changed_since(commit)?;
    let mut out: BTreeMap<ItemRef, Oid> = index
        .head_items
        .iter()
        .filter(|(i, _)| !changed.contains(*i))
        .map(|(i, b)| (i.clone(), *b))
        .collect();
    for item in changed {
        if let Some(blob) = index.item_at(commit, &item) {
            out.insert(item, blob);
        }
    }
    Some(out)
}

/// Writes a snapshot of the item graphs of `items` (main's items at
/// `commit`) from `quads`, atomically (temporary file, fsync, rename),
/// then removes every other snapshot of the fleet. `quads` must be the
/// store exactly as it held main at `commit` (`Store::iter`, which reads
/// one version, called while no write could be published).
pub fn write(
    repo: &Path,
    quads: QuadIter<'_>,
    graph_base: &GraphBase,
    commit: Oid,
    items: &BTreeMap<ItemRef, Oid>,
) -> Result<PathBuf, SnapshotError> {
    let graphs: HashSet<String> = items.keys().map(|i| graph_base.item_graph(i)).collect();
    let mut terms: HashMap<Term, u32> = HashMap::new();
    let mut table: Vec<u8> = Vec::new();
    let mut out: Vec<u8> = Vec::new();
    let mut n_quads: u32 = 0;
    let too_many = || SnapshotError::Unsupported("more than 2^32 terms or quads".into());
    for quad in quads {
        let quad = quad.map_err(|e| SnapshotError::Store(e.to_string()))?;
        let GraphNameRef::NamedNode(g) = quad.graph_name.as_ref() else {
            continue;
        };
        if !graphs.contains(g.as_str()) {
            continue;
        }
        let subject: Term = match quad.subject {
            NamedOrBlankNode::NamedNode(n) => n.into(),
            NamedOrBlankNode::BlankNode(b) => b.into(),
        };
        for term in [
            subject,
            quad.predicate.into(),
            quad.object,
            g.into_owned().into(),
        ] {
            let next = u32::try_from(terms.len()).map_err(|_| too_many())?;
            let id = match terms.get(&term) {
                Some(id) => *id,
                None => {
                    encode_term(&mut table, term.as_ref())?;
                    terms.insert(term, next);
                    next
                }
            };
            out.extend_from_slice(&id.to_le_bytes());
        }
        n_quads = n_quads.checked_add(1).ok_or_else(too_many)?;
    }
    let n_terms = u32::try_from(terms.len()).map_err(|_| too_many())?;
    drop(terms);
    let mut body = Vec::with_capacity(HEADER + table.len() + out.len() + 32);
    body.extend_from_slice(MAGIC);
    body.extend_from_slice(commit.as_bytes());
    body.extend_from_slice(&items_digest(items.iter().map(|(i, b)| (i, *b))));
    body.extend_from_slice(&n_terms.to_le_bytes());
    body.extend_from_slice(&n_quads.to_le_bytes());
    body.append(&mut table);
    body.append(&mut out);
    let sum: [u8; 32] = Sha256::digest(&body).into();
    body.extend_from_slice(&sum);

    let dir = folder(repo);
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| SnapshotError::Io { path, source }
    };
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let path = dir.join(file_name(commit));
    let mut tmp = tempfile::NamedTempFile::new_in(&dir).map_err(io(&dir))?;
    tmp.write_all(&body).map_err(io(&path))?;
    tmp.as_file().sync_all().map_err(io(&path))?;
    tmp.persist(&path).map_err(|e| io(&path)(e.error))?;
    if let Ok(d) = std::fs::File::open(&dir) {
        let _ = d.sync_all();
    }
    for (other, p) in present(repo) {
        if other != commit {
            let _ = std::fs::remove_file(p);
        }
    }
    Ok(path)
}

fn put_str(out: &mut Vec<u8>, s: &str) -> Result<(), SnapshotError> {
    let len = u32::try_from(s.len())
        .map_err(|_| SnapshotError::Unsupported("a term longer than 4 GiB".into()))?;
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(s.as_bytes());
    Ok(())
}

fn encode_term(out: &mut Vec<u8>, term: TermRef<'_>) -> Result<(), SnapshotError> {
    match term {
        TermRef::NamedNode(n) => {
            out.push(0);
            put_str(out, n.as_str())
        }
        TermRef::BlankNode(b) => {
            out.push(1);
            put_str(out, b.as_str())
        }
        TermRef::Literal(l) => {
            if let Some(lang) = l.language() {
                out.push(3);
                put_str(out, l.value())?;
                put_str(out, lang)
            } else if l.datatype() == oxigraph::model::vocab::xsd::STRING {
                out.push(2);
                put_str(out, l.value())
            } else {
                out.push(4);
                put_str(out, l.value())?;
                put_str(out, l.datatype().as_str())
            }
        }
        #[allow(unreachable_patterns)]
        other => Err(SnapshotError::Unsupported(other.to_string())),
    }
}

/// A snapshot file read and checked: its commit, items digest and body.
pub struct Loaded {
    pub commit: Oid,
    pub digest: [u8; 32],
    bytes: Vec<u8>,
    path: PathBuf,
}

/// Reads a snapshot and checks its magic and checksum.
pub fn read(path: &Path) -> Result<Loaded, SnapshotError> {
    let bytes = std::fs::read(path).map_err(|source| SnapshotError::Io {
        path: path.to_owned(),
        source,
    })?;
    let corrupt = |why: &str| SnapshotError::Corrupt {
        path: path.to_owned(),
        why: why.to_owned(),
    };
    if bytes.len() < HEADER + 32 || &bytes[..8] != MAGIC {
        return Err(corrupt("not a fleetkb store snapshot (magic)"));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 32);
    if Sha256::digest(body).as_slice() != sum {
        return Err(corrupt("checksum mismatch"));
    }
    let commit = Oid::from_bytes(&bytes[8..28]).map_err(|_| corrupt("commit id"))?;
    let mut digest = [0u8; 32];
    digest.copy_from_slice(&bytes[28..60]);
    Ok(Loaded {
        commit,
        digest,
        bytes,
        path: path.to_owned(),
    })
}

/// Reads through a snapshot's body, refusing what runs past its end.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl<'a> Cursor<'a> {
    fn corrupt(&self, why: &str) -> SnapshotError {
        SnapshotError::Corrupt {
            path: self.path.to_owned(),
            why: format!("{why} at byte {}", self.at),
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], SnapshotError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|e| *e <= self.bytes.len())
            .ok_or_else(|| self.corrupt("truncated"))?;
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }

    fn u32(&mut self) -> Result<u32, SnapshotError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u8(&mut self) -> Result<u8, SnapshotError> {
        Ok(self.take(1)?[0])
    }

    fn str(&mut self) -> Result<&'a str, SnapshotError> {
        let n = self.u32()? as usize;
        let b = self.take(n)?;
        std::str::from_utf8(b).map_err(|_| self.corrupt("a term is not UTF-8"))
    }

    fn term(&mut self) -> Result<TermRef<'a>, SnapshotError> {
        Ok(match self.u8()? {
            0 => NamedNodeRef::new_unchecked(self.str()?).into(),
            1 => BlankNodeRef::new_unchecked(self.str()?).into(),
            2 => LiteralRef::new_simple_literal(self.str()?).into(),
            3 => {
                let value = self.str()?;
                let lang = self.str()?;
                LiteralRef::new_language_tagged_literal_unchecked(value, lang).into()
            }
            4 => {
                let value = self.str()?;
                LiteralRef::new_typed_literal(value, NamedNodeRef::new_unchecked(self.str()?))
                    .into()
            }
            _ => return Err(self.corrupt("unknown term kind")),
        })
    }
}

/// Inserts a checked snapshot's quads into `store` (one transaction);
/// returns how many.
pub fn load(snapshot: &Loaded, store: &Store) -> Result<u64, SnapshotError> {
    let body = &snapshot.bytes[..snapshot.bytes.len() - 32];
    let mut c = Cursor {
        bytes: body,
        at: HEADER - 8,
        path: &snapshot.path,
    };
    let n_terms = c.u32()? as usize;
    let n_quads = c.u32()? as usize;
    if n_terms > body.len() || n_quads > body.len() / 16 {
        return Err(c.corrupt("counts larger than the file"));
    }
    let mut terms: Vec<TermRef<'_>> = Vec::with_capacity(n_terms);
    for _ in 0..n_terms {
        terms.push(c.term()?);
    }
    let mut t = store
        .start_transaction()
        .map_err(|e| SnapshotError::Store(e.to_string()))?;
    for _ in 0..n_quads {
        let mut at = [TermRef::from(NamedNodeRef::new_unchecked("")); 4];
        for slot in &mut at {
            *slot = *terms
                .get(c.u32()? as usize)
                .ok_or_else(|| c.corrupt("a term number past the table"))?;
        }
        let subject: NamedOrBlankNodeRef<'_> = match at[0] {
            TermRef::NamedNode(n) => n.into(),
            TermRef::BlankNode(b) => b.into(),
            _ => return Err(c.corrupt("a literal as subject")),
        };
        let (TermRef::NamedNode(predicate), TermRef::NamedNode(graph)) = (at[1], at[3]) else {
            return Err(c.corrupt("a predicate or graph that is not an IRI"));
        };
        t.insert(QuadRef::new(subject, predicate, at[2], graph));
    }
    if c.at != body.len() {
        return Err(c.corrupt("bytes after the last quad"));
    }
    t.commit()
        .map_err(|e| SnapshotError::Store(e.to_string()))?;
    Ok(n_quads as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use oxigraph::model::{BlankNode, Literal, NamedNode, Quad};

    fn sample() -> (Store, GraphBase, BTreeMap<ItemRef, Oid>, Vec<String>) {
        let base = GraphBase::new("https://kb.example.org/t/").expect("base");
        let item = ItemRef::parse("experiences", "e1").expect("item");
        let graph = NamedNode::new(base.item_graph(&item)).expect("graph");
        let s = NamedNode::new("http://example.org/s").expect("iri");
        let p = NamedNode::new("http://example.org/p").expect("iri");
        let store = Store::new().expect("store");
        let objects: Vec<Term> = vec![
            NamedNode::new("http://example.org/o").expect("iri").into(),
            BlankNode::new("b0").expect("blank").into(),
            Literal::new_simple_literal("plain \"text\"\n").into(),
            Literal::new_language_tagged_literal("hallo", "de")
                .expect("lang")
                .into(),
            Literal::from(42).into(),
        ];
        for o in objects {
            store
                .insert(&Quad::new(s.clone(), p.clone(), o, graph.clone()))
                .expect("insert");
        }
        store
            .insert(&Quad::new(
                BlankNode::new("b0").expect("b"),
                p.clone(),
                s.clone(),
                graph,
            ))
            .expect("insert");
        // Not an item graph of `items`: never in a snapshot.
        let other = NamedNode::new("https://kb.example.org/t/inferred").expect("iri");
        store
            .insert(&Quad::new(s.clone(), p, s, other))
            .expect("insert");
        let items = BTreeMap::from([(item, Oid::from_bytes(&[7; 20]).expect("oid"))]);
        let mut kept: Vec<String> = store
            .iter()
            .map(|q| q.expect("quad"))
            .filter(|q| !q.graph_name.to_string().ends_with("inferred>"))
            .map(|q| q.to_string())
            .collect();
        kept.sort();
        (store, base, items, kept)
    }

    #[test]
    fn every_term_kind_round_trips_and_only_item_graphs_are_kept() {
        let dir = tempfile::tempdir().expect("dir");
        let (store, base, items, kept) = sample();
        let commit = Oid::from_bytes(&[1; 20]).expect("oid");
        let path = write(dir.path(), store.iter(), &base, commit, &items).expect("write");
        let loaded = read(&path).expect("read");
        assert_eq!(loaded.commit, commit);
        assert_eq!(
            loaded.digest,
            items_digest(items.iter().map(|(i, b)| (i, *b)))
        );
        let again = Store::new().expect("store");
        assert_eq!(load(&loaded, &again).expect("load"), kept.len() as u64);
        let mut back: Vec<String> = again.iter().map(|q| q.expect("q").to_string()).collect();
        back.sort();
        assert_eq!(back, kept);
    }

    #[test]
    fn a_changed_byte_anywhere_is_refused_by_the_checksum() {
        let dir = tempfile::tempdir().expect("dir");
        let (store, base, items, _) = sample();
        let commit = Oid::from_bytes(&[1; 20]).expect("oid");
        let path = write(dir.path(), store.iter(), &base, commit, &items).expect("write");
        let good = std::fs::read(&path).expect("read");
        for at in [0, 9, 30, HEADER, good.len() / 2, good.len() - 1] {
            let mut bad = good.clone();
            bad[at] ^= 1;
            std::fs::write(&path, &bad).expect("write");
            assert!(
                matches!(read(&path), Err(SnapshotError::Corrupt { .. })),
                "byte {at}"
            );
        }
    }

    #[test]
    fn a_new_snapshot_replaces_the_older_ones() {
        let dir = tempfile::tempdir().expect("dir");
        let (store, base, items, _) = sample();
        for n in 1..=3u8 {
            let commit = Oid::from_bytes(&[n; 20]).expect("oid");
            write(dir.path(), store.iter(), &base, commit, &items).expect("write");
        }
        let present = present(dir.path());
        assert_eq!(present.len(), 1);
        assert_eq!(present[0].0, Oid::from_bytes(&[3; 20]).expect("oid"));
    }
}
