//! Lesions: "mutations" and "aging" as edits of a [`Network`] before it is compiled.
//!
//! Each `[[lesions]]` table of a spec is one variant of the network (a value of the `lesion`
//! column); its operations are applied in this order:
//!
//! | key | effect |
//! | --- | --- |
//! | `remove_edge = [{ from = "V2", to = "V3" }]` | deletes the coupling(s) from `from` to `to` |
//! | `scale_edge = [{ from = "V2", to = "V3", factor = 0.5 }]` | multiplies their strength |
//! | `remove_gap_below = k` | deletes every gap junction into a pair below (posterior to) pair `k` |
//! | `scale_gap_below = { pair = k, factor = f }` | scales those gap junctions |
//! | `silence = ["V3"]` | ablates neurons: every coupling into or out of them is removed and they start at rest |
//! | `alpha = [{ pair = 5, value = 0.49 }]` | sets `alpha` of both neurons of a pair |
//!
//! ```
//! use undulate_core::{model::Model, network::Network, coupling::EdgeRole};
//! use undulate_sweep::lesion::Lesion;
//! let lesion = Lesion::from_toml("name = \"cut\"\nremove_gap_below = 6\n").unwrap();
//! let net = Network::from_model(&Model::paper()).unwrap();
//! let cut = lesion.apply(&net).unwrap().network;
//! let gaps = |n: &Network| n.edges.iter().filter(|e| e.role == EdgeRole::GapJunction).count();
//! assert_eq!(gaps(&net) - gaps(&cut), 2 * 5); // pairs 7..=11, dorsal and ventral
//! ```

use crate::spec_file::{LESION_KEYS, LesionFile, NeuronName, Word, typed};
use undulate_core::config::ConfigError as SpecError;
use undulate_core::coupling::EdgeRole;
use undulate_core::network::Network;

/// One lesion operation.
#[derive(Debug, Clone, PartialEq)]
pub enum Op {
    /// Delete the couplings `from -> to`.
    RemoveEdge {
        /// Pre-synaptic neuron.
        from: String,
        /// Post-synaptic neuron.
        to: String,
    },
    /// Multiply the strength of the couplings `from -> to`.
    ScaleEdge {
        /// Pre-synaptic neuron.
        from: String,
        /// Post-synaptic neuron.
        to: String,
        /// Factor.
        factor: f64,
    },
    /// Multiply every gap junction into a pair `> pair` by `factor` (0 removes them).
    ScaleGapBelow {
        /// Last pair that keeps its input.
        pair: usize,
        /// Factor (0: removed).
        factor: f64,
    },
    /// Ablate a neuron.
    Silence(String),
    /// Set `alpha` of both neurons of a pair.
    Alpha {
        /// The pair.
        pair: usize,
        /// The new alpha.
        value: f64,
    },
}

/// A named lesion variant: the operations of one `[[lesions]]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct Lesion {
    /// The `lesion` column's value.
    pub name: String,
    /// Operations, in the documented order.
    pub ops: Vec<Op>,
}

/// A lesioned network and the neurons that must start at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct Lesioned {
    /// The edited network.
    pub network: Network,
    /// Indices of silenced neurons.
    pub at_rest: Vec<usize>,
}

impl Lesion {
    /// Parses one `[[lesions]]` table (for docs and tests).
    pub fn from_toml(text: &str) -> Result<Lesion, SpecError> {
        let v: toml::Value = toml::from_str::<toml::Table>(text)
            .map(toml::Value::Table)
            .map_err(|e| SpecError::file("<lesion>", e.message()))?;
        Lesion::parse("<lesion>", 0, &v)
    }

