//! `GET /fleets/{fleet}/follow`: what `hub follow` is doing with a fleet,
//! for its operators: the mode and upstream, and on a site hub its outbox
//! cursor, the patch in flight and the patches the upstream refused for
//! good ([`super::state::Refused`]), read from the site's state file.

use super::state::SiteState;
use crate::http::{ApiError, ApiResult, AppState, Need, authorize};
use axum::Router;
use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::IntoResponse;
use axum::routing::get;

/// The follow routes of the hub's router.
pub fn routes() -> Router<AppState> {
    Router::new().route("/fleets/{fleet}/follow", get(status))
}

/// Any member: `{mode: "replica", upstream}` or `{mode: "site", upstream,
/// forwarded, in_flight, merged_upstream, refused}`; 404 `not_found` for
/// a fleet this hub does not follow.
async fn status(
    State(hub): State<AppState>,
    Path(fleet): Path<String>,
    headers: HeaderMap,
) -> ApiResult {
    let (f, _) = authorize(&hub, &headers, &fleet, Need::Read)?;
    if let Some(upstream) = hub.replicas.upstream_of(&fleet) {
        let body = serde_json::json!({ "mode": "replica", "upstream": upstream });
        return Ok(axum::Json(body).into_response());
    }
    let state = tokio::task::spawn_blocking(move || SiteState::load(f.path()))
        .await
        .map_err(ApiError::internal)??;
    let Some(s) = state else {
        return Err(ApiError::not_found(format!(
            "fleet {fleet} is not followed from another hub here (no `hub follow`)"
        )));
    };
    let body = serde_json::json!({
        "mode": "site",
        "upstream": s.upstream,
        "forwarded": s.forwarded,
        "in_flight": s.in_flight.map(|f| f.id),
        "merged_upstream": s.merged_upstream,
        "refused": s.refused,
    });
    Ok(axum::Json(body).into_response())
}
