//! The FitzHugh-Nagumo form, as a capability: [`FhnForm`], and the form's arithmetic that its
//! models' [`NeuronModel`] and [`XppExport`](super::XppExport) impls call.
//!
//! A neuron of this form obeys
//!
//! ```text
//! dv/dt = f(v) - w + I
//! dw/dt = epsilon (v - gamma w + alpha)
//! ```
//!
//! and differs from another of the form only in its fast nonlinearity `f`. A model offers the
//! form through [`NeuronModel::fhn`]; the network's right-hand sides then evaluate it with `f`
//! (for a run of neurons, or for a vector of lanes: [`FhnForm::f_vector`]) and the per-neuron
//! `epsilon`, `gamma`, `alpha`, and step on its corners. The functions below ([`rates`],
//! [`jacobian`], [`equilibria`], [`xpp_neuron`]) are the form's dynamics once, in the operations
//! and order the right-hand sides use, so that a value has the same bits whichever method
//! computed it.

use super::{Equilibrium, NeuronModel, NeuronParams, XppNeuron, bracket_roots};
use crate::simd::{Aligned, Simd};

/// A neuron model of FitzHugh-Nagumo form: its fast nonlinearity `f`, and what the machinery asks
/// of it (its slope, its corners, its value on a vector of lanes).
///
/// Only a model of this form can be asked for `f`: code that needs it reaches it through
/// [`NeuronModel::fhn`] (or, for a kind, [`super::ModelKind::fhn`] and the `fhn` arm of
/// [`crate::with_neuron_model!`]).
///
/// ```
/// use undulate_core::neuron::{Cubic, FhnForm, PiecewiseLinear};
/// // Both curves pass through the same knees.
/// for m in [&Cubic as &dyn FhnForm, &PiecewiseLinear] {
///     assert!((m.f(1.0) - 2.0 / 3.0).abs() < 1e-15);
///     assert!((m.f(-1.0) + 2.0 / 3.0).abs() < 1e-15);
/// }
/// ```
pub trait FhnForm: NeuronModel {
    /// `f(v)`, the fast nonlinearity.
    fn f(&self, v: f64) -> f64;
    /// `df/dv` (for a piecewise-linear curve, the slope of the piece `v` lies on).
    fn df(&self, v: f64) -> f64;
    /// `out[i] = f(v[i])` for a run of neurons sharing this model, with one call where only a
    /// `dyn FhnForm` is at hand.
    fn f_slice(&self, v: &[f64], out: &mut [f64]) {
        for (o, &x) in out.iter_mut().zip(v) {
            *o = self.f(x);
        }
    }
    /// `f` of every lane of a vector of membrane potentials: the same operations in the same
    /// order as [`FhnForm::f`], so that each lane gets `f`'s bits on every instruction set
    /// (the ensemble's right-hand side calls it). The default evaluates [`FhnForm::f`] lane by
    /// lane, which gives those bits too, only slower.
    #[inline(always)]
    fn f_vector<V: Simd>(&self, v: V) -> V
    where
        Self: Sized,
    {
        let mut lanes = Aligned::default();
        v.store(&mut lanes);
        for x in lanes.iter_mut() {
            *x = self.f(*x);
        }
        // SAFETY: a value of `V` exists, so the CPU runs `V`'s instructions.
        unsafe { V::load(&lanes) }
    }
    /// The membrane potentials where `f` has a corner (its slope jumps), highest first; empty
    /// for a smooth `f` (the default). A model with corners has two and writes `f` as a function
    /// of `clamp(v, lowest, highest)` ([`FhnForm::f_clamped`]), so that the integrators can hold
    /// a neuron on one segment between corners and step on the corners exactly.
    fn corners(&self) -> &'static [f64] {
        &[]
    }
    /// `f(v)` with the clamp of `v` to the corners replaced by `clamp(v, lo, hi)`: `lo = -inf,
    /// hi = inf` is the middle segment's line, `lo = hi = c` the outer segment beyond corner `c`.
    /// Only called for models with [`FhnForm::corners`]; a smooth `f` has no clamp to replace
    /// (the default, `f(v)`).
    fn f_clamped(&self, v: f64, _lo: f64, _hi: f64) -> f64 {
        self.f(v)
    }
    /// How much the slope of `f` jumps at its corners (0 for a smooth `f`, the default).
    fn corner_jump(&self) -> f64 {
        0.0
    }
}

