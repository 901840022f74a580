//! The reduced two-variable Morris-Lecar neuron (Morris & Lecar 1981, in the form and with the
//! parameters of Rinzel & Ermentrout 1989), in mV, ms, uF/cm^2, mS/cm^2 and uA/cm^2:
//!
//! ```text
//! C dV/dt = I_app - g_L (V - V_L) - g_Ca m_inf(V) (V - V_Ca) - g_K w (V - V_K)
//!   dw/dt = phi (w_inf(V) - w) / tau_w(V)
//! m_inf(V) = (1 + tanh((V - V1)/V2)) / 2
//! w_inf(V) = (1 + tanh((V - V3)/V4)) / 2
//! tau_w(V) = 1 / cosh((V - V3)/(2 V4))
//! ```
//!
//! In a network a neuron's constant drive and its couplings are added to `dV/dt` after the ionic
//! part, in mV/ms: they are currents divided by `C`, so a coupling of strength `D` stands for a
//! conductance `D C` (mS/cm^2). The default parameters ([`MorrisLecarParams::default`]) are
//! Rinzel and Ermentrout's "Hopf" set (their Table 7.1, phi = 0.04), with `I_app = 100`, where
//! the isolated neuron oscillates; below about `I_app = 88` it rests.
//!
//! The model is not of FitzHugh-Nagumo form: it has no `f(v)`, and the vector paths evaluate it
//! lane by lane through [`NeuronModel::rates`] (`tanh` and `cosh` are the platform's, the same
//! calls on every instruction-set path).

use super::{Equilibrium, FhnForm, NeuronModel, NeuronParams, XppExport, XppNeuron, bracket_roots};
use serde::{Deserialize, Serialize};

/// The Morris-Lecar neuron ([`super::ModelKind::MorrisLecar`], `model = "morris_lecar"`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MorrisLecar;

/// The parameters of a Morris-Lecar class (`[neurons.NAME.morris_lecar]`); every key is optional
/// and defaults to Rinzel and Ermentrout's value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MorrisLecarParams {
    /// Membrane capacitance `C` (uF/cm^2, > 0).
    pub c: f64,
    /// Leak conductance `g_L` (mS/cm^2, > 0).
    pub g_l: f64,
    /// Calcium conductance `g_Ca` (mS/cm^2, >= 0).
    pub g_ca: f64,
    /// Potassium conductance `g_K` (mS/cm^2, >= 0).
    pub g_k: f64,
    /// Leak reversal potential `V_L` (mV).
    pub v_l: f64,
    /// Calcium reversal potential `V_Ca` (mV).
    pub v_ca: f64,
    /// Potassium reversal potential `V_K` (mV).
    pub v_k: f64,
    /// Half-activation of `m_inf`, `V1` (mV).
    pub v1: f64,
    /// Slope of `m_inf`, `V2` (mV, > 0).
    pub v2: f64,
    /// Half-activation of `w_inf`, `V3` (mV).
    pub v3: f64,
    /// Slope of `w_inf` and `tau_w`, `V4` (mV, > 0).
    pub v4: f64,
    /// Rate scale of the potassium gate `phi` (1/ms, > 0).
    pub phi: f64,
    /// Applied current `I_app` (uA/cm^2).
    pub i_app: f64,
}

impl Default for MorrisLecarParams {
    /// Rinzel and Ermentrout's parameters (phi = 0.04) with `I_app = 100`: an oscillating neuron.
    fn default() -> Self {
        MorrisLecarParams {
            c: 20.0,
            g_l: 2.0,
            g_ca: 4.4,
            g_k: 8.0,
            v_l: -60.0,
            v_ca: 120.0,
            v_k: -84.0,
            v1: -1.2,
            v2: 18.0,
            v3: 2.0,
            v4: 30.0,
            phi: 0.04,
            i_app: 100.0,
        }
    }
}

impl MorrisLecarParams {
    /// The keys in the order of [`MorrisLecarParams::values`].
    pub const KEYS: [&'static str; 13] = [
        "c", "g_l", "g_ca", "g_k", "v_l", "v_ca", "v_k", "v1", "v2", "v3", "v4", "phi", "i_app",
    ];

