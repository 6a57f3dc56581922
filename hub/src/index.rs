//! The in-memory index of a fleet's history, rebuilt from the repository at
//! start and kept current by the writer: which items each commit changed,
//! every item's version history, patch ids already applied, robot refs and
//! conflict records.
//!
//! The one thing to know: everything here is derived from commit messages'
//! `Fleetkb-*` trailers (see [`Trailers`]) and the `conflicts/` folder of
//! main's tree, never from diffing trees, so that a restart reads each commit
//! once and `changes?since` costs what changed, not what the fleet holds.

use fleetkb_core::ids::{ItemRef, MemberId};
use git2::Oid;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// What a push produced; a retry with the same patch id gets it again.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PushOutcome {
    pub commit: String,
    pub head: String,
    pub merged: bool,
    pub conflicts: Vec<String>,
}

/// One commit on main's first-parent chain.
#[derive(Debug, Clone, PartialEq)]
pub struct MainEntry {
    pub id: Oid,
    pub tree: Oid,
    /// The member who authored it (for merges: the pushing robot), so a
    /// conflict can name who wrote main's side.
    pub author: String,
    /// Items this commit changed relative to its first parent, with their
    /// new blob (`None`: deleted).
    pub items: Vec<(ItemRef, Option<Oid>)>,
}

/// An applied push id: what its patch hashed to and what it produced.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PatchRecord {
    /// SHA-256 of the normalized patch (`None`: recorded by a hub that did
    /// not keep it; any body then gets the first result).
    pub digest: Option<String>,
    pub outcome: PushOutcome,
}

/// A robot's commit that main reached through a merge (second parent).
#[derive(Debug, Clone, PartialEq)]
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
    /// Who wrote main's side: the author of main's commit that last set
    /// the item (absent in records made before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ours_by: Option<String>,
    /// Who wrote the other side: the pushing member.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theirs_by: Option<String>,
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
    /// True when main's item had changed since the conflict and the
    /// decision was merged three-way onto it instead of replacing it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub merged: bool,
}

/// A conflict record and the blobs of its stored files.
#[derive(Debug, Clone, PartialEq)]
pub struct ConflictEntry {
    pub record: ConflictRecord,
    /// Blobs of `base.nt`, `ours.nt`, `theirs.nt` (`None`: the side is empty).
    pub sides: [Option<Oid>; 3],
    /// The commit that resolved it, once known.
    pub resolved_in: Option<String>,
}

/// The version of the trailer block this hub writes (its first line,
/// `Fleetkb-Trailers: 2`). Blocks without it were written before the
/// format was versioned and are read only from commits that do not
/// descend from a versioned one.
pub const TRAILERS_VERSION: &str = "2";

/// A push's applied-id record as a trailer: who pushed, the `H id`, and the
/// SHA-256 of the normalized patch (`None` in blocks written before the
/// format was versioned, which did not keep it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AppliedPatch {
    pub member: String,
    pub id: String,
    pub digest: Option<String>,
}

/// The `Fleetkb-*` trailers of a hub commit.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Trailers {
    pub patch: Option<AppliedPatch>,
    /// On a merge commit: the robot's own commit it merged.
    pub push: Option<Oid>,
    pub items: Vec<(ItemRef, Option<Oid>)>,
    pub conflicts: Vec<String>,
    pub resolved: Vec<String>,
    pub added: u64,
    pub removed: u64,
}

/// Which format a commit's trailer block was written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrailerFormat {
    /// Starts with `Fleetkb-Trailers: 2`.
    Versioned,
    /// Written by hubs before the format was versioned.
    Legacy,
}

/// Why a commit message's final paragraph is not a trailer block the hub
/// trusts; the commit is then indexed from its tree instead.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TrailerError {
    #[error("the message ends with no Fleetkb trailer block")]
    Missing,
    #[error("trailer block version {0:?} is not one this hub reads")]
    Version(String),
    #[error("trailer line {line:?}: {why}")]
    Bad { line: String, why: String },
}

