//! The data folder's lock: one hub per `--data`.
//!
//! Two hubs writing one repository would each keep their own refs and
//! overwrite the other's `packed-refs`, losing acknowledged pushes. The
//! lock is an exclusive OS file lock (`flock`) on `{data}/hub.lock`, so it
//! goes away with the process however it ends; the file says who holds it,
//! for the error a second hub prints.

use super::{RepoError, io_err};
use std::fs::File;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// Held while a hub runs on a data folder; released when dropped.
#[derive(Debug)]
pub struct DataLock {
    _file: File,
    path: PathBuf,
}

impl DataLock {
    /// Locks `data` (an existing folder) for this process, or names the
    /// process that holds it.
    pub fn acquire(data: &Path) -> Result<DataLock, RepoError> {
        let path = data.join("hub.lock");
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io_err(&path))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                return Err(RepoError::Locked {
                    path: data.to_owned(),
                    holder: if holder.is_empty() {
                        "it has not said which".to_owned()
                    } else {
                        holder.to_owned()
                    },
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io_err(&path)(e)),
        }
        // Who holds it; a full disk must not keep the hub from starting.
        let since = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs() as i64);
        let who = format!(
            "pid {} on {}, since {}",
            std::process::id(),
            hostname(),
            crate::fleet::rfc3339(since)
        );
        let written = file
            .set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(who.as_bytes()));
        if let Err(e) = written {
            tracing::warn!(file = %path.display(), error = %e, "cannot record the lock's holder");
        }
        Ok(DataLock { _file: file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|h| h.trim().to_owned())
        .ok()
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "this host".to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_one_data_folder_is_refused_naming_the_holder() {
        let dir = tempfile::tempdir().expect("temp dir");
        let first = DataLock::acquire(dir.path()).expect("first lock");
        let err = DataLock::acquire(dir.path()).expect_err("second lock refused");
        let text = err.to_string();
        assert!(
            text.contains(&format!("pid {}", std::process::id())),
            "{text}"
        );
        assert!(text.contains("another hub"), "{text}");
        drop(first);
        DataLock::acquire(dir.path()).expect("free again once dropped");
    }
}
