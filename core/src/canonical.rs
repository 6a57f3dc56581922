//! Canonical N-Triples: the one byte-exact form of an item's triples that the
//! fleet repository stores and the merge compares (docs/sync.md).
//!
//! A [`CanonicalGraph`] is a sorted, duplicate-free list of N-Triples lines
//! with no blank nodes. Blank nodes are replaced by skolem IRIs whose names
//! are hashes of the node's neighbourhood (see [`skolem`]), so the same input
//! gives the same file on every run and machine, and the same `[ ... ]`
//! written in base, ours and theirs of a merge gets the same IRI on all three
//! sides. Every constructor upholds the invariant; nothing may push an
//! unsorted line. Lines are written by [`push_line`], which must stay
//! byte-identical to oxrdf's `Display` (a test checks it), because files
//! written before and after any optimisation must compare equal.

pub mod literal;
pub mod skolem;

use crate::rdf_input::{InputLimits, RdfInputError, RdfSyntax};
use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::{Literal, NamedOrBlankNode, Term, Triple};

/// An item's triples in canonical form: sorted, unique N-Triples lines.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash)]
pub struct CanonicalGraph {
    /// Each line is `<s> <p> o .` without the newline.
    lines: Vec<String>,
}

impl CanonicalGraph {
    /// The empty graph (the file of an absent item is empty).
    pub fn empty() -> Self {
        Self::default()
    }

    /// Canonicalizes triples, skolemizing blank nodes under `genid_prefix`
    /// (normally [`crate::ids::GraphBase::genid_prefix`]).
    pub fn from_triples(triples: impl IntoIterator<Item = Triple>, genid_prefix: &str) -> Self {
        // Literals first: a key (`kb:order 04`) names a node by its value.
        let triples: Vec<Triple> = triples.into_iter().map(literal::canonical_triple).collect();
        let has_blank = triples.iter().any(has_blank_node);
        let triples = if has_blank {
            skolem::skolemize(triples, genid_prefix)
        } else {
            triples
        };
        let lines = triples
            .iter()
            .map(|t| {
                let mut line = String::with_capacity(line_len_hint(t));
                push_line(&mut line, t);
                line
            })
            .collect();
        Self::from_lines(lines)
    }

    /// Reads a document of any supported syntax into canonical form.
    pub fn parse(
        data: &[u8],
        syntax: RdfSyntax,
        genid_prefix: &str,
    ) -> Result<Self, RdfInputError> {
        let triples = crate::rdf_input::parse_triples(data, syntax, None)?;
        Ok(Self::from_triples(triples, genid_prefix))
    }

    /// Reads N-Triples such as a repository file. Text that is already
    /// canonical (every line exactly as [`push_line`] writes it, sorted,
    /// unique, no blank nodes) is taken as it is, without re-sorting; any
    /// other valid N-Triples is canonicalized. No input limits apply: this
    /// is for files the hub wrote, which passed the limits on ingest.
    pub fn parse_ntriples(text: &str, genid_prefix: &str) -> Result<Self, RdfInputError> {
        Self::parse_ntriples_against(text, genid_prefix, &CanonicalGraph::empty())
    }

    /// Like [`CanonicalGraph::parse_ntriples`], trusting the lines `known`
    /// already holds: a three-way merge reads base first and then only
    /// checks the lines ours and theirs changed (a linear walk, since both
    /// are sorted).
    pub fn parse_ntriples_against(
        text: &str,
        genid_prefix: &str,
        known: &CanonicalGraph,
    ) -> Result<Self, RdfInputError> {
        if let Some(lines) = canonical_lines(text, known) {
            return Ok(Self::from_sorted_unique_lines(lines));
        }
        let mut triples = Vec::new();
        for quad in RdfParser::from_format(RdfFormat::NTriples).for_slice(text.as_bytes()) {
            let quad = quad.map_err(|e| {
                RdfInputError::new(
                    e.location().map(|r| (r.start.line + 1, r.start.column + 1)),
                    format!("N-Triples: {e}"),
                )
            })?;
            triples.push(Triple::new(quad.subject, quad.predicate, quad.object));
        }
        Ok(Self::from_triples(triples, genid_prefix))
    }

