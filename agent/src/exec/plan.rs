//! Shared plans (SPEC section 11, seed 000 Algorithms 2 and 3, seed 002
//! section D): the plan's roles bound to agents, its step graph built from
//! `kb:dependsOn`, each step attributed to the robot or a person (as the
//! roles say, autonomously, or balanced), and the navigation that runs the
//! robot's steps and waits for a person's "done" to close theirs. Role
//! reversal swaps the bindings of two roles.

use super::{Arg, DoOptions, DoReport, ExecError, Executor, SkillBook, run_action};
use crate::assess::World;
use crate::kb::Kb;
use crate::platform::PlatformLibrary;
use fleetkb_core::items::{PlanStep, SharedPlan};
use fleetkb_core::ontology::Ontology;
use fleetkb_core::vocab::kb;
use oxigraph::model::Term;
use serde::Serialize;
use std::collections::BTreeMap;

/// Who does a step.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum Performer {
    /// The robot running the plan.
    Robot,
    /// A person, by id.
    Person(String),
}

/// How steps are attributed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Attribution {
    /// By the step's role and the role bindings.
    Roles,
    /// The robot does every step.
    Autonomous,
    /// Alternating along the step graph's order, the person first (seed
    /// 000 Algorithm 2: `working_agent := Human`, switched at each step),
    /// so robot and person get as many steps (the person one more when odd).
    Balanced,
}

/// Where a plan stands.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum PlanStatus {
    /// A person's step is current: the robot waits for their "done".
    WaitingFor {
        /// The person.
        person: String,
        /// The step's order.
        step: i64,
        /// What the robot says ("Your turn, tom: put toy left.").
        said: String,
    },
    /// A robot step failed; the plan stops there.
    Failed {
        /// The step's order.
        step: i64,
        /// The robot's words.
        said: String,
    },
    /// Every step is done.
    Finished,
}

/// A plan being run.
#[derive(Debug, Clone)]
pub struct PlanRun {
    /// The plan.
    pub plan: SharedPlan,
    /// Step indices (into `plan.steps`) in a topological order of
    /// `kb:dependsOn`, ties by `kb:order`.
    pub order: Vec<usize>,
    /// Who does each step (by index into `plan.steps`).
    pub performers: Vec<Performer>,
    /// Which steps are done.
    pub done: Vec<bool>,
    /// The robot's reports of its steps.
    pub reports: Vec<DoReport>,
}

/// Swaps the agents of two roles (seed 002: role reversal).
pub fn reverse_roles(
    bindings: &BTreeMap<String, String>,
    a: &str,
    b: &str,
) -> BTreeMap<String, String> {
    let mut out = bindings.clone();
    if let (Some(x), Some(y)) = (bindings.get(a), bindings.get(b)) {
        out.insert(a.to_owned(), y.clone());
        out.insert(b.to_owned(), x.clone());
    }
    out
}

impl PlanRun {
    /// Builds the step graph and attributes the steps. `bindings` maps role
    /// names to agent ids; `robot` is this robot's id (a role bound to it
    /// is the robot's). Every role must be bound for [`Attribution::Roles`].
    pub fn new(
        plan: SharedPlan,
        bindings: &BTreeMap<String, String>,
        robot: &str,
        person: &str,
        attribution: Attribution,
    ) -> Result<PlanRun, ExecError> {
        let err = |problem: String| ExecError::Plan {
            plan: plan.iri.as_str().to_owned(),
            problem,
        };
        let index: BTreeMap<&str, usize> = plan
            .steps
            .iter()
            .enumerate()
            .map(|(i, s)| (s.iri.as_str(), i))
            .collect();
        let n = plan.steps.len();
        let mut deps: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (i, s) in plan.steps.iter().enumerate() {
            for d in &s.depends_on {
                let j = *index.get(d.as_str()).ok_or_else(|| {
                    err(format!(
                        "step {} depends on {}, which is not one of its steps",
                        s.order, d
                    ))
                })?;
                deps[i].push(j);
            }
        }
        // Kahn's algorithm, ready steps by kb:order.
        let mut order = Vec::with_capacity(n);
        let mut placed = vec![false; n];
        while order.len() < n {
            let next = (0..n)
                .filter(|&i| !placed[i] && deps[i].iter().all(|&d| placed[d]))
                .min_by_key(|&i| (plan.steps[i].order, i));
            let Some(i) = next else {
                return Err(err("its kb:dependsOn steps form a cycle".into()));
            };
            placed[i] = true;
            order.push(i);
        }
        let role_name: BTreeMap<&str, &str> = plan
            .roles
            .iter()
            .map(|r| (r.iri.as_str(), r.name.as_str()))
            .collect();
        let mut performers = vec![Performer::Robot; n];
        for (k, &i) in order.iter().enumerate() {
            performers[i] = match attribution {
                Attribution::Autonomous => Performer::Robot,
                Attribution::Balanced => {
                    if k % 2 == 0 {
                        Performer::Person(person.to_owned())
                    } else {
                        Performer::Robot
                    }
                }
                Attribution::Roles => {
                    let step = &plan.steps[i];
                    let name = role_name
                        .get(step.performed_by.as_str())
                        .copied()
                        .unwrap_or("");
                    match bindings.get(name) {
                        Some(agent) if agent == robot => Performer::Robot,
                        Some(agent) => Performer::Person(agent.clone()),
                        None => {
                            return Err(err(format!(
                                "role `{name}` of step {} is bound to nobody",
                                step.order
                            )));
                        }
                    }
                }
            };
        }
        Ok(PlanRun {
            plan,
            order,
            performers,
            done: vec![false; n],
            reports: Vec::new(),
        })
    }

