//! Known-answer systems for the chaos panel: each generates its observed series and computes its
//! exact exponents from its own equations (tangent vectors through the variational equations or
//! the map's Jacobian, re-orthonormalised by QR), so no expected value is typed in.

#![allow(dead_code)]

/// A small deterministic generator (xorshift64*) with Gaussian draws (Box-Muller).
pub struct Rng(pub u64);
impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub fn gauss(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// `x` plus Gaussian noise of `level` times its standard deviation.
pub fn noisy(x: &[f64], level: f64, seed: u64) -> Vec<f64> {
    if level == 0.0 {
        return x.to_vec();
    }
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    let mut rng = Rng(seed);
    x.iter().map(|v| v + level * sd * rng.gauss()).collect()
}

/// Modified Gram-Schmidt on the columns `u[j]` (each of length d); returns the norms.
fn gram_schmidt(u: &mut [Vec<f64>]) -> Vec<f64> {
    let mut r = vec![0.0; u.len()];
    for j in 0..u.len() {
        for i in 0..j {
            let dot: f64 = (0..u[j].len()).map(|k| u[i][k] * u[j][k]).sum();
            for k in 0..u[j].len() {
                let v = u[i][k];
                u[j][k] -= dot * v;
            }
        }
        let norm = u[j].iter().map(|v| v * v).sum::<f64>().sqrt();
        r[j] = norm;
        u[j].iter_mut().for_each(|v| *v /= norm);
    }
    r
}

fn start_vectors(d: usize) -> Vec<Vec<f64>> {
    (0..d)
        .map(|j| {
            (0..d)
                .map(|i| if i == j { 1.0 } else { 0.01 * (i + j) as f64 })
                .collect()
        })
        .collect()
}

/// A flow `x' = f(x)` with its Jacobian-vector product.
pub trait Flow {
    fn dim(&self) -> usize;
    fn start(&self) -> Vec<f64>;
    fn f(&self, x: &[f64], out: &mut [f64]);
    fn jv(&self, x: &[f64], v: &[f64], out: &mut [f64]);
}

/// One classical RK4 step of the state and the tangent vectors together.
fn rk4_step(sys: &dyn Flow, x: &mut [f64], us: &mut [Vec<f64>], h: f64) {
    let d = sys.dim();
    let m = us.len();
    // The extended state [x, u_1..u_m] as one vector.
    let mut y: Vec<f64> = x.to_vec();
    for u in us.iter() {
        y.extend_from_slice(u);
    }
    let ext = |y: &[f64], dy: &mut [f64]| {
        sys.f(&y[..d], &mut dy[..d]);
        for j in 0..m {
            let (a, b) = (d * (j + 1), d * (j + 2));
            let mut out = vec![0.0; d];
            sys.jv(&y[..d], &y[a..b], &mut out);
            dy[a..b].copy_from_slice(&out);
        }
    };
    let n = y.len();
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    ext(&y, &mut k1);
    let t: Vec<f64> = (0..n).map(|i| y[i] + 0.5 * h * k1[i]).collect();
    ext(&t, &mut k2);
    let t: Vec<f64> = (0..n).map(|i| y[i] + 0.5 * h * k2[i]).collect();
    ext(&t, &mut k3);
    let t: Vec<f64> = (0..n).map(|i| y[i] + h * k3[i]).collect();
    ext(&t, &mut k4);
    for i in 0..n {
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    x.copy_from_slice(&y[..d]);
    for j in 0..m {
        us[j].copy_from_slice(&y[d * (j + 1)..d * (j + 2)]);
    }
}

/// Component `obs` of `sys` sampled every `dt` (RK4 substeps of at most `h`) for `n` samples after
/// a transient, and the full spectrum from the tangent vectors over `spectrum_time` time units
/// (re-orthonormalised every sample).
pub fn sample_flow(
    sys: &dyn Flow,
    obs: usize,
    n: usize,
    dt: f64,
    h: f64,
    transient: f64,
    spectrum_time: f64,
) -> (Vec<f64>, Vec<f64>) {
    let d = sys.dim();
    let sub = (dt / h).ceil() as usize;
    let hh = dt / sub as f64;
    let mut x = sys.start();
    let mut us = start_vectors(d);
    gram_schmidt(&mut us);
    for _ in 0..((transient / dt) as usize) {
        for _ in 0..sub {
            rk4_step(sys, &mut x, &mut us, hh);
        }
        gram_schmidt(&mut us);
    }
    let mut out = Vec::with_capacity(n);
    let mut sums = vec![0.0; d];
    let spectrum_steps = (spectrum_time / dt) as usize;
    let total = n.max(spectrum_steps);
    for i in 0..total {
        if i < n {
            out.push(x[obs]);
        }
        for _ in 0..sub {
            if i < spectrum_steps {
                rk4_step(sys, &mut x, &mut us, hh);
            } else {
                rk4_step(sys, &mut x, &mut [], hh);
            }
        }
        if i < spectrum_steps {
            let r = gram_schmidt(&mut us);
            for j in 0..d {
                sums[j] += r[j].ln();
            }
        }
    }
    let exps = sums
        .iter()
        .map(|s| s / (spectrum_steps as f64 * dt))
        .collect();
    (out, exps)
}

pub struct Lorenz;
impl Flow for Lorenz {
    fn dim(&self) -> usize {
        3
    }
    fn start(&self) -> Vec<f64> {
        vec![1.0, 1.0, 20.0]
    }
    fn f(&self, x: &[f64], o: &mut [f64]) {
        o[0] = 10.0 * (x[1] - x[0]);
        o[1] = x[0] * (28.0 - x[2]) - x[1];
        o[2] = x[0] * x[1] - 8.0 / 3.0 * x[2];
    }
    fn jv(&self, x: &[f64], v: &[f64], o: &mut [f64]) {
        o[0] = 10.0 * (v[1] - v[0]);
        o[1] = (28.0 - x[2]) * v[0] - v[1] - x[0] * v[2];
        o[2] = x[1] * v[0] + x[0] * v[1] - 8.0 / 3.0 * v[2];
    }
}

/// Rössler: `x' = -y - z, y' = x + a y, z' = b + z (x - c)`.
pub struct Rossler {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}
impl Flow for Rossler {
    fn dim(&self) -> usize {
        3
    }
    fn start(&self) -> Vec<f64> {
        vec![1.0, 1.0, 0.0]
    }
    fn f(&self, x: &[f64], o: &mut [f64]) {
        o[0] = -x[1] - x[2];
        o[1] = x[0] + self.a * x[1];
        o[2] = self.b + x[2] * (x[0] - self.c);
    }
    fn jv(&self, x: &[f64], v: &[f64], o: &mut [f64]) {
        o[0] = -v[1] - v[2];
        o[1] = v[0] + self.a * v[1];
        o[2] = x[2] * v[0] + (x[0] - self.c) * v[2];
    }
}

/// Van der Pol: `x' = y, y' = mu (1 - x^2) y - x` (a limit cycle).
pub struct VanDerPol(pub f64);
impl Flow for VanDerPol {
    fn dim(&self) -> usize {
        2
    }
    fn start(&self) -> Vec<f64> {
        vec![2.0, 0.0]
    }
    fn f(&self, x: &[f64], o: &mut [f64]) {
        o[0] = x[1];
        o[1] = self.0 * (1.0 - x[0] * x[0]) * x[1] - x[0];
    }
    fn jv(&self, x: &[f64], v: &[f64], o: &mut [f64]) {
        o[0] = v[1];
        o[1] = (-2.0 * self.0 * x[0] * x[1] - 1.0) * v[0] + self.0 * (1.0 - x[0] * x[0]) * v[1];
    }
}

/// A map `x -> g(x)` with its Jacobian-vector product.
pub trait Map {
    fn dim(&self) -> usize;
    fn start(&self) -> Vec<f64>;
    fn g(&self, x: &[f64]) -> Vec<f64>;
    fn jv(&self, x: &[f64], v: &[f64]) -> Vec<f64>;
}

/// Component 0 of `map` for `n` iterates after 1000, and its spectrum over `spectrum_steps`.
pub fn sample_map(map: &dyn Map, n: usize, spectrum_steps: usize) -> (Vec<f64>, Vec<f64>) {
    let d = map.dim();
    let mut x = map.start();
    for _ in 0..1000 {
        x = map.g(&x);
    }
    let mut us = start_vectors(d);
    gram_schmidt(&mut us);
    let mut out = Vec::with_capacity(n);
    let mut sums = vec![0.0; d];
    for i in 0..n.max(spectrum_steps) {
        if i < n {
            out.push(x[0]);
        }
        if i < spectrum_steps {
            for u in us.iter_mut() {
                *u = map.jv(&x, u);
            }
            let r = gram_schmidt(&mut us);
            for j in 0..d {
                sums[j] += r[j].ln();
            }
        }
        x = map.g(&x);
    }
    (
        out,
        sums.iter().map(|s| s / spectrum_steps as f64).collect(),
    )
}

pub struct Henon;
impl Map for Henon {
    fn dim(&self) -> usize {
        2
    }
    fn start(&self) -> Vec<f64> {
        vec![0.1, 0.1]
    }
    fn g(&self, x: &[f64]) -> Vec<f64> {
        vec![1.0 - 1.4 * x[0] * x[0] + x[1], 0.3 * x[0]]
    }
    fn jv(&self, x: &[f64], v: &[f64]) -> Vec<f64> {
        vec![-2.8 * x[0] * v[0] + v[1], 0.3 * v[0]]
    }
}

pub struct Logistic(pub f64);
impl Map for Logistic {
    fn dim(&self) -> usize {
        1
    }
    fn start(&self) -> Vec<f64> {
        vec![0.1234]
    }
    fn g(&self, x: &[f64]) -> Vec<f64> {
        vec![self.0 * x[0] * (1.0 - x[0])]
    }
    fn jv(&self, x: &[f64], v: &[f64]) -> Vec<f64> {
        vec![self.0 * (1.0 - 2.0 * x[0]) * v[0]]
    }
}

/// The generalised Hénon map (Baier and Klein 1990), `x(n+1) = a - x(n-1)^2 - b x(n-2)`, as
/// `(x_n, x_{n-1}, x_{n-2})`: hyperchaotic (two positive exponents) at `a = 1.76, b = 0.1`.
pub struct GeneralisedHenon;
impl Map for GeneralisedHenon {
    fn dim(&self) -> usize {
        3
    }
    fn start(&self) -> Vec<f64> {
        vec![0.1, 0.1, 0.1]
    }
    fn g(&self, x: &[f64]) -> Vec<f64> {
        vec![1.76 - x[1] * x[1] - 0.1 * x[2], x[0], x[1]]
    }
    fn jv(&self, x: &[f64], v: &[f64]) -> Vec<f64> {
        vec![-2.0 * x[1] * v[1] - 0.1 * v[2], v[0], v[1]]
    }
}

/// AR(1) `x(n+1) = phi x(n) + e(n)`, unit Gaussian innovations.
pub fn ar1(n: usize, phi: f64, seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    let mut x = 0.0;
    (0..n + 1000)
        .map(|_| {
            x = phi * x + rng.gauss();
            x
        })
        .skip(1000)
        .collect()
}

/// AR(2) `x(n+1) = a1 x(n) + a2 x(n-1) + e(n)`: with complex roots a noisy oscillation (coloured
/// noise with a spectral peak).
pub fn ar2(n: usize, a1: f64, a2: f64, seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    let (mut x, mut y) = (0.0, 0.0);
    (0..n + 1000)
        .map(|_| {
            let nx = a1 * x + a2 * y + rng.gauss();
            y = x;
            x = nx;
            x
        })
        .skip(1000)
        .collect()
}

pub fn white(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    (0..n).map(|_| rng.gauss()).collect()
}

/// A 2-torus: `sin(t) + 0.7 sin(sqrt(2) t + 0.3)` sampled every `dt` (all exponents zero).
pub fn torus(n: usize, dt: f64) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let t = i as f64 * dt;
            t.sin() + 0.7 * (2f64.sqrt() * t + 0.3).sin()
        })
        .collect()
}

