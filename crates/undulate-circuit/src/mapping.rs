//! The exact map between the circuit (volts, seconds) and the dimensionless FitzHugh-Nagumo form.
//!
//! With `G = 1 + rf/rg` (U1's gain), the scales
//!
//! ```text
//! s = vsat / G                  (V = s v: the op-amp's knee sits at v = +-1)
//! T = (2/3) C1 R3 / (G - 1)     (t = T tau: the inner slope of f is 2/3)
//! m = s C1 / (T (1/R1 - 1/R4))  (u = m w)
//! ```
//!
//! turn the node equations of [`crate::system`] into
//!
//! ```text
//! dv/dtau = f_G(v) - delta v - w + rho (clip(p, G) - p) + I + sum_k D_k h_k
//! dw/dtau = epsilon (v - gamma w + alpha),          p = v - gamma w
//! f_G(v)  = (2/3) (clip(G v, G) - v) / (G - 1)      (= the core's "keener" f for G = 2)
//! gamma   = m / s = C1 / (T (1/R1 - 1/R4))
//! epsilon = T / (gamma R4 C2)
//! delta   = T / (C1 R4)          rho = T / (C1 R1)
//! alpha   = -Vb / s              I = delta Vb / s = -delta alpha
//! D       = T / (C1 R_c)         (positive for the excitatory stage, negative for the inhibitory)
//! ```
//!
//! `rho (clip(p) - p)` is zero unless follower U2 saturates; `h_k` is the coupling stage's diode
//! characteristic in units of `s / R_c` (-> `max(v_pre - v_post, 0)` for an ideal diode). docs/circuit.md
//! derives each line. [`MappedSystem`] is this dimensionless system; the equivalence test checks it
//! against [`crate::system::CircuitSystem`].

use crate::components::{Components, SeriesDiode};
use crate::network::{CircuitNetwork, Stage, StageKind};
use serde::Serialize;
use undulate_core::coupling::{EdgeRole, Rectification};
use undulate_core::model::{BiasMode, CouplingMode, InhibitoryDiode, Model};
use undulate_core::network::Network;
use undulate_core::solver::OdeRhs;

/// The scales and dimensionless parameters of a neuron unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mapping {
    /// Voltage scale of v (V).
    pub s: f64,
    /// Voltage scale of w (V).
    pub m: f64,
    /// Time scale (s).
    pub t: f64,
    /// U1's gain G.
    pub gain: f64,
    /// Time-scale ratio epsilon.
    pub epsilon: f64,
    /// Slow-gate self-inhibition gamma.
    pub gamma: f64,
    /// The leak delta = T/(C1 R4) that the simulated inductor adds to f.
    pub delta: f64,
    /// rho = T/(C1 R1), weight of U2's saturation.
    pub rho: f64,
    /// C1 (F), so that D and R_c convert.
    pub c1: f64,
}

impl Mapping {
    /// The mapping of a unit's components.
    ///
    /// ```
    /// use undulate_circuit::{components::Components, mapping::Mapping};
    /// use undulate_core::model::CircuitConfig;
    /// let m = Mapping::new(&Components::from_config(&CircuitConfig::default()));
    /// assert!((m.s - 5.25).abs() < 1e-12);           // knee at half the 10.5 V swing
    /// assert!((m.t - 14.666666666666666e-6).abs() < 1e-15); // (2/3) C1 R3
    /// assert!((m.gamma - 0.7575757575757576).abs() < 1e-12);
    /// ```
    pub fn new(c: &Components) -> Self {
        let g = c.gain;
        let s = c.vsat / g;
        let t = (2.0 / 3.0) * c.c1 * c.r3 / (g - 1.0);
        let k = 1.0 / c.r1 - 1.0 / c.r4;
        let m = s * c.c1 / (t * k);
        let gamma = m / s;
        Mapping {
            s,
            m,
            t,
            gain: g,
            epsilon: t / (gamma * c.r4 * c.c2),
            gamma,
            delta: t / (c.c1 * c.r4),
            rho: t / (c.c1 * c.r1),
            c1: c.c1,
        }
    }

    /// alpha of a unit with bias `vb`.
    pub fn alpha(&self, vb: f64) -> f64 {
        -vb / self.s
    }

    /// The constant current I that the bias adds to the v equation.
    pub fn drive(&self, vb: f64) -> f64 {
        self.delta * vb / self.s
    }

    /// The bias that gives alpha.
    pub fn vb_for_alpha(&self, alpha: f64) -> f64 {
        -alpha * self.s
    }

