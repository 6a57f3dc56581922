//! The wire side of the SPARQL endpoints: reading parameters from the URL
//! and from form or direct POST bodies, content negotiation, SPARQL syntax
//! errors as `parse_error`, and running evaluation off the executor under
//! the query time limit.
//!
//! Parameters are decoded exactly once (percent-decoding, `+` as space in
//! forms) and kept as an ordered list, because the protocol repeats names
//! (`default-graph-uri`, `named-graph-uri`) and a repeated `query` or
//! `update` is an error, not "last one wins".

use crate::http::ApiError;
use axum::http::{HeaderMap, StatusCode, header};
use oxigraph::io::{JsonLdProfileSet, RdfFormat};
use oxigraph::sparql::CancellationToken;
use oxigraph::sparql::results::QueryResultsFormat;
use serde_json::json;
use std::time::{Duration, Instant};

/// Decoded `name=value` pairs, in order.
pub type Params = Vec<(String, String)>;

fn hex_value(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'a'..=b'f' => Some(b - b'a' + 10),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    }
}

/// Percent-decodes one component (`+` is a space, as in HTML forms).
pub fn percent_decode(text: &str) -> Result<String, ApiError> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'+' => out.push(b' '),
            b'%' => {
                let hi = bytes.get(i + 1).copied().and_then(hex_value);
                let lo = bytes.get(i + 2).copied().and_then(hex_value);
                match (hi, lo) {
                    (Some(h), Some(l)) => {
                        out.push(h * 16 + l);
                        i += 2;
                    }
                    _ => {
                        return Err(ApiError::bad_request(format!(
                            "bad percent-encoding at byte {i} of {text:?}"
                        )));
                    }
                }
            }
            b => out.push(b),
        }
        i += 1;
    }
    String::from_utf8(out)
        .map_err(|_| ApiError::bad_request("a parameter is not UTF-8 once percent-decoded"))
}

/// Parses `a=1&b=2` (a URL query or a form body).
pub fn parse_params(text: &str) -> Result<Params, ApiError> {
    let mut out = Vec::new();
    for part in text.split('&').filter(|p| !p.is_empty()) {
        let (name, value) = part.split_once('=').unwrap_or((part, ""));
        out.push((percent_decode(name)?, percent_decode(value)?));
    }
    Ok(out)
}

/// Every value of `name`.
pub fn all<'a>(params: &'a Params, name: &str) -> Vec<&'a str> {
    params
        .iter()
        .filter(|(n, _)| n == name)
        .map(|(_, v)| v.as_str())
        .collect()
}

/// The one value of `name`, `None` when absent, 400 when repeated.
pub fn single<'a>(params: &'a Params, name: &str) -> Result<Option<&'a str>, ApiError> {
    let values = all(params, name);
    match values.as_slice() {
        [] => Ok(None),
        [one] => Ok(Some(one)),
        _ => Err(ApiError::bad_request(format!(
            "parameter {name:?} is given {} times; give it once",
            values.len()
        ))),
    }
}

/// 400 when a parameter is not one of `allowed`.
pub fn only(params: &Params, allowed: &[&str]) -> Result<(), ApiError> {
    for (name, _) in params {
        if !allowed.contains(&name.as_str()) {
            return Err(ApiError::bad_request(format!(
                "unknown parameter {name:?}; this endpoint takes {}",
                allowed.join(", ")
            )));
        }
    }
    Ok(())
}

