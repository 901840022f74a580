//! `[circuit]`: component values of the analog (Keener op-amp) implementation. The machinery that
//! reads it (circuit ODE, mapping to the dimensionless model, netlists, oscilloscope comparison)
//! lives in `undulate-circuit`; docs/circuit.md derives the equations.

use super::{Violation, violation};
use serde::{Deserialize, Serialize};

/// What each key of `[circuit]` means (shown by `undulate model show`).
pub const DOCS: &[(&str, &str)] = &[
    (
        "circuit",
        "The analog (Keener op-amp) implementation, SI units (volts, seconds, ohms, farads). See docs/circuit.md.",
    ),
    (
        "circuit.scale",
        "\"schematic\" (the published values, period ~ms) or \"breadboard\" (every neuron resistor except the gain divider times breadboard_factor).",
    ),
    (
        "circuit.breadboard_factor",
        "Resistor factor of the breadboard build (the authors': 100, period ~0.5 s).",
    ),
    ("circuit.c1", "Membrane capacitor C1 from V to ground (F)."),
    (
        "circuit.c2",
        "Capacitor C2 of the simulated inductor, from V to U2's + input (F).",
    ),
    (
        "circuit.r1",
        "R1 from follower U2's output to V (ohm, schematic value).",
    ),
    (
        "circuit.r3",
        "R3 from U1's output to V: the negative-resistance feedback (ohm, schematic value).",
    ),
    (
        "circuit.r4",
        "R4 from U2's + input to the bias Vb (ohm, schematic value).",
    ),
    (
        "circuit.rf",
        "Feedback resistor of U1's non-inverting gain 1 + rf/rg (ohm; not scaled).",
    ),
    (
        "circuit.rg",
        "Ground resistor of U1's gain divider (ohm; not scaled).",
    ),
    (
        "circuit.supply",
        "Op-amp supply rails +-supply (V); vsat must lie below it.",
    ),
    (
        "circuit.vsat",
        "Op-amp output swing +-vsat (V): every op-amp output (U1, U2, followers, inverters) clips there.",
    ),
    (
        "circuit.bias",
        "\"fixed\": bias Vb = vb_head on class head, vb_body on every other class; \"alpha\": Vb = -alpha * vsat / gain from each neuron's alpha (the exact image of alpha).",
    ),
    (
        "circuit.vb_head",
        "Bias Vb of head-class neurons with bias = \"fixed\" (V; 0 is oscillatory).",
    ),
    (
        "circuit.vb_body",
        "Bias Vb of the other neurons with bias = \"fixed\" (V; beyond about -2.9 V the neuron is excitable).",
    ),
    (
        "circuit.coupling",
        "\"model\": each coupling resistor R_c = T / (C1 |D|) from the edge's D; \"fixed\": r_gap, r_head, r_body by edge role.",
    ),
    (
        "circuit.r_gap",
        "Coupling resistor of the descending gap junctions with coupling = \"fixed\" (ohm; not scaled).",
    ),
    (
        "circuit.r_head",
        "Coupling resistor of the head's mutual inhibition with coupling = \"fixed\" (ohm; not scaled).",
    ),
    (
        "circuit.r_body",
        "Coupling resistor of the body pairs' inhibition with coupling = \"fixed\" (ohm; not scaled).",
    ),
    (
        "circuit.inhibitory_diode",
        "Diode of the inhibitory stage: \"out_of_driven\" (draws current out of the driven neuron while v_pre + v_post > 0: negative D) or \"into_driven\" (same orientation as the excitatory stage).",
    ),
    (
        "circuit.diode_is",
        "Diode saturation current I_s of the Shockley model (A; 1N4148-like 2.52e-9).",
    ),
    (
        "circuit.diode_n",
        "Diode emission coefficient n (1N4148-like 1.752).",
    ),
    (
        "circuit.diode_rs",
        "Diode series resistance (ohm; 1N4148-like 0.568).",
    ),
    (
        "circuit.diode_vt",
        "Thermal voltage kT/q of the diode (V; 0.025852 at 300 K).",
    ),
    (
        "circuit.t_stop",
        "Length of the circuit's transient (netlist .tran, simulations from a model) in s; 0 = auto, 10 R4 C2 of the chosen scale.",
    ),
    (
        "circuit.samples",
        "Output samples of the transient, both ends included (>= 2).",
    ),
];