    /// Like [`CanonicalGraph::parse`] under explicit input limits.
    pub fn parse_with(
        data: &[u8],
        syntax: RdfSyntax,
        genid_prefix: &str,
        limits: &InputLimits,
    ) -> Result<Self, RdfInputError> {
        let triples = crate::rdf_input::parse_triples_with(data, syntax, None, limits)?;
        Ok(Self::from_triples(triples, genid_prefix))
    }

    /// Sorts and deduplicates lines that are already valid N-Triples lines
    /// without blank nodes; the caller guarantees the lines' validity.
    pub(crate) fn from_lines(mut lines: Vec<String>) -> Self {
        sort_lines(&mut lines);
        lines.dedup();
        Self { lines }
    }

    /// Wraps lines the caller has already sorted and deduplicated.
    pub(crate) fn from_sorted_unique_lines(lines: Vec<String>) -> Self {
        debug_assert!(lines.windows(2).all(|w| w[0] < w[1]));
        Self { lines }
    }

    /// The canonical lines, sorted.
    pub fn lines(&self) -> &[String] {
        &self.lines
    }

    /// Number of triples.
    pub fn len(&self) -> usize {
        self.lines.len()
    }

    /// True when the graph has no triples.
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }

    /// Whether the graph holds this canonical line.
    pub fn contains_line(&self, line: &str) -> bool {
        self.lines
            .binary_search_by(|l| l.as_str().cmp(line))
            .is_ok()
    }

    /// The file text: one line per triple, each ending in a newline.
    pub fn to_ntriples(&self) -> String {
        let mut out = String::with_capacity(self.lines.iter().map(|l| l.len() + 1).sum());
        for line in &self.lines {
            out.push_str(line);
            out.push('\n');
        }
        out
    }

    /// The triples as oxrdf values.
    pub fn triples(&self) -> Vec<Triple> {
        crate::rdf_input::parse_canonical_lines(&self.lines)
    }

    /// Lines in `self` but not in `other`, in order (a linear merge walk).
    pub fn minus<'a>(&'a self, other: &CanonicalGraph) -> Vec<&'a str> {
        let mut out = Vec::new();
        let mut j = 0;
        for line in &self.lines {
            while j < other.lines.len() && other.lines[j] < *line {
                j += 1;
            }
            if j >= other.lines.len() || other.lines[j] != *line {
                out.push(line.as_str());
            }
        }
        out
    }
}

