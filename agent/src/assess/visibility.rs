//! What an agent sees, looks at and points at: field-of-view cones with
//! occlusion by ray casting, the narrower field of attention, and what a
//! narrow pointing cone meets first (seed 001 section 3.1: a small object in
//! front of a big one gives both, for dialogue to disambiguate).
//!
//! An object counts as visible when at least one of its sample points (its
//! centre, the corners and face centres of its box, pulled in towards the
//! centre) inside the cone has a clear line of sight, and at least
//! `visible_fraction` of the samples inside the cone do; the target itself never occludes its
//! own samples, everything else does (other objects, container walls, other
//! robots' links, people's heads and torsos, but not the observer's own
//! links or body).

use super::Thresholds;
use super::scene::{Body, Owner, Scene};
use nalgebra::{Point3, Vector3};
use parry3d::query::Ray;

/// An agent's eye.
#[derive(Debug, Clone, Copy)]
pub struct Eye {
    /// Position in the world.
    pub origin: Point3<f32>,
    /// Unit viewing direction.
    pub forward: Vector3<f32>,
    /// Half angle of the field of view, radians.
    pub fov_half: f32,
    /// Half angle of the field of attention, radians.
    pub foa_half: f32,
    /// The observing robot, whose own links do not occlude.
    pub robot: Option<usize>,
    /// The observing person, whose own head and torso do not occlude.
    pub human: Option<usize>,
}

/// What a pointing gesture can designate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Target {
    /// The world's object with this index.
    Object(usize),
    /// The world's human with this index.
    Human(usize),
    /// The world's robot with this index.
    Robot(usize),
}

fn angle(a: &Vector3<f32>, b: &Vector3<f32>) -> f32 {
    let n = a.norm() * b.norm();
    if n <= f32::EPSILON {
        return 0.0;
    }
    (a.dot(b) / n).clamp(-1.0, 1.0).acos()
}

/// Number of sample points per object.
pub const SAMPLES: usize = 15;

/// Sample points of object `i` in the world: the centre, the 8 corners and
/// the 6 face centres of its box, pulled in to `scale` of the half extents.
pub fn samples(scene: &Scene, i: usize, scale: f64) -> [Point3<f32>; SAMPLES] {
    let o = &scene.world.objects[i];
    let h = o.shape.half_extents().map(|x| x * scale);
    let mut out = [Point3::origin(); SAMPLES];
    out[0] = scene.centre(i);
    let mut k = 1;
    for c in 0..8 {
        let local = Point3::new(
            if c & 1 == 0 { -h[0] } else { h[0] },
            if c & 2 == 0 { -h[1] } else { h[1] },
            if c & 4 == 0 { -h[2] } else { h[2] },
        );
        out[k] = (o.pose * local).cast::<f32>();
        k += 1;
    }
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let mut local = Point3::origin();
            local[axis] = sign * h[axis];
            out[k] = (o.pose * local).cast::<f32>();
            k += 1;
        }
    }
    out
}

fn occluder(eye: &Eye, target: usize) -> impl Fn(&Body) -> bool + '_ {
    move |b: &Body| match b.owner {
        Owner::Object(i) => i != target,
        Owner::RobotLink { robot, .. } => Some(robot) != eye.robot,
        Owner::Human(h) => Some(h) != eye.human,
    }
}

