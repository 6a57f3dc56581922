//! The fleet's items on disk: `synced/{kind}/{id}.nt` (as last pulled) and
//! `staged/{kind}/{id}.nt` (the robot's changes waiting to be pushed).
//!
//! The one thing to know: a staged file is the only copy of a change the
//! fleet has not seen, so it is written atomically (see `crate::fsio`)
//! before the call that stages it returns, and it is removed only by
//! [`super::Kb::clear_staged`] after a push (in one batch with the sync's
//! own files). A staged file starts with a
//! header line, `# fleetkb-staged put` or `# fleetkb-staged delete`; the rest
//! of a put is the item's canonical N-Triples.

use super::KbError;
use crate::fsio;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemKind, ItemRef};
use fleetkb_core::limits::{InputLimits, OverLimit};
use fleetkb_core::rdf_input::RdfSyntax;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const PUT_HEADER: &str = "# fleetkb-staged put";
const DELETE_HEADER: &str = "# fleetkb-staged delete";

/// One staged change of an item.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Staged {
    /// Replace (or create) the item with this graph.
    Put(CanonicalGraph),
    /// Delete the item.
    Delete,
}

/// The file of an item under `root` (`synced` or `staged`).
pub(crate) fn item_path(root: &Path, item: &ItemRef) -> PathBuf {
    root.join(item.kind.as_str())
        .join(format!("{}.nt", item.id))
}

/// The file of an item relative to `synced` or `staged`.
pub(crate) fn rel_path(item: &ItemRef) -> PathBuf {
    item_path(Path::new(""), item)
}

/// Walks `root/{kind}/{id}.nt`, refusing anything else.
fn walk(root: &Path) -> Result<Vec<(ItemRef, PathBuf)>, KbError> {
    let mut out = Vec::new();
    for (path, name, is_dir) in fsio::list(root)? {
        let kind: ItemKind = match name.parse() {
            Ok(k) if is_dir => k,
            _ => {
                return Err(KbError::UnexpectedFile {
                    path,
                    why: "expected a folder named after an item kind".into(),
                });
            }
        };
        for (path, name, is_dir) in fsio::list(&path)? {
            let item = name
                .strip_suffix(".nt")
                .filter(|_| !is_dir)
                .and_then(|id| ItemRef::parse(kind.as_str(), id).ok());
            match item {
                Some(item) => out.push((item, path)),
                None => {
                    return Err(KbError::UnexpectedFile {
                        path,
                        why: "expected {id}.nt with a valid item id".into(),
                    });
                }
            }
        }
    }
    Ok(out)
}

/// An item file read: its graph, or the limit it breaks (the file is
/// otherwise fine, and is skipped rather than fatal).
enum Read<T> {
    Loaded(T),
    Oversized(OverLimit),
}

fn parse_nt(
    path: &Path,
    text: &[u8],
    line_offset: u64,
    genid: &str,
    limits: &InputLimits,
) -> Result<Read<CanonicalGraph>, KbError> {
    match CanonicalGraph::parse_with(text, RdfSyntax::NTriples, genid, limits) {
        Ok(g) => Ok(Read::Loaded(g)),
        Err(e) => match e.over_limit {
            Some(over) => Ok(Read::Oversized(over)),
            None => {
                let (line, column) = e.position.unwrap_or((1, 1));
                Err(KbError::Corrupt {
                    path: path.to_owned(),
                    line: line + line_offset,
                    column,
                    message: e.message,
                })
            }
        },
    }
}

/// Items of a folder that were not loaded because they break the limits.
pub(crate) type Oversized = Vec<(ItemRef, OverLimit)>;

/// Every synced item within `limits`, and those beyond them.
pub(crate) fn load_synced(
    root: &Path,
    genid: &str,
    limits: &InputLimits,
) -> Result<(BTreeMap<ItemRef, CanonicalGraph>, Oversized), KbError> {
    let mut out = BTreeMap::new();
    let mut oversized = Vec::new();
    for (item, path) in walk(root)? {
        let data = fsio::read(&path)?;
        match parse_nt(&path, &data, 0, genid, limits)? {
            Read::Loaded(g) => {
                out.insert(item, g);
            }
            Read::Oversized(over) => oversized.push((item, over)),
        }
    }
    Ok((out, oversized))
}

/// Every staged change within `limits`, and those beyond them.
pub(crate) fn load_staged(
    root: &Path,
    genid: &str,
    limits: &InputLimits,
) -> Result<(BTreeMap<ItemRef, Staged>, Oversized), KbError> {
    let mut out = BTreeMap::new();
    let mut oversized = Vec::new();
    for (item, path) in walk(root)? {
        let data = fsio::read(&path)?;
        let (header, rest) = match data.iter().position(|b| *b == b'\n') {
            Some(i) => (&data[..i], &data[i + 1..]),
            None => (&data[..], &[][..]),
        };
        let header = String::from_utf8_lossy(header);
        let change = match header.trim_end() {
            PUT_HEADER => match parse_nt(&path, rest, 1, genid, limits)? {
                Read::Loaded(g) => Staged::Put(g),
                Read::Oversized(over) => {
                    oversized.push((item, over));
                    continue;
                }
            },
            DELETE_HEADER if rest.iter().all(u8::is_ascii_whitespace) => Staged::Delete,
            DELETE_HEADER => {
                return Err(KbError::Corrupt {
                    path,
                    line: 2,
                    column: 1,
                    message: "a staged delete holds no triples".into(),
                });
            }
            _ => {
                return Err(KbError::Corrupt {
                    path,
                    line: 1,
                    column: 1,
                    message: format!("expected `{PUT_HEADER}` or `{DELETE_HEADER}`"),
                });
            }
        };
        out.insert(item, change);
    }
    Ok((out, oversized))
}

/// Writes a staged change's file.
pub(crate) fn write_staged(root: &Path, item: &ItemRef, change: &Staged) -> Result<(), KbError> {
    let text = match change {
        Staged::Put(g) => format!("{PUT_HEADER}\n{}", g.to_ntriples()),
        Staged::Delete => format!("{DELETE_HEADER}\n"),
    };
    Ok(fsio::write_atomic(&item_path(root, item), text.as_bytes())?)
}

/// Removes a staged change's file.
pub(crate) fn remove_staged(root: &Path, item: &ItemRef) -> Result<(), KbError> {
    Ok(fsio::remove_durable(&item_path(root, item))?)
}
