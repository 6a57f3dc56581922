//! Folding packs together (see the invariants in [`super`]).
//!
//! When: above [`REPACK_THRESHOLD`] packs, or when the packs besides the
//! largest hold more than a quarter of its bytes (each push's pack holds
//! the whole new version of what it changed; folding turns those into
//! deltas, so storage follows the changes, not the versions). Never without
//! the free space the new pack needs (the folded bytes plus a quarter and
//! 1 MiB), and after a failure not again before a back-off (1 s, doubling
//! to 5 min), so a full disk is not filled again by a temporary pack.

use super::deltas::{Group, base_index, plan};
use super::objects::TreeObj;
use super::pack::{
    PackFiles, PackOut, REPACK_LEVEL, blob_delta, crc32, crc32_continue, entry_header, entry_size,
    free_space, inflate, list_packs, ofs_delta_base, ofs_delta_offset, orphan_files, pack_index,
    pack_object_header, read_pack_index, starts_stored, sync_dir, tree_delta, write_temp, zlib,
};
use super::writer::RepoWriter;
use super::{RepoError, io_err};
use git2::{ObjectType, Oid, Repository};
use std::collections::{HashMap, HashSet};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// When a repack may next be tried after failures.
#[derive(Debug, Default)]
pub(super) struct Backoff {
    failures: u32,
    not_before: Option<Instant>,
}

/// The first wait after a failed repack; it doubles up to [`BACKOFF_MAX`].
const BACKOFF_FIRST: Duration = Duration::from_secs(1);
const BACKOFF_MAX: Duration = Duration::from_secs(300);

impl Backoff {
    fn ready(&self) -> bool {
        self.not_before.is_none_or(|t| Instant::now() >= t)
    }

    fn failed(&mut self) -> Duration {
        let wait = BACKOFF_FIRST
            .saturating_mul(1 << self.failures.min(16))
            .min(BACKOFF_MAX);
        self.failures += 1;
        self.not_before = Some(Instant::now() + wait);
        wait
    }

    fn succeeded(&mut self) {
        *self = Backoff::default();
    }
}

/// Whether packs of these sizes call for a repack at `threshold` packs.
fn due(sizes: &[u64], threshold: usize) -> bool {
    if sizes.len() < 2 {
        return false;
    }
    let largest = sizes.iter().copied().max().unwrap_or(0);
    let rest: u64 = sizes.iter().sum::<u64>() - largest;
    sizes.len() > threshold.max(1) || rest > (largest / 4).max(REPACK_MIN_REST)
}

/// Bytes the packs besides the largest must pass before their size alone
/// calls for a repack (below it, only the count does).
const REPACK_MIN_REST: u64 = 64 << 10;

/// Free bytes a repack of `bytes` needs.
fn room_needed(bytes: u64) -> u64 {
    bytes + bytes / 4 + (1 << 20)
}

