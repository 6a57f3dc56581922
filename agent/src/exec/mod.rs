//! Execution and experiences (SPEC section 11,
//! docs/reference/execution.md): a request becomes a skill (`skills`), the
//! skill's atomic actions run through one [`Executor`] (`sim` ships the
//! simulated one), preconditions are checked in the robot's model before
//! each step and effects asserted after it, every execution is recorded as
//! an experience item staged for the next sync (`experience`), similar
//! experiences are retrieved before a grasp and what worked is tried
//! first, shared plans bind roles and attribute steps (`plan`), and
//! motions are planned or stored as movement primitives (`motion`).
//!
//! The entry points take a request as words (`verb`, target) or typed
//! (an action IRI and role bindings, what dialogue grounds), so the
//! dialogue layer hands its orders here.

pub mod experience;
pub mod motion;
pub mod plan;
pub mod sim;
pub mod skills;

pub use experience::{Library, Record, Stored, Taxonomy};
pub use motion::{Dmp, Effort};
pub use plan::{Attribution, PlanRun, Performer, PlanStatus};
pub use sim::{Executor, GraspType, SimExecutor, StepRequest, StepResult};
pub use skills::{Selected, SkillBook};

use crate::assess::{Thresholds, World, assess};
use crate::kb::{Kb, KbError, ModelId, Profile};
use crate::platform::PlatformLibrary;
use fleetkb_core::ids::ItemRef;
use fleetkb_core::items::Outcome;
use fleetkb_core::ontology::Ontology;
use fleetkb_core::vocab::kb;
use oxigraph::model::{NamedNode, Term, Triple};
use serde::Serialize;

/// Why a request cannot be carried out at all (a step that fails is not
/// an error: it is a report with the reason in words).
#[derive(Debug, thiserror::Error)]
pub enum ExecError {
    /// No action or plan is called by the verb.
    #[error("I do not know how to {verb}")]
    UnknownVerb {
        /// The verb, lower case.
        verb: String,
    },
    /// An action neither the platform maps nor made of steps.
    #[error("I do not know how to {action} on a {platform}: nobody taught me its steps")]
    NoSteps {
        /// The action's name.
        action: String,
        /// The platform.
        platform: String,
    },
    /// An action that contains itself.
    #[error("the steps of {action} lead back to {action}")]
    Cycle {
        /// The action's name.
        action: String,
    },
    /// A plan's `kb:dependsOn` graph has a cycle or a step outside the plan.
    #[error("plan {plan}: {problem}")]
    Plan {
        /// The plan's IRI.
        plan: String,
        /// What is wrong.
        problem: String,
    },
    /// A request names a plan where an action is needed, or the reverse.
    #[error("{0}")]
    Request(String),
    /// The world does not assess.
    #[error("the world cannot be assessed: {0}")]
    World(String),
    /// The platform does not load.
    #[error(transparent)]
    Platform(#[from] crate::platform::PlatformError),
    /// The knowledge base refused a change.
    #[error(transparent)]
    Kb(#[from] KbError),
}

/// A request: an action by words or by IRI, what it acts on and where.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Order {
    /// The verb ("pick"), when the request is words.
    pub verb: Option<String>,
    /// The action or plan, when the request is typed (dialogue's grounding).
    pub action: Option<NamedNode>,
    /// The object acted on: a world id, an entity IRI or a class word.
    pub object: Option<String>,
    /// The location: a world id, an entity IRI or a class word.
    pub location: Option<String>,
}

impl Order {
    /// A `(verb, target)` request (seed 000 Algorithm 1).
    pub fn words(verb: &str, object: Option<&str>, location: Option<&str>) -> Order {
        Order {
            verb: Some(verb.to_owned()),
            object: object.map(str::to_owned),
            location: location.map(str::to_owned),
            ..Order::default()
        }
    }

