//! The hub's HTTP API ([docs/reference/http-api.md](../../docs/reference/http-api.md),
//! described by `openapi.json`): routes, authorization, the one
//! error type and its JSON, content negotiation.
//!
//! Build the router with [`app`]; the SPARQL module adds its routes with
//! `app(state).merge(...)` and reuses [`authorize`], [`ApiError`] and
//! [`Fleet::store`]. Handlers check, in this order, the token (401), the
//! fleet (404, or 403 for another fleet's), the role (403), then the input;
//! nothing is written before every check has passed.

use crate::auth::{Caller, Tokens};
use crate::config::{FleetConfig, Role};
use crate::fleet::{Fleet, FleetError, FleetOptions};
use crate::metrics::Metrics;
use crate::writer::{Expect, Take};
use axum::Router;
use axum::body::Body;
use axum::extract::{Path, Query, Request, State};
use axum::http::{HeaderMap, HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post, put};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::{ItemId, ItemKind, ItemRef, MemberId, commit_of_iri};
use fleetkb_core::limits::{InputLimits, OverLimit};
use fleetkb_core::patch::Patch;
use fleetkb_core::rdf_input::{RdfInputError, RdfSyntax, parse_triples_with};
use git2::Oid;
use oxigraph::io::{JsonLdProfileSet, RdfFormat, RdfParser, RdfSerializer};
use serde::Deserialize;
use serde_json::{Value, json};
use std::collections::{BTreeMap, HashMap};
use std::path::Path as FsPath;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The whole hub: its fleets, their tokens and the limits.
#[derive(Debug)]
pub struct Hub {
    /// The running fleets; a reload may add one (see [`crate::reload`]).
    pub fleets: Fleets,
    /// Every member's token, swapped whole by a reload.
    pub(crate) tokens: std::sync::RwLock<Arc<Tokens>>,
    pub max_body: usize,
    pub metrics: Arc<Metrics>,
    /// Flips to true when the hub stops; long-lived responses (events) end.
    pub stopping: tokio::sync::watch::Sender<bool>,
    /// SPARQL limits, past-commit stores and reasoning state.
    pub sparql: crate::sparql::SparqlState,
    /// Where fleet repositories live, and how they are opened: a fleet
    /// file added while running is opened the same way.
    pub(crate) data: std::path::PathBuf,
    pub(crate) options: FleetOptions,
    /// One reload at a time (a SIGHUP and a file change may coincide).
    pub(crate) reloading: std::sync::Mutex<()>,
    /// The data folder's lock: one hub per data folder, held from
    /// [`Hub::open`] until [`Hub::shutdown`] has stopped every writer (a
    /// request still in flight may keep the `Hub` alive a moment longer,
    /// but it can write nothing, so the next hub may open at once).
    lock: std::sync::Mutex<Option<crate::repo::DataLock>>,
    /// Fleets served as read replicas of another hub ([`crate::follow`]):
    /// their writes are refused with the upstream's address.
    pub replicas: crate::follow::Replicas,
}

impl Hub {
    /// Opens (or creates) every configured fleet's repository under `data`.
    pub fn open(
        configs: Vec<FleetConfig>,
        data: &FsPath,
        max_body: usize,
        options: FleetOptions,
    ) -> Result<Hub, FleetError> {
        std::fs::create_dir_all(data).map_err(|source| {
            FleetError::Repo(crate::repo::RepoError::Io {
                path: data.to_owned(),
                source,
            })
        })?;
        let lock = crate::repo::DataLock::acquire(data)?;
        Hub::open_locked(lock, configs, data, max_body, options)
    }

    /// [`Hub::open`] with the data folder's lock already held (taken by
    /// the caller before anything else touches the folder).
    pub fn open_locked(
        lock: crate::repo::DataLock,
        configs: Vec<FleetConfig>,
        data: &FsPath,
        max_body: usize,
        options: FleetOptions,
    ) -> Result<Hub, FleetError> {
        let metrics = Arc::new(Metrics::default());
        let tokens = Tokens::new(&configs);
        let mut fleets = BTreeMap::new();
        for config in configs {
            let name = config.name.to_string();
            let fleet = Fleet::open(config, data, Arc::clone(&metrics), options.clone())?;
            fleets.insert(name, fleet);
        }
        Ok(Hub {
            fleets: Fleets::new(fleets),
            tokens: std::sync::RwLock::new(Arc::new(tokens)),
            max_body,
            metrics,
            stopping: tokio::sync::watch::Sender::new(false),
            sparql: crate::sparql::SparqlState::default(),
            data: data.to_owned(),
            options,
            reloading: std::sync::Mutex::new(()),
            lock: std::sync::Mutex::new(Some(lock)),
            replicas: crate::follow::Replicas::default(),
        })
    }

    /// The tokens in force now.
    pub fn tokens(&self) -> Arc<Tokens> {
        Arc::clone(&self.tokens.read().unwrap_or_else(|e| e.into_inner()))
    }

    /// Finishes every queued write of every fleet and stops the writers.
    pub fn shutdown(&self) {
        for fleet in self.fleets.values() {
            fleet.shutdown();
        }
        // Every writer has stopped: the data folder is free for the next hub.
        self.lock.lock().unwrap_or_else(|e| e.into_inner()).take();
    }
}

/// The running fleets by name. Fleets are only ever added while the hub
/// runs (a new fleet file), never removed, so a handle once got stays
/// valid; lookups clone the `Arc` out of a short read lock.
#[derive(Debug, Default)]
pub struct Fleets(std::sync::RwLock<BTreeMap<String, Arc<Fleet>>>);

impl Fleets {
    /// Fleets opened at start.
    pub fn new(fleets: BTreeMap<String, Arc<Fleet>>) -> Self {
        Fleets(std::sync::RwLock::new(fleets))
    }

