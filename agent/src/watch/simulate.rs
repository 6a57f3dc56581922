//! Simulated watching: scripted people doing cover, uncover, take, put,
//! touch and give at a table, seen by a robot of some platform through a
//! perception noise model, for the recognition benchmark and tests.
//!
//! Everything random comes from the seed: the people (names, where they
//! stand, how tall), the objects (names, shapes, sizes, where they lie,
//! distractors), the trajectories (speeds, easing, arc heights, pauses,
//! where things are carried) and the noise. A noise model adds a constant
//! per-entity calibration bias and Gaussian jitter to every position, and
//! drops detections (an object or a hand missing from a snapshot) in
//! bursts; it also sets the frame rate. The table is known (a fixed plane
//! the robot is calibrated to) and is not perturbed. Nothing here reads a learned
//! definition: the scripts are what people do, not what a matcher wants.

use crate::assess::world::{Human, Object, Robot, Sequence, ShapeSpec, World};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// The actions the simulator scripts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Act {
    /// Cover a small object with an upturned box or bowl.
    Cover,
    /// Lift the cover off it and set it aside.
    Uncover,
    /// Pick an object up from the table and keep it.
    Take,
    /// Set a held object down on the table and let go.
    Put,
    /// Touch an object and withdraw.
    Touch,
    /// Hand a held object to another person.
    Give,
}

impl Act {
    /// Every action, in a fixed order.
    pub const ALL: [Act; 6] = [
        Act::Cover,
        Act::Uncover,
        Act::Take,
        Act::Put,
        Act::Touch,
        Act::Give,
    ];

    /// The verb.
    pub fn verb(self) -> &'static str {
        match self {
            Act::Cover => "cover",
            Act::Uncover => "uncover",
            Act::Take => "take",
            Act::Put => "put",
            Act::Touch => "touch",
            Act::Give => "give",
        }
    }
}

/// A perception noise model.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseModel {
    /// A name for reports.
    pub name: String,
    /// Snapshots a second.
    pub rate_hz: f64,
    /// Standard deviation of the per-snapshot position jitter, metres.
    pub jitter: f64,
    /// Largest constant per-entity offset (calibration), metres.
    pub bias: f64,
    /// Chance an entity's detection starts dropping in a snapshot.
    pub drop_rate: f64,
    /// Snapshots a drop lasts.
    pub drop_burst: usize,
    /// Chance, per snapshot, that an object within [`OCCLUSION_RANGE`] of a
    /// person's hand is hidden by it (a drop of `drop_burst` snapshots):
    /// the occlusions of a camera that looks past the hands. 0 for none.
    pub occlusion: f64,
    /// Chance, per snapshot, that an object whose line of sight from the
    /// observer's eye ([`Observer::eye`]) passes through a person's arm (a
    /// capsule from the shoulder to the hand) or another object (a ball of
    /// its mean half extent) is hidden (a drop of `drop_burst` snapshots).
    /// 0 for none.
    pub line_of_sight: f64,
}

/// The radius of a person's arm, metres, for [`NoiseModel::line_of_sight`].
pub const ARM_RADIUS: f64 = 0.045;

/// How near a hand an object must be to be hidden by it, metres.
pub const OCCLUSION_RANGE: f64 = 0.12;

impl NoiseModel {
    /// Noise model A, the learning robot's: 30 Hz, 3 mm jitter, 4 mm bias,
    /// 2% single-snapshot drops.
    pub fn a() -> NoiseModel {
        NoiseModel {
            name: "A (30 Hz, jitter 3 mm, bias 4 mm, 2% drops)".into(),
            rate_hz: 30.0,
            jitter: 0.003,
            bias: 0.004,
            drop_rate: 0.02,
            drop_burst: 1,
            occlusion: 0.0,
            line_of_sight: 0.0,
        }
    }

    /// Noise model B: 20 Hz, 6 mm jitter, 8 mm bias, 4% drops in bursts of 3.
    pub fn b() -> NoiseModel {
        NoiseModel {
            name: "B (20 Hz, jitter 6 mm, bias 8 mm, 4% drops of 3 frames)".into(),
            rate_hz: 20.0,
            jitter: 0.006,
            bias: 0.008,
            drop_rate: 0.04,
            drop_burst: 3,
            occlusion: 0.0,
            line_of_sight: 0.0,
        }
    }

    /// Noise model C, for evaluation only (nothing is learned or tuned on
    /// it): 15 Hz, 4 mm jitter, 12 mm bias, 1% drops, and hands hiding
    /// what they come near (25% a snapshot), each drop 4 snapshots long.
    pub fn c() -> NoiseModel {
        NoiseModel {
            name: "C (15 Hz, jitter 4 mm, bias 12 mm, 1% drops, hands occlude 25%, 4 frames each)"
                .into(),
            rate_hz: 15.0,
            jitter: 0.004,
            bias: 0.012,
            drop_rate: 0.01,
            drop_burst: 4,
            occlusion: 0.25,
            line_of_sight: 0.0,
        }
    }