/// Sorts lines bytewise. Item lines share long prefixes (the fleet's IRIs),
/// so each line is keyed by the 8 bytes after the prefix all lines share and
/// most comparisons are one integer compare; ties fall back to the strings.
/// Lines never hold a NUL byte (it is written `\u0000`), so the zero padding
/// of short keys orders a prefix first, as the string order does.
fn sort_lines(lines: &mut Vec<String>) {
    if lines.len() < 64 {
        lines.sort_unstable();
        return;
    }
    let first = lines[0].as_bytes();
    let mut lcp = first.len();
    for l in lines.iter() {
        let b = l.as_bytes();
        lcp = lcp.min(b.len());
        lcp = first[..lcp]
            .iter()
            .zip(b)
            .take_while(|(x, y)| x == y)
            .count();
        if lcp == 0 {
            break;
        }
    }
    let key = |l: &str| -> u64 {
        let b = &l.as_bytes()[lcp..];
        let mut k = [0u8; 8];
        let n = b.len().min(8);
        k[..n].copy_from_slice(&b[..n]);
        u64::from_be_bytes(k)
    };
    let mut keyed: Vec<(u64, String)> = lines.drain(..).map(|l| (key(&l), l)).collect();
    keyed.sort_unstable_by(|a, b| a.0.cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    lines.extend(keyed.into_iter().map(|(_, l)| l));
}

/// The canonical lines of `text` when every line of it is written as
/// [`push_line`] writes it, or `None`. Sorted, unique text (a repository
/// file) is taken as it is, and lines that `known` holds are trusted; text
/// whose lines are canonical but out of order or repeated (a concatenation,
/// a hand-sorted file) is sorted and deduplicated without a full parse.
/// Every distinct IRI is validated once.
fn canonical_lines(text: &str, known: &CanonicalGraph) -> Option<Vec<String>> {
    let mut checked = IriCache::default();
    let known = known.lines();
    let mut k = 0;
    let mut sorted = true;
    let mut previous: Option<&str> = None;
    let mut lines = Vec::with_capacity(text.len() / 64);
    for line in text.split_terminator('\n') {
        sorted = sorted && previous.is_none_or(|p| p < line);
        previous = Some(line);
        let mut trusted = false;
        if sorted {
            while k < known.len() && known[k].as_str() < line {
                k += 1;
            }
            trusted = known.get(k).is_some_and(|l| l == line);
        }
        if !trusted && !is_canonical_line(line, &mut checked) {
            return None;
        }
        lines.push(line.to_owned());
    }
    if !sorted {
        sort_lines(&mut lines);
        lines.dedup();
    }
    Some(lines)
}

/// IRIs already validated in one pass. Canonical files are sorted, so a
/// line's subject is usually the previous line's, and an item uses a handful
/// of predicates: remembering a few recent IRIs skips most of the full IRI
/// validation that would otherwise dominate, without hashing every IRI.
#[derive(Default)]
struct IriCache<'a> {
    recent: [&'a str; 8],
    next: usize,
}

impl<'a> IriCache<'a> {
    fn check(&mut self, iri: &'a str) -> bool {
        if !iri.is_empty() && self.recent.contains(&iri) {
            return true;
        }
        let ok = oxigraph::model::NamedNodeRef::new(iri).is_ok();
        if ok {
            self.recent[self.next] = iri;
            self.next = (self.next + 1) % self.recent.len();
        }
        ok
    }
}

/// Whether a line is exactly what [`push_line`] writes for some triple
/// without blank nodes: `<s> <p> o .` with valid IRIs, a literal quoted and
/// escaped as [`push_quoted`] does, a lower-case language tag, no
/// `^^xsd:string`. This is the fast path's whole validation, so it must
/// accept nothing the N-Triples parser would refuse or read differently.
fn is_canonical_line<'a>(line: &'a str, cache: &mut IriCache<'a>) -> bool {
    let mut take_iri = |s: &'a str| -> Option<&'a str> {
        let s = s.strip_prefix('<')?;
        let end = s.find('>')?;
        cache.check(&s[..end]).then_some(&s[end + 1..])
    };
    let mut check = |line: &'a str| -> Option<()> {
        let rest = line.strip_suffix(" .")?;
        let rest = take_iri(rest)?.strip_prefix(' ')?;
        let object = take_iri(rest)?.strip_prefix(' ')?;
        if object.starts_with('<') {
            return take_iri(object)?.is_empty().then_some(());
        }
        let after = canonical_quoted(object)?;
        if after.is_empty() {
            Some(())
        } else if let Some(tag) = after.strip_prefix('@') {
            let l = Literal::new_language_tagged_literal("", tag).ok()?;
            (l.language() == Some(tag)).then_some(())
        } else {
            let dt = after.strip_prefix("^^")?;
            let inner = dt.strip_prefix('<')?.strip_suffix('>')?;
            // A value-compared datatype must be in its canonical form (a
            // lexical form with an escape is ill-typed, kept as written).
            let lexical = &object[1..object.len() - after.len() - 1];
            let canonical_value = !literal::is_canonicalized(inner)
                || lexical.contains('\\')
                || literal::is_canonical_form(inner, lexical);
            (take_iri(dt)?.is_empty() && inner != crate::vocab::xsd::STRING && canonical_value)
                .then_some(())
        }
    };
    check(line).is_some()
}

