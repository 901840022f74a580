//! A model's network as NeuroML2 and LEMS documents.

use crate::NeuromlError;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use undulate_core::coupling::Rectification;
use undulate_core::model::{Mechanics, Model};
use undulate_core::network::{Network, Side};
use undulate_core::neuron::ModelKind;

/// The file of the component types, beside the network.
pub const TYPES_FILE: &str = "undulate_types.xml";

/// The component types: the same for every model.
pub(crate) const TYPES_XML: &str = include_str!("types.xml");

/// The silent pre-synaptic end of every coupling (NeuroML's `silentSynapse`).
pub(crate) const SILENT_ID: &str = "undulate_silent";

/// The id of the network element (the LEMS simulation's target).
pub(crate) const NETWORK_ID: &str = "network";

/// The prefix of the properties that carry undulate's own settings.
pub(crate) const PROPERTY_PREFIX: &str = "undulate:";

/// What to export and how.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportOptions {
    /// `NAME` of `NAME.net.nml` and `LEMS_NAME.xml` (an identifier: letters, digits, `_`).
    pub name: String,
    /// The engines' fixed integration step in model time units (ms in the files); `None`: the
    /// model's output grid spacing.
    pub step: Option<f64>,
    /// Where the model came from, for the files' notes.
    pub source: String,
}

impl ExportOptions {
    /// Options with the given name, the grid's step and no source note.
    pub fn named(name: &str) -> Self {
        ExportOptions {
            name: name.to_string(),
            step: None,
            source: String::new(),
        }
    }
}

/// The three documents of one export.
#[derive(Debug, Clone, PartialEq)]
pub struct Export {
    /// `NAME`.
    pub name: String,
    /// `NAME.net.nml`: the network.
    pub network: String,
    /// `undulate_types.xml`: the component types.
    pub types: String,
    /// `LEMS_NAME.xml`: the components and the simulation.
    pub lems: String,
}

impl Export {
    /// The file names, in the order [`Export::write`] writes them.
    pub fn file_names(&self) -> [String; 3] {
        [
            TYPES_FILE.to_string(),
            format!("{}.net.nml", self.name),
            format!("LEMS_{}.xml", self.name),
        ]
    }

    /// The `.dat` file the LEMS simulation writes (beside it): time, then one column per
    /// neuron's membrane potential, in SI units (s, V).
    pub fn data_file(&self) -> String {
        format!("{}.v.dat", self.name)
    }

    /// Writes the three files into `dir` (created if missing), each atomically; returns their
    /// paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, NeuromlError> {
        std::fs::create_dir_all(dir).map_err(|source| NeuromlError::Io {
            path: dir.display().to_string(),
            source,
        })?;
        let mut written = Vec::new();
        for (name, text) in
            self.file_names()
                .into_iter()
                .zip([&self.types, &self.network, &self.lems])
        {
            let path = dir.join(name);
            undulate_core::output::write_atomic(&path, |w| w.write_all(text.as_bytes())).map_err(
                |e| NeuromlError::Io {
                    path: path.display().to_string(),
                    source: std::io::Error::other(e.to_string()),
                },
            )?;
            written.push(path);
        }
        Ok(written)
    }
}

/// A number as the files write it: Rust's shortest representation that reads back to the same
/// bits, in positional notation (which every LEMS and NeuroML reader parses).
pub(crate) fn num(x: f64) -> String {
    if x == 0.0 {
        // -0 and 0 are the same number for every engine, and for the import's sums.
        return "0".into();
    }
    format!("{x}")
}

/// Escapes text for an XML attribute or element (the five predefined entities). The documents
/// have a fixed shape, so they are formatted directly; only free text (model paths) needs this.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '-' if out.ends_with('-') => out.push_str("&#45;"),
            c => out.push(c),
        }
    }
    out
}

fn refuse(key: impl Into<String>, value: impl Into<String>, reason: &str) -> NeuromlError {
    NeuromlError::Unsupported {
        key: key.into(),
        value: value.into(),
        reason: reason.into(),
    }
}

