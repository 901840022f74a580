//! Single-neuron dynamics: what every neuron model has ([`NeuronModel`]), the capabilities some
//! have ([`FhnForm`], the FitzHugh-Nagumo form), and the XPPAUT export every one offers
//! ([`XppExport`]).
//!
//! Most neurons here are of FitzHugh-Nagumo form ([`fhn_form`]),
//!
//! ```text
//! dv/dt = f(v) - w + I_syn + I_ext
//! dw/dt = epsilon (v - gamma w + alpha)
//! ```
//!
//! with an exchangeable fast nonlinearity `f`. Two such models ship: [`Cubic`] (`model = "fhn"`,
//! `f(v) = v - v^3/3`, the classical FitzHugh-Nagumo cubic) and [`PiecewiseLinear`]
//! (`model = "keener"`, the saturating op-amp of Keener's analog neuron, with its knees where the
//! cubic's are). A third is not of that form: [`MorrisLecar`] (`model = "morris_lecar"`), the
//! reduced two-variable Morris-Lecar neuron in mV and ms, whose slow variable has its own rate.
//!
//! The split follows what the machinery asks. Every model has a name, its rates
//! ([`NeuronModel::rates`]), their Jacobian, its fixed points and, where it has one, its Hopf
//! point in `alpha`: that is [`NeuronModel`]. Only a model of FitzHugh-Nagumo form has an `f`,
//! and with it a slope, corners to step on and a vector form the ensemble inlines: that is the
//! capability [`FhnForm`], which a model offers through [`NeuronModel::fhn`] (`None` for
//! Morris-Lecar), as an ODE crate's equations offer an optional mass matrix or root function
//! through an accessor that returns an `Option`. Code that needs `f` branches on the capability
//! (`if let Some(f) = model.fhn()`), so a model of another form cannot be asked for one; where
//! the network's right-hand sides run a kind statically, [`crate::with_neuron_model!`] gives the
//! FitzHugh-Nagumo-form kinds and the others to different arms. The form's arithmetic (rates,
//! Jacobian, fixed points, XPPAUT equations) is written once, in [`fhn_form`], and the models of
//! the form call it, in the operations and order the right-hand sides use, so a value has the
//! same bits whichever path computed it. XPPAUT export is its own trait, [`XppExport`], a
//! supertrait of [`NeuronModel`] because `undulate xpp` writes any network.
//!
//! A new model is its own file, its [`ModelKind`] variant and one line of
//! [`crate::with_neuron_model!`] (in the arm of its form).

use serde::{Deserialize, Serialize};
use std::fmt;

mod cubic;
pub mod fhn_form;
mod keener;
mod morris_lecar;
pub use cubic::Cubic;
pub use fhn_form::FhnForm;
pub use keener::PiecewiseLinear;
pub(crate) use morris_lecar::RANGES as MORRIS_LECAR_RANGES;
pub use morris_lecar::{MorrisLecar, MorrisLecarParams};

