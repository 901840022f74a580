//! Cubic interpolating splines with SciPy's not-a-knot end conditions, and planar curves built
//! from two of them with arc-length measurement and resampling.
//!
//! The spline matches `scipy.interpolate.CubicSpline(x, y, bc_type="not-a-knot")`: the third
//! derivative is continuous across the second and the second-to-last knots. As in SciPy, two
//! knots give the straight line and three the parabola through them.
//!
//! ```
//! use undulate_body::spline::CubicSpline;
//! // Not-a-knot reproduces any cubic exactly.
//! let x = [0.0, 1.0, 2.0, 3.0, 4.0];
//! let f = |x: f64| 1.0 - 2.0 * x + 0.5 * x * x * x;
//! let y: Vec<f64> = x.iter().map(|&x| f(x)).collect();
//! let s = CubicSpline::not_a_knot(&x, &y).unwrap();
//! assert!((s.eval(2.5) - f(2.5)).abs() < 1e-12);
//! ```

use crate::BodyError;

/// A piecewise cubic `y(x)` in Hermite form: values and slopes at the knots.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    x: Vec<f64>,
    /// Per piece `[c3, c2, c1, c0]` of `c3 t^3 + c2 t^2 + c1 t + c0`, `t = x - x_i`.
    coef: Vec<[f64; 4]>,
}

impl CubicSpline {
    /// The not-a-knot interpolating spline through `(x_i, y_i)`; `x` strictly increasing, at
    /// least two knots.
    pub fn not_a_knot(x: &[f64], y: &[f64]) -> Result<CubicSpline, BodyError> {
        let n = x.len();
        if n != y.len() {
            return Err(BodyError::Shape(format!(
                "spline: {} knots but {} values",
                n,
                y.len()
            )));
        }
        if n < 2 {
            return Err(BodyError::Shape(format!(
                "spline: {n} knots; at least 2 are needed"
            )));
        }
        if x.windows(2).any(|w| !(w[1] > w[0])) || x.iter().chain(y).any(|v| !v.is_finite()) {
            return Err(BodyError::Shape(
                "spline: knots must be finite and strictly increasing".into(),
            ));
        }
        let dx: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let slope: Vec<f64> = y
            .windows(2)
            .zip(&dx)
            .map(|(w, h)| (w[1] - w[0]) / h)
            .collect();
        let s: Vec<f64> = if n == 2 {
            vec![slope[0], slope[0]]
        } else if n == 3 {
            // The parabola through three points (SciPy's special case for not-a-knot).
            let a = [
                [1.0, 1.0, 0.0],
                [dx[1], 2.0 * (dx[0] + dx[1]), dx[0]],
                [0.0, 1.0, 1.0],
            ];
            let b = [
                2.0 * slope[0],
                3.0 * (dx[0] * slope[1] + dx[1] * slope[0]),
                2.0 * slope[1],
            ];
            solve3(a, b).to_vec()
        } else {
            // Tridiagonal system for the knot slopes (as SciPy's banded one): rows
            // dx_i s_{i-1} + 2(dx_{i-1} + dx_i) s_i + dx_{i-1} s_{i+1} = 3(dx_i m_{i-1} + dx_{i-1} m_i),
            // closed by the not-a-knot rows.
            let mut sub = vec![0.0; n];
            let mut diag = vec![0.0; n];
            let mut sup = vec![0.0; n];
            let mut rhs = vec![0.0; n];
            diag[0] = dx[1];
            sup[0] = x[2] - x[0];
            let d = x[2] - x[0];
            rhs[0] = ((dx[0] + 2.0 * d) * dx[1] * slope[0] + dx[0] * dx[0] * slope[1]) / d;
            for i in 1..n - 1 {
                sub[i] = dx[i];
                diag[i] = 2.0 * (dx[i - 1] + dx[i]);
                sup[i] = dx[i - 1];
                rhs[i] = 3.0 * (dx[i] * slope[i - 1] + dx[i - 1] * slope[i]);
            }
            diag[n - 1] = dx[n - 3];
            sub[n - 1] = x[n - 1] - x[n - 3];
            let d = x[n - 1] - x[n - 3];
            rhs[n - 1] = (dx[n - 2] * dx[n - 2] * slope[n - 3]
                + (2.0 * d + dx[n - 2]) * dx[n - 3] * slope[n - 2])
                / d;
            solve_tridiagonal(&sub, &diag, &sup, &rhs)
        };
        // Hermite coefficients, as scipy's CubicHermiteSpline.
        let coef = (0..n - 1)
            .map(|i| {
                let t = (s[i] + s[i + 1] - 2.0 * slope[i]) / dx[i];
                [t / dx[i], (slope[i] - s[i]) / dx[i] - t, s[i], y[i]]
            })
            .collect();
        Ok(CubicSpline {
            x: x.to_vec(),
            coef,
        })
    }