/// Whether object `i` is visible from `eye`.
pub fn is_visible(scene: &Scene, eye: &Eye, i: usize, t: &Thresholds) -> bool {
    // Cheap cone test on the bounding sphere before any ray.
    let body = &scene.bodies[i];
    let centre = body.aabb.center();
    let radius = body.aabb.half_extents().norm();
    let to = centre - eye.origin;
    let dist = to.norm();
    if dist > radius {
        let spread = (radius / dist).clamp(0.0, 1.0).asin();
        if angle(&eye.forward, &to) - spread > eye.fov_half {
            return false;
        }
    }
    let pts = samples(scene, i, t.sample_scale);
    let in_view: Vec<&Point3<f32>> = pts
        .iter()
        .filter(|p| angle(&eye.forward, &(*p - eye.origin)) <= eye.fov_half)
        .collect();
    let needed = ((t.visible_fraction * in_view.len() as f64).ceil() as usize).max(1);
    let keep = occluder(eye, i);
    let mut clear = 0;
    for (k, p) in in_view.iter().enumerate() {
        if !scene.blocked(&eye.origin, p, 1e-4, &keep) {
            clear += 1;
            if clear >= needed {
                return true;
            }
        }
        // Not enough samples left to reach the quota.
        if clear + (in_view.len() - k - 1) < needed {
            return false;
        }
    }
    false
}

/// Visibility of every object from `eye`.
pub fn visibility(scene: &Scene, eye: &Eye, t: &Thresholds) -> Vec<bool> {
    (0..scene.object_count())
        .map(|i| is_visible(scene, eye, i, t))
        .collect()
}

/// Visible objects whose centre lies in the field of attention with a
/// clear line of sight to it (a table whose centre is hidden behind the box
/// on it is not what the agent looks at).
pub fn looks_at(scene: &Scene, eye: &Eye, visible: &[bool]) -> Vec<usize> {
    (0..scene.object_count())
        .filter(|&i| visible[i])
        .filter(|&i| angle(&eye.forward, &(scene.centre(i) - eye.origin)) <= eye.foa_half)
        .filter(|&i| !scene.blocked(&eye.origin, &scene.centre(i), 1e-4, occluder(eye, i)))
        .collect()
}

/// Rays of the pointing cone: its axis, then rings at a third, two thirds
/// and all of the half angle, 8 rays each.
const CONE_RINGS: usize = 3;
const CONE_SPOKES: usize = 8;

/// Unit directions filling a cone of half angle `half` around `axis`.
pub fn cone_rays(axis: &Vector3<f32>, half: f32) -> Vec<Vector3<f32>> {
    let axis = axis.normalize();
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = axis.cross(&helper).normalize();
    let v = axis.cross(&u);
    let mut out = vec![axis];
    for ring in 1..=CONE_RINGS {
        let a = half * ring as f32 / CONE_RINGS as f32;
        for k in 0..CONE_SPOKES {
            let phi = k as f32 * std::f32::consts::TAU / CONE_SPOKES as f32;
            let side = u * phi.cos() + v * phi.sin();
            out.push((axis * a.cos() + side * a.sin()).normalize());
        }
    }
    out
}

/// What the pointing cone from `origin` along `dir` (full angle
/// `pointing_cone_deg`) meets first along each of its rays, up to
/// `pointing_range`: the pointer's own body (`by`) is transparent. Sorted,
/// without duplicates; empty when every ray passes between things.
pub fn points_at(
    scene: &Scene,
    origin: &Point3<f32>,
    dir: &Vector3<f32>,
    by: Option<usize>,
    t: &Thresholds,
) -> Vec<Target> {
    if dir.norm() <= f32::EPSILON {
        return Vec::new();
    }
    let half = (t.pointing_cone_deg / 2.0).to_radians() as f32;
    let mut out: Vec<Target> = cone_rays(dir, half)
        .into_iter()
        .filter_map(|d| {
            let ray = Ray::new(*origin, d);
            let keep = |b: &Body| !matches!(b.owner, Owner::Human(h) if Some(h) == by);
            let (b, _) = scene.cast(&ray, t.pointing_range as f32, keep)?;
            Some(match scene.bodies[b].owner {
                Owner::Object(i) => Target::Object(i),
                Owner::Human(h) => Target::Human(h),
                Owner::RobotLink { robot, .. } => Target::Robot(robot),
            })
        })
        .collect();
    out.sort();
    out.dedup();
    out
}
