//! RDF Patch (Apache Jena RDF Delta): reading, writing, diffing and applying.
//!
//! The text format is <https://afs.github.io/rdf-delta/rdf-patch.html>: rows
//! of a code and terms ending in `.`; headers (`H name value .`) first, then
//! changes (`A`/`D` with 3 terms for the default graph or 4 for a named one,
//! `PA`/`PD` prefixes), optionally inside `TX .` ... `TC .` or `TA .`.
//! The dialect is the one Apache Jena writes and reads (docs/rdf-patch.md):
//! a leading UTF-8 byte order mark is skipped, header names are matched
//! without regard to case (`H ID`, `H Prev`; `H previous` is `prev`, as in
//! Jena's `PatchHeader`), `TB` starts a transaction as `TX` does (older
//! writers), `Z` (a segment marker) and the optional graph of `PA`/`PD` are
//! read and ignored. What Jena refuses is refused here with a position, and
//! so are the two things of Jena's that the hub has no use for: RDF-star
//! quoted triples (`<< ... >>`) and long (triple-quoted) strings, which no
//! writer of RDF Patch emits. Unlike Jena's reader, a row must stay on one
//! line, which every RDF Patch writer does; it is what lets an error say
//! "missing '.' at the end of this line".
//! A [`Patch`] keeps what a receiver needs: the `id` and `prev` headers,
//! the other headers as written, and the committed changes in order; an
//! aborted transaction (`TA`) leaves nothing behind, and `PA`/`PD` rows
//! are checked and dropped: terms are full IRIs, as every writer of RDF
//! Patch writes them. A prefixed name (`ex:s`, `^^xsd:integer`) is refused:
//! Jena's reader refuses it as a datatype and reads `ex:s` as the IRI
//! `<ex>`, so a patch using one would mean one thing here and another
//! there. `core/tests/patch_jena.rs` holds this reader to Jena's verdicts.
//!
//! The one thing to know before changing [`apply`]: blank nodes of added
//! quads are skolemized per graph over all the added triples of that graph
//! in the patch at once, with the same neighbourhood naming as
//! [`CanonicalGraph::from_triples`]. So one label in one graph of one patch
//! is one node, the IRIs depend on what the patch says about the node and
//! never on its label, applying the same patch twice gives the same IRIs,
//! and pushing a `[ ... ]` by patch or by a whole Turtle file gives the
//! same IRIs as long as the patch carries every triple that touches it.

use crate::canonical::{CanonicalGraph, push_line, push_term, skolem};
use oxigraph::model::{
    BlankNode, GraphName, Literal, NamedNode, NamedOrBlankNode, Quad, Term, Triple,
};
use std::collections::{BTreeMap, HashMap};

/// A dataset of item graphs: graph IRI to its canonical triples.
///
/// The default graph, when a patch touches it, is the key `""`.
pub type Dataset = BTreeMap<String, CanonicalGraph>;

/// Whether a change adds or deletes its quad.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Op {
    Add,
    Delete,
}

/// One `A` or `D` line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Change {
    pub op: Op,
    pub quad: Quad,
}

/// A parsed patch: the `H id` and `H prev` headers, other headers, changes.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Patch {
    /// `H id <iri>`: the client-chosen unique id, as the IRI string.
    pub id: Option<String>,
    /// `H prev <iri>`: the base version, as the IRI string.
    pub prev: Option<String>,
    /// Every other header, name and value as written.
    pub headers: Vec<(String, String)>,
    pub changes: Vec<Change>,
}

/// Why a patch could not be read, with its 1-based line and column.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}, column {column}: {message}")]
pub struct PatchError {
    pub line: u64,
    pub column: u64,
    pub message: String,
}

impl Patch {
    /// Parses RDF Patch text.
    pub fn parse(text: &str) -> Result<Patch, PatchError> {
        // A byte order mark is no character of the patch: Windows editors
        // and some Java writers put one in front of UTF-8 text. Columns
        // count from the character after it, as an editor shows them.
        Parser::new(text.strip_prefix('\u{FEFF}').unwrap_or(text)).parse()
    }

