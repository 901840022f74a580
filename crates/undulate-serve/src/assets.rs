//! The page, embedded in the binary: plain ES modules and CSS under `web/`, no build step, and
//! nothing loaded from elsewhere at run time (the page's Content-Security-Policy allows only this
//! server).

use axum::Router;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;

/// `web/index.html`.
pub const INDEX_HTML: &str = include_str!("../web/index.html");
/// `web/app.js`: the page's module.
pub const APP_JS: &str = include_str!("../web/app.js");
/// `web/draw.js`: the canvas drawings (worm, kymograph, traces, heat map).
pub const DRAW_JS: &str = include_str!("../web/draw.js");
/// `web/style.css`.
pub const STYLE_CSS: &str = include_str!("../web/style.css");

/// Only this server: scripts, styles, images (data: and blob: for the sweep figure and
/// downloads) and fetches.
const CSP: &str = "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; \
                   script-src 'self'; connect-src 'self'; object-src 'none'; base-uri 'none'; \
                   frame-ancestors 'none'";

fn asset(mime: &'static str, body: &'static str) -> Response {
    let mut r = ([(header::CONTENT_TYPE, mime)], body).into_response();
    let h = r.headers_mut();
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(CSP),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    r
}

/// `GET /`, `/assets/app.js`, `/assets/draw.js`, `/assets/style.css` (and an empty favicon).
pub fn routes() -> Router {
    Router::new()
        .route(
            "/",
            get(|| async { asset("text/html; charset=utf-8", INDEX_HTML) }),
        )
        .route(
            "/assets/app.js",
            get(|| async { asset("text/javascript; charset=utf-8", APP_JS) }),
        )
        .route(
            "/assets/draw.js",
            get(|| async { asset("text/javascript; charset=utf-8", DRAW_JS) }),
        )
        .route(
            "/assets/style.css",
            get(|| async { asset("text/css; charset=utf-8", STYLE_CSS) }),
        )
        .route("/favicon.ico", get(|| async { StatusCode::NO_CONTENT }))
}
