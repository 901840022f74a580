//! Lyapunov exponents of systems without a hand-written Jacobian, such as the closed loop of
//! neurons, muscles and elastic body (`body.mechanics = "elastic"`,
//! [`undulate_body::mechanics::ClosedLoop`]), whose rod couples every angle through a
//! state-dependent Cholesky solve. Two estimators, both run by [`benettin`]:
//!
//! * [`FiniteTangent`]: the variational equations `u' = J(x) u`, with `J(x) u` a central
//!   difference of the right-hand side along `u`, `(f(x + h u) - f(x - h u)) / 2h`, `h |u|` about
//!   `eps^(1/3)` times the state's size (the step that balances truncation against rounding).
//!   This is what `undulate analyze` reports for an elastic body.
//! * [`Separation`]: the two-trajectory method with renormalisation (Benettin et al. 1976): a
//!   second trajectory `x + d0 u` follows the first, the separation is measured and rescaled to
//!   `d0` every interval. Integrated as `u' = (f(x + d0 u) - f(x)) / d0`, which is exactly the
//!   second trajectory's motion written relative to the first; [`benettin`]'s renormalisation
//!   of `u` to unit length is the rescaling of the separation.
//!
//! The two agree where the exponent is well defined; `tests/it/closed_loop_lyapunov.rs` checks them
//! against each other on a small closed loop and against the Lorenz system's known exponent.
//!
//! [`benettin`]: crate::lyapunov::benettin

use crate::lyapunov::Variational;
use std::cell::RefCell;
use undulate_core::solver::OdeRhs;

/// Scratch for the two right-hand-side evaluations of a difference.
#[derive(Default)]
struct Scratch {
    xp: Vec<f64>,
    xm: Vec<f64>,
    fp: Vec<f64>,
    fm: Vec<f64>,
}

impl Scratch {
    fn fit(&mut self, d: usize) {
        for v in [&mut self.xp, &mut self.xm, &mut self.fp, &mut self.fm] {
            v.resize(d, 0.0);
        }
    }
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// A system's variational equations by central differences of its right-hand side (module doc).
pub struct FiniteTangent<S> {
    sys: S,
    scratch: RefCell<Scratch>,
}

impl<S: OdeRhs> FiniteTangent<S> {
    /// The tangent dynamics of `sys`.
    pub fn new(sys: S) -> Self {
        FiniteTangent {
            sys,
            scratch: RefCell::default(),
        }
    }

    /// The system.
    pub fn system(&self) -> &S {
        &self.sys
    }
}

impl<S: OdeRhs> Variational for FiniteTangent<S> {
    fn dim(&self) -> usize {
        self.sys.dim()
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.sys.rhs(t, x, dx)
    }
    fn jacobian_times(&self, t: f64, x: &[f64], u: &[f64], out: &mut [f64]) {
        let nu = norm(u);
        if nu == 0.0 || !nu.is_finite() {
            out.fill(if nu == 0.0 { 0.0 } else { f64::NAN });
            return;
        }
        // eps^(1/3): the central difference's truncation (h^2) against rounding (eps / h).
        let h = 6.0e-6 * norm(x).max(1.0) / nu;
        let mut s = self.scratch.borrow_mut();
        s.fit(x.len());
        let Scratch { xp, xm, fp, fm } = &mut *s;
        for i in 0..x.len() {
            xp[i] = x[i] + h * u[i];
            xm[i] = x[i] - h * u[i];
        }
        self.sys.rhs(t, xp, fp);
        self.sys.rhs(t, xm, fm);
        for i in 0..x.len() {
            out[i] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
}

/// A second trajectory at distance `d0` from the first (the two-trajectory method, module doc).
pub struct Separation<S> {
    sys: S,
    d0: f64,
    scratch: RefCell<Scratch>,
}

impl<S: OdeRhs> Separation<S> {
    /// The two-trajectory dynamics of `sys`, the trajectories `d0` apart after each
    /// renormalisation.
    pub fn new(sys: S, d0: f64) -> Self {
        Separation {
            sys,
            d0,
            scratch: RefCell::default(),
        }
    }
}

impl<S: OdeRhs> Variational for Separation<S> {
    fn dim(&self) -> usize {
        self.sys.dim()
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.sys.rhs(t, x, dx)
    }
    fn jacobian_times(&self, t: f64, x: &[f64], u: &[f64], out: &mut [f64]) {
        let mut s = self.scratch.borrow_mut();
        s.fit(x.len());
        let Scratch { xp, fp, fm, .. } = &mut *s;
        for i in 0..x.len() {
            xp[i] = x[i] + self.d0 * u[i];
        }
        self.sys.rhs(t, xp, fp);
        self.sys.rhs(t, x, fm);
        for i in 0..x.len() {
            out[i] = (fp[i] - fm[i]) / self.d0;
        }
    }
}

/// The leading Lyapunov spectrum of a run of `model` on `network` from `x0`, whatever its body,
/// and the method's name: Benettin on the network's own variational equations for a kinematic
/// body (`"benettin"`), on [`FiniteTangent`]'s of the whole closed loop for an elastic one
/// (`"benettin (closed loop, finite-difference tangents)"`). `x0` is the network's state
/// (`v` then `w`), or for an elastic body either that (the body then starts straight and at
/// rest, as [`undulate_body::mechanics::ClosedLoop::initial_state`] starts it) or the closed
/// loop's whole state.
pub fn model_spectrum(
    model: &undulate_core::Model,
    network: &undulate_core::Network,
    x0: &[f64],
    opts: &crate::lyapunov::BenettinOptions,
    progress: &dyn undulate_core::progress::Progress,
) -> Result<(crate::lyapunov::Spectrum, &'static str), crate::lyapunov::LyapunovError> {
    use crate::lyapunov::{LyapunovError, benettin_observed as benettin};
    // The estimate has the wall-time budget of one run of the model.
    let budget = undulate_core::progress::Cancel::for_model(model, progress);
    let progress: &dyn undulate_core::progress::Progress = &budget;
    use undulate_body::mechanics::ClosedLoop;
    use undulate_core::model::Mechanics;
    let integrator = undulate_core::integrator_of(model);
    match model.body.mechanics {
        Mechanics::Kinematic => {
            let sys = undulate_core::system::NetworkSystem::new(network);
            Ok((benettin(&sys, x0, opts, integrator, progress)?, "benettin"))
        }
        Mechanics::Elastic => {
            let sys =
                ClosedLoop::new(model, network).map_err(|e| LyapunovError::Input(e.to_string()))?;
            let mut y = x0.to_vec();
            if y.len() == 2 * network.neurons.len() {
                y.resize(sys.dim(), 0.0);
            }
            let tangent = FiniteTangent::new(sys);
            Ok((
                benettin(&tangent, &y, opts, integrator, progress)?,
                "benettin (closed loop, finite-difference tangents)",
            ))
        }
    }
}