    /// Every value, in the order of [`MorrisLecarParams::KEYS`].
    pub fn values(&self) -> [f64; 13] {
        [
            self.c, self.g_l, self.g_ca, self.g_k, self.v_l, self.v_ca, self.v_k, self.v1, self.v2,
            self.v3, self.v4, self.phi, self.i_app,
        ]
    }

    /// The first value out of its range, as `(key, value, reason)`: every value finite, `c`,
    /// `g_l`, `v2`, `v4` and `phi` positive, `g_ca` and `g_k` not negative.
    pub fn violation(&self) -> Option<(&'static str, f64, &'static str)> {
        for (k, x) in Self::KEYS.iter().zip(self.values()) {
            if !x.is_finite() {
                return Some((k, x, "must be a finite number"));
            }
        }
        for (k, x) in [
            ("c", self.c),
            ("g_l", self.g_l),
            ("v2", self.v2),
            ("v4", self.v4),
            ("phi", self.phi),
        ] {
            if x <= 0.0 {
                return Some((k, x, "must be positive"));
            }
        }
        for (k, x) in [("g_ca", self.g_ca), ("g_k", self.g_k)] {
            if x < 0.0 {
                return Some((k, x, "must not be negative"));
            }
        }
        None
    }

    /// `m_inf(V)`.
    pub fn m_inf(&self, v: f64) -> f64 {
        0.5 * (1.0 + ((v - self.v1) / self.v2).tanh())
    }

    /// `w_inf(V)`.
    pub fn w_inf(&self, v: f64) -> f64 {
        0.5 * (1.0 + ((v - self.v3) / self.v4).tanh())
    }

    /// `1 / tau_w(V) = cosh((V - V3) / (2 V4))`.
    pub fn rate_w(&self, v: f64) -> f64 {
        (0.5 * (v - self.v3) / self.v4).cosh()
    }

    /// The ionic current `g_L (V - V_L) + g_Ca m_inf (V - V_Ca) + g_K w (V - V_K)`.
    pub fn ionic(&self, v: f64, w: f64) -> f64 {
        self.g_l * (v - self.v_l)
            + self.g_ca * self.m_inf(v) * (v - self.v_ca)
            + self.g_k * w * (v - self.v_k)
    }
}

impl NeuronModel for MorrisLecar {
    fn name(&self) -> &'static str {
        "morris_lecar"
    }
    /// Not of FitzHugh-Nagumo form: no `f`.
    fn fhn(&self) -> Option<&dyn FhnForm> {
        None
    }
    #[inline]
    fn rates(&self, p: &NeuronParams, v: f64, w: f64, i: f64) -> (f64, f64) {
        let q = p.morris_lecar();
        (
            (q.i_app - q.ionic(v, w)) / q.c + i,
            q.phi * (q.w_inf(v) - w) * q.rate_w(v),
        )
    }
    fn jacobian(&self, p: &NeuronParams, v: f64, w: f64) -> [[f64; 2]; 2] {
        let q = p.morris_lecar();
        let tm = ((v - q.v1) / q.v2).tanh();
        let x = (v - q.v3) / q.v4;
        let tw = x.tanh();
        let dm = (1.0 - tm * tm) / (2.0 * q.v2);
        let dwinf = (1.0 - tw * tw) / (2.0 * q.v4);
        let m = 0.5 * (1.0 + tm);
        let winf = 0.5 * (1.0 + tw);
        let (ch, sh) = ((0.5 * x).cosh(), (0.5 * x).sinh());
        [
            [
                -(q.g_l + q.g_ca * (dm * (v - q.v_ca) + m) + q.g_k * w) / q.c,
                -q.g_k * (v - q.v_k) / q.c,
            ],
            [
                q.phi * (dwinf * ch + (winf - w) * sh / (2.0 * q.v4)),
                -q.phi * ch,
            ],
        ]
    }
    /// The fixed points lie on `w = w_inf(V)` where `(I_app - I_ion(V, w_inf(V)))/C + i = 0`.
    /// Above every reversal potential all currents are outward and at least `g_L (V - V_L)`,
    /// below them all inward, so the roots lie within `(|I_app| + C |i|)/g_L` of the reversal
    /// potentials; they are bracketed there ([`bracket_roots`]).
    fn equilibria(&self, p: &NeuronParams, i: f64) -> Vec<Equilibrium> {
        let q = p.morris_lecar();
        let h = |v: f64| (q.i_app - q.ionic(v, q.w_inf(v))) / q.c + i;
        let span = 10.0 + (q.i_app.abs() + q.c * i.abs()) / q.g_l;
        let lo = q.v_k.min(q.v_l).min(q.v_ca) - span;
        let hi = q.v_k.max(q.v_l).max(q.v_ca) + span;
        bracket_roots(h, lo, hi)
            .into_iter()
            .map(|v| {
                let w = q.w_inf(v);
                Equilibrium {
                    v,
                    w,
                    jacobian: self.jacobian(p, v, w),
                }
            })
            .collect()
    }
}

