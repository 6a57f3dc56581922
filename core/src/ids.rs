//! Names of fleets, members, item kinds and items, and the mapping between an
//! item and its graph IRI (docs/reference/fleet-toml.md, docs/reference/vocabulary.md).
//!
//! Every identifier that reaches a file path, a git ref or an IRI passes
//! through a constructor here first; nothing else in the workspace checks the
//! patterns again, so keep the patterns exactly as the contract states them.

use std::fmt;
use std::str::FromStr;

/// A name that does not match the pattern the contract gives for it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IdError {
    #[error("{what} {value:?} is not valid: {rule}")]
    Invalid {
        what: &'static str,
        value: String,
        rule: &'static str,
    },
    #[error("unknown item kind {0:?}; kinds are actions, objects, plans, experiences, ontology")]
    UnknownKind(String),
    #[error("graph <{graph}> is not an item graph of this fleet (expected {base}{{kind}}/{{id}})")]
    ForeignGraph { graph: String, base: String },
    #[error("graph base {0:?} must be an absolute IRI ending with '/' or '#'")]
    BadGraphBase(String),
}

/// The kind of a knowledge item; one folder of the fleet repository each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ItemKind {
    Actions,
    Objects,
    Plans,
    Experiences,
    Ontology,
}

impl ItemKind {
    /// Every kind, in the order counts are reported.
    pub const ALL: [ItemKind; 5] = [
        ItemKind::Actions,
        ItemKind::Objects,
        ItemKind::Plans,
        ItemKind::Experiences,
        ItemKind::Ontology,
    ];

    /// The folder and graph-path segment of this kind.
    pub fn as_str(self) -> &'static str {
        match self {
            ItemKind::Actions => "actions",
            ItemKind::Objects => "objects",
            ItemKind::Plans => "plans",
            ItemKind::Experiences => "experiences",
            ItemKind::Ontology => "ontology",
        }
    }

    /// The class the item's single root resource is typed with; `None` for
    /// ontology items, which have no root.
    pub fn root_class(self) -> Option<&'static str> {
        match self {
            ItemKind::Actions => Some(crate::vocab::kb::ACTION),
            ItemKind::Objects => Some(crate::vocab::kb::OBJECT_SIGNATURE),
            ItemKind::Plans => Some(crate::vocab::kb::SHARED_PLAN),
            ItemKind::Experiences => Some(crate::vocab::kb::SITUATION),
            ItemKind::Ontology => None,
        }
    }
}

impl fmt::Display for ItemKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for ItemKind {
    type Err = IdError;
    fn from_str(s: &str) -> Result<Self, IdError> {
        ItemKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| IdError::UnknownKind(s.to_owned()))
    }
}

fn is_lower_alnum(c: char) -> bool {
    c.is_ascii_lowercase() || c.is_ascii_digit()
}

/// Checks `^[a-z0-9][a-z0-9-]{0,62}$`, the pattern of fleet and member ids.
fn check_name(what: &'static str, value: &str) -> Result<(), IdError> {
    let mut chars = value.chars();
    let ok = value.len() <= 63
        && chars.next().is_some_and(is_lower_alnum)
        && chars.all(|c| is_lower_alnum(c) || c == '-');
    if ok {
        Ok(())
    } else {
        Err(IdError::Invalid {
            what,
            value: value.to_owned(),
            rule: "1 to 63 characters of a-z, 0-9 and '-', starting with a letter or digit",
        })
    }
}