    /// A grounded order: an action IRI and its role bindings
    /// (`kb:actsOnObject` and `kb:location` are read; entities are IRIs).
    pub fn typed(action: NamedNode, bindings: &[(NamedNode, NamedNode)]) -> Order {
        let role = |r: &str| {
            bindings
                .iter()
                .find(|(role, _)| role.as_str() == r)
                .map(|(_, e)| e.as_str().to_owned())
        };
        Order {
            action: Some(action),
            object: role(kb::ACTS_ON_OBJECT),
            location: role(kb::LOCATION),
            ..Order::default()
        }
    }
}

/// Options of one execution.
#[derive(Debug, Clone)]
pub struct DoOptions {
    /// Now, Unix seconds (experiences are stamped with it).
    pub now_secs: i64,
    /// Whether to stage experience items.
    pub record: bool,
    /// Whether experiences are used to order the grasps (off: the
    /// no-experience baseline of the benchmark).
    pub use_experience: bool,
}

impl Default for DoOptions {
    fn default() -> Self {
        DoOptions {
            now_secs: 0,
            record: true,
            use_experience: true,
        }
    }
}

/// One atomic step as it ran.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepReport {
    /// The profile's atomic action.
    pub action: String,
    /// The object (world id).
    pub object: Option<String>,
    /// The location (world id).
    pub location: Option<String>,
    /// The grasp used, for grasps.
    pub grasp: Option<GraspType>,
    /// Whether it ran.
    pub ok: bool,
    /// What the robot says about it.
    pub said: String,
    /// What it cost.
    pub effort: Effort,
}

/// What one request did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DoReport {
    /// The skill's IRI.
    pub skill: String,
    /// Whether every step ran.
    pub success: bool,
    /// The steps in order, failed attempts included.
    pub steps: Vec<StepReport>,
    /// The last thing the robot said.
    pub said: String,
    /// The experiences staged.
    pub experiences: Vec<String>,
    /// The situations retrieved before the first grasp (IRI, score).
    pub retrieved: Vec<(String, f64)>,
    /// The total effort.
    pub effort: Effort,
}

/// Assesses the executor's world into the knowledge base's models (as the
/// service does with a snapshot), so preconditions see the world as it is.
pub fn perceive(kb: &mut Kb, world: &World, platforms: &PlatformLibrary) -> Result<(), ExecError> {
    let assessment = assess(world, platforms, &Thresholds::default())
        .map_err(|e| ExecError::World(e.to_string()))?;
    let quads = assessment
        .quads()
        .map_err(|e| ExecError::World(e.to_string()))?;
    for (agent, triples) in crate::service::by_model(world, quads) {
        let Ok(model) = ModelId::new(&agent) else {
            continue;
        };
        crate::service::perceive(kb, &model, &triples)?;
    }
    Ok(())
}

/// Resolves an object word to a world object id: an id, an entity IRI
/// (its local name), or a class word (a class local name or English
/// label) that exactly one object has. `Err` is the sentence to say.
pub fn resolve(world: &World, word: &str) -> Result<String, String> {
    let local = skills::local_name(word);
    if let Some(o) = world.objects.iter().find(|o| o.id == word || o.id == local) {
        return Ok(o.id.clone());
    }
    let w = word.to_lowercase();
    let ont = Ontology::bundled();
    let hits: Vec<&str> = world
        .objects
        .iter()
        .filter(|o| {
            o.class.as_deref().is_some_and(|c| {
                c.to_lowercase() == w || ont.label(&kb::iri(c), "en").is_some_and(|l| l.to_lowercase() == w)
            })
        })
        .map(|o| o.id.as_str())
        .collect();
    match hits.as_slice() {
        [one] => Ok((*one).to_owned()),
        [] => Err("I do not know where it is".to_owned()),
        many => Err(format!("I do not know which {word} you mean: {}", many.join(" or "))),
    }
}

/// The words an object is known by for trigger matching: its id, its
/// class and the class's superclasses (local names and English labels),
/// lower case.
fn target_words(world: &World, object: Option<&str>) -> Vec<String> {
    let Some(word) = object else {
        return Vec::new();
    };
    let mut out = vec![word.to_lowercase()];
    let ont = Ontology::bundled();
    if let Some(o) = world.objects.iter().find(|o| o.id == word)
        && let Some(c) = &o.class
    {
        for sup in ont.superclasses(&kb::iri(c)) {
            out.push(skills::local_name(sup).to_lowercase());
            if let Some(l) = ont.label(sup, "en") {
                out.push(l.to_lowercase());
            }
        }
    }
    out.sort();
    out.dedup();
    out
}

/// The agent's side of one request: selection, expansion, preconditions,
/// execution with recovery, effects, experiences.
pub fn perform(
    kb: &mut Kb,
    exec: &mut dyn Executor,
    platforms: &PlatformLibrary,
    order: &Order,
    options: &DoOptions,
) -> Result<DoReport, ExecError> {
    let book = SkillBook::from_kb(kb);
    let object = order.object.as_deref().map(|w| resolve(exec.world(), w));
    let action = match (&order.action, &order.verb) {
        (Some(a), _) => a.clone(),
        (None, Some(verb)) => {
            let resolved = object.as_ref().and_then(|o| o.as_ref().ok()).map(String::as_str);
            let words = target_words(exec.world(), resolved.or(order.object.as_deref()));
            match book.select(verb, &words)? {
                Selected::Action(a) => a,
                Selected::Plan(p) => {
                    return Err(ExecError::Request(format!(
                        "{} is a shared plan: run it with its roles (fleetkb agent do --plan)",
                        p.as_str()
                    )));
                }
            }
        }
        (None, None) => return Err(ExecError::Request("a request needs a verb or an action".into())),
    };
    let location = order.location.as_deref().map(|w| resolve(exec.world(), w));
    run_action(kb, exec, platforms, &book, &action, object, location, options)
}