/// A neuron model: what every model has, whatever its form. The rates of one neuron's membrane
/// potential `v` and slow variable `w`, their Jacobian, the neuron's fixed points and its Hopf
/// point in `alpha`, and the capabilities it offers ([`NeuronModel::fhn`]); its XPPAUT equations
/// come with it ([`XppExport`]).
///
/// Implementations must be cheap and pure. The network's right-hand side calls the built-in models
/// statically ([`crate::with_neuron_model!`]), so that `f` inlines into its vector loop, and
/// evaluates a model without the FitzHugh-Nagumo form lane by lane through
/// [`NeuronModel::rates`].
///
/// A model of FitzHugh-Nagumo form supplies its `f` and `df` ([`FhnForm`]); its dynamics and its
/// XPPAUT equations are the form's ([`fhn_form`]):
///
/// ```
/// use undulate_core::neuron::fhn_form::{self, FhnForm};
/// use undulate_core::neuron::{
///     Equilibrium, ModelKind, NeuronModel, NeuronParams, XppExport, XppNeuron,
/// };
///
/// /// A steeper cubic, f(v) = 3v/2 - v^3/2, with its knees at (+-1, +-1).
/// #[derive(Debug)]
/// struct Steep;
///
/// impl FhnForm for Steep {
///     fn f(&self, v: f64) -> f64 {
///         1.5 * v - 0.5 * v * v * v
///     }
///     fn df(&self, v: f64) -> f64 {
///         1.5 - 1.5 * v * v
///     }
/// }
///
/// impl NeuronModel for Steep {
///     fn name(&self) -> &'static str {
///         "steep"
///     }
///     fn fhn(&self) -> Option<&dyn FhnForm> {
///         Some(self)
///     }
///     fn rates(&self, p: &NeuronParams, v: f64, w: f64, i: f64) -> (f64, f64) {
///         fhn_form::rates(self, p, v, w, i)
///     }
///     fn jacobian(&self, p: &NeuronParams, v: f64, _w: f64) -> [[f64; 2]; 2] {
///         fhn_form::jacobian(self, p, v)
///     }
///     fn equilibria(&self, p: &NeuronParams, i: f64) -> Vec<Equilibrium> {
///         fhn_form::equilibria(self, p, i)
///     }
/// }
///
/// impl XppExport for Steep {
///     fn xpp_neuron(&self, p: &NeuronParams, i: usize) -> XppNeuron {
///         fhn_form::xpp_neuron(p, i, |v| format!("1.5*{v}-0.5*{v}^3"))
///     }
///     fn xpp_form(&self) -> &'static str {
///         fhn_form::XPP_FORM
///     }
/// }
///
/// // epsilon, gamma and alpha of a class (its `model` is not read here).
/// let p = NeuronParams { model: ModelKind::Fhn, epsilon: 0.08, gamma: 0.8, alpha: 0.7, morris_lecar: None };
/// let rest = Steep.equilibria(&p, 0.0);
/// assert_eq!(rest.len(), 1);
/// assert!(rest[0].v < -1.0 && rest[0].is_stable());
/// let (dv, dw) = Steep.rates(&p, rest[0].v, rest[0].w, 0.0);
/// assert!(dv.abs() < 1e-12 && dw.abs() < 1e-12);
/// // Code that needs f asks for the capability.
/// let m: &dyn NeuronModel = &Steep;
/// assert_eq!(m.fhn().map(|f| f.f(1.0)), Some(1.0));
/// assert_eq!(m.xpp_neuron(&p, 3).dv, "1.5*v3-0.5*v3^3-w3");
/// ```
///
/// A model of another form ([`MorrisLecar`]) writes its own `rates`, `jacobian`, `equilibria`
/// ([`bracket_roots`] finds the roots of a one-variable function) and XPPAUT equations, and
/// answers `None` from [`NeuronModel::fhn`].
pub trait NeuronModel: XppExport + Send + Sync + fmt::Debug {
    /// The model-file name of this model (`"fhn"`, `"keener"`, `"morris_lecar"`).
    fn name(&self) -> &'static str;
    /// The model as one of FitzHugh-Nagumo form, `dv/dt = f(v) - w + I` and
    /// `dw/dt = epsilon (v - gamma w + alpha)`, or `None` for a model of another form. The
    /// right-hand sides evaluate a model of the form with its `f` ([`FhnForm`]) and the
    /// per-neuron `epsilon`, `gamma`, `alpha`, and step on its corners; any other model through
    /// [`NeuronModel::rates`].
    fn fhn(&self) -> Option<&dyn FhnForm>;
    /// The rates `(dv/dt, dw/dt)` of one neuron of class `p` at `(v, w)` under the input `i`
    /// (its constant drive, in units of `dv/dt`; the network adds the couplings to `dv/dt`
    /// after). For the FitzHugh-Nagumo form [`fhn_form::rates`].
    fn rates(&self, p: &NeuronParams, v: f64, w: f64, i: f64) -> (f64, f64);
    /// The Jacobian of [`NeuronModel::rates`] in `(v, w)` at `(v, w)`, row-major. For the
    /// FitzHugh-Nagumo form [`fhn_form::jacobian`].
    fn jacobian(&self, p: &NeuronParams, v: f64, w: f64) -> [[f64; 2]; 2];
    /// Every fixed point of an isolated neuron of class `p` under a constant input `i`, ordered
    /// by `v`. For the FitzHugh-Nagumo form [`fhn_form::equilibria`].
    fn equilibria(&self, p: &NeuronParams, i: f64) -> Vec<Equilibrium>;
    /// Where the resting state of a neuron of class `p` loses stability as `alpha` decreases, for
    /// the models that have such a point (`None`, the default, for the others).
    fn hopf_in_alpha(&self, _p: &NeuronParams) -> Option<AlphaHopf> {
        None
    }
}

