//! The geometric scene built from a world snapshot: every object and every
//! robot link as a posed parry shape in one BVH (the broad phase), plus the
//! posed robots.
//!
//! Body indices `0..objects.len()` are the world's objects in order; robot
//! link bodies follow, then each person's head and torso (people are bodies
//! too: they occlude, can be pointed at and block reach). Every geometric query goes through the BVH, so cost
//! grows with what is near a query, not with all pairs. Poses are `f32` here
//! (parry's precision); kinematics stays `f64` in `platform`.

use super::AssessError;
use super::world::{Object, ShapeSpec, World};
use crate::platform::{Platform, PlatformLibrary};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::partitioning::{Bvh, BvhBuildStrategy, TraversalAction};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::SharedShape;
use std::sync::Arc;

/// What a body belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owner {
    /// The world's object with this index.
    Object(usize),
    /// A collision element of a robot link.
    RobotLink {
        /// Robot index in the world.
        robot: usize,
        /// Link index in the platform model.
        link: usize,
    },
    /// The head or the torso of the world's human with this index.
    Human(usize),
}

/// Radius of a person's head, a ball around the head pose, metres.
pub const HUMAN_HEAD_RADIUS: f32 = 0.12;
/// A person's torso: a box this deep (x), wide (y) and tall (z) in the
/// head's heading (yaw only), metres.
pub const HUMAN_TORSO: [f32; 3] = [0.25, 0.4, 0.6];
/// Gap from the head centre down to the top of the torso, metres.
pub const HUMAN_NECK: f32 = 0.2;

/// A posed shape.
#[derive(Clone)]
pub struct Body {
    /// Owner.
    pub owner: Owner,
    /// Shape in its local frame.
    pub shape: SharedShape,
    /// Pose in the world.
    pub pose: Isometry3<f32>,
    /// World AABB.
    pub aabb: Aabb,
}

impl std::fmt::Debug for Body {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Body")
            .field("owner", &self.owner)
            .field("aabb", &self.aabb)
            .finish()
    }
}

/// A robot placed in the world.
#[derive(Debug, Clone)]
pub struct PosedRobot {
    /// Its platform.
    pub platform: Arc<Platform>,
    /// Joint vector indexed by joint.
    pub q: Vec<f64>,
    /// World pose of the URDF root link.
    pub root_pose: Isometry3<f64>,
    /// World pose of every link.
    pub link_poses: Vec<Isometry3<f64>>,
}

impl PosedRobot {
    /// World pose of the camera and the unit viewing direction.
    pub fn camera(&self) -> (Point3<f64>, Vector3<f64>, Isometry3<f64>) {
        let pose = self.link_poses[self.platform.camera_link];
        let dir = pose.rotation * self.platform.camera_forward.into_inner();
        (Point3::from(pose.translation.vector), dir, pose)
    }

    /// World pose of the base link.
    pub fn base_pose(&self) -> Isometry3<f64> {
        self.link_poses[self.platform.base_link]
    }
}

/// The scene.
#[derive(Debug)]
pub struct Scene<'w> {
    /// The snapshot.
    pub world: &'w World,
    /// All bodies; objects first.
    pub bodies: Vec<Body>,
    /// Broad phase over `bodies` (leaf data = body index).
    pub bvh: Bvh,
    /// Robots, in world order.
    pub robots: Vec<PosedRobot>,
    /// Largest AABB extent over objects (bounds broad-phase margins).
    pub max_object_size: f32,
}

/// f64 isometry to parry's f32.
pub fn to_f32(iso: &Isometry3<f64>) -> Isometry3<f32> {
    iso.cast::<f32>()
}

