//! A cheap byte scan that enforces [`InputLimits`] before a parser runs:
//! nesting depth, the length of literals and IRIs, and the expansion of
//! RDF/XML entities.
//!
//! It is a lexer only as far as it must be to not miscount (strings, IRIs,
//! comments, CDATA); it never decides whether the input is valid, so on
//! anything it does not understand it moves on and leaves the verdict to
//! the real parser. It must stay linear in the input and allocation-free
//! apart from the entity table. It measures a string or IRI as the bytes
//! it stands for (delimiters left out, escapes decoded), as
//! [`crate::limits`] measures terms, so it never refuses a literal the
//! exact check after parsing would accept.

use super::{InputLimits, OverLimit, RdfSyntax};
use std::collections::HashMap;

/// A limit broken at a byte offset.
#[derive(Debug)]
pub(super) struct ScanError {
    pub offset: Option<usize>,
    pub message: String,
    /// Set when a length limit is broken (not a nesting or syntax one).
    pub over_limit: Option<OverLimit>,
}

pub(super) fn check(data: &[u8], syntax: RdfSyntax, limits: &InputLimits) -> Result<(), ScanError> {
    // RDF/XML is always scanned: besides the limits, the scan is what
    // notices a truncated document, which the parser accepts silently.
    if *limits == InputLimits::UNLIMITED && syntax != RdfSyntax::RdfXml {
        return Ok(());
    }
    match syntax {
        RdfSyntax::Turtle | RdfSyntax::NTriples => scan_turtle(data, limits),
        RdfSyntax::JsonLd => scan_json(data, limits),
        RdfSyntax::RdfXml => scan_xml(data, limits),
    }
}

fn too_deep(offset: usize, limits: &InputLimits, what: &str) -> ScanError {
    ScanError {
        offset: Some(offset),
        message: format!(
            "{what} nested deeper than the limit of {} levels",
            limits.max_depth
        ),
        over_limit: None,
    }
}

fn too_long(
    offset: usize,
    limits: &InputLimits,
    what: &'static str,
    bytes: Option<usize>,
) -> ScanError {
    ScanError {
        offset: Some(offset),
        message: format!(
            "{what} longer than the limit of {} bytes starts here",
            limits.max_literal_bytes
        ),
        over_limit: Some(OverLimit {
            what,
            bytes,
            limit: limits.max_literal_bytes,
        }),
    }
}

/// The bytes the escape `\X...` at `i` stands for in Turtle or JSON
/// (`\uXXXX` and `\UXXXXXXXX` as their UTF-8 length; a UTF-16 surrogate
/// as half of the four bytes its pair makes), and its length as written.
fn escape(data: &[u8], i: usize) -> (usize, usize) {
    let hex = |n: usize| -> Option<u32> {
        let digits = data.get(i + 2..i + 2 + n)?;
        u32::from_str_radix(std::str::from_utf8(digits).ok()?, 16).ok()
    };
    let (value, written) = match data.get(i + 1) {
        Some(b'u') => (hex(4), 6),
        Some(b'U') => (hex(8), 10),
        _ => return (1, 2),
    };
    match value {
        Some(0xD800..=0xDFFF) => (2, written),
        Some(c) => (char::from_u32(c).map_or(1, char::len_utf8), written),
        None => (1, 2),
    }
}

