//! The pack and pack-index formats: listing packs, reading indexes,
//! writing entries, deltas, checksums.

use super::objects::TreeObj;
use super::{RepoError, io_err};
use git2::Oid;
use std::collections::HashMap;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One pack on disk: its two files and the pack's size.
#[derive(Debug, Clone)]
pub(super) struct PackFiles {
    pub(super) pack: PathBuf,
    pub(super) idx: PathBuf,
    pub(super) size: u64,
}

/// The packs of a pack folder that have both files (a `.keep` one excluded,
/// as git does), smallest first.
pub(super) fn list_packs(dir: &Path) -> Result<Vec<PackFiles>, RepoError> {
    let mut out = Vec::new();
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(io_err(dir)(e)),
    };
    for e in entries {
        let e = e.map_err(io_err(dir))?;
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(stem) = name.strip_suffix(".idx").filter(|s| s.starts_with("pack-")) else {
            continue;
        };
        let pack = dir.join(format!("{stem}.pack"));
        if dir.join(format!("{stem}.keep")).exists() {
            continue;
        }
        if let Ok(meta) = std::fs::metadata(&pack) {
            out.push(PackFiles {
                pack,
                idx: e.path(),
                size: meta.len(),
            });
        }
    }
    out.sort_by(|a, b| a.size.cmp(&b.size).then_with(|| a.pack.cmp(&b.pack)));
    Ok(out)
}

/// Files no reader uses: `pack-*.pack` without an index, and this module's
/// temporary files (only the writer thread makes either).
pub(super) fn orphan_files(dir: &Path) -> Result<Vec<PathBuf>, RepoError> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io_err(dir))? {
        let e = e.map_err(io_err(dir))?;
        let name = e.file_name().to_string_lossy().into_owned();
        let unindexed = name
            .strip_suffix(".pack")
            .filter(|s| s.starts_with("pack-"))
            .is_some_and(|stem| !dir.join(format!("{stem}.idx")).exists());
        let ours = ["tmp_pack_", "tmp_idx_", "tmp_repack_"]
            .iter()
            .any(|p| name.starts_with(p));
        // What hub versions before these names left: `tmp_{sha}.{ext}`.
        let legacy =
            name.starts_with("tmp_") && (name.ends_with(".pack") || name.ends_with(".idx"));
        if unindexed || ours || legacy {
            out.push(e.path());
        }
    }
    Ok(out)
}

/// A version 2 pack index's entries: `(id, crc32, offset)`, in id order.
pub(super) fn read_pack_index(path: &Path) -> Result<Vec<(Oid, u32, u64)>, RepoError> {
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    let damaged = |m: &str| RepoError::Damaged {
        path: path.to_owned(),
        message: m.to_owned(),
    };
    let be32 = |at: usize| -> Option<u32> {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    };
    if bytes.get(..4) != Some(&[0xff, b't', b'O', b'c'][..]) || be32(4) != Some(2) {
        return Err(damaged("not a version 2 pack index"));
    }
    let n = be32(8 + 255 * 4).ok_or_else(|| damaged("truncated fan-out"))? as usize;
    let ids = 8 + 1024;
    let crcs = ids + 20 * n;
    let offs = crcs + 4 * n;
    let large = offs + 4 * n;
    if bytes.len() < large + 40 {
        return Err(damaged("truncated index"));
    }
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let id = Oid::from_bytes(&bytes[ids + 20 * i..ids + 20 * i + 20])?;
        let crc = be32(crcs + 4 * i).ok_or_else(|| damaged("truncated"))?;
        let off = be32(offs + 4 * i).ok_or_else(|| damaged("truncated"))?;
        let off = if off & 0x8000_0000 == 0 {
            u64::from(off)
        } else {
            let at = large + 8 * (off & 0x7fff_ffff) as usize;
            let b = bytes
                .get(at..at + 8)
                .ok_or_else(|| damaged("bad large offset"))?;
            u64::from_be_bytes(b.try_into().expect("8 bytes"))
        };
        out.push((id, crc, off));
    }
    Ok(out)
}

