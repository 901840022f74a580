//! The server's door: what a request must show before any handler sees it, and a panic in one
//! request answered as a 500 instead of ending the connection.
//!
//! The checks are those of Jupyter and other local servers:
//!
//! - `Host` (DNS rebinding: a web page whose name resolves to 127.0.0.1 reaches the server with
//!   its own name in `Host`): on a loopback or specific address, `Host` must name `localhost`, a
//!   loopback address or the address served (any port, for forwarded ports); on every interface
//!   (`0.0.0.0`, `::`) any name is accepted, and the token is the protection.
//! - `Origin` (cross-site requests from a browser): when present it must be the server's own,
//!   `http://` and the request's `Host`.
//! - `Content-Type` of every request with a body method (`POST`, ...): `application/json`, so that a
//!   cross-site form or a `text/plain` "simple request" (which needs no CORS preflight) is refused.
//! - The token, when the server has one (always beyond loopback: [`Guard::new`]): every request
//!   carries it as `?token=` (the URL printed at start), `Authorization: token T` or
//!   `Authorization: Bearer T`, or the cookie this server sets when a request brings a valid
//!   `?token=` (`HttpOnly`, `SameSite=Strict`), which is how the page's own requests carry it.
//!
//! A refusal answers `{"error": "<one line>"}`: 403 for `Host`, `Origin` and a wrong token, 401
//! for a missing token, 415 for the content type.

use crate::error::ApiError;
use axum::extract::Request;
use axum::http::{HeaderMap, HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use futures_util::FutureExt as _;
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;

/// What a request must show, for one listening address.
#[derive(Debug, Clone)]
pub struct Guard {
    /// The address served.
    addr: SocketAddr,
    /// The token every request must carry, if any.
    token: Option<String>,
}

/// Why a token given to the server cannot be used.
#[derive(Debug, thiserror::Error)]
#[error(
    "--token: {0:?} is not a usable token (1 to 256 letters, digits, '-', '_', '.' or '~', so that it fits a URL and a cookie as it is)"
)]
pub struct BadToken(pub String);

impl Guard {
    /// The guard of a server listening on `addr`. `token`: the one requests must carry; beyond
    /// loopback (any address but `127.0.0.0/8` and `::1`) a token is required, and one is drawn
    /// from the system's random source when none is given.
    pub fn new(addr: SocketAddr, token: Option<String>) -> Result<Guard, BadToken> {
        if let Some(t) = &token
            && !token_is_usable(t)
        {
            return Err(BadToken(t.clone()));
        }
        let token = match token {
            Some(t) => Some(t),
            None if !addr.ip().is_loopback() => Some(random_token()),
            None => None,
        };
        Ok(Guard { addr, token })
    }

    /// The token requests must carry, if any.
    pub fn token(&self) -> Option<&str> {
        self.token.as_deref()
    }

    /// Whether the server listens beyond this machine.
    pub fn beyond_loopback(&self) -> bool {
        !self.addr.ip().is_loopback()
    }

    /// The URL to open: `http://HOST:PORT/` (HOST the address served), with `?token=` when there
    /// is a token.
    pub fn url(&self) -> String {
        let ip = self.addr.ip();
        let host = if ip.is_ipv6() {
            format!("[{ip}]")
        } else {
            ip.to_string()
        };
        match &self.token {
            Some(t) => format!("http://{host}:{}/?token={t}", self.addr.port()),
            None => format!("http://{host}:{}/", self.addr.port()),
        }
    }

    /// The name of this server's token cookie (one per port, so that two servers on one machine
    /// keep theirs apart).
    fn cookie_name(&self) -> String {
        format!("undulate-token-{}", self.addr.port())
    }

