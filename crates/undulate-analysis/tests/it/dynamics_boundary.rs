//! Single-neuron dynamics: Hopf points, their type, and the boundary of sustained oscillation,
//! checked against direct simulation of the isolated neuron.

use undulate_analysis::dynamics::{ReturnMap, hopf_point, limit_cycles, report, stable_cycle};
use undulate_core::neuron::{ModelKind, NeuronParams};
use undulate_core::solver::{CrateIntegrator, Integrator, OdeRhs, SolverSettings, TimeGrid};

fn p(model: ModelKind, alpha: f64) -> NeuronParams {
    NeuronParams {
        model,
        epsilon: 0.08,
        gamma: 0.8,
        alpha,
        morris_lecar: None,
    }
}

struct One(NeuronParams);
impl OdeRhs for One {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (a, b) = self.0.rhs(y[0], y[1], 0.0);
        dy[0] = a;
        dy[1] = b;
    }
}

/// Peak-to-peak of v over [t1 - 400, t1], starting at `r` from the equilibrium on the ray.
fn late_amplitude(params: NeuronParams, r: f64, t1: f64) -> f64 {
    let map = ReturnMap::new(params, 0.0).unwrap();
    let grid = TimeGrid::new(0.0, t1, (t1 * 10.0) as usize + 1);
    let s = CrateIntegrator
        .solve(
            &One(params),
            &[map.v_eq + r, map.w_eq],
            &grid,
            &SolverSettings::tight(),
        )
        .unwrap();
    let late: Vec<f64> = (0..grid.samples)
        .filter(|&i| grid.time(i) >= t1 - 400.0)
        .map(|i| s.state(i)[0])
        .collect();
    late.iter().cloned().fold(f64::MIN, f64::max) - late.iter().cloned().fold(f64::MAX, f64::min)
}

#[test]
fn cubic_hopf_is_subcritical_and_oscillation_outlives_it() {
    let r = report(&p(ModelKind::Fhn, 0.47), 1e-5);
    println!("{}", serde_json::to_string(&r).unwrap());
    let h = r.hopf_alpha.unwrap();
    assert!((h - 0.434975).abs() < 1e-6, "{h}");
    assert_eq!(r.hopf_type.as_deref(), Some("subcritical"));
    assert!(r.first_lyapunov_coefficient.unwrap() > 0.0);
    let b = r.oscillation_boundary_alpha.unwrap();
    // Subcritical: the stable oscillation survives above the Hopf point, and the paper's body
    // alpha (0.47) is above the cubic's boundary, which is below 0.467.
    assert!(b > h && b < 0.4667, "{b}");
    // Just inside the bistable window there are two cycles, the inner one unstable.
    let mid = 0.5 * (h + b);
    let cycles = limit_cycles(&p(ModelKind::Fhn, mid), 3.5, 60);
    assert_eq!(cycles.len(), 2, "{cycles:?}");
    assert!(!cycles[0].stable && cycles[1].stable);
    // Direct simulation: started on the stable cycle just below the boundary, the neuron keeps
    // oscillating; just above it, it settles (however it starts on the ray).
    let below = p(ModelKind::Fhn, b - 5e-4);
    let rc = stable_cycle(&below, 1.0, 2000).unwrap();
    assert!(late_amplitude(below, rc, 4000.0) > 0.1);
    // The report's own verdict follows the boundary, inside the bistable window too.
    assert!(report(&p(ModelKind::Fhn, mid), 1e-3).oscillates);
    assert!(!report(&p(ModelKind::Fhn, 0.46), 1e-3).oscillates);
    let above = p(ModelKind::Fhn, b + 5e-4);
    for r0 in [0.05, 0.2, 0.5, 1.0, 2.0, 3.0] {
        assert!(late_amplitude(above, r0, 4000.0) < 1e-3, "r0 {r0}");
    }
}

#[test]
fn piecewise_linear_boundary_is_the_knee() {
    let r = report(&p(ModelKind::Keener, 0.47), 1e-6);
    println!("{}", serde_json::to_string(&r).unwrap());
    let knee = 1.0 - 2.0 * 0.8 / 3.0;
    assert_eq!(r.hopf_type.as_deref(), Some("nonsmooth"));
    assert!((r.hopf_alpha.unwrap() - knee).abs() < 1e-15);
    let b = r.oscillation_boundary_alpha.unwrap();
    assert!((b - knee).abs() < 2e-6, "{b} vs {knee}");
    // The cycle shrinks onto the knee as alpha rises to it (no bistability).
    let c1 = limit_cycles(&p(ModelKind::Keener, knee - 1e-2), 3.5, 60);
    let c2 = limit_cycles(&p(ModelKind::Keener, knee - 1e-3), 3.5, 60);
    assert!(
        c1.len() == 1 && c2.len() == 1 && c2[0].r < c1[0].r,
        "{c1:?} {c2:?}"
    );
    assert!(late_amplitude(p(ModelKind::Keener, knee + 1e-3), 2.0, 3000.0) < 1e-3);
    assert!(
        hopf_point(&p(ModelKind::Keener, 0.4))
            .unwrap()
            .first_lyapunov_coefficient
            .is_none()
    );
}
