//! How much memory a model's run needs, estimated before anything is allocated, and how much the
//! machine has: so that a model of a million pairs or a billion samples is refused with numbers
//! instead of running toward an allocation failure.

use super::{Model, Topology};
use crate::input::MachineMemory;
use std::fmt;

/// Bytes of workspace per state variable: the integrator's stage, error and dense-output vectors
/// (DOP853: 12 stages, 8 interpolation coefficients and a dozen more vectors of the state's size).
const WORKSPACE_PER_STATE: u128 = 48 * 8;
/// Bytes per neuron for the network and its compiled system (parameters, name, index tables).
const PER_NEURON: u128 = 192;
/// Bytes per coupling: the edge, its compiled form and the solver's switching-function state.
const PER_EDGE: u128 = 192;

/// The memory a run of a model needs, by part. Sizes in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryEstimate {
    /// Samples on the time grid.
    pub samples: u128,
    /// State variables (two per neuron).
    pub states: u128,
    /// The sampled trajectory, held twice while it is built: the solver's rows and the
    /// trajectory's columns, each `samples x (states + 1) x 8` bytes (the `+ 1` is the time).
    pub trajectory: u128,
    /// The network, the compiled system and the integrator's workspace.
    pub workspace: u128,
}

impl MemoryEstimate {
    /// The whole estimate.
    pub fn total(&self) -> u128 {
        self.trajectory.saturating_add(self.workspace)
    }
}

impl fmt::Display for MemoryEstimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "about {} ({} samples x {} states x 8 bytes, held twice while the trajectory is built, \
             plus {} of workspace)",
            bytes(self.total()),
            self.samples,
            self.states,
            bytes(self.workspace)
        )
    }
}

/// A run that does not fit the machine's memory.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "the run needs {estimate}, more than the {} this machine has available ({} in all); lower \
     simulation.samples or the network's size, or pass --allow-large to run anyway",
    bytes(machine.available),
    bytes(machine.total)
)]
pub struct TooLarge {
    /// What the run needs.
    pub estimate: MemoryEstimate,
    /// What the machine has.
    pub machine: MachineMemory,
}

impl Model {
    /// Estimates the memory a run of this model needs, from the model alone (no network is built).
    pub fn memory_estimate(&self) -> MemoryEstimate {
        let n = &self.network;
        let (neurons, edges) = match n.topology {
            // Per pair: the two inhibitory edges; per body pair two gap junctions.
            Topology::Chain => {
                let pairs = n.pairs as u128;
                (
                    2 * pairs,
                    (2 * pairs + 2 * pairs.saturating_sub(1)).saturating_add(n.edges.len() as u128),
                )
            }
            Topology::Custom => (n.neurons.len() as u128, n.edges.len() as u128),
        };
        let samples = self.simulation.samples as u128;
        let states = 2 * neurons;
        let trajectory = 2u128
            .saturating_mul(samples)
            .saturating_mul(states + 1)
            .saturating_mul(8);
        let workspace = states
            .saturating_mul(WORKSPACE_PER_STATE)
            .saturating_add(neurons.saturating_mul(PER_NEURON))
            .saturating_add(edges.saturating_mul(PER_EDGE));
        MemoryEstimate {
            samples,
            states,
            trajectory,
            workspace,
        }
    }

    /// Refuses a model whose run needs more memory than `machine` has available.
    pub fn check_memory(&self, machine: Option<MachineMemory>) -> Result<MemoryEstimate, TooLarge> {
        let estimate = self.memory_estimate();
        match machine {
            Some(m) if estimate.total() > m.available => Err(TooLarge {
                estimate,
                machine: m,
            }),
            _ => Ok(estimate),
        }
    }
}

/// A byte count in the largest unit that keeps it at least 1 (powers of 1024), e.g. `640.1 GiB`.
pub fn bytes(b: u128) -> String {
    const UNITS: [&str; 7] = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut x = b as f64;
    let mut u = 0;
    while x >= 1024.0 && u + 1 < UNITS.len() {
        x /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{b} bytes")
    } else {
        format!("{x:.1} {}", UNITS[u])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MEMINFO: &str =
        "MemTotal:       16384000 kB\nMemFree:         1000000 kB\nMemAvailable:    8192000 kB\n";

    #[test]
    fn the_estimate_counts_samples_states_and_workspace() {
        let m = Model::paper();
        let e = m.memory_estimate();
        assert_eq!((e.samples, e.states), (20001, 48));
        assert_eq!(e.trajectory, 2 * 20001 * 49 * 8);
        // 24 neurons, 2 x 12 + 2 x 11 edges
        assert_eq!(e.workspace, 48 * 384 + 24 * 192 + 46 * 192);
        let mut big = Model::paper();
        big.network.pairs = 1_000_000;
        let e = big.memory_estimate();
        assert_eq!(e.states, 4_000_000);
        // the "toward 640 GB": one copy is 20001 x 4e6 x 8 bytes
        assert!(e.total() > 2 * 640_000_000_000, "{}", e.total());
        let mut huge = Model::paper();
        huge.simulation.samples = usize::MAX;
        huge.network.pairs = usize::MAX / 2;
        assert!(huge.memory_estimate().total() > 1 << 100); // saturates, never overflows
    }

    #[test]
    fn meminfo_is_parsed_and_a_run_beyond_the_available_memory_refused() {
        let mm = MachineMemory::parse(MEMINFO).unwrap();
        assert_eq!(mm.total, 16384000 * 1024);
        assert_eq!(mm.available, 8192000 * 1024);
        assert_eq!(MachineMemory::parse("MemTotal: 5 kB\n"), None);
        assert!(Model::paper().check_memory(Some(mm)).is_ok());
        let mut m = Model::paper();
        m.simulation.samples = 1_000_000_000;
        let e = m.check_memory(Some(mm)).unwrap_err().to_string();
        assert_eq!(
            e,
            "the run needs about 730.2 GiB (1000000000 samples x 48 states x 8 bytes, held twice \
             while the trajectory is built, plus 31.1 KiB of workspace), more than the 7.8 GiB this \
             machine has available (15.6 GiB in all); lower simulation.samples or the network's \
             size, or pass --allow-large to run anyway"
        );
        // Without /proc/meminfo there is nothing to compare with: no refusal.
        assert!(m.check_memory(None).is_ok());
        assert_eq!(bytes(512), "512 bytes");
        assert_eq!(bytes(1536), "1.5 KiB");
    }
}
