//! Motions (SPEC section 11, seeds 003/004): a planned joint-space path
//! (straight, else through seeded via-points, every sample
//! collision-checked), and a dynamical movement primitive (DMP) learned
//! from one trajectory and re-targeted to a new start and goal.
//!
//! The DMP is the discrete one of Ijspeert et al. (one transformation
//! system per dimension, `tau^2 y'' = K (g - y) - D tau y' + a f(s)`,
//! canonical system `tau s' = -alpha s`, `f` a normalized sum of Gaussian
//! basis functions times `s` (`a` the new amplitude over the demonstrated
//! one, 1 for a dimension that returned to its start),
//! weighted by locally weighted regression). Learning from
//! one demonstration is seed 003's "skill from one demonstration"; the
//! re-targeted rollout keeps the demonstration's shape and reaches the new
//! goal exactly (`f` vanishes as `s` goes to zero).

use serde::{Deserialize, Serialize};

/// What a planned or adapted motion cost (SkillMaN Table 1's columns).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Effort {
    /// Inverse-kinematics solves started.
    pub ik_solves: usize,
    /// Collision checks made (one shape or posture against the scene).
    pub collision_checks: usize,
    /// Wall time, microseconds (reported, never asserted).
    pub micros: u64,
    /// Where the collision checks went (they sum to `collision_checks`).
    #[serde(default)]
    pub phases: Phases,
}

/// Collision checks by phase of a motion: what SkillMaN's Table 1 counts,
/// split so a benchmark can say where the effort is.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Phases {
    /// Arm postures checked while choosing an IK solution.
    pub ik: usize,
    /// Samples of a planned joint-space path.
    pub path: usize,
    /// The hand (and a held object) along the approach or at its place.
    pub hand: usize,
    /// Samples of a motion adapted from a stored one.
    pub adapted: usize,
}

impl Phases {
    fn add(&mut self, o: &Phases) {
        self.ik += o.ik;
        self.path += o.path;
        self.hand += o.hand;
        self.adapted += o.adapted;
    }
}

impl Effort {
    /// Adds another effort to this one.
    pub fn add(&mut self, other: &Effort) {
        self.ik_solves += other.ik_solves;
        self.collision_checks += other.collision_checks;
        self.micros += other.micros;
        self.phases.add(&other.phases);
    }
}

/// Largest joint step between two checked samples of a path, radians.
pub const PATH_RESOLUTION: f64 = 0.05;
/// Via-points tried when the straight path is blocked.
pub const VIA_POINTS: usize = 24;

/// Plans a joint-space path from `start` to `goal` over the joints
/// `joints` (indices into the full vectors): the straight segment, else
/// one through a via-point drawn from a fixed pseudo-random sequence
/// within `limits`. `free` checks one full joint vector. Returns the
/// waypoints (start, [via], goal) or `None`.
pub fn plan_path(
    start: &[f64],
    goal: &[f64],
    joints: &[usize],
    limits: &[(f64, f64)],
    effort: &mut Effort,
    mut free: impl FnMut(&[f64]) -> bool,
) -> Option<Vec<Vec<f64>>> {
    let mut segment = |a: &[f64], b: &[f64], effort: &mut Effort| {
        segment_free(a, b, joints, effort, Phase::Path, &mut free)
    };
    if segment(start, goal, effort) {
        return Some(vec![start.to_vec(), goal.to_vec()]);
    }
    let mut rng = crate::assess::reach::Lcg(0x9e37_79b9_7f4a_7c15);
    for _ in 0..VIA_POINTS {
        let mut via = start.to_vec();
        for (k, &j) in joints.iter().enumerate() {
            let (lo, hi) = limits[k];
            via[j] = lo + (hi - lo) * rng.next();
        }
        if segment(start, &via, effort) && segment(&via, goal, effort) {
            return Some(vec![start.to_vec(), via, goal.to_vec()]);
        }
    }
    None
}

/// Whether a given waypoint path (an adapted motion) is free, checked at
/// the planner's resolution ([`PATH_RESOLUTION`]) along every segment:
/// the same checks a planned path of that shape gets, and no search.
pub fn path_free(
    waypoints: &[Vec<f64>],
    joints: &[usize],
    effort: &mut Effort,
    mut free: impl FnMut(&[f64]) -> bool,
) -> bool {
    waypoints
        .windows(2)
        .all(|w| segment_free(&w[0], &w[1], joints, effort, Phase::Adapted, &mut free))
}

/// Which phase a check is counted in.
#[derive(Clone, Copy)]
enum Phase {
    Path,
    Adapted,
}

