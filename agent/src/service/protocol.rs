//! The KB-API wire format of the ORO / minimalKB / KnowledgeCore family,
//! as PyPI `pykb` speaks it: a request is the method name, one JSON value
//! a line per argument (a last `{"kwargs": {...}}` line carries keyword
//! arguments) and `#end#`; an answer is `ok` and one JSON line, or
//! `error`, an exception name and a one-line message; an event is
//! `event`, its id and one JSON line. Every message ends with `#end#\n`.
//!
//! The one thing to know: messages are delimited by the `#end#` token, not
//! by lines (pykb sends the next request right after `#end#`, with no
//! newline), so [`Framer`] splits the byte stream on that token. A frame
//! that is wrong (too long, bad JSON, not UTF-8) yields an error for that
//! frame only; the stream stays usable for the next request.

use serde_json::Value;

/// The message terminator.
pub const END: &str = "#end#";

/// The longest request accepted, in bytes, by default.
pub const DEFAULT_MAX_REQUEST: usize = 4 * 1024 * 1024;

/// One decoded request.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// The method name.
    pub method: String,
    /// Positional arguments.
    pub args: Vec<Value>,
    /// Keyword arguments (`{"kwargs": {...}}` as the last line).
    pub kwargs: serde_json::Map<String, Value>,
}

/// Why a frame is not a request. Each names what is wrong and where.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("the request is longer than {max} bytes without its end marker; it was dropped")]
    TooLong { max: usize },
    #[error("the request is not UTF-8 text (byte {offset})")]
    NotUtf8 { offset: usize },
    #[error("the request is empty: a method name was expected before the end marker")]
    Empty,
    #[error("{method}: argument {index} (line {line}) is not JSON: {message}: {snippet}")]
    BadJson {
        method: String,
        index: usize,
        line: usize,
        message: String,
        snippet: String,
    },
    #[error("the request ended without its end marker line: {snippet}")]
    Unterminated { snippet: String },
}

impl FrameError {
    /// The exception name sent in the `error` answer.
    pub fn exception(&self) -> &'static str {
        match self {
            FrameError::BadJson { .. } => "BadArgument",
            _ => "FrameError",
        }
    }
}

/// Splits a byte stream into requests.
#[derive(Debug)]
pub struct Framer {
    buf: Vec<u8>,
    max: usize,
    /// Dropping an over-long request until its `#end#`.
    skipping: bool,
}

impl Framer {
    /// A framer refusing requests longer than `max` bytes.
    pub fn new(max: usize) -> Self {
        Self {
            buf: Vec::new(),
            max,
            skipping: false,
        }
    }

    /// Whether part of a request is waiting for its `#end#`.
    pub fn pending(&self) -> bool {
        !self.skipping && self.buf.iter().any(|b| !b.is_ascii_whitespace())
    }

    /// Feeds bytes; returns every request completed by them, in order.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Result<Request, FrameError>> {
        let mut out = Vec::new();
        // Search from where a terminator could start, not from zero.
        let mut from = self.buf.len().saturating_sub(END.len() - 1);
        self.buf.extend_from_slice(bytes);
        while let Some(at) = find(&self.buf[from..], END.as_bytes()).map(|i| i + from) {
            let frame: Vec<u8> = self.buf.drain(..at + END.len()).collect();
            from = 0;
            if std::mem::take(&mut self.skipping) {
                continue;
            }
            out.push(decode(&frame[..at]));
        }
        if self.buf.len() > self.max {
            // Keep the tail that may hold the start of the terminator.
            let keep = self.buf.len().min(END.len() - 1);
            self.buf.drain(..self.buf.len() - keep);
            if !self.skipping {
                self.skipping = true;
                out.push(Err(FrameError::TooLong { max: self.max }));
            }
        }
        out
    }

    /// Ends a waiting partial request (the peer closed, or it sat too long
    /// without `#end#`): its error, if anything was waiting.
    pub fn abandon(&mut self) -> Option<FrameError> {
        let pending = self.pending();
        let snippet = snippet(&String::from_utf8_lossy(&self.buf));
        self.buf.clear();
        self.skipping = false;
        pending.then_some(FrameError::Unterminated { snippet })
    }
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

/// One frame's text (without `#end#`) as a request.
pub fn decode(frame: &[u8]) -> Result<Request, FrameError> {
    let text = std::str::from_utf8(frame).map_err(|e| FrameError::NotUtf8 {
        offset: e.valid_up_to(),
    })?;
    let mut lines = text
        .split('\n')
        .enumerate()
        .map(|(n, l)| (n + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty());
    let (_, method) = lines.next().ok_or(FrameError::Empty)?;
    let mut args = Vec::new();
    for (index, (line, raw)) in lines.enumerate() {
        let value: Value = serde_json::from_str(raw).map_err(|e| FrameError::BadJson {
            method: method.to_owned(),
            index: index + 1,
            line,
            message: e.to_string(),
            snippet: snippet(raw),
        })?;
        args.push(value);
    }
    let mut kwargs = serde_json::Map::new();
    if let Some(Value::Object(last)) = args.last()
        && last.len() == 1
        && let Some(Value::Object(k)) = last.get("kwargs")
    {
        kwargs = k.clone();
        args.pop();
    }
    Ok(Request {
        method: method.to_owned(),
        args,
        kwargs,
    })
}

/// Encodes a request as pykb does (what the Rust side of a client sends).
pub fn encode_request(method: &str, args: &[Value]) -> String {
    let mut out = String::from(method);
    for a in args {
        out.push('\n');
        out.push_str(&a.to_string());
    }
    out.push('\n');
    out.push_str(END);
    out
}

/// An `ok` answer.
pub fn ok(value: &Value) -> String {
    format!("ok\n{}\n{END}\n", json_line(value))
}

/// A JSON value on one line that never holds the terminator: a string
/// containing it escapes its last `#` (`\u0023`), which decodes the same.
fn json_line(value: &Value) -> String {
    value.to_string().replace(END, "#end\\u0023")
}

/// An `error` answer; the name and message are kept to one line each, as
/// the clients read them.
pub fn error(exception: &str, message: &str) -> String {
    format!(
        "error\n{}\n{}\n{END}\n",
        one_line(exception),
        one_line(message)
    )
}

/// An `event` message.
pub fn event(id: &str, content: &Value) -> String {
    format!("event\n{}\n{}\n{END}\n", one_line(id), json_line(content))
}

/// One answer or event as the client sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    Ok(Value),
    Error { exception: String, message: String },
    Event { id: String, content: Value },
}

