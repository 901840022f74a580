//! `undulate diffraction`: the detector CSV, the video and the record.

use crate::support::undulate;

#[test]
fn diffraction_writes_detectors_and_video() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d");
    let o = undulate()
        .args([
            "diffraction",
            "--out",
            out.to_str().unwrap(),
            "--set",
            "simulation.t_end=200",
            "--set",
            "simulation.samples=2001",
        ])
        .args([
            "--grid",
            "64",
            "--frame-step",
            "5",
            "--detector",
            "2,0",
            "--detector",
            "-1,3",
            "--no-mp4",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("detectors.csv")).unwrap();
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    assert!(csv.starts_with("# undulate"), "provenance line");
    assert_eq!(lines.next(), Some("t,frame,I_2_0,I_-1_3"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 41); // t = 0 (200 before the end), 5, ..., 200
    assert_eq!(rows[0][0], 0.0);
    for r in &rows {
        for &v in &r[2..] {
            assert!(
                v.is_finite() && v > 0.0 && v < 1.0,
                "relative intensity {v}"
            );
        }
    }
    // the pattern changes as the worm moves
    assert!(rows.iter().any(|r| (r[2] - rows[0][2]).abs() > 1e-3));
    let gif = std::fs::read(out.join("diffraction.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("diffraction.json")).unwrap())
            .unwrap();
    assert_eq!(rec["frames"], 41);
    assert_eq!(rec["frames_touching_edge"], 0);
    assert_eq!(rec["program"], "undulate");
}

#[test]
fn detector_outside_the_pattern_is_an_error() {
    let o = undulate()
        .args(["diffraction", "--grid", "32", "--detector", "20,0"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--detector 20,0") && err.trim().lines().count() == 1,
        "{err}"
    );
}