    /// |D| of a coupling resistor R_c.
    pub fn d_for_r_c(&self, r_c: f64) -> f64 {
        self.t / (self.c1 * r_c)
    }

    /// The coupling resistor for a strength D (its sign picks the stage, not the resistor).
    pub fn r_c_for_d(&self, d: f64) -> f64 {
        self.t / (self.c1 * d.abs())
    }

    /// The oscillatory/excitable boundary alpha_0 of a unit (its rest point on a knee, v = -1),
    /// ignoring U2's saturation: `alpha_0 = (1 - gamma (2/3 - delta)) / (1 + gamma delta)`.
    pub fn alpha_0(&self) -> f64 {
        (1.0 - self.gamma * (2.0 / 3.0 - self.delta)) / (1.0 + self.gamma * self.delta)
    }
}

/// The dimensionless image of a [`CircuitNetwork`]: state `[v_0.., w_0..]`, time tau.
#[derive(Debug, Clone)]
pub struct MappedSystem {
    map: Mapping,
    alpha: Vec<f64>,
    drive: Vec<f64>,
    stages: Vec<MappedStage>,
    inhibitory: InhibitoryDiode,
}

#[derive(Debug, Clone, Copy)]
struct MappedStage {
    from: usize,
    to: usize,
    kind: StageKind,
    d: f64,
    /// The diode in units of `s / R_c` (current) and `s` (voltage); None for a bare resistor.
    h: Option<SeriesDiode>,
}

impl MappedSystem {
    /// Maps a circuit network.
    pub fn new(net: &CircuitNetwork) -> Self {
        let map = Mapping::new(&net.components);
        let stages = net
            .stages
            .iter()
            .map(|st| MappedStage {
                from: st.from,
                to: st.to,
                kind: st.kind,
                d: map.d_for_r_c(st.r_c),
                h: st.diode.then(|| SeriesDiode {
                    is: net.diode.is * st.r_c / map.s,
                    n_vt: net.diode.n * net.diode.vt / map.s,
                    r: (st.r_c + net.diode.rs) / st.r_c,
                }),
            })
            .collect();
        MappedSystem {
            map,
            alpha: net.units.iter().map(|u| map.alpha(u.vb)).collect(),
            drive: net.units.iter().map(|u| map.drive(u.vb)).collect(),
            stages,
            inhibitory: net.inhibitory_diode,
        }
    }

    /// The mapping used.
    pub fn mapping(&self) -> &Mapping {
        &self.map
    }

    /// The dimensionless state of a circuit state (`v = V/s`, `w = u/m`).
    pub fn to_dimensionless(&self, y: &[f64]) -> Vec<f64> {
        let n = y.len() / 2;
        y.iter()
            .enumerate()
            .map(|(i, x)| {
                if i < n {
                    x / self.map.s
                } else {
                    x / self.map.m
                }
            })
            .collect()
    }
}

impl OdeRhs for MappedSystem {
    fn dim(&self) -> usize {
        2 * self.alpha.len()
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let mp = &self.map;
        let g = mp.gain;
        let n = self.alpha.len();
        let (v, w) = y.split_at(n);
        let (dv, dw) = dy.split_at_mut(n);
        let f = |x: f64| (2.0 / 3.0) * ((g * x).clamp(-g, g) - x) / (g - 1.0);
        for i in 0..n {
            let p = v[i] - mp.gamma * w[i];
            dv[i] =
                f(v[i]) - mp.delta * v[i] - w[i] + mp.rho * (p.clamp(-g, g) - p) + self.drive[i];
            dw[i] = mp.epsilon * (v[i] - mp.gamma * w[i] + self.alpha[i]);
        }
        for st in &self.stages {
            let (pre, post) = (v[st.from], v[st.to]);
            let j = match (st.kind, st.h) {
                (StageKind::Excitatory, Some(h)) => h.current(pre.clamp(-g, g) - post),
                (StageKind::Excitatory, None) => pre.clamp(-g, g) - post,
                (StageKind::Inhibitory, None) => (-pre).clamp(-g, g) - post,
                (StageKind::Inhibitory, Some(h)) => match self.inhibitory {
                    InhibitoryDiode::OutOfDriven => -h.current(post - (-pre).clamp(-g, g)),
                    InhibitoryDiode::IntoDriven => h.current((-pre).clamp(-g, g) - post),
                },
            };
            dv[st.to] += st.d * j;
        }
    }
}

