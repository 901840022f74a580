//! The JSON API over a real loopback listener: answers, status codes, error bodies (the command
//! line's messages), limits checked before any work, cancellation, and the page's assets.

use crate::support::{events, get, post, raw, request, same_json, start};
use serde_json::json;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use undulate_core::Model;
use undulate_serve::Limits;

/// The CLI's message for `--set` arguments on the default model.
fn cli_error(sets: &[&str]) -> String {
    Model::from_toml_str("", "<default model>", sets)
        .unwrap_err()
        .to_string()
}

#[test]
fn the_model_route_gives_the_resolved_model_the_keys_and_the_limits() {
    let s = start(2, Limits::default());
    let a = get(s.addr, "/api/model");
    assert_eq!(a.status, 200);
    let j = a.json();
    assert_eq!(j["source"], "<default model>");
    assert_eq!(j["model"]["coupling"]["gap"], 0.05);
    assert_eq!(j["toml"].as_str().unwrap(), Model::paper().to_toml());
    let keys: Vec<&str> = j["keys"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k["key"].as_str().unwrap())
        .collect();
    assert!(keys.contains(&"coupling.gap"));
    assert_eq!(j["controls"].as_array().unwrap().len(), 12);
    assert_eq!(j["limits"]["max_pairs"], 48);
}

#[test]
fn simulate_answers_the_analyze_json_and_the_frames() {
    let s = start(2, Limits::default());
    let a = post(
        s.addr,
        "/api/simulate",
        &json!({"set": {"coupling.gap": 0.07}, "lyapunov_time": 0}),
    );
    assert_eq!(a.status, 200, "{}", a.text());
    let j = a.json();
    let m = &j["metrics"];
    // The analyze --json dict, field for field.
    let mut model = Model::paper();
    model.coupling.gap = 0.07;
    let run = undulate_body::simulate(&model).unwrap();
    let sets = vec!["coupling.gap=0.07".to_string()];
    let prov = undulate_core::output::Provenance::new(&model, "<default model>", &sets);
    let opts = undulate_analysis::report::ReportOptions {
        lyapunov_time: 0.0,
        ..Default::default()
    };
    let want = serde_json::to_value(
        undulate_analysis::report::analyze(&model, prov, &run, &opts).unwrap(),
    )
    .unwrap();
    same_json(m, &want, "metrics");
    assert_eq!(m["all_locked"], true);
    let d = &j["drawing"];
    assert_eq!(d["t"].as_array().unwrap().len(), 401);
    assert_eq!(d["outlines"].as_array().unwrap().len(), 401);
    assert_eq!(d["ventral"]["names"][0], "V0");
    assert_eq!(j["overrides"][0], "coupling.gap=0.07");
    assert_eq!(j["model"]["coupling"]["gap"], 0.07);
}

#[test]
fn a_streamed_simulate_sends_the_drawing_then_the_metrics() {
    let s = start(2, Limits::default());
    let a = post(
        s.addr,
        "/api/simulate",
        &json!({"set": {"coupling.gap": 0.07}, "lyapunov_time": 0, "stream": true}),
    );
    assert_eq!(a.status, 200, "{}", a.text());
    assert_eq!(a.header("content-type"), Some("application/x-ndjson"));
    let lines: Vec<serde_json::Value> = a
        .text()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // The solve's progress (this short one reports at least its end), then the two parts.
    let n = lines.len();
    assert!(n >= 3, "{lines:?}");
    assert!(
        lines[..n - 2].iter().all(|l| l["part"] == "progress"),
        "{lines:?}"
    );
    assert_eq!(lines[n - 3]["done"], lines[n - 3]["total"], "{lines:?}");
    let (drawing, metrics) = (&lines[n - 2], &lines[n - 1]);
    assert_eq!(drawing["part"], "drawing");
    assert_eq!(drawing["drawing"]["t"].as_array().unwrap().len(), 401);
    assert!(drawing.get("metrics").is_none());
    assert_eq!(metrics["part"], "metrics");
    assert_eq!(metrics["metrics"]["all_locked"], true);
    // A bad value is still refused before any work, with its status.
    let a = post(
        s.addr,
        "/api/simulate",
        &json!({"set": {"muscles.sigma": -1}, "stream": true}),
    );
    assert_eq!(a.status, 422);
    assert_eq!(a.error(), cli_error(&["muscles.sigma=-1"]));
}

