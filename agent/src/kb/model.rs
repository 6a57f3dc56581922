//! One agent's model: its asserted facts with their memory profile and
//! time, their closure under the rules, and the model's files
//! (`models/{agent}.nt` snapshot plus `models/{agent}.journal`).
//!
//! The one thing to know: the snapshot is N-Triples with the profile and
//! the time the fact was added in a trailing comment (`<s> <p> <o> . # short
//! 1712000000000`), so any RDF tool reads it; the journal appends `A line`
//! and `D <s> <p> <o> .` records after the snapshot and is folded into a new
//! snapshot on open and when it grows. A journal line torn by a crash (no
//! final newline) is dropped; any other bad line is a corrupt-file error.

use super::KbError;
use super::clock::Profile;
use super::facts::FactIndex;
use super::terms::{Fact, Interner};
use crate::fsio;
use fleetkb_core::ids::{IdError, ItemId};
use fleetkb_core::reason::Materialization;
use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::{NamedNode, Term};
use std::collections::HashMap;
use std::fmt;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The id of an agent's model: the robot's own (its member id) or one per
/// person or robot it interacts with (`tom`, `tiago-1`). Same pattern as an
/// item id, so it is safe as a file name and an IRI segment.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ModelId(String);

impl ModelId {
    /// Checks the id (`^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$`, no `..`).
    pub fn new(id: &str) -> Result<Self, IdError> {
        ItemId::new(id).map_err(|_| IdError::Invalid {
            what: "model id",
            value: id.to_owned(),
            rule: "1 to 128 characters of A-Z, a-z, 0-9, '.', '_' and '-', starting with a letter or digit, never '..'",
        })?;
        Ok(Self(id.to_owned()))
    }

    /// The id as written.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for ModelId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::str::FromStr for ModelId {
    type Err = IdError;
    fn from_str(s: &str) -> Result<Self, IdError> {
        Self::new(s)
    }
}

/// When and how long an asserted fact is kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Meta {
    pub(crate) profile: Profile,
    pub(crate) added_ms: u64,
}

impl Meta {
    pub(crate) fn expires_at(&self) -> Option<u64> {
        self.profile.expires_at(self.added_ms)
    }

    /// The later-expiring of two metas: re-adding a fact never shortens
    /// its life.
    pub(crate) fn max(self, other: Meta) -> Meta {
        match (self.expires_at(), other.expires_at()) {
            (None, _) => self,
            (_, None) => other,
            (Some(a), Some(b)) if a >= b => self,
            _ => other,
        }
    }
}

pub(crate) struct Model {
    pub(crate) id: ModelId,
    pub(crate) graph: NamedNode,
    pub(crate) inferred: NamedNode,
    pub(crate) asserted: HashMap<Fact, Meta>,
    /// The model's asserted facts materialized over the ontology, kept
    /// incrementally (`fleetkb_core::reason`, the hub's rule set).
    pub(crate) reasoning: Materialization,
    /// Asserted and inferred facts together, as the agent's ids: a copy
    /// of what `reasoning` holds, updated from its deltas.
    pub(crate) closure: FactIndex,
    pub(crate) journal: Option<File>,
    pub(crate) journal_lines: usize,
}

impl Model {
    pub(crate) fn new(
        id: ModelId,
        graph: NamedNode,
        inferred: NamedNode,
        reasoning: Materialization,
    ) -> Self {
        Self {
            id,
            graph,
            inferred,
            asserted: HashMap::new(),
            reasoning,
            closure: FactIndex::default(),
            journal: None,
            journal_lines: 0,
        }
    }
}

/// The snapshot and journal files of a model.
pub(crate) fn paths(dir: &Path, id: &ModelId) -> (PathBuf, PathBuf) {
    (
        dir.join(format!("{id}.nt")),
        dir.join(format!("{id}.journal")),
    )
}

/// A fact's snapshot line, without the newline.
pub(crate) fn fact_line(terms: &Interner, f: Fact, meta: Meta) -> String {
    format!(
        "{} {} {} . # {} {}",
        terms.term(f[0]),
        terms.term(f[1]),
        terms.term(f[2]),
        meta.profile.as_str(),
        meta.added_ms
    )
}

/// Writes the snapshot atomically, sorted so that the file is stable.
pub(crate) fn write_snapshot(
    path: &Path,
    terms: &Interner,
    asserted: &HashMap<Fact, Meta>,
) -> Result<(), KbError> {
    let mut lines: Vec<String> = asserted
        .iter()
        .map(|(f, m)| fact_line(terms, *f, *m))
        .collect();
    lines.sort_unstable();
    let mut text = String::with_capacity(lines.iter().map(|l| l.len() + 1).sum());
    for l in lines {
        text.push_str(&l);
        text.push('\n');
    }
    Ok(fsio::write_atomic(path, text.as_bytes())?)
}

