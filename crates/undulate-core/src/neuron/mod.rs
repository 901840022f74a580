//! Single-neuron dynamics: an exchangeable neuron model behind one trait, [`NeuronModel`].
//!
//! The FitzHugh-Nagumo-form neurons obey
//!
//! ```text
//! dv/dt = f(v) - w + I_syn + I_ext
//! dw/dt = epsilon (v - gamma w + alpha)
//! ```
//!
//! with an exchangeable fast nonlinearity `f`. Two such models ship:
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
//!
//! A third model is not of that form: [`MorrisLecar`] (`model = "morris_lecar"`, its own file),
//! the reduced two-variable Morris-Lecar neuron in mV and ms, whose slow variable has its own rate
//! `w' = phi (w_inf(V) - w) / tau_w(V)`. The trait therefore carries the whole neuron: its rates
//! ([`NeuronModel::rates`]), their Jacobian, its fixed points, its Hopf point in `alpha` where it
//! has one, and its XPPAUT equations, each with a default that is the FitzHugh-Nagumo form's
//! arithmetic, so that `fhn` and `keener` only supply `f`. A new model is its own file, its
//! [`ModelKind`] variant and one line of [`crate::with_neuron_model!`].

use crate::simd::{Aligned, Simd};
use serde::{Deserialize, Serialize};
use std::fmt;

mod morris_lecar;
pub(crate) use morris_lecar::RANGES as MORRIS_LECAR_RANGES;
pub use morris_lecar::{MorrisLecar, MorrisLecarParams};