macro_rules! name_type {
    ($(#[$doc:meta])* $name:ident, $what:literal) => {
        $(#[$doc])*
        #[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(String);

        impl $name {
            /// Checks the name against its pattern.
            pub fn new(value: &str) -> Result<Self, IdError> {
                check_name($what, value)?;
                Ok(Self(value.to_owned()))
            }

            /// The name as written.
            pub fn as_str(&self) -> &str {
                &self.0
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(&self.0)
            }
        }

        impl FromStr for $name {
            type Err = IdError;
            fn from_str(s: &str) -> Result<Self, IdError> {
                Self::new(s)
            }
        }
    };
}

name_type!(
    /// A fleet's id: its config file stem and its repository folder.
    FleetId,
    "fleet id"
);
name_type!(
    /// A member's id: a robot, an operator or a reader of one fleet.
    MemberId,
    "member id"
);

/// An item's id within its kind: `^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$`, no `..`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ItemId(String);

impl ItemId {
    /// Checks the id against its pattern.
    pub fn new(value: &str) -> Result<Self, IdError> {
        let mut chars = value.chars();
        let ok = value.len() <= 128
            && chars.next().is_some_and(|c| c.is_ascii_alphanumeric())
            && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
            && !value.contains("..");
        if ok {
            Ok(Self(value.to_owned()))
        } else {
            Err(IdError::Invalid {
                what: "item id",
                value: value.to_owned(),
                rule: "1 to 128 characters of A-Z, a-z, 0-9, '.', '_' and '-', starting with a letter or digit, never '..'",
            })
        }
    }

    /// The id as written.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for ItemId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl FromStr for ItemId {
    type Err = IdError;
    fn from_str(s: &str) -> Result<Self, IdError> {
        Self::new(s)
    }
}

/// One knowledge item's address: its kind and id.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ItemRef {
    pub kind: ItemKind,
    pub id: ItemId,
}

impl ItemRef {
    /// An item address from already checked parts.
    pub fn new(kind: ItemKind, id: ItemId) -> Self {
        Self { kind, id }
    }

    /// Parses `kind/id`, the form used in repository paths without `.nt`.
    pub fn parse(kind: &str, id: &str) -> Result<Self, IdError> {
        Ok(Self::new(kind.parse()?, ItemId::new(id)?))
    }

    /// The item's shard: the first two hex digits of the SHA-256 of its
    /// id's UTF-8 bytes, the folder between kind and file in the fleet
    /// repository (so no git tree a commit rewrites grows with the fleet).
    pub fn shard(&self) -> String {
        use sha2::Digest;
        let digest = sha2::Sha256::digest(self.id.as_str().as_bytes());
        format!("{:02x}", digest[0])
    }

    /// The item's file in the fleet repository: `{kind}/{shard}/{id}.nt`.
    pub fn repo_path(&self) -> String {
        format!("{}/{}/{}.nt", self.kind, self.shard(), self.id)
    }

    /// Where the earlier flat layout kept the item: `{kind}/{id}.nt`. Only
    /// for reading history and moving old repositories.
    pub fn flat_repo_path(&self) -> String {
        format!("{}/{}.nt", self.kind, self.id)
    }

    /// The item stored at a repository path, in either layout, with the
    /// layout it is in. A sharded path whose shard is not the id's names
    /// no item.
    pub fn locate_repo_path(path: &str) -> Option<(Self, RepoLayout)> {
        let (kind, rest) = path.split_once('/')?;
        let (shard, file) = match rest.split_once('/') {
            Some((shard, file)) => (Some(shard), file),
            None => (None, rest),
        };
        let item = Self::parse(kind, file.strip_suffix(".nt")?).ok()?;
        match shard {
            None => Some((item, RepoLayout::Flat)),
            Some(s) if s == item.shard() => Some((item, RepoLayout::Sharded)),
            Some(_) => None,
        }
    }

    /// The item from a repository path, `{kind}/{shard}/{id}.nt` or the
    /// earlier flat `{kind}/{id}.nt`, if it is one.
    pub fn from_repo_path(path: &str) -> Option<Self> {
        Self::locate_repo_path(path).map(|(item, _)| item)
    }
}

/// The two layouts of item files in a fleet repository.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RepoLayout {
    /// `{kind}/{shard}/{id}.nt`, what the hub writes.
    Sharded,
    /// `{kind}/{id}.nt`, the earlier layout, moved when the hub opens it.
    Flat,
}

impl fmt::Display for ItemRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.kind, self.id)
    }
}

/// A fleet's `graph_base`: every item graph is `{graph_base}{kind}/{id}`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct GraphBase(String);

impl GraphBase {
    /// The graph base the project uses when a fleet config names none.
    pub fn default_for(fleet: &FleetId) -> Self {
        Self(format!("https://kb.example.org/{fleet}/"))
    }

    /// Checks that `base` is an absolute IRI ending with `/` or `#`.
    pub fn new(base: &str) -> Result<Self, IdError> {
        let absolute = oxigraph::model::NamedNode::new(base).is_ok();
        if absolute && (base.ends_with('/') || base.ends_with('#')) {
            Ok(Self(base.to_owned()))
        } else {
            Err(IdError::BadGraphBase(base.to_owned()))
        }
    }

    /// The base IRI as written.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The graph IRI of an item.
    pub fn item_graph(&self, item: &ItemRef) -> String {
        format!("{}{}/{}", self.0, item.kind, item.id)
    }

