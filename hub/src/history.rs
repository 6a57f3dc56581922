//! The index read from commits: the whole of main's history when a fleet
//! opens ([`build_index`]), or only the commits a fetch brought on top of
//! what the index knows ([`extend`], a read replica's fast-forward).
//!
//! Both read each commit the same way ([`Versioning::read`], [`step`]),
//! both take main's tree as the truth for items ([`repairs`]) and read
//! conflict records the same way ([`read_conflict`]), so an index extended
//! commit by commit equals one rebuilt from the whole history. [`extend`]
//! costs the new commits and what changed between the two heads, not the
//! fleet's history; its output is the writer's own index updates (what a
//! push produces), applied to the working and the published index alike.

use crate::fleet::FleetError;
use crate::index::{
    ConflictEntry, ConflictRecord, Index, MainEntry, PatchRecord, PushOutcome, TrailerFormat,
    Trailers,
};
use crate::repo::{self, CommitInfo, MAIN_REF, RepoError};
use crate::writer::Update;
use fleetkb_core::ids::ItemRef;
use git2::{Oid, Repository};
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};

/// Rebuilds the index from main's history, its refs and its `conflicts/`.
///
/// Trailers are read only from a commit's final paragraph ([`Trailers::parse`]);
/// a block without the version line is trusted only on commits that do not
/// descend from a versioned one (they predate the format). A commit whose
/// block is missing, malformed or untrusted is logged and indexed from its
/// tree instead (its diff against its first parent). Last, main's tree is
/// the truth: every item on it must be in the index with its blob and vice
/// versa; a disagreement is logged and repaired from the tree, never fatal.
pub(crate) fn build_index(
    repo: &Repository,
    refs: &BTreeMap<String, Oid>,
) -> Result<Index, FleetError> {
    let head = refs
        .get(MAIN_REF)
        .copied()
        .ok_or_else(|| FleetError::Store("main is missing".into()))?;
    let mut chain = HashSet::new();
    let mut at = Some(head);
    while let Some(c) = at {
        chain.insert(c);
        at = repo.find_commit(c)?.parent_ids().next();
    }
    let mut ix = Index::default();
    let mut resolved_in: HashMap<String, String> = HashMap::new();
    let mut versioning = Versioning::default();
    for c in repo::history(repo, &[head])? {
        match step(repo, &c, chain.contains(&c.id), &mut versioning)? {
            Step::Main {
                entry,
                patch,
                resolved,
            } => {
                if let Some(p) = patch {
                    let (key, record) = *p;
                    ix.patches.insert(key, record);
                }
                for r in resolved {
                    resolved_in.insert(r, c.id.to_string());
                }
                ix.push_main(entry);
            }
            Step::Side { parent, items } => {
                ix.push_side(c.id, c.tree, parent, &items);
            }
            Step::Root => {}
        }
    }
    for (name, target) in refs {
        if let Some(robot) = name.strip_prefix("refs/robots/") {
            ix.robots.insert(robot.to_owned(), *target);
        }
    }
    let Some(tree) = ix.head().map(|e| e.tree) else {
        return Ok(ix);
    };
    let on_tree: BTreeMap<ItemRef, Oid> =
        crate::fleet::tree_items(repo, tree)?.into_iter().collect();
    let mut truth: BTreeMap<ItemRef, Option<Oid>> =
        ix.head_items.keys().map(|i| (i.clone(), None)).collect();
    truth.extend(on_tree.into_iter().map(|(i, b)| (i, Some(b))));
    for (item, blob) in repairs(&truth, |i| ix.head_items.get(i).copied()) {
        ix.correct_head(&item, blob);
    }
    for (folder, _) in repo::list_folder(repo, tree, "conflicts")? {
        let Some(id) = folder.strip_suffix('/') else {
            continue;
        };
        if let Some(mut entry) = read_conflict(repo, tree, id)? {
            entry.resolved_in = resolved_in.get(id).cloned();
            ix.conflicts.insert(id.to_owned(), entry);
        }
    }
    Ok(ix)
}

/// Items a commit changed, with their new blob (`None`: removed).
pub(crate) type Changed = Vec<(ItemRef, Option<Oid>)>;

/// What a fast-forward of `working` to `refs` changes in the index.
pub(crate) struct Extension {
    /// The writer's updates, in order.
    pub updates: Vec<Update>,
    /// The new commits on main, oldest first, with the items each changed.
    pub main: Vec<(CommitInfo, Changed)>,
}

