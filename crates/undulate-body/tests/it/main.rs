//! The body crate's integration tests: one binary (the crate graph is linked once), one module per
//! subject.
//! Helpers they share are in `support`, and in the workspace's `tests/support/`.

#[path = "../../../../tests/support/external.rs"]
mod external;
mod support;

mod closed_loop_downstream;
mod closed_loop_kinks;
mod diffraction_aperture;
mod fuzz_wcon;
mod locomotion_cpg;
mod mechanics;
mod mechanics_proprioception;
mod muscle_reference;
mod posture_invariants;
mod spline_scipy;
mod wcon_conformance;
mod wcon_schema;