    fn read(&self) -> std::sync::RwLockReadGuard<'_, BTreeMap<String, Arc<Fleet>>> {
        self.0.read().unwrap_or_else(|e| e.into_inner())
    }

    /// The fleet named `name`.
    pub fn get(&self, name: &str) -> Option<Arc<Fleet>> {
        self.read().get(name).cloned()
    }

    /// Every fleet, sorted by name.
    pub fn values(&self) -> Vec<Arc<Fleet>> {
        self.read().values().cloned().collect()
    }

    /// How many fleets run.
    pub fn len(&self) -> usize {
        self.read().len()
    }

    /// Whether no fleet runs.
    pub fn is_empty(&self) -> bool {
        self.read().is_empty()
    }

    /// Adds a fleet opened while running.
    pub(crate) fn insert(&self, fleet: Arc<Fleet>) {
        self.0
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .insert(fleet.config.name.to_string(), fleet);
    }
}

/// What handlers share.
pub type AppState = Arc<Hub>;

/// The one error type of the API, rendered as `{error, message, details}`;
/// every code and status is listed in `openapi.json` (`x-error-codes`).
#[derive(Debug)]
pub struct ApiError {
    pub status: StatusCode,
    pub code: &'static str,
    pub message: String,
    pub details: Vec<Value>,
    /// Seconds for a `Retry-After` header (503 `unavailable`).
    pub retry_after: Option<u64>,
}

impl ApiError {
    /// An error with a status, code and message, no details.
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        ApiError {
            status,
            code,
            message: message.into(),
            details: Vec::new(),
            retry_after: None,
        }
    }

    /// `unavailable` 503 with `Retry-After`: a queue or limit of the hub is
    /// full, or a fleet's writer is down; nothing was changed.
    pub fn unavailable(message: impl Into<String>, retry_after: u64) -> Self {
        ApiError {
            retry_after: Some(retry_after),
            ..Self::new(StatusCode::SERVICE_UNAVAILABLE, "unavailable", message)
        }
    }

    /// `bad_request` 400.
    pub fn bad_request(message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, "bad_request", message)
    }

    /// `not_found` 404.
    pub fn not_found(message: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, "not_found", message)
    }

    /// `forbidden` 403.
    pub fn forbidden(message: impl Into<String>) -> Self {
        Self::new(StatusCode::FORBIDDEN, "forbidden", message)
    }

    /// `unsupported_media_type` 415.
    pub fn media_type(message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
            message,
        )
    }

    /// `parse_error` 400 with the line and column.
    pub fn parse(message: impl Into<String>, line: Option<u64>, column: Option<u64>) -> Self {
        let message = message.into();
        ApiError {
            details: vec![json!({"line": line, "column": column, "message": message.clone()})],
            ..Self::new(StatusCode::BAD_REQUEST, "parse_error", message)
        }
    }

    /// `item_too_large` 413: a literal or IRI longer than the hub's
    /// `--max-literal`, in `item` when known (else `null`, see
    /// [`ApiError::for_item`]), with where it was found.
    pub fn too_large(
        item: Option<&str>,
        over: &OverLimit,
        at: Option<&str>,
        position: Option<(u64, u64)>,
    ) -> Self {
        let mut message = match item {
            Some(i) => format!("item {i}: {over}"),
            None => over.to_string(),
        };
        if let Some(a) = at {
            message.push_str(&format!(" ({a})"));
        }
        message.push_str("; the hub's --max-literal sets the limit");
        ApiError {
            details: vec![json!({
                "item": item, "what": over.what, "bytes": over.bytes, "limit": over.limit,
                "at": at, "line": position.map(|p| p.0), "column": position.map(|p| p.1),
            })],
            ..Self::new(StatusCode::PAYLOAD_TOO_LARGE, "item_too_large", message)
        }
    }

    /// Names the item an `item_too_large` error is about, once the caller
    /// knows it; any other error is returned as it is.
    pub fn for_item(mut self, item: &str) -> Self {
        if self.code == "item_too_large"
            && let Some(d) = self.details.first_mut()
            && d["item"].is_null()
        {
            d["item"] = json!(item);
            self.message = format!("item {item}: {}", self.message);
        }
        self
    }

    /// `insufficient_storage` 507: the hub's disk is full; nothing changed.
    pub fn insufficient_storage(message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::INSUFFICIENT_STORAGE,
            "insufficient_storage",
            message,
        )
    }

    /// `internal` 500; the cause is logged, never sent.
    pub fn internal(cause: impl std::fmt::Display) -> Self {
        tracing::error!(error = %cause, "internal error");
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "the hub failed to handle the request; see its log",
        )
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = json!({"error": self.code, "message": self.message, "details": self.details});
        let mut response = (self.status, axum::Json(body)).into_response();
        if let Some(s) = self.retry_after {
            response
                .headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        response
    }
}

