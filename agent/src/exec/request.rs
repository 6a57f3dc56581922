//! Requests as `fleetkb agent do` and the service's `POST /do` take them
//! (SPEC section 11, docs/reference/execution.md): an action or a shared
//! plan run by the simulated executor in a world snapshot. A plan with
//! people's steps stops at the first one nobody has answered for and is
//! handed back as a [`PendingPlan`]; [`resume`] closes that step with the
//! person's "done" (seed 000 Algorithm 3) and goes on, in the world as it
//! is then (the person changed it).

use super::{
    Attribution, DoOptions, DoReport, ExecError, Executor, Order, PlanRun, PlanStatus, Selected,
    SimExecutor, SkillBook, perform, resolve, target_words,
};
use crate::assess::World;
use crate::kb::Kb;
use crate::platform::PlatformLibrary;
use oxigraph::model::NamedNode;
use serde::Serialize;
use std::collections::BTreeMap;

/// A request as `fleetkb agent do` and `POST /do` take it.
#[derive(Debug, Clone, PartialEq, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActRequest {
    /// The verb (words), or
    #[serde(default)]
    pub verb: Option<String>,
    /// the action or plan IRI (a grounded order).
    #[serde(default)]
    pub action: Option<String>,
    /// What it acts on: a world id, an IRI or a class word.
    #[serde(default)]
    pub object: Option<String>,
    /// Where: a world id, an IRI or a class word.
    #[serde(default)]
    pub location: Option<String>,
    /// Run a selected shared plan with the robot doing every step.
    #[serde(default)]
    pub autonomous: bool,
    /// Stage no experiences.
    #[serde(default)]
    pub no_record: bool,
    /// A shared plan's roles bound to agents (role name to agent id; the
    /// robot's own id binds a role to the robot, any other id to a person).
    #[serde(default)]
    pub roles: BTreeMap<String, String>,
    /// Attribute a shared plan's steps balanced between the robot and this
    /// person (seed 000 Algorithm 2), instead of by its roles.
    #[serde(default)]
    pub balanced_with: Option<String>,
    /// Steps (`kb:order`) the people answer "done" for in advance: when
    /// the plan reaches one, it is closed and the plan goes on.
    #[serde(default)]
    pub done: Vec<i64>,
}

/// The person's step a plan waits for.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Waiting {
    /// Who is to do it.
    pub person: String,
    /// The step's `kb:order`.
    pub step: i64,
    /// What the robot says to them.
    pub said: String,
}

/// What [`act`] did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Acted {
    /// Whether everything asked ran (false while a plan waits).
    pub success: bool,
    /// The robot's last words.
    pub said: String,
    /// One report per action run (one, or a plan's robot steps).
    pub reports: Vec<DoReport>,
    /// The experiences staged, every report's.
    pub experiences: Vec<String>,
    /// The world after execution (world JSON).
    pub world: serde_json::Value,
    /// The person's step a shared plan waits for, if it does.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waiting: Option<Waiting>,
    /// The service's name for the waiting run (`POST /do/{run}/done`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub run: Option<String>,
}

/// A shared plan waiting for a person: what [`resume`] goes on from.
#[derive(Debug, Clone)]
pub struct PendingPlan {
    /// The plan's navigation state.
    pub run: PlanRun,
    /// What the robot's hand holds.
    pub holding: Option<String>,
    /// Whether experiences are staged.
    pub record: bool,
}

/// What [`start`] and [`resume`] give: the answer, and the plan to go on
/// with when it waits for a person.
#[derive(Debug)]
pub struct Started {
    /// What was done.
    pub acted: Acted,
    /// The plan, when it waits for a person's "done".
    pub pending: Option<PendingPlan>,
}

/// Runs a request for the robot of `kb` in `world` with the simulated
/// executor: the one function behind `fleetkb agent do` and `POST /do`.
/// A plan that waits for a person is reported (`waiting`), not continued.
pub fn act(
    kb: &mut Kb,
    world: World,
    platforms: &PlatformLibrary,
    request: &ActRequest,
    now_secs: i64,
) -> Result<Acted, ExecError> {
    start(kb, world, platforms, request, now_secs).map(|s| s.acted)
}