    /// Writes the patch as RDF Patch text, one transaction: headers (`id`,
    /// `prev`, then the others in order), `TX .`, one row per change with
    /// N-Quads terms, `TC .`.
    pub fn to_text(&self) -> String {
        let mut out = String::with_capacity(64 + self.changes.len() * 120);
        if let Some(id) = &self.id {
            out.push_str("H id <");
            out.push_str(id);
            out.push_str("> .\n");
        }
        if let Some(prev) = &self.prev {
            out.push_str("H prev <");
            out.push_str(prev);
            out.push_str("> .\n");
        }
        for (name, value) in &self.headers {
            out.push_str("H ");
            out.push_str(name);
            out.push(' ');
            out.push_str(value);
            out.push_str(" .\n");
        }
        out.push_str("TX .\n");
        for change in &self.changes {
            out.push_str(match change.op {
                Op::Add => "A ",
                Op::Delete => "D ",
            });
            push_quad(&mut out, &change.quad);
            out.push('\n');
        }
        out.push_str("TC .\n");
        out
    }
}

/// Appends `s p o [g] .` in N-Quads form.
fn push_quad(out: &mut String, q: &Quad) {
    match &q.subject {
        NamedOrBlankNode::NamedNode(n) => push_term(out, &Term::NamedNode(n.clone())),
        NamedOrBlankNode::BlankNode(b) => push_term(out, &Term::BlankNode(b.clone())),
    }
    out.push_str(" <");
    out.push_str(q.predicate.as_str());
    out.push_str("> ");
    push_term(out, &q.object);
    match &q.graph_name {
        GraphName::NamedNode(g) => {
            out.push_str(" <");
            out.push_str(g.as_str());
            out.push('>');
        }
        GraphName::BlankNode(b) => {
            out.push_str(" _:");
            out.push_str(b.as_str());
        }
        GraphName::DefaultGraph => {}
    }
    out.push_str(" .");
}

/// The key of a quad's graph in a [`Dataset`]; `None` for a blank graph
/// name, which names no item.
fn graph_key(g: &GraphName) -> Option<&str> {
    match g {
        GraphName::NamedNode(n) => Some(n.as_str()),
        GraphName::DefaultGraph => Some(""),
        GraphName::BlankNode(_) => None,
    }
}

fn graph_of_key(key: &str) -> GraphName {
    if key.is_empty() {
        GraphName::DefaultGraph
    } else {
        GraphName::NamedNode(NamedNode::new_unchecked(key))
    }
}

/// The changes that turn `old` into `new`: for each graph in order, `D`
/// rows for removed lines, then `A` rows for added lines, each in line
/// order.
pub fn diff(old: &Dataset, new: &Dataset) -> Vec<Change> {
    let empty = CanonicalGraph::empty();
    let mut keys: Vec<&String> = old.keys().chain(new.keys()).collect();
    keys.sort_unstable();
    keys.dedup();
    let mut out = Vec::new();
    for key in keys {
        let before = old.get(key).unwrap_or(&empty);
        let after = new.get(key).unwrap_or(&empty);
        if before == after {
            continue;
        }
        let graph = graph_of_key(key);
        for (op, lines) in [
            (Op::Delete, before.minus(after)),
            (Op::Add, after.minus(before)),
        ] {
            for t in parse_lines(&lines) {
                out.push(Change {
                    op,
                    quad: Quad::new(t.subject, t.predicate, t.object, graph.clone()),
                });
            }
        }
    }
    out
}

fn parse_lines(lines: &[&str]) -> Vec<Triple> {
    let owned: Vec<String> = lines.iter().map(|l| (*l).to_owned()).collect();
    crate::rdf_input::parse_canonical_lines(&owned)
}

