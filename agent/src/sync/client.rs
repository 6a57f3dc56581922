//! The hub's HTTP API as blocking calls (reqwest on a private
//! current-thread tokio runtime), so a CLI or a robot's control loop can
//! call it without an async runtime of its own.
//!
//! The one thing to know: every transport failure (connect, timeout,
//! dropped connection, 5xx) becomes [`SyncError::Unreachable`], every API
//! error a [`SyncError::Hub`] with the hub's code, and a body that does not
//! parse a [`SyncError::Garbage`]; callers decide retries, never this file.

use super::{SyncError, Timeouts};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{GraphBase, ItemRef};
use fleetkb_core::rdf_input::RdfSyntax;
use serde::Deserialize;
use std::collections::BTreeSet;
use std::time::{Duration, Instant};

/// The hub's answer to a push.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct PushResult {
    pub commit: String,
    pub head: String,
    #[serde(default)]
    pub merged: bool,
    #[serde(default)]
    pub conflicts: Vec<String>,
}

#[derive(Debug, Deserialize)]
struct ErrorBody {
    error: String,
    #[serde(default)]
    message: String,
}

#[derive(Debug, Deserialize)]
struct FleetJson {
    graph_base: String,
    #[serde(default)]
    you: Option<Member>,
}

/// A member of the fleet as `GET /fleets/{f}` names it.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct Member {
    pub id: String,
    pub role: String,
}

/// What the hub says of the fleet and of the token's holder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FleetInfo {
    /// The fleet's graph base.
    pub graph_base: GraphBase,
    /// The member the token belongs to (`you`, our extension of `GET
    /// /fleets/{f}`); `None` from a hub that does not say.
    pub you: Option<Member>,
}

#[derive(Debug, Deserialize)]
struct ConflictInfo {
    id: String,
    state: String,
    kind: String,
    item: String,
}

/// One solution of a SPARQL query: variable name to lexical value.
pub type Row = std::collections::BTreeMap<String, String>;

#[derive(Debug, Deserialize)]
struct SparqlJson {
    #[serde(default)]
    boolean: Option<bool>,
    #[serde(default)]
    results: Option<SparqlBindings>,
}

#[derive(Debug, Deserialize)]
struct SparqlBindings {
    bindings: Vec<std::collections::BTreeMap<String, SparqlTerm>>,
}

#[derive(Debug, Deserialize)]
struct SparqlTerm {
    value: String,
}

/// A conflict as `GET /conflicts` lists it.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct ConflictSummary {
    pub id: String,
    pub state: String,
    pub kind: String,
    pub item: String,
    #[serde(default)]
    pub robot: String,
    #[serde(default)]
    pub reasons: Vec<ConflictReason>,
}

/// Why the hub recorded a conflict: a code (`functional_property`, ...)
/// and a sentence for a person.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct ConflictReason {
    pub code: String,
    pub message: String,
}

/// The hub's answer to a resolution.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct Resolution {
    pub commit: String,
    pub head: String,
}

/// A blocking client of one fleet on one hub.
#[derive(Debug)]
pub struct HubClient {
    base: String,
    fleet: String,
    token: Option<String>,
    http: reqwest::Client,
    runtime: tokio::runtime::Runtime,
}

