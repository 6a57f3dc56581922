//! What the robot sees of a sequence of snapshots: perceptual primitives
//! (detected by `assess::primitives`, with its thresholds and debounce)
//! cut into segments, each with what held before it and after it (the
//! enabling and resulting states of seed 002).
//!
//! Segments follow seed 002's rule (events less than `segment_gap`, 1 s,
//! apart belong to one action), except that a segment stays open while
//! something is moving: carrying a box across the table for more than a
//! second changes no primitive, yet it is one action
//! (`split_while_moving: true` restores the plain rule).
//!
//! Dropped detections: a person's hand missing from a snapshot keeps its
//! last pose for `hold_frames` frames, as the EgoSphere of seed 002 keeps
//! what it saw; after that it is gone. An object missing from a snapshot
//! is kept by object permanence: a thing that was moving with a hand when
//! it was last seen goes on moving with that hand until it is seen again
//! (a hand hides what it carries), anything else stays at its last pose
//! until it is seen again (what a cover hides is still under it).
//!
//! Snapshots come as JSON lines, one world (docs/reference/world-json.md)
//! a line with its `time` in seconds, strictly increasing; an error names
//! the file, the line and the JSON path.

use super::{WatchError, WatchParams};
use crate::assess::Thresholds;
use crate::assess::primitives::{Event, Primitive, detect};
use crate::assess::world::{Sequence, World};
use crate::platform::PlatformLibrary;
use std::collections::{BTreeMap, BTreeSet};

/// One candidate action: its events and the states around it.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Time of the first event, seconds.
    pub start: f64,
    /// Time of the last event.
    pub end: f64,
    /// The events, in time order.
    pub events: Vec<Event>,
    /// The primitives that held just before the first event.
    pub before: BTreeSet<Primitive>,
    /// The primitives that held just after the last event.
    pub after: BTreeSet<Primitive>,
    /// The objects whose place after the segment differs from their place
    /// before it by more than `WatchParams::displace_threshold` (each place
    /// the mean over `displace_window` seconds, so jitter and a false
    /// motion displace nothing): a resulting state that tells an object
    /// moved away (take, cover) from one only touched.
    pub displaced: BTreeSet<String>,
    /// Pairs (x, y) of objects with x's centre inside y's extent before
    /// the segment (a ball under an upturned bowl): what a cover encloses,
    /// whether or not the observer sees it or their walls touch.
    pub inside_before: BTreeSet<(String, String)>,
    /// ... and after it.
    pub inside_after: BTreeSet<(String, String)>,
}

/// A watched sequence: its segments, and who and what was in it.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// The segments, in time order (noise-sized ones dropped).
    pub segments: Vec<Segment>,
    /// People seen (their hands are `{id}.hand`).
    pub humans: BTreeSet<String>,
    /// Objects seen.
    pub objects: BTreeSet<String>,
}

impl Observation {
    /// The person whose hand the primitive entity `name` is, if it is one.
    pub fn hand_owner<'a>(&self, name: &'a str) -> Option<&'a str> {
        name.strip_suffix(".hand")
            .filter(|h| self.humans.contains(*h))
    }
}

/// Where an object was last seen: the frame, its pose, and the frame and
/// position of the sighting before (for the common-fate test of
/// [`carrier`]).
#[derive(Clone)]
struct Sighting {
    frame: usize,
    object: crate::assess::Object,
    before: Option<(usize, nalgebra::Vector3<f64>)>,
}

/// Distance from point `p` to the axis-aligned extent of `o` (rotation
/// ignored, as [`inside`] does), metres.
fn to_surface(p: &nalgebra::Vector3<f64>, o: &crate::assess::Object) -> f64 {
    let c = o.pose.translation.vector;
    let h = o.shape.half_extents();
    let d: f64 = (0..3)
        .map(|i| ((p[i] - c[i]).abs() - h[i]).max(0.0).powi(2))
        .sum();
    d.sqrt()
}