/// A neuron model's equations for XPPAUT (`undulate xpp`), its state variables named `v<i>` and
/// `w<i>`.
pub trait XppExport {
    /// The equations of neuron `i` (network order) of class `p`. For the FitzHugh-Nagumo form
    /// [`fhn_form::xpp_neuron`], with the parameters `eps<i>`, `gam<i>`, `alf<i>`.
    fn xpp_neuron(&self, p: &NeuronParams, i: usize) -> XppNeuron;
    /// The model's equations in one comment line of the `.ode` file, the same for every model of
    /// one form (for the FitzHugh-Nagumo form [`fhn_form::XPP_FORM`]), so that a file names each
    /// form once.
    fn xpp_form(&self) -> &'static str;
}

/// One neuron's equations for XPPAUT ([`XppExport::xpp_neuron`]).
#[derive(Debug, Clone, PartialEq)]
pub struct XppNeuron {
    /// Its parameters, name and value, in the order they are declared.
    pub pars: Vec<(String, f64)>,
    /// `dv/dt` of the isolated neuron without its drive and couplings (which the exporter adds).
    pub dv: String,
    /// `dw/dt`.
    pub dw: String,
}

/// The point where the resting state of a neuron loses stability as `alpha` decreases
/// ([`NeuronModel::hopf_in_alpha`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlphaHopf {
    /// The `alpha` at which it happens.
    pub alpha: f64,
    /// The membrane potential of the equilibrium there.
    pub v: f64,
    /// The Jacobian of the rates at that equilibrium, row-major.
    pub jacobian: [[f64; 2]; 2],
    /// The second and third derivatives of `f` at `v` for a smooth model (a Hopf bifurcation,
    /// whose first Lyapunov coefficient they give); `None` where the equilibrium crosses a corner
    /// of `f` (nonsmooth).
    pub derivatives: Option<(f64, f64)>,
}

