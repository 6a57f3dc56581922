//! Durable files for the agent's folders (the KB and its `sync/` files):
//! single files written so that they survive a crash at any instant, and
//! [`Batch`], many puts and removes across folders that land together, all
//! or none, for a constant number of commit fsyncs.
//!
//! The one thing to know: temporary files start with `.` and end with
//! `.tmp`, and the batch journal is `.batch.journal` in the batch's root;
//! every reader in the agent skips dotfiles, so a write torn by a crash
//! leaves the old file in place and a stray temporary that is ignored (and
//! replaced by the next successful write of the same file).
//!
//! Single file ([`write_atomic`]): write `.{name}.tmp` in the same folder,
//! fsync it, rename it over the target, fsync the folder.
//!
//! Batch ([`Batch::commit`]), in order:
//!
//! 1. A journal left by an earlier commit that failed halfway is finished
//!    first ([`recover`]).
//! 2. Write `{root}/.batch.journal`: a header line, every op with its bytes,
//!    and a last line `end {ops} {sha256}` over everything before it; fsync
//!    it and the root folder. **This is the commit point**: a journal
//!    without its exact end line is torn, and means the batch never
//!    happened.
//! 3. Apply the ops: a put writes `.{name}.tmp` and renames it over the
//!    target, a remove unlinks; neither fsyncs one by one.
//! 4. Make the applied state durable: the data of every put file
//!    (`fdatasync`) and every touched folder once, issued from a few
//!    threads at once so the file system folds them into a handful of its
//!    own journal commits.
//! 5. Remove the journal and fsync the root folder.
//!
//! The files must be durable before the journal goes (step 4 before 5):
//! once it is gone nothing can redo them. A journal exists only between a
//! commit point and its removal, and nothing else writes the batch's files
//! meanwhile, so replaying it (at [`recover`], any number of times) gives
//! exactly the batch's result. A commit that fails after its commit point
//! leaves its journal; so every single-file write to a file a batch may
//! touch (staged items, `kb.toml`, the outbox) calls [`recover`] first,
//! or the later replay would undo that write.
//!
//! Cost: four rounds of fsyncs one after the other (journal, root folder,
//! step 4 all together, root folder again), whatever the batch's size; a
//! put adds its file to step 4's round, a remove only its folder.

use sha2::{Digest, Sha256};
use std::collections::BTreeSet;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Component, Path, PathBuf};

/// The batch journal's file name in a batch's root folder.
pub(crate) const JOURNAL: &str = ".batch.journal";
const HEADER: &[u8] = b"fleetkb-batch 1\n";
/// Threads that flush a batch's files together.
const FLUSH_THREADS: usize = 8;

/// A file operation that failed: the path it was about and why.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub(crate) struct FsError {
    pub(crate) path: PathBuf,
    #[source]
    pub(crate) source: io::Error,
}

impl FsError {
    fn at(path: impl Into<PathBuf>) -> impl FnOnce(io::Error) -> FsError {
        let path = path.into();
        move |source| FsError { path, source }
    }

    fn invalid(path: impl Into<PathBuf>, message: String) -> FsError {
        FsError {
            path: path.into(),
            source: io::Error::new(io::ErrorKind::InvalidData, message),
        }
    }
}

/// Replaces `path` with `data` atomically and durably.
pub(crate) fn write_atomic(path: &Path, data: &[u8]) -> Result<(), FsError> {
    write_durable(path, data, false)
}

/// [`write_atomic`] for a file only its owner may read (it holds a token):
/// the file is private from its first byte, never readable by others.
pub(crate) fn write_atomic_private(path: &Path, data: &[u8]) -> Result<(), FsError> {
    write_durable(path, data, true)
}

fn write_durable(path: &Path, data: &[u8], private: bool) -> Result<(), FsError> {
    let dir = parent(path);
    fs::create_dir_all(dir).map_err(FsError::at(dir))?;
    let tmp = temp_of(path);
    let mut file = create(&tmp, private)?;
    file.write_all(data).map_err(FsError::at(&tmp))?;
    file.sync_all().map_err(FsError::at(&tmp))?;
    drop(file);
    fs::rename(&tmp, path).map_err(FsError::at(path))?;
    sync_dir(dir)
}

