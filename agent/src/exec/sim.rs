//! The one executor interface and the simulated executor (SPEC section
//! 11): the simulator moves objects in the world snapshot, checks reach
//! with the robot's URDF (the assessment's IK) and collisions with parry,
//! so a real driver can replace it behind [`Executor`].
//!
//! A grasp is modelled as the hand sweeping along its approach (top: down
//! onto the object; side: horizontally from the robot towards it) from
//! outside the object's neighbourhood to its centre: two fingers and a
//! palm, boxes sized from the object and the profile's gripper opening,
//! checked against every body but the target and the robot itself every
//! centimetre. The arm (up to the wrist) is checked at the approach pose
//! and along a planned joint-space path to it. A side grasp into a drawer
//! fails because the fingers cross its wall; a top grasp comes down
//! between the walls. On success the object follows the hand (it is held,
//! then lifted back to the approach pose); a release puts it on (or, for
//! an open container, into) the location. `point` and `orient` only check
//! the object is there.

use super::motion::{Dmp, Effort, path_free, plan_path, sample_path};
use crate::assess::reach::{arm_free, mounts, solve_ik, solve_position};
use crate::assess::{ReachStats, Scene, Thresholds, World};
use crate::platform::{JointKind, Platform, PlatformLibrary};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use parry3d::shape::Cuboid;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::time::Instant;

/// How the hand approaches an object (seed 004's geometric skill).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspType {
    /// Down onto the object from above.
    Top,
    /// Horizontally, from the robot towards the object.
    Side,
}

impl GraspType {
    /// Both, in the order a robot with no experience tries them.
    pub const ALL: [GraspType; 2] = [GraspType::Side, GraspType::Top];

    /// The vocabulary's individual (`kb:topGrasp`).
    pub fn iri(self) -> &'static str {
        match self {
            GraspType::Top => fleetkb_core::vocab::kb::TOP_GRASP,
            GraspType::Side => fleetkb_core::vocab::kb::SIDE_GRASP,
        }
    }

    /// The words for it.
    pub fn words(self) -> &'static str {
        match self {
            GraspType::Top => "top grasp",
            GraspType::Side => "side grasp",
        }
    }

    /// The grasp type an IRI names.
    pub fn from_iri(iri: &str) -> Option<GraspType> {
        [GraspType::Top, GraspType::Side]
            .into_iter()
            .find(|g| g.iri() == iri)
    }
}

/// One atomic step for an executor.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRequest {
    /// The profile's atomic action (`grasp`, `release`, `reach`, ...).
    pub action: String,
    /// The object acted on (world id).
    pub object: Option<String>,
    /// The location (world id).
    pub location: Option<String>,
    /// The grasp to use for `grasp`.
    pub grasp: GraspType,
    /// A stored hand motion to adapt for a grasp (3-D, the hand's path
    /// relative to the object, as [`StepResult::hand_path`] gives it):
    /// re-targeted from the hand's place to the approach pose and checked
    /// along its path; when it does not fit, the motion is planned.
    pub motion: Option<Dmp>,
}

/// What an executor did with a step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepResult {
    /// `None` when the step ran; else why not, as the end of "I cannot
    /// ... because ..." ("my fingers would hit drawer-1").
    pub failure: Option<String>,
    /// What it cost.
    pub effort: Effort,
    /// The arm's joint path (movable arm joints, in chain order), if it moved.
    pub trajectory: Vec<Vec<f64>>,
    /// After a grasp: the hand's path to the approach pose relative to the
    /// object (metres, world axes), what a body-independent motion is
    /// learned from.
    pub hand_path: Vec<Vec<f64>>,
    /// Whether the motion was adapted from the stored one (not planned).
    pub adapted: bool,
}