impl From<FleetError> for ApiError {
    fn from(e: FleetError) -> Self {
        let text = e.to_string();
        match e {
            FleetError::UnknownCommit(c) => ApiError::new(
                StatusCode::NOT_FOUND,
                "unknown_commit",
                format!("commit {c} is not main or an ancestor of main"),
            ),
            FleetError::NotFound(m) => ApiError::not_found(m),
            FleetError::BadRequest(m) => ApiError::bad_request(m),
            FleetError::Invalid(items) => {
                let mut details = Vec::new();
                for (item, violations) in &items {
                    for v in violations {
                        details.push(json!({
                            "item": item,
                            "focus": v.focus,
                            "path": v.path,
                            "component": v.component,
                            "message": v.message,
                        }));
                    }
                }
                let names: Vec<&str> = items.iter().map(|(i, _)| i.as_str()).collect();
                ApiError {
                    details,
                    ..ApiError::new(
                        StatusCode::UNPROCESSABLE_ENTITY,
                        "invalid_item",
                        format!("invalid item(s): {}", names.join(", ")),
                    )
                }
            }
            FleetError::TooLarge { item, over, at } => {
                ApiError::too_large(Some(&item), &over, at.as_deref(), None)
            }
            FleetError::Stale { current } => ApiError::new(
                StatusCode::PRECONDITION_FAILED,
                "precondition_failed",
                format!("the item changed since the given ETag; it is now {current}"),
            ),
            FleetError::AlreadyResolved(id) => ApiError::new(
                StatusCode::CONFLICT,
                "conflict",
                format!("conflict {id} is already resolved"),
            ),
            FleetError::PatchIdReused { id, member, first } => ApiError {
                details: vec![json!({"id": id, "member": member, "commit": first})],
                ..ApiError::new(StatusCode::CONFLICT, "conflict", text)
            },
            FleetError::ResolutionClash(clash) => ApiError {
                details: vec![json!({
                    "conflict": clash.id, "item": clash.item, "current": clash.current,
                    "etag": clash.etag, "by": clash.by, "reasons": clash.reasons,
                })],
                ..ApiError::new(StatusCode::CONFLICT, "conflict", text)
            },
            FleetError::Busy { what, retry_after } => ApiError::unavailable(what, retry_after),
            e @ FleetError::WriterDown(_) => ApiError::unavailable(e.to_string(), 5),
            FleetError::DiskFull => ApiError::insufficient_storage(text),
            FleetError::Repo(e) if e.is_disk_full() => {
                tracing::error!(error = %e, "the disk is full");
                ApiError::insufficient_storage(FleetError::DiskFull.to_string())
            }
            e @ (FleetError::ShuttingDown
            | FleetError::Repo(_)
            | FleetError::Store(_)
            | FleetError::Open { .. }) => ApiError::internal(e),
        }
    }
}

pub type ApiResult<T = Response> = Result<T, ApiError>;

/// What a request needs the caller to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// Any member of the fleet.
    Read,
    /// A robot or an operator.
    Write,
    /// An operator.
    Operate,
}

/// The member the bearer token names, or 401.
pub fn caller(hub: &Hub, headers: &HeaderMap) -> ApiResult<Caller> {
    let unauthorized = |m: &str| ApiError::new(StatusCode::UNAUTHORIZED, "unauthorized", m);
    let value = headers
        .get(header::AUTHORIZATION)
        .ok_or_else(|| unauthorized("missing Authorization: Bearer {token}"))?;
    let token = value
        .to_str()
        .ok()
        .and_then(bearer_token)
        .ok_or_else(|| unauthorized("Authorization must be Bearer {token}"))?;
    hub.tokens()
        .lookup(token)
        .cloned()
        .ok_or_else(|| unauthorized("unknown token"))
}

/// The token of an `Authorization` value `Bearer {token}`; the scheme is
/// case-insensitive (RFC 9110, section 11.1), so `bearer` and `BEARER`
/// do too.
fn bearer_token(value: &str) -> Option<&str> {
    let (scheme, token) = value.trim_start().split_once(' ')?;
    let token = token.trim();
    (scheme.eq_ignore_ascii_case("bearer") && !token.is_empty()).then_some(token)
}

/// Checks that the token's member may do `need` in `fleet`.
pub fn authorize(
    hub: &Hub,
    headers: &HeaderMap,
    fleet: &str,
    need: Need,
) -> ApiResult<(Arc<Fleet>, Caller)> {
    let caller = caller(hub, headers)?;
    let Some(f) = hub.fleets.get(fleet) else {
        return Err(ApiError::not_found(format!("no fleet {fleet:?}")));
    };
    if caller.fleet.as_str() != fleet {
        return Err(ApiError::forbidden(format!(
            "this token belongs to fleet {}, not {fleet}",
            caller.fleet
        )));
    }
    let allowed = match need {
        Need::Read => true,
        Need::Write => matches!(caller.role, Role::Robot | Role::Operator),
        Need::Operate => caller.role == Role::Operator,
    };
    if !allowed {
        let what = match need {
            Need::Read => "read",
            Need::Write => "write (robots and operators only)",
            Need::Operate => "do this (operators only)",
        };
        return Err(ApiError::forbidden(format!(
            "{} {} may not {what}",
            caller.role, caller.member
        )));
    }
    Ok((f, caller))
}

/// Reads a body of at most `limit` bytes, or 413.
pub async fn read_body(headers: &HeaderMap, body: Body, limit: usize) -> ApiResult<Vec<u8>> {
    let too_large = || {
        ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "payload_too_large",
            format!("the body is larger than the hub's limit of {limit} bytes"),
        )
    };
    if let Some(len) = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok())
        && len > limit as u64
    {
        return Err(too_large());
    }
    let limited = http_body_util::Limited::new(body, limit);
    match http_body_util::BodyExt::collect(limited).await {
        Ok(c) => Ok(c.to_bytes().to_vec()),
        Err(e)
            if e.downcast_ref::<http_body_util::LengthLimitError>()
                .is_some() =>
        {
            Err(too_large())
        }
        Err(e) => match crate::connections::body_timed_out(e.as_ref()) {
            Some(t) => Err(ApiError::new(
                StatusCode::REQUEST_TIMEOUT,
                "request_timeout",
                t.to_string(),
            )),
            None => Err(ApiError::bad_request(format!("cannot read the body: {e}"))),
        },
    }
}

fn media_type(headers: &HeaderMap) -> Option<String> {
    headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .map(|v| {
            v.split(';')
                .next()
                .unwrap_or("")
                .trim()
                .to_ascii_lowercase()
        })
}

/// Runs blocking fleet work off the executor.
async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, FleetError> + Send + 'static,
) -> ApiResult<T> {
    match tokio::task::spawn_blocking(f).await {
        Ok(r) => r.map_err(ApiError::from),
        Err(e) => Err(ApiError::internal(e)),
    }
}

