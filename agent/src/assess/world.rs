//! The world snapshot ([docs/reference/world-json.md](../../../docs/reference/world-json.md)):
//! JSON in, typed domain values
//! out, with errors that name the JSON path (`objects[3].shape`).
//!
//! The JSON is read through `serde_json::Value` by hand rather than derived
//! so that every error can say exactly which element is wrong. Poses are
//! the shape's centre in the world frame (z up), `rpy` as in URDF
//! (R = Rz(yaw) Ry(pitch) Rx(roll)). Two additions to the product contract's format, both
//! optional: an object may say `"open_top": true` (a hollow container whose
//! walls are `"wall"` metres thick, default 0.01) and a human may name a
//! `"class"` (default `Human`).
//!
//! Parsing is tolerant where the meaning is still clear, as rust-analyzer's
//! parser is: [`World::parse`] returns the world plus [`WorldWarning`]s. A
//! class the bundled ontology does not define is a warning naming the
//! closest class it does (`"Tabel"`: did you mean `Table`?), not an error:
//! a fleet may define its own classes in ontology items the bundled
//! ontology lacks, so the object keeps the class as written.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde_json::{Map, Value};
use std::collections::{BTreeMap, HashSet};

/// Why a world file is not a valid snapshot.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{path}: {problem}")]
pub struct WorldError {
    /// JSON path of the faulty element (`objects[3].shape`), `$` for the root.
    pub path: String,
    /// What is wrong.
    pub problem: String,
}

/// Something in a world file that is accepted but probably a mistake.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WorldWarning {
    /// JSON path of the element (`objects[0].class`).
    pub path: String,
    /// What looks wrong.
    pub problem: String,
}

impl std::fmt::Display for WorldWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path, self.problem)
    }
}

fn err(path: &str, problem: impl Into<String>) -> WorldError {
    WorldError {
        path: path.to_owned(),
        problem: problem.into(),
    }
}

/// An object's shape, in its local frame, centred on the pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShapeSpec {
    /// Full extents along local x, y, z.
    Box([f64; 3]),
    /// Axis along local z.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Full height.
        height: f64,
    },
    /// A ball.
    Sphere {
        /// Radius.
        radius: f64,
    },
}

impl ShapeSpec {
    /// Half extents of the local bounding box.
    pub fn half_extents(&self) -> [f64; 3] {
        match *self {
            ShapeSpec::Box([x, y, z]) => [x / 2.0, y / 2.0, z / 2.0],
            ShapeSpec::Cylinder { radius, height } => [radius, radius, height / 2.0],
            ShapeSpec::Sphere { radius } => [radius; 3],
        }
    }
}

/// A physical object.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// Local id; the IRI is `{base}{id}`.
    pub id: String,
    /// Class local name in the `kb:` namespace, if given.
    pub class: Option<String>,
    /// Shape.
    pub shape: ShapeSpec,
    /// Pose of the shape's centre.
    pub pose: Isometry3<f64>,
    /// Hollow with an open top (a box or a cup), walls `wall` thick.
    pub open_top: bool,
    /// Wall thickness when `open_top`.
    pub wall: f64,
}

/// A person, reduced to head and hand.
#[derive(Debug, Clone, PartialEq)]
pub struct Human {
    /// Local id.
    pub id: String,
    /// Class local name (default `Human`).
    pub class: String,
    /// Head pose; the person looks along its local +x.
    pub head: Isometry3<f64>,
    /// Hand pose; the person points along its local +x.
    pub hand: Option<Isometry3<f64>>,
    /// Whether the hand is pointing.
    pub pointing: bool,
    /// Full field-of-view cone angle, degrees (default from the thresholds).
    pub fov_deg: Option<f64>,
    /// Full field-of-attention cone angle, degrees.
    pub foa_deg: Option<f64>,
    /// Reach radius, metres.
    pub reach: Option<f64>,
}

/// A robot of some platform.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Local id.
    pub id: String,
    /// Platform folder name under `robots/`.
    pub platform: String,
    /// Pose of the platform's base link.
    pub base: Isometry3<f64>,
    /// Joint positions by name; joints left out stand at zero.
    pub joints: BTreeMap<String, f64>,
}

/// One world snapshot.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// The IRI prefix of entities and models.
    pub base: String,
    /// Objects.
    pub objects: Vec<Object>,
    /// People.
    pub humans: Vec<Human>,
    /// Robots.
    pub robots: Vec<Robot>,
}

