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
pub mod request;
pub mod sim;
pub mod skills;

pub use experience::{Library, Record, Stored, Taxonomy};
pub use motion::{Dmp, Effort, Phases};
pub use plan::{Attribution, Performer, PlanRun, PlanStatus};
pub use request::{ActRequest, Acted, PendingPlan, Started, Waiting, act, resume, start};
pub use sim::{Executor, GraspType, SimExecutor, StepRequest, StepResult};
pub use skills::{Selected, SkillBook};

use crate::assess::World;
use crate::kb::{Kb, KbError, ModelId, Profile};
use crate::platform::PlatformLibrary;
use fleetkb_core::ids::ItemRef;
use fleetkb_core::items::Outcome;
use fleetkb_core::ontology::Ontology;
use fleetkb_core::vocab::kb;
use oxigraph::model::{NamedNode, Term};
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
    /// Whether a stored motion of a similar success is adapted before
    /// planning (off: plan with the experience's grasp only).
    pub adapt: bool,
}

impl Default for DoOptions {
    fn default() -> Self {
        DoOptions {
            now_secs: 0,
            record: true,
            use_experience: true,
            adapt: true,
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
    /// Whether the motion was adapted from a stored one (not planned).
    pub adapted: bool,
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
    let (assessment, by_model) =
        crate::service::assessed(world, platforms).map_err(ExecError::World)?;
    let mut report = crate::service::WorldReport::default();
    crate::service::perceive_models(kb, &assessment, &by_model, &mut report)
        .map_err(|e| ExecError::World(e.to_string()))?;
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
                c.to_lowercase() == w
                    || ont
                        .label(&kb::iri(c), "en")
                        .is_some_and(|l| l.to_lowercase() == w)
            })
        })
        .map(|o| o.id.as_str())
        .collect();
    match hits.as_slice() {
        [one] => Ok((*one).to_owned()),
        [] => Err("I do not know where it is".to_owned()),
        many => Err(format!(
            "I do not know which {word} you mean: {}",
            many.join(" or ")
        )),
    }
}

/// The words an object is known by for trigger matching: its id, its
/// class and the class's superclasses (local names and English labels),
/// lower case.
pub(crate) fn target_words(world: &World, object: Option<&str>) -> Vec<String> {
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
    let resolved = order
        .object
        .as_deref()
        .and_then(|w| resolve(exec.world(), w).ok());
    let words = target_words(
        exec.world(),
        resolved.as_deref().or(order.object.as_deref()),
    );
    let action = match (&order.action, &order.verb) {
        (Some(a), _) => {
            // A grounded order can name the ontology's action nobody
            // taught steps for (dialogue grounds "put" to kb:put): the
            // taught action its label selects runs instead.
            let platform = platforms.get(exec.platform())?;
            match book.expand(a, &platform) {
                Ok(_) => a.clone(),
                Err(_) => match book.select(&book.name_of(a), &words) {
                    Ok(Selected::Action(b)) if book.expand(&b, &platform).is_ok() => b,
                    _ => a.clone(),
                },
            }
        }
        (None, Some(verb)) => match book.select(verb, &words)? {
            Selected::Action(a) => a,
            Selected::Plan(p) => {
                return Err(ExecError::Request(format!(
                    "{} is a shared plan: run it with PlanRun and its roles, or with the robot doing every step (fleetkb agent do --autonomous)",
                    p.as_str()
                )));
            }
        },
        (None, None) => {
            return Err(ExecError::Request(
                "a request needs a verb or an action".into(),
            ));
        }
    };
    let object = order.object.as_deref().map(|w| Arg::new(exec.world(), w));
    let location = order.location.as_deref().map(|w| Arg::new(exec.world(), w));
    run_action(
        kb, exec, platforms, &book, &action, object, location, options,
    )
}

/// An argument of a request: the words it was given in and the world
/// object they resolve to (or the sentence saying why not).
#[derive(Debug, Clone, PartialEq)]
pub struct Arg {
    /// The words ("toy", "can-1", an IRI's local name).
    pub word: String,
    /// The world id, or why there is none.
    pub resolved: Result<String, String>,
}

impl Arg {
    /// Resolves `word` in `world`.
    pub fn new(world: &World, word: &str) -> Arg {
        Arg {
            word: skills::local_name(word).to_owned(),
            resolved: resolve(world, word),
        }
    }