/// A request's media type (lower case, without parameters) and charset.
/// Reads a protocol request's parameters and, for a direct POST, its
/// operation text: the query string's parameters, plus those of a form body
/// (`application/x-www-form-urlencoded`), or the body itself when it has the
/// operation's own media type `direct` (`application/sparql-query` or
/// `application/sparql-update`). `noun` names the operation in errors.
pub async fn read_operation(
    raw_query: Option<&str>,
    headers: &HeaderMap,
    body: axum::body::Body,
    max_body: usize,
    direct: &str,
    noun: &str,
) -> Result<(Params, Option<String>), ApiError> {
    let mut params = parse_params(raw_query.unwrap_or(""))?;
    let (mime, charset) = content_type(headers).ok_or_else(|| {
        ApiError::media_type(format!(
            "Content-Type is missing; send {direct} or application/x-www-form-urlencoded"
        ))
    })?;
    let form = "application/x-www-form-urlencoded";
    if mime != direct && mime != form {
        return Err(ApiError::media_type(format!(
            "{mime} is not {noun}; send {direct} or {form}"
        )));
    }
    require_utf8(charset.as_deref())?;
    let text = utf8_body(crate::http::read_body(headers, body, max_body).await?)?;
    if mime == form {
        params.extend(parse_params(&text)?);
        Ok((params, None))
    } else {
        Ok((params, Some(text)))
    }
}

pub fn content_type(headers: &HeaderMap) -> Option<(String, Option<String>)> {
    let value = headers.get(header::CONTENT_TYPE)?.to_str().ok()?;
    let mut parts = value.split(';');
    let mime = parts.next().unwrap_or("").trim().to_ascii_lowercase();
    let charset = parts.find_map(|p| {
        let (k, v) = p.split_once('=')?;
        (k.trim().eq_ignore_ascii_case("charset"))
            .then(|| v.trim().trim_matches('"').to_ascii_lowercase())
    });
    Some((mime, charset))
}

/// 415 unless the charset is absent or UTF-8.
pub fn require_utf8(charset: Option<&str>) -> Result<(), ApiError> {
    match charset {
        None | Some("utf-8") | Some("utf8") | Some("us-ascii") => Ok(()),
        Some(other) => Err(ApiError::media_type(format!(
            "charset {other} is not supported; send UTF-8"
        ))),
    }
}

/// The body as UTF-8 text, or 400.
pub fn utf8_body(body: Vec<u8>) -> Result<String, ApiError> {
    String::from_utf8(body).map_err(|e| {
        ApiError::bad_request(format!(
            "the body is not UTF-8 (byte {}); send UTF-8",
            e.utf8_error().valid_up_to()
        ))
    })
}

/// A SPARQL syntax error as `parse_error` with the line and column the
/// parser reports (spargebra writes them as `error at LINE:COLUMN: ...`).
pub fn syntax_error(e: &impl std::fmt::Display) -> ApiError {
    let message = e.to_string();
    let position = message.find("error at ").and_then(|at| {
        let rest = &message[at + "error at ".len()..];
        let end = rest.find(|c: char| !(c.is_ascii_digit() || c == ':'))?;
        let (line, column) = rest[..end].trim_end_matches(':').split_once(':')?;
        Some((line.parse::<u64>().ok()?, column.parse::<u64>().ok()?))
    });
    ApiError::parse(
        format!("SPARQL syntax error: {message}"),
        position.map(|p| p.0),
        position.map(|p| p.1),
    )
}

/// `query_timeout` 503.
pub fn timeout_error(limit: Duration) -> ApiError {
    ApiError {
        details: vec![json!({"query_timeout_seconds": limit.as_secs_f64()})],
        ..ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "query_timeout",
            format!(
                "the query ran longer than the hub's limit of {} s and was stopped",
                limit.as_secs_f64()
            ),
        )
    }
}

/// `bad_request` 400 for a result over the size limit.
pub fn too_many_results(max: usize) -> ApiError {
    ApiError {
        details: vec![json!({"max_results": max})],
        ..ApiError::bad_request(format!(
            "the result has more than the hub's limit of {max} rows or triples; add LIMIT or narrow the query"
        ))
    }
}

/// The deadline and cancellation flag of one evaluation.
#[derive(Clone)]
pub struct Deadline {
    pub at: Instant,
    pub limit: Duration,
    pub token: CancellationToken,
}

impl Deadline {
    /// A deadline `limit` from now.
    pub fn after(limit: Duration) -> Self {
        Deadline {
            at: Instant::now() + limit,
            limit,
            token: CancellationToken::new(),
        }
    }

