//! `GET`/`HEAD`/`PUT`/`POST`/`DELETE /fleets/{f}/store?graph=IRI`: the
//! SPARQL 1.1 Graph Store HTTP Protocol over item graphs (indirect graph
//! identification only).
//!
//! A graph is an item: `?graph=` must be `{graph_base}{kind}/{id}` (400
//! otherwise: no such graph can ever exist), a missing item is 404, and
//! every write is one commit through [`Fleet::edit`](crate::fleet::Fleet::edit),
//! validated like any push. `?default` is refused with `bad_request`:
//! the default graph is the union of every item, inferred and live graph,
//! a view, not something one can replace. Blank nodes in a written graph
//! are skolemized, so a read returns them as `{graph_base}.well-known/genid/`
//! IRIs. Reads: members; writes: operators. `HEAD` is `GET` without body.

use super::protocol::{self, Params};
use crate::fleet::Fleet;
use crate::http::{ApiError, AppState, Need, authorize, read_body};
use crate::writer::Expect;
use axum::body::Body;
use axum::extract::{Path, RawQuery, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use fleetkb_core::canonical::CanonicalGraph;
use fleetkb_core::ids::ItemRef;
use fleetkb_core::rdf_input::RdfSyntax;
use oxigraph::io::{RdfFormat, RdfParser, RdfSerializer};
use std::sync::Arc;

/// The item a request's `?graph=` names.
fn target(f: &Fleet, params: &Params) -> Result<ItemRef, ApiError> {
    protocol::only(params, &["graph", "default"])?;
    if !protocol::all(params, "default").is_empty() {
        return Err(ApiError::bad_request(
            "?default is refused: the hub's default graph is the union of the item, inferred and live graphs, a read-only view; read it with SPARQL and address item graphs with ?graph={graph_base}{kind}/{id}",
        ));
    }
    let graph = protocol::single(params, "graph")?.ok_or_else(|| {
        ApiError::bad_request(
            "name the graph with ?graph={graph_base}{kind}/{id}; the hub does not mint graph names for POSTed data",
        )
    })?;
    f.config.graph_base.item_of_graph(graph).map_err(|e| {
        ApiError::bad_request(format!(
            "{e}; the graph store holds the fleet's item graphs only"
        ))
    })
}

fn etag(blob: git2::Oid) -> HeaderValue {
    HeaderValue::from_str(&format!("\"{blob}\"")).expect("hex digits and quotes are a valid header")
}

/// `GET` (and `HEAD`): the item graph in the negotiated RDF syntax.
pub async fn store_get(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let (f, _) = authorize(&hub, &headers, &fleet, Need::Read)?;
    let params = protocol::parse_params(raw.as_deref().unwrap_or(""))?;
    let item = target(&f, &params)?;
    let (_, format) = protocol::graph_format(&headers, &[]);
    let (blob, body) = tokio::task::spawn_blocking(move || {
        let (blob, nt) = f.item(&item, None)?;
        Ok::<_, ApiError>((blob, serialize(&nt, format)?))
    })
    .await
    .map_err(ApiError::internal)??;
    let mut response = Response::new(Body::from(body));
    let h = response.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(protocol::canonical_media_type(format)),
    );
    h.insert(header::ETAG, etag(blob));
    h.insert(header::VARY, HeaderValue::from_static("Accept"));
    Ok(response)
}

fn serialize(nt: &[u8], format: RdfFormat) -> Result<Vec<u8>, ApiError> {
    if format == RdfFormat::NTriples {
        return Ok(nt.to_vec());
    }
    let mut serializer = RdfSerializer::from_format(format);
    if format == RdfFormat::Turtle {
        serializer = super::query::with_prefixes(serializer)?;
    }
    let mut writer = serializer.for_writer(Vec::new());
    for quad in RdfParser::from_format(RdfFormat::NTriples).for_slice(nt) {
        let quad = quad.map_err(ApiError::internal)?;
        writer.serialize_quad(&quad).map_err(ApiError::internal)?;
    }
    writer.finish().map_err(ApiError::internal)
}

