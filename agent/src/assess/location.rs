//! Where an object is relative to an agent (seed 001 section 3.2): four
//! sectors around the agent's heading (front, left, behind, right) and two
//! proximity values (near, far).
//!
//! The agent's frame is horizontal: its heading is the yaw of the head (for
//! people) or of the base link (for robots), so tilting the head down does
//! not move things "behind". Exactly one sector and exactly one proximity
//! hold for every object; on a sector boundary the front/behind sector wins.

use super::Thresholds;
use nalgebra::{Isometry3, Point3, Vector3};

/// The sector an object is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sector {
    /// Within ±`front_half_angle` of the heading.
    Front,
    /// To the agent's left.
    Left,
    /// Within ±`front_half_angle` of the back.
    Behind,
    /// To the agent's right.
    Right,
}

/// An object's place relative to an agent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Place {
    /// The sector.
    pub sector: Sector,
    /// Horizontal distance from the agent, metres.
    pub distance: f64,
    /// Whether that distance is at most the near distance.
    pub near: bool,
}

/// The place of `point` relative to an agent at `frame`.
pub fn place(frame: &Isometry3<f64>, point: &Point3<f64>, t: &Thresholds) -> Place {
    let heading = frame.rotation * Vector3::x();
    let mut yaw = heading.y.atan2(heading.x);
    if heading.x.hypot(heading.y) < 1e-6 {
        // Looking straight up or down: take the yaw from the frame's roll-free part.
        yaw = frame.rotation.euler_angles().2;
    }
    let d = point - Point3::from(frame.translation.vector);
    let (s, c) = yaw.sin_cos();
    let x = c * d.x + s * d.y;
    let y = -s * d.x + c * d.y;
    let bearing = y.atan2(x).to_degrees();
    let half = t.front_half_angle_deg;
    let sector = if bearing.abs() <= half {
        Sector::Front
    } else if bearing.abs() >= 180.0 - half {
        Sector::Behind
    } else if bearing > 0.0 {
        Sector::Left
    } else {
        Sector::Right
    };
    let distance = x.hypot(y);
    Place {
        sector,
        distance,
        near: distance <= t.near_distance,
    }
}