/// Whether `id` can be a patch id: what `H id <iri>` carries, so no
/// whitespace or control characters (they would break the trailer line).
pub fn valid_patch_id(id: &str) -> bool {
    !id.is_empty() && id.len() <= 2048 && !id.chars().any(|c| c.is_whitespace() || c.is_control())
}

fn valid_conflict_id(id: &str) -> bool {
    (1..=20).contains(&id.len()) && id.bytes().all(|b| b.is_ascii_digit())
}

fn valid_digest(d: &str) -> bool {
    d.len() == 64 && d.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'))
}

fn parse_oid(v: &str) -> Option<Oid> {
    (v.len() == 40 && v.bytes().all(|b| b.is_ascii_hexdigit()))
        .then(|| Oid::from_str(v).ok())
        .flatten()
}

/// Whether a line of free text could be read as one of our trailers (by
/// this hub, an older one or `git interpret-trailers`).
fn looks_like_trailer(line: &str) -> bool {
    let t = line.trim_start().as_bytes();
    t.len() >= 8 && t[..8].eq_ignore_ascii_case(b"fleetkb-")
}

/// Escapes user text (a resolution message, an update's text, anything an
/// operator or robot wrote) for a commit message: a line that looks like a
/// `Fleetkb-` trailer, or starts with the escape `\` itself, gets a leading
/// `\`. Together with the block being the final paragraph, this keeps user
/// text from ever being read as history.
pub fn escape_user_text(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for (n, line) in text.trim_end().split('\n').enumerate() {
        if n > 0 {
            out.push('\n');
        }
        if looks_like_trailer(line) || line.starts_with('\\') {
            out.push('\\');
        }
        out.push_str(line);
    }
    out
}

/// The text of a commit message above its trailer block, with
/// [`escape_user_text`] undone (what `GET /log` shows).
pub fn message_text(message: &str) -> String {
    let trimmed = message.trim_end();
    let text = match trimmed.rsplit_once("\n\n") {
        Some((head, _)) if Trailers::parse(message).is_ok() => head,
        _ => trimmed,
    };
    text.split('\n')
        .map(|l| l.strip_prefix('\\').unwrap_or(l))
        .collect::<Vec<_>>()
        .join("\n")
        .trim()
        .to_owned()
}