/// Creates (truncates) a file; a private one is `0600` on Unix, whatever
/// the file was before.
fn create(path: &Path, private: bool) -> Result<File, FsError> {
    let mut options = OpenOptions::new();
    options.write(true).create(true).truncate(true);
    #[cfg(unix)]
    if private {
        use std::os::unix::fs::OpenOptionsExt;
        options.mode(0o600);
    }
    let file = options.open(path).map_err(FsError::at(path))?;
    // `mode` applies only to a new file: a stray temporary keeps its own.
    #[cfg(unix)]
    if private {
        use std::os::unix::fs::PermissionsExt;
        file.set_permissions(fs::Permissions::from_mode(0o600))
            .map_err(FsError::at(path))?;
    }
    #[cfg(not(unix))]
    let _ = private;
    Ok(file)
}

/// Removes a file durably; an absent file is not an error.
pub(crate) fn remove_durable(path: &Path) -> Result<(), FsError> {
    match fs::remove_file(path) {
        Ok(()) => sync_dir(parent(path)),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(FsError::at(path)(e)),
    }
}

/// Fsyncs a folder so that creations, renames and removals in it are
/// durable.
pub(crate) fn sync_dir(dir: &Path) -> Result<(), FsError> {
    // Folders cannot be opened for syncing on every platform; where they
    // can, a failure to sync is a real error.
    #[cfg(unix)]
    {
        let d = File::open(dir).map_err(FsError::at(dir))?;
        d.sync_all().map_err(FsError::at(dir))?;
    }
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// Opens a file for appending, creating it.
pub(crate) fn open_append(path: &Path) -> Result<File, FsError> {
    OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(FsError::at(path))
}

/// The entries of a folder that are not dotfiles, sorted by name, as
/// (path, name, is a folder); an absent folder has none.
pub(crate) fn list(dir: &Path) -> Result<Vec<(PathBuf, String, bool)>, FsError> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(FsError::at(dir)(e)),
    };
    let mut out = Vec::new();
    for entry in entries {
        let entry = entry.map_err(FsError::at(dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        let is_dir = entry
            .file_type()
            .map_err(FsError::at(entry.path()))?
            .is_dir();
        out.push((entry.path(), name, is_dir));
    }
    out.sort_by(|a, b| a.1.cmp(&b.1));
    Ok(out)
}

/// Reads a whole file.
pub(crate) fn read(path: &Path) -> Result<Vec<u8>, FsError> {
    fs::read(path).map_err(FsError::at(path))
}

/// Reads a whole file; `None` when it does not exist.
pub(crate) fn read_if_exists(path: &Path) -> Result<Option<Vec<u8>>, FsError> {
    match fs::read(path) {
        Ok(data) => Ok(Some(data)),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(FsError::at(path)(e)),
    }
}

fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

fn temp_of(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    parent(path).join(format!(".{name}.tmp"))
}

/// One operation of a batch, on a path relative to the batch's root.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Op {
    Put {
        path: String,
        data: Vec<u8>,
        private: bool,
    },
    Remove {
        path: String,
    },
}

impl Op {
    fn path(&self) -> &str {
        match self {
            Op::Put { path, .. } | Op::Remove { path } => path,
        }
    }
}

/// Why [`Batch::commit`] failed, and whether the batch happened.
#[derive(Debug, thiserror::Error)]
pub(crate) enum BatchError {
    /// Failed before the commit point: no file changed.
    #[error(transparent)]
    NotCommitted(FsError),
    /// Failed after the commit point: the batch happened, and its journal
    /// stays until the next commit or [`recover`] finishes it.
    #[error(transparent)]
    Unfinished(FsError),
}

impl BatchError {
    /// Whether the batch's changes stand (now or once its journal is
    /// replayed).
    pub(crate) fn committed(&self) -> bool {
        matches!(self, BatchError::Unfinished(_))
    }
}

impl From<BatchError> for FsError {
    fn from(e: BatchError) -> Self {
        match e {
            BatchError::NotCommitted(e) | BatchError::Unfinished(e) => e,
        }
    }
}

/// Puts and removes of files under one root folder that land together.
#[derive(Debug)]
pub(crate) struct Batch {
    root: PathBuf,
    ops: Vec<Op>,
}

impl Batch {
    /// An empty batch on `root` (the folder that holds its journal).
    pub(crate) fn new(root: &Path) -> Self {
        Batch {
            root: root.to_owned(),
            ops: Vec::new(),
        }
    }

    /// Replaces the file at `rel` (relative to the root) with `data`.
    pub(crate) fn put(&mut self, rel: &Path, data: Vec<u8>) {
        self.ops.push(Op::Put {
            path: rel_string(rel),
            data,
            private: false,
        });
    }