/// Runs one action with resolved (or unresolvable) arguments.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_action(
    kb: &mut Kb,
    exec: &mut dyn Executor,
    platforms: &PlatformLibrary,
    book: &SkillBook,
    action: &NamedNode,
    object: Option<Result<String, String>>,
    location: Option<Result<String, String>>,
    options: &DoOptions,
) -> Result<DoReport, ExecError> {
    let platform = platforms.get(exec.platform())?;
    let calls = book.expand(action, &platform)?;
    let me = ModelId::new(exec.robot()).map_err(|e| ExecError::Request(e.to_string()))?;
    let skill_name = book.name_of(action);
    let mut report = DoReport {
        skill: action.as_str().to_owned(),
        success: false,
        steps: Vec::new(),
        said: String::new(),
        experiences: Vec::new(),
        retrieved: Vec::new(),
        effort: Effort::default(),
    };
    let taxonomy = Taxonomy::bundled();
    let library = Library::from_kb(kb);
    let mut used_grasp = None;
    let mut trajectory: Vec<Vec<f64>> = Vec::new();
    let word_of = |r: &Option<Result<String, String>>, fallback: &str| match r {
        Some(Ok(id)) => id.clone(),
        _ => fallback.to_owned(),
    };
    let object_word = word_of(&object, "it");
    let location_word = word_of(&location, "there");
    for call in &calls {
        perceive(kb, exec.world(), platforms)?;
        let arg = if call.name == "release" { &location } else { &object };
        let target = match arg {
            Some(Ok(id)) => Some(id.clone()),
            Some(Err(why)) => {
                let what = if call.name == "release" {
                    order_word(&location_word, &location)
                } else {
                    order_word(&object_word, &object)
                };
                return finish_failure(kb, exec, &mut report, &skill_name, &call.name, &what, why, used_grasp, options, action);
            }
            None => None,
        };
        // Preconditions in the robot's model.
        if let Some(t) = &target
            && call.name != "release"
            && !kb.exists(&me, &[&format!("<{}> a ?c", exec.world().iri(t))])?
        {
            return finish_failure(kb, exec, &mut report, &skill_name, &call.name, t, "I do not know where it is", used_grasp, options, action);
        }
        if let Some(why) = unmet_preconditions(kb, &me, book, call, exec, target.as_deref())? {
            let what = target.clone().unwrap_or_default();
            return finish_failure(kb, exec, &mut report, &skill_name, &call.name, &what, &why, used_grasp, options, action);
        }
        let grasps: Vec<GraspType> = if call.name == "grasp" {
            let classes = participant_classes(exec.world(), kb, &me, target.as_deref());
            let ranked = library.retrieve(&taxonomy, action.as_str(), &classes);
            if report.retrieved.is_empty() {
                report.retrieved = ranked.iter().take(5).map(|(s, x)| (x.iri.clone(), *s)).collect();
            }
            if options.use_experience {
                Library::grasp_order(&ranked, &GraspType::ALL)
            } else {
                GraspType::ALL.to_vec()
            }
        } else {
            vec![used_grasp.unwrap_or(GraspType::Top)]
        };
        let mut done = false;
        let mut last_reason = String::new();
        for g in grasps {
            let step = StepRequest {
                action: call.name.clone(),
                object: if call.name == "release" { None } else { target.clone() },
                location: if call.name == "release" { target.clone() } else { None },
                grasp: g,
            };
            let result = exec.perform(&step);
            report.effort.add(&result.effort);
            let ok = result.failure.is_none();
            let what = target.clone().unwrap_or_default();
            let said = match &result.failure {
                None => format!("I {} the {what}.", past(&call.name)),
                Some(why) => format!("I cannot {} the {what} because {why}.", call.name),
            };
            report.steps.push(StepReport {
                action: call.name.clone(),
                object: step.object.clone(),
                location: step.location.clone(),
                grasp: (call.name == "grasp").then_some(g),
                ok,
                said: said.clone(),
                effort: result.effort,
            });
            if ok {
                if call.name == "grasp" {
                    used_grasp = Some(g);
                    trajectory = result.trajectory.clone();
                }
                assert_effects(kb, &me, book, call, exec, target.as_deref())?;
                done = true;
                break;
            }
            last_reason = result.failure.unwrap_or_default();
            if options.record && call.name == "grasp" {
                let rec = record(kb, exec, action, Outcome::Failure, Some(g), &result.effort, None, Some(said.clone()), options, target.as_deref());
                report.experiences.push(rec.stage(kb)?.to_string());
            }
        }
        if !done {
            let what = target.clone().unwrap_or_default();
            report.said = if call.name == "grasp" {
                format!("I cannot {} the {what} because {last_reason}. I need a person to help me.", call.name)
            } else {
                format!("I cannot {} the {what} because {last_reason}.", call.name)
            };
            if options.record && call.name != "grasp" {
                let rec = record(kb, exec, action, Outcome::Failure, used_grasp, &report.effort, None, Some(report.said.clone()), options, object.as_ref().and_then(|o| o.as_ref().ok()).map(String::as_str));
                report.experiences.push(rec.stage(kb)?.to_string());
            }
            perceive(kb, exec.world(), platforms)?;
            return Ok(report);
        }
    }
    perceive(kb, exec.world(), platforms)?;
    report.success = true;
    report.said = format!("I did {skill_name}.");
    if options.record {
        let motion = (trajectory.len() >= 2)
            .then(|| Dmp::learn(&motion::sample_path(&trajectory, 50), 1.0, 20).ok())
            .flatten();
        let rec = record(kb, exec, action, Outcome::Success, used_grasp, &report.effort, motion, None, options, object.as_ref().and_then(|o| o.as_ref().ok()).map(String::as_str));
        report.experiences.push(rec.stage(kb)?.to_string());
    }
    Ok(report)
}