    /// Parses `lesions[i]` of spec `origin` (serde: `LesionFile`).
    pub fn parse(origin: &str, i: usize, v: &toml::Value) -> Result<Lesion, SpecError> {
        let at = format!("lesions[{i}]");
        let err = |m: String| SpecError::file(origin, m);
        let t: LesionFile = typed(origin, &at, v)?;
        let Some(name) = t.name.map(|w| w.0) else {
            return Err(err(format!(
                "{at}.name: missing (it names the variant in the `lesion` column)"
            )));
        };
        let missing = |key: &str| err(format!("{at}.{key}: missing"));
        let neuron = |key: &str, w: Option<Word<NeuronName>>| {
            w.map(|w| w.0)
                .ok_or_else(|| err(format!("{at}.{key}: expected a neuron name")))
        };
        let mut ops = Vec::new();
        for e in t.remove_edge.unwrap_or_default().0 {
            ops.push(Op::RemoveEdge {
                from: neuron("remove_edge.from", e.from)?,
                to: neuron("remove_edge.to", e.to)?,
            });
        }
        for e in t.scale_edge.unwrap_or_default().0 {
            ops.push(Op::ScaleEdge {
                from: neuron("scale_edge.from", e.from)?,
                to: neuron("scale_edge.to", e.to)?,
                factor: e.factor.ok_or_else(|| missing("scale_edge.factor"))?.0,
            });
        }
        if let Some(p) = t.remove_gap_below {
            ops.push(Op::ScaleGapBelow {
                pair: p.0,
                factor: 0.0,
            });
        }
        if let Some(g) = t.scale_gap_below {
            ops.push(Op::ScaleGapBelow {
                pair: g.pair.ok_or_else(|| missing("scale_gap_below.pair"))?.0,
                factor: g.factor.ok_or_else(|| missing("scale_gap_below.factor"))?.0,
            });
        }
        for n in t.silence.unwrap_or_default().0 {
            ops.push(Op::Silence(n.0));
        }
        for a in t.alpha.unwrap_or_default().0 {
            ops.push(Op::Alpha {
                pair: a.pair.ok_or_else(|| missing("alpha.pair"))?.0,
                value: a.value.ok_or_else(|| missing("alpha.value"))?.0,
            });
        }
        if ops.is_empty() {
            return Err(err(format!(
                "{at} ({name:?}): no operation (use one of {})",
                LESION_KEYS[1..].join(", ")
            )));
        }
        Ok(Lesion { name, ops })
    }

