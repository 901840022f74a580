//! The sections of a model file that the network and its solve read.

use super::{MAX_PAIRS, Violation, finite, fmt_f, is_identifier, unknown_of, violation};
use crate::neuron::{ModelKind, NeuronParams};
use crate::suggest::closest;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// `[simulation]`: the time span and the uniform output grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// First sample time.
    pub t_start: f64,
    /// Last sample time.
    pub t_end: f64,
    /// Number of samples on the uniform grid, both ends included.
    pub samples: usize,
}

impl Default for Simulation {
    fn default() -> Self {
        Simulation {
            t_start: 0.0,
            t_end: 2000.0,
            samples: 20001,
        }
    }
}

impl Simulation {
    /// The spacing of the output grid.
    pub fn dt(&self) -> f64 {
        (self.t_end - self.t_start) / (self.samples - 1) as f64
    }
}

/// The integration methods on offer (`[solver] method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Dormand-Prince 8(5,3) with 7th-order dense output, from the `differential-equations` crate.
    /// The right choice at tight tolerances.
    Dop853,
    /// Dormand-Prince 5(4) with 4th-order dense output, from the `differential-equations` crate.
    Dopri5,
    /// Verner 6(5) "efficient" pair with a 6th-order interpolant, from the `differential-equations`
    /// crate.
    Verner65,
}

impl Method {
    /// Every method, for help texts.
    pub const ALL: [Method; 3] = [Method::Dop853, Method::Dopri5, Method::Verner65];

    /// The model-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            Method::Dop853 => "dop853",
            Method::Dopri5 => "dopri5",
            Method::Verner65 => "verner65",
        }
    }
}

/// Which implementation integrates (`[solver] backend`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// undulate's allocation-free DOP853 (`solver::native`), the fast path.
    Native,
    /// The `differential-equations` crate, the reference path (all methods).
    Crate,
}

/// `[solver]`: the integrator and its error control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    /// Implementation.
    pub backend: Backend,
    /// Integration method.
    pub method: Method,
    /// Relative tolerance of the local error control.
    pub rtol: f64,
    /// Absolute tolerance of the local error control.
    pub atol: f64,
    /// Largest step the integrator may take (`inf` for no limit).
    pub max_step: f64,
    /// Give up after this many steps.
    pub max_steps: usize,
    /// The network whole or block by block ([`crate::solver::cascade`]). Left out of the
    /// model's TOML when `auto`, so that models without the key keep their fingerprints.
    #[serde(default, skip_serializing_if = "SolverPath::is_auto")]
    pub path: SolverPath,
    /// Wall-time budget of a run's solves in seconds (the network's, the closed loop's and an
    /// analysis's Lyapunov solve each get it): past it the run ends with an error that says
    /// where it got to. Left out of the model's TOML at its default, so that models without the
    /// key keep their fingerprints.
    #[serde(
        default = "SolverConfig::default_max_wall_seconds",
        skip_serializing_if = "SolverConfig::is_default_max_wall_seconds"
    )]
    pub max_wall_seconds: f64,
}

/// How the network is integrated (`[solver] path`): whole, block by block along its dependency
/// graph (the cascade), or whichever the network calls for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolverPath {
    /// The cascade where it pays ([`crate::solver::cascade::pays`]), else the whole system.
    #[default]
    Auto,
    /// Block by block (native dopri5 only); a network of one block is integrated whole.
    Cascade,
    /// The whole network as one system.
    Whole,
}

impl SolverPath {
    /// Whether this is the default, `auto`.
    pub fn is_auto(&self) -> bool {
        *self == SolverPath::Auto
    }

    /// The model-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            SolverPath::Auto => "auto",
            SolverPath::Cascade => "cascade",
            SolverPath::Whole => "whole",
        }
    }
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            backend: Backend::Native,
            method: Method::Dop853,
            rtol: 1e-6,
            atol: 1e-9,
            max_step: f64::INFINITY,
            max_steps: 10_000_000,
            path: SolverPath::Auto,
            max_wall_seconds: SolverConfig::DEFAULT_MAX_WALL_SECONDS,
        }
    }
}

impl SolverConfig {
    /// The default of `solver.max_wall_seconds`: an hour.
    pub const DEFAULT_MAX_WALL_SECONDS: f64 = 3600.0;

    fn default_max_wall_seconds() -> f64 {
        Self::DEFAULT_MAX_WALL_SECONDS
    }

