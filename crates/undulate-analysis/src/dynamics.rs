//! Single-neuron dynamics: equilibria and their stability, the Hopf point, the type of the Hopf
//! bifurcation, and the actual boundary of sustained oscillation in `alpha`.
//!
//! * **Hopf point.** For the cubic `f(v) = v - v^3/3` the trace of the Jacobian,
//!   `f'(v) - epsilon gamma`, vanishes at `v* = -sqrt(1 - epsilon gamma)`, so
//!   `alpha_H = gamma f(v*) - v*` (analytic). For the piecewise-linear `f` the trace jumps from
//!   `-2/3 - epsilon gamma` to `2/3 - epsilon gamma` as the equilibrium crosses the knee `v = -1`:
//!   stability is lost at `alpha = 1 - 2 gamma / 3`, a non-smooth (boundary-equilibrium)
//!   bifurcation, not a Hopf bifurcation.
//! * **Type.** The first Lyapunov coefficient `l1` (Kuznetsov's formula with the second and third
//!   derivatives of `f`): `l1 < 0` supercritical (a small stable cycle is born), `l1 > 0`
//!   subcritical (an unstable cycle; the stable relaxation cycle survives beyond the Hopf point).
//! * **Boundary of sustained oscillation.** A return map on the ray `{w = w*, v > v*}` from the
//!   equilibrium: `P(r)` is where the orbit started at `v* + r` next crosses the ray (upwards).
//!   Fixed points of `P` are limit cycles (stable where `P` crosses the diagonal from above). The
//!   stable cycle is followed in `alpha` by iterating `P` from far out: where its iterates converge
//!   the neuron sustains an oscillation, where they collapse onto the equilibrium it does not. The
//!   boundary (the fold of the cycle branch for the cubic, the knee for the piecewise-linear `f`)
//!   is found by bisection on that test.

use rustfft::num_complex::Complex;
use serde::Serialize;
use undulate_core::neuron::{ModelKind, NeuronParams};
use undulate_core::solver::{CrateIntegrator, Integrator, OdeRhs, SolverSettings, TimeGrid};

/// An equilibrium with its linear stability, for reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EquilibriumReport {
    /// Membrane potential.
    pub v: f64,
    /// Gate.
    pub w: f64,
    /// Trace of the Jacobian.
    pub trace: f64,
    /// Determinant of the Jacobian.
    pub determinant: f64,
    /// Eigenvalues as `[re, im]`.
    pub eigenvalues: [[f64; 2]; 2],
    /// `stable focus`, `unstable node`, `saddle`, ...
    pub kind: String,
    /// Both eigenvalues in the left half-plane.
    pub stable: bool,
}

/// The equilibria of a neuron under current `i`, classified.
pub fn equilibria(p: &NeuronParams, i: f64) -> Vec<EquilibriumReport> {
    p.equilibria(i)
        .into_iter()
        .map(|e| {
            let ev = e.eigenvalues();
            let (tr, det) = (e.trace(), e.determinant());
            let kind = if det < 0.0 {
                "saddle".to_string()
            } else {
                let shape = if ev[0].1 != 0.0 { "focus" } else { "node" };
                let st = if tr < 0.0 {
                    "stable"
                } else if tr > 0.0 {
                    "unstable"
                } else {
                    "neutral"
                };
                format!("{st} {shape}")
            };
            EquilibriumReport {
                v: e.v,
                w: e.w,
                trace: tr,
                determinant: det,
                eigenvalues: [[ev[0].0, ev[0].1], [ev[1].0, ev[1].1]],
                stable: e.is_stable(),
                kind,
            }
        })
        .collect()
}

/// Where the isolated neuron's rest loses stability, in `alpha`, and how.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HopfPoint {
    /// The critical `alpha` (rest stable above it).
    pub alpha: f64,
    /// The equilibrium's `v` there.
    pub v: f64,
    /// Frequency of the linear oscillation there (`sqrt(det)`, radians per time unit).
    pub omega: f64,
    /// First Lyapunov coefficient (`None` for the piecewise-linear `f`, which is not smooth there).
    pub first_lyapunov_coefficient: Option<f64>,
    /// `supercritical`, `subcritical`, or `nonsmooth` (the piecewise-linear knee).
    pub kind: String,
}