    /// Checks that the variants of one spec have distinct names (each names its rows in the
    /// `lesion` column); the error names both tables.
    pub fn check_names(origin: &str, lesions: &[Lesion]) -> Result<(), SpecError> {
        for (i, l) in lesions.iter().enumerate() {
            if let Some(j) = lesions[..i].iter().position(|k| k.name == l.name) {
                return Err(SpecError::new(
                    origin,
                    format!("lesions[{i}].name"),
                    format!("{:?}", l.name),
                    format!(
                        "the name of lesions[{j}] already (each variant needs its own name in the `lesion` column)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Applies the lesion to a copy of `net`. Errors name the lesion and the missing neuron, pair
    /// or edge.
    pub fn apply(&self, net: &Network) -> Result<Lesioned, LesionError> {
        let mut out = net.clone();
        let mut at_rest = Vec::new();
        let lesion = || self.name.clone();
        let who = |name: &str| -> Result<usize, LesionError> {
            net.index_of(name).ok_or_else(|| LesionError::NoNeuron {
                lesion: lesion(),
                neuron: name.to_string(),
            })
        };
        for op in &self.ops {
            match op {
                Op::RemoveEdge { from, to } | Op::ScaleEdge { from, to, .. } => {
                    let (f, t) = (who(from)?, who(to)?);
                    if !out.edges.iter().any(|e| e.from == f && e.to == t) {
                        return Err(LesionError::NoCoupling {
                            lesion: lesion(),
                            from: from.clone(),
                            to: to.clone(),
                        });
                    }
                    match op {
                        Op::RemoveEdge { .. } => out.edges.retain(|e| !(e.from == f && e.to == t)),
                        Op::ScaleEdge { factor, .. } => {
                            for e in out.edges.iter_mut().filter(|e| e.from == f && e.to == t) {
                                e.strength *= factor;
                            }
                        }
                        _ => unreachable!(),
                    }
                }
                Op::ScaleGapBelow { pair, factor } => {
                    if *pair >= net.pairs() {
                        return Err(LesionError::NoPair {
                            lesion: lesion(),
                            pair: *pair,
                            pairs: Some(net.pairs()),
                        });
                    }
                    let below = |e: &undulate_core::network::Edge| {
                        e.role == EdgeRole::GapJunction
                            && out_pair(net, e.to).is_some_and(|p| p > *pair)
                    };
                    if *factor == 0.0 {
                        out.edges.retain(|e| !below(e));
                    } else {
                        for e in out.edges.iter_mut() {
                            if below(e) {
                                e.strength *= factor;
                            }
                        }
                    }
                }
                Op::Silence(name) => {
                    let i = who(name)?;
                    out.edges.retain(|e| e.from != i && e.to != i);
                    at_rest.push(i);
                }
                Op::Alpha { pair, value } => {
                    let mut found = false;
                    for n in out.neurons.iter_mut().filter(|n| n.pair == Some(*pair)) {
                        n.params.alpha = *value;
                        found = true;
                    }
                    if !found {
                        return Err(LesionError::NoPair {
                            lesion: lesion(),
                            pair: *pair,
                            pairs: None,
                        });
                    }
                }
            }
        }
        Ok(Lesioned {
            network: out,
            at_rest,
        })
    }
}

/// Why a lesion does not fit a network: it names a neuron, coupling or pair the network lacks.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LesionError {
    /// A neuron the network does not have.
    #[error("lesion {lesion:?}: no neuron {neuron:?} in the network")]
    NoNeuron {
        /// The lesion's name.
        lesion: String,
        /// The neuron it names.
        neuron: String,
    },
    /// A coupling the network does not have.
    #[error("lesion {lesion:?}: no coupling {from} -> {to} to change")]
    NoCoupling {
        /// The lesion's name.
        lesion: String,
        /// The coupling's source.
        from: String,
        /// Its target.
        to: String,
    },
    /// A pair the network does not have.
    #[error("lesion {lesion:?}: pair {pair} does not exist{}", pairs.map(|n| format!(" (the network has pairs 0..{})", n.saturating_sub(1))).unwrap_or_default())]
    NoPair {
        /// The lesion's name.
        lesion: String,
        /// The pair it names.
        pair: usize,
        /// The network's pairs, where the message states them.
        pairs: Option<usize>,
    },
}

fn out_pair(net: &Network, i: usize) -> Option<usize> {
    net.neurons.get(i).and_then(|n| n.pair)
}

/// The initial states of a (lesioned) run: the model's, except silenced neurons at rest.
pub fn initial_states(lesioned: &Lesioned, model: &undulate_core::Model) -> Vec<(f64, f64)> {
    let mut states = lesioned.network.initial_states(model);
    for &i in &lesioned.at_rest {
        let n = &lesioned.network.neurons[i];
        if let Some(eq) = n.params.resting_state(n.drive) {
            states[i] = (eq.v, eq.w);
        }
    }
    states
}

#[cfg(test)]
mod tests {
    use super::*;
    use undulate_core::model::Model;

    fn net() -> Network {
        Network::from_model(&Model::paper()).unwrap()
    }

    /// Every lesion changes exactly what it names: the rest of the network is equal.
    #[test]
    fn lesions_change_exactly_what_they_name() {
        let base = net();
        let v2 = base.index_of("V2").unwrap();
        let v3 = base.index_of("V3").unwrap();

        let l = Lesion::from_toml("name = \"x\"\nremove_edge = [{ from = \"V2\", to = \"V3\" }]\n")
            .unwrap()
            .apply(&base)
            .unwrap();
        let mut expect = base.clone();
        expect.edges.retain(|e| !(e.from == v2 && e.to == v3));
        assert_eq!(expect.edges.len(), base.edges.len() - 1);
        assert_eq!(l.network, expect);

        let l = Lesion::from_toml(
            "name = \"x\"\nscale_edge = [{ from = \"V2\", to = \"V3\", factor = 0.5 }]\n",
        )
        .unwrap()
        .apply(&base)
        .unwrap();
        for (a, b) in l.network.edges.iter().zip(&base.edges) {
            let named = b.from == v2 && b.to == v3;
            assert_eq!(
                a.strength,
                if named { b.strength * 0.5 } else { b.strength }
            );
        }
        assert_eq!(l.network.neurons, base.neurons);

        let l = Lesion::from_toml("name = \"x\"\nscale_gap_below = { pair = 8, factor = 2.0 }\n")
            .unwrap()
            .apply(&base)
            .unwrap();
        for (a, b) in l.network.edges.iter().zip(&base.edges) {
            let named = b.role == EdgeRole::GapJunction && base.neurons[b.to].pair.unwrap() > 8;
            assert_eq!(
                a.strength,
                if named { 2.0 * b.strength } else { b.strength },
                "{b:?}"
            );
        }
        assert_eq!(
            l.network
                .edges
                .iter()
                .zip(&base.edges)
                .filter(|(a, b)| a != b)
                .count(),
            6
        );

        let l = Lesion::from_toml("name = \"x\"\nsilence = [\"D4\"]\n")
            .unwrap()
            .apply(&base)
            .unwrap();
        let d4 = base.index_of("D4").unwrap();
        let kept: Vec<_> = base
            .edges
            .iter()
            .filter(|e| e.from != d4 && e.to != d4)
            .cloned()
            .collect();
        assert_eq!(l.network.edges, kept);
        assert_eq!(base.edges.len() - kept.len(), 4); // gap in, gap out, inhibition in and out
        assert_eq!(l.at_rest, vec![d4]);
        let states = initial_states(&l, &Model::paper());
        assert_eq!(states, base.initial_states(&Model::paper())); // D4 already starts at rest

        let l = Lesion::from_toml("name = \"x\"\nalpha = [{ pair = 5, value = 0.49 }]\n")
            .unwrap()
            .apply(&base)
            .unwrap();
        for (a, b) in l.network.neurons.iter().zip(&base.neurons) {
            assert_eq!(
                a.params.alpha,
                if b.pair == Some(5) {
                    0.49
                } else {
                    b.params.alpha
                }
            );
            assert_eq!(
                (a.params.epsilon, a.params.gamma, &a.name),
                (b.params.epsilon, b.params.gamma, &b.name)
            );
        }
        assert_eq!(l.network.edges, base.edges);
    }

    #[test]
    fn duplicate_names_are_refused() {
        let a = Lesion::from_toml("name = \"cut\"\nremove_gap_below = 6\n").unwrap();
        let b = Lesion::from_toml("name = \"old\"\nsilence = [\"D4\"]\n").unwrap();
        let c = Lesion::from_toml("name = \"cut\"\nsilence = [\"D4\"]\n").unwrap();
        assert!(Lesion::check_names("s.toml", &[a.clone(), b.clone()]).is_ok());
        let e = Lesion::check_names("s.toml", &[a, b, c])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "s.toml: lesions[2].name = \"cut\": the name of lesions[0] already (each variant needs its own name in the `lesion` column)"
        );
    }

    #[test]
    fn bad_lesions_are_named() {
        let base = net();
        let e = Lesion::from_toml("name = \"x\"\nsilence = [\"V99\"]\n")
            .unwrap()
            .apply(&base)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "lesion \"x\": no neuron \"V99\" in the network");
        let e = Lesion::from_toml("name = \"x\"\nremove_edge = [{ from = \"V2\", to = \"V5\" }]\n")
            .unwrap()
            .apply(&base)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "lesion \"x\": no coupling V2 -> V5 to change");
        let e = Lesion::from_toml("name = \"x\"\nsilense = [\"V2\"]\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "<lesion>: unknown key `lesions[0].silense` (did you mean `silence`?)"
        );
    }
}
