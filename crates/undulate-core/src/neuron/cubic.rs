//! The FitzHugh-Nagumo cubic ([`Cubic`], `model = "fhn"`): `f(v) = v - v^3/3`, whose local
//! minimum and maximum (the "knees") are at `v = -1, f = -2/3` and `v = +1, f = +2/3`.

use super::fhn_form::{self, FhnForm};
use super::{AlphaHopf, Equilibrium, NeuronModel, NeuronParams, XppExport, XppNeuron};
use crate::simd::Simd;

/// The FitzHugh-Nagumo cubic `f(v) = v - v^3/3`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Cubic;

impl FhnForm for Cubic {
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
}

impl NeuronModel for Cubic {
    fn name(&self) -> &'static str {
        "fhn"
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
        // The trace 1 - v^2 - epsilon gamma vanishes at v* = -sqrt(1 - epsilon gamma), the rest
        // state when alpha = gamma f(v*) - v*.
        let (e, g) = (p.epsilon, p.gamma);
        if !(e * g < 1.0) {
            return None;
        }
        let v = -(1.0 - e * g).sqrt();
        let alpha = g * (v - v * v * v / 3.0) - v;
        let a = [[1.0 - v * v, -1.0], [e, -e * g]];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if det <= 0.0 {
            return None;
        }
        // f'' = -2v, f''' = -2.
        Some(AlphaHopf {
            alpha,
            v,
            jacobian: a,
            derivatives: Some((-2.0 * v, -2.0)),
        })
    }
}

impl XppExport for Cubic {
    fn xpp_neuron(&self, p: &NeuronParams, i: usize) -> XppNeuron {
        fhn_form::xpp_neuron(p, i, |v| format!("{v}-{v}^3/3"))
    }
    fn xpp_form(&self) -> &'static str {
        fhn_form::XPP_FORM
    }
}