/// [`act`], keeping a plan that waits for a person so it can be resumed.
pub fn start(
    kb: &mut Kb,
    world: World,
    platforms: &PlatformLibrary,
    request: &ActRequest,
    now_secs: i64,
) -> Result<Started, ExecError> {
    let robot = kb.me().to_string();
    let mut sim =
        SimExecutor::new(world, platforms, &robot).map_err(|e| ExecError::World(e.to_string()))?;
    let options = DoOptions {
        now_secs,
        record: !request.no_record,
        use_experience: true,
        adapt: true,
    };
    let action = match &request.action {
        Some(a) => {
            Some(NamedNode::new(a).map_err(|e| ExecError::Request(format!("action `{a}`: {e}")))?)
        }
        None => None,
    };
    if action.is_none() && request.verb.is_none() {
        return Err(ExecError::Request(
            "a request needs a verb or an action".into(),
        ));
    }
    let order = Order {
        verb: request.verb.clone(),
        action: action.clone(),
        object: request.object.clone(),
        location: request.location.clone(),
    };
    let book = SkillBook::from_kb(kb);
    let plan = match (&action, &request.verb) {
        (Some(a), _) => book.plans.get(a.as_str()).cloned(),
        (None, Some(verb)) => {
            let resolved = order
                .object
                .as_deref()
                .and_then(|w| resolve(sim.world(), w).ok());
            let words = target_words(sim.world(), resolved.as_deref().or(order.object.as_deref()));
            match book.select(verb, &words)? {
                Selected::Plan(p) => book.plans.get(p.as_str()).cloned(),
                Selected::Action(_) => None,
            }
        }
        (None, None) => None,
    };
    let Some(plan) = plan else {
        let report = perform(kb, &mut sim, platforms, &order, &options)?;
        let acted = Acted {
            success: report.success,
            said: report.said.clone(),
            experiences: report.experiences.clone(),
            reports: vec![report],
            world: sim.into_world().to_json(),
            waiting: None,
            run: None,
        };
        return Ok(Started {
            acted,
            pending: None,
        });
    };
    let (attribution, person) = match (&request.balanced_with, request.autonomous) {
        (_, true) => (Attribution::Autonomous, String::new()),
        (Some(p), false) => (Attribution::Balanced, p.clone()),
        (None, false) if request.roles.is_empty() => {
            return Err(ExecError::Request(format!(
                "{} is a shared plan: bind its roles ({}) to agents, share it balanced with a person, or ask for it autonomous (the robot does every step)",
                plan.iri.as_str(),
                plan.roles
                    .iter()
                    .map(|r| r.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        (None, false) => (Attribution::Roles, String::new()),
    };
    let run = PlanRun::new(plan, &request.roles, &robot, &person, attribution)?;
    let pending = PendingPlan {
        run,
        holding: None,
        record: !request.no_record,
    };
    drive(kb, sim, platforms, pending, &request.done, now_secs)
}

/// Goes on with a plan that waits for `person`: their "done" closes the
/// step they were asked for, then the robot's steps run in `world` (the
/// world after the person's step) until the next person's step (closed
/// at once when it is in `done`) or the end.
pub fn resume(
    kb: &mut Kb,
    world: World,
    platforms: &PlatformLibrary,
    mut pending: PendingPlan,
    person: &str,
    done: &[i64],
    now_secs: i64,
) -> Result<Started, ExecError> {
    pending.run.done_by(person)?;
    let robot = kb.me().to_string();
    let mut sim =
        SimExecutor::new(world, platforms, &robot).map_err(|e| ExecError::World(e.to_string()))?;
    sim.set_holding(pending.holding.take());
    drive(kb, sim, platforms, pending, done, now_secs)
}

/// Advances a plan, closing at once the people's steps in `done`.
fn drive(
    kb: &mut Kb,
    mut sim: SimExecutor<'_>,
    platforms: &PlatformLibrary,
    mut pending: PendingPlan,
    done: &[i64],
    now_secs: i64,
) -> Result<Started, ExecError> {
    let options = DoOptions {
        now_secs,
        record: pending.record,
        use_experience: true,
        adapt: true,
    };
    let before = pending.run.reports.len();
    let status = loop {
        match pending.run.advance(kb, &mut sim, platforms, &options)? {
            PlanStatus::WaitingFor { person, step, .. } if done.contains(&step) => {
                pending.run.done_by(&person)?;
            }
            other => break other,
        }
    };
    let reports: Vec<DoReport> = pending.run.reports[before..].to_vec();
    let experiences = reports.iter().flat_map(|r| r.experiences.clone()).collect();
    let (success, said, waiting) = match status {
        PlanStatus::Finished => (true, "I did the plan.".to_owned(), None),
        PlanStatus::Failed { said, .. } => (false, said, None),
        PlanStatus::WaitingFor { person, step, said } => {
            (false, said.clone(), Some(Waiting { person, step, said }))
        }
    };
    pending.holding = sim.holding().map(str::to_owned);
    let acted = Acted {
        success,
        said,
        reports,
        experiences,
        world: sim.into_world().to_json(),
        waiting: waiting.clone(),
        run: None,
    };
    Ok(Started {
        acted,
        pending: waiting.map(|_| pending),
    })
}
