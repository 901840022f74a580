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
//! * [`runner`]: one invocation of a sweep, in this order:
//!   1. [`schedule`]: which runs of the shard, in which batches, and which batches an
//!      interrupted invocation already finished;
//!   2. the runner's pool of workers integrates the runs still to do (ensembles of eight, or one
//!      at a time);
//!   3. [`rows`]: each run becomes one row of the spec's [`rows::RowSchema`] (identity,
//!      outcome, the wave metrics of [`metrics`]);
//!   4. [`store`]: each finished batch is written atomically into `OUT.parts`, under the
//!      output's lock; when all are there they are joined into `OUT` and its sidecar.
//! * [`merge`]: the outputs of the shards of one sweep joined into one file.
//! * [`table`]: typed tables and the one [`table::RowSink`] through which every row is written
//!   (Parquet through Arrow's builders, or CSV); [`plot`]: figures of a results table.
//! * [`error`]: [`error::SweepError`], why a sweep or merge stopped.
//!
//! The dependencies run one way: `runner` uses `schedule`, `rows`, `store` and `merge`; `merge`
//! uses `store`; `store` uses `rows`, `schedule` and `table`; nothing uses `runner` but the
//! callers.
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

pub mod error;
pub mod lesion;
pub mod merge;
pub mod metrics;
pub mod plot;
pub mod rows;
pub mod runner;
pub mod schedule;
pub mod spec;
mod spec_file;
pub mod store;
pub mod table;

/// The ensemble integrator (eight runs in lanes), which lives with the other Runge-Kutta methods
/// in [`undulate_core::solver::ensemble`]; re-exported under the sweep's name.
pub use undulate_core::solver::ensemble;
/// The stochastic Heun integrator for noisy runs, in [`undulate_core::solver::noise`];
/// re-exported under the sweep's name.
pub use undulate_core::solver::noise;
