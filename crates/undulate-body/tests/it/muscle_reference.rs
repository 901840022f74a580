//! The muscle stage against the independent SciPy reference (`data/reference/muscle_*.csv`).

use crate::support;
use undulate_body::muscles::Muscles;
use undulate_core::model::MuscleConfig;

#[test]
fn matches_scipy_gaussian_filter1d_reference() {
    let dir = support::data().join("reference");
    let (hin, rows) = support::read_csv(&dir.join("muscle_input_reference.csv"));
    let (hout, want) = support::read_csv(&dir.join("muscle_reference.csv"));
    let col = |h: &[String], name: &str| {
        h.iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let pairs = hout.len() - 1;
    assert_eq!(pairs, 12);
    let series = |name: &str| -> Vec<f64> {
        let c = col(&hin, name);
        rows.iter().map(|r| r[c]).collect()
    };
    let v: Vec<Vec<f64>> = (0..pairs).map(|k| series(&format!("V{k}_v"))).collect();
    let d: Vec<Vec<f64>> = (0..pairs).map(|k| series(&format!("D{k}_v"))).collect();
    let vr: Vec<&[f64]> = v.iter().map(|s| s.as_slice()).collect();
    let dr: Vec<&[f64]> = d.iter().map(|s| s.as_slice()).collect();
    // sigma = 4.0 time units = 40 samples at dt = 0.1, as the reference.
    let m = Muscles::from_potentials(&t, &vr, &dr, &MuscleConfig::default()).unwrap();
    let mut worst = 0.0f64;
    for row in &want {
        // the reference's t is printed with 15-16 digits; find the sample by its index
        let i = ((row[0] - t[0]) / 0.1).round() as usize;
        assert!(
            (t[i] - row[0]).abs() < 1e-9,
            "sample {i}: {} vs {}",
            t[i],
            row[0]
        );
        for k in 0..pairs {
            worst = worst.max((m.b(k)[i] - row[1 + k]).abs());
        }
    }
    eprintln!(
        "muscle drive vs SciPy reference: worst |difference| = {worst:e} over {} samples x {pairs} pairs",
        want.len()
    );
    assert!(worst < 1e-9, "worst difference {worst}");
    assert_eq!(want.len(), 1001);
}
