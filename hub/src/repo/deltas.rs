//! Which objects of a repack are stored as deltas, and against what.
//!
//! Versions of one path (an item's blob, a folder's tree) differ by a few
//! lines, so each is stored as a delta of an earlier version of the same
//! path, found by walking the folded commits' tree changes (the pack
//! itself knows no paths). Within one path the k-th version's base is the
//! latest earlier version whose index is a multiple of 16^t, t the number
//! of trailing zero hex digits of k: chains stay at most 15 deltas per hex
//! digit of the version count (45 for 4,095 versions) and each version is
//! rewritten against a near one, so a path's versions cost about their
//! changes times the number of hex digits.

use super::RepoError;
use super::objects::{TreeObj, git_order};
use git2::{ObjectType, Oid, Repository};
use std::collections::{HashMap, HashSet};
use std::sync::Arc;

/// The versions of one path that a repack folds, oldest first.
#[derive(Debug)]
pub(super) struct Group {
    /// Trees (a folder's versions) rather than blobs.
    pub(super) tree: bool,
    pub(super) versions: Vec<Oid>,
}

/// The index of version `k`'s base within its group (`k` > 0).
pub(super) fn base_index(k: usize) -> usize {
    let digits = k.trailing_zeros() / 4;
    k - (1usize << (4 * digits))
}

/// Trees read while planning, dropped when they pass a byte budget.
struct Trees {
    map: HashMap<Oid, TreeObj>,
    bytes: usize,
}

const PLAN_TREE_BYTES: usize = 64 << 20;

impl Trees {
    fn get(&mut self, odb: &git2::Odb<'_>, id: Oid) -> Result<TreeObj, RepoError> {
        if let Some(t) = self.map.get(&id) {
            return Ok(t.clone());
        }
        let o = odb.read(id)?;
        let bytes: Arc<[u8]> = o.data().into();
        let tree = TreeObj::parse(bytes).ok_or_else(|| RepoError::Damaged {
            path: std::path::PathBuf::from(id.to_string()),
            message: format!("tree {id} does not parse"),
        })?;
        if self.bytes > PLAN_TREE_BYTES {
            self.map.clear();
            self.bytes = 0;
        }
        self.bytes += tree.bytes.len();
        self.map.insert(id, tree.clone());
        Ok(tree)
    }
}

struct Planner<'a> {
    fold: &'a HashSet<Oid>,
    paths: HashMap<String, usize>,
    groups: Vec<Group>,
    planned: HashSet<Oid>,
    trees: Trees,
}

impl Planner<'_> {
    fn note(&mut self, path: &str, id: Oid, tree: bool) {
        if !self.fold.contains(&id) || self.planned.contains(&id) {
            return;
        }
        self.planned.insert(id);
        let n = self.groups.len();
        let g = *self.paths.entry(path.to_owned()).or_insert(n);
        if g == n {
            self.groups.push(Group {
                tree,
                versions: Vec::new(),
            });
        }
        self.groups[g].versions.push(id);
    }

    /// Notes every changed path from tree `old` to tree `new`, the old
    /// version first, descending only into folders that changed.
    fn diff(
        &mut self,
        odb: &git2::Odb<'_>,
        old: Option<Oid>,
        new: Oid,
        path: &str,
    ) -> Result<(), RepoError> {
        if old == Some(new) {
            return Ok(());
        }
        if let Some(o) = old {
            self.note(path, o, true);
        }
        self.note(path, new, true);
        let new_t = self.trees.get(odb, new)?;
        let old_t = match old {
            Some(o) => Some(self.trees.get(odb, o)?),
            None => None,
        };
        let join = |name: &[u8]| {
            let name = String::from_utf8_lossy(name);
            if path.is_empty() {
                name.into_owned()
            } else {
                format!("{path}/{name}")
            }
        };
        let mut i = 0;
        for j in 0..new_t.len() {
            let (name, is_tree, id) = (new_t.name(j), new_t.is_tree(j), new_t.id(j));
            let mut old_id = None;
            if let Some(o) = &old_t {
                while i < o.len()
                    && git_order(o.name(i), o.is_tree(i), name, is_tree) == std::cmp::Ordering::Less
                {
                    i += 1;
                }
                if i < o.len() && o.name(i) == name && o.is_tree(i) == is_tree {
                    old_id = Some(o.id(i));
                }
            }
            if old_id == Some(id) {
                continue;
            }
            let child = join(name);
            if is_tree {
                self.diff(odb, old_id, id, &child)?;
            } else {
                if let Some(o) = old_id {
                    self.note(&child, o, false);
                }
                self.note(&child, id, false);
            }
        }
        Ok(())
    }
}

/// The groups of versions among `fold` (the objects a repack folds) with
/// at least two versions, found from the commits among them.
pub(super) fn plan(repo: &Repository, fold: &HashSet<Oid>) -> Result<Vec<Group>, RepoError> {
    let odb = repo.odb()?;
    let mut commits: HashMap<Oid, (Oid, Option<Oid>)> = HashMap::new();
    for id in fold {
        if let Ok((_, ObjectType::Commit)) = odb.read_header(*id) {
            let c = repo.find_commit(*id)?;
            commits.insert(*id, (c.tree_id(), c.parent_ids().next()));
        }
    }
    // Parents before children (depth-first over first parents in the fold).
    let mut order = Vec::with_capacity(commits.len());
    let mut done: HashSet<Oid> = HashSet::with_capacity(commits.len());
    let mut ids: Vec<Oid> = commits.keys().copied().collect();
    ids.sort_unstable();
    for start in ids {
        let mut chain = Vec::new();
        let mut at = Some(start);
        while let Some(c) = at {
            if done.contains(&c) || !commits.contains_key(&c) {
                break;
            }
            done.insert(c);
            chain.push(c);
            at = commits[&c].1;
        }
        order.extend(chain.into_iter().rev());
    }
    let mut p = Planner {
        fold,
        paths: HashMap::new(),
        groups: Vec::new(),
        planned: HashSet::new(),
        trees: Trees {
            map: HashMap::new(),
            bytes: 0,
        },
    };
    for c in order {
        let (tree, parent) = commits[&c];
        let parent_tree = match parent {
            Some(pc) => match commits.get(&pc) {
                Some((t, _)) => Some(*t),
                None => Some(repo.find_commit(pc)?.tree_id()),
            },
            None => None,
        };
        p.diff(&odb, parent_tree, tree, "")?;
    }
    Ok(p.groups
        .into_iter()
        .filter(|g| g.versions.len() > 1)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_bases_stay_near_and_chains_short() {
        assert_eq!(base_index(1), 0);
        assert_eq!(base_index(2), 1);
        assert_eq!(base_index(16), 0);
        assert_eq!(base_index(17), 16);
        assert_eq!(base_index(32), 16);
        assert_eq!(base_index(0x120), 0x110);
        assert_eq!(base_index(0x100), 0);
        // Depth of version k: the sum of its hex digits.
        let mut depth = vec![0u32; 4096];
        for k in 1..4096 {
            depth[k] = depth[base_index(k)] + 1;
            assert!(base_index(k) < k);
        }
        assert_eq!(depth.iter().max(), Some(&45));
    }
}