/// The router of every endpoint but SPARQL.
pub fn app(state: AppState) -> Router {
    Router::new()
        .route("/", get(crate::console::page))
        .route("/console.js", get(crate::console::script))
        .route("/console.css", get(crate::console::style))
        .route("/healthz", get(healthz))
        .route("/metrics", get(metrics))
        .route("/openapi.json", get(crate::openapi::document))
        .route("/fleets", get(list_fleets))
        .route("/fleets/{fleet}", get(fleet_summary))
        .route("/fleets/{fleet}/log", get(log))
        .route("/fleets/{fleet}/robots", get(robots))
        .route("/fleets/{fleet}/items", get(list_items))
        .route(
            "/fleets/{fleet}/items/{kind}/{id}",
            get(get_item).put(put_item).delete(delete_item),
        )
        .route(
            "/fleets/{fleet}/changes",
            get(get_changes).post(post_changes),
        )
        .route("/fleets/{fleet}/conflicts", get(list_conflicts))
        .route("/fleets/{fleet}/conflicts/{id}", get(get_conflict))
        .route("/fleets/{fleet}/conflicts/{id}/resolve", post(resolve))
        .route("/fleets/{fleet}/live/{robot}", put(put_live))
        .route("/fleets/{fleet}/events", get(events))
        .merge(crate::sparql::routes())
        .merge(crate::git_http::routes())
        .merge(crate::follow::routes())
        .fallback(|| async { ApiError::not_found("no such endpoint") })
        .method_not_allowed_fallback(|method: Method| async move {
            ApiError::bad_request(format!("method {method} is not allowed on this path"))
        })
        .layer(axum::middleware::from_fn_with_state(
            Arc::clone(&state),
            crate::follow::refuse_writes,
        ))
        .layer(axum::middleware::from_fn_with_state(
            Arc::clone(&state),
            observe,
        ))
        .with_state(state)
}

/// Counts and logs every request; refuses a path that is not UTF-8 once
/// percent-decoded with the API's JSON error, before any extractor
/// answers it in plain text.
async fn observe(State(hub): State<AppState>, req: Request, next: Next) -> Response {
    let started = Instant::now();
    let method = req.method().clone();
    let path = req.uri().path().to_owned();
    let response = match non_utf8_segment(&path) {
        Some(segment) => ApiError::bad_request(format!(
            "the request path is not UTF-8 once percent-decoded (at {segment:?}); fleet, kind, item and conflict ids are UTF-8 text"
        ))
        .into_response(),
        None => next.run(req).await,
    };
    let status = response.status().as_u16();
    hub.metrics.count_request(method.as_str(), status);
    tracing::info!(%method, %path, status, micros = started.elapsed().as_micros() as u64, "request");
    response
}

/// The first segment of `path` whose percent-decoded bytes are not UTF-8,
/// as written.
fn non_utf8_segment(path: &str) -> Option<&str> {
    fn hex(b: u8) -> Option<u8> {
        (b as char).to_digit(16).map(|d| d as u8)
    }
    path.split('/').find(|segment| {
        let raw = segment.as_bytes();
        let mut bytes = Vec::with_capacity(raw.len());
        let mut i = 0;
        while i < raw.len() {
            match (
                raw[i],
                raw.get(i + 1).copied().and_then(hex),
                raw.get(i + 2).copied().and_then(hex),
            ) {
                (b'%', Some(h), Some(l)) => {
                    bytes.push(h << 4 | l);
                    i += 3;
                }
                (b, _, _) => {
                    bytes.push(b);
                    i += 1;
                }
            }
        }
        std::str::from_utf8(&bytes).is_err()
    })
}

/// `ok` while every fleet's writer runs; 503 naming each fleet whose
/// writer is restarting or down (see [`crate::supervisor`]).
async fn healthz(State(hub): State<AppState>) -> Response {
    use crate::supervisor::WriterHealth;
    let mut problems = Vec::new();
    for f in hub.fleets.values() {
        match f.supervisor.health() {
            WriterHealth::Running => {}
            WriterHealth::Restarting { error, failures } => problems.push(format!(
                "fleet {}: writer restarting after {failures} failure(s): {error}",
                f.config.name
            )),
            WriterHealth::Down { error } => problems.push(format!(
                "fleet {}: writer down, writes are refused: {error}",
                f.config.name
            )),
        }
    }
    if problems.is_empty() {
        "ok\n".into_response()
    } else {
        (
            StatusCode::SERVICE_UNAVAILABLE,
            format!("unhealthy\n{}\n", problems.join("\n")),
        )
            .into_response()
    }
}

/// Hub-wide figures for anyone; a member's token adds its own fleet's
/// (never another's). A token that is given must be valid.
async fn metrics(State(hub): State<AppState>, headers: HeaderMap) -> ApiResult {
    let fleet = match headers.contains_key(header::AUTHORIZATION) {
        true => Some(caller(&hub, &headers)?.fleet),
        false => None,
    };
    let mut text = hub.metrics.render(fleet.as_ref().map(|f| f.as_str()));
    text.push_str(&format!(
        "# HELP fleetkb_sparql_running SPARQL evaluations running now.\n# TYPE fleetkb_sparql_running gauge\nfleetkb_sparql_running {}\n",
        hub.sparql.running.now()
    ));
    if let Some(f) = fleet.as_ref().and_then(|f| hub.fleets.get(f.as_str())) {
        let (name, s) = (&f.config.name, &f.supervisor);
        text.push_str(&format!(
            "# HELP fleetkb_writer_queued Writes waiting for the fleet's writer.\n# TYPE fleetkb_writer_queued gauge\nfleetkb_writer_queued{{fleet=\"{name}\"}} {}\n# HELP fleetkb_writer_restarts_total Times the fleet's writer was started again after a failure.\n# TYPE fleetkb_writer_restarts_total counter\nfleetkb_writer_restarts_total{{fleet=\"{name}\"}} {}\n",
            s.queued(),
            s.restarts()
        ));
    }
    Ok(([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], text).into_response())
}

