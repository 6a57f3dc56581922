//! Reading one item file from disk for `merge` and `check`: the syntax from
//! the extension (Turtle otherwise, which also reads N-Triples), an empty
//! file as an absent item, and errors that name the file, line and column.

use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::rdf_input::RdfSyntax;
use std::path::Path;

/// Reads `path` as an item; `Ok(None)` for an empty file.
pub fn read(path: &Path, genid_prefix: &str) -> Result<Option<CanonicalGraph>, String> {
    let data = std::fs::read(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    if data.iter().all(u8::is_ascii_whitespace) {
        return Ok(None);
    }
    let syntax = path
        .to_str()
        .and_then(RdfSyntax::from_path)
        .unwrap_or(RdfSyntax::Turtle);
    CanonicalGraph::parse(&data, syntax, genid_prefix)
        .map(Some)
        .map_err(|e| match e.position {
            Some((line, column)) => format!("{}:{line}:{column}: {}", path.display(), e.message),
            None => format!("{}: {}", path.display(), e.message),
        })
}
