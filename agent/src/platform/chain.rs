//! The kinematic tree of a robot platform: links with collision geometry,
//! joints with origins, axes and limits, and forward kinematics over it.
//!
//! Kinematics is computed in `f64` (a millimetre over a metre-long arm must
//! survive many products); geometry handed to parry is `f32`, converted only
//! at the boundary (`Collision::shape` is in the link frame, posed by
//! `link_poses`). Joint vectors are indexed by joint index, never by name.

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use parry3d::shape::SharedShape;
use std::collections::HashMap;

/// How a joint moves its child link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rigid attachment (also used for URDF floating/planar joints, which
    /// have no single coordinate; the loader reports them).
    Fixed,
    /// Rotation about `axis`, within limits.
    Revolute,
    /// Rotation about `axis`, unlimited.
    Continuous,
    /// Translation along `axis`, within limits.
    Prismatic,
}

/// One joint of the tree.
#[derive(Debug, Clone)]
pub struct Joint {
    /// The URDF name.
    pub name: String,
    /// How it moves.
    pub kind: JointKind,
    /// Index of the parent link.
    pub parent: usize,
    /// Index of the child link.
    pub child: usize,
    /// Child frame in the parent frame at joint position zero.
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint (child) frame.
    pub axis: Unit<Vector3<f64>>,
    /// Lower limit (radians or metres); `-inf` when unlimited.
    pub lower: f64,
    /// Upper limit; `+inf` when unlimited.
    pub upper: f64,
}

impl Joint {
    /// Whether the joint has a coordinate.
    pub fn is_movable(&self) -> bool {
        self.kind != JointKind::Fixed
    }

    /// The child frame in the parent frame at position `q`.
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Fixed => self.origin,
            JointKind::Revolute | JointKind::Continuous => {
                self.origin * UnitQuaternion::from_axis_angle(&self.axis, q)
            }
            JointKind::Prismatic => self.origin * Translation3::from(self.axis.into_inner() * q),
        }
    }

    /// `q` clamped into the joint's limits.
    pub fn clamp(&self, q: f64) -> f64 {
        if self.lower <= self.upper {
            q.clamp(self.lower, self.upper)
        } else {
            q
        }
    }
}

/// One collision element of a link, in the link frame.
#[derive(Clone)]
pub struct Collision {
    /// Pose of the shape in the link frame (already including the turn that
    /// maps parry's y-axis cylinders onto URDF's z-axis ones).
    pub origin: Isometry3<f64>,
    /// The shape.
    pub shape: SharedShape,
}

impl std::fmt::Debug for Collision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Collision")
            .field("origin", &self.origin)
            .field("shape", &self.shape.shape_type())
            .finish()
    }
}

/// One link of the tree.
#[derive(Debug, Clone)]
pub struct Link {
    /// The URDF name.
    pub name: String,
    /// Collision elements (empty when the URDF gives none or only meshes
    /// that could not be loaded).
    pub collisions: Vec<Collision>,
}

/// A robot's kinematic tree.
#[derive(Debug, Clone)]
pub struct RobotModel {
    /// The URDF robot name.
    pub name: String,
    /// Links, in URDF order.
    pub links: Vec<Link>,
    /// Joints, in URDF order.
    pub joints: Vec<Joint>,
    /// Index of the root link (the one no joint has as child).
    pub root: usize,
    /// Joint indices with every parent joint before its children.
    order: Vec<usize>,
    /// Per link, the joint that has it as child.
    parent_joint: Vec<Option<usize>>,
    link_index: HashMap<String, usize>,
    joint_index: HashMap<String, usize>,
}

/// Why a chain cannot be cut out of a tree.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ChainError {
    /// A link name that the model does not have.
    #[error("no link named `{0}`")]
    UnknownLink(String),
    /// `tip` does not descend from `root`.
    #[error("link `{tip}` does not descend from link `{root}`")]
    NotAncestor {
        /// Requested root.
        root: String,
        /// Requested tip.
        tip: String,
    },
}

