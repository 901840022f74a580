//! What limits the closed loop's steps (`body.mechanics = "elastic"`), measured: its cost and the
//! track's accuracy against a tight-tolerance reference with none, the network's, or all of its
//! kinks offered to the integrator, at several tolerances, in agar and water; and the eigenvalues
//! of a finite-difference Jacobian of the whole system (and of its network, activation and rod
//! blocks) along the reference run, against the steps taken: the example prints the Jacobians
//! and `bench/closed_loop_eigenvalues.py` reads them from its output.
//!
//! `cargo run --release -p undulate-body --features examples --example closed_loop_steps > steps.txt`, then
//! `python3 bench/closed_loop_eigenvalues.py steps.txt`
//! (docs/perf/2026-12-24-closed-loop-solver.md).

use nalgebra::DMatrix;
use std::time::Instant;
use undulate_body::mechanics::ClosedLoop;
use undulate_core::Model;
use undulate_core::model::{Mechanics, Method};
use undulate_core::network::Network;
use undulate_core::solver::{
    Integrator, NativeIntegrator, OdeRhs, PiecewiseSmooth, Samples, SolverSettings,
};

/// The closed loop offering only the first `count` of its switching functions to the integrator
/// (0: none; the network's: the closed loop before its muscle kinks were offered).
struct Offered<'a> {
    sys: &'a ClosedLoop,
    count: usize,
}

impl OdeRhs for Offered<'_> {
    fn dim(&self) -> usize {
        self.sys.dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.sys.rhs(t, y, dy)
    }
    fn piecewise(&self) -> Option<&dyn PiecewiseSmooth> {
        (self.count > 0).then_some(self as &dyn PiecewiseSmooth)
    }
}

impl PiecewiseSmooth for Offered<'_> {
    fn switching_count(&self) -> usize {
        self.count
    }
    fn switching(&self, y: &[f64], g: &mut [f64]) {
        let mut all = vec![0.0; self.sys.switching_count()];
        self.sys.switching(y, &mut all);
        g.copy_from_slice(&all[..self.count]);
    }
    fn kink_sizes(&self, size: &mut [f64], component: &mut [usize]) {
        let n = self.sys.switching_count();
        let (mut s, mut c) = (vec![0.0; n], vec![0; n]);
        self.sys.kink_sizes(&mut s, &mut c);
        size.copy_from_slice(&s[..self.count]);
        component.copy_from_slice(&c[..self.count]);
    }
}

fn model(medium: f64, rtol: f64, atol: f64) -> Model {
    let mut m = Model::paper();
    m.body.mechanics = Mechanics::Elastic;
    m.environment.medium = medium;
    m.solver.rtol = rtol;
    m.solver.atol = atol;
    m
}

struct Setup {
    model: Model,
    sys: ClosedLoop,
    y0: Vec<f64>,
}

fn setup(m: Model) -> Setup {
    let net = Network::from_model(&m).unwrap();
    let states = net.initial_states(&m);
    let sys = ClosedLoop::new(&m, &net).unwrap();
    let y0 = sys.initial_state(&states);
    Setup { model: m, sys, y0 }
}

fn solve(s: &Setup, count: usize) -> (f64, Samples) {
    let grid = undulate_core::grid_of(&s.model);
    let settings = SolverSettings::from(&s.model.solver);
    assert!(
        count == s.sys.switching_count() || settings.method == Method::Dop853,
        "the native DOPRI5 integrates the modes of every switching function offered"
    );
    let t = Instant::now();
    let out = NativeIntegrator
        .solve(&Offered { sys: &s.sys, count }, &s.y0, &grid, &settings)
        .unwrap();
    (t.elapsed().as_secs_f64(), out)
}

/// The largest distance between the two runs' head positions, in body lengths.
fn track_deviation(s: &Setup, a: &Samples, b: &Samples) -> f64 {
    let x = s.sys.body_offset() + s.model.network.pairs;
    (0..a.grid.samples)
        .map(|i| {
            let (p, q) = (a.state(i), b.state(i));
            (p[x] - q[x]).hypot(p[x + 1] - q[x + 1])
        })
        .fold(0.0, f64::max)
        / s.model.body.length
}

/// The Jacobian of the closed loop at `(t, y)` by central differences.
#[allow(
    clippy::needless_range_loop,
    reason = "`c` indexes the state, its copy and a column"
)]
fn jacobian(sys: &ClosedLoop, t: f64, y: &[f64]) -> DMatrix<f64> {
    let n = y.len();
    let mut j = DMatrix::zeros(n, n);
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    let mut yp = y.to_vec();
    for c in 0..n {
        let e = 1e-6 * y[c].abs().max(1.0);
        yp[c] = y[c] + e;
        sys.rhs(t, &yp, &mut fp);
        yp[c] = y[c] - e;
        sys.rhs(t, &yp, &mut fm);
        yp[c] = y[c];
        for (r, (p, m)) in fp.iter().zip(&fm).enumerate() {
            j[(r, c)] = (p - m) / (2.0 * e);
        }
    }
    j
}