async fn list_fleets(State(hub): State<AppState>, headers: HeaderMap) -> ApiResult {
    let caller = caller(&hub, &headers)?;
    let list: Vec<Value> = hub
        .fleets
        .values()
        .iter()
        .filter(|f| f.config.name == caller.fleet)
        .map(|f| {
            json!({
                "name": f.config.name.as_str(),
                "graph_base": f.config.graph_base.as_str(),
                "description": f.current_config().description,
            })
        })
        .collect();
    Ok(axum::Json(list).into_response())
}

async fn fleet_summary(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    headers: HeaderMap,
) -> ApiResult {
    let (f, you) = authorize(&hub, &headers, &fleet, Need::Read)?;
    let (head, open) = {
        let ix = f.index();
        (ix.head_id().map(|h| h.to_string()), ix.open_conflicts())
    };
    let config = f.current_config();
    let members: Vec<Value> = config
        .members
        .iter()
        .map(|m| json!({"id": m.id.as_str(), "role": m.role.as_str(), "platform": m.platform}))
        .collect();
    // `you` (our extension) tells a client which member its token is, so
    // `agent init` can refuse a token that belongs to another robot.
    Ok(axum::Json(json!({
        "name": f.config.name.as_str(),
        "graph_base": f.config.graph_base.as_str(),
        "description": config.description,
        "head": head,
        "counts": f.counts(),
        "open_conflicts": open,
        "members": members,
        "you": {"id": you.member.as_str(), "role": you.role.as_str()},
    }))
    .into_response())
}

fn query_map(q: &HashMap<String, String>, allowed: &[&str]) -> ApiResult<()> {
    for k in q.keys() {
        if !allowed.contains(&k.as_str()) {
            return Err(ApiError::bad_request(format!(
                "unknown query parameter {k:?}; this endpoint takes {}",
                if allowed.is_empty() {
                    "none".to_owned()
                } else {
                    allowed.join(", ")
                }
            )));
        }
    }
    Ok(())
}

async fn log(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    Query(q): Query<HashMap<String, String>>,
    headers: HeaderMap,
) -> ApiResult {
    let (f, _) = authorize(&hub, &headers, &fleet, Need::Read)?;
    query_map(&q, &["limit"])?;
    let limit = match q.get("limit") {
        Some(l) => l
            .parse::<usize>()
            .ok()
            .filter(|n| (1..=10_000).contains(n))
            .ok_or_else(|| ApiError::bad_request("limit must be a number from 1 to 10000"))?,
        None => 50,
    };
    let entries = blocking(move || f.log(limit)).await?;
    Ok(axum::Json(entries).into_response())
}

async fn robots(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    Query(q): Query<HashMap<String, String>>,
    headers: HeaderMap,
) -> ApiResult {
    let (f, _) = authorize(&hub, &headers, &fleet, Need::Read)?;
    query_map(&q, &[])?;
    let list = blocking(move || f.robots()).await?;
    Ok(axum::Json(list).into_response())
}

fn parse_kind(kind: &str) -> ApiResult<ItemKind> {
    kind.parse::<ItemKind>()
        .map_err(|e| ApiError::bad_request(e.to_string()))
}

async fn list_items(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    Query(q): Query<HashMap<String, String>>,
    headers: HeaderMap,
) -> ApiResult {
    let (f, _) = authorize(&hub, &headers, &fleet, Need::Read)?;
    query_map(&q, &["kind"])?;
    let kind = q.get("kind").map(|k| parse_kind(k)).transpose()?;
    let list: Vec<Value> = f
        .items(kind)
        .into_iter()
        .map(|i| {
            json!({
                "kind": i.kind.as_str(),
                "id": i.id.as_str(),
                "graph": f.config.graph_base.item_graph(&i),
            })
        })
        .collect();
    Ok(axum::Json(list).into_response())
}

fn item_ref(kind: &str, id: &str) -> ApiResult<ItemRef> {
    let kind = parse_kind(kind)?;
    let id = ItemId::new(id).map_err(|e| ApiError::bad_request(e.to_string()))?;
    Ok(ItemRef::new(kind, id))
}

/// A commit id given as 40 hex digits or as `urn:fleetkb:commit:{id}`.
fn commit_param(f: &Fleet, value: &str) -> ApiResult<Oid> {
    let id = value
        .strip_prefix('<')
        .and_then(|v| v.strip_suffix('>'))
        .unwrap_or(value);
    let id = commit_of_iri(id).unwrap_or(id);
    Ok(f.known_commit(id)?)
}

fn etag(blob: Oid) -> HeaderValue {
    HeaderValue::from_str(&format!("\"{blob}\"")).expect("hex digits and quotes are a valid header")
}