/// Turtle and N-Triples: `[ ]`, `( )`, `{ }` and `<< >>` nest.
fn scan_turtle(data: &[u8], limits: &InputLimits) -> Result<(), ScanError> {
    let mut depth = 0usize;
    let mut i = 0;
    while i < data.len() {
        match data[i] {
            b'#' => {
                i = find_byte(data, i, b'\n');
            }
            b'<' if data.get(i + 1) == Some(&b'<') => {
                depth += 1;
                if depth > limits.max_depth {
                    return Err(too_deep(i, limits, "quoted triples"));
                }
                i += 2;
            }
            b'>' if data.get(i + 1) == Some(&b'>') => {
                depth = depth.saturating_sub(1);
                i += 2;
            }
            b'<' => {
                let start = i;
                let mut len = 0usize;
                i += 1;
                while i < data.len() && !matches!(data[i], b'>' | b'\n' | b'\r') {
                    if data[i] == b'\\' {
                        let (l, w) = escape(data, i);
                        len += l;
                        i += w;
                    } else {
                        len += 1;
                        i += 1;
                    }
                }
                if len > limits.max_literal_bytes {
                    return Err(too_long(start, limits, "an IRI", Some(len)));
                }
                i += 1;
            }
            q @ (b'"' | b'\'') => {
                let start = i;
                let long = data.get(i + 1) == Some(&q) && data.get(i + 2) == Some(&q);
                i += if long { 3 } else { 1 };
                let mut len = 0usize;
                loop {
                    match data.get(i) {
                        None => break,
                        Some(b'\\') => {
                            let (l, w) = escape(data, i);
                            len += l;
                            i += w;
                        }
                        Some(&c) if c == q => {
                            if !long {
                                i += 1;
                                break;
                            }
                            if data.get(i + 1) == Some(&q) && data.get(i + 2) == Some(&q) {
                                i += 3;
                                break;
                            }
                            len += 1;
                            i += 1;
                        }
                        Some(b'\n' | b'\r') if !long => break,
                        Some(_) => {
                            len += 1;
                            i += 1;
                        }
                    }
                }
                if len > limits.max_literal_bytes {
                    return Err(too_long(start, limits, "a literal", Some(len)));
                }
            }
            b'[' | b'(' | b'{' => {
                depth += 1;
                if depth > limits.max_depth {
                    let what = match data[i] {
                        b'[' => "blank nodes `[ ]`",
                        b'(' => "collections `( )`",
                        _ => "graphs `{ }`",
                    };
                    return Err(too_deep(i, limits, what));
                }
                i += 1;
            }
            b']' | b')' | b'}' => {
                depth = depth.saturating_sub(1);
                i += 1;
            }
            _ => i += 1,
        }
    }
    Ok(())
}

/// JSON(-LD): arrays and objects nest; strings are bounded.
fn scan_json(data: &[u8], limits: &InputLimits) -> Result<(), ScanError> {
    let mut depth = 0usize;
    let mut i = 0;
    while i < data.len() {
        match data[i] {
            b'"' => {
                let start = i;
                let mut len = 0usize;
                i += 1;
                while i < data.len() && data[i] != b'"' {
                    if data[i] == b'\\' {
                        let (l, w) = escape(data, i);
                        len += l;
                        i += w;
                    } else {
                        len += 1;
                        i += 1;
                    }
                }
                i += 1;
                if len > limits.max_literal_bytes {
                    return Err(too_long(start, limits, "a string", Some(len)));
                }
            }
            b'[' | b'{' => {
                depth += 1;
                if depth > limits.max_depth {
                    return Err(too_deep(i, limits, "arrays and objects"));
                }
                i += 1;
            }
            b']' | b'}' => {
                depth = depth.saturating_sub(1);
                i += 1;
            }
            _ => i += 1,
        }
    }
    Ok(())
}