/// Applies changes to a dataset, skolemizing blank nodes of added quads
/// under `genid_prefix`; a deletion of an absent triple is a no-op.
///
/// Changes apply in order (an `A` then a `D` of one quad leaves it absent).
/// A `D` with a blank node matches the node an `A` of the same label in the
/// same graph of this patch created, and nothing otherwise (stored items
/// hold no blank nodes). A graph left empty disappears from the dataset.
/// Quads in a blank-named graph name no item and are ignored.
pub fn apply(old: &Dataset, changes: &[Change], genid_prefix: &str) -> Dataset {
    let mut by_graph: BTreeMap<&str, Vec<&Change>> = BTreeMap::new();
    for c in changes {
        if let Some(key) = graph_key(&c.quad.graph_name) {
            by_graph.entry(key).or_default().push(c);
        }
    }
    let mut out = old.clone();
    let mut line = String::new();
    for (key, changes) in by_graph {
        let added_with_blanks: Vec<Triple> = changes
            .iter()
            .filter(|c| c.op == Op::Add)
            .map(|c| triple_of(&c.quad))
            .filter(crate::canonical::has_blank_node)
            .collect();
        let iris = if added_with_blanks.is_empty() {
            HashMap::new()
        } else {
            skolem::skolem_iris(&added_with_blanks, genid_prefix)
        };
        // The last change to a line decides whether it is present.
        let mut last: HashMap<String, Op> = HashMap::with_capacity(changes.len());
        for c in changes {
            let Some(t) = resolve(triple_of(&c.quad), &iris) else {
                continue;
            };
            line.clear();
            push_line(&mut line, &t);
            last.insert(line.clone(), c.op);
        }
        let before = out.remove(key).unwrap_or_default();
        let mut added: Vec<String> = Vec::new();
        let mut deleted: Vec<String> = Vec::new();
        for (l, op) in last {
            match op {
                Op::Add if !before.contains_line(&l) => added.push(l),
                Op::Delete if before.contains_line(&l) => deleted.push(l),
                _ => {}
            }
        }
        added.sort_unstable();
        deleted.sort_unstable();
        let after = merge_sorted(before.lines(), &added, &deleted);
        if !after.is_empty() {
            out.insert(
                key.to_owned(),
                CanonicalGraph::from_sorted_unique_lines(after),
            );
        }
    }
    out
}

/// The quad's triple with its literal in canonical form, so a `D` of
/// `"01"^^xsd:integer` removes the stored `"1"^^xsd:integer`.
fn triple_of(q: &Quad) -> Triple {
    crate::canonical::literal::canonical_triple(Triple::new(
        q.subject.clone(),
        q.predicate.clone(),
        q.object.clone(),
    ))
}

/// The triple with its blank nodes replaced by their skolem IRIs; `None`
/// when a blank node has no IRI (a deletion naming a node nobody added).
fn resolve(t: Triple, iris: &HashMap<BlankNode, NamedNode>) -> Option<Triple> {
    let subject = match t.subject {
        NamedOrBlankNode::BlankNode(b) => NamedOrBlankNode::NamedNode(iris.get(&b)?.clone()),
        s => s,
    };
    let object = match t.object {
        Term::BlankNode(b) => Term::NamedNode(iris.get(&b)?.clone()),
        o => o,
    };
    Some(Triple::new(subject, t.predicate, object))
}

/// `base - deleted + added`, all three sorted; `added` holds no line of
/// `base` and `deleted` only lines of it.
fn merge_sorted(base: &[String], added: &[String], deleted: &[String]) -> Vec<String> {
    let mut out = Vec::with_capacity(base.len() + added.len() - deleted.len().min(base.len()));
    let (mut a, mut d) = (0, 0);
    for line in base {
        while a < added.len() && added[a] < *line {
            out.push(added[a].clone());
            a += 1;
        }
        while d < deleted.len() && deleted[d] < *line {
            d += 1;
        }
        if d < deleted.len() && deleted[d] == *line {
            d += 1;
        } else {
            out.push(line.clone());
        }
    }
    out.extend(added[a..].iter().cloned());
    out
}

// ---------------------------------------------------------------- reading