/// The interface between the agent and a body: real drivers and the
/// simulator implement it.
pub trait Executor {
    /// The world as the executor last perceived it.
    fn world(&self) -> &World;
    /// The world, for perception updates (a person moved something).
    fn world_mut(&mut self) -> &mut World;
    /// The robot it drives (world id).
    fn robot(&self) -> &str;
    /// The platform name of that robot.
    fn platform(&self) -> &str;
    /// The object it holds, if any.
    fn holding(&self) -> Option<&str>;
    /// Runs one atomic step.
    fn perform(&mut self, step: &StepRequest) -> StepResult;
}

/// Distance from the object's surface at which an approach starts, metres.
pub const APPROACH: f64 = 0.15;
/// Waypoints a stored motion is rolled out to when it is adapted.
pub const ADAPT_WAYPOINTS: usize = 10;
/// Samples of the hand's path a grasp's motion is learned from.
pub const HAND_SAMPLES: usize = 20;
const FINGER: [f64; 3] = [0.025, 0.008, 0.008]; // half extents: along approach, closing, third
const PALM_HALF: [f64; 2] = [0.02, 0.012]; // along approach, third axis

/// The object a grasp is for.
struct Target {
    index: usize,
    centre: Vector3<f64>,
    half: Vector3<f64>,
    bottom: f64,
    towards: Vector3<f64>,
    opening: f64,
}

impl Target {
    /// Half the object's extent along the unit vector `dir`: exact for a
    /// convex shape (its support points), the box's otherwise.
    fn half_along(&self, scene: &Scene, dir: &Vector3<f64>) -> f64 {
        let body = &scene.bodies[self.index];
        match body.shape.as_support_map() {
            Some(sm) => {
                let d = dir.cast::<f32>();
                let hi = sm.support_point(&body.pose, &d).coords.dot(&d);
                let lo = sm.support_point(&body.pose, &-d).coords.dot(&d);
                f64::from(hi - lo) / 2.0
            }
            None => {
                let h = self.half;
                dir.x.abs() * h.x + dir.y.abs() * h.y + dir.z.abs() * h.z
            }
        }
    }
}

/// A successful approach: where the object ends up lifted, the arm's path
/// to the approach pose and the posture at the grip.
struct Approached {
    lifted: Vector3<f64>,
    path: Vec<Vec<f64>>,
    posture: Vec<f64>,
    adapted: bool,
}

/// The simulated executor, over the platforms of a library it borrows.
#[derive(Debug)]
pub struct SimExecutor<'p> {
    world: World,
    platforms: &'p PlatformLibrary,
    robot: String,
    platform: String,
    held: Option<String>,
    thresholds: Thresholds,
}

/// Why a simulator cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The robot is not in the world.
    #[error("the world has no robot `{0}`")]
    NoRobot(String),
    /// The world does not assess (platform, joints).
    #[error(transparent)]
    Assess(#[from] crate::assess::AssessError),
}

impl<'p> SimExecutor<'p> {
    /// A simulator driving `robot` of `world`.
    pub fn new(
        world: World,
        platforms: &'p PlatformLibrary,
        robot: &str,
    ) -> Result<Self, SimError> {
        let platform = world
            .robots
            .iter()
            .find(|r| r.id == robot)
            .map(|r| r.platform.clone())
            .ok_or_else(|| SimError::NoRobot(robot.to_owned()))?;
        Scene::build(&world, platforms)?;
        Ok(SimExecutor {
            world,
            platforms,
            robot: robot.to_owned(),
            platform,
            held: None,
            thresholds: Thresholds::default(),
        })
    }

    /// The hand holds `held` (a plan resumed on a new snapshot); an
    /// object the world does not have is not held.
    pub fn set_holding(&mut self, held: Option<String>) {
        self.held = held.filter(|h| self.object_index(h).is_some());
    }

    /// Consumes the simulator, giving back its world.
    pub fn into_world(self) -> World {
        self.world
    }

    fn robot_index(&self) -> usize {
        self.world
            .robots
            .iter()
            .position(|r| r.id == self.robot)
            .unwrap_or(0)
    }