/// The keys whose values NeuroML cannot hold, checked before anything is written.
fn check_exportable(model: &Model) -> Result<(), NeuromlError> {
    if model.body.mechanics == Mechanics::Elastic {
        return Err(refuse(
            "body.mechanics",
            "\"elastic\"",
            "the elastic body is integrated together with the neurons (one closed loop) and \
             NeuroML holds the network only; set body.mechanics = \"kinematic\"",
        ));
    }
    if model.proprioception.gain != 0.0 {
        return Err(refuse(
            "proprioception.gain",
            num(model.proprioception.gain),
            "stretch-receptor feedback needs the elastic body, which NeuroML cannot hold",
        ));
    }
    let used: Vec<&str> = match model.network.topology {
        undulate_core::model::Topology::Chain => vec!["head", "body"],
        undulate_core::model::Topology::Custom => model
            .network
            .neurons
            .iter()
            .map(|n| n.class.as_str())
            .collect(),
    };
    for (name, p) in &model.neurons {
        if used.contains(&name.as_str()) && p.model == ModelKind::MorrisLecar {
            return Err(refuse(
                format!("neurons.{name}.model"),
                "\"morris_lecar\"",
                "the NeuroML export writes the FitzHugh-Nagumo-form neurons (\"fhn\", \"keener\") \
                 only",
            ));
        }
    }
    Ok(())
}

/// The LEMS component type of a neuron model.
pub(crate) fn cell_type(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::Fhn => "undulateFhnCell",
        ModelKind::Keener => "undulateKeenerCell",
        ModelKind::MorrisLecar => unreachable!("refused by check_exportable"),
    }
}

/// The LEMS component type of a coupling.
pub(crate) fn coupling_type(r: Rectification) -> &'static str {
    match r {
        Rectification::Rectified => "undulateRectifiedCoupling",
        Rectification::Plain => "undulateDiffusiveCoupling",
    }
}

fn is_nml_id(name: &str) -> bool {
    undulate_core::model::is_identifier(name)
}

/// The default `NAME` of a model read from `model` (`None`: the embedded default, `paper`): the
/// file's stem with every character that is not an ASCII letter, digit or `_` replaced by `_`,
/// and `_` before a leading digit.
pub fn default_name(model: Option<&Path>) -> String {
    let Some(path) = model else {
        return "paper".into();
    };
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut name: String = stem
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if !name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
        name.insert(0, '_');
    }
    name
}

/// Writes a model's network as NeuroML2 and LEMS (nothing is written to disk: see
/// [`Export::write`]).
pub fn export(model: &Model, options: &ExportOptions) -> Result<Export, NeuromlError> {
    let name = &options.name;
    if !is_nml_id(name) {
        return Err(NeuromlError::Option {
            option: "--name",
            value: format!("{name:?}"),
            reason: "must be an identifier (ASCII letters, digits and `_`, not starting with a \
                     digit): it names the files and the NeuroML document"
                .into(),
        });
    }
    let network = Network::from_model(model).map_err(|v| NeuromlError::Model {
        key: v.key,
        value: v.value,
        reason: v.reason,
    })?;
    check_exportable(model)?;
    let sim = &model.simulation;
    let step = options.step.unwrap_or_else(|| sim.dt());
    let length = sim.t_end - sim.t_start;
    if !(step.is_finite() && step > 0.0 && step <= length) {
        return Err(NeuromlError::Option {
            option: "--step",
            value: num(step),
            reason: format!(
                "must be positive and at most the run's length {}",
                num(length)
            ),
        });
    }
    let initial = network.initial_states(model);
    let note = format!(
        "Written by undulate {} from {} (model fingerprint {}).",
        undulate_core::VERSION,
        if options.source.is_empty() {
            "a model"
        } else {
            &options.source
        },
        model.fingerprint()
    );
    let doc = Document {
        name,
        note: &note,
        model,
        network: &network,
        components: LemsComponents::of(&network, &initial),
    };
    let net = doc.network_nml();
    let lems = doc.lems_xml(length, step);
    Ok(Export {
        name: name.clone(),
        network: net,
        types: TYPES_XML.to_string(),
        lems,
    })
}

