//! The server's door over a real loopback listener: `Host` (DNS rebinding), `Origin`
//! (cross-site requests), `application/json` on POSTs, the token, and a handler's panic answered
//! as a 500 while the server goes on.

use crate::support;
use crate::support::{Server, get, raw, start_guarded};
use std::net::SocketAddr;
use std::sync::atomic::Ordering;
use std::time::Duration;
use undulate_serve::guard::Guard;

/// A request with the given head lines (without the request line and `Connection`).
fn send(
    addr: SocketAddr,
    method: &str,
    path: &str,
    head: &[String],
    body: &str,
) -> support::Answer {
    let mut r = format!("{method} {path} HTTP/1.1\r\nConnection: close\r\n");
    for h in head {
        r.push_str(h);
        r.push_str("\r\n");
    }
    if method == "POST" {
        r.push_str(&format!("Content-Length: {}\r\n", body.len()));
    }
    r.push_str("\r\n");
    r.push_str(body);
    raw(addr, r.as_bytes())
}

const SMALL: &str =
    r#"{"set": {"network.pairs": 2, "simulation.t_end": 2, "simulation.samples": 50}}"#;

#[test]
fn a_host_that_is_not_this_server_is_refused_before_any_work() {
    let Server { addr, state } = start_guarded(None);
    let port = addr.port();
    for host in [
        "evil.example",
        &format!("evil.example:{port}"),
        "localhost.evil.example",
    ] {
        for (method, path) in [
            ("GET", "/"),
            ("GET", "/api/model"),
            ("POST", "/api/simulate"),
        ] {
            let a = send(
                addr,
                method,
                path,
                &[
                    format!("Host: {host}"),
                    "Content-Type: application/json".into(),
                ],
                SMALL,
            );
            assert_eq!(a.status, 403, "{method} {path} Host {host}: {}", a.text());
            assert!(a.error().contains("Host"), "{}", a.error());
        }
    }
    // No Host at all (HTTP/1.0 lets a client leave it out).
    let a = raw(addr, b"GET /api/model HTTP/1.0\r\n\r\n");
    assert_eq!(a.status, 403, "{}", a.text());
    assert_eq!(state.pool.finished.load(Ordering::Relaxed), 0);
    // The names of this machine are answered.
    for host in [
        format!("127.0.0.1:{port}"),
        format!("localhost:{port}"),
        "localhost".into(),
    ] {
        let a = send(addr, "GET", "/api/model", &[format!("Host: {host}")], "");
        assert_eq!(a.status, 200, "Host {host}: {}", a.text());
    }
    let a = send(
        addr,
        "POST",
        "/api/simulate",
        &[
            format!("Host: localhost:{port}"),
            "Content-Type: application/json".into(),
        ],
        SMALL,
    );
    assert_eq!(a.status, 200, "{}", a.text());
}

#[test]
fn cross_site_posts_are_refused_text_plain_and_foreign_origins_alike() {
    let Server { addr, state } = start_guarded(None);
    let host = format!("Host: {addr}");
    // The simple request a page of another site can send without a preflight.
    for ct in [
        "text/plain",
        "application/x-www-form-urlencoded",
        "multipart/form-data; boundary=b",
    ] {
        for path in ["/api/simulate", "/api/export/csv", "/api/sweep"] {
            let a = send(
                addr,
                "POST",
                path,
                &[host.clone(), format!("Content-Type: {ct}")],
                SMALL,
            );
            assert_eq!(a.status, 415, "{path} as {ct}: {}", a.text());
            assert!(a.error().contains("application/json"), "{}", a.error());
        }
    }
    let a = send(
        addr,
        "POST",
        "/api/simulate",
        std::slice::from_ref(&host),
        SMALL,
    );
    assert_eq!(a.status, 415, "{}", a.text());
    let json = "Content-Type: application/json".to_string();
    for origin in [
        "http://evil.example",
        "null",
        &format!("http://localhost:{}", addr.port()),
    ] {
        let a = send(
            addr,
            "POST",
            "/api/simulate",
            &[host.clone(), json.clone(), format!("Origin: {origin}")],
            SMALL,
        );
        assert_eq!(a.status, 403, "Origin {origin}: {}", a.text());
        assert!(a.error().contains("Origin"), "{}", a.error());
    }
    assert_eq!(
        state.pool.finished.load(Ordering::Relaxed),
        0,
        "no refused request ran"
    );
    // The page's own request: same origin, JSON.
    let a = send(
        addr,
        "POST",
        "/api/simulate",
        &[host.clone(), json.clone(), format!("Origin: http://{addr}")],
        SMALL,
    );
    assert_eq!(a.status, 200, "{}", a.text());
    assert_eq!(state.pool.finished.load(Ordering::Relaxed), 1);
}