/// The form's rates `(dv/dt, dw/dt)` of one neuron of class `p` at `(v, w)` under the input `i`,
/// in the order of the network's right-hand side: `(f(v) + (i - w), epsilon (v - gamma w +
/// alpha))` ([`NeuronModel::rates`] of every model of the form).
#[inline(always)]
pub fn rates<M: FhnForm + ?Sized>(m: &M, p: &NeuronParams, v: f64, w: f64, i: f64) -> (f64, f64) {
    (m.f(v) + (i - w), p.epsilon * (v - p.gamma * w + p.alpha))
}

/// The Jacobian of [`rates`] at `v`, row-major: `[[df/dv, -1], [epsilon, -epsilon gamma]]`
/// (it does not depend on `w`).
pub fn jacobian<M: FhnForm + ?Sized>(m: &M, p: &NeuronParams, v: f64) -> [[f64; 2]; 2] {
    [[m.df(v), -1.0], [p.epsilon, -p.epsilon * p.gamma]]
}

/// Every fixed point of an isolated neuron of class `p` under a constant input `i`, ordered by
/// `v`: `w = (v + alpha)/gamma` and the roots of `f(v) - (v + alpha)/gamma + i`, bracketed on a
/// fine grid over a range that contains them all (outside it the nonlinearity's decreasing outer
/// branches dominate) and refined by bisection to machine precision ([`bracket_roots`]). Each
/// point's Jacobian is the model's own ([`NeuronModel::jacobian`]).
pub fn equilibria<M: FhnForm + ?Sized>(m: &M, p: &NeuronParams, i: f64) -> Vec<Equilibrium> {
    let h = |v: f64| m.f(v) - (v + p.alpha) / p.gamma + i;
    let reach = 10.0 + 2.0 * (p.alpha.abs() + i.abs() * p.gamma.abs()).cbrt().max(1.0) * 4.0;
    bracket_roots(h, -reach, reach)
        .into_iter()
        .map(|v| {
            let w = (v + p.alpha) / p.gamma;
            Equilibrium {
                v,
                w,
                jacobian: m.jacobian(p, v, w),
            }
        })
        .collect()
}

/// The form's equations written for XPPAUT (the comment line of [`XppExport::xpp_form`]).
///
/// [`XppExport::xpp_form`]: super::XppExport::xpp_form
pub const XPP_FORM: &str = "dv/dt = f(v) - w + drive + coupling; dw/dt = eps (v - gam w + alf)";

/// The equations of neuron `i` (network order) of class `p` for XPPAUT, with the parameters
/// `eps<i>`, `gam<i>`, `alf<i>` and `f` the expression `f_of(v)` writes for the variable named
/// `v` ([`XppExport::xpp_neuron`] of every model of the form).
///
/// [`XppExport::xpp_neuron`]: super::XppExport::xpp_neuron
pub fn xpp_neuron(p: &NeuronParams, i: usize, f_of: impl Fn(&str) -> String) -> XppNeuron {
    XppNeuron {
        pars: vec![
            (format!("eps{i}"), p.epsilon),
            (format!("gam{i}"), p.gamma),
            (format!("alf{i}"), p.alpha),
        ],
        dv: format!("{}-w{i}", f_of(&format!("v{i}"))),
        dw: format!("eps{i}*(v{i}-gam{i}*w{i}+alf{i})"),
    }
}