/// A timed sequence of snapshots for perceptual primitives.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    /// The IRI prefix.
    pub base: String,
    /// Snapshots with their times in seconds, strictly increasing.
    pub frames: Vec<(f64, World)>,
}

impl World {
    /// Parses world JSON text, dropping the warnings (see [`World::parse`]).
    pub fn from_json(text: &str) -> Result<World, WorldError> {
        World::parse(text).map(|(world, _)| world)
    }

    /// Parses world JSON text: the world plus what looks wrong in it but
    /// does not stop the assessment (unknown classes).
    pub fn parse(text: &str) -> Result<(World, Vec<WorldWarning>), WorldError> {
        let value: Value = serde_json::from_str(text).map_err(|e| {
            err(
                "$",
                format!("not JSON: {e} (line {}, column {})", e.line(), e.column()),
            )
        })?;
        let root = as_object(&value, "$")?;
        let base = base_of(root)?;
        let world = world_from(root, base, "")?;
        let warnings = class_warnings(&world);
        Ok((world, warnings))
    }

    /// The IRI of a local id.
    pub fn iri(&self, id: &str) -> String {
        format!("{}{id}", self.base)
    }

    /// The graph IRI of agent `id`'s model.
    pub fn model_iri(&self, id: &str) -> String {
        format!("{}models/{id}", self.base)
    }
}

impl Sequence {
    /// Parses `{"base": ..., "frames": [{"t": 0.0, "objects": [...], ...}]}`.
    pub fn from_json(text: &str) -> Result<Sequence, WorldError> {
        let value: Value = serde_json::from_str(text).map_err(|e| {
            err(
                "$",
                format!("not JSON: {e} (line {}, column {})", e.line(), e.column()),
            )
        })?;
        let root = as_object(&value, "$")?;
        let base = base_of(root)?;
        let frames_v = root
            .get("frames")
            .ok_or_else(|| err("frames", "missing: a sequence needs `frames`"))?;
        let frames_a = frames_v
            .as_array()
            .ok_or_else(|| err("frames", "must be an array"))?;
        let mut frames = Vec::with_capacity(frames_a.len());
        let mut last = f64::NEG_INFINITY;
        for (i, f) in frames_a.iter().enumerate() {
            let path = format!("frames[{i}]");
            let obj = as_object(f, &path)?;
            let t = number(
                obj.get("t")
                    .ok_or_else(|| err(&format!("{path}.t"), "missing"))?,
                &format!("{path}.t"),
            )?;
            if t <= last {
                return Err(err(
                    &format!("{path}.t"),
                    format!("time {t} is not after the previous frame's {last}"),
                ));
            }
            last = t;
            frames.push((t, world_from(obj, base.clone(), &format!("{path}."))?));
        }
        Ok(Sequence { base, frames })
    }
}

fn base_of(root: &Map<String, Value>) -> Result<String, WorldError> {
    let base = root
        .get("base")
        .ok_or_else(|| err("base", "missing: the world needs a `base` IRI"))?
        .as_str()
        .ok_or_else(|| err("base", "must be a string"))?
        .to_owned();
    oxigraph::model::NamedNode::new(format!("{base}x"))
        .map_err(|e| err("base", format!("`{base}` is not an IRI prefix: {e}")))?;
    Ok(base)
}

fn world_from(root: &Map<String, Value>, base: String, prefix: &str) -> Result<World, WorldError> {
    let mut seen = HashSet::new();
    let mut objects = Vec::new();
    for (i, v) in array(root, "objects", prefix)?.iter().enumerate() {
        let path = format!("{prefix}objects[{i}]");
        objects.push(object(v, &path, &base, &mut seen)?);
    }
    let mut humans = Vec::new();
    for (i, v) in array(root, "humans", prefix)?.iter().enumerate() {
        let path = format!("{prefix}humans[{i}]");
        humans.push(human(v, &path, &base, &mut seen)?);
    }
    let mut robots = Vec::new();
    for (i, v) in array(root, "robots", prefix)?.iter().enumerate() {
        let path = format!("{prefix}robots[{i}]");
        robots.push(robot(v, &path, &base, &mut seen)?);
    }
    Ok(World {
        base,
        objects,
        humans,
        robots,
    })
}

