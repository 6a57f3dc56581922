//! Deltas between different objects: what a repack does with a blob that
//! is the only version of its path among the folded objects (nearly every
//! experience). As git's `pack-objects`, candidates are sorted by git's
//! hash of their path and by size, largest first, and each is tried
//! against the [`WINDOW`] objects before it (already written, so an
//! `OFS_DELTA` can point back at them); the smallest delta wins when it is
//! smaller than the object stored whole. Two experiences of one fleet
//! share their predicates, classes and IRI prefixes but no whole line, so
//! the delta here works on byte blocks, not lines ([`block_delta`]).

use super::pack::{flush_insert, push_copy, push_varint};
use std::sync::Arc;

/// Objects each candidate is tried against (git's `pack.window`).
pub(super) const WINDOW: usize = 10;

/// Bytes of a block: the shortest run a delta copies from its base.
const BLOCK: usize = 16;

/// Offsets of the base indexed: every `STRIDE` bytes, so any common run of
/// at least `BLOCK + STRIDE - 1` bytes is found.
const STRIDE: usize = 8;

/// Base offsets tried per block of the target.
const CHAIN: usize = 8;

/// The multiplier of the rolling hash.
const PRIME: u32 = 0x0100_0193;

/// Git's path hash for delta candidates (`pack_name_hash`): the last
/// characters weigh most, so files of one name sort together.
pub(super) fn name_hash(path: &str) -> u32 {
    let mut hash = 0u32;
    for c in path.bytes().filter(|c| !c.is_ascii_whitespace()) {
        hash = (hash >> 2).wrapping_add(u32::from(c) << 24);
    }
    hash
}

fn block_hash(block: &[u8]) -> u32 {
    block.iter().fold(0u32, |h, b| {
        h.wrapping_mul(PRIME).wrapping_add(u32::from(*b))
    })
}

/// An object indexed as a delta base: where each sampled block occurs.
pub(super) struct Indexed {
    pub(super) data: Arc<[u8]>,
    /// Per hash bucket, the last sampled offset in it (plus one; 0: none).
    heads: Vec<u32>,
    /// Per sampled offset (by offset / STRIDE), the previous one in its bucket.
    next: Vec<u32>,
    shift: u32,
}

impl Indexed {
    pub(super) fn new(data: Arc<[u8]>) -> Indexed {
        let samples = data.len().saturating_sub(BLOCK) / STRIDE + 1;
        let bits = (usize::BITS - samples.leading_zeros()).clamp(4, 24);
        let mut ix = Indexed {
            heads: vec![0; 1 << bits],
            next: vec![0; samples],
            shift: 32 - bits,
            data,
        };
        if ix.data.len() >= BLOCK {
            for (k, at) in (0..=ix.data.len() - BLOCK).step_by(STRIDE).enumerate() {
                let b = ix.bucket(block_hash(&ix.data[at..at + BLOCK]));
                ix.next[k] = ix.heads[b];
                ix.heads[b] = at as u32 + 1;
            }
        }
        ix
    }

    fn bucket(&self, hash: u32) -> usize {
        (hash.wrapping_mul(0x9E37_79B1) >> self.shift) as usize
    }

    /// The longest run of the base that matches `target` from `j` on (at
    /// least a block), as (base offset, length).
    fn longest(&self, hash: u32, target: &[u8], j: usize) -> Option<(usize, usize)> {
        let base = &self.data;
        let mut at = self.heads[self.bucket(hash)];
        let mut best: Option<(usize, usize)> = None;
        for _ in 0..CHAIN {
            if at == 0 {
                break;
            }
            let from = (at - 1) as usize;
            at = self.next[from / STRIDE];
            if base[from..from + BLOCK] != target[j..j + BLOCK] {
                continue;
            }
            let len = base[from..]
                .iter()
                .zip(&target[j..])
                .take_while(|(a, b)| a == b)
                .count();
            if best.is_none_or(|(_, l)| len > l) {
                best = Some((from, len));
            }
        }
        best
    }
}

/// A git delta turning `base` into `target` from common byte runs: each
/// block of the target found among the base's sampled blocks becomes a
/// copy, extended forward and back for as long as both agree; the rest is
/// inserted. Gives up (returns `false`, `out` unspecified) once the delta
/// passes `limit` bytes.
pub(super) fn block_delta(base: &Indexed, target: &[u8], limit: usize, out: &mut Vec<u8>) -> bool {
    out.clear();
    push_varint(out, base.data.len() as u64);
    push_varint(out, target.len() as u64);
    let mut pending: Vec<u8> = Vec::new();
    if target.len() < BLOCK || base.data.len() < BLOCK {
        pending.extend_from_slice(target);
        flush_insert(out, &mut pending);
        return out.len() <= limit;
    }
    let out_of = PRIME.wrapping_pow(BLOCK as u32 - 1);
    let mut inserted = 0;
    let mut j = 0;
    let mut hash = block_hash(&target[..BLOCK]);
    while j + BLOCK <= target.len() {
        if let Some((from, len)) = base.longest(hash, target, j) {
            let back = base.data[..from]
                .iter()
                .rev()
                .zip(target[inserted..j].iter().rev())
                .take_while(|(a, b)| a == b)
                .count();
            pending.extend_from_slice(&target[inserted..j - back]);
            flush_insert(out, &mut pending);
            push_copy(out, from - back, len + back);
            j += len;
            inserted = j;
            if out.len() > limit {
                return false;
            }
            if j + BLOCK <= target.len() {
                hash = block_hash(&target[j..j + BLOCK]);
            }
            continue;
        }
        if j + BLOCK < target.len() {
            hash = hash
                .wrapping_sub(u32::from(target[j]).wrapping_mul(out_of))
                .wrapping_mul(PRIME)
                .wrapping_add(u32::from(target[j + BLOCK]));
        }
        j += 1;
        if j - inserted >= 127 * 8 {
            // Inserts are emitted as they grow, so the limit holds.
            pending.extend_from_slice(&target[inserted..j]);
            inserted = j;
            if out.len() + pending.len() > limit {
                return false;
            }
        }
    }
    pending.extend_from_slice(&target[inserted..]);
    flush_insert(out, &mut pending);
    out.len() <= limit
}

