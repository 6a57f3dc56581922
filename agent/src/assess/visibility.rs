//! What an agent sees, looks at and points at: field-of-view cones with
//! occlusion by ray casting, the narrower field of attention, and the first
//! object hit by a pointing ray (seed 001 section 3.1).
//!
//! An object counts as visible when enough of its sample points (its centre
//! and the corners of its box, pulled in towards the centre) are inside the
//! cone and have a clear line of sight; the target itself never occludes its
//! own samples, everything else does (other objects, container walls, other
//! robots' links, but not the observer's own links).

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
}

fn angle(a: &Vector3<f32>, b: &Vector3<f32>) -> f32 {
    let n = a.norm() * b.norm();
    if n <= f32::EPSILON {
        return 0.0;
    }
    (a.dot(b) / n).clamp(-1.0, 1.0).acos()
}

/// Sample points of object `i` in the world: centre first.
pub fn samples(scene: &Scene, i: usize, scale: f64) -> [Point3<f32>; 9] {
    let o = &scene.world.objects[i];
    let h = o.shape.half_extents();
    let mut out = [Point3::origin(); 9];
    out[0] = scene.centre(i);
    for c in 0..8 {
        let local = Point3::new(
            if c & 1 == 0 { -h[0] } else { h[0] } * scale,
            if c & 2 == 0 { -h[1] } else { h[1] } * scale,
            if c & 4 == 0 { -h[2] } else { h[2] } * scale,
        );
        out[c + 1] = (o.pose * local).cast::<f32>();
    }
    out
}

fn occluder(eye: &Eye, target: usize) -> impl Fn(&Body) -> bool + '_ {
    move |b: &Body| match b.owner {
        Owner::Object(i) => i != target,
        Owner::RobotLink { robot, .. } => Some(robot) != eye.robot,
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
    let needed = ((t.visible_fraction * pts.len() as f64).ceil() as usize).max(1);
    let keep = occluder(eye, i);
    let mut clear = 0;
    for (k, p) in pts.iter().enumerate() {
        let dir = p - eye.origin;
        if angle(&eye.forward, &dir) > eye.fov_half {
            continue;
        }
        if !scene.blocked(&eye.origin, p, 1e-4, &keep) {
            clear += 1;
            if clear >= needed {
                return true;
            }
        }
        // Not enough samples left to reach the quota.
        if clear + (pts.len() - k - 1) < needed {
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

/// Visible objects whose centre lies in the field of attention.
pub fn looks_at(scene: &Scene, eye: &Eye, visible: &[bool]) -> Vec<usize> {
    (0..scene.object_count())
        .filter(|&i| visible[i])
        .filter(|&i| angle(&eye.forward, &(scene.centre(i) - eye.origin)) <= eye.foa_half)
        .collect()
}

/// The object first hit by the ray from `origin` along `dir`, if any.
pub fn points_at(
    scene: &Scene,
    origin: &Point3<f32>,
    dir: &Vector3<f32>,
    t: &Thresholds,
) -> Option<usize> {
    let n = dir.norm();
    if n <= f32::EPSILON {
        return None;
    }
    let ray = Ray::new(*origin, dir / n);
    match scene.cast(&ray, t.pointing_range as f32, |_| true) {
        Some((b, _)) => match scene.bodies[b].owner {
            Owner::Object(i) => Some(i),
            Owner::RobotLink { .. } => None,
        },
        None => None,
    }
}