fn main() {
    let default = Model::paper().solver;
    let ratio = default.atol / default.rtol;
    println!("tolerances: rtol, atol = {ratio:e} rtol (the default's ratio)");
    for medium in [1.0, 0.0] {
        println!("\n== environment.medium = {medium}");
        let reference = setup(model(medium, 1e-12, 1e-12 * ratio));
        let all = reference.sys.switching_count();
        let net_only = all - reference.sys.muscle_kinks();
        let (wall, r) = solve(&reference, all);
        println!(
            "reference (all kinks, rtol 1e-12): {} steps, {} rejected, {} rhs, {:.0} ms",
            r.stats.steps,
            r.stats.rejected_steps,
            r.stats.rhs_evaluations,
            wall * 1e3
        );
        println!(
            "{:<14} {:>7} {:>8} {:>8} {:>9} {:>9} {:>12}",
            "kinks offered", "rtol", "steps", "rejected", "rhs", "best ms", "track (BL)"
        );
        for rtol in [1e-6, 1e-8, 1e-10] {
            let s = setup(model(medium, rtol, rtol * ratio));
            for (name, count) in [("none", 0), ("network", net_only), ("all", all)] {
                let runs = if rtol == 1e-6 { 3 } else { 1 };
                let mut best = f64::INFINITY;
                let mut out = None;
                for _ in 0..runs {
                    let (w, o) = solve(&s, count);
                    best = best.min(w);
                    out = Some(o);
                }
                let o = out.unwrap();
                println!(
                    "{:<14} {:>7.0e} {:>8} {:>8} {:>9} {:>9.1} {:>12.2e}",
                    name,
                    rtol,
                    o.stats.steps,
                    o.stats.rejected_steps,
                    o.stats.rhs_evaluations,
                    best * 1e3,
                    track_deviation(&s, &o, &r)
                );
            }
        }
        // Cost against accuracy with all kinks offered, for both native methods.
        println!(
            "{:<8} {:>7} {:>8} {:>8} {:>9} {:>9} {:>12}",
            "method", "rtol", "steps", "rejected", "rhs", "best ms", "track (BL)"
        );
        for method in [Method::Dop853, Method::Dopri5] {
            for rtol in [1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 1e-7] {
                let mut m = model(medium, rtol, rtol * ratio);
                m.solver.method = method;
                let s = setup(m);
                let mut best = f64::INFINITY;
                let mut out = None;
                for _ in 0..3 {
                    let (w, o) = solve(&s, all);
                    best = best.min(w);
                    out = Some(o);
                }
                let o = out.unwrap();
                println!(
                    "{:<8} {:>7.0e} {:>8} {:>8} {:>9} {:>9.1} {:>12.2e}",
                    method.name(),
                    rtol,
                    o.stats.steps,
                    o.stats.rejected_steps,
                    o.stats.rhs_evaluations,
                    best * 1e3,
                    track_deviation(&s, &o, &r)
                );
            }
        }
        // The network alone (the kinematic body) at the default tolerances, for comparison.
        let mut kin = model(medium, default.rtol, default.atol);
        kin.body.mechanics = Mechanics::Kinematic;
        let alone = undulate_core::simulate(&kin).unwrap().trajectory.stats;
        println!(
            "network alone, rtol {:e}: {} steps, {} rejected, {} rhs",
            default.rtol, alone.steps, alone.rejected_steps, alone.rhs_evaluations
        );
        // The Jacobian along the reference run, printed for an eigenvalue solver (one line per
        // matrix: `J <medium> <t> <dim> <offsets of the activations and the rod> <row-major
        // values>`), with the mean step of the default-tolerance solve with all kinks offered.
        let s = setup(model(medium, default.rtol, default.atol));
        let (_, o) = solve(&s, all);
        let span = s.model.simulation.t_end - s.model.simulation.t_start;
        println!(
            "mean step at rtol {:e} (all kinks): {:.4} time units",
            default.rtol,
            span / o.stats.steps as f64
        );
        let on = s.sys.body_offset();
        let oa = on + s.model.network.pairs;
        let dim = s.sys.dim();
        for k in 0..40 {
            let i = 1 + k * (r.grid.samples - 2) / 40;
            let t = r.grid.time(i);
            let j = jacobian(&s.sys, t, r.state(i));
            let values: Vec<String> = (0..dim)
                .flat_map(|a| (0..dim).map(move |b| (a, b)))
                .map(|(a, b)| format!("{:e}", j[(a, b)]))
                .collect();
            println!("J {medium} {t} {dim} {on} {oa} {}", values.join(" "));
        }
    }
}