    /// [`Batch::put`] for a file only its owner may read (see
    /// [`write_atomic_private`]).
    pub(crate) fn put_private(&mut self, rel: &Path, data: Vec<u8>) {
        self.ops.push(Op::Put {
            path: rel_string(rel),
            data,
            private: true,
        });
    }

    /// Removes the file at `rel` (relative to the root); an absent file is
    /// not an error.
    pub(crate) fn remove(&mut self, rel: &Path) {
        self.ops.push(Op::Remove {
            path: rel_string(rel),
        });
    }

    /// The journal's bytes: what the commit point makes durable.
    pub(crate) fn encode(&self) -> Vec<u8> {
        encode(&self.ops)
    }

    /// Commits the batch (see the module header for the protocol). Later
    /// operations on the same path win, as if applied in order.
    pub(crate) fn commit(self) -> Result<(), BatchError> {
        if self.ops.is_empty() {
            return Ok(());
        }
        recover(&self.root).map_err(BatchError::NotCommitted)?;
        let journal = self.root.join(JOURNAL);
        for op in &self.ops {
            check_rel(op.path()).map_err(|m| {
                BatchError::NotCommitted(FsError::invalid(self.root.join(op.path()), m))
            })?;
        }
        let bytes = self.encode();
        if let Err(e) = write_journal(&journal, &bytes) {
            // A journal that reached the disk whole would be replayed:
            // take it back (if this fails too, it was never written).
            let _ = fs::remove_file(&journal);
            return Err(BatchError::NotCommitted(e));
        }
        finish(&self.root, &self.ops).map_err(BatchError::Unfinished)
    }
}

/// What [`recover`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Recovery {
    /// No journal.
    Clean,
    /// A complete journal, replayed: a batch that committed is now applied.
    Replayed,
    /// A torn journal, removed: its batch never committed.
    Discarded,
}

/// Finishes or discards a batch interrupted under `root`: replays a
/// complete journal (idempotent), removes a torn one.
pub(crate) fn recover(root: &Path) -> Result<Recovery, FsError> {
    let journal = root.join(JOURNAL);
    let Some(bytes) = read_if_exists(&journal)? else {
        return Ok(Recovery::Clean);
    };
    match decode(&bytes) {
        Some(ops) => {
            for op in &ops {
                check_rel(op.path()).map_err(|m| {
                    FsError::invalid(&journal, format!("batch journal: {m}: {:?}", op.path()))
                })?;
            }
            finish(root, &ops)?;
            Ok(Recovery::Replayed)
        }
        None => {
            remove_durable(&journal)?;
            Ok(Recovery::Discarded)
        }
    }
}

fn write_journal(path: &Path, bytes: &[u8]) -> Result<(), FsError> {
    let mut file = File::create(path).map_err(FsError::at(path))?;
    file.write_all(bytes).map_err(FsError::at(path))?;
    file.sync_all().map_err(FsError::at(path))?;
    sync_dir(parent(path))
}

/// Steps 3 to 5 of the protocol: apply, make durable, drop the journal.
fn finish(root: &Path, ops: &[Op]) -> Result<(), FsError> {
    let (written, folders) = apply(root, ops)?;
    flush(&written, &folders)?;
    remove_durable(&root.join(JOURNAL))
}

/// Applies the ops without fsyncing; returns the files written and every
/// folder whose entries changed (including the parents of new folders).
fn apply(root: &Path, ops: &[Op]) -> Result<(Vec<PathBuf>, Vec<PathBuf>), FsError> {
    let mut written = BTreeSet::new();
    let mut folders = BTreeSet::new();
    let mut made = BTreeSet::new();
    for op in ops {
        let path = root.join(op.path());
        let dir = parent(&path).to_owned();
        match op {
            Op::Put { data, private, .. } => {
                if !made.contains(&dir) && !dir.is_dir() {
                    // Each new folder's entry in its parent must be durable.
                    let mut d = dir.as_path();
                    while !d.is_dir() && parent(d) != d {
                        made.insert(d.to_owned());
                        folders.insert(parent(d).to_owned());
                        d = parent(d);
                    }
                    fs::create_dir_all(&dir).map_err(FsError::at(&dir))?;
                }
                let tmp = temp_of(&path);
                let mut file = create(&tmp, *private)?;
                file.write_all(data).map_err(FsError::at(&tmp))?;
                drop(file);
                fs::rename(&tmp, &path).map_err(FsError::at(&path))?;
                written.insert(path);
            }
            Op::Remove { .. } => match fs::remove_file(&path) {
                Ok(()) => {
                    written.remove(&path);
                }
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => return Err(FsError::at(&path)(e)),
            },
        }
        folders.insert(dir);
    }
    // A folder that does not exist (only removes under it) has nothing to
    // make durable.
    folders.retain(|d| d.is_dir());
    Ok((written.into_iter().collect(), folders.into_iter().collect()))
}

