//! A server in this process on a free loopback port, and a minimal HTTP/1.1 client (one request
//! per connection), so that the tests talk to the real listener as a browser would.

#![allow(dead_code, reason = "each test module uses a part of it")]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::process::Command;
use std::sync::Arc;
use std::time::Duration;
use undulate_serve::guard::Guard;
use undulate_serve::{AppState, BaseModel, Limits};

/// A running server.
pub struct Server {
    pub addr: SocketAddr,
    pub state: Arc<AppState>,
}

impl Server {
    /// Waits until some page has a request in flight (its ticket taken: waiting or running),
    /// so that the next request of that page finds it there however fast this machine is.
    pub fn wait_for_a_request_in_flight(&self) {
        let since = std::time::Instant::now();
        while self.state.pool.sessions_in_flight() == 0 {
            assert!(
                since.elapsed() < Duration::from_secs(60),
                "no request came in flight within 60 s"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// Starts a server on 127.0.0.1:0 with `workers` solves at a time, in a thread of its own.
pub fn start(workers: usize, limits: Limits) -> Server {
    launch(workers, limits, None)
}

/// Starts a server on 127.0.0.1:0 (one solve at a time) behind the guard of its address with
/// `token`.
pub fn start_guarded(token: Option<&str>) -> Server {
    launch(1, Limits::default(), Some(token.map(str::to_string)))
}

/// The server of [`start`], or with `guard` (its token) that of [`start_guarded`].
fn launch(workers: usize, limits: Limits, guard: Option<Option<String>>) -> Server {
    let state = AppState::new(BaseModel::default_model(), limits, workers);
    let s = state.clone();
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
            match guard {
                None => undulate_serve::serve(l, s).await.unwrap(),
                Some(token) => {
                    let g = Guard::new(addr, token).unwrap();
                    undulate_serve::serve_guarded(l, s, g).await.unwrap();
                }
            }
        });
    });
    let addr = rx.recv_timeout(Duration::from_secs(10)).unwrap();
    Server { addr, state }
}

/// Whether this is the child process in which [`alone`] runs a test.
const ALONE: &str = "UNDULATE_SERVE_TEST_ALONE";

/// For a test that measures its own process (its resident memory): true in a child process of
/// this test binary that runs only the test `name` (its path here, `module::test`), where the
/// caller goes on with the test; false in the parent, after that child has passed.
pub fn alone(name: &str) -> bool {
    if std::env::var_os(ALONE).is_some() {
        return true;
    }
    let out = Command::new(std::env::current_exe().unwrap())
        .args([name, "--exact", "--test-threads=1", "--nocapture"])
        .env(ALONE, "1")
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "{name}, alone in its process:\n{text}"
    );
    assert!(
        text.contains("1 passed"),
        "{name} did not run alone:\n{text}"
    );
    eprint!("{text}");
    false
}

/// `a` and `b` are the same JSON up to the last bits of floats (serde_json's parser, unlike its
/// writer, is not exact to the bit; a browser's is).
pub fn same_json(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
    use serde_json::Value as J;
    match (a, b) {
        (J::Number(x), J::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-12 * x.abs().max(y.abs()),
                "{at}: {x} != {y}"
            );
        }
        (J::Array(x), J::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}: lengths");
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                same_json(p, q, &format!("{at}.{i}"));
            }
        }
        (J::Object(x), J::Object(y)) => {
            let kx: Vec<&String> = x.keys().collect();
            let ky: Vec<&String> = y.keys().collect();
            assert_eq!(kx, ky, "{at}: keys");
            for (k, p) in x {
                same_json(p, &y[k], &format!("{at}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

/// An answer.
#[derive(Debug)]
pub struct Answer {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Answer {
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", self.text()))
    }

    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    /// The `error` of a JSON error body.
    pub fn error(&self) -> String {
        self.json()["error"]
            .as_str()
            .unwrap_or_else(|| panic!("no error field: {}", self.text()))
            .to_string()
    }
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(eol) = b.windows(2).position(|w| w == b"\r\n") {
        let size = usize::from_str_radix(
            std::str::from_utf8(&b[..eol])
                .unwrap()
                .split(';')
                .next()
                .unwrap()
                .trim(),
            16,
        )
        .unwrap();
        if size == 0 {
            break;
        }
        out.extend_from_slice(&b[eol + 2..eol + 2 + size]);
        b = &b[eol + 2 + size + 2..];
    }
    out
}

/// Sends raw request bytes (from a thread of their own, so that a server that answers before
/// reading them all is heard) and reads the whole answer. A connection reset before any answer
/// reads as status 0.
pub fn raw(addr: SocketAddr, request: &[u8]) -> Answer {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    let mut w = s.try_clone().unwrap();
    let bytes = request.to_vec();
    let writer = std::thread::spawn(move || {
        let _ = w.write_all(&bytes);
    });
    let mut buf = Vec::new();
    let _ = s.read_to_end(&mut buf);
    drop(s);
    let _ = writer.join();
    if buf.is_empty() {
        return Answer {
            status: 0,
            headers: Vec::new(),
            body: Vec::new(),
        };
    }
    let head_end = buf
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no answer head: {:?}", String::from_utf8_lossy(&buf)));
    let head = String::from_utf8_lossy(&buf[..head_end]).into_owned();
    let mut lines = head.lines();
    let status: u16 = lines
        .next()
        .unwrap()
        .split_whitespace()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect();
    let mut body = buf[head_end + 4..].to_vec();
    if headers
        .iter()
        .any(|(k, v)| k.eq_ignore_ascii_case("transfer-encoding") && v.contains("chunked"))
    {
        body = dechunk(&body);
    }
    Answer {
        status,
        headers,
        body,
    }
}

/// A request with a body (JSON unless `body` is empty).
pub fn request(addr: SocketAddr, method: &str, path: &str, body: &str) -> Answer {
    let req = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    raw(addr, req.as_bytes())
}

pub fn get(addr: SocketAddr, path: &str) -> Answer {
    request(addr, "GET", path, "")
}

pub fn post(addr: SocketAddr, path: &str, body: &serde_json::Value) -> Answer {
    request(addr, "POST", path, &body.to_string())
}

/// This process's resident memory in kB (Linux), if it can be read.
pub fn rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// The server-sent events of an answer: `(event, data as JSON)`.
pub fn events(a: &Answer) -> Vec<(String, serde_json::Value)> {
    let text = a.text();
    let mut out = Vec::new();
    for block in text.split("\n\n") {
        let mut name = "message".to_string();
        let mut data = String::new();
        for line in block.lines() {
            if let Some(n) = line.strip_prefix("event:") {
                name = n.trim().to_string();
            } else if let Some(d) = line.strip_prefix("data:") {
                data.push_str(d.trim());
            }
        }
        if !data.is_empty() {
            out.push((name, serde_json::from_str(&data).unwrap()));
        }
    }
    out
}