/// The Ikeda map, `z -> 1 + u z exp(i (0.4 - 6 / (1 + |z|^2)))`, `u = 0.9`.
pub struct Ikeda;
impl Map for Ikeda {
    fn dim(&self) -> usize {
        2
    }
    fn start(&self) -> Vec<f64> {
        vec![0.1, 0.1]
    }
    fn g(&self, x: &[f64]) -> Vec<f64> {
        let u = 0.9;
        let t = 0.4 - 6.0 / (1.0 + x[0] * x[0] + x[1] * x[1]);
        let (s, c) = t.sin_cos();
        vec![1.0 + u * (x[0] * c - x[1] * s), u * (x[0] * s + x[1] * c)]
    }
    fn jv(&self, x: &[f64], v: &[f64]) -> Vec<f64> {
        let u = 0.9;
        let r2 = 1.0 + x[0] * x[0] + x[1] * x[1];
        let t = 0.4 - 6.0 / r2;
        let (tx, ty) = (12.0 * x[0] / (r2 * r2), 12.0 * x[1] / (r2 * r2));
        let (s, c) = t.sin_cos();
        let (a, b) = (x[0] * s + x[1] * c, x[0] * c - x[1] * s);
        let j = [
            [u * (c - a * tx), u * (-s - a * ty)],
            [u * (s + b * tx), u * (c + b * ty)],
        ];
        vec![
            j[0][0] * v[0] + j[0][1] * v[1],
            j[1][0] * v[0] + j[1][1] * v[1],
        ]
    }
}
