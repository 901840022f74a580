//! A network of Keener neuron units joined by follower-resistor-diode coupling stages, in SI units.

use crate::components::{Components, SeriesDiode};
use undulate_core::coupling::EdgeRole;
use undulate_core::model::{CircuitConfig, InhibitoryDiode};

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

    /// Index of the unit called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.units.iter().position(|u| u.name == name)
    }
}