impl HubClient {
    /// A client of `fleet` at `url` (e.g. `http://127.0.0.1:7878`).
    pub fn new(
        url: &str,
        fleet: &str,
        token: Option<&str>,
        timeouts: Timeouts,
    ) -> Result<Self, SyncError> {
        let parsed = reqwest::Url::parse(url)
            .map_err(|e| SyncError::Client(format!("hub URL {url:?}: {e}")))?;
        if !matches!(parsed.scheme(), "http" | "https") {
            return Err(SyncError::Client(format!(
                "hub URL {url:?}: not http or https"
            )));
        }
        let http = reqwest::Client::builder()
            .connect_timeout(timeouts.connect)
            .timeout(timeouts.request)
            .build()
            .map_err(|e| SyncError::Client(e.to_string()))?;
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| SyncError::Client(format!("tokio runtime: {e}")))?;
        Ok(Self {
            base: url.trim_end_matches('/').to_owned(),
            fleet: fleet.to_owned(),
            token: token.map(str::to_owned),
            http,
            runtime,
        })
    }

    fn url(&self, path: &str) -> String {
        format!("{}/fleets/{}{path}", self.base, self.fleet)
    }

    fn unreachable(&self, e: impl std::fmt::Display) -> SyncError {
        SyncError::Unreachable {
            url: self.base.clone(),
            message: e.to_string(),
        }
    }

    /// Sends a request and reads the whole answer; `Ok` only for 2xx.
    fn call(
        &self,
        what: &str,
        request: reqwest::RequestBuilder,
    ) -> Result<(u16, String), SyncError> {
        let request = match &self.token {
            Some(t) => request.bearer_auth(t),
            None => request,
        };
        let (status, body) = self.runtime.block_on(async {
            let response = request
                .send()
                .await
                .map_err(|e| self.unreachable(chain(&e)))?;
            let status = response.status().as_u16();
            let body = response
                .bytes()
                .await
                .map_err(|e| self.unreachable(chain(&e)))?;
            Ok::<_, SyncError>((status, body))
        })?;
        let body = String::from_utf8(body.to_vec()).map_err(|_| SyncError::Garbage {
            what: what.to_owned(),
            message: "the answer is not UTF-8".into(),
        })?;
        if (200..300).contains(&status) {
            return Ok((status, body));
        }
        if status >= 500 && status != 503 {
            return Err(self.unreachable(format!("{what}: status {status}: {}", snippet(&body))));
        }
        match serde_json::from_str::<ErrorBody>(&body) {
            Ok(e) => Err(SyncError::Hub {
                what: what.to_owned(),
                status,
                code: e.error,
                message: e.message,
            }),
            Err(_) if status == 503 => {
                Err(self.unreachable(format!("{what}: status 503: {}", snippet(&body))))
            }
            Err(_) => Err(SyncError::Garbage {
                what: what.to_owned(),
                message: format!(
                    "status {status} with a body that is not an API error: {}",
                    snippet(&body)
                ),
            }),
        }
    }

    fn json<T: serde::de::DeserializeOwned>(&self, what: &str, body: &str) -> Result<T, SyncError> {
        serde_json::from_str(body).map_err(|e| SyncError::Garbage {
            what: what.to_owned(),
            message: format!("{e}: {}", snippet(body)),
        })
    }

    /// `POST /changes` with an RDF Patch.
    pub fn push(&self, patch: &str) -> Result<PushResult, SyncError> {
        let what = "the push";
        let req = self
            .http
            .post(self.url("/changes"))
            .header(reqwest::header::CONTENT_TYPE, "application/rdf-patch")
            .body(patch.to_owned());
        let (status, body) = self.call(what, req)?;
        if status != 201 && status != 200 {
            return Err(SyncError::Garbage {
                what: what.into(),
                message: format!("status {status}, expected 201"),
            });
        }
        let result: PushResult = self.json(what, &body)?;
        if !is_commit(&result.head) || !is_commit(&result.commit) {
            return Err(SyncError::Garbage {
                what: what.into(),
                message: format!("commit ids are not 40 hex digits: {}", snippet(&body)),
            });
        }
        Ok(result)
    }

    /// `GET /changes?since=C` as RDF Patch text.
    pub fn changes(&self, since: Option<&str>) -> Result<String, SyncError> {
        // Commit ids are hex: nothing to escape.
        let path = match since {
            Some(c) => format!("/changes?since={c}"),
            None => "/changes".to_owned(),
        };
        let req = self
            .http
            .get(self.url(&path))
            .header(reqwest::header::ACCEPT, "application/rdf-patch");
        Ok(self.call("the pull", req)?.1)
    }

    /// The fleet's graph base (`GET /fleets/{f}`).
    pub fn graph_base(&self) -> Result<GraphBase, SyncError> {
        Ok(self.fleet_info()?.graph_base)
    }

    /// The fleet's graph base and the token's member (`GET /fleets/{f}`).
    pub fn fleet_info(&self) -> Result<FleetInfo, SyncError> {
        let what = "the fleet";
        let (_, body) = self.call(what, self.http.get(self.url("")))?;
        let info: FleetJson = self.json(what, &body)?;
        let graph_base = GraphBase::new(&info.graph_base).map_err(|e| SyncError::Garbage {
            what: what.into(),
            message: e.to_string(),
        })?;
        Ok(FleetInfo {
            graph_base,
            you: info.you,
        })
    }

    /// The item a conflict is about, as `{kind}/{id}`.
    pub fn conflict_item(&self, id: &str) -> Result<String, SyncError> {
        let what = "a conflict record";
        let (_, body) = self.call(what, self.http.get(self.url(&format!("/conflicts/{id}"))))?;
        let info: ConflictInfo = self.json(what, &body)?;
        Ok(item_key(&info))
    }

    /// The ids of every resolved conflict (`GET /conflicts?state=all`).
    pub fn resolved_conflicts(&self) -> Result<BTreeSet<String>, SyncError> {
        let what = "the conflicts";
        let req = self.http.get(self.url("/conflicts?state=all"));
        let (_, body) = self.call(what, req)?;
        let list: Vec<ConflictInfo> = self.json(what, &body)?;
        Ok(list
            .into_iter()
            .filter(|c| c.state == "resolved")
            .map(|c| c.id)
            .collect())
    }

    /// One item at main's head as canonical N-Triples; `None` when absent.
    pub fn item(&self, item: &ItemRef) -> Result<Option<CanonicalGraph>, SyncError> {
        let what = format!("item {item}");
        let req = self
            .http
            .get(self.url(&format!("/items/{}/{}", item.kind, item.id)))
            .header(reqwest::header::ACCEPT, "application/n-triples");
        match self.call(&what, req) {
            Ok((_, body)) => {
                // The graph base only matters for blank nodes, which stored
                // items never hold. No limits: the KB checks what it keeps
                // and skips an item larger than it holds.
                let graph = CanonicalGraph::parse_with(
                    body.as_bytes(),
                    RdfSyntax::NTriples,
                    "urn:fleetkb:genid:",
                    &fleetkb_core::limits::InputLimits::UNLIMITED,
                )
                .map_err(|e| SyncError::Garbage {
                    what,
                    message: e.message,
                })?;
                Ok(Some(graph))
            }
            Err(SyncError::Hub {
                status: 404, code, ..
            }) if code == "not_found" => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// A SPARQL SELECT or ASK over the whole fleet (`POST /sparql`), read
    /// from SPARQL JSON results: one row per solution, each variable bound
    /// to its term's lexical value (IRI, literal text or blank node id).
    /// An ASK answers one row with `boolean` bound to `true` or `false`.
    pub fn select(&self, query: &str) -> Result<Vec<Row>, SyncError> {
        let what = "a SPARQL query";
        let req = self
            .http
            .post(self.url("/sparql"))
            .header(reqwest::header::ACCEPT, "application/sparql-results+json")
            .form(&[("query", query)]);
        let (_, body) = self.call(what, req)?;
        let results: SparqlJson = self.json(what, &body)?;
        if let Some(b) = results.boolean {
            return Ok(vec![Row::from([("boolean".to_owned(), b.to_string())])]);
        }
        Ok(results
            .results
            .map(|r| r.bindings)
            .unwrap_or_default()
            .into_iter()
            .map(|b| b.into_iter().map(|(k, v)| (k, v.value)).collect())
            .collect())
    }

    /// Replaces this robot's live graph (`PUT /live/{robot}?ttl=S`) with
    /// N-Triples; it expires after `ttl` unless written again.
    pub fn put_live(&self, robot: &str, ntriples: &str, ttl: Duration) -> Result<(), SyncError> {
        let req = self
            .http
            .put(self.url(&format!("/live/{robot}?ttl={}", ttl.as_secs().max(1))))
            .header(reqwest::header::CONTENT_TYPE, "application/n-triples")
            .body(ntriples.to_owned());
        self.call("the live graph", req).map(|_| ())
    }

    /// The fleet's conflicts in one state (`open`, `resolved` or `all`).
    pub fn conflicts(&self, state: &str) -> Result<Vec<ConflictSummary>, SyncError> {
        let what = "the conflicts";
        let req = self
            .http
            .get(self.url(&format!("/conflicts?state={state}")));
        let (_, body) = self.call(what, req)?;
        self.json(what, &body)
    }

    /// Resolves a conflict (operators only): `decision` is the JSON body of
    /// `POST /conflicts/{id}/resolve`, e.g. `{"take": "theirs"}`.
    pub fn resolve(&self, id: &str, decision: &serde_json::Value) -> Result<Resolution, SyncError> {
        let what = "the resolution";
        let req = self
            .http
            .post(self.url(&format!("/conflicts/{id}/resolve")))
            .json(decision);
        let (_, body) = self.call(what, req)?;
        self.json(what, &body)
    }

    /// Reads the event stream until an event of `kind` arrives (`true`) or
    /// `wait` passes (`false`).
    pub fn wait_for_event(&self, kind: &str, wait: Duration) -> Result<bool, SyncError> {
        let mut req = self
            .http
            .get(self.url("/events"))
            .header(reqwest::header::ACCEPT, "text/event-stream");
        if let Some(t) = &self.token {
            req = req.bearer_auth(t);
        }
        let wanted = format!("event: {kind}");
        let deadline = Instant::now() + wait;
        self.runtime.block_on(async {
            let send = tokio::time::timeout_at(deadline.into(), req.send());
            let mut response = match send.await {
                Err(_) => return Ok(false),
                Ok(r) => r.map_err(|e| self.unreachable(chain(&e)))?,
            };
            if !response.status().is_success() {
                return Err(SyncError::Hub {
                    what: "the event stream".into(),
                    status: response.status().as_u16(),
                    code: String::new(),
                    message: String::new(),
                });
            }
            let mut buf = String::new();
            loop {
                match tokio::time::timeout_at(deadline.into(), response.chunk()).await {
                    Err(_) => return Ok(false),
                    Ok(Err(e)) => return Err(self.unreachable(chain(&e))),
                    Ok(Ok(None)) => return Ok(false),
                    Ok(Ok(Some(bytes))) => {
                        buf.push_str(&String::from_utf8_lossy(&bytes));
                        if buf.lines().any(|l| l.trim_end() == wanted) {
                            return Ok(true);
                        }
                        if let Some(cut) = buf.rfind('\n') {
                            buf.drain(..cut);
                        }
                    }
                }
            }
        })
    }
}

fn item_key(c: &ConflictInfo) -> String {
    if c.item.contains('/') {
        c.item.clone()
    } else {
        format!("{}/{}", c.kind, c.item)
    }
}

fn is_commit(s: &str) -> bool {
    s.len() == 40 && s.bytes().all(|b| b.is_ascii_hexdigit())
}

fn snippet(body: &str) -> String {
    let mut s: String = body.chars().take(200).collect();
    if s.len() < body.len() {
        s.push_str("...");
    }
    s
}

/// An error with its sources, e.g. "error sending request: connection refused".
fn chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        out.push_str(": ");
        out.push_str(&s.to_string());
        source = s.source();
    }
    out
}
