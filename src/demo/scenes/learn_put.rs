//! Scene 1 (seed 002, section C): panda-1 learns from Larry that put is
//! grasp then release, by dialogue (the robot's lines are what its
//! dialogue answered), pushes it; tiago-1 and icub-1 pull it, answer how to
//! put from their own knowledge base, and map it onto their own bodies.

use super::super::Narrator;
use super::super::narrate::{local, short};
use super::super::stage::Stage;
use super::{PREFIXES, get};
use fleetkb_agent::platform::{Motion, Platform};
use fleetkb_core::ids::ItemKind;

/// What Larry says in seed 002's dialogue; panda-1's lines are what its
/// dialogue answers (`fleetkb_agent::dialogue`).
const LARRY: [&str; 4] = [
    "Put the toy on the left.",
    "Grasp the toy.",
    "Release toy on left.",
    "It is finished.",
];

pub fn play(stage: &mut Stage, n: &mut Narrator) -> anyhow::Result<()> {
    n.scene(
        1,
        "panda-1 learns what \"put\" means and the fleet shares it",
        "seed 002, IV-C: put x on y = grasp x, release y",
    )?;
    let panda = stage.robot("panda-1")?;
    let larry = fleetkb_agent::kb::ModelId::new("larry")?;
    panda.kb.add(
        &larry,
        &["<larry> a kb:Human", "<toy> a kb:Toy"],
        fleetkb_agent::kb::Profile::LongTerm,
    )?;
    let mut dialogue = fleetkb_agent::dialogue::Dialogue::new();
    let mut staged = Vec::new();
    for line in LARRY {
        n.say("Larry", line)?;
        let reply = dialogue.say(&mut panda.kb, "larry", line, "en")?;
        for said in &reply.lines {
            n.say("panda-1", said)?;
        }
        staged.extend(reply.staged);
    }
    n.check(
        staged.iter().any(|i| i.to_string() == "actions/put"),
        "panda-1's dialogue staged actions/put",
    )?;
    let graph = panda
        .item(ItemKind::Actions, "put")?
        .ok_or_else(|| anyhow::anyhow!("actions/put is not staged"))?;
    n.say(
        "panda-1",
        format!(
            "stages actions/put, a composite action ({} triples, valid against its shapes)",
            graph.len()
        ),
    )?;
    let pushed = panda.sync()?;
    n.say(
        "panda-1",
        format!(
            "sync: pushed {} item; the fleet is at commit {}",
            pushed.pushed,
            short(&pushed.head)
        ),
    )?;
    n.check(
        pushed.pushed == 1 && pushed.conflicts.is_empty(),
        "the hub took panda-1's push without a conflict",
    )?;

    let how = format!(
        "{PREFIXES}SELECT ?order ?step WHERE {{ ?put rdfs:label \"put\"@en ; kb:hasStep ?s . ?s kb:order ?order ; kb:invokes ?step }} ORDER BY ?order"
    );
    for id in ["tiago-1", "icub-1"] {
        let robot = stage.robot(id)?;
        let pulled = robot.sync()?;
        n.say(
            id,
            format!(
                "sync: pulled {} items at {} (the fleet's ontology and actions/put)",
                pulled.pulled,
                short(&pulled.head)
            ),
        )?;
        n.check(
            pulled.head == pushed.head,
            format!("{id} stands on panda-1's commit"),
        )?;
        let rows = robot.select(&how)?;
        let steps: Vec<&str> = rows.iter().map(|r| local(get(r, "step"))).collect();
        n.say(
            id,
            format!(
                "asks its own knowledge base how to put (SPARQL): {}",
                numbered(&steps)
            ),
        )?;
        n.check(
            steps == ["grasp", "release"],
            format!("{id} knows put = grasp, then release"),
        )?;
        n.say(
            id,
            format!(
                "on its {} body: {}",
                robot.platform.profile.platform,
                on_body(&robot.platform, &steps)
            ),
        )?;
    }
    Ok(())
}

fn numbered(steps: &[&str]) -> String {
    let parts: Vec<String> = steps
        .iter()
        .enumerate()
        .map(|(i, s)| format!("{} {s}", i + 1))
        .collect();
    parts.join(", ")
}

/// How a platform performs each atomic step (its profile's mapping).
fn on_body(platform: &Platform, steps: &[&str]) -> String {
    let parts: Vec<String> = steps
        .iter()
        .map(|step| match platform.actions.get(*step) {
            Some(a) => {
                let joints = if a.mapping.joints.is_empty() {
                    "the arm".to_owned()
                } else {
                    a.mapping.joints.join(", ")
                };
                format!("{step} = {} {joints}", motion(&a.mapping.motion))
            }
            None => format!("{step} = (not an atomic action of this platform)"),
        })
        .collect();
    parts.join("; ")
}

fn motion(m: &Motion) -> &'static str {
    match m {
        Motion::MovePosition => "move",
        Motion::CloseGripper => "close",
        Motion::OpenGripper => "open",
        Motion::PointAxis => "point",
        Motion::Orient => "orient",
    }
}
