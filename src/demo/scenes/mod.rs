//! The five scenes, in the order of the story: an action learned and
//! shared, perception shared live, a plan edited on two robots at once, an
//! experience reused, and the operator's view of the whole fleet.

mod experience;
mod fleet_view;
mod learn_put;
mod live_perception;
mod plan_clash;

use super::Narrator;
use super::stage::Stage;

/// How many scenes [`play`] plays.
pub const COUNT: usize = 5;

/// Plays every scene in order, stopping at the first that fails.
pub fn play(stage: &mut Stage, n: &mut Narrator) -> anyhow::Result<()> {
    learn_put::play(stage, n)?;
    live_perception::play(stage, n)?;
    plan_clash::play(stage, n)?;
    experience::play(stage, n)?;
    fleet_view::play(stage, n)
}

/// Prefixes every demo query declares.
pub const PREFIXES: &str = "PREFIX kb: <https://w3id.org/fleetkb#>\nPREFIX rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#>\nPREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>\nPREFIX prov: <http://www.w3.org/ns/prov#>\n";

/// The value of `var` in a row, or "" when unbound.
pub fn get<'a>(row: &'a fleetkb_agent::sync::Row, var: &str) -> &'a str {
    row.get(var).map_or("", String::as_str)
}
