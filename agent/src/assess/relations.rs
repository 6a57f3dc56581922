//! The relations between objects: isOn, isIn, isNextTo (seed 001 section
//! 3.2; which models state them is `perspective`), from bounding boxes,
//! centres of mass and the distance between shapes.
//!
//! The one thing to know: these relations are decided together, not one by
//! one. isOn keeps only the *direct* support (the highest surface under the
//! centre of mass), isIn wins over isOn for the same pair (a tape lying in a
//! box is in it, not on it), and isNextTo never holds between an object and
//! what it is on or in. Every candidate pair comes from the BVH.

use super::Thresholds;
use super::scene::{Owner, Scene};
use nalgebra::{Point3, Vector3};
use parry3d::query::Ray;
use std::collections::BTreeSet;

/// The object-object relations of one snapshot (object indices).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Symbolic {
    /// `(a, b)`: a isOn b.
    pub on: BTreeSet<(usize, usize)>,
    /// `(a, b)`: a isIn b.
    pub inside: BTreeSet<(usize, usize)>,
    /// `(a, b)` with `a < b`: a isNextTo b (and b isNextTo a).
    pub next_to: BTreeSet<(usize, usize)>,
}

/// Half extents of the object's local bounding box.
fn half(scene: &Scene, i: usize) -> Vector3<f64> {
    Vector3::from(scene.world.objects[i].shape.half_extents())
}

fn volume(scene: &Scene, i: usize) -> f64 {
    let h = half(scene, i);
    8.0 * h.x * h.y * h.z
}

/// Whether `a` is in `b`: a's centre lies in b's local box and at least
/// `in_fraction` of a's box (taken in b's frame) lies inside b's box.
pub fn is_in(scene: &Scene, a: usize, b: usize, t: &Thresholds) -> bool {
    if a == b || volume(scene, a) >= volume(scene, b) {
        return false;
    }
    let (oa, ob) = (&scene.world.objects[a], &scene.world.objects[b]);
    let hb = half(scene, b);
    let rel = ob.pose.inverse() * oa.pose;
    let c = rel.translation.vector;
    if (0..3).any(|k| c[k].abs() > hb[k]) {
        return false;
    }
    let ha = half(scene, a);
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for corner in 0..8 {
        let local = Vector3::new(
            if corner & 1 == 0 { -ha.x } else { ha.x },
            if corner & 2 == 0 { -ha.y } else { ha.y },
            if corner & 4 == 0 { -ha.z } else { ha.z },
        );
        let p = rel * Point3::from(local);
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    let mut fraction = 1.0;
    for k in 0..3 {
        let extent = hi[k] - lo[k];
        let overlap = hi[k].min(hb[k]) - lo[k].max(-hb[k]);
        if extent < 1e-9 {
            if overlap < 0.0 {
                return false;
            }
        } else {
            fraction *= overlap.max(0.0) / extent;
        }
    }
    fraction >= t.in_fraction
}

/// The surface height of object `b` straight under point `p`, if `b` is
/// there within `depth` below `p`.
fn surface_under(scene: &Scene, b: usize, p: &Point3<f32>, depth: f32) -> Option<f32> {
    let body = &scene.bodies[b];
    let ray = Ray::new(*p, -Vector3::z());
    body.shape
        .cast_ray(&body.pose, &ray, depth, true)
        .map(|toi| p.z - toi)
}

/// All object-object relations.
pub fn symbolic(scene: &Scene, t: &Thresholds) -> Symbolic {
    let n = scene.object_count();
    let mut out = Symbolic::default();
    let tol = t.on_tolerance as f32;
    // isIn first: isOn defers to it.
    for a in 0..n {
        let c = scene.centre(a);
        let probe = parry3d::bounding_volume::Aabb::new(c, c);
        for b in scene.near(&probe) {
            if b < n && is_in(scene, a, b, t) {
                out.inside.insert((a, b));
            }
        }
    }
    for a in 0..n {
        let c = scene.centre(a);
        let bottom = scene.bodies[a].aabb.mins.z;
        let depth = (c.z - bottom) + tol;
        let mut below = scene.bodies[a].aabb;
        below.mins.z -= tol;
        let mut candidates: Vec<(usize, f32)> = Vec::new();
        for b in scene.near(&below) {
            if b >= n || b == a {
                continue;
            }
            if let Some(surface) = surface_under(scene, b, &c, depth) {
                let gap = bottom - surface;
                if gap.abs() <= tol {
                    candidates.push((b, surface));
                }
            }
        }
        let top = candidates
            .iter()
            .map(|&(_, s)| s)
            .fold(f32::NEG_INFINITY, f32::max);
        for (b, s) in candidates {
            if s >= top - t.support_level as f32
                && !out.inside.contains(&(a, b))
                && !out.inside.contains(&(b, a))
            {
                out.on.insert((a, b));
            }
        }
    }
    // Objects in something are not also on what that container stands on.
    let contained: BTreeSet<usize> = out.inside.iter().map(|&(a, _)| a).collect();
    out.on.retain(|&(a, b)| {
        !contained.contains(&a)
            || out
                .inside
                .iter()
                .any(|&(x, c)| x == a && (c == b || out.inside.contains(&(b, c))))
    });
    let ratio = t.next_to_ratio as f32;
    for a in 0..n {
        let size_a = size(scene, a);
        let margin = ratio * (size_a + scene.max_object_size) / 2.0;
        for b in scene.near(&scene.loosened(a, margin)) {
            if b >= n || b <= a {
                continue;
            }
            if related(&out, a, b)
                || container(&out, a) != container(&out, b)
                || stands_on(&out, a, b)
                || stands_on(&out, b, a)
            {
                continue;
            }
            let threshold = ratio * (size_a + size(scene, b)) / 2.0;
            let (ba, bb) = (&scene.bodies[a], &scene.bodies[b]);
            let d = super::scene::gap(
                &ba.pose,
                &*ba.shape,
                &bb.pose,
                &*bb.shape,
                f64::from(threshold),
            );
            if d <= f64::from(threshold) {
                out.next_to.insert((a, b));
            }
        }
    }
    debug_assert!(
        scene.bodies[..n]
            .iter()
            .all(|b| matches!(b.owner, Owner::Object(_)))
    );
    out
}

/// Whether `a` stands on `b` through a chain of isOn (cup on plate on table).
fn stands_on(s: &Symbolic, a: usize, b: usize) -> bool {
    let mut frontier = vec![a];
    let mut seen = BTreeSet::new();
    while let Some(x) = frontier.pop() {
        for &(_, y) in s.on.range((x, 0)..=(x, usize::MAX)) {
            if y == b {
                return true;
            }
            if seen.insert(y) {
                frontier.push(y);
            }
        }
    }
    false
}

/// The innermost container of `a` (the smallest-index one if several).
fn container(s: &Symbolic, a: usize) -> Option<usize> {
    let mut all = s.inside.iter().filter(|&&(x, _)| x == a).map(|&(_, c)| c);
    let first = all.next()?;
    // The innermost container is the one inside all the others.
    Some(all.fold(first, |best, c| {
        if s.inside.contains(&(c, best)) {
            c
        } else {
            best
        }
    }))
}

fn related(s: &Symbolic, a: usize, b: usize) -> bool {
    s.on.contains(&(a, b))
        || s.on.contains(&(b, a))
        || s.inside.contains(&(a, b))
        || s.inside.contains(&(b, a))
}

/// Largest extent of the object's world AABB.
fn size(scene: &Scene, i: usize) -> f32 {
    let e = scene.bodies[i].aabb.extents();
    e.x.max(e.y).max(e.z)
}