    /// Checks a request; `Ok(true)` when it brought a valid `?token=`, whose cookie the answer
    /// then sets.
    pub fn check(
        &self,
        method: &Method,
        uri: &axum::http::Uri,
        headers: &HeaderMap,
    ) -> Result<bool, ApiError> {
        let host = one_header(headers, header::HOST)
            .ok_or_else(|| forbidden("the request has no (or more than one) Host header".into()))?;
        if !self.host_allowed(host) {
            return Err(forbidden(format!(
                "Host {host:?} is not this server's address (a page of another site, through DNS rebinding?); open {}",
                self.url_without_token()
            )));
        }
        if let Some(origin) = headers.get(header::ORIGIN) {
            let same = origin
                .to_str()
                .ok()
                .and_then(|o| o.strip_prefix("http://"))
                .is_some_and(|o| o.eq_ignore_ascii_case(host));
            if !same {
                return Err(forbidden(format!(
                    "Origin {:?} is not this server's (http://{host}): cross-site requests are refused",
                    String::from_utf8_lossy(origin.as_bytes())
                )));
            }
        }
        let mut set_cookie = false;
        if let Some(token) = &self.token {
            let from_query = query_token(uri);
            let given = from_query
                .clone()
                .or_else(|| authorization_token(headers))
                .or_else(|| cookie_token(headers, &self.cookie_name()));
            match given {
                None => {
                    return Err(ApiError {
                        status: StatusCode::UNAUTHORIZED,
                        message: "this server requires its token: open the URL it printed at start (?token=...), or send Authorization: token ...".into(),
                    });
                }
                Some(g) if !same_secret(&g, token) => {
                    return Err(forbidden("the token is wrong".into()));
                }
                Some(_) => set_cookie = from_query.is_some(),
            }
        }
        if !matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS) {
            let ct = headers
                .get(header::CONTENT_TYPE)
                .and_then(|v| v.to_str().ok())
                .unwrap_or("");
            let media = ct.split(';').next().unwrap_or("").trim();
            if !media.eq_ignore_ascii_case("application/json") {
                return Err(ApiError {
                    status: StatusCode::UNSUPPORTED_MEDIA_TYPE,
                    message: format!(
                        "{method} requests must be Content-Type: application/json, not {ct:?}"
                    ),
                });
            }
        }
        Ok(set_cookie)
    }

    fn url_without_token(&self) -> String {
        let u = self.url();
        u.split_once('?').map_or(u.clone(), |(a, _)| a.to_string())
    }

    /// Whether `host` (a `Host` header: a name or address, with or without a port) may be
    /// answered.
    fn host_allowed(&self, host: &str) -> bool {
        if self.addr.ip().is_unspecified() {
            return !host.is_empty();
        }
        let name = host_name(host);
        if name.eq_ignore_ascii_case("localhost") {
            return true;
        }
        match name.parse::<IpAddr>() {
            Ok(ip) => ip.is_loopback() || ip == self.addr.ip(),
            Err(_) => false,
        }
    }

    fn set_cookie(&self, r: &mut Response) {
        let Some(t) = &self.token else {
            return;
        };
        let c = format!(
            "{}={t}; Path=/; HttpOnly; SameSite=Strict",
            self.cookie_name()
        );
        if let Ok(v) = HeaderValue::from_str(&c) {
            r.headers_mut().append(header::SET_COOKIE, v);
        }
    }
}

fn forbidden(message: String) -> ApiError {
    ApiError {
        status: StatusCode::FORBIDDEN,
        message,
    }
}

/// The one value of header `name`, as text.
fn one_header(headers: &HeaderMap, name: header::HeaderName) -> Option<&str> {
    let mut all = headers.get_all(name).iter();
    let first = all.next()?;
    if all.next().is_some() {
        return None;
    }
    first.to_str().ok().map(str::trim)
}

/// The name or address of a `Host` header, without its port (`[::1]:8000` -> `::1`).
fn host_name(host: &str) -> &str {
    if let Some(rest) = host.strip_prefix('[') {
        return rest.split_once(']').map_or(rest, |(a, _)| a);
    }
    match host.rsplit_once(':') {
        Some((name, port)) if port.bytes().all(|b| b.is_ascii_digit()) => name,
        _ => host,
    }
}

fn token_is_usable(t: &str) -> bool {
    (1..=256).contains(&t.len())
        && t.bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.' | b'~'))
}