    fn id(&self) -> Option<&str> {
        self.resolved.as_deref().ok()
    }
}

/// One execution as it goes: where it records and reports.
struct Run<'a> {
    kb: &'a mut Kb,
    exec: &'a mut dyn Executor,
    action: &'a NamedNode,
    options: &'a DoOptions,
    report: DoReport,
}

/// What one experience says beyond the skill and the robot.
struct Attempt<'p> {
    outcome: Outcome,
    grasp: Option<GraspType>,
    effort: Effort,
    motion: Option<Dmp>,
    reason: Option<String>,
    parts: &'p [(NamedNode, Option<NamedNode>)],
}

impl Run<'_> {
    /// Stages an experience of this execution (if recording and it has
    /// participants).
    fn record(&mut self, attempt: Attempt<'_>) -> Result<(), ExecError> {
        if !self.options.record {
            return Ok(());
        }
        let rec = record(&*self.exec, self.action, attempt, self.options);
        if rec.participants.is_empty() {
            return Ok(());
        }
        let item = rec.stage(self.kb)?;
        self.report.experiences.push(item.to_string());
        Ok(())
    }

    /// Ends the execution with a failure said in words.
    fn fail(
        mut self,
        step: &str,
        what: &str,
        why: &str,
        grasp: Option<GraspType>,
        parts: &[(NamedNode, Option<NamedNode>)],
    ) -> Result<DoReport, ExecError> {
        let held = self.exec.holding().map(str::to_owned);
        self.report.said = step_words(step, Some(what), held.as_deref(), Some(why));
        self.report.steps.push(StepReport {
            action: step.to_owned(),
            object: Some(what.to_owned()),
            location: None,
            grasp: None,
            adapted: false,
            ok: false,
            said: self.report.said.clone(),
            effort: Effort::default(),
        });
        let attempt = Attempt {
            outcome: Outcome::Failure,
            grasp,
            effort: self.report.effort,
            motion: None,
            reason: Some(self.report.said.clone()),
            parts,
        };
        self.record(attempt)?;
        Ok(self.report)
    }
}