/// The components the exported network uses: couplings and cells, each written once.
struct LemsComponents<'n> {
    /// Coupling components: one per distinct (kind, strength bits), in order of first use.
    couplings: Vec<(Rectification, u64)>,
    /// The network's edges that add anything, each with its coupling component.
    edge_component: Vec<(&'n undulate_core::network::Edge, usize)>,
    /// Cell component lines (with `CELL_ID` for the id), one per distinct set of numbers.
    cells: Vec<String>,
    /// Each neuron's cell component.
    cell_of: Vec<usize>,
}

impl<'n> LemsComponents<'n> {
    /// The components of `network` (whose neurons start at `initial`).
    fn of(network: &'n Network, initial: &[(f64, f64)]) -> Self {
        // Coupling components: one per distinct (kind, strength), in order of first use.
        let mut couplings: Vec<(Rectification, u64)> = Vec::new();
        let mut edge_component = Vec::new();
        for e in &network.edges {
            if e.strength == 0.0 {
                // Adds exactly nothing (the compiled network drops it too).
                continue;
            }
            let key = (e.rectification, e.strength.to_bits());
            let k = match couplings.iter().position(|c| *c == key) {
                Some(k) => k,
                None => {
                    couplings.push(key);
                    couplings.len() - 1
                }
            };
            edge_component.push((e, k));
        }
        // Cell components: one per distinct set of numbers (every body neuron of the chain
        // shares one), so that NEURON compiles one mechanism for each.
        let mut cells: Vec<String> = Vec::new();
        let mut cell_of = Vec::new();
        for (n, (v0, w0)) in network.neurons.iter().zip(initial) {
            let p = &n.params;
            let line = format!(
                "<{} id=\"CELL_ID\" C=\"1pF\" epsilon=\"{}\" gamma=\"{}\" alpha=\"{}\" I=\"{}\" v0=\"{}mV\" w0=\"{}\"/>",
                cell_type(p.model),
                num(p.epsilon),
                num(p.gamma),
                num(p.alpha),
                num(n.drive),
                num(*v0),
                num(*w0)
            );
            let k = match cells.iter().position(|c| *c == line) {
                Some(k) => k,
                None => {
                    cells.push(line);
                    cells.len() - 1
                }
            };
            cell_of.push(k);
        }
        LemsComponents {
            couplings,
            edge_component,
            cells,
            cell_of,
        }
    }

    /// The id of coupling component `k`.
    fn coupling_id(&self, k: usize) -> String {
        let (r, _) = self.couplings[k];
        match r {
            Rectification::Rectified => format!("rectified_{k}"),
            Rectification::Plain => format!("plain_{k}"),
        }
    }
}

/// What both exported documents are written from.
struct Document<'a> {
    name: &'a str,
    /// The provenance note both carry.
    note: &'a str,
    model: &'a Model,
    network: &'a Network,
    components: LemsComponents<'a>,
}