fn array<'a>(
    root: &'a Map<String, Value>,
    key: &str,
    prefix: &str,
) -> Result<&'a [Value], WorldError> {
    match root.get(key) {
        None | Some(Value::Null) => Ok(&[]),
        Some(Value::Array(a)) => Ok(a),
        Some(_) => Err(err(&format!("{prefix}{key}"), "must be an array")),
    }
}

fn as_object<'a>(v: &'a Value, path: &str) -> Result<&'a Map<String, Value>, WorldError> {
    v.as_object()
        .ok_or_else(|| err(path, "must be a JSON object"))
}

fn number(v: &Value, path: &str) -> Result<f64, WorldError> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| err(path, format!("must be a finite number, found {v}")))
}

fn positive(v: &Value, path: &str) -> Result<f64, WorldError> {
    let x = number(v, path)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(err(path, format!("must be positive, found {x}")))
    }
}

fn vec3(v: &Value, path: &str) -> Result<[f64; 3], WorldError> {
    let a = v
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| err(path, format!("must be an array of 3 numbers, found {v}")))?;
    Ok([
        number(&a[0], &format!("{path}[0]"))?,
        number(&a[1], &format!("{path}[1]"))?,
        number(&a[2], &format!("{path}[2]"))?,
    ])
}

fn required<'a>(
    obj: &'a Map<String, Value>,
    key: &str,
    path: &str,
) -> Result<&'a Value, WorldError> {
    obj.get(key)
        .ok_or_else(|| err(&format!("{path}.{key}"), "missing"))
}

/// A pose object `{xyz, rpy}`; `rpy` defaults to zero.
pub fn pose(v: &Value, path: &str) -> Result<Isometry3<f64>, WorldError> {
    let obj = as_object(v, path)?;
    let [x, y, z] = vec3(required(obj, "xyz", path)?, &format!("{path}.xyz"))?;
    let [r, p, yaw] = match obj.get("rpy") {
        Some(v) => vec3(v, &format!("{path}.rpy"))?,
        None => [0.0; 3],
    };
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    ))
}

fn id_of(
    obj: &Map<String, Value>,
    path: &str,
    base: &str,
    seen: &mut HashSet<String>,
) -> Result<String, WorldError> {
    let id = required(obj, "id", path)?
        .as_str()
        .ok_or_else(|| err(&format!("{path}.id"), "must be a string"))?;
    if id.is_empty() || id.contains(['<', '>', '"', ' ', '{', '}', '|', '\\', '^', '`']) {
        return Err(err(
            &format!("{path}.id"),
            format!("`{id}` cannot be the end of an IRI"),
        ));
    }
    oxigraph::model::NamedNode::new(format!("{base}{id}")).map_err(|e| {
        err(
            &format!("{path}.id"),
            format!("`{base}{id}` is not an IRI: {e}"),
        )
    })?;
    if !seen.insert(id.to_owned()) {
        return Err(err(
            &format!("{path}.id"),
            format!("`{id}` is used by another entity of this world"),
        ));
    }
    Ok(id.to_owned())
}

fn class_of(obj: &Map<String, Value>, path: &str) -> Result<Option<String>, WorldError> {
    match obj.get("class") {
        None | Some(Value::Null) => Ok(None),
        Some(Value::String(c))
            if !c.is_empty() && c.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_') =>
        {
            Ok(Some(c.clone()))
        }
        Some(other) => Err(err(
            &format!("{path}.class"),
            format!("must be a class local name such as \"Table\", found {other}"),
        )),
    }
}

