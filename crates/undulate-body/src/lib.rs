//! # undulate-body
//!
//! From membrane potentials to a moving worm, one stage per module:
//!
//! ```text
//! Trajectory --muscles::Muscles::from_trajectory--> Muscles (b_k(t) per pair)
//!     --posture::Body::posture--> Posture (nodes + spline) --Posture::skeleton--> Skeleton (49 points)
//!     --> wcon::Wcon (export)   --> diffraction::{Aperture, Diffractometer, Pattern}
//! ```
//!
//! * [`filter`]: `scipy.ndimage.gaussian_filter1d` (mode "reflect") in Rust.
//! * [`muscles`]: `b_k = G_sigma * (relu(v_Vk) - relu(v_Dk))`, sigma in model time units.
//! * [`posture`]: segment angles `theta_j = sum_{i<=j} kappa b_i`, nodes from the head at the
//!   origin, not-a-knot spline ([`spline`]), and the 49-point [`posture::Skeleton`] equally spaced
//!   in arc length, head first. **Other crates should consume skeletons through
//!   [`skeletons_of_run`] or [`posture::skeletons`]**: the conventions (units, orientation, which
//!   end is the head) are documented once, in [`posture`].
//! * [`locomotion`]: resistive force theory, the track of a posture sequence (open loop).
//! * [`mechanics`]: the elastic body in a resistive medium, integrated with the neurons (closed
//!   loop, `body.mechanics = "elastic"`), and proprioceptive feedback.
//! * [`simulate()`]: the one function that runs any model, kinematic or elastic ([`Simulated`]).
//! * [`wcon`]: the worm trackers' JSON format, writer and reader.
//! * [`diffraction`]: silhouettes and their Fraunhofer patterns (rustfft).
//!
//! ```
//! use undulate_core::{Model, simulate};
//! use undulate_body::{muscles::Muscles, posture::{Body, frame_indices, skeletons}};
//!
//! let mut model = Model::paper();
//! model.simulation.t_end = 300.0;
//! model.simulation.samples = 3001;
//! let run = simulate(&model).unwrap();
//! let muscles = Muscles::from_trajectory(&run.trajectory, &run.network, &model.muscles).unwrap();
//! assert_eq!(muscles.pairs(), 12);
//! let body = Body::new(&model.body, muscles.pairs()).unwrap();
//! let frames = frame_indices(&muscles.t, 200.0, 300.0, 10.0); // every 10 time units
//! let sk = skeletons(&muscles, &body, &frames).unwrap();
//! assert_eq!(sk.len(), 11);
//! assert_eq!(sk[0].points.len(), 49);
//! assert_eq!(sk[0].head(), [0.0, 0.0]);
//! ```

pub mod diffraction;
pub mod filter;
pub mod locomotion;
pub mod mechanics;
pub mod muscles;
pub mod posture;
pub mod simulate;
pub mod spline;
pub mod wcon;

pub use simulate::{Noise, Simulated, Simulation, simulate, simulate_observed};

use muscles::Muscles;
use posture::{Body, Skeleton};
use undulate_core::{Model, Network, Trajectory};

/// Why a body stage failed. `Display` is one line naming what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum BodyError {
    /// The network has no dorsal/ventral pairs to drive muscles.
    #[error(
        "the network has no dorsal/ventral pairs (neurons named like V0/D0, or with pair and side), so there are no muscles"
    )]
    NoPairs,
    /// The sample grid cannot carry the muscle filter.
    #[error("trajectory grid: {0}")]
    Grid(String),
    /// Series or arrays of inconsistent sizes.
    #[error("{0}")]
    Shape(String),
    /// A configuration value out of range.
    #[error("{key} = {value}: {reason}")]
    Config {
        /// The key.
        key: &'static str,
        /// The value.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A WCON document that breaks the format's rules.
    #[error("WCON: {0}")]
    Wcon(String),
    /// The closed-loop simulation (elastic body) failed.
    #[error(transparent)]
    Simulate(#[from] undulate_core::SimulateError),
}

/// The muscle drive, the body and the 49-point skeletons at `frames` (sample indices) of a run:
/// the whole chain in one call.
pub fn skeletons_of_run(
    model: &Model,
    net: &Network,
    traj: &Trajectory,
    frames: &[usize],
) -> Result<(Muscles, Body, Vec<Skeleton>), BodyError> {
    let muscles = Muscles::from_trajectory(traj, net, &model.muscles)?;
    let body = Body::new(&model.body, muscles.pairs())?;
    let sk = posture::skeletons(&muscles, &body, frames)?;
    Ok((muscles, body, sk))
}
