//! NeuroML networks read back as models: those [`crate::export`] writes, and networks of
//! uncoupled core `fitzHughNagumo1969Cell`s.
//!
//! The model is a custom network with the file's neurons in population order (each neuron's
//! class, drive and initial state written out) and its couplings in projection order, so that
//! the compiled network, and with it the trajectory, is the exported model's bit for bit.

use crate::NeuromlError;
use crate::export::{PROPERTY_PREFIX, TYPES_FILE, coupling_type};
use roxmltree::{Document, Node};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use undulate_core::coupling::Rectification;
use undulate_core::model::Model;
use undulate_core::neuron::ModelKind;

/// One cell component: a neuron's numbers.
#[derive(Debug, Clone, PartialEq)]
struct Cell {
    model: ModelKind,
    epsilon: f64,
    gamma: f64,
    alpha: f64,
    drive: f64,
    v0: f64,
    w0: f64,
}

/// One imported neuron.
struct Neuron {
    name: String,
    class: Option<String>,
    cell: Cell,
    pair: Option<String>,
    side: Option<String>,
}

/// Reads the components of a LEMS file (or a NeuroML document) that the import can map.
struct Components {
    cells: BTreeMap<String, Cell>,
    couplings: BTreeMap<String, (Rectification, f64)>,
    silent: Vec<String>,
}

struct Source<'a> {
    path: &'a str,
}

impl Source<'_> {
    fn error(&self, node: Node, reason: impl Into<String>) -> NeuromlError {
        let pos = node.document().text_pos_at(node.range().start);
        let tag = node.tag_name().name();
        let element = match node.attribute("id") {
            Some(id) => format!("{tag} id=\"{id}\""),
            None => tag.to_string(),
        };
        NeuromlError::Unmappable {
            path: self.path.to_string(),
            line: pos.row,
            element,
            reason: reason.into(),
        }
    }

    fn attr<'n>(&self, node: Node<'n, '_>, name: &str) -> Result<&'n str, NeuromlError> {
        node.attribute(name)
            .ok_or_else(|| self.error(node, format!("has no {name} attribute")))
    }

    /// A dimensionless number.
    fn number(&self, node: Node, name: &str) -> Result<f64, NeuromlError> {
        let text = self.attr(node, name)?;
        match text.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(self.error(
                node,
                format!("{name}=\"{text}\" is not a finite dimensionless number"),
            )),
        }
    }

    /// A quantity in `unit` (written with exactly that unit, as the export writes it).
    fn quantity(&self, node: Node, name: &str, unit: &str) -> Result<f64, NeuromlError> {
        let text = self.attr(node, name)?;
        match text
            .trim()
            .strip_suffix(unit)
            .map(|n| n.trim().parse::<f64>())
        {
            Some(Ok(x)) if x.is_finite() => Ok(x),
            _ => Err(self.error(
                node,
                format!("{name}=\"{text}\": expected a number in {unit} (as undulate writes it)"),
            )),
        }
    }

    fn parse<'t>(&self, text: &'t str) -> Result<Document<'t>, NeuromlError> {
        Document::parse(text).map_err(|e| NeuromlError::Xml {
            path: self.path.to_string(),
            message: e.to_string(),
        })
    }

    /// Collects a component the import maps; `Ok(false)` for an element that is none.
    fn component(&self, node: Node, into: &mut Components) -> Result<bool, NeuromlError> {
        let tag = node.tag_name().name();
        let kind = match tag {
            "undulateFhnCell" => Some(ModelKind::Fhn),
            "undulateKeenerCell" => Some(ModelKind::Keener),
            _ => None,
        };
        if let Some(model) = kind {
            let c = self.quantity(node, "C", "pF")?;
            if c != 1.0 {
                return Err(self.error(
                    node,
                    format!(
                        "C=\"{}\": undulate's cells have C = 1pF (the unit of current is 1 pA)",
                        node.attribute("C").unwrap_or_default()
                    ),
                ));
            }
            let cell = Cell {
                model,
                epsilon: self.number(node, "epsilon")?,
                gamma: self.number(node, "gamma")?,
                alpha: self.number(node, "alpha")?,
                drive: self.number(node, "I")?,
                v0: self.quantity(node, "v0", "mV")?,
                w0: self.number(node, "w0")?,
            };
            into.cells.insert(self.attr(node, "id")?.to_string(), cell);
            return Ok(true);
        }
        match tag {
            "fitzHughNagumo1969Cell" => {
                // dV/dt = V - V^3/3 - W + I, dW/dt = phi (V + a - b W): undulate's cubic neuron
                // with epsilon = phi, gamma = b, alpha = a.
                let cell = Cell {
                    model: ModelKind::Fhn,
                    epsilon: self.number(node, "phi")?,
                    gamma: self.number(node, "b")?,
                    alpha: self.number(node, "a")?,
                    drive: self.number(node, "I")?,
                    v0: self.number(node, "V0")?,
                    w0: self.number(node, "W0")?,
                };
                into.cells.insert(self.attr(node, "id")?.to_string(), cell);
                Ok(true)
            }
            "undulateRectifiedCoupling" | "undulateDiffusiveCoupling" => {
                let r = if tag == coupling_type(Rectification::Rectified) {
                    Rectification::Rectified
                } else {
                    Rectification::Plain
                };
                let d = self.number(node, "D")?;
                into.couplings
                    .insert(self.attr(node, "id")?.to_string(), (r, d));
                Ok(true)
            }
            "silentSynapse" => {
                into.silent.push(self.attr(node, "id")?.to_string());
                Ok(true)
            }
            _ => Ok(false),
        }
    }
}