/// Makes the data of `files` and the entries of `folders` durable, in one
/// round: the fsyncs are issued from a few threads at once, since each one
/// mostly waits for the disk and the file system commits concurrent ones
/// together (100 files: about 100 ms one by one, under 10 ms this way).
fn flush(files: &[PathBuf], folders: &[PathBuf]) -> Result<(), FsError> {
    let jobs: Vec<(&Path, bool)> = files
        .iter()
        .map(|p| (p.as_path(), false))
        .chain(folders.iter().map(|d| (d.as_path(), true)))
        .collect();
    let sync = |&(path, is_dir): &(&Path, bool)| {
        if is_dir {
            sync_dir(path)
        } else {
            File::open(path)
                .and_then(|f| f.sync_data())
                .map_err(FsError::at(path))
        }
    };
    if jobs.len() <= 1 {
        return jobs.iter().try_for_each(sync);
    }
    let chunk = jobs.len().div_ceil(FLUSH_THREADS.min(jobs.len()));
    let sync = &sync;
    std::thread::scope(|s| {
        let workers: Vec<_> = jobs
            .chunks(chunk)
            .map(|part| s.spawn(move || part.iter().try_for_each(sync)))
            .collect();
        let mut result = Ok(());
        for w in workers {
            let r = w.join().unwrap_or_else(|_| {
                Err(FsError::invalid(
                    jobs[0].0,
                    "a flush thread panicked".into(),
                ))
            });
            if result.is_ok() {
                result = r;
            }
        }
        result
    })
}