/// Runs one action with its arguments.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_action(
    kb: &mut Kb,
    exec: &mut dyn Executor,
    platforms: &PlatformLibrary,
    book: &SkillBook,
    action: &NamedNode,
    object: Option<Arg>,
    location: Option<Arg>,
    options: &DoOptions,
) -> Result<DoReport, ExecError> {
    let platform = platforms.get(exec.platform())?;
    let calls = book.expand(action, &platform)?;
    let me = ModelId::new(exec.robot()).map_err(|e| ExecError::Request(e.to_string()))?;
    let skill_name = book.name_of(action);
    let library = Library::from_kb(kb);
    let mut run = Run {
        kb,
        exec,
        action,
        options,
        report: DoReport {
            skill: action.as_str().to_owned(),
            success: false,
            steps: Vec::new(),
            said: String::new(),
            experiences: Vec::new(),
            retrieved: Vec::new(),
            effort: Effort::default(),
        },
    };
    let mut used_grasp = None;
    let mut hand: Vec<Vec<f64>> = Vec::new();
    let ids = |held: Option<&str>| -> Vec<Option<String>> {
        vec![
            object.as_ref().and_then(Arg::id).map(str::to_owned),
            held.map(str::to_owned),
            location.as_ref().and_then(Arg::id).map(str::to_owned),
        ]
    };
    // The situation is the scene before the skill: its participants and
    // what holds them, as the robot's model has them now.
    perceive(run.kb, run.exec.world(), platforms)?;
    let owned = ids(run.exec.holding());
    let named: Vec<Option<&str>> = owned.iter().map(Option::as_deref).collect();
    let parts = participants(run.exec.world(), run.kb, &me, &named);
    let object_id = object.as_ref().and_then(Arg::id).map(str::to_owned);
    let location_id = location.as_ref().and_then(Arg::id).map(str::to_owned);
    let args = (object_id.as_deref(), location_id.as_deref());
    for (k, call) in calls.iter().enumerate() {
        // The composites that start at this step (their preconditions are
        // checked now) and those that end with it (effects after it).
        let mut starting: Vec<&NamedNode> = call
            .within
            .iter()
            .filter(|a| k == 0 || !calls[k - 1].within.contains(a))
            .collect();
        starting.push(&call.action);
        let mut ending: Vec<&NamedNode> = vec![&call.action];
        ending.extend(
            call.within
                .iter()
                .rev()
                .filter(|a| k + 1 == calls.len() || !calls[k + 1].within.contains(a)),
        );
        perceive(run.kb, run.exec.world(), platforms)?;
        let releasing = call.name == "release";
        let arg = if releasing { &location } else { &object };
        let target = match arg {
            Some(Arg {
                word,
                resolved: Err(why),
            }) => return run.fail(&call.name, word, why, used_grasp, &parts),
            Some(Arg {
                resolved: Ok(id), ..
            }) => Some(id.clone()),
            None => None,
        };
        // Preconditions, in the robot's model.
        if let Some(t) = &target
            && !releasing
            && !run
                .kb
                .exists(&me, &[&format!("<{}> a ?c", run.exec.world().iri(t))])?
        {
            return run.fail(
                &call.name,
                t,
                "I do not know where it is",
                used_grasp,
                &parts,
            );
        }
        if let Some(why) =
            unmet_preconditions(run.kb, &me, book, &call.name, &starting, &*run.exec, args)?
        {
            let what = target.clone().unwrap_or_else(|| "it".into());
            return run.fail(&call.name, &what, &why, used_grasp, &parts);
        }
        let mut motions: Vec<(GraspType, Dmp)> = Vec::new();
        let grasps: Vec<GraspType> = if call.name == "grasp" {
            let classes = participant_classes(run.exec.world(), run.kb, &me, target.as_deref());
            let ranked = library.retrieve(action.as_str(), &classes);
            if run.report.retrieved.is_empty() {
                run.report.retrieved = ranked
                    .iter()
                    .take(5)
                    .map(|(s, x)| (x.iri.clone(), *s))
                    .collect();
            }
            if options.use_experience && options.adapt {
                // The motion of the most similar success per grasp type.
                for (_, x) in &ranked {
                    if let (Outcome::Success, Some(g), Some(m)) = (x.outcome, x.grasp, &x.motion)
                        && !motions.iter().any(|(h, _)| *h == g)
                    {
                        motions.push((g, m.clone()));
                    }
                }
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
                object: if releasing { None } else { target.clone() },
                location: if releasing { target.clone() } else { None },
                grasp: g,
                motion: motions
                    .iter()
                    .find(|(h, _)| *h == g)
                    .map(|(_, m)| m.clone()),
            };
            let held = run.exec.holding().map(str::to_owned);
            let result = run.exec.perform(&step);
            run.report.effort.add(&result.effort);
            let ok = result.failure.is_none();
            let said = step_words(
                &call.name,
                target.as_deref(),
                held.as_deref(),
                result.failure.as_deref(),
            );
            run.report.steps.push(StepReport {
                action: call.name.clone(),
                object: step.object.clone(),
                location: step.location.clone(),
                grasp: (call.name == "grasp").then_some(g),
                adapted: result.adapted,
                ok,
                said: said.clone(),
                effort: result.effort,
            });
            if ok {
                if call.name == "grasp" {
                    used_grasp = Some(g);
                    hand = result.hand_path.clone();
                }
                assert_effects(
                    run.kb,
                    &me,
                    book,
                    (&call.name, target.as_deref()),
                    &ending,
                    &*run.exec,
                    args,
                )?;
                done = true;
                break;
            }
            last_reason = result.failure.unwrap_or_default();
            if call.name == "grasp" {
                run.record(Attempt {
                    outcome: Outcome::Failure,
                    grasp: Some(g),
                    effort: result.effort,
                    motion: None,
                    reason: Some(said),
                    parts: &parts,
                })?;
            }
        }
        if !done {
            let held = run.exec.holding().map(str::to_owned);
            let said = step_words(
                &call.name,
                target.as_deref(),
                held.as_deref(),
                Some(&last_reason),
            );
            run.report.said = if call.name == "grasp" {
                // Recovery exhausted: every grasp was tried.
                format!("{said} I need a person to help me.")
            } else {
                run.record(Attempt {
                    outcome: Outcome::Failure,
                    grasp: used_grasp,
                    effort: run.report.effort,
                    motion: None,
                    reason: Some(said.clone()),
                    parts: &parts,
                })?;
                said
            };
            perceive(run.kb, run.exec.world(), platforms)?;
            return Ok(run.report);
        }
    }
    perceive(run.kb, run.exec.world(), platforms)?;
    run.report.success = true;
    run.report.said = format!("I did {skill_name}.");
    // The grasp's motion, body-independent: the hand's path to the
    // approach pose relative to the object.
    let motion = Dmp::learn(&hand, 1.0, 20).ok();
    run.record(Attempt {
        outcome: Outcome::Success,
        grasp: used_grasp,
        effort: run.report.effort,
        motion,
        reason: None,
        parts: &parts,
    })?;
    Ok(run.report)
}