    /// Noise model E, for evaluation only, defined (after D's results,
    /// before any of its own) to check the change D's misses led to: 12 Hz,
    /// 7 mm jitter, 6 mm bias, 5% drops, hands hiding what they come near
    /// (15% a snapshot) and the line of sight as in D (40%), each drop 3
    /// snapshots long.
    pub fn e() -> NoiseModel {
        NoiseModel {
            name: "E (12 Hz, jitter 7 mm, bias 6 mm, 5% drops, hands occlude 15%, arms and objects in the line of sight 40%, 3 frames each)"
                .into(),
            rate_hz: 12.0,
            jitter: 0.007,
            bias: 0.006,
            drop_rate: 0.05,
            drop_burst: 3,
            occlusion: 0.15,
            line_of_sight: 0.4,
        }
    }

    /// Noise model D, for evaluation only, defined before any result was
    /// seen and run once: 25 Hz, 5 mm jitter, 10 mm bias, 3% drops in
    /// bursts of 5 snapshots, hands hiding what they come near (10% a
    /// snapshot), and objects hidden behind a person's arm or another
    /// object (50% a snapshot while the line of sight is blocked).
    pub fn d() -> NoiseModel {
        NoiseModel {
            name: "D (25 Hz, jitter 5 mm, bias 10 mm, 3% drops, hands occlude 10%, arms and objects in the line of sight 50%, 5 frames each)"
                .into(),
            rate_hz: 25.0,
            jitter: 0.005,
            bias: 0.010,
            drop_rate: 0.03,
            drop_burst: 5,
            occlusion: 0.1,
            line_of_sight: 0.5,
        }
    }
}

/// Whose people and things a trial draws: the names, sizes, placements
/// and trajectory ranges of the set that examples are learned from and
/// parameters tuned on, or of a held-out set that shares none of its
/// people or objects and uses wider ranges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cast {
    /// Learning and tuning.
    Tuning,
    /// Evaluation only.
    HeldOut,
}

/// An observing robot: its platform and how it stands.
#[derive(Debug, Clone, PartialEq)]
pub struct Observer {
    /// The robot's id.
    pub id: String,
    /// Platform folder name (panda, tiago, icub).
    pub platform: String,
    /// Base position (the table is ahead along +x).
    pub base: [f64; 3],
    /// Joint positions.
    pub joints: Vec<(String, f64)>,
}

impl Observer {
    /// A TIAGo with its torso up, looking down at the table.
    pub fn tiago(id: &str) -> Observer {
        Observer {
            id: id.into(),
            platform: "tiago".into(),
            base: [-0.45, 0.0, 0.0],
            joints: vec![
                ("torso_lift_joint".into(), 0.35),
                ("head_2_joint".into(), 0.8),
            ],
        }
    }

    /// Where the observer's camera is, roughly (the simulator knows no
    /// kinematics): above its base by the height of its head.
    pub fn eye(&self) -> [f64; 3] {
        let up = match self.platform.as_str() {
            "tiago" => 1.45,
            "icub" => 0.4,
            _ => 1.0,
        };
        [self.base[0] + 0.05, self.base[1], self.base[2] + up]
    }

    /// An iCub on a stand at the table's near edge, head bent down.
    pub fn icub(id: &str) -> Observer {
        Observer {
            id: id.into(),
            platform: "icub".into(),
            base: [-0.05, 0.0, 0.65],
            joints: vec![("neck_pitch".into(), -0.45)],
        }
    }
}

/// One scripted trial: the truth and what the robot saw.
#[derive(Debug, Clone)]
pub struct Trial {
    /// The action done.
    pub act: Act,
    /// Who did it.
    pub agent: String,
    /// The objects (or recipient) in the order a description names them.
    pub arguments: Vec<String>,
    /// "Larry takes the ball".
    pub description: String,
    /// The noisy snapshots.
    pub sequence: Sequence,
    /// When the person starts moving, seconds.
    pub start: f64,
    /// When the scripted motion ends.
    pub end: f64,
}

const TABLE_TOP: f64 = 0.75;
const HAND_GAP: f64 = 0.043;
const PEOPLE: [&str; 14] = [
    "larry", "robert", "john", "mary", "ann", "tom", "lucy", "paul", "eve", "sam", "nina", "omar",
    "ines", "kofi",
];
const HELD_OUT_PEOPLE: [&str; 14] = [
    "amara", "bjorn", "chen", "dara", "elif", "farid", "gita", "hugo", "ivy", "jonas", "keiko",
    "lars", "mina", "noor",
];

