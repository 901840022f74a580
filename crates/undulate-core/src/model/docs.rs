//! What every model-file key means: the single source for `undulate model show`, "did you mean"
//! suggestions and the model-file reference in docs/model-file.md (a test checks it lists every key).

use super::Model;

/// Every key of the network sections with its meaning. `*` stands for any name (a neuron class, a
/// neuron of `[initial]`) or an array index. The other sections document their keys beside their
/// types (`super::body::DOCS`, `super::circuit::DOCS`); [`all_docs`] joins them.
pub const KEY_DOCS: &[(&str, &str)] = &[
    ("simulation", "Time span and the uniform output grid."),
    (
        "simulation.t_start",
        "First sample time (model time units).",
    ),
    ("simulation.t_end", "Last sample time; must exceed t_start."),
    (
        "simulation.samples",
        "Samples on the uniform grid, both ends included (at least 2).",
    ),
    (
        "solver",
        "The integrator. Output is interpolated from the method's dense output onto the grid.",
    ),
    (
        "solver.backend",
        "\"native\": undulate's allocation-free integrators (fast; dop853 and dopri5): dop853 ends its steps on the rectifiers' kinks, dopri5 integrates each mode's smooth field (every rectifier held on or off, every Keener neuron on one segment) and switches mode on the kinks; \"crate\": the differential-equations crate (every method; the reference path).",
    ),
    (
        "solver.method",
        "\"dop853\" (8th order, the default), \"dopri5\" (5th order; with the native backend the fastest at the paper's odeint accuracy, about rtol 3e-7, and the most accurate per evaluation at tighter tolerances) or \"verner65\" (6th order).",
    ),
    (
        "solver.rtol",
        "Relative tolerance of the local error control (> 0).",
    ),
    (
        "solver.atol",
        "Absolute tolerance of the local error control (> 0).",
    ),
    (
        "solver.max_step",
        "Largest step the integrator may take; inf for no limit.",
    ),
    ("solver.max_steps", "Give up after this many steps."),
    (
        "solver.max_wall_seconds",
        "Wall-time budget of a run's solves, seconds (default 3600): past it the run ends with an error naming the model time it reached (the network's solve, the closed loop's and an analysis's Lyapunov solve each get the budget).",
    ),
    (
        "solver.path",
        "How the network is integrated (default \"auto\"): \"whole\" as one system; \"cascade\" block by block along its dependency graph (its strongly connected components in topological order, each block with its own steps, reading its upstream blocks' dense output; native dopri5 only; a network of one block is integrated whole); \"auto\" the cascade where it pays (dopri5, at least eight blocks of at least 64 neurons, no two alike), else whole. run.json's solver.path records which ran. For an elastic body without proprioception, \"whole\" also keeps the closed loop one system; any other path integrates the rod downstream of the network and its muscles (run.json's solver.body.path).",
    ),
    (
        "neurons",
        "Neuron classes. fhn and keener: dv/dt = f(v) - w + I_syn + I_ext, dw/dt = epsilon (v - gamma w + alpha); morris_lecar: see neurons.*.morris_lecar.",
    ),
    (
        "neurons.*",
        "A neuron class; a new class starts from the values of neurons.body.",
    ),
    (
        "neurons.*.model",
        "\"fhn\": f(v) = v - v^3/3; \"keener\": the op-amp's piecewise-linear f with the same knees (+-1, +-2/3); \"morris_lecar\": the reduced Morris-Lecar neuron in mV and ms (parameters in neurons.*.morris_lecar; epsilon, gamma and alpha unused).",
    ),
    (
        "neurons.*.epsilon",
        "Time-scale ratio of the slow gate w to the membrane potential v (> 0).",
    ),
    ("neurons.*.gamma", "Self-inhibition of the slow gate (> 0)."),
    (
        "neurons.*.alpha",
        "Offset of the w-nullcline: larger is excitable (resting), smaller oscillatory.",
    ),
    (
        "neurons.*.morris_lecar",
        "Parameters of a model = \"morris_lecar\" class (Rinzel & Ermentrout 1989; every key optional, the defaults theirs): C dV/dt = i_app - g_l (V - v_l) - g_ca m_inf(V) (V - v_ca) - g_k w (V - v_k), dw/dt = phi (w_inf(V) - w) cosh((V - v3)/(2 v4)), m_inf = (1 + tanh((V - v1)/v2))/2, w_inf = (1 + tanh((V - v3)/v4))/2. Drive and couplings add to dV/dt in mV/ms (currents over C). Only such classes may have it.",
    ),
    (
        "neurons.*.morris_lecar.c",
        "Membrane capacitance C in uF/cm^2 (> 0; default 20).",
    ),
    (
        "neurons.*.morris_lecar.g_l",
        "Leak conductance in mS/cm^2 (> 0; default 2).",
    ),
    (
        "neurons.*.morris_lecar.g_ca",
        "Calcium conductance in mS/cm^2 (>= 0; default 4.4).",
    ),
    (
        "neurons.*.morris_lecar.g_k",
        "Potassium conductance in mS/cm^2 (>= 0; default 8).",
    ),
    (
        "neurons.*.morris_lecar.v_l",
        "Leak reversal potential in mV (default -60).",
    ),
    (
        "neurons.*.morris_lecar.v_ca",
        "Calcium reversal potential in mV (default 120).",
    ),
    (
        "neurons.*.morris_lecar.v_k",
        "Potassium reversal potential in mV (default -84).",
    ),
    (
        "neurons.*.morris_lecar.v1",
        "Half-activation of m_inf in mV (default -1.2).",
    ),
    (
        "neurons.*.morris_lecar.v2",
        "Slope of m_inf in mV (> 0; default 18).",
    ),
    (
        "neurons.*.morris_lecar.v3",
        "Half-activation of w_inf in mV (default 2).",
    ),
    (
        "neurons.*.morris_lecar.v4",
        "Slope of w_inf and tau_w in mV (> 0; default 30).",
    ),
    (
        "neurons.*.morris_lecar.phi",
        "Rate scale of the potassium gate in 1/ms (> 0; default 0.04).",
    ),
    (
        "neurons.*.morris_lecar.i_app",
        "Applied current in uA/cm^2 (default 100: the isolated neuron oscillates; below about 88 it rests).",
    ),
    (
        "network",
        "The topology: the paper's chain, or a custom list of neurons and edges.",
    ),
    (
        "network.topology",
        "\"chain\": head pair V0/D0 and pairs-1 body pairs built from [coupling]; \"custom\": only network.neurons and network.edges.",
    ),
    (
        "network.pairs",
        "Dorsal/ventral pairs in the chain, the head pair included (>= 1).",
    ),
    (
        "network.neurons",
        "Neurons of a custom network: [[network.neurons]] tables.",
    ),
    (
        "network.neurons.*.name",
        "Neuron name: an identifier (ASCII letters, digits, _; not starting with a digit), unique ignoring case (used by edges, [initial], output columns, netlists).",
    ),
    (
        "network.neurons.*.class",
        "The [neurons.*] class it takes its parameters from (default \"body\").",
    ),
    (
        "network.neurons.*.drive",
        "Extra constant current on this neuron, added to coupling.drive.",
    ),
    (
        "network.neurons.*.pair",
        "Body pair it belongs to (default: read from names like V3 / D3).",
    ),
    (
        "network.neurons.*.side",
        "\"ventral\" or \"dorsal\" (default: read from a leading V / D).",
    ),
    (
        "network.edges",
        "Extra couplings (chain) or all couplings (custom): [[network.edges]] tables.",
    ),
    ("network.edges.*.from", "Pre-synaptic (driving) neuron."),
    (
        "network.edges.*.to",
        "Post-synaptic (driven) neuron, whose equation receives the current; not `from` itself.",
    ),
    (
        "network.edges.*.D",
        "Strength: > 0 gap junction or excitatory synapse, < 0 inhibitory synapse.",
    ),
    (
        "network.edges.*.rectified",
        "true: D max(v_from - v_to, 0) (the paper's code); false: D (v_from - v_to).",
    ),
    (
        "coupling",
        "Coupling strengths of the chain (current into the driven neuron: D max(v_pre - v_post, 0)).",
    ),
    (
        "coupling.head_inhibition",
        "Mutual inhibition of the head oscillator V0 <-> D0 (Dhead).",
    ),
    (
        "coupling.body_inhibition",
        "Dorsal/ventral inhibition Vk <-> Dk inside each body pair (Drest).",
    ),
    (
        "coupling.gap",
        "Descending gap junctions V(k-1) -> Vk and D(k-1) -> Dk (Dgap).",
    ),
    ("coupling.drive", "Constant current J on every neuron."),
    (
        "coupling.rectified",
        "Rectified coupling (the paper) or plain diffusive coupling (earlier models).",
    ),
    (
        "initial",
        "Initial (v, w) by neuron name. Unlisted neurons start at their resting equilibrium, computed for their class.",
    ),
    ("initial.*", "[v, w] of the named neuron at t_start."),
];

