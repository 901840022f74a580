//! The piecewise-linear nonlinearity of Keener's analog neuron ([`PiecewiseLinear`],
//! `model = "keener"`): the polygonal curve produced by the saturating op-amp, scaled so that its
//! knees sit exactly where the cubic's do:
//!
//! ```text
//! f(v) = (2/3) v               for |v| <= 1
//! f(v) = (2/3) (2 sign(v) - v)  for |v| >  1
//! ```
//!
//! The inner and outer slopes are equal and opposite (+2/3 and -2/3), as in the circuit, where the
//! unsaturated branch draws `(2V - V)/R3` and the saturated one `(Vsat - V)/R3`. Because the knees
//! coincide, the same `alpha` gives the same oscillatory/excitable split to first approximation:
//! for this `f` the resting state loses stability exactly when it crosses the knee at `v = -1`,
//! i.e. at `alpha = 1 - 2 gamma / 3` (0.4667 for gamma = 0.8, the paper's "alpha_0 ~ 0.467").

use super::fhn_form::{self, FhnForm};
use super::{AlphaHopf, Equilibrium, NeuronModel, NeuronParams, XppExport, XppNeuron};
use crate::simd::Simd;

/// The piecewise-linear nonlinearity of Keener's op-amp neuron, knees at `(+-1, +-2/3)`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PiecewiseLinear;

impl FhnForm for PiecewiseLinear {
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
}

impl NeuronModel for PiecewiseLinear {
    fn name(&self) -> &'static str {
        "keener"
    }
    fn fhn(&self) -> Option<&dyn FhnForm> {
        Some(self)
    }
    #[inline(always)]
    fn rates(&self, p: &NeuronParams, v: f64, w: f64, i: f64) -> (f64, f64) {
        fhn_form::rates(self, p, v, w, i)
    }
    fn jacobian(&self, p: &NeuronParams, v: f64, _w: f64) -> [[f64; 2]; 2] {
        fhn_form::jacobian(self, p, v)
    }
    fn equilibria(&self, p: &NeuronParams, i: f64) -> Vec<Equilibrium> {
        fhn_form::equilibria(self, p, i)
    }
    fn hopf_in_alpha(&self, p: &NeuronParams) -> Option<AlphaHopf> {
        // The equilibrium sits on the knee v = -1, w = f(-1) = -2/3: alpha = gamma w - v.
        let (e, g) = (p.epsilon, p.gamma);
        Some(AlphaHopf {
            alpha: 1.0 - 2.0 * g / 3.0,
            v: -1.0,
            jacobian: [[2.0 / 3.0, -1.0], [e, -e * g]],
            derivatives: None,
        })
    }
}

impl XppExport for PiecewiseLinear {
    fn xpp_neuron(&self, p: &NeuronParams, i: usize) -> XppNeuron {
        fhn_form::xpp_neuron(p, i, |v| format!("(2/3)*(2*max(-1,min(1,{v}))-{v})"))
    }
    fn xpp_form(&self) -> &'static str {
        fhn_form::XPP_FORM
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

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