#[test]
fn the_paper_gap_does_not_lock_and_a_larger_one_does() {
    let s = start(2, Limits::default());
    let locked = |gap: f64| {
        let a = post(
            s.addr,
            "/api/simulate",
            &json!({"set": {"coupling.gap": gap}, "lyapunov_time": 0}),
        );
        assert_eq!(a.status, 200, "{}", a.text());
        a.json()["metrics"]["all_locked"].as_bool().unwrap()
    };
    assert!(!locked(0.05));
    assert!(locked(0.07));
}

#[test]
fn bad_values_answer_422_with_the_clis_message() {
    let s = start(2, Limits::default());
    let a = post(
        s.addr,
        "/api/simulate",
        &json!({"set": {"muscles.sigma": -1}}),
    );
    assert_eq!(a.status, 422);
    assert_eq!(a.error(), cli_error(&["muscles.sigma=-1"]));
    assert!(a.error().contains("muscles.sigma"), "{}", a.error());

    let a = post(
        s.addr,
        "/api/simulate",
        &json!({"set": {"coupling.gpa": 0.1}}),
    );
    assert_eq!(a.status, 422);
    assert_eq!(a.error(), cli_error(&["coupling.gpa=0.1"]));
    assert!(a.error().contains("did you mean `coupling.gap`"));

    let a = post(
        s.addr,
        "/api/simulate",
        &json!({"toml": "[coupling]\ngap = 0.06\nwhat = 1\n"}),
    );
    assert_eq!(a.status, 422);
    assert_eq!(a.error(), "<editor>:3: unknown key `coupling.what`");

    let a = post(s.addr, "/api/simulate", &json!({"toml": "[coupling\n"}));
    assert_eq!(a.status, 422);
    assert!(
        a.error().starts_with("<editor>:1: invalid TOML"),
        "{}",
        a.error()
    );
}

#[test]
fn malformed_requests_answer_422_with_json() {
    let s = start(1, Limits::default());
    let a = request(s.addr, "POST", "/api/simulate", "{not json");
    assert_eq!(a.status, 422);
    assert!(a.error().starts_with("request body: "), "{}", a.error());
    let a = post(s.addr, "/api/simulate", &json!({"sett": {}}));
    assert_eq!(a.status, 422);
    assert!(a.error().contains("unknown field `sett`"), "{}", a.error());
    let a = post(s.addr, "/api/simulate", &json!({"frame_step": 0.01}));
    assert_eq!(a.status, 422);
    assert!(
        a.error()
            .starts_with("frame_step 0.01: below the model's sampling interval")
    );
    let a = post(s.addr, "/api/export/pdf", &json!({}));
    assert_eq!(a.status, 404);
    assert!(a.error().contains("use toml, csv, wcon or gif"));
    let a = get(s.addr, "/api/nothing");
    assert_eq!(a.status, 404);
    assert!(a.error().contains("no such route"));
}

#[test]
fn a_body_over_the_limit_answers_413_before_reading_it() {
    let s = start(1, Limits::default());
    let big = format!(r#"{{"toml": "{}"}}"#, "#".repeat(300 * 1024));
    let a = request(s.addr, "POST", "/api/simulate", &big);
    // Refused on its declared length; the connection may be reset under the rest of the body.
    assert!(
        a.status == 413 || a.status == 0,
        "{} {}",
        a.status,
        a.text()
    );
    if a.status == 413 {
        assert!(
            a.error().contains("bytes this server reads"),
            "{}",
            a.error()
        );
    }
    // Declared too large: refused on the header alone.
    let head = format!(
        "POST /api/simulate HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        50 * 1024 * 1024
    );
    let a = raw(s.addr, head.as_bytes());
    assert_eq!(a.status, 413);
    assert_eq!(
        a.error(),
        "request body: more than the 262144 bytes this server reads (see docs/serve.md)"
    );
    // Without a declared length: cut at the limit as it is read.
    let chunked = format!(
        "POST /api/simulate HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n{:x}\r\n{big}\r\n0\r\n\r\n",
        big.len()
    );
    let a = raw(s.addr, chunked.as_bytes());
    assert!(
        a.status == 413 || a.status == 0,
        "{} {}",
        a.status,
        a.text()
    );
    assert_eq!(s.state.pool.finished.load(Ordering::Relaxed), 0);
    // Still serving.
    assert_eq!(get(s.addr, "/api/model").status, 200);
}

#[test]
fn requests_beyond_the_limits_answer_422_before_any_work() {
    let s = start(1, Limits::default());
    let cases = [
        (
            json!({"set": {"network.pairs": 500}}),
            "--set network.pairs=500: network.pairs = 500: more than 48 pairs",
        ),
        (
            json!({"set": {"simulation.samples": 10_000_000}}),
            "--set simulation.samples=10000000: simulation.samples = 10000000: more than 200001 samples",
        ),
        (
            json!({"set": {"simulation.t_end": 1e6}}),
            "--set simulation.t_end=1000000.0: simulation.t_end = 1000000: a run longer than 20000 time units",
        ),
        (
            json!({"toml": "[network]\npairs = 100\n"}),
            "<editor>: network.pairs = 100: more than 48 pairs",
        ),
        (
            json!({"window": 2000, "frame_step": 0.5}),
            "window 2000 / frame_step 0.5: 4001 frames, more than the 2000",
        ),
        (
            json!({"lyapunov_time": 1e9}),
            "lyapunov_time 1000000000: must be in [0, 5000]",
        ),
    ];
    for (body, want) in cases {
        let t = Instant::now();
        let a = post(s.addr, "/api/simulate", &body);
        assert_eq!(a.status, 422, "{body}: {}", a.text());
        assert!(a.error().starts_with(want), "{body}: {}", a.error());
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "{body} took {:?}",
            t.elapsed()
        );
    }
    // Nothing reached the pool.
    assert_eq!(s.state.pool.finished.load(Ordering::Relaxed), 0);
    assert_eq!(s.state.pool.cancelled.load(Ordering::Relaxed), 0);
}

