//! Which facts of a snapshot an agent's model may hold (seed 001 sections 3
//! and 5.3): a model holds only what its agent perceives. A robot's models
//! are fed by the robot's perception (the snapshot itself), so a robot's
//! own model holds every relation of the snapshot; a person perceives only
//! what they see, so their model gets a relation between objects only
//! when they see both, and a relation between an object and themselves
//! (reach, relative place) only when they see the object.
//!
//! The same rule says what a later snapshot may overwrite: a fact it
//! covers and no longer states goes, a fact it does not cover stays. That
//! is how a false belief exists and lasts: the tape moved while Tom was
//! away is in box B in the robot's model and still in box A in Tom's,
//! until Tom sees it.

use fleetkb_core::vocab::{kb, rdf};
use std::collections::BTreeSet;

/// What one agent perceives of one snapshot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Perspective {
    /// The agent's local id.
    pub agent: String,
    /// The IRIs the agent perceives: every agent of the snapshot and the
    /// objects it sees. `None`: everything (a robot).
    pub perceived: Option<BTreeSet<String>>,
}

impl Perspective {
    /// A robot's: the whole snapshot.
    pub fn everything(agent: &str) -> Perspective {
        Perspective {
            agent: agent.to_owned(),
            perceived: None,
        }
    }

    /// Whether the snapshot speaks for the fact `subject predicate object`
    /// (`object` `None` for a literal) in this agent's model: it may add
    /// it and, when it no longer holds, remove it. Types, the agent's own
    /// visibility, what it looks and points at are its own percepts and
    /// always covered; any other fact only when the agent perceives every
    /// resource it names.
    pub fn covers(&self, subject: &str, predicate: &str, object: Option<&str>) -> bool {
        let Some(perceived) = &self.perceived else {
            return true;
        };
        if [rdf::TYPE, kb::IS_VISIBLE, kb::LOOKS_AT, kb::POINTS_AT].contains(&predicate) {
            return true;
        }
        perceived.contains(subject) && object.is_none_or(|o| perceived.contains(o))
    }
}