/// The roots of `h` on `[lo, hi]`, ordered: sign changes bracketed on 4000 equal cells and
/// refined by bisection to machine precision (exact zeros at a cell's edge included). 4000 cells
/// resolve roots closer than a 4000th of the range apart; only a neuron within a hair of a
/// saddle-node fold has closer ones.
pub fn bracket_roots(h: impl Fn(f64) -> f64, lo: f64, hi: f64) -> Vec<f64> {
    let n = 4_000;
    let mut roots = Vec::new();
    let mut a = lo;
    let mut ha = h(a);
    for k in 1..=n {
        let b = lo + (hi - lo) * k as f64 / n as f64;
        let hb = h(b);
        if ha == 0.0 {
            roots.push(a);
        } else if hb != 0.0 && (ha < 0.0) != (hb < 0.0) {
            // Signs compared, not the product: the product of two tiny values underflows to 0
            // and would hide the root (alpha = 5e-324 puts h(0) at -5e-324).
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
}

/// Runs a body with a name bound to the `&'static` model of `kind` (a [`ModelKind`]), statically
/// typed, so that `m.f(..)` and `m.f_vector(..)` inline into the caller's loop. This is where a
/// kind meets its type: a new neuron model is its own type and one line here, in the arm of its
/// form (plus its variant of [`ModelKind`]).
///
/// `with_neuron_model!(kind, |m| body)` runs `body` for any model (it may use [`NeuronModel`]
/// only); `with_neuron_model!(kind, fhn = |m| a, other = |m| b)` runs `a` for a model of
/// FitzHugh-Nagumo form (where `m` is an [`FhnForm`]) and `b` for the others.
///
/// ```
/// use undulate_core::neuron::{FhnForm, ModelKind, NeuronModel};
/// let f = |kind: ModelKind, v: f64| {
///     undulate_core::with_neuron_model!(kind, fhn = |m| Some(m.f(v)), other = |_m| None)
/// };
/// assert!((f(ModelKind::Fhn, 1.0).unwrap() - 2.0 / 3.0).abs() < 1e-15);
/// assert_eq!(f(ModelKind::Keener, 2.0), Some(0.0));
/// assert_eq!(f(ModelKind::MorrisLecar, 2.0), None);
/// let name = |kind: ModelKind| undulate_core::with_neuron_model!(kind, |m| m.name());
/// assert_eq!(name(ModelKind::MorrisLecar), "morris_lecar");
/// ```
#[macro_export]
macro_rules! with_neuron_model {
    ($kind:expr, |$m:ident| $body:expr) => {
        $crate::with_neuron_model!($kind, fhn = |$m| $body, other = |$m| $body)
    };
    ($kind:expr, fhn = |$f:ident| $fhn:expr, other = |$o:ident| $other:expr) => {
        match $kind {
            $crate::neuron::ModelKind::Fhn => {
                let $f: &'static $crate::neuron::Cubic = &$crate::neuron::Cubic;
                $fhn
            }
            $crate::neuron::ModelKind::Keener => {
                let $f: &'static $crate::neuron::PiecewiseLinear = &$crate::neuron::PiecewiseLinear;
                $fhn
            }
            $crate::neuron::ModelKind::MorrisLecar => {
                let $o: &'static $crate::neuron::MorrisLecar = &$crate::neuron::MorrisLecar;
                $other
            }
        }
    };
}

/// Which [`NeuronModel`] a neuron uses, as written in a model file (`model = "fhn"`, `"keener"`
/// or `"morris_lecar"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// The cubic FitzHugh-Nagumo neuron.
    Fhn,
    /// The piecewise-linear Keener (op-amp) neuron.
    Keener,
    /// The reduced two-variable Morris-Lecar neuron ([`MorrisLecar`]).
    #[serde(rename = "morris_lecar")]
    MorrisLecar,
}

impl ModelKind {
    /// The model this kind stands for.
    pub fn nonlinearity(self) -> &'static dyn NeuronModel {
        crate::with_neuron_model!(self, |m| m as &'static dyn NeuronModel)
    }
    /// This kind's model as one of FitzHugh-Nagumo form ([`NeuronModel::fhn`]), or `None`,
    /// resolved statically (by the arm of [`crate::with_neuron_model!`] the kind sits in).
    #[inline(always)]
    pub fn fhn(self) -> Option<&'static dyn FhnForm> {
        crate::with_neuron_model!(
            self,
            fhn = |m| Some(m as &'static dyn FhnForm),
            other = |_m| None
        )
    }
    /// Every kind, for help texts and "did you mean".
    pub const ALL: [ModelKind; 3] = [ModelKind::Fhn, ModelKind::Keener, ModelKind::MorrisLecar];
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
    /// The neuron model (for the FitzHugh-Nagumo form, its fast nonlinearity).
    pub model: ModelKind,
    /// Time-scale ratio of the slow gate to the membrane potential (FitzHugh-Nagumo form).
    pub epsilon: f64,
    /// Self-inhibition of the slow gate (FitzHugh-Nagumo form).
    pub gamma: f64,
    /// Offset of the w-nullcline: controls excitability (larger is more excitable, less
    /// oscillatory; FitzHugh-Nagumo form).
    pub alpha: f64,
    /// The Morris-Lecar parameters (`[neurons.NAME.morris_lecar]`), only for
    /// `model = "morris_lecar"`; `None` there stands for [`MorrisLecarParams::default`] (Rinzel
    /// and Ermentrout's), and a loaded model always has them written out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub morris_lecar: Option<MorrisLecarParams>,
}

/// A fixed point of an isolated neuron, with its linear stability.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibrium {
    /// Membrane potential.
    pub v: f64,
    /// Slow gate.
    pub w: f64,
    /// The Jacobian of the rates at the point ([`NeuronModel::jacobian`]; for the
    /// FitzHugh-Nagumo form `[[df/dv, -1], [epsilon, -epsilon gamma]]`), row-major.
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
    /// The model of this class.
    pub fn nonlinearity(&self) -> &'static dyn NeuronModel {
        self.model.nonlinearity()
    }

    /// The Morris-Lecar parameters in force ([`NeuronParams::morris_lecar`], or the defaults).
    pub fn morris_lecar(&self) -> MorrisLecarParams {
        self.morris_lecar.unwrap_or_default()
    }

    /// The right-hand side of the isolated neuron with a constant input current `i`.
    pub fn rhs(&self, v: f64, w: f64, i: f64) -> (f64, f64) {
        let m = self.nonlinearity();
        match m.fhn() {
            Some(m) => (
                m.f(v) - w + i,
                self.epsilon * (v - self.gamma * w + self.alpha),
            ),
            None => m.rates(self, v, w, i),
        }
    }

    /// The Jacobian of [`NeuronParams::rhs`] at `v`, row-major, for the FitzHugh-Nagumo form
    /// (where it does not depend on `w`); [`NeuronParams::jacobian_at`] for any model.
    pub fn jacobian(&self, v: f64) -> [[f64; 2]; 2] {
        self.nonlinearity().jacobian(self, v, 0.0)
    }

    /// The Jacobian of [`NeuronParams::rhs`] at `(v, w)`, row-major.
    pub fn jacobian_at(&self, v: f64, w: f64) -> [[f64; 2]; 2] {
        self.nonlinearity().jacobian(self, v, w)
    }

    /// Every fixed point of the isolated neuron under a constant current `i`, ordered by `v`
    /// ([`NeuronModel::equilibria`]), so the same code serves every model.
    pub fn equilibria(&self, i: f64) -> Vec<Equilibrium> {
        self.nonlinearity().equilibria(self, i)
    }

    /// A key of every parameter's bits besides `epsilon`, `gamma` and `alpha`: the model's number
    /// for the FitzHugh-Nagumo-form models, mixed with the Morris-Lecar parameters for
    /// `morris_lecar`, so that caches of resting states can tell classes apart.
    pub fn model_key(&self) -> u64 {
        match self.model {
            ModelKind::MorrisLecar => crate::fingerprint::fnv1a(
                self.morris_lecar()
                    .values()
                    .iter()
                    .flat_map(|x| x.to_bits().to_le_bytes())
                    .chain([self.model as u8]),
            ),
            _ => self.model as u64,
        }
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
            morris_lecar: None,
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
            morris_lecar: None,
        };
        let rest = mk(alpha0 + 1e-3).resting_state(0.0).unwrap();
        assert!(rest.v < -1.0 && rest.is_stable());
        let osc = mk(alpha0 - 1e-3).equilibria(0.0);
        assert_eq!(osc.len(), 1);
        assert!(osc[0].v > -1.0 && !osc[0].is_stable());
    }

    #[test]
    fn a_kind_and_its_model_offer_the_same_form() {
        // The arm of `with_neuron_model!` a kind sits in and its model's own answer agree.
        for kind in ModelKind::ALL {
            let model = kind.nonlinearity();
            assert_eq!(kind.fhn().is_some(), model.fhn().is_some(), "{kind}");
            if let Some(f) = kind.fhn() {
                assert_eq!(f.name(), model.name());
                assert_eq!(f.f(0.5).to_bits(), model.fhn().unwrap().f(0.5).to_bits());
            }
        }
        assert!(ModelKind::Fhn.fhn().is_some() && ModelKind::Keener.fhn().is_some());
        assert!(ModelKind::MorrisLecar.fhn().is_none());
    }
}
