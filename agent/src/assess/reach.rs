//! Reachability: for robots, damped-least-squares inverse kinematics of the
//! profile's arm chain to the object's centre, then a collision check of the
//! arm against the scene; for people, a reach radius from the shoulder.
//!
//! What the collision check ignores, and why: the target (the hand closes on
//! it), the robot's own mount (the arm is bolted to it), the robot's own
//! links (no self-collision model), and, for the wrist and hand only, the
//! surfaces the target rests on (fingers touch the table when they take a
//! flat object). Everything else, including other robots, blocks a posture.
//! IK is deterministic: fixed seeds (current, zero, mid-range, then a fixed
//! pseudo-random sequence), so the same world always gives the same answer.

use super::Thresholds;
use super::relations::Symbolic;
use super::scene::{Owner, PosedRobot, Scene, to_f32};
use nalgebra::{Matrix3, Point3, Vector3};
use parry3d::query::Ray;
use std::collections::BTreeSet;

/// Counters for the benchmark.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReachStats {
    /// Targets that passed the reach-sphere test and ran IK.
    pub ik_targets: usize,
    /// IK solves started (seeds).
    pub ik_solves: usize,
    /// Arm collision checks made.
    pub collision_checks: usize,
}

/// Objects robot `r`'s base stands on: the first object straight under the
/// base origin within the on-tolerance.
pub fn mounts(scene: &Scene, r: usize, t: &Thresholds) -> BTreeSet<usize> {
    let base = scene.robots[r].base_pose();
    let lift = 0.01f32;
    let origin = Point3::from(to_f32(&base).translation.vector) + Vector3::z() * lift;
    let ray = Ray::new(origin, -Vector3::z());
    let mut out = BTreeSet::new();
    if let Some((b, _)) = scene.cast(&ray, lift + t.on_tolerance as f32, |body| {
        matches!(body.owner, Owner::Object(_))
    }) && let Owner::Object(i) = scene.bodies[b].owner
    {
        out.insert(i);
    }
    out
}

/// Damped least squares on the chain's position; `q` is the full joint
/// vector, updated in place. Returns whether the tip got within tolerance.
pub fn solve_position(
    robot: &PosedRobot,
    target_in_root: &Vector3<f64>,
    q: &mut [f64],
    t: &Thresholds,
) -> bool {
    let p = &robot.platform;
    let model = &p.model;
    let chain = &p.arm;
    let mut cols = Vec::with_capacity(chain.movable.len());
    let lambda2 = t.ik_damping * t.ik_damping;
    // Stop a seed that has stalled (a target outside the workspace makes
    // DLS creep at a limit): less than 1 mm of progress in 15 iterations.
    let mut best = f64::INFINITY;
    let mut since_best = 0;
    for _ in 0..t.ik_iterations {
        let tip = chain.position_jacobian(model, q, &mut cols);
        let mut e = target_in_root - tip;
        let err = e.norm();
        if err <= t.ik_tolerance {
            return true;
        }
        if err < best - 1e-3 {
            best = err;
            since_best = 0;
        } else {
            since_best += 1;
            if since_best >= 15 {
                return false;
            }
        }
        if err > t.ik_max_step {
            e *= t.ik_max_step / err;
        }
        let mut jjt = Matrix3::identity() * lambda2;
        for c in &cols {
            jjt += c * c.transpose();
        }
        let Some(y) = jjt.cholesky().map(|ch| ch.solve(&e)) else {
            return false;
        };
        for (k, &j) in chain.movable.iter().enumerate() {
            let joint = &model.joints[j];
            q[j] = joint.clamp(q[j] + cols[k].dot(&y));
        }
    }
    let tip = chain.position_jacobian(model, q, &mut cols);
    (target_in_root - tip).norm() <= t.ik_tolerance
}