/// The hand carrying the object of `last`, if one is: the hand within
/// `reach` of its surface when it was last seen that moved with it between
/// its last two sightings (common fate: both moved, by more than
/// `min_motion`, and their displacements differ by less than half the
/// hand's). A hand that only touches a resting thing does not carry it.
fn carrier(
    last: &Sighting,
    hands_at: &[BTreeMap<String, nalgebra::Vector3<f64>>],
    reach: f64,
    min_motion: f64,
) -> Option<String> {
    let (k0, p0) = last.before?;
    let p1 = last.object.pose.translation.vector;
    let moved = p1 - p0;
    hands_at[last.frame]
        .iter()
        .filter(|(_, h1)| to_surface(h1, &last.object) <= reach)
        .filter_map(|(id, h1)| {
            let h0 = hands_at[k0].get(id)?;
            let dh = h1 - h0;
            let common = dh.norm() > min_motion && (moved - dh).norm() < 0.5 * dh.norm();
            common.then(|| (id.clone(), to_surface(h1, &last.object)))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(id, _)| id)
}

/// Holds dropped detections. A hand or person missing from a frame keeps
/// its last pose for up to `hold` frames. An object missing from a frame
/// is, by object permanence, still where it must be: carried along by the
/// hand that was moving it when it was last seen ([`carrier`]) for as long
/// as that hand is seen and the object is not, and otherwise at its last
/// pose until it is seen again (a thing a cover hides is still there).
fn hold_missing(seq: &Sequence, hold: usize, reach: f64, min_motion: f64) -> Sequence {
    let mut objects: BTreeMap<String, Sighting> = BTreeMap::new();
    let mut hands: BTreeMap<String, (usize, nalgebra::Isometry3<f64>)> = BTreeMap::new();
    let mut humans: BTreeMap<String, (usize, crate::assess::Human)> = BTreeMap::new();
    // Each frame's hand positions, after holding.
    let mut hands_at: Vec<BTreeMap<String, nalgebra::Vector3<f64>>> = Vec::new();
    let mut frames = Vec::with_capacity(seq.frames.len());
    for (k, (t, world)) in seq.frames.iter().enumerate() {
        let mut w = world.clone();
        for o in &w.objects {
            let before = objects
                .get(&o.id)
                .map(|s| (s.frame, s.object.pose.translation.vector));
            objects.insert(
                o.id.clone(),
                Sighting {
                    frame: k,
                    object: o.clone(),
                    before,
                },
            );
        }
        for h in &mut w.humans {
            match h.hand {
                Some(p) => {
                    hands.insert(h.id.clone(), (k, p));
                }
                None => {
                    if let Some((seen, p)) = hands.get(&h.id)
                        && k - seen <= hold
                    {
                        h.hand = Some(*p);
                    }
                }
            }
            humans.insert(h.id.clone(), (k, h.clone()));
        }
        for (id, (seen, h)) in &humans {
            if *seen != k && k - seen <= hold && !w.humans.iter().any(|x| &x.id == id) {
                w.humans.push(h.clone());
            }
        }
        hands_at.push(
            w.humans
                .iter()
                .filter_map(|h| Some((h.id.clone(), h.hand?.translation.vector)))
                .collect(),
        );
        for (id, last) in &objects {
            if last.frame == k || w.objects.iter().any(|x| &x.id == id) {
                continue;
            }
            let carried = carrier(last, &hands_at, reach, min_motion).and_then(|h| {
                let now = hands_at[k].get(&h)?;
                Some(now - hands_at[last.frame].get(&h)?)
            });
            match carried {
                Some(shift) => {
                    let mut o = last.object.clone();
                    o.pose.translation.vector += shift;
                    w.objects.push(o);
                }
                None => w.objects.push(last.object.clone()),
            }
        }
        frames.push((*t, w));
    }
    Sequence {
        base: seq.base.clone(),
        frames,
    }
}

/// Drops each change of visibility, or of contact between two objects,
/// that is undone within `window` seconds (both events): a hand passing
/// between the observer and a thing makes visibility flicker, and jitter
/// makes a thing resting in or by another touch it on and off; what a
/// cover hides stays hidden, and objects that come to rest together stay
/// so. Contacts of a hand are kept: a touch is short.
fn without_flicker(events: Vec<Event>, window: f64) -> Vec<Event> {
    let flickers = |p: &Primitive| match p {
        Primitive::Visible(_) => true,
        Primitive::Contact(a, b) => !a.ends_with(".hand") && !b.ends_with(".hand"),
        Primitive::Moving(_) => false,
    };
    let mut keep = vec![true; events.len()];
    for i in 0..events.len() {
        if !keep[i] || !flickers(&events[i].primitive) {
            continue;
        }
        let undone = (i + 1..events.len())
            .take_while(|&j| events[j].t - events[i].t <= window)
            .find(|&j| keep[j] && events[j].primitive == events[i].primitive);
        if let Some(j) = undone
            && events[j].holds != events[i].holds
        {
            keep[i] = false;
            keep[j] = false;
        }
    }
    events
        .into_iter()
        .zip(keep)
        .filter_map(|(e, k)| k.then_some(e))
        .collect()
}

/// Where each object is: its mean centre and its shape's half extents.
type Places = BTreeMap<String, (nalgebra::Vector3<f64>, [f64; 3])>;

/// The pairs (x, y) of `places` with x's centre within y's extent (its
/// axis-aligned half extents about its centre, rotation ignored) and x
/// the smaller. What stands on a thing is above its extent, not in it.
fn inside(places: &Places) -> BTreeSet<(String, String)> {
    let mut out = BTreeSet::new();
    for (x, (px, hx)) in places {
        for (y, (py, hy)) in places {
            let within = (0..3).all(|i| (px[i] - py[i]).abs() < hy[i]);
            let smaller = hx.iter().product::<f64>() < hy.iter().product::<f64>();
            if x != y && within && smaller {
                out.insert((x.clone(), y.clone()));
            }
        }
    }
    out
}

/// The mean position of every object over the snapshots in `[from, to]`
/// (the nearest snapshot when none falls in it), with its half extents.
fn mean_places(seq: &Sequence, from: f64, to: f64) -> Places {
    let mut frames: Vec<&World> = seq
        .frames
        .iter()
        .filter(|(t, _)| *t >= from && *t <= to)
        .map(|(_, w)| w)
        .collect();
    if frames.is_empty() {
        let mid = (from + to) / 2.0;
        if let Some((_, w)) = seq
            .frames
            .iter()
            .min_by(|a, b| (a.0 - mid).abs().total_cmp(&(b.0 - mid).abs()))
        {
            frames.push(w);
        }
    }
    let mut sums: BTreeMap<String, (nalgebra::Vector3<f64>, f64, [f64; 3])> = BTreeMap::new();
    for w in frames {
        for o in &w.objects {
            let e = sums.entry(o.id.clone()).or_insert((
                nalgebra::Vector3::zeros(),
                0.0,
                o.shape.half_extents(),
            ));
            e.0 += o.pose.translation.vector;
            e.1 += 1.0;
        }
    }
    sums.into_iter()
        .map(|(id, (s, n, h))| (id, (s / n, h)))
        .collect()
}

/// Watches a sequence: primitives, segments and their states.
pub fn observe(
    seq: &Sequence,
    platforms: &PlatformLibrary,
    params: &WatchParams,
) -> Result<Observation, WatchError> {
    let reach = params.primitives.hand_radius + params.primitives.contact_off + params.carry_margin;
    let held = hold_missing(seq, params.hold_frames, reach, params.carry_motion);
    let mut prims = detect(&held, platforms, &params.primitives, &Thresholds::default())?;
    prims.events = without_flicker(prims.events, params.flicker);
    let mut humans = BTreeSet::new();
    let mut objects = BTreeSet::new();
    for (_, w) in &held.frames {
        humans.extend(w.humans.iter().map(|h| h.id.clone()));
        objects.extend(w.objects.iter().map(|o| o.id.clone()));
    }
    // Segments: events less than `segment_gap` apart, and (unless
    // `split_while_moving`) every event while something still moves, so a
    // long carry with no change in between stays one action.
    let gap = params.primitives.segment_gap;
    let mut runs: Vec<Vec<Event>> = Vec::new();
    let mut moving: BTreeSet<String> = prims
        .initial
        .iter()
        .filter_map(|p| match p {
            Primitive::Moving(x) => Some(x.clone()),
            _ => None,
        })
        .collect();
    let mut last_t = f64::NEG_INFINITY;
    for e in &prims.events {
        let joins = e.t - last_t < gap || (!params.split_while_moving && !moving.is_empty());
        match runs.last_mut() {
            Some(run) if joins => run.push(e.clone()),
            _ => runs.push(vec![e.clone()]),
        }
        if let Primitive::Moving(x) = &e.primitive {
            if e.holds {
                moving.insert(x.clone());
            } else {
                moving.remove(x);
            }
        }
        last_t = e.t;
    }
    let mut state = prims.initial.clone();
    let mut segments = Vec::new();
    let places = |from: f64, to: f64| mean_places(&held, from, to);
    for events in runs {
        let before = state.clone();
        for e in &events {
            if e.holds {
                state.insert(e.primitive.clone());
            } else {
                state.remove(&e.primitive);
            }
        }
        if events.len() < params.min_events {
            continue;
        }
        let (start, end) = (events[0].t, events[events.len() - 1].t);
        let w = params.displace_window;
        let (was, is) = (places(start - w, start), places(end, end + w));
        let displaced = was
            .iter()
            .filter(|(id, (p, _))| {
                is.get(*id)
                    .is_some_and(|(q, _)| (q - p).norm() > params.displace_threshold)
            })
            .map(|(id, _)| id.clone())
            .collect();
        segments.push(Segment {
            start,
            end,
            events,
            before,
            after: state.clone(),
            displaced,
            inside_before: inside(&was),
            inside_after: inside(&is),
        });
    }
    Ok(Observation {
        segments,
        humans,
        objects,
    })
}

/// Reads snapshots as JSON lines (one world with its `time` a line; blank
/// lines skipped) into a sequence. `file` names the source in errors.
pub fn read_jsonl(text: &str, file: &str) -> Result<Sequence, WatchError> {
    let bad = |line: usize, problem: String| WatchError::Snapshot {
        file: file.to_owned(),
        line,
        problem,
    };
    let mut frames: Vec<(f64, World)> = Vec::new();
    let mut base: Option<String> = None;
    // A file holding one world over several lines is one snapshot.
    let whole = [(0, text.trim())];
    let lines: Vec<(usize, &str)> = if text.trim().lines().nth(1).is_some()
        && serde_json::from_str::<serde_json::Value>(text).is_ok()
    {
        whole.to_vec()
    } else {
        text.lines().enumerate().collect()
    };
    for (n, raw) in lines {
        let line = n + 1;
        if raw.trim().is_empty() {
            continue;
        }
        let value: serde_json::Value =
            serde_json::from_str(raw).map_err(|e| bad(line, format!("not JSON: {e}")))?;
        let time = match value.get("time") {
            None => {
                return Err(bad(
                    line,
                    "time: missing: every snapshot needs its `time` in seconds".into(),
                ));
            }
            Some(t) => t
                .as_f64()
                .filter(|t| t.is_finite())
                .ok_or_else(|| bad(line, format!("time: must be a finite number, found {t}")))?,
        };
        if let Some((last, _)) = frames.last()
            && time <= *last
        {
            return Err(bad(
                line,
                format!("time: {time} is not after the previous snapshot's {last}"),
            ));
        }
        let world = World::from_json(raw).map_err(|e| bad(line, e.to_string()))?;
        match &base {
            None => base = Some(world.base.clone()),
            Some(b) if *b != world.base => {
                return Err(bad(
                    line,
                    format!(
                        "base: `{}` differs from the first snapshot's `{b}`",
                        world.base
                    ),
                ));
            }
            Some(_) => {}
        }
        frames.push((time, world));
    }
    let Some(base) = base else {
        return Err(bad(0, "no snapshot: the file is empty".into()));
    };
    Ok(Sequence { base, frames })
}

/// Reads a series of snapshot files, in order, into one sequence: each
/// file (`(text, name)`) JSON lines as [`read_jsonl`] reads them, or one
/// world over several lines; times increase across files, and every
/// snapshot has the first one's base.
pub fn read_series(files: &[(String, String)]) -> Result<Sequence, WatchError> {
    let mut out: Option<Sequence> = None;
    for (text, file) in files {
        let seq = read_jsonl(text, file)?;
        let Some(all) = out.as_mut() else {
            out = Some(seq);
            continue;
        };
        let bad = |problem: String| WatchError::Snapshot {
            file: file.clone(),
            line: 1,
            problem,
        };
        if seq.base != all.base {
            return Err(bad(format!(
                "base: `{}` differs from the first file's `{}`",
                seq.base, all.base
            )));
        }
        if let (Some((last, _)), Some((first, _))) = (all.frames.last(), seq.frames.first())
            && first <= last
        {
            return Err(bad(format!(
                "time: {first} is not after the previous file's last snapshot, {last}"
            )));
        }
        all.frames.extend(seq.frames);
    }
    out.ok_or_else(|| WatchError::Snapshot {
        file: String::new(),
        line: 0,
        problem: "no snapshot file".into(),
    })
}

/// Writes a sequence as JSON lines, the format [`read_jsonl`] reads.
pub fn to_jsonl(seq: &Sequence) -> String {
    let mut out = String::new();
    for (t, world) in &seq.frames {
        let mut v = world.to_json();
        if let Some(o) = v.as_object_mut() {
            o.insert("time".into(), serde_json::json!(t));
        }
        out.push_str(&v.to_string());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const SNAP: &str =
        r#"{"base": "http://x/", "time": 0.0, "objects": [], "humans": [], "robots": []}"#;

    #[test]
    fn a_bad_snapshot_line_is_named_with_file_and_line() {
        let text = format!("{SNAP}\n\n{{\"base\": \"http://x/\", \"time\": 0.0}}\n");
        let e = read_jsonl(&text, "s.jsonl").expect_err("time goes back");
        assert!(e.to_string().starts_with("s.jsonl:3: time:"), "{e}");
        let e = read_jsonl("{\"base\": \"http://x/\"}", "s.jsonl").expect_err("no time");
        assert!(e.to_string().contains("s.jsonl:1: time: missing"), "{e}");
        let e = read_jsonl("nope", "s.jsonl").expect_err("not json");
        assert!(e.to_string().starts_with("s.jsonl:1: not JSON"), "{e}");
        let e = read_jsonl("", "s.jsonl").expect_err("empty");
        assert!(e.to_string().contains("empty"), "{e}");
    }

    fn ev(t: f64, p: Primitive, holds: bool) -> Event {
        Event {
            t,
            primitive: p,
            holds,
        }
    }

    /// Each case: events in, the times of the events kept.
    #[test]
    fn flicker_of_visibility_and_object_contact_is_dropped_and_the_rest_kept() {
        let vis = || Primitive::Visible("ball".into());
        let rest = || Primitive::Contact("ball".into(), "bowl".into());
        let hand = || Primitive::Contact("ball".into(), "tom.hand".into());
        let cases: Vec<(&str, Vec<Event>, Vec<f64>)> = vec![
            (
                "a hand passes in front: hidden and seen again 0.3 s later",
                vec![ev(1.0, vis(), false), ev(1.3, vis(), true)],
                vec![],
            ),
            (
                "a cover hides it for good",
                vec![ev(1.0, vis(), false), ev(2.0, vis(), true)],
                vec![1.0, 2.0],
            ),
            (
                "jitter: a ball in a bowl touches it on and off",
                vec![
                    ev(1.0, rest(), true),
                    ev(1.2, rest(), false),
                    ev(3.0, rest(), true),
                ],
                vec![3.0],
            ),
            (
                "a touch is short and kept",
                vec![ev(1.0, hand(), true), ev(1.2, hand(), false)],
                vec![1.0, 1.2],
            ),
        ];
        for (what, events, kept) in cases {
            let got: Vec<f64> = without_flicker(events, 0.5).iter().map(|e| e.t).collect();
            assert_eq!(got, kept, "{what}");
        }
    }

    #[test]
    fn a_thing_under_a_cover_is_inside_it_and_a_thing_on_a_table_is_not() {
        let at = |x: f64, y: f64, z: f64, h: [f64; 3]| (nalgebra::Vector3::new(x, y, z), h);
        let places: Places = [
            ("table".to_owned(), at(0.45, 0.0, 0.725, [0.3, 0.5, 0.025])),
            ("ball".to_owned(), at(0.4, 0.1, 0.78, [0.03; 3])),
            ("bowl".to_owned(), at(0.41, 0.09, 0.81, [0.07, 0.07, 0.06])),
            ("book".to_owned(), at(0.6, -0.2, 0.765, [0.07, 0.09, 0.015])),
        ]
        .into_iter()
        .collect();
        let got: Vec<(String, String)> = inside(&places).into_iter().collect();
        assert_eq!(got, vec![("ball".to_owned(), "bowl".to_owned())]);
    }

    /// A sequence of a hand at `hand(k)` and a ball at `ball(k)` (None:
    /// not detected), 10 frames a second.
    fn scene(hand: impl Fn(f64) -> [f64; 3], ball: impl Fn(usize) -> Option<[f64; 3]>) -> Sequence {
        use crate::assess::world::{Human, Object, ShapeSpec};
        let at = |p: [f64; 3]| nalgebra::Isometry3::translation(p[0], p[1], p[2]);
        let frames = (0..8)
            .map(|k| {
                let objects = ball(k)
                    .map(|p| Object {
                        id: "ball".into(),
                        class: None,
                        shape: ShapeSpec::Sphere { radius: 0.03 },
                        pose: at(p),
                        open_top: false,
                        wall: 0.01,
                    })
                    .into_iter()
                    .collect();
                let human = Human {
                    id: "tom".into(),
                    class: "Human".into(),
                    head: at([1.0, 0.0, 1.5]),
                    hand: Some(at(hand(k as f64))),
                    pointing: false,
                    fov_deg: None,
                    foa_deg: None,
                    reach: None,
                };
                let world = World {
                    base: "http://x/".into(),
                    objects,
                    humans: vec![human],
                    robots: vec![],
                };
                (k as f64 / 10.0, world)
            })
            .collect();
        Sequence {
            base: "http://x/".into(),
            frames,
        }
    }

    /// Each case: the hand's path, the ball's detections, and where the
    /// ball is held at frame 5 (x).
    #[test]
    fn a_hidden_thing_moves_with_the_hand_that_carries_it_and_a_touched_one_stays() {
        let lift = |k: f64| [0.4 + 0.05 * k, 0.0, 0.9];
        let under = |k: usize| [0.4 + 0.05 * k as f64, 0.0, 0.83];
        type Hand = Box<dyn Fn(f64) -> [f64; 3]>;
        type Ball = Box<dyn Fn(usize) -> Option<[f64; 3]>>;
        let cases: Vec<(&str, Hand, Ball, Option<f64>)> = vec![
            (
                "carried, hidden from frame 3: follows the hand",
                Box::new(lift),
                Box::new(move |k| (k < 3).then(|| under(k))),
                Some(0.65),
            ),
            (
                "at rest, the hand withdraws, hidden from frame 3: stays",
                Box::new(lift),
                Box::new(|k| (k < 3).then_some([0.4, 0.0, 0.83])),
                Some(0.4),
            ),
            (
                "carried by a hand far from it: not the carrier, stays",
                Box::new(|k| [0.4 + 0.05 * k, 0.5, 0.9]),
                Box::new(move |k| (k < 3).then(|| under(k))),
                Some(0.5),
            ),
        ];
        for (what, hand, ball, want) in cases {
            let held = hold_missing(&scene(hand, ball), 10, 0.08, 0.015);
            let x = held.frames[5]
                .1
                .objects
                .iter()
                .find(|o| o.id == "ball")
                .map(|o| o.pose.translation.vector.x);
            match (x, want) {
                (Some(x), Some(w)) => assert!((x - w).abs() < 1e-9, "{what}: at {x}"),
                (x, w) => assert_eq!(x, w, "{what}"),
            }
        }
        // At rest and hidden longer than `hold` frames: still there.
        let held = hold_missing(
            &scene(|_| [0.0; 3], |k| (k < 1).then_some([0.4, 0.0, 0.83])),
            2,
            0.08,
            0.015,
        );
        assert_eq!(held.frames[7].1.objects.len(), 1);
    }

    #[test]
    fn a_series_of_files_is_one_sequence_and_time_must_go_on_across_them() {
        let one = |t: f64| SNAP.replace("0.0", &format!("{t:.1}"));
        let pretty = serde_json::to_string_pretty(
            &serde_json::from_str::<serde_json::Value>(&one(2.0)).expect("json"),
        )
        .expect("pretty");
        let files = vec![
            (
                format!("{}\n{}\n", one(0.0), one(1.0)),
                "a.jsonl".to_owned(),
            ),
            (pretty, "b.json".to_owned()),
        ];
        let seq = read_series(&files).expect("reads");
        let times: Vec<f64> = seq.frames.iter().map(|(t, _)| *t).collect();
        assert_eq!(times, vec![0.0, 1.0, 2.0]);
        let back = vec![files[0].clone(), (one(0.5), "c.jsonl".to_owned())];
        let e = read_series(&back).expect_err("time goes back");
        assert!(e.to_string().starts_with("c.jsonl:1: time: 0.5"), "{e}");
    }

    #[test]
    fn snapshots_with_increasing_time_make_a_sequence() {
        let second = SNAP.replace("0.0", "0.5");
        let seq = read_jsonl(&format!("{SNAP}\n{second}\n"), "s.jsonl").expect("reads");
        assert_eq!(seq.frames.len(), 2);
        assert_eq!(seq.frames[1].0, 0.5);
    }
}