/// The serialization an `Accept` header asks for: Turtle unless N-Triples or
/// JSON-LD is preferred.
fn negotiate(headers: &HeaderMap) -> (RdfFormat, &'static str) {
    let accept = headers
        .get(header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_ascii_lowercase();
    let mut best: Option<(f32, usize, RdfFormat, &'static str)> = None;
    for (pos, part) in accept.split(',').enumerate() {
        let mut pieces = part.split(';');
        let mime = pieces.next().unwrap_or("").trim();
        let q = pieces
            .filter_map(|p| p.trim().strip_prefix("q="))
            .find_map(|v| v.parse::<f32>().ok())
            .unwrap_or(1.0);
        let format = match mime {
            "text/turtle" | "application/x-turtle" => (RdfFormat::Turtle, "text/turtle"),
            "application/n-triples" => (RdfFormat::NTriples, "application/n-triples"),
            "application/ld+json" => (
                RdfFormat::JsonLd {
                    profile: JsonLdProfileSet::empty(),
                },
                "application/ld+json",
            ),
            _ => continue,
        };
        if q > 0.0 && best.as_ref().is_none_or(|b| q > b.0) {
            best = Some((q, pos, format.0, format.1));
        }
    }
    best.map(|b| (b.2, b.3))
        .unwrap_or((RdfFormat::Turtle, "text/turtle"))
}

fn serialize(nt: &[u8], format: RdfFormat) -> Result<Vec<u8>, FleetError> {
    if format == RdfFormat::NTriples {
        return Ok(nt.to_vec());
    }
    let mut serializer = RdfSerializer::from_format(format);
    if format == RdfFormat::Turtle {
        for (prefix, ns) in [
            ("kb", fleetkb_core::vocab::kb::NS),
            ("rdf", fleetkb_core::vocab::rdf::NS),
            ("rdfs", fleetkb_core::vocab::rdfs::NS),
            ("owl", fleetkb_core::vocab::owl::NS),
            ("xsd", fleetkb_core::vocab::xsd::NS),
            ("prov", fleetkb_core::vocab::prov::NS),
        ] {
            serializer = serializer
                .with_prefix(prefix, ns)
                .map_err(|e| FleetError::Store(e.to_string()))?;
        }
    }
    let mut writer = serializer.for_writer(Vec::new());
    for quad in RdfParser::from_format(RdfFormat::NTriples).for_slice(nt) {
        let quad = quad.map_err(|e| FleetError::Store(e.to_string()))?;
        writer
            .serialize_quad(&quad)
            .map_err(|e| FleetError::Store(e.to_string()))?;
    }
    writer
        .finish()
        .map_err(|e| FleetError::Store(e.to_string()))
}

async fn get_item(
    State(hub): State<AppState>,
    Path((fleet, kind, id)): Path<(String, String, String)>,
    Query(q): Query<HashMap<String, String>>,
    headers: HeaderMap,
) -> ApiResult {
    let (f, _) = authorize(&hub, &headers, &fleet, Need::Read)?;
    query_map(&q, &["commit"])?;
    let item = item_ref(&kind, &id)?;
    let commit = q.get("commit").map(|c| commit_param(&f, c)).transpose()?;
    let (format, mime) = negotiate(&headers);
    let (blob, body) = blocking(move || {
        let (blob, nt) = f.item(&item, commit)?;
        Ok((blob, serialize(&nt, format)?))
    })
    .await?;
    let mut response = Response::new(Body::from(body));
    let h = response.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(mime));
    h.insert(header::ETAG, etag(blob));
    h.insert(header::VARY, HeaderValue::from_static("Accept"));
    Ok(response)
}

/// The expectation an `If-Match` header states, if any.
fn if_match(headers: &HeaderMap) -> ApiResult<Option<Expect>> {
    let Some(value) = headers.get(header::IF_MATCH) else {
        return Ok(None);
    };
    let value = value
        .to_str()
        .map_err(|_| ApiError::bad_request("If-Match is not text"))?
        .trim();
    if value == "*" {
        return Ok(Some(Expect::Any));
    }
    let tag = value.trim_start_matches("W/").trim_matches('"');
    match Oid::from_str(tag) {
        Ok(oid) if tag.len() == 40 => Ok(Some(Expect::Blob(oid))),
        _ => Err(ApiError::new(
            StatusCode::PRECONDITION_FAILED,
            "precondition_failed",
            format!("If-Match {value} matches no version of this item"),
        )),
    }
}

/// What a write without a Content-Type is told.
pub(crate) const MISSING_RDF_TYPE: &str = "Content-Type is missing; send text/turtle, application/n-triples, application/ld+json or application/rdf+xml";

/// Reads an RDF body (Turtle, N-Triples, JSON-LD, RDF/XML by Content-Type)
/// of `item` into canonical form, under the fleet's limits.
async fn parse_rdf_body(
    f: &Fleet,
    headers: &HeaderMap,
    body: Vec<u8>,
    item: &str,
) -> ApiResult<CanonicalGraph> {
    let mime = media_type(headers).ok_or_else(|| ApiError::media_type(MISSING_RDF_TYPE))?;
    parse_rdf_blocking(mime, body, f.config.graph_base.genid_prefix(), f.limits)
        .await
        .map_err(|e| e.for_item(item))
}

/// [`parse_rdf`] on a blocking thread: parsing and skolemizing a large
/// document is CPU work that must not hold an async worker (and with it
/// every other request) while it runs.
pub(crate) async fn parse_rdf_blocking(
    mime: String,
    body: Vec<u8>,
    genid: String,
    limits: InputLimits,
) -> ApiResult<CanonicalGraph> {
    match tokio::task::spawn_blocking(move || parse_rdf(&mime, &body, &genid, &limits)).await {
        Ok(r) => r,
        Err(e) => Err(ApiError::internal(e)),
    }
}

/// Reads an RDF body of media type `mime` into canonical form: 415 for a
/// type that is not an RDF syntax, 400 `parse_error` with line and column,
/// 413 `item_too_large` beyond `limits` (without the item: see
/// [`ApiError::for_item`]).
pub(crate) fn parse_rdf(
    mime: &str,
    body: &[u8],
    genid: &str,
    limits: &InputLimits,
) -> ApiResult<CanonicalGraph> {
    let syntax = RdfSyntax::from_media_type(mime).ok_or_else(|| {
        ApiError::media_type(format!(
            "{mime} is not an RDF syntax the hub reads (text/turtle, application/n-triples, application/ld+json, application/rdf+xml)"
        ))
    })?;
    let triples = parse_triples_with(body, syntax, None, limits).map_err(rdf_error)?;
    Ok(CanonicalGraph::from_triples(triples, genid))
}

/// RDF that could not be read: 413 `item_too_large` when only a limit is
/// broken, else 400 `parse_error`; both with line and column.
fn rdf_error(e: RdfInputError) -> ApiError {
    match &e.over_limit {
        Some(over) => ApiError::too_large(None, over, None, e.position),
        None => ApiError::parse(
            e.message.clone(),
            e.position.map(|p| p.0),
            e.position.map(|p| p.1),
        ),
    }
}

async fn put_item(
    State(hub): State<AppState>,
    Path((fleet, kind, id)): Path<(String, String, String)>,
    headers: HeaderMap,
    body: Body,
) -> ApiResult {
    let (f, caller) = authorize(&hub, &headers, &fleet, Need::Write)?;
    let item = item_ref(&kind, &id)?;
    let expect = if_match(&headers)?;
    let bytes = read_body(&headers, body, hub.max_body).await?;
    let graph = parse_rdf_body(&f, &headers, bytes, &item.to_string()).await?;
    if graph.is_empty() {
        return Err(ApiError::bad_request(
            "the item has no triples; use DELETE to remove an item",
        ));
    }
    let existed = f.index().item_at_head(&item).is_some();
    let message = format!("put {item}");
    let expect: Vec<_> = expect.map(|e| (item.clone(), e)).into_iter().collect();
    let outcome = f
        .edit(&caller, vec![(item.clone(), Some(graph))], expect, message)
        .await?;
    let blob = f.index().item_at_head(&item);
    let status = if existed || !outcome.changed {
        StatusCode::OK
    } else {
        StatusCode::CREATED
    };
    let mut response = (status, axum::Json(&outcome)).into_response();
    if let Some(b) = blob {
        response.headers_mut().insert(header::ETAG, etag(b));
    }
    Ok(response)
}

async fn delete_item(
    State(hub): State<AppState>,
    Path((fleet, kind, id)): Path<(String, String, String)>,
    headers: HeaderMap,
) -> ApiResult {
    let (f, caller) = authorize(&hub, &headers, &fleet, Need::Write)?;
    let item = item_ref(&kind, &id)?;
    let mut expect = vec![(item.clone(), Expect::Exists)];
    if let Some(e) = if_match(&headers)? {
        expect.push((item.clone(), e));
    }
    let message = format!("delete {item}");
    let outcome = f.edit(&caller, vec![(item, None)], expect, message).await?;
    Ok(axum::Json(outcome).into_response())
}

async fn get_changes(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    Query(q): Query<HashMap<String, String>>,
    headers: HeaderMap,
) -> ApiResult {
    let (f, caller) = authorize(&hub, &headers, &fleet, Need::Read)?;
    query_map(&q, &["since"])?;
    let since = q.get("since").map(|c| commit_param(&f, c)).transpose()?;
    let text = blocking(move || f.pull(caller.member.as_str(), since)).await?;
    Ok(([(header::CONTENT_TYPE, "application/rdf-patch")], text).into_response())
}

fn iri_value(v: &str) -> &str {
    let v = v.trim();
    v.strip_prefix('<')
        .and_then(|x| x.strip_suffix('>'))
        .unwrap_or(v)
}

async fn post_changes(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    headers: HeaderMap,
    body: Body,
) -> ApiResult {
    let (f, caller) = authorize(&hub, &headers, &fleet, Need::Write)?;
    match media_type(&headers).as_deref() {
        Some("application/rdf-patch") | Some("text/rdf-patch") => {}
        Some(other) => {
            return Err(ApiError::media_type(format!(
                "{other} is not application/rdf-patch"
            )));
        }
        None => {
            return Err(ApiError::media_type(
                "Content-Type is missing; send application/rdf-patch",
            ));
        }
    }
    let bytes = read_body(&headers, body, hub.max_body).await?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| ApiError::parse(format!("the patch is not UTF-8: {e}"), None, None))?;
    let patch = Patch::parse(text)
        .map_err(|e| ApiError::parse(e.message.clone(), Some(e.line), Some(e.column)))?;
    let id = patch
        .id
        .as_deref()
        .map(iri_value)
        .filter(|s| !s.is_empty())
        .ok_or_else(|| ApiError::bad_request("the patch needs an `H id <iri>` header: a unique id of this change, so that retries apply once"))?
        .to_owned();
    let prev = patch
        .prev
        .as_deref()
        .map(iri_value)
        .ok_or_else(|| ApiError::bad_request("the patch needs an `H prev <urn:fleetkb:commit:{id}>` header: the commit it is based on"))?;
    let prev_id = commit_of_iri(prev).ok_or_else(|| {
        ApiError::bad_request(format!(
            "H prev <{prev}> is not a commit IRI (urn:fleetkb:commit:{{40 hex digits}})"
        ))
    })?;
    let prev = f.known_commit(prev_id)?;
    let outcome = f.push(&caller, id, prev, patch.changes).await?;
    Ok((StatusCode::CREATED, axum::Json(outcome)).into_response())
}