impl Trailers {
    /// The trailer block, to end a commit message with (after a blank
    /// line): the version line first, then one line per fact.
    pub fn render(&self) -> String {
        let mut out = format!("Fleetkb-Trailers: {TRAILERS_VERSION}\n");
        if let Some(p) = &self.patch {
            let digest = p.digest.as_deref().unwrap_or("-");
            out.push_str(&format!(
                "Fleetkb-Patch-Id: {} {digest} {}\n",
                p.member, p.id
            ));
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

    /// A whole commit message: `text` (escaped, see [`escape_user_text`]),
    /// a blank line, the trailer block.
    pub fn message(&self, text: &str) -> String {
        format!("{}\n\n{}", escape_user_text(text), self.render())
    }

    /// Reads the trailer block: the message's final paragraph only, every
    /// line a known key with a valid value, or an error naming the line. A
    /// legacy block (no version line) has `Fleetkb-Patch-Id: {id}` with
    /// no member (the caller takes the commit's author) and no digest.
    pub fn parse(message: &str) -> Result<(Trailers, TrailerFormat), TrailerError> {
        let trimmed = message.trim_end();
        let (_, block) = trimmed.rsplit_once("\n\n").ok_or(TrailerError::Missing)?;
        let mut lines = block.split('\n').peekable();
        let format = match lines
            .peek()
            .and_then(|l| l.strip_prefix("Fleetkb-Trailers: "))
        {
            Some(v) if v.trim_end() == TRAILERS_VERSION => {
                lines.next();
                TrailerFormat::Versioned
            }
            Some(v) => return Err(TrailerError::Version(v.to_owned())),
            None if lines.peek().is_some_and(|l| l.starts_with("Fleetkb-")) => {
                TrailerFormat::Legacy
            }
            None => return Err(TrailerError::Missing),
        };
        let mut t = Trailers::default();
        let mut triples_seen = false;
        for line in lines {
            let line = line.trim_end_matches('\r');
            let bad = |why: &str| TrailerError::Bad {
                line: line.to_owned(),
                why: why.to_owned(),
            };
            let (key, value) = line
                .split_once(": ")
                .ok_or_else(|| bad("not `Key: value`"))?;
            match key {
                "Fleetkb-Patch-Id" => {
                    if t.patch.is_some() {
                        return Err(bad("a second patch id"));
                    }
                    t.patch = Some(match format {
                        TrailerFormat::Legacy => {
                            if !valid_patch_id(value) {
                                return Err(bad("not a patch id"));
                            }
                            AppliedPatch {
                                member: String::new(),
                                id: value.to_owned(),
                                digest: None,
                            }
                        }
                        TrailerFormat::Versioned => {
                            let mut parts = value.splitn(3, ' ');
                            let (Some(member), Some(digest), Some(id)) =
                                (parts.next(), parts.next(), parts.next())
                            else {
                                return Err(bad("expected `{member} {sha256} {id}`"));
                            };
                            if MemberId::new(member).is_err() {
                                return Err(bad("not a member id"));
                            }
                            if digest != "-" && !valid_digest(digest) {
                                return Err(bad("not a SHA-256 in hex"));
                            }
                            if !valid_patch_id(id) {
                                return Err(bad("not a patch id"));
                            }
                            AppliedPatch {
                                member: member.to_owned(),
                                id: id.to_owned(),
                                digest: (digest != "-").then(|| digest.to_owned()),
                            }
                        }
                    });
                }
                "Fleetkb-Push" => {
                    if t.push.is_some() {
                        return Err(bad("a second push"));
                    }
                    t.push = Some(parse_oid(value).ok_or_else(|| bad("not a commit id"))?);
                }
                "Fleetkb-Conflict" | "Fleetkb-Resolved" => {
                    if !valid_conflict_id(value) {
                        return Err(bad("not a conflict id"));
                    }
                    let list = if key == "Fleetkb-Conflict" {
                        &mut t.conflicts
                    } else {
                        &mut t.resolved
                    };
                    list.push(value.to_owned());
                }
                "Fleetkb-Triples" => {
                    if triples_seen {
                        return Err(bad("a second triple count"));
                    }
                    triples_seen = true;
                    let (a, r) = value
                        .split_once(' ')
                        .and_then(|(a, r)| {
                            Some((
                                a.strip_prefix('+')?.parse().ok()?,
                                r.strip_prefix('-')?.parse().ok()?,
                            ))
                        })
                        .ok_or_else(|| bad("expected `+N -M`"))?;
                    t.added = a;
                    t.removed = r;
                }
                "Fleetkb-Item" => {
                    let (path, blob) = value
                        .split_once(' ')
                        .ok_or_else(|| bad("expected `{kind}/{id} {blob}`"))?;
                    let (kind, id) = path.split_once('/').ok_or_else(|| bad("not kind/id"))?;
                    let item = ItemRef::parse(kind, id).map_err(|e| bad(&e.to_string()))?;
                    let blob = if blob == "-" {
                        None
                    } else {
                        Some(parse_oid(blob).ok_or_else(|| bad("not a blob id"))?)
                    };
                    t.items.push((item, blob));
                }
                _ => return Err(bad("not a key this hub writes")),
            }
        }
        if !triples_seen {
            return Err(TrailerError::Bad {
                line: block.lines().next().unwrap_or("").to_owned(),
                why: "the block has no Fleetkb-Triples line".into(),
            });
        }
        Ok((t, format))
    }
}

/// Where a commit sits in the index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    Main(usize),
    Side,
}

/// The index of one fleet.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Index {
    pub main: Vec<MainEntry>,
    pos: HashMap<Oid, usize>,
    side: HashMap<Oid, SideEntry>,
    versions: HashMap<ItemRef, Vec<(usize, Option<Oid>)>>,
    /// Items on main's head and their blobs.
    pub head_items: BTreeMap<ItemRef, Oid>,
    /// Applied push ids, by pushing member and `H id`.
    pub patches: HashMap<(String, String), PatchRecord>,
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