/// The first Lyapunov coefficient of a planar Hopf point with linear part `a` and quadratic and
/// cubic terms only in the first equation (`F(x) = A x + B(x, x) / 2 + C(x, x, x) / 6` with
/// `B(x, y) = (f2 x1 y1, 0)`, `C(x, y, z) = (f3 x1 y1 z1, 0)`, `f2 = f''`, `f3 = f'''`), by
/// Kuznetsov's formula (Elements of Applied Bifurcation Theory, eq. 3.20) with his normalisation
/// `<q, q> = <p, q> = 1`, as MatCont reports it. Its sign decides the type.
pub fn first_lyapunov_coefficient(a: [[f64; 2]; 2], f2: f64, f3: f64) -> Option<f64> {
    let tr = a[0][0] + a[1][1];
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    if det <= 0.0 || tr.abs() > 1e-9 * (1.0 + det.abs()) {
        return None;
    }
    let w = det.sqrt();
    let i = Complex::new(0.0, 1.0);
    let c = |x: f64| Complex::new(x, 0.0);
    // A q = i w q: q = (a01, i w - a00) (first row), nonzero since a01 != 0 here.
    if a[0][1] == 0.0 {
        return None;
    }
    let q = [c(a[0][1]), i * w - c(a[0][0])];
    let qn = (q[0].norm_sqr() + q[1].norm_sqr()).sqrt();
    let q = [q[0] / qn, q[1] / qn];
    // A^T p = -i w p: p = (a10, -i w - a00) up to scale (first column of A^T = (a00, a01)).
    let p0 = [c(a[1][0]), -i * w - c(a[0][0])];
    // Normalise <p, q> = conj(p) . q = 1.
    let dot = p0[0].conj() * q[0] + p0[1].conj() * q[1];
    let p = [p0[0] / dot.conj(), p0[1] / dot.conj()];
    let inner = |x: [Complex<f64>; 2]| p[0].conj() * x[0] + p[1].conj() * x[1];
    let b = |x: [Complex<f64>; 2], y: [Complex<f64>; 2]| [c(f2) * x[0] * y[0], c(0.0)];
    let qb = [q[0].conj(), q[1].conj()];
    let solve = |m: [[Complex<f64>; 2]; 2], r: [Complex<f64>; 2]| {
        let d = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        [
            (r[0] * m[1][1] - m[0][1] * r[1]) / d,
            (m[0][0] * r[1] - m[1][0] * r[0]) / d,
        ]
    };
    let am = [[c(a[0][0]), c(a[0][1])], [c(a[1][0]), c(a[1][1])]];
    let s1 = solve(am, b(q, qb));
    let m2 = [
        [c(2.0) * i * w - am[0][0], -am[0][1]],
        [-am[1][0], c(2.0) * i * w - am[1][1]],
    ];
    let s2 = solve(m2, b(q, q));
    let cqqq = [c(f3) * q[0] * q[0] * qb[0], c(0.0)];
    let val = inner(cqqq) - c(2.0) * inner(b(q, s1)) + inner(b(qb, s2));
    Some(val.re / (2.0 * w))
}

/// The point where the neuron's rest loses stability as `alpha` decreases
/// ([`undulate_core::neuron::NeuronModel::hopf_in_alpha`]; `None` for a model without one), with
/// its frequency and, for a smooth model, the first Lyapunov coefficient that tells super- from
/// subcritical.
pub fn hopf_point(p: &NeuronParams) -> Option<HopfPoint> {
    let h = p.nonlinearity().hopf_in_alpha(p)?;
    let a = h.jacobian;
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let (l1, kind) = match h.derivatives {
        Some((f2, f3)) => {
            let l1 = first_lyapunov_coefficient(a, f2, f3);
            let kind = match l1 {
                Some(l) if l < 0.0 => "supercritical",
                Some(l) if l > 0.0 => "subcritical",
                _ => "degenerate",
            };
            (l1, kind)
        }
        None => (None, "nonsmooth"),
    };
    Some(HopfPoint {
        alpha: h.alpha,
        v: h.v,
        omega: det.max(0.0).sqrt(),
        first_lyapunov_coefficient: l1,
        kind: kind.into(),
    })
}

