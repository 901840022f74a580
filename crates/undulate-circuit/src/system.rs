//! The circuit's node equations as an [`OdeRhs`], and its solve through the project's
//! [`Integrator`].
//!
//! State: `[V_0 .. V_{n-1}, u_0 .. u_{n-1}]` (membrane node voltages, then the voltages across the
//! C2 capacitors, V side minus U2 side). For unit `i` with bias `Vb`, `P = V - u` (U2's + input):
//!
//! ```text
//! C1 dV/dt = (U1(V) - V)/R3 + (clip(V - u) - V)/R1 - (V - u - Vb)/R4 + sum of stage currents
//! R4 C2 du/dt = V - u - Vb
//! ```
//! with `U1(V) = clip(G V)`, `G = 1 + rf/rg`, `clip` at the op-amp swing `+-vsat`.

use crate::mapping::Mapping;
use crate::network::CircuitNetwork;
use undulate_core::model::{Method, Model};
use undulate_core::solver::{Integrator, OdeRhs, SolveError, SolveStats, SolverSettings, TimeGrid};

/// The circuit compiled for evaluation.
#[derive(Debug, Clone)]
pub struct CircuitSystem<'a> {
    net: &'a CircuitNetwork,
}

impl<'a> CircuitSystem<'a> {
    /// Wraps a network.
    pub fn new(net: &'a CircuitNetwork) -> Self {
        CircuitSystem { net }
    }

    /// The isolated DC operating point `(V, u)` of unit `i` (C2 carries no current, so `P = Vb`).
    /// The node current is strictly decreasing in `V` (R1 outweighs the negative resistance), so the
    /// point is unique; it is found by bisection.
    pub fn rest_state(&self, i: usize) -> (f64, f64) {
        let unit = &self.net.units[i];
        let c = unit.components(&self.net.components);
        let vb = unit.vb;
        let h = |v: f64| (c.u1(v) - v) / c.r3 + (c.clip(vb) - v) / c.r1;
        let (mut lo, mut hi) = (-4.0 * c.supply - vb.abs(), 4.0 * c.supply + vb.abs());
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if h(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let v = 0.5 * (lo + hi);
        (v, v - vb)
    }

    /// Every unit at its isolated operating point, packed as the state.
    pub fn rest(&self) -> Vec<f64> {
        let n = self.net.units.len();
        let mut y = vec![0.0; 2 * n];
        for i in 0..n {
            let (v, u) = self.rest_state(i);
            y[i] = v;
            y[n + i] = u;
        }
        y
    }

    /// Error control that resolves the circuit to microvolts: DOP853, rtol 1e-9, atol 1e-9 V.
    pub fn settings() -> SolverSettings {
        SolverSettings {
            method: Method::Dop853,
            rtol: 1e-9,
            atol: 1e-9,
            max_steps: 50_000_000,
            ..SolverSettings::tight()
        }
    }
}

impl OdeRhs for CircuitSystem<'_> {
    fn dim(&self) -> usize {
        2 * self.net.units.len()
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let net = self.net;
        let n = net.units.len();
        let (v, u) = y.split_at(n);
        let (dv, du) = dy.split_at_mut(n);
        for i in 0..n {
            let c = net.units[i].components(&net.components);
            let vb = net.units[i].vb;
            let p = v[i] - u[i];
            let i_node = (c.u1(v[i]) - v[i]) / c.r3 + (c.clip(p) - v[i]) / c.r1 - (p - vb) / c.r4;
            dv[i] = i_node;
            du[i] = (p - vb) / (c.r4 * c.c2);
        }
        for s in &net.stages {
            dv[s.to] += net.stage_current(s, v[s.from], v[s.to]);
        }
        for (d, unit) in dv.iter_mut().zip(&net.units) {
            *d /= unit.components(&net.components).c1;
        }
    }

    fn component_name(&self, i: usize) -> String {
        let n = self.net.units.len();
        if i < n {
            format!("{} (V)", self.net.units[i].name)
        } else {
            format!("{} (u)", self.net.units[i - n].name)
        }
    }
}

/// Sampled node voltages of a circuit solve.
#[derive(Debug, Clone, PartialEq)]
pub struct CircuitTrace {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// Unit names.
    pub names: Vec<String>,
    /// Membrane voltage V of each unit (V), one series per unit.
    pub v: Vec<Vec<f64>>,
    /// Voltage across C2 of each unit (V).
    pub u: Vec<Vec<f64>>,
    /// Solver cost.
    pub stats: SolveStats,
    /// The integrator, as recorded in outputs.
    pub integrator: String,
}

impl CircuitTrace {
    /// Splits [`undulate_core::solver::Samples`] of a `2n`-dimensional split state into series.
    pub fn from_samples(
        names: Vec<String>,
        s: &undulate_core::solver::Samples,
        integrator: String,
    ) -> Self {
        let n = names.len();
        let m = s.grid.samples;
        let mut v = vec![Vec::with_capacity(m); n];
        let mut u = vec![Vec::with_capacity(m); n];
        for i in 0..m {
            let row = s.state(i);
            for k in 0..n {
                v[k].push(row[k]);
                u[k].push(row[n + k]);
            }
        }
        CircuitTrace {
            t: s.grid.times(),
            names,
            v,
            u,
            stats: s.stats,
            integrator,
        }
    }

    /// Membrane voltage series of the unit called `name`.
    pub fn v_of(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|k| self.v[k].as_slice())
    }
}

/// Solves a circuit from `y0` on `grid` (seconds) with any integrator.
pub fn solve(
    net: &CircuitNetwork,
    y0: &[f64],
    grid: &TimeGrid,
    settings: &SolverSettings,
    integrator: &dyn Integrator,
) -> Result<CircuitTrace, SolveError> {
    let sys = CircuitSystem::new(net);
    let samples = integrator.solve(&sys, y0, grid, settings)?;
    let names = net.units.iter().map(|u| u.name.clone()).collect();
    Ok(CircuitTrace::from_samples(
        names,
        &samples,
        integrator.name(settings),
    ))
}
/// The starting state of a circuit needs its rest point, which the system computes.
impl CircuitNetwork {
    /// The starting circuit state `[V.., u..]` for a model: neurons the model's `[initial]` lists
    /// start at its `(v, w)` mapped to volts (`V = s v`, `u = m w`); the others at their circuit
    /// operating point.
    pub fn initial_state(&self, model: &Model) -> Vec<f64> {
        let map = Mapping::new(&self.components);
        let mut y = CircuitSystem::new(self).rest();
        let n = self.units.len();
        for (i, u) in self.units.iter().enumerate() {
            if let Some([v, w]) = model.initial.get(&u.name) {
                y[i] = map.s * v;
                y[n + i] = map.m * w;
            }
        }
        y
    }
}