/// What the robot says of a step: "I grasped the can-1.", "I put the
/// can-1 on the tray-1.", "I cannot grasp the toy because ...".
fn step_words(
    action: &str,
    target: Option<&str>,
    held: Option<&str>,
    failure: Option<&str>,
) -> String {
    // "the can-1", or "it" when the step names no object (never "the it").
    let what = target.map_or_else(|| "it".to_owned(), |t| format!("the {t}"));
    let (done, todo) = match (action, held) {
        ("release", Some(h)) => (
            format!("put the {h} on {what}"),
            format!("put the {h} on {what}"),
        ),
        ("release", None) => (
            format!("released it on {what}"),
            format!("put anything on {what}"),
        ),
        ("grasp", _) => (format!("grasped {what}"), format!("grasp {what}")),
        ("reach", _) => (format!("reached {what}"), format!("reach {what}")),
        ("point", _) => (format!("pointed at {what}"), format!("point at {what}")),
        ("orient", _) => (format!("turned to {what}"), format!("turn to {what}")),
        (other, _) => (
            format!("did {other} with {what}"),
            format!("{other} {what}"),
        ),
    };
    match failure {
        None => format!("I {done}."),
        Some(why) => format!("I cannot {todo} because {why}."),
    }
}

/// The classes of an object and of what holds it: the query's parts.
fn participant_classes(
    world: &World,
    kb: &mut Kb,
    me: &ModelId,
    object: Option<&str>,
) -> Vec<String> {
    participants(world, kb, me, &[object])
        .into_iter()
        .filter_map(|(_, c)| c.map(|c| c.as_str().to_owned()))
        .collect()
}

/// The objects `ids` name (in order, once each) and, after them, what
/// the first one is in or on in the robot's model: the parts a situation
/// is compared by.
fn participants(
    world: &World,
    kb: &mut Kb,
    me: &ModelId,
    ids: &[Option<&str>],
) -> Vec<(NamedNode, Option<NamedNode>)> {
    let class_of = |id: &str| {
        world
            .objects
            .iter()
            .find(|x| x.id == id)
            .and_then(|x| x.class.as_ref())
            .map(|c| NamedNode::new_unchecked(kb::iri(c)))
    };
    let mut out: Vec<(NamedNode, Option<NamedNode>)> = Vec::new();
    let push = |out: &mut Vec<(NamedNode, Option<NamedNode>)>, id: &str| {
        let node = NamedNode::new_unchecked(world.iri(id));
        if world.objects.iter().any(|o| o.id == id) && !out.iter().any(|(n, _)| *n == node) {
            out.push((node, class_of(id)));
        }
    };
    for id in ids.iter().flatten() {
        push(&mut out, id);
    }
    let Some(first) = ids.iter().flatten().next() else {
        return out;
    };
    for p in [kb::IS_IN, kb::IS_ON] {
        let pattern = format!("<{}> <{p}> ?c", world.iri(first));
        if let Ok(rows) = kb.find(me, &["?c"], &[&pattern], &[]) {
            for row in rows {
                if let Some(Term::NamedNode(c)) = row.get("c")
                    && let Some(id) = c.as_str().strip_prefix(&world.base)
                {
                    push(&mut out, id);
                }
            }
        }
    }
    out
}

fn record(
    exec: &dyn Executor,
    skill: &NamedNode,
    attempt: Attempt<'_>,
    options: &DoOptions,
) -> Record {
    let parts = attempt.parts.to_vec();
    Record {
        skill: skill.clone(),
        robot: exec.robot().to_owned(),
        platform: exec.platform().to_owned(),
        participants: parts,
        relations: Vec::new(),
        outcome: attempt.outcome,
        grasp: attempt.grasp,
        effort: attempt.effort,
        motion: attempt.motion,
        reason: attempt.reason,
        time: fleetkb_core::time::rfc3339(options.now_secs),
    }
}