/// The RDF body of a write, canonical and skolemized.
async fn read_graph(
    f: &Fleet,
    headers: &HeaderMap,
    body: Vec<u8>,
) -> Result<CanonicalGraph, ApiError> {
    let (mime, charset) = protocol::content_type(headers)
        .ok_or_else(|| ApiError::media_type(crate::http::MISSING_RDF_TYPE))?;
    protocol::require_utf8(charset.as_deref())?;
    if mime.starts_with("multipart/") {
        return Err(ApiError::media_type(
            "multipart/form-data is not supported; send the graph as the body with its RDF media type",
        ));
    }
    crate::http::parse_rdf_blocking(mime, body, f.config.graph_base.genid_prefix(), f.limits).await
}

/// Replaces (`merge` false) or extends (`merge` true) an item as one commit.
async fn write(
    hub: AppState,
    fleet: String,
    raw: Option<String>,
    headers: HeaderMap,
    body: Body,
    merge: bool,
) -> Result<Response, ApiError> {
    let (f, caller) = authorize(&hub, &headers, &fleet, Need::Operate)?;
    let params = protocol::parse_params(raw.as_deref().unwrap_or(""))?;
    let item = target(&f, &params)?;
    let bytes = read_body(&headers, body, hub.max_body).await?;
    let mut graph = read_graph(&f, &headers, bytes)
        .await
        .map_err(|e| e.for_item(&item.to_string()))?;
    let existing = f.index().item_at_head(&item);
    let mut expect = Vec::new();
    if merge && let Some(blob) = existing {
        let (f2, item2) = (Arc::clone(&f), item.clone());
        let genid = f.config.graph_base.genid_prefix();
        // Reading the item and re-canonicalizing the union are blocking
        // work: off the async workers, like the parse above.
        graph = tokio::task::spawn_blocking(move || {
            let (_, nt) = f2.item(&item2, None).map_err(ApiError::from)?;
            // Stored bytes: the limits applied when they came in (and
            // the union is checked again by `edit`).
            let old = CanonicalGraph::parse_with(
                &nt,
                RdfSyntax::NTriples,
                &genid,
                &fleetkb_core::limits::InputLimits::UNLIMITED,
            )
            .map_err(ApiError::internal)?;
            let mut triples = old.triples();
            triples.extend(graph.triples());
            Ok::<_, ApiError>(CanonicalGraph::from_triples(triples, &genid))
        })
        .await
        .map_err(ApiError::internal)??;
        // The merge read this version; a concurrent change must not be lost.
        expect.push((item.clone(), Expect::Blob(blob)));
    }
    let verb = if merge { "POST" } else { "PUT" };
    let content = if graph.is_empty() { None } else { Some(graph) };
    if content.is_none() && existing.is_none() {
        // An empty graph is no item; there is nothing to remove.
        return Ok(StatusCode::NO_CONTENT.into_response());
    }
    let outcome = f
        .edit(
            &caller,
            vec![(item.clone(), content)],
            expect,
            format!("graph store {verb} {item}"),
        )
        .await?;
    let status = if existing.is_none() {
        StatusCode::CREATED
    } else {
        StatusCode::OK
    };
    let mut response = (status, axum::Json(&outcome)).into_response();
    if let Some(b) = f.index().item_at_head(&item) {
        response.headers_mut().insert(header::ETAG, etag(b));
    }
    Ok(response)
}

/// `PUT`: replace the item graph (201 when it is new).
pub async fn store_put(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    write(hub, fleet, raw, headers, body, false).await
}

/// `POST`: add the body's triples to the item graph (201 when it is new).
pub async fn store_post(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    write(hub, fleet, raw, headers, body, true).await
}

/// `DELETE`: remove the item (404 when there is none).
pub async fn store_delete(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    RawQuery(raw): RawQuery,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let (f, caller) = authorize(&hub, &headers, &fleet, Need::Operate)?;
    let params = protocol::parse_params(raw.as_deref().unwrap_or(""))?;
    let item = target(&f, &params)?;
    let outcome = f
        .edit(
            &caller,
            vec![(item.clone(), None)],
            vec![(item.clone(), Expect::Exists)],
            format!("graph store DELETE {item}"),
        )
        .await?;
    Ok(axum::Json(outcome).into_response())
}
