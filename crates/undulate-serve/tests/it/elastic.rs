//! The elastic body over the API: the closed loop's metrics (the library's, as `analyze --json`
//! gives them), the drawing in the world frame with its track, the solve's streamed progress, and
//! a newer change of the page cancelling an older closed-loop solve.

use crate::support::{post, same_json, start};
use serde_json::json;
use std::sync::atomic::Ordering;
use undulate_core::Model;
use undulate_serve::Limits;

fn number(v: &serde_json::Value, at: &str) -> f64 {
    let x = v
        .as_f64()
        .unwrap_or_else(|| panic!("{at}: not a number: {v}"));
    assert!(x.is_finite(), "{at}: {x}");
    x
}

/// The library's report of the default model with `sets`, as JSON.
fn library_report(sets: &[&str]) -> serde_json::Value {
    let model = Model::from_toml_str("", "<default model>", sets).unwrap();
    let sim = undulate_body::simulate(&model).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let prov = undulate_core::output::Provenance::new(&model, "<default model>", &sets);
    let report =
        undulate_analysis::report::analyze(&model, prov, &sim, &Default::default()).unwrap();
    serde_json::to_value(report).unwrap()
}

#[test]
fn the_api_answers_an_elastic_model_with_its_locomotion_and_track() {
    let s = start(2, Limits::default());
    let a = post(
        s.addr,
        "/api/simulate",
        &json!({"set": {"body.mechanics": "elastic", "environment.medium": 1}}),
    );
    assert_eq!(a.status, 200, "{}", a.text());
    let j = a.json();
    let m = &j["metrics"];
    let speed = number(&m["locomotion"]["speed_mm_per_s"], "speed_mm_per_s");
    let freq = number(&m["body_wave"]["frequency_hz"], "frequency_hz");
    assert!(speed > 0.0 && freq > 0.0, "{speed} mm/s, {freq} Hz");
    number(
        &m["locomotion"]["speed_body_lengths_per_cycle"],
        "speed_body_lengths_per_cycle",
    );
    number(
        &m["body_wave"]["wavelength_body_lengths"],
        "wavelength_body_lengths",
    );
    // The closed loop's Lyapunov exponent, at the default Lyapunov time.
    number(&m["lyapunov_max"], "lyapunov_max");
    // The same numbers as the library's report of the same model (`analyze --json`).
    let lib = library_report(&["body.mechanics=elastic", "environment.medium=1"]);
    for key in ["locomotion", "body_wave", "lyapunov_max", "comparison"] {
        same_json(&m[key], &lib[key], key);
    }
    // The drawing: the world frame, one track point per frame, and the body got somewhere (on
    // agar at a fifth of a millimetre a second, some body lengths over the drawn 10 s).
    let d = &j["drawing"];
    assert_eq!(d["world"], true);
    let frames = d["t"].as_array().unwrap().len();
    let track = d["track"].as_array().unwrap();
    assert_eq!(track.len(), frames);
    assert_eq!(d["outlines"].as_array().unwrap().len(), frames);
    let at = |k: usize, c: usize| number(&track[k][c], "track");
    let moved = (at(frames - 1, 0) - at(0, 0)).hypot(at(frames - 1, 1) - at(0, 1));
    assert!(moved > 0.5, "the centre moved {moved} body lengths");
    // Every outline lies within the bounds, which therefore follow the body across the canvas.
    let b: Vec<f64> = d["bounds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| number(v, "bounds"))
        .collect();
    assert!(b[1] - b[0] > moved.min(1.0), "bounds {b:?}");

    // The kinematic body is drawn in its own frame, with no track.
    let a = post(s.addr, "/api/simulate", &json!({"lyapunov_time": 0}));
    assert_eq!(a.status, 200, "{}", a.text());
    let j = a.json();
    assert_eq!(j["drawing"]["world"], false);
    assert_eq!(j["drawing"]["track"].as_array().unwrap().len(), 0);
    assert!(j["metrics"].get("body_wave").is_none_or(|v| v.is_null()));
}

#[test]
fn water_and_agar_give_different_speeds_and_the_solve_streams_its_progress() {
    let s = start(2, Limits::default());
    let speed = |medium: f64| -> f64 {
        let a = post(
            s.addr,
            "/api/simulate",
            &json!({"set": {"body.mechanics": "elastic", "environment.medium": medium},
                    "lyapunov_time": 0, "stream": true}),
        );
        assert_eq!(a.status, 200, "{}", a.text());
        let lines: Vec<serde_json::Value> = a
            .text()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        let parts: Vec<&str> = lines.iter().map(|l| l["part"].as_str().unwrap()).collect();
        let n = parts.len();
        assert!(n >= 3, "{parts:?}");
        assert_eq!(&parts[n - 2..], ["drawing", "metrics"], "{parts:?}");
        // Every line before the drawing is the solve's progress, rising to its end.
        let mut last = f64::NEG_INFINITY;
        for l in &lines[..n - 2] {
            assert_eq!(l["part"], "progress", "{l}");
            assert_eq!(l["phase"], "solve", "{l}");
            let (done, total) = (number(&l["done"], "done"), number(&l["total"], "total"));
            assert!(done >= last && done <= total, "{l}");
            last = done;
        }
        number(
            &lines[n - 1]["metrics"]["locomotion"]["speed_mm_per_s"],
            "speed",
        )
    };
    let (water, agar) = (speed(0.0), speed(1.0));
    // A worm in water slips: far slower than on agar's groove.
    assert!(
        agar > 2.0 * water && water > 0.0,
        "water {water}, agar {agar}"
    );
}

#[test]
fn a_newer_change_of_the_page_cancels_an_older_closed_loop_solve() {
    let s = start(1, Limits::default());
    let slow = json!({"session": "page-A", "lyapunov_time": 0,
        "set": {"body.mechanics": "elastic", "simulation.t_end": 6000, "simulation.samples": 12001}});
    let addr = s.addr;
    let first = std::thread::spawn(move || post(addr, "/api/simulate", &slow));
    // The newer change arrives while the older request runs (its solve, drawing or analysis:
    // every stage ends at a check of its ticket), however fast this machine solves it.
    s.wait_for_a_request_in_flight();
    let second = post(
        s.addr,
        "/api/simulate",
        &json!({"session": "page-A", "lyapunov_time": 0,
                "set": {"body.mechanics": "elastic", "environment.medium": 0}}),
    );
    assert_eq!(second.status, 200, "{}", second.text());
    let first = first.join().unwrap();
    assert_eq!(first.status, 409, "{}", first.text());
    assert!(first.error().starts_with("cancelled: a newer request"));
    assert_eq!(s.state.pool.cancelled.load(Ordering::Relaxed), 1);
    assert_eq!(s.state.pool.sessions_in_flight(), 0);
}