/// Every key of every section with its meaning, in file order.
pub fn all_docs() -> Vec<(&'static str, &'static str)> {
    KEY_DOCS
        .iter()
        .chain(super::body::DOCS)
        .chain(super::circuit::DOCS)
        .chain(super::environment::DOCS)
        .chain(super::proprioception::DOCS)
        .copied()
        .collect()
}

/// Every documented key path (generic, with `*`).
pub(crate) fn known_keys() -> Vec<&'static str> {
    all_docs().into_iter().map(|(k, _)| k).collect()
}

pub(crate) fn doc_for(path: &str) -> Option<&'static str> {
    let generic = super::generic_path(path);
    all_docs()
        .into_iter()
        .find(|(k, _)| *k == generic)
        .map(|(_, d)| d)
}

fn comment(doc: &str) -> String {
    let mut out = String::new();
    for line in textwrap(doc, 96) {
        out.push_str("# ");
        out.push_str(&line);
        out.push('\n');
    }
    out
}

fn textwrap(s: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in s.split_whitespace() {
        let last = lines.last_mut().expect("never empty");
        if !last.is_empty() && last.len() + 1 + word.len() > width {
            lines.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    lines
}

fn decorate(table: &mut toml_edit::Table, path: &str) {
    let keys: Vec<String> = table.iter().map(|(k, _)| k.to_string()).collect();
    for k in keys {
        let child = if path.is_empty() {
            k.clone()
        } else {
            format!("{path}.{k}")
        };
        let doc = doc_for(&child);
        match table.get_mut(&k) {
            Some(toml_edit::Item::Table(t)) => {
                if let Some(d) = doc {
                    t.decor_mut().set_prefix(format!("\n{}", comment(d)));
                }
                decorate(t, &child);
            }
            Some(toml_edit::Item::ArrayOfTables(a)) => {
                for (i, t) in a.iter_mut().enumerate() {
                    if let Some(d) = doc {
                        t.decor_mut().set_prefix(format!("\n{}", comment(d)));
                    }
                    decorate(t, &format!("{child}.{i}"));
                }
            }
            Some(_) => {
                if let (Some(d), Some(mut key)) = (doc, table.key_mut(&k)) {
                    key.leaf_decor_mut().set_prefix(comment(d));
                }
            }
            None => {}
        }
    }
}

pub(crate) fn commented(model: &Model) -> String {
    let plain = model.to_toml();
    let mut doc: toml_edit::DocumentMut = match plain.parse() {
        Ok(d) => d,
        Err(_) => return plain,
    };
    decorate(doc.as_table_mut(), "");
    format!(
        "# undulate {} model file (resolved). Every key is optional: a file states only what differs\n\
         # from the embedded default, the paper's 12-pair network. Override any key on the command line\n\
         # with --set section.key=value.\n{}",
        env!("CARGO_PKG_VERSION"),
        doc
    )
}