/// The most XML text one document may have (a network of 10^5 neurons is tens of MB; the
/// parsed tree holds a few times the text).
const MAX_DOCUMENT_BYTES: u64 = 512 << 20;

/// The text of one NeuroML or LEMS document: a regular file within [`MAX_DOCUMENT_BYTES`] and
/// the machine's memory.
fn read_document(path: &Path) -> Result<String, NeuromlError> {
    undulate_core::input::read_text(
        path,
        undulate_core::input::memory_limit(MAX_DOCUMENT_BYTES, 8),
    )
    .map_err(|e| NeuromlError::Io {
        path: e.path.clone(),
        source: e.into_io(),
    })
}

/// Reads a `.net.nml` file (and the `LEMS_NAME.xml` beside it, which holds the components of
/// undulate's types) as a model.
pub fn import_path(path: &Path) -> Result<Model, NeuromlError> {
    let text = read_document(path)?;
    let file = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = file
        .strip_suffix(".net.nml")
        .or_else(|| file.strip_suffix(".nml"))
        .unwrap_or(&file);
    let lems_path = path.with_file_name(format!("LEMS_{stem}.xml"));
    let lems = if lems_path.is_file() {
        let t = read_document(&lems_path)?;
        Some((lems_path.display().to_string(), t))
    } else {
        None
    };
    import_str(
        &text,
        &path.display().to_string(),
        lems.as_ref().map(|(p, t)| (p.as_str(), t.as_str())),
    )
}

