//! Folding packs together (see the invariants in [`super`]).

use super::pack::{
    PackFiles, PackOut, crc32, crc32_continue, entry_header, list_packs, ofs_delta_base,
    ofs_delta_offset, orphan_files, pack_index, pack_object_header, read_pack_index, sync_dir,
    zlib_stored,
};
use super::writer::RepoWriter;
use super::{RepoError, io_err};
use git2::{ObjectType, Oid, Repository};
use std::collections::HashMap;
use std::fs::File;
use std::io::Write;

impl RepoWriter<'_> {
    /// Folds packs together when there are more than `threshold` of them;
    /// call between batches (objects made since the last flush are not in
    /// any pack yet, so nothing happens while there are some).
    pub fn repack_if_needed(&mut self, threshold: usize) -> Result<Option<RepackStats>, RepoError> {
        if self.packs <= threshold.max(1) || !self.pending.is_empty() {
            return Ok(None);
        }
        self.repack(RepackStop::Done).map(Some)
    }

    /// Folds the small packs (all of them but a geometric run of large ones)
    /// into one new pack, durably, then removes them. Entries are copied as
    /// they are stored (deltas keep their base, at its new place), so a
    /// repack costs a copy of the folded bytes, not a recompression.
    /// `stop` ends it early, as a crash would (for tests).
    fn repack(&mut self, stop: RepackStop) -> Result<RepackStats, RepoError> {
        let started = std::time::Instant::now();
        let dir = self.path.join("objects").join("pack");
        let mut packs = list_packs(&dir)?;
        // Leftovers of an interrupted write or repack: unindexed, unread.
        for orphan in orphan_files(&dir)? {
            std::fs::remove_file(&orphan).map_err(io_err(&orphan))?;
        }
        let fold = packs_to_fold(&mut packs);
        let mut indexes = Vec::with_capacity(fold.len());
        let mut unique: HashMap<Oid, ()> = HashMap::new();
        for p in &fold {
            let idx = read_pack_index(&p.idx)?;
            for (id, _, _) in &idx {
                unique.insert(*id, ());
            }
            indexes.push(idx);
        }
        let count = u32::try_from(unique.len())
            .map_err(|_| self.damaged("too many objects to repack".into()))?;
        drop(unique);
        let tmp_pack = dir.join("tmp_repack_pack");
        let mut out = PackOut::create(&tmp_pack)?;
        let mut header = Vec::with_capacity(12);
        header.extend_from_slice(b"PACK");
        header.extend_from_slice(&2u32.to_be_bytes());
        header.extend_from_slice(&count.to_be_bytes());
        out.write(&header)?;
        // Per object written: its offset in the new pack and delta depth.
        let mut written: HashMap<Oid, (u64, u32)> = HashMap::with_capacity(count as usize);
        let mut index: Vec<(Oid, u32, u64)> = Vec::with_capacity(count as usize);
        let mut entry = Vec::new();
        for (p, idx) in fold.iter().zip(indexes) {
            self.copy_pack(p, idx, &mut out, &mut written, &mut index, &mut entry)?;
        }
        if index.len() != count as usize {
            return Err(self.damaged(format!("repack wrote {} objects of {count}", index.len())));
        }
        let (checksum, bytes) = out.finish()?;
        let idx_bytes = pack_index(&mut index, &checksum);
        let name = crate::config::hex(&checksum);
        let tmp_idx = dir.join("tmp_repack_idx");
        {
            let mut f = File::create(&tmp_idx).map_err(io_err(&tmp_idx))?;
            f.write_all(&idx_bytes).map_err(io_err(&tmp_idx))?;
            f.sync_all().map_err(io_err(&tmp_idx))?;
        }
        if stop == RepackStop::BeforeRename {
            return Ok(RepackStats::default());
        }
        let new_pack = dir.join(format!("pack-{name}.pack"));
        std::fs::rename(&tmp_pack, &new_pack).map_err(io_err(&new_pack))?;
        if stop == RepackStop::BetweenRenames {
            return Ok(RepackStats::default());
        }
        let new_idx = dir.join(format!("pack-{name}.idx"));
        std::fs::rename(&tmp_idx, &new_idx).map_err(io_err(&new_idx))?;
        // The new pack is durable before any old one goes.
        sync_dir(&dir)?;
        let mut removed = 0;
        for p in &fold {
            if p.pack == new_pack {
                continue;
            }
            if stop == RepackStop::MidRemoval && removed * 2 >= fold.len() {
                return Ok(RepackStats::default());
            }
            // The index first: a reader that has not loaded it never sees
            // the pack; one that has either has the pack open or skips it.
            for f in [&p.idx, &p.pack] {
                std::fs::remove_file(f).map_err(io_err(f))?;
            }
            removed += 1;
        }
        sync_dir(&dir)?;
        self.packs = list_packs(&dir)?.len();
        self.fresh = Some(Repository::open_bare(&self.path)?);
        Ok(RepackStats {
            folded: fold.len(),
            objects: count as usize,
            bytes,
            packs_after: self.packs,
            elapsed: started.elapsed(),
        })
    }

    /// Copies one pack's entries into the new pack, skipping objects it
    /// already has and re-pointing each delta at its base's new offset.
    fn copy_pack(
        &self,
        p: &PackFiles,
        mut idx: Vec<(Oid, u32, u64)>,
        out: &mut PackOut,
        written: &mut HashMap<Oid, (u64, u32)>,
        index: &mut Vec<(Oid, u32, u64)>,
        entry: &mut Vec<u8>,
    ) -> Result<(), RepoError> {
        use std::io::Read;
        idx.sort_unstable_by_key(|e| e.2);
        let file = File::open(&p.pack).map_err(io_err(&p.pack))?;
        let len = file.metadata().map_err(io_err(&p.pack))?.len();
        let mut r = std::io::BufReader::with_capacity(1 << 20, file);
        let mut head = [0u8; 12];
        r.read_exact(&mut head).map_err(io_err(&p.pack))?;
        let damaged = |m: String| RepoError::Damaged {
            path: p.pack.clone(),
            message: m,
        };
        if &head[..4] != b"PACK"
            || u32::from_be_bytes([head[8], head[9], head[10], head[11]]) as usize != idx.len()
        {
            return Err(damaged("pack header does not match its index".into()));
        }
        let at_offset: HashMap<u64, Oid> = idx.iter().map(|(id, _, off)| (*off, *id)).collect();
        let mut pos = 12u64;
        for (i, (id, crc, off)) in idx.iter().enumerate() {
            let end = idx.get(i + 1).map_or(len.saturating_sub(20), |e| e.2);
            if *off != pos || end <= *off {
                return Err(damaged(format!(
                    "entry {id} at {off} is not where expected"
                )));
            }
            entry.resize((end - off) as usize, 0);
            r.read_exact(entry).map_err(io_err(&p.pack))?;
            pos = end;
            if crc32(entry) != *crc {
                return Err(damaged(format!("entry {id} fails its CRC")));
            }
            if written.contains_key(id) {
                continue;
            }
            let start = out.pos;
            let (kind, header_len) =
                entry_header(entry).ok_or_else(|| damaged(format!("entry {id} has no header")))?;
            if (1..=4).contains(&kind) {
                // A whole object: copied byte for byte, CRC unchanged.
                out.write(entry)?;
                index.push((*id, *crc, start));
                written.insert(*id, (start, 0));
                continue;
            }
            if kind == 6 {
                let (ofs, ofs_len) = ofs_delta_base(&entry[header_len..])
                    .ok_or_else(|| damaged(format!("entry {id} has a bad delta offset")))?;
                let base = off
                    .checked_sub(ofs)
                    .and_then(|b| at_offset.get(&b))
                    .and_then(|b| written.get(b));
                if let Some(&(base_at, base_depth)) = base
                    && base_depth < MAX_DELTA_DEPTH
                {
                    let mut head = entry[..header_len].to_vec();
                    ofs_delta_offset(&mut head, start - base_at);
                    let data = &entry[header_len + ofs_len..];
                    out.write(&head)?;
                    out.write(data)?;
                    index.push((*id, crc32_continue(crc32(&head), data), start));
                    written.insert(*id, (start, base_depth + 1));
                    continue;
                }
            }
            // A REF_DELTA, or a chain grown too deep: stored whole.
            let odb = self.repo().odb()?;
            let object = odb.read(*id)?;
            let kind = match object.kind() {
                ObjectType::Commit => 1,
                ObjectType::Tree => 2,
                ObjectType::Blob => 3,
                ObjectType::Tag => 4,
                other => return Err(damaged(format!("{id} is a {other}"))),
            };
            let mut whole = Vec::with_capacity(object.len() + 32);
            pack_object_header(&mut whole, kind, object.len() as u64);
            zlib_stored(&mut whole, object.data());
            out.write(&whole)?;
            index.push((*id, crc32(&whole), start));
            written.insert(*id, (start, 0));
        }
        Ok(())
    }
}

