//! The pack and pack-index formats: listing packs, reading indexes,
//! writing entries, deltas, checksums.

use super::objects::TreeObj;
use super::{RepoError, io_err};
use git2::Oid;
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

/// A pack being written: a file, its SHA-1 so far, and its length.
pub(super) struct PackOut {
    path: PathBuf,
    file: std::io::BufWriter<File>,
    hash: sha1::Sha1,
    pub(super) pos: u64,
}

impl PackOut {
    pub(super) fn create(path: &Path) -> Result<PackOut, RepoError> {
        use sha2::Digest;
        let file = File::create(path).map_err(io_err(path))?;
        Ok(PackOut {
            path: path.to_owned(),
            file: std::io::BufWriter::with_capacity(1 << 20, file),
            hash: sha1::Sha1::new(),
            pos: 0,
        })
    }

    pub(super) fn write(&mut self, bytes: &[u8]) -> Result<(), RepoError> {
        use sha2::Digest;
        self.hash.update(bytes);
        self.file.write_all(bytes).map_err(io_err(&self.path))?;
        self.pos += bytes.len() as u64;
        Ok(())
    }

    /// Appends the checksum and fsyncs; the checksum and the pack's length.
    pub(super) fn finish(self) -> Result<([u8; 20], u64), RepoError> {
        use sha2::Digest;
        let checksum: [u8; 20] = self.hash.finalize().into();
        let mut file = self.file;
        file.write_all(&checksum).map_err(io_err(&self.path))?;
        let file = file
            .into_inner()
            .map_err(|e| io_err(&self.path)(e.into_error()))?;
        file.sync_all().map_err(io_err(&self.path))?;
        Ok((checksum, self.pos + 20))
    }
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

/// `data` as a zlib stream of stored (uncompressed) deflate blocks.
pub(super) fn zlib_stored(out: &mut Vec<u8>, data: &[u8]) {
    out.extend_from_slice(&[0x78, 0x01]);
    let mut chunks = data.chunks(65_535).peekable();
    if chunks.peek().is_none() {
        out.extend_from_slice(&[1, 0, 0, 0xff, 0xff]);
    }
    while let Some(chunk) = chunks.next() {
        out.push(u8::from(chunks.peek().is_none()));
        let len = chunk.len() as u16;
        out.extend_from_slice(&len.to_le_bytes());
        out.extend_from_slice(&(!len).to_le_bytes());
        out.extend_from_slice(chunk);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for chunk in data.chunks(5552) {
        for x in chunk {
            a += u32::from(*x);
            b += a;
        }
        a %= 65_521;
        b %= 65_521;
    }
    out.extend_from_slice(&((b << 16) | a).to_be_bytes());
}

pub(super) fn sync_dir(dir: &Path) -> Result<(), RepoError> {
    File::open(dir)
        .and_then(|f| f.sync_all())
        .map_err(io_err(dir))
}