impl XppExport for MorrisLecar {
    fn xpp_neuron(&self, p: &NeuronParams, i: usize) -> XppNeuron {
        let q = p.morris_lecar();
        let names = [
            "cm", "gl", "gca", "gk", "vl", "vca", "vk", "va", "vb", "vc", "vd", "phi", "iap",
        ];
        XppNeuron {
            pars: names
                .iter()
                .zip(q.values())
                .map(|(n, x)| (format!("{n}{i}"), x))
                .collect(),
            dv: format!(
                "(iap{i}-gl{i}*(v{i}-vl{i})-gca{i}*0.5*(1+tanh((v{i}-va{i})/vb{i}))*(v{i}-vca{i})\
                 -gk{i}*w{i}*(v{i}-vk{i}))/cm{i}"
            ),
            dw: format!(
                "phi{i}*(0.5*(1+tanh((v{i}-vc{i})/vd{i}))-w{i})*cosh((v{i}-vc{i})/(2*vd{i}))"
            ),
        }
    }
    fn xpp_form(&self) -> &'static str {
        "morris_lecar: dv/dt = (iap - gl (v - vl) - gca m_inf(v) (v - vca) - gk w (v - vk))/cm + drive + coupling; dw/dt = phi (w_inf(v) - w) cosh((v - vc)/(2 vd))"
    }
}