/// The index updates that take `working` to the index of `refs`, reading
/// only the commits after `working`'s main. `None` when that is not a
/// plain extension (main's new head does not have the old one on its
/// first-parent chain, a robot ref or a conflict record went away): then
/// the caller rebuilds with [`build_index`].
pub(crate) fn extend(
    repo: &Repository,
    working: &Index,
    refs: &BTreeMap<String, Oid>,
) -> Result<Option<Extension>, FleetError> {
    let (Some(new_head), Some(old)) = (refs.get(MAIN_REF).copied(), working.head()) else {
        return Ok(None);
    };
    let mut chain = HashSet::new();
    let mut at = new_head;
    while at != old.id {
        if working.knows(at) {
            return Ok(None);
        }
        chain.insert(at);
        match repo.find_commit(at)?.parent_ids().next() {
            Some(p) => at = p,
            None => return Ok(None),
        }
    }
    if working
        .robots
        .keys()
        .any(|r| !refs.contains_key(&repo::robot_ref(r)))
    {
        return Ok(None);
    }
    let mut updates = Vec::new();
    let mut main = Vec::new();
    let mut resolved_in: HashMap<String, String> = HashMap::new();
    // Main's head items as the new commits' trailers leave them.
    let mut after: HashMap<ItemRef, Option<Oid>> = HashMap::new();
    let mut versioning = Versioning::default();
    for c in repo::history_after(repo, new_head, old.id)? {
        match step(repo, &c, chain.contains(&c.id), &mut versioning)? {
            Step::Main {
                entry,
                patch,
                resolved,
            } => {
                if let Some(p) = patch {
                    let (key, record) = *p;
                    updates.push(Update::Patch(key, record));
                }
                for r in resolved {
                    resolved_in.insert(r, c.id.to_string());
                }
                after.extend(entry.items.iter().cloned());
                main.push((c, entry.items.clone()));
                updates.push(Update::Main(entry));
            }
            Step::Side { parent, items } => updates.push(Update::Side {
                id: c.id,
                tree: c.tree,
                parent,
                items,
            }),
            Step::Root => {}
        }
    }
    for (name, target) in refs {
        if let Some(robot) = name.strip_prefix("refs/robots/")
            && working.robots.get(robot) != Some(target)
        {
            updates.push(Update::Robot(robot.to_owned(), *target));
        }
    }
    let new_tree = repo.find_commit(new_head)?.tree_id();
    let changed = repo::diff_blobs(repo, Some(old.tree), new_tree)?;
    // The tree is the truth for what changed between the heads; an item
    // the new trailers named but the tree did not change keeps its blob.
    let mut truth: BTreeMap<ItemRef, Option<Oid>> = after
        .keys()
        .map(|i| (i.clone(), working.head_items.get(i).copied()))
        .collect();
    let mut conflicts: BTreeSet<String> = resolved_in.keys().cloned().collect();
    for (path, blob) in &changed {
        if let Some(item) = ItemRef::from_repo_path(path) {
            truth.insert(item, *blob);
        } else if let Some(id) = path
            .strip_prefix("conflicts/")
            .and_then(|p| p.split_once('/'))
            .map(|(id, _)| id)
        {
            conflicts.insert(id.to_owned());
        }
    }
    let head_now = |i: &ItemRef| match after.get(i) {
        Some(b) => *b,
        None => working.head_items.get(i).copied(),
    };
    for (item, blob) in repairs(&truth, head_now) {
        updates.push(Update::Correct(item, blob));
    }
    for id in conflicts {
        match read_conflict(repo, new_tree, &id)? {
            Some(mut entry) => {
                entry.resolved_in = resolved_in
                    .get(&id)
                    .cloned()
                    .or_else(|| working.conflicts.get(&id)?.resolved_in.clone());
                updates.push(Update::Conflict(Box::new(entry)));
            }
            None if working.conflicts.contains_key(&id) => return Ok(None),
            None => {}
        }
    }
    Ok(Some(Extension { updates, main }))
}

/// What one commit adds to the index.
enum Step {
    /// A commit on main's first-parent chain.
    Main {
        entry: MainEntry,
        /// The push id it applied (member, id), with its outcome.
        patch: Option<Box<((String, String), PatchRecord)>>,
        /// Conflict ids it resolved.
        resolved: Vec<String>,
    },
    /// A robot's commit main reached through a merge.
    Side { parent: Oid, items: Changed },
    /// A parentless commit off main (nothing to index).
    Root,
}

fn step(
    repo: &Repository,
    c: &CommitInfo,
    on_main: bool,
    versioning: &mut Versioning,
) -> Result<Step, FleetError> {
    let t = versioning.read(repo, c)?;
    if !on_main {
        return Ok(match c.parents.first() {
            Some(parent) => Step::Side {
                parent: *parent,
                items: t.items,
            },
            None => Step::Root,
        });
    }
    let patch = t
        .patch
        .as_ref()
        .filter(|p| fleetkb_core::ids::MemberId::new(&p.member).is_ok())
        .map(|p| {
            Box::new((
                (p.member.clone(), p.id.clone()),
                PatchRecord {
                    digest: p.digest.clone(),
                    outcome: PushOutcome {
                        commit: t.push.unwrap_or(c.id).to_string(),
                        head: c.id.to_string(),
                        merged: c.parents.len() > 1,
                        conflicts: t.conflicts.clone(),
                    },
                },
            ))
        });
    Ok(Step::Main {
        patch,
        resolved: t.resolved,
        entry: MainEntry {
            id: c.id,
            tree: c.tree,
            author: c.author.clone(),
            items: t.items,
        },
    })
}

