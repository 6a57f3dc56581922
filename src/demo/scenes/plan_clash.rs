//! Scene 3 (seed 002, section D; docs/merge.md): panda-1 and tiago-1
//! both extend the shared plan "uncover the toy" from the same base with a
//! different fourth step. The hub merges what it can, records a conflict
//! on the plan, the operator resolves it over HTTP, and both robots
//! converge on the decision.

use super::super::Narrator;
use super::super::narrate::{local, short};
use super::super::robot::DemoRobot;
use super::super::stage::Stage;
use anyhow::Context;
use fleetkb_agent::dialogue::Dialogue;
use fleetkb_agent::kb::{ModelId, Profile};
use fleetkb_agent::sync::held;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::ItemKind;
use fleetkb_core::items::SharedPlan;
use oxigraph::model::Term;

const TOY: &str = include_str!("../data/toy.ttl");
const ID: &str = "uncover-the-toy";

/// Tom tells a robot the shared plan step by step (seed 002, IV-D: "robert
/// grasp box; larry put toy left; robert release box middle"); Robert and
/// Larry are roles, which the robot and a partner take at execution.
const TOLD: [&str; 4] = [
    "Learn a shared plan to uncover the toy.",
    "Robert grasps the box.",
    "Larry puts the toy on the left.",
    "Robert releases the box on middle.",
];

pub fn play(stage: &mut Stage, n: &mut Narrator) -> anyhow::Result<()> {
    n.scene(
        3,
        "panda-1 and tiago-1 extend the same shared plan differently",
        "seed 002, IV-D: uncover the toy; three-way merge and conflicts",
    )?;
    let icub = stage.robot("icub-1")?;
    // icub-1 knows "put" from panda-1 (scene 1) once it has synced.
    icub.sync()?;
    tell_plan(icub, n, "icub-1", None)?;
    let plan = icub
        .item(ItemKind::Plans, ID)?
        .context("icub-1's dialogue staged the plan")?;
    let learned = icub.sync()?;
    n.say(
        "icub-1",
        format!(
            "pushed plans/{ID}: {} ({})",
            steps(&plan)?,
            short(&learned.head)
        ),
    )?;
    for id in ["panda-1", "tiago-1"] {
        let base = stage.robot(id)?.sync()?;
        n.say(
            id,
            format!("sync: pulled the plan at {}", short(&base.head)),
        )?;
    }

    // From that base each robot is told the plan again, with a fourth step.
    tell_plan(
        stage.robot("panda-1")?,
        n,
        "panda-1",
        Some("Larry takes the toy."),
    )?;
    tell_plan(
        stage.robot("tiago-1")?,
        n,
        "tiago-1",
        Some("Robert takes the toy."),
    )?;
    stage
        .robot("tiago-1")?
        .stage(ItemKind::Objects, "toy", TOY)?;
    n.say(
        "tiago-1",
        "offline from the same base; it also measured the toy (objects/toy)",
    )?;

    let first = stage.robot("panda-1")?.sync()?;
    n.say(
        "panda-1",
        format!(
            "sync first: pushed {} item, fleet at {}",
            first.pushed,
            short(&first.head)
        ),
    )?;
    n.check(first.conflicts.is_empty(), "panda-1's push applies cleanly")?;
    let second = stage.robot("tiago-1")?.sync()?;
    n.say(
        "tiago-1",
        format!(
            "sync second: pushed {} items from the old base; the hub merged them three-way at {}",
            second.pushed,
            short(&second.head)
        ),
    )?;
    n.check(
        second.conflicts.len() == 1,
        "the hub records one conflict, on the plan",
    )?;
    let toy_on_main = stage
        .robot("tiago-1")?
        .hub()
        .item(&item(ItemKind::Objects, "toy")?)?;
    n.check(
        toy_on_main.is_some(),
        "tiago-1's non-conflicting change (objects/toy) is on main all the same",
    )?;
    let holding = held(&stage.robot("tiago-1")?.kb)?;
    n.say(
        "tiago-1",
        format!(
            "keeps its own version of plans/{ID} while conflict {} is open ({} item held)",
            second.conflicts[0],
            holding.len()
        ),
    )?;

    let operator = stage.client("operator")?;
    let open = operator.conflicts("open")?;
    let record = open.first().context("the conflict is listed")?;
    n.say(
        "operator",
        format!(
            "GET /fleets/demo/conflicts?state=open: conflict {} on {}/{} (pushed by {})",
            record.id, record.kind, record.item, record.robot
        ),
    )?;
    for reason in &record.reasons {
        n.say("", format!("  {}: {}", reason.code, reason.message))?;
    }
    n.check(
        record.id == second.conflicts[0] && !record.reasons.is_empty(),
        "the conflict names the plan and says why",
    )?;
    let decision = serde_json::json!({
        "take": "theirs",
        "message": "robert takes the toy: larry keeps both hands free"
    });
    let resolved = operator.resolve(&record.id, &decision)?;
    n.say(
        "operator",
        format!(
            "POST .../conflicts/{}/resolve {{\"take\": \"theirs\"}}: tiago-1's version, commit {}",
            record.id,
            short(&resolved.commit)
        ),
    )?;
    let again = operator.resolve(&record.id, &decision);
    n.check(
        matches!(
            &again,
            Err(fleetkb_agent::sync::SyncError::Hub { status: 409, .. })
        ),
        "resolving it a second time is refused with 409",
    )?;

    let mut versions = Vec::new();
    for id in ["panda-1", "tiago-1"] {
        let robot = stage.robot(id)?;
        let s = robot.sync()?;
        n.say(
            id,
            format!(
                "sync: at {}, {} open conflicts",
                short(&s.head),
                s.conflicts.len()
            ),
        )?;
        versions.push(robot.item(ItemKind::Plans, ID)?);
    }
    let on_main = operator.item(&item(ItemKind::Plans, ID)?)?;
    n.check(
        on_main.is_some() && versions.iter().all(|v| *v == on_main),
        "panda-1, tiago-1 and main hold the same plan",
    )?;
    let decided = on_main.context("the plan is on main")?;
    n.say("panda-1", format!("now plans: {}", steps(&decided)?))?;
    let plan = SharedPlan::from_graph(&decided).context("the plan reads as a shared plan")?;
    let fourth = plan.steps.iter().find(|s| s.order == 4);
    n.check(
        fourth.is_some_and(|s| {
            local(s.invokes.as_str()) == "take"
                && role_or_local(&plan, s.performed_by.as_str()) == "robert"
        }),
        "step 4 is the operator's choice (robert takes the toy)",
    )
}