#[test]
fn exports_are_the_library_files() {
    let s = start(2, Limits::default());
    let body = json!({"set": {"coupling.gap": 0.06, "simulation.t_end": 100, "simulation.samples": 1001}, "window": 20, "frame_step": 1});
    let a = post(s.addr, "/api/export/toml", &body);
    assert_eq!(a.status, 200);
    assert!(
        a.header("content-disposition")
            .unwrap()
            .contains("model.toml")
    );
    let back = Model::from_toml_str(&a.text(), "model.toml", &[] as &[&str]).unwrap();
    assert_eq!(back.coupling.gap, 0.06);
    assert_eq!(back.simulation.t_end, 100.0);

    let a = post(s.addr, "/api/export/csv", &body);
    assert_eq!(a.status, 200);
    let text = a.text();
    assert!(
        text.starts_with("t,V0_v,V0_w,D0_v,D0_w,"),
        "{}",
        &text[..80]
    );
    assert_eq!(text.lines().count(), 1002);

    let a = post(s.addr, "/api/export/wcon", &body);
    assert_eq!(a.status, 200);
    let w = a.json();
    assert!(
        w["data"].is_array() && w["units"].is_object(),
        "{}",
        &a.text()[..200]
    );

    let a = post(s.addr, "/api/export/gif", &body);
    assert_eq!(a.status, 200);
    assert_eq!(a.header("content-type"), Some("image/gif"));
    assert!(a.body.starts_with(b"GIF89a"));
}

#[test]
fn a_newer_request_of_the_same_page_cancels_the_older() {
    let s = start(1, Limits::default());
    let slow = json!({"session": "page-A", "set": {"simulation.t_end": 20000, "simulation.samples": 200001}, "lyapunov_time": 0, "window": 100});
    let addr = s.addr;
    let first = std::thread::spawn(move || post(addr, "/api/simulate", &slow));
    // The newer request arrives while the older one runs, however fast this machine is.
    s.wait_for_a_request_in_flight();
    let second = post(
        s.addr,
        "/api/simulate",
        &json!({"session": "page-A", "lyapunov_time": 0, "set": {"simulation.t_end": 300, "simulation.samples": 3001}}),
    );
    assert_eq!(second.status, 200, "{}", second.text());
    let first = first.join().unwrap();
    assert_eq!(first.status, 409, "{}", first.text());
    assert!(first.error().starts_with("cancelled: a newer request"));
    assert_eq!(s.state.pool.cancelled.load(Ordering::Relaxed), 1);
    // Another page is not cancelled by this one.
    let other = post(
        s.addr,
        "/api/simulate",
        &json!({"session": "page-B", "lyapunov_time": 0}),
    );
    assert_eq!(other.status, 200);
    assert_eq!(s.state.pool.sessions_in_flight(), 0);
}

