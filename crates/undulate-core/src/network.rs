//! Networks: named neurons and the couplings between them, built from a [`Model`].
//!
//! A [`Network`] is plain data (rapier's split: this describes, [`crate::system::NetworkSystem`]
//! steps). Lesions and sweeps edit it before it is compiled.
//!
//! ```
//! use undulate_core::{model::Model, network::Network};
//! let net = Network::from_model(&Model::paper()).unwrap();
//! assert_eq!(net.neurons.len(), 24);
//! // Head inhibition both ways, then per body pair two gap junctions (body inhibition is 0 in the
//! // paper and is kept as a zero-strength edge so lesions can name it).
//! assert_eq!(net.edges.len(), 2 + 11 * 4);
//! assert_eq!(net.index_of("D3"), Some(7));
//! ```

use crate::coupling::{EdgeRole, Rectification};
use crate::model::{Model, Topology, Violation};
use crate::neuron::{ModelKind, NeuronParams};

pub use crate::model::Side;

/// One neuron of a network.
#[derive(Debug, Clone, PartialEq)]
pub struct Neuron {
    /// Unique name (`V0`, `D0`, `V1`, ... in the chain).
    pub name: String,
    /// The class it was built from.
    pub class: String,
    /// Its dynamics.
    pub params: NeuronParams,
    /// Constant external current `I_ext`.
    pub drive: f64,
    /// Body pair (0 is the head oscillator), when it belongs to one.
    pub pair: Option<usize>,
    /// Body side, when it has one.
    pub side: Option<Side>,
}

/// A coupling from `from` to `to`: the current `rectification.current(strength, v_from, v_to)`
/// enters the equation of `to`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// Pre-synaptic neuron index.
    pub from: usize,
    /// Post-synaptic neuron index.
    pub to: usize,
    /// `D`.
    pub strength: f64,
    /// Rectified or plain.
    pub rectification: Rectification,
    /// What it stands for.
    pub role: EdgeRole,
}

/// Neurons and couplings.
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    /// Neurons in state order.
    pub neurons: Vec<Neuron>,
    /// Couplings.
    pub edges: Vec<Edge>,
}

/// Parses names like `V3` / `D12` into side and pair.
pub fn parse_pair_name(name: &str) -> Option<(Side, usize)> {
    let side = match name.chars().next()? {
        'V' | 'v' => Side::Ventral,
        'D' | 'd' => Side::Dorsal,
        _ => return None,
    };
    name[1..].parse().ok().map(|k| (side, k))
}

impl Network {
    /// Builds the network a model describes.
    pub fn from_model(model: &Model) -> Result<Network, Violation> {
        model.validate()?;
        let n = &model.network;
        let c = &model.coupling;
        let mut net = Network {
            neurons: Vec::new(),
            edges: Vec::new(),
        };
        match n.topology {
            Topology::Chain => {
                let head = model.neurons["head"];
                let body = model.neurons["body"];
                for k in 0..n.pairs {
                    let (class, params) = if k == 0 {
                        ("head", head)
                    } else {
                        ("body", body)
                    };
                    for (prefix, side) in [("V", Side::Ventral), ("D", Side::Dorsal)] {
                        net.neurons.push(Neuron {
                            name: format!("{prefix}{k}"),
                            class: class.to_string(),
                            params,
                            drive: c.drive,
                            pair: Some(k),
                            side: Some(side),
                        });
                    }
                }
                let r = Rectification::from_flag(c.rectified);
                let edge = |from, to, strength, role| Edge {
                    from,
                    to,
                    strength,
                    rectification: r,
                    role,
                };
                // Order as in the paper's listing: inhibition inside the pair, then the descending
                // gap junction, for V then D.
                net.edges
                    .push(edge(1, 0, c.head_inhibition, EdgeRole::HeadInhibition));
                net.edges
                    .push(edge(0, 1, c.head_inhibition, EdgeRole::HeadInhibition));
                for k in 1..n.pairs {
                    let (v, d, vu, du) = (2 * k, 2 * k + 1, 2 * k - 2, 2 * k - 1);
                    net.edges
                        .push(edge(d, v, c.body_inhibition, EdgeRole::BodyInhibition));
                    net.edges.push(edge(vu, v, c.gap, EdgeRole::GapJunction));
                    net.edges
                        .push(edge(v, d, c.body_inhibition, EdgeRole::BodyInhibition));
                    net.edges.push(edge(du, d, c.gap, EdgeRole::GapJunction));
                }
            }
            Topology::Custom => {
                for spec in &n.neurons {
                    let parsed = parse_pair_name(&spec.name);
                    net.neurons.push(Neuron {
                        name: spec.name.clone(),
                        class: spec.class.clone(),
                        params: model.neurons[&spec.class],
                        drive: c.drive + spec.drive,
                        pair: spec.pair.or(parsed.map(|p| p.1)),
                        side: spec.side.or(parsed.map(|p| p.0)),
                    });
                }
            }
        }
        let index: std::collections::HashMap<&str, usize> = net
            .neurons
            .iter()
            .enumerate()
            .map(|(i, x)| (x.name.as_str(), i))
            .collect();
        for e in &n.edges {
            let from = *index.get(e.from.as_str()).expect("validated");
            let to = *index.get(e.to.as_str()).expect("validated");
            net.edges.push(Edge {
                from,
                to,
                strength: e.d,
                rectification: Rectification::from_flag(e.rectified),
                role: EdgeRole::Custom,
            });
        }
        Ok(net)
    }

