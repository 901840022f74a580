//! The one owner of "run this model": whatever its body, [`simulate`] runs a model and returns
//! a [`Simulated`], and every front end (the command line, the sweep, the fit, Python, the
//! server) calls it; none of them looks at `body.mechanics` itself.
//!
//! * A kinematic body (`body.mechanics = "kinematic"`, the paper's): the network alone is
//!   integrated; the posture is drawn from the muscles afterwards, and the locomotion from the
//!   postures ([`crate::locomotion`]). [`Simulated::body`] is `None`.
//! * An elastic body: the network, the muscles, the rod in its `[environment]` and the
//!   `[proprioception]` are one closed-loop system ([`crate::mechanics::ClosedLoop`]);
//!   [`Simulated::body`] holds the body's state on the same grid. Without proprioception the
//!   rod is integrated downstream of the network and its muscles, with steps of its own
//!   ([`ClosedLoop::solve_downstream`]; `run.json`'s `solver.body.path` says which ran).
//!
//! Either way [`Simulated::motion`] gives the body that moved: the 49-point skeletons of the
//! chosen samples and its track in the world frame, which is what the video, the WCON export and
//! the diffraction draw.
//!
//! ```
//! use undulate_core::Model;
//! let mut model = Model::paper();
//! model.simulation.t_end = 100.0;
//! model.simulation.samples = 1001;
//! let kinematic = undulate_body::simulate(&model).unwrap();
//! assert!(kinematic.body.is_none());
//! model.body.mechanics = undulate_core::model::Mechanics::Elastic;
//! let crawling = undulate_body::simulate(&model).unwrap();
//! let body = crawling.body.as_ref().unwrap();
//! assert_eq!(body.times().len(), 1001);
//! assert_eq!(crawling.run.trajectory.t, body.times());
//! ```

use crate::BodyError;
use crate::locomotion::Track;
use crate::mechanics::{ClosedLoop, MechanicalRun};
use crate::posture::Skeleton;
use undulate_core::model::{Backend, Mechanics, Method, Model, SolverPath};
use undulate_core::network::Network;
use undulate_core::progress::{Progress, Silent};
use undulate_core::solver::noise::{NoiseSettings, solve_noisy_observed};
use undulate_core::solver::{
    BodyPath, BodyStats, Integrator, NativeIntegrator, OdeRhs, Samples, SolveError, SolverSettings,
};
use undulate_core::system::NetworkSystem;
use undulate_core::{Run, SimulateError, Trajectory};

/// A finished run of any model.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// The network and its trajectory (for an elastic body: the closed loop's neurons).
    pub run: Run,
    /// The elastic body's state on the same grid; `None` for a kinematic body.
    pub body: Option<MechanicalRun>,
}

/// Additive noise on membrane potentials, integrated by the stochastic Heun scheme
/// ([`undulate_core::solver::noise`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Noise {
    /// `sigma` (0 is no noise: the model's own integrator runs).
    pub strength: f64,
    /// Largest step.
    pub dt: f64,
    /// Network indices of the noised neurons (every neuron when empty).
    pub neurons: Vec<usize>,
    /// The seed of the noise.
    pub seed: u64,
}

/// A run to make: a model, and optionally another network than the model's own (a lesioned one),
/// other initial states, or noise. [`simulate`] is `Simulation::of(model).run(&Silent)`.
#[derive(Debug, Clone)]
pub struct Simulation<'a> {
    model: &'a Model,
    network: Option<(Network, Vec<(f64, f64)>)>,
    noise: Option<Noise>,
}

impl<'a> Simulation<'a> {
    /// The model as it is.
    pub fn of(model: &'a Model) -> Self {
        Simulation {
            model,
            network: None,
            noise: None,
        }
    }

    /// Runs `network` (e.g. the model's, lesioned) from the neurons' `states` (`(v, w)` in
    /// network order) instead of the model's own network and initial states.
    pub fn network(mut self, network: Network, states: Vec<(f64, f64)>) -> Self {
        self.network = Some((network, states));
        self
    }

    /// Adds noise (none when its strength is 0).
    pub fn noise(mut self, noise: Noise) -> Self {
        self.noise = (noise.strength > 0.0).then_some(noise);
        self
    }

