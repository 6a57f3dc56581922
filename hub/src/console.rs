//! `GET /`: a one-page SPARQL and API console for a browser, so that
//! `fleetkb demo --serve` and `fleetkb hub serve` can be explored without a
//! SPARQL client.
//!
//! The one thing to know: the page is static and holds no fleet data; it
//! calls the ordinary API from the browser with the token the person types,
//! so it grants nothing the token does not. Its Content-Security-Policy
//! lets it talk to this hub only.

use axum::http::header;
use axum::response::IntoResponse;

const PAGE: &str = include_str!("console.html");

/// The console page.
pub async fn page() -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (
                header::CONTENT_SECURITY_POLICY,
                "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'",
            ),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        ],
        PAGE,
    )
}
