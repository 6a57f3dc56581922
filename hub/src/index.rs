//! The in-memory index of a fleet's history, rebuilt from the repository at
//! start and kept current by the writer: which items each commit changed,
//! every item's version history, patch ids already applied, robot refs and
//! conflict records.
//!
//! The one thing to know: everything here is derived from commit messages'
//! `Fleetkb-*` trailers (see [`Trailers`]) and the `conflicts/` folder of
//! main's tree, never from diffing trees, so that a restart reads each commit
//! once and `changes?since` costs what changed, not what the fleet holds.

use fleetkb_core::ids::ItemRef;
use git2::Oid;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// What a push produced; a retry with the same patch id gets it again.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct PushOutcome {
    pub commit: String,
    pub head: String,
    pub merged: bool,
    pub conflicts: Vec<String>,
}

/// One commit on main's first-parent chain.
#[derive(Debug, Clone)]
pub struct MainEntry {
    pub id: Oid,
    pub tree: Oid,
    /// Items this commit changed relative to its first parent, with their
    /// new blob (`None`: deleted).
    pub items: Vec<(ItemRef, Option<Oid>)>,
}

/// A robot's commit that main reached through a merge (second parent).
#[derive(Debug, Clone)]
pub struct SideEntry {
    pub tree: Oid,
    /// The main commit this commit's content is relative to.
    pub anchor: usize,
    /// Items that differ from the anchor, with their blob here.
    pub delta: BTreeMap<ItemRef, Option<Oid>>,
}

/// One conflict record's summary and where its sides are stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConflictRecord {
    pub id: String,
    pub state: String,
    pub kind: String,
    pub item: String,
    pub robot: String,
    pub reasons: Vec<ReasonJson>,
    pub created: String,
    pub commits: ConflictCommits,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resolution: Option<ResolutionJson>,
}

/// A conflict reason as stored and served.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReasonJson {
    pub code: String,
    pub message: String,
}

/// The commits base, ours and theirs of a conflict come from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConflictCommits {
    pub base: String,
    pub ours: String,
    pub theirs: String,
}

/// How a conflict was resolved.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResolutionJson {
    /// `ours`, `theirs`, `base` or `edited`.
    pub take: String,
    pub by: String,
    pub time: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
}

/// A conflict record and the blobs of its stored files.
#[derive(Debug, Clone)]
pub struct ConflictEntry {
    pub record: ConflictRecord,
    /// Blobs of `base.nt`, `ours.nt`, `theirs.nt` (`None`: the side is empty).
    pub sides: [Option<Oid>; 3],
    /// The commit that resolved it, once known.
    pub resolved_in: Option<String>,
}

/// The `Fleetkb-*` trailers of a hub commit.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Trailers {
    pub patch_id: Option<String>,
    /// On a merge commit: the robot's own commit it merged.
    pub push: Option<Oid>,
    pub items: Vec<(ItemRef, Option<Oid>)>,
    pub conflicts: Vec<String>,
    pub resolved: Vec<String>,
    pub added: u64,
    pub removed: u64,
}

impl Trailers {
    /// The trailer block, to end a commit message with.
    pub fn render(&self) -> String {
        let mut out = String::new();
        if let Some(id) = &self.patch_id {
            out.push_str(&format!("Fleetkb-Patch-Id: {id}\n"));
        }
        if let Some(push) = &self.push {
            out.push_str(&format!("Fleetkb-Push: {push}\n"));
        }
        out.push_str(&format!(
            "Fleetkb-Triples: +{} -{}\n",
            self.added, self.removed
        ));
        for c in &self.conflicts {
            out.push_str(&format!("Fleetkb-Conflict: {c}\n"));
        }
        for c in &self.resolved {
            out.push_str(&format!("Fleetkb-Resolved: {c}\n"));
        }
        for (item, blob) in &self.items {
            match blob {
                Some(b) => out.push_str(&format!("Fleetkb-Item: {item} {b}\n")),
                None => out.push_str(&format!("Fleetkb-Item: {item} -\n")),
            }
        }
        out
    }

