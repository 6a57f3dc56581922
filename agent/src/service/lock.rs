//! The KB folder's owner lock: `{kb}/.agent.lock`, held by `agent serve`
//! for its whole life and by a CLI command for the length of one command,
//! so that two processes never write one knowledge base at once.
//!
//! The one thing to know: exclusion is the operating system's advisory
//! file lock (`flock`) on that file, not the file's existence. The kernel
//! drops the lock when its holder dies, so a lock left by a killed process
//! is taken over without any clean-up; the file's content (the holder's
//! pid, its role and its addresses, one JSON object) is only information
//! for whoever is refused, and for CLI commands to find a running service.

use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The lock file's name inside the KB folder (a dotfile, so every reader
/// of the folder skips it).
pub const LOCK_FILE: &str = ".agent.lock";

/// Who holds a KB folder, as the lock file says.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Holder {
    /// The holder's process id.
    pub pid: u32,
    /// `serve` for `agent serve`, `cli` for one CLI command.
    pub role: String,
    /// The service's local HTTP address, when it serves one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub listen: Option<String>,
    /// The service's KB-API socket address, when it serves one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kb_api: Option<String>,
}

impl Holder {
    /// This process as `agent serve`, before it knows its addresses.
    pub fn serving() -> Holder {
        Holder {
            pid: std::process::id(),
            role: "serve".into(),
            listen: None,
            kb_api: None,
        }
    }

    /// Whether the holder is a running `agent serve`.
    pub fn is_service(&self) -> bool {
        self.role == "serve"
    }
}

/// Why the lock could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds the folder.
    #[error("{} is in use by {} (pid {}){}", dir.display(), describe(holder), holder.as_ref().map_or_else(|| "unknown".to_owned(), |h| h.pid.to_string()), hint(holder))]
    Held {
        dir: PathBuf,
        holder: Option<Holder>,
    },
    /// The lock file cannot be opened or locked.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

fn describe(holder: &Option<Holder>) -> &'static str {
    match holder {
        Some(h) if h.is_service() => "a running `fleetkb agent serve`",
        Some(_) => "another fleetkb command",
        None => "another process",
    }
}

fn hint(holder: &Option<Holder>) -> String {
    match holder {
        Some(h) if h.is_service() => match &h.listen {
            Some(addr) => format!("; it serves http://{addr}"),
            None => "; it serves no local HTTP, so commands cannot go through it (stop it or restart it with --listen)".to_owned(),
        },
        _ => String::new(),
    }
}

/// The held lock; dropping it releases the folder.
#[derive(Debug)]
pub struct KbLock {
    file: File,
    path: PathBuf,
}

impl KbLock {
    /// Takes the folder's lock now, recording `holder`; refuses with the
    /// current holder when another process has it.
    pub fn acquire(dir: &Path, holder: &Holder) -> Result<KbLock, LockError> {
        let path = dir.join(LOCK_FILE);
        let file = open(&path)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(LockError::Held {
                    dir: dir.to_owned(),
                    holder: read_holder(&path),
                });
            }
            Err(TryLockError::Error(source)) => return Err(LockError::Io { path, source }),
        }
        let mut lock = KbLock { file, path };
        lock.record(holder)?;
        Ok(lock)
    }

    /// Takes the folder's lock, waiting up to `wait` while another CLI
    /// command holds it (one command lasts seconds); refuses at once when
    /// a service holds it, since a service holds it for good.
    pub fn acquire_waiting(
        dir: &Path,
        holder: &Holder,
        wait: Duration,
    ) -> Result<KbLock, LockError> {
        let deadline = Instant::now() + wait;
        loop {
            match KbLock::acquire(dir, holder) {
                Err(LockError::Held {
                    holder: Some(h), ..
                }) if !h.is_service() && Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(50));
                }
                other => return other,
            }
        }
    }

    /// Replaces what the lock file says about the holder (e.g. once the
    /// service knows the addresses it listens on).
    pub fn record(&mut self, holder: &Holder) -> Result<(), LockError> {
        let io = |source| LockError::Io {
            path: self.path.clone(),
            source,
        };
        let text = serde_json::to_string(holder).expect("a holder serializes");
        self.file.set_len(0).map_err(io)?;
        self.file.seek(SeekFrom::Start(0)).map_err(io)?;
        self.file.write_all(text.as_bytes()).map_err(io)?;
        self.file.write_all(b"\n").map_err(io)?;
        self.file.flush().map_err(io)
    }
}

impl Drop for KbLock {
    fn drop(&mut self) {
        // Say nobody holds it before the kernel lets the next one in, so
        // a reader never sees a dead holder's addresses as live.
        let _ = self.file.set_len(0);
        let _ = self.file.unlock();
    }
}

fn open(path: &Path) -> Result<File, LockError> {
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|source| LockError::Io {
            path: path.to_owned(),
            source,
        })
}

/// Who holds the folder now: `None` when nobody does (or the holder has
/// not written its record yet).
pub fn holder(dir: &Path) -> Option<Holder> {
    let path = dir.join(LOCK_FILE);
    let file = File::open(&path).ok()?;
    match file.try_lock_shared() {
        // Nobody holds it: whatever the file says is stale.
        Ok(()) => {
            let _ = file.unlock();
            None
        }
        Err(_) => read_holder(&path),
    }
}

/// The record in the lock file; retried briefly, since a new holder
/// truncates and rewrites it right after taking the lock.
fn read_holder(path: &Path) -> Option<Holder> {
    for _ in 0..20 {
        let mut text = String::new();
        if let Ok(mut f) = File::open(path)
            && f.read_to_string(&mut text).is_ok()
            && let Ok(h) = serde_json::from_str::<Holder>(text.trim())
        {
            return Some(h);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn me(role: &str) -> Holder {
        Holder {
            pid: std::process::id(),
            role: role.into(),
            listen: Some("127.0.0.1:7879".into()),
            kb_api: None,
        }
    }

    #[test]
    fn a_second_holder_is_refused_with_the_first_ones_pid() {
        let dir = tempfile::tempdir().expect("temp dir");
        let first = KbLock::acquire(dir.path(), &me("serve")).expect("first lock");
        let err = KbLock::acquire(dir.path(), &me("cli")).expect_err("second lock refused");
        let text = err.to_string();
        assert!(
            text.contains(&format!("pid {}", std::process::id())),
            "{text}"
        );
        assert!(text.contains("agent serve"), "{text}");
        assert_eq!(holder(dir.path()), Some(me("serve")));
        drop(first);
        assert_eq!(holder(dir.path()), None, "a released lock names nobody");
        KbLock::acquire(dir.path(), &me("cli")).expect("free again after release");
    }

    #[test]
    fn a_lock_file_left_behind_without_a_holder_is_taken_over() {
        let dir = tempfile::tempdir().expect("temp dir");
        // What a killed process leaves: the record, but no kernel lock.
        std::fs::write(
            dir.path().join(LOCK_FILE),
            r#"{"pid":999999,"role":"serve","listen":"127.0.0.1:1"}"#,
        )
        .expect("stale lock file");
        assert_eq!(holder(dir.path()), None);
        let _lock = KbLock::acquire(dir.path(), &me("serve")).expect("stale lock taken over");
        assert_eq!(holder(dir.path()), Some(me("serve")));
    }
}
