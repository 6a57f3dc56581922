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
//!   to a dropped detection) costs `miss_*` by primitive, times the share
//!   of the definition's examples that have it (what only one example saw
//!   was that example's noise);
//! - an extra event costs `extra_*` (a false motion is cheap, the error
//!   seed 002 reports), and an event of an entity no role takes costs
//!   `extra_unbound` (other things happen in a scene) unless a bound hand
//!   touched that entity (then it is part of the action and costs in full);
//! - two neighbouring events seen in the other order within `swap_window`
//!   cost `swap` (the debounce dates them by a frame or two);
//!
//! plus `state` for each enabling or resulting fact that differs. The
//! score is the cost over the mean length of the two sequences (so a short
//! definition that leaves most of what was seen unexplained does not
//! win); the lowest wins, and above `reject_above` the segment is not
//! recognized (the robot asks).

use super::definition::{
    Definition, Example, Kind, RoleAtom, atoms, displaced_atoms, inside_atoms, state_atoms,
};
use super::observe::{Observation, Segment};
use crate::assess::primitives::Primitive;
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
    /// An observed event of an entity no role takes. Default 0.35.
    pub extra_unbound: f64,
    /// Two neighbouring events in the other order. Default 0.1.
    pub swap: f64,
    /// ... when at most this far apart, seconds. Default 0.3.
    pub swap_window: f64,
    /// An enabling or resulting fact that differs. Default 0.25.
    pub state: f64,
    /// A `displaced` or `inside` fact that differs (an object the example
    /// left in place was moved away, a thing it covered is not under the
    /// cover). Default 0.6.
    pub place: f64,
    /// Scores above this are rejected. Default 0.42.
    pub reject_above: f64,
    /// A segment is cut in two actions only between events at least this
    /// far apart, seconds (`watch::split`). Default 0.15.
    pub split_min_gap: f64,
    /// ... with at least this many events each side. Default 3.
    pub split_min_events: usize,
    /// Added to the score of two actions against one. Default 0 (two
    /// recognized parts must already score below the whole).
    pub split_penalty: f64,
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
            extra_unbound: 0.35,
            swap: 0.1,
            swap_window: 0.3,
            state: 0.25,
            place: 0.6,
            reject_above: 0.42,
            split_min_gap: 0.15,
            split_min_events: 3,
            split_penalty: 0.0,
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
    /// Cost over the mean length of the two sequences (0 is a perfect match).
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

/// Prefix of an entity no role takes and no bound hand touched.
const UNBOUND: char = '?';
/// Prefix of an entity no role takes that a bound hand touched: its events
/// are part of the action, so they cost as much as a role's.
const INVOLVED: char = '!';

fn miss(p: &MatchParams, a: &RoleAtom) -> f64 {
    match a.kind {
        Kind::Moving => p.miss_moving,
        Kind::Contact => p.miss_contact,
        Kind::Visible | Kind::Displaced | Kind::Inside => p.miss_visible,
    }
}

/// Per event of each example: the share of the definition's examples that
/// have that event (same primitive, roles and truth, as often), so an
/// event only one example saw (its own noise) costs little to miss.
fn support(def: &Definition) -> Vec<Vec<f64>> {
    let n = def.examples.len() as f64;
    def.examples
        .iter()
        .map(|ex| {
            let mut seen: BTreeMap<&RoleAtom, usize> = BTreeMap::new();
            ex.events
                .iter()
                .map(|e| {
                    let k = seen.entry(e).or_insert(0);
                    *k += 1;
                    let have = def
                        .examples
                        .iter()
                        .filter(|o| o.events.iter().filter(|x| *x == e).count() >= *k)
                        .count();
                    have as f64 / n
                })
                .collect()
        })
        .collect()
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
        Kind::Visible | Kind::Displaced | Kind::Inside => p.extra_visible,
    }
}

/// The weighted edit distance between a definition's events and the
/// observed (time, atom) sequence, with adjacent transpositions.
pub fn align(p: &MatchParams, def: &[RoleAtom], obs: &[(f64, RoleAtom)]) -> f64 {
    align_weighted(p, def, &vec![1.0; def.len()], obs)
}