fn order_word(word: &str, r: &Option<Result<String, String>>) -> String {
    match r {
        Some(Ok(id)) => id.clone(),
        _ => word.to_owned(),
    }
}

#[allow(clippy::too_many_arguments)]
fn finish_failure(
    kb: &mut Kb,
    exec: &mut dyn Executor,
    report: &mut DoReport,
    _skill: &str,
    action_name: &str,
    what: &str,
    why: &str,
    grasp: Option<GraspType>,
    options: &DoOptions,
    action: &NamedNode,
) -> Result<DoReport, ExecError> {
    report.said = format!("I cannot {action_name} the {what} because {why}.");
    report.steps.push(StepReport {
        action: action_name.to_owned(),
        object: Some(what.to_owned()),
        location: None,
        grasp: None,
        ok: false,
        said: report.said.clone(),
        effort: Effort::default(),
    });
    if options.record && exec.world().objects.iter().any(|o| o.id == what) {
        let rec = record(kb, exec, action, Outcome::Failure, grasp, &report.effort, None, Some(report.said.clone()), options, Some(what));
        report.experiences.push(rec.stage(kb)?.to_string());
    }
    Ok(report.clone())
}

fn past(action: &str) -> String {
    match action {
        "grasp" => "grasped".into(),
        "release" => "put down".into(),
        "reach" => "reached".into(),
        "point" => "pointed at".into(),
        "orient" => "turned to".into(),
        other => format!("did {other} on"),
    }
}

/// The class of an object and of what holds it (isIn / isOn in the
/// robot's model): the parts a situation is compared by.
fn participant_classes(world: &World, kb: &mut Kb, me: &ModelId, object: Option<&str>) -> Vec<String> {
    participants(world, kb, me, object)
        .into_iter()
        .filter_map(|(_, c)| c.map(|c| c.as_str().to_owned()))
        .collect()
}

fn participants(
    world: &World,
    kb: &mut Kb,
    me: &ModelId,
    object: Option<&str>,
) -> Vec<(NamedNode, Option<NamedNode>)> {
    let Some(o) = object else { return Vec::new() };
    let class_of = |id: &str| {
        world
            .objects
            .iter()
            .find(|x| x.id == id)
            .and_then(|x| x.class.as_ref())
            .map(|c| NamedNode::new_unchecked(kb::iri(c)))
    };
    let mut out = vec![(NamedNode::new_unchecked(world.iri(o)), class_of(o))];
    for p in [kb::IS_IN, kb::IS_ON] {
        if let Ok(rows) = kb.find(me, &["?c"], &[&format!("<{}> <{p}> ?c", world.iri(o))], &[]) {
            for row in rows {
                if let Some(Term::NamedNode(c)) = row.get("c") {
                    let id = c.as_str().strip_prefix(&world.base).unwrap_or(c.as_str()).to_owned();
                    let node = NamedNode::new_unchecked(c.as_str());
                    if !out.iter().any(|(n, _)| *n == node) {
                        out.push((node, class_of(&id)));
                    }
                }
            }
        }
    }
    out
}