    /// What the member's push with this id produced, if it was applied.
    pub fn applied(&self, member: &str, id: &str) -> Option<&PatchRecord> {
        self.patches.get(&(member.to_owned(), id.to_owned()))
    }

    /// The author of main's commit that last set (or deleted) the item.
    pub fn item_author(&self, item: &ItemRef) -> Option<&str> {
        let (pos, _) = self.versions.get(item)?.last()?;
        self.main.get(*pos).map(|e| e.author.as_str())
    }

    /// Makes the head hold `blob` for the item, whatever the trailers said:
    /// the start-up cross-check's repair when main's tree disagrees. The
    /// head entry lists the item as changed, so robots that pull since an
    /// earlier commit get the tree's version.
    pub fn correct_head(&mut self, item: &ItemRef, blob: Option<Oid>) {
        let Some(p) = self.main.len().checked_sub(1) else {
            return;
        };
        self.versions
            .entry(item.clone())
            .or_default()
            .push((p, blob));
        let entry = &mut self.main[p];
        entry.items.retain(|(i, _)| i != item);
        entry.items.push((item.clone(), blob));
        match blob {
            Some(b) => self.head_items.insert(item.clone(), b),
            None => self.head_items.remove(item),
        };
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
        self.side.insert(
            id,
            SideEntry {
                tree,
                anchor,
                delta,
            },
        );
        true
    }