/// Tom tells `robot` the plan, then `fourth` as a fourth step if given; the
/// robot's lines are what its dialogue answered, and the plan it stages
/// is credited to it.
fn tell_plan(
    robot: &mut DemoRobot,
    n: &mut Narrator,
    id: &str,
    fourth: Option<&str>,
) -> anyhow::Result<()> {
    let tom = ModelId::new("tom")?;
    robot.kb.add(
        &tom,
        &["<tom> a kb:Human", "<toy> a kb:Toy", "<box> a kb:Box"],
        Profile::LongTerm,
    )?;
    let mut dialogue = Dialogue::new();
    let lines = TOLD
        .iter()
        .copied()
        .chain(fourth)
        .chain(["It is finished."]);
    for line in lines {
        n.say("Tom", line)?;
        let reply = dialogue.say(&mut robot.kb, "tom", line, "en")?;
        for said in &reply.lines {
            n.say(id, said)?;
        }
    }
    Ok(())
}

/// A plan's steps as the seed writes them, `agent action {arguments}` in
/// step order, read through the typed plan (arguments are a set in RDF).
fn steps(graph: &CanonicalGraph) -> anyhow::Result<String> {
    let plan = SharedPlan::from_graph(graph).context("the plan reads as a shared plan")?;
    let mut steps = plan.steps.clone();
    steps.sort_by_key(|s| s.order);
    let words: Vec<String> = steps
        .iter()
        .map(|s| {
            let arguments: Vec<String> = s
                .arguments
                .iter()
                .map(|a| match a {
                    Term::NamedNode(iri) => role_or_local(&plan, iri.as_str()),
                    other => other.to_string(),
                })
                .collect();
            format!(
                "{} {} {{{}}}",
                role_or_local(&plan, s.performed_by.as_str()),
                local(s.invokes.as_str()),
                arguments.join(", ")
            )
        })
        .collect();
    Ok(words.join("; "))
}

/// A role's name when the IRI is one of the plan's roles, else its local name.
fn role_or_local(plan: &SharedPlan, iri: &str) -> String {
    plan.roles
        .iter()
        .find(|r| r.iri.as_str() == iri)
        .map_or_else(|| local(iri).to_owned(), |r| r.name.clone())
}

fn item(kind: ItemKind, id: &str) -> anyhow::Result<fleetkb_core::ids::ItemRef> {
    Ok(fleetkb_core::ids::ItemRef::new(
        kind,
        fleetkb_core::ids::ItemId::new(id)?,
    ))
}