impl RobotModel {
    /// Builds the tree; `root` and `parent_joint` must describe a tree whose
    /// joints reference valid link indices (the URDF loader checks this).
    pub(crate) fn new(
        name: String,
        links: Vec<Link>,
        joints: Vec<Joint>,
        root: usize,
    ) -> RobotModel {
        let mut parent_joint = vec![None; links.len()];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
        for (j, joint) in joints.iter().enumerate() {
            parent_joint[joint.child] = Some(j);
            children[joint.parent].push(j);
        }
        let mut order = Vec::with_capacity(joints.len());
        let mut stack = vec![root];
        while let Some(link) = stack.pop() {
            for &j in children[link].iter().rev() {
                order.push(j);
                stack.push(joints[j].child);
            }
        }
        let link_index = links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.clone(), i))
            .collect();
        let joint_index = joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.clone(), i))
            .collect();
        RobotModel {
            name,
            links,
            joints,
            root,
            order,
            parent_joint,
            link_index,
            joint_index,
        }
    }

    /// Index of a link by name.
    pub fn link(&self, name: &str) -> Option<usize> {
        self.link_index.get(name).copied()
    }

    /// Index of a joint by name.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joint_index.get(name).copied()
    }

    /// Number of joints with a coordinate.
    pub fn dof(&self) -> usize {
        self.joints.iter().filter(|j| j.is_movable()).count()
    }

    /// A joint vector with every joint at zero (clamped into its limits, so
    /// a joint whose range excludes zero stands at its nearest limit).
    pub fn zero_position(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.clamp(0.0)).collect()
    }

    /// Pose of every link in the root link's frame; `q` is indexed by joint.
    pub fn link_poses(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        for &j in &self.order {
            let joint = &self.joints[j];
            let qj = q.get(j).copied().unwrap_or(0.0);
            poses[joint.child] = poses[joint.parent] * joint.transform(qj);
        }
        poses
    }

    /// Pose of one link in the root frame (walks only its ancestors).
    pub fn link_pose(&self, link: usize, q: &[f64]) -> Isometry3<f64> {
        let mut pose = Isometry3::identity();
        let mut current = link;
        while let Some(j) = self.parent_joint[current] {
            let joint = &self.joints[j];
            pose = joint.transform(q.get(j).copied().unwrap_or(0.0)) * pose;
            current = joint.parent;
        }
        pose
    }

    /// The serial chain from link `root` down to link `tip`.
    pub fn chain(&self, root: &str, tip: &str) -> Result<Chain, ChainError> {
        let root_i = self
            .link(root)
            .ok_or_else(|| ChainError::UnknownLink(root.to_owned()))?;
        let tip_i = self
            .link(tip)
            .ok_or_else(|| ChainError::UnknownLink(tip.to_owned()))?;
        let mut joints = Vec::new();
        let mut current = tip_i;
        while current != root_i {
            match self.parent_joint[current] {
                Some(j) => {
                    joints.push(j);
                    current = self.joints[j].parent;
                }
                None => {
                    return Err(ChainError::NotAncestor {
                        root: root.to_owned(),
                        tip: tip.to_owned(),
                    });
                }
            }
        }
        joints.reverse();
        let movable = joints
            .iter()
            .copied()
            .filter(|&j| self.joints[j].is_movable())
            .collect();
        let mut links: Vec<usize> = self.descendants(root_i);
        links.sort_unstable();
        Ok(Chain {
            root: root_i,
            tip: tip_i,
            joints,
            movable,
            moving_links: links,
        })
    }

    /// Links below `link` (not including it) in the tree.
    pub fn descendants(&self, link: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut stack = vec![link];
        while let Some(l) = stack.pop() {
            for joint in self.joints.iter().filter(|j| j.parent == l) {
                out.push(joint.child);
                stack.push(joint.child);
            }
        }
        out
    }

    /// Whether `link` is `ancestor` or lies below it.
    pub fn is_below(&self, link: usize, ancestor: usize) -> bool {
        let mut current = link;
        loop {
            if current == ancestor {
                return true;
            }
            match self.parent_joint[current] {
                Some(j) => current = self.joints[j].parent,
                None => return false,
            }
        }
    }
}

/// A serial chain cut out of a tree (root link to tip link).
#[derive(Debug, Clone)]
pub struct Chain {
    /// Root link index.
    pub root: usize,
    /// Tip link index.
    pub tip: usize,
    /// Every joint from root to tip, in order.
    pub joints: Vec<usize>,
    /// The movable ones among `joints`, in order: the IK variables.
    pub movable: Vec<usize>,
    /// Links below the chain root (the ones that can move with the chain).
    pub moving_links: Vec<usize>,
}

impl Chain {
    /// Tip pose in the chain root's frame.
    pub fn tip_pose(&self, model: &RobotModel, q: &[f64]) -> Isometry3<f64> {
        let mut pose = Isometry3::identity();
        for &j in &self.joints {
            pose *= model.joints[j].transform(q.get(j).copied().unwrap_or(0.0));
        }
        pose
    }

    /// Tip position and the position Jacobian (3 x movable, column-major as
    /// one `[f64; 3]` per movable joint), both in the chain root's frame.
    pub fn position_jacobian(
        &self,
        model: &RobotModel,
        q: &[f64],
        columns: &mut Vec<Vector3<f64>>,
    ) -> Vector3<f64> {
        columns.clear();
        let mut pose = Isometry3::identity();
        // Axis origins and directions of the movable joints, in the root frame.
        let mut axes: Vec<(JointKind, Vector3<f64>, Vector3<f64>)> =
            Vec::with_capacity(self.movable.len());
        for &j in &self.joints {
            let joint = &model.joints[j];
            let at_origin = pose * joint.origin;
            if joint.is_movable() {
                let dir = at_origin.rotation * joint.axis.into_inner();
                axes.push((joint.kind, at_origin.translation.vector, dir));
            }
            pose *= joint.transform(q.get(j).copied().unwrap_or(0.0));
        }
        let tip = pose.translation.vector;
        for (kind, origin, dir) in axes {
            columns.push(match kind {
                JointKind::Prismatic => dir,
                _ => dir.cross(&(tip - origin)),
            });
        }
        tip
    }

    /// Rough upper bound of the tip's distance from the first movable
    /// joint: the sum of joint offsets along the chain at zero.
    pub fn max_reach(&self, model: &RobotModel) -> f64 {
        let mut sum = 0.0;
        let mut seen_movable = false;
        for &j in &self.joints {
            let joint = &model.joints[j];
            if seen_movable {
                sum += joint.origin.translation.vector.norm();
            }
            if joint.is_movable() {
                seen_movable = true;
                if joint.kind == JointKind::Prismatic {
                    sum += joint.upper.abs().max(joint.lower.abs()).min(10.0);
                }
            }
        }
        sum
    }

    /// Pose of the first movable joint's frame in the chain root frame.
    pub fn shoulder(&self, model: &RobotModel) -> Isometry3<f64> {
        let mut pose = Isometry3::identity();
        for &j in &self.joints {
            let joint = &model.joints[j];
            if joint.is_movable() {
                return pose * joint.origin;
            }
            pose *= joint.origin;
        }
        pose
    }
}