    /// Index of the neuron called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.neurons.iter().position(|n| n.name == name)
    }

    /// Index of the neuron on `side` of `pair`.
    pub fn find(&self, pair: usize, side: Side) -> Option<usize> {
        self.neurons
            .iter()
            .position(|n| n.pair == Some(pair) && n.side == Some(side))
    }

    /// Number of body pairs (1 + the largest pair index), 0 if no neuron has one.
    pub fn pairs(&self) -> usize {
        self.neurons
            .iter()
            .filter_map(|n| n.pair)
            .max()
            .map_or(0, |m| m + 1)
    }

    /// The starting state `(v, w)` of each neuron: the model's `[initial]` where given, else the
    /// neuron's resting equilibrium under its constant drive (computed, see
    /// [`NeuronParams::resting_state`]).
    pub fn initial_states(&self, model: &Model) -> Vec<(f64, f64)> {
        // Neurons with the same parameters and drive (every body neuron of the chain) share one
        // resting state, computed once: the root search costs ~10 us per neuron, which sweeps of
        // millions of short runs notice.
        // Keyed by the bits of every parameter and the drive, so that a network of many
        // different neurons costs one look-up per neuron.
        let mut known: std::collections::HashMap<[u64; 5], (f64, f64)> = Default::default();
        self.neurons
            .iter()
            .map(|n| match model.initial.get(&n.name) {
                Some([v, w]) => (*v, *w),
                None => {
                    let p = &n.params;
                    let key = [
                        p.model_key(),
                        p.epsilon.to_bits(),
                        p.gamma.to_bits(),
                        p.alpha.to_bits(),
                        n.drive.to_bits(),
                    ];
                    *known.entry(key).or_insert_with(|| {
                        let eq = p
                            .resting_state(n.drive)
                            .expect("gamma > 0 always has a fixed point");
                        (eq.v, eq.w)
                    })
                }
            })
            .collect()
    }

    /// Column names in the order `V0_v, V0_w, D0_v, D0_w, ...`.
    pub fn state_names(&self) -> Vec<String> {
        self.neurons
            .iter()
            .flat_map(|n| [format!("{}_v", n.name), format!("{}_w", n.name)])
            .collect()
    }
}

/// What runs must share to be integrated side by side ([`crate::solver::ensemble`]): the neurons,
/// their nonlinearities and which couplings exist (non-zero strength), in order. Runs of one
/// structure differ only in parameters.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Structure {
    /// Number of neurons.
    pub neurons: usize,
    /// Maximal runs `(start, end, kind)` of consecutive neurons with the same model.
    pub kinds: Vec<(usize, usize, ModelKind)>,
    /// Rectified couplings `(from, to)`, in edge order.
    pub rectified: Vec<(usize, usize)>,
    /// Plain diffusive couplings `(from, to)`, in edge order.
    pub plain: Vec<(usize, usize)>,
}

/// A network compiled for integration: its [`Structure`] and, per neuron and per coupling, the
/// numbers the right-hand side reads. The one compiled form behind the single-run system
/// ([`crate::system::NetworkSystem`], and through it the membrane rates and the noise integrator)
/// and the ensemble ([`crate::solver::ensemble::Member`]), so that they cannot disagree about
/// which couplings exist or in which order their terms are summed.
///
/// Zero-strength edges are dropped: they add exactly nothing.
///
/// ```
/// use undulate_core::{model::Model, network::Network};
/// let c = Network::from_model(&Model::paper()).unwrap().compile();
/// assert_eq!(c.structure.neurons, 24);
/// assert_eq!(c.structure.rectified.len(), c.d_rectified.len());
/// assert!(c.d_rectified.iter().chain(&c.d_plain).all(|&d| d != 0.0));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Compiled {
    /// Neurons, nonlinearities and couplings.
    pub structure: Structure,
    /// Each neuron's `epsilon`.
    pub epsilon: Vec<f64>,
    /// Each neuron's `gamma`.
    pub gamma: Vec<f64>,
    /// Each neuron's `alpha`.
    pub alpha: Vec<f64>,
    /// Each neuron's constant input current.
    pub drive: Vec<f64>,
    /// Each neuron's parameters, for the models not of FitzHugh-Nagumo form, which read more
    /// than `epsilon`, `gamma` and `alpha` ([`crate::neuron::NeuronModel::rates`]).
    pub params: Vec<NeuronParams>,
    /// The strength of each rectified coupling of [`Structure::rectified`].
    pub d_rectified: Vec<f64>,
    /// The strength of each plain coupling of [`Structure::plain`].
    pub d_plain: Vec<f64>,
    /// The condensation of the coupling graph ([`condensation`] of the non-zero couplings):
    /// its strongly connected components, each a *block* of neurons in ascending order, in a
    /// topological order, so that every coupling into a block comes from the block itself or
    /// from an earlier one. One block for a network whose neurons all reach each other (a
    /// ring); the paper's chain is the head pair, then each body neuron alone (each body pair
    /// with body inhibition). What [`crate::solver::cascade`] integrates block by block.
    pub blocks: Vec<Vec<usize>>,
}