impl Document<'_> {
    /// `NAME.net.nml`: the settings and the neurons' properties, one population per neuron and
    /// one projection per coupling.
    fn network_nml(&self) -> String {
        let (name, network) = (self.name, self.network);
        let mut net = String::new();
        let _ = writeln!(net, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
        let _ = writeln!(
            net,
            "<neuroml xmlns=\"http://www.neuroml.org/schema/neuroml2\" \
             xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" \
             xsi:schemaLocation=\"http://www.neuroml.org/schema/neuroml2 \
             https://raw.github.com/NeuroML/NeuroML2/development/Schemas/NeuroML2/NeuroML_v2.3.xsd\" \
             id=\"{name}\">"
        );
        let _ = writeln!(
            net,
            "    <notes>{} The cells and couplings are components of the types in {TYPES_FILE}, \
             defined in LEMS_{name}.xml.</notes>",
            escape(self.note)
        );
        let _ = writeln!(net, "    <silentSynapse id=\"{SILENT_ID}\"/>");
        let _ = writeln!(net, "    <network id=\"{NETWORK_ID}\">");
        for (key, value) in recorded_settings(self.model) {
            let _ = writeln!(
                net,
                "        <property tag=\"{PROPERTY_PREFIX}{key}\" value=\"{value}\"/>"
            );
        }
        write_neuron_properties(&mut net, network);
        for (n, k) in network.neurons.iter().zip(&self.components.cell_of) {
            let _ = writeln!(
                net,
                "        <population id=\"{}\" component=\"cell_{k}\" size=\"1\" type=\"population\"/>",
                n.name
            );
        }
        for (j, (e, k)) in self.components.edge_component.iter().enumerate() {
            let (from, to) = (&network.neurons[e.from].name, &network.neurons[e.to].name);
            let _ = writeln!(
                net,
                "        <continuousProjection id=\"edge{j}_{from}_{to}\" presynapticPopulation=\"{from}\" postsynapticPopulation=\"{to}\">"
            );
            let _ = writeln!(
                net,
                "            <continuousConnection id=\"0\" preCell=\"0\" postCell=\"0\" preComponent=\"{SILENT_ID}\" postComponent=\"{}\"/>",
                self.components.coupling_id(*k)
            );
            let _ = writeln!(net, "        </continuousProjection>");
        }
        let _ = writeln!(net, "    </network>");
        let _ = writeln!(net, "</neuroml>");
        net
    }

    /// `LEMS_NAME.xml`: the components and a simulation of `length` at `step` recording every
    /// neuron's potential.
    fn lems_xml(&self, length: f64, step: f64) -> String {
        let (name, model, network) = (self.name, self.model, self.network);
        let (cells, couplings) = (&self.components.cells, &self.components.couplings);
        let mut lems = String::new();
        let _ = writeln!(lems, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
        let _ = writeln!(lems, "<Lems>");
        let _ = writeln!(lems, "    <!-- {} -->", escape(self.note));
        let _ = writeln!(
            lems,
            "    <!-- Run with: jnml LEMS_{name}.xml (jLEMS, RK4) or pynml LEMS_{name}.xml -neuron -run (NEURON) -->"
        );
        let _ = writeln!(lems, "    <Target component=\"sim\"/>");
        for inc in [
            "Cells.xml",
            "Networks.xml",
            "Simulation.xml",
            "Synapses.xml",
        ] {
            let _ = writeln!(lems, "    <Include file=\"{inc}\"/>");
        }
        let _ = writeln!(lems, "    <Include file=\"{TYPES_FILE}\"/>");
        let _ = writeln!(lems, "    <Include file=\"{name}.net.nml\"/>");
        for (k, line) in cells.iter().enumerate() {
            let _ = writeln!(
                lems,
                "    {}",
                line.replace("CELL_ID", &format!("cell_{k}"))
            );
        }
        for (k, (r, bits)) in couplings.iter().enumerate() {
            let _ = writeln!(
                lems,
                "    <{} id=\"{}\" D=\"{}\"/>",
                coupling_type(*r),
                self.components.coupling_id(k),
                num(f64::from_bits(*bits))
            );
        }
        let _ = writeln!(
            lems,
            "    <Simulation id=\"sim\" length=\"{}ms\" step=\"{}ms\" target=\"{NETWORK_ID}\" seed=\"0\">",
            num(length),
            num(step)
        );
        // jLEMS integrates with RK4 at the fixed step; NEURON with CVODE at the model's
        // tolerances (its fixed-step method would take its first step from its own initial
        // potential, -65 mV, before the cells set theirs).
        let _ = writeln!(lems, "        <Meta for=\"jlems\" method=\"rk4\"/>");
        let _ = writeln!(
            lems,
            "        <Meta for=\"neuron\" method=\"cvode\" abs_tolerance=\"{}\" rel_tolerance=\"{}\"/>",
            num(model.solver.atol),
            num(model.solver.rtol)
        );
        let _ = writeln!(
            lems,
            "        <OutputFile id=\"potentials\" fileName=\"{name}.v.dat\">"
        );
        for n in &network.neurons {
            let _ = writeln!(
                lems,
                "            <OutputColumn id=\"{0}\" quantity=\"{0}[0]/v\"/>",
                n.name
            );
        }
        let _ = writeln!(lems, "        </OutputFile>");
        let _ = writeln!(lems, "    </Simulation>");
        let _ = writeln!(lems, "</Lems>");
        lems
    }
}

/// The simulation and solver settings the network records as properties (the import reads
/// them back as overrides).
fn recorded_settings(model: &Model) -> [(&'static str, String); 9] {
    let sim = &model.simulation;
    [
        ("simulation.t_start", num(sim.t_start)),
        ("simulation.t_end", num(sim.t_end)),
        ("simulation.samples", sim.samples.to_string()),
        (
            "solver.backend",
            format!("{:?}", model.solver.backend).to_lowercase(),
        ),
        ("solver.method", model.solver.method.name().to_string()),
        ("solver.rtol", num(model.solver.rtol)),
        ("solver.atol", num(model.solver.atol)),
        (
            "solver.max_step",
            if model.solver.max_step.is_infinite() {
                "inf".into()
            } else {
                num(model.solver.max_step)
            },
        ),
        ("solver.max_steps", model.solver.max_steps.to_string()),
    ]
}

/// Each neuron's class and body place, as properties of the network (jLEMS does not build
/// populations that have property children).
fn write_neuron_properties(net: &mut String, network: &Network) {
    for n in &network.neurons {
        let name = &n.name;
        let _ = writeln!(
            net,
            "        <property tag=\"{PROPERTY_PREFIX}class.{name}\" value=\"{}\"/>",
            escape(&n.class)
        );
        if let Some(pair) = n.pair {
            let _ = writeln!(
                net,
                "        <property tag=\"{PROPERTY_PREFIX}pair.{name}\" value=\"{pair}\"/>"
            );
        }
        if let Some(side) = n.side {
            let side = match side {
                Side::Ventral => "ventral",
                Side::Dorsal => "dorsal",
            };
            let _ = writeln!(
                net,
                "        <property tag=\"{PROPERTY_PREFIX}side.{name}\" value=\"{side}\"/>"
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_to_their_bits() {
        for x in [0.08, -0.2, 1.0 / 3.0, -1.0033186, 1e-300, 6.02e23, -0.0] {
            let s = num(x);
            assert!(!s.contains('e'), "{s}");
            assert_eq!(s.parse::<f64>().unwrap(), if x == 0.0 { 0.0 } else { x });
        }
    }

    #[test]
    fn default_names_are_identifiers() {
        assert_eq!(default_name(None), "paper");
        assert_eq!(
            default_name(Some(Path::new("examples/gait-cpg.toml"))),
            "gait_cpg"
        );
        assert_eq!(default_name(Some(Path::new("2x.toml"))), "_2x");
    }

    #[test]
    fn escape_keeps_comments_and_attributes_well_formed() {
        assert_eq!(
            escape("a<b & \"c\" --x"),
            "a&lt;b &amp; &quot;c&quot; -&#45;x"
        );
    }

    #[test]
    fn the_paper_exports_every_neuron_and_every_nonzero_coupling() {
        let e = export(&Model::paper(), &ExportOptions::named("paper")).unwrap();
        assert_eq!(e.network.matches("<population ").count(), 24);
        // Head inhibition both ways and two gap junctions per body pair; the zero-strength body
        // inhibition is left out.
        assert_eq!(
            e.network.matches("<continuousProjection ").count(),
            2 + 11 * 2
        );
        assert!(
            e.lems
                .contains("<undulateRectifiedCoupling id=\"rectified_0\" D=\"-0.2\"/>")
        );
        assert!(
            e.lems
                .contains("<undulateRectifiedCoupling id=\"rectified_1\" D=\"0.05\"/>")
        );
        assert!(e.lems.contains("length=\"2000ms\" step=\"0.1ms\""));
        assert!(e.lems.contains("v0=\"1mV\" w0=\"-0.49\""));
        // The head pair's two starts and one shared cell for the 22 body neurons at rest.
        assert_eq!(e.lems.matches("<undulateFhnCell ").count(), 3);
        assert_eq!(e.types, TYPES_XML);
    }
}
