//! Step-size control the native methods share.

use super::{OdeRhs, SolverSettings};

/// Hairer's initial step heuristic (`hinit`) for a method of order `order`.
#[allow(clippy::too_many_arguments)]
pub(super) fn initial_step(
    order: f64,
    rhs: &dyn OdeRhs,
    x: f64,
    y: &[f64],
    f0: &[f64],
    settings: &SolverSettings,
    hmax: f64,
    y1: &mut [f64],
    f1: &mut [f64],
) -> f64 {
    let n = y.len();
    let sk = |i: usize| settings.atol + settings.rtol * y[i].abs();
    let mut dnf = 0.0;
    let mut dny = 0.0;
    for i in 0..n {
        dnf += (f0[i] / sk(i)).powi(2);
        dny += (y[i] / sk(i)).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(hmax);
    for i in 0..n {
        y1[i] = y[i] + h * f0[i];
    }
    rhs.rhs(x + h, y1, f1);
    let mut der2 = 0.0;
    for i in 0..n {
        der2 += ((f1[i] - f0[i]) / sk(i)).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.abs().max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        (1e-6f64).max(h.abs() * 1e-3)
    } else {
        (0.01 / der12).powf(1.0 / order)
    };
    (100.0 * h.abs()).min(h1).min(hmax)
}
