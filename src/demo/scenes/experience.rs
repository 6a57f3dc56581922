//! Scene 4 (seed 004, SkillMaN): tiago-1 is asked to pick can-1 from a
//! drawer and executes it (the simulated executor on its URDF): the side
//! grasp fails on the drawer's wall, the top grasp works; the two
//! situations it recorded are pushed. panda-1, another body, asks the
//! fleet which grasp worked, then pulls and picks a can from a drawer of
//! its own: it tries the top grasp first.

use super::super::Narrator;
use super::super::narrate::{local, short};
use super::super::stage::Stage;
use super::{PREFIXES, get};
use anyhow::Context;
use fleetkb_agent::assess::World;
use fleetkb_agent::exec::{self, DoOptions, GraspType, Order, SimExecutor};
use fleetkb_core::ids::ItemKind;

const TAKE: &str = include_str!("../data/take.ttl");
const STOREROOM: &str = include_str!("../data/storeroom_tiago.json");
const KITCHEN: &str = include_str!("../data/kitchen_panda.json");

fn now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}

pub fn play(stage: &mut Stage, n: &mut Narrator) -> anyhow::Result<()> {
    n.scene(
        4,
        "tiago-1 learns how to pick a can from a drawer; panda-1 reuses it",
        "seed 004: situations <skill, objects, outcome>, geometric experience (top vs side grasp)",
    )?;
    let options = DoOptions {
        now_secs: now(),
        ..DoOptions::default()
    };
    let tiago = stage.robot("tiago-1")?;
    tiago.stage(ItemKind::Actions, "take", TAKE)?;
    let world = World::from_json(STOREROOM).context("the storeroom world")?;
    let (tiago, platforms) = stage.robot_with_platforms("tiago-1")?;
    let mut sim = SimExecutor::new(world, platforms, "tiago-1")?;
    n.say("tom", "tiago-1, pick can-1 (it is in drawer-1).")?;
    let done = exec::perform(
        &mut tiago.kb,
        &mut sim,
        platforms,
        &Order::words("pick", Some("can-1"), None),
        &options,
    )?;
    for s in &done.steps {
        n.say(
            "tiago-1",
            format!(
                "{} ({} collision checks, {} IK solves)",
                s.said, s.effort.collision_checks, s.effort.ik_solves
            ),
        )?;
    }
    let tries: Vec<(Option<GraspType>, bool)> =
        done.steps.iter().map(|s| (s.grasp, s.ok)).collect();
    n.check(
        tries == [(Some(GraspType::Side), false), (Some(GraspType::Top), true)],
        "in simulation the side grasp hits the drawer and the top grasp takes the can",
    )?;
    n.say(
        "tiago-1",
        format!("recorded {}", done.experiences.join(", ")),
    )?;
    let tiago = stage.robot("tiago-1")?;
    let pushed = tiago.sync()?;
    n.say(
        "tiago-1",
        format!(
            "sync: pushed {} items (the take action and the experiences), fleet at {}",
            pushed.pushed,
            short(&pushed.head)
        ),
    )?;
    n.check(
        pushed.pushed == 3 && pushed.conflicts.is_empty(),
        "the action and both experiences are on main",
    )?;

    // The skill is named by what people call it: "pick" is a synonym of
    // the fleet's take; Can and Drawer are classes of the ontology.
    let query = format!(
        "{PREFIXES}SELECT DISTINCT ?situation ?robot ?grasp ?outcome WHERE {{
  ?skill kb:synonym \"pick\" .
  ?situation a kb:Situation ; kb:skill ?skill ; kb:performedBy ?robot ;
      kb:graspType ?grasp ; kb:outcome ?outcome ; kb:participant ?can , ?drawer .
  ?can a kb:Can . ?drawer a kb:Drawer .
}} ORDER BY ?situation"
    );
    let panda = stage.robot("panda-1")?;
    n.say("panda-1", "is asked to pick a can from a drawer, a skill it never did; it asks the fleet for experiences with skill \"pick\":")?;
    let rows = panda.hub().select(&query)?;
    for r in &rows {
        n.say(
            "hub",
            format!(
                "{}: {} used a {} -> {}",
                local(get(r, "situation")),
                local(get(r, "robot")),
                local(get(r, "grasp")),
                local(get(r, "outcome"))
            ),
        )?;
    }
    n.check(
        rows.len() == 2,
        "the fleet holds two experiences of that skill",
    )?;
    let worked: Vec<&str> = rows
        .iter()
        .filter(|r| local(get(r, "outcome")) == "Success")
        .map(|r| local(get(r, "grasp")))
        .collect();
    n.check(
        worked == ["topGrasp"],
        "the grasp that worked is the top grasp",
    )?;

    // panda-1 pulls the experiences and acts in its own kitchen.
    let panda = stage.robot("panda-1")?;
    panda.sync()?;
    let world = World::from_json(KITCHEN).context("the kitchen world")?;
    let (panda, platforms) = stage.robot_with_platforms("panda-1")?;
    let mut sim = SimExecutor::new(world, platforms, "panda-1")?;
    let reused = exec::perform(
        &mut panda.kb,
        &mut sim,
        platforms,
        &Order::words("pick", Some("can-2"), None),
        &options,
    )?;
    drop(sim);
    panda.sync()?;
    n.say(
        "panda-1",
        format!(
            "retrieves {} similar situations (Wu-Palmer, parts matched); {}",
            reused.retrieved.len(),
            reused
                .steps
                .iter()
                .map(|s| s.said.as_str())
                .collect::<Vec<_>>()
                .join(" ")
        ),
    )?;
    let first = reused.steps.first().map(|s| (s.grasp, s.ok));
    n.check(
        first == Some((Some(GraspType::Top), true)),
        "panda-1's first try is the fleet's top grasp, and it works",
    )
}
