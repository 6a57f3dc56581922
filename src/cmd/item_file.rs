//! Reading item files from disk for `merge` and `check`: the syntax from the
//! extension, an empty file as an absent item, and errors that name the
//! file, line and column.
//!
//! N-Triples, and files without a known extension (git hands its merge
//! driver temporary files), take the canonical fast path first; a file
//! without an extension that is not N-Triples is read as Turtle.

use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::rdf_input::{RdfInputError, RdfSyntax};
use std::path::Path;

/// Reads `path` as an item; `Ok(None)` for an empty file. Lines that `known`
/// holds are trusted (see [`CanonicalGraph::parse_ntriples_against`]).
pub fn read_against(
    path: &Path,
    genid_prefix: &str,
    known: Option<&CanonicalGraph>,
) -> Result<Option<CanonicalGraph>, String> {
    let data = std::fs::read(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    if data.iter().all(u8::is_ascii_whitespace) {
        return Ok(None);
    }
    let named = path.to_str().and_then(RdfSyntax::from_path);
    let empty = CanonicalGraph::empty();
    let known = known.unwrap_or(&empty);
    let ntriples = |text: &str| CanonicalGraph::parse_ntriples_against(text, genid_prefix, known);
    let parsed = match (named, std::str::from_utf8(&data)) {
        (Some(RdfSyntax::NTriples), Ok(text)) => ntriples(text),
        (None, Ok(text)) => ntriples(text)
            .or_else(|_| CanonicalGraph::parse(&data, RdfSyntax::Turtle, genid_prefix)),
        (syntax, _) => {
            CanonicalGraph::parse(&data, syntax.unwrap_or(RdfSyntax::Turtle), genid_prefix)
        }
    };
    parsed.map(Some).map_err(|e| located(path, &e))
}

/// Reads `path` as an item with nothing known beforehand.
pub fn read(path: &Path, genid_prefix: &str) -> Result<Option<CanonicalGraph>, String> {
    read_against(path, genid_prefix, None)
}

fn located(path: &Path, e: &RdfInputError) -> String {
    match e.position {
        Some((line, column)) => format!("{}:{line}:{column}: {}", path.display(), e.message),
        None => format!("{}: {}", path.display(), e.message),
    }
}