/// The ranges of the Morris-Lecar keys (`neurons.*.morris_lecar.*`; see
/// `undulate_core::model::ranges`), in the model's units (mV, ms, uF/cm^2, mS/cm^2,
/// uA/cm^2): membranes of real cells, and potentials within a few hundred mV. A gate's slope
/// `v2`, `v4` below 0.1 mV is a step no explicit solver resolves within its budget.
pub const RANGES: &[(&str, crate::range::Range)] = {
    use crate::range::closed;
    const MV: crate::range::Range = closed(-500.0, 500.0, "mV");
    const MS_CM2: crate::range::Range = closed(0.0, 1e3, "mS/cm^2");
    &[
        ("neurons.*.morris_lecar.c", closed(0.1, 1e4, "uF/cm^2")),
        ("neurons.*.morris_lecar.g_l", closed(1e-3, 1e3, "mS/cm^2")),
        ("neurons.*.morris_lecar.g_ca", MS_CM2),
        ("neurons.*.morris_lecar.g_k", MS_CM2),
        ("neurons.*.morris_lecar.v_l", MV),
        ("neurons.*.morris_lecar.v_ca", MV),
        ("neurons.*.morris_lecar.v_k", MV),
        ("neurons.*.morris_lecar.v1", MV),
        ("neurons.*.morris_lecar.v2", closed(0.1, 500.0, "mV")),
        ("neurons.*.morris_lecar.v3", MV),
        ("neurons.*.morris_lecar.v4", closed(0.1, 500.0, "mV")),
        ("neurons.*.morris_lecar.phi", closed(1e-4, 10.0, "1/ms")),
        ("neurons.*.morris_lecar.i_app", closed(-1e4, 1e4, "uA/cm^2")),
    ]
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neuron::ModelKind;

    fn class(i_app: f64) -> NeuronParams {
        NeuronParams {
            model: ModelKind::MorrisLecar,
            epsilon: 0.08,
            gamma: 0.8,
            alpha: 0.47,
            morris_lecar: Some(MorrisLecarParams {
                i_app,
                ..MorrisLecarParams::default()
            }),
        }
    }

    #[test]
    fn rates_are_the_equations_written_out() {
        let p = class(90.0);
        let (v, w) = (-20.0, 0.2);
        let m = 0.5 * (1.0 + ((v + 1.2) / 18.0f64).tanh());
        let winf = 0.5 * (1.0 + ((v - 2.0) / 30.0f64).tanh());
        let tau = 1.0 / ((v - 2.0) / 60.0f64).cosh();
        let dv = (90.0 - 2.0 * (v + 60.0) - 4.4 * m * (v - 120.0) - 8.0 * w * (v + 84.0)) / 20.0;
        let dw = 0.04 * (winf - w) / tau;
        let (a, b) = MorrisLecar.rates(&p, v, w, 0.5);
        assert!((a - (dv + 0.5)).abs() < 1e-12, "{a} vs {}", dv + 0.5);
        assert!((b - dw).abs() < 1e-15, "{b} vs {dw}");
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let p = class(100.0);
        for (v, w) in [(-60.0, 0.01), (-20.0, 0.2), (10.0, 0.45), (35.0, 0.3)] {
            let j = MorrisLecar.jacobian(&p, v, w);
            let h = 1e-5;
            let dv = |v: f64, w: f64| MorrisLecar.rates(&p, v, w, 0.0);
            let (a, b) = (dv(v + h, w), dv(v - h, w));
            let (c, d) = (dv(v, w + h), dv(v, w - h));
            let fd = [
                [(a.0 - b.0) / (2.0 * h), (c.0 - d.0) / (2.0 * h)],
                [(a.1 - b.1) / (2.0 * h), (c.1 - d.1) / (2.0 * h)],
            ];
            for r in 0..2 {
                for k in 0..2 {
                    assert!(
                        (j[r][k] - fd[r][k]).abs() < 1e-7 * (1.0 + fd[r][k].abs()),
                        "({v}, {w}) [{r}][{k}]: {} vs {}",
                        j[r][k],
                        fd[r][k]
                    );
                }
            }
        }
    }

    #[test]
    fn fixed_points_are_fixed_and_rest_is_stable_at_low_current() {
        // At I_app = 0 the neuron rests near the leak potential; at 100 its only fixed point is
        // unstable (it oscillates).
        let rest = class(0.0).resting_state(0.0).unwrap();
        assert!(
            rest.is_stable() && rest.v < -55.0 && rest.v > -65.0,
            "{rest:?}"
        );
        for i_app in [0.0, 60.0, 100.0] {
            for eq in class(i_app).equilibria(0.0) {
                let (a, b) = MorrisLecar.rates(&class(i_app), eq.v, eq.w, 0.0);
                assert!(a.abs() < 1e-10 && b.abs() < 1e-12, "{i_app}: {a} {b}");
            }
        }
        let eq = class(100.0).equilibria(0.0);
        assert_eq!(eq.len(), 1);
        assert!(!eq[0].is_stable(), "{eq:?}");
        // A drive in mV/ms is I_app / C: the same fixed points.
        let a = class(0.0).equilibria(100.0 / 20.0);
        assert!((a[0].v - eq[0].v).abs() < 1e-9);
    }

    #[test]
    fn violations_name_the_key() {
        let bad = MorrisLecarParams {
            v4: 0.0,
            ..MorrisLecarParams::default()
        };
        assert_eq!(bad.violation(), Some(("v4", 0.0, "must be positive")));
        let bad = MorrisLecarParams {
            g_k: -1.0,
            ..MorrisLecarParams::default()
        };
        assert_eq!(bad.violation().map(|v| v.0), Some("g_k"));
        assert_eq!(MorrisLecarParams::default().violation(), None);
    }
}