#[allow(clippy::too_many_arguments)]
fn record(
    kb: &mut Kb,
    exec: &dyn Executor,
    skill: &NamedNode,
    outcome: Outcome,
    grasp: Option<GraspType>,
    effort: &Effort,
    motion: Option<Dmp>,
    reason: Option<String>,
    options: &DoOptions,
    object: Option<&str>,
) -> Record {
    let me = ModelId::new(exec.robot()).ok();
    let parts = match me {
        Some(m) => participants(exec.world(), kb, &m, object),
        None => Vec::new(),
    };
    let relations = parts
        .iter()
        .skip(1)
        .map(|(c, _)| {
            Triple::new(
                parts[0].0.clone(),
                NamedNode::new_unchecked(kb::IS_IN),
                Term::from(c.clone()),
            )
        })
        .collect::<Vec<_>>();
    Record {
        skill: skill.clone(),
        robot: exec.robot().to_owned(),
        platform: exec.platform().to_owned(),
        participants: parts,
        relations: if relations.is_empty() { Vec::new() } else { relations },
        outcome,
        grasp,
        effort: *effort,
        motion,
        reason,
        time: fleetkb_core::time::rfc3339(options.now_secs),
    }
}

/// The statements an action's `kb:precondition` / `kb:effect` literals
/// say, with `?self` the robot, `?x`/`?object` the object and
/// `?y`/`?location` the location.
fn statements(terms: &[Term], world: &World, me: &str, target: Option<&str>) -> Vec<String> {
    terms
        .iter()
        .filter_map(|t| match t {
            Term::Literal(l) => Some(l.value().to_owned()),
            _ => None,
        })
        .map(|s| {
            let mut s = s.replace("?self", &format!("<{}>", world.iri(me)));
            if let Some(t) = target {
                let iri = format!("<{}>", world.iri(t));
                for v in ["?object", "?location", "?x", "?y"] {
                    s = s.replace(v, &iri);
                }
            }
            s
        })
        .collect()
}

fn unmet_preconditions(
    kb: &mut Kb,
    me: &ModelId,
    book: &SkillBook,
    call: &skills::AtomicCall,
    exec: &dyn Executor,
    target: Option<&str>,
) -> Result<Option<String>, ExecError> {
    if call.name == "release" && exec.holding().is_none() {
        return Ok(Some("I am not holding anything".into()));
    }
    let Some(a) = book.actions.get(call.action.as_str()) else {
        return Ok(None);
    };
    for s in statements(&a.preconditions, exec.world(), exec.robot(), target) {
        if !kb.exists(me, &[&s])? {
            return Ok(Some(format!("it is not the case that {s}")));
        }
    }
    Ok(None)
}

fn assert_effects(
    kb: &mut Kb,
    me: &ModelId,
    book: &SkillBook,
    call: &skills::AtomicCall,
    exec: &dyn Executor,
    target: Option<&str>,
) -> Result<(), ExecError> {
    let self_iri = exec.world().iri(exec.robot());
    match (call.name.as_str(), target) {
        ("grasp", Some(t)) => {
            kb.add(me, &[&format!("<{self_iri}> <{}> <{}>", kb::IS_HOLDING, exec.world().iri(t))], Profile::LongTerm)?;
        }
        ("release", _) => {
            kb.remove(me, &[&format!("<{self_iri}> <{}> ?x", kb::IS_HOLDING)])?;
        }
        _ => {}
    }
    if let Some(a) = book.actions.get(call.action.as_str()) {
        let effects = statements(&a.effects, exec.world(), exec.robot(), target);
        let refs: Vec<&str> = effects.iter().map(String::as_str).collect();
        if !refs.is_empty() {
            kb.add(me, &refs, Profile::LongTerm)?;
        }
    }
    Ok(())
}

/// Items staged by a report, as item refs.
pub fn staged_refs(report: &DoReport) -> Vec<ItemRef> {
    report
        .experiences
        .iter()
        .filter_map(|s| {
            let (kind, id) = s.split_once('/')?;
            ItemRef::parse(kind, id).ok()
        })
        .collect()
}
