//! # undulate-circuit
//!
//! The analog implementation of the model: Keener op-amp neurons coupled by
//! follower-resistor-diode stages, in SI units; the exact map to the dimensionless
//! FitzHugh-Nagumo form; ngspice netlists; the paper's experiments; Tektronix oscilloscope data.
//! docs/circuit.md derives the equations.
//!
//! ```
//! use undulate_circuit::{mapping::Mapping, network::CircuitNetwork, signal, system};
//! use undulate_core::model::CircuitConfig;
//! use undulate_core::solver::{CrateIntegrator, TimeGrid};
//!
//! // One neuron with the schematic's values, bias 0 V: a relaxation oscillator of about 5.7 ms.
//! let cfg = CircuitConfig::default();
//! let mut net = CircuitNetwork::empty(&cfg);
//! net.add_unit("N", 0.0);
//! let sys = system::CircuitSystem::new(&net);
//! let mut y0 = sys.rest();
//! y0[0] += 0.5; // the rest point is unstable: a nudge starts the oscillation
//! let grid = TimeGrid::new(0.0, 0.05, 5001);
//! let tr = system::solve(&net, &y0, &grid, &system::CircuitSystem::settings(), &CrateIntegrator).unwrap();
//! let p = signal::period(&tr.t[2000..], &tr.v[0][2000..]).unwrap();
//! assert!((p.period_s - 5.75e-3).abs() < 0.05e-3);
//! // Its dimensionless image: epsilon ~ 0.004, gamma ~ 0.76, time unit (2/3) C1 R3.
//! let m = Mapping::new(&net.components);
//! assert!((m.epsilon - 0.00412).abs() < 1e-5 && (m.gamma - 0.758).abs() < 1e-3);
//! ```

pub mod components;
pub mod experiments;
pub mod mapping;
pub mod netlist;
pub mod network;
pub mod scope;
pub mod signal;
pub mod system;
