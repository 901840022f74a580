//! Additive current noise: the network's equations with `sigma dW` on membrane potentials.
//!
//! ```text
//! dv_i = (f(v_i) - w_i + I_syn + I_ext) dt + sigma dW_i      (noised neurons)
//! dw_i = epsilon (v_i - gamma w_i + alpha) dt
//! ```
//!
//! **Scheme**: the stochastic Heun method (predictor-corrector, the additive-noise case of
//! Platen's order-1.0 schemes): with `dW ~ N(0, h)` per noised component and step,
//!
//! ```text
//! y~    = y + h f(y) + sigma dW
//! y_new = y + h/2 (f(y) + f(y~)) + sigma dW
//! ```
//!
//! For additive noise it converges with strong order 1 and weak order 2. The step is fixed:
//! the output spacing divided into the fewest equal steps no longer than `dt`, so every grid time
//! is hit exactly. Normal numbers come from ChaCha8 seeded with the run's seed (Box-Muller), drawn
//! in a fixed order (step by step, component by component), so a run is reproduced bit for bit
//! from its seed alone.
//!
//! ```
//! use undulate_core::{model::Model, network::Network, system::NetworkSystem};
//! use undulate_core::solver::noise::{solve_noisy, NoiseSettings};
//! let mut model = Model::paper();
//! model.simulation.t_end = 50.0;
//! model.simulation.samples = 51;
//! let net = Network::from_model(&model).unwrap();
//! let sys = NetworkSystem::new(&net);
//! let y0 = sys.pack(&net.initial_states(&model));
//! let noise = NoiseSettings { strength: 0.05, dt: 0.01, neurons: vec![] };
//! let a = solve_noisy(&sys, &y0, &undulate_core::grid_of(&model), &noise, 7).unwrap();
//! let b = solve_noisy(&sys, &y0, &undulate_core::grid_of(&model), &noise, 7).unwrap();
//! assert_eq!(a.y, b.y);
//! ```

use crate::solver::{OdeRhs, Samples, SolveError, SolveStats, TimeGrid};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use std::time::Instant;

/// What noise a run gets.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSettings {
    /// `sigma`.
    pub strength: f64,
    /// Largest step.
    pub dt: f64,
    /// Indices of noised neurons (all when empty).
    pub neurons: Vec<usize>,
}