    /// The knots.
    pub fn knots(&self) -> &[f64] {
        &self.x
    }

    /// The piece holding `x` (the end pieces extend beyond the knots).
    fn piece(&self, x: f64) -> usize {
        let last = self.coef.len() - 1;
        match self.x.partition_point(|&k| k <= x) {
            0 => 0,
            p => (p - 1).min(last),
        }
    }

    /// `y(x)` (extrapolating with the end pieces outside the knots).
    pub fn eval(&self, x: f64) -> f64 {
        let i = self.piece(x);
        let [c3, c2, c1, c0] = self.coef[i];
        let t = x - self.x[i];
        ((c3 * t + c2) * t + c1) * t + c0
    }

    /// `dy/dx`.
    pub fn derivative(&self, x: f64) -> f64 {
        let i = self.piece(x);
        let [c3, c2, c1, _] = self.coef[i];
        let t = x - self.x[i];
        (3.0 * c3 * t + 2.0 * c2) * t + c1
    }
}

fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> [f64; 3] {
    // Gaussian elimination with partial pivoting (the matrix is fixed and well conditioned).
    for c in 0..3 {
        let p = (c..3)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap_or(c);
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..3 {
            let f = a[r][c] / a[c][c];
            #[allow(clippy::needless_range_loop, reason = "`k` indexes two rows")]
            for k in c..3 {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let mut acc = b[r];
        for k in r + 1..3 {
            acc -= a[r][k] * x[k];
        }
        x[r] = acc / a[r][r];
    }
    x
}

/// Thomas algorithm. The not-a-knot rows are not diagonally dominant, but after the first
/// elimination step the pivots are (2 dx for even spacing), so no pivoting is needed.
fn solve_tridiagonal(sub: &[f64], diag: &[f64], sup: &[f64], rhs: &[f64]) -> Vec<f64> {
    let n = diag.len();
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    c[0] = sup[0] / diag[0];
    d[0] = rhs[0] / diag[0];
    for i in 1..n {
        let m = diag[i] - sub[i] * c[i - 1];
        c[i] = if i + 1 < n { sup[i] / m } else { 0.0 };
        d[i] = (rhs[i] - sub[i] * d[i - 1]) / m;
    }
    let mut x = vec![0.0; n];
    x[n - 1] = d[n - 1];
    for i in (0..n - 1).rev() {
        x[i] = d[i] - c[i] * x[i + 1];
    }
    x
}

/// 8-point Gauss-Legendre nodes and weights on [-1, 1].
const GL_X: [f64; 4] = [
    0.1834346424956498,
    0.525532409916329,
    0.7966664774136267,
    0.9602898564975363,
];
const GL_W: [f64; 4] = [
    0.362683783378362,
    0.3137066458778873,
    0.2223810344533745,
    0.1012285362903763,
];

/// A planar curve `(x(s), y(s))` of two not-a-knot splines sharing the parameter `s`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarSpline {
    x: CubicSpline,
    y: CubicSpline,
    /// Arc length from the start to each knot.
    arc_at_knot: Vec<f64>,
}

impl PlanarSpline {
    /// The curve through `points` at parameters `s` (strictly increasing).
    pub fn new(s: &[f64], points: &[[f64; 2]]) -> Result<PlanarSpline, BodyError> {
        let xs: Vec<f64> = points.iter().map(|p| p[0]).collect();
        let ys: Vec<f64> = points.iter().map(|p| p[1]).collect();
        let x = CubicSpline::not_a_knot(s, &xs)?;
        let y = CubicSpline::not_a_knot(s, &ys)?;
        let mut curve = PlanarSpline {
            x,
            y,
            arc_at_knot: Vec::with_capacity(s.len()),
        };
        let mut acc = 0.0;
        curve.arc_at_knot.push(0.0);
        for w in s.windows(2) {
            acc += curve.arc(w[0], w[1]);
            curve.arc_at_knot.push(acc);
        }
        Ok(curve)
    }

    /// The point at parameter `s`.
    pub fn point(&self, s: f64) -> [f64; 2] {
        [self.x.eval(s), self.y.eval(s)]
    }

    /// `|d(x, y)/ds|`.
    pub fn speed(&self, s: f64) -> f64 {
        self.x.derivative(s).hypot(self.y.derivative(s))
    }

    /// Arc length between parameters `a <= b` inside one piece (Gauss-Legendre, two halves of
    /// 8 points each: the speed is the square root of a quartic, smooth on a piece).
    fn arc(&self, a: f64, b: f64) -> f64 {
        let mut total = 0.0;
        let m = 0.5 * (a + b);
        for (lo, hi) in [(a, m), (m, b)] {
            let c = 0.5 * (lo + hi);
            let h = 0.5 * (hi - lo);
            for (xi, wi) in GL_X.iter().zip(GL_W) {
                total += wi * h * (self.speed(c - h * xi) + self.speed(c + h * xi));
            }
        }
        total
    }

    /// Total arc length from the first knot to the last.
    pub fn length(&self) -> f64 {
        *self.arc_at_knot.last().unwrap_or(&0.0)
    }

    /// The parameter at arc length `sigma` from the start (clamped to the curve).
    pub fn param_at_arc(&self, sigma: f64) -> f64 {
        let knots = self.x.knots();
        let last = knots.len() - 1;
        if sigma <= 0.0 {
            return knots[0];
        }
        if sigma >= self.length() {
            return knots[last];
        }
        let i = (self.arc_at_knot.partition_point(|&a| a <= sigma) - 1).min(last - 1);
        let (a, b) = (knots[i], knots[i + 1]);
        let (la, lb) = (self.arc_at_knot[i], self.arc_at_knot[i + 1]);
        // Newton on A(s) - sigma, A' = speed, starting from linear interpolation, kept in [a, b].
        let mut s = a + (b - a) * (sigma - la) / (lb - la);
        for _ in 0..30 {
            let f = la + self.arc(a, s) - sigma;
            let v = self.speed(s);
            if v <= 0.0 {
                break;
            }
            let next = (s - f / v).clamp(a, b);
            let done = (next - s).abs() <= 1e-15 * (1.0 + s.abs());
            s = next;
            if done {
                break;
            }
        }
        s
    }

    /// `n >= 2` points equally spaced in arc length, from the first knot to the last.
    pub fn resample(&self, n: usize) -> Vec<[f64; 2]> {
        let total = self.length();
        (0..n)
            .map(|k| {
                let sigma = total * k as f64 / (n - 1).max(1) as f64;
                self.point(self.param_at_arc(sigma))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_cubics_and_parabolas() {
        let f = |x: f64| 0.3 - x + 2.0 * x * x - 0.7 * x * x * x;
        let x = [0.0, 0.4, 1.1, 1.5, 2.6, 3.0];
        let y: Vec<f64> = x.iter().map(|&v| f(v)).collect();
        let s = CubicSpline::not_a_knot(&x, &y).unwrap();
        for k in 0..=60 {
            let v = k as f64 * 0.05;
            assert!((s.eval(v) - f(v)).abs() < 1e-12, "at {v}");
            assert!((s.derivative(v) - (-1.0 + 4.0 * v - 2.1 * v * v)).abs() < 1e-11);
        }
        let g = |x: f64| 1.0 + 2.0 * x - 3.0 * x * x;
        let x = [0.0, 0.5, 2.0];
        let y: Vec<f64> = x.iter().map(|&v| g(v)).collect();
        let s = CubicSpline::not_a_knot(&x, &y).unwrap();
        assert!((s.eval(1.3) - g(1.3)).abs() < 1e-12);
        let s = CubicSpline::not_a_knot(&[0.0, 2.0], &[1.0, 5.0]).unwrap();
        assert!((s.eval(0.5) - 2.0).abs() < 1e-15);
    }

    #[test]
    fn not_a_knot_third_derivative_is_continuous() {
        let x: Vec<f64> = (0..7).map(|i| i as f64).collect();
        let y = [0.0, 1.0, -1.0, 2.0, 0.5, 0.0, 3.0];
        let s = CubicSpline::not_a_knot(&x, &y).unwrap();
        // c3 of pieces 0 and 1 are equal, and of the last two.
        assert!((s.coef[0][0] - s.coef[1][0]).abs() < 1e-12);
        assert!((s.coef[4][0] - s.coef[5][0]).abs() < 1e-12);
        for (i, &yi) in y.iter().enumerate() {
            assert!((s.eval(x[i]) - yi).abs() < 1e-13);
        }
    }

    #[test]
    fn rejects_bad_knots() {
        assert!(CubicSpline::not_a_knot(&[0.0], &[1.0]).is_err());
        assert!(CubicSpline::not_a_knot(&[0.0, 0.0, 1.0], &[1.0, 2.0, 3.0]).is_err());
        assert!(CubicSpline::not_a_knot(&[0.0, 1.0], &[1.0, f64::NAN]).is_err());
    }

    #[test]
    fn arc_length_of_a_circle() {
        // Quarter circle of radius 1 sampled at 13 knots: the spline's length is pi/2 closely.
        let n = 13;
        let s: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let pts: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let a = std::f64::consts::FRAC_PI_2 * i as f64 / (n - 1) as f64;
                [a.cos(), a.sin()]
            })
            .collect();
        let c = PlanarSpline::new(&s, &pts).unwrap();
        assert!((c.length() - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
        let r = c.resample(5);
        assert!((r[0][0] - 1.0).abs() < 1e-15 && (r[4][1] - 1.0).abs() < 1e-12);
        // midpoint at 45 degrees
        assert!((r[2][0] - r[2][1]).abs() < 1e-6);
    }
}