struct Single(NeuronParams, f64);

impl OdeRhs for Single {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (a, b) = self.0.rhs(y[0], y[1], self.1);
        dy[0] = a;
        dy[1] = b;
    }
}

/// The return map on the ray `{w = w*, v > v*}` of one neuron.
pub struct ReturnMap {
    params: NeuronParams,
    current: f64,
    /// The equilibrium the ray starts from.
    pub v_eq: f64,
    /// Its gate.
    pub w_eq: f64,
    settings: SolverSettings,
    /// Longest time to wait for a return.
    pub max_time: f64,
}

impl ReturnMap {
    /// The map for `params` under current `i`; `None` if the neuron has no single equilibrium.
    pub fn new(params: NeuronParams, i: f64) -> Option<ReturnMap> {
        let eq = params.equilibria(i);
        if eq.len() != 1 {
            return None;
        }
        Some(ReturnMap {
            params,
            current: i,
            v_eq: eq[0].v,
            w_eq: eq[0].w,
            settings: SolverSettings {
                rtol: 1e-10,
                atol: 1e-12,
                ..SolverSettings::tight()
            },
            max_time: 40.0 / params.epsilon,
        })
    }

    /// `P(r)` and the return time; `Some((0, t))` when the orbit settled on the equilibrium
    /// without returning, `None` when the solve failed.
    pub fn map(&self, r: f64) -> Option<(f64, f64)> {
        let sys = Single(self.params, self.current);
        let mut y = vec![self.v_eq + r, self.w_eq];
        let chunk = 5.0;
        let samples = 501;
        let mut t0 = 0.0;
        let mut left_ray = false;
        while t0 < self.max_time {
            let s = CrateIntegrator
                .solve(
                    &sys,
                    &y,
                    &TimeGrid::new(t0, t0 + chunk, samples),
                    &self.settings,
                )
                .ok()?;
            let dt = chunk / (samples - 1) as f64;
            for k in 0..samples - 1 {
                let (a, b) = (s.state(k), s.state(k + 1));
                let (ga, gb) = (a[1] - self.w_eq, b[1] - self.w_eq);
                if ga > 0.0 {
                    left_ray = true;
                }
                // An upward crossing of w = w* (after the orbit has gone round, i.e. been below).
                if left_ray && ga < 0.0 && gb >= 0.0 {
                    let x = a[0] + (b[0] - a[0]) * (-ga) / (gb - ga);
                    if x > self.v_eq {
                        let (va, vb) = self.refine(a, b, dt);
                        return Some((va - self.v_eq, t0 + (k as f64 + vb) * dt));
                    }
                }
            }
            y.copy_from_slice(s.state(samples - 1));
            // Settled: the orbit has collapsed onto the equilibrium (a node never returns).
            if (y[0] - self.v_eq).abs() < 1e-9 && (y[1] - self.w_eq).abs() < 1e-9 {
                return Some((0.0, t0 + chunk));
            }
            t0 += chunk;
        }
        let dist = ((y[0] - self.v_eq).powi(2) + (y[1] - self.w_eq).powi(2)).sqrt();
        (dist < 1e-4 * (1.0 + r)).then_some((0.0, self.max_time))
    }

    /// Cubic Hermite refinement of the crossing of `w = w*` between two samples; returns `(v, s)`.
    fn refine(&self, a: &[f64], b: &[f64], h: f64) -> (f64, f64) {
        let (fa, fb) = (
            self.params.rhs(a[0], a[1], self.current),
            self.params.rhs(b[0], b[1], self.current),
        );
        let herm = |x0: f64, x1: f64, m0: f64, m1: f64, s: f64| {
            let (s2, s3) = (s * s, s * s * s);
            (2.0 * s3 - 3.0 * s2 + 1.0) * x0
                + (s3 - 2.0 * s2 + s) * h * m0
                + (-2.0 * s3 + 3.0 * s2) * x1
                + (s3 - s2) * h * m1
        };
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if herm(a[1], b[1], fa.1, fb.1, mid) < self.w_eq {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let s = 0.5 * (lo + hi);
        (herm(a[0], b[0], fa.0, fb.0, s), s)
    }
}

/// A limit cycle found on the return map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Cycle {
    /// Distance from the equilibrium along the ray.
    pub r: f64,
    /// Period.
    pub period: f64,
    /// Stable (an attracting fixed point of the map).
    pub stable: bool,
}