#[derive(Clone, Copy)]
struct Thing {
    name: &'static str,
    small: bool,
    shape: fn(&mut StdRng) -> ShapeSpec,
}

fn half_height(s: &ShapeSpec) -> f64 {
    s.half_extents()[2]
}

const THINGS: [Thing; 10] = [
    Thing {
        name: "ball",
        small: true,
        shape: |r| ShapeSpec::Sphere {
            radius: r.random_range(0.025..0.035),
        },
    },
    Thing {
        name: "apple",
        small: true,
        shape: |r| ShapeSpec::Sphere {
            radius: r.random_range(0.03..0.036),
        },
    },
    Thing {
        name: "toy",
        small: true,
        shape: |r| {
            let a = r.random_range(0.04..0.06);
            ShapeSpec::Box([a, a, a])
        },
    },
    Thing {
        name: "cube",
        small: true,
        shape: |r| {
            let a = r.random_range(0.035..0.055);
            ShapeSpec::Box([a, a, a])
        },
    },
    Thing {
        name: "cup",
        small: false,
        shape: |r| ShapeSpec::Cylinder {
            radius: r.random_range(0.03..0.04),
            height: r.random_range(0.07..0.1),
        },
    },
    Thing {
        name: "can",
        small: false,
        shape: |r| ShapeSpec::Cylinder {
            radius: r.random_range(0.028..0.034),
            height: r.random_range(0.1..0.12),
        },
    },
    Thing {
        name: "book",
        small: false,
        shape: |r| {
            ShapeSpec::Box([
                r.random_range(0.12..0.16),
                r.random_range(0.16..0.2),
                r.random_range(0.02..0.035),
            ])
        },
    },
    Thing {
        name: "mug",
        small: false,
        shape: |r| ShapeSpec::Cylinder {
            radius: r.random_range(0.035..0.045),
            height: r.random_range(0.08..0.1),
        },
    },
    Thing {
        name: "banana",
        small: true,
        shape: |r| ShapeSpec::Box([r.random_range(0.06..0.07), 0.03, 0.03]),
    },
    Thing {
        name: "bottle",
        small: false,
        shape: |r| ShapeSpec::Cylinder {
            radius: r.random_range(0.03..0.035),
            height: r.random_range(0.14..0.18),
        },
    },
];

const HELD_OUT_THINGS: [Thing; 10] = [
    Thing {
        name: "orange",
        small: true,
        shape: |r| ShapeSpec::Sphere {
            radius: r.random_range(0.032..0.04),
        },
    },
    Thing {
        name: "lemon",
        small: true,
        shape: |r| ShapeSpec::Sphere {
            radius: r.random_range(0.024..0.03),
        },
    },
    Thing {
        name: "dice",
        small: true,
        shape: |r| {
            let a = r.random_range(0.03..0.045);
            ShapeSpec::Box([a, a, a])
        },
    },
    Thing {
        name: "block",
        small: true,
        shape: |r| ShapeSpec::Box([r.random_range(0.05..0.07), 0.04, r.random_range(0.03..0.05)]),
    },
    Thing {
        name: "glass",
        small: false,
        shape: |r| ShapeSpec::Cylinder {
            radius: r.random_range(0.028..0.036),
            height: r.random_range(0.09..0.13),
        },
    },
    Thing {
        name: "jar",
        small: false,
        shape: |r| ShapeSpec::Cylinder {
            radius: r.random_range(0.04..0.05),
            height: r.random_range(0.1..0.14),
        },
    },
    Thing {
        name: "carton",
        small: false,
        shape: |r| {
            ShapeSpec::Box([
                r.random_range(0.06..0.08),
                r.random_range(0.06..0.08),
                r.random_range(0.15..0.2),
            ])
        },
    },
    Thing {
        name: "tin",
        small: false,
        shape: |r| ShapeSpec::Cylinder {
            radius: r.random_range(0.035..0.042),
            height: r.random_range(0.05..0.08),
        },
    },
    Thing {
        name: "sponge",
        small: true,
        shape: |r| ShapeSpec::Box([r.random_range(0.07..0.09), 0.05, 0.025]),
    },
    Thing {
        name: "vase",
        small: false,
        shape: |r| ShapeSpec::Cylinder {
            radius: r.random_range(0.03..0.04),
            height: r.random_range(0.16..0.2),
        },
    },
];

const COVERS: [&str; 3] = ["box", "bowl", "bucket"];
const HELD_OUT_COVERS: [&str; 3] = ["crate", "pot", "basket"];