impl RepoWriter<'_> {
    /// Folds packs together when they call for it (see the module
    /// documentation); call between batches (objects made since the last
    /// flush are not in any pack yet, so nothing happens while there are
    /// some). `Ok(None)`: nothing was due, or it waits for its back-off.
    /// An error left the repository as it was, and starts a back-off.
    pub fn repack_if_needed(&mut self, threshold: usize) -> Result<Option<RepackStats>, RepoError> {
        if self.background.is_some()
            || !self.pending.is_empty()
            || !due(&self.pack_sizes, threshold)
            || !self.repack_backoff.ready()
        {
            return Ok(None);
        }
        let result = self.repack(RepackStop::Done);
        self.note_outcome(result).map(Some)
    }

    /// Folds the small packs (all of them but a geometric run of large ones)
    /// into one new pack, durably, then removes them (see [`Folder::fold`]),
    /// on the writer's thread. `stop` ends it early, as a crash would (for
    /// tests).
    pub(super) fn repack(&mut self, stop: RepackStop) -> Result<RepackStats, RepoError> {
        let fold = self.packs_due_for_folding()?;
        let stats = Folder::open(&self.path)?.fold(fold, stop)?;
        if stop != RepackStop::Done {
            return Ok(stats);
        }
        self.folded(stats)
    }

    /// Starts folding packs on a thread of its own when a repack is due
    /// (as [`RepoWriter::repack_if_needed`] decides), so that pushes do not
    /// wait for it, and collects the one that has finished: `Ok(Some)` once
    /// it is done, an error if it failed (a back-off starts). Only one runs
    /// at a time; it folds the packs chosen when it started, so the packs
    /// the writer adds meanwhile are left for the next one. Above twice
    /// `threshold` packs, the writer waits for the running one, so the
    /// count stays bounded however fast pushes come.
    pub fn repack_in_background(
        &mut self,
        threshold: usize,
    ) -> Result<Option<RepackStats>, RepoError> {
        if let Some(running) = &self.background {
            if !running.is_finished() && self.pack_sizes.len() <= 2 * threshold.max(1) {
                return Ok(None);
            }
            let joined = self
                .background
                .take()
                .map(|t| t.join())
                .unwrap_or_else(|| Ok(Err(self.damaged("no repack was running".into()))));
            let result = joined
                .unwrap_or_else(|_| Err(self.damaged("the repack thread panicked".into())))
                .and_then(|stats| self.folded(stats));
            return self.note_outcome(result).map(Some);
        }
        if !self.pending.is_empty()
            || !due(&self.pack_sizes, threshold)
            || !self.repack_backoff.ready()
        {
            return Ok(None);
        }
        let started = self.packs_due_for_folding().and_then(|fold| {
            let folder = Folder::open(&self.path)?;
            std::thread::Builder::new()
                .name("repack".into())
                .spawn(move || folder.fold(fold, RepackStop::Done))
                .map_err(io_err(&self.path))
        });
        match started {
            Ok(thread) => {
                self.background = Some(thread);
                Ok(None)
            }
            Err(e) => self.note_outcome(Err(e)).map(Some),
        }
    }

    /// Whether a repack runs on its own thread (see
    /// [`RepoWriter::repack_in_background`]).
    pub fn repacking(&self) -> bool {
        self.background.is_some()
    }

    /// Waits for the repack running on its own thread, if any (the writer
    /// stops; its packs must not change under a new writer's start).
    pub(super) fn wait_for_repack(&mut self) {
        if let Some(t) = self.background.take() {
            let _ = t.join();
        }
    }

    /// Starts or resets the back-off after a repack's outcome.
    fn note_outcome(
        &mut self,
        result: Result<RepackStats, RepoError>,
    ) -> Result<RepackStats, RepoError> {
        match result {
            Ok(stats) => {
                self.repack_backoff.succeeded();
                Ok(stats)
            }
            Err(e) => {
                let wait = self.repack_backoff.failed();
                tracing::warn!(repository = %self.path.display(), error = %e, retry_in_s = wait.as_secs(), "repack failed or has no room; the packs stay as they are");
                Err(e)
            }
        }
    }

    /// The packs a repack would fold now, after removing what interrupted
    /// writes and repacks left. Only ever called on the writer's thread with
    /// no repack running: nothing else makes those files, so none is in use.
    fn packs_due_for_folding(&mut self) -> Result<Vec<PackFiles>, RepoError> {
        let dir = self.path.join("objects").join("pack");
        let mut packs = list_packs(&dir)?;
        for orphan in orphan_files(&dir)? {
            std::fs::remove_file(&orphan).map_err(io_err(&orphan))?;
        }
        Ok(packs_to_fold(&mut packs))
    }

    /// After a fold: the packs as they are now (the folded ones gone, the
    /// writer's new ones there), and a fresh read handle (the old one keeps
    /// the removed packs open, holding their space).
    fn folded(&mut self, mut stats: RepackStats) -> Result<RepackStats, RepoError> {
        let dir = self.path.join("objects").join("pack");
        self.pack_sizes = list_packs(&dir)?.iter().map(|p| p.size).collect();
        self.handle = Repository::open_bare(&self.path)?;
        stats.packs_after = self.pack_sizes.len();
        Ok(stats)
    }
}

/// The part of a repack that needs nothing of the writer: it reads through
/// a handle of its own and touches only the packs it is given and its own
/// temporary files (`tmp_repack_*`), so it may run on its own thread while
/// the writer adds packs.
pub(super) struct Folder {
    handle: Repository,
    path: PathBuf,
}

impl Folder {
    fn open(path: &Path) -> Result<Folder, RepoError> {
        Ok(Folder {
            handle: Repository::open_bare(path)?,
            path: path.to_owned(),
        })
    }

    fn repo(&self) -> &Repository {
        &self.handle
    }

    fn damaged(&self, message: String) -> RepoError {
        RepoError::Damaged {
            path: self.path.clone(),
            message,
        }
    }