/// A token with the position of its first character and just after its
/// last.
#[derive(Debug, Clone)]
struct Token<'a> {
    kind: Tok<'a>,
    start: (u64, u64),
    end: (u64, u64),
    /// The token as written.
    text: &'a str,
}

#[derive(Debug, Clone)]
enum Tok<'a> {
    /// A keyword or prefixed name (`A`, `TX`, `id`, `ex:thing`).
    Word(&'a str),
    Iri(String),
    Blank(String),
    /// A Turtle number or boolean, as written.
    Number(&'a str),
    /// A literal: its value, then `@lang` or `^^datatype` if any.
    Literal(String, Option<Suffix<'a>>),
    Dot,
}

#[derive(Debug, Clone)]
enum Suffix<'a> {
    Lang(&'a str),
    Iri(String),
}

struct Lexer<'a> {
    text: &'a str,
    pos: usize,
    line: u64,
    column: u64,
}

fn err(at: (u64, u64), message: impl Into<String>) -> PatchError {
    PatchError {
        line: at.0,
        column: at.1,
        message: message.into(),
    }
}

impl<'a> Lexer<'a> {
    fn here(&self) -> (u64, u64) {
        (self.line, self.column)
    }

    fn peek(&self) -> Option<char> {
        self.text[self.pos..].chars().next()
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.pos += c.len_utf8();
        if c == '\n' {
            self.line += 1;
            self.column = 1;
        } else {
            self.column += 1;
        }
        Some(c)
    }

    fn skip_space_and_comments(&mut self) {
        while let Some(c) = self.peek() {
            if c.is_whitespace() {
                self.bump();
            } else if c == '#' {
                while self.peek().is_some_and(|c| c != '\n') {
                    self.bump();
                }
            } else {
                break;
            }
        }
    }

    fn next_token(&mut self) -> Result<Option<Token<'a>>, PatchError> {
        self.skip_space_and_comments();
        let start = self.here();
        let from = self.pos;
        let Some(c) = self.peek() else {
            return Ok(None);
        };
        let next = self.text[self.pos + c.len_utf8()..].chars().next();
        let kind = match c {
            // `.5` is a decimal, as in Turtle.
            '.' if !next.is_some_and(|n| n.is_ascii_digit()) => {
                self.bump();
                Tok::Dot
            }
            '<' if next == Some('<') => {
                return Err(err(
                    start,
                    "RDF-star quoted triples (<< ... >>) are not supported: an item graph holds plain triples",
                ));
            }
            '"' | '\'' if self.text.as_bytes()[self.pos..].starts_with(&[c as u8; 3]) => {
                return Err(err(
                    start,
                    "long (triple-quoted) strings are not supported in RDF Patch: write the literal on one line with \\n escapes",
                ));
            }
            '<' => {
                let iri = self.iri()?;
                if let Some(label) = iri.strip_prefix("_:") {
                    // Jena writes blank nodes as `<_:label>`.
                    Tok::Blank(label.to_owned())
                } else {
                    Tok::Iri(iri)
                }
            }
            '"' | '\'' => {
                let value = self.string(c)?;
                let suffix = self.literal_suffix()?;
                Tok::Literal(value, suffix)
            }
            _ => {
                let word = self.word();
                if word.is_empty() {
                    return Err(err(start, format!("unexpected character {c:?}")));
                }
                if let Some(label) = word.strip_prefix("_:") {
                    Tok::Blank(label.to_owned())
                } else if word
                    .starts_with(|c: char| c.is_ascii_digit() || matches!(c, '-' | '+' | '.'))
                    || word == "true"
                    || word == "false"
                {
                    Tok::Number(word)
                } else {
                    Tok::Word(word)
                }
            }
        };
        Ok(Some(Token {
            kind,
            start,
            end: self.here(),
            text: &self.text[from..self.pos],
        }))
    }

    /// A run of name characters; a final `.` is left for the row's end.
    fn word(&mut self) -> &'a str {
        let from = self.pos;
        let rest = &self.text[from..];
        let mut len = rest
            .char_indices()
            .find(|&(_, c)| c.is_whitespace() || matches!(c, '<' | '"' | '\'' | '#'))
            .map_or(rest.len(), |(i, _)| i);
        while len > 0 && rest[..len].ends_with('.') {
            len -= 1;
        }
        // A lone "." is the row end, handled by the caller.
        let word = &rest[..len];
        for _ in word.chars() {
            self.bump();
        }
        word
    }

    fn iri(&mut self) -> Result<String, PatchError> {
        let start = self.here();
        self.bump();
        let mut iri = String::new();
        loop {
            match self.peek() {
                None | Some('\n') => return Err(err(start, "unterminated IRI: no closing '>'")),
                Some('>') => {
                    self.bump();
                    return Ok(iri);
                }
                Some('\\') => {
                    let at = self.here();
                    self.bump();
                    match self.bump() {
                        Some('u') => iri.push(self.hex(4, at)?),
                        Some('U') => iri.push(self.hex(8, at)?),
                        _ => return Err(err(at, "bad escape in IRI (only \\u and \\U)")),
                    }
                }
                Some(c) => {
                    self.bump();
                    iri.push(c);
                }
            }
        }
    }

    fn hex(&mut self, digits: usize, at: (u64, u64)) -> Result<char, PatchError> {
        let mut value = 0u32;
        for _ in 0..digits {
            let d = self
                .peek()
                .and_then(|c| c.to_digit(16))
                .ok_or_else(|| err(at, format!("bad escape: expected {digits} hex digits")))?;
            self.bump();
            value = value * 16 + d;
        }
        char::from_u32(value)
            .ok_or_else(|| err(at, format!("bad escape: U+{value:X} is not a character")))
    }

    fn string(&mut self, quote: char) -> Result<String, PatchError> {
        let start = self.here();
        self.bump();
        let mut value = String::new();
        loop {
            match self.peek() {
                None | Some('\n') | Some('\r') => {
                    return Err(err(
                        start,
                        "unterminated literal: no closing quote on this line",
                    ));
                }
                Some(c) if c == quote => {
                    self.bump();
                    return Ok(value);
                }
                Some('\\') => {
                    let at = self.here();
                    self.bump();
                    let c = match self.bump() {
                        Some('t') => '\t',
                        Some('b') => '\u{8}',
                        Some('n') => '\n',
                        Some('r') => '\r',
                        Some('f') => '\u{C}',
                        Some('"') => '"',
                        Some('\'') => '\'',
                        Some('\\') => '\\',
                        Some('u') => self.hex(4, at)?,
                        Some('U') => self.hex(8, at)?,
                        _ => return Err(err(at, "bad escape in literal")),
                    };
                    value.push(c);
                }
                Some(c) => {
                    self.bump();
                    value.push(c);
                }
            }
        }
    }

    fn literal_suffix(&mut self) -> Result<Option<Suffix<'a>>, PatchError> {
        match self.peek() {
            Some('@') => {
                let at = self.here();
                self.bump();
                let from = self.pos;
                while self
                    .peek()
                    .is_some_and(|c| c.is_ascii_alphanumeric() || c == '-')
                {
                    self.bump();
                }
                let tag = &self.text[from..self.pos];
                if tag.is_empty() {
                    return Err(err(at, "a language tag must follow '@'"));
                }
                Ok(Some(Suffix::Lang(tag)))
            }
            Some('^') => {
                let at = self.here();
                self.bump();
                if self.bump() != Some('^') {
                    return Err(err(at, "expected '^^' before the datatype"));
                }
                match self.peek() {
                    Some('<') => Ok(Some(Suffix::Iri(self.iri()?))),
                    _ => {
                        let at = self.here();
                        let word = self.word();
                        if word.is_empty() {
                            Err(err(at, "a datatype IRI must follow '^^'"))
                        } else {
                            Err(err(at, prefixed_name_refused(word)))
                        }
                    }
                }
            }
            _ => Ok(None),
        }
    }
}

