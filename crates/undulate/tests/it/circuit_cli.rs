//! `undulate circuit ...`: the netlist, experiment and compare contracts.

use crate::external;
use crate::support::undulate;

fn json_of(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("--json prints JSON")
}

#[test]
fn netlist_has_every_unit_stage_and_the_analysis() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.cir");
    let out = undulate()
        .args(["circuit", "netlist", "--set", "network.pairs=3", "-o"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&path).unwrap();
    for unit in ["v0", "d0", "v1", "d1", "v2", "d2"] {
        assert!(
            text.contains(&format!("C1_{unit} v_{unit} 0 ")),
            "membrane capacitor of {unit}"
        );
        assert!(
            text.contains(&format!("BU1_{unit} ")) && text.contains(&format!("BU2_{unit} ")),
            "op-amps of {unit}"
        );
    }
    // 2 head inhibitions + 2 gap junctions per body pair (body inhibition is 0 in the paper).
    assert_eq!(text.matches("\nDC").count(), 2 + 2 * 2);
    assert!(text.contains(".model DCOUP D(IS=2.52e-9 N=1.752 RS=0.568)"));
    assert!(
        text.contains(".tran ") && text.contains("wrdata undulate_circuit.data v(v_v0) v(v_d0)")
    );
    assert!(text.trim_end().ends_with(".end"));
    // Same inputs, same bytes.
    let again = undulate()
        .args(["circuit", "netlist", "--set", "network.pairs=3"])
        .output()
        .unwrap();
    assert_eq!(String::from_utf8(again.stdout).unwrap(), text);
}

#[test]
fn head_experiment_reports_antiphase_in_seconds() {
    let dir = tempfile::tempdir().unwrap();
    let out = undulate()
        .args(["circuit", "experiment", "head", "--json", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let j = json_of(&out);
    assert_eq!(j["program"], "undulate");
    assert!(j["version"].is_string());
    let p = j["period_s"].as_f64().unwrap();
    assert!(
        p > 1e-3 && p < 1e-2,
        "schematic period is milliseconds: {p}"
    );
    assert!((j["phase"].as_f64().unwrap() - 0.5).abs() < 0.1);
    assert!(
        dir.path().join("circuit_head.png").is_file()
            && dir.path().join("circuit_head.json").is_file()
    );
}

#[test]
fn compare_reports_measured_and_simulated_period_and_lag() {
    let Some((ch1, ch2)) = external::oscilloscope() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = undulate()
        .args(["circuit", "compare", "--json", "--out"])
        .arg(dir.path())
        .arg(&ch1)
        .arg(&ch2)
        .output()
        .unwrap();
    let j = json_of(&out);
    for side in ["measured", "simulated"] {
        assert!(j[side]["period_s"].as_f64().unwrap() > 0.3, "{side}");
        assert!(j[side]["lag_s"].is_number(), "{side} lag");
    }
    let png = dir.path().join("circuit_compare.png");
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
}

#[test]
fn bad_inputs_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "Record Length,2,,0.0,1.0,\n,,,0.001,oops,\n").unwrap();
    let out = undulate()
        .args(["circuit", "compare"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.csv:2: volts `oops` (field 5) is not a number"),
        "{err}"
    );
    let out = undulate()
        .args(["circuit", "netlist", "--set", "circuit.c1=-1"])
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("circuit.c1") && err.contains("positive"),
        "{err}"
    );
    // A neuron with no op-amp circuit is refused, naming the class's key.
    let out = undulate()
        .args([
            "circuit",
            "netlist",
            "--set",
            "neurons.body.model=morris_lecar",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("neurons.body.model") && err.contains("morris_lecar"),
        "{err}"
    );
}