#[test]
fn a_client_that_disconnects_frees_its_work() {
    use std::io::Write;
    let s = start(1, Limits::default());
    let body = json!({"session": "gone", "set": {"simulation.t_end": 20000, "simulation.samples": 200001}, "lyapunov_time": 5000}).to_string();
    {
        let mut c = std::net::TcpStream::connect(s.addr).unwrap();
        write!(
            c,
            "POST /api/simulate HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        )
        .unwrap();
        std::thread::sleep(Duration::from_millis(100));
    } // closed before the answer
    let t = Instant::now();
    while s.state.pool.cancelled.load(Ordering::Relaxed) == 0 {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "the job was not cancelled"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // The Lyapunov measurement (5000 time units of variational equations) was never started:
    // the worker is free again well before it could have finished.
    let a = post(s.addr, "/api/simulate", &json!({"lyapunov_time": 0}));
    assert_eq!(a.status, 200);
}

#[test]
fn a_sweep_streams_progress_and_ends_with_the_plot() {
    let s = start(2, Limits::default());
    let a = post(
        s.addr,
        "/api/sweep",
        &json!({
            "set": {"simulation.t_end": 600, "simulation.samples": 6001},
            "parameters": {"coupling.gap": [0.05, 0.07], "coupling.head_inhibition": [-0.2, -0.3]},
            "metric": "all_locked",
        }),
    );
    assert_eq!(a.status, 200, "{}", a.text());
    assert!(
        a.header("content-type")
            .unwrap()
            .starts_with("text/event-stream")
    );
    let ev = events(&a);
    assert_eq!(ev[0].0, "start");
    assert_eq!(ev[0].1["runs"], 4);
    assert_eq!(
        ev[0].1["keys"],
        json!(["coupling.gap", "coupling.head_inhibition"])
    );
    let cells: Vec<&serde_json::Value> = ev
        .iter()
        .filter(|e| e.0 == "progress")
        .flat_map(|e| e.1["cells"].as_array().unwrap())
        .collect();
    assert_eq!(cells.len(), 4);
    assert_eq!(
        cells[0]["sets"],
        json!(["coupling.gap=0.05", "coupling.head_inhibition=-0.2"])
    );
    assert!(cells.iter().all(|c| c["value"].is_boolean()), "{cells:?}");
    let last = ev.last().unwrap();
    assert_eq!(last.0, "done", "{ev:?}");
    assert!(last.1["png_base64"].as_str().unwrap().len() > 1000);
}

#[test]
fn sweeps_are_refused_before_any_work() {
    let s = start(1, Limits::default());
    let big: Vec<f64> = (0..30).map(|i| i as f64 * 0.01).collect();
    let a = post(
        s.addr,
        "/api/sweep",
        &json!({"parameters": {"coupling.gap": big, "coupling.drive": big}}),
    );
    assert_eq!(a.status, 422);
    assert_eq!(
        a.error(),
        format!(
            "<sweep request>: 900 runs is more than the 441 runs a sweep may have (--max-runs; the default is {}); shrink the grid or raise --max-runs",
            undulate_sweep::runner::DEFAULT_MAX_RUNS
        )
    );
    let a = post(
        s.addr,
        "/api/sweep",
        &json!({"parameters": {"coupling.gpa": [0.1]}}),
    );
    assert_eq!(a.status, 422);
    assert!(
        a.error()
            .contains("unknown key `coupling.gpa` (did you mean `coupling.gap`?)"),
        "{}",
        a.error()
    );
    let a = post(
        s.addr,
        "/api/sweep",
        &json!({"parameters": {"network.pairs": [6, 600]}}),
    );
    assert_eq!(a.status, 422);
    assert!(
        a.error()
            .contains("network.pairs = 600: more than 48 pairs"),
        "{}",
        a.error()
    );
    let a = post(s.addr, "/api/sweep", &json!({"parameters": {}}));
    assert_eq!(a.status, 422);
    assert!(a.error().contains("give one or two swept keys"));
}

#[test]
fn the_page_and_its_modules_are_served_from_the_binary() {
    let s = start(1, Limits::default());
    let a = get(s.addr, "/");
    assert_eq!(a.status, 200);
    let html = a.text();
    assert!(html.contains(r#"<canvas id="worm""#));
    assert!(html.contains(r#"role="alert""#));
    assert!(
        a.header("content-security-policy")
            .unwrap()
            .contains("default-src 'self'")
    );
    for path in ["/assets/app.js", "/assets/draw.js"] {
        let a = get(s.addr, path);
        assert_eq!(a.status, 200);
        assert!(
            a.header("content-type")
                .unwrap()
                .starts_with("text/javascript")
        );
    }
    assert_eq!(get(s.addr, "/assets/style.css").status, 200);
    // No reference to anything off this server.
    for asset in [
        undulate_serve::assets::INDEX_HTML,
        undulate_serve::assets::APP_JS,
        undulate_serve::assets::DRAW_JS,
    ] {
        assert!(!asset.contains("http://") && !asset.contains("https://"));
    }
}