    /// `query_timeout` once the deadline has passed or the token fired.
    pub fn check(&self) -> Result<(), ApiError> {
        if self.token.is_cancelled() || Instant::now() >= self.at {
            self.token.cancel();
            Err(timeout_error(self.limit))
        } else {
            Ok(())
        }
    }
}

/// Runs `work` on a blocking thread; when the deadline passes first, fires
/// the cancellation token (oxigraph checks it at every quad it reads, so the
/// thread stops soon after) and answers `query_timeout` at once.
pub async fn run_limited<T: Send + 'static>(
    deadline: &Deadline,
    work: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    let handle = tokio::task::spawn_blocking(work);
    let left = deadline.at.saturating_duration_since(Instant::now());
    match tokio::time::timeout(left, handle).await {
        Ok(Ok(result)) => result,
        Ok(Err(e)) => Err(ApiError::internal(e)),
        Err(_) => {
            deadline.token.cancel();
            Err(timeout_error(deadline.limit))
        }
    }
}

/// One entry of an `Accept` header.
fn accept_entries(headers: &HeaderMap) -> Vec<(String, f32)> {
    let accept = headers
        .get_all(header::ACCEPT)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .collect::<Vec<_>>()
        .join(",");
    accept
        .split(',')
        .filter_map(|part| {
            let mut pieces = part.split(';');
            let mime = pieces.next()?.trim().to_ascii_lowercase();
            if mime.is_empty() {
                return None;
            }
            let q = pieces
                .filter_map(|p| p.trim().strip_prefix("q="))
                .find_map(|v| v.trim().parse::<f32>().ok())
                .unwrap_or(1.0);
            Some((mime, q))
        })
        .collect()
}

