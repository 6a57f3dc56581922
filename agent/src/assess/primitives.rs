//! Perceptual primitives over a sequence of snapshots (seed 002 section
//! III-A): `moving(x)`, `contact(x, y)` and `visible(x)` as timed start/stop
//! events, segmented into candidate actions wherever successive events are
//! less than `segment_gap` (one second) apart. Action recognition learns
//! from these segments.
//!
//! Sensor noise must not make events: motion is displacement over a time
//! window (not frame to frame) beyond a threshold, contact has hysteresis
//! (on below `contact_on`, off above `contact_off`), and any change must
//! persist for `debounce` frames; its event carries the time of the first
//! of those frames. What holds in the first frame is the enabling state
//! (`initial`), not an event. People's hands take part as entities
//! `{human}.hand`, a ball of `hand_radius`.

use super::scene::{Owner, Scene, gap};
use super::visibility;
use super::{AssessError, Thresholds, eyes};
use crate::platform::PlatformLibrary;
use nalgebra::{Isometry3, Point3};
use parry3d::bounding_volume::Aabb;
use parry3d::shape::Ball;
use std::collections::{BTreeMap, BTreeSet};

use super::world::Sequence;

/// Thresholds of primitive detection, with documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct PrimitiveParams {
    /// Displacement over `move_window` above which a thing moves, metres. Default 0.03.
    pub move_threshold: f64,
    /// The window over which displacement is measured, seconds. Default 0.2.
    pub move_window: f64,
    /// Contact starts at or below this distance, metres. Default 0.01.
    pub contact_on: f64,
    /// Contact ends above this distance, metres. Default 0.02.
    pub contact_off: f64,
    /// A hand is a ball of this radius, metres. Default 0.04.
    pub hand_radius: f64,
    /// Frames a change must persist before it is an event. Default 2.
    pub debounce: usize,
    /// Events closer than this belong to one candidate action, seconds. Default 1.0.
    pub segment_gap: f64,
    /// Whose visibility `visible(x)` reports (default: the first robot, else
    /// the first human).
    pub observer: Option<String>,
}

impl Default for PrimitiveParams {
    fn default() -> PrimitiveParams {
        PrimitiveParams {
            move_threshold: 0.03,
            move_window: 0.2,
            contact_on: 0.01,
            contact_off: 0.02,
            hand_radius: 0.04,
            debounce: 2,
            segment_gap: 1.0,
            observer: None,
        }
    }
}

/// A perceptual primitive.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Primitive {
    /// `moving(x)`.
    Moving(String),
    /// `contact(x, y)`, names in sorted order.
    Contact(String, String),
    /// `visible(x)` to the observer.
    Visible(String),
}

impl std::fmt::Display for Primitive {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Primitive::Moving(x) => write!(f, "moving({x})"),
            Primitive::Contact(x, y) => write!(f, "contact({x}, {y})"),
            Primitive::Visible(x) => write!(f, "visible({x})"),
        }
    }
}

/// A primitive starting (`holds`) or stopping at time `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Seconds.
    pub t: f64,
    /// The primitive.
    pub primitive: Primitive,
    /// Whether it starts (true) or stops (false).
    pub holds: bool,
}

/// A run of events with gaps below `segment_gap`.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateAction {
    /// Time of the first event.
    pub start: f64,
    /// Time of the last event.
    pub end: f64,
    /// The events, in time order.
    pub events: Vec<Event>,
}

/// The primitives of a sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct Primitives {
    /// What holds in the first frame.
    pub initial: BTreeSet<Primitive>,
    /// Changes, in time order.
    pub events: Vec<Event>,
    /// Events segmented into candidate actions.
    pub actions: Vec<CandidateAction>,
}

/// Raw per-frame truth of every primitive that holds in it, plus positions.
struct FrameState {
    t: f64,
    positions: BTreeMap<String, Point3<f64>>,
    contacts: BTreeSet<(String, String)>,
    near: BTreeSet<(String, String)>,
    visible: BTreeSet<String>,
}

