//! `GET /`, `/console.js` and `/console.css`: the operator's console, a
//! browser page over the ordinary API (fleet overview, items, conflicts
//! with a three-way view and resolve buttons, history, plans, scenes,
//! experience rates, SPARQL, live activity).
//!
//! The one thing to know: the page is static and holds no fleet data; its
//! script calls the API from the browser with the token the person types
//! (kept in the tab's `sessionStorage` only), so it grants nothing the token
//! does not. The three files are compiled in (no build step); the
//! Content-Security-Policy lets the page load only them and talk to this
//! hub only, with no inline script.

use axum::http::header;
use axum::response::IntoResponse;

const PAGE: &str = include_str!("console/index.html");
const SCRIPT: &str = include_str!("console/console.js");
const STYLE: &str = include_str!("console/console.css");

const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

fn asset(content_type: &'static str, body: &'static str) -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CONTENT_SECURITY_POLICY, CSP),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
}

/// The console page.
pub async fn page() -> impl IntoResponse {
    asset("text/html; charset=utf-8", PAGE)
}

/// The console's script.
pub async fn script() -> impl IntoResponse {
    asset("text/javascript; charset=utf-8", SCRIPT)
}

/// The console's style sheet.
pub async fn style() -> impl IntoResponse {
    asset("text/css; charset=utf-8", STYLE)
}
