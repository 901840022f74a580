//! Single-neuron dynamics: the FitzHugh-Nagumo equations with an exchangeable fast nonlinearity.
//!
//! Every neuron obeys
//!
//! ```text
//! dv/dt = f(v) - w + I_syn + I_ext
//! dw/dt = epsilon (v - gamma w + alpha)
//! ```
//!
//! The fast nonlinearity `f` is the one real extension point of the model, so it is a trait,
//! [`NeuronModel`]. Two implementations ship:
//!
//! * [`Cubic`] (`model = "fhn"`): `f(v) = v - v^3/3`, the classical FitzHugh-Nagumo cubic, whose
//!   local minimum and maximum (the "knees") are at `v = -1, f = -2/3` and `v = +1, f = +2/3`.
//! * [`PiecewiseLinear`] (`model = "keener"`): the polygonal curve produced by the saturating op-amp of
//!   Keener's analog neuron, scaled so that its knees sit exactly where the cubic's do:
//!
//!   ```text
//!   f(v) = (2/3) v               for |v| <= 1
//!   f(v) = (2/3) (2 sign(v) - v)  for |v| >  1
//!   ```
//!
//!   The inner and outer slopes are equal and opposite (+2/3 and -2/3), as in the circuit, where the
//!   unsaturated branch draws `(2V - V)/R3` and the saturated one `(Vsat - V)/R3`. Because the knees
//!   coincide, the same `alpha` gives the same oscillatory/excitable split to first approximation: for
//!   this `f` the resting state loses stability exactly when it crosses the knee at `v = -1`, i.e. at
//!   `alpha = 1 - 2 gamma / 3` (0.4667 for gamma = 0.8, the paper's "alpha_0 ~ 0.467").

use crate::simd::Simd;
use serde::{Deserialize, Serialize};
use std::fmt;

/// The fast ("sodium") nonlinearity `f(v)` of a FitzHugh-Nagumo-type neuron.
///
/// Implementations must be cheap and pure. The network's right-hand side calls the built-in models
/// statically, so that `f` inlines into its vector loop; [`NeuronModel::f_slice`] evaluates a whole
/// run of neurons with one call where only a `dyn NeuronModel` is at hand.
///
/// ```
/// use undulate_core::neuron::{Cubic, NeuronModel, PiecewiseLinear};
/// // Both curves pass through the same knees.
/// for m in [&Cubic as &dyn NeuronModel, &PiecewiseLinear] {
///     assert!((m.f(1.0) - 2.0 / 3.0).abs() < 1e-15);
///     assert!((m.f(-1.0) + 2.0 / 3.0).abs() < 1e-15);
/// }
/// ```
pub trait NeuronModel: Send + Sync + fmt::Debug {
    /// The model-file name of this nonlinearity (`"fhn"`, `"keener"`).
    fn name(&self) -> &'static str;
    /// `f(v)`.
    fn f(&self, v: f64) -> f64;
    /// `df/dv` (for the piecewise-linear curve, the slope of the piece `v` lies on).
    fn df(&self, v: f64) -> f64;
    /// `out[i] = f(v[i])` for a run of neurons sharing this model.
    fn f_slice(&self, v: &[f64], out: &mut [f64]) {
        for (o, &x) in out.iter_mut().zip(v) {
            *o = self.f(x);
        }
    }
    /// `f` of every lane of a vector of membrane potentials: the same operations in the same
    /// order as [`NeuronModel::f`], so that each lane gets `f`'s bits on every instruction set
    /// (the ensemble's right-hand side calls it).
    fn f_vector<V: Simd>(&self, v: V) -> V
    where
        Self: Sized;
    /// The membrane potentials where `f` has a corner (its slope jumps), highest first; empty
    /// for a smooth `f` (the default). A model with corners writes `f` as a function of
    /// `clamp(v, lowest, highest)` ([`NeuronModel::f_clamped`]), so that the integrators can hold
    /// a neuron on one segment between corners and step on the corners exactly.
    fn corners(&self) -> &'static [f64] {
        &[]
    }
    /// `f(v)` with the clamp of `v` to the corners replaced by `clamp(v, lo, hi)`: `lo = -inf,
    /// hi = inf` is the middle segment's line, `lo = hi = c` the outer segment beyond corner `c`.
    /// Only called for models with [`NeuronModel::corners`].
    fn f_clamped(&self, v: f64, _lo: f64, _hi: f64) -> f64 {
        self.f(v)
    }
    /// How much the slope of `f` jumps at its corners.
    fn corner_jump(&self) -> f64 {
        0.0
    }
    /// `f(v)` as an XPPAUT expression of the variable named `v`.
    fn xpp(&self, v: &str) -> String;
}