fn frame_state(scene: &Scene, t: f64, p: &PrimitiveParams, th: &Thresholds) -> FrameState {
    let world = scene.world;
    let n = scene.object_count();
    let mut positions = BTreeMap::new();
    for o in &world.objects {
        positions.insert(o.id.clone(), Point3::from(o.pose.translation.vector));
    }
    let mut contacts = BTreeSet::new();
    let mut near = BTreeSet::new();
    let mut record = |a: &str, b: &str, d: f64| {
        let key = if a < b {
            (a.to_owned(), b.to_owned())
        } else {
            (b.to_owned(), a.to_owned())
        };
        if d <= p.contact_on {
            contacts.insert(key.clone());
        }
        if d <= p.contact_off {
            near.insert(key);
        }
    };
    for a in 0..n {
        for b in scene.near(&scene.loosened(a, p.contact_off as f32)) {
            if b >= n || b <= a {
                continue;
            }
            let (ba, bb) = (&scene.bodies[a], &scene.bodies[b]);
            let d = gap(&ba.pose, &*ba.shape, &bb.pose, &*bb.shape, p.contact_off);
            record(&world.objects[a].id, &world.objects[b].id, d);
        }
    }
    let ball = Ball::new(p.hand_radius as f32);
    for h in &world.humans {
        let Some(hand) = &h.hand else { continue };
        let name = format!("{}.hand", h.id);
        let at = Point3::from(hand.translation.vector);
        positions.insert(name.clone(), at);
        let pose: Isometry3<f32> = Isometry3::translation(at.x as f32, at.y as f32, at.z as f32);
        let r = (p.hand_radius + p.contact_off) as f32;
        let c = at.cast::<f32>();
        let probe = Aabb::new(
            c - nalgebra::Vector3::repeat(r),
            c + nalgebra::Vector3::repeat(r),
        );
        for b in scene.near(&probe) {
            let Owner::Object(i) = scene.bodies[b].owner else {
                continue;
            };
            let body = &scene.bodies[b];
            let d = gap(&pose, &ball, &body.pose, &*body.shape, p.contact_off);
            record(&name, &world.objects[i].id, d);
        }
    }
    let all_eyes = eyes(scene, th);
    let observer = match &p.observer {
        Some(id) => all_eyes.iter().find(|(a, _)| a == id),
        None => all_eyes
            .iter()
            .find(|(a, _)| world.robots.iter().any(|r| &r.id == a))
            .or_else(|| all_eyes.first()),
    };
    let visible = match observer {
        Some((_, eye)) => visibility::visibility(scene, eye, th)
            .into_iter()
            .enumerate()
            .filter(|&(_, v)| v)
            .map(|(i, _)| world.objects[i].id.clone())
            .collect(),
        None => BTreeSet::new(),
    };
    FrameState {
        t,
        positions,
        contacts,
        near,
        visible,
    }
}

/// Detects the primitives of a sequence.
pub fn detect(
    seq: &Sequence,
    platforms: &PlatformLibrary,
    p: &PrimitiveParams,
    th: &Thresholds,
) -> Result<Primitives, AssessError> {
    let mut frames = Vec::with_capacity(seq.frames.len());
    for (t, world) in &seq.frames {
        let scene = Scene::build(world, platforms)?;
        frames.push(frame_state(&scene, *t, p, th));
    }
    Ok(from_frames(&frames, p))
}

fn from_frames(frames: &[FrameState], p: &PrimitiveParams) -> Primitives {
    // Raw truth per primitive per frame; contact uses hysteresis on the
    // current state, so it is computed while tracking.
    let mut state: BTreeMap<Primitive, bool> = BTreeMap::new();
    let mut pending: BTreeMap<Primitive, (usize, f64)> = BTreeMap::new();
    let mut initial = BTreeSet::new();
    let mut events = Vec::new();
    for (k, f) in frames.iter().enumerate() {
        let mut raw: BTreeMap<Primitive, bool> = BTreeMap::new();
        // Moving: displacement against the last frame at least a window ago.
        let anchor = frames[..k]
            .iter()
            .rev()
            .find(|g| g.t <= f.t - p.move_window)
            .or_else(|| frames.first());
        for (name, pos) in &f.positions {
            let moved = anchor
                .and_then(|a| a.positions.get(name))
                .is_some_and(|q| (pos - q).norm() > p.move_threshold);
            raw.insert(Primitive::Moving(name.clone()), moved);
        }
        // Pairs near now, plus pairs in contact so far (to see them end).
        let mut pairs: BTreeSet<(String, String)> = f.near.clone();
        for prim in state.keys() {
            if let Primitive::Contact(a, b) = prim {
                pairs.insert((a.clone(), b.clone()));
            }
        }
        for pair in pairs {
            let on = if state
                .get(&Primitive::Contact(pair.0.clone(), pair.1.clone()))
                .copied()
                .unwrap_or(false)
            {
                f.near.contains(&pair)
            } else {
                f.contacts.contains(&pair)
            };
            raw.insert(Primitive::Contact(pair.0, pair.1), on);
        }
        for name in f.positions.keys() {
            if !name.ends_with(".hand") {
                raw.insert(Primitive::Visible(name.clone()), f.visible.contains(name));
            }
        }
        // Primitives absent from this frame do not hold.
        for prim in state.keys() {
            raw.entry(prim.clone()).or_insert(false);
        }
        if k == 0 {
            for (prim, on) in raw {
                if on {
                    initial.insert(prim.clone());
                }
                state.insert(prim, on);
            }
            continue;
        }
        for (prim, on) in raw {
            let current = state.get(&prim).copied().unwrap_or(false);
            if on == current {
                pending.remove(&prim);
                continue;
            }
            let entry = pending.entry(prim.clone()).or_insert((0, f.t));
            entry.0 += 1;
            if entry.0 >= p.debounce {
                let t = entry.1;
                pending.remove(&prim);
                state.insert(prim.clone(), on);
                events.push(Event {
                    t,
                    primitive: prim,
                    holds: on,
                });
            }
        }
    }
    events.sort_by(|a, b| {
        a.t.total_cmp(&b.t)
            .then_with(|| a.primitive.cmp(&b.primitive))
            .then(a.holds.cmp(&b.holds))
    });
    let mut actions: Vec<CandidateAction> = Vec::new();
    for e in &events {
        match actions.last_mut() {
            Some(a) if e.t - a.end < p.segment_gap => {
                a.end = e.t;
                a.events.push(e.clone());
            }
            _ => actions.push(CandidateAction {
                start: e.t,
                end: e.t,
                events: vec![e.clone()],
            }),
        }
    }
    Primitives {
        initial,
        events,
        actions,
    }
}