#[test]
fn with_a_token_every_request_carries_it_and_the_page_gets_a_cookie() {
    let addr = start_guarded(Some("tok-3141")).addr;
    let host = format!("Host: {addr}");
    let a = get(addr, "/");
    assert_eq!(a.status, 401, "{}", a.text());
    assert!(a.error().contains("token"), "{}", a.error());
    assert_eq!(get(addr, "/api/model").status, 401);
    assert_eq!(get(addr, "/?token=tok-314").status, 403);
    assert_eq!(get(addr, "/?token=tok-31415").status, 403);
    // The URL printed at start: the page, and a cookie for the page's own requests.
    let a = get(addr, "/?token=tok-3141");
    assert_eq!(a.status, 200, "{}", a.text());
    let cookie = a.header("set-cookie").expect("a token cookie").to_string();
    assert!(
        cookie.contains("HttpOnly") && cookie.contains("SameSite=Strict"),
        "{cookie}"
    );
    let pair = cookie.split(';').next().unwrap().to_string();
    assert_eq!(pair, format!("undulate-token-{}=tok-3141", addr.port()));
    let a = send(
        addr,
        "GET",
        "/api/model",
        &[host.clone(), format!("Cookie: {pair}")],
        "",
    );
    assert_eq!(a.status, 200, "{}", a.text());
    assert!(a.header("set-cookie").is_none());
    let a = send(
        addr,
        "POST",
        "/api/simulate",
        &[
            host.clone(),
            "Content-Type: application/json".into(),
            format!("Cookie: {pair}"),
        ],
        SMALL,
    );
    assert_eq!(a.status, 200, "{}", a.text());
    for auth in ["token tok-3141", "Bearer tok-3141"] {
        let a = send(
            addr,
            "GET",
            "/api/model",
            &[host.clone(), format!("Authorization: {auth}")],
            "",
        );
        assert_eq!(a.status, 200, "{auth}: {}", a.text());
    }
    let a = send(
        addr,
        "GET",
        "/api/model",
        &[host.clone(), "Authorization: token nope".into()],
        "",
    );
    assert_eq!(a.status, 403);
    // The token does not open the door to a foreign Host.
    let a = send(
        addr,
        "GET",
        "/api/model?token=tok-3141",
        &["Host: evil.example".into()],
        "",
    );
    assert_eq!(a.status, 403);
}

#[test]
fn a_panic_in_one_request_answers_500_and_the_server_goes_on() {
    use axum::routing::get as route_get;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async move {
            let l = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
            let addr = l.local_addr().unwrap();
            tx.send(addr).unwrap();
            let g = std::sync::Arc::new(Guard::new(addr, None).unwrap());
            let app = axum::Router::new()
                .route(
                    "/boom",
                    route_get(|| async {
                        let v: Vec<u8> = Vec::new();
                        if v.is_empty() {
                            panic!("a bug in a handler");
                        }
                        "unreachable"
                    }),
                )
                .route("/ok", route_get(|| async { "ok" }))
                .layer(axum::middleware::from_fn_with_state(
                    g,
                    undulate_serve::guard::door,
                ));
            axum::serve(l, app).await.unwrap();
        });
    });
    let addr = rx.recv_timeout(Duration::from_secs(10)).unwrap();
    for _ in 0..3 {
        let a = get(addr, "/boom");
        assert_eq!(a.status, 500, "{}", a.text());
        assert!(a.error().contains("a bug in a handler"), "{}", a.error());
        let a = get(addr, "/ok");
        assert_eq!((a.status, a.text().as_str()), (200, "ok"));
    }
}
