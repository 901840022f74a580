//! Locomotion on the command line (docs/locomotion.md): `analyze --json`'s `locomotion` object,
//! `[environment]` errors, `export wcon --track` and `render`'s moving worm.

use crate::support::run;
use std::process::Output;

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn analyze_json_reports_locomotion() {
    let run = |medium: &str| {
        let medium = format!("environment.medium={medium}");
        let o = run(&[
            "analyze",
            "--json",
            "--lyapunov-time",
            "0",
            "--set",
            "coupling.gap=0.07",
            "--set",
            "simulation.t_end=800",
            "--set",
            "simulation.samples=8001",
            "--set",
            &medium,
        ]);
        ok(&o);
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        j["locomotion"].clone()
    };
    let agar = run("1.0");
    for key in [
        "speed_mm_per_s",
        "speed_body_lengths_per_s",
        "speed_body_lengths_per_cycle",
        "slip",
        "path_mm",
        "c_tangential",
        "c_normal",
        "seconds_per_unit",
        "body_length_mm",
    ] {
        assert!(agar.get(key).is_some(), "locomotion lacks {key}: {agar}");
    }
    let speed = agar["speed_mm_per_s"].as_f64().unwrap();
    assert!((0.1..=0.3).contains(&speed), "agar: {agar}");
    assert_eq!(agar["c_normal"].as_f64(), Some(128e-3));
    assert_eq!(agar["seconds_per_unit"].as_f64(), Some(0.05));
    let per_cycle = agar["speed_body_lengths_per_cycle"].as_f64().unwrap();
    assert!(per_cycle > 0.0 && per_cycle < 1.0, "{agar}");
    if let Some(slip) = agar["slip"].as_f64() {
        assert!(slip > 0.0 && slip < 1.0, "{agar}");
    }
    let water = run("0.0");
    assert!(
        water["speed_mm_per_s"].as_f64().unwrap() < 0.5 * speed,
        "{water}"
    );
}

#[test]
fn bad_environment_values_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("empty.toml");
    std::fs::write(&file, "").unwrap();
    let file = file.to_str().unwrap();
    for (set, want) in [
        (
            "environment.medium=2",
            "environment.medium = 2.0: must be between 0 (water) and 1 (agar)",
        ),
        (
            "environment.c_normal=0.1",
            "environment.c_normal = 0.1: needs environment.c_tangential too",
        ),
        (
            "environment.seconds_per_unit=0",
            "environment.seconds_per_unit = 0",
        ),
        ("body.length_mm=-1", "body.length_mm = -1"),
    ] {
        let o = run(&["model", "check", file, "--set", set]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{set} was accepted");
        assert!(err.contains(want), "{set}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
    let o = run(&["model", "check", file, "--set", "environment.mediun=0.5"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("did you mean `environment.medium`"), "{err}");
}

#[test]
fn wcon_track_carries_the_moving_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let export = |name: &str, track: bool| {
        let file = dir.path().join(name);
        let mut args = vec![
            "export",
            "wcon",
            "--out",
            file.to_str().unwrap(),
            "--set",
            "coupling.gap=0.07",
            "--set",
            "simulation.t_end=400",
            "--set",
            "simulation.samples=4001",
            "--from",
            "200",
        ];
        if track {
            args.push("--track");
        }
        ok(&run(&args));
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
        j
    };
    let pinned = export("pinned.wcon", false);
    let moving = export("moving.wcon", true);
    let head = |j: &serde_json::Value, f: usize| {
        let d = &j["data"][0];
        [
            d["x"][f][0].as_f64().unwrap(),
            d["y"][f][0].as_f64().unwrap(),
        ]
    };
    let last = pinned["data"][0]["t"].as_array().unwrap().len() - 1;
    assert_eq!(head(&pinned, last), [0.0, 0.0]);
    assert_eq!(
        head(&moving, 0),
        [0.0, 0.0],
        "the first frame is the body's own"
    );
    let h = head(&moving, last);
    // 200 time units = 10 s at 0.05 s per unit; on agar the worm crawls about 2 mm.
    assert!(h[0].hypot(h[1]) > 0.5, "the head did not move: {h:?}");
    assert_eq!(moving["@undulate"]["track"], true);
    // The same shape: the distance from head to tail is unchanged by the rigid motion.
    let d = |j: &serde_json::Value| {
        let r = &j["data"][0];
        let n = r["x"][last].as_array().unwrap().len() - 1;
        let (x0, y0) = (
            r["x"][last][0].as_f64().unwrap(),
            r["y"][last][0].as_f64().unwrap(),
        );
        let (x1, y1) = (
            r["x"][last][n].as_f64().unwrap(),
            r["y"][last][n].as_f64().unwrap(),
        );
        (x1 - x0).hypot(y1 - y0)
    };
    assert!((d(&pinned) - d(&moving)).abs() < 1e-3);
}

#[test]
fn render_draws_the_moving_worm_and_its_track() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = run(&[
        "render",
        "-o",
        out.to_str().unwrap(),
        "--no-mp4",
        "--track-figure",
        "--set",
        "coupling.gap=0.07",
        "--set",
        "simulation.t_end=300",
        "--set",
        "simulation.samples=3001",
        "--frame-step",
        "10",
        "--size",
        "160x100",
    ]);
    ok(&o);
    let png = std::fs::read(out.join("track.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let gif = std::fs::read(out.join("worm.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("render.json")).unwrap()).unwrap();
    assert!(
        record["outputs"]
            .as_array()
            .unwrap()
            .iter()
            .any(|v| v == "track.png")
    );
    // --pinned: the body's own frame, no track figure even when asked.
    let pinned = dir.path().join("p");
    ok(&run(&[
        "render",
        "-o",
        pinned.to_str().unwrap(),
        "--no-mp4",
        "--pinned",
        "--track-figure",
        "--set",
        "simulation.t_end=100",
        "--set",
        "simulation.samples=1001",
        "--frame-step",
        "10",
        "--size",
        "160x100",
    ]));
    assert!(!pinned.join("track.png").exists());
    assert!(pinned.join("worm.gif").exists());
}