/// The limit cycles around the single equilibrium of `params` (fixed points of the return map,
/// bracketed on a grid of `r` and refined by bisection).
pub fn limit_cycles(params: &NeuronParams, r_max: f64, grid: usize) -> Vec<Cycle> {
    let Some(map) = ReturnMap::new(*params, 0.0) else {
        return Vec::new();
    };
    let h = |r: f64| map.map(r).map(|(p, t)| (p - r, t));
    let mut out = Vec::new();
    let rs: Vec<f64> = (1..=grid)
        .map(|k| r_max * (k as f64 / grid as f64).powi(2))
        .collect();
    let vals: Vec<Option<(f64, f64)>> = rs.iter().map(|&r| h(r)).collect();
    for k in 0..rs.len() - 1 {
        let (Some((ha, _)), Some((hb, _))) = (vals[k], vals[k + 1]) else {
            continue;
        };
        if (ha > 0.0) != (hb > 0.0) {
            let (mut lo, mut hi, mut hlo) = (rs[k], rs[k + 1], ha);
            for _ in 0..50 {
                let mid = 0.5 * (lo + hi);
                let Some((hm, _)) = h(mid) else { break };
                if (hm > 0.0) == (hlo > 0.0) {
                    lo = mid;
                    hlo = hm;
                } else {
                    hi = mid;
                }
            }
            let r = 0.5 * (lo + hi);
            if let Some((_, period)) = h(r) {
                out.push(Cycle {
                    r,
                    period,
                    stable: ha > 0.0,
                });
            }
        }
    }
    out
}

/// Follows the return map from `r0` (an orbit far out, which relaxes onto the outermost cycle):
/// the stable cycle's `r` when the iterates converge to a fixed point, `None` when they collapse
/// onto the equilibrium (or the budget of `max_iter` returns runs out before either).
pub fn stable_cycle(params: &NeuronParams, r0: f64, max_iter: usize) -> Option<f64> {
    let map = ReturnMap::new(*params, 0.0)?;
    let mut r = r0;
    for _ in 0..max_iter {
        let (p, _) = map.map(r)?;
        if !(p > 1e-7) {
            return None;
        }
        if (p - r).abs() <= 1e-11 * (1.0 + r) {
            return Some(p);
        }
        r = p;
    }
    None
}