/// The rest after a string quoted exactly as [`push_quoted`] writes it.
fn canonical_quoted(s: &str) -> Option<&str> {
    let body = s.strip_prefix('"')?;
    let mut chars = body.char_indices();
    while let Some((i, c)) = chars.next() {
        match c {
            '"' => return Some(&body[i + 1..]),
            '\\' => match chars.next()?.1 {
                'b' | 't' | 'n' | 'f' | 'r' | '"' | '\\' => {}
                'u' => {
                    let mut v = 0u32;
                    for _ in 0..4 {
                        let d = chars.next()?.1;
                        if d.is_ascii_lowercase() {
                            return None;
                        }
                        v = v * 16 + d.to_digit(16)?;
                    }
                    let escaped_as_u = matches!(v, 0..=0x1F | 0x7F | 0xFFFE | 0xFFFF)
                        && !matches!(v, 0x8 | 0x9 | 0xA | 0xC | 0xD);
                    if !escaped_as_u {
                        return None;
                    }
                }
                _ => return None,
            },
            '\0'..='\u{1F}' | '\u{7F}' | '\u{FFFE}' | '\u{FFFF}' => return None,
            _ => {}
        }
    }
    None
}

/// Whether a triple has a blank subject or object.
pub(crate) fn has_blank_node(t: &Triple) -> bool {
    matches!(t.subject, NamedOrBlankNode::BlankNode(_)) || matches!(t.object, Term::BlankNode(_))
}

/// The canonical N-Triples line of one triple without blank nodes.
pub fn line_of(triple: &Triple) -> String {
    let mut line = String::with_capacity(line_len_hint(triple));
    push_line(&mut line, triple);
    line
}

fn line_len_hint(t: &Triple) -> usize {
    let object = match &t.object {
        Term::NamedNode(n) => n.as_str().len() + 2,
        Term::BlankNode(b) => b.as_str().len() + 2,
        Term::Literal(l) => l.value().len() + l.datatype().as_str().len() + 6,
    };
    let subject = match &t.subject {
        NamedOrBlankNode::NamedNode(n) => n.as_str().len() + 2,
        NamedOrBlankNode::BlankNode(b) => b.as_str().len() + 2,
    };
    subject + t.predicate.as_str().len() + object + 6
}

/// Appends the N-Triples line of a triple (`<s> <p> o .`, no newline),
/// byte-identical to `format!("{triple} .")`, without the formatting
/// machinery.
pub fn push_line(out: &mut String, t: &Triple) {
    match &t.subject {
        NamedOrBlankNode::NamedNode(n) => push_iri(out, n.as_str()),
        NamedOrBlankNode::BlankNode(b) => {
            out.push_str("_:");
            out.push_str(b.as_str());
        }
    }
    out.push(' ');
    push_iri(out, t.predicate.as_str());
    out.push(' ');
    push_term(out, &t.object);
    out.push_str(" .");
}

/// Appends one term in N-Triples form.
pub fn push_term(out: &mut String, term: &Term) {
    match term {
        Term::NamedNode(n) => push_iri(out, n.as_str()),
        Term::BlankNode(b) => {
            out.push_str("_:");
            out.push_str(b.as_str());
        }
        Term::Literal(l) => push_literal(out, l),
    }
}

fn push_iri(out: &mut String, iri: &str) {
    out.push('<');
    out.push_str(iri);
    out.push('>');
}

