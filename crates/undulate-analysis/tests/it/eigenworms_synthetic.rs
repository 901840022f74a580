//! Eigenworm projection of a synthetic posture built from two eigenworms.

use undulate_analysis::eigenworms::{
    ANGLES, Basis, EigenwormSummary, N2_BASIS_CSV, posture_angles,
};

/// 49 points, equally spaced in arc length (unit chords of 1/48), from 48 tangent angles.
fn skeleton(angles: &[f64; ANGLES]) -> Vec<[f64; 2]> {
    let mut p = vec![[0.3, -0.2]];
    for a in angles {
        let last = *p.last().unwrap();
        p.push([last[0] + a.cos() / 48.0, last[1] + a.sin() / 48.0]);
    }
    p
}

#[test]
fn embedded_basis_is_the_repository_file() {
    // data/eigenworms/ keeps the basis with its provenance and licence (data/README.md).
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/eigenworms/master_eigen_worms_N2.csv");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    assert_eq!(text, N2_BASIS_CSV);
}

#[test]
fn two_mode_travelling_wave_is_recovered() {
    let b = Basis::n2();
    let (a2, a3, f) = (1.3, 0.9, 0.05);
    let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.25).collect();
    let mut skeletons = Vec::new();
    let mut expected = Vec::new();
    for (k, &tt) in t.iter().enumerate() {
        let (s, c) = (std::f64::consts::TAU * f * tt).sin_cos();
        let (x2, x3) = (a2 * c, a3 * s);
        // Mean-free shape plus an arbitrary heading that the recipe must remove; the ventral side
        // is counter-clockwise (undulate's convention), so the body's angles are the negated shape.
        let heading = 0.7 + 0.01 * k as f64;
        let shape: [f64; ANGLES] =
            std::array::from_fn(|j| -(x2 * b.modes[1][j] + x3 * b.modes[2][j]) + heading);
        skeletons.push(skeleton(&shape));
        expected.push((x2, x3));
    }
    for (sk, &(x2, x3)) in skeletons.iter().zip(&expected).take(5) {
        let a = b.project(&posture_angles(sk, true).unwrap());
        assert!(
            (a[1] - x2).abs() < 1e-12 && (a[2] - x3).abs() < 1e-12,
            "{a:?}"
        );
        assert!(
            a[0].abs() < 1e-12 && a[3].abs() < 1e-12 && a[4].abs() < 1e-12 && a[5].abs() < 1e-12
        );
    }
    let e = EigenwormSummary::from_skeletons(&b, &skeletons, &t, true).unwrap();
    assert!(
        (e.eigenworm_variance_4 - 1.0).abs() < 1e-12,
        "{}",
        e.eigenworm_variance_4
    );
    // Mode 2 alone carries a2^2 / (a2^2 + a3^2) of the variance.
    assert!(
        (e.cumulative_variance[1] - a2 * a2 / (a2 * a2 + a3 * a3)).abs() < 1e-3,
        "{:?}",
        e.cumulative_variance
    );
    // The phase of (a2, a3) advances at the undulation frequency.
    assert!(
        (e.phase_frequency.unwrap() - f).abs() < 1e-3,
        "{:?}",
        e.phase_frequency
    );
    assert!((e.amplitude_std[1] - a2 / 2f64.sqrt()).abs() < 1e-2);
    // Negating every angle (the other ventral convention) shifts the phase by pi, not its rate.
    let e2 = EigenwormSummary::from_skeletons(&b, &skeletons, &t, false).unwrap();
    assert!((e2.phase_frequency.unwrap() - f).abs() < 1e-3);
    assert!(EigenwormSummary::from_skeletons(&b, &[vec![[0.0, 0.0]; 10]], &[0.0], true).is_err());
}
