//! `GET`/`POST /fleets/{f}/sparql`: the SPARQL 1.1 Protocol query
//! operation, for any member of the fleet.
//!
//! The result is serialized in full on the blocking thread before the
//! response starts, so that an over-limit result or a timeout is a proper
//! JSON error with its status, never a truncated 200.

use super::protocol::{self, Deadline, Params};
use super::{SparqlLimits, guard};
use crate::http::{ApiError, AppState, Need, authorize};
use axum::body::Body;
use axum::extract::{Path, RawQuery, State};
use axum::http::{HeaderMap, HeaderValue, header};
use axum::response::Response;
use fleetkb_core::ids::commit_of_iri;
use oxigraph::io::{RdfFormat, RdfSerializer};
use oxigraph::model::{GraphName, NamedNode, NamedOrBlankNode};
use oxigraph::sparql::results::{QueryResultsFormat, QueryResultsSerializer};
use oxigraph::sparql::{QueryEvaluationError, QueryResults};
use oxigraph::store::Store;
use spargebra::SparqlParser;
use std::time::Instant;

/// A query request once read from the URL and body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueryRequest {
    pub query: String,
    pub default_graphs: Vec<String>,
    pub named_graphs: Vec<String>,
    pub commit: Option<String>,
    /// The `format`/`output`/`results` values, which override `Accept`.
    pub formats: Vec<String>,
    /// Every parameter, for the per-request `timeout`.
    pub params: Params,
}

/// Parameters of the update operation: refused here, because a query that
/// silently dropped them would not be what the client meant.
const UPDATE_ONLY: [&str; 2] = ["using-graph-uri", "using-named-graph-uri"];

fn from_params(params: &Params, body_query: Option<String>) -> Result<QueryRequest, ApiError> {
    if !protocol::all(params, "update").is_empty() {
        return Err(ApiError::bad_request(
            "this is the query endpoint; send SPARQL Update to POST /fleets/{fleet}/update",
        ));
    }
    protocol::refuse_meaningful(params, &UPDATE_ONLY, "POST /fleets/{fleet}/update")?;
    // Validated before the query runs, so a bad value is a 400 up front.
    protocol::request_limit(params, std::time::Duration::MAX)?;
    let in_params = protocol::single(params, "query")?.map(str::to_owned);
    let query = match (body_query, in_params) {
        (Some(_), Some(_)) => {
            return Err(ApiError::bad_request(
                "the query is given both in the body and as a parameter; give it once",
            ));
        }
        (Some(q), None) | (None, Some(q)) => q,
        (None, None) => {
            return Err(ApiError::bad_request(
                "no query: give it as ?query=, as a form field or as an application/sparql-query body",
            ));
        }
    };
    Ok(QueryRequest {
        query,
        default_graphs: protocol::all(params, "default-graph-uri")
            .into_iter()
            .map(str::to_owned)
            .collect(),
        named_graphs: protocol::all(params, "named-graph-uri")
            .into_iter()
            .map(str::to_owned)
            .collect(),
        commit: protocol::single(params, "commit")?.map(str::to_owned),
        formats: protocol::format_overrides(params)
            .into_iter()
            .map(str::to_owned)
            .collect(),
        params: params.clone(),
    })
}

/// `GET /fleets/{f}/sparql?query=...`.
pub async fn query_get(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    authorize(&hub, &headers, &fleet, Need::Read)?;
    let params = protocol::parse_params(raw.as_deref().unwrap_or(""))?;
    let request = from_params(&params, None)?;
    answer(hub, fleet, request, headers).await
}

/// `POST /fleets/{f}/sparql` with a form or an `application/sparql-query` body.
pub async fn query_post(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    authorize(&hub, &headers, &fleet, Need::Read)?;
    let (params, body_query) = protocol::read_operation(
        raw.as_deref(),
        &headers,
        body,
        hub.max_body,
        "application/sparql-query",
        "a query",
    )
    .await?;
    let request = from_params(&params, body_query)?;
    answer(hub, fleet, request, headers).await
}

fn graph_iri(iri: &str, what: &str) -> Result<NamedNode, ApiError> {
    NamedNode::new(iri)
        .map_err(|e| ApiError::bad_request(format!("{what} <{iri}> is not an IRI: {e}")))
}