/// Whether the straight joint-space segment `a`-`b` is free, sampled
/// every [`PATH_RESOLUTION`] on the largest joint move.
fn segment_free(
    a: &[f64],
    b: &[f64],
    joints: &[usize],
    effort: &mut Effort,
    phase: Phase,
    free: &mut impl FnMut(&[f64]) -> bool,
) -> bool {
    let span = joints
        .iter()
        .map(|&j| (b[j] - a[j]).abs())
        .fold(0.0, f64::max);
    let n = (span / PATH_RESOLUTION).ceil().max(1.0) as usize;
    (1..=n).all(|k| {
        let s = k as f64 / n as f64;
        let mut q = a.to_vec();
        for &j in joints {
            q[j] = a[j] + (b[j] - a[j]) * s;
        }
        effort.collision_checks += 1;
        match phase {
            Phase::Path => effort.phases.path += 1,
            Phase::Adapted => effort.phases.adapted += 1,
        }
        free(&q)
    })
}

/// Samples a waypoint path at `n` evenly spaced points (by segment).
pub fn sample_path(waypoints: &[Vec<f64>], n: usize) -> Vec<Vec<f64>> {
    if waypoints.len() < 2 || n < 2 {
        return waypoints.to_vec();
    }
    let segs = waypoints.len() - 1;
    (0..n)
        .map(|k| {
            let x = k as f64 / (n - 1) as f64 * segs as f64;
            let i = (x.floor() as usize).min(segs - 1);
            let s = x - i as f64;
            waypoints[i]
                .iter()
                .zip(&waypoints[i + 1])
                .map(|(a, b)| a + (b - a) * s)
                .collect()
        })
        .collect()
}

/// A discrete dynamical movement primitive, one transformation system
/// per dimension, learned from one demonstration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dmp {
    /// Basis weights, `[dimension][basis]`.
    pub weights: Vec<Vec<f64>>,
    /// Basis centres in phase `s`.
    pub centres: Vec<f64>,
    /// Basis widths.
    pub widths: Vec<f64>,
    /// The demonstration's start, per dimension.
    pub start: Vec<f64>,
    /// The demonstration's goal, per dimension.
    pub goal: Vec<f64>,
    /// Duration of the demonstration, seconds.
    pub tau: f64,
}

const ALPHA_S: f64 = 4.0;
const K: f64 = 150.0;
const D: f64 = 24.494_897_427_831_78; // 2 sqrt(K): critically damped

/// Why a DMP cannot be learned.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DmpError {
    /// Fewer than three samples, or rows of different lengths.
    #[error("a demonstration needs at least 3 samples of equal length (got {0})")]
    TooShort(usize),
    /// A non-positive duration.
    #[error("the demonstration's duration must be positive (got {0})")]
    Duration(f64),
}

impl Dmp {
    /// Learns a DMP with `basis` Gaussians from one trajectory sampled
    /// evenly over `duration` seconds.
    pub fn learn(samples: &[Vec<f64>], duration: f64, basis: usize) -> Result<Dmp, DmpError> {
        let n = samples.len();
        if n < 3 || samples.iter().any(|s| s.len() != samples[0].len()) {
            return Err(DmpError::TooShort(n));
        }
        if duration.is_nan() || duration <= 0.0 {
            return Err(DmpError::Duration(duration));
        }
        let dims = samples[0].len();
        let basis = basis.max(1);
        let dt = duration / (n - 1) as f64;
        let tau = duration;
        let centres: Vec<f64> = (0..basis)
            .map(|i| (-ALPHA_S * i as f64 / (basis.max(2) - 1) as f64).exp())
            .collect();
        let widths: Vec<f64> = (0..basis)
            .map(|i| {
                let next = if i + 1 < basis {
                    centres[i + 1]
                } else {
                    centres[i] * 0.5
                };
                1.0 / ((next - centres[i]).powi(2)).max(1e-6)
            })
            .collect();
        let phases: Vec<f64> = (0..n)
            .map(|k| (-ALPHA_S * (k as f64 * dt) / tau).exp())
            .collect();
        let start = samples[0].clone();
        let goal = samples[n - 1].clone();
        let mut weights = vec![vec![0.0; basis]; dims];
        for d in 0..dims {
            let y: Vec<f64> = samples.iter().map(|s| s[d]).collect();
            let yd = derivative(&y, dt);
            let ydd = derivative(&yd, dt);
            let target: Vec<f64> = (0..n)
                .map(|k| tau * tau * ydd[k] - K * (goal[d] - y[k]) + D * tau * yd[k])
                .collect();
            for i in 0..basis {
                let (mut num, mut den) = (0.0, 0.0);
                for k in 0..n {
                    let psi = (-widths[i] * (phases[k] - centres[i]).powi(2)).exp();
                    let xi = phases[k];
                    num += psi * xi * target[k];
                    den += psi * xi * xi;
                }
                weights[d][i] = if den.abs() > 1e-12 { num / den } else { 0.0 };
            }
        }
        Ok(Dmp {
            weights,
            centres,
            widths,
            start,
            goal,
            tau,
        })
    }