/// 24 random bytes from the operating system, as 48 hex digits.
fn random_token() -> String {
    let mut b = [0u8; 24];
    getrandom::fill(&mut b).expect("the system's random source");
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Compares without stopping at the first difference, so that the time taken does not tell how
/// much of a guess was right.
fn same_secret(a: &str, b: &str) -> bool {
    a.len() == b.len()
        && a.bytes()
            .zip(b.bytes())
            .fold(0u8, |acc, (x, y)| acc | (x ^ y))
            == 0
}

fn query_token(uri: &axum::http::Uri) -> Option<String> {
    uri.query()?
        .split('&')
        .find_map(|kv| kv.strip_prefix("token="))
        .map(str::to_string)
}

fn authorization_token(headers: &HeaderMap) -> Option<String> {
    let v = headers.get(header::AUTHORIZATION)?.to_str().ok()?.trim();
    let (scheme, t) = v.split_once(' ')?;
    (scheme.eq_ignore_ascii_case("token") || scheme.eq_ignore_ascii_case("bearer"))
        .then(|| t.trim().to_string())
}

fn cookie_token(headers: &HeaderMap, name: &str) -> Option<String> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .find_map(|c| {
            let (k, v) = c.trim().split_once('=')?;
            (k == name).then(|| v.to_string())
        })
}

/// The middleware: the checks of [`Guard::check`], then the handler, whose panic (a bug, or a
/// library's assertion on some input) answers 500 with its message and leaves the server and
/// every other request running.
pub async fn door(
    axum::extract::State(guard): axum::extract::State<Arc<Guard>>,
    req: Request,
    next: Next,
) -> Response {
    let set_cookie = match guard.check(req.method(), req.uri(), req.headers()) {
        Ok(s) => s,
        Err(e) => return e.into_response(),
    };
    let mut r = match std::panic::AssertUnwindSafe(next.run(req))
        .catch_unwind()
        .await
    {
        Ok(r) => r,
        Err(payload) => ApiError::internal(&format!(
            "the request failed on a bug (a panic: {}); the server goes on",
            panic_message(&*payload)
        ))
        .into_response(),
    };
    if set_cookie {
        guard.set_cookie(&mut r);
    }
    r
}