    /// Folds `fold` into one new pack, durably, then removes them. Versions
    /// of a path become deltas of earlier ones ([`super::deltas`]); other
    /// entries are copied as they are stored (deltas keep their base, at
    /// its new place; stored, uncompressed ones of older hubs are
    /// compressed). `stop` ends it early, as a crash would (for tests).
    /// `packs_after` is left for the writer to count.
    fn fold(&self, fold: Vec<PackFiles>, stop: RepackStop) -> Result<RepackStats, RepoError> {
        let started = Instant::now();
        let dir = self.path.join("objects").join("pack");
        let folded_bytes: u64 = fold.iter().map(|p| p.size).sum();
        let needed = room_needed(folded_bytes);
        if let Some(free) = free_space(&dir)
            && free < needed
        {
            return Err(RepoError::NoRoomToRepack {
                path: dir,
                needed,
                free,
            });
        }
        let mut indexes = Vec::with_capacity(fold.len());
        let mut unique: HashSet<Oid> = HashSet::new();
        for p in &fold {
            let idx = read_pack_index(&p.idx)?;
            unique.extend(idx.iter().map(|e| e.0));
            indexes.push(idx);
        }
        let count = u32::try_from(unique.len())
            .map_err(|_| self.damaged("too many objects to repack".into()))?;
        let groups = plan(self.repo(), &unique)?;
        drop(unique);
        // Removed on any failure below (the guard's drop), so a full disk
        // is not left full.
        let mut out = PackOut::create(&dir.join("tmp_repack_pack"))?;
        let mut header = Vec::with_capacity(12);
        header.extend_from_slice(b"PACK");
        header.extend_from_slice(&2u32.to_be_bytes());
        header.extend_from_slice(&count.to_be_bytes());
        out.write(&header)?;
        let mut w = Written {
            at: HashMap::with_capacity(count as usize),
            index: Vec::with_capacity(count as usize),
            deltified: 0,
        };
        let src = Sources::new(&fold, &indexes)?;
        for g in &groups {
            self.write_group(g, &src, &mut out, &mut w)?;
        }
        drop(src);
        let mut entry = Vec::new();
        for (p, idx) in fold.iter().zip(indexes) {
            self.copy_pack(p, idx, &mut out, &mut w, &mut entry)?;
        }
        if w.index.len() != count as usize {
            return Err(self.damaged(format!("repack wrote {} objects of {count}", w.index.len())));
        }
        let (tmp_pack, checksum, bytes) = out.finish()?;
        let idx_bytes = pack_index(&mut w.index, &checksum);
        let name = crate::config::hex(&checksum);
        let tmp_idx = write_temp(dir.join("tmp_repack_idx"), &idx_bytes)?;
        if stop == RepackStop::BeforeRename {
            tmp_pack.kept();
            tmp_idx.kept();
            return Ok(RepackStats::default());
        }
        let new_pack = dir.join(format!("pack-{name}.pack"));
        tmp_pack.rename_to(&new_pack)?;
        if stop == RepackStop::BetweenRenames {
            tmp_idx.kept();
            return Ok(RepackStats::default());
        }
        let new_idx = dir.join(format!("pack-{name}.idx"));
        if let Err(e) = tmp_idx.rename_to(&new_idx) {
            if !fold.iter().any(|p| p.pack == new_pack) {
                let _ = std::fs::remove_file(&new_pack);
            }
            return Err(e);
        }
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
        Ok(RepackStats {
            folded: fold.len(),
            folded_bytes,
            objects: count as usize,
            deltified: w.deltified,
            bytes,
            packs_after: 0,
            elapsed: started.elapsed(),
        })
    }

