//! The service's local HTTP API (SPEC section 9), on `--listen`: status,
//! world snapshots in, SPARQL, the event stream, sync, item staging for
//! CLI commands, `POST /say` (dialogue), `POST /watch` (what a watched
//! speaker did, as snapshots) and `POST /do` (execution).
//!
//! The one thing to know: this is glue. Every handler calls one method of
//! `fleetkb_agent::service::Service` on a blocking thread (the KB is
//! oxigraph work behind a mutex) and renders its outcome; errors are the
//! hub's JSON shape `{"error", "message", "details"}`. It lives in the
//! binary because the agent crate never links axum.

use axum::Router;
use axum::body::Bytes;
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post, put};
use fleetkb_agent::service::{Service, ServiceError};
use fleetkb_core::ids::{ItemId, ItemKind};
use serde_json::{Value, json};
use std::collections::HashMap;
use std::sync::Arc;

/// The router over a running service.
pub fn app(service: Arc<Service>) -> Router {
    Router::new()
        .route("/status", get(status))
        .route("/world", post(world))
        .route("/query", post(query))
        .route("/events", get(events))
        .route("/sync", post(sync))
        .route("/items/{kind}/{id}", put(put_item).delete(delete_item))
        .route("/say", post(say))
        .route("/watch", post(watch))
        .route("/do", post(act))
        .route("/do/{run}/done", post(done))
        .with_state(service)
}

/// One error answer.
pub struct ApiError {
    status: StatusCode,
    code: &'static str,
    message: String,
    details: Vec<Value>,
}

impl ApiError {
    fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        Self {
            status,
            code,
            message: message.into(),
            details: Vec::new(),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        if self.status.is_server_error() {
            tracing::error!("{}: {}", self.code, self.message);
        }
        (
            self.status,
            axum::Json(
                json!({"error": self.code, "message": self.message, "details": self.details}),
            ),
        )
            .into_response()
    }
}

impl From<ServiceError> for ApiError {
    fn from(e: ServiceError) -> Self {
        use fleetkb_agent::kb::KbError;
        match e {
            ServiceError::Kb(KbError::InvalidItem { item, violations }) => {
                let mut err = ApiError::new(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    "invalid_item",
                    format!("item {item} is not valid; nothing staged"),
                );
                err.details = violations
                    .iter()
                    .map(|v| json!({"item": item.to_string(), "message": v.message}))
                    .collect();
                err
            }
            ServiceError::Kb(
                e @ (KbError::Query { .. } | KbError::Statement { .. } | KbError::Id(_)),
            ) => ApiError::new(StatusCode::BAD_REQUEST, "bad_request", e.to_string()),
            ServiceError::World(m) | ServiceError::Bad(m) => {
                ApiError::new(StatusCode::BAD_REQUEST, "bad_request", m)
            }
            ServiceError::SyncFailed {
                unreachable: true,
                message,
            } => ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "hub_unreachable",
                format!("{message}; every staged change is kept and the service retries"),
            ),
            ServiceError::SyncFailed { message, .. } => {
                ApiError::new(StatusCode::BAD_GATEWAY, "sync_failed", message)
            }
            ServiceError::Stopping => ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "stopping",
                "the service is stopping",
            ),
            other => ApiError::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                "internal",
                other.to_string(),
            ),
        }
    }
}

/// Runs service work off the async workers.
async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, ServiceError> + Send + 'static,
) -> Result<T, ApiError> {
    match tokio::task::spawn_blocking(f).await {
        Ok(r) => r.map_err(ApiError::from),
        Err(_) => Err(ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "the request's worker failed",
        )),
    }
}

