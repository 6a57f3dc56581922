//! A read replica's fast-forward: main (and the robot refs) moved to the
//! upstream's commits, already fetched into the repository by
//! [`crate::repo::fetch`].
//!
//! Runs on the fleet's writer thread ([`crate::writer::Job::Adopt`]), the
//! only code that moves refs. The index is extended by the new commits
//! only ([`crate::history::extend`], the reading a start does, commit by
//! commit), as the writer's own updates, so a fast-forward costs what the
//! upstream changed, not the fleet's history; only a move that is not a
//! plain extension rebuilds it from the whole history. The store is given
//! the items that differ between the old and the new head's trees, through
//! the writer's usual publish (store, index, events, inference).

use crate::fleet::{Event, FleetError};
use crate::history;
use crate::index::Index;
use crate::repo::{self, MAIN_REF};
use crate::writer::Update;
use git2::Oid;
use std::collections::BTreeMap;

/// What a fast-forward publishes.
pub(crate) struct Adopted {
    /// The index updates, in order.
    pub updates: Vec<Update>,
    /// Graph IRI and its new N-Triples (`None`: removed).
    pub store: Vec<(String, Option<String>)>,
    pub events: Vec<Event>,
}

/// Prepares the move of main to `refs[MAIN_REF]`; refuses anything but a
/// fast-forward (a replica never drops history it served). `None`: main
/// and the robot refs are already there.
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
    let old_head = working.head();
    let same_robots = working.robots.len() + 1 == refs.len()
        && working
            .robots
            .iter()
            .all(|(r, c)| refs.get(&repo::robot_ref(r)) == Some(c));
    if old_head.map(|h| h.id) == Some(new_head) && same_robots {
        return Ok(None);
    }
    let history::Extension { updates, main } = match history::extend(&repo, working, refs)? {
        Some(x) => x,
        None => rebuild(&repo, working, refs, new_head)?,
    };
    let new_tree = repo.find_commit(new_head)?.tree_id();
    let base = cx.graph_base;
    let mut store = Vec::new();
    for (item, blob) in crate::fleet::tree_delta(&repo, old_head.map(|h| h.tree), new_tree)? {
        let text =
            match blob {
                Some(b) => Some(String::from_utf8(repo::read_blob(&repo, b)?).map_err(|e| {
                    FleetError::Store(format!("upstream's {item} is not UTF-8: {e}"))
                })?),
                None => None,
            };
        store.push((base.item_graph(&item), text));
    }
    let events = main
        .iter()
        .map(|(c, items)| {
            let summary = crate::index::message_text(&c.message);
            let summary = summary.lines().next().unwrap_or_default();
            cx.commit_event(c.id, &c.parents, &c.author, summary, items)
        })
        .collect();
    Ok(Some(Adopted {
        updates,
        store,
        events,
    }))
}

/// The whole index rebuilt, for a move [`history::extend`] cannot follow
/// commit by commit; still only a fast-forward.
fn rebuild(
    repo: &git2::Repository,
    working: &Index,
    refs: &BTreeMap<String, Oid>,
    new_head: Oid,
) -> Result<history::Extension, FleetError> {
    if let Some(old) = working.head_id()
        && !repo::fetch::descends_from(repo, new_head, old)?
    {
        return Err(FleetError::BadRequest(format!(
            "the upstream's main {new_head} does not descend from this replica's main {old}; a replica only fast-forwards"
        )));
    }
    let index = history::build_index(repo, refs)?;
    let mut main = Vec::new();
    for entry in index.main.iter().skip(working.main.len()) {
        main.push((repo::commit_info(repo, entry.id)?, entry.items.clone()));
    }
    Ok(history::Extension {
        updates: vec![Update::Replace(Box::new(index))],
        main,
    })
}