/// A pack entry's type and the length of its type-and-size header.
pub(super) fn entry_header(entry: &[u8]) -> Option<(u8, usize)> {
    let kind = (entry.first()? >> 4) & 7;
    let len = entry.iter().position(|b| b & 0x80 == 0)? + 1;
    Some((kind, len))
}

/// An `OFS_DELTA`'s distance back to its base, and the encoding's length.
pub(super) fn ofs_delta_base(bytes: &[u8]) -> Option<(u64, usize)> {
    let mut i = 0;
    let mut c = *bytes.first()?;
    let mut ofs = u64::from(c & 127);
    while c & 128 != 0 {
        i += 1;
        c = *bytes.get(i)?;
        ofs = ofs.checked_add(1)?.checked_shl(7)? | u64::from(c & 127);
    }
    Some((ofs, i + 1))
}

/// A pack being written: a temporary file (removed if the pack is never
/// finished), its SHA-1 so far, and its length.
pub(super) struct PackOut {
    temp: TempFile,
    file: std::io::BufWriter<File>,
    hash: sha1::Sha1,
    pub(super) pos: u64,
}

impl PackOut {
    pub(super) fn create(path: &Path) -> Result<PackOut, RepoError> {
        use sha2::Digest;
        let (temp, file) = TempFile::create(path.to_owned())?;
        Ok(PackOut {
            temp,
            file: std::io::BufWriter::with_capacity(1 << 20, file),
            hash: sha1::Sha1::new(),
            pos: 0,
        })
    }

    pub(super) fn write(&mut self, bytes: &[u8]) -> Result<(), RepoError> {
        use sha2::Digest;
        self.hash.update(bytes);
        self.file
            .write_all(bytes)
            .map_err(io_err(self.temp.path()))?;
        self.pos += bytes.len() as u64;
        Ok(())
    }

    /// Appends the checksum and fsyncs: the file (still temporary), the
    /// checksum and the pack's length.
    pub(super) fn finish(self) -> Result<(TempFile, [u8; 20], u64), RepoError> {
        use sha2::Digest;
        let checksum: [u8; 20] = self.hash.finalize().into();
        let PackOut {
            temp,
            mut file,
            pos,
            ..
        } = self;
        file.write_all(&checksum).map_err(io_err(temp.path()))?;
        let file = file
            .into_inner()
            .map_err(|e| io_err(temp.path())(e.into_error()))?;
        file.sync_all().map_err(io_err(temp.path()))?;
        Ok((temp, checksum, pos + 20))
    }
}

/// Writes `bytes` to a new temporary file and fsyncs it.
pub(super) fn write_temp(path: PathBuf, bytes: &[u8]) -> Result<TempFile, RepoError> {
    let (temp, mut f) = TempFile::create(path)?;
    f.write_all(bytes).map_err(io_err(temp.path()))?;
    f.sync_all().map_err(io_err(temp.path()))?;
    Ok(temp)
}

/// A git delta turning `base` into `target`: runs of entries both trees
/// hold are copied from the base, the others inserted.
pub(super) fn tree_delta(base: &TreeObj, target: &TreeObj, out: &mut Vec<u8>) {
    push_varint(out, base.bytes.len() as u64);
    push_varint(out, target.bytes.len() as u64);
    let mut insert: Vec<u8> = Vec::new();
    let (mut i, mut j) = (0, 0);
    while j < target.len() {
        while i < base.len()
            && base.cmp_entry(i, target.name(j), target.is_tree(j)) == std::cmp::Ordering::Less
        {
            i += 1;
        }
        if i < base.len() && base.entry(i) == target.entry(j) {
            flush_insert(out, &mut insert);
            let from = base.entries[i].0 as usize;
            let mut to = base.entries[i].1 as usize + 21;
            i += 1;
            j += 1;
            while i < base.len() && j < target.len() && base.entry(i) == target.entry(j) {
                to = base.entries[i].1 as usize + 21;
                i += 1;
                j += 1;
            }
            push_copy(out, from, to - from);
        } else {
            insert.extend_from_slice(target.entry(j));
            j += 1;
        }
    }
    flush_insert(out, &mut insert);
}

pub(super) fn push_varint(out: &mut Vec<u8>, mut n: u64) {
    loop {
        let byte = (n & 0x7f) as u8;
        n >>= 7;
        if n == 0 {
            out.push(byte);
            return;
        }
        out.push(byte | 0x80);
    }
}