fn text(body: Bytes, what: &str) -> Result<String, ApiError> {
    String::from_utf8(body.to_vec()).map_err(|e| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            "bad_request",
            format!(
                "{what} is not UTF-8 (byte {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

async fn status(State(s): State<Arc<Service>>) -> Result<axum::Json<Value>, ApiError> {
    Ok(axum::Json(blocking(move || s.status()).await?))
}

async fn world(State(s): State<Arc<Service>>, body: Bytes) -> Result<axum::Json<Value>, ApiError> {
    let text = text(body, "the world snapshot")?;
    let report = blocking(move || s.assess_world(&text)).await?;
    Ok(axum::Json(json!(report)))
}

/// `POST /query`: the query as the body (`application/sparql-query`), or
/// JSON `{"query", "model"}`; `?model=AGENT` queries one agent's model.
async fn query(
    State(s): State<Arc<Service>>,
    Query(params): Query<HashMap<String, String>>,
    headers: HeaderMap,
    body: Bytes,
) -> Result<Response, ApiError> {
    let body = text(body, "the query")?;
    let is_json = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json"));
    let (sparql, model) = if is_json {
        let v: Value = serde_json::from_str(&body).map_err(|e| {
            ApiError::new(
                StatusCode::BAD_REQUEST,
                "bad_request",
                format!("the JSON body: {e}"),
            )
        })?;
        let q = v.get("query").and_then(Value::as_str).ok_or_else(|| {
            ApiError::new(
                StatusCode::BAD_REQUEST,
                "bad_request",
                "the JSON body needs a \"query\" string",
            )
        })?;
        let m = v.get("model").and_then(Value::as_str).map(str::to_owned);
        (q.to_owned(), m)
    } else {
        (body, params.get("model").cloned())
    };
    let bytes = blocking(move || s.query(&sparql, model.as_deref())).await?;
    Ok((
        [(header::CONTENT_TYPE, "application/sparql-results+json")],
        bytes,
    )
        .into_response())
}

async fn sync(State(s): State<Arc<Service>>) -> Result<axum::Json<Value>, ApiError> {
    let summary = blocking(move || s.sync_now()).await?;
    Ok(axum::Json(json!(summary)))
}

fn item_path(kind: &str, id: &str) -> Result<(ItemKind, ItemId), ApiError> {
    let bad = |e: &dyn std::fmt::Display| {
        ApiError::new(StatusCode::BAD_REQUEST, "bad_request", e.to_string())
    };
    let kind: ItemKind = kind.parse().map_err(|e| bad(&e))?;
    let id = ItemId::new(id).map_err(|e| bad(&e))?;
    Ok((kind, id))
}

/// `PUT /items/{kind}/{id}`: stage an item given as N-Triples.
async fn put_item(
    State(s): State<Arc<Service>>,
    Path((kind, id)): Path<(String, String)>,
    body: Bytes,
) -> Result<StatusCode, ApiError> {
    let (kind, id) = item_path(&kind, &id)?;
    let data = body.to_vec();
    blocking(move || {
        let genid = s.genid_prefix()?;
        let graph = fleetkb_core::canonical::CanonicalGraph::parse(
            &data,
            fleetkb_core::rdf_input::RdfSyntax::NTriples,
            &genid,
        )
        .map_err(|e| ServiceError::Bad(format!("the item's N-Triples: {e}")))?;
        s.put_item(kind, &id, graph)
    })
    .await?;
    Ok(StatusCode::NO_CONTENT)
}

async fn delete_item(
    State(s): State<Arc<Service>>,
    Path((kind, id)): Path<(String, String)>,
) -> Result<StatusCode, ApiError> {
    let (kind, id) = item_path(&kind, &id)?;
    blocking(move || s.remove_item(kind, &id)).await?;
    Ok(StatusCode::NO_CONTENT)
}

/// `GET /events`: the service's events as Server-Sent Events (`kb` for a
/// subscription that fired, `sync` after each sync, `world` after each
/// snapshot), each with a JSON payload.
async fn events(State(s): State<Arc<Service>>) -> impl IntoResponse {
    let rx = s.events();
    let stream = futures_util::stream::unfold(rx, |mut rx| async move {
        loop {
            match rx.recv().await {
                Ok(e) => {
                    let data = serde_json::to_string(&e).unwrap_or_default();
                    let event = Event::default().event(e.name()).data(data);
                    return Some((Ok::<_, std::convert::Infallible>(event), rx));
                }
                // A slow reader misses events rather than slowing the KB.
                Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => continue,
                Err(tokio::sync::broadcast::error::RecvError::Closed) => return None,
            }
        }
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

/// `POST /say`: `{"speaker", "text", "lang"?, "do"?, "world"?}` (SPEC
/// section 10) → the robot's answer and what it did: `{answer, lines[],
/// asks, stated[], orders[], staged[], do[]}`; `do` holds each order for
/// the robot as a `POST /do` body; with `"do": true` they are executed
/// (in `world`, else the last snapshot) and `acted[]` holds the answers.
async fn say(State(s): State<Arc<Service>>, body: Bytes) -> Result<axum::Json<Value>, ApiError> {
    let bad = |m: String| ApiError::new(StatusCode::BAD_REQUEST, "bad_request", m);
    let v: Value = serde_json::from_slice(&body).map_err(|e| {
        bad(format!(
            "the body is not JSON {{\"speaker\", \"text\"}}: {e}"
        ))
    })?;
    let field = |k: &str| v.get(k).and_then(Value::as_str).map(str::to_owned);
    let speaker =
        field("speaker").ok_or_else(|| bad("the body has no \"speaker\" string".into()))?;
    let text = field("text").ok_or_else(|| bad("the body has no \"text\" string".into()))?;
    let lang = field("lang").unwrap_or_else(|| "en".to_owned());
    let execute = v.get("do").and_then(Value::as_bool).unwrap_or(false);
    let world = v.get("world").map(Value::to_string);
    Ok(axum::Json(
        blocking(move || {
            let mut reply = s.say(&speaker, &text, &lang)?;
            // Each order for the robot, as the body `POST /do` takes.
            let requests = s.order_requests(&reply);
            reply["do"] = json!(
                requests
                    .iter()
                    .map(
                        |r| json!({"action": r.action, "object": r.object, "location": r.location})
                    )
                    .collect::<Vec<_>>()
            );
            if execute {
                let mut acted = Vec::new();
                for r in &requests {
                    acted.push(json!(s.act(world.as_deref(), r)?));
                }
                reply["acted"] = json!(acted);
            }
            Ok(reply)
        })
        .await?,
    ))
}

/// `POST /watch`: `{"speaker", "snapshots"}`: what `speaker`, whom the
/// robot watches since they said "Watch my actions." over `POST /say`, did,
/// as an array of world snapshots each with its `time` (or one string of
/// JSON lines); answers as `POST /say` does (each action recognized, or
/// "Need to learn this one." with `asks`, the description then said over
/// `POST /say`).
async fn watch(State(s): State<Arc<Service>>, body: Bytes) -> Result<axum::Json<Value>, ApiError> {
    let bad = |m: String| ApiError::new(StatusCode::BAD_REQUEST, "bad_request", m);
    let v: Value = serde_json::from_slice(&body).map_err(|e| {
        bad(format!(
            "the body is not JSON {{\"speaker\", \"snapshots\"}}: {e}"
        ))
    })?;
    let speaker = v
        .get("speaker")
        .and_then(Value::as_str)
        .ok_or_else(|| bad("the body has no \"speaker\" string".into()))?
        .to_owned();
    let snapshots = match v.get("snapshots") {
        Some(Value::String(lines)) => lines.clone(),
        Some(Value::Array(worlds)) => worlds.iter().map(|w| format!("{w}\n")).collect::<String>(),
        _ => {
            return Err(bad(
                "the body has no \"snapshots\": an array of world snapshots, each with its \"time\", or a string of JSON lines".into(),
            ));
        }
    };
    Ok(axum::Json(
        blocking(move || s.watch(&speaker, &snapshots)).await?,
    ))
}

/// `POST /do`: `{"world"?: {...}, "verb": "pick", "object": "can-1", ...}`
/// (the request fields of `fleetkb_agent::exec::ActRequest`; without a
/// world, the last snapshot the service received); answers what was done,
/// the experiences staged and the world after it, and for a plan that
/// waits for a person `waiting` and the `run` to answer.
async fn act(State(s): State<Arc<Service>>, body: Bytes) -> Result<axum::Json<Value>, ApiError> {
    let bad = |m: String| ApiError::new(StatusCode::BAD_REQUEST, "bad_request", m);
    let mut v: Value =
        serde_json::from_slice(&body).map_err(|e| bad(format!("the body is not JSON: {e}")))?;
    let world = take_world(&mut v);
    let request: fleetkb_agent::exec::ActRequest =
        serde_json::from_value(v).map_err(|e| bad(format!("the request: {e}")))?;
    let acted = blocking(move || s.act(world.as_deref(), &request)).await?;
    Ok(axum::Json(json!(acted)))
}

/// The `"world"` member of a JSON body, as text.
fn take_world(v: &mut Value) -> Option<String> {
    v.as_object_mut()
        .and_then(|o| o.remove("world"))
        .map(|w| w.to_string())
}

/// `POST /do/{run}/done`: `{"person", "world"?, "done"?: [steps]}`: the
/// person is done with the step the run waits for; the plan goes on.
async fn done(
    State(s): State<Arc<Service>>,
    Path(run): Path<String>,
    body: Bytes,
) -> Result<axum::Json<Value>, ApiError> {
    let bad = |m: String| ApiError::new(StatusCode::BAD_REQUEST, "bad_request", m);
    let mut v: Value =
        serde_json::from_slice(&body).map_err(|e| bad(format!("the body is not JSON: {e}")))?;
    let world = take_world(&mut v);
    let person = v["person"]
        .as_str()
        .ok_or_else(|| bad("the body has no \"person\" string".into()))?
        .to_owned();
    let steps: Vec<i64> = match v.get("done") {
        None | Some(Value::Null) => Vec::new(),
        Some(d) => serde_json::from_value(d.clone())
            .map_err(|e| bad(format!("\"done\" is a list of step numbers: {e}")))?,
    };
    let acted = blocking(move || s.done(&run, &person, world.as_deref(), &steps)).await?;
    Ok(axum::Json(json!(acted)))
}