    fn is_default_max_wall_seconds(x: &f64) -> bool {
        *x == Self::DEFAULT_MAX_WALL_SECONDS
    }

    /// `solver.max_wall_seconds` as a duration (a value too large for one is no budget).
    pub fn wall_budget(&self) -> std::time::Duration {
        std::time::Duration::try_from_secs_f64(self.max_wall_seconds)
            .unwrap_or(std::time::Duration::MAX)
    }
}

/// The neuron classes (`[neurons.head]`, `[neurons.body]`, and any others a custom network names).
pub type NeuronClasses = BTreeMap<String, NeuronParams>;

/// The paper's head neurons (oscillatory, alpha below the Hopf point).
pub fn head_class() -> NeuronParams {
    NeuronParams {
        model: ModelKind::Fhn,
        epsilon: 0.08,
        gamma: 0.8,
        alpha: 0.46,
        morris_lecar: None,
    }
}

/// The paper's body neurons (excitable).
pub fn body_class() -> NeuronParams {
    NeuronParams {
        model: ModelKind::Fhn,
        epsilon: 0.08,
        gamma: 0.8,
        alpha: 0.47,
        morris_lecar: None,
    }
}

/// The default classes: `head` and `body` as in the paper.
pub fn default_classes() -> NeuronClasses {
    BTreeMap::from([
        ("head".to_string(), head_class()),
        ("body".to_string(), body_class()),
    ])
}

/// Which network `[network]` describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Topology {
    /// The paper's network: a head oscillator pair and `pairs - 1` body pairs, built from
    /// `[coupling]`; `[[network.edges]]` are added to it.
    Chain,
    /// Only the neurons of `[[network.neurons]]` and the edges of `[[network.edges]]`.
    Custom,
}

/// One neuron of a custom network (`[[network.neurons]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NeuronSpec {
    /// Unique name, used by edges, `[initial]` and output columns.
    pub name: String,
    /// The `[neurons.*]` class whose parameters it takes.
    #[serde(default = "default_class_name")]
    pub class: String,
    /// A constant external current on this neuron, added to `coupling.drive`.
    #[serde(default)]
    pub drive: f64,
    /// Body pair this neuron belongs to (muscles and wave metrics use it); read from names like
    /// `V3`/`D3` when not given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pair: Option<usize>,
    /// `"ventral"` or `"dorsal"`; read from a leading `V`/`D` of the name when not given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub side: Option<Side>,
}

fn default_class_name() -> String {
    "body".to_string()
}

fn default_true() -> bool {
    true
}

/// One coupling (`[[network.edges]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeSpec {
    /// Pre-synaptic (driving) neuron.
    pub from: String,
    /// Post-synaptic (driven) neuron: the one whose equation gets the current.
    pub to: String,
    /// Strength: positive for a gap junction or excitatory synapse, negative for inhibition.
    #[serde(rename = "D")]
    pub d: f64,
    /// `true`: `D max(v_from - v_to, 0)`; `false`: `D (v_from - v_to)`.
    #[serde(default = "default_true")]
    pub rectified: bool,
}

/// `[network]`: the topology.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkConfig {
    /// `"chain"` (the paper's) or `"custom"`.
    pub topology: Topology,
    /// Number of dorsal/ventral pairs in the chain, the head pair included.
    pub pairs: usize,
    /// Neurons of a custom network.
    pub neurons: Vec<NeuronSpec>,
    /// Extra edges (chain) or all edges (custom).
    pub edges: Vec<EdgeSpec>,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        NetworkConfig {
            topology: Topology::Chain,
            pairs: 12,
            neurons: Vec::new(),
            edges: Vec::new(),
        }
    }
}

/// `[coupling]`: the strengths of the chain's couplings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingConfig {
    /// Mutual inhibition of the head pair (Dhead).
    pub head_inhibition: f64,
    /// Dorsal/ventral inhibition inside each body pair (Drest).
    pub body_inhibition: f64,
    /// Gap junctions down each side of the chain (Dgap).
    pub gap: f64,
    /// Constant current on every neuron (J).
    pub drive: f64,
    /// Whether the chain's couplings are rectified (the paper) or plain diffusive.
    pub rectified: bool,
}