pub(super) fn flush_insert(out: &mut Vec<u8>, insert: &mut Vec<u8>) {
    for chunk in insert.chunks(127) {
        out.push(chunk.len() as u8);
        out.extend_from_slice(chunk);
    }
    insert.clear();
}

/// Copy instructions for `len` bytes at `offset` of the base.
pub(super) fn push_copy(out: &mut Vec<u8>, mut offset: usize, mut len: usize) {
    while len > 0 {
        let n = len.min(0xff_ffff);
        let mut op = 0x80u8;
        let mut args = Vec::with_capacity(7);
        for (k, byte) in (offset as u32).to_le_bytes().into_iter().enumerate() {
            if byte != 0 {
                op |= 1 << k;
                args.push(byte);
            }
        }
        for (k, byte) in (n as u32).to_le_bytes().into_iter().take(3).enumerate() {
            if byte != 0 {
                op |= 0x10 << k;
                args.push(byte);
            }
        }
        out.push(op);
        out.extend_from_slice(&args);
        offset += n;
        len -= n;
    }
}

/// The distance back to an `OFS_DELTA`'s base, as git encodes it.
pub(super) fn ofs_delta_offset(out: &mut Vec<u8>, mut ofs: u64) {
    let mut buf = [0u8; 10];
    let mut pos = buf.len() - 1;
    buf[pos] = (ofs & 127) as u8;
    ofs >>= 7;
    while ofs > 0 {
        ofs -= 1;
        pos -= 1;
        buf[pos] = 128 | (ofs & 127) as u8;
        ofs >>= 7;
    }
    out.extend_from_slice(&buf[pos..]);
}

/// A version 2 pack index of `(id, crc32, offset)` entries.
pub(super) fn pack_index(entries: &mut [(Oid, u32, u64)], pack_checksum: &[u8; 20]) -> Vec<u8> {
    use sha2::Digest;
    entries.sort_unstable_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    let mut out = Vec::with_capacity(1100 + entries.len() * 28);
    out.extend_from_slice(&[0xff, b't', b'O', b'c']);
    out.extend_from_slice(&2u32.to_be_bytes());
    let mut fanout = [0u32; 256];
    for (id, _, _) in entries.iter() {
        fanout[id.as_bytes()[0] as usize] += 1;
    }
    let mut total = 0;
    for n in fanout {
        total += n;
        out.extend_from_slice(&total.to_be_bytes());
    }
    for (id, _, _) in entries.iter() {
        out.extend_from_slice(id.as_bytes());
    }
    for (_, crc, _) in entries.iter() {
        out.extend_from_slice(&crc.to_be_bytes());
    }
    let mut large = Vec::new();
    for (_, _, offset) in entries.iter() {
        if *offset < 0x8000_0000 {
            out.extend_from_slice(&(*offset as u32).to_be_bytes());
        } else {
            out.extend_from_slice(&(0x8000_0000 | large.len() as u32).to_be_bytes());
            large.push(*offset);
        }
    }
    for offset in large {
        out.extend_from_slice(&offset.to_be_bytes());
    }
    out.extend_from_slice(pack_checksum);
    let own: [u8; 20] = sha1::Sha1::digest(&out).into();
    out.extend_from_slice(&own);
    out
}

/// CRC-32 (IEEE), as pack indexes record per entry.
pub(super) fn crc32(data: &[u8]) -> u32 {
    crc32_continue(0, data)
}

/// The CRC-32 of `crc`'s bytes followed by `data`.
pub(super) fn crc32_continue(crc: u32, data: &[u8]) -> u32 {
    static TABLE: std::sync::OnceLock<[u32; 256]> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let mut t = [0u32; 256];
        for (i, slot) in t.iter_mut().enumerate() {
            let mut c = i as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
            *slot = c;
        }
        t
    });
    let mut c = !crc;
    for b in data {
        c = table[((c ^ u32::from(*b)) & 0xff) as usize] ^ (c >> 8);
    }
    !c
}