fn rel_string(rel: &Path) -> String {
    // Components joined by `/` on every platform; a path that is not
    // plain UTF-8 is kept lossy and refused by `check_rel` at commit.
    rel.components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

/// A batch path: relative, only plain names, no newline.
fn check_rel(rel: &str) -> Result<(), String> {
    if rel.is_empty() || rel.contains('\n') || rel.contains('\u{FFFD}') {
        return Err("not a plain relative path".into());
    }
    let plain = Path::new(rel)
        .components()
        .all(|c| matches!(c, Component::Normal(_)));
    if !plain || rel.starts_with('/') {
        return Err("not a plain relative path".into());
    }
    if rel.split('/').any(|name| name == JOURNAL) {
        return Err("the batch journal cannot be a batch's own target".into());
    }
    Ok(())
}

/// The journal of `ops`:
///
/// ```text
/// fleetkb-batch 1
/// put {len} {path}
/// {len bytes}
/// private {len} {path}
/// {len bytes}
/// remove {path}
/// end {ops} {sha256 of every byte above, hex}
/// ```
fn encode(ops: &[Op]) -> Vec<u8> {
    let mut out = HEADER.to_vec();
    for op in ops {
        match op {
            Op::Put {
                path,
                data,
                private,
            } => {
                let word = if *private { "private" } else { "put" };
                out.extend_from_slice(format!("{word} {} {path}\n", data.len()).as_bytes());
                out.extend_from_slice(data);
                out.push(b'\n');
            }
            Op::Remove { path } => {
                out.extend_from_slice(format!("remove {path}\n").as_bytes());
            }
        }
    }
    let sum = hex(&Sha256::digest(&out));
    out.extend_from_slice(format!("end {} {sum}\n", ops.len()).as_bytes());
    out
}

/// The ops of a complete journal; `None` for anything else (torn, empty,
/// zero-filled, or not a journal).
fn decode(bytes: &[u8]) -> Option<Vec<Op>> {
    let body_end = bytes
        .strip_suffix(b"\n")?
        .iter()
        .rposition(|b| *b == b'\n')?
        + 1;
    let (body, end) = bytes.split_at(body_end);
    let end = std::str::from_utf8(end).ok()?.strip_suffix('\n')?;
    let mut words = end.split(' ');
    let (Some("end"), Some(count), Some(sum), None) =
        (words.next(), words.next(), words.next(), words.next())
    else {
        return None;
    };
    if sum != hex(&Sha256::digest(body)) {
        return None;
    }
    let count: usize = count.parse().ok()?;
    let mut rest = body.strip_prefix(HEADER)?;
    let mut ops = Vec::new();
    while !rest.is_empty() {
        let nl = rest.iter().position(|b| *b == b'\n')?;
        let line = std::str::from_utf8(&rest[..nl]).ok()?;
        rest = &rest[nl + 1..];
        if let Some(path) = line.strip_prefix("remove ") {
            ops.push(Op::Remove {
                path: path.to_owned(),
            });
        } else {
            let (private, put) = match line.strip_prefix("private ") {
                Some(put) => (true, put),
                None => (false, line.strip_prefix("put ")?),
            };
            let (len, path) = put.split_once(' ')?;
            let len: usize = len.parse().ok()?;
            if rest.len() < len + 1 || rest[len] != b'\n' {
                return None;
            }
            ops.push(Op::Put {
                path: path.to_owned(),
                data: rest[..len].to_vec(),
                private,
            });
            rest = &rest[len + 1..];
        }
    }
    (ops.len() == count).then_some(ops)
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(root: &Path) -> Vec<(String, Vec<u8>)> {
        fn walk(root: &Path, dir: &Path, out: &mut Vec<(String, Vec<u8>)>) {
            let mut entries: Vec<_> = fs::read_dir(dir)
                .expect("readable test folder")
                .map(|e| e.expect("entry").path())
                .collect();
            entries.sort();
            for p in entries {
                if p.is_dir() {
                    walk(root, &p, out);
                } else {
                    let rel = p
                        .strip_prefix(root)
                        .expect("under root")
                        .to_string_lossy()
                        .into_owned();
                    out.push((rel, fs::read(&p).expect("readable test file")));
                }
            }
        }
        let mut out = Vec::new();
        walk(root, root, &mut out);
        out
    }

    fn sample(root: &Path) -> Batch {
        let mut b = Batch::new(root);
        b.put(Path::new("a/one.nt"), b"new one\n".to_vec());
        b.put(Path::new("b/c/two.nt"), b"two".to_vec());
        b.remove(Path::new("a/gone.nt"));
        b.remove(Path::new("a/never.nt"));
        b.put_private(Path::new("top.toml"), Vec::new());
        b
    }

    fn seed(root: &Path) {
        fs::create_dir_all(root.join("a")).expect("mkdir");
        fs::write(root.join("a/one.nt"), b"old one\n").expect("write");
        fs::write(root.join("a/gone.nt"), b"bye\n").expect("write");
    }

    /// The files after the sample batch, committed normally.
    fn expected() -> Vec<(String, Vec<u8>)> {
        let tmp = tempfile::tempdir().expect("temp dir");
        seed(tmp.path());
        sample(tmp.path()).commit().expect("commit");
        tree(tmp.path())
    }

    #[test]
    fn journal_round_trips() {
        let b = sample(Path::new("/x"));
        assert_eq!(decode(&b.encode()), Some(b.ops.clone()));
        assert_eq!(decode(&encode(&[])), Some(Vec::new()));
    }

    #[test]
    fn a_batch_lands_and_leaves_no_journal_or_temporary() {
        let got = expected();
        let names: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["a/one.nt", "b/c/two.nt", "top.toml"]);
        assert_eq!(got[0].1, b"new one\n");
        assert_eq!(got[1].1, b"two");
    }

    #[cfg(unix)]
    #[test]
    fn a_private_put_is_never_readable_by_others() {
        use std::os::unix::fs::PermissionsExt;
        let tmp = tempfile::tempdir().expect("temp dir");
        let root = tmp.path();
        fs::write(root.join("secret"), b"old").expect("write");
        fs::set_permissions(root.join("secret"), fs::Permissions::from_mode(0o644)).expect("chmod");
        // A stray temporary from an earlier crash, readable by all.
        fs::write(root.join(".secret.tmp"), b"stray").expect("write");
        let mut b = Batch::new(root);
        b.put_private(Path::new("secret"), b"token".to_vec());
        b.commit().expect("commit");
        let mode = |name: &str| {
            fs::metadata(root.join(name))
                .expect("exists")
                .permissions()
                .mode()
                & 0o777
        };
        assert_eq!(mode("secret"), 0o600);
        write_atomic_private(&root.join("other"), b"token").expect("write");
        assert_eq!(mode("other"), 0o600);
    }

    #[test]
    fn a_torn_journal_at_every_length_changes_nothing() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let root = tmp.path();
        seed(root);
        let before = tree(root);
        let bytes = sample(root).encode();
        for len in 0..bytes.len() {
            fs::write(root.join(JOURNAL), &bytes[..len]).expect("write torn journal");
            assert_eq!(
                recover(root).expect("recover"),
                Recovery::Discarded,
                "{len}"
            );
            assert_eq!(tree(root), before, "torn at {len}");
        }
        // Same length, but a flipped byte or zeros (lost data blocks).
        for bad in [
            {
                let mut b = bytes.clone();
                b[HEADER.len() + 5] ^= 1;
                b
            },
            vec![0; bytes.len()],
        ] {
            fs::write(root.join(JOURNAL), &bad).expect("write bad journal");
            assert_eq!(recover(root).expect("recover"), Recovery::Discarded);
            assert_eq!(tree(root), before);
        }
    }

    #[test]
    fn a_complete_journal_is_replayed_at_every_stage_and_twice() {
        let want = expected();
        let tmp = tempfile::tempdir().expect("temp dir");
        let root = tmp.path();
        let b = sample(root);
        let bytes = b.encode();
        // A crash after the commit point, with the first k ops applied.
        for k in 0..=b.ops.len() {
            let _ = fs::remove_dir_all(root.join("a"));
            let _ = fs::remove_dir_all(root.join("b"));
            let _ = fs::remove_file(root.join("top.toml"));
            seed(root);
            apply(root, &b.ops[..k]).expect("partial apply");
            fs::write(root.join(JOURNAL), &bytes).expect("journal");
            assert_eq!(recover(root).expect("replay"), Recovery::Replayed);
            assert_eq!(tree(root), want, "crash after {k} ops");
            assert_eq!(recover(root).expect("again"), Recovery::Clean);
            // The same journal replayed over its own result.
            fs::write(root.join(JOURNAL), &bytes).expect("journal");
            assert_eq!(recover(root).expect("replay twice"), Recovery::Replayed);
            assert_eq!(tree(root), want, "replayed twice after {k} ops");
        }
    }

    #[test]
    fn a_journal_left_by_a_failed_commit_is_finished_before_the_next() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let root = tmp.path();
        let mut first = Batch::new(root);
        first.put(Path::new("x/one"), b"1".to_vec());
        fs::write(root.join(JOURNAL), first.encode()).expect("journal");
        let mut second = Batch::new(root);
        second.put(Path::new("x/two"), b"2".to_vec());
        second.commit().expect("commit");
        let names: Vec<String> = tree(root).into_iter().map(|(n, _)| n).collect();
        assert_eq!(names, ["x/one", "x/two"]);
    }

    #[test]
    fn later_ops_on_a_path_win() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let root = tmp.path();
        let mut b = Batch::new(root);
        b.put(Path::new("f"), b"1".to_vec());
        b.remove(Path::new("f"));
        b.put(Path::new("g"), b"1".to_vec());
        b.put(Path::new("g"), b"2".to_vec());
        b.commit().expect("commit");
        assert_eq!(tree(root), [("g".to_owned(), b"2".to_vec())]);
    }

    #[test]
    fn bad_paths_are_refused_before_anything_changes() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let root = tmp.path();
        for bad in ["../escape", "/abs", "a/../b", "", JOURNAL] {
            let mut b = Batch::new(root);
            b.put(Path::new("fine"), b"x".to_vec());
            b.put(Path::new(bad), b"x".to_vec());
            let e = b.commit().expect_err(bad);
            assert!(!e.committed(), "{bad}");
            assert!(tree(root).is_empty(), "{bad}");
        }
        // A journal with a valid checksum but a hostile path is an error
        // that names the journal, and nothing is applied.
        let ops = [Op::Put {
            path: "../escape".into(),
            data: b"x".to_vec(),
            private: false,
        }];
        fs::write(root.join(JOURNAL), encode(&ops)).expect("journal");
        let e = recover(root).expect_err("hostile journal");
        assert_eq!(e.path, root.join(JOURNAL));
        assert!(e.to_string().contains("batch journal"), "{e}");
        assert!(!tmp.path().parent().expect("parent").join("escape").exists());
    }

    #[test]
    fn a_root_that_is_a_file_fails_before_the_commit_point() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let root = tmp.path().join("file");
        fs::write(&root, b"not a folder").expect("write");
        let mut b = Batch::new(&root);
        b.put(Path::new("x"), b"1".to_vec());
        let e = b.commit().expect_err("root is a file");
        assert!(!e.committed());
        assert_eq!(fs::read(&root).expect("read"), b"not a folder");
    }
}
