//! The command line's integration tests: one binary (the crate graph is linked once), one module per
//! subject.
//! Helpers they share are in `support`, and in the workspace's `tests/support/`.

#[path = "../../../../tests/support/external.rs"]
mod external;
mod support;

mod analysis_cli;
mod analysis_nolds;
mod analysis_recording;
mod analysis_xpp;
mod body_diffraction;
mod body_render;
mod body_wcon;
mod chaos_nolds;
mod circuit_cli;
mod circuit_ngspice;
mod cli_hardening;
mod cli_simulate;
mod closed_loop_everywhere;
mod commit_signals;
mod fit_cli;
mod fit_folder;
mod flag_ranges;
mod gait_cli;
mod inputs_and_foreign_files;
mod locomotion_cli;
mod mechanics_cli;
mod model_guards;
mod model_ranges;
mod neuroml_engines;
mod repo_data;
mod serve_door;
mod sweep_cli;
