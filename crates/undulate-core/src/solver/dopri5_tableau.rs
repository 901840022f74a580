//! Coefficients of DOPRI5, the Dormand-Prince 5(4) pair (Hairer, Norsett & Wanner, "Solving
//! Ordinary Differential Equations I", the dopri5.f code), with its 4th-order dense output written
//! as weights of the stages, and dopri5.f's step-size controller constants. 1-based stage indices
//! as in the literature; stage 7 is the FSAL evaluation at the new state. Shared by the native
//! DOPRI5 and the sweeps' ensemble integrator.
#![allow(missing_docs)]

pub const A21: f64 = 0.2;
pub const A31: f64 = 3.0 / 40.0;
pub const A32: f64 = 9.0 / 40.0;
pub const A41: f64 = 44.0 / 45.0;
pub const A42: f64 = -56.0 / 15.0;
pub const A43: f64 = 32.0 / 9.0;
pub const A51: f64 = 19372.0 / 6561.0;
pub const A52: f64 = -25360.0 / 2187.0;
pub const A53: f64 = 64448.0 / 6561.0;
pub const A54: f64 = -212.0 / 729.0;
pub const A61: f64 = 9017.0 / 3168.0;
pub const A62: f64 = -355.0 / 33.0;
pub const A63: f64 = 46732.0 / 5247.0;
pub const A64: f64 = 49.0 / 176.0;
pub const A65: f64 = -5103.0 / 18656.0;
pub const A71: f64 = 35.0 / 384.0;
pub const A73: f64 = 500.0 / 1113.0;
pub const A74: f64 = 125.0 / 192.0;
pub const A75: f64 = -2187.0 / 6784.0;
pub const A76: f64 = 11.0 / 84.0;
pub const E1: f64 = 71.0 / 57600.0;
pub const E3: f64 = -71.0 / 16695.0;
pub const E4: f64 = 71.0 / 1920.0;
pub const E5: f64 = -17253.0 / 339200.0;
pub const E6: f64 = 22.0 / 525.0;
pub const E7: f64 = -1.0 / 40.0;
pub const D1: f64 = -12715105075.0 / 11282082432.0;
pub const D3: f64 = 87487479700.0 / 32700410799.0;
pub const D4: f64 = -10690763975.0 / 1880347072.0;
pub const D5: f64 = 701980252875.0 / 199316789632.0;
pub const D6: f64 = -1453857185.0 / 822651844.0;
pub const D7: f64 = 69997945.0 / 29380423.0;
pub const C2: f64 = 0.2;
pub const C3: f64 = 0.3;
pub const C4: f64 = 0.8;
pub const C5: f64 = 8.0 / 9.0;
// dopri5.f's step-size controller: PI with beta 0.04, safety 0.9, factors 0.2..10.
pub const BETA: f64 = 0.04;
pub const SAFE: f64 = 0.9;
pub const EXPO1: f64 = 0.2 - BETA * 0.75;
pub const FACC1: f64 = 1.0 / 0.2;
pub const FACC2: f64 = 1.0 / 10.0;

/// Hairer's 4th-order dense output at `theta` (fraction of a step of size `h`), written as weights
/// of the stages so that it needs no coefficient vectors of its own:
/// `y(x + theta h) = y0 + cy (y1 - y0) + sum_i w_i k_i` over the stages k1, k3, k4, k5, k6, k7.
/// Returns `(cy, [w_1, w_3, w_4, w_5, w_6, w_7])`.
#[inline(always)]
pub fn dense_weights(theta: f64, h: f64) -> (f64, [f64; 6]) {
    let (t, t1) = (theta, 1.0 - theta);
    let cy = t * t * (3.0 - 2.0 * t);
    let cd = t * t * t1 * t1;
    let c1 = t * t1 * t1;
    let c7 = -t * t * t1;
    (
        cy,
        [
            h * (c1 + cd * D1),
            h * (cd * D3),
            h * (cd * D4),
            h * (cd * D5),
            h * (cd * D6),
            h * (c7 + cd * D7),
        ],
    )
}

/// The time derivative of [`dense_weights`]' interpolant at `theta`:
/// `y'(x + theta h) = cy (y1 - y0) / h + sum_i w_i k_i` over k1, k3, k4, k5, k6, k7. It is k1 at
/// `theta = 0` and k7 at `theta = 1`, so the interpolant's derivative is continuous from step to
/// step. Returns `(cy, [w_1, w_3, w_4, w_5, w_6, w_7])`.
#[inline(always)]
pub fn dense_rates(theta: f64) -> (f64, [f64; 6]) {
    let (t, t1) = (theta, 1.0 - theta);
    let cy = 6.0 * t * t1;
    let cd = 2.0 * t * t1 * (1.0 - 2.0 * t);
    let c1 = t1 * (1.0 - 3.0 * t);
    let c7 = -t * (2.0 - 3.0 * t);
    (
        cy,
        [
            c1 + cd * D1,
            cd * D3,
            cd * D4,
            cd * D5,
            cd * D6,
            c7 + cd * D7,
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`dense_rates`] is the derivative of [`dense_weights`] (central differences), and k1, k7
    /// at the ends.
    #[test]
    fn dense_rates_differentiate_the_dense_weights() {
        let h = 0.37;
        let eps = 1e-6;
        for i in 0..=20 {
            let theta = i as f64 / 20.0;
            let (a, wa) = dense_weights(theta + eps, h);
            let (b, wb) = dense_weights(theta - eps, h);
            let (cy, w) = dense_rates(theta);
            let dt = 2.0 * eps * h;
            assert!(((a - b) / dt - cy / h).abs() < 1e-7, "theta {theta}");
            for j in 0..6 {
                assert!(
                    ((wa[j] - wb[j]) / dt - w[j]).abs() < 1e-7,
                    "theta {theta} w{j}"
                );
            }
        }
        let ends = |theta| dense_rates(theta).1;
        assert!(ends(0.0) == [1.0, 0.0, 0.0, 0.0, 0.0, 0.0] && dense_rates(0.0).0 == 0.0);
        let one = ends(1.0);
        assert!(one[..5].iter().all(|w| w.abs() < 1e-15) && (one[5] - 1.0).abs() < 1e-15);
    }
}
