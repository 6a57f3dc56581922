//! Reading RDF in the syntaxes users send: Turtle, N-Triples, RDF/XML and
//! JSON-LD, with errors that name the line and column.
//!
//! Everything that turns bytes from outside into triples goes through
//! [`parse_triples`] or [`parse_triples_with`]; they never panic and never
//! return partial data. Before a parser sees the bytes, a cheap pre-scan
//! ([`prescan`]) enforces the [`InputLimits`] (nesting depth, literal size,
//! XML entity expansion), because the parsers keep their nesting on the heap
//! without a bound and RDF/XML entities expand at declaration time; keep the
//! pre-scan in front of every parser call.

mod prescan;

pub use crate::limits::{InputLimits, OverLimit};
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

    /// The syntax's usual name, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Self::Turtle => "Turtle",
            Self::NTriples => "N-Triples",
            Self::RdfXml => "RDF/XML",
            Self::JsonLd => "JSON-LD",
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

impl std::fmt::Display for RdfSyntax {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why input could not be read as RDF, with the position where known
/// (1-based line and column, columns counted in characters).
///
/// The message starts with the syntax that was being read ("Turtle: ...")
/// so that a person sees both what was expected and what went wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}{message}", position.map(|(l, c)| format!("line {l}, column {c}: ")).unwrap_or_default())]
pub struct RdfInputError {
    /// 1-based line and column of the error, when the parser knows it.
    pub position: Option<(u64, u64)>,
    /// What is wrong.
    pub message: String,
    /// Set when what is wrong is a literal or IRI longer than the
    /// [`InputLimits`] allow (the input is fine otherwise).
    pub over_limit: Option<OverLimit>,
}

impl RdfInputError {
    /// An error with a message and maybe a position.
    pub fn new(position: Option<(u64, u64)>, message: impl Into<String>) -> Self {
        RdfInputError {
            position,
            message: message.into(),
            over_limit: None,
        }
    }
}

/// Parses a document into triples under the default [`InputLimits`];
/// quads in named graphs are refused.
pub fn parse_triples(
    data: &[u8],
    syntax: RdfSyntax,
    base_iri: Option<&str>,
) -> Result<Vec<Triple>, RdfInputError> {
    parse_triples_with(data, syntax, base_iri, &InputLimits::DEFAULT)
}

/// Parses a document into triples under explicit limits; quads in named
/// graphs are refused.
pub fn parse_triples_with(
    data: &[u8],
    syntax: RdfSyntax,
    base_iri: Option<&str>,
    limits: &InputLimits,
) -> Result<Vec<Triple>, RdfInputError> {
    prescan::check(data, syntax, limits).map_err(|e| RdfInputError {
        position: e.offset.map(|o| position_of(data, o)),
        message: format!("{syntax}: {}", e.message),
        over_limit: e.over_limit,
    })?;
    let triples = match syntax {
        RdfSyntax::RdfXml => parse_rdf_xml(data, base_iri)?,
        _ => parse_generic(data, syntax, base_iri)?,
    };
    if limits.max_literal_bytes != usize::MAX {
        // The pre-scan measures tokens as written; the exact check is on
        // the terms made (JSON-LD values, IRIs resolved against a base).
        for t in &triples {
            limits.check_triple(t).map_err(|over| RdfInputError {
                position: None,
                message: format!("{syntax}: {over}"),
                over_limit: Some(over),
            })?;
        }
    }
    Ok(triples)
}

fn parse_generic(
    data: &[u8],
    syntax: RdfSyntax,
    base_iri: Option<&str>,
) -> Result<Vec<Triple>, RdfInputError> {
    let mut parser = RdfParser::from_format(syntax.format());
    if let Some(base) = base_iri {
        parser = parser.with_base_iri(base).map_err(|e| bad_base(base, &e))?;
    }
    let mut out = Vec::new();
    for quad in parser.for_slice(data) {
        let quad = quad.map_err(|e| {
            let position = e.location().map(|r| (r.start.line + 1, r.start.column + 1));
            RdfInputError::new(position, with_hint(format!("{syntax}: {e}"), data, syntax))
        })?;
        if !quad.graph_name.is_default_graph() {
            return Err(RdfInputError::new(
                None,
                format!(
                    "{syntax}: a named graph ({}) is not allowed here; an item is one graph",
                    quad.graph_name
                ),
            ));
        }
        out.push(Triple::new(quad.subject, quad.predicate, quad.object));
    }
    Ok(out)
}

/// RDF/XML goes to oxrdfxml directly because only its own slice parser
/// tells where it stopped; oxigraph's wrapper drops the position.
fn parse_rdf_xml(data: &[u8], base_iri: Option<&str>) -> Result<Vec<Triple>, RdfInputError> {
    let mut parser = oxrdfxml::RdfXmlParser::new();
    if let Some(base) = base_iri {
        parser = parser.with_base_iri(base).map_err(|e| bad_base(base, &e))?;
    }
    let mut parser = parser.for_slice(data);
    let mut out = Vec::new();
    while let Some(triple) = parser.next() {
        match triple {
            Ok(t) => out.push(t),
            Err(e) => {
                let offset = usize::try_from(parser.buffer_position()).unwrap_or(usize::MAX);
                return Err(RdfInputError::new(
                    Some(position_of(data, offset.min(data.len()))),
                    with_hint(format!("RDF/XML: {e}"), data, RdfSyntax::RdfXml),
                ));
            }
        }
    }
    Ok(out)
}

fn bad_base(base: &str, e: &dyn std::fmt::Display) -> RdfInputError {
    RdfInputError::new(None, format!("base IRI {base:?} is not valid: {e}"))
}

/// Adds "this looks like X" when the input plainly is another syntax than
/// the one it was read as (a `.ttl` name on an RDF/XML file, say).
fn with_hint(message: String, data: &[u8], syntax: RdfSyntax) -> String {
    match sniff(data) {
        Some(seen) if seen != syntax => {
            format!("{message} (the input looks like {seen}, not {syntax})")
        }
        _ => message,
    }
}

/// A guess at a document's syntax from its first bytes; `None` when unsure.
pub fn sniff(data: &[u8]) -> Option<RdfSyntax> {
    let data = data.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(data);
    let start = data.iter().position(|b| !b.is_ascii_whitespace())?;
    let head = &data[start..data.len().min(start + 256)];
    let starts = |p: &[u8]| head.len() >= p.len() && head[..p.len()].eq_ignore_ascii_case(p);
    if starts(b"<?xml") || starts(b"<rdf:") || starts(b"<!DOCTYPE") || starts(b"<!--") {
        Some(RdfSyntax::RdfXml)
    } else if head[0] == b'{' {
        Some(RdfSyntax::JsonLd)
    } else if starts(b"@prefix") || starts(b"@base") || starts(b"prefix ") || starts(b"base ") {
        Some(RdfSyntax::Turtle)
    } else {
        None
    }
}

/// The 1-based line and column (in characters) of a byte offset.
pub(crate) fn position_of(data: &[u8], offset: usize) -> (u64, u64) {
    let before = &data[..offset.min(data.len())];
    let line_start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    // Count characters, not bytes: every byte that does not continue a
    // UTF-8 sequence starts one.
    let column = before[line_start..]
        .iter()
        .filter(|&&b| (b & 0xC0) != 0x80)
        .count()
        + 1;
    (line as u64, column as u64)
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