/// The objects a candidate is tried against: the last [`WINDOW`] written,
/// with where they are in the new pack and their delta depth.
#[derive(Default)]
pub(super) struct Window {
    slots: std::collections::VecDeque<(Indexed, u64, u32)>,
}

impl Window {
    /// The smallest delta of `target` against an object of the window
    /// whose depth is below `max_depth`, if one is under `limit` bytes:
    /// its base's offset and depth; the delta is left in `out`.
    pub(super) fn best(
        &self,
        target: &[u8],
        max_depth: u32,
        mut limit: usize,
        out: &mut Vec<u8>,
    ) -> Option<(u64, u32)> {
        let mut scratch = Vec::new();
        let mut best = None;
        for (base, at, depth) in self.slots.iter().rev() {
            if *depth >= max_depth {
                continue;
            }
            if block_delta(base, target, limit, &mut scratch) {
                limit = scratch.len().saturating_sub(1);
                std::mem::swap(out, &mut scratch);
                best = Some((*at, *depth));
            }
        }
        best
    }

    /// Adds an object just written at `at` with `depth`, dropping the oldest.
    pub(super) fn push(&mut self, data: Arc<[u8]>, at: u64, depth: u32) {
        if self.slots.len() == WINDOW {
            self.slots.pop_front();
        }
        self.slots.push_back((Indexed::new(data), at, depth));
    }
}

#[cfg(test)]
mod tests {
    use super::super::pack::apply_delta;
    use super::*;

    fn experience(n: usize) -> String {
        let mut s = String::new();
        for i in 0..8 {
            s.push_str(&format!(
                "<http://example.org/run/r0/{n}> <https://fleetkb.org/ns#participant> <http://example.org/obj/r0/{n}/{i}> .\n<http://example.org/obj/r0/{n}/{i}> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <https://fleetkb.org/ns#Mug> .\n"
            ));
        }
        s
    }

    #[test]
    fn a_delta_between_two_similar_items_rebuilds_the_target_and_is_small() {
        let (a, b) = (experience(1234), experience(1235));
        let base = Indexed::new(a.as_bytes().into());
        let mut d = Vec::new();
        assert!(block_delta(&base, b.as_bytes(), usize::MAX, &mut d));
        assert_eq!(apply_delta(a.as_bytes(), &d).as_deref(), Some(b.as_bytes()));
        assert!(
            d.len() * 4 < b.len(),
            "{} bytes of delta for {}",
            d.len(),
            b.len()
        );
        // Past its limit it gives up.
        assert!(!block_delta(&base, b.as_bytes(), d.len() / 2, &mut d));
    }

    #[test]
    fn deltas_of_unrelated_short_and_binary_objects_round_trip() {
        let long: Vec<u8> = (0..5_000u32).map(|i| (i * 7 % 251) as u8).collect();
        let cases: Vec<(Vec<u8>, Vec<u8>)> = vec![
            (b"".to_vec(), b"x".to_vec()),
            (b"abc".to_vec(), b"".to_vec()),
            (long.clone(), long[100..4000].to_vec()),
            (long.clone(), [&long[..], &long[..]].concat()),
            (
                b"0123456789abcdefXYZ".to_vec(),
                b"--0123456789abcdef--".to_vec(),
            ),
            (vec![0u8; 3000], vec![0u8; 70_000]),
        ];
        for (base, target) in cases {
            let ix = Indexed::new(base.clone().into());
            let mut d = Vec::new();
            assert!(block_delta(&ix, &target, usize::MAX, &mut d));
            assert_eq!(
                apply_delta(&base, &d).as_deref(),
                Some(&target[..]),
                "{} -> {} bytes",
                base.len(),
                target.len()
            );
        }
    }

    #[test]
    fn the_window_picks_the_nearest_base_and_respects_the_depth_limit() {
        let mut w = Window::default();
        let unrelated: Vec<u8> = (0..2_000u32).map(|i| (i * 13 % 241) as u8).collect();
        w.push(unrelated.into(), 12, 0);
        w.push(experience(7).into_bytes().into(), 500, 3);
        let target = experience(8);
        let mut d = Vec::new();
        assert_eq!(
            w.best(target.as_bytes(), 50, usize::MAX, &mut d),
            Some((500, 3))
        );
        assert_eq!(
            apply_delta(experience(7).as_bytes(), &d).as_deref(),
            Some(target.as_bytes())
        );
        assert_eq!(w.best(target.as_bytes(), 3, 100, &mut d), None);
    }

    #[test]
    fn names_sort_by_their_last_characters_as_git_does() {
        assert_eq!(name_hash(""), 0);
        assert_eq!(name_hash("a b"), name_hash("ab"));
        let h = |p: &str| name_hash(p) >> 24;
        assert_eq!(h("x/a.nt"), h("y/b.nt"), "the same last character");
    }
}