impl Network {
    /// The compiled form every integrator reads.
    pub fn compile(&self) -> Compiled {
        let mut kinds: Vec<(usize, usize, ModelKind)> = Vec::new();
        for (i, neuron) in self.neurons.iter().enumerate() {
            match kinds.last_mut() {
                Some((_, end, k)) if *k == neuron.params.model => *end = i + 1,
                _ => kinds.push((i, i + 1, neuron.params.model)),
            }
        }
        let (mut rectified, mut plain, mut d_rectified, mut d_plain) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for e in &self.edges {
            if e.strength == 0.0 {
                continue;
            }
            match e.rectification {
                Rectification::Rectified => {
                    rectified.push((e.from, e.to));
                    d_rectified.push(e.strength);
                }
                Rectification::Plain => {
                    plain.push((e.from, e.to));
                    d_plain.push(e.strength);
                }
            }
        }
        let per_neuron = |f: fn(&Neuron) -> f64| self.neurons.iter().map(f).collect();
        let coupled: Vec<(usize, usize)> = rectified.iter().chain(&plain).copied().collect();
        let blocks = condensation(self.neurons.len(), &coupled);
        Compiled {
            structure: Structure {
                neurons: self.neurons.len(),
                kinds,
                rectified,
                plain,
            },
            epsilon: per_neuron(|x| x.params.epsilon),
            gamma: per_neuron(|x| x.params.gamma),
            alpha: per_neuron(|x| x.params.alpha),
            drive: per_neuron(|x| x.drive),
            params: self.neurons.iter().map(|x| x.params).collect(),
            d_rectified,
            d_plain,
            blocks,
        }
    }
}