/// [`align`] with each definition event's miss cost scaled by `weight`.
pub fn align_weighted(
    p: &MatchParams,
    def: &[RoleAtom],
    weight: &[f64],
    obs: &[(f64, RoleAtom)],
) -> f64 {
    let (n, m) = (def.len(), obs.len());
    let miss = |p: &MatchParams, i: usize| miss(p, &def[i]) * weight[i];
    let mut dp = vec![vec![0.0f64; m + 1]; n + 1];
    for i in 1..=n {
        dp[i][0] = dp[i - 1][0] + miss(p, i - 1);
    }
    for j in 1..=m {
        dp[0][j] = dp[0][j - 1] + extra(p, &obs[j - 1].1);
    }
    for i in 1..=n {
        for j in 1..=m {
            let mut best =
                (dp[i - 1][j] + miss(p, i - 1)).min(dp[i][j - 1] + extra(p, &obs[j - 1].1));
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

/// The segment's entities: people's hands, then objects, each in order of
/// first appearance in the events, then the others the states before and
/// after name (an object the robot never saw change, the ball a cover
/// hid from the start, can still take a role).
fn entities(segment: &Segment, obs: &Observation) -> (Vec<String>, Vec<String>) {
    let mut hands = Vec::new();
    let mut things = Vec::new();
    let states = segment.before.iter().chain(segment.after.iter());
    for p in segment.events.iter().map(|e| &e.primitive).chain(states) {
        let names = match p {
            Primitive::Moving(x) | Primitive::Visible(x) => vec![x],
            Primitive::Contact(x, y) => vec![x, y],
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
    weight: &[f64],
    segment: &Segment,
    hands: &[String],
    things: &[String],
    p: &MatchParams,
) -> Option<(f64, Vec<Option<String>>)> {
    let mut best: Option<(f64, Vec<Option<String>>)> = None;
    let mut binding: Vec<Option<String>> = Vec::with_capacity(ex.roles.len());
    search(
        ex,
        weight,
        segment,
        hands,
        things,
        p,
        &mut binding,
        &mut best,
    );
    best
}

#[allow(clippy::too_many_arguments)]
fn search(
    ex: &Example,
    weight: &[f64],
    segment: &Segment,
    hands: &[String],
    things: &[String],
    p: &MatchParams,
    binding: &mut Vec<Option<String>>,
    best: &mut Option<(f64, Vec<Option<String>>)>,
) {
    let i = binding.len();
    if i == ex.roles.len() {
        let cost = cost_of(ex, weight, segment, binding, p);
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
        search(ex, weight, segment, hands, things, p, binding, best);
        binding.pop();
    }
    if role.name != "agent" && role.name != "object" {
        binding.push(None);
        search(ex, weight, segment, hands, things, p, binding, best);
        binding.pop();
    }
}

fn cost_of(
    ex: &Example,
    weight: &[f64],
    segment: &Segment,
    binding: &[Option<String>],
    p: &MatchParams,
) -> f64 {
    let role_of: BTreeMap<&str, &str> = ex
        .roles
        .iter()
        .zip(binding)
        .filter_map(|(r, b)| b.as_deref().map(|e| (e, r.name.as_str())))
        .collect();
    let hands: Vec<&str> = ex
        .roles
        .iter()
        .zip(binding)
        .filter(|(r, _)| r.human)
        .filter_map(|(_, b)| b.as_deref())
        .collect();
    let touched = |e: &str| {
        segment
            .events
            .iter()
            .map(|x| &x.primitive)
            .chain(segment.before.iter())
            .chain(segment.after.iter())
            .any(|x| match x {
                Primitive::Contact(a, b) => {
                    (a == e && hands.contains(&b.as_str()))
                        || (b == e && hands.contains(&a.as_str()))
                }
                _ => false,
            })
    };
    let observed = atoms(segment, |e| match role_of.get(e) {
        Some(r) => (*r).to_owned(),
        None if touched(e) => format!("{INVOLVED}{e}"),
        None => format!("{UNBOUND}{e}"),
    });
    // What this observer never sees (not before, during or after the
    // segment; another body's view) cannot be seen to change: the
    // example's visibility of that role is not expected.
    let unseen: Vec<&str> = ex
        .roles
        .iter()
        .zip(binding)
        .filter(|(r, _)| !r.human)
        .filter_map(|(r, b)| {
            let e = b.as_deref()?;
            let seen = segment.before.contains(&Primitive::Visible(e.to_owned()))
                || segment.after.contains(&Primitive::Visible(e.to_owned()))
                || segment
                    .events
                    .iter()
                    .any(|x| x.primitive == Primitive::Visible(e.to_owned()));
            (!seen).then_some(r.name.as_str())
        })
        .collect();
    let expected = |a: &RoleAtom| !(a.kind == Kind::Visible && unseen.contains(&a.first.as_str()));
    let weight: Vec<f64> = ex
        .events
        .iter()
        .zip(weight)
        .map(|(a, w)| if expected(a) { *w } else { 0.0 })
        .collect();
    let mut cost = align_weighted(p, &ex.events, &weight, &observed);
    let bound: Vec<(String, String, bool)> = ex
        .roles
        .iter()
        .zip(binding)
        .filter_map(|(r, b)| b.clone().map(|e| (r.name.clone(), e, r.human)))
        .collect();
    let mut before = state_atoms(&bound, &segment.before);
    before.extend(inside_atoms(&bound, &segment.inside_before));
    let mut after = state_atoms(&bound, &segment.after);
    after.extend(displaced_atoms(&bound, &segment.displaced));
    after.extend(inside_atoms(&bound, &segment.inside_after));
    for (want, seen) in [(&ex.enabling, before), (&ex.resulting, after)] {
        for fact in want.iter().filter(|f| expected(f)) {
            let differs = seen.iter().any(|s| {
                s.kind == fact.kind
                    && s.first == fact.first
                    && s.second == fact.second
                    && s.holds != fact.holds
            });
            if differs {
                cost += match fact.kind {
                    Kind::Displaced | Kind::Inside => p.place,
                    _ => p.state,
                };
            }
        }
    }
    cost
}

fn observed_len(segment: &Segment) -> usize {
    segment.events.len()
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
        let weights = support(def);
        for (ex, weight) in def.examples.iter().zip(&weights) {
            let Some((cost, binding)) = best_binding(ex, weight, segment, &hands, &things, p)
            else {
                continue;
            };
            let bound = observed_len(segment);
            let score = 2.0 * cost / (ex.events.len() + bound).max(1) as f64;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assess::primitives::{Event, Primitive};
    use crate::watch::definition::RoleVar;
    use std::collections::BTreeSet;

    fn take() -> Definition {
        let a = |k, x: &str, y: Option<&str>, h| RoleAtom::new(k, x, y, h);
        Definition {
            action: NamedNode::new_unchecked("https://x/actions/take"),
            name: "take".into(),
            examples: vec![Example {
                roles: vec![
                    RoleVar {
                        name: "agent".into(),
                        human: true,
                    },
                    RoleVar {
                        name: "object".into(),
                        human: false,
                    },
                    RoleVar {
                        name: "other1".into(),
                        human: false,
                    },
                ],
                events: vec![
                    a(Kind::Moving, "agent", None, true),
                    a(Kind::Contact, "agent", Some("object"), true),
                    a(Kind::Moving, "agent", None, false),
                    a(Kind::Contact, "object", Some("other1"), false),
                    a(Kind::Moving, "agent", None, true),
                    a(Kind::Moving, "object", None, true),
                    a(Kind::Moving, "agent", None, false),
                    a(Kind::Moving, "object", None, false),
                ],
                enabling: vec![a(Kind::Contact, "agent", Some("object"), false)],
                resulting: vec![a(Kind::Contact, "agent", Some("object"), true)],
            }],
        }
    }

    fn ev(t: f64, p: Primitive, holds: bool) -> Event {
        Event {
            t,
            primitive: p,
            holds,
        }
    }
    fn mv(x: &str) -> Primitive {
        Primitive::Moving(x.into())
    }
    fn ct(x: &str, y: &str) -> Primitive {
        let (a, b) = if x < y { (x, y) } else { (y, x) };
        Primitive::Contact(a.into(), b.into())
    }

    /// Robert takes the cup from the shelf, as a clean perception sees it.
    fn robert_takes_the_cup() -> Vec<Event> {
        vec![
            ev(1.0, mv("robert.hand"), true),
            ev(1.6, ct("robert.hand", "cup"), true),
            ev(1.7, mv("robert.hand"), false),
            ev(2.0, ct("cup", "shelf"), false),
            ev(2.0, mv("robert.hand"), true),
            ev(2.0, mv("cup"), true),
            ev(2.9, mv("robert.hand"), false),
            ev(2.9, mv("cup"), false),
        ]
    }

    fn segment(events: Vec<Event>, after_contact: bool) -> (Segment, Observation) {
        let mut after = BTreeSet::new();
        if after_contact {
            after.insert(ct("robert.hand", "cup"));
        }
        let seg = Segment {
            start: events[0].t,
            end: events[events.len() - 1].t,
            events,
            before: [ct("cup", "shelf")].into_iter().collect(),
            after,
            displaced: BTreeSet::new(),
            inside_before: BTreeSet::new(),
            inside_after: BTreeSet::new(),
        };
        let obs = Observation {
            segments: vec![seg.clone()],
            humans: ["robert".to_owned(), "ann".to_owned()]
                .into_iter()
                .collect(),
            objects: ["cup".to_owned(), "shelf".to_owned(), "plate".to_owned()]
                .into_iter()
                .collect(),
        };
        (seg, obs)
    }

    /// The noise of seed 002 and of dropped detections, each on its own:
    /// recognized with the right agent and object, or (the last cases)
    /// rejected.
    #[test]
    fn the_matcher_tolerates_perception_noise_and_rejects_what_is_not_the_action() {
        type Edit = fn(&mut Vec<Event>);
        let cases: Vec<(&str, Edit, bool)> = vec![
            ("clean", |_| {}, true),
            (
                "false motion of the cup before the grasp",
                |e| {
                    e.insert(1, ev(1.2, mv("cup"), true));
                    e.insert(2, ev(1.3, mv("cup"), false));
                },
                true,
            ),
            (
                "false motion of an unrelated plate",
                |e| {
                    e.push(ev(2.1, mv("plate"), true));
                    e.push(ev(2.3, mv("plate"), false));
                },
                true,
            ),
            (
                "missed contact of the hand",
                |e| {
                    e.retain(|x| !matches!(&x.primitive, Primitive::Contact(a, _) if a == "cup" && x.holds));
                },
                true,
            ),
            (
                "missed contact with the shelf",
                |e| {
                    e.retain(|x| !matches!(&x.primitive, Primitive::Contact(_, b) if b == "shelf"));
                },
                true,
            ),
            (
                "hand and cup stop a frame apart, in the other order",
                |e| {
                    let n = e.len();
                    e[n - 1].t = 2.85;
                    e.swap(n - 2, n - 1);
                },
                true,
            ),
            (
                "another person's hand moves meanwhile",
                |e| {
                    e.push(ev(2.2, mv("ann.hand"), true));
                    e.push(ev(2.6, mv("ann.hand"), false));
                },
                true,
            ),
            (
                "the hand moves once and stops: nothing is taken",
                |e| {
                    e.retain(
                        |x| matches!(&x.primitive, Primitive::Moving(a) if a == "robert.hand"),
                    );
                    e.truncate(2);
                },
                false,
            ),
        ];
        let defs = [take()];
        for (what, edit, recognized) in cases {
            let mut events = robert_takes_the_cup();
            edit(&mut events);
            let (seg, obs) = segment(events, recognized);
            match recognize(&seg, &obs, &defs, &MatchParams::default()) {
                Verdict::Recognized(r) => {
                    assert!(recognized, "{what}: recognized {r:?}");
                    assert_eq!(r.name, "take", "{what}");
                    assert_eq!(r.agent, "robert", "{what}");
                    assert_eq!(
                        r.arguments,
                        vec![("object".to_owned(), "cup".to_owned())],
                        "{what}"
                    );
                }
                Verdict::Unknown { best } => {
                    assert!(!recognized, "{what}: rejected, closest {best:?}")
                }
            }
        }
    }

    #[test]
    fn nothing_is_recognized_without_definitions() {
        let (seg, obs) = segment(robert_takes_the_cup(), true);
        assert_eq!(
            recognize(&seg, &obs, &[], &MatchParams::default()),
            Verdict::Unknown { best: None }
        );
    }

    #[test]
    fn alignment_costs_are_the_documented_ones() {
        let p = MatchParams::default();
        let a = |k, x: &str| RoleAtom::new(k, x, None, true);
        let def = vec![a(Kind::Moving, "agent"), a(Kind::Moving, "object")];
        let same: Vec<(f64, RoleAtom)> = def.iter().map(|x| (0.0, x.clone())).collect();
        assert_eq!(align(&p, &def, &same), 0.0);
        let swapped = vec![(0.0, def[1].clone()), (0.1, def[0].clone())];
        assert!((align(&p, &def, &swapped) - p.swap).abs() < 1e-9);
        let far = vec![(0.0, def[1].clone()), (5.0, def[0].clone())];
        assert!(align(&p, &def, &far) > p.swap);
        assert!((align(&p, &def, &[]) - 2.0 * p.miss_moving).abs() < 1e-9);
    }
}
