//! Perceptual primitives on a scripted take-and-put sequence with sensor
//! noise (seed 002 section III-A): the events a person would list, no
//! events from jitter alone, and two candidate actions split by a pause.

use fleetkb_agent::assess::Thresholds;
use fleetkb_agent::assess::primitives::{Primitive, PrimitiveParams, detect};
use fleetkb_agent::assess::world::Sequence;
use fleetkb_agent::platform::PlatformLibrary;
use serde_json::json;

/// Deterministic jitter in [-a, a].
struct Noise(u64);
impl Noise {
    fn next(&mut self, a: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * a
    }
}

fn lerp(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    let s = s.clamp(0.0, 1.0);
    [
        a[0] + (b[0] - a[0]) * s,
        a[1] + (b[1] - a[1]) * s,
        a[2] + (b[2] - a[2]) * s,
    ]
}

/// Tom's hand takes the cup at A (t 1.0-1.5), carries it to B (1.6-2.4),
/// lets go and withdraws (2.5-3.0); after a pause it touches the ball
/// (4.5-5.0), rests on it (5.0-5.3) and withdraws (5.3-5.7). 30 frames a second, 3 mm jitter.
fn take_and_put() -> Sequence {
    let rest = [0.9, 0.0, 1.0];
    let cup_a = [0.2, -0.2, 0.795];
    let cup_b = [0.2, 0.25, 0.795];
    let ball = [-0.2, 0.0, 0.79];
    let over = |c: [f64; 3]| [c[0], c[1], c[2] + 0.085];
    let mut noise = Noise(7);
    let mut frames = Vec::new();
    for k in 0..=195 {
        let t = k as f64 / 30.0;
        let (hand, cup) = if t < 1.0 {
            (rest, cup_a)
        } else if t < 1.5 {
            (lerp(rest, over(cup_a), (t - 1.0) / 0.5), cup_a)
        } else if t < 1.6 {
            (over(cup_a), cup_a)
        } else if t < 2.4 {
            let s = (t - 1.6) / 0.8;
            let lift = 0.1 * (s * std::f64::consts::PI).sin();
            let c = lerp(cup_a, cup_b, s);
            let c = [c[0], c[1], c[2] + lift];
            (over(c), c)
        } else if t < 2.5 {
            (over(cup_b), cup_b)
        } else if t < 3.0 {
            (lerp(over(cup_b), rest, (t - 2.5) / 0.5), cup_b)
        } else if t < 4.5 {
            (rest, cup_b)
        } else if t < 5.0 {
            (
                lerp(rest, [ball[0], ball[1], ball[2] + 0.08], (t - 4.5) / 0.5),
                cup_b,
            )
        } else if t < 5.3 {
            ([ball[0], ball[1], ball[2] + 0.08], cup_b)
        } else {
            (
                lerp([ball[0], ball[1], ball[2] + 0.08], rest, (t - 5.3) / 0.4),
                cup_b,
            )
        };
        let mut j = |p: [f64; 3]| {
            [
                p[0] + noise.next(0.003),
                p[1] + noise.next(0.003),
                p[2] + noise.next(0.003),
            ]
        };
        let (hand, cup, ball_n) = (j(hand), j(cup), j(ball));
        frames.push(json!({
            "t": t,
            "objects": [
                { "id": "table", "shape": { "box": [1.2, 0.8, 0.05] }, "pose": { "xyz": [0, 0, 0.725] } },
                { "id": "cup", "shape": { "cylinder": { "radius": 0.04, "height": 0.09 } }, "pose": { "xyz": cup } },
                { "id": "ball", "shape": { "sphere": { "radius": 0.04 } }, "pose": { "xyz": ball_n } }
            ],
            "humans": [
                { "id": "tom", "head": { "xyz": [1.2, 0, 1.6], "rpy": [0, 0.6, std::f64::consts::PI] },
                  "hand": { "xyz": hand, "rpy": [0, 0, std::f64::consts::PI] } }
            ]
        }));
    }
    let text = json!({ "base": "http://example.org/seq/", "frames": frames }).to_string();
    Sequence::from_json(&text).expect("valid sequence")
}

#[test]
fn take_and_put_gives_the_primitive_sequence_of_seed_002() {
    let seq = take_and_put();
    let robots = PlatformLibrary::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../robots"));
    let out = detect(
        &seq,
        &robots,
        &PrimitiveParams::default(),
        &Thresholds::default(),
    )
    .expect("detects");
    let moving = |x: &str| Primitive::Moving(x.to_owned());
    let contact = |x: &str, y: &str| {
        let (a, b) = if x < y { (x, y) } else { (y, x) };
        Primitive::Contact(a.to_owned(), b.to_owned())
    };
    // Enabling state: cup and ball on the table, both visible to Tom.
    assert!(
        out.initial.contains(&contact("cup", "table")),
        "{:?}",
        out.initial
    );
    assert!(out.initial.contains(&contact("ball", "table")));
    assert!(out.initial.contains(&Primitive::Visible("cup".to_owned())));
    assert!(
        !out.initial
            .iter()
            .any(|p| matches!(p, Primitive::Moving(_)))
    );

    assert_eq!(
        out.actions.len(),
        2,
        "two candidate actions: {:#?}",
        out.actions
    );
    let first: Vec<(Primitive, bool)> = out.actions[0]
        .events
        .iter()
        .map(|e| (e.primitive.clone(), e.holds))
        .collect();
    // Seed 002: the hand moves, touches the cup, both move, then both stop.
    let order = |p: &Primitive, holds: bool| {
        first
            .iter()
            .position(|(q, h)| q == p && *h == holds)
            .unwrap_or_else(|| panic!("no {p} {holds} in {first:?}"))
    };
    let hand_moves = order(&moving("tom.hand"), true);
    let touch = order(&contact("cup", "tom.hand"), true);
    let lift = order(&contact("cup", "table"), false);
    let cup_moves = order(&moving("cup"), true);
    let cup_stops = order(&moving("cup"), false);
    let put = order(&contact("cup", "table"), true);
    let release = order(&contact("cup", "tom.hand"), false);
    let hand_stops = order(&moving("tom.hand"), false);
    assert!(hand_moves < touch && touch < cup_moves && cup_moves < cup_stops);
    assert!(lift < put && put < hand_stops && release < hand_stops);
    let t_touch = out.actions[0].events[touch].t;
    assert!((1.3..1.7).contains(&t_touch), "touch at {t_touch}");

    // The second action touches the ball and nothing else moves.
    let second: Vec<&Primitive> = out.actions[1].events.iter().map(|e| &e.primitive).collect();
    assert!(second.contains(&&contact("ball", "tom.hand")), "{second:?}");
    assert!(!second.contains(&&moving("ball")), "{second:?}");

    // Jitter alone never makes an event: the table and ball never move.
    for e in &out.events {
        assert_ne!(e.primitive, moving("table"));
        assert_ne!(e.primitive, moving("ball"));
        assert_ne!(e.primitive, contact("ball", "table"));
    }
}

#[test]
fn a_sequence_with_time_going_backwards_is_rejected_with_its_path() {
    let text = r#"{"base": "http://example.org/s/", "frames": [{"t": 1.0}, {"t": 0.5}]}"#;
    let err = Sequence::from_json(text).expect_err("times must increase");
    assert_eq!(err.path, "frames[1].t");
}
