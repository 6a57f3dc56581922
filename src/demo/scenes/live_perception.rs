//! Scene 2 (seed 001 Moving to London; seed 002's closing example): icub-1
//! assesses the scene from its own point of view and shares its facts as a
//! live graph; tiago-1, whose camera does not see the tape in the box,
//! answers where the tape is from icub-1's perception.

use super::super::Narrator;
use super::super::narrate::local;
use super::super::stage::Stage;
use super::{PREFIXES, get};
use anyhow::Context;
use fleetkb_agent::assess::{Thresholds, World, assess};
use fleetkb_agent::kb::Profile;
use oxigraph::model::{GraphName, Triple};
use std::time::Duration;

const WORLD: &str = include_str!("../data/moving_to_london.json");
const TAPE: &str = "videoTape2";

pub fn play(stage: &mut Stage, n: &mut Narrator) -> anyhow::Result<()> {
    n.scene(2, "icub-1 sees the tape in the box; tiago-1, which cannot, asks the fleet", "seed 001, 5.3 Moving to London; seed 002, V: a robot answers from another robot's perception")?;
    let world = World::from_json(WORLD).context("the Moving to London world")?;
    let t = Thresholds::default();
    let scene = assess(&world, &stage.platforms, &t).context("assessing Moving to London")?;
    let names: Vec<&str> = world.objects.iter().map(|o| o.id.as_str()).collect();
    let view = |id: &str| scene.views.iter().find(|v| v.id == id);
    let icub_view = view("icub-1").context("icub-1 is in the world")?;
    let tiago_view = view("tiago-1").context("tiago-1 is in the world")?;
    let seen = |visible: &[bool]| -> Vec<&str> {
        names
            .iter()
            .zip(visible)
            .filter(|(_, v)| **v)
            .map(|(n, _)| *n)
            .collect()
    };
    let icub_sees = seen(&icub_view.visible);
    n.say(
        "icub-1",
        format!(
            "assesses the scene (its URDF, its eye camera, {} objects, Tom and Jerry): it sees {}",
            names.len(),
            icub_sees.join(", ")
        ),
    )?;
    n.check(
        icub_sees.contains(&TAPE),
        "icub-1 sees videoTape2 inside the open cardboard box",
    )?;
    let icub_facts = model_facts(&scene, &world.model_iri("icub-1"))?;
    let (asserted, inferred) = stage
        .robot("icub-1")?
        .believe(&icub_facts, Profile::Episodic)?;
    n.say("icub-1", format!("believes {asserted} facts in its own model (+{inferred} by reasoning), e.g. videoTape2 isIn cardBoardBox"))?;
    let icub = stage.robot("icub-1")?;
    icub.hub()
        .put_live("icub-1", &ntriples(&icub_facts), Duration::from_secs(600))?;
    n.say(
        "icub-1",
        format!(
            "shares them: PUT /fleets/demo/live/icub-1 ({} triples, live for 10 minutes)",
            icub_facts.len()
        ),
    )?;

    // tiago-1's perception reports what its camera sees, nothing more.
    let tiago_sees = seen(&tiago_view.visible);
    let mut perceived = world.clone();
    perceived
        .objects
        .retain(|o| tiago_sees.contains(&o.id.as_str()));
    let own = assess(&perceived, &stage.platforms, &t).context("assessing tiago-1's view")?;
    let tiago_facts = model_facts(&own, &world.model_iri("tiago-1"))?;
    let tiago = stage.robot("tiago-1")?;
    tiago.believe(&tiago_facts, Profile::Episodic)?;
    n.say(
        "tiago-1",
        format!(
            "from the doorway its camera sees {}; not videoTape2",
            tiago_sees.join(", ")
        ),
    )?;
    n.check(
        !tiago_sees.contains(&TAPE),
        "tiago-1 does not see videoTape2",
    )?;

    let tape = world.iri(TAPE);
    n.say("Tom", "tiago-1, where is videoTape2?")?;
    let mine = tiago.select(&format!(
        "{PREFIXES}SELECT ?place WHERE {{ <{tape}> kb:isIn ?place }}"
    ))?;
    n.say("tiago-1", format!("its own knowledge base has no answer ({} rows); it asks the fleet (SPARQL over the hub)", mine.len()))?;
    n.check(
        mine.is_empty(),
        "tiago-1 cannot answer from its own perception",
    )?;
    let fleet = tiago.hub().select(&format!(
        "{PREFIXES}SELECT ?graph ?place WHERE {{ GRAPH ?graph {{ <{tape}> kb:isIn ?place }} }}"
    ))?;
    let live = "https://kb.example.org/demo/live/icub-1";
    let answer = fleet.iter().find(|r| get(r, "graph") == live);
    let place = answer.map_or("", |r| get(r, "place"));
    n.say(
        "hub",
        format!("answers from <{live}>: videoTape2 isIn {}", local(place)),
    )?;
    n.check(
        place == world.iri("cardBoardBox"),
        "icub-1's live graph says videoTape2 is in cardBoardBox",
    )?;
    let learned = Triple::new(
        oxigraph::model::NamedNode::new(&tape)?,
        oxigraph::model::NamedNode::new("https://w3id.org/fleetkb#isIn")?,
        oxigraph::model::NamedNode::new(place)?,
    );
    tiago.believe(&[learned], Profile::ShortTerm)?;
    let now = tiago.select(&format!(
        "{PREFIXES}SELECT ?place WHERE {{ <{tape}> kb:isIn ?place }}"
    ))?;
    n.say("tiago-1", "Tom, videoTape2 is in the cardboard box: icub-1 sees it there. (kept as a short-term belief)")?;
    n.check(
        now.len() == 1,
        "tiago-1 now answers from its own knowledge base",
    )
}

/// The facts of one agent model of an assessment, as triples.
fn model_facts(
    scene: &fleetkb_agent::assess::Assessment,
    model: &str,
) -> anyhow::Result<Vec<Triple>> {
    let quads = scene.quads()?;
    Ok(quads
        .into_iter()
        .filter(|q| matches!(&q.graph_name, GraphName::NamedNode(g) if g.as_str() == model))
        .map(|q| Triple::new(q.subject, q.predicate, q.object))
        .collect())
}

/// The live graph's body: one canonical N-Triples line per fact.
fn ntriples(triples: &[Triple]) -> String {
    triples
        .iter()
        .map(|t| fleetkb_core::canonical::line_of(t) + "\n")
        .collect()
}
