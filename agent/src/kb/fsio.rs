//! File writes that survive a crash at any instant: write a temporary file
//! in the same folder, fsync it, rename it over the target, fsync the
//! folder.
//!
//! The one thing to know: temporary files start with `.` and end with
//! `.tmp`; every reader in `kb` skips dotfiles, so a write torn by a crash
//! leaves the old file in place and a stray temporary that is ignored (and
//! removed by the next successful write of the same file).

use super::KbError;
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Replaces `path` with `data` atomically and durably.
pub(crate) fn write_atomic(path: &Path, data: &[u8]) -> Result<(), KbError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    fs::create_dir_all(dir).map_err(KbError::io(dir))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp"));
    let mut file = File::create(&tmp).map_err(KbError::io(&tmp))?;
    file.write_all(data).map_err(KbError::io(&tmp))?;
    file.sync_all().map_err(KbError::io(&tmp))?;
    drop(file);
    fs::rename(&tmp, path).map_err(KbError::io(path))?;
    sync_dir(dir)
}

/// Removes a file durably; an absent file is not an error.
pub(crate) fn remove_durable(path: &Path) -> Result<(), KbError> {
    match fs::remove_file(path) {
        Ok(()) => sync_dir(path.parent().unwrap_or(Path::new("."))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(KbError::Io {
            path: path.to_owned(),
            source: e,
        }),
    }
}

/// Fsyncs a folder so that renames and removals in it are durable.
pub(crate) fn sync_dir(dir: &Path) -> Result<(), KbError> {
    // Folders cannot be opened for syncing on every platform; where they
    // can, a failure to sync is a real error.
    #[cfg(unix)]
    {
        let d = File::open(dir).map_err(KbError::io(dir))?;
        d.sync_all().map_err(KbError::io(dir))?;
    }
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// Opens a file for appending, creating it.
pub(crate) fn open_append(path: &Path) -> Result<File, KbError> {
    OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(KbError::io(path))
}

/// The entries of a folder that are not dotfiles, sorted by name; an absent
/// folder has none.
pub(crate) fn list(dir: &Path) -> Result<Vec<(PathBuf, String, bool)>, KbError> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => {
            return Err(KbError::Io {
                path: dir.to_owned(),
                source: e,
            });
        }
    };
    let mut out = Vec::new();
    for entry in entries {
        let entry = entry.map_err(KbError::io(dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        let is_dir = entry
            .file_type()
            .map_err(KbError::io(entry.path()))?
            .is_dir();
        out.push((entry.path(), name, is_dir));
    }
    out.sort_by(|a, b| a.1.cmp(&b.1));
    Ok(out)
}

/// Reads a whole file.
pub(crate) fn read(path: &Path) -> Result<Vec<u8>, KbError> {
    fs::read(path).map_err(KbError::io(path))
}