fn object(
    v: &Value,
    path: &str,
    base: &str,
    seen: &mut HashSet<String>,
) -> Result<Object, WorldError> {
    let obj = as_object(v, path)?;
    let id = id_of(obj, path, base, seen)?;
    let class = class_of(obj, path)?;
    let spath = format!("{path}.shape");
    let s = as_object(required(obj, "shape", path)?, &spath)?;
    if s.len() != 1 {
        return Err(err(
            &spath,
            "must hold exactly one of `box`, `cylinder`, `sphere`",
        ));
    }
    let shape = if let Some(b) = s.get("box") {
        let p = format!("{spath}.box");
        let e = vec3(b, &p)?;
        for (k, x) in e.iter().enumerate() {
            if *x <= 0.0 {
                return Err(err(
                    &format!("{p}[{k}]"),
                    format!("must be positive, found {x}"),
                ));
            }
        }
        ShapeSpec::Box(e)
    } else if let Some(c) = s.get("cylinder") {
        let p = format!("{spath}.cylinder");
        let c = as_object(c, &p)?;
        ShapeSpec::Cylinder {
            radius: positive(required(c, "radius", &p)?, &format!("{p}.radius"))?,
            height: positive(required(c, "height", &p)?, &format!("{p}.height"))?,
        }
    } else if let Some(sp) = s.get("sphere") {
        let p = format!("{spath}.sphere");
        let sp = as_object(sp, &p)?;
        ShapeSpec::Sphere {
            radius: positive(required(sp, "radius", &p)?, &format!("{p}.radius"))?,
        }
    } else {
        let key = s.keys().next().map(String::as_str).unwrap_or("");
        return Err(err(
            &spath,
            format!("unknown shape `{key}`: use `box`, `cylinder` or `sphere`"),
        ));
    };
    let pose = pose(required(obj, "pose", path)?, &format!("{path}.pose"))?;
    let open_top = match obj.get("open_top") {
        None => false,
        Some(Value::Bool(b)) => *b,
        Some(_) => return Err(err(&format!("{path}.open_top"), "must be true or false")),
    };
    let wall = match obj.get("wall") {
        None => 0.01,
        Some(w) => positive(w, &format!("{path}.wall"))?,
    };
    if open_top {
        if matches!(shape, ShapeSpec::Sphere { .. }) {
            return Err(err(
                &format!("{path}.open_top"),
                "only a box or a cylinder can be an open container",
            ));
        }
        let h = shape.half_extents();
        if wall * 2.0 >= h[0].min(h[1]) * 2.0 || wall >= h[2] * 2.0 {
            return Err(err(
                &format!("{path}.wall"),
                format!("wall {wall} is too thick for the shape"),
            ));
        }
    }
    Ok(Object {
        id,
        class,
        shape,
        pose,
        open_top,
        wall,
    })
}

fn optional_angle(
    obj: &Map<String, Value>,
    key: &str,
    path: &str,
) -> Result<Option<f64>, WorldError> {
    match obj.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(v) => {
            let p = format!("{path}.{key}");
            let x = positive(v, &p)?;
            if x > 360.0 {
                return Err(err(&p, format!("{x} degrees is more than a full turn")));
            }
            Ok(Some(x))
        }
    }
}

fn human(
    v: &Value,
    path: &str,
    base: &str,
    seen: &mut HashSet<String>,
) -> Result<Human, WorldError> {
    let obj = as_object(v, path)?;
    let id = id_of(obj, path, base, seen)?;
    let class = class_of(obj, path)?.unwrap_or_else(|| "Human".to_owned());
    let head = pose(required(obj, "head", path)?, &format!("{path}.head"))?;
    let hand = match obj.get("hand") {
        None | Some(Value::Null) => None,
        Some(h) => Some(pose(h, &format!("{path}.hand"))?),
    };
    let pointing = match obj.get("pointing") {
        None => false,
        Some(Value::Bool(b)) => *b,
        Some(_) => return Err(err(&format!("{path}.pointing"), "must be true or false")),
    };
    if pointing && hand.is_none() {
        return Err(err(
            &format!("{path}.pointing"),
            "pointing needs a `hand` pose",
        ));
    }
    let reach = match obj.get("reach") {
        None | Some(Value::Null) => None,
        Some(r) => Some(positive(r, &format!("{path}.reach"))?),
    };
    Ok(Human {
        id,
        class,
        head,
        hand,
        pointing,
        fov_deg: optional_angle(obj, "fov_deg", path)?,
        foa_deg: optional_angle(obj, "foa_deg", path)?,
        reach,
    })
}

fn robot(
    v: &Value,
    path: &str,
    base: &str,
    seen: &mut HashSet<String>,
) -> Result<Robot, WorldError> {
    let obj = as_object(v, path)?;
    let id = id_of(obj, path, base, seen)?;
    let platform = required(obj, "platform", path)?
        .as_str()
        .filter(|p| {
            !p.is_empty()
                && p.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        })
        .ok_or_else(|| {
            err(
                &format!("{path}.platform"),
                "must be a platform folder name",
            )
        })?
        .to_owned();
    let base_pose = pose(required(obj, "base", path)?, &format!("{path}.base"))?;
    let mut joints = BTreeMap::new();
    match obj.get("joints") {
        None | Some(Value::Null) => {}
        Some(Value::Object(m)) => {
            for (name, q) in m {
                joints.insert(name.clone(), number(q, &format!("{path}.joints.{name}"))?);
            }
        }
        Some(_) => {
            return Err(err(
                &format!("{path}.joints"),
                "must be an object of joint name to position",
            ));
        }
    }
    Ok(Robot {
        id,
        platform,
        base: base_pose,
        joints,
    })
}