/// Pack count above which the writer folds packs together: every object
/// lookup searches each pack's index in turn, so reads, restart and clones
/// slow down with the count; a repack costs a copy of the folded packs.
pub const REPACK_THRESHOLD: usize = 64;

/// Longest delta chain a repack makes (a delta whose base is itself a
/// delta, when an object was in two packs); longer ones are stored whole.
const MAX_DELTA_DEPTH: u32 = 16;

/// Where a repack stops, as a crash would there (tests only).
#[cfg_attr(not(test), allow(dead_code))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RepackStop {
    BeforeRename,
    BetweenRenames,
    MidRemoval,
    Done,
}

/// What one repack did.
#[derive(Debug, Clone, Default)]
pub struct RepackStats {
    /// Packs folded into the new one.
    pub folded: usize,
    /// Objects in the new pack.
    pub objects: usize,
    /// Bytes of the new pack.
    pub bytes: u64,
    /// Packs in the folder afterwards.
    pub packs_after: usize,
    pub elapsed: std::time::Duration,
}

/// The packs to fold, smallest first: all but the large ones that form a
/// geometric run (each at least twice the size of everything smaller), so
/// a repack copies recent small packs, not the whole history every time.
/// At least two packs are folded.
pub(super) fn packs_to_fold(packs: &mut Vec<PackFiles>) -> Vec<PackFiles> {
    let mut acc = 0u64;
    let mut k = 0;
    while k < packs.len() && (k < 2 || packs[k].size < 2 * acc) {
        acc += packs[k].size;
        k += 1;
    }
    packs.drain(..k).collect()
}