/// Which build of the neuron the resistor values describe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CircuitScale {
    /// The published schematic (period of a few milliseconds).
    Schematic,
    /// The breadboard: R1, R3, R4 times `breadboard_factor` (period near half a second).
    Breadboard,
}

/// Where each neuron's bias voltage comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BiasMode {
    /// `vb_head` for class `head`, `vb_body` for all other classes.
    Fixed,
    /// `Vb = -alpha * s` (s = vsat / gain): the circuit neuron has the model's alpha exactly.
    Alpha,
}

/// Where the coupling resistors come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CouplingMode {
    /// `R_c = T / (C1 |D|)` from each edge's strength `D`.
    Model,
    /// `r_gap`, `r_head`, `r_body` by edge role.
    Fixed,
}

/// Orientation of the diode in the inhibitory (inverting) coupling stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InhibitoryDiode {
    /// Cathode at the inverter: the stage only draws current out of the driven neuron.
    OutOfDriven,
    /// Cathode at the driven neuron, as in the excitatory stage: the stage only injects current.
    IntoDriven,
}

/// `[circuit]`: the analog neuron's components and the coupling stages (SI units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircuitConfig {
    /// Schematic or breadboard resistor values.
    pub scale: CircuitScale,
    /// Factor on R1, R3, R4 of the breadboard build.
    pub breadboard_factor: f64,
    /// Membrane capacitor C1 (farads).
    pub c1: f64,
    /// Simulated-inductor capacitor C2 (farads).
    pub c2: f64,
    /// U2 output to V (ohms, schematic).
    pub r1: f64,
    /// U1 output to V (ohms, schematic).
    pub r3: f64,
    /// U2 + input to the bias (ohms, schematic).
    pub r4: f64,
    /// U1 gain feedback resistor (ohms).
    pub rf: f64,
    /// U1 gain ground resistor (ohms).
    pub rg: f64,
    /// Supply rails +-supply (volts).
    pub supply: f64,
    /// Op-amp output swing (volts).
    pub vsat: f64,
    /// Bias source of each neuron.
    pub bias: BiasMode,
    /// Bias of head-class neurons (volts).
    pub vb_head: f64,
    /// Bias of the other neurons (volts).
    pub vb_body: f64,
    /// Coupling resistors from the model's D or fixed.
    pub coupling: CouplingMode,
    /// Gap-junction coupling resistor (ohms).
    pub r_gap: f64,
    /// Head inhibition coupling resistor (ohms).
    pub r_head: f64,
    /// Body inhibition coupling resistor (ohms).
    pub r_body: f64,
    /// Diode orientation of the inhibitory stage.
    pub inhibitory_diode: InhibitoryDiode,
    /// Diode saturation current (amperes).
    pub diode_is: f64,
    /// Diode emission coefficient.
    pub diode_n: f64,
    /// Diode series resistance (ohms).
    pub diode_rs: f64,
    /// Thermal voltage (volts).
    pub diode_vt: f64,
    /// Transient length (seconds; 0 = auto).
    pub t_stop: f64,
    /// Transient samples.
    pub samples: usize,
}