    /// Whether this run is the network alone without noise: what the sweep's ensemble integrator
    /// can take into its lanes.
    pub fn fits_lanes(&self) -> bool {
        fits_lanes(self.model, self.noise.as_ref().map_or(0.0, |n| n.strength))
    }

    /// Runs it, reporting the solve's progress to `progress` (which may stop it).
    pub fn run(self, progress: &dyn Progress) -> Result<Simulated, BodyError> {
        let model = self.model;
        // Every solve of the run is under the model's wall-time budget.
        let budget = undulate_core::progress::Cancel::for_model(model, progress);
        let progress: &dyn Progress = &budget;
        let (network, states) = match self.network {
            Some(given) => given,
            None => {
                let net = Network::from_model(model).map_err(SimulateError::Model)?;
                let states = net.initial_states(model);
                (net, states)
            }
        };
        let noise = self.noise.as_ref();
        match model.body.mechanics {
            Mechanics::Kinematic => {
                let sys = NetworkSystem::new(&network);
                let y0 = sys.pack(&states);
                // Block by block where `solver.path` calls for the cascade (noiseless runs).
                let cascade = noise
                    .is_none()
                    .then(|| undulate_core::solver::cascade::of_model(model, &network))
                    .flatten();
                let (samples, integrator) = match cascade {
                    Some(c) => {
                        let settings = SolverSettings::from(&model.solver);
                        let grid = undulate_core::grid_of(model);
                        let samples = c
                            .solve_observed(&y0, &grid, &settings, progress)
                            .map_err(|e| BodyError::Simulate(SimulateError::Solve(e)))?;
                        (samples, c.name())
                    }
                    None => integrate(model, &sys, &y0, noise, None, progress)?,
                };
                let trajectory = Trajectory::from_samples(&network, &samples);
                Ok(Simulated {
                    run: Run {
                        network,
                        trajectory,
                        integrator,
                    },
                    body: None,
                })
            }
            Mechanics::Elastic => {
                let sys = ClosedLoop::new(model, &network)?;
                let y0 = sys.initial_state(&states);
                // The noise goes on the potentials, the first `n` components of the closed
                // loop's state, as for the network alone.
                let potentials = network.neurons.len();
                let (run, body) = if noise.is_none() && downstream(model, &sys) {
                    // One-way coupling: the rod after the network and its muscles, with steps
                    // of its own (`mechanics::ClosedLoop::solve_downstream`).
                    let settings = SolverSettings::from(&model.solver);
                    let grid = undulate_core::grid_of(model);
                    let samples = sys
                        .solve_downstream_parts(&y0, &grid, &settings, progress)
                        .map_err(|e| BodyError::Simulate(SimulateError::Solve(e)))?;
                    let name = NativeIntegrator.name(&settings);
                    sys.run_of_downstream(
                        network,
                        samples,
                        name + " (elastic body, rod downstream)",
                    )
                } else {
                    let (mut samples, name) =
                        integrate(model, &sys, &y0, noise, Some(potentials), progress)?;
                    let s = samples.stats;
                    samples.stats.body = Some(BodyStats {
                        path: BodyPath::Coupled,
                        steps: s.steps,
                        rejected_steps: s.rejected_steps,
                        rhs_evaluations: s.rhs_evaluations,
                        jacobian_evaluations: s.jacobian_evaluations,
                        wall_s: s.wall_s,
                    });
                    sys.run_of(network, samples, name + " (elastic body)")
                };
                Ok(Simulated {
                    run,
                    body: Some(body),
                })
            }
        }
    }
}

/// Whether the closed loop `sys` of `model` (noiseless) is integrated as the network and its
/// muscles first, then the rod downstream ([`ClosedLoop::solve_downstream`]): where the coupling
/// runs one way (no proprioception), with the native methods (which keep the dense output the rod
/// reads), unless `solver.path = "whole"` asks for the closed loop as one system.
fn downstream(model: &Model, sys: &ClosedLoop) -> bool {
    let s = &model.solver;
    sys.one_way()
        && s.backend == Backend::Native
        && matches!(s.method, Method::Dop853 | Method::Dopri5)
        && s.path != SolverPath::Whole
}

