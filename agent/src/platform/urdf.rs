//! URDF loading over urdf-rs: text to a [`RobotModel`] with collision
//! geometry, or a typed error that names the file and the problem.
//!
//! Messy-but-usable input (meshes that cannot be found, joints without a
//! single coordinate) loads with [`Diagnostic`]s; only input that cannot make
//! a tree is an error. Checks that urdf-rs does not make (xacro residue,
//! `<texture>` without a filename, an empty robot) run on the raw text first
//! so that each broken file gets its own message with a line number.

use super::chain::{Collision, Joint, JointKind, Link, RobotModel};
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use parry3d::shape::SharedShape;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Why a URDF file cannot be made into a robot model.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    /// The file cannot be read.
    #[error("{path}: cannot read the file: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The text is not XML at all.
    #[error("{path}: not a URDF file: the content is not XML (starts with {start:?})")]
    NotXml {
        /// The file.
        path: PathBuf,
        /// The first characters.
        start: String,
    },
    /// Unexpanded xacro substitutions are left in the text.
    #[error(
        "{path}:{line}: xacro residue `{snippet}`: the file must be expanded by xacro before it is a URDF"
    )]
    XacroResidue {
        /// The file.
        path: PathBuf,
        /// 1-based line of the first residue.
        line: usize,
        /// The substitution text.
        snippet: String,
    },
    /// A `<texture>` element without the `filename` attribute URDF requires.
    #[error("{path}:{line}: <texture> element without the required `filename` attribute")]
    TextureWithoutFilename {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
    },
    /// A `<robot>` with no links.
    #[error("{path}: the <robot> element{name} has no links: nothing to build a robot from")]
    EmptyRobot {
        /// The file.
        path: PathBuf,
        /// ` "name"` or ` (no name)`.
        name: String,
    },
    /// urdf-rs rejected the XML.
    #[error("{path}: invalid URDF: {detail}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// urdf-rs's message.
        detail: String,
    },
    /// A joint names a link that does not exist.
    #[error("{path}: joint `{joint}` names {role} link `{link}`, which the file does not define")]
    UnknownLink {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// `parent` or `child`.
        role: &'static str,
        /// The missing link.
        link: String,
    },
    /// The links do not form one tree.
    #[error("{path}: the links do not form a single tree: {problem}")]
    NotATree {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// A joint with an unusable axis or limits.
    #[error("{path}: joint `{joint}`: {problem}")]
    BadJoint {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// What is wrong.
        problem: String,
    },
}

/// Something in a URDF that was skipped or approximated while loading.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    /// The link or joint concerned.
    pub element: String,
    /// What was done.
    pub message: String,
}

/// A loaded URDF: the model plus what was skipped.
#[derive(Debug, Clone)]
pub struct LoadedUrdf {
    /// The kinematic tree.
    pub model: RobotModel,
    /// Skipped or approximated parts.
    pub diagnostics: Vec<Diagnostic>,
}

/// Loads a URDF file; relative mesh paths resolve against its folder.
pub fn load_urdf(path: &Path) -> Result<LoadedUrdf, UrdfError> {
    let text = std::fs::read_to_string(path).map_err(|source| UrdfError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_urdf(&text, path)
}

/// Parses URDF text; `path` names it in errors and anchors relative meshes.
pub fn parse_urdf(text: &str, path: &Path) -> Result<LoadedUrdf, UrdfError> {
    precheck(text, path)?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Invalid {
        path: path.to_owned(),
        detail: e.to_string(),
    })?;
    if robot.links.is_empty() {
        return Err(UrdfError::EmptyRobot {
            path: path.to_owned(),
            name: if robot.name.is_empty() {
                " (no name)".to_owned()
            } else {
                format!(" \"{}\"", robot.name)
            },
        });
    }
    build(robot, path)
}

