//! The closed loop's kinks (`undulate_body::mechanics::ClosedLoop` as a
//! `PiecewiseSmooth` system): the muscle drive's rectifiers are offered after the network's, a
//! mode reproduces the right-hand side wherever the rectifiers have its signs, and the default
//! solve on agar keeps its track within 2.1e-4 body lengths (the accuracy before the muscle kinks
//! were offered) of a tight-tolerance reference, with few rejected steps, for both native methods.

use undulate_body::mechanics::ClosedLoop;
use undulate_core::model::{Mechanics, Method};
use undulate_core::network::{Network, Side};
use undulate_core::solver::{
    Integrator, NativeIntegrator, OdeRhs, PiecewiseSmooth, Samples, SolverSettings,
};
use undulate_core::{Model, grid_of};

fn agar(t_end: f64) -> Model {
    let mut m = Model::paper();
    m.body.mechanics = Mechanics::Elastic;
    m.environment.medium = 1.0;
    m.simulation.t_end = t_end;
    m.simulation.samples = (t_end * 10.0) as usize + 1;
    m
}

#[test]
fn muscle_rectifiers_follow_the_network_kinks_and_modes_match_the_rhs() {
    for gain in [0.0, 0.3] {
        let mut m = agar(10.0);
        m.proprioception.gain = gain;
        let net = Network::from_model(&m).unwrap();
        let sys = ClosedLoop::new(&m, &net).unwrap();
        let pairs = net.pairs();
        assert_eq!(sys.muscle_kinks(), 2 * pairs);
        let nsw = sys.switching_count();
        let dim = sys.dim();
        // A state with potentials of both signs, activations and a bent body.
        let y: Vec<f64> = (0..dim)
            .map(|i| ((i * 37 % 17) as f64 - 8.0) * 0.13)
            .collect();
        let mut g = vec![f64::NAN; nsw];
        sys.switching(&y, &mut g);
        let muscles = &g[nsw - 2 * pairs..];
        for k in 0..pairs {
            let (v, d) = (
                net.find(k, Side::Ventral).unwrap(),
                net.find(k, Side::Dorsal).unwrap(),
            );
            assert_eq!(muscles[2 * k], y[v], "pair {k} ventral");
            assert_eq!(muscles[2 * k + 1], y[d], "pair {k} dorsal");
        }
        let (mut size, mut component) = (vec![f64::NAN; nsw], vec![usize::MAX; nsw]);
        sys.kink_sizes(&mut size, &mut component);
        for k in 0..2 * pairs {
            assert_eq!(size[nsw - 2 * pairs + k], 1.0 / m.muscles.sigma);
            assert_eq!(component[nsw - 2 * pairs + k], sys.body_offset() + k / 2);
        }
        // The mode of the state's own signs is the right-hand side there.
        let positive: Vec<bool> = g.iter().map(|&x| x > 0.0).collect();
        let mut coef = vec![f64::NAN; sys.mode_len()];
        sys.mode_coefficients(&positive, &mut coef);
        let (mut a, mut b) = (vec![0.0; dim], vec![0.0; dim]);
        sys.rhs(0.0, &y, &mut a);
        sys.rhs_mode(0.0, &y, &coef, &mut b);
        for (i, (x, z)) in a.iter().zip(&b).enumerate() {
            assert!(
                (x - z).abs() <= 1e-13 * x.abs().max(1.0),
                "gain {gain}, {}: rhs {x} vs mode {z}",
                sys.component_name(i)
            );
        }
        // Another mode differs where a rectifier is flipped: the mode is not the rhs itself.
        let mut flipped = positive.clone();
        let j = nsw - 2 * pairs;
        flipped[j] = !flipped[j];
        sys.mode_coefficients(&flipped, &mut coef);
        sys.rhs_mode(0.0, &y, &coef, &mut b);
        assert_ne!(a[sys.body_offset()], b[sys.body_offset()]);
    }
}

fn solve(m: &Model, settings: &SolverSettings) -> Samples {
    let net = Network::from_model(m).unwrap();
    let sys = ClosedLoop::new(m, &net).unwrap();
    let y0 = sys.initial_state(&net.initial_states(m));
    NativeIntegrator
        .solve(&sys, &y0, &grid_of(m), settings)
        .unwrap()
}

/// The largest distance between the head positions of two runs, in body lengths.
pub(crate) fn track_deviation(m: &Model, a: &Samples, b: &Samples) -> f64 {
    let x = 2 * Network::from_model(m).unwrap().neurons.len() + m.network.pairs;
    (0..a.grid.samples)
        .map(|i| {
            let (p, q) = (a.state(i), b.state(i));
            (p[x] - q[x]).hypot(p[x + 1] - q[x + 1])
        })
        .fold(0.0, f64::max)
        / m.body.length
}

#[test]
fn default_solve_on_agar_keeps_its_track_accuracy_with_few_rejections() {
    let m = agar(2000.0);
    let reference = solve(
        &m,
        &SolverSettings {
            rtol: 1e-11,
            atol: 1e-14,
            ..SolverSettings::tight()
        },
    );
    let default = SolverSettings::from(&m.solver);
    for (method, rtol) in [(Method::Dop853, default.rtol), (Method::Dopri5, 1e-8)] {
        let settings = SolverSettings {
            method,
            rtol,
            atol: rtol * default.atol / default.rtol,
            ..default
        };
        let run = solve(&m, &settings);
        let dev = track_deviation(&m, &run, &reference);
        let s = run.stats;
        println!(
            "{method:?} rtol {rtol:e}: track within {dev:.3e} body lengths, {} steps, {} rejected, {} rhs",
            s.steps, s.rejected_steps, s.rhs_evaluations
        );
        assert!(dev < 2.1e-4, "{method:?}: track {dev:e} body lengths off");
        // Left to the controller, the muscles' kinks rejected more than half the steps.
        assert!(
            (s.rejected_steps as f64) < 0.15 * s.steps as f64,
            "{method:?}: {s:?}"
        );
    }
}