/// Reads NeuroML text (named `origin` in errors) as a model; `lems` is the LEMS file beside it
/// (its name and text), where the components of undulate's types are.
pub fn import_str(
    text: &str,
    origin: &str,
    lems: Option<(&str, &str)>,
) -> Result<Model, NeuromlError> {
    let src = Source { path: origin };
    let doc = src.parse(text)?;
    let root = doc.root_element();
    if root.tag_name().name() != "neuroml" {
        return Err(src.error(root, "the root of a NeuroML document is <neuroml>"));
    }
    let mut comps = Components {
        cells: BTreeMap::new(),
        couplings: BTreeMap::new(),
        silent: Vec::new(),
    };
    let network = src.document_components(root, &mut comps)?;
    if let Some((lems_origin, lems_text)) = lems {
        lems_components(lems_origin, lems_text, &mut comps)?;
    }
    let Some(network) = network else {
        return Err(src.error(root, "has no <network>"));
    };
    let parts = src.network(network, &comps)?;
    let (classes, class_of) = neuron_classes(&parts.neurons);
    let m = model_toml(&parts, &classes, &class_of);
    Model::from_toml_str(&m, origin, &parts.settings).map_err(|source| NeuromlError::Invalid {
        path: origin.to_string(),
        source: Box::new(source),
    })
}

/// One coupling: presynaptic and postsynaptic neuron (indices into the neurons), its kind and
/// strength.
type Edge = (usize, usize, Rectification, f64);

/// What a `<network>` holds, in document order.
#[derive(Default)]
struct NetworkParts {
    /// `simulation.*` and `solver.*` settings, as `key=value` overrides.
    settings: Vec<String>,
    /// `class`, `pair` and `side` of a neuron by name, from the network's properties.
    neuron_props: BTreeMap<(String, String), String>,
    /// The neurons in population order.
    neurons: Vec<Neuron>,
    /// Each population's first neuron and size, by id.
    pop_index: BTreeMap<String, (usize, usize)>,
    /// The couplings in projection order.
    edges: Vec<Edge>,
}

/// Collects the components of the LEMS file beside the network (its name and text).
fn lems_components(
    lems_origin: &str,
    lems_text: &str,
    comps: &mut Components,
) -> Result<(), NeuromlError> {
    let lsrc = Source { path: lems_origin };
    let ldoc = lsrc.parse(lems_text)?;
    for child in ldoc.root_element().children().filter(|n| n.is_element()) {
        match child.tag_name().name() {
            "Target" | "Include" | "Simulation" => {}
            _ => {
                if !lsrc.component(child, comps)? {
                    return Err(lsrc.error(
                        child,
                        "no undulate model has this component (undulate reads the cells and \
                         couplings of its own types)",
                    ));
                }
            }
        }
    }
    Ok(())
}

