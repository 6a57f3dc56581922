//! Recognition: a segment against every learned definition (seed 002
//! III-A: "an exhaustive search through the database").
//!
//! For each example of each definition, every binding of its role
//! variables to the segment's entities is tried (a person's role to a
//! person's hand, an object's role to an object; roles after `object` may
//! stay unbound when their entity went unseen). Under a binding the
//! observed events become atoms over role names (entities no role takes
//! keep their own, marked), sorted by time and, within one frame, by atom,
//! so the order never depends on what the things are called. The cost is a
//! weighted edit distance between the example's sequence and the observed
//! one, whose operations model what noisy perception does:
//!
//! - a missed event (a contact seen too late or not at all, a motion lost
//!   to a dropped detection) costs `miss_*` by primitive;
//! - an extra event costs `extra_*` (a false motion is cheap, the error
//!   seed 002 reports), and an event of an entity no role takes costs
//!   `extra_unbound` (other things happen in a scene);
//! - two neighbouring events seen in the other order within `swap_window`
//!   cost `swap` (the debounce dates them by a frame or two);
//!
//! plus `state` for each enabling or resulting fact that differs. The
//! cost divided by the example's length is the score; the lowest wins,
//! and above `reject_above` the segment is not recognized (the robot asks).

use super::definition::{Definition, Example, Kind, RoleAtom, atoms, state_atoms};
use super::observe::{Observation, Segment};
use oxigraph::model::NamedNode;
use std::collections::BTreeMap;

/// The matcher's costs, with the documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct MatchParams {
    /// A `moving` event of the definition not observed. Default 0.6.
    pub miss_moving: f64,
    /// A `contact` event not observed. Default 0.5.
    pub miss_contact: f64,
    /// A `visible` event not observed. Default 0.8.
    pub miss_visible: f64,
    /// An observed `moving` event the definition lacks. Default 0.3.
    pub extra_moving: f64,
    /// An observed `contact` event the definition lacks. Default 0.7.
    pub extra_contact: f64,
    /// An observed `visible` event the definition lacks. Default 0.7.
    pub extra_visible: f64,
    /// An observed event of an entity no role takes. Default 0.1.
    pub extra_unbound: f64,
    /// Two neighbouring events in the other order. Default 0.1.
    pub swap: f64,
    /// ... when at most this far apart, seconds. Default 0.3.
    pub swap_window: f64,
    /// An enabling or resulting fact that differs. Default 0.25.
    pub state: f64,
    /// Scores (cost per definition event) above this are rejected. Default 0.45.
    pub reject_above: f64,
}

impl Default for MatchParams {
    fn default() -> MatchParams {
        MatchParams {
            miss_moving: 0.6,
            miss_contact: 0.5,
            miss_visible: 0.8,
            extra_moving: 0.3,
            extra_contact: 0.7,
            extra_visible: 0.7,
            extra_unbound: 0.1,
            swap: 0.1,
            swap_window: 0.3,
            state: 0.25,
            reject_above: 0.45,
        }
    }
}

/// A recognized action.
#[derive(Debug, Clone, PartialEq)]
pub struct Recognition {
    /// The action.
    pub action: NamedNode,
    /// Its name.
    pub name: String,
    /// Who did it (a person's id).
    pub agent: String,
    /// The named roles after the agent (`object`, `object2`, ...) and
    /// the person or object that took each, in role order.
    pub arguments: Vec<(String, String)>,
    /// Cost per definition event (0 is a perfect match).
    pub score: f64,
    /// The segment's first event, seconds.
    pub start: f64,
    /// Its last.
    pub end: f64,
}

/// What the matcher says of a segment.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// The best match, good enough.
    Recognized(Recognition),
    /// Nothing matches well; the closest, if any definition exists.
    Unknown {
        /// The closest action's name and score.
        best: Option<(String, f64)>,
    },
}

const UNBOUND: char = '?';

fn miss(p: &MatchParams, a: &RoleAtom) -> f64 {
    match a.kind {
        Kind::Moving => p.miss_moving,
        Kind::Contact => p.miss_contact,
        Kind::Visible => p.miss_visible,
    }
}

fn extra(p: &MatchParams, a: &RoleAtom) -> f64 {
    let unbound =
        a.first.starts_with(UNBOUND) || a.second.as_ref().is_some_and(|s| s.starts_with(UNBOUND));
    if unbound {
        return p.extra_unbound;
    }
    match a.kind {
        Kind::Moving => p.extra_moving,
        Kind::Contact => p.extra_contact,
        Kind::Visible => p.extra_visible,
    }
}

/// The weighted edit distance between a definition's events and the
/// observed (time, atom) sequence, with adjacent transpositions.
pub fn align(p: &MatchParams, def: &[RoleAtom], obs: &[(f64, RoleAtom)]) -> f64 {
    let (n, m) = (def.len(), obs.len());
    let mut dp = vec![vec![0.0f64; m + 1]; n + 1];
    for i in 1..=n {
        dp[i][0] = dp[i - 1][0] + miss(p, &def[i - 1]);
    }
    for j in 1..=m {
        dp[0][j] = dp[0][j - 1] + extra(p, &obs[j - 1].1);
    }
    for i in 1..=n {
        for j in 1..=m {
            let mut best =
                (dp[i - 1][j] + miss(p, &def[i - 1])).min(dp[i][j - 1] + extra(p, &obs[j - 1].1));
            if def[i - 1] == obs[j - 1].1 {
                best = best.min(dp[i - 1][j - 1]);
            }
            if i >= 2
                && j >= 2
                && def[i - 1] == obs[j - 2].1
                && def[i - 2] == obs[j - 1].1
                && (obs[j - 1].0 - obs[j - 2].0).abs() <= p.swap_window
            {
                best = best.min(dp[i - 2][j - 2] + p.swap);
            }
            dp[i][j] = best;
        }
    }
    dp[n][m]
}

