//! What the execution tests share: the fixtures under
//! `tests/fixtures/exec/`, the bundled platforms, a robot's knowledge base
//! with the fleet's items staged, and one call to act.

#![allow(dead_code)]

use fleetkb_agent::assess::World;
use fleetkb_agent::exec::{self, DoOptions, DoReport, ExecError, Order, SimExecutor};
use fleetkb_agent::kb::{Kb, KbConfig, ManualClock};
use fleetkb_agent::platform::PlatformLibrary;
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{FleetId, ItemId, ItemKind, MemberId};
use fleetkb_core::rdf_input::RdfSyntax;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The folder of the execution fixtures.
pub fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/exec")
}

/// The bundled platforms (`robots/`).
pub fn platforms() -> PlatformLibrary {
    PlatformLibrary::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots"))
}

/// A fixture world.
pub fn world(name: &str) -> World {
    let text = std::fs::read_to_string(fixtures().join(name)).expect("fixture world");
    World::from_json(&text).expect("valid world")
}

/// The simulated executor of `robot` in the fixture world `file`.
pub fn sim_in<'p>(lib: &'p PlatformLibrary, file: &str, robot: &str) -> SimExecutor<'p> {
    SimExecutor::new(world(file), lib, robot).expect("as set up")
}

/// A fixture item file as the item's canonical graph.
pub fn graph(kb: &Kb, file: &str) -> CanonicalGraph {
    let text = std::fs::read_to_string(fixtures().join(file)).expect("fixture");
    let genid = kb.config().graph_base.genid_prefix();
    CanonicalGraph::parse(text.as_bytes(), RdfSyntax::Turtle, &genid).expect("turtle")
}

/// Stages a fixture item.
pub fn stage(kb: &mut Kb, kind: ItemKind, id: &str, file: &str) {
    let g = graph(kb, file);
    kb.stage_put(kind, &ItemId::new(id).expect("id"), g)
        .expect("stage");
}

/// A robot's knowledge base with `items` (kind, id, fixture file) staged.
pub fn kb_with(robot: &str, items: &[(ItemKind, &str, &str)]) -> (tempfile::TempDir, Kb) {
    let dir = tempfile::tempdir().expect("temp dir");
    let config = KbConfig::new(
        "http://127.0.0.1:9",
        FleetId::new("lab").expect("fleet"),
        MemberId::new(robot).expect("robot"),
    );
    Kb::create(dir.path(), &config).expect("create");
    let mut kb = Kb::open(dir.path(), Arc::new(ManualClock::new(0))).expect("open");
    for (kind, id, file) in items {
        stage(&mut kb, *kind, id, file);
    }
    (dir, kb)
}

/// A fixed clock for experiences.
pub fn options() -> DoOptions {
    DoOptions {
        now_secs: 1_797_000_000,
        ..DoOptions::default()
    }
}

/// Carries out one request.
pub fn run(
    kb: &mut Kb,
    sim: &mut SimExecutor,
    lib: &PlatformLibrary,
    order: Order,
) -> Result<DoReport, ExecError> {
    exec::perform(kb, sim, lib, &order, &options())
}

/// The world's IRI of a local id, for statements.
pub fn iri(w: &World, id: &str) -> String {
    format!("<{}>", w.iri(id))
}