impl Source<'_> {
    /// Collects the components of the `<neuroml>` element `root` and finds its one network
    /// (`None` where it has none); includes other than undulate's types are refused.
    fn document_components<'n, 'i>(
        &self,
        root: Node<'n, 'i>,
        comps: &mut Components,
    ) -> Result<Option<Node<'n, 'i>>, NeuromlError> {
        let src = self;
        let mut network = None;
        for child in root.children().filter(|n| n.is_element()) {
            match child.tag_name().name() {
                "notes" | "annotation" | "property" => {}
                "include" => {
                    let href = src.attr(child, "href")?;
                    if href != TYPES_FILE {
                        return Err(src.error(
                            child,
                            format!(
                                "href=\"{href}\": only undulate's {TYPES_FILE} can be included \
                                 (its components are read from the LEMS file beside the network)"
                            ),
                        ));
                    }
                }
                "network" => {
                    if network.replace(child).is_some() {
                        return Err(src.error(child, "a second network (undulate reads one)"));
                    }
                }
                _ => {
                    if !src.component(child, comps)? {
                        return Err(src.error(
                            child,
                            "no undulate model has this element (undulate reads networks of its \
                             own types and uncoupled fitzHughNagumo1969Cells)",
                        ));
                    }
                }
            }
        }
        Ok(network)
    }

    /// Reads the `<network>` element: its properties, populations and projections, then the
    /// neurons' properties applied and the couplings checked to reach only cells with a
    /// synaptic current.
    fn network(&self, network: Node, comps: &Components) -> Result<NetworkParts, NeuromlError> {
        let src = self;
        let mut parts = NetworkParts::default();
        for child in network.children().filter(|n| n.is_element()) {
            match child.tag_name().name() {
                "notes" | "annotation" => {}
                "property" => src.network_property(child, &mut parts)?,
                "population" => src.population(child, comps, &mut parts)?,
                "continuousProjection" => src.projection(child, comps, &mut parts)?,
                _ => {
                    return Err(src.error(
                        child,
                        "no undulate model has this element (undulate maps populations and \
                         continuous projections)",
                    ));
                }
            }
        }
        if parts.neurons.is_empty() {
            return Err(src.error(network, "has no population"));
        }
        src.apply_neuron_props(network, &mut parts)?;
        src.check_coupled_cells(network, &parts)?;
        Ok(parts)
    }

    /// A `<property>` of the network: a simulation or solver setting, or a neuron's class, pair
    /// or side (tags without undulate's prefix are skipped).
    fn network_property(&self, child: Node, parts: &mut NetworkParts) -> Result<(), NeuromlError> {
        let src = self;
        let tag = src.attr(child, "tag")?;
        let value = src.attr(child, "value")?;
        let Some(key) = tag.strip_prefix(PROPERTY_PREFIX) else {
            return Ok(());
        };
        if key.starts_with("simulation.") || key.starts_with("solver.") {
            parts.settings.push(format!("{key}={value}"));
            return Ok(());
        }
        let Some((what, neuron)) = key
            .split_once('.')
            .filter(|(w, _)| ["class", "pair", "side"].contains(w))
        else {
            return Err(src.error(
                child,
                format!(
                    "tag=\"{tag}\": undulate reads simulation.*, solver.*, class.NEURON, \
                     pair.NEURON and side.NEURON here"
                ),
            ));
        };
        parts
            .neuron_props
            .insert((what.to_string(), neuron.to_string()), value.to_string());
        Ok(())
    }

    /// A `<population>`: `size` neurons of one cell component (named `ID` for one, `ID_k` for
    /// more), with the class, pair and side its properties give.
    fn population(
        &self,
        child: Node,
        comps: &Components,
        parts: &mut NetworkParts,
    ) -> Result<(), NeuromlError> {
        let src = self;
        let id = src.attr(child, "id")?;
        let component = src.attr(child, "component")?;
        let Some(cell) = comps.cells.get(component) else {
            return Err(src.error(
                child,
                format!(
                    "component=\"{component}\": no cell of undulate's types or \
                     fitzHughNagumo1969Cell has this id (in the network file or the LEMS \
                     file beside it)"
                ),
            ));
        };
        let size = match child.attribute("size") {
            None => 1,
            Some(s) => s
                .parse::<usize>()
                .map_err(|_| src.error(child, format!("size=\"{s}\" is not a count of cells")))?,
        };
        let mut props = BTreeMap::new();
        for p in child.children().filter(|n| n.is_element()) {
            match p.tag_name().name() {
                "property" => {
                    if let Some(k) = src.attr(p, "tag")?.strip_prefix(PROPERTY_PREFIX) {
                        props.insert(k.to_string(), src.attr(p, "value")?.to_string());
                    }
                }
                "notes" | "annotation" => {}
                _ => {
                    return Err(src.error(
                        p,
                        "undulate's neurons have no position or layout (populations of \
                         size N without instances)",
                    ));
                }
            }
        }
        if size == 0 {
            return Err(src.error(child, "size=\"0\": a population without cells"));
        }
        parts
            .pop_index
            .insert(id.to_string(), (parts.neurons.len(), size));
        for k in 0..size {
            parts.neurons.push(Neuron {
                name: if size == 1 {
                    id.to_string()
                } else {
                    format!("{id}_{k}")
                },
                class: props.get("class").cloned(),
                cell: cell.clone(),
                pair: props.get("pair").cloned(),
                side: props.get("side").cloned(),
            });
        }
        Ok(())
    }

    /// A `<continuousProjection>` between two populations above: one coupling per connection,
    /// its strength the coupling component's `D` times the connection's weight.
    fn projection(
        &self,
        child: Node,
        comps: &Components,
        parts: &mut NetworkParts,
    ) -> Result<(), NeuromlError> {
        let src = self;
        let pop_index = &parts.pop_index;
        let pop = |attr: &str| -> Result<(usize, usize), NeuromlError> {
            let p = src.attr(child, attr)?;
            pop_index.get(p).copied().ok_or_else(|| {
                src.error(
                    child,
                    format!("{attr}=\"{p}\": no population above has this id"),
                )
            })
        };
        let (pre, pre_size) = pop("presynapticPopulation")?;
        let (post, post_size) = pop("postsynapticPopulation")?;
        for c in child.children().filter(|n| n.is_element()) {
            let weight = match c.tag_name().name() {
                "continuousConnection" | "continuousConnectionInstance" => 1.0,
                "continuousConnectionInstanceW" => src.number(c, "weight")?,
                "notes" | "annotation" | "property" => continue,
                _ => return Err(src.error(c, "not a continuous connection")),
            };
            let index = |attr: &str, size: usize| -> Result<usize, NeuromlError> {
                let raw = src.attr(c, attr)?;
                // `3` (continuousConnection) or `../POP[3]` / `../POP/3/CELL` (instances).
                let digits = raw
                    .rsplit(['[', '/'])
                    .find(|s| s.trim_end_matches(']').parse::<usize>().is_ok())
                    .map(|s| s.trim_end_matches(']'));
                match digits.and_then(|d| d.parse::<usize>().ok()) {
                    Some(i) if i < size => Ok(i),
                    _ => Err(src.error(
                        c,
                        format!("{attr}=\"{raw}\" is not a cell of its population"),
                    )),
                }
            };
            let i = index("preCell", pre_size)?;
            let j = index("postCell", post_size)?;
            let pre_comp = src.attr(c, "preComponent")?;
            if !comps.silent.iter().any(|s| s == pre_comp) {
                return Err(src.error(
                    c,
                    format!(
                        "preComponent=\"{pre_comp}\": undulate's couplings act on the \
                         post-synaptic cell only (the pre-synaptic end is a silentSynapse)"
                    ),
                ));
            }
            let post_comp = src.attr(c, "postComponent")?;
            let Some(&(r, d)) = comps.couplings.get(post_comp) else {
                return Err(src.error(
                    c,
                    format!(
                        "postComponent=\"{post_comp}\": no undulateRectifiedCoupling or \
                         undulateDiffusiveCoupling has this id"
                    ),
                ));
            };
            parts.edges.push((pre + i, post + j, r, d * weight));
        }
        Ok(())
    }

    /// Gives each neuron the class, pair and side the network's properties name for it.
    fn apply_neuron_props(
        &self,
        network: Node,
        parts: &mut NetworkParts,
    ) -> Result<(), NeuromlError> {
        let neurons = &mut parts.neurons;
        for ((what, name), value) in std::mem::take(&mut parts.neuron_props) {
            let Some(n) = neurons.iter_mut().find(|n| n.name == name) else {
                return Err(self.error(
                    network,
                    format!(
                        "property {PROPERTY_PREFIX}{what}.{name}: no neuron is called {name:?}"
                    ),
                ));
            };
            match what.as_str() {
                "class" => n.class = Some(value),
                "pair" => n.pair = Some(value),
                _ => n.side = Some(value),
            }
        }
        Ok(())
    }

    /// No coupling reaches a core FitzHugh-Nagumo cell (one without a class): they have no
    /// synaptic input in their equations.
    fn check_coupled_cells(&self, network: Node, parts: &NetworkParts) -> Result<(), NeuromlError> {
        let (neurons, edges) = (&parts.neurons, &parts.edges);
        if !edges.is_empty() && neurons.iter().any(|n| n.class.is_none()) {
            for n in neurons {
                if n.class.is_none() && edges.iter().any(|e| neurons[e.1].name == n.name) {
                    return Err(self.error(
                        network,
                        format!(
                            "neuron {}: a fitzHughNagumo1969Cell has no synaptic current in its \
                             equations, so it cannot receive a coupling",
                            n.name
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Classes: a neuron's own class where the file names one, else its cell component's
/// parameters; neurons of one class share their parameters (a class whose neurons differ is
/// split as `CLASS_1`, `CLASS_2`, ...). The classes by name, and each neuron's.
fn neuron_classes(neurons: &[Neuron]) -> (BTreeMap<String, Cell>, Vec<String>) {
    let mut classes: BTreeMap<String, Cell> = BTreeMap::new();
    let mut class_of = Vec::new();
    for n in neurons {
        let base = n.class.clone().unwrap_or_else(|| "cell".to_string());
        let mut name = base.clone();
        let mut k = 1;
        loop {
            match classes.get(&name) {
                None => {
                    classes.insert(name.clone(), n.cell.clone());
                    break;
                }
                Some(c)
                    if c.model == n.cell.model
                        && c.epsilon.to_bits() == n.cell.epsilon.to_bits()
                        && c.gamma.to_bits() == n.cell.gamma.to_bits()
                        && c.alpha.to_bits() == n.cell.alpha.to_bits() =>
                {
                    break;
                }
                Some(_) => {
                    name = format!("{base}_{k}");
                    k += 1;
                }
            }
        }
        class_of.push(name);
    }
    (classes, class_of)
}

/// The model file of the imported network: a custom network of the neurons (in population
/// order) and couplings (in projection order), the classes' parameters and the initial state.
fn model_toml(
    parts: &NetworkParts,
    classes: &BTreeMap<String, Cell>,
    class_of: &[String],
) -> String {
    let (neurons, edges) = (&parts.neurons, &parts.edges);
    let f = |x: f64| toml::Value::Float(x).to_string();
    let s = |x: &str| toml::Value::String(x.to_string()).to_string();
    let mut m = String::new();
    let _ = writeln!(m, "[network]\ntopology = \"custom\"\n");
    let _ = writeln!(m, "[coupling]\ndrive = 0.0\n");
    for (n, class) in neurons.iter().zip(class_of) {
        let _ = writeln!(m, "[[network.neurons]]");
        let _ = writeln!(m, "name = {}", s(&n.name));
        let _ = writeln!(m, "class = {}", s(class));
        let _ = writeln!(m, "drive = {}", f(n.cell.drive));
        if let Some(p) = &n.pair {
            let _ = writeln!(m, "pair = {p}");
        }
        if let Some(side) = &n.side {
            let _ = writeln!(m, "side = {}", s(side));
        }
        let _ = writeln!(m);
    }
    for (from, to, r, d) in edges {
        let _ = writeln!(m, "[[network.edges]]");
        let _ = writeln!(m, "from = {}", s(&neurons[*from].name));
        let _ = writeln!(m, "to = {}", s(&neurons[*to].name));
        let _ = writeln!(m, "D = {}", f(*d));
        let _ = writeln!(m, "rectified = {}\n", *r == Rectification::Rectified);
    }
    for (name, c) in classes {
        let _ = writeln!(m, "[neurons.{}]", s(name));
        let _ = writeln!(m, "model = {}", s(c.model.nonlinearity().name()));
        let _ = writeln!(m, "epsilon = {}", f(c.epsilon));
        let _ = writeln!(m, "gamma = {}", f(c.gamma));
        let _ = writeln!(m, "alpha = {}\n", f(c.alpha));
    }
    let _ = writeln!(m, "[initial]");
    for n in neurons {
        let _ = writeln!(m, "{} = [{}, {}]", s(&n.name), f(n.cell.v0), f(n.cell.w0));
    }
    m
}