    /// Writes one path's versions: the first whole, each other as a delta
    /// of its base version ([`base_index`]) when that is less than half its
    /// size and the chain stays within [`MAX_DELTA_DEPTH`]. An entry that is
    /// already stored that way (a version folded before, at the same index)
    /// is copied, not recomputed, so folding small packs onto a pack of a
    /// path's versions costs the new versions only.
    fn write_group(
        &self,
        g: &Group,
        src: &Sources,
        out: &mut PackOut,
        w: &mut Written,
    ) -> Result<(), RepoError> {
        let odb = self.repo().odb()?;
        // Per level t: the latest version whose index is a multiple of 16^t,
        // and its bytes once read.
        let mut last: Vec<(Oid, Option<Arc<[u8]>>)> = Vec::new();
        let mut entry = Vec::new();
        let mut delta = Vec::new();
        let levels_of = |k: usize| {
            let all = 1 + (usize::BITS as usize) / 4;
            if k == 0 {
                all
            } else {
                (1 + (k.trailing_zeros() / 4) as usize).min(all)
            }
        };
        for (k, id) in g.versions.iter().enumerate() {
            let start = out.pos;
            let stored = src.entry(*id)?;
            let mut data: Option<Arc<[u8]>> = None;
            let mut written = None;
            if k == 0 {
                if let Some((kind, head_len, bytes, _)) = &stored
                    && (1..=4).contains(kind)
                    && !starts_stored(&bytes[*head_len..])
                {
                    out.write(bytes)?;
                    written = Some((crc32(bytes), 0));
                }
            } else {
                let level = ((k.trailing_zeros() / 4) as usize).min(last.len() - 1);
                let base_id = last[level].0;
                debug_assert_eq!(g.versions[base_index(k)], base_id);
                if let Some(&(base_at, base_depth)) = w.at.get(&base_id)
                    && base_depth < MAX_DELTA_DEPTH
                {
                    if let Some((6, head_len, bytes, Some(was))) = &stored
                        && *was == base_id
                    {
                        // Already a delta of this base: re-point it.
                        let (_, ofs_len) =
                            ofs_delta_base(&bytes[*head_len..]).ok_or_else(|| {
                                self.damaged(format!("entry {id} has a bad delta offset"))
                            })?;
                        let mut head = bytes[..*head_len].to_vec();
                        ofs_delta_offset(&mut head, start - base_at);
                        let rest = &bytes[head_len + ofs_len..];
                        out.write(&head)?;
                        out.write(rest)?;
                        written = Some((crc32_continue(crc32(&head), rest), base_depth + 1));
                    } else {
                        let base = match &last[level].1 {
                            Some(b) => Arc::clone(b),
                            None => {
                                let b: Arc<[u8]> = odb.read(base_id)?.data().into();
                                last[level].1 = Some(Arc::clone(&b));
                                b
                            }
                        };
                        let target: Arc<[u8]> = odb.read(*id)?.data().into();
                        delta.clear();
                        if base.len() < u32::MAX as usize {
                            if g.tree {
                                if let (Some(b), Some(t)) = (
                                    TreeObj::parse(Arc::clone(&base)),
                                    TreeObj::parse(Arc::clone(&target)),
                                ) {
                                    tree_delta(&b, &t, &mut delta);
                                }
                            } else {
                                blob_delta(&base, &target, &mut delta);
                            }
                        }
                        if !delta.is_empty() && delta.len() < target.len() / 2 {
                            entry.clear();
                            pack_object_header(&mut entry, 6, delta.len() as u64);
                            ofs_delta_offset(&mut entry, start - base_at);
                            zlib(&mut entry, &delta, REPACK_LEVEL);
                            out.write(&entry)?;
                            written = Some((crc32(&entry), base_depth + 1));
                        }
                        data = Some(target);
                    }
                }
            }
            let (crc, depth) = match written {
                Some(x) => x,
                None => {
                    let bytes = match data.take() {
                        Some(d) => d,
                        None => odb.read(*id)?.data().into(),
                    };
                    entry.clear();
                    pack_object_header(&mut entry, if g.tree { 2 } else { 3 }, bytes.len() as u64);
                    zlib(&mut entry, &bytes, REPACK_LEVEL);
                    out.write(&entry)?;
                    data = Some(bytes);
                    (crc32(&entry), 0)
                }
            };
            if depth > 0 {
                w.deltified += 1;
            }
            w.index.push((*id, crc, start));
            w.at.insert(*id, (start, depth));
            for t in 0..levels_of(k) {
                let slot = (*id, data.clone());
                if t < last.len() {
                    last[t] = slot;
                } else {
                    last.push(slot);
                }
            }
        }
        Ok(())
    }

