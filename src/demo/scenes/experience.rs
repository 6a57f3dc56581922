//! Scene 4 (seed 004, SkillMaN): tiago-1 records two situations of
//! picking a can from a drawer, a side grasp that failed and a top grasp
//! that worked; panda-1 asks the fleet which grasp to use for that skill.

use super::super::Narrator;
use super::super::narrate::{local, short};
use super::super::stage::Stage;
use super::{PREFIXES, get};
use fleetkb_core::ids::ItemKind;

const SIDE: &str = include_str!("../data/pick-can-side.ttl");
const TOP: &str = include_str!("../data/pick-can-top.ttl");

pub fn play(stage: &mut Stage, n: &mut Narrator) -> anyhow::Result<()> {
    n.scene(
        4,
        "tiago-1 learns how to pick a can from a drawer; panda-1 reuses it",
        "seed 004: situations <skill, objects, outcome>, geometric experience (top vs side grasp)",
    )?;
    let tiago = stage.robot("tiago-1")?;
    tiago.stage(ItemKind::Experiences, "pick-can-from-drawer-1", SIDE)?;
    n.say("tiago-1", "tries to take can-1 from drawer-1 with a side grasp: the drawer's front wall blocks the fingers (Failure)")?;
    tiago.stage(ItemKind::Experiences, "pick-can-from-drawer-2", TOP)?;
    n.say(
        "tiago-1",
        "tries again with a top grasp: the can comes out (Success)",
    )?;
    let pushed = tiago.sync()?;
    n.say(
        "tiago-1",
        format!(
            "sync: pushed {} experiences, fleet at {}",
            pushed.pushed,
            short(&pushed.head)
        ),
    )?;
    n.check(
        pushed.pushed == 2 && pushed.conflicts.is_empty(),
        "both experiences are on main",
    )?;

    // The skill is named by what people call it: "pick" is a synonym of
    // kb:take in the fleet's ontology; Can and Drawer are its classes.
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
    n.say(
        "panda-1",
        format!("chooses the grasp that worked: {}", worked.join(", ")),
    )?;
    n.check(
        worked == ["topGrasp"],
        "the grasp that worked is the top grasp",
    )
}