    fn object_index(&self, id: &str) -> Option<usize> {
        self.world.objects.iter().position(|o| o.id == id)
    }

    /// Sets the robot's joints from a full joint vector.
    fn set_joints(&mut self, scene_q: &[f64]) {
        let r = self.robot_index();
        let Ok(p) = self.platforms.get(&self.platform) else {
            return;
        };
        let joints = &mut self.world.robots[r].joints;
        for (j, joint) in p.model.joints.iter().enumerate() {
            if joint.is_movable() {
                joints.insert(joint.name.clone(), scene_q[j]);
            }
        }
    }

    fn grasp(
        &mut self,
        object: &str,
        grasp: GraspType,
        motion: Option<&Dmp>,
        effort: &mut Effort,
    ) -> StepResult {
        let fail = |failure: String, effort: &Effort| StepResult {
            failure: Some(failure),
            effort: *effort,
            trajectory: Vec::new(),
            ..Default::default()
        };
        if let Some(h) = &self.held {
            return fail(format!("I am already holding the {h}"), effort);
        }
        let Some(i) = self.object_index(object) else {
            return fail("I do not know where it is".into(), effort);
        };
        let Ok(scene) = Scene::build(&self.world, self.platforms) else {
            return fail("my world model does not build".into(), effort);
        };
        let r = self.robot_index();
        let robot = &scene.robots[r];
        let centre = self.world.objects[i].pose.translation.vector;
        let aabb = scene.bodies[i].aabb;
        let half = (aabb.maxs - aabb.mins).cast::<f64>() / 2.0;
        let towards = {
            let base = robot.base_pose().translation.vector;
            let v = Vector3::new(centre.x - base.x, centre.y - base.y, 0.0);
            if v.norm() < 1e-6 {
                Vector3::x()
            } else {
                v.normalize()
            }
        };
        let opening = gripper_opening(&robot.platform);
        // The approach directions a grasp type allows: from above; from the
        // side, straight from the robot, then from its left and its right.
        let approaches: Vec<Vector3<f64>> = match grasp {
            GraspType::Top => vec![-Vector3::z()],
            GraspType::Side => {
                let left = Vector3::z().cross(&towards);
                vec![towards, left, -left]
            }
        };
        let target = Target {
            index: i,
            centre,
            half,
            bottom: aabb.mins.z as f64,
            towards,
            opening,
        };
        let mut first_failure = None;
        for d in approaches {
            match self.approach(&scene, r, &target, (d, grasp), motion, effort) {
                Ok(done) => {
                    let hand_path = hand_path(&scene.robots[r], &done.path, &centre);
                    drop(scene);
                    // Hold it and lift it back out along the approach.
                    self.held = Some(object.to_owned());
                    self.world.objects[i].pose.translation.vector = done.lifted;
                    self.set_joints(done.path.last().map_or(&done.posture, |q| q));
                    return StepResult {
                        failure: None,
                        effort: *effort,
                        trajectory: arm_columns(self.platforms, &self.platform, &done.path),
                        hand_path,
                        adapted: done.adapted,
                    };
                }
                Err(why) => {
                    first_failure.get_or_insert(why);
                }
            }
        }
        fail(first_failure.unwrap_or_default(), effort)
    }