/// Which commits are versioned or descend from one (a legacy block there
/// was not written by a hub of the old format, so it is not trusted).
#[derive(Default)]
struct Versioning {
    known: HashMap<Oid, bool>,
}

impl Versioning {
    /// The commit's trailers as the index trusts them, or its diff against
    /// its first parent when they are not trusted.
    fn read(&mut self, repo: &Repository, c: &CommitInfo) -> Result<Trailers, FleetError> {
        let mut after_versioning = false;
        for p in &c.parents {
            if self.descends_from_versioned(repo, *p)? {
                after_versioning = true;
                break;
            }
        }
        let (trusted, versioned) = match Trailers::parse(&c.message) {
            Ok((t, TrailerFormat::Versioned)) => (Some(t), true),
            Ok((mut t, TrailerFormat::Legacy)) if !after_versioning => {
                // The old block named no member: the pusher is the author.
                if let Some(p) = &mut t.patch {
                    p.member = c.author.clone();
                }
                (Some(t), false)
            }
            Ok((_, TrailerFormat::Legacy)) => {
                tracing::warn!(commit = %c.id, "an unversioned trailer block on a commit after the versioned format; indexed from its tree");
                (None, false)
            }
            Err(e) => {
                tracing::warn!(commit = %c.id, error = %e, "commit trailers not read; indexed from its tree");
                (None, false)
            }
        };
        self.known.insert(c.id, versioned || after_versioning);
        match trusted {
            Some(t) => Ok(t),
            None => Ok(Trailers {
                items: crate::fleet::tree_delta(
                    repo,
                    c.parents
                        .first()
                        .map(|p| repo.find_commit(*p).map(|p| p.tree_id()))
                        .transpose()?,
                    c.tree,
                )?,
                ..Trailers::default()
            }),
        }
    }

    /// Whether `id` has a versioned block or an ancestor that has. Read
    /// commits are known; for one read before (by an earlier extension)
    /// history is walked back to the first versioned block, which on a
    /// hub's history is the commit itself.
    fn descends_from_versioned(&mut self, repo: &Repository, id: Oid) -> Result<bool, FleetError> {
        if let Some(v) = self.known.get(&id) {
            return Ok(*v);
        }
        let found = repo::any_ancestor(repo, id, |message| {
            matches!(Trailers::parse(message), Ok((_, TrailerFormat::Versioned)))
        })?;
        self.known.insert(id, found);
        Ok(found)
    }
}

/// The corrections that make main's head agree with its tree for the
/// items in `truth` (item to its blob on the tree, `None`: not there),
/// `head` giving what the index holds; each is logged.
fn repairs(
    truth: &BTreeMap<ItemRef, Option<Oid>>,
    head: impl Fn(&ItemRef) -> Option<Oid>,
) -> Vec<(ItemRef, Option<Oid>)> {
    let mut out = Vec::new();
    for (item, blob) in truth {
        let indexed = head(item);
        if indexed == *blob {
            continue;
        }
        match blob {
            Some(b) => {
                tracing::warn!(%item, blob = %b, indexed = ?indexed, "main's tree holds an item the commit trailers do not; the tree wins")
            }
            None => {
                tracing::warn!(%item, blob = ?indexed, "the commit trailers name an item main's tree does not hold; ignored")
            }
        }
        out.push((item.clone(), *blob));
    }
    out
}

/// The conflict record `conflicts/{id}/` of a tree with its sides' blobs
/// (`resolved_in` left for the caller); `None` without a `record.json`.
fn read_conflict(
    repo: &Repository,
    tree: Oid,
    id: &str,
) -> Result<Option<ConflictEntry>, FleetError> {
    let files: HashMap<String, Oid> = repo::list_folder(repo, tree, &format!("conflicts/{id}"))?
        .into_iter()
        .collect();
    let Some(record) = files.get("record.json") else {
        return Ok(None);
    };
    let bytes = repo::read_blob(repo, *record)?;
    let record: ConflictRecord = serde_json::from_slice(&bytes).map_err(|e| {
        FleetError::Repo(RepoError::Damaged {
            path: repo.path().to_owned(),
            message: format!("conflicts/{id}/record.json: {e}"),
        })
    })?;
    Ok(Some(ConflictEntry {
        record,
        sides: [
            files.get("base.nt").copied(),
            files.get("ours.nt").copied(),
            files.get("theirs.nt").copied(),
        ],
        resolved_in: None,
    }))
}
