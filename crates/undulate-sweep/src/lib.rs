//! # undulate-sweep
//!
//! Sweeps, lesions and ensembles: many runs of one model, cheap, safe and parallel
//! (`undulate sweep`, documented in `docs/sweep.md`).
//!
//! * [`spec`]: the sweep specification (grids, lists, random and Latin-hypercube samples, lesion
//!   variants, noise replicates); every run is computed from its index alone.
//! * [`lesion`]: edits of a network before it is compiled (remove or scale couplings, cut the
//!   chain below a pair, silence neurons, change a pair's `alpha`).
//! * [`noise`]: additive current noise, stochastic Heun, reproducible from a seed.
//! * [`ensemble`]: the structure-of-arrays DOPRI5 that integrates eight runs per vector operation.
//! * [`runner`]: rayon over cores, atomic batches, resume, shards, merge.
//! * [`table`], [`metrics`], [`plot`]: Parquet/CSV rows, flattened wave metrics, figures.
//!
//! ```
//! use undulate_sweep::{runner, spec::Spec, table::Cell};
//! let spec = Spec::parse(
//!     "set = [\"simulation.t_end=600\"]\n[parameters]\n\"coupling.gap\" = [0.03, 0.08]\n",
//!     "example.toml",
//!     None,
//! )
//! .unwrap();
//! assert_eq!(spec.total_runs(), 2);
//! let rows = runner::compute_rows(&spec, &[0, 1]);
//! let period = |r: &[(String, Cell)]| r.iter().find(|c| c.0 == "period").unwrap().1.as_f64().unwrap();
//! let p = period(&rows[1]);
//! assert!((p - 37.69).abs() < 0.05, "{p}"); // the head oscillator's period
//! ```

pub mod lesion;
pub mod metrics;
pub mod plot;
pub mod runner;
pub mod spec;
pub mod table;

/// The ensemble integrator (eight runs in lanes), which lives with the other Runge-Kutta methods
/// in [`undulate_core::solver::ensemble`]; re-exported under the sweep's name.
pub use undulate_core::solver::ensemble;
/// The stochastic Heun integrator for noisy runs, in [`undulate_core::solver::noise`];
/// re-exported under the sweep's name.
pub use undulate_core::solver::noise;
