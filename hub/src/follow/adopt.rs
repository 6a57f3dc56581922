//! A read replica's fast-forward: main (and the robot refs) moved to the
//! upstream's commits, already fetched into the repository by
//! [`crate::repo::fetch`].
//!
//! Runs on the fleet's writer thread ([`crate::writer::Job::Adopt`]), the
//! only code that moves refs. The index is rebuilt by the hub's own loader
//! (`fleet::build_index`, what a start does), so the replica knows the
//! upstream's history exactly as the upstream does; the store is given the
//! items that differ between the old and the new head, through the
//! writer's usual publish (store, index, events, inference), so the cost
//! in the store is the change, not the fleet.

use crate::fleet::{Event, FleetError};
use crate::index::Index;
use crate::repo::{self, MAIN_REF};
use git2::Oid;
use std::collections::BTreeMap;

/// What a fast-forward publishes.
pub(crate) struct Adopted {
    pub index: Index,
    /// Graph IRI and its new N-Triples (`None`: removed).
    pub store: Vec<(String, Option<String>)>,
    pub events: Vec<Event>,
}

/// Prepares the move of main to `refs[MAIN_REF]`; refuses anything but a
/// fast-forward (a replica never drops history it served). `None`: main
/// is already there.
pub(crate) fn prepare(
    cx: &crate::writer::Ctx<'_>,
    path: &std::path::Path,
    working: &Index,
    refs: &BTreeMap<String, Oid>,
) -> Result<Option<Adopted>, FleetError> {
    let new_head = *refs
        .get(MAIN_REF)
        .ok_or_else(|| FleetError::BadRequest("the upstream has no main".into()))?;
    let repo = repo::open(path)?;
    let old_head = working.head_id();
    let same_robots = working.robots.len() + 1 == refs.len()
        && working
            .robots
            .iter()
            .all(|(r, c)| refs.get(&repo::robot_ref(r)) == Some(c));
    if old_head == Some(new_head) && same_robots {
        return Ok(None);
    }
    if let Some(old) = old_head
        && !repo::fetch::descends_from(&repo, new_head, old)?
    {
        return Err(FleetError::BadRequest(format!(
            "the upstream's main {new_head} does not descend from this replica's main {old}; a replica only fast-forwards"
        )));
    }
    let index = crate::fleet::build_index(&repo, refs)?;
    let mut store = Vec::new();
    let base = cx.graph_base;
    let old_items = &working.head_items;
    for (item, blob) in &index.head_items {
        if old_items.get(item) != Some(blob) {
            let bytes = repo::read_blob(&repo, *blob)?;
            let text = String::from_utf8(bytes)
                .map_err(|e| FleetError::Store(format!("upstream's {item} is not UTF-8: {e}")))?;
            store.push((base.item_graph(item), Some(text)));
        }
    }
    for item in old_items.keys() {
        if !index.head_items.contains_key(item) {
            store.push((base.item_graph(item), None));
        }
    }
    let known = working.main.len();
    let mut events = Vec::new();
    for entry in index.main.iter().skip(known) {
        let c = repo::commit_info(&repo, entry.id)?;
        let summary = crate::index::message_text(&c.message);
        let summary = summary.lines().next().unwrap_or_default();
        events.push(cx.commit_event(c.id, &c.parents, &c.author, summary, &entry.items));
    }
    Ok(Some(Adopted {
        index,
        store,
        events,
    }))
}