/// The statements an action's `kb:precondition` / `kb:effect` literals
/// say, with `?self` the robot, `?object`/`?x` the object and
/// `?location`/`?y` the location.
fn statements(
    terms: &[Term],
    world: &World,
    me: &str,
    (object, location): (Option<&str>, Option<&str>),
) -> Vec<String> {
    terms
        .iter()
        .filter_map(|t| match t {
            Term::Literal(l) => Some(l.value().to_owned()),
            _ => None,
        })
        .map(|s| {
            let mut s = s.replace("?self", &format!("<{}>", world.iri(me)));
            for (value, vars) in [(object, ["?object", "?x"]), (location, ["?location", "?y"])] {
                if let Some(v) = value {
                    for var in vars {
                        s = s.replace(var, &format!("<{}>", world.iri(v)));
                    }
                }
            }
            s
        })
        .collect()
}

/// The first precondition of `actions` (the atomic step and the
/// composites starting with it) that the robot's model does not hold.
fn unmet_preconditions(
    kb: &mut Kb,
    me: &ModelId,
    book: &SkillBook,
    step: &str,
    actions: &[&NamedNode],
    exec: &dyn Executor,
    args: (Option<&str>, Option<&str>),
) -> Result<Option<String>, ExecError> {
    if step == "release" && exec.holding().is_none() {
        return Ok(Some("I am not holding anything".into()));
    }
    for action in actions {
        let Some(a) = book.actions.get(action.as_str()) else {
            continue;
        };
        for s in statements(&a.preconditions, exec.world(), exec.robot(), args) {
            if !kb.exists(me, &[&s])? {
                return Ok(Some(format!("{s} does not hold")));
            }
        }
    }
    Ok(None)
}

/// After a step ran: what a grasp or a release changes in the hand, and
/// the `kb:effect` of `actions` (the step, then the composites ending
/// with it).
fn assert_effects(
    kb: &mut Kb,
    me: &ModelId,
    book: &SkillBook,
    (step, target): (&str, Option<&str>),
    actions: &[&NamedNode],
    exec: &dyn Executor,
    args: (Option<&str>, Option<&str>),
) -> Result<(), ExecError> {
    let self_iri = exec.world().iri(exec.robot());
    match (step, target) {
        ("grasp", Some(t)) => {
            let held = format!(
                "<{self_iri}> <{}> <{}>",
                kb::IS_HOLDING,
                exec.world().iri(t)
            );
            kb.add(me, &[&held], Profile::LongTerm)?;
        }
        ("release", _) => {
            kb.remove(me, &[&format!("<{self_iri}> <{}> ?x", kb::IS_HOLDING)])?;
        }
        _ => {}
    }
    for action in actions {
        if let Some(a) = book.actions.get(action.as_str()) {
            let effects = statements(&a.effects, exec.world(), exec.robot(), args);
            let refs: Vec<&str> = effects.iter().map(String::as_str).collect();
            if !refs.is_empty() {
                kb.add(me, &refs, Profile::LongTerm)?;
            }
        }
    }
    Ok(())
}

/// Every item of `kind` the robot has (staged over synced), once each.
pub(crate) fn items_of(
    kb: &Kb,
    kind: fleetkb_core::ids::ItemKind,
) -> Vec<&fleetkb_core::canonical::CanonicalGraph> {
    let refs: std::collections::BTreeSet<&ItemRef> = kb
        .synced()
        .keys()
        .chain(kb.staged().keys())
        .filter(|i| i.kind == kind)
        .collect();
    refs.into_iter().filter_map(|i| kb.item(i)).collect()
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

#[cfg(test)]
mod tests {
    use super::step_words;

    #[test]
    fn a_step_is_said_with_its_object_or_with_it_never_the_it() {
        for (action, target, held, failure, said) in [
            ("grasp", Some("can-1"), None, None, "I grasped the can-1."),
            (
                "grasp",
                None,
                None,
                Some("nothing is there"),
                "I cannot grasp it because nothing is there.",
            ),
            (
                "release",
                Some("tray-1"),
                Some("can-1"),
                None,
                "I put the can-1 on the tray-1.",
            ),
            ("release", None, None, None, "I released it on it."),
            (
                "wave",
                None,
                None,
                Some("I have no hand"),
                "I cannot wave it because I have no hand.",
            ),
        ] {
            assert_eq!(step_words(action, target, held, failure), said);
        }
    }
}