/// The parry shape of a world object (a compound of walls for open tops),
/// with the local turn that puts parry's y-axis cylinder onto local z.
pub fn object_shape(o: &Object) -> (SharedShape, Isometry3<f32>) {
    let z_from_y = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(std::f32::consts::FRAC_PI_2, 0.0, 0.0),
    );
    let h = o.shape.half_extents().map(|x| x as f32);
    let w = o.wall as f32;
    match (o.shape, o.open_top) {
        (ShapeSpec::Box(_), false) => {
            (SharedShape::cuboid(h[0], h[1], h[2]), Isometry3::identity())
        }
        (ShapeSpec::Cylinder { .. }, false) => (SharedShape::cylinder(h[2], h[0]), z_from_y),
        (ShapeSpec::Sphere { .. }, _) => (SharedShape::ball(h[0]), Isometry3::identity()),
        (ShapeSpec::Box(_), true) => {
            let at = |x: f32, y: f32, z: f32| Isometry3::translation(x, y, z);
            let parts = vec![
                (
                    at(0.0, 0.0, -h[2] + w / 2.0),
                    SharedShape::cuboid(h[0], h[1], w / 2.0),
                ),
                (
                    at(h[0] - w / 2.0, 0.0, 0.0),
                    SharedShape::cuboid(w / 2.0, h[1], h[2]),
                ),
                (
                    at(-h[0] + w / 2.0, 0.0, 0.0),
                    SharedShape::cuboid(w / 2.0, h[1], h[2]),
                ),
                (
                    at(0.0, h[1] - w / 2.0, 0.0),
                    SharedShape::cuboid(h[0] - w, w / 2.0, h[2]),
                ),
                (
                    at(0.0, -h[1] + w / 2.0, 0.0),
                    SharedShape::cuboid(h[0] - w, w / 2.0, h[2]),
                ),
            ];
            (SharedShape::compound(parts), Isometry3::identity())
        }
        (ShapeSpec::Cylinder { .. }, true) => {
            // A bottom disc and a ring of wall slabs around the axis.
            let r = h[0];
            let n = 16;
            let chord = 2.0 * r * (std::f32::consts::PI / n as f32).tan();
            let mut parts = vec![(
                Isometry3::translation(0.0, 0.0, -h[2] + w / 2.0) * z_from_y,
                SharedShape::cylinder(w / 2.0, r),
            )];
            for k in 0..n {
                let a = k as f32 * std::f32::consts::TAU / n as f32;
                let c = r - w / 2.0;
                parts.push((
                    Isometry3::from_parts(
                        Translation3::new(c * a.cos(), c * a.sin(), 0.0),
                        UnitQuaternion::from_euler_angles(0.0, 0.0, a),
                    ),
                    SharedShape::cuboid(w / 2.0, chord / 2.0, h[2]),
                ));
            }
            (SharedShape::compound(parts), Isometry3::identity())
        }
    }
}

/// A person's head (a ball at the head pose) and torso (a box under it,
/// turned with the head's heading only).
fn human_bodies(h: usize, head: &Isometry3<f64>) -> [Body; 2] {
    let head = to_f32(head);
    let head_pose = Isometry3::from_parts(head.translation, UnitQuaternion::identity());
    let (_, _, yaw) = head.rotation.euler_angles();
    let [dx, dy, dz] = HUMAN_TORSO;
    let torso_pose = Isometry3::from_parts(
        Translation3::from(head.translation.vector - Vector3::z() * (HUMAN_NECK + dz / 2.0)),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    );
    let body = |shape: SharedShape, pose: Isometry3<f32>| Body {
        owner: Owner::Human(h),
        aabb: shape.compute_aabb(&pose),
        shape,
        pose,
    };
    [
        body(SharedShape::ball(HUMAN_HEAD_RADIUS), head_pose),
        body(
            SharedShape::cuboid(dx / 2.0, dy / 2.0, dz / 2.0),
            torso_pose,
        ),
    ]
}

impl<'w> Scene<'w> {
    /// Builds the scene; robots' platforms come from `platforms`.
    pub fn build(world: &'w World, platforms: &PlatformLibrary) -> Result<Scene<'w>, AssessError> {
        let mut bodies = Vec::with_capacity(world.objects.len());
        let mut max_object_size: f32 = 0.0;
        for (i, o) in world.objects.iter().enumerate() {
            let (shape, local) = object_shape(o);
            let pose = to_f32(&o.pose) * local;
            let aabb = shape.compute_aabb(&pose);
            let e = aabb.extents();
            max_object_size = max_object_size.max(e.x.max(e.y).max(e.z));
            bodies.push(Body {
                owner: Owner::Object(i),
                shape,
                pose,
                aabb,
            });
        }
        let mut robots = Vec::with_capacity(world.robots.len());
        for (r, robot) in world.robots.iter().enumerate() {
            let platform =
                platforms
                    .get(&robot.platform)
                    .map_err(|source| AssessError::Platform {
                        path: format!("robots[{r}].platform"),
                        platform: robot.platform.clone(),
                        source: Box::new(source),
                    })?;
            let model = &platform.model;
            let mut q = model.zero_position();
            for (name, value) in &robot.joints {
                let j = model.joint(name).ok_or_else(|| AssessError::UnknownJoint {
                    path: format!("robots[{r}].joints.{name}"),
                    platform: robot.platform.clone(),
                    joint: name.clone(),
                })?;
                q[j] = *value;
            }
            let local = model.link_poses(&q);
            let root_pose = robot.base * local[platform.base_link].inverse();
            let link_poses: Vec<_> = local.iter().map(|p| root_pose * p).collect();
            for (l, link) in model.links.iter().enumerate() {
                for c in &link.collisions {
                    let pose = to_f32(&(link_poses[l] * c.origin));
                    bodies.push(Body {
                        owner: Owner::RobotLink { robot: r, link: l },
                        shape: c.shape.clone(),
                        pose,
                        aabb: c.shape.compute_aabb(&pose),
                    });
                }
            }
            robots.push(PosedRobot {
                platform,
                q,
                root_pose,
                link_poses,
            });
        }
        for (h, human) in world.humans.iter().enumerate() {
            bodies.extend(human_bodies(h, &human.head));
        }
        let aabbs: Vec<Aabb> = bodies.iter().map(|b| b.aabb).collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::default(), &aabbs);
        Ok(Scene {
            world,
            bodies,
            bvh,
            robots,
            max_object_size,
        })
    }