    /// Copies one pack's entries into the new pack, skipping objects it
    /// already has and re-pointing each delta at its base's new offset.
    fn copy_pack(
        &self,
        p: &PackFiles,
        mut idx: Vec<(Oid, u32, u64)>,
        out: &mut PackOut,
        w: &mut Written,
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
            if w.at.contains_key(id) {
                continue;
            }
            let start = out.pos;
            let (kind, header_len) =
                entry_header(entry).ok_or_else(|| damaged(format!("entry {id} has no header")))?;
            if (1..=4).contains(&kind) {
                // A whole object: copied byte for byte, CRC unchanged, unless
                // an older hub stored it uncompressed.
                let stream = &entry[header_len..];
                let recompressed = starts_stored(stream)
                    .then(|| entry_size(entry))
                    .flatten()
                    .and_then(|size| inflate(stream, usize::try_from(size).ok()?))
                    .map(|data| {
                        let mut e = entry[..header_len].to_vec();
                        zlib(&mut e, &data, REPACK_LEVEL);
                        e
                    })
                    .filter(|e| e.len() < entry.len());
                let bytes = recompressed.as_deref().unwrap_or(entry);
                out.write(bytes)?;
                w.index.push((*id, crc32(bytes), start));
                w.at.insert(*id, (start, 0));
                continue;
            }
            if kind == 6 {
                let (ofs, ofs_len) = ofs_delta_base(&entry[header_len..])
                    .ok_or_else(|| damaged(format!("entry {id} has a bad delta offset")))?;
                let base = off
                    .checked_sub(ofs)
                    .and_then(|b| at_offset.get(&b))
                    .and_then(|b| w.at.get(b));
                if let Some(&(base_at, base_depth)) = base
                    && base_depth < MAX_DELTA_DEPTH
                {
                    let mut head = entry[..header_len].to_vec();
                    ofs_delta_offset(&mut head, start - base_at);
                    let stream = &entry[header_len + ofs_len..];
                    let recompressed = starts_stored(stream)
                        .then(|| entry_size(entry))
                        .flatten()
                        .and_then(|size| inflate(stream, usize::try_from(size).ok()?))
                        .map(|data| {
                            let mut z = Vec::new();
                            zlib(&mut z, &data, REPACK_LEVEL);
                            z
                        })
                        .filter(|z| z.len() < stream.len());
                    let data = recompressed.as_deref().unwrap_or(stream);
                    out.write(&head)?;
                    out.write(data)?;
                    w.index
                        .push((*id, crc32_continue(crc32(&head), data), start));
                    w.at.insert(*id, (start, base_depth + 1));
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
            let mut whole = Vec::with_capacity(object.len() / 2 + 32);
            pack_object_header(&mut whole, kind, object.len() as u64);
            zlib(&mut whole, object.data(), REPACK_LEVEL);
            out.write(&whole)?;
            w.index.push((*id, crc32(&whole), start));
            w.at.insert(*id, (start, 0));
        }
        Ok(())
    }
}

/// Where each folded object is stored in the packs being folded.
struct Sources {
    files: Vec<(std::path::PathBuf, File)>,
    /// Per object: pack number, offset, entry length.
    at: HashMap<Oid, (usize, u64, u64)>,
    /// Per pack: the object at each offset.
    by_offset: Vec<HashMap<u64, Oid>>,
}

impl Sources {
    fn new(fold: &[PackFiles], indexes: &[Vec<(Oid, u32, u64)>]) -> Result<Sources, RepoError> {
        let mut s = Sources {
            files: Vec::new(),
            at: HashMap::new(),
            by_offset: Vec::new(),
        };
        for (n, (p, idx)) in fold.iter().zip(indexes).enumerate() {
            let file = File::open(&p.pack).map_err(io_err(&p.pack))?;
            let mut offs: Vec<(u64, Oid)> = idx.iter().map(|e| (e.2, e.0)).collect();
            offs.sort_unstable();
            let end = p.size.saturating_sub(20);
            for (i, (off, id)) in offs.iter().enumerate() {
                let next = offs.get(i + 1).map_or(end, |e| e.0);
                s.at.entry(*id)
                    .or_insert((n, *off, next.saturating_sub(*off)));
            }
            s.by_offset.push(offs.into_iter().collect());
            s.files.push((p.pack.clone(), file));
        }
        Ok(s)
    }