/// Runs `$body` with `$m` bound to the `&'static` [`NeuronModel`] of `$kind` (a [`ModelKind`]),
/// statically typed, so that `$m.f(..)` and `$m.f_vector(..)` inline into the caller's loop.
/// This is where a kind meets its type: a new neuron model is its own type and one line here
/// (plus its variant of [`ModelKind`]).
///
/// ```
/// use undulate_core::neuron::{ModelKind, NeuronModel};
/// let f = |kind: ModelKind, v: f64| undulate_core::with_neuron_model!(kind, |m| m.f(v));
/// assert!((f(ModelKind::Fhn, 1.0) - 2.0 / 3.0).abs() < 1e-15);
/// assert_eq!(f(ModelKind::Keener, 2.0), 0.0);
/// ```
#[macro_export]
macro_rules! with_neuron_model {
    ($kind:expr, |$m:ident| $body:expr) => {
        match $kind {
            $crate::neuron::ModelKind::Fhn => {
                let $m: &'static $crate::neuron::Cubic = &$crate::neuron::Cubic;
                $body
            }
            $crate::neuron::ModelKind::Keener => {
                let $m: &'static $crate::neuron::PiecewiseLinear = &$crate::neuron::PiecewiseLinear;
                $body
            }
        }
    };
}

/// The FitzHugh-Nagumo cubic `f(v) = v - v^3/3`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Cubic;

impl NeuronModel for Cubic {
    fn name(&self) -> &'static str {
        "fhn"
    }
    #[inline]
    fn f(&self, v: f64) -> f64 {
        v - v * v * v * (1.0 / 3.0)
    }
    #[inline]
    fn df(&self, v: f64) -> f64 {
        1.0 - v * v
    }
    fn f_slice(&self, v: &[f64], out: &mut [f64]) {
        for (o, &x) in out.iter_mut().zip(v) {
            *o = x - x * x * x * (1.0 / 3.0);
        }
    }
    #[inline(always)]
    fn f_vector<V: Simd>(&self, x: V) -> V {
        // SAFETY: a value of `V` exists, so the CPU runs `V`'s instructions.
        let third = unsafe { V::splat(1.0 / 3.0) };
        x.sub(x.mul(x).mul(x).mul(third))
    }
    fn xpp(&self, v: &str) -> String {
        format!("{v}-{v}^3/3")
    }
}

/// The piecewise-linear nonlinearity of Keener's op-amp neuron, knees at `(+-1, +-2/3)`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PiecewiseLinear;

impl NeuronModel for PiecewiseLinear {
    fn name(&self) -> &'static str {
        "keener"
    }
    #[inline]
    fn f(&self, v: f64) -> f64 {
        // (2/3) * (v - 2 * (v - clamp(v, -1, 1))) written branch-free so the loop vectorises.
        let c = v.clamp(-1.0, 1.0);
        (2.0 / 3.0) * (2.0 * c - v)
    }
    #[inline]
    fn df(&self, v: f64) -> f64 {
        if v.abs() <= 1.0 {
            2.0 / 3.0
        } else {
            -2.0 / 3.0
        }
    }
    fn f_slice(&self, v: &[f64], out: &mut [f64]) {
        for (o, &x) in out.iter_mut().zip(v) {
            let c = x.clamp(-1.0, 1.0);
            *o = (2.0 / 3.0) * (2.0 * c - x);
        }
    }
    #[inline(always)]
    fn f_vector<V: Simd>(&self, x: V) -> V {
        // SAFETY: a value of `V` exists, so the CPU runs `V`'s instructions.
        let (lo, hi, two, slope) = unsafe {
            (
                V::splat(-1.0),
                V::splat(1.0),
                V::splat(2.0),
                V::splat(2.0 / 3.0),
            )
        };
        let c = x.max(lo).min(hi);
        slope.mul(two.mul(c).sub(x))
    }
    fn corners(&self) -> &'static [f64] {
        &[1.0, -1.0]
    }
    #[inline]
    fn f_clamped(&self, v: f64, lo: f64, hi: f64) -> f64 {
        let c = v.max(lo).min(hi);
        (2.0 / 3.0) * (2.0 * c - v)
    }
    fn corner_jump(&self) -> f64 {
        // The slope jumps from 2/3 to -2/3.
        4.0 / 3.0
    }
    fn xpp(&self, v: &str) -> String {
        format!("(2/3)*(2*max(-1,min(1,{v}))-{v})")
    }
}

/// Which [`NeuronModel`] a neuron uses, as written in a model file (`model = "fhn"` or `"keener"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// The cubic FitzHugh-Nagumo neuron.
    Fhn,
    /// The piecewise-linear Keener (op-amp) neuron.
    Keener,
}

