//! Situation assessment (seed 001 section 3, SPARK): from one world snapshot
//! to symbolic facts, written into one model per agent (docs/reference/world-json.md,
//! graph `{base}models/{agent}`), and perceptual primitives over a sequence
//! of snapshots (seed 002 section III-A).
//!
//! Which model holds what (docs/situation-assessment.md has the full table):
//! a model holds only what its agent perceives (`perspective`). Every model
//! holds the object and agent types and its agent's own isVisible (true or
//! false for every object), looksAt, pointsAt; a robot's model holds every
//! object-object relation (isOn/isIn/isNextTo), its canReach and the
//! objects' places relative to it, plus what it computes from the others'
//! perspectives (their looksAt, pointsAt, canReach and relative places),
//! which is perspective taking; a person's model holds the relations
//! between objects they see and their reach and places of those objects
//! only. People are bodies (head and torso): they occlude, can be pointed
//! at and block reach. All thresholds are in [`Thresholds`].

pub mod location;
pub mod output;
pub mod perspective;
pub mod primitives;
pub mod reach;
pub mod relations;
pub mod scene;
pub mod visibility;
pub mod world;

pub use output::{Fact, Value, to_quads, write_nquads};
pub use perspective::Perspective;
pub use reach::ReachStats;
pub use scene::Scene;
pub use world::{Human, Object, Robot, Sequence, ShapeSpec, World, WorldError, WorldWarning};

use crate::platform::{PlatformError, PlatformLibrary};
use fleetkb_core::vocab::{kb, rdf};
use location::Sector;
use nalgebra::{Point3, Vector3};
use oxigraph::model::Quad;
use visibility::{Eye, Target};

/// Every threshold of the assessment, with the documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct Thresholds {
    /// isOn: largest gap (or overlap) between an object's bottom and the
    /// surface under its centre of mass, metres. Default 0.02.
    pub on_tolerance: f64,
    /// isOn: supports lower than the highest one under the object by more
    /// than this are not direct supports, metres. Default 0.005.
    pub support_level: f64,
    /// isIn: share of the object's box that must be inside the container's
    /// box (besides the centre being inside). Default 0.5.
    pub in_fraction: f64,
    /// isNextTo: largest gap as a share of the mean of both objects' largest
    /// extents. Default 0.5.
    pub next_to_ratio: f64,
    /// People's field of view, full cone angle in degrees. Default 120.
    pub human_fov_deg: f64,
    /// People's field of attention, full cone angle in degrees. Default 30.
    pub human_foa_deg: f64,
    /// People's reach from the shoulder, metres. Default 0.75.
    pub human_reach: f64,
    /// Shoulder height below the head centre, metres. Default 0.25.
    pub shoulder_drop: f64,
    /// Sample points sit at this share of the half extents. Default 0.8.
    pub sample_scale: f64,
    /// Share of the sample points inside the field of view that must have a
    /// clear line of sight (at least one). Default 0.2.
    pub visible_fraction: f64,
    /// How far the pointing cone reaches, metres. Default 10.
    pub pointing_range: f64,
    /// Full angle of the pointing cone, degrees. Default 10.
    pub pointing_cone_deg: f64,
    /// Half angle of the front (and behind) sector, degrees. Default 45.
    pub front_half_angle_deg: f64,
    /// isNear up to this horizontal distance, isFar beyond, metres. Default 1.5.
    pub near_distance: f64,
    /// IK: the tip must come this close to the object's centre, metres. Default 0.02.
    pub ik_tolerance: f64,
    /// IK: damping factor of damped least squares. Default 0.05.
    pub ik_damping: f64,
    /// IK: iterations per seed. Default 100.
    pub ik_iterations: usize,
    /// IK: seeds tried before giving up. Default 6.
    pub ik_restarts: usize,
    /// IK: longest Cartesian step per iteration, metres. Default 0.1.
    pub ik_max_step: f64,
}

impl Default for Thresholds {
    fn default() -> Thresholds {
        Thresholds {
            on_tolerance: 0.02,
            support_level: 0.005,
            in_fraction: 0.5,
            next_to_ratio: 0.5,
            human_fov_deg: 120.0,
            human_foa_deg: 30.0,
            human_reach: 0.75,
            shoulder_drop: 0.25,
            sample_scale: 0.8,
            visible_fraction: 0.2,
            pointing_range: 10.0,
            pointing_cone_deg: 10.0,
            front_half_angle_deg: 45.0,
            near_distance: 1.5,
            ik_tolerance: 0.02,
            ik_damping: 0.05,
            ik_iterations: 100,
            ik_restarts: 6,
            ik_max_step: 0.1,
        }
    }
}

