//! Load on loopback: 50 concurrent simulate requests are all answered, the process's resident
//! memory stays bounded, and the server keeps serving afterwards; 200 rapid changes from one
//! page are all answered (most superseded, 409). Bounded in count and time.

use crate::support::{alone, get, post, rss_kb, start};
use serde_json::json;
use std::time::{Duration, Instant};
use undulate_serve::Limits;

/// The two tests run one after the other, each in a process of its own (the other modules' tests
/// run in this one): the memory bound is of one test's load.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn fifty_concurrent_simulates_are_all_answered_in_bounded_memory() {
    let _serial = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    if !alone("load::fifty_concurrent_simulates_are_all_answered_in_bounded_memory") {
        return;
    }
    let s = start(2, Limits::default());
    // Warm up (first allocations, the font, the pool's threads), then measure.
    assert_eq!(
        post(s.addr, "/api/simulate", &json!({"lyapunov_time": 0})).status,
        200
    );
    let before = rss_kb();
    let started = Instant::now();
    let addr = s.addr;
    let clients: Vec<_> = (0..50)
        .map(|i| {
            std::thread::spawn(move || {
                let gap = 0.04 + 0.001 * (i % 20) as f64;
                let a = post(
                    addr,
                    "/api/simulate",
                    &json!({"set": {"coupling.gap": gap}, "lyapunov_time": 0}),
                );
                // Only what is checked is kept: 50 parsed answers would be this test's memory.
                let period = a.status == 200 && a.json()["metrics"]["period"].is_number();
                (
                    a.status,
                    period,
                    a.text().chars().take(300).collect::<String>(),
                )
            })
        })
        .collect();
    let mut ok = 0;
    for c in clients {
        let (status, period, head) = c.join().unwrap();
        assert_eq!(status, 200, "{head}");
        assert!(period, "{head}");
        ok += 1;
    }
    assert_eq!(ok, 50);
    let wall = started.elapsed();
    assert!(wall < Duration::from_secs(300), "50 requests took {wall:?}");
    if let (Some(b), Some(a)) = (before, rss_kb()) {
        // 50 answers of ~1 MB each are built and dropped; at most `workers` runs are alive at
        // once, so growth stays far below 50 runs' worth (each run holds ~8 MB of samples).
        assert!(
            a < b + 200 * 1024,
            "resident memory grew from {b} kB to {a} kB under load"
        );
        eprintln!("50 concurrent simulates in {wall:?}; VmRSS {b} kB -> {a} kB");
    }
    // Still serving.
    assert_eq!(get(s.addr, "/api/model").status, 200);
    assert_eq!(
        post(s.addr, "/api/simulate", &json!({"lyapunov_time": 0})).status,
        200
    );
    assert_eq!(s.state.pool.sessions_in_flight(), 0);
}

#[test]
fn two_hundred_rapid_changes_from_one_page_are_all_answered() {
    let _serial = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    if !alone("load::two_hundred_rapid_changes_from_one_page_are_all_answered") {
        return;
    }
    let s = start(2, Limits::default());
    let addr = s.addr;
    let clients: Vec<_> = (0..200)
        .map(|i| {
            std::thread::sleep(Duration::from_millis(2));
            std::thread::spawn(move || {
                let gap = 0.04 + 0.0002 * i as f64;
                post(
                    addr,
                    "/api/simulate",
                    &json!({"session": "one-page", "set": {"coupling.gap": gap}, "lyapunov_time": 0}),
                )
                .status
            })
        })
        .collect();
    let statuses: Vec<u16> = clients.into_iter().map(|c| c.join().unwrap()).collect();
    assert!(
        statuses.iter().all(|&c| c == 200 || c == 409),
        "{statuses:?}"
    );
    assert!(
        statuses.contains(&200),
        "no change was answered with a result"
    );
    let superseded = statuses.iter().filter(|&&c| c == 409).count();
    assert!(superseded > 50, "only {superseded} of 200 were superseded");
    // The page's next change gets its result, and the server serves others.
    let next = post(
        s.addr,
        "/api/simulate",
        &json!({"session": "one-page", "lyapunov_time": 0}),
    );
    assert_eq!(next.status, 200);
    assert_eq!(get(s.addr, "/api/model").status, 200);
    assert_eq!(s.state.pool.sessions_in_flight(), 0);
}
