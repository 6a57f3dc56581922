//! Refs on disk: only ever `packed-refs`.

use super::RepoError;
use super::pack::sync_dir;
use git2::Oid;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
use std::path::Path;

/// Replaces `packed-refs` with exactly `refs`, durably: lock file, fsync,
/// rename, fsync of the folder.
pub(super) fn write_packed_refs(
    git_dir: &Path,
    refs: &BTreeMap<String, Oid>,
) -> Result<(), RepoError> {
    let mut text = String::from("# pack-refs with: peeled fully-peeled sorted \n");
    for (name, id) in refs {
        text.push_str(&format!("{id} {name}\n"));
    }
    let lock = git_dir.join("packed-refs.lock");
    let target = git_dir.join("packed-refs");
    {
        let mut f = File::create(&lock).map_err(super::io_err(&lock))?;
        f.write_all(text.as_bytes()).map_err(super::io_err(&lock))?;
        f.sync_all().map_err(super::io_err(&lock))?;
    }
    std::fs::rename(&lock, &target).map_err(super::io_err(&target))?;
    sync_dir(git_dir)
}