impl ModelKind {
    /// The nonlinearity this kind stands for.
    pub fn nonlinearity(self) -> &'static dyn NeuronModel {
        crate::with_neuron_model!(self, |m| m as &'static dyn NeuronModel)
    }
    /// Every kind, for help texts and "did you mean".
    pub const ALL: [ModelKind; 2] = [ModelKind::Fhn, ModelKind::Keener];
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.nonlinearity().name())
    }
}

/// The parameters of one neuron class (`[neurons.head]`, `[neurons.body]`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NeuronParams {
    /// The fast nonlinearity.
    pub model: ModelKind,
    /// Time-scale ratio of the slow gate to the membrane potential.
    pub epsilon: f64,
    /// Self-inhibition of the slow gate.
    pub gamma: f64,
    /// Offset of the w-nullcline: controls excitability (larger is more excitable, less oscillatory).
    pub alpha: f64,
}

/// A fixed point of an isolated neuron, with its linear stability.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibrium {
    /// Membrane potential.
    pub v: f64,
    /// Slow gate.
    pub w: f64,
    /// The Jacobian `[[df/dv, -1], [epsilon, -epsilon gamma]]` at the point, row-major.
    pub jacobian: [[f64; 2]; 2],
}

impl Equilibrium {
    /// Trace of the Jacobian.
    pub fn trace(&self) -> f64 {
        self.jacobian[0][0] + self.jacobian[1][1]
    }
    /// Determinant of the Jacobian.
    pub fn determinant(&self) -> f64 {
        self.jacobian[0][0] * self.jacobian[1][1] - self.jacobian[0][1] * self.jacobian[1][0]
    }
    /// Linearly stable (both eigenvalues with negative real part).
    pub fn is_stable(&self) -> bool {
        self.trace() < 0.0 && self.determinant() > 0.0
    }
    /// The two eigenvalues as `(re, im)` pairs.
    pub fn eigenvalues(&self) -> [(f64, f64); 2] {
        let tr = self.trace();
        let disc = tr * tr / 4.0 - self.determinant();
        if disc >= 0.0 {
            let s = disc.sqrt();
            [(tr / 2.0 + s, 0.0), (tr / 2.0 - s, 0.0)]
        } else {
            let s = (-disc).sqrt();
            [(tr / 2.0, s), (tr / 2.0, -s)]
        }
    }
}

