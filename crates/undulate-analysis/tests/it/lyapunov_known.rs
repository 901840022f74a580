//! Lyapunov estimators on systems with known answers.

use undulate_analysis::lyapunov::{
    BenettinOptions, Lorenz, RosensteinOptions, Variational, benettin, rosenstein,
};
use undulate_core::solver::{CrateIntegrator, Integrator, OdeRhs, SolverSettings, TimeGrid};

#[test]
fn lorenz_spectrum() {
    // Reference: lambda = (0.9056, 0, -14.5723), sum = -(sigma + 1 + beta) = -13.6667.
    let opts = BenettinOptions {
        exponents: 3,
        interval: 0.5,
        transient: 50.0,
        time: 2000.0,
        ..Default::default()
    };
    let s = benettin(
        &Lorenz::default(),
        &[1.0, 1.0, 20.0],
        &opts,
        &CrateIntegrator,
    )
    .unwrap();
    println!(
        "lorenz: {:?} +- {:?}, sum {}",
        s.exponents, s.std_error, s.sum
    );
    assert!((s.exponents[0] - 0.9056).abs() < 0.02, "{:?}", s.exponents);
    assert!(s.exponents[1].abs() < 0.01, "{:?}", s.exponents);
    assert!((s.exponents[2] + 14.5723).abs() < 0.03, "{:?}", s.exponents);
    assert!((s.sum + 13.6667).abs() < 2e-3, "{}", s.sum);
    // The standard error is honest: the estimate is within 4 of them of the reference.
    assert!(
        (s.exponents[0] - 0.9056).abs() < 4.0 * s.std_error[0] + 0.005,
        "{:?}",
        s.std_error
    );
    assert!(!s.running.is_empty());
}

/// A single oscillatory FitzHugh-Nagumo neuron (cubic, alpha below the Hopf point): a limit cycle.
struct Fhn {
    eps: f64,
    gamma: f64,
    alpha: f64,
}

impl Variational for Fhn {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) {
        dx[0] = x[0] - x[0].powi(3) / 3.0 - x[1];
        dx[1] = self.eps * (x[0] - self.gamma * x[1] + self.alpha);
    }
    fn jacobian_times(&self, _t: f64, x: &[f64], u: &[f64], out: &mut [f64]) {
        out[0] = (1.0 - x[0] * x[0]) * u[0] - u[1];
        out[1] = self.eps * (u[0] - self.gamma * u[1]);
    }
}

struct AsRhs<'a>(&'a Fhn);
impl OdeRhs for AsRhs<'_> {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.0.rhs(t, y, dy)
    }
}

#[test]
fn limit_cycle_has_zero_largest_exponent() {
    let fhn = Fhn {
        eps: 0.08,
        gamma: 0.8,
        alpha: 0.3,
    };
    let opts = BenettinOptions {
        exponents: 2,
        interval: 1.0,
        transient: 300.0,
        time: 3000.0,
        ..Default::default()
    };
    let s = benettin(&fhn, &[1.0, -0.5], &opts, &CrateIntegrator).unwrap();
    println!("limit cycle: {:?} +- {:?}", s.exponents, s.std_error);
    assert!(s.exponents[0].abs() < 2e-3, "{:?}", s.exponents);
    assert!(s.exponents[1] < -0.01, "{:?}", s.exponents);
    // The sum is the orbit average of the divergence, trace J = 1 - v^2 - eps gamma.
    let grid = TimeGrid::new(300.0, 3300.0, 300_001);
    let traj = CrateIntegrator
        .solve(
            &AsRhs(&fhn),
            &[1.0, -0.5],
            &TimeGrid::new(0.0, 300.0, 2),
            &SolverSettings::tight(),
        )
        .unwrap();
    let on = CrateIntegrator
        .solve(&AsRhs(&fhn), traj.state(1), &grid, &SolverSettings::tight())
        .unwrap();
    let mean_trace = (0..grid.samples)
        .map(|i| 1.0 - on.state(i)[0].powi(2) - 0.08 * 0.8)
        .sum::<f64>()
        / grid.samples as f64;
    assert!(
        (s.sum - mean_trace).abs() < 5e-3,
        "sum {} vs mean trace {mean_trace}",
        s.sum
    );
}

#[test]
fn rosenstein_on_lorenz_and_sine() {
    // Lorenz x sampled every 0.01 after a transient.
    let grid = TimeGrid::new(0.0, 60.0, 6001);
    struct L;
    impl OdeRhs for L {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
            Lorenz::default().rhs(t, y, dy)
        }
    }
    let s = CrateIntegrator
        .solve(&L, &[1.0, 1.0, 20.0], &grid, &SolverSettings::tight())
        .unwrap();
    let x: Vec<f64> = (1000..grid.samples).map(|i| s.state(i)[0]).collect();
    let opts = RosensteinOptions {
        emb_dim: Some(5),
        lag: Some(10),
        min_tsep: None,
        trajectory_len: 400,
        fit_offset: 0,
    };
    let r = rosenstein(&x, 0.01, &opts).unwrap();
    println!(
        "rosenstein lorenz: {} (min_tsep {})",
        r.lyapunov_max, r.min_tsep
    );
    assert!((r.lyapunov_max - 0.9056).abs() < 0.1, "{}", r.lyapunov_max);
    // A pure sine is periodic: no divergence.
    let sine: Vec<f64> = (0..3000).map(|i| (i as f64 * 0.05).sin()).collect();
    let r = rosenstein(
        &sine,
        0.05,
        &RosensteinOptions {
            emb_dim: Some(3),
            ..Default::default()
        },
    )
    .unwrap();
    println!("rosenstein sine: {} (lag {})", r.lyapunov_max, r.lag);
    assert!(r.lyapunov_max.abs() < 0.02, "{}", r.lyapunov_max);
}
