//! Items the KB holds no copy of because they break the item limits
//! (`fleetkb_core::limits`, the same on the hub and here): pulled from a
//! hub that allows more, or found in the folder. They are reported (on
//! stderr by the sync that skips one and by every command for a file in the
//! folder; in `agent sync` and `agent status` JSON), never fatal: every
//! other item, query and command works.
//!
//! The one thing to know: `sync/skipped.json` lists the hub's items this KB
//! does not hold. A later pull that touches one of them cannot apply the
//! hub's diff (it is against a version the KB never kept), so the sync
//! client fetches such an item whole ([`super::Kb::skipped`]). Staged files
//! beyond the limits are left on disk untouched (they are the robot's only
//! copy of its change) and are neither loaded nor pushed.

use super::KbError;
use crate::fsio;
use fleetkb_core::ids::ItemRef;
use fleetkb_core::limits::OverLimit;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Where the hub's skipped items are recorded, under the KB folder.
pub(crate) const SKIPPED: &str = "sync/skipped.json";

/// Where a skipped item was met.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SkippedFrom {
    /// The hub sent it; the KB keeps no copy.
    Hub,
    /// A file under `synced/`, not loaded; the next sync removes it.
    Synced,
    /// A file under `staged/`, not loaded and not pushed; left as it is.
    Staged,
}

/// An item the KB does not hold because it breaks the limits.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Skipped {
    /// The item, as `{kind}/{id}`.
    pub item: String,
    /// Where it was met.
    pub from: SkippedFrom,
    /// What is too long, for a person ("a literal of 2097152 bytes is
    /// longer than the limit of 1048576 bytes").
    pub reason: String,
}

impl Skipped {
    /// A record of `item`, met at `from`, breaking a limit.
    pub fn new(item: &ItemRef, from: SkippedFrom, over: &OverLimit) -> Self {
        Skipped {
            item: item.to_string(),
            from,
            reason: over.to_string(),
        }
    }
}

impl std::fmt::Display for Skipped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.from {
            SkippedFrom::Hub => "the hub's version is not kept here",
            SkippedFrom::Synced => "its synced file is not loaded",
            SkippedFrom::Staged => "its staged change is not loaded or pushed",
        };
        write!(f, "item {} skipped: {}; {what}", self.item, self.reason)
    }
}

/// The hub's items recorded as skipped by earlier syncs.
pub(crate) fn load(dir: &Path) -> Result<BTreeMap<ItemRef, Skipped>, KbError> {
    let path = dir.join(SKIPPED);
    let Some(data) = fsio::read_if_exists(&path)? else {
        return Ok(BTreeMap::new());
    };
    let list: Vec<Skipped> = serde_json::from_slice(&data).map_err(|e| KbError::Corrupt {
        path: path.clone(),
        line: e.line() as u64,
        column: e.column() as u64,
        message: e.to_string(),
    })?;
    list.into_iter()
        .map(|s| {
            let item = s
                .item
                .split_once('/')
                .and_then(|(kind, id)| ItemRef::parse(kind, id).ok())
                .ok_or_else(|| KbError::Corrupt {
                    path: path.clone(),
                    line: 1,
                    column: 1,
                    message: format!("{:?} is not an item ({{kind}}/{{id}})", s.item),
                })?;
            Ok((item, s))
        })
        .collect()
}

/// The bytes of `sync/skipped.json` for these records; `None`: no file.
pub(crate) fn file(skipped: &BTreeMap<ItemRef, Skipped>) -> Option<Vec<u8>> {
    let list: Vec<&Skipped> = skipped.values().collect();
    if list.is_empty() {
        return None;
    }
    Some(serde_json::to_vec_pretty(&list).expect("plain strings serialize"))
}