/// A warning for every object or human class the bundled ontology lacks.
fn class_warnings(world: &World) -> Vec<WorldWarning> {
    let objects = world
        .objects
        .iter()
        .enumerate()
        .filter_map(|(i, o)| Some((format!("objects[{i}].class"), o.class.as_deref()?)));
    let humans = world
        .humans
        .iter()
        .enumerate()
        .map(|(i, h)| (format!("humans[{i}].class"), h.class.as_str()));
    objects
        .chain(humans)
        .filter_map(|(path, class)| {
            let problem = unknown_class(class)?;
            Some(WorldWarning { path, problem })
        })
        .collect()
}

/// `None` when `kb:{class}` is a class of the bundled ontology; else the
/// warning text, naming the closest class by edit distance.
pub fn unknown_class(class: &str) -> Option<String> {
    use fleetkb_core::ontology::Ontology;
    use fleetkb_core::vocab::kb;
    let ontology = Ontology::bundled();
    if ontology.is_class(&kb::iri(class)) {
        return None;
    }
    let wanted = class.to_ascii_lowercase();
    let closest = ontology
        .classes()
        .filter_map(|c| c.strip_prefix(kb::NS))
        .min_by_key(|c| (edit_distance(&wanted, &c.to_ascii_lowercase()), *c));
    Some(match closest {
        Some(c) => format!(
            "unknown class `{class}`; did you mean `{c}`? (not in the bundled ontology; kept as kb:{class})"
        ),
        None => {
            format!("unknown class `{class}` (not in the bundled ontology; kept as kb:{class})")
        }
    })
}

/// Levenshtein distance over chars.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let next = (row[j + 1] + 1)
                .min(row[j] + 1)
                .min(diagonal + usize::from(ca != *cb));
            diagonal = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

impl World {
    /// The snapshot as world JSON (docs/reference/world-json.md), what
    /// [`World::from_json`] reads back to the same world: what an
    /// executor hands to the next assessment after it moved things.
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::json;
        fn pose(p: &Isometry3<f64>) -> serde_json::Value {
            let (r, pi, y) = p.rotation.euler_angles();
            let t = p.translation.vector;
            json!({ "xyz": [t.x, t.y, t.z], "rpy": [r, pi, y] })
        }
        let objects: Vec<serde_json::Value> = self
            .objects
            .iter()
            .map(|o| {
                let shape = match o.shape {
                    ShapeSpec::Box(b) => json!({ "box": b }),
                    ShapeSpec::Cylinder { radius, height } => {
                        json!({ "cylinder": { "radius": radius, "height": height } })
                    }
                    ShapeSpec::Sphere { radius } => json!({ "sphere": { "radius": radius } }),
                };
                let mut v = json!({ "id": o.id, "shape": shape, "pose": pose(&o.pose) });
                if let Some(c) = &o.class {
                    v["class"] = json!(c);
                }
                if o.open_top {
                    v["open_top"] = json!(true);
                    v["wall"] = json!(o.wall);
                }
                v
            })
            .collect();
        let humans: Vec<serde_json::Value> = self
            .humans
            .iter()
            .map(|h| {
                let mut v = json!({ "id": h.id, "class": h.class, "head": pose(&h.head), "pointing": h.pointing });
                if let Some(hand) = &h.hand {
                    v["hand"] = pose(hand);
                }
                for (k, x) in [("fov_deg", h.fov_deg), ("foa_deg", h.foa_deg), ("reach", h.reach)] {
                    if let Some(x) = x {
                        v[k] = json!(x);
                    }
                }
                v
            })
            .collect();
        let robots: Vec<serde_json::Value> = self
            .robots
            .iter()
            .map(|r| json!({ "id": r.id, "platform": r.platform, "base": pose(&r.base), "joints": r.joints }))
            .collect();
        json!({ "base": self.base, "objects": objects, "humans": humans, "robots": robots })
    }
}
