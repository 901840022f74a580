//! The not-a-knot cubic spline against SciPy's `CubicSpline(bc_type="not-a-knot")`.

use std::process::Command;
use undulate_body::spline::CubicSpline;

#[test]
fn not_a_knot_spline_matches_scipy() {
    let x: Vec<f64> = (0..13).map(|i| i as f64 + 0.1 * (i as f64).sin()).collect();
    let y: Vec<f64> = x.iter().map(|v| (0.7 * v).sin() + 0.05 * v * v).collect();
    let probes: Vec<f64> = (0..121)
        .map(|i| x[0] + (x[12] - x[0]) * i as f64 / 120.0)
        .collect();
    let list = |v: &[f64]| {
        v.iter()
            .map(|a| format!("{a:?}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let script = format!(
        "from scipy.interpolate import CubicSpline\nimport numpy as np\ns = CubicSpline(np.array([{}]), np.array([{}]), bc_type='not-a-knot')\nprint(','.join(repr(float(v)) for v in s(np.array([{}]))))",
        list(&x),
        list(&y),
        list(&probes)
    );
    let out = match Command::new("python3").args(["-c", &script]).output() {
        Ok(o) if o.status.success() => String::from_utf8(o.stdout).unwrap(),
        other => {
            let why = match other {
                Ok(o) => String::from_utf8_lossy(&o.stderr).into_owned(),
                Err(e) => e.to_string(),
            };
            crate::external::missing("SciPy", why.lines().last().unwrap_or(""));
            return;
        }
    };
    let scipy: Vec<f64> = out.trim().split(',').map(|v| v.parse().unwrap()).collect();
    let ours = CubicSpline::not_a_knot(&x, &y).unwrap();
    let worst = probes
        .iter()
        .zip(&scipy)
        .map(|(p, s)| (ours.eval(*p) - s).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "worst difference from SciPy {worst:e}");
}