async fn answer(
    hub: AppState,
    fleet: String,
    request: QueryRequest,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let started = Instant::now();
    let f = hub
        .fleets
        .get(&fleet)
        .ok_or_else(|| ApiError::not_found(format!("no fleet {fleet:?}")))?;
    let commit = match &request.commit {
        Some(c) => {
            let id = c
                .strip_prefix('<')
                .and_then(|v| v.strip_suffix('>'))
                .unwrap_or(c);
            Some(f.known_commit(commit_of_iri(id).unwrap_or(id))?)
        }
        None => None,
    };
    let limits = hub.sparql.limits;
    let deadline = Deadline::for_request(&request.params, limits.query_timeout)?;
    let mut parser = SparqlParser::new()
        .with_base_iri(f.config.graph_base.as_str())
        .map_err(ApiError::internal)?;
    for (prefix, ns) in fleetkb_core::vocab::PREDECLARED_PREFIXES {
        parser = parser.with_prefix(prefix, ns).map_err(ApiError::internal)?;
    }
    let query = parser
        .parse_query(&request.query)
        .map_err(|e| protocol::syntax_error(&e))?;
    let mut prepared = guard::evaluator(&deadline, &limits).for_query(guard::guard_query(query));
    let defaults = request
        .default_graphs
        .iter()
        .map(|g| graph_iri(g, "default-graph-uri").map(GraphName::NamedNode))
        .collect::<Result<Vec<_>, _>>()?;
    let named = request
        .named_graphs
        .iter()
        .map(|g| graph_iri(g, "named-graph-uri").map(NamedOrBlankNode::NamedNode))
        .collect::<Result<Vec<_>, _>>()?;
    let dataset = prepared.dataset_mut();
    if !defaults.is_empty() || !named.is_empty() {
        // The protocol's dataset replaces the query's FROM / FROM NAMED.
        dataset.set_default_graph(defaults);
        dataset.set_available_named_graphs(named);
    } else if dataset.is_default_dataset() {
        dataset.set_default_graph_as_union();
    }
    let work_deadline = deadline.clone();
    let work_hub = hub.clone();
    let formats: Vec<&str> = request.formats.iter().map(String::as_str).collect();
    let (results_mime, results_format) = protocol::results_format(&headers, &formats);
    let (_, graph_format) = protocol::graph_format(&headers, &formats);
    let (body, mime) = protocol::run_limited(&deadline, move || {
        let running = &work_hub.sparql.running;
        let store = match commit {
            Some(c) => work_hub.sparql.snapshots.store_at(&f, c, &work_deadline)?,
            // The live store's inferred graph is kept by the fleet's
            // inferencer (crate::infer) and may lag main by one pass.
            None => f.store().clone(),
        };
        guard::run(running, &work_deadline, || {
            evaluate(
                &store,
                prepared,
                limits,
                &work_deadline,
                (results_mime, results_format),
                graph_format,
            )
        })
    })
    .await?;
    hub.metrics.observe_query(started.elapsed());
    let mut response = Response::new(Body::from(body));
    let h = response.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_str(mime).expect("media types are valid header values"),
    );
    h.insert(header::VARY, HeaderValue::from_static("Accept"));
    Ok(response)
}

fn eval_error(e: QueryEvaluationError, deadline: &Deadline) -> ApiError {
    match e {
        QueryEvaluationError::Cancelled => deadline.error(),
        QueryEvaluationError::Service(_)
        | QueryEvaluationError::UnsupportedService(_)
        | QueryEvaluationError::UnboundService
        | QueryEvaluationError::InvalidServiceName(_) => ApiError::bad_request(format!(
            "SERVICE is not supported: the hub does not query other endpoints ({e})"
        )),
        QueryEvaluationError::Dataset(e) => ApiError::internal(e),
        other => ApiError::bad_request(format!("the query cannot be evaluated: {other}")),
    }
}

/// Runs a query on `store` and serializes its results in the negotiated
/// format, within the limits.
fn evaluate(
    store: &Store,
    query: oxigraph::sparql::PreparedSparqlQuery,
    limits: SparqlLimits,
    deadline: &Deadline,
    results: (&'static str, QueryResultsFormat),
    graph_format: RdfFormat,
) -> Result<(Vec<u8>, &'static str), ApiError> {
    let results_iter = query
        .on_store(store)
        .execute()
        .map_err(|e| eval_error(e, deadline))?;
    let io = |e: std::io::Error| ApiError::internal(format!("serializing results: {e}"));
    match results_iter {
        QueryResults::Boolean(value) => {
            let out = QueryResultsSerializer::from_format(results.1)
                .serialize_boolean_to_writer(Vec::new(), value)
                .map_err(io)?;
            Ok((out, protocol::results_media_type(results.1)))
        }
        QueryResults::Solutions(solutions) => {
            let mut writer = QueryResultsSerializer::from_format(results.1)
                .serialize_solutions_to_writer(Vec::new(), solutions.variables().to_vec())
                .map_err(io)?;
            for (n, solution) in solutions.enumerate() {
                let solution = solution.map_err(|e| eval_error(e, deadline))?;
                if n >= limits.max_results {
                    return Err(protocol::too_many_results(limits.max_results));
                }
                if n % 1024 == 0 {
                    deadline.check()?;
                }
                writer.serialize(&solution).map_err(io)?;
            }
            Ok((
                writer.finish().map_err(io)?,
                protocol::results_media_type(results.1),
            ))
        }
        QueryResults::Graph(triples) => {
            let mut serializer = RdfSerializer::from_format(graph_format);
            if graph_format == RdfFormat::Turtle {
                serializer = with_prefixes(serializer)?;
            }
            let mut writer = serializer.for_writer(Vec::new());
            for (n, triple) in triples.enumerate() {
                let triple = triple.map_err(|e| eval_error(e, deadline))?;
                if n >= limits.max_results {
                    return Err(protocol::too_many_results(limits.max_results));
                }
                if n % 1024 == 0 {
                    deadline.check()?;
                }
                writer.serialize_triple(&triple).map_err(io)?;
            }
            Ok((
                writer.finish().map_err(io)?,
                protocol::canonical_media_type(graph_format),
            ))
        }
    }
}

/// The fleet vocabulary's prefixes (the predeclared ones), for readable
/// Turtle.
pub fn with_prefixes(mut serializer: RdfSerializer) -> Result<RdfSerializer, ApiError> {
    for (prefix, ns) in fleetkb_core::vocab::PREDECLARED_PREFIXES {
        serializer = serializer
            .with_prefix(prefix, ns)
            .map_err(ApiError::internal)?;
    }
    Ok(serializer)
}