impl Default for CouplingConfig {
    fn default() -> Self {
        CouplingConfig {
            head_inhibition: -0.2,
            body_inhibition: 0.0,
            gap: 0.05,
            drive: 0.0,
            rectified: true,
        }
    }
}

/// `[initial]`: explicit `(v, w)` starting states by neuron name; unlisted neurons start at rest.
pub type InitialStates = BTreeMap<String, [f64; 2]>;

/// The paper's symmetry-breaking start of the head pair.
pub fn default_initial() -> InitialStates {
    BTreeMap::from([
        ("V0".to_string(), [1.0, -0.49]),
        ("D0".to_string(), [1.0, -0.51]),
    ])
}

/// The ranges of the numeric keys of these sections (see [`super::ranges`]). Times are in model
/// time units (the paper's head period is 37.7); potentials and gates of the FitzHugh-Nagumo
/// form are of order 1, Morris-Lecar's in mV (their own ranges: `neuron::morris_lecar`).
pub const RANGES: &[(&str, super::ranges::Range)] = {
    use super::ranges::{closed, positive};
    &[
        ("simulation.t_start", closed(-1e9, 1e9, "time units")),
        ("simulation.t_end", closed(-1e9, 1e9, "time units")),
        ("simulation.samples", closed(2.0, 1e12, "samples")),
        ("solver.rtol", closed(1e-14, 1.0, "")),
        ("solver.atol", closed(1e-15, 1.0, "")),
        ("solver.max_step", positive(f64::INFINITY, "time units")),
        ("solver.max_steps", closed(1.0, 1e12, "steps")),
        ("solver.max_wall_seconds", closed(1e-3, 1e9, "seconds")),
        // The slow time scale and the gate's decay: beyond 100 the slow variable is the fast
        // one (a stiff system no explicit step resolves within the budget); below 1e-6 it
        // never moves in any run the budget allows.
        ("neurons.*.epsilon", closed(1e-6, 100.0, "")),
        ("neurons.*.gamma", closed(1e-6, 100.0, "")),
        ("neurons.*.alpha", closed(-100.0, 100.0, "")),
        (
            "network.pairs",
            closed(1.0, super::MAX_PAIRS as f64, "pairs"),
        ),
        (
            "network.neurons.*.pair",
            closed(0.0, super::MAX_PAIRS as f64, ""),
        ),
        ("network.neurons.*.drive", closed(-100.0, 100.0, "")),
        ("network.edges.*.D", closed(-100.0, 100.0, "")),
        ("coupling.head_inhibition", closed(-100.0, 100.0, "")),
        ("coupling.body_inhibition", closed(-100.0, 100.0, "")),
        ("coupling.gap", closed(-100.0, 100.0, "")),
        ("coupling.drive", closed(-100.0, 100.0, "")),
        ("initial.*", closed(-1e3, 1e3, "")),
    ]
};

impl Simulation {
    /// Checks ranges: a finite span forwards in time, at least two samples.
    pub(crate) fn validate(&self) -> Result<(), Violation> {
        let s = self;
        finite("simulation.t_start", s.t_start)?;
        finite("simulation.t_end", s.t_end)?;
        if s.t_end <= s.t_start {
            return Err(violation(
                "simulation.t_end",
                s.t_end,
                format!("must be greater than simulation.t_start = {}", s.t_start),
            ));
        }
        if s.samples < 2 {
            return Err(violation(
                "simulation.samples",
                s.samples,
                "must be at least 2",
            ));
        }
        Ok(())
    }
}

impl SolverConfig {
    /// Checks ranges and that the backend implements the method and path.
    pub(crate) fn validate(&self) -> Result<(), Violation> {
        let v = self;
        for (k, x) in [("solver.rtol", v.rtol), ("solver.atol", v.atol)] {
            if !(x.is_finite() && x > 0.0) {
                return Err(violation(k, fmt_f(x), "must be a positive finite number"));
            }
        }
        if v.rtol < 1e-14 {
            return Err(violation(
                "solver.rtol",
                fmt_f(v.rtol),
                "below 1e-14 the error control cannot be met in double precision",
            ));
        }
        if v.backend == Backend::Native && !matches!(v.method, Method::Dop853 | Method::Dopri5) {
            return Err(violation(
                "solver.method",
                format!("{:?}", v.method.name()),
                "the native backend implements dop853 and dopri5; set solver.backend = \"crate\" for other methods",
            ));
        }
        if v.path == SolverPath::Cascade
            && (v.backend, v.method) != (Backend::Native, Method::Dopri5)
        {
            return Err(violation(
                "solver.path",
                "\"cascade\"",
                "the cascade integrates with the native dopri5: set solver.method = \"dopri5\" and solver.backend = \"native\" (or solver.path = \"whole\")",
            ));
        }
        if !(v.max_step > 0.0) {
            return Err(violation(
                "solver.max_step",
                fmt_f(v.max_step),
                "must be positive (inf for no limit)",
            ));
        }
        if v.max_steps == 0 {
            return Err(violation("solver.max_steps", 0, "must be at least 1"));
        }
        Ok(())
    }
}