    /// The item a graph IRI names, or why it names none.
    pub fn item_of_graph(&self, graph: &str) -> Result<ItemRef, IdError> {
        let foreign = || IdError::ForeignGraph {
            graph: graph.to_owned(),
            base: self.0.clone(),
        };
        let rest = graph.strip_prefix(&self.0).ok_or_else(foreign)?;
        let (kind, id) = rest.split_once('/').ok_or_else(foreign)?;
        ItemRef::parse(kind, id).map_err(|_| foreign())
    }

    /// The graph of the hub's inferred triples.
    pub fn inferred_graph(&self) -> String {
        format!("{}inferred", self.0)
    }

    /// The graph of one robot's live, unversioned facts.
    pub fn live_graph(&self, robot: &MemberId) -> String {
        format!("{}live/{}", self.0, robot)
    }

    /// The prefix of skolem IRIs that replace blank nodes on ingest.
    pub fn genid_prefix(&self) -> String {
        format!("{}.well-known/genid/", self.0)
    }
}

impl fmt::Display for GraphBase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The IRI that stands for a git commit in patch headers.
pub fn commit_iri(commit: &str) -> String {
    format!("urn:fleetkb:commit:{commit}")
}

/// The commit id in `urn:fleetkb:commit:{id}`, if the IRI is one.
pub fn commit_of_iri(iri: &str) -> Option<&str> {
    let id = iri.strip_prefix("urn:fleetkb:commit:")?;
    (id.len() == 40 && id.bytes().all(|b| b.is_ascii_hexdigit())).then_some(id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_contract_patterns() {
        for ok in ["demo", "panda-1", "a", &"x".repeat(63)] {
            assert!(MemberId::new(ok).is_ok(), "{ok}");
        }
        for bad in ["", "-a", "Panda", "a_b", "a b", &"x".repeat(64)] {
            assert!(MemberId::new(bad).is_err(), "{bad}");
        }
        for ok in ["put", "Put.v2", "a_b-c", &"x".repeat(128)] {
            assert!(ItemId::new(ok).is_ok(), "{ok}");
        }
        for bad in ["", ".a", "a..b", "a/b", "a b", &"x".repeat(129)] {
            assert!(ItemId::new(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn graph_iris_round_trip_and_foreign_graphs_are_refused() {
        let base = GraphBase::new("https://kb.example.org/demo/").expect("valid base");
        let item = ItemRef::parse("actions", "put").expect("valid item");
        let graph = base.item_graph(&item);
        assert_eq!(graph, "https://kb.example.org/demo/actions/put");
        assert_eq!(base.item_of_graph(&graph), Ok(item));
        for bad in [
            "https://kb.example.org/other/actions/put",
            "https://kb.example.org/demo/inferred",
            "https://kb.example.org/demo/widgets/put",
            "https://kb.example.org/demo/actions/a/b",
        ] {
            assert!(base.item_of_graph(bad).is_err(), "{bad}");
        }
        assert!(GraphBase::new("relative/").is_err());
        assert!(GraphBase::new("https://kb.example.org/demo").is_err());
    }

    #[test]
    fn repo_paths_are_sharded_by_the_ids_sha256_and_the_flat_layout_still_reads() {
        let item = ItemRef::parse("actions", "put").expect("valid item");
        // SHA-256("put") = 373cb2c6...
        assert_eq!(item.shard(), "37");
        assert_eq!(item.repo_path(), "actions/37/put.nt");
        assert_eq!(
            ItemRef::locate_repo_path("actions/37/put.nt"),
            Some((item.clone(), RepoLayout::Sharded))
        );
        assert_eq!(
            ItemRef::locate_repo_path("actions/put.nt"),
            Some((item.clone(), RepoLayout::Flat))
        );
        assert_eq!(item.flat_repo_path(), "actions/put.nt");
        for not_an_item in [
            "actions/2e/put.nt",
            "actions/37/put.ttl",
            "widgets/37/put.nt",
            "actions/37/x/put.nt",
            "conflicts/000001/record.json",
            "actions",
        ] {
            assert_eq!(ItemRef::from_repo_path(not_an_item), None, "{not_an_item}");
        }
    }

    #[test]
    fn commit_iris_round_trip() {
        let id = "0123456789abcdef0123456789abcdef01234567";
        assert_eq!(commit_of_iri(&commit_iri(id)), Some(id));
        assert_eq!(commit_of_iri("urn:fleetkb:commit:xyz"), None);
    }
}