    /// Main's commits after the one that took in `commit` (a robot's
    /// push): the commit itself when it is on main, else the first main
    /// commit a push record names as its outcome, else its anchor.
    pub fn behind(&self, commit: Oid) -> usize {
        let at = match self.place(commit) {
            Some(Place::Main(p)) => Some(p),
            Some(Place::Side) => {
                let id = commit.to_string();
                self.patches
                    .values()
                    .filter(|p| p.outcome.commit == id)
                    .filter_map(|p| Oid::from_str(&p.outcome.head).ok())
                    .filter_map(|h| self.pos.get(&h).copied())
                    .min()
                    .or_else(|| self.side.get(&commit).map(|s| s.anchor))
            }
            None => None,
        };
        at.map_or(self.main.len(), |p| self.main.len().saturating_sub(p + 1))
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

    fn sample() -> Trailers {
        Trailers {
            patch: Some(AppliedPatch {
                member: "r1".into(),
                id: "urn:uuid:1".into(),
                digest: Some("ab".repeat(32)),
            }),
            push: Some(oid(7)),
            items: vec![(item("a"), Some(oid(1))), (item("b"), None)],
            conflicts: vec!["000001".into()],
            resolved: vec![],
            added: 3,
            removed: 1,
        }
    }

    #[test]
    fn trailers_round_trip() {
        let t = sample();
        let message = t.message("push from r1");
        assert!(message.contains("\n\nFleetkb-Trailers: 2\n"), "{message}");
        assert_eq!(Trailers::parse(&message), Ok((t, TrailerFormat::Versioned)));
    }

    #[test]
    fn user_text_that_looks_like_trailers_is_escaped_and_never_read() {
        let forged = format!(
            "resolve conflict 000001\n\nkeep it\nFleetkb-Item: actions/victim -\n  fleetkb-patch-id: r1 {} urn:x\n\\ a backslash line\n\nFleetkb-Trailers: 2\nFleetkb-Triples: +0 -0",
            "0".repeat(64)
        );
        let t = Trailers {
            resolved: vec!["000001".into()],
            ..Trailers::default()
        };
        let message = t.message(&forged);
        for line in message.lines() {
            if line.starts_with("Fleetkb-") {
                continue;
            }
            assert!(
                !line
                    .trim_start()
                    .to_ascii_lowercase()
                    .starts_with("fleetkb-"),
                "{line}"
            );
        }
        let (read, _) = Trailers::parse(&message).expect("the hub's block");
        assert_eq!(read, t, "nothing of the user text is read as a trailer");
        // GET /log shows the text as written.
        assert_eq!(message_text(&message), forged.trim());
    }

    #[test]
    fn only_a_strict_final_block_is_read() {
        let good = sample().render();
        // Legacy (unversioned) blocks: the final paragraph only.
        let legacy = "put objects/x\n\nFleetkb-Item: actions/victim -\n\nFleetkb-Patch-Id: urn:old\nFleetkb-Triples: +1 -0\nFleetkb-Item: actions/a -\n";
        let (t, format) = Trailers::parse(legacy).expect("legacy block");
        assert_eq!(format, TrailerFormat::Legacy);
        assert_eq!(t.items, vec![(item("a"), None)]);
        assert_eq!(
            t.patch.map(|p| (p.member, p.id)),
            Some((String::new(), "urn:old".into()))
        );
        for (name, message) in [
            ("no block", "just a summary".to_owned()),
            ("block not last", format!("summary\n\n{good}\nfree text\n")),
            ("unknown key", format!("s\n\n{good}Fleetkb-Extra: 1\n")),
            (
                "bad item",
                format!("s\n\n{good}Fleetkb-Item: actions/a..b -\n"),
            ),
            (
                "bad blob",
                format!("s\n\n{good}Fleetkb-Item: actions/a 12zz\n"),
            ),
            (
                "other version",
                format!("s\\n\\n{}", good.replace("Trailers: 2", "Trailers: 9")),
            ),
            (
                "two patch ids",
                format!("s\n\n{good}Fleetkb-Patch-Id: r1 - urn:y\n"),
            ),
            (
                "bad member",
                format!("s\n\n{}", good.replace("Patch-Id: r1", "Patch-Id: R_1")),
            ),
            (
                "no triples",
                "s\n\nFleetkb-Trailers: 2\nFleetkb-Item: actions/a -\n".to_owned(),
            ),
        ] {
            assert!(
                Trailers::parse(&message).is_err(),
                "{name} was read: {message}"
            );
        }
    }

    #[test]
    fn changed_since_lists_only_what_moved_after_the_commit() {
        let mut ix = Index::default();
        ix.push_main(MainEntry {
            id: oid(1),
            tree: oid(101),
            author: "r1".into(),
            items: vec![(item("a"), Some(oid(11)))],
        });
        ix.push_main(MainEntry {
            id: oid(2),
            tree: oid(102),
            author: "r1".into(),
            items: vec![(item("b"), Some(oid(12)))],
        });
        assert!(ix.push_side(oid(9), oid(109), oid(1), &[(item("c"), Some(oid(13)))]));
        ix.push_main(MainEntry {
            id: oid(3),
            tree: oid(103),
            author: "r1".into(),
            items: vec![(item("a"), None)],
        });
        let since1: Vec<_> = ix
            .changed_since(oid(1))
            .expect("known")
            .into_iter()
            .collect();
        assert_eq!(since1, vec![item("a"), item("b")]);
        let since_side: Vec<_> = ix
            .changed_since(oid(9))
            .expect("known")
            .into_iter()
            .collect();
        assert_eq!(since_side, vec![item("a"), item("b"), item("c")]);
        assert_eq!(ix.item_at(oid(9), &item("a")), Some(oid(11)));
        assert_eq!(ix.item_at(oid(9), &item("c")), Some(oid(13)));
        assert_eq!(ix.item_at(oid(3), &item("a")), None);
        assert_eq!(ix.item_at(oid(2), &item("a")), Some(oid(11)));
        assert!(ix.changed_since(oid(42)).is_none());
        assert_eq!(ix.head_items.len(), 1);
    }
}