/// Checks every neuron class's ranges, and that only a Morris-Lecar class has Morris-Lecar
/// parameters.
pub(crate) fn validate_classes(classes: &NeuronClasses) -> Result<(), Violation> {
    for (name, p) in classes {
        finite(&format!("neurons.{name}.epsilon"), p.epsilon)?;
        finite(&format!("neurons.{name}.gamma"), p.gamma)?;
        finite(&format!("neurons.{name}.alpha"), p.alpha)?;
        if p.epsilon <= 0.0 {
            return Err(violation(
                format!("neurons.{name}.epsilon"),
                p.epsilon,
                "must be positive",
            ));
        }
        if p.gamma <= 0.0 {
            return Err(violation(
                format!("neurons.{name}.gamma"),
                p.gamma,
                "must be positive",
            ));
        }
        match (p.model, &p.morris_lecar) {
            (crate::neuron::ModelKind::MorrisLecar, Some(q)) => {
                if let Some((k, x, why)) = q.violation() {
                    return Err(violation(
                        format!("neurons.{name}.morris_lecar.{k}"),
                        fmt_f(x),
                        why,
                    ));
                }
            }
            (crate::neuron::ModelKind::MorrisLecar, None) | (_, None) => {}
            (kind, Some(_)) => {
                return Err(violation(
                    format!("neurons.{name}.morris_lecar"),
                    "[table]",
                    format!(
                        "only a class with model = \"morris_lecar\" reads it (this one is \"{kind}\"); remove it or set neurons.{name}.model = \"morris_lecar\""
                    ),
                ));
            }
        }
    }
    Ok(())
}

impl CouplingConfig {
    /// Checks that every strength is finite.
    pub(crate) fn validate(&self) -> Result<(), Violation> {
        let c = self;
        for (k, x) in [
            ("coupling.head_inhibition", c.head_inhibition),
            ("coupling.body_inhibition", c.body_inhibition),
            ("coupling.gap", c.gap),
            ("coupling.drive", c.drive),
        ] {
            finite(k, x)?;
        }
        Ok(())
    }
}