fn precheck(text: &str, path: &Path) -> Result<(), UrdfError> {
    let trimmed = text.trim_start_matches('\u{feff}').trim_start();
    if !trimmed.starts_with('<') {
        return Err(UrdfError::NotXml {
            path: path.to_owned(),
            start: trimmed.chars().take(16).collect(),
        });
    }
    let mut in_comment = false;
    for (n, line) in text.lines().enumerate() {
        // Comments may legitimately mention xacro; only look outside them.
        let mut rest = line;
        let mut live = String::new();
        loop {
            if in_comment {
                match rest.find("-->") {
                    Some(i) => {
                        rest = &rest[i + 3..];
                        in_comment = false;
                    }
                    None => break,
                }
            } else {
                match rest.find("<!--") {
                    Some(i) => {
                        live.push_str(&rest[..i]);
                        rest = &rest[i + 4..];
                        in_comment = true;
                    }
                    None => {
                        live.push_str(rest);
                        break;
                    }
                }
            }
        }
        for marker in ["$(", "${"] {
            if let Some(i) = live.find(marker) {
                let tail = &live[i..];
                let end = tail.find([')', '}']).map_or(tail.len(), |e| e + 1);
                return Err(UrdfError::XacroResidue {
                    path: path.to_owned(),
                    line: n + 1,
                    snippet: tail[..end].to_owned(),
                });
            }
        }
        if let Some(i) = live.find("<texture") {
            let tail = &live[i..];
            let element = &tail[..tail.find('>').map_or(tail.len(), |e| e + 1)];
            if !element.contains("filename") {
                return Err(UrdfError::TextureWithoutFilename {
                    path: path.to_owned(),
                    line: n + 1,
                });
            }
        }
    }
    Ok(())
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

fn build(robot: urdf_rs::Robot, path: &Path) -> Result<LoadedUrdf, UrdfError> {
    let mut diagnostics = Vec::new();
    let base_dir = path.parent().unwrap_or(Path::new("."));
    let mut index = HashMap::new();
    let mut links = Vec::with_capacity(robot.links.len());
    for (i, l) in robot.links.iter().enumerate() {
        if index.insert(l.name.clone(), i).is_some() {
            return Err(UrdfError::NotATree {
                path: path.to_owned(),
                problem: format!("link `{}` is defined twice", l.name),
            });
        }
        let mut collisions = Vec::new();
        for c in &l.collision {
            match geometry(&c.geometry, base_dir) {
                Ok((shape, turn)) => collisions.push(Collision {
                    origin: pose(&c.origin) * turn,
                    shape,
                }),
                Err(message) => diagnostics.push(Diagnostic {
                    element: l.name.clone(),
                    message,
                }),
            }
        }
        links.push(Link {
            name: l.name.clone(),
            collisions,
        });
    }
    let mut joints = Vec::with_capacity(robot.joints.len());
    let mut has_parent = vec![None::<String>; links.len()];
    for j in &robot.joints {
        let lookup = |role: &'static str, name: &str| {
            index
                .get(name)
                .copied()
                .ok_or_else(|| UrdfError::UnknownLink {
                    path: path.to_owned(),
                    joint: j.name.clone(),
                    role,
                    link: name.to_owned(),
                })
        };
        let parent = lookup("parent", &j.parent.link)?;
        let child = lookup("child", &j.child.link)?;
        if let Some(other) = &has_parent[child] {
            return Err(UrdfError::NotATree {
                path: path.to_owned(),
                problem: format!(
                    "link `{}` is the child of both `{other}` and `{}`",
                    j.child.link, j.name
                ),
            });
        }
        has_parent[child] = Some(j.name.clone());
        let bad = |problem: String| UrdfError::BadJoint {
            path: path.to_owned(),
            joint: j.name.clone(),
            problem,
        };
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => {
                diagnostics.push(Diagnostic {
                    element: j.name.clone(),
                    message: format!("{other:?} joint treated as fixed"),
                });
                JointKind::Fixed
            }
        };
        let axis_v = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
        let axis = if kind == JointKind::Fixed {
            Unit::try_new(axis_v, 1e-12).unwrap_or(Vector3::x_axis())
        } else {
            Unit::try_new(axis_v, 1e-12)
                .ok_or_else(|| bad("the axis is the zero vector".to_owned()))?
        };
        let (mut lower, mut upper) = (j.limit.lower, j.limit.upper);
        match kind {
            JointKind::Continuous | JointKind::Fixed => {
                lower = f64::NEG_INFINITY;
                upper = f64::INFINITY;
            }
            _ => {
                if lower.is_nan() || upper.is_nan() || lower > upper {
                    return Err(bad(format!(
                        "lower limit {lower} is above upper limit {upper}"
                    )));
                }
            }
        }
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            parent,
            child,
            origin: pose(&j.origin),
            axis,
            lower,
            upper,
        });
    }
    let roots: Vec<usize> = (0..links.len())
        .filter(|&i| has_parent[i].is_none())
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(UrdfError::NotATree {
                path: path.to_owned(),
                problem: "every link has a parent: the joints form a cycle".to_owned(),
            });
        }
        many => {
            let names: Vec<&str> = many
                .iter()
                .take(5)
                .map(|&i| links[i].name.as_str())
                .collect();
            return Err(UrdfError::NotATree {
                path: path.to_owned(),
                problem: format!("{} root links ({}...)", many.len(), names.join(", ")),
            });
        }
    };
    let model = RobotModel::new(robot.name, links, joints, root);
    // A cycle below the root leaves links unreachable from it.
    let reachable = model.descendants(root).len() + 1;
    if reachable != model.links.len() {
        return Err(UrdfError::NotATree {
            path: path.to_owned(),
            problem: "some links are not reachable from the root (a cycle)".to_owned(),
        });
    }
    Ok(LoadedUrdf { model, diagnostics })
}