/// A small fixed pseudo-random sequence in [0, 1) (IK seeds, path
/// via-points): the same numbers on every machine.
pub(crate) struct Lcg(pub(crate) u64);
impl Lcg {
    pub(crate) fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Whether robot `r` can reach object `target` (IK plus collision check).
pub fn robot_can_reach(
    scene: &Scene,
    r: usize,
    target: usize,
    symbolic: &Symbolic,
    mount: &BTreeSet<usize>,
    t: &Thresholds,
    stats: &mut ReachStats,
) -> bool {
    let goal = scene.world.objects[target].pose.translation.vector;
    let supports: BTreeSet<usize> = symbolic
        .on
        .iter()
        .filter(|&&(a, _)| a == target)
        .map(|&(_, b)| b)
        .collect();
    solve_ik(scene, r, &goal, target as u64, t, stats, |q, stats| {
        stats.collision_checks += 1;
        arm_free(scene, r, q, Some(target), &supports, mount, true)
    })
    .is_some()
}

/// Inverse kinematics of robot `r`'s arm to the world point `goal`: the
/// reach-sphere test, then damped least squares from the fixed seeds
/// (current, zero, mid-range, then a pseudo-random sequence keyed by
/// `key`); the first solution `accept` takes is returned (the full joint
/// vector). Deterministic for a given world, goal and key.
pub fn solve_ik(
    scene: &Scene,
    r: usize,
    goal: &Vector3<f64>,
    key: u64,
    t: &Thresholds,
    stats: &mut ReachStats,
    mut accept: impl FnMut(&[f64], &mut ReachStats) -> bool,
) -> Option<Vec<f64>> {
    let robot = &scene.robots[r];
    let p = &robot.platform;
    let model = &p.model;
    let root_world = robot.link_poses[p.arm.root];
    let shoulder = root_world * p.arm.shoulder(model);
    let max_reach = p.arm.max_reach(model);
    if (goal - shoulder.translation.vector).norm() > max_reach + t.ik_tolerance {
        return None;
    }
    stats.ik_targets += 1;
    let target_in_root =
        root_world.inverse_transform_vector(&(goal - root_world.translation.vector));
    let mut rng = Lcg(0x5eed ^ key);
    for seed in 0..t.ik_restarts {
        let mut q = robot.q.clone();
        match seed {
            0 => {}
            1 => {
                for &j in &p.arm.movable {
                    q[j] = model.joints[j].clamp(0.0);
                }
            }
            _ => {
                for &j in &p.arm.movable {
                    let joint = &model.joints[j];
                    let (lo, hi) = if joint.lower.is_finite() && joint.upper.is_finite() {
                        (joint.lower, joint.upper)
                    } else {
                        (-std::f64::consts::PI, std::f64::consts::PI)
                    };
                    q[j] = if seed == 2 {
                        (lo + hi) / 2.0
                    } else {
                        lo + (hi - lo) * rng.next()
                    };
                }
            }
        }
        stats.ik_solves += 1;
        if !solve_position(robot, &target_in_root, &mut q, t) {
            continue;
        }
        if accept(&q, stats) {
            return Some(q);
        }
    }
    None
}

/// Whether the arm at `q` touches nothing it should not; `with_hand`
/// false leaves the links from the wrist on out (a grasp checks its own
/// model of the hand along the approach instead).
pub fn arm_free(
    scene: &Scene,
    r: usize,
    q: &[f64],
    target: Option<usize>,
    supports: &BTreeSet<usize>,
    mount: &BTreeSet<usize>,
    with_hand: bool,
) -> bool {
    let robot = &scene.robots[r];
    let p = &robot.platform;
    let model = &p.model;
    let local = model.link_poses(q);
    let hand_root = p
        .arm
        .movable
        .last()
        .map(|&j| model.joints[j].child)
        .unwrap_or(p.arm.tip);
    for &l in &p.arm.moving_links {
        let link = &model.links[l];
        if link.collisions.is_empty() {
            continue;
        }
        let is_hand = model.is_below(l, hand_root);
        if is_hand && !with_hand {
            continue;
        }
        let world = robot.root_pose * local[l];
        for c in &link.collisions {
            let pose = to_f32(&(world * c.origin));
            let aabb = c.shape.compute_aabb(&pose);
            for b in scene.near(&aabb) {
                let body = &scene.bodies[b];
                match body.owner {
                    Owner::Object(i) => {
                        if Some(i) == target
                            || mount.contains(&i)
                            || (is_hand && supports.contains(&i))
                        {
                            continue;
                        }
                    }
                    Owner::RobotLink { robot: other, .. } => {
                        if other == r {
                            continue;
                        }
                    }
                    // People block the arm.
                    Owner::Human(_) => {}
                }
                if parry3d::query::intersection_test(&pose, &*c.shape, &body.pose, &*body.shape)
                    .unwrap_or(true)
                {
                    return false;
                }
            }
        }
    }
    true
}

/// Whether person `who`, head pose `head`, reaches the centre of `target`:
/// within `reach` of the shoulder, and no other person's head or torso in
/// the way.
pub fn human_can_reach(
    scene: &Scene,
    who: usize,
    head: &Point3<f64>,
    reach: f64,
    target: usize,
    t: &Thresholds,
) -> bool {
    let shoulder = head - Vector3::z() * t.shoulder_drop;
    let goal = Point3::from(scene.world.objects[target].pose.translation.vector);
    (goal - shoulder).norm() <= reach
        && !scene.blocked(
            &shoulder.cast::<f32>(),
            &goal.cast::<f32>(),
            1e-4,
            |b| matches!(b.owner, Owner::Human(h) if h != who),
        )
}