    /// An object's stored entry: its type, header length, bytes and (for
    /// an `OFS_DELTA`) its base.
    #[allow(clippy::type_complexity)]
    fn entry(&self, id: Oid) -> Result<Option<(u8, usize, Vec<u8>, Option<Oid>)>, RepoError> {
        use std::io::{Read, Seek, SeekFrom};
        let Some(&(n, off, len)) = self.at.get(&id) else {
            return Ok(None);
        };
        let (path, file) = &self.files[n];
        let mut bytes = vec![0u8; len as usize];
        let mut f = file;
        f.seek(SeekFrom::Start(off)).map_err(io_err(path))?;
        f.read_exact(&mut bytes).map_err(io_err(path))?;
        let Some((kind, head_len)) = entry_header(&bytes) else {
            return Ok(None);
        };
        let base = if kind == 6 {
            ofs_delta_base(&bytes[head_len..])
                .and_then(|(ofs, _)| off.checked_sub(ofs))
                .and_then(|b| self.by_offset[n].get(&b).copied())
        } else {
            None
        };
        Ok(Some((kind, head_len, bytes, base)))
    }
}

/// What a repack has written so far.
struct Written {
    /// Per object: its offset in the new pack and its delta depth.
    at: HashMap<Oid, (u64, u32)>,
    /// Index entries: id, CRC-32, offset.
    index: Vec<(Oid, u32, u64)>,
    /// Objects made deltas of an earlier version.
    deltified: usize,
}

/// Pack count above which the writer folds packs together: every object
/// lookup searches each pack's index in turn, so reads, restart and clones
/// slow down with the count; a repack costs a copy of the folded packs.
pub const REPACK_THRESHOLD: usize = 64;

/// Longest delta chain a repack makes (as git's `pack.depth`); a version
/// whose base is this deep is stored whole.
const MAX_DELTA_DEPTH: u32 = 50;

/// Where a repack stops, as a crash would there (tests only).
#[cfg_attr(not(test), allow(dead_code))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum RepackStop {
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
    /// Bytes of the packs folded.
    pub folded_bytes: u64,
    /// Objects in the new pack.
    pub objects: usize,
    /// Objects stored as deltas of an earlier version of their path.
    pub deltified: usize,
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

    fn dir_bytes(path: &Path) -> u64 {
        std::fs::read_dir(path)
            .expect("dir")
            .filter_map(Result::ok)
            .map(|e| e.metadata().map_or(0, |m| m.len()))
            .sum()
    }

    /// An item of 2,000 lines edited 200 times, each edit its own pack as a
    /// push makes it: the folded repository costs about the edits, within
    /// 2x of what `git gc --aggressive` makes of the same history, and
    /// every version reads back.
    #[test]
    fn storage_grows_with_the_changes_not_the_versions() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("f.git");
        let (repo, _) = open_or_init(&path).expect("init");
        let mut w = RepoWriter::new(&repo).expect("writer");
        let author = Author {
            name: "r1".into(),
            email: "r1@x.invalid".into(),
            time: 1_700_000_000,
        };
        let mut lines: Vec<String> = (0..2_000)
            .map(|i| format!("<http://x/item> <http://x/p{i}> \"value {i}\" .\n"))
            .collect();
        let mut tree = w.empty_tree().expect("empty");
        let mut parents = Vec::new();
        let mut refs = BTreeMap::new();
        let mut versions = Vec::new();
        let mut raw = 0usize;
        for n in 0..200 {
            lines[(n * 37) % 2_000] = format!("<http://x/item> <http://x/q> \"edit {n}\" .\n");
            let text = lines.concat();
            raw += text.len();
            let blob = w.blob(text.as_bytes()).expect("blob");
            versions.push((blob, text));
            tree = w
                .update_tree(tree, &[("experiences/big.nt".into(), Some(blob))])
                .expect("tree");
            let c = w
                .commit(tree, &parents, &author, &format!("edit {n}\n"))
                .expect("commit");
            parents = vec![c];
            refs.insert(MAIN_REF.to_owned(), c);
            w.flush(&refs).expect("flush");
            w.repack_if_needed(REPACK_THRESHOLD).expect("repack");
        }
        let ours = dir_bytes(&path.join("objects/pack"));
        assert!(
            ours * 40 < raw as u64,
            "{ours} bytes for {raw} bytes of versions"
        );
        let other = open(&path).expect("open");
        for (blob, text) in &versions {
            assert_eq!(
                other.find_blob(*blob).expect("version").content(),
                text.as_bytes()
            );
        }
        git_ok(&path, &["fsck", "--full", "--strict", "--no-dangling"]);
        let copy = dir.path().join("gc.git");
        git_ok(
            dir.path(),
            &[
                "clone",
                "--quiet",
                "--bare",
                "--no-local",
                "f.git",
                "gc.git",
            ],
        );
        git_ok(&copy, &["gc", "--quiet", "--aggressive", "--prune=now"]);
        if copy.join("objects/pack").exists() {
            let theirs = dir_bytes(&copy.join("objects/pack"));
            assert!(
                theirs > 0 && ours <= 2 * theirs,
                "fleetkb {ours} bytes, git gc --aggressive {theirs}"
            );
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
