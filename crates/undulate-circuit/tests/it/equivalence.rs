//! The circuit (volts, seconds) and its mapped dimensionless model agree: `V(t) = s v(t / T)`,
//! `u(t) = m w(t / T)`, for a single neuron, a diode-coupled driven pair and an inhibitory pair.

use undulate_circuit::mapping::MappedSystem;
use undulate_circuit::network::{CircuitNetwork, StageKind};
use undulate_circuit::system::CircuitSystem;
use undulate_core::model::{CircuitConfig, CircuitScale, InhibitoryDiode};
use undulate_core::solver::{CrateIntegrator, Integrator, SolverSettings, TimeGrid};

fn check(net: &CircuitNetwork, periods: f64) {
    let sys = CircuitSystem::new(net);
    let mapped = MappedSystem::new(net);
    let map = *mapped.mapping();
    let mut y0 = sys.rest();
    y0[0] += 0.5;
    let t_end = periods * 5.75e-3 * net.components.r3 / 2.2e3;
    let samples = 2001;
    let mut set = SolverSettings::tight();
    // The jumps are steep: a timing error of the integrator shows as a large pointwise difference
    // there. At rtol 1e-10 the two solves differ by up to 1e-4, at 1e-12 by under 1e-6 (convergent,
    // hence numerical, not a modelling difference).
    set.rtol = 1e-12;
    set.atol = 1e-14;
    set.max_steps = 50_000_000;
    let a = CrateIntegrator
        .solve(&sys, &y0, &TimeGrid::new(0.0, t_end, samples), &set)
        .unwrap();
    let z0 = mapped.to_dimensionless(&y0);
    let b = CrateIntegrator
        .solve(
            &mapped,
            &z0,
            &TimeGrid::new(0.0, t_end / map.t, samples),
            &set,
        )
        .unwrap();
    let n = net.units.len();
    let mut worst: f64 = 0.0;
    let mut swing: f64 = 0.0;
    for i in 0..samples {
        let (ya, yb) = (a.state(i), b.state(i));
        for k in 0..n {
            worst = worst
                .max((ya[k] / map.s - yb[k]).abs())
                .max((ya[n + k] / map.m - yb[n + k]).abs());
            swing = swing.max(yb[k].abs());
        }
    }
    assert!(
        swing > 0.9,
        "the run must leave the rest state (max |v| = {swing})"
    );
    // Only integration error separates them: 1e-6 of the dimensionless swing (~2) is far below any
    // modelling difference (a wrong factor anywhere shows as O(1)).
    assert!(
        worst < 1e-6,
        "circuit and mapped model differ by {worst} (dimensionless)"
    );
}

#[test]
fn single_neuron_circuit_equals_mapped_model() {
    for vb in [0.0, 1.3, -3.2] {
        let mut net = CircuitNetwork::empty(&CircuitConfig::default());
        net.add_unit("N", vb);
        check(&net, 3.0);
    }
}

#[test]
fn driven_pair_with_diode_equals_mapped_model() {
    let cfg = CircuitConfig {
        scale: CircuitScale::Breadboard,
        ..Default::default()
    };
    let mut net = CircuitNetwork::empty(&cfg);
    net.add_unit("V0", 0.0);
    net.add_unit("V1", -3.2);
    net.add_stage(0, 1, StageKind::Excitatory, 1e6);
    check(&net, 3.0);
}

#[test]
fn inhibitory_pair_equals_mapped_model_both_diode_orientations() {
    for orientation in [InhibitoryDiode::OutOfDriven, InhibitoryDiode::IntoDriven] {
        let cfg = CircuitConfig {
            inhibitory_diode: orientation,
            ..Default::default()
        };
        let mut net = CircuitNetwork::empty(&cfg);
        net.add_unit("V0", 0.0);
        net.add_unit("D0", 0.0);
        net.add_stage(0, 1, StageKind::Inhibitory, 7.3e3);
        net.add_stage(1, 0, StageKind::Inhibitory, 7.3e3);
        check(&net, 3.0);
    }
}

#[test]
fn mapped_parameters_follow_the_formulas() {
    let cfg = CircuitConfig::default();
    let net = CircuitNetwork::empty(&cfg);
    let m = MappedSystem::new(&net);
    let p = m.mapping();
    let (c1, c2, r1, r3, r4) = (cfg.c1, cfg.c2, cfg.r1, cfg.r3, cfg.r4);
    let t = 2.0 / 3.0 * c1 * r3;
    assert!((p.t - t).abs() < 1e-18);
    assert!((p.gamma - 3.0 * r1 * r4 / (2.0 * r3 * (r4 - r1))).abs() < 1e-12);
    assert!((p.epsilon - t / (p.gamma * r4 * c2)).abs() < 1e-15);
    assert!((p.delta - 2.0 * r3 / (3.0 * r4)).abs() < 1e-12);
    assert!((p.d_for_r_c(1e6) - 2.0 * r3 / 3.0 / 1e6).abs() < 1e-15);
    // The breadboard (resistors x 100) has the same dimensionless parameters, 100 times the time scale.
    let mut bb = cfg.clone();
    bb.scale = CircuitScale::Breadboard;
    let q = *MappedSystem::new(&CircuitNetwork::empty(&bb)).mapping();
    assert!((q.t / p.t - 100.0).abs() < 1e-9);
    assert!(
        (q.epsilon - p.epsilon).abs() < 1e-15
            && (q.gamma - p.gamma).abs() < 1e-15
            && (q.delta - p.delta).abs() < 1e-15
    );
}