/// Why a world cannot be assessed.
#[derive(Debug, thiserror::Error)]
pub enum AssessError {
    /// The world file is invalid.
    #[error(transparent)]
    World(#[from] WorldError),
    /// A robot's platform cannot be loaded.
    #[error("{path}: platform `{platform}`: {source}")]
    Platform {
        /// JSON path of the platform field.
        path: String,
        /// The platform name.
        platform: String,
        /// Why it failed.
        source: Box<PlatformError>,
    },
    /// A robot's joint state names a joint its platform lacks.
    #[error("{path}: platform `{platform}` has no joint named `{joint}`")]
    UnknownJoint {
        /// JSON path of the joint.
        path: String,
        /// The platform name.
        platform: String,
        /// The joint name.
        joint: String,
    },
    /// A fact is not valid RDF.
    #[error(transparent)]
    Output(#[from] output::OutputError),
}

/// What one agent perceives, from its own point of view.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentView {
    /// Local id of the agent.
    pub id: String,
    /// Whether the agent is a robot.
    pub is_robot: bool,
    /// Per object: visible to this agent.
    pub visible: Vec<bool>,
    /// Objects looked at.
    pub looks_at: Vec<usize>,
    /// What the pointing cone meets first (several candidates when a small
    /// thing stands in front of a bigger one).
    pub points_at: Vec<Target>,
    /// Objects within reach.
    pub can_reach: Vec<usize>,
    /// Per object: place relative to this agent.
    pub places: Vec<location::Place>,
}

/// The result of assessing one snapshot.
#[derive(Debug, Clone)]
pub struct Assessment {
    /// The object-object relations.
    pub symbolic: relations::Symbolic,
    /// Per agent (humans first, then robots, in world order).
    pub views: Vec<AgentView>,
    /// Per agent, in the order of `views`: what its model may hold.
    pub perspectives: Vec<Perspective>,
    /// Every fact, in its model.
    pub facts: Vec<Fact>,
    /// Reachability work done.
    pub reach_stats: ReachStats,
}

impl Assessment {
    /// What the agent with this local id perceives of the snapshot.
    pub fn perspective(&self, agent: &str) -> Option<&Perspective> {
        self.perspectives.iter().find(|p| p.agent == agent)
    }