    /// Number of objects (the first bodies).
    pub fn object_count(&self) -> usize {
        self.world.objects.len()
    }

    /// Bodies whose AABB meets `aabb`.
    pub fn near(&self, aabb: &Aabb) -> impl Iterator<Item = usize> + '_ {
        let aabb = *aabb;
        self.bvh
            .leaves(move |node| node.aabb().intersects(&aabb))
            .map(|i| i as usize)
    }

    /// Nearest body hit by `ray` within `max_toi` among those `keep` accepts.
    pub fn cast(
        &self,
        ray: &Ray,
        max_toi: f32,
        keep: impl Fn(&Body) -> bool,
    ) -> Option<(usize, f32)> {
        self.bvh
            .cast_ray(ray, max_toi, |leaf, best| {
                let body = &self.bodies[leaf as usize];
                if !keep(body) {
                    return None;
                }
                body.shape.cast_ray(&body.pose, ray, best, true)
            })
            .map(|(i, t)| (i as usize, t))
    }

    /// Whether any accepted body blocks the segment from `from` to `to`
    /// (hits strictly before `to`, less `slack`). An any-hit query: it stops
    /// at the first blocker instead of looking for the nearest.
    pub fn blocked(
        &self,
        from: &Point3<f32>,
        to: &Point3<f32>,
        slack: f32,
        keep: impl Fn(&Body) -> bool,
    ) -> bool {
        let d = to - from;
        let len = d.norm();
        if len <= slack {
            return false;
        }
        let ray = Ray::new(*from, d / len);
        let max = len - slack;
        let mut hit = false;
        self.bvh.traverse(|node| {
            if node.aabb().cast_local_ray(&ray, max, true).is_none() {
                return TraversalAction::Prune;
            }
            if let Some(leaf) = node.leaf_data() {
                let body = &self.bodies[leaf as usize];
                if keep(body) && body.shape.cast_ray(&body.pose, &ray, max, true).is_some() {
                    hit = true;
                    return TraversalAction::EarlyExit;
                }
            }
            TraversalAction::Continue
        });
        hit
    }

    /// Centre of object `i` in the world.
    pub fn centre(&self, i: usize) -> Point3<f32> {
        Point3::from(to_f32(&self.world.objects[i].pose).translation.vector)
    }

    /// The object's AABB loosened by `margin`.
    pub fn loosened(&self, i: usize, margin: f32) -> Aabb {
        self.bodies[i].aabb.loosened(margin)
    }
}

/// The distance between two shapes when it is at most `within` (0 when
/// they overlap), else something larger: what contact and isNextTo
/// compare with their thresholds. parry3d 0.25's `distance` is
/// wrong for two separated cuboids (a box 2 mm above a table comes out
/// 0.5 m away), its `contact` is right, so the gap is read from that.
pub fn gap(
    p1: &Isometry3<f32>,
    s1: &dyn parry3d::shape::Shape,
    p2: &Isometry3<f32>,
    s2: &dyn parry3d::shape::Shape,
    within: f64,
) -> f64 {
    match parry3d::query::contact(p1, s1, p2, s2, within as f32 * 2.0) {
        Ok(Some(c)) => f64::from(c.dist.max(0.0)),
        _ => f64::INFINITY,
    }
}

#[cfg(test)]
mod gap_tests {
    use super::gap;
    use nalgebra::{Isometry3, Vector3};
    use parry3d::shape::Cuboid;

    /// parry3d 0.25's `distance` gives 0.515 m for the box 2 mm above the
    /// table; the gap must be what the geometry says.
    #[test]
    fn the_gap_between_boxes_is_the_geometric_one() {
        let cube = Cuboid::new(Vector3::new(0.05, 0.05, 0.05));
        let table = Cuboid::new(Vector3::new(0.6, 0.4, 0.025));
        for (what, at, other, other_shape, want) in [
            (
                "side by side",
                Isometry3::translation(0.15, 0.0, 0.0),
                Isometry3::identity(),
                &cube,
                0.05,
            ),
            (
                "2 mm above a table",
                Isometry3::translation(0.1, 0.1, 0.077),
                Isometry3::identity(),
                &table,
                0.002,
            ),
            (
                "resting on a table",
                Isometry3::translation(0.1, 0.1, 0.075),
                Isometry3::identity(),
                &table,
                0.0,
            ),
        ] {
            let d = gap(&at, &cube, &other, other_shape, 0.1);
            assert!((d - want).abs() < 1e-4, "{what}: {d} (want {want})");
        }
        let far = gap(
            &Isometry3::translation(1.0, 0.0, 0.0),
            &cube,
            &Isometry3::identity(),
            &cube,
            0.1,
        );
        assert!(
            far > 0.1,
            "beyond twice `within` the gap is only said to be larger: {far}"
        );
    }
}