    /// Reads the trailers back; lines that are not ours are ignored.
    pub fn parse(message: &str) -> Trailers {
        let mut t = Trailers::default();
        for line in message.lines() {
            let Some((key, value)) = line.split_once(": ") else {
                continue;
            };
            let value = value.trim();
            match key {
                "Fleetkb-Patch-Id" => t.patch_id = Some(value.to_owned()),
                "Fleetkb-Push" => t.push = Oid::from_str(value).ok(),
                "Fleetkb-Conflict" => t.conflicts.push(value.to_owned()),
                "Fleetkb-Resolved" => t.resolved.push(value.to_owned()),
                "Fleetkb-Triples" => {
                    let mut parts = value.split_whitespace();
                    t.added = parts
                        .next()
                        .and_then(|p| p.strip_prefix('+')?.parse().ok())
                        .unwrap_or(0);
                    t.removed = parts
                        .next()
                        .and_then(|p| p.strip_prefix('-')?.parse().ok())
                        .unwrap_or(0);
                }
                "Fleetkb-Item" => {
                    let Some((path, blob)) = value.split_once(' ') else {
                        continue;
                    };
                    let Some((kind, id)) = path.split_once('/') else {
                        continue;
                    };
                    let Ok(item) = ItemRef::parse(kind, id) else {
                        continue;
                    };
                    let blob = if blob == "-" {
                        None
                    } else {
                        match Oid::from_str(blob) {
                            Ok(b) => Some(b),
                            Err(_) => continue,
                        }
                    };
                    t.items.push((item, blob));
                }
                _ => {}
            }
        }
        t
    }
}

/// Where a commit sits in the index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    Main(usize),
    Side,
}

/// The index of one fleet.
#[derive(Debug, Clone, Default)]
pub struct Index {
    pub main: Vec<MainEntry>,
    pos: HashMap<Oid, usize>,
    side: HashMap<Oid, SideEntry>,
    versions: HashMap<ItemRef, Vec<(usize, Option<Oid>)>>,
    /// Items on main's head and their blobs.
    pub head_items: BTreeMap<ItemRef, Oid>,
    pub patches: HashMap<String, PushOutcome>,
    /// `refs/robots/{robot}` targets, by robot.
    pub robots: BTreeMap<String, Oid>,
    pub conflicts: BTreeMap<String, ConflictEntry>,
}

impl Index {
    /// Main's head; `None` before the first commit.
    pub fn head(&self) -> Option<&MainEntry> {
        self.main.last()
    }

    /// Main's head commit id.
    pub fn head_id(&self) -> Option<Oid> {
        self.head().map(|e| e.id)
    }

    /// Where a commit is, if the index knows it.
    pub fn place(&self, commit: Oid) -> Option<Place> {
        if let Some(p) = self.pos.get(&commit) {
            Some(Place::Main(*p))
        } else if self.side.contains_key(&commit) {
            Some(Place::Side)
        } else {
            None
        }
    }

    /// Whether the commit is main or an ancestor of it.
    pub fn knows(&self, commit: Oid) -> bool {
        self.place(commit).is_some()
    }

    /// The tree of a known commit.
    pub fn tree_of(&self, commit: Oid) -> Option<Oid> {
        match self.place(commit)? {
            Place::Main(p) => Some(self.main[p].tree),
            Place::Side => self.side.get(&commit).map(|s| s.tree),
        }
    }

    fn item_at_pos(&self, item: &ItemRef, pos: usize) -> Option<Oid> {
        let versions = self.versions.get(item)?;
        let i = versions.partition_point(|(p, _)| *p <= pos);
        if i == 0 { None } else { versions[i - 1].1 }
    }

    /// The item's blob at a known commit (`None`: absent there).
    pub fn item_at(&self, commit: Oid, item: &ItemRef) -> Option<Oid> {
        match self.place(commit)? {
            Place::Main(p) => self.item_at_pos(item, p),
            Place::Side => {
                let s = self.side.get(&commit)?;
                match s.delta.get(item) {
                    Some(b) => *b,
                    None => self.item_at_pos(item, s.anchor),
                }
            }
        }
    }

    /// The item's blob on main's head.
    pub fn item_at_head(&self, item: &ItemRef) -> Option<Oid> {
        self.head_items.get(item).copied()
    }

