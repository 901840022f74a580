//! The closed loop without proprioception integrated as the network with its muscles and then
//! the rod downstream of them (`ClosedLoop::solve_downstream`, what `undulate_body::simulate`
//! runs for an elastic body with `proprioception.gain = 0`): the head track within 2.1e-4 body
//! lengths (the coupled solve's accuracy before the muscle kinks were offered) of a
//! tight-tolerance coupled reference, on agar and in water, for both native methods, with far
//! fewer evaluations of the rod than the coupled solve and (DOP853, landing on the drive's kinks)
//! few rejected steps; the same bits run to run; and the coupled path where the rod feeds back
//! (or `solver.path = "whole"` asks for it).

use crate::closed_loop_kinks::track_deviation;
use undulate_body::mechanics::ClosedLoop;
use undulate_core::model::{Mechanics, Method, SolverPath};
use undulate_core::network::Network;
use undulate_core::progress::Silent;
use undulate_core::solver::{
    BodyPath, Integrator, NativeIntegrator, OdeRhs, SolveError, SolverSettings,
};
use undulate_core::{Model, grid_of};

fn elastic(medium: f64, t_end: f64) -> Model {
    let mut m = Model::paper();
    m.body.mechanics = Mechanics::Elastic;
    m.environment.medium = medium;
    m.simulation.t_end = t_end;
    m.simulation.samples = (t_end * 10.0) as usize + 1;
    m
}

fn closed_loop(m: &Model) -> (ClosedLoop, Vec<f64>) {
    let net = Network::from_model(m).unwrap();
    let sys = ClosedLoop::new(m, &net).unwrap();
    let y0 = sys.initial_state(&net.initial_states(m));
    (sys, y0)
}

#[test]
fn the_rod_downstream_keeps_the_track_accuracy_on_agar_and_in_water() {
    for medium in [1.0, 0.0] {
        let m = elastic(medium, 2000.0);
        let (sys, y0) = closed_loop(&m);
        let grid = grid_of(&m);
        let reference = NativeIntegrator
            .solve(
                &sys,
                &y0,
                &grid,
                &SolverSettings {
                    rtol: 1e-11,
                    atol: 1e-14,
                    ..SolverSettings::tight()
                },
            )
            .unwrap();
        let default = SolverSettings::from(&m.solver);
        let coupled = NativeIntegrator.solve(&sys, &y0, &grid, &default).unwrap();
        for (method, rtol) in [(Method::Dop853, default.rtol), (Method::Dopri5, 1e-8)] {
            let settings = SolverSettings {
                method,
                rtol,
                atol: rtol * default.atol / default.rtol,
                ..default
            };
            let run = sys
                .solve_downstream(&y0, &grid, &settings, &Silent)
                .unwrap();
            let dev = track_deviation(&m, &run, &reference);
            let (s, rod) = (run.stats, run.stats.body.unwrap());
            eprintln!(
                "medium {medium}, {method:?} rtol {rtol:e}: track within {dev:.3e} body lengths; \
                 drive {} steps, {} rejected, {} rhs; rod {} steps, {} rejected, {} rhs \
                 (coupled at the default: {} rhs, track {:.3e})",
                s.steps,
                s.rejected_steps,
                s.rhs_evaluations,
                rod.steps,
                rod.rejected_steps,
                rod.rhs_evaluations,
                coupled.stats.rhs_evaluations,
                track_deviation(&m, &coupled, &reference),
            );
            assert_eq!(rod.path, BodyPath::Downstream);
            assert!(
                dev < 2.1e-4,
                "medium {medium}, {method:?}: track {dev:e} off"
            );
            // The rod's steps end on the drive's kinks (DOP853 lands on them), so few are
            // rejected (left to the controller, 87 % were).
            if method == Method::Dop853 {
                assert!(
                    (rod.rejected_steps as f64) < 0.15 * rod.steps as f64,
                    "medium {medium}: {rod:?}"
                );
            }
            // The point of the path: the rod is evaluated far less often than in one system.
            assert!(
                (rod.rhs_evaluations as f64) < 0.5 * coupled.stats.rhs_evaluations as f64,
                "medium {medium}, {method:?}: {rod:?}"
            );
        }
    }
}