/// The ranges a cast draws from.
struct Ranges {
    people: &'static [&'static str],
    things: &'static [Thing],
    covers: &'static [&'static str],
    /// Table centre offset, metres, each way.
    table: f64,
    /// How far behind the table's far edge people stand, metres.
    stand: std::ops::Range<f64>,
    /// Speed factor of every motion.
    speed: std::ops::Range<f64>,
    /// Arc heights, metres.
    lift: std::ops::Range<f64>,
    /// Pauses, seconds.
    pause: std::ops::Range<f64>,
    /// Cover sizes (width, height), metres.
    cover_w: std::ops::Range<f64>,
    cover_h: std::ops::Range<f64>,
}

impl Cast {
    fn ranges(self) -> Ranges {
        match self {
            Cast::Tuning => Ranges {
                people: &PEOPLE,
                things: &THINGS,
                covers: &COVERS,
                table: 0.03,
                stand: 0.0..0.15,
                speed: 0.8..1.3,
                lift: 0.04..0.14,
                pause: 0.15..0.45,
                cover_w: 0.13..0.16,
                cover_h: 0.11..0.13,
            },
            Cast::HeldOut => Ranges {
                people: &HELD_OUT_PEOPLE,
                things: &HELD_OUT_THINGS,
                covers: &HELD_OUT_COVERS,
                table: 0.05,
                stand: -0.05..0.2,
                speed: 0.7..1.5,
                lift: 0.03..0.17,
                pause: 0.1..0.6,
                cover_w: 0.12..0.18,
                cover_h: 0.1..0.15,
            },
        }
    }
}

/// Where every entity is at one instant (objects and hands).
type Poses = BTreeMap<String, [f64; 3]>;

/// A stretch of time in which some entities move to targets.
struct Phase {
    dur: f64,
    /// (entity, target, arc height)
    moves: Vec<(String, [f64; 3], f64)>,
    /// (object, hand it follows)
    carry: Vec<(String, String)>,
}

fn phase(dur: f64) -> Phase {
    Phase {
        dur,
        moves: Vec::new(),
        carry: Vec::new(),
    }
}

impl Phase {
    fn mv(mut self, who: &str, to: [f64; 3], lift: f64) -> Phase {
        self.moves.push((who.to_owned(), to, lift));
        self
    }
    fn carry(mut self, obj: &str, hand: &str) -> Phase {
        self.carry.push((obj.to_owned(), hand.to_owned()));
        self
    }
}

struct Script {
    start: Poses,
    phases: Vec<Phase>,
    smooth: bool,
}

impl Script {
    fn duration(&self) -> f64 {
        self.phases.iter().map(|p| p.dur).sum()
    }

    /// Poses at time `t` from the script's start.
    fn at(&self, t: f64) -> Poses {
        let mut poses = self.start.clone();
        let mut t0 = 0.0;
        for ph in &self.phases {
            let s = ((t - t0) / ph.dur).clamp(0.0, 1.0);
            let e = if self.smooth {
                s * s * (3.0 - 2.0 * s)
            } else {
                s
            };
            let before = poses.clone();
            for (who, to, lift) in &ph.moves {
                let from = before[who];
                let mut p = [0.0; 3];
                for k in 0..3 {
                    p[k] = from[k] + (to[k] - from[k]) * e;
                }
                p[2] += lift * (PI * e).sin();
                poses.insert(who.clone(), p);
            }
            for (obj, hand) in &ph.carry {
                let (o, h) = (before[obj], before[hand]);
                let now = poses[hand];
                poses.insert(
                    obj.clone(),
                    [
                        now[0] + o[0] - h[0],
                        now[1] + o[1] - h[1],
                        now[2] + o[2] - h[2],
                    ],
                );
            }
            if t < t0 + ph.dur {
                break;
            }
            t0 += ph.dur;
        }
        poses
    }
}

struct Person {
    id: String,
    head: [f64; 3],
    rest: [f64; 3],
}

fn gauss(rng: &mut StdRng) -> f64 {
    let u: f64 = rng.random_range(1e-12..1.0);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
}