struct Parser<'a> {
    lexer: Lexer<'a>,
    peeked: Option<Token<'a>>,
    /// The end of the last token read, where a missing `.` belongs.
    last_end: (u64, u64),
}

impl<'a> Parser<'a> {
    fn new(text: &'a str) -> Self {
        Parser {
            lexer: Lexer {
                text,
                pos: 0,
                line: 1,
                column: 1,
            },
            peeked: None,
            last_end: (1, 1),
        }
    }

    fn next(&mut self) -> Result<Option<Token<'a>>, PatchError> {
        let t = match self.peeked.take() {
            Some(t) => Some(t),
            None => self.lexer.next_token()?,
        };
        if let Some(t) = &t {
            self.last_end = t.end;
        }
        Ok(t)
    }

    fn peek(&mut self) -> Result<Option<&Token<'a>>, PatchError> {
        if self.peeked.is_none() {
            self.peeked = self.lexer.next_token()?;
        }
        Ok(self.peeked.as_ref())
    }

    /// The `.` that ends a row.
    fn expect_dot(&mut self, row: &str) -> Result<(), PatchError> {
        let end = self.last_end;
        match self.peek()? {
            Some(Token { kind: Tok::Dot, .. }) => {
                self.next()?;
                Ok(())
            }
            Some(t) if t.start.0 == end.0 => Err(err(
                t.start,
                format!("expected '.' to end the {row} row, found {:?}", t.text),
            )),
            _ => Err(err(
                end,
                format!("missing final '.' at the end of the {row} row"),
            )),
        }
    }

    /// The next token of a row that needs one more item.
    fn item(&mut self, what: &str) -> Result<Token<'a>, PatchError> {
        let end = self.last_end;
        match self.peek()? {
            Some(t) if !matches!(t.kind, Tok::Dot) && t.start.0 == end.0 => {
                Ok(self.next()?.expect("peeked a token"))
            }
            Some(t) if matches!(t.kind, Tok::Dot) => {
                Err(err(t.start, format!("expected {what} before '.'")))
            }
            _ => Err(err(end, format!("expected {what} at the end of the line"))),
        }
    }

    fn parse(mut self) -> Result<Patch, PatchError> {
        let mut patch = Patch::default();
        let mut seen_data = false;
        // Where the open transaction started and how many changes predate it.
        let mut open: Option<((u64, u64), usize)> = None;
        while let Some(code) = self.next()? {
            let Tok::Word(word) = code.kind else {
                return Err(err(
                    code.start,
                    format!(
                        "a row starts with a code (H, TX, TC, TA, PA, PD, A, D), not {:?}",
                        code.text
                    ),
                ));
            };
            // Older writers (RDF Delta before Jena took it in) begin a
            // transaction with `TB`; Jena's reader still takes it.
            let word = if word == "TB" { "TX" } else { word };
            match word {
                "H" => {
                    if seen_data {
                        return Err(err(
                            code.start,
                            "header after data: every H row comes before TX, PA, PD, A and D",
                        ));
                    }
                    let name = self.item("a header name")?;
                    // Jena takes the name as a word or a string and
                    // compares names in lower case.
                    let name_text: &str = match &name.kind {
                        Tok::Word(w) => w,
                        Tok::Literal(v, None) => v.as_str(),
                        _ => {
                            return Err(err(
                                name.start,
                                format!("a header name is a word, not {:?}", name.text),
                            ));
                        }
                    };
                    let name_text = name_text.to_owned();
                    let known = match name_text.to_ascii_lowercase().as_str() {
                        "id" => Some("id"),
                        "prev" | "previous" => Some("prev"),
                        _ => None,
                    };
                    let value = self.item("a header value")?;
                    match known {
                        Some(name_text) => {
                            let Tok::Iri(iri) = &value.kind else {
                                return Err(err(
                                    value.start,
                                    format!(
                                        "H {name_text} needs an IRI such as <urn:uuid:...>, not `{}`",
                                        value.text
                                    ),
                                ));
                            };
                            check_iri(iri, value.start)?;
                            let slot = if name_text == "id" {
                                &mut patch.id
                            } else {
                                &mut patch.prev
                            };
                            if slot.is_some() {
                                return Err(err(
                                    code.start,
                                    format!("a second H {name_text} header"),
                                ));
                            }
                            *slot = Some(iri.clone());
                        }
                        None => {
                            if matches!(value.kind, Tok::Dot) {
                                return Err(err(value.start, "a header needs a value"));
                            }
                            patch.headers.push((name_text, value.text.to_owned()));
                        }
                    }
                    self.expect_dot("H")?;
                }
                "TX" => {
                    seen_data = true;
                    if let Some((at, _)) = open {
                        return Err(err(
                            code.start,
                            format!(
                                "{} inside the transaction opened at line {}, column {}",
                                code.text, at.0, at.1
                            ),
                        ));
                    }
                    open = Some((code.start, patch.changes.len()));
                    self.expect_dot(code.text)?;
                }
                "TC" | "TA" => {
                    seen_data = true;
                    let Some((_, mark)) = open.take() else {
                        return Err(err(code.start, format!("{word} without TX")));
                    };
                    if word == "TA" {
                        patch.changes.truncate(mark);
                    }
                    self.expect_dot(word)?;
                }
                "PA" => {
                    seen_data = true;
                    let prefix = self.item("a prefix")?;
                    check_prefix(&prefix)?;
                    let ns = self.item("a namespace IRI")?;
                    let iri = match &ns.kind {
                        Tok::Iri(iri) => iri.clone(),
                        Tok::Literal(value, None) => value.clone(),
                        _ => {
                            return Err(err(
                                ns.start,
                                format!("a namespace is an IRI, not {:?}", ns.text),
                            ));
                        }
                    };
                    check_iri(&iri, ns.start)?;
                    self.prefix_graph()?;
                    self.expect_dot("PA")?;
                }
                "PD" => {
                    seen_data = true;
                    let prefix = self.item("a prefix")?;
                    check_prefix(&prefix)?;
                    self.prefix_graph()?;
                    self.expect_dot("PD")?;
                }
                "Z" => {
                    // A segment marker (Jena's `RDFChanges.segment`): it
                    // separates parts of a patch log and changes nothing.
                    self.expect_dot("Z")?;
                }
                "A" | "D" => {
                    seen_data = true;
                    let op = if word == "A" { Op::Add } else { Op::Delete };
                    let s = self.item("a subject")?;
                    let at = s.start;
                    let subject = match self.term(s)? {
                        Term::NamedNode(n) => NamedOrBlankNode::NamedNode(n),
                        Term::BlankNode(b) => NamedOrBlankNode::BlankNode(b),
                        Term::Literal(_) => return Err(err(at, "a literal cannot be a subject")),
                    };
                    let p = self.item("a predicate")?;
                    let at = p.start;
                    let predicate = match self.term(p)? {
                        Term::NamedNode(n) => n,
                        _ => return Err(err(at, "a predicate must be an IRI")),
                    };
                    let o = self.item("an object")?;
                    let o = self.term(o)?;
                    let end = self.last_end;
                    let mut graph = GraphName::DefaultGraph;
                    if let Some(t) = self.peek()?
                        && !matches!(t.kind, Tok::Dot)
                        && t.start.0 == end.0
                    {
                        let g = self.next()?.expect("peeked a token");
                        let at = g.start;
                        graph = match self.term(g)? {
                            Term::NamedNode(n) => GraphName::NamedNode(n),
                            _ => return Err(err(at, "a graph name must be an IRI")),
                        };
                    }
                    self.expect_dot(word)?;
                    patch.changes.push(Change {
                        op,
                        quad: Quad::new(subject, predicate, o, graph),
                    });
                }
                _ => {
                    return Err(err(
                        code.start,
                        format!(
                            "unknown row code {word:?} (expected H, TX, TC, TA, PA, PD, A, D, or TB or Z)"
                        ),
                    ));
                }
            }
        }
        if let Some((at, _)) = open {
            return Err(err(
                self.lexer.here(),
                format!(
                    "the patch ends inside the transaction opened at line {}, column {} (no TC or TA)",
                    at.0, at.1
                ),
            ));
        }
        Ok(patch)
    }

    /// The optional graph of a `PA` or `PD` row (Jena writes one for a
    /// graph's own prefix mapping). Prefixes here only serve the parse, so
    /// it is checked and dropped.
    fn prefix_graph(&mut self) -> Result<(), PatchError> {
        let end = self.last_end;
        if let Some(t) = self.peek()?
            && !matches!(t.kind, Tok::Dot)
            && t.start.0 == end.0
        {
            let g = self.next()?.expect("peeked a token");
            let at = g.start;
            if !matches!(self.term(g)?, Term::NamedNode(_)) {
                return Err(err(at, "a prefix's graph name must be an IRI"));
            }
        }
        Ok(())
    }

    fn term(&self, token: Token<'a>) -> Result<Term, PatchError> {
        let at = token.start;
        let term: Term = match token.kind {
            Tok::Iri(iri) => check_iri(&iri, at)?.into(),
            Tok::Word(word) => return Err(err(at, not_a_term(word))),
            Tok::Number(word) => number_literal(word, at)?.into(),
            Tok::Blank(label) => BlankNode::new(label.as_str())
                .map_err(|e| err(at, format!("bad blank node label {label:?}: {e}")))?
                .into(),
            Tok::Literal(value, suffix) => match suffix {
                None => Literal::new_simple_literal(value).into(),
                Some(Suffix::Lang(tag)) => Literal::new_language_tagged_literal(value, tag)
                    .map_err(|e| err(at, format!("bad language tag {tag:?}: {e}")))?
                    .into(),
                Some(Suffix::Iri(dt)) => {
                    Literal::new_typed_literal(value, check_iri(&dt, at)?).into()
                }
            },
            Tok::Dot => return Err(err(at, "expected a term, found '.'")),
        };
        Ok(term)
    }
}