/// XML: elements nest; text, attribute values and entity expansions are
/// bounded, counting every `&name;` as the length it expands to (so that a
/// "billion laughs" document is refused before the parser expands it).
fn scan_xml(data: &[u8], limits: &InputLimits) -> Result<(), ScanError> {
    let mut entities: HashMap<&[u8], usize> = HashMap::new();
    let mut depth = 0usize;
    let mut i = 0;
    let mut text_start = 0;
    let mut text_len = 0usize;
    while i < data.len() {
        if data[i] != b'<' {
            if data[i] == b'&' {
                let (len, next) = reference(data, i, &entities);
                text_len = text_len.saturating_add(len);
                i = next;
            } else {
                text_len += 1;
                i += 1;
            }
            if text_len > limits.max_literal_bytes {
                return Err(too_long(text_start, limits, "a text", None));
            }
            continue;
        }
        let rest = &data[i..];
        if rest.starts_with(b"<!--") {
            i = find_seq(data, i + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            let end = find_seq(data, i + 9, b"]]>");
            let len = end.saturating_sub(i + 12);
            if len > limits.max_literal_bytes {
                return Err(too_long(i, limits, "a CDATA section", Some(len)));
            }
            i = end;
        } else if rest.starts_with(b"<?") {
            i = find_seq(data, i + 2, b"?>");
        } else if rest.starts_with(b"<!DOCTYPE") || rest.starts_with(b"<!doctype") {
            i = scan_doctype(data, i, limits, &mut entities)?;
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = find_byte(data, i, b'>') + 1;
        } else {
            let start = i;
            i += 1;
            let mut self_closing = false;
            while i < data.len() && data[i] != b'>' {
                match data[i] {
                    q @ (b'"' | b'\'') => {
                        let value_start = i;
                        let mut len = 0usize;
                        i += 1;
                        while i < data.len() && data[i] != q {
                            if data[i] == b'&' {
                                let (l, next) = reference(data, i, &entities);
                                len = len.saturating_add(l);
                                i = next;
                            } else {
                                len += 1;
                                i += 1;
                            }
                            if len > limits.max_literal_bytes {
                                return Err(too_long(
                                    value_start,
                                    limits,
                                    "an attribute value",
                                    None,
                                ));
                            }
                        }
                        i += 1;
                    }
                    b'/' => {
                        self_closing = data.get(i + 1) == Some(&b'>');
                        i += 1;
                    }
                    _ => i += 1,
                }
            }
            i += 1;
            if !self_closing {
                depth += 1;
                if depth > limits.max_depth {
                    return Err(too_deep(start, limits, "elements"));
                }
            }
        }
        text_start = i;
        text_len = 0;
    }
    if depth > 0 {
        return Err(ScanError {
            offset: Some(data.len()),
            message: format!(
                "the document ends inside {depth} unclosed element{} (truncated?)",
                if depth == 1 { "" } else { "s" }
            ),
            over_limit: None,
        });
    }
    Ok(())
}

/// Reads `<!DOCTYPE ... [ <!ENTITY name "value"> ... ]>` and records how
/// long every entity expands to; returns the offset after the declaration.
fn scan_doctype<'a>(
    data: &'a [u8],
    start: usize,
    limits: &InputLimits,
    entities: &mut HashMap<&'a [u8], usize>,
) -> Result<usize, ScanError> {
    let mut i = start + 9;
    while i < data.len() && data[i] != b'[' && data[i] != b'>' {
        i += 1;
    }
    if data.get(i) != Some(&b'[') {
        return Ok(i + 1);
    }
    i += 1;
    while i < data.len() && data[i] != b']' {
        if data[i..].starts_with(b"<!ENTITY") {
            let decl = i;
            i += 8;
            i = skip_space(data, i);
            if data.get(i) == Some(&b'%') {
                // A parameter entity; the parser does not expand them.
                i += 1;
                i = skip_space(data, i);
            }
            let name_start = i;
            while i < data.len() && !data[i].is_ascii_whitespace() && data[i] != b'>' {
                i += 1;
            }
            let name = &data[name_start..i];
            i = skip_space(data, i);
            if let Some(&q @ (b'"' | b'\'')) = data.get(i) {
                i += 1;
                let mut len = 0usize;
                while i < data.len() && data[i] != q {
                    if data[i] == b'&' {
                        let (l, next) = reference(data, i, entities);
                        len = len.saturating_add(l);
                        i = next;
                    } else {
                        len += 1;
                        i += 1;
                    }
                }
                if len > limits.max_literal_bytes {
                    return Err(ScanError {
                        offset: Some(decl),
                        message: format!(
                            "entity &{}; expands to more than the limit of {} bytes",
                            String::from_utf8_lossy(name),
                            limits.max_literal_bytes
                        ),
                        over_limit: Some(OverLimit {
                            what: "an XML entity expansion",
                            bytes: Some(len),
                            limit: limits.max_literal_bytes,
                        }),
                    });
                }
                entities.insert(name, len);
            }
            i = find_byte(data, i, b'>') + 1;
        } else if data[i..].starts_with(b"<!--") {
            i = find_seq(data, i + 4, b"-->");
        } else {
            i += 1;
        }
    }
    Ok(find_byte(data, i, b'>') + 1)
}

/// The expanded length of the reference `&...;` at `i` and the offset after
/// it; unknown names count as written (the parser will refuse them).
fn reference(data: &[u8], i: usize, entities: &HashMap<&[u8], usize>) -> (usize, usize) {
    let mut j = i + 1;
    while j < data.len() && j - i < 64 && data[j] != b';' && !data[j].is_ascii_whitespace() {
        j += 1;
    }
    if data.get(j) != Some(&b';') {
        return (1, i + 1);
    }
    let name = &data[i + 1..j];
    let len = entities.get(name).copied().unwrap_or(j + 1 - i);
    (len, j + 1)
}

fn skip_space(data: &[u8], mut i: usize) -> usize {
    while i < data.len() && data[i].is_ascii_whitespace() {
        i += 1;
    }
    i
}

/// The offset of the next `byte` at or after `from`, or the end.
fn find_byte(data: &[u8], from: usize, byte: u8) -> usize {
    data.get(from..)
        .and_then(|rest| rest.iter().position(|&b| b == byte))
        .map_or(data.len(), |p| from + p)
}

/// The offset just after the next `seq` at or after `from`, or the end.
fn find_seq(data: &[u8], from: usize, seq: &[u8]) -> usize {
    data.get(from..)
        .and_then(|rest| rest.windows(seq.len()).position(|w| w == seq))
        .map_or(data.len(), |p| from + p + seq.len())
}