async fn list_conflicts(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    Query(q): Query<HashMap<String, String>>,
    headers: HeaderMap,
) -> ApiResult {
    let (f, _) = authorize(&hub, &headers, &fleet, Need::Read)?;
    query_map(&q, &["state"])?;
    let state = match q.get("state").map(String::as_str) {
        None | Some("open") => Some("open"),
        Some("resolved") => Some("resolved"),
        Some("all") => None,
        Some(other) => {
            return Err(ApiError::bad_request(format!(
                "state {other:?} is not open, resolved or all"
            )));
        }
    };
    let list: Vec<Value> = f
        .conflicts(state)
        .into_iter()
        .map(|r| {
            json!({
                "id": r.id, "state": r.state, "kind": r.kind, "item": r.item,
                "robot": r.robot, "reasons": r.reasons, "created": r.created,
            })
        })
        .collect();
    Ok(axum::Json(list).into_response())
}

async fn get_conflict(
    State(hub): State<AppState>,
    Path((fleet, id)): Path<(String, String)>,
    headers: HeaderMap,
) -> ApiResult {
    let (f, _) = authorize(&hub, &headers, &fleet, Need::Read)?;
    let (entry, [base, ours, theirs]) = blocking(move || f.conflict(&id)).await?;
    let mut v = serde_json::to_value(&entry.record).map_err(ApiError::internal)?;
    if let Some(o) = v.as_object_mut() {
        o.insert("base".into(), base.into());
        o.insert("ours".into(), ours.into());
        o.insert("theirs".into(), theirs.into());
        o.insert("resolved_in".into(), entry.resolved_in.into());
    }
    Ok(axum::Json(v).into_response())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ResolveBody {
    take: Option<String>,
    turtle: Option<String>,
    message: Option<String>,
    /// Main's current ETag of the item: apply the decision as is.
    if_match: Option<String>,
}

async fn resolve(
    State(hub): State<AppState>,
    Path((fleet, id)): Path<(String, String)>,
    headers: HeaderMap,
    body: Body,
) -> ApiResult {
    let (f, caller) = authorize(&hub, &headers, &fleet, Need::Operate)?;
    let (kind, item, state) = {
        let ix = f.index();
        let c = ix
            .conflicts
            .get(&id)
            .ok_or_else(|| ApiError::not_found(format!("no conflict {id}")))?;
        (
            c.record.kind.clone(),
            c.record.item.clone(),
            c.record.state.clone(),
        )
    };
    // The record names the item by id within its kind; errors name it
    // as every other endpoint does, `{kind}/{id}`.
    let item = format!("{kind}/{item}");
    if state != "open" {
        return Err(FleetError::AlreadyResolved(id).into());
    }
    if media_type(&headers).as_deref() != Some("application/json") {
        return Err(ApiError::media_type(
            "send the resolution as application/json",
        ));
    }
    let bytes = read_body(&headers, body, hub.max_body).await?;
    let req: ResolveBody = serde_json::from_slice(&bytes).map_err(|e| {
        ApiError::bad_request(format!(
            "the body must be {{\"take\": \"ours\"|\"theirs\"|\"base\"}} or {{\"turtle\": TEXT}}, with an optional \"message\": {e}"
        ))
    })?;
    let take = match (req.take.as_deref(), req.turtle) {
        (Some("ours"), None) => Take::Ours,
        (Some("theirs"), None) => Take::Theirs,
        (Some("base"), None) => Take::Base,
        (None, Some(ttl)) => {
            let kind = parse_kind(&kind)?;
            let triples = parse_triples_with(ttl.as_bytes(), RdfSyntax::Turtle, None, &f.limits)
                .map_err(|e| rdf_error(e).for_item(&item))?;
            let graph = CanonicalGraph::from_triples(triples, &f.config.graph_base.genid_prefix());
            if !graph.is_empty() {
                let v = fleetkb_core::validate::validate_item(kind, &graph);
                if !v.is_empty() {
                    return Err(FleetError::Invalid(vec![(item, v)]).into());
                }
            }
            Take::Edited(graph)
        }
        (Some(other), None) => {
            return Err(ApiError::bad_request(format!(
                "take {other:?} is not ours, theirs or base"
            )));
        }
        _ => {
            return Err(ApiError::bad_request(
                "give exactly one of \"take\" and \"turtle\"",
            ));
        }
    };
    let if_match = match req.if_match.as_deref() {
        None => None,
        Some(tag) => {
            let tag = tag.trim().trim_start_matches("W/").trim_matches('"');
            match Oid::from_str(tag) {
                Ok(oid) if tag.len() == 40 => Some(oid),
                _ => {
                    return Err(ApiError::bad_request(format!(
                        "if_match {tag:?} is not an item ETag (40 hex digits)"
                    )));
                }
            }
        }
    };
    let outcome = f.resolve(&caller, id, take, req.message, if_match).await?;
    Ok(axum::Json(outcome).into_response())
}

async fn put_live(
    State(hub): State<AppState>,
    Path((fleet, robot)): Path<(String, String)>,
    Query(q): Query<HashMap<String, String>>,
    headers: HeaderMap,
    body: Body,
) -> ApiResult {
    let (f, caller) = authorize(&hub, &headers, &fleet, Need::Write)?;
    if caller.role != Role::Robot || caller.member.as_str() != robot {
        return Err(ApiError::forbidden(format!(
            "only robot {robot} may write its live graph"
        )));
    }
    query_map(&q, &["ttl"])?;
    let ttl = match q.get("ttl") {
        Some(t) => t
            .parse::<u64>()
            .ok()
            .filter(|s| (1..=86_400).contains(s))
            .ok_or_else(|| ApiError::bad_request("ttl must be whole seconds from 1 to 86400"))?,
        None => 60,
    };
    let bytes = read_body(&headers, body, hub.max_body).await?;
    let graph = parse_rdf_body(&f, &headers, bytes, &format!("live/{robot}")).await?;
    let member = MemberId::new(&robot).map_err(|e| ApiError::bad_request(e.to_string()))?;
    let graph_iri = f.config.graph_base.live_graph(&member);
    let triples = graph.len();
    blocking(move || f.put_live(&member, graph.triples(), Duration::from_secs(ttl))).await?;
    Ok(axum::Json(json!({"graph": graph_iri, "triples": triples, "ttl": ttl})).into_response())
}

async fn events(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    headers: HeaderMap,
) -> ApiResult {
    let (f, _) = authorize(&hub, &headers, &fleet, Need::Read)?;
    let rx = f.subscribe();
    let stop = hub.stopping.subscribe();
    let stream = futures_util::stream::unfold((rx, stop), |(mut rx, mut stop)| async move {
        loop {
            if *stop.borrow() {
                return None;
            }
            tokio::select! {
                got = rx.recv() => match got {
                    Ok(e) => {
                        let event = SseEvent::default().event(e.kind).data(e.data.to_string());
                        return Some((Ok::<_, std::convert::Infallible>(event), (rx, stop)));
                    }
                    Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => continue,
                    Err(tokio::sync::broadcast::error::RecvError::Closed) => return None,
                },
                changed = stop.changed() => {
                    if changed.is_err() {
                        return None;
                    }
                }
            }
        }
    });
    Ok(Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response())
}