#[test]
fn simulate_chooses_the_path_and_repeats_its_bits() {
    let m = elastic(1.0, 200.0);
    let a = undulate_body::simulate(&m).unwrap();
    let b = undulate_body::simulate(&m).unwrap();
    let stats = a.run.trajectory.stats;
    assert_eq!(stats.body.unwrap().path, BodyPath::Downstream);
    // Both solves are explicit: no Jacobian is evaluated, and the counts say so.
    assert_eq!(stats.jacobian_evaluations, 0);
    assert_eq!(stats.body.unwrap().jacobian_evaluations, 0);
    assert!(
        a.run.integrator.contains("rod downstream"),
        "{}",
        a.run.integrator
    );
    // The same model gives the same bits.
    let (ba, bb) = (a.body.as_ref().unwrap(), b.body.as_ref().unwrap());
    for i in 0..ba.times().len() {
        assert_eq!(ba.state(i), bb.state(i), "sample {i}");
    }
    let (ta, tb) = (&a.run.trajectory, &b.run.trajectory);
    for k in 0..ta.neurons() {
        assert_eq!(ta.v(k), tb.v(k), "neuron {k}");
        assert_eq!(ta.w(k), tb.w(k), "neuron {k}");
    }
    // It is the downstream solve's state, on the trajectory's grid.
    let (sys, y0) = closed_loop(&m);
    let direct = sys
        .solve_downstream(&y0, &grid_of(&m), &SolverSettings::from(&m.solver), &Silent)
        .unwrap();
    let o = sys.body_offset();
    for i in 0..ba.times().len() {
        assert_eq!(ba.state(i), &direct.state(i)[o..], "sample {i}");
    }

    // `solver.path = "whole"` integrates the closed loop as one system.
    let mut whole = m.clone();
    whole.solver.path = SolverPath::Whole;
    let w = undulate_body::simulate(&whole).unwrap();
    let body = w.run.trajectory.stats.body.unwrap();
    assert_eq!(body.path, BodyPath::Coupled);
    assert_eq!(body.rhs_evaluations, w.run.trajectory.stats.rhs_evaluations);
    // The two paths are the same model to the tolerance.
    let wb = w.body.as_ref().unwrap();
    let last = ba.times().len() - 1;
    let (p, q) = (ba.head(last), wb.head(last));
    let off = (p[0] - q[0]).hypot(p[1] - q[1]) / m.body.length;
    assert!(
        off < 1e-4,
        "downstream vs coupled head: {off:e} body lengths"
    );
}

/// The run built from the two passes' samples as they are (what `simulate` does) is the run
/// built from the closed loop's whole state assembled from them, bit for bit: the trajectory,
/// the body's state and curvatures, and its track (whose twists are the body's rates).
#[test]
fn the_run_of_the_two_passes_is_the_run_of_the_whole_state() {
    let m = elastic(0.0, 200.0);
    let net = Network::from_model(&m).unwrap();
    let (sys, y0) = closed_loop(&m);
    let parts = sys
        .solve_downstream_parts(&y0, &grid_of(&m), &SolverSettings::from(&m.solver), &Silent)
        .unwrap();
    let whole = parts.whole();
    assert_eq!(whole.dim, sys.dim());
    let (ra, ba) = sys.run_of_downstream(net.clone(), parts, "a".into());
    let (rb, bb) = sys.run_of(net, whole, "a".into());
    assert_eq!(ra.trajectory, rb.trajectory);
    let frames: Vec<usize> = (0..ba.times().len()).collect();
    for &i in &frames {
        assert_eq!(ba.state(i), bb.state(i), "sample {i}");
        assert_eq!(ba.curvatures(i), bb.curvatures(i), "sample {i}");
    }
    assert_eq!(ba.track(&frames).unwrap(), bb.track(&frames).unwrap());
}

#[test]
fn feedback_keeps_the_coupled_path() {
    let mut m = elastic(1.0, 100.0);
    m.proprioception.gain = 0.3;
    let run = undulate_body::simulate(&m).unwrap();
    let body = run.run.trajectory.stats.body.unwrap();
    assert_eq!(body.path, BodyPath::Coupled);
    assert_eq!(body.steps, run.run.trajectory.stats.steps);
    assert!(!run.run.integrator.contains("downstream"));
    // The downstream solve refuses a loop that feeds back.
    let (sys, y0) = closed_loop(&m);
    assert!(!sys.one_way());
    let err = sys
        .solve_downstream(&y0, &grid_of(&m), &SolverSettings::from(&m.solver), &Silent)
        .unwrap_err();
    assert!(matches!(err, SolveError::BadInput(_)), "{err:?}");
}

/// Records every progress report.
struct Reports(std::sync::Mutex<Vec<(f64, f64)>>);

impl undulate_core::progress::Progress for Reports {
    fn update(
        &self,
        _: undulate_core::progress::Phase,
        done: f64,
        total: f64,
    ) -> std::ops::ControlFlow<()> {
        self.0.lock().unwrap().push((done, total));
        std::ops::ControlFlow::Continue(())
    }
}

#[test]
fn the_two_passes_report_one_rising_progress() {
    let m = elastic(1.0, 300.0);
    let reports = Reports(Default::default());
    undulate_body::simulate_observed(&m, &reports).unwrap();
    let r = reports.0.into_inner().unwrap();
    assert!(r.len() > 10, "{r:?}");
    for w in r.windows(2) {
        assert!(w[1].0 >= w[0].0, "progress went back: {w:?}");
    }
    let total = m.simulation.t_end - m.simulation.t_start;
    assert!(
        r.iter()
            .all(|&(d, t)| t == total && (0.0..=total).contains(&d))
    );
    // Both passes report: the count passes the drive's share.
    assert!(r.last().unwrap().0 > 0.5 * total, "{r:?}");
}