/// The segment's entities: people's hands first, then objects, each in
/// order of first appearance.
fn entities(segment: &Segment, obs: &Observation) -> (Vec<String>, Vec<String>) {
    let mut hands = Vec::new();
    let mut things = Vec::new();
    for e in &segment.events {
        let names = match &e.primitive {
            crate::assess::primitives::Primitive::Moving(x)
            | crate::assess::primitives::Primitive::Visible(x) => vec![x],
            crate::assess::primitives::Primitive::Contact(x, y) => vec![x, y],
        };
        for n in names {
            let list = if obs.hand_owner(n).is_some() {
                &mut hands
            } else {
                &mut things
            };
            if !list.contains(n) {
                list.push(n.clone());
            }
        }
    }
    (hands, things)
}

/// The best cost of one example over every binding, and that binding.
fn best_binding(
    ex: &Example,
    segment: &Segment,
    hands: &[String],
    things: &[String],
    p: &MatchParams,
) -> Option<(f64, Vec<Option<String>>)> {
    let mut best: Option<(f64, Vec<Option<String>>)> = None;
    let mut binding: Vec<Option<String>> = Vec::with_capacity(ex.roles.len());
    search(ex, segment, hands, things, p, &mut binding, &mut best);
    best
}

fn search(
    ex: &Example,
    segment: &Segment,
    hands: &[String],
    things: &[String],
    p: &MatchParams,
    binding: &mut Vec<Option<String>>,
    best: &mut Option<(f64, Vec<Option<String>>)>,
) {
    let i = binding.len();
    if i == ex.roles.len() {
        let cost = cost_of(ex, segment, binding, p);
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            *best = Some((cost, binding.clone()));
        }
        return;
    }
    let role = &ex.roles[i];
    let pool = if role.human { hands } else { things };
    for e in pool {
        if binding.iter().any(|b| b.as_ref() == Some(e)) {
            continue;
        }
        binding.push(Some(e.clone()));
        search(ex, segment, hands, things, p, binding, best);
        binding.pop();
    }
    if role.name != "agent" && role.name != "object" {
        binding.push(None);
        search(ex, segment, hands, things, p, binding, best);
        binding.pop();
    }
}

fn cost_of(ex: &Example, segment: &Segment, binding: &[Option<String>], p: &MatchParams) -> f64 {
    let role_of: BTreeMap<&str, &str> = ex
        .roles
        .iter()
        .zip(binding)
        .filter_map(|(r, b)| b.as_deref().map(|e| (e, r.name.as_str())))
        .collect();
    let observed = atoms(segment, |e| {
        role_of
            .get(e)
            .map_or_else(|| format!("{UNBOUND}{e}"), |r| (*r).to_owned())
    });
    let mut cost = align(p, &ex.events, &observed);
    let bound: Vec<(String, String, bool)> = ex
        .roles
        .iter()
        .zip(binding)
        .filter_map(|(r, b)| b.clone().map(|e| (r.name.clone(), e, r.human)))
        .collect();
    for (want, state) in [
        (&ex.enabling, &segment.before),
        (&ex.resulting, &segment.after),
    ] {
        let seen = state_atoms(&bound, state);
        for fact in want {
            let differs = seen.iter().any(|s| {
                s.kind == fact.kind
                    && s.first == fact.first
                    && s.second == fact.second
                    && s.holds != fact.holds
            });
            if differs {
                cost += p.state;
            }
        }
    }
    cost
}

/// Recognizes one segment against the definitions.
pub fn recognize(
    segment: &Segment,
    obs: &Observation,
    defs: &[Definition],
    p: &MatchParams,
) -> Verdict {
    let (hands, things) = entities(segment, obs);
    let mut best: Option<(f64, &Definition, &Example, Vec<Option<String>>)> = None;
    for def in defs {
        for ex in &def.examples {
            let Some((cost, binding)) = best_binding(ex, segment, &hands, &things, p) else {
                continue;
            };
            let score = cost / ex.events.len().max(1) as f64;
            if best.as_ref().is_none_or(|(s, ..)| score < *s) {
                best = Some((score, def, ex, binding));
            }
        }
    }
    let Some((score, def, ex, binding)) = best else {
        return Verdict::Unknown { best: None };
    };
    if score > p.reject_above {
        return Verdict::Unknown {
            best: Some((def.name.clone(), score)),
        };
    }
    let id = |e: &str| obs.hand_owner(e).unwrap_or(e).to_owned();
    let mut agent = String::new();
    let mut arguments = Vec::new();
    for (r, b) in ex.roles.iter().zip(&binding) {
        let Some(e) = b else { continue };
        if r.name == "agent" {
            agent = id(e);
        } else if r.name.starts_with("object") {
            arguments.push((r.name.clone(), id(e)));
        }
    }
    Verdict::Recognized(Recognition {
        action: def.action.clone(),
        name: def.name.clone(),
        agent,
        arguments,
        score,
        start: segment.start,
        end: segment.end,
    })
}