/// The prefix of a `PA`/`PD` row: a string, as Jena writes and reads it
/// (Jena refuses `PA ex ...` and `PA ex: ...`).
fn check_prefix(token: &Token<'_>) -> Result<(), PatchError> {
    match &token.kind {
        Tok::Literal(_, None) => Ok(()),
        _ => Err(err(
            token.start,
            format!(
                "a prefix is a string, as in PA \"ex\" <http://example/> ., not {:?} (Jena refuses it too)",
                token.text
            ),
        )),
    }
}

/// Why a bare word in a term's place is refused.
fn not_a_term(word: &str) -> String {
    if word.contains(':') {
        prefixed_name_refused(word)
    } else {
        format!("{word:?} is not a term: expected <IRI>, _:blank or a literal")
    }
}

/// Why a prefixed name is refused: Jena, the reference reader, refuses it as
/// a datatype and misreads it as a term, so it would not mean one thing.
fn prefixed_name_refused(word: &str) -> String {
    format!(
        "{word:?} is a prefixed name, which RDF Patch does not expand (Jena refuses it as a datatype and reads `ex:s` as the IRI <ex>); write the full IRI in <...>"
    )
}

fn check_iri(iri: &str, at: (u64, u64)) -> Result<NamedNode, PatchError> {
    NamedNode::new(iri).map_err(|e| err(at, format!("bad IRI <{iri}>: {e}")))
}

fn number_literal(word: &str, at: (u64, u64)) -> Result<Literal, PatchError> {
    use crate::vocab::xsd;
    let datatype = if word == "true" || word == "false" {
        xsd::BOOLEAN
    } else if word.parse::<i128>().is_ok() {
        xsd::INTEGER
    } else if word.contains(['e', 'E']) && word.parse::<f64>().is_ok() {
        xsd::DOUBLE
    } else if word.parse::<f64>().is_ok() && !word.contains(['i', 'n', 'I', 'N']) {
        xsd::DECIMAL
    } else {
        return Err(err(at, format!("{word:?} is not a term")));
    };
    Ok(Literal::new_typed_literal(
        word,
        NamedNode::new_unchecked(datatype),
    ))
}