/// A neuron model: the rates of one neuron's membrane potential `v` and slow variable `w`, and
/// everything the machinery asks of them.
///
/// Most models are of FitzHugh-Nagumo form ([`NeuronModel::fhn_form`]): `dv/dt = f(v) - w + I`,
/// `dw/dt = epsilon (v - gamma w + alpha)`, and supply only their fast nonlinearity `f` (for one
/// value, for a vector of lanes, its slope and corners); every other method's default is that
/// form's arithmetic, in the operations and order the right-hand sides have always used, so the
/// bits do not depend on which method computed them. A model of another form
/// ([`MorrisLecar`]) overrides [`NeuronModel::rates`], [`NeuronModel::jacobian`],
/// [`NeuronModel::equilibria`] and [`NeuronModel::xpp_neuron`]; the vector paths evaluate it
/// lane by lane through `rates`.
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
    /// The model-file name of this model (`"fhn"`, `"keener"`, `"morris_lecar"`).
    fn name(&self) -> &'static str;
    /// Whether the neuron is of FitzHugh-Nagumo form, `dv/dt = f(v) - w + I` and
    /// `dw/dt = epsilon (v - gamma w + alpha)` (the default). The right-hand sides evaluate such
    /// models with `f` (and `f_vector`) and the per-neuron `epsilon`, `gamma`, `alpha`; any other
    /// model through [`NeuronModel::rates`].
    fn fhn_form(&self) -> bool {
        true
    }
    /// `f(v)`, the fast nonlinearity of a FitzHugh-Nagumo-form model. A model of another form has
    /// none: NaN (the default).
    fn f(&self, _v: f64) -> f64 {
        f64::NAN
    }
    /// `df/dv` (for the piecewise-linear curve, the slope of the piece `v` lies on); NaN (the
    /// default) where the model has no `f`.
    fn df(&self, _v: f64) -> f64 {
        f64::NAN
    }
    /// `out[i] = f(v[i])` for a run of neurons sharing this model.
    fn f_slice(&self, v: &[f64], out: &mut [f64]) {
        for (o, &x) in out.iter_mut().zip(v) {
            *o = self.f(x);
        }
    }
    /// `f` of every lane of a vector of membrane potentials: the same operations in the same
    /// order as [`NeuronModel::f`], so that each lane gets `f`'s bits on every instruction set
    /// (the ensemble's right-hand side calls it). The default evaluates [`NeuronModel::f`] lane
    /// by lane, which gives those bits too, only slower.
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
    /// `f(v)` as an XPPAUT expression of the variable named `v` (`"NaN"` where the model has no
    /// `f`, the default; such a model writes its equations in [`NeuronModel::xpp_neuron`]).
    fn xpp(&self, _v: &str) -> String {
        "NaN".into()
    }
    /// The rates `(dv/dt, dw/dt)` of one neuron of class `p` at `(v, w)` under the input `i`
    /// (its constant drive, in units of `dv/dt`; the network adds the couplings to `dv/dt`
    /// after). The default is the FitzHugh-Nagumo form, in the order of the network's
    /// right-hand side: `(f(v) + (i - w), epsilon (v - gamma w + alpha))`.
    #[inline(always)]
    fn rates(&self, p: &NeuronParams, v: f64, w: f64, i: f64) -> (f64, f64) {
        (self.f(v) + (i - w), p.epsilon * (v - p.gamma * w + p.alpha))
    }
    /// The Jacobian of [`NeuronModel::rates`] in `(v, w)` at `(v, w)`, row-major. The default is
    /// the FitzHugh-Nagumo form's `[[df/dv, -1], [epsilon, -epsilon gamma]]`.
    fn jacobian(&self, p: &NeuronParams, v: f64, _w: f64) -> [[f64; 2]; 2] {
        [[self.df(v), -1.0], [p.epsilon, -p.epsilon * p.gamma]]
    }
    /// Every fixed point of an isolated neuron of class `p` under a constant input `i`, ordered
    /// by `v`. The default is the FitzHugh-Nagumo form's: `w = (v + alpha)/gamma` and the roots of
    /// `f(v) - (v + alpha)/gamma + i`, bracketed on a fine grid over a range that contains them
    /// all (outside it the nonlinearity's decreasing outer branches dominate) and refined by
    /// bisection to machine precision ([`bracket_roots`]).
    fn equilibria(&self, p: &NeuronParams, i: f64) -> Vec<Equilibrium> {
        let h = |v: f64| self.f(v) - (v + p.alpha) / p.gamma + i;
        let reach = 10.0 + 2.0 * (p.alpha.abs() + i.abs() * p.gamma.abs()).cbrt().max(1.0) * 4.0;
        bracket_roots(h, -reach, reach)
            .into_iter()
            .map(|v| {
                let w = (v + p.alpha) / p.gamma;
                Equilibrium {
                    v,
                    w,
                    jacobian: self.jacobian(p, v, w),
                }
            })
            .collect()
    }
    /// Where the resting state of a neuron of class `p` loses stability as `alpha` decreases, for
    /// the models that have such a point (`None`, the default, for the others).
    fn hopf_in_alpha(&self, _p: &NeuronParams) -> Option<AlphaHopf> {
        None
    }
    /// The equations of neuron `i` (network order) of class `p` for XPPAUT, its state variables
    /// named `v<i>` and `w<i>`. The default is the FitzHugh-Nagumo form with the parameters
    /// `eps<i>`, `gam<i>`, `alf<i>`.
    fn xpp_neuron(&self, p: &NeuronParams, i: usize) -> XppNeuron {
        XppNeuron {
            pars: vec![
                (format!("eps{i}"), p.epsilon),
                (format!("gam{i}"), p.gamma),
                (format!("alf{i}"), p.alpha),
            ],
            dv: format!("{}-w{i}", self.xpp(&format!("v{i}"))),
            dw: format!("eps{i}*(v{i}-gam{i}*w{i}+alf{i})"),
        }
    }
}

/// One neuron's equations for XPPAUT ([`NeuronModel::xpp_neuron`]).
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
            $crate::neuron::ModelKind::MorrisLecar => {
                let $m: &'static $crate::neuron::MorrisLecar = &$crate::neuron::MorrisLecar;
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
    /// Whether this kind's model is of FitzHugh-Nagumo form ([`NeuronModel::fhn_form`]),
    /// resolved statically.
    #[inline(always)]
    pub fn fhn_form(self) -> bool {
        crate::with_neuron_model!(self, |m| m.fhn_form())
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
        if m.fhn_form() {
            (
                m.f(v) - w + i,
                self.epsilon * (v - self.gamma * w + self.alpha),
            )
        } else {
            m.rates(self, v, w, i)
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