/// A pack entry's header: type and inflated size, little-endian base 128.
pub(super) fn pack_object_header(out: &mut Vec<u8>, kind: u8, size: u64) {
    let mut byte = (kind << 4) | (size & 0x0f) as u8;
    let mut rest = size >> 4;
    while rest > 0 {
        out.push(byte | 0x80);
        byte = (rest & 0x7f) as u8;
        rest >>= 7;
    }
    out.push(byte);
}

pub(super) fn sync_dir(dir: &Path) -> Result<(), RepoError> {
    File::open(dir)
        .and_then(|f| f.sync_all())
        .map_err(io_err(dir))
}
/// zlib level of entries written on the push path: a push waits for it, so
/// the fastest (still about 5x smaller than stored for N-Triples).
pub(super) const PUSH_LEVEL: u32 = 1;

/// zlib level of what a repack writes anew (deltas, recompressed entries).
pub(super) const REPACK_LEVEL: u32 = 6;

thread_local! {
    /// One compressor per zlib level and thread, reset between streams:
    /// making one allocates and clears a few hundred KiB, which cost more
    /// than compressing a small tree or delta (a repack writes thousands).
    static COMPRESSORS: std::cell::RefCell<Vec<(u32, flate2::Compress)>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// `data` as a zlib stream at `level` (0 to 9), appended to `out`.
pub(super) fn zlib(out: &mut Vec<u8>, data: &[u8], level: u32) {
    COMPRESSORS.with_borrow_mut(|all| {
        let at = match all.iter().position(|(l, _)| *l == level) {
            Some(at) => at,
            None => {
                all.push((
                    level,
                    flate2::Compress::new(flate2::Compression::new(level), true),
                ));
                all.len() - 1
            }
        };
        let z = &mut all[at].1;
        z.reset();
        let mut rest = data;
        out.reserve(data.len() / 2 + 64);
        loop {
            let before = z.total_in();
            // Compressing into memory cannot fail.
            let status = z
                .compress_vec(rest, out, flate2::FlushCompress::Finish)
                .expect("compressing in memory");
            rest = &rest[(z.total_in() - before) as usize..];
            if status == flate2::Status::StreamEnd {
                break;
            }
            out.reserve(out.capacity().max(64));
        }
    });
}

/// The inflated bytes of a zlib stream that should hold `size` bytes.
pub(super) fn inflate(stream: &[u8], size: usize) -> Option<Vec<u8>> {
    use std::io::Read;
    let mut out = Vec::with_capacity(size);
    flate2::read::ZlibDecoder::new(stream)
        .take(size as u64 + 1)
        .read_to_end(&mut out)
        .ok()?;
    (out.len() == size).then_some(out)
}

/// Whether a zlib stream starts with a stored (uncompressed) deflate
/// block, as every entry the hub wrote before it compressed did.
pub(super) fn starts_stored(stream: &[u8]) -> bool {
    stream.len() > 2 && stream[2] & 0b110 == 0
}

/// The inflated size a pack entry's header gives.
pub(super) fn entry_size(entry: &[u8]) -> Option<u64> {
    let first = *entry.first()?;
    let mut size = u64::from(first & 0x0f);
    let mut shift = 4;
    let mut i = 0;
    let mut c = first;
    while c & 0x80 != 0 {
        i += 1;
        c = *entry.get(i)?;
        size |= u64::from(c & 0x7f).checked_shl(shift)?;
        shift += 7;
    }
    Some(size)
}

/// A git delta turning `base` into `target`, for text-like blobs: every
/// line of the target found in the base becomes a copy, extended byte by
/// byte for as long as both agree; the rest is inserted. N-Triples items
/// are sorted lines, so an edit costs about the lines it changed.
pub(super) fn blob_delta(base: &[u8], target: &[u8], out: &mut Vec<u8>) {
    /// Lines shorter than this are not looked up (a copy costs up to 8 bytes).
    const MIN_LINE: usize = 8;
    push_varint(out, base.len() as u64);
    push_varint(out, target.len() as u64);
    let mut lines: HashMap<&[u8], usize> = HashMap::new();
    let mut at = 0;
    for line in base.split_inclusive(|b| *b == b'\n') {
        if line.len() >= MIN_LINE {
            lines.entry(line).or_insert(at);
        }
        at += line.len();
    }
    let mut inserted = 0; // start of the target bytes not yet emitted
    let mut j = 0;
    while j < target.len() {
        let end = target[j..]
            .iter()
            .position(|b| *b == b'\n')
            .map_or(target.len(), |p| j + p + 1);
        let found = (end - j >= MIN_LINE)
            .then(|| lines.get(&target[j..end]))
            .flatten();
        match found {
            Some(&from) => {
                let mut len = end - j;
                while from + len < base.len()
                    && j + len < target.len()
                    && base[from + len] == target[j + len]
                {
                    len += 1;
                }
                insert_run(out, &target[inserted..j]);
                push_copy(out, from, len);
                j += len;
                inserted = j;
            }
            None => j = end,
        }
    }
    insert_run(out, &target[inserted..]);
}

fn insert_run(out: &mut Vec<u8>, bytes: &[u8]) {
    for chunk in bytes.chunks(127) {
        out.push(chunk.len() as u8);
        out.extend_from_slice(chunk);
    }
}

/// `base` with a git delta applied (`None`: the delta does not fit it).
#[cfg(test)]
pub(super) fn apply_delta(base: &[u8], delta: &[u8]) -> Option<Vec<u8>> {
    fn varint(d: &[u8], i: &mut usize) -> Option<u64> {
        let mut n = 0u64;
        let mut shift = 0;
        loop {
            let b = *d.get(*i)?;
            *i += 1;
            n |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Some(n);
            }
            shift += 7;
        }
    }
    let mut i = 0;
    if varint(delta, &mut i)? != base.len() as u64 {
        return None;
    }
    let size = varint(delta, &mut i)? as usize;
    let mut out = Vec::with_capacity(size);
    while i < delta.len() {
        let op = delta[i];
        i += 1;
        if op & 0x80 != 0 {
            let mut off = 0usize;
            let mut len = 0usize;
            for k in 0..4 {
                if op & (1 << k) != 0 {
                    off |= usize::from(*delta.get(i)?) << (8 * k);
                    i += 1;
                }
            }
            for k in 0..3 {
                if op & (0x10 << k) != 0 {
                    len |= usize::from(*delta.get(i)?) << (8 * k);
                    i += 1;
                }
            }
            if len == 0 {
                len = 0x10000;
            }
            out.extend_from_slice(base.get(off..off + len)?);
        } else if op > 0 {
            out.extend_from_slice(delta.get(i..i + op as usize)?);
            i += op as usize;
        } else {
            return None;
        }
    }
    (out.len() == size).then_some(out)
}