/// The strongly connected components of the directed graph on nodes `0..n` with `edges`
/// (`(from, to)`), each in ascending order, listed in a topological order of the condensation:
/// a component comes after every component with an edge into it. Among the components ready at
/// each point, the one with the smallest node comes first, so the order is fixed by the graph
/// alone (the paper's chain: the head pair, then V1, D1, V2, ...).
///
/// Tarjan's algorithm, written without recursion so that a chain of thousands of neurons cannot
/// overflow the stack; then Kahn's ordering of the components. (About sixty lines, against a
/// graph crate and its dependencies for one function.)
///
/// ```
/// use undulate_core::network::condensation;
/// // 0 <-> 1 feed 2, which feeds 3; 4 stands alone.
/// let blocks = condensation(5, &[(0, 1), (1, 0), (1, 2), (2, 3)]);
/// assert_eq!(blocks, vec![vec![0, 1], vec![2], vec![3], vec![4]]);
/// ```
pub fn condensation(n: usize, edges: &[(usize, usize)]) -> Vec<Vec<usize>> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    // Successors in edge order (a counting sort by source).
    let mut start = vec![0usize; n + 1];
    for &(f, _) in edges {
        start[f + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut adj = vec![0usize; edges.len()];
    let mut fill = start.clone();
    for &(f, t) in edges {
        adj[fill[f]] = t;
        fill[f] += 1;
    }
    const UNSEEN: usize = usize::MAX;
    let (mut index, mut low) = (vec![UNSEEN; n], vec![0usize; n]);
    let mut on_stack = vec![false; n];
    let mut comp = vec![UNSEEN; n];
    let (mut stack, mut calls): (Vec<usize>, Vec<(usize, usize)>) = (Vec::new(), Vec::new());
    let (mut next, mut components) = (0usize, 0usize);
    for root in 0..n {
        if index[root] != UNSEEN {
            continue;
        }
        index[root] = next;
        low[root] = next;
        next += 1;
        stack.push(root);
        on_stack[root] = true;
        calls.push((root, start[root]));
        while let Some(top) = calls.len().checked_sub(1) {
            let (v, e) = calls[top];
            if e < start[v + 1] {
                calls[top].1 += 1;
                let w = adj[e];
                if index[w] == UNSEEN {
                    index[w] = next;
                    low[w] = next;
                    next += 1;
                    stack.push(w);
                    on_stack[w] = true;
                    calls.push((w, start[w]));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
            } else {
                calls.pop();
                if let Some(&(u, _)) = calls.last() {
                    low[u] = low[u].min(low[v]);
                }
                if low[v] == index[v] {
                    while let Some(w) = stack.pop() {
                        on_stack[w] = false;
                        comp[w] = components;
                        if w == v {
                            break;
                        }
                    }
                    components += 1;
                }
            }
        }
    }
    let mut members = vec![Vec::new(); components];
    for (i, &c) in comp.iter().enumerate() {
        members[c].push(i);
    }
    let mut indegree = vec![0usize; components];
    let mut successors = vec![Vec::new(); components];
    for &(f, t) in edges {
        let (a, b) = (comp[f], comp[t]);
        if a != b {
            successors[a].push(b);
            indegree[b] += 1;
        }
    }
    let mut ready: BinaryHeap<Reverse<(usize, usize)>> = (0..components)
        .filter(|&c| indegree[c] == 0)
        .map(|c| Reverse((members[c][0], c)))
        .collect();
    let mut order = Vec::with_capacity(components);
    while let Some(Reverse((_, c))) = ready.pop() {
        for &s in &successors[c] {
            indegree[s] -= 1;
            if indegree[s] == 0 {
                ready.push(Reverse((members[s][0], s)));
            }
        }
        order.push(std::mem::take(&mut members[c]));
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blocks_of(sets: &[&str], extra: &str) -> Vec<Vec<usize>> {
        let model = Model::from_toml_str(extra, "t", sets).unwrap();
        Network::from_model(&model).unwrap().compile().blocks
    }

    /// The paper's chain: the head pair, then V1, D1, V2, ...; with body inhibition a block per
    /// pair; coupled back from tail to head, one block.
    #[test]
    fn the_chain_condenses_into_the_head_and_its_descendants() {
        let paper = blocks_of(&[], "");
        let mut want = vec![vec![0, 1]];
        want.extend((2..24).map(|i| vec![i]));
        assert_eq!(paper, want);
        let pairs = blocks_of(&["coupling.body_inhibition=-0.05"], "");
        let want: Vec<Vec<usize>> = (0..12).map(|k| vec![2 * k, 2 * k + 1]).collect();
        assert_eq!(pairs, want);
        let ring = blocks_of(
            &["coupling.body_inhibition=-0.05"],
            "[[network.edges]]\nfrom = \"V11\"\nto = \"V0\"\nD = 0.01\n\
             [[network.edges]]\nfrom = \"D11\"\nto = \"D0\"\nD = 0.01\n",
        );
        assert_eq!(ring, vec![(0..24).collect::<Vec<_>>()]);
    }

    /// On random graphs: every node in one block, blocks ascending, every edge within a block or
    /// from an earlier block to a later one, and each block strongly connected (its first node
    /// reaches all of it, and all of it reaches its first node).
    #[test]
    fn condensations_of_random_graphs_are_ordered_strong_components() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move |m: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % m as u64) as usize
        };
        for _ in 0..300 {
            let n = 1 + next(30);
            let count = next(3 * n + 1);
            let edges: Vec<(usize, usize)> = (0..count).map(|_| (next(n), next(n))).collect();
            let blocks = condensation(n, &edges);
            let mut place = vec![usize::MAX; n];
            for (b, block) in blocks.iter().enumerate() {
                assert!(block.windows(2).all(|w| w[0] < w[1]));
                for &i in block {
                    assert_eq!(place[i], usize::MAX, "node {i} in two blocks");
                    place[i] = b;
                }
            }
            assert!(place.iter().all(|&p| p != usize::MAX));
            for &(f, t) in &edges {
                assert!(place[f] <= place[t], "edge {f} -> {t} runs backwards");
            }
            let reach = |from: usize, forward: bool| {
                let mut seen = vec![false; n];
                let mut todo = vec![from];
                seen[from] = true;
                while let Some(v) = todo.pop() {
                    for &(f, t) in &edges {
                        let (a, b) = if forward { (f, t) } else { (t, f) };
                        if a == v && place[b] == place[v] && !seen[b] {
                            seen[b] = true;
                            todo.push(b);
                        }
                    }
                }
                seen
            };
            for block in &blocks {
                let (out, back) = (reach(block[0], true), reach(block[0], false));
                assert!(
                    block.iter().all(|&i| out[i] && back[i]),
                    "block {block:?} is not strongly connected"
                );
            }
        }
    }
}