    /// The current step (Algorithm 3): the first step in order not done.
    pub fn current(&self) -> Option<usize> {
        self.order.iter().copied().find(|&i| !self.done[i])
    }

    /// A person says "done": closes their current step. Refused (nothing
    /// changes) when the current step is not theirs.
    pub fn done_by(&mut self, person: &str) -> Result<(), ExecError> {
        match self.current() {
            Some(i) if self.performers[i] == Performer::Person(person.to_owned()) => {
                self.done[i] = true;
                Ok(())
            }
            Some(i) => Err(ExecError::Request(format!(
                "it is not {person}'s turn: step {} is {}",
                self.plan.steps[i].order,
                match &self.performers[i] {
                    Performer::Robot => "mine".to_owned(),
                    Performer::Person(p) => format!("{p}'s"),
                }
            ))),
            None => Err(ExecError::Request("the plan is finished".into())),
        }
    }

    /// Runs the robot's steps until a person's step or the end.
    pub fn advance(
        &mut self,
        kb: &mut Kb,
        exec: &mut dyn Executor,
        platforms: &PlatformLibrary,
        options: &DoOptions,
    ) -> Result<PlanStatus, ExecError> {
        let book = SkillBook::from_kb(kb);
        while let Some(i) = self.current() {
            let step = self.plan.steps[i].clone();
            let words = step_words(&book, &step, exec.world());
            match &self.performers[i] {
                Performer::Person(p) => {
                    return Ok(PlanStatus::WaitingFor {
                        person: p.clone(),
                        step: step.order,
                        said: format!("Your turn, {p}: {words}. Tell me when you are done."),
                    });
                }
                Performer::Robot => {
                    let args = arguments(exec.world(), &step);
                    let (object, location) = object_and_location(exec.world(), args);
                    let report = run_action(
                        kb,
                        exec,
                        platforms,
                        &book,
                        &step.invokes,
                        object,
                        location,
                        options,
                    )?;
                    let ok = report.success;
                    let said = report.said.clone();
                    self.reports.push(report);
                    if !ok {
                        return Ok(PlanStatus::Failed {
                            step: step.order,
                            said,
                        });
                    }
                    self.done[i] = true;
                }
            }
        }
        Ok(PlanStatus::Finished)
    }
}

/// "put toy left": the action's name, then the object and the place.
fn step_words(book: &SkillBook, step: &PlanStep, world: &World) -> String {
    let (object, location) = object_and_location(world, arguments(world, step));
    let mut out = vec![book.name_of(&step.invokes)];
    out.extend(object.into_iter().chain(location).map(|a| a.word));
    out.join(" ")
}

/// A step's arguments as request arguments.
fn arguments(world: &World, step: &PlanStep) -> Vec<Option<Arg>> {
    step.arguments
        .iter()
        .map(|a| match a {
            Term::NamedNode(n) => Some(Arg::new(world, n.as_str())),
            Term::Literal(l) => Some(Arg::new(world, l.value())),
            _ => None,
        })
        .collect()
}

/// Which of a step's arguments is acted on and which is the place.
/// `kb:argument` is a set (RDF keeps no order), so with two arguments the
/// place is the one whose class is a support or a location
/// (`kb:PhysicalSupport`, `kb:Location`), else a container, when exactly
/// one of them is; otherwise they are taken as written.
fn object_and_location(world: &World, mut args: Vec<Option<Arg>>) -> (Option<Arg>, Option<Arg>) {
    let ont = Ontology::bundled();
    let is = |a: &Option<Arg>, classes: &[&str]| {
        let Some(id) = a.as_ref().and_then(|a| a.resolved.as_ref().ok()) else {
            return false;
        };
        world
            .objects
            .iter()
            .find(|o| &o.id == id)
            .and_then(|o| o.class.as_ref())
            .is_some_and(|c| {
                classes
                    .iter()
                    .any(|k| ont.is_subclass_of(&kb::iri(c), &kb::iri(k)))
            })
    };
    if args.len() == 2 {
        for classes in [&["PhysicalSupport", "Location"][..], &["Container"][..]] {
            let (a, b) = (is(&args[0], classes), is(&args[1], classes));
            if a && !b {
                args.swap(0, 1);
                break;
            }
            if b && !a {
                break;
            }
        }
    }
    let mut it = args.into_iter();
    (it.next().flatten(), it.next().flatten())
}