/// A file this module is writing: removed when dropped unless [`kept`].
///
/// [`kept`]: TempFile::kept
#[derive(Debug)]
pub(super) struct TempFile {
    path: PathBuf,
    keep: bool,
}

impl TempFile {
    /// Creates (truncates) `path`.
    pub(super) fn create(path: PathBuf) -> Result<(TempFile, File), RepoError> {
        let file = File::create(&path).map_err(io_err(&path))?;
        Ok((TempFile { path, keep: false }, file))
    }

    /// Takes charge of a file the caller has just created.
    pub(super) fn adopt(path: PathBuf) -> TempFile {
        TempFile { path, keep: false }
    }

    pub(super) fn path(&self) -> &Path {
        &self.path
    }

    /// Renames the file to `target`; it is no longer removed.
    pub(super) fn rename_to(mut self, target: &Path) -> Result<(), RepoError> {
        std::fs::rename(&self.path, target).map_err(io_err(target))?;
        self.keep = true;
        Ok(())
    }

    /// Leaves the file where it is (a test stopping as a crash would).
    pub(super) fn kept(mut self) {
        self.keep = true;
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.keep {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Bytes free for this process on the file system holding `path`, if the
/// platform tells.
pub(super) fn free_space(path: &Path) -> Option<u64> {
    #[cfg(unix)]
    {
        let s = rustix::fs::statvfs(path).ok()?;
        Some(s.f_bavail.saturating_mul(s.f_frsize))
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blob_deltas_rebuild_the_target_and_cost_what_changed() {
        let base: String = (0..5_000)
            .map(|i| format!("<http://x/s{i}> <http://x/p> \"value {i}\" .\n"))
            .collect();
        let mut target = base.replace("\"value 2500\"", "\"changed\"");
        target.push_str("<http://x/new> <http://x/p> \"appended\" .\n");
        target.insert_str(0, "<http://x/a> <http://x/p> \"first\" .\n");
        let mut delta = Vec::new();
        blob_delta(base.as_bytes(), target.as_bytes(), &mut delta);
        assert_eq!(
            apply_delta(base.as_bytes(), &delta).as_deref(),
            Some(target.as_bytes())
        );
        assert!(delta.len() < 300, "{} bytes of delta", delta.len());
        // Unrelated, binary and empty contents still round-trip.
        for (b, t) in [
            (&b""[..], &b"x"[..]),
            (b"abc", b""),
            (
                b"\x00\x01\x02 no newline at all",
                b"\x00\x01\x02 no newline",
            ),
            (b"line one is long enough\n", b"line one is long enough\n"),
        ] {
            let mut d = Vec::new();
            blob_delta(b, t, &mut d);
            assert_eq!(apply_delta(b, &d).as_deref(), Some(t), "{b:?} -> {t:?}");
        }
    }

    #[test]
    fn compressed_entries_inflate_back_and_stored_ones_are_recognised() {
        let data = b"<http://x/a> <http://x/p> \"v\" .\n".repeat(200);
        let mut z = Vec::new();
        zlib(&mut z, &data, PUSH_LEVEL);
        assert!(z.len() < data.len() / 5, "{} of {}", z.len(), data.len());
        assert!(!starts_stored(&z));
        assert_eq!(inflate(&z, data.len()).as_deref(), Some(&data[..]));
        assert_eq!(
            inflate(&z, data.len() + 1),
            None,
            "a size mismatch is refused"
        );
        let mut stored = Vec::new();
        zlib(&mut stored, &data, 0);
        assert!(starts_stored(&stored));
        let mut entry = Vec::new();
        pack_object_header(&mut entry, 3, 1_000_000);
        assert_eq!(entry_size(&entry), Some(1_000_000));
    }

    /// Offsets past 2 GiB go to the index's 64-bit table; the reader and
    /// git's own `show-index` find them, without writing a 2 GiB pack.
    #[test]
    fn pack_index_offsets_past_2_gib_round_trip() {
        let offsets = [
            12u64,
            0x7fff_ffff,
            0x8000_0000,
            0xffff_ffff,
            0x1_0000_0000,
            5 << 40,
        ];
        let mut entries: Vec<(Oid, u32, u64)> = offsets
            .iter()
            .enumerate()
            .map(|(i, off)| {
                let mut id = [0u8; 20];
                id[0] = (i * 41) as u8;
                id[19] = i as u8;
                (Oid::from_bytes(&id).expect("20 bytes"), i as u32 * 7, *off)
            })
            .collect();
        let idx = pack_index(&mut entries, &[7u8; 20]);
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("pack-x.idx");
        std::fs::write(&path, &idx).expect("write");
        let mut back = read_pack_index(&path).expect("read");
        back.sort_by_key(|e| e.2);
        let mut want = entries.clone();
        want.sort_by_key(|e| e.2);
        assert_eq!(back, want);
        if let Ok(out) = std::process::Command::new("git")
            .args(["show-index"])
            .env("GIT_CONFIG_GLOBAL", "/dev/null")
            .stdin(std::fs::File::open(&path).expect("open"))
            .output()
        {
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            for (id, _, off) in &want {
                assert!(text.contains(&format!("{off} {id}")), "{off} {id}:\n{text}");
            }
        }
    }

    #[test]
    fn a_temporary_file_is_removed_unless_renamed() {
        let dir = tempfile::tempdir().expect("temp dir");
        let t = write_temp(dir.path().join("tmp_a"), b"x").expect("write");
        drop(t);
        assert!(!dir.path().join("tmp_a").exists());
        let t = write_temp(dir.path().join("tmp_b"), b"x").expect("write");
        t.rename_to(&dir.path().join("b")).expect("rename");
        assert!(dir.path().join("b").exists());
    }
}