/// The best of `offers` (media type, value) for the `Accept` header; the
/// first offer when nothing acceptable is named (clients that send no
/// `Accept`, or only types the hub cannot write, get the default).
fn negotiate<T: Copy>(headers: &HeaderMap, offers: &[(&'static str, T)]) -> (&'static str, T) {
    let mut best: Option<(f32, usize, &'static str, T)> = None;
    for (mime, q) in accept_entries(headers) {
        if q <= 0.0 {
            continue;
        }
        for (rank, (offer, value)) in offers.iter().enumerate() {
            let matches = mime == *offer
                || mime == "*/*"
                || mime
                    .strip_suffix("/*")
                    .is_some_and(|major| offer.split('/').next() == Some(major));
            // Wildcards rank below an exact type of the same q.
            let q = if mime == *offer { q } else { q - 0.0001 };
            if matches && best.is_none_or(|b| q > b.0 || (q == b.0 && rank < b.1)) {
                best = Some((q, rank, offer, *value));
            }
        }
    }
    best.map(|b| (b.2, b.3)).unwrap_or(offers[0])
}

/// The results format for SELECT and ASK: JSON unless XML, CSV or TSV is
/// preferred.
pub fn results_format(headers: &HeaderMap) -> (&'static str, QueryResultsFormat) {
    negotiate(
        headers,
        &[
            ("application/sparql-results+json", QueryResultsFormat::Json),
            ("application/json", QueryResultsFormat::Json),
            ("application/sparql-results+xml", QueryResultsFormat::Xml),
            ("application/xml", QueryResultsFormat::Xml),
            ("text/xml", QueryResultsFormat::Xml),
            ("text/csv", QueryResultsFormat::Csv),
            ("text/tab-separated-values", QueryResultsFormat::Tsv),
        ],
    )
}

/// The RDF format for CONSTRUCT, DESCRIBE and graph reads: Turtle unless
/// N-Triples, JSON-LD or RDF/XML is preferred.
pub fn graph_format(headers: &HeaderMap) -> (&'static str, RdfFormat) {
    let jsonld = RdfFormat::JsonLd {
        profile: JsonLdProfileSet::empty(),
    };
    negotiate(
        headers,
        &[
            ("text/turtle", RdfFormat::Turtle),
            ("application/x-turtle", RdfFormat::Turtle),
            ("application/n-triples", RdfFormat::NTriples),
            ("text/plain", RdfFormat::NTriples),
            ("application/ld+json", jsonld),
            ("application/rdf+xml", RdfFormat::RdfXml),
        ],
    )
}

/// The media type to answer with for a format (aliases answer with the
/// canonical type).
pub fn canonical_media_type(format: RdfFormat) -> &'static str {
    match format {
        RdfFormat::NTriples => "application/n-triples",
        RdfFormat::JsonLd { .. } => "application/ld+json",
        RdfFormat::RdfXml => "application/rdf+xml",
        _ => "text/turtle",
    }
}

/// The media type to answer with for a results format.
pub fn results_media_type(format: QueryResultsFormat) -> &'static str {
    match format {
        QueryResultsFormat::Xml => "application/sparql-results+xml",
        QueryResultsFormat::Csv => "text/csv; charset=utf-8",
        QueryResultsFormat::Tsv => "text/tab-separated-values; charset=utf-8",
        _ => "application/sparql-results+json",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    fn check_params(text: &str, expected: &[(&str, &str)]) {
        let got = parse_params(text).expect("decodes");
        let got: Vec<(&str, &str)> = got.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
        assert_eq!(got, expected, "{text}");
    }

    #[test]
    fn parameters_are_decoded_once_and_keep_repeats() {
        check_params("query=ASK%20%7B%7D", &[("query", "ASK {}")]);
        check_params("update=CLEAR+ALL", &[("update", "CLEAR ALL")]);
        check_params(
            "default-graph-uri=a&default-graph-uri=b",
            &[("default-graph-uri", "a"), ("default-graph-uri", "b")],
        );
        check_params("graph=http://x/%2531", &[("graph", "http://x/%31")]);
        check_params("default", &[("default", "")]);
        assert!(parse_params("query=%zz").is_err());
        assert!(parse_params("query=%ff").is_err());
    }

    fn accept(value: &str) -> HeaderMap {
        let mut h = HeaderMap::new();
        h.insert(
            header::ACCEPT,
            HeaderValue::from_str(value).expect("header"),
        );
        h
    }

    #[test]
    fn negotiation_follows_accept_and_falls_back_to_the_default() {
        let cases: &[(&str, &str, &str)] = &[
            ("", "application/sparql-results+json", "text/turtle"),
            ("*/*", "application/sparql-results+json", "text/turtle"),
            ("text/csv", "text/csv", "text/turtle"),
            (
                "application/sparql-results+xml;q=0.9, text/tab-separated-values",
                "text/tab-separated-values",
                "text/turtle",
            ),
            (
                "application/n-triples",
                "application/sparql-results+json",
                "application/n-triples",
            ),
            (
                "application/ld+json",
                "application/sparql-results+json",
                "application/ld+json",
            ),
            (
                "application/rdf+xml, text/turtle;q=0.5",
                "application/sparql-results+json",
                "application/rdf+xml",
            ),
            ("text/*", "text/xml", "text/turtle"),
            (
                "image/png",
                "application/sparql-results+json",
                "text/turtle",
            ),
        ];
        for (value, results, graph) in cases {
            let h = accept(value);
            assert_eq!(results_format(&h).0, *results, "results for {value:?}");
            assert_eq!(graph_format(&h).0, *graph, "graph for {value:?}");
        }
    }

    #[test]
    fn syntax_errors_carry_line_and_column() {
        let e = oxigraph::sparql::SparqlEvaluator::new()
            .parse_query("SELECT * WHERE {\n  ?s ?p \n}")
            .err()
            .expect("invalid query");
        let api = syntax_error(&e);
        assert_eq!(api.code, "parse_error");
        assert_eq!(api.details[0]["line"], 3);
        assert!(api.details[0]["column"].is_u64());
    }
}
