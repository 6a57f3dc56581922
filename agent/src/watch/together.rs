//! Two people acting at once. Segmentation joins events less than the
//! segment gap apart, and `split` cuts a segment only where no hand moves,
//! so two actions done at the same time by two people (one covers the
//! ball while the other takes the cup) are one segment with no cut. When
//! the people's hands touch disjoint objects during the segment, the
//! segment is divided by person: each person's part holds the events of
//! their hand, of what it touched, and of what those things touched that
//! no other person's things did, and the events and states about nobody's
//! things (the table, the distractors, a thing a cover hid without being
//! touched). Each part is recognized on its own, and the division competes
//! with the other explanations of the segment by score (`split`). A give
//! (two hands on one object) is never divided.

use super::observe::{Observation, Segment};
use crate::assess::primitives::{Event, Primitive};
use std::collections::{BTreeMap, BTreeSet};

/// The entities a primitive is about.
fn about(p: &Primitive) -> Vec<&str> {
    match p {
        Primitive::Moving(x) | Primitive::Visible(x) => vec![x.as_str()],
        Primitive::Contact(x, y) => vec![x.as_str(), y.as_str()],
    }
}

/// Each acting person's entities (their hand, what it touched, what those
/// touched that no other group claims), when two or more people's hands
/// touched disjoint things in `segment`; `None` otherwise.
fn groups(segment: &Segment, obs: &Observation) -> Option<Vec<BTreeSet<String>>> {
    let mut touched: BTreeMap<&str, BTreeSet<String>> = BTreeMap::new();
    for e in &segment.events {
        if let Primitive::Contact(x, y) = &e.primitive {
            for (hand, other) in [(x, y), (y, x)] {
                if obs.hand_owner(hand).is_some() && obs.hand_owner(other).is_none() {
                    touched.entry(hand).or_default().insert(other.clone());
                }
            }
        }
    }
    if touched.len() < 2 {
        return None;
    }
    let sets: Vec<&BTreeSet<String>> = touched.values().collect();
    for (i, a) in sets.iter().enumerate() {
        if sets[i + 1..].iter().any(|b| !a.is_disjoint(b)) {
            return None;
        }
    }
    let mut groups: Vec<BTreeSet<String>> = touched
        .iter()
        .map(|(hand, things)| {
            let mut g = things.clone();
            g.insert((*hand).to_owned());
            g
        })
        .collect();
    // Things in contact with one group's things only join that group.
    let mut claims: BTreeMap<String, BTreeSet<usize>> = BTreeMap::new();
    for e in &segment.events {
        if let Primitive::Contact(x, y) = &e.primitive {
            for (member, other) in [(x, y), (y, x)] {
                let owned = groups.iter().any(|g| g.contains(other));
                if let Some(i) = groups.iter().position(|g| g.contains(member))
                    && !owned
                    && obs.hand_owner(other).is_none()
                {
                    claims.entry(other.clone()).or_default().insert(i);
                }
            }
        }
    }
    for (thing, by) in claims {
        if let [i] = by.into_iter().collect::<Vec<_>>()[..] {
            groups[i].insert(thing);
        }
    }
    Some(groups)
}

/// The segment divided by person (in time order of their parts) when two
/// or more people touched disjoint things in it, each part with at least
/// `min_events` events; `None` otherwise.
pub fn by_people(segment: &Segment, obs: &Observation, min_events: usize) -> Option<Vec<Segment>> {
    let groups = groups(segment, obs)?;
    let claimed: BTreeSet<String> = groups.iter().flatten().cloned().collect();
    let mut parts = Vec::new();
    for g in &groups {
        let mine = |p: &Primitive| about(p).iter().any(|x| g.contains(*x));
        // A state is this part's when it is about this group's entities
        // or nobody's, and not about another group's.
        let kept = |p: &Primitive| {
            about(p)
                .iter()
                .all(|x| g.contains(*x) || !claimed.contains(*x))
        };
        // Events about nobody's things (a covered thing's visibility) go
        // to every part, as the states do.
        let events: Vec<Event> = segment
            .events
            .iter()
            .filter(|e| kept(&e.primitive))
            .cloned()
            .collect();
        if events.iter().filter(|e| mine(&e.primitive)).count() < min_events {
            return None;
        }
        let states = |s: &BTreeSet<Primitive>| s.iter().filter(|p| kept(p)).cloned().collect();
        let pairs = |s: &BTreeSet<(String, String)>| {
            s.iter()
                .filter(|(x, y)| {
                    [x, y]
                        .iter()
                        .all(|e| g.contains(e.as_str()) || !claimed.contains(e.as_str()))
                })
                .cloned()
                .collect()
        };
        parts.push(Segment {
            start: events[0].t,
            end: events[events.len() - 1].t,
            before: states(&segment.before),
            after: states(&segment.after),
            displaced: segment
                .displaced
                .iter()
                .filter(|x| g.contains(x.as_str()) || !claimed.contains(x.as_str()))
                .cloned()
                .collect(),
            inside_before: pairs(&segment.inside_before),
            inside_after: pairs(&segment.inside_after),
            events,
        });
    }
    parts.sort_by(|a, b| a.start.total_cmp(&b.start));
    Some(parts)
}