/// The largest `alpha` with a sustained (stable) oscillation of the isolated neuron, by bisection
/// between `lo` (oscillating) and `hi` (not) to `tol`. "Oscillating" means the return map's iterates,
/// started far out (`r = 1`), converge onto a cycle instead of collapsing onto the equilibrium; this
/// follows the outermost stable cycle to the fold where it meets the unstable one. Near the fold the
/// map's multiplier tends to 1 and the iterates linger, so at most 2000 returns are followed.
pub fn oscillation_boundary(params: &NeuronParams, lo: f64, hi: f64, tol: f64) -> Option<f64> {
    let osc = |alpha: f64| stable_cycle(&NeuronParams { alpha, ..*params }, 1.0, 2000).is_some();
    let (mut lo, mut hi) = (lo, hi);
    if !osc(lo) || osc(hi) {
        return None;
    }
    while hi - lo > tol {
        let mid = 0.5 * (lo + hi);
        // A tolerance below the spacing of doubles at the boundary ends where the interval
        // cannot halve any more.
        if mid <= lo || mid >= hi {
            break;
        }
        if osc(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Everything `undulate dynamics` reports about one neuron class.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DynamicsReport {
    /// `fhn` or `keener`.
    pub model: ModelKind,
    /// Parameters analysed.
    pub epsilon: f64,
    /// Parameters analysed.
    pub gamma: f64,
    /// The class's own `alpha`.
    pub alpha: f64,
    /// Equilibria at the class's `alpha`.
    pub equilibria: Vec<EquilibriumReport>,
    /// Where rest loses stability (analytic).
    pub hopf_alpha: Option<f64>,
    /// `supercritical`, `subcritical` or `nonsmooth`.
    pub hopf_type: Option<String>,
    /// First Lyapunov coefficient at the Hopf point (cubic only).
    pub first_lyapunov_coefficient: Option<f64>,
    /// The knee value `1 - 2 gamma / 3` (the paper's `alpha_0 ~ 0.467` for gamma 0.8).
    pub knee_alpha: f64,
    /// The largest `alpha` with a stable oscillation (return map).
    pub oscillation_boundary_alpha: Option<f64>,
    /// Whether the class's own `alpha` oscillates in isolation.
    pub oscillates: bool,
    /// Limit cycles at the class's `alpha` (return-map fixed points).
    pub cycles: Vec<Cycle>,
    /// Bistable window `[hopf_alpha, oscillation_boundary_alpha]` when the boundary lies above the
    /// Hopf point (rest and oscillation coexist there).
    pub bistable: Option<[f64; 2]>,
}

/// Analyses one neuron class; `tol` is the precision of the boundary in `alpha`.
///
/// ```
/// use undulate_analysis::dynamics::report;
/// use undulate_core::neuron::{ModelKind, NeuronParams};
/// let p = NeuronParams { model: ModelKind::Fhn, epsilon: 0.08, gamma: 0.8, alpha: 0.47, morris_lecar: None };
/// let r = report(&p, 1e-3);
/// assert!((r.hopf_alpha.unwrap() - 0.434975).abs() < 1e-6);
/// ```
pub fn report(p: &NeuronParams, tol: f64) -> DynamicsReport {
    let hopf = hopf_point(p);
    let knee = 1.0 - 2.0 * p.gamma / 3.0;
    let h = hopf.as_ref().map(|h| h.alpha);
    let boundary = h.and_then(|h| oscillation_boundary(p, h - 0.05, h.max(knee) + 0.2, tol));
    let cycles = if p.equilibria(0.0).len() == 1 {
        limit_cycles(p, 3.5, 60)
    } else {
        Vec::new()
    };
    let oscillates = stable_cycle(p, 1.0, 2000).is_some() || h.is_some_and(|h| p.alpha < h);
    DynamicsReport {
        model: p.model,
        epsilon: p.epsilon,
        gamma: p.gamma,
        alpha: p.alpha,
        equilibria: equilibria(p, 0.0),
        hopf_alpha: h,
        hopf_type: hopf.as_ref().map(|h| h.kind.clone()),
        first_lyapunov_coefficient: hopf.as_ref().and_then(|h| h.first_lyapunov_coefficient),
        knee_alpha: knee,
        oscillation_boundary_alpha: boundary,
        oscillates,
        cycles,
        bistable: match (h, boundary) {
            (Some(h), Some(b)) if b > h + tol => Some([h, b]),
            _ => None,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lyapunov_coefficient_of_textbook_systems() {
        // x' = -y + c x^3, y' = x: averaging gives r' = (3c/8) r^3 (Guckenheimer-Holmes'
        // a = f_xxx / 16); with Kuznetsov's normalisation <q, q> = 1 the radius is |x| / sqrt 2,
        // so l1 = 2 a / omega = 0.75 c.
        let rot = [[0.0, -1.0], [1.0, 0.0]];
        let l = first_lyapunov_coefficient(rot, 0.0, 6.0).unwrap();
        assert!((l - 0.75).abs() < 1e-12, "{l}");
        // x' = -y + x^2, y' = x is reversible (a centre): l1 = 0.
        let l = first_lyapunov_coefficient(rot, 2.0, 0.0).unwrap();
        assert!(l.abs() < 1e-12, "{l}");
        // Scaling time by omega scales l1 by 1/omega: x' = -2y + 2c x^3, y' = 2x.
        let l = first_lyapunov_coefficient([[0.0, -2.0], [2.0, 0.0]], 0.0, 12.0).unwrap();
        assert!((l - 0.75).abs() < 1e-12, "{l}");
    }

    #[test]
    fn cubic_hopf_point_is_analytic() {
        let hp = hopf_point(&NeuronParams {
            model: ModelKind::Fhn,
            epsilon: 0.08,
            gamma: 0.8,
            alpha: 0.4,
            morris_lecar: None,
        })
        .unwrap();
        assert!((hp.alpha - 0.434975).abs() < 1e-6);
    }
}
