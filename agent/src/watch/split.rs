//! Two actions in one segment. Segmentation joins events less than the
//! segment gap apart, so two actions done less than a second apart (one
//! person touches the cup, another takes the apple at once) are one
//! segment. The matcher then also tries to explain the segment as two
//! definitions one after the other: the segment is cut at a state boundary
//! (between two events at least `split_min_gap` apart, with no hand moving
//! at the cut, so a carry is never cut in two), each part gets the states
//! before and after it, and each is recognized on its own. The two win
//! when both are recognized and their mean score (weighted by events) plus
//! `split_penalty` is below the whole segment's score: a single action is
//! kept whole unless two explain it clearly better.

use super::Definition;
use super::matcher::{MatchParams, Verdict, recognize};
use super::observe::{Observation, Segment};
use crate::assess::primitives::Primitive;
use std::collections::BTreeSet;

/// The segment's events before `cut` (an index) and from it, each with the
/// states around it.
fn parts(segment: &Segment, cut: usize) -> (Segment, Segment) {
    let mut state = segment.before.clone();
    for e in &segment.events[..cut] {
        if e.holds {
            state.insert(e.primitive.clone());
        } else {
            state.remove(&e.primitive);
        }
    }
    let part = |events: &[crate::assess::primitives::Event],
                before: BTreeSet<Primitive>,
                after: BTreeSet<Primitive>| Segment {
        start: events[0].t,
        end: events[events.len() - 1].t,
        events: events.to_vec(),
        before,
        after,
        // Where things ended up is the whole segment's to tell.
        displaced: segment.displaced.clone(),
        inside_before: segment.inside_before.clone(),
        inside_after: segment.inside_after.clone(),
    };
    (
        part(
            &segment.events[..cut],
            segment.before.clone(),
            state.clone(),
        ),
        part(&segment.events[cut..], state, segment.after.clone()),
    )
}

/// Where the segment may be cut: before event `i` when it comes at least
/// `min_gap` after the one before it and no hand moves then, with at least
/// `min_events` events each side.
pub fn cuts(segment: &Segment, obs: &Observation, min_gap: f64, min_events: usize) -> Vec<usize> {
    let mut moving: BTreeSet<&str> = segment
        .before
        .iter()
        .filter_map(|p| match p {
            Primitive::Moving(x) if obs.hand_owner(x).is_some() => Some(x.as_str()),
            _ => None,
        })
        .collect();
    let mut out = Vec::new();
    let n = segment.events.len();
    for i in 0..n {
        if i >= min_events
            && n - i >= min_events
            && moving.is_empty()
            && segment.events[i].t - segment.events[i - 1].t >= min_gap
        {
            out.push(i);
        }
        let e = &segment.events[i];
        if let Primitive::Moving(x) = &e.primitive
            && obs.hand_owner(x).is_some()
        {
            if e.holds {
                moving.insert(x);
            } else {
                moving.remove(x.as_str());
            }
        }
    }
    out
}

fn score(v: &Verdict) -> f64 {
    match v {
        Verdict::Recognized(r) => r.score,
        Verdict::Unknown { best: Some((_, s)) } => *s,
        Verdict::Unknown { best: None } => f64::INFINITY,
    }
}

/// The segment as one action per person when people acted at once on
/// disjoint things (`together`, each part recognized), else as one action
/// or, when two explain it clearly better, as two in time order.
pub fn recognize_all(
    segment: &Segment,
    obs: &Observation,
    defs: &[Definition],
    p: &MatchParams,
) -> Vec<Verdict> {
    let whole = recognize(segment, obs, defs, p);
    // Two people at once on disjoint things: each person's part alone.
    let by_people = super::together::by_people(segment, obs, p.split_min_events)
        .map(|parts| {
            let each: Vec<(Verdict, usize)> = parts
                .iter()
                .map(|s| (recognize(s, obs, defs, p), s.events.len()))
                .collect();
            let n: usize = each.iter().map(|(_, n)| n).sum();
            let s = each.iter().map(|(v, n)| score(v) * *n as f64).sum::<f64>() / n.max(1) as f64;
            (s, each.into_iter().map(|(v, _)| v).collect::<Vec<_>>())
        })
        .filter(|(_, each)| each.iter().all(|v| matches!(v, Verdict::Recognized(_))));

    let mut best: Option<(f64, Verdict, Verdict)> = None;
    for cut in cuts(segment, obs, p.split_min_gap, p.split_min_events) {
        let (a, b) = parts(segment, cut);
        let (va, vb) = (recognize(&a, obs, defs, p), recognize(&b, obs, defs, p));

        let (Verdict::Recognized(ra), Verdict::Recognized(rb)) = (&va, &vb) else {
            continue;
        };
        let (na, nb) = (a.events.len() as f64, b.events.len() as f64);
        let s = (ra.score * na + rb.score * nb) / (na + nb) + p.split_penalty;
        if best.as_ref().is_none_or(|(bs, ..)| s < *bs) {
            best = Some((s, va, vb));
        }
    }
    let mut out = (score(&whole), vec![whole]);
    if let Some((s, a, b)) = best
        && s < out.0
    {
        out = (s, vec![a, b]);
    }
    if let Some((s, each)) = by_people
        && s < out.0
    {
        out = (s, each);
    }
    out.1
}
