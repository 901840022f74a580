//! A network of Keener neuron units joined by follower-resistor-diode coupling stages, in SI units.

use crate::components::{Components, SeriesDiode};
use undulate_core::coupling::{EdgeRole, Rectification};
use undulate_core::model::{BiasMode, CircuitConfig, CouplingMode, InhibitoryDiode, Model};
use undulate_core::network::Network;

/// One analog neuron: a Keener unit with its own bias source.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// Name (as in the model's network: `V0`, `D0`, ...).
    pub name: String,
    /// Bias voltage Vb behind R4 (V).
    pub vb: f64,
    /// This unit's own component values, where they differ from the network's (a breadboard's
    /// parts within their tolerances); `None`: the network's [`CircuitNetwork::components`].
    pub components: Option<Components>,
}

impl Unit {
    /// The components this unit is built from: its own, or else the network's `shared` ones.
    #[inline]
    pub fn components<'a>(&'a self, shared: &'a Components) -> &'a Components {
        self.components.as_ref().unwrap_or(shared)
    }
}

/// Which kind of coupling stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageKind {
    /// Follower, R_c, diode into the driven neuron: positive diffusion (gap junction, excitation).
    Excitatory,
    /// Follower, unity inverting amplifier, R_c, diode: negative diffusion (inhibition).
    Inhibitory,
}

/// A coupling stage from unit `from` to unit `to`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stage {
    /// Driving unit.
    pub from: usize,
    /// Driven unit.
    pub to: usize,
    /// Excitatory or inhibitory.
    pub kind: StageKind,
    /// Coupling resistor R_c (ohm).
    pub r_c: f64,
    /// With the diode (rectified coupling) or a bare resistor (plain diffusion).
    pub diode: bool,
    /// What the edge stands for in the model.
    pub role: EdgeRole,
}

/// Shockley parameters of the coupling diodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiodeModel {
    /// Saturation current (A).
    pub is: f64,
    /// Emission coefficient.
    pub n: f64,
    /// Series resistance (ohm).
    pub rs: f64,
    /// Thermal voltage (V).
    pub vt: f64,
}

impl DiodeModel {
    /// The diode of a `[circuit]` section.
    pub fn from_config(c: &CircuitConfig) -> Self {
        DiodeModel {
            is: c.diode_is,
            n: c.diode_n,
            rs: c.diode_rs,
            vt: c.diode_vt,
        }
    }
    /// The diode in series with a coupling resistor.
    pub fn with_resistor(&self, r_c: f64) -> SeriesDiode {
        SeriesDiode {
            is: self.is,
            n_vt: self.n * self.vt,
            r: r_c + self.rs,
        }
    }
}

/// Neuron units and coupling stages, all with the same components unless a unit has its own
/// ([`Unit::components`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CircuitNetwork {
    /// The neuron units' components.
    pub components: Components,
    /// The coupling diodes.
    pub diode: DiodeModel,
    /// Orientation of the inhibitory stages' diodes.
    pub inhibitory_diode: InhibitoryDiode,
    /// Neuron units in the model's order.
    pub units: Vec<Unit>,
    /// Coupling stages.
    pub stages: Vec<Stage>,
}

impl CircuitNetwork {
    /// An empty network with the components of `c`.
    pub fn empty(c: &CircuitConfig) -> Self {
        CircuitNetwork {
            components: Components::from_config(c),
            diode: DiodeModel::from_config(c),
            inhibitory_diode: c.inhibitory_diode,
            units: Vec::new(),
            stages: Vec::new(),
        }
    }

    /// Adds a unit and returns its index.
    pub fn add_unit(&mut self, name: &str, vb: f64) -> usize {
        self.units.push(Unit {
            name: name.to_string(),
            vb,
            components: None,
        });
        self.units.len() - 1
    }

    /// Adds a diode coupling stage.
    pub fn add_stage(&mut self, from: usize, to: usize, kind: StageKind, r_c: f64) {
        self.stages.push(Stage {
            from,
            to,
            kind,
            r_c,
            diode: true,
            role: EdgeRole::Custom,
        });
    }

    /// The circuit of a model's network: one unit per neuron (bias by `circuit.bias`), one stage
    /// per non-zero edge (resistor by `circuit.coupling`; a rectified edge gets a diode, a plain
    /// one a bare resistor; `D > 0` excitatory, `D < 0` inhibitory).
    pub fn from_model(model: &Model) -> Result<Self, undulate_core::model::Violation> {
        let net = Network::from_model(model)?;
        // The op-amp unit is a FitzHugh-Nagumo-type neuron (Keener's piecewise-linear `f`); a
        // class of another form has no circuit to map to.
        if let Some(n) = net
            .neurons
            .iter()
            .find(|n| n.params.model == undulate_core::neuron::ModelKind::MorrisLecar)
        {
            return Err(undulate_core::model::Violation {
                key: format!("neurons.{}.model", n.class),
                value: "\"morris_lecar\"".into(),
                reason: "the analog circuit realises the FitzHugh-Nagumo-type neurons (\"fhn\", \"keener\") only".into(),
            });
        }
        let c = &model.circuit;
        let mut out = CircuitNetwork::empty(c);
        let map = crate::mapping::Mapping::new(&out.components);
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

    /// The current (A) that stage `s` drives into its driven unit at membrane voltages `v`.
    #[inline]
    pub fn stage_current(&self, s: &Stage, v_from: f64, v_to: f64) -> f64 {
        let comp = &self.components;
        match (s.kind, s.diode) {
            (StageKind::Excitatory, true) => self
                .diode
                .with_resistor(s.r_c)
                .current(comp.clip(v_from) - v_to),
            (StageKind::Excitatory, false) => (comp.clip(v_from) - v_to) / s.r_c,
            (StageKind::Inhibitory, false) => (comp.clip(-v_from) - v_to) / s.r_c,
            (StageKind::Inhibitory, true) => {
                let inv = comp.clip(-v_from);
                let d = self.diode.with_resistor(s.r_c);
                match self.inhibitory_diode {
                    InhibitoryDiode::OutOfDriven => -d.current(v_to - inv),
                    InhibitoryDiode::IntoDriven => d.current(inv - v_to),
                }
            }
        }
    }

    /// The starting circuit state `[V.., u..]` for a model: neurons the model's `[initial]` lists
    /// start at its `(v, w)` mapped to volts (`V = s v`, `u = m w`); the others at their circuit
    /// operating point.
    pub fn initial_state(&self, model: &Model) -> Vec<f64> {
        let map = crate::mapping::Mapping::new(&self.components);
        let mut y = crate::system::CircuitSystem::new(self).rest();
        let n = self.units.len();
        for (i, u) in self.units.iter().enumerate() {
            if let Some([v, w]) = model.initial.get(&u.name) {
                y[i] = map.s * v;
                y[n + i] = map.m * w;
            }
        }
        y
    }

    /// Index of the unit called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.units.iter().position(|u| u.name == name)
    }
}