    /// Rolls the primitive out from `start` to `goal` in `steps` samples
    /// over the learned duration (Euler integration at 1 ms).
    pub fn rollout(&self, start: &[f64], goal: &[f64], steps: usize) -> Vec<Vec<f64>> {
        let dims = self.weights.len();
        let dt = 0.001;
        let total = (self.tau / dt).round().max(1.0) as usize;
        let every = (total / steps.max(2).saturating_sub(1)).max(1);
        let mut y = start.to_vec();
        let mut z = vec![0.0; dims];
        let mut s = 1.0;
        let mut out = vec![y.clone()];
        // Spatial scaling: the forcing term grows with the new movement's
        // length over the demonstration's, the same factor in every
        // dimension (a per-dimension ratio blows the shape up where the
        // demonstration barely moved, as in a hand path's height).
        let norm = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                .sqrt()
        };
        let demo = norm(&self.goal, &self.start);
        let factor = if demo > 1e-6 {
            norm(goal, start) / demo
        } else {
            1.0
        };
        let scale = vec![factor; dims];
        for k in 1..=total {
            let psi: Vec<f64> = self
                .centres
                .iter()
                .zip(&self.widths)
                .map(|(c, h)| (-h * (s - c).powi(2)).exp())
                .collect();
            let sum: f64 = psi.iter().sum::<f64>().max(1e-12);
            for d in 0..dims {
                let f = psi
                    .iter()
                    .zip(&self.weights[d])
                    .map(|(p, w)| p * w)
                    .sum::<f64>()
                    / sum
                    * s
                    * scale[d];
                let zd = (K * (goal[d] - y[d]) - D * z[d] + f) / self.tau;
                z[d] += zd * dt;
                y[d] += z[d] / self.tau * dt;
            }
            s += -ALPHA_S * s / self.tau * dt;
            if k % every == 0 || k == total {
                out.push(y.clone());
            }
        }
        out
    }
}

fn derivative(y: &[f64], dt: f64) -> Vec<f64> {
    let n = y.len();
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (y[b] - y[a]) / ((b - a) as f64 * dt)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo() -> Vec<Vec<f64>> {
        // A reach with a bump: x goes 0 -> 1, y rises and falls.
        (0..101)
            .map(|k| {
                let t = k as f64 / 100.0;
                let s = 3.0 * t * t - 2.0 * t * t * t;
                vec![s, (std::f64::consts::PI * t).sin() * 0.3]
            })
            .collect()
    }

    #[test]
    fn a_dmp_reproduces_its_demonstration() {
        let d = demo();
        let dmp = Dmp::learn(&d, 1.0, 30).expect("as set up");
        let out = dmp.rollout(&d[0], &d[100], 101);
        let worst = out
            .iter()
            .zip(&d)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
            .fold(0.0, f64::max);
        assert!(worst < 0.05, "largest deviation {worst}");
    }

    #[test]
    fn a_retargeted_dmp_reaches_the_new_goal_and_keeps_the_shape() {
        let d = demo();
        let dmp = Dmp::learn(&d, 1.0, 30).expect("as set up");
        let out = dmp.rollout(&[0.5, 0.0], &[2.0, 0.5], 101);
        let end = out.last().expect("as set up");
        assert!(
            (end[0] - 2.0).abs() < 0.02 && (end[1] - 0.5).abs() < 0.02,
            "{end:?}"
        );
        // The bump survives: midway, y is above the straight line.
        let mid = &out[50];
        assert!(mid[1] > 0.25 + 0.1, "{mid:?}");
    }

    #[test]
    fn a_blocked_straight_path_goes_through_a_via_point() {
        // One joint pair; the straight line crosses the disc around (0.5, 0.5).
        let blocked = |q: &[f64]| ((q[0] - 0.5).powi(2) + (q[1] - 0.5).powi(2)).sqrt() > 0.2;
        let mut effort = Effort::default();
        let path = plan_path(
            &[0.0, 0.0],
            &[1.0, 1.0],
            &[0, 1],
            &[(-2.0, 2.0), (-2.0, 2.0)],
            &mut effort,
            blocked,
        )
        .expect("as set up");
        assert_eq!(path.len(), 3);
        assert!(effort.collision_checks > 0);
    }

    #[test]
    fn a_one_sample_demonstration_is_refused() {
        assert_eq!(Dmp::learn(&[vec![0.0]], 1.0, 5), Err(DmpError::TooShort(1)));
    }
}
