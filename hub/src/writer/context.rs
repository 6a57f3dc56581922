//! What the writer's steps know of their fleet besides the index and the
//! storage: its name, graph base and clock, and the functional properties
//! its ontology declares (read once per batch, from the published store);
//! and the small pieces every step shares.

use crate::auth::Caller;
use crate::fleet::{Clock, Event, FleetError};
use crate::index::{Index, MainEntry, ReasonJson};
use crate::repo::{Author, Storage};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{GraphBase, ItemRef};
use git2::Oid;
use std::collections::HashSet;
use std::sync::OnceLock;

/// A fleet as the writer's steps see it.
pub struct Ctx<'a> {
    pub name: &'a str,
    pub graph_base: &'a GraphBase,
    pub clock: Clock,
    functional: OnceLock<HashSet<String>>,
    read_functional: Box<dyn Fn() -> HashSet<String> + 'a>,
}

impl<'a> Ctx<'a> {
    /// `functional` reads the functional properties of the fleet's ontology
    /// items; it is called at most once (the store does not change within
    /// a batch: only the writer publishes, after the batch).
    pub fn new(
        name: &'a str,
        graph_base: &'a GraphBase,
        clock: Clock,
        functional: impl Fn() -> HashSet<String> + 'a,
    ) -> Ctx<'a> {
        Ctx {
            name,
            graph_base,
            clock,
            functional: OnceLock::new(),
            read_functional: Box::new(functional),
        }
    }

    pub(super) fn functional(&self) -> &HashSet<String> {
        self.functional.get_or_init(|| (self.read_functional)())
    }

    pub(super) fn author(&self, caller: &Caller) -> Author {
        Author {
            name: caller.member.to_string(),
            email: format!("{}@{}.fleetkb.invalid", caller.member, caller.fleet),
            time: (self.clock)(),
        }
    }

    /// A stored item's graph (`None`: no blob).
    pub(super) fn read_graph(
        &self,
        st: &dyn Storage,
        blob: Option<Oid>,
    ) -> Result<Option<CanonicalGraph>, FleetError> {
        let Some(b) = blob else { return Ok(None) };
        // The blob may have been made earlier in this batch, not flushed yet.
        let bytes = st.read_blob(b)?;
        let genid = self.graph_base.genid_prefix();
        std::str::from_utf8(&bytes)
            .map_err(|e| e.to_string())
            .and_then(|text| {
                CanonicalGraph::parse_ntriples(text, &genid).map_err(|e| e.to_string())
            })
            .map(Some)
            .map_err(|e| {
                FleetError::Store(format!("stored blob {b} is not canonical N-Triples: {e}"))
            })
    }

    pub(crate) fn commit_event(
        &self,
        commit: Oid,
        parents: &[Oid],
        author: &str,
        summary: &str,
        items: &[(ItemRef, Option<Oid>)],
    ) -> Event {
        Event {
            kind: "commit",
            data: serde_json::json!({
                "fleet": self.name,
                "commit": commit.to_string(),
                "parents": parents.iter().map(|p| p.to_string()).collect::<Vec<_>>(),
                "author": author,
                "message": summary,
                "items": items.iter().map(|(i, _)| i.to_string()).collect::<Vec<_>>(),
            }),
        }
    }
}

/// Main's head in the working index.
pub(super) fn main_head(ix: &Index) -> Result<MainEntry, FleetError> {
    ix.head()
        .cloned()
        .ok_or_else(|| FleetError::Store("fleet has no main".into()))
}

/// A graph's blob (`None`: deleted or empty).
pub(super) fn blob_of(
    st: &mut dyn Storage,
    graph: Option<&CanonicalGraph>,
) -> Result<Option<Oid>, FleetError> {
    Ok(match graph {
        Some(g) => Some(st.blob(g.to_ntriples().as_bytes())?),
        None => None,
    })
}

/// Per-item line counts of a change from `old` to `new`.
pub(super) fn counts(old: Option<&CanonicalGraph>, new: Option<&CanonicalGraph>) -> (u64, u64) {
    let empty = CanonicalGraph::empty();
    let (o, n) = (old.unwrap_or(&empty), new.unwrap_or(&empty));
    (n.minus(o).len() as u64, o.minus(n).len() as u64)
}

/// A merge's conflict reasons as records and answers carry them.
pub(super) fn reasons_json(reasons: &[fleetkb_core::merge::ConflictReason]) -> Vec<ReasonJson> {
    reasons
        .iter()
        .map(|r| ReasonJson {
            code: r.code().to_owned(),
            message: r.to_string(),
        })
        .collect()
}