/// A parry shape for a URDF geometry plus the turn that maps its axis
/// convention onto URDF's (parry cylinders run along y, URDF's along z).
fn geometry(
    g: &urdf_rs::Geometry,
    base_dir: &Path,
) -> Result<(SharedShape, Isometry3<f64>), String> {
    let z_from_y = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
    );
    let positive = |what: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v as f32)
        } else {
            Err(format!(
                "{what} {v} is not a positive length; shape skipped"
            ))
        }
    };
    match g {
        urdf_rs::Geometry::Box { size } => Ok((
            SharedShape::cuboid(
                positive("box size", size[0])? / 2.0,
                positive("box size", size[1])? / 2.0,
                positive("box size", size[2])? / 2.0,
            ),
            Isometry3::identity(),
        )),
        urdf_rs::Geometry::Cylinder { radius, length } => Ok((
            SharedShape::cylinder(
                positive("cylinder length", *length)? / 2.0,
                positive("cylinder radius", *radius)?,
            ),
            z_from_y,
        )),
        urdf_rs::Geometry::Capsule { radius, length } => Ok((
            SharedShape::capsule_z(
                positive("capsule length", *length)? / 2.0,
                positive("capsule radius", *radius)?,
            ),
            Isometry3::identity(),
        )),
        urdf_rs::Geometry::Sphere { radius } => Ok((
            SharedShape::ball(positive("sphere radius", *radius)?),
            Isometry3::identity(),
        )),
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale.as_ref().map_or([1.0; 3], |s| **s);
            mesh(filename, scale, base_dir).map(|s| (s, Isometry3::identity()))
        }
    }
}

fn mesh(filename: &str, scale: [f64; 3], base_dir: &Path) -> Result<SharedShape, String> {
    if filename.contains("://") {
        return Err(format!(
            "mesh `{filename}` is a package URL that cannot be resolved here; collision shape skipped"
        ));
    }
    let file = base_dir.join(filename);
    let lower = filename.to_ascii_lowercase();
    if !lower.ends_with(".stl") {
        return Err(format!(
            "mesh `{filename}`: only STL meshes are read; collision shape skipped"
        ));
    }
    let bytes = std::fs::read(&file)
        .map_err(|e| format!("mesh `{}`: {e}; collision shape skipped", file.display()))?;
    let points = stl_points(&bytes)
        .ok_or_else(|| format!("mesh `{}` is not a readable STL; skipped", file.display()))?;
    let scaled: Vec<Point3<f32>> = points
        .iter()
        .map(|p| {
            Point3::new(
                (p[0] as f64 * scale[0]) as f32,
                (p[1] as f64 * scale[1]) as f32,
                (p[2] as f64 * scale[2]) as f32,
            )
        })
        .collect();
    // The convex hull is a conservative, solid stand-in for a link mesh and
    // makes every later query a convex one.
    SharedShape::convex_hull(&scaled)
        .ok_or_else(|| format!("mesh `{}` has no 3-D convex hull; skipped", file.display()))
}

/// Vertices of a binary or ASCII STL file.
pub fn stl_points(bytes: &[u8]) -> Option<Vec<[f32; 3]>> {
    if bytes.len() >= 84 {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if count > 0 && bytes.len() == 84 + count * 50 {
            let mut out = Vec::with_capacity(count * 3);
            for t in 0..count {
                let rec = &bytes[84 + t * 50..84 + t * 50 + 50];
                for v in 0..3 {
                    let mut p = [0f32; 3];
                    for (k, c) in p.iter_mut().enumerate() {
                        let o = 12 + v * 12 + k * 4;
                        *c = f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]);
                    }
                    out.push(p);
                }
            }
            return Some(out);
        }
    }
    let text = std::str::from_utf8(bytes).ok()?;
    let mut out = Vec::new();
    for line in text.lines() {
        let mut words = line.split_whitespace();
        if words.next() == Some("vertex") {
            let v: Vec<f32> = words.filter_map(|w| w.parse().ok()).collect();
            if v.len() == 3 {
                out.push([v[0], v[1], v[2]]);
            }
        }
    }
    (out.len() >= 4).then_some(out)
}