/// Decodes one server message (without `#end#`), as pykb does.
pub fn decode_reply(frame: &str) -> Result<Reply, String> {
    let parts: Vec<&str> = frame.trim().split('\n').collect();
    let json = |s: Option<&&str>| -> Result<Value, String> {
        match s {
            None => Ok(Value::Null),
            Some(s) => serde_json::from_str(s).map_err(|e| format!("{e}: {s}")),
        }
    };
    match parts.first().copied() {
        Some("ok") => Ok(Reply::Ok(json(parts.get(1))?)),
        Some("error") => Ok(Reply::Error {
            exception: parts.get(1).unwrap_or(&"").to_string(),
            message: parts.get(2).unwrap_or(&"").to_string(),
        }),
        Some("event") => Ok(Reply::Event {
            id: parts.get(1).unwrap_or(&"").to_string(),
            content: json(parts.get(2))?,
        }),
        other => Err(format!("unexpected message status {other:?}")),
    }
}

/// Text on one line that never holds the terminator.
fn one_line(s: &str) -> String {
    s.replace(['\r', '\n'], " ").replace(END, "#end #")
}

fn snippet(s: &str) -> String {
    let s = s.trim();
    let mut out: String = s.chars().take(80).collect();
    if out.len() < s.len() {
        out.push_str("...");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn requests_are_split_on_end_even_without_a_newline_after_it() {
        let mut f = Framer::new(1024);
        let got = f.push(b"hello\n#end#find\n[\"?x a b\"]\n[\"?x\"]\n#e");
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].as_ref().expect("hello").method, "hello");
        let got = f.push(b"nd#\n");
        let r = got[0].as_ref().expect("find");
        assert_eq!(r.method, "find");
        assert_eq!(r.args, vec![json!(["?x a b"]), json!(["?x"])]);
        assert!(!f.pending());
    }

    #[test]
    fn keyword_arguments_come_as_a_last_kwargs_line() {
        let r = decode(b"update\n[\"a b c\"]\n{\"kwargs\": {\"models\": [\"tom\"]}}\n")
            .expect("decodes");
        assert_eq!(r.args, vec![json!(["a b c"])]);
        assert_eq!(r.kwargs.get("models"), Some(&json!(["tom"])));
    }

    #[test]
    fn a_bad_json_argument_names_the_method_and_the_argument() {
        let err = decode(b"find\n[\"?x a b\"]\n[?x]\n").expect_err("bad JSON");
        let text = err.to_string();
        assert!(text.starts_with("find: argument 2 (line 3)"), "{text}");
        assert!(text.contains("[?x]"), "{text}");
        assert_eq!(err.exception(), "BadArgument");
    }

    #[test]
    fn an_over_long_request_is_refused_once_and_the_next_one_is_read() {
        let mut f = Framer::new(64);
        let mut got = f.push(&[b'x'; 100]);
        got.extend(f.push(&[b'y'; 100]));
        assert_eq!(got, vec![Err(FrameError::TooLong { max: 64 })]);
        let got = f.push(b"zzz#end#hello\n#end#");
        assert_eq!(got.len(), 1, "the rest of the long one is dropped");
        assert_eq!(got[0].as_ref().expect("hello").method, "hello");
    }

    #[test]
    fn an_unterminated_request_is_reported_when_abandoned() {
        let mut f = Framer::new(64);
        assert!(f.push(b"find\n[\"?x a b\"]\n").is_empty());
        assert!(f.pending());
        let err = f.abandon().expect("something was waiting");
        assert!(err.to_string().contains("without its end marker"), "{err}");
        assert_eq!(f.abandon(), None);
    }

    #[test]
    fn answers_are_one_line_each_as_pykb_splits_them() {
        let e = error("Kb\nError", "line 1\nline 2");
        assert_eq!(e, "error\nKb Error\nline 1 line 2\n#end#\n");
        let r = decode_reply(e.trim_end().trim_end_matches(END)).expect("decodes");
        assert_eq!(
            r,
            Reply::Error {
                exception: "Kb Error".into(),
                message: "line 1 line 2".into()
            }
        );
        assert_eq!(ok(&json!({"a": "x\ny"})), "ok\n{\"a\":\"x\\ny\"}\n#end#\n");
    }

    #[test]
    fn a_value_holding_the_terminator_cannot_cut_an_answer() {
        let answer = ok(&json!(["a #end# b"]));
        assert_eq!(answer.matches(END).count(), 1, "{answer}");
        let frame = answer.trim_end().strip_suffix(END).expect("one terminator");
        assert_eq!(decode_reply(frame), Ok(Reply::Ok(json!(["a #end# b"]))));
        assert_eq!(error("E", "no #end# here").matches(END).count(), 1);
    }
}
