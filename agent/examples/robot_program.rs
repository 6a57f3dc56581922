//! How a robot program uses the agent library, start to finish: open the
//! knowledge base `fleetkb agent init` made, believe what perception says,
//! stage what the robot learned, sync with the hub, and answer from its
//! own model and the fleet's knowledge.
//!
//! Run against the tour's hub (README, "Robot integrators"):
//! `cargo run -p fleetkb-agent --example robot_program -- ./kb-tiago`

use fleetkb_agent::kb::{Kb, Profile, SystemClock};
use fleetkb_agent::sync::SyncClient;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemId, ItemKind};
use fleetkb_core::rdf_input::RdfSyntax;
use std::path::PathBuf;
use std::sync::Arc;

/// What the robot learned: a composite action (seed 002).
const PUT: &str = "@prefix kb: <https://w3id.org/fleetkb#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix a: <https://kb.example.org/demo/actions/> .
a:put a kb:CompositeAction ; rdfs:label \"put\"@en ; kb:hasStep a:put-s1 , a:put-s2 .
a:put-s1 a kb:ActionStep ; kb:order 1 ; kb:invokes kb:grasp .
a:put-s2 a kb:ActionStep ; kb:order 2 ; kb:invokes kb:release .";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir: PathBuf = std::env::args_os()
        .nth(1)
        .ok_or("usage: robot_program KB_DIR (made by `fleetkb agent init`)")?
        .into();
    let mut kb = Kb::open(&dir, Arc::new(SystemClock))?;
    let me = kb.me();

    // Perception: facts in the robot's own model, forgotten after 10 s
    // unless perceived again. Relative IRIs resolve against the fleet's base.
    kb.add(
        &me,
        &[
            "<videoTape1> a kb:VideoTape",
            "<videoTape1> kb:isOn <table>",
        ],
        Profile::ShortTerm,
    )?;

    // Learning: a new version of an item, checked against its shapes at once
    // and kept on disk until the hub has it.
    let genid = kb.config().graph_base.genid_prefix();
    let put = CanonicalGraph::parse(PUT.as_bytes(), RdfSyntax::Turtle, &genid)?;
    kb.stage_put(ItemKind::Actions, &ItemId::new("put")?, put)?;

    // Sharing: push what is staged, pull what the fleet learned. Without a
    // hub the staged change simply waits for the next sync.
    let client = SyncClient::new(kb.config())?;
    match client.sync(&mut kb) {
        Ok(s) => println!(
            "synced: pushed {}, pulled {}, at {}",
            s.pushed, s.pulled, s.head
        ),
        Err(e) if e.is_unreachable() => eprintln!("hub unreachable, changes kept: {e}"),
        Err(e) => return Err(e.into()),
    }

    // Answering: an ORO-style find in the robot's model (with inference),
    // and SPARQL over everything it knows.
    for b in kb.find(&me, &["?x"], &["?x kb:isOn <table>"], &[])? {
        println!("on the table: {}", b["x"]);
    }
    let how = "SELECT ?order ?step WHERE { ?a rdfs:label \"put\"@en ; kb:hasStep ?s . ?s kb:order ?order ; kb:invokes ?step } ORDER BY ?order";
    if let oxigraph::sparql::QueryResults::Solutions(rows) = kb.query(how)? {
        for row in rows {
            let row = row?;
            println!("put, step {}: {}", row["order"], row["step"]);
        }
    }
    Ok(())
}