/// Standard normal numbers from ChaCha8 by the Box-Muller transform.
pub struct Normal {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Normal {
    /// A stream seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Normal {
            rng: ChaCha8Rng::seed_from_u64(seed),
            spare: None,
        }
    }
    /// The next N(0, 1) number.
    pub fn sample(&mut self) -> f64 {
        if let Some(x) = self.spare.take() {
            return x;
        }
        // u1 in (0, 1], u2 in [0, 1).
        let u1 = ((self.rng.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64);
        let u2 = (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// Integrates `rhs` (a network in the split layout: the first half of the state are membrane
/// potentials) with additive noise on the chosen potentials, sampled on `grid`. A system with
/// more than the network's state (the closed loop of neurons, muscles and body) names its noised
/// components in `noise.neurons`: with none named, the first half of the state is noised.
pub fn solve_noisy(
    rhs: &dyn OdeRhs,
    y0: &[f64],
    grid: &TimeGrid,
    noise: &NoiseSettings,
    seed: u64,
) -> Result<Samples, SolveError> {
    solve_noisy_observed(rhs, y0, grid, noise, seed, &crate::progress::Silent)
}

/// [`solve_noisy`], reporting the model time reached to `progress` (every 64 steps), which may
/// stop the solve. The observer only reads: the samples are the same bits.
pub fn solve_noisy_observed(
    rhs: &dyn OdeRhs,
    y0: &[f64],
    grid: &TimeGrid,
    noise: &NoiseSettings,
    seed: u64,
    progress: &dyn crate::progress::Progress,
) -> Result<Samples, SolveError> {
    let start = Instant::now();
    let dim = rhs.dim();
    if y0.len() != dim || (noise.neurons.is_empty() && !dim.is_multiple_of(2)) {
        return Err(SolveError::BadInput(format!(
            "initial state has {} components, the system {dim}",
            y0.len()
        )));
    }
    if !(noise.dt > 0.0) || grid.samples < 2 || !(grid.t_end > grid.t_start) {
        return Err(SolveError::BadInput(format!(
            "bad noise step {} or grid {grid:?}",
            noise.dt
        )));
    }
    let n = dim / 2;
    let noised: Vec<usize> = if noise.neurons.is_empty() {
        (0..n).collect()
    } else {
        noise.neurons.clone()
    };
    let spacing = (grid.t_end - grid.t_start) / (grid.samples - 1) as f64;
    let sub = (spacing / noise.dt).ceil().max(1.0) as usize;
    let mut normal = Normal::new(seed);
    let mut out = Vec::with_capacity(dim * grid.samples);
    out.extend_from_slice(y0);
    let (mut y, mut f0, mut f1, mut yp) =
        (y0.to_vec(), vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
    let mut dw = vec![0.0; noised.len()];
    let mut stats = SolveStats::default();
    for s in 1..grid.samples {
        let (ta, tb) = (grid.time(s - 1), grid.time(s));
        let h = (tb - ta) / sub as f64;
        let sq = h.sqrt() * noise.strength;
        for j in 0..sub {
            let t = ta + j as f64 * h;
            rhs.rhs(t, &y, &mut f0);
            for x in dw.iter_mut() {
                *x = sq * normal.sample();
            }
            for i in 0..dim {
                yp[i] = y[i] + h * f0[i];
            }
            for (k, &i) in noised.iter().enumerate() {
                yp[i] += dw[k];
            }
            rhs.rhs(t + h, &yp, &mut f1);
            for i in 0..dim {
                y[i] += 0.5 * h * (f0[i] + f1[i]);
            }
            for (k, &i) in noised.iter().enumerate() {
                y[i] += dw[k];
            }
            stats.steps += 1;
            stats.rhs_evaluations += 2;
            super::report(progress, stats.steps, t + h, grid)?;
        }
        if let Some(i) = y.iter().position(|x| !x.is_finite()) {
            return Err(SolveError::NonFinite {
                t: tb,
                component: rhs.component_name(i),
            });
        }
        out.extend_from_slice(&y);
    }
    stats.wall_s = start.elapsed().as_secs_f64();
    Ok(Samples {
        grid: *grid,
        dim,
        y: out,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ornstein-Uhlenbeck in the network's layout (v, w) with dv = -v dt + sigma dW, dw = 0: the
    /// stationary variance is sigma^2 / 2, a known answer for the scheme.
    struct Ou;
    impl OdeRhs for Ou {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -y[0];
            dy[1] = 0.0;
        }
    }

    #[test]
    fn ornstein_uhlenbeck_has_the_known_variance() {
        let grid = TimeGrid::new(0.0, 4000.0, 40001);
        let noise = NoiseSettings {
            strength: 0.3,
            dt: 0.01,
            neurons: vec![],
        };
        let s = solve_noisy(&Ou, &[0.0, 0.0], &grid, &noise, 1).unwrap();
        let v: Vec<f64> = (1000..grid.samples).map(|i| s.state(i)[0]).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
        // sigma^2/2 = 0.045; samples 0.1 apart over ~3900 time units: ~2000 independent pieces, so
        // the standard error of the variance is about 0.045 * sqrt(2/2000) = 0.0014.
        assert!((var - 0.045).abs() < 0.006, "variance {var}");
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert_eq!(s.state(grid.samples - 1)[1], 0.0); // the unnoised component stays put
    }

    #[test]
    fn reproducible_from_the_seed_alone_and_different_across_seeds() {
        let grid = TimeGrid::new(0.0, 10.0, 11);
        let noise = NoiseSettings {
            strength: 0.3,
            dt: 0.01,
            neurons: vec![],
        };
        let a = solve_noisy(&Ou, &[0.0, 0.0], &grid, &noise, 5).unwrap();
        let b = solve_noisy(&Ou, &[0.0, 0.0], &grid, &noise, 5).unwrap();
        let c = solve_noisy(&Ou, &[0.0, 0.0], &grid, &noise, 6).unwrap();
        assert_eq!(a.y, b.y);
        assert_ne!(a.y, c.y);
    }

    #[test]
    fn a_watched_noisy_solve_is_the_same_bits_and_stops_at_its_budget() {
        use crate::progress::{Cancel, Silent};
        let grid = TimeGrid::new(0.0, 10.0, 11);
        let noise = NoiseSettings {
            strength: 0.3,
            dt: 0.01,
            neurons: vec![],
        };
        let plain = solve_noisy(&Ou, &[0.0, 0.0], &grid, &noise, 5).unwrap();
        let watch = Cancel::new(&Silent);
        let watched = solve_noisy_observed(&Ou, &[0.0, 0.0], &grid, &noise, 5, &watch).unwrap();
        assert_eq!(plain.y, watched.y);
        let spent = Cancel::new(&Silent)
            .with_named_budget(std::time::Duration::ZERO, "solver.max_wall_seconds");
        let e = solve_noisy_observed(&Ou, &[0.0, 0.0], &grid, &noise, 5, &spent).unwrap_err();
        assert!(matches!(e, SolveError::WallTime { .. }), "{e}");
    }

    #[test]
    fn normals_have_unit_variance() {
        let mut g = Normal::new(3);
        let xs: Vec<f64> = (0..200_000).map(|_| g.sample()).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.01,
            "{mean} {var}"
        );
    }
}
