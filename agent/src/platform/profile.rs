//! The platform profile (`robots/{platform}/profile.toml`): which links of
//! the URDF are the base, the end effector and the camera, what the platform
//! can do, and how the atomic actions grasp, release, reach, point and
//! orient map onto its body.
//!
//! The profile is what makes fleet knowledge platform-independent (seed
//! 002): skills name atomic actions, and only this file knows which joints
//! and links carry them out. Every name in it is checked against the URDF
//! when the platform loads ([`super::Platform::load`]), so a typo fails at
//! load time with the file and the key, never in the middle of a task.

use serde::Deserialize;
use std::collections::BTreeMap;

/// The atomic actions every platform must map (seed 002, section III-C).
pub const ATOMIC_ACTIONS: [&str; 5] = ["grasp", "release", "reach", "point", "orient"];

/// A platform profile as written in TOML.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// The platform name (the folder name under `robots/`).
    pub platform: String,
    /// The URDF file, relative to the profile's folder.
    pub urdf: String,
    /// One line on what the platform is and where its numbers come from.
    #[serde(default)]
    pub description: String,
    /// The link placed at the world's robot `base` pose.
    pub base_link: String,
    /// The link that grasps and points (its origin is the tool centre point).
    pub end_effector: String,
    /// Capabilities such as `arm`, `gripper`, `mobile_base`, `head`.
    pub capabilities: Vec<String>,
    /// The camera the robot sees with.
    pub camera: Camera,
    /// The chain used for reaching (inverse kinematics).
    pub arm: Arm,
    /// The gripper's finger joints and their open/closed positions.
    #[serde(default)]
    pub gripper: Option<Gripper>,
    /// How each atomic action maps onto the body.
    pub actions: BTreeMap<String, ActionMapping>,
}

/// The robot's camera.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// The camera link; it looks along `forward` in that link's frame.
    pub link: String,
    /// Viewing direction in the camera link frame (default +x, the ROS body
    /// convention; optical frames look along +z).
    #[serde(default = "x_axis")]
    pub forward: [f64; 3],
    /// Full cone angle of the field of view, degrees.
    #[serde(default = "default_fov")]
    pub fov_deg: f64,
    /// Full cone angle of the field of attention, degrees.
    #[serde(default = "default_foa")]
    pub foa_deg: f64,
}

fn x_axis() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}
fn default_fov() -> f64 {
    60.0
}
fn default_foa() -> f64 {
    20.0
}

/// The reaching chain.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Arm {
    /// First link of the chain (fixed to the base).
    pub root: String,
    /// Last link of the chain, usually the end effector.
    pub tip: String,
}

/// The gripper.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gripper {
    /// Finger joints.
    pub joints: Vec<String>,
    /// Joint position when open.
    pub open: f64,
    /// Joint position when closed.
    pub closed: f64,
}

/// What an atomic action moves.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Motion {
    /// Move the effector's origin to a point (inverse kinematics on the arm).
    MovePosition,
    /// Close the gripper joints.
    CloseGripper,
    /// Open the gripper joints.
    OpenGripper,
    /// Turn the effector so that `axis` points at a target.
    PointAxis,
    /// Turn the effector to a given orientation.
    Orient,
}

/// One atomic action on this body.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActionMapping {
    /// The kind of motion.
    pub motion: Motion,
    /// The link the action is about.
    pub effector: String,
    /// The joints the action drives (empty: the arm chain's).
    #[serde(default)]
    pub joints: Vec<String>,
    /// For `point_axis`: the axis in the effector frame.
    #[serde(default)]
    pub axis: Option<[f64; 3]>,
}

impl Profile {
    /// Parses profile TOML; the error text is toml's, with line and column.
    pub fn from_toml(text: &str) -> Result<Profile, String> {
        toml::from_str(text).map_err(|e| e.to_string().trim_end().to_owned())
    }

    /// Whether the platform lists a capability.
    pub fn has(&self, capability: &str) -> bool {
        self.capabilities.iter().any(|c| c == capability)
    }
}