    /// The facts as sorted quads.
    pub fn quads(&self) -> Result<Vec<Quad>, AssessError> {
        Ok(to_quads(&self.facts)?)
    }
}

/// Assesses a world (robots' platforms from `platforms`).
pub fn assess(
    world: &World,
    platforms: &PlatformLibrary,
    t: &Thresholds,
) -> Result<Assessment, AssessError> {
    let scene = Scene::build(world, platforms)?;
    Ok(assess_scene(&scene, t))
}

/// The eye of every agent (humans, then robots).
pub fn eyes(scene: &Scene, t: &Thresholds) -> Vec<(String, Eye)> {
    let mut out = Vec::new();
    for (i, h) in scene.world.humans.iter().enumerate() {
        let fov = h.fov_deg.unwrap_or(t.human_fov_deg);
        let foa = h.foa_deg.unwrap_or(t.human_foa_deg);
        out.push((
            h.id.clone(),
            Eye {
                origin: Point3::from(h.head.translation.vector).cast::<f32>(),
                forward: (h.head.rotation * Vector3::x()).cast::<f32>(),
                fov_half: (fov / 2.0).to_radians() as f32,
                foa_half: (foa / 2.0).to_radians() as f32,
                robot: None,
                human: Some(i),
            },
        ));
    }
    for (r, robot) in scene.robots.iter().enumerate() {
        let (origin, dir, _) = robot.camera();
        let cam = &robot.platform.profile.camera;
        out.push((
            scene.world.robots[r].id.clone(),
            Eye {
                origin: origin.cast::<f32>(),
                forward: dir.cast::<f32>(),
                fov_half: (cam.fov_deg / 2.0).to_radians() as f32,
                foa_half: (cam.foa_deg / 2.0).to_radians() as f32,
                robot: Some(r),
                human: None,
            },
        ));
    }
    out
}

/// Assesses a built scene.
pub fn assess_scene(scene: &Scene, t: &Thresholds) -> Assessment {
    let world = scene.world;
    let n = scene.object_count();
    let symbolic = relations::symbolic(scene, t);
    let mut stats = ReachStats::default();
    let mut views = Vec::new();
    let eyes = eyes(scene, t);
    for (a, (id, eye)) in eyes.iter().enumerate() {
        let visible = visibility::visibility(scene, eye, t);
        let looks_at = visibility::looks_at(scene, eye, &visible);
        let (points_at, can_reach, frame) = if a < world.humans.len() {
            let h = &world.humans[a];
            let points = match (&h.hand, h.pointing) {
                (Some(hand), true) => visibility::points_at(
                    scene,
                    &Point3::from(hand.translation.vector).cast::<f32>(),
                    &(hand.rotation * Vector3::x()).cast::<f32>(),
                    Some(a),
                    t,
                ),
                _ => Vec::new(),
            };
            let head = Point3::from(h.head.translation.vector);
            let reach = h.reach.unwrap_or(t.human_reach);
            let can: Vec<usize> = (0..n)
                .filter(|&i| reach::human_can_reach(scene, a, &head, reach, i, t))
                .collect();
            (points, can, h.head)
        } else {
            let r = a - world.humans.len();
            let mount = reach::mounts(scene, r, t);
            let can: Vec<usize> = (0..n)
                .filter(|i| !mount.contains(i))
                .filter(|&i| reach::robot_can_reach(scene, r, i, &symbolic, &mount, t, &mut stats))
                .collect();
            (Vec::new(), can, scene.robots[r].base_pose())
        };
        let places = (0..n)
            .map(|i| {
                location::place(
                    &frame,
                    &Point3::from(world.objects[i].pose.translation.vector),
                    t,
                )
            })
            .collect();
        views.push(AgentView {
            id: id.clone(),
            is_robot: a >= world.humans.len(),
            visible,
            looks_at,
            points_at,
            can_reach,
            places,
        });
    }
    let perspectives: Vec<Perspective> = views.iter().map(|v| perspective(world, v)).collect();
    let facts = facts(world, &symbolic, &views, &perspectives);
    Assessment {
        symbolic,
        views,
        perspectives,
        facts,
        reach_stats: stats,
    }
}

/// What an agent perceives: everything for a robot (the snapshot is its
/// perception), the agents and the objects they see for a person.
fn perspective(world: &World, view: &AgentView) -> Perspective {
    if view.is_robot {
        return Perspective::everything(&view.id);
    }
    let agents = world.humans.iter().map(|h| &h.id);
    let agents = agents.chain(world.robots.iter().map(|r| &r.id));
    let seen = world
        .objects
        .iter()
        .zip(&view.visible)
        .filter(|(_, v)| **v)
        .map(|(o, _)| &o.id);
    Perspective {
        agent: view.id.clone(),
        perceived: Some(agents.chain(seen).map(|id| world.iri(id)).collect()),
    }
}

fn target_iri(world: &World, t: Target) -> String {
    match t {
        Target::Object(i) => world.iri(&world.objects[i].id),
        Target::Human(h) => world.iri(&world.humans[h].id),
        Target::Robot(r) => world.iri(&world.robots[r].id),
    }
}

fn facts(
    world: &World,
    s: &relations::Symbolic,
    views: &[AgentView],
    perspectives: &[Perspective],
) -> Vec<Fact> {
    let mut out = Vec::new();
    let obj = |i: usize| world.iri(&world.objects[i].id);
    for (view, perspective) in views.iter().zip(perspectives) {
        let graph = world.model_iri(&view.id);
        let mut add = |s: String, p: &str, o: Value| {
            let object = match &o {
                Value::Iri(iri) => Some(iri.as_str()),
                Value::Bool(_) => None,
            };
            if !perspective.covers(&s, p, object) {
                return;
            }
            out.push(Fact {
                graph: graph.clone(),
                subject: s,
                predicate: p.to_owned(),
                object: o,
            })
        };
        // Types in every model; object-object relations as perceived.
        for o in &world.objects {
            if let Some(c) = &o.class {
                add(world.iri(&o.id), rdf::TYPE, Value::Iri(kb::iri(c)));
            }
        }
        for h in &world.humans {
            add(world.iri(&h.id), rdf::TYPE, Value::Iri(kb::iri(&h.class)));
        }
        for r in &world.robots {
            add(world.iri(&r.id), rdf::TYPE, Value::Iri(kb::iri("Robot")));
        }
        for &(a, b) in &s.on {
            add(obj(a), kb::IS_ON, Value::Iri(obj(b)));
        }
        for &(a, b) in &s.inside {
            add(obj(a), kb::IS_IN, Value::Iri(obj(b)));
        }
        for &(a, b) in &s.next_to {
            add(obj(a), kb::IS_NEXT_TO, Value::Iri(obj(b)));
            add(obj(b), kb::IS_NEXT_TO, Value::Iri(obj(a)));
        }
        // The agent's own visibility: a property of the object, so only here.
        for (i, v) in view.visible.iter().enumerate() {
            add(obj(i), kb::IS_VISIBLE, Value::Bool(*v));
        }
        // Agent-subject facts: own ones, and in a robot's model everyone's.
        for other in views {
            if other.id != view.id && !view.is_robot {
                continue;
            }
            let agent = world.iri(&other.id);
            for &i in &other.looks_at {
                add(agent.clone(), kb::LOOKS_AT, Value::Iri(obj(i)));
            }
            for &target in &other.points_at {
                add(
                    agent.clone(),
                    kb::POINTS_AT,
                    Value::Iri(target_iri(world, target)),
                );
            }
            for &i in &other.can_reach {
                add(agent.clone(), kb::CAN_REACH, Value::Iri(obj(i)));
            }
            for (i, place) in other.places.iter().enumerate() {
                let sector = match place.sector {
                    Sector::Front => kb::IS_IN_FRONT_OF,
                    Sector::Left => kb::IS_LEFT_OF,
                    Sector::Behind => kb::IS_BEHIND,
                    Sector::Right => kb::IS_RIGHT_OF,
                };
                add(obj(i), sector, Value::Iri(agent.clone()));
                let proximity = if place.near { kb::IS_NEAR } else { kb::IS_FAR };
                add(obj(i), proximity, Value::Iri(agent.clone()));
            }
        }
    }
    out.sort();
    out.dedup();
    out
}
