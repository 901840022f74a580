//! `undulate serve` beyond loopback: a warning on standard error, a token drawn at random and
//! printed in the URL, and every request without it refused; an unusable `--token` refused.

use crate::support::undulate;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::Stdio;

fn get(port: &str, path: &str, host: &str) -> String {
    let mut s = TcpStream::connect(format!("127.0.0.1:{port}")).unwrap();
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    text
}

#[test]
fn every_interface_needs_the_printed_token_and_says_so() {
    let mut child = undulate()
        .args(["serve", "--host", "0.0.0.0", "--port", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let url = line.trim().strip_prefix("serving ").unwrap().to_string();
    let (base, token) = url.split_once("/?token=").expect("a token in the URL");
    assert_eq!(token.len(), 48, "{url}");
    assert!(token.bytes().all(|b| b.is_ascii_hexdigit()), "{url}");
    let port = base.rsplit(':').next().unwrap().to_string();
    let anyone = "worm-lab.example";
    assert!(get(&port, "/api/model", anyone).starts_with("HTTP/1.1 401"));
    assert!(get(&port, "/api/model?token=wrong", anyone).starts_with("HTTP/1.1 403"));
    let ok = get(&port, &format!("/api/model?token={token}"), anyone);
    assert!(ok.starts_with("HTTP/1.1 200"), "{ok:.300}");
    let _ = child.kill();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning:") && err.contains("no authentication"),
        "{err}"
    );

    // An unusable token is refused with one line.
    let o = undulate()
        .args(["serve", "--port", "0", "--token", "has space"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--token") && err.lines().count() == 1, "{err}");
}
