//! The analysis crate's integration tests: one binary (the crate graph is linked once), one module per
//! subject.

mod chaos_panel;
mod closed_loop_lyapunov;
mod dynamics_boundary;
mod eigenworms_synthetic;
mod fuzz_series;
mod lyapunov_defaults;
mod lyapunov_known;
mod online_metrics;
mod wave_model;
mod wave_sine;