    /// One approach of a grasp along `d`: the gripper's opening across the
    /// object, IK and a planned path to the approach pose, IK on to the
    /// grip, then the hand swept from one to the other. `Err` says why not.
    fn approach(
        &self,
        scene: &Scene,
        r: usize,
        t: &Target,
        (d, grasp): (Vector3<f64>, GraspType),
        motion: Option<&Dmp>,
        effort: &mut Effort,
    ) -> Result<Approached, String> {
        let w = if d.z.abs() > 0.5 {
            Vector3::z().cross(&t.towards)
        } else {
            Vector3::z().cross(&d)
        };
        let width = 2.0 * t.half_along(scene, &w);
        if width > t.opening {
            return Err(format!(
                "it is {:.0} mm wide across a {} and my gripper opens {:.0} mm",
                width * 1000.0,
                grasp.words(),
                t.opening * 1000.0
            ));
        }
        let along = t.half_along(scene, &d);
        // Where the hand closes: the centre, except that a top grasp stops
        // with the fingertips just above the object's bottom (a flat part
        // is pinched, the fingers never dig into what it stands on).
        let centre = t.centre;
        let grip = match grasp {
            GraspType::Side => centre,
            GraspType::Top => Vector3::new(
                centre.x,
                centre.y,
                centre.z.max(t.bottom + FINGER[0] + 0.002),
            ),
        };
        let travel = along + APPROACH - (grip - centre).norm();
        let start = grip - d * travel;
        // The motion to the approach pose: the stored one adapted, else
        // (or when it does not fit this body and scene) planned.
        let adapted = motion.and_then(|m| self.follow(scene, r, m, t, (&start, &grip), effort));
        let was_adapted = adapted.is_some();
        let Some((path, posture)) =
            adapted.or_else(|| self.reach_pose(scene, r, &start, &grip, Some(t.index), effort))
        else {
            return Err(format!(
                "I cannot reach it with a {} from where I stand",
                grasp.words()
            ));
        };
        // The hand along the approach: fingers either side, palm behind.
        let u = d.cross(&w);
        let frame = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            Matrix3::from_columns(&[d, w, u]),
        ));
        let finger = Cuboid::new(Vector3::new(FINGER[0], FINGER[1], FINGER[2]).cast::<f32>());
        let palm = Cuboid::new(
            Vector3::new(PALM_HALF[0], width / 2.0 + 2.0 * FINGER[1], PALM_HALF[1]).cast::<f32>(),
        );
        let spread = width / 2.0 + FINGER[1] + 0.005;
        let held = self.held.as_deref().and_then(|h| self.object_index(h));
        // Each box translates along its own first axis, so the volume it
        // sweeps from `start` to the grip is that box lengthened by the
        // travel: one exact check per part for the whole approach.
        let mid = start + d * (travel / 2.0);
        let long = |c: &Cuboid| {
            let mut h = c.half_extents;
            h.x += (travel / 2.0) as f32;
            Cuboid::new(h)
        };
        let parts = [
            (long(&finger), mid + w * spread),
            (long(&finger), mid - w * spread),
            (long(&palm), mid - d * (FINGER[0] + PALM_HALF[0])),
        ];
        for (shape, at) in &parts {
            effort.collision_checks += 1;
            effort.phases.hand += 1;
            let pose = Isometry3::from_parts(Translation3::from(*at), frame).cast::<f32>();
            if let Some(hit) = first_hit(scene, shape, &pose, &[Some(t.index), held]) {
                return Err(format!(
                    "my fingers would hit the {} on the way in ({})",
                    self.world.objects[hit].id,
                    grasp.words()
                ));
            }
        }
        Ok(Approached {
            lifted: start + (centre - grip),
            path,
            posture,
            adapted: was_adapted,
        })
    }

    /// A stored hand motion re-targeted from where the hand is to
    /// `approach` (relative to the object), followed by IK from waypoint to
    /// waypoint (each solve starts at the last posture), the joint path
    /// checked at the planner's resolution, then IK on to `goal`. `None`
    /// when it does not fit (a waypoint out of reach, a collision): the
    /// caller plans instead. The effort spent is counted either way.
    fn follow(
        &self,
        scene: &Scene,
        r: usize,
        motion: &Dmp,
        t: &Target,
        (approach, goal): (&Vector3<f64>, &Vector3<f64>),
        effort: &mut Effort,
    ) -> Option<(Vec<Vec<f64>>, Vec<f64>)> {
        if motion.start.len() != 3 || motion.goal.len() != 3 {
            return None;
        }
        let th = &self.thresholds;
        let robot = &scene.robots[r];
        let p = &robot.platform;
        let root_world = robot.link_poses[p.arm.root];
        let in_root = |at: &Vector3<f64>| {
            root_world.inverse_transform_vector(&(at - root_world.translation.vector))
        };
        let hand = robot.link_poses[p.arm.tip].translation.vector - t.centre;
        let to = approach - t.centre;
        let way = motion.rollout(hand.as_slice(), to.as_slice(), ADAPT_WAYPOINTS);
        let mut q = robot.q.clone();
        let mut path = vec![q.clone()];
        for y in way.iter().skip(1) {
            let at = t.centre + Vector3::new(y[0], y[1], y[2]);
            effort.ik_solves += 1;
            if !solve_position(robot, &in_root(&at), &mut q, th) {
                return None;
            }
            path.push(q.clone());
        }
        let mount = mounts(scene, r, th);
        let none = BTreeSet::new();
        let free = path_free(&path, &p.arm.movable, effort, |q| {
            arm_free(scene, r, q, Some(t.index), &none, &mount, false)
        });
        if !free {
            return None;
        }
        let mut q_g = q;
        effort.ik_solves += 1;
        solve_position(robot, &in_root(goal), &mut q_g, th).then_some((path, q_g))
    }

    /// IK to `approach` (arm checked) and a planned path to it from the
    /// current posture, then IK on to `goal`. Returns the path (full joint
    /// vectors, ending at the approach posture) and the posture at `goal`.
    fn reach_pose(
        &self,
        scene: &Scene,
        r: usize,
        approach: &Vector3<f64>,
        goal: &Vector3<f64>,
        target: Option<usize>,
        effort: &mut Effort,
    ) -> Option<(Vec<Vec<f64>>, Vec<f64>)> {
        let t = &self.thresholds;
        let mount = mounts(scene, r, t);
        let held = self.held.as_deref().and_then(|h| self.object_index(h));
        let ignore = held.or(target);
        let none = BTreeSet::new();
        let mut stats = ReachStats::default();
        let q_a = solve_ik(scene, r, approach, 0xa11, t, &mut stats, |q, s| {
            s.collision_checks += 1;
            arm_free(scene, r, q, ignore, &none, &mount, false)
        });
        effort.ik_solves += stats.ik_solves;
        effort.collision_checks += stats.collision_checks;
        effort.phases.ik += stats.collision_checks;
        let q_a = q_a?;
        let robot = &scene.robots[r];
        let p = &robot.platform;
        let limits: Vec<(f64, f64)> = p
            .arm
            .movable
            .iter()
            .map(|&j| {
                let joint = &p.model.joints[j];
                if joint.lower.is_finite() && joint.upper.is_finite() {
                    (joint.lower, joint.upper)
                } else {
                    (-std::f64::consts::PI, std::f64::consts::PI)
                }
            })
            .collect();
        let path = plan_path(&robot.q, &q_a, &p.arm.movable, &limits, effort, |q| {
            arm_free(scene, r, q, ignore, &none, &mount, false)
        })?;
        let root_world = robot.link_poses[p.arm.root];
        let in_root = root_world.inverse_transform_vector(&(goal - root_world.translation.vector));
        let mut q_g = q_a.clone();
        effort.ik_solves += 1;
        if !solve_position(robot, &in_root, &mut q_g, t) {
            return None;
        }
        Some((path, q_g))
    }

    fn release(&mut self, location: &str, effort: &mut Effort) -> StepResult {
        let fail = |failure: String, effort: &Effort| StepResult {
            failure: Some(failure),
            effort: *effort,
            trajectory: Vec::new(),
            ..Default::default()
        };
        let Some(held) = self.held.clone() else {
            return fail("I am not holding anything".into(), effort);
        };
        let (Some(h), Some(l)) = (self.object_index(&held), self.object_index(location)) else {
            return fail(format!("I do not know where the {location} is"), effort);
        };
        let Ok(scene) = Scene::build(&self.world, self.platforms) else {
            return fail("my world model does not build".into(), effort);
        };
        let r = self.robot_index();
        let held_half = {
            let a = scene.bodies[h].aabb;
            ((a.maxs - a.mins) / 2.0).cast::<f64>()
        };
        let place_aabb = scene.bodies[l].aabb;
        let loc = &self.world.objects[l];
        let floor = if loc.open_top {
            place_aabb.mins.z as f64 + loc.wall
        } else {
            place_aabb.maxs.z as f64
        };
        let c = loc.pose.translation.vector;
        let place = Vector3::new(c.x, c.y, floor + held_half.z + 0.003);
        // Is there room? The held object at its place against the rest.
        let (shape, _) = crate::assess::scene::object_shape(&self.world.objects[h]);
        let rotation = self.world.objects[h].pose.rotation;
        let pose = Isometry3::from_parts(Translation3::from(place), rotation).cast::<f32>();
        effort.collision_checks += 1;
        effort.phases.hand += 1;
        if let Some(hit) = first_hit(&scene, &*shape, &pose, &[Some(h)]) {
            return fail(
                format!(
                    "there is no room on the {location}: the {} is in the way",
                    self.world.objects[hit].id
                ),
                effort,
            );
        }
        let approach = place + Vector3::z() * APPROACH;
        let Some((trajectory, q_g)) =
            self.reach_pose(&scene, r, &approach, &place, Some(l), effort)
        else {
            return fail(format!("I cannot reach the {location}"), effort);
        };
        drop(scene);
        let _ = q_g;
        self.world.objects[h].pose.translation.vector = place;
        self.held = None;
        self.set_joints(trajectory.last().map_or(&q_g, |q| q));
        StepResult {
            failure: None,
            effort: *effort,
            trajectory: arm_columns(self.platforms, &self.platform, &trajectory),
            ..Default::default()
        }
    }

    fn reach(&mut self, object: &str, effort: &mut Effort) -> StepResult {
        let Some(i) = self.object_index(object) else {
            return StepResult {
                failure: Some("I do not know where it is".into()),
                effort: *effort,
                trajectory: Vec::new(),
                ..Default::default()
            };
        };
        let Ok(scene) = Scene::build(&self.world, self.platforms) else {
            return StepResult {
                failure: Some("my world model does not build".into()),
                effort: *effort,
                trajectory: Vec::new(),
                ..Default::default()
            };
        };
        let r = self.robot_index();
        let c = self.world.objects[i].pose.translation.vector;
        let half = (scene.bodies[i].aabb.maxs.z - scene.bodies[i].aabb.mins.z) as f64 / 2.0;
        let above = c + Vector3::z() * (half + APPROACH);
        match self.reach_pose(&scene, r, &above, &above, Some(i), effort) {
            Some((trajectory, q)) => {
                drop(scene);
                self.set_joints(&q);
                StepResult {
                    failure: None,
                    effort: *effort,
                    trajectory: arm_columns(self.platforms, &self.platform, &trajectory),
                    ..Default::default()
                }
            }
            None => StepResult {
                failure: Some("it is out of my reach".into()),
                effort: *effort,
                trajectory: Vec::new(),
                ..Default::default()
            },
        }
    }
}

