//! A site hub's durable outbox and merge cursor, `fleetkb-follow.json` in
//! the fleet's repository folder, replaced atomically after each step.
//!
//! The site's own commits not yet acknowledged upstream are the commits on
//! the site's main after `forwarded` (less the site's merges of the
//! upstream): they are on disk as commits already, so the outbox is a
//! cursor, not a copy. A patch in flight is pinned (`in_flight`, written
//! before it is sent) so that a resend after a lost answer or a restart is
//! the same patch with the same id, which the upstream applies once.

use crate::fleet::FleetError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The file's name in the repository folder.
pub const FILE: &str = "fleetkb-follow.json";

/// Where the site stands with its upstream.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SiteState {
    /// The upstream this state is about (a site never mixes two).
    pub upstream: String,
    /// A commit on the site's main: every local change up to it is
    /// acknowledged by the upstream.
    pub forwarded: String,
    /// The patch being sent, pinned until the upstream answers.
    pub in_flight: Option<InFlight>,
    /// The upstream's main as last merged here.
    pub merged_upstream: String,
    /// The site commit holding exactly that main's items (the side commit
    /// of the merge's push, or the shared start).
    pub merged_as: String,
    /// Patches the upstream refused for good, set aside so that the next
    /// ones go on; oldest first. Their changes stay on the site's main.
    #[serde(default)]
    pub refused: Vec<Refused>,
}

/// A forwarded patch the upstream refused for good
/// ([`super::upstream::refuses_for_good`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refused {
    /// The patch's id (`urn:fleetkb:site:{fleet}:{to}`).
    pub id: String,
    /// The site's commits it carried: (`from`, `to`] on the site's main.
    pub from: String,
    pub to: String,
    /// The upstream's answer: HTTP status and body (its JSON error).
    pub status: u16,
    pub error: String,
    /// When it was refused (RFC 3339).
    pub at: String,
    /// The patch as sent, a file in the repository folder.
    pub file: String,
}

/// A forwarded patch: the site's changes from `from` to `to` (commits on
/// the site's main), based on the upstream's `prev`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct InFlight {
    pub id: String,
    pub prev: String,
    pub from: String,
    pub to: String,
}

impl SiteState {
    /// The state of a site that starts as a copy of its upstream at `head`.
    pub fn start(upstream: &str, head: &str) -> SiteState {
        SiteState {
            upstream: upstream.to_owned(),
            forwarded: head.to_owned(),
            in_flight: None,
            merged_upstream: head.to_owned(),
            merged_as: head.to_owned(),
            refused: Vec::new(),
        }
    }

    /// Reads the state of the repository at `repo`, if it has one.
    pub fn load(repo: &Path) -> Result<Option<SiteState>, FleetError> {
        let path = repo.join(FILE);
        match std::fs::read(&path) {
            Ok(bytes) => serde_json::from_slice(&bytes).map(Some).map_err(|e| {
                FleetError::Store(format!("{}: not a site hub's state: {e}", path.display()))
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(FleetError::Store(format!("{}: {e}", path.display()))),
        }
    }

    /// Replaces the state durably.
    pub fn save(&self, repo: &Path) -> Result<(), FleetError> {
        let bytes = serde_json::to_vec_pretty(self)
            .map_err(|e| FleetError::Store(format!("site state: {e}")))?;
        crate::repo::fetch::write_file_atomically(repo, FILE, &bytes)?;
        Ok(())
    }
}
