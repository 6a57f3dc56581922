//! The move of a fleet repository written with the earlier flat layout
//! (`{kind}/{id}.nt`) to the sharded one (`{kind}/{shard}/{id}.nt`,
//! docs/reference/repository.md), made once by [`crate::fleet::Fleet::open`]
//! before anything reads the repository's head.
//!
//! The one thing to know before changing it: the move is a single commit on
//! main, published by the same durable flush as every push (pack fsynced,
//! then `packed-refs` renamed), so a crash leaves main either all flat (the
//! next open moves it again) or all sharded, never a mix; and it changes no
//! item's bytes, so its trailer block names no items and the index (blobs
//! by item, not by path) reads the same history before and after.

use crate::fleet::FleetError;
use crate::index::Trailers;
use crate::repo::{self, Author, MAIN_REF, RepoWriter};
use fleetkb_core::ids::{ItemKind, ItemRef, RepoLayout};
use git2::{Oid, Repository};
use std::collections::{BTreeMap, HashMap};

/// What [`move_to_sharded`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Moved {
    /// The commit that moved them, now main's head.
    pub commit: Oid,
    /// Item files moved.
    pub items: usize,
}

/// Moves every item file on main that is still at its flat path to its
/// sharded path, as one commit authored by the hub; `refs` (every ref, as
/// read from disk) gets the new head. Does nothing (`None`) when main has no
/// flat item files, so calling it on every open is safe.
pub fn move_to_sharded(
    repo: &Repository,
    refs: &mut BTreeMap<String, Oid>,
    now: i64,
    fleet: &str,
) -> Result<Option<Moved>, FleetError> {
    let Some(head) = refs.get(MAIN_REF).copied() else {
        return Ok(None);
    };
    let tree = repo::commit_info(repo, head)?.tree;
    let mut changes: Vec<(String, Option<Oid>)> = Vec::new();
    let mut moved = 0;
    for kind in ItemKind::ALL {
        let entries = repo::list_folder(repo, tree, kind.as_str())?;
        // Sharded files already there (a repository half written by other
        // tools), read folder by folder: one lookup per item would read
        // the whole flat folder each time.
        let mut sharded: HashMap<String, Oid> = HashMap::new();
        for (name, _) in &entries {
            if let Some(shard) = name.strip_suffix('/') {
                let folder = format!("{kind}/{shard}");
                for (file, blob) in repo::list_folder(repo, tree, &folder)? {
                    sharded.insert(format!("{folder}/{file}"), blob);
                }
            }
        }
        for (name, blob) in entries {
            let path = format!("{kind}/{name}");
            // Shard folders are listed as `{name}/` and files that are not
            // items are left where they are.
            let Some((item, RepoLayout::Flat)) = ItemRef::locate_repo_path(&path) else {
                continue;
            };
            changes.push((path, None));
            let target = item.repo_path();
            match sharded.get(&target) {
                Some(there) if *there != blob => {
                    tracing::warn!(%item, flat = %blob, sharded = %there, "an item is at both its flat and its sharded path with different content; the sharded file is kept");
                }
                Some(_) => {}
                None => changes.push((target, Some(blob))),
            }
            moved += 1;
        }
    }
    if moved == 0 {
        return Ok(None);
    }
    let mut w = RepoWriter::new(repo)?;
    let new_tree = w.update_tree(tree, &changes)?;
    let author = Author {
        name: "fleetkb-hub".into(),
        email: "hub@fleetkb.invalid".into(),
        time: now,
    };
    let text = format!(
        "move {moved} item file(s) of fleet {fleet} to the sharded layout\n\n\
         Each item moves from {{kind}}/{{id}}.nt to {{kind}}/{{shard}}/{{id}}.nt, \
         {{shard}} being the first two hex digits of the SHA-256 of its id, \
         so that no folder grows with the fleet. No item's content changes."
    );
    let message = Trailers::default().message(&text);
    let commit = w.commit(new_tree, &[head], &author, &message)?;
    let mut next = refs.clone();
    next.insert(MAIN_REF.to_owned(), commit);
    w.flush(&next)?;
    *refs = next;
    tracing::info!(fleet, items = moved, %commit, "moved the repository to the sharded layout");
    Ok(Some(Moved {
        commit,
        items: moved,
    }))
}