fn push_literal(out: &mut String, l: &Literal) {
    push_quoted(out, l.value());
    if let Some(language) = l.language() {
        out.push('@');
        out.push_str(language);
    } else if l.datatype().as_str() != crate::vocab::xsd::STRING {
        out.push_str("^^");
        push_iri(out, l.datatype().as_str());
    }
}

/// Quotes a string exactly as oxrdf's `print_quoted_str` does.
fn push_quoted(out: &mut String, value: &str) {
    out.push('"');
    let needs_escape = value
        .bytes()
        .any(|b| b < 0x20 || b == 0x7F || b == b'"' || b == b'\\' || b == 0xEF);
    if !needs_escape {
        out.push_str(value);
    } else {
        for c in value.chars() {
            match c {
                '\u{8}' => out.push_str("\\b"),
                '\t' => out.push_str("\\t"),
                '\n' => out.push_str("\\n"),
                '\u{C}' => out.push_str("\\f"),
                '\r' => out.push_str("\\r"),
                '"' => out.push_str("\\\""),
                '\\' => out.push_str("\\\\"),
                '\0'..='\u{1F}' | '\u{7F}' | '\u{FFFE}' | '\u{FFFF}' => {
                    use std::fmt::Write;
                    // Writing to a String cannot fail.
                    let _ = write!(out, "\\u{:04X}", u32::from(c));
                }
                _ => out.push(c),
            }
        }
    }
    out.push('"');
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rdf_input::{RdfSyntax, parse_triples};

    const GENID: &str = "https://kb.example.org/demo/.well-known/genid/";

    fn canon(ttl: &str) -> CanonicalGraph {
        let triples = parse_triples(ttl.as_bytes(), RdfSyntax::Turtle, None).expect("valid turtle");
        CanonicalGraph::from_triples(triples, GENID)
    }

    #[test]
    fn canonical_form_is_sorted_unique_and_blank_free() {
        let g = canon(
            "@prefix kb: <https://w3id.org/fleetkb#> .
             <http://x/b> kb:name \"b\" . <http://x/a> kb:name \"a\" . <http://x/a> kb:name \"a\" .
             <http://x/a> kb:parameter [ kb:thematicRole kb:actsOnObject ] .",
        );
        assert_eq!(g.len(), 4);
        assert!(g.lines().windows(2).all(|w| w[0] < w[1]));
        assert!(!g.to_ntriples().contains("_:"));
        assert!(g.to_ntriples().contains(GENID));
        assert!(g.to_ntriples().ends_with(".\n"));
    }

    #[test]
    fn the_same_blank_structure_gets_the_same_skolem_iri_every_time() {
        let ttl = "@prefix kb: <https://w3id.org/fleetkb#> .
            <http://x/put> kb:hasStep [ kb:order 1 ; kb:invokes <http://x/grasp> ] ,
                                      [ kb:order 2 ; kb:invokes <http://x/release> ] .";
        let first = canon(ttl);
        let reordered = canon(
            "@prefix kb: <https://w3id.org/fleetkb#> .
            <http://x/put> kb:hasStep [ kb:invokes <http://x/release> ; kb:order 2 ] .
            <http://x/put> kb:hasStep [ kb:invokes <http://x/grasp> ; kb:order 1 ] .",
        );
        assert_eq!(first, reordered);
        // Two distinct steps stay two distinct nodes.
        let steps: std::collections::BTreeSet<&str> = first
            .lines()
            .iter()
            .filter(|l| l.contains("hasStep"))
            .map(|l| l.rsplit_once(' ').map_or("", |x| x.0))
            .collect();
        assert_eq!(steps.len(), 2);
    }

    #[test]
    fn minus_walks_both_sorted_lists() {
        let a = canon("<http://x/a> <http://x/p> 1 , 2 , 3 .");
        let b = canon("<http://x/a> <http://x/p> 2 , 4 .");
        let only_a = a.minus(&b);
        assert_eq!(only_a.len(), 2);
        assert!(only_a.iter().all(|l| !b.contains_line(l)));
    }
}