impl Executor for SimExecutor<'_> {
    fn world(&self) -> &World {
        &self.world
    }

    fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    fn robot(&self) -> &str {
        &self.robot
    }

    fn platform(&self) -> &str {
        &self.platform
    }

    fn holding(&self) -> Option<&str> {
        self.held.as_deref()
    }

    fn perform(&mut self, step: &StepRequest) -> StepResult {
        let started = Instant::now();
        let mut effort = Effort::default();
        let missing = |what: &str| StepResult {
            failure: Some(format!("nobody told me {what}")),
            effort: Effort::default(),
            trajectory: Vec::new(),
            ..Default::default()
        };
        let mut result = match step.action.as_str() {
            "grasp" => match &step.object {
                Some(o) => self.grasp(o, step.grasp, step.motion.as_ref(), &mut effort),
                None => missing("what to grasp"),
            },
            "release" => match (&step.location, &self.held) {
                (Some(l), _) => self.release(&l.clone(), &mut effort),
                (None, Some(_)) => missing("where to put it"),
                (None, None) => self.release("", &mut effort),
            },
            "reach" => match &step.object {
                Some(o) => self.reach(o, &mut effort),
                None => missing("what to reach"),
            },
            _ => match &step.object {
                Some(o) if self.object_index(o).is_none() => StepResult {
                    failure: Some("I do not know where it is".into()),
                    effort,
                    trajectory: Vec::new(),
                    ..Default::default()
                },
                _ => StepResult {
                    failure: None,
                    effort,
                    trajectory: Vec::new(),
                    ..Default::default()
                },
            },
        };
        result.effort.micros = started.elapsed().as_micros() as u64;
        result
    }
}