impl NetworkConfig {
    /// Checks the topology against the neuron classes, the neurons' names and the edges'
    /// ends; returns the neurons' names in order.
    pub(crate) fn validate(&self, classes: &NeuronClasses) -> Result<Vec<String>, Violation> {
        let n = self;
        match n.topology {
            Topology::Chain => {
                if n.pairs < 1 {
                    return Err(violation("network.pairs", n.pairs, "must be at least 1"));
                }
                if n.pairs > MAX_PAIRS {
                    return Err(violation(
                        "network.pairs",
                        n.pairs,
                        format!(
                            "at most {MAX_PAIRS} (a chain's neuron names alone would fill the \
                             memory; the memory check refuses far fewer on any real machine)"
                        ),
                    ));
                }
                for class in ["head", "body"] {
                    if !classes.contains_key(class) {
                        return Err(violation(
                            format!("neurons.{class}"),
                            "(missing)",
                            "the chain topology needs this class",
                        ));
                    }
                }
                if !n.neurons.is_empty() {
                    return Err(violation(
                        "network.neurons",
                        format!("[{} neurons]", n.neurons.len()),
                        "only a custom topology lists neurons; set network.topology = \"custom\"",
                    ));
                }
            }
            Topology::Custom => {
                if n.neurons.is_empty() {
                    return Err(violation(
                        "network.neurons",
                        "[]",
                        "a custom topology needs at least one neuron",
                    ));
                }
            }
        }
        // Names in order, and by their lower case (names differ ignoring case): loading is linear
        // in the network's size.
        let mut names: Vec<String> = Vec::new();
        let mut by_lower: std::collections::HashMap<String, usize> = Default::default();
        match n.topology {
            Topology::Chain => {
                for k in 0..n.pairs {
                    names.push(format!("V{k}"));
                    names.push(format!("D{k}"));
                }
            }
            Topology::Custom => {
                for (i, spec) in n.neurons.iter().enumerate() {
                    let key = format!("network.neurons.{i}.name");
                    if spec.name.is_empty() {
                        return Err(violation(key, "\"\"", "a neuron needs a name"));
                    }
                    if !is_identifier(&spec.name) {
                        return Err(violation(
                            key,
                            format!("{:?}", spec.name),
                            "a neuron name must be an identifier: ASCII letters, digits and `_`, \
                             not starting with a digit (it names CSV columns, netlist nodes and \
                             XPPAUT variables)",
                        ));
                    }
                    if let Some(&j) = by_lower.get(&spec.name.to_ascii_lowercase()) {
                        let why = if names[j] == spec.name {
                            format!("names must be unique (neuron {j} has it too)")
                        } else {
                            format!(
                                "names must be unique ignoring case (neuron {j} is {:?}; the \
                                 netlist and XPPAUT do not tell case apart)",
                                names[j]
                            )
                        };
                        return Err(violation(key, format!("{:?}", spec.name), why));
                    }
                    if !classes.contains_key(&spec.class) {
                        return Err(violation(
                            format!("network.neurons.{i}.class"),
                            format!("{:?}", spec.class),
                            unknown_of("neuron class", &spec.class, classes.keys()),
                        ));
                    }
                    finite(&format!("network.neurons.{i}.drive"), spec.drive)?;
                    by_lower.insert(spec.name.to_ascii_lowercase(), names.len());
                    names.push(spec.name.clone());
                }
            }
        }
        let known: std::collections::HashSet<&str> = names.iter().map(String::as_str).collect();
        for (i, e) in n.edges.iter().enumerate() {
            for (field, name) in [("from", &e.from), ("to", &e.to)] {
                if !known.contains(name.as_str()) {
                    return Err(violation(
                        format!("network.edges.{i}.{field}"),
                        format!("{name:?}"),
                        unknown_of("neuron", name, names.iter()),
                    ));
                }
            }
            if e.from == e.to {
                return Err(violation(
                    format!("network.edges.{i}.to"),
                    format!("{:?}", e.to),
                    format!(
                        "an edge from {:?} to itself couples nothing (max(v - v, 0) = 0)",
                        e.from
                    ),
                ));
            }
            finite(&format!("network.edges.{i}.D"), e.d)?;
        }
        Ok(names)
    }

    /// Checks that every neuron class is used: an unused one is almost always a misspelt
    /// section name.
    pub(crate) fn validate_classes_used(&self, classes: &NeuronClasses) -> Result<(), Violation> {
        let used: Vec<&str> = match self.topology {
            Topology::Chain => vec!["head", "body"],
            Topology::Custom => self.neurons.iter().map(|s| s.class.as_str()).collect(),
        };
        for class in classes.keys() {
            if !used.contains(&class.as_str())
                && !(self.topology == Topology::Custom && (class == "head" || class == "body"))
            {
                let hint = closest(class, used.iter().copied())
                    .map(|s| format!(" (did you mean `neurons.{s}`?)"))
                    .unwrap_or_default();
                return Err(violation(
                    format!("neurons.{class}"),
                    "{...}",
                    format!("no neuron uses this class{hint}"),
                ));
            }
        }
        Ok(())
    }
}

/// Checks that every initial state names a neuron of `names` and is finite.
pub(crate) fn validate_initial(initial: &InitialStates, names: &[String]) -> Result<(), Violation> {
    let known: std::collections::HashSet<&str> = names.iter().map(String::as_str).collect();
    for (name, state) in initial {
        if !known.contains(name.as_str()) {
            return Err(violation(
                format!("initial.{name}"),
                format!("[{}, {}]", state[0], state[1]),
                unknown_of("neuron", name, names.iter()),
            ));
        }
        if !state.iter().all(|x| x.is_finite()) {
            return Err(violation(
                format!("initial.{name}"),
                format!("[{}, {}]", state[0], state[1]),
                "must be finite",
            ));
        }
    }
    Ok(())
}

/// Which side of the body a neuron drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// Ventral (`V`).
    Ventral,
    /// Dorsal (`D`).
    Dorsal,
}