    /// Items that may differ between `commit` and main's head: what main
    /// changed since the commit's anchor, plus a side commit's own delta.
    /// Costs the number of changes, not the fleet's size.
    pub fn changed_since(&self, commit: Oid) -> Option<BTreeSet<ItemRef>> {
        let (anchor, mut out) = match self.place(commit)? {
            Place::Main(p) => (p, BTreeSet::new()),
            Place::Side => {
                let s = self.side.get(&commit)?;
                (s.anchor, s.delta.keys().cloned().collect())
            }
        };
        for entry in &self.main[anchor + 1..] {
            out.extend(entry.items.iter().map(|(i, _)| i.clone()));
        }
        Some(out)
    }

    /// Appends a commit to main.
    pub fn push_main(&mut self, entry: MainEntry) {
        let p = self.main.len();
        for (item, blob) in &entry.items {
            self.versions
                .entry(item.clone())
                .or_default()
                .push((p, *blob));
            match blob {
                Some(b) => self.head_items.insert(item.clone(), *b),
                None => self.head_items.remove(item),
            };
        }
        self.pos.insert(entry.id, p);
        self.main.push(entry);
    }

    /// Records a robot commit off main whose parent is `parent` (known).
    pub fn push_side(
        &mut self,
        id: Oid,
        tree: Oid,
        parent: Oid,
        items: &[(ItemRef, Option<Oid>)],
    ) -> bool {
        let (anchor, mut delta) = match self.place(parent) {
            Some(Place::Main(p)) => (p, BTreeMap::new()),
            Some(Place::Side) => match self.side.get(&parent) {
                Some(s) => (s.anchor, s.delta.clone()),
                None => return false,
            },
            None => return false,
        };
        for (item, blob) in items {
            delta.insert(item.clone(), *blob);
        }
        self.side.insert(id, SideEntry {
            tree,
            anchor,
            delta,
        });
        true
    }

    /// Number of open conflicts.
    pub fn open_conflicts(&self) -> usize {
        self.conflicts
            .values()
            .filter(|c| c.record.state == "open")
            .count()
    }

    /// The id the next conflict record gets.
    pub fn next_conflict_id(&self) -> String {
        let next = self
            .conflicts
            .keys()
            .filter_map(|k| k.parse::<u64>().ok())
            .max()
            .unwrap_or(0)
            + 1;
        format!("{next:06}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn oid(n: u8) -> Oid {
        Oid::from_bytes(&[n; 20]).expect("20 bytes")
    }

    fn item(id: &str) -> ItemRef {
        ItemRef::parse("actions", id).expect("valid item")
    }

    #[test]
    fn trailers_round_trip() {
        let t = Trailers {
            patch_id: Some("urn:uuid:1".into()),
            push: Some(oid(7)),
            items: vec![(item("a"), Some(oid(1))), (item("b"), None)],
            conflicts: vec!["000001".into()],
            resolved: vec![],
            added: 3,
            removed: 1,
        };
        let message = format!("push from r1\n\n{}", t.render());
        assert_eq!(Trailers::parse(&message), t);
    }

    #[test]
    fn changed_since_lists_only_what_moved_after_the_commit() {
        let mut ix = Index::default();
        ix.push_main(MainEntry { id: oid(1), tree: oid(101), items: vec![(item("a"), Some(oid(11)))] });
        ix.push_main(MainEntry { id: oid(2), tree: oid(102), items: vec![(item("b"), Some(oid(12)))] });
        assert!(ix.push_side(oid(9), oid(109), oid(1), &[(item("c"), Some(oid(13)))]));
        ix.push_main(MainEntry { id: oid(3), tree: oid(103), items: vec![(item("a"), None)] });
        let since1: Vec<_> = ix.changed_since(oid(1)).expect("known").into_iter().collect();
        assert_eq!(since1, vec![item("a"), item("b")]);
        let since_side: Vec<_> = ix.changed_since(oid(9)).expect("known").into_iter().collect();
        assert_eq!(since_side, vec![item("a"), item("b"), item("c")]);
        assert_eq!(ix.item_at(oid(9), &item("a")), Some(oid(11)));
        assert_eq!(ix.item_at(oid(9), &item("c")), Some(oid(13)));
        assert_eq!(ix.item_at(oid(3), &item("a")), None);
        assert_eq!(ix.item_at(oid(2), &item("a")), Some(oid(11)));
        assert!(ix.changed_since(oid(42)).is_none());
        assert_eq!(ix.head_items.len(), 1);
    }
}