/// How wide the gripper opens, metres: for prismatic fingers the sum of
/// their travel (the profile's open or closed position, whichever is
/// further from zero); for a hand of revolute fingers (iCub)
/// [`HAND_SPAN`]; 0 without a gripper.
pub fn gripper_opening(p: &Platform) -> f64 {
    let Some(g) = &p.profile.gripper else {
        return 0.0;
    };
    let joints: Vec<usize> = g.joints.iter().filter_map(|n| p.model.joint(n)).collect();
    if !joints.is_empty()
        && joints
            .iter()
            .all(|&j| p.model.joints[j].kind == JointKind::Prismatic)
    {
        joints.len() as f64 * g.open.abs().max(g.closed.abs())
    } else {
        HAND_SPAN
    }
}

/// What a hand of revolute fingers closes around, metres.
pub const HAND_SPAN: f64 = 0.08;

/// The first object body (index) `shape` at `pose` intersects, skipping
/// `ignore` and every robot link.
fn first_hit(
    scene: &Scene,
    shape: &dyn parry3d::shape::Shape,
    pose: &Isometry3<f32>,
    ignore: &[Option<usize>],
) -> Option<usize> {
    let aabb = shape.compute_aabb(pose);
    let mut hits: Vec<usize> = scene
        .near(&aabb)
        .filter_map(|b| match scene.bodies[b].owner {
            crate::assess::scene::Owner::Object(i) if !ignore.contains(&Some(i)) => {
                let body = &scene.bodies[b];
                parry3d::query::intersection_test(pose, shape, &body.pose, &*body.shape)
                    .unwrap_or(true)
                    .then_some(i)
            }
            _ => None,
        })
        .collect();
    hits.sort_unstable();
    hits.first().copied()
}

/// The arm's movable joints of each full joint vector.
fn arm_columns(platforms: &PlatformLibrary, platform: &str, path: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let Ok(p) = platforms.get(platform) else {
        return Vec::new();
    };
    path.iter()
        .map(|q| p.arm.movable.iter().map(|&j| q[j]).collect())
        .collect()
}

/// The hand's (the arm tip's) positions along a joint path, relative to
/// `centre`: [`HAND_SAMPLES`] samples, each `[x, y, z]` in metres.
fn hand_path(
    robot: &crate::assess::scene::PosedRobot,
    path: &[Vec<f64>],
    centre: &Vector3<f64>,
) -> Vec<Vec<f64>> {
    let p = &robot.platform;
    sample_path(path, HAND_SAMPLES)
        .iter()
        .map(|q| {
            let tip = (robot.root_pose * p.model.link_poses(q)[p.arm.tip])
                .translation
                .vector
                - centre;
            vec![tip.x, tip.y, tip.z]
        })
        .collect()
}
