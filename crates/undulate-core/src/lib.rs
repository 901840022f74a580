//! # undulate-core
//!
//! The core of undulate: the minimal reaction-diffusion CPG model of *C. elegans* undulation
//! (Singhvi, Hastings, Magnes, Zhang). A head oscillator of two mutually inhibiting
//! FitzHugh-Nagumo neurons drives a descending chain of dorsal/ventral excitable pairs through
//! rectified diffusive ("gap junction") coupling.
//!
//! The data flow, one module per stage:
//!
//! ```text
//! model file / default --(--set)--> model::Model --> network::Network --> system::NetworkSystem
//!     --(solver::Integrator on a solver::TimeGrid)--> solver::Samples --> Trajectory
//! ```
//!
//! ```
//! use undulate_core::{model::Model, simulate};
//! let mut model = Model::paper();
//! model.simulation.t_end = 200.0;
//! model.simulation.samples = 2001;
//! let run = simulate(&model).unwrap();
//! let v0 = run.trajectory.v(run.network.index_of("V0").unwrap());
//! assert_eq!(v0.len(), 2001);
//! assert!(v0.iter().cloned().fold(f64::MIN, f64::max) > 1.5); // the head neuron fires
//! ```

pub mod config;
pub mod coupling;
pub mod fingerprint;
pub mod foreign;
pub mod input;
pub mod isa;
pub mod model;
pub mod network;
pub mod neuron;
pub mod ode;
pub mod output;
pub mod progress;
pub mod range;
pub mod simd;
pub mod solver;
pub mod suggest;
pub mod system;
pub mod trajectory;

pub use model::Model;
pub use network::Network;
pub use trajectory::Trajectory;

use solver::{CrateIntegrator, Integrator, NativeIntegrator, SolveError, SolverSettings, TimeGrid};
use system::NetworkSystem;

/// undulate's version, recorded in every output.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// A finished simulation.
#[derive(Debug, Clone)]
pub struct Run {
    /// The network that was solved.
    pub network: Network,
    /// Its trajectory.
    pub trajectory: Trajectory,
    /// The integrator, as recorded in outputs.
    pub integrator: String,
}

/// Why a simulation failed.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    /// The model is inconsistent.
    #[error(transparent)]
    Model(model::Violation),
    /// The solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

/// `Ok` when the model is the network alone (a kinematic body), which is what every integrator
/// of this crate and the sweep's ensemble solve; an elastic body's closed loop is
/// `undulate_body::mechanics`'s.
pub fn network_only(model: &Model) -> Result<(), SimulateError> {
    if model.body.mechanics == model::Mechanics::Elastic {
        return Err(SimulateError::Model(model::Violation {
            key: "body.mechanics".into(),
            value: "\"elastic\"".into(),
            reason: "this integrates the network alone; the elastic body's closed loop runs in \
                     `undulate simulate`, `analyze` and `render` (docs/mechanics.md)"
                .into(),
        }));
    }
    Ok(())
}

/// The uniform grid of a model's `[simulation]`.
pub fn grid_of(model: &Model) -> TimeGrid {
    TimeGrid::new(
        model.simulation.t_start,
        model.simulation.t_end,
        model.simulation.samples,
    )
}

/// The integrator a model's `[solver] backend` names.
pub fn integrator_of(model: &Model) -> &'static dyn Integrator {
    match model.solver.backend {
        model::Backend::Native => &NativeIntegrator,
        model::Backend::Crate => &CrateIntegrator,
    }
}

/// Simulates a model with the integrator its `[solver]` names, block by block where its
/// `solver.path` calls for the cascade ([`solver::cascade::of_model`]).
pub fn simulate(model: &Model) -> Result<Run, SimulateError> {
    network_only(model)?;
    let network = Network::from_model(model).map_err(SimulateError::Model)?;
    let Some(cascade) = solver::cascade::of_model(model, &network) else {
        return simulate_with(model, integrator_of(model));
    };
    let y0 = NetworkSystem::new(&network).pack(&network.initial_states(model));
    let settings = SolverSettings::from(&model.solver);
    let budget = progress::Cancel::for_model(model, &progress::Silent);
    let samples = cascade.solve_observed(&y0, &grid_of(model), &settings, &budget)?;
    let trajectory = Trajectory::from_samples(&network, &samples);
    Ok(Run {
        network,
        trajectory,
        integrator: cascade.name(),
    })
}

/// Simulates a model with a given integrator (to compare integrators on the same model).
///
/// This integrates the network alone: a model whose body is elastic (`body.mechanics =
/// "elastic"`, a closed loop of neurons and body) is refused here, naming the key, rather than
/// run without its body; `undulate_body::simulate`, the one function that runs any model, runs it.
pub fn simulate_with(model: &Model, integrator: &dyn Integrator) -> Result<Run, SimulateError> {
    simulate_with_observed(model, integrator, &progress::Silent)
}

/// [`simulate`], reporting the solve's progress to `progress`, which may stop it.
pub fn simulate_observed(
    model: &Model,
    progress: &dyn progress::Progress,
) -> Result<Run, SimulateError> {
    simulate_with_observed(model, integrator_of(model), progress)
}

/// [`simulate_with`], reporting the solve's progress to `progress`, which may stop it.
pub fn simulate_with_observed(
    model: &Model,
    integrator: &dyn Integrator,
    progress: &dyn progress::Progress,
) -> Result<Run, SimulateError> {
    network_only(model)?;
    let network = Network::from_model(model).map_err(SimulateError::Model)?;
    let system = NetworkSystem::new(&network);
    let y0 = system.pack(&network.initial_states(model));
    let settings = SolverSettings::from(&model.solver);
    let budget = progress::Cancel::for_model(model, progress);
    let samples = integrator.solve_observed(&system, &y0, &grid_of(model), &settings, &budget)?;
    let trajectory = Trajectory::from_samples(&network, &samples);
    Ok(Run {
        network,
        trajectory,
        integrator: integrator.name(&settings),
    })
}