/// The nearest model the core simulator can run: a custom network with one `keener` class per unit
/// (`epsilon`, `gamma`, `alpha = -Vb/s` of the mapping), the bias's current `I` as the neuron's
/// drive, and one edge per stage with `D = +-T/(C1 R_c)` (rectified where the stage has a diode).
///
/// It drops what the core's neuron cannot express: the leak `-delta v`, U2's saturation and the
/// diode's soft knee; an inhibitory stage becomes the model's `D max(v_pre - v_post, 0)`, `D < 0`,
/// which is not what the inverter computes (see docs/circuit.md). Its time unit is `T`.
pub fn core_model(net: &CircuitNetwork) -> undulate_core::Model {
    use undulate_core::model::{EdgeSpec, NeuronSpec, Topology};
    use undulate_core::neuron::{ModelKind, NeuronParams};
    let map = Mapping::new(&net.components);
    let mut model = undulate_core::Model::paper();
    model.neurons.clear();
    model.initial.clear();
    model.network.topology = Topology::Custom;
    model.network.neurons.clear();
    model.network.edges.clear();
    model.coupling.drive = 0.0;
    for u in &net.units {
        let class = format!("unit_{}", u.name);
        model.neurons.insert(
            class.clone(),
            NeuronParams {
                model: ModelKind::Keener,
                epsilon: map.epsilon,
                gamma: map.gamma,
                alpha: map.alpha(u.vb),
                morris_lecar: None,
            },
        );
        model.network.neurons.push(NeuronSpec {
            name: u.name.clone(),
            class,
            drive: map.drive(u.vb),
            pair: None,
            side: None,
        });
    }
    for st in &net.stages {
        let d = map.d_for_r_c(st.r_c);
        model.network.edges.push(EdgeSpec {
            from: net.units[st.from].name.clone(),
            to: net.units[st.to].name.clone(),
            d: if st.kind == StageKind::Excitatory {
                d
            } else {
                -d
            },
            rectified: st.diode,
        });
    }
    model
}
/// Building a circuit from a model: this is where the model's couplings and biases are mapped to
/// components, so it lives beside [`Mapping`].
impl CircuitNetwork {
    /// The circuit of a model's network: one unit per neuron (bias by `circuit.bias`), one stage
    /// per non-zero edge (resistor by `circuit.coupling`; a rectified edge gets a diode, a plain
    /// one a bare resistor; `D > 0` excitatory, `D < 0` inhibitory).
    pub fn from_model(model: &Model) -> Result<Self, undulate_core::model::Violation> {
        let net = Network::from_model(model)?;
        // The op-amp unit is a FitzHugh-Nagumo-type neuron (Keener's piecewise-linear `f`); a
        // class of another form has no circuit to map to.
        if let Some(n) = net.neurons.iter().find(|n| n.params.model.fhn().is_none()) {
            return Err(undulate_core::model::Violation {
                key: format!("neurons.{}.model", n.class),
                value: format!("{:?}", n.params.model.to_string()),
                reason: "the analog circuit realises the FitzHugh-Nagumo-type neurons (\"fhn\", \"keener\") only".into(),
            });
        }
        let c = &model.circuit;
        let mut out = CircuitNetwork::empty(c);
        let map = Mapping::new(&out.components);
        for n in &net.neurons {
            let vb = match c.bias {
                BiasMode::Fixed => {
                    if n.class == "head" {
                        c.vb_head
                    } else {
                        c.vb_body
                    }
                }
                BiasMode::Alpha => map.vb_for_alpha(n.params.alpha),
            };
            out.add_unit(&n.name, vb);
        }
        for e in &net.edges {
            if e.strength == 0.0 {
                continue;
            }
            let kind = if e.strength > 0.0 {
                StageKind::Excitatory
            } else {
                StageKind::Inhibitory
            };
            let r_c = match (c.coupling, e.role) {
                (CouplingMode::Fixed, EdgeRole::GapJunction) => c.r_gap,
                (CouplingMode::Fixed, EdgeRole::HeadInhibition) => c.r_head,
                (CouplingMode::Fixed, EdgeRole::BodyInhibition) => c.r_body,
                _ => map.r_c_for_d(e.strength),
            };
            out.stages.push(Stage {
                from: e.from,
                to: e.to,
                kind,
                r_c,
                diode: e.rectification == Rectification::Rectified,
                role: e.role,
            });
        }
        Ok(out)
    }
}