fn pose(p: [f64; 3], yaw: f64, pitch: f64, roll: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// Distance from `p` to the segment `a`-`b`.
fn point_to_segment(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab = [0, 1, 2].map(|i| b[i] - a[i]);
    let len2: f64 = ab.iter().map(|x| x * x).sum();
    let s = if len2 > 0.0 {
        ((0..3).map(|i| (p[i] - a[i]) * ab[i]).sum::<f64>() / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [0, 1, 2].map(|i| a[i] + s * ab[i]))
}

/// Distance between the segments `a`-`b` and `c`-`d`, sampled along the
/// first at 1/32 of its length (close enough for an occlusion).
fn segments_apart(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    (0..=32)
        .map(|k| {
            let s = f64::from(k) / 32.0;
            point_to_segment([0, 1, 2].map(|i| a[i] + s * (b[i] - a[i])), c, d)
        })
        .fold(f64::INFINITY, f64::min)
}

/// A free spot on the table at least `min` from the others, noted in `spots`.
fn free_spot(spots: &mut Vec<[f64; 2]>, rng: &mut StdRng, table_c: [f64; 3], min: f64) -> [f64; 2] {
    for _ in 0..200 {
        let s = [
            table_c[0] + rng.random_range(-0.15..0.17),
            table_c[1] + rng.random_range(-0.35..0.35),
        ];
        if spots
            .iter()
            .all(|o| ((o[0] - s[0]).powi(2) + (o[1] - s[1]).powi(2)).sqrt() >= min)
        {
            spots.push(s);
            return s;
        }
    }
    let s = [table_c[0], table_c[1]];
    spots.push(s);
    s
}

/// Generates one trial of `act` from `seed` with the tuning cast, seen by
/// `observer` through `noise`.
pub fn trial(act: Act, seed: u64, observer: &Observer, noise: &NoiseModel) -> Trial {
    trial_of(Cast::Tuning, act, seed, observer, noise)
}

/// Generates one trial of `act` from `seed` with `cast`'s people, things
/// and ranges, seen by `observer` through `noise`.
pub fn trial_of(cast: Cast, act: Act, seed: u64, observer: &Observer, noise: &NoiseModel) -> Trial {
    let r = cast.ranges();
    let mut rng = StdRng::seed_from_u64(seed);
    let table_c = [
        0.45 + rng.random_range(-r.table..r.table),
        rng.random_range(-0.05..0.05),
        0.725,
    ];
    // People on the far side, facing the robot.
    let mut names: Vec<&str> = r.people.to_vec();
    let mut pick_name = |rng: &mut StdRng| names.remove(rng.random_range(0..names.len()));
    let n_people = if act == Act::Give {
        2
    } else {
        rng.random_range(1..3)
    };
    let mut people = Vec::new();
    let base_y = rng.random_range(-0.25..0.25);
    for i in 0..n_people {
        let y = base_y
            + if i == 0 {
                0.0
            } else if base_y > 0.0 {
                -0.5
            } else {
                0.5
            };
        let x = 1.05 + rng.random_range(r.stand.clone());
        let head = [x, y, 1.55 + rng.random_range(-0.1..0.12)];
        let rest = [
            x - 0.3 + rng.random_range(-0.05..0.05),
            y + rng.random_range(-0.12..0.12),
            0.95 + rng.random_range(-0.05..0.08),
        ];
        people.push(Person {
            id: pick_name(&mut rng).to_owned(),
            head,
            rest,
        });
    }
    // Spots on the table, kept apart.
    let mut spots: Vec<[f64; 2]> = Vec::new();
    let mut pool: Vec<Thing> = r.things.to_vec();
    let mut take_thing = |rng: &mut StdRng, small: bool| -> (Thing, ShapeSpec) {
        let idx: Vec<usize> = (0..pool.len())
            .filter(|&i| !small || pool[i].small)
            .collect();
        let t = pool.remove(idx[rng.random_range(0..idx.len())]);
        let s = (t.shape)(rng);
        (t, s)
    };
    let mut objects: Vec<Object> = vec![Object {
        id: "table".into(),
        class: None,
        shape: ShapeSpec::Box([0.6, 1.0, 0.05]),
        pose: pose(table_c, 0.0, 0.0, 0.0),
        open_top: false,
        wall: 0.01,
    }];
    let on_table = |s: &ShapeSpec, xy: [f64; 2]| [xy[0], xy[1], TABLE_TOP + half_height(s) + 0.001];
    let smooth = rng.random_bool(0.5);
    let speed = rng.random_range(r.speed.clone());
    let d = |rng: &mut StdRng, base: f64| base * speed * rng.random_range(0.85..1.2);
    let agent = &people[0];
    let hand = format!("{}.hand", agent.id);
    let mut start: Poses = BTreeMap::new();
    for p in &people {
        start.insert(format!("{}.hand", p.id), p.rest);
    }
    let mut shapes: BTreeMap<String, (ShapeSpec, bool)> = BTreeMap::new();
    let grip = |c: [f64; 3], s: &ShapeSpec| [c[0], c[1], c[2] + half_height(s) + HAND_GAP];
    let mut phases = Vec::new();
    let hold = |rng: &mut StdRng| phase(rng.random_range(r.pause.clone()));
    let lift = |rng: &mut StdRng| rng.random_range(r.lift.clone());
    let arguments: Vec<String>;
    let description: String;
    match act {
        Act::Take | Act::Touch => {
            let (t, s) = take_thing(&mut rng, false);
            let c = on_table(&s, free_spot(&mut spots, &mut rng, table_c, 0.2));
            start.insert(t.name.into(), c);
            shapes.insert(t.name.into(), (s, false));
            let g = grip(c, &s);
            phases.push(phase(d(&mut rng, 0.7)).mv(&hand, g, lift(&mut rng)));
            phases.push(hold(&mut rng));
            if act == Act::Take {
                let away = [
                    agent.rest[0] + rng.random_range(-0.05..0.05),
                    agent.rest[1] + rng.random_range(-0.1..0.1),
                    agent.rest[2] + rng.random_range(0.0..0.12),
                ];
                phases.push(
                    phase(d(&mut rng, 0.8))
                        .mv(&hand, away, lift(&mut rng))
                        .carry(t.name, &hand),
                );
            } else {
                phases.push(phase(d(&mut rng, 0.6)).mv(&hand, agent.rest, lift(&mut rng) * 0.5));
            }
            arguments = vec![t.name.into()];
            description = format!(
                "{} {}s the {}",
                agent.id,
                if act == Act::Take { "take" } else { "touche" },
                t.name
            );
        }
        Act::Put => {
            let (t, s) = take_thing(&mut rng, false);
            let target = on_table(&s, free_spot(&mut spots, &mut rng, table_c, 0.2));
            let held = [
                agent.rest[0] - 0.05,
                agent.rest[1],
                agent.rest[2] + rng.random_range(0.02..0.1),
            ];
            let c = [held[0], held[1], held[2] - half_height(&s) - HAND_GAP];
            start.insert(hand.clone(), held);
            start.insert(t.name.into(), c);
            shapes.insert(t.name.into(), (s, false));
            phases.push(
                phase(d(&mut rng, 0.8))
                    .mv(&hand, grip(target, &s), lift(&mut rng))
                    .carry(t.name, &hand),
            );
            phases.push(hold(&mut rng));
            phases.push(phase(d(&mut rng, 0.6)).mv(&hand, agent.rest, lift(&mut rng)));
            arguments = vec![t.name.into()];
            description = format!("{} puts the {}", agent.id, t.name);
        }
        Act::Give => {
            let other = &people[1];
            let other_hand = format!("{}.hand", other.id);
            let (t, s) = take_thing(&mut rng, false);
            let held = [
                agent.rest[0] - 0.05,
                agent.rest[1],
                agent.rest[2] + rng.random_range(0.05..0.12),
            ];
            let c = [held[0], held[1], held[2] - half_height(&s) - HAND_GAP];
            start.insert(hand.clone(), held);
            start.insert(t.name.into(), c);
            shapes.insert(t.name.into(), (s, false));
            let meet = [
                (agent.rest[0] + other.rest[0]) / 2.0 - 0.05,
                (agent.rest[1] + other.rest[1]) / 2.0,
                1.1 + rng.random_range(0.0..0.1),
            ];
            let obj_at = [meet[0], meet[1], meet[2] - half_height(&s) - HAND_GAP];
            // The recipient takes it by the side that faces them.
            let side = if other.rest[1] > agent.rest[1] {
                1.0
            } else {
                -1.0
            };
            let beside = [
                obj_at[0],
                obj_at[1] + side * (s.half_extents()[1] + HAND_GAP),
                obj_at[2],
            ];
            phases.push(
                phase(d(&mut rng, 0.8))
                    .mv(&hand, meet, lift(&mut rng) * 0.5)
                    .carry(t.name, &hand)
                    .mv(
                        &other_hand,
                        [beside[0], beside[1] + side * 0.08, beside[2]],
                        0.03,
                    ),
            );
            phases.push(phase(d(&mut rng, 0.3)).mv(&other_hand, beside, 0.0));
            phases.push(hold(&mut rng));
            let keep = [other.rest[0], other.rest[1], other.rest[2] + 0.05];
            phases.push(
                phase(d(&mut rng, 0.7))
                    .mv(&hand, agent.rest, lift(&mut rng) * 0.5)
                    .mv(&other_hand, keep, 0.03)
                    .carry(t.name, &other_hand),
            );
            arguments = vec![t.name.into(), other.id.clone()];
            description = format!("{} gives the {} to {}", agent.id, t.name, other.id);
        }
        Act::Cover | Act::Uncover => {
            let (t, s) = take_thing(&mut rng, true);
            let cover = r.covers[rng.random_range(0..r.covers.len())];
            let (w, h) = (
                rng.random_range(r.cover_w.clone()),
                rng.random_range(r.cover_h.clone()),
            );
            let cs = if cover == "box" {
                ShapeSpec::Box([w, w, h])
            } else {
                ShapeSpec::Cylinder {
                    radius: w / 2.0,
                    height: h,
                }
            };
            let under_xy = free_spot(&mut spots, &mut rng, table_c, 0.28);
            let under = on_table(&s, under_xy);
            // The cover stands beside the object as the robot sees it, not
            // in front of it (a person shows the robot what they do).
            let side = if under_xy[1] > table_c[1] { -1.0 } else { 1.0 };
            let aside_xy = [
                table_c[0] + rng.random_range(-0.1..0.1),
                under_xy[1] + side * rng.random_range(0.24..0.32),
            ];
            spots.push(aside_xy);
            let aside = on_table(&cs, aside_xy);
            let over = [under[0], under[1], TABLE_TOP + h / 2.0 + 0.001];
            start.insert(t.name.into(), under);
            shapes.insert(t.name.into(), (s, false));
            shapes.insert(cover.into(), (cs, true));
            let (from, to) = if act == Act::Cover {
                (aside, over)
            } else {
                (over, aside)
            };
            start.insert(cover.into(), from);
            phases.push(phase(d(&mut rng, 0.7)).mv(&hand, grip(from, &cs), lift(&mut rng)));
            phases.push(hold(&mut rng));
            phases.push(
                phase(d(&mut rng, 0.9))
                    .mv(&hand, grip(to, &cs), 0.12 + lift(&mut rng))
                    .carry(cover, &hand),
            );
            phases.push(hold(&mut rng));
            phases.push(phase(d(&mut rng, 0.6)).mv(&hand, agent.rest, lift(&mut rng)));
            arguments = vec![t.name.into(), cover.into()];
            description = format!(
                "{} {}s the {} with the {}",
                agent.id,
                act.verb(),
                t.name,
                cover
            );
        }
    }
    // Distractors, never touched.
    for _ in 0..rng.random_range(0..3) {
        let (t, s) = take_thing(&mut rng, false);
        let c = on_table(&s, free_spot(&mut spots, &mut rng, table_c, 0.16));
        start.insert(t.name.into(), c);
        shapes.insert(t.name.into(), (s, false));
    }
    let pre = rng.random_range(0.5..1.0);
    let script = Script {
        start,
        phases,
        smooth,
    };
    let total = pre + script.duration() + 1.5;
    let sequence = render(
        &script,
        pre,
        total,
        &shapes,
        &objects.remove(0),
        &people,
        observer,
        noise,
        &mut rng,
    );
    Trial {
        act,
        agent: agent.id.clone(),
        arguments,
        description,
        sequence,
        start: pre,
        end: pre + script.duration(),
    }
}

/// Two trials in one scene, the second's motion starting `pause` seconds
/// after the first's ends (less than the segment gap makes one segment of
/// two actions): every snapshot holds the entities of both (each trial's
/// first or last snapshot before or after it), the first's table and
/// robot. `None` when their people or objects share a name, or an object
/// of one stands within 0.15 m of an object of the other (the scenes would
/// run into each other). Both must be seen at the same rate.
pub fn one_after_another(first: &Trial, second: &Trial, pause: f64) -> Option<Sequence> {
    let (a, b) = (&first.sequence.frames, &second.sequence.frames);
    let (Some((_, a0)), Some((_, b0))) = (a.first(), b.first()) else {
        return None;
    };
    let rate = if a.len() > 1 {
        1.0 / (a[1].0 - a[0].0)
    } else {
        1.0
    };
    let clash = b0.objects.iter().filter(|o| o.id != "table").any(|o| {
        a0.objects.iter().any(|p| {
            p.id == o.id
                || (p.id != "table"
                    && (p.pose.translation.vector - o.pose.translation.vector).norm() < 0.15)
        })
    }) || b0
        .humans
        .iter()
        .any(|h| a0.humans.iter().any(|g| g.id == h.id));
    if clash {
        return None;
    }
    let shift = ((first.end + pause - second.start) * rate).round() as i64;
    let total = (a.len() as i64).max(shift + b.len() as i64).max(1) as usize;
    let frames = (0..total)
        .map(|k| {
            let (_, wa) = &a[k.min(a.len() - 1)];
            let kb = (k as i64 - shift).clamp(0, b.len() as i64 - 1) as usize;
            let (_, wb) = &b[kb];
            let mut w = wa.clone();
            w.objects
                .extend(wb.objects.iter().filter(|o| o.id != "table").cloned());
            w.humans.extend(wb.humans.iter().cloned());
            (k as f64 / rate, w)
        })
        .collect();
    Some(Sequence {
        base: first.sequence.base.clone(),
        frames,
    })
}

#[allow(clippy::too_many_arguments)]
fn render(
    script: &Script,
    pre: f64,
    total: f64,
    shapes: &BTreeMap<String, (ShapeSpec, bool)>,
    table: &Object,
    people: &[Person],
    observer: &Observer,
    noise: &NoiseModel,
    rng: &mut StdRng,
) -> Sequence {
    let base = "http://example.org/watch/".to_owned();
    let mut bias: BTreeMap<String, [f64; 3]> = BTreeMap::new();
    let mut dropped: BTreeMap<String, usize> = BTreeMap::new();
    let mut frames = Vec::new();
    let n = (total * noise.rate_hz).ceil() as usize;
    for k in 0..=n {
        let t = k as f64 / noise.rate_hz;
        let poses = script.at(t - pre);
        let hands: Vec<[f64; 3]> = people
            .iter()
            .map(|p| poses[&format!("{}.hand", p.id)])
            .collect();
        // An object near a hand may be hidden by it (noise models with
        // occlusion); hands themselves are not.
        let hidden = |p: [f64; 3], rng: &mut StdRng| {
            noise.occlusion > 0.0
                && hands.iter().any(|h| {
                    let d = (0..3).map(|i| (h[i] - p[i]).powi(2)).sum::<f64>();
                    d.sqrt() <= OCCLUSION_RANGE
                })
                && rng.random_bool(noise.occlusion.clamp(0.0, 1.0))
        };
        // Arms (shoulder to hand) and objects in the line of sight.
        let arms: Vec<([f64; 3], [f64; 3])> = people
            .iter()
            .zip(&hands)
            .map(|(p, h)| ([p.head[0], p.head[1], p.head[2] - 0.25], *h))
            .collect();
        let eye = observer.eye();
        let blocked = |name: &str, p: [f64; 3], rng: &mut StdRng| {
            if noise.line_of_sight <= 0.0 {
                return false;
            }
            let by_arm = arms
                .iter()
                .any(|(a, b)| segments_apart(eye, p, *a, *b) < ARM_RADIUS);
            let by_object = shapes.iter().any(|(other, (shape, _))| {
                let c = poses[other];
                let r = shape.half_extents().iter().sum::<f64>() / 3.0;
                other != name && point_to_segment(c, eye, p) < r
            });
            (by_arm || by_object) && rng.random_bool(noise.line_of_sight.clamp(0.0, 1.0))
        };
        let mut seen = |name: &str, p: [f64; 3], occluded: bool, rng: &mut StdRng| {
            let left = dropped.entry(name.to_owned()).or_insert(0);
            if *left > 0 {
                *left -= 1;
                return None;
            }
            if occluded || rng.random_bool(noise.drop_rate.clamp(0.0, 1.0)) {
                *left = noise.drop_burst.saturating_sub(1);
                return None;
            }
            let b = *bias.entry(name.to_owned()).or_insert_with(|| {
                // Calibration errors are mostly in the image plane.
                [1.0, 1.0, 0.25].map(|w| w * rng.random_range(-1.0..1.0) * noise.bias)
            });
            Some([0, 1, 2].map(|i| p[i] + b[i] + noise.jitter * gauss(rng)))
        };
        let mut objects = vec![table.clone()];
        for (name, (shape, cover)) in shapes {
            let occluded = hidden(poses[name], rng) || blocked(name, poses[name], rng);
            let Some(p) = seen(name, poses[name], occluded, rng) else {
                continue;
            };
            objects.push(Object {
                id: name.clone(),
                class: None,
                shape: *shape,
                pose: pose(p, 0.0, 0.0, if *cover { PI } else { 0.0 }),
                open_top: *cover,
                wall: 0.01,
            });
        }
        let humans = people
            .iter()
            .map(|p| {
                let key = format!("{}.hand", p.id);
                Human {
                    id: p.id.clone(),
                    class: "Human".into(),
                    head: pose(p.head, PI, 0.5, 0.0),
                    hand: seen(&key, poses[&key], false, rng).map(|h| pose(h, PI, 0.0, 0.0)),
                    pointing: false,
                    fov_deg: None,
                    foa_deg: None,
                    reach: None,
                }
            })
            .collect();
        let robots = vec![Robot {
            id: observer.id.clone(),
            platform: observer.platform.clone(),
            base: pose(observer.base, 0.0, 0.0, 0.0),
            joints: observer.joints.iter().cloned().collect(),
        }];
        frames.push((
            t,
            World {
                base: base.clone(),
                objects,
                humans,
                robots,
            },
        ));
    }
    Sequence { base, frames }
}