impl NeuronParams {
    /// The nonlinearity of this class.
    pub fn nonlinearity(&self) -> &'static dyn NeuronModel {
        self.model.nonlinearity()
    }

    /// The right-hand side of the isolated neuron with a constant input current `i`.
    pub fn rhs(&self, v: f64, w: f64, i: f64) -> (f64, f64) {
        (
            self.nonlinearity().f(v) - w + i,
            self.epsilon * (v - self.gamma * w + self.alpha),
        )
    }

    /// The Jacobian of [`NeuronParams::rhs`] at `v`, row-major.
    pub fn jacobian(&self, v: f64) -> [[f64; 2]; 2] {
        [
            [self.nonlinearity().df(v), -1.0],
            [self.epsilon, -self.epsilon * self.gamma],
        ]
    }

    /// Every fixed point of the isolated neuron under a constant current `i`, ordered by `v`.
    ///
    /// Fixed points satisfy `w = (v + alpha)/gamma` and `h(v) = f(v) - (v + alpha)/gamma + i = 0`.
    /// The roots are bracketed on a fine grid over a range that contains them all (outside it the
    /// nonlinearity's decreasing outer branches dominate) and refined by bisection to machine
    /// precision, so the same code serves every [`NeuronModel`].
    pub fn equilibria(&self, i: f64) -> Vec<Equilibrium> {
        let f = self.nonlinearity();
        let h = |v: f64| f.f(v) - (v + self.alpha) / self.gamma + i;
        let reach = 10.0
            + 2.0
                * (self.alpha.abs() + i.abs() * self.gamma.abs())
                    .cbrt()
                    .max(1.0)
                * 4.0;
        // 4000 cells over the range resolve fixed points closer than ~0.01 apart; only a neuron
        // within a hair of a saddle-node fold has closer ones.
        let n = 4_000;
        let mut roots = Vec::new();
        let mut a = -reach;
        let mut ha = h(a);
        for k in 1..=n {
            let b = -reach + 2.0 * reach * k as f64 / n as f64;
            let hb = h(b);
            if ha == 0.0 {
                roots.push(a);
            } else if ha * hb < 0.0 {
                let (mut lo, mut hi, mut hlo) = (a, b, ha);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    let hm = h(mid);
                    if hm == 0.0 {
                        lo = mid;
                        hi = mid;
                        break;
                    }
                    if (hm < 0.0) == (hlo < 0.0) {
                        lo = mid;
                        hlo = hm;
                    } else {
                        hi = mid;
                    }
                }
                roots.push(0.5 * (lo + hi));
            }
            a = b;
            ha = hb;
        }
        roots
            .into_iter()
            .map(|v| Equilibrium {
                v,
                w: (v + self.alpha) / self.gamma,
                jacobian: self.jacobian(v),
            })
            .collect()
    }

    /// The resting state: the stable fixed point with the lowest `v` under current `i`, or, for an
    /// oscillatory neuron without one, its lowest fixed point. `None` only if there is no fixed point
    /// at all (impossible for `gamma > 0`).
    pub fn resting_state(&self, i: f64) -> Option<Equilibrium> {
        let eq = self.equilibria(i);
        eq.iter()
            .copied()
            .find(Equilibrium::is_stable)
            .or_else(|| eq.first().copied())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    fn body() -> NeuronParams {
        NeuronParams {
            model: ModelKind::Fhn,
            epsilon: 0.08,
            gamma: 0.8,
            alpha: 0.47,
        }
    }

    #[test]
    fn cubic_equilibrium_matches_reference() {
        // ../shared/reference/README.md: (-1.0033244817919138, -0.6666556022398923) for alpha 0.47.
        let eq = body().resting_state(0.0).unwrap();
        assert_abs_diff_eq!(eq.v, -1.0033244817919138, epsilon = 1e-13);
        assert_abs_diff_eq!(eq.w, -0.6666556022398923, epsilon = 1e-13);
        // It really is a fixed point.
        let (dv, dw) = body().rhs(eq.v, eq.w, 0.0);
        assert!(dv.abs() < 1e-14 && dw.abs() < 1e-14);
        assert!(eq.is_stable());
    }

    #[test]
    fn cubic_jacobian_is_analytic() {
        let p = body();
        let eq = p.resting_state(0.0).unwrap();
        let j = eq.jacobian;
        assert_abs_diff_eq!(j[0][0], 1.0 - eq.v * eq.v, epsilon = 1e-15);
        assert_eq!(j[0][1], -1.0);
        assert_eq!(j[1][0], 0.08);
        assert_abs_diff_eq!(j[1][1], -0.064, epsilon = 1e-15);
        // Against central differences of the right-hand side.
        let h = 1e-6;
        let (a, _) = p.rhs(eq.v + h, eq.w, 0.0);
        let (b, _) = p.rhs(eq.v - h, eq.w, 0.0);
        assert_abs_diff_eq!((a - b) / (2.0 * h), j[0][0], epsilon = 1e-8);
    }

    #[test]
    fn cubic_hopf_point_is_where_trace_vanishes() {
        // Trace zero at v* = -sqrt(1 - eps gamma); alpha_H = gamma (v* - v*^3/3) - v*.
        let (e, g) = (0.08, 0.8);
        let vs = -(1.0f64 - e * g).sqrt();
        let alpha_h = g * (vs - vs.powi(3) / 3.0) - vs;
        assert_abs_diff_eq!(alpha_h, 0.434975, epsilon = 1e-6);
        let below = NeuronParams {
            alpha: alpha_h - 1e-4,
            ..body()
        };
        let above = NeuronParams {
            alpha: alpha_h + 1e-4,
            ..body()
        };
        assert!(!below.equilibria(0.0)[0].is_stable());
        assert!(above.equilibria(0.0)[0].is_stable());
    }

    #[test]
    fn keener_loses_stability_at_its_knee() {
        let g = 0.8;
        let alpha0 = 1.0 - 2.0 * g / 3.0;
        let mk = |alpha| NeuronParams {
            model: ModelKind::Keener,
            epsilon: 0.08,
            gamma: g,
            alpha,
        };
        let rest = mk(alpha0 + 1e-3).resting_state(0.0).unwrap();
        assert!(rest.v < -1.0 && rest.is_stable());
        let osc = mk(alpha0 - 1e-3).equilibria(0.0);
        assert_eq!(osc.len(), 1);
        assert!(osc[0].v > -1.0 && !osc[0].is_stable());
    }

    #[test]
    fn piecewise_linear_shape() {
        let m = PiecewiseLinear;
        assert_abs_diff_eq!(m.f(0.5), 1.0 / 3.0, epsilon = 1e-15);
        assert_abs_diff_eq!(m.f(2.0), 0.0, epsilon = 1e-15);
        assert_abs_diff_eq!(m.f(-3.0), (2.0 / 3.0) * (-2.0 + 3.0), epsilon = 1e-15);
        let v = [-3.0, -1.0, -0.2, 0.0, 0.7, 1.0, 2.5];
        let mut out = [0.0; 7];
        m.f_slice(&v, &mut out);
        for (x, o) in v.iter().zip(out) {
            assert_eq!(o, m.f(*x));
        }
    }
}