#[cfg(test)]
mod tests {
    use super::super::objects::{Kind, object_id};
    use super::super::{Author, MAIN_REF, blob_at, open, open_or_init, read_refs, robot_ref};
    use super::*;
    use std::collections::BTreeMap;
    use std::path::Path;
    use std::sync::Arc;

    fn git_ok(dir: &Path, args: &[&str]) {
        if let Ok(out) = std::process::Command::new("git")
            .args(args)
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .env("GIT_CONFIG_NOSYSTEM", "1")
            .current_dir(dir)
            .output()
        {
            assert!(
                out.status.success(),
                "git {args:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }

    /// `packs` flushes of two commits each: a growing folder (so the second
    /// tree of a pack is a delta), blobs that recur in many packs, and a
    /// revert that makes a tree recur. Returns the refs.
    fn many_packs(
        w: &mut RepoWriter<'_>,
        packs: usize,
        repack_at: Option<usize>,
    ) -> BTreeMap<String, Oid> {
        let author = Author {
            name: "r1".into(),
            email: "r1@x.invalid".into(),
            time: 1_700_000_000,
        };
        let mut tree = w.empty_tree().expect("empty");
        let mut parents = Vec::new();
        let mut refs = BTreeMap::new();
        for p in 0..packs {
            for half in 0..2 {
                let n = p * 2 + half;
                let fresh = w
                    .blob(format!("<http://x/{n}> <http://x/p> \"{n}\" .\n").as_bytes())
                    .expect("blob");
                let shared = w
                    .blob(format!("shared {}\n", n % 5).as_bytes())
                    .expect("blob");
                let mut changes = vec![
                    (format!("experiences/e-{n:05}.nt"), Some(fresh)),
                    (format!("actions/a-{}.nt", n % 7), Some(shared)),
                ];
                if n % 9 == 8 {
                    // Undo the previous commit's new item: a recurring tree.
                    changes.push((format!("experiences/e-{:05}.nt", n - 1), None));
                }
                tree = w.update_tree(tree, &changes).expect("tree");
                let c = w
                    .commit(tree, &parents, &author, &format!("c{n}\n"))
                    .expect("commit");
                parents = vec![c];
                refs.insert(MAIN_REF.to_owned(), c);
                refs.insert(robot_ref(&format!("r{}", n % 3)), c);
            }
            w.flush(&refs).expect("flush");
            if let Some(t) = repack_at {
                w.repack_if_needed(t).expect("repack");
            }
        }
        refs
    }

    /// Every object id in the folder's pack indexes.
    fn all_ids(path: &Path) -> std::collections::BTreeSet<Oid> {
        let mut out = std::collections::BTreeSet::new();
        for p in list_packs(&path.join("objects/pack")).expect("packs") {
            out.extend(
                read_pack_index(&p.idx)
                    .expect("idx")
                    .into_iter()
                    .map(|e| e.0),
            );
        }
        out
    }

    /// Each object readable through a new handle, its bytes hashing to its id.
    fn check_readable(path: &Path, ids: &std::collections::BTreeSet<Oid>) {
        let repo = open(path).expect("open");
        let odb = repo.odb().expect("odb");
        for id in ids {
            let o = odb.read(*id).expect("object readable");
            let kind = match o.kind() {
                ObjectType::Commit => Kind::Commit,
                ObjectType::Tree => Kind::Tree,
                ObjectType::Blob => Kind::Blob,
                other => panic!("unexpected {other}"),
            };
            assert_eq!(object_id(kind, o.data()), *id);
        }
    }

    #[test]
    fn a_repack_stopped_anywhere_leaves_every_object_refs_and_fsck_intact() {
        for stop in [
            RepackStop::BeforeRename,
            RepackStop::BetweenRenames,
            RepackStop::MidRemoval,
            RepackStop::Done,
        ] {
            let dir = tempfile::tempdir().expect("temp dir");
            let path = dir.path().join("f.git");
            let (repo, _) = open_or_init(&path).expect("init");
            let mut w = RepoWriter::new(&repo).expect("writer");
            let refs = many_packs(&mut w, 12, None);
            let ids = all_ids(&path);
            assert_eq!(w.pack_count(), 12);
            w.repack(stop).expect("repack");
            // As after a crash: a new process, a new handle.
            check_readable(&path, &ids);
            assert_eq!(
                read_refs(&open(&path).expect("open")).expect("refs"),
                refs,
                "{stop:?}"
            );
            git_ok(&path, &["fsck", "--full", "--strict", "--no-dangling"]);
            // The next repack folds whatever the stop left.
            let mut w = RepoWriter::new(&repo).expect("writer");
            w.repack(RepackStop::Done).expect("repack again");
            assert_eq!(
                list_packs(&path.join("objects/pack")).expect("packs").len(),
                1,
                "{stop:?}"
            );
            assert_eq!(all_ids(&path), ids, "{stop:?}");
            check_readable(&path, &ids);
            git_ok(&path, &["fsck", "--full", "--strict", "--no-dangling"]);
            let leftovers: Vec<_> = std::fs::read_dir(path.join("objects/pack"))
                .expect("dir")
                .filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| !n.starts_with("pack-"))
                .collect();
            assert!(leftovers.is_empty(), "{stop:?}: {leftovers:?}");
        }
    }

    #[test]
    fn pack_count_stays_bounded_and_a_clone_works() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("f.git");
        let (repo, _) = open_or_init(&path).expect("init");
        let mut w = RepoWriter::new(&repo).expect("writer");
        let mut max = 0;
        let mut refs = BTreeMap::new();
        for _ in 0..4 {
            refs = many_packs(&mut w, 50, Some(REPACK_THRESHOLD));
            max = max.max(w.pack_count());
        }
        let packs = list_packs(&path.join("objects/pack")).expect("packs").len();
        assert_eq!(packs, w.pack_count());
        assert!(max <= REPACK_THRESHOLD + 1, "{max} packs");
        assert!(packs < 200, "{packs} packs after 200 flushes");
        check_readable(&path, &all_ids(&path));
        // Reads through the writer see the repacked objects.
        let head = refs[MAIN_REF];
        let tree = w.repo().find_commit(head).expect("head").tree_id();
        assert!(
            blob_at(w.repo(), tree, "actions/a-0.nt")
                .expect("lookup")
                .is_some()
        );
        git_ok(&path, &["fsck", "--full", "--strict"]);
        // The folded packs kept their deltas (git checks each entry too).
        let biggest = list_packs(&path.join("objects/pack"))
            .expect("packs")
            .pop()
            .expect("a pack");
        if let Ok(out) = std::process::Command::new("git")
            .arg("verify-pack")
            .arg("-v")
            .arg(&biggest.idx)
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .output()
        {
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(text.contains("chain length = 1:"), "{text}");
        }
        git_ok(
            dir.path(),
            &["clone", "--quiet", "--bare", "--no-local", "f.git", "c.git"],
        );
        git_ok(&dir.path().join("c.git"), &["fsck", "--full", "--strict"]);
    }

    #[test]
    fn readers_with_their_own_handles_never_miss_during_repacks() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("f.git");
        let (repo, _) = open_or_init(&path).expect("init");
        let mut w = RepoWriter::new(&repo).expect("writer");
        many_packs(&mut w, 30, None);
        let ids: Vec<Oid> = all_ids(&path).into_iter().collect();
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let mut readers = Vec::new();
        for t in 0..3 {
            let (path, ids, stop) = (path.clone(), ids.clone(), Arc::clone(&stop));
            readers.push(std::thread::spawn(move || {
                // Handles opened before the repack, used throughout.
                let repo = open(&path).expect("open");
                let mut reads = 0u64;
                let mut k = t;
                while !stop.load(std::sync::atomic::Ordering::Acquire)
                    || reads < 3 * ids.len() as u64
                {
                    let id = ids[k % ids.len()];
                    repo.odb()
                        .expect("odb")
                        .read(id)
                        .unwrap_or_else(|e| panic!("{id} missed during a repack: {e}"));
                    k += 7;
                    reads += 1;
                }
                reads
            }));
        }
        for _ in 0..5 {
            // More packs, then fold them, while the readers read.
            many_packs(&mut w, 8, None);
            w.repack(RepackStop::Done).expect("repack");
        }
        stop.store(true, std::sync::atomic::Ordering::Release);
        for r in readers {
            assert!(r.join().expect("reader") > 0);
        }
    }
}