impl Default for CircuitConfig {
    fn default() -> Self {
        CircuitConfig {
            scale: CircuitScale::Schematic,
            breadboard_factor: 100.0,
            c1: 0.01e-6,
            c2: 0.47e-6,
            r1: 1e3,
            r3: 2.2e3,
            r4: 10e3,
            rf: 100e3,
            rg: 100e3,
            supply: 12.0,
            vsat: 10.5,
            bias: BiasMode::Fixed,
            vb_head: 0.0,
            vb_body: -3.2,
            coupling: CouplingMode::Model,
            r_gap: 2e6,
            r_head: 1e6,
            r_body: 1e6,
            inhibitory_diode: InhibitoryDiode::OutOfDriven,
            diode_is: 2.52e-9,
            diode_n: 1.752,
            diode_rs: 0.568,
            diode_vt: 0.025852,
            t_stop: 0.0,
            samples: 4001,
        }
    }
}

impl CircuitConfig {
    /// Checks ranges; the error names the `circuit.KEY`.
    pub fn validate(&self) -> Result<(), Violation> {
        let positive = [
            ("circuit.breadboard_factor", self.breadboard_factor),
            ("circuit.c1", self.c1),
            ("circuit.c2", self.c2),
            ("circuit.r1", self.r1),
            ("circuit.r3", self.r3),
            ("circuit.r4", self.r4),
            ("circuit.rf", self.rf),
            ("circuit.rg", self.rg),
            ("circuit.supply", self.supply),
            ("circuit.vsat", self.vsat),
            ("circuit.r_gap", self.r_gap),
            ("circuit.r_head", self.r_head),
            ("circuit.r_body", self.r_body),
            ("circuit.diode_is", self.diode_is),
            ("circuit.diode_n", self.diode_n),
            ("circuit.diode_vt", self.diode_vt),
        ];
        for (k, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(violation(k, x, "must be a positive finite number"));
            }
        }
        for (k, x) in [
            ("circuit.vb_head", self.vb_head),
            ("circuit.vb_body", self.vb_body),
        ] {
            if !x.is_finite() {
                return Err(violation(k, x, "must be finite"));
            }
        }
        if !(self.diode_rs.is_finite() && self.diode_rs >= 0.0) {
            return Err(violation(
                "circuit.diode_rs",
                self.diode_rs,
                "must be finite and >= 0",
            ));
        }
        if !(self.t_stop.is_finite() && self.t_stop >= 0.0) {
            return Err(violation(
                "circuit.t_stop",
                self.t_stop,
                "must be finite and >= 0 (0 = auto)",
            ));
        }
        if self.vsat >= self.supply {
            return Err(violation(
                "circuit.vsat",
                self.vsat,
                format!("must be below circuit.supply = {}", self.supply),
            ));
        }
        if self.r4 <= self.r1 {
            return Err(violation(
                "circuit.r4",
                self.r4,
                format!(
                    "must exceed circuit.r1 = {} (else the simulated inductor has no positive inductance)",
                    self.r1
                ),
            ));
        }
        if self.samples < 2 {
            return Err(violation(
                "circuit.samples",
                self.samples,
                "must be at least 2",
            ));
        }
        self.validate_time_scales()
    }

    /// The circuit's time scales (docs/circuit.md): the fast time `T = (2/3) C1 R3 / (gain - 1)`
    /// against the slow `R4 C2` that the experiments run 40 of, and the rates `T / (C1 R)` of
    /// the resistors into the membrane. Past these ratios a transient takes more steps than
    /// the solver's budget (the breadboard factor scales both sides alike).
    fn validate_time_scales(&self) -> Result<(), Violation> {
        // The parts these ratios read, against their own ranges first: the error names the
        // part out of range rather than the ratio it spoils.
        for (k, x) in [
            ("circuit.c1", self.c1),
            ("circuit.c2", self.c2),
            ("circuit.r1", self.r1),
            ("circuit.r3", self.r3),
            ("circuit.r4", self.r4),
            ("circuit.rf", self.rf),
            ("circuit.rg", self.rg),
            ("circuit.r_gap", self.r_gap),
            ("circuit.r_head", self.r_head),
            ("circuit.r_body", self.r_body),
            ("circuit.breadboard_factor", self.breadboard_factor),
        ] {
            if let Some((_, r)) = RANGES.iter().find(|(key, _)| *key == k) {
                super::ranges::check(k, x, r)?;
            }
        }
        let gain = 1.0 + self.rf / self.rg;
        let t = (2.0 / 3.0) * self.c1 * self.r3 / (gain - 1.0);
        let ratio = self.r4 * self.c2 / t;
        if !(ratio <= MAX_SLOW_OVER_FAST) {
            return Err(violation(
                "circuit.c2",
                self.c2,
                format!(
                    "the slow time R4 C2 is {ratio:.3e} times the fast time (2/3) C1 R3 / (gain - 1) \
                     (gain = 1 + rf/rg), at most {MAX_SLOW_OVER_FAST:e}: raise circuit.c1 or \
                     circuit.r3, or lower circuit.r4 or circuit.c2"
                ),
            ));
        }
        let scale = match self.scale {
            CircuitScale::Schematic => 1.0,
            CircuitScale::Breadboard => self.breadboard_factor,
        };
        for (key, r, scaled) in [
            ("circuit.r1", self.r1, true),
            ("circuit.r_gap", self.r_gap, false),
            ("circuit.r_head", self.r_head, false),
            ("circuit.r_body", self.r_body, false),
        ] {
            let rate = t * scale / (self.c1 * r * if scaled { scale } else { 1.0 });
            if !(rate <= MAX_MEMBRANE_RATE) {
                return Err(violation(
                    key,
                    r,
                    format!(
                        "charges C1 at T / (C1 R) = {rate:.3e} per fast time, at most \
                         {MAX_MEMBRANE_RATE:e} (a stiffer circuit takes more steps than the \
                         solver's budget)"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The most the circuit's slow time `R4 C2` may be of its fast time (the schematic's: 320).
pub const MAX_SLOW_OVER_FAST: f64 = 1e4;

/// The fastest a resistor into the membrane may charge `C1`, per fast time (the schematic's
/// `R1`: 1.5).
pub const MAX_MEMBRANE_RATE: f64 = 100.0;

/// The ranges of the numeric keys of `[circuit]` (see [`super::ranges`]): parts one can buy
/// and a bench supply (1 ohm to 1 Gohm, 1 pF to 10 mF, up to 100 V), diodes from the
/// Schottky to the rectifier.
pub const RANGES: &[(&str, super::ranges::Range)] = {
    use super::ranges::{closed, positive};
    const OHMS: super::ranges::Range = closed(1.0, 1e9, "ohm");
    const FARADS: super::ranges::Range = closed(1e-12, 1e-2, "F");
    &[
        ("circuit.breadboard_factor", closed(1e-3, 1e4, "")),
        ("circuit.c1", FARADS),
        ("circuit.c2", FARADS),
        ("circuit.r1", OHMS),
        ("circuit.r3", OHMS),
        ("circuit.r4", OHMS),
        ("circuit.rf", OHMS),
        ("circuit.rg", OHMS),
        ("circuit.supply", closed(0.1, 100.0, "V")),
        ("circuit.vsat", positive(100.0, "V")),
        ("circuit.vb_head", closed(-100.0, 100.0, "V")),
        ("circuit.vb_body", closed(-100.0, 100.0, "V")),
        ("circuit.r_gap", OHMS),
        ("circuit.r_head", OHMS),
        ("circuit.r_body", OHMS),
        ("circuit.diode_is", closed(1e-18, 1e-3, "A")),
        ("circuit.diode_n", closed(0.5, 10.0, "")),
        ("circuit.diode_rs", closed(0.0, 1e6, "ohm")),
        ("circuit.diode_vt", closed(1e-3, 1.0, "V")),
        ("circuit.t_stop", closed(0.0, 1e4, "s")),
        ("circuit.samples", closed(2.0, 1e7, "samples")),
    ]
};
