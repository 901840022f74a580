//! # undulate-analysis
//!
//! Measure the worm: turn the paper's claims into numbers.
//!
//! * [`wave`]: periods, 1:1 locking, phase lags, antiphase, wave direction and speed, wavelength,
//!   bending-amplitude profile, sinusoidality. **The sweep's entry point is
//!   [`wave::WaveMetrics::from_run`]** `(&Trajectory, &Network, &MuscleConfig, &WaveOptions) -> WaveMetrics`
//!   (the muscle filter is always the model's own `[muscles]`):
//!   cheap, never panics, `None` where a metric is undefined; its field names are the JSON contract
//!   of `undulate analyze --json`. `lyapunov_max` and `eigenworm_variance_4` are left `None` (they
//!   cost a variational solve and the postures); callers that want them fill them in.
//! * [`lyapunov`]: Benettin's spectrum on the variational equations (QR re-orthonormalisation,
//!   running estimate, batch-means standard error), Rosenstein's estimate for measured series
//!   (as `nolds.lyap_r`), validated on Lorenz, a limit cycle, the logistic map and nolds itself,
//!   and [`lyapunov::estimate_series`], right by default: parameters from the data
//!   ([`embedding`]), the fit in the scaling region ([`scaling`]), [`kantz`] beside it, a verdict.
//! * [`chaos`]: every marker of chaos of a series (largest exponent, correlation dimension,
//!   spectrum and Kaplan-Yorke dimension, surrogates, the 0-1 test, recurrence quantification)
//!   and one verdict, [`chaos::analyze`].
//! * [`recording`]: `analyze`'s metrics from a tracked worm's WCON skeletons.
//! * [`online`]: the same firings found in the integrator's own steps (the sweep's path: no
//!   sample grid for the crossings), fed to [`wave::WaveMetrics::from_firings_on`].
//! * [`dynamics`]: one neuron's equilibria, Hopf point and first Lyapunov coefficient, and the
//!   boundary of sustained oscillation from a return map, for the cubic and piecewise-linear `f`.
//! * [`eigenworms`]: projection of 49-point skeletons onto the embedded N2 eigenworm basis.
//! * [`compare`]: the model's numbers beside published ones for crawling and swimming worms.
//! * [`report`]: the whole analysis of one run (wave metrics, Lyapunov exponents, eigenworms, the
//!   comparison), the JSON of `undulate analyze --json`; the CLI and the Python package call it.
//! * [`series`]: measured series from CSV and WCON files (the input of `undulate lyapunov`).
//! * [`xpp`]: any network as an XPPAUT `.ode` file.
//!
//! The formulas, JSON fields and validation numbers are in `docs/analysis.md`.
//!
//! ```
//! use undulate_analysis::wave::{WaveMetrics, WaveOptions};
//! let mut model = undulate_core::Model::paper();
//! model.simulation.t_end = 600.0;
//! model.simulation.samples = 6001;
//! let run = undulate_core::simulate(&model).unwrap();
//! let m = WaveMetrics::from_run(&run.trajectory, &run.network, &model.muscles, &WaveOptions::default());
//! assert!((m.period.unwrap() - 37.685).abs() < 0.02);
//! assert!(m.pairs[0].locked);
//! ```

pub mod chaos;
pub mod closed_loop;
pub mod compare;
pub mod delay;
pub mod dynamics;
pub mod eigenworms;
pub mod embedding;
pub mod gait;
pub mod kantz;
pub mod lyapunov;
pub mod online;
pub mod recording;
pub mod report;
pub mod scaling;
pub mod series;
pub mod wave;
pub mod xpp;