/// A panic's message, when it has one.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "no message".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn headers(pairs: &[(&str, &str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (k, v) in pairs {
            h.append(
                header::HeaderName::from_bytes(k.as_bytes()).unwrap(),
                HeaderValue::from_str(v).unwrap(),
            );
        }
        h
    }

    fn check(g: &Guard, method: Method, uri: &str, h: &[(&str, &str)]) -> Result<bool, u16> {
        g.check(&method, &uri.parse().unwrap(), &headers(h))
            .map_err(|e| e.status.as_u16())
    }

    #[test]
    fn hosts_of_a_loopback_server() {
        let g = Guard::new("127.0.0.1:8000".parse().unwrap(), None).unwrap();
        assert!(g.token().is_none());
        for ok in [
            "127.0.0.1:8000",
            "localhost:8000",
            "LOCALHOST",
            "[::1]:9",
            "127.0.0.2",
        ] {
            assert_eq!(
                check(&g, Method::GET, "/", &[("host", ok)]),
                Ok(false),
                "{ok}"
            );
        }
        for bad in [
            "evil.example",
            "evil.example:8000",
            "localhost.evil.example",
            "10.0.0.1:8000",
            "",
        ] {
            assert_eq!(
                check(&g, Method::GET, "/", &[("host", bad)]),
                Err(403),
                "{bad}"
            );
        }
        assert_eq!(check(&g, Method::GET, "/", &[]), Err(403));
        assert_eq!(
            check(
                &g,
                Method::GET,
                "/",
                &[("host", "localhost"), ("host", "evil.example")]
            ),
            Err(403)
        );
    }

    #[test]
    fn a_specific_address_answers_its_own_name_and_requires_a_token() {
        let g = Guard::new("192.168.1.5:8000".parse().unwrap(), None).unwrap();
        let t = g.token().unwrap().to_string();
        assert_eq!(t.len(), 48);
        let q = format!("/?token={t}");
        assert_eq!(
            check(&g, Method::GET, &q, &[("host", "192.168.1.5:8000")]),
            Ok(true)
        );
        assert_eq!(
            check(&g, Method::GET, &q, &[("host", "evil.example")]),
            Err(403)
        );
        assert_eq!(
            check(&g, Method::GET, "/", &[("host", "192.168.1.5")]),
            Err(401)
        );
        // Two servers draw different tokens.
        let g2 = Guard::new("192.168.1.5:8000".parse().unwrap(), None).unwrap();
        assert_ne!(g2.token(), g.token());
        assert!(g.url().ends_with(&q), "{}", g.url());
    }

    #[test]
    fn tokens_by_query_header_or_cookie_and_wrong_ones() {
        let g = Guard::new("0.0.0.0:8123".parse().unwrap(), Some("s3cret".into())).unwrap();
        assert!(g.beyond_loopback());
        assert_eq!(g.url(), "http://0.0.0.0:8123/?token=s3cret");
        let h = ("host", "worm.lab:8123");
        assert_eq!(check(&g, Method::GET, "/", &[h]), Err(401));
        assert_eq!(check(&g, Method::GET, "/?token=s3cret", &[h]), Ok(true));
        assert_eq!(check(&g, Method::GET, "/?a=1&token=s3cret", &[h]), Ok(true));
        assert_eq!(check(&g, Method::GET, "/?token=s3cre", &[h]), Err(403));
        assert_eq!(check(&g, Method::GET, "/?token=s3cretX", &[h]), Err(403));
        assert_eq!(
            check(
                &g,
                Method::GET,
                "/api/model",
                &[h, ("authorization", "token s3cret")]
            ),
            Ok(false)
        );
        assert_eq!(
            check(
                &g,
                Method::GET,
                "/api/model",
                &[h, ("authorization", "Bearer s3cret")]
            ),
            Ok(false)
        );
        assert_eq!(
            check(
                &g,
                Method::GET,
                "/",
                &[h, ("cookie", "a=b; undulate-token-8123=s3cret")]
            ),
            Ok(false)
        );
        // Another port's cookie is not this server's.
        assert_eq!(
            check(
                &g,
                Method::GET,
                "/",
                &[h, ("cookie", "undulate-token-8000=s3cret")]
            ),
            Err(401)
        );
        // A loopback server with --token requires it too.
        let l = Guard::new("127.0.0.1:1".parse().unwrap(), Some("abc".into())).unwrap();
        assert_eq!(
            check(&l, Method::GET, "/", &[("host", "localhost")]),
            Err(401)
        );
        for bad in ["", "a b", "x\ny", "tok;en", "é", &"a".repeat(257)] {
            assert!(
                Guard::new("127.0.0.1:1".parse().unwrap(), Some(bad.into())).is_err(),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn foreign_origins_and_bodies_that_are_not_json() {
        let g = Guard::new("127.0.0.1:8000".parse().unwrap(), None).unwrap();
        let h = ("host", "127.0.0.1:8000");
        let json = ("content-type", "application/json");
        assert_eq!(
            check(&g, Method::POST, "/api/simulate", &[h, json]),
            Ok(false)
        );
        assert_eq!(
            check(
                &g,
                Method::POST,
                "/api/simulate",
                &[h, ("content-type", "Application/JSON; charset=utf-8")]
            ),
            Ok(false)
        );
        for ct in [
            "text/plain",
            "application/x-www-form-urlencoded",
            "multipart/form-data; boundary=x",
            "application/jsonp",
        ] {
            assert_eq!(
                check(
                    &g,
                    Method::POST,
                    "/api/simulate",
                    &[h, ("content-type", ct)]
                ),
                Err(415),
                "{ct}"
            );
        }
        assert_eq!(check(&g, Method::POST, "/api/simulate", &[h]), Err(415));
        assert_eq!(
            check(
                &g,
                Method::POST,
                "/api/simulate",
                &[h, json, ("origin", "http://127.0.0.1:8000")]
            ),
            Ok(false)
        );
        for o in [
            "http://evil.example",
            "null",
            "https://127.0.0.1:8000",
            "http://127.0.0.1:8001",
            "http://localhost:8000",
        ] {
            assert_eq!(
                check(&g, Method::POST, "/api/simulate", &[h, json, ("origin", o)]),
                Err(403),
                "{o}"
            );
        }
    }

    #[test]
    fn host_names_without_ports() {
        assert_eq!(host_name("localhost:8000"), "localhost");
        assert_eq!(host_name("[::1]:8000"), "::1");
        assert_eq!(host_name("[::1]"), "::1");
        assert_eq!(host_name("example"), "example");
    }
}
