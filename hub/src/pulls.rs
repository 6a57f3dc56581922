//! Each member's last pull (`GET /changes`): when it was and which main
//! commit it brought the member up to. The console shows it as a robot's
//! last sync and counts how far behind main the robot is from it.
//!
//! The record is informational, not fleet knowledge, so it is kept outside
//! git: a small JSON file in the fleet's repository folder, rewritten
//! (temp file, then rename) at most once a second. A crash loses at most
//! the last second's pulls; a missing or unreadable file starts empty and
//! says so in the log.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The file's name inside the fleet's repository folder.
pub const FILE_NAME: &str = "fleetkb-pulls.json";

/// Seconds between two rewrites of the file.
const SAVE_EVERY_SECS: i64 = 1;

/// One member's last pull.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Pull {
    /// Seconds since the Unix epoch (the fleet's clock).
    pub time: i64,
    /// Main's head the pull answered with.
    pub head: String,
}

/// Every member's last pull, and where it is saved.
#[derive(Debug)]
pub struct Pulls {
    path: PathBuf,
    state: Mutex<State>,
}

#[derive(Debug, Default)]
struct State {
    by_member: BTreeMap<String, Pull>,
    saved_at: Option<i64>,
    dirty: bool,
}

impl Pulls {
    /// The pulls saved in `repo_dir`, or none when the file is missing or
    /// unreadable (logged: the hub still serves).
    pub fn load(repo_dir: &Path) -> Pulls {
        let path = repo_dir.join(FILE_NAME);
        let by_member = match std::fs::read(&path) {
            Ok(bytes) => serde_json::from_slice(&bytes).unwrap_or_else(|e| {
                tracing::warn!(file = %path.display(), error = %e, "ignoring unreadable pull record; last syncs start empty");
                BTreeMap::new()
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => BTreeMap::new(),
            Err(e) => {
                tracing::warn!(file = %path.display(), error = %e, "cannot read pull record; last syncs start empty");
                BTreeMap::new()
            }
        };
        Pulls {
            path,
            state: Mutex::new(State {
                by_member,
                ..State::default()
            }),
        }
    }

    /// Records that `member` pulled up to `head` at `now`, and saves the
    /// record when the last save is a second old.
    pub fn record(&self, member: &str, head: String, now: i64) {
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        state
            .by_member
            .insert(member.to_string(), Pull { time: now, head });
        state.dirty = true;
        if state.saved_at.is_none_or(|t| now - t >= SAVE_EVERY_SECS) {
            self.save(&mut state, now);
        }
    }

    /// Saves what is not saved yet (called when the fleet closes).
    pub fn flush(&self, now: i64) {
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        if state.dirty {
            self.save(&mut state, now);
        }
    }

    /// `member`'s last pull, if it ever pulled.
    pub fn get(&self, member: &str) -> Option<Pull> {
        let state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        state.by_member.get(member).cloned()
    }

    fn save(&self, state: &mut State, now: i64) {
        let tmp = self.path.with_extension("json.tmp");
        let written = serde_json::to_vec_pretty(&state.by_member)
            .map_err(std::io::Error::other)
            .and_then(|bytes| std::fs::write(&tmp, bytes))
            .and_then(|()| std::fs::rename(&tmp, &self.path));
        match written {
            Ok(()) => {
                state.saved_at = Some(now);
                state.dirty = false;
            }
            Err(e) => {
                tracing::warn!(file = %self.path.display(), error = %e, "cannot save pull record");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pull_survives_a_reload_and_the_latest_wins() {
        let dir = tempfile::tempdir().expect("dir");
        let pulls = Pulls::load(dir.path());
        assert_eq!(pulls.get("panda-1"), None);
        pulls.record("panda-1", "aaa".into(), 100);
        pulls.record("panda-1", "bbb".into(), 100);
        pulls.flush(100);
        let again = Pulls::load(dir.path());
        assert_eq!(
            again.get("panda-1"),
            Some(Pull {
                time: 100,
                head: "bbb".into()
            })
        );
    }

    #[test]
    fn an_unreadable_file_starts_empty_and_is_replaced() {
        let dir = tempfile::tempdir().expect("dir");
        std::fs::write(dir.path().join(FILE_NAME), b"{not json").expect("write");
        let pulls = Pulls::load(dir.path());
        assert_eq!(pulls.get("panda-1"), None);
        pulls.record("panda-1", "aaa".into(), 5);
        assert_eq!(
            Pulls::load(dir.path()).get("panda-1").map(|p| p.time),
            Some(5)
        );
    }
}
