//! Reading RDF in the syntaxes users send: Turtle, N-Triples, RDF/XML and
//! JSON-LD, with errors that name the line and column.
//!
//! Everything that turns bytes from outside into triples goes through
//! [`parse_triples`]; it never panics and never returns partial data.

use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::Triple;

/// An RDF syntax the core reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RdfSyntax {
    Turtle,
    NTriples,
    RdfXml,
    JsonLd,
}

impl RdfSyntax {
    /// The syntax a file name's extension suggests.
    pub fn from_path(path: &str) -> Option<Self> {
        let ext = path.rsplit_once('.')?.1.to_ascii_lowercase();
        match ext.as_str() {
            "ttl" => Some(Self::Turtle),
            "nt" => Some(Self::NTriples),
            "rdf" | "owl" | "xml" => Some(Self::RdfXml),
            "jsonld" | "json" => Some(Self::JsonLd),
            _ => None,
        }
    }

    /// The syntax of a media type (parameters such as `; charset=` ignored).
    pub fn from_media_type(media_type: &str) -> Option<Self> {
        let essence = media_type.split(';').next()?.trim().to_ascii_lowercase();
        match essence.as_str() {
            "text/turtle" | "application/x-turtle" => Some(Self::Turtle),
            "application/n-triples" | "text/plain" => Some(Self::NTriples),
            "application/rdf+xml" => Some(Self::RdfXml),
            "application/ld+json" => Some(Self::JsonLd),
            _ => None,
        }
    }

    fn format(self) -> RdfFormat {
        match self {
            Self::Turtle => RdfFormat::Turtle,
            Self::NTriples => RdfFormat::NTriples,
            Self::RdfXml => RdfFormat::RdfXml,
            Self::JsonLd => RdfFormat::JsonLd {
                profile: oxigraph::io::JsonLdProfileSet::empty(),
            },
        }
    }
}

/// Why input could not be read as RDF, with the position where known
/// (1-based line and column).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}{message}", position.map(|(l, c)| format!("line {l}, column {c}: ")).unwrap_or_default())]
pub struct RdfInputError {
    /// 1-based line and column of the error, when the parser knows it.
    pub position: Option<(u64, u64)>,
    /// What is wrong.
    pub message: String,
}

/// Parses a document into triples; quads in named graphs are refused.
pub fn parse_triples(
    data: &[u8],
    syntax: RdfSyntax,
    base_iri: Option<&str>,
) -> Result<Vec<Triple>, RdfInputError> {
    let mut parser = RdfParser::from_format(syntax.format());
    if let Some(base) = base_iri {
        parser = parser.with_base_iri(base).map_err(|e| RdfInputError {
            position: None,
            message: format!("base IRI {base:?} is not valid: {e}"),
        })?;
    }
    let mut out = Vec::new();
    for quad in parser.for_slice(data) {
        let quad = quad.map_err(|e| {
            let position = e.location().map(|r| (r.start.line + 1, r.start.column + 1));
            RdfInputError {
                position,
                message: e.to_string(),
            }
        })?;
        if !quad.graph_name.is_default_graph() {
            return Err(RdfInputError {
                position: None,
                message: format!(
                    "a named graph ({}) is not allowed here; an item is one graph",
                    quad.graph_name
                ),
            });
        }
        out.push(Triple::new(quad.subject, quad.predicate, quad.object));
    }
    Ok(out)
}

/// Parses lines the core wrote itself (canonical lines); they are valid by
/// construction, so a line that fails to parse is skipped rather than
/// reported.
pub(crate) fn parse_canonical_lines(lines: &[String]) -> Vec<Triple> {
    let mut text = String::with_capacity(lines.iter().map(|l| l.len() + 1).sum());
    for l in lines {
        text.push_str(l);
        text.push('\n');
    }
    RdfParser::from_format(RdfFormat::NTriples)
        .for_slice(text.as_bytes())
        .filter_map(Result::ok)
        .map(|q| Triple::new(q.subject, q.predicate, q.object))
        .collect()
}