/// Appends journal records and flushes them to the operating system.
pub(crate) fn append(journal: &mut File, path: &Path, records: &str) -> Result<(), KbError> {
    journal
        .write_all(records.as_bytes())
        .map_err(KbError::io(path))?;
    journal.flush().map_err(KbError::io(path))
}

/// Reads a snapshot and replays its journal.
pub(crate) fn load(
    snapshot: &Path,
    journal: &Path,
    terms: &mut Interner,
) -> Result<(HashMap<Fact, Meta>, usize), KbError> {
    let mut asserted = HashMap::new();
    if snapshot.exists() {
        let text = read_text(snapshot)?;
        for (n, line) in text.lines().enumerate() {
            let line_no = n as u64 + 1;
            if line.trim().is_empty() || line.trim_start().starts_with('#') {
                continue;
            }
            let (f, meta) = parse_fact_line(line, snapshot, line_no, 0, terms)?;
            asserted.insert(f, meta);
        }
    }
    let mut replayed = 0;
    if journal.exists() {
        let text = read_text(journal)?;
        let complete = match text.rfind('\n') {
            Some(i) => &text[..=i],
            None => "",
        };
        for (n, line) in complete.lines().enumerate() {
            let line_no = n as u64 + 1;
            if line.trim().is_empty() {
                continue;
            }
            let bad = |column: u64, message: &str| KbError::Corrupt {
                path: journal.to_owned(),
                line: line_no,
                column,
                message: message.to_owned(),
            };
            if let Some(rest) = line.strip_prefix("A ") {
                let (f, meta) = parse_fact_line(rest, journal, line_no, 2, terms)?;
                let meta = asserted.get(&f).map_or(meta, |old: &Meta| old.max(meta));
                asserted.insert(f, meta);
            } else if let Some(rest) = line.strip_prefix("D ") {
                let f = parse_triple(rest, journal, line_no, 2, terms)?;
                asserted.remove(&f);
            } else {
                return Err(bad(1, "expected a journal record `A ...` or `D ...`"));
            }
            replayed += 1;
        }
    }
    Ok((asserted, replayed))
}

fn read_text(path: &Path) -> Result<String, KbError> {
    String::from_utf8(fsio::read(path)?).map_err(|e| {
        let before = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = before.iter().filter(|b| **b == b'\n').count() as u64 + 1;
        KbError::Corrupt {
            path: path.to_owned(),
            line,
            column: 1,
            message: "not UTF-8 text".into(),
        }
    })
}

fn parse_fact_line(
    line: &str,
    path: &Path,
    line_no: u64,
    offset: u64,
    terms: &mut Interner,
) -> Result<(Fact, Meta), KbError> {
    let bad = |message: &str| KbError::Corrupt {
        path: path.to_owned(),
        line: line_no,
        column: offset + 1,
        message: message.to_owned(),
    };
    // The profile comment is the last ` . # ` of the line: a literal may
    // hold the same characters, the profile words never do.
    let (triple, meta) = line
        .rsplit_once(" . # ")
        .ok_or_else(|| bad("expected `<s> <p> <o> . # profile time`"))?;
    let (profile, added) = meta
        .trim()
        .split_once(' ')
        .ok_or_else(|| bad("expected a profile and a time after `#`"))?;
    let profile = Profile::parse(profile)
        .ok_or_else(|| bad("the profile must be short, episodic or long"))?;
    let added_ms = added
        .trim()
        .parse()
        .map_err(|_| bad("the time must be milliseconds since the epoch"))?;
    let f = parse_triple(&format!("{triple} ."), path, line_no, offset, terms)?;
    Ok((f, Meta { profile, added_ms }))
}

fn parse_triple(
    text: &str,
    path: &Path,
    line_no: u64,
    offset: u64,
    terms: &mut Interner,
) -> Result<Fact, KbError> {
    let mut quads = RdfParser::from_format(RdfFormat::NTriples).for_slice(text.as_bytes());
    let quad = match quads.next() {
        Some(Ok(q)) => q,
        Some(Err(e)) => {
            let column = e.location().map_or(1, |r| r.start.column + 1);
            return Err(KbError::Corrupt {
                path: path.to_owned(),
                line: line_no,
                column: column + offset,
                message: e.to_string(),
            });
        }
        None => {
            return Err(KbError::Corrupt {
                path: path.to_owned(),
                line: line_no,
                column: offset + 1,
                message: "expected a triple".into(),
            });
        }
    };
    let s: Term = quad.subject.into();
    let p: Term = quad.predicate.into();
    Ok([
        terms.intern(&s),
        terms.intern(&p),
        terms.intern(&quad.object),
    ])
}