/// Whether a run of `model` with noise of `noise_strength` is the network alone without noise:
/// what the sweep's ensemble integrator can take into its lanes ([`Simulation::fits_lanes`]).
pub fn fits_lanes(model: &Model, noise_strength: f64) -> bool {
    model.body.mechanics == Mechanics::Kinematic && !(noise_strength > 0.0)
}

/// Integrates `sys` from `y0` on the model's grid: with the stochastic scheme when there is
/// noise (on the first `potentials` components when given, else on the first half of the
/// state), else with the model's `[solver]`. Returns the samples and the integrator's name.
fn integrate(
    model: &Model,
    sys: &dyn OdeRhs,
    y0: &[f64],
    noise: Option<&Noise>,
    potentials: Option<usize>,
    progress: &dyn Progress,
) -> Result<(Samples, String), BodyError> {
    let grid = undulate_core::grid_of(model);
    let solved = match noise {
        Some(n) => {
            let mut neurons = n.neurons.clone();
            if neurons.is_empty()
                && let Some(p) = potentials
            {
                neurons = (0..p).collect();
            }
            let settings = NoiseSettings {
                strength: n.strength,
                dt: n.dt,
                neurons,
            };
            solve_noisy_observed(sys, y0, &grid, &settings, n.seed, progress)
                .map(|s| (s, "stochastic Heun".to_string()))
        }
        None => {
            let settings = SolverSettings::from(&model.solver);
            let integrator = undulate_core::integrator_of(model);
            integrator
                .solve_observed(sys, y0, &grid, &settings, progress)
                .map(|s| (s, integrator.name(&settings)))
        }
    };
    solved.map_err(|e: SolveError| BodyError::Simulate(SimulateError::Solve(e)))
}

/// Runs any model with its own network, initial states and `[solver]`: the network alone for a
/// kinematic body, the closed loop for an elastic one.
pub fn simulate(model: &Model) -> Result<Simulated, BodyError> {
    Simulation::of(model).run(&Silent)
}

/// [`simulate`], reporting the solve's progress to `progress`, which may stop it.
pub fn simulate_observed(model: &Model, progress: &dyn Progress) -> Result<Simulated, BodyError> {
    Simulation::of(model).run(progress)
}

impl Simulated {
    /// The sample times.
    pub fn times(&self) -> &[f64] {
        &self.run.trajectory.t
    }

    /// The body that moved, at the samples `frames`: the 49-point skeletons in the body frame
    /// (head at the origin, as [`crate::posture`] draws them) and the track that places each in
    /// the world ([`Track::place`]). For a kinematic body the postures come from the muscles and
    /// the track from resistive force theory in `model.environment`
    /// ([`crate::locomotion::of_run`]); for an elastic body both are the closed loop's own
    /// ([`MechanicalRun::skeletons`], [`MechanicalRun::track`]).
    pub fn motion(
        &self,
        model: &Model,
        frames: &[usize],
    ) -> Result<(Track, Vec<Skeleton>), BodyError> {
        match &self.body {
            Some(b) => Ok((b.track(frames)?, b.skeletons(frames)?)),
            None => {
                crate::locomotion::of_run(model, &self.run.network, &self.run.trajectory, frames)
            }
        }
    }

    /// The 49-point skeletons at `frames` in the body frame (head at the origin): the drawn
    /// posture of the muscles for a kinematic body, the elastic body's own (with its
    /// orientation in the world) for an elastic one. [`Simulated::motion`] adds the track.
    pub fn skeletons(&self, model: &Model, frames: &[usize]) -> Result<Vec<Skeleton>, BodyError> {
        match &self.body {
            Some(b) => b.skeletons(frames),
            None => crate::skeletons_of_run(model, &self.run.network, &self.run.trajectory, frames)
                .map(|(_, _, sk)| sk),
        }
    }

    /// The skeletons at `frames` in the world frame: [`Simulated::motion`]'s postures placed
    /// on its track.
    pub fn world_skeletons(
        &self,
        model: &Model,
        frames: &[usize],
    ) -> Result<Vec<Skeleton>, BodyError> {
        let (track, sk) = self.motion(model, frames)?;
        Ok(sk
            .into_iter()
            .enumerate()
            .map(|(f, s)| Skeleton {
                points: track.place(f, &s.points),
                ..s
            })
            .collect())
    }
}
