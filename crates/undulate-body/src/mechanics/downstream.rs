//! The closed loop without proprioception as two systems in turn: the network with its muscles,
//! then the rod downstream of them ([`ClosedLoop::solve_downstream`]).
//!
//! Without feedback (`proprioception.gain = 0`) the coupling runs one way: network -> muscle
//! activations -> rod. Integrated as one system, every step of the rod is as short as the
//! network's spikes make it (the closed loop's accepted steps are the network's), and every
//! step costs a dozen evaluations of the rod, whose right-hand side (a matrix assembly and a
//! Cholesky solve) is tens of times the network's. The rod's own rates are slow (at most
//! `E / eta`, the module doc of [`super`]) and it sees the spikes only through the muscles'
//! low-pass filter, so here it takes steps of its own:
//!
//! 1. the *drive*, the network and the `P` muscle activations (the closed loop's first
//!    `2n + P` components, with the network's kinks and the muscles' rectifiers offered to the
//!    integrator as in the coupled system), is integrated by the model's native method, which
//!    keeps the activations' dense output over the run
//!    ([`undulate_core::solver::record::StepRecord`]);
//! 2. the rod (`X`, `Y` and the angles) is integrated by the same method with its own steps and
//!    the same tolerances, reading the activations from that dense output.
//!
//! The activations stay with the network because their rates kink where a motor neuron's
//! potential crosses 0, kinks the drive's integrator lands on. What the rod reads is the
//! filtered drive, continuous with its first derivative, but its second derivative still jumps
//! there, and a rod step across such a time has a low-order error that the controller rejects
//! (87 % of the rod's steps, left to it): so the record watches the motor neurons' potentials
//! too, keeping only their sign changes ([`StepRecord::watching_signs`]), which are the drive's
//! kink times, and the rod offers them to its integrator as switching functions `clock - T` of a
//! clock it carries as one more state component (rate 1), which DOP853 ends its steps on as on
//! any kink. The two sets of samples ([`Downstream`]) are the closed loop's state on the grid, as
//! the coupled solve gives it (the clock left out), without being assembled into its rows
//! ([`ClosedLoop::run_of_downstream`] reads them as they are).

use super::ClosedLoop;
use crate::mechanics::{STACK, buffer};
use std::cell::Cell;
use std::ops::ControlFlow;
use std::time::Instant;
use undulate_core::progress::{Phase, Progress};
use undulate_core::solver::native::solve_recording;
use undulate_core::solver::record::StepRecord;
use undulate_core::solver::{
    BodyPath, BodyStats, Integrator, NativeIntegrator, OdeRhs, PiecewiseSmooth, Samples,
    SolveError, SolverSettings, TimeGrid,
};

/// The network and the muscle activations: the closed loop's first `2n + P` components, with
/// its kinks and modes.
struct Drive<'a>(&'a ClosedLoop);

impl Drive<'_> {
    fn width(&self) -> usize {
        self.0.body_offset() + self.0.pairs
    }
}

impl OdeRhs for Drive<'_> {
    fn dim(&self) -> usize {
        self.width()
    }

    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        let o = self.0.body_offset();
        self.0.net.rhs(t, &y[..o], &mut dy[..o]);
        self.0.activation_rates(y, None, dy);
    }

    fn component_name(&self, i: usize) -> String {
        self.0.component_name(i)
    }

    fn piecewise(&self) -> Option<&dyn PiecewiseSmooth> {
        Some(self)
    }
}

/// The closed loop's switching functions (they read only the network's potentials) and its
/// modes, without the rod.
impl PiecewiseSmooth for Drive<'_> {
    fn switching_count(&self) -> usize {
        self.0.switching_count()
    }

    fn switching(&self, y: &[f64], g: &mut [f64]) {
        self.0.switching(y, g)
    }

    fn mode_len(&self) -> usize {
        self.0.mode_len()
    }

    fn mode_coefficients(&self, positive: &[bool], coef: &mut [f64]) {
        self.0.mode_coefficients(positive, coef)
    }

    fn rhs_mode(&self, t: f64, y: &[f64], coef: &[f64], dy: &mut [f64]) {
        let o = self.0.body_offset();
        let (net, gates) = coef.split_at(self.0.net.mode_len());
        if net.is_empty() {
            self.0.net.rhs(t, &y[..o], &mut dy[..o]);
        } else {
            self.0.net.rhs_mode(t, &y[..o], net, &mut dy[..o]);
        }
        self.0.activation_rates(y, Some(gates), dy);
    }

    fn kink_sizes(&self, size: &mut [f64], component: &mut [usize]) {
        self.0.kink_sizes(size, component)
    }
}

/// The rod, driven by the activations' dense output: `X`, `Y` and the angles, then a clock
/// (the time itself, rate 1) whose switching functions `clock - T` end the rod's steps on the
/// times `T` where the drive kinks.
struct Rod<'a> {
    sys: &'a ClosedLoop,
    record: &'a StepRecord,
    /// Where a muscle's rectifier switches (the activations' rates kink), ascending.
    kinks: Vec<f64>,
    /// The drive's step the last evaluation read.
    cursor: Cell<usize>,
}

impl Rod<'_> {
    fn coordinates(&self) -> usize {
        2 + self.sys.rod.segments
    }
}

impl OdeRhs for Rod<'_> {
    fn dim(&self) -> usize {
        self.coordinates() + 1
    }

    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        let mut stack = [0.0; STACK];
        let mut heap = Vec::new();
        let a = buffer(&mut stack, &mut heap, self.sys.pairs);
        self.record.values(t, 0, a, &self.cursor);
        let m = self.coordinates();
        self.sys.rod_rates(a, &y[2..m], &mut dy[..m]);
        dy[m] = 1.0;
    }

    fn component_name(&self, i: usize) -> String {
        if i == self.coordinates() {
            return "clock".into();
        }
        self.sys
            .component_name(self.sys.body_offset() + self.sys.pairs + i)
    }

    fn piecewise(&self) -> Option<&dyn PiecewiseSmooth> {
        (!self.kinks.is_empty()).then_some(self as &dyn PiecewiseSmooth)
    }
}

/// The drive's kinks as switching functions of the clock, `g_j = clock - T_j`: affine in the
/// state, as the integrators' kink prediction needs, so that the rod's steps end on them.
impl PiecewiseSmooth for Rod<'_> {
    fn switching_count(&self) -> usize {
        self.kinks.len()
    }

    fn switching(&self, y: &[f64], g: &mut [f64]) {
        let clock = y[self.coordinates()];
        for (g, &t) in g.iter_mut().zip(&self.kinks) {
            *g = clock - t;
        }
    }
}

/// One of the two passes as its share of the whole solve's progress: its `done` of `total`
/// model time units is reported as `total * offset + share * done`, so that an observer sees one
/// count rising to `total` over both passes (the drive's third, then the rod's two thirds: about
/// how their work divides on the default model).
struct Pass<'a> {
    inner: &'a dyn Progress,
    offset: f64,
    share: f64,
}

/// The drive's share of the solve's progress ([`Pass`]).
const DRIVE_SHARE: f64 = 1.0 / 3.0;

impl Progress for Pass<'_> {
    fn update(&self, phase: Phase, done: f64, total: f64) -> ControlFlow<()> {
        self.inner
            .update(phase, total * self.offset + self.share * done, total)
    }

    fn stopped(&self, t: f64) -> SolveError {
        self.inner.stopped(t)
    }
}

/// The samples of [`ClosedLoop::solve_downstream_parts`], each pass's on the grid.
#[derive(Debug, Clone)]
pub struct Downstream {
    /// The drive's: the network and the muscle activations (the closed loop's first `2n + P`
    /// components), with the solve's counts: the drive's, the rod's in
    /// [`undulate_core::solver::SolveStats::body`], and the wall time of both.
    pub drive: Samples,
    /// The rod's: `X`, `Y` and the angles, then its clock.
    pub rod: Samples,
}

impl Downstream {
    /// The closed loop's whole state on the grid (the clock left out), with the drive's stats.
    pub fn whole(&self) -> Samples {
        let (drive, rod) = (&self.drive, &self.rod);
        let m = rod.dim - 1;
        let dim = drive.dim + m;
        let mut y = undulate_core::solver::output_buffer(dim * drive.grid.samples);
        for i in 0..drive.grid.samples {
            y.extend_from_slice(drive.state(i));
            y.extend_from_slice(&rod.state(i)[..m]);
        }
        Samples {
            grid: drive.grid,
            dim,
            y,
            stats: drive.stats,
        }
    }
}

impl ClosedLoop {
    /// Whether the coupling runs one way, network -> muscles -> rod (no proprioceptive
    /// feedback): what [`ClosedLoop::solve_downstream`] needs.
    pub fn one_way(&self) -> bool {
        self.feedback.is_none()
    }

    /// Integrates the closed loop from `y0` on `grid` as the drive (network and muscles) and
    /// then the rod downstream of it (module doc), both by the native method of `settings`.
    /// The samples are the closed loop's whole state ([`Downstream::whole`]); their counts are
    /// the drive's, with the rod's in [`undulate_core::solver::SolveStats::body`] and the wall
    /// time of both.
    ///
    /// An error for a closed loop with feedback ([`ClosedLoop::one_way`]), which only the
    /// coupled system integrates.
    pub fn solve_downstream(
        &self,
        y0: &[f64],
        grid: &TimeGrid,
        settings: &SolverSettings,
        progress: &dyn Progress,
    ) -> Result<Samples, SolveError> {
        self.solve_downstream_parts(y0, grid, settings, progress)
            .map(|parts| parts.whole())
    }

    /// [`ClosedLoop::solve_downstream`], with each pass's samples as it gave them: what
    /// [`ClosedLoop::run_of_downstream`] makes the finished run of.
    pub fn solve_downstream_parts(
        &self,
        y0: &[f64],
        grid: &TimeGrid,
        settings: &SolverSettings,
        progress: &dyn Progress,
    ) -> Result<Downstream, SolveError> {
        if !self.one_way() {
            return Err(SolveError::BadInput(
                "the rod feeds back into the network (proprioception.gain != 0): integrate the \
                 closed loop as one system"
                    .into(),
            ));
        }
        if y0.len() != self.dim() {
            return Err(SolveError::BadInput(format!(
                "initial state has {} components, the closed loop {}",
                y0.len(),
                self.dim()
            )));
        }
        let started = Instant::now();
        let drive = Drive(self);
        let width = drive.width();
        // The activations, and where the motor neurons' potentials change sign (where the
        // muscles' rectifiers switch).
        let muscles = self.rectified.len();
        let mut record =
            StepRecord::new(self.body_offset()..width).watching_signs(self.rectified.clone());
        let drive_pass = Pass {
            inner: progress,
            offset: 0.0,
            share: DRIVE_SHARE,
        };
        let upstream = solve_recording(
            &drive,
            &y0[..width],
            grid,
            settings,
            &drive_pass,
            &mut record,
        )?;
        let mut kinks: Vec<f64> = (0..muscles)
            .flat_map(|c| record.watched_sign_changes(c).iter().copied())
            .filter(|&t| t > grid.t_start && t < grid.t_end)
            .collect();
        kinks.sort_by(f64::total_cmp);
        kinks.dedup();
        let body = {
            let rod = Rod {
                sys: self,
                record: &record,
                kinks,
                cursor: Cell::new(0),
            };
            let mut rod0 = y0[width..].to_vec();
            rod0.push(grid.t_start);
            let rod_pass = Pass {
                inner: progress,
                offset: DRIVE_SHARE,
                share: 1.0 - DRIVE_SHARE,
            };
            NativeIntegrator.solve_observed(&rod, &rod0, grid, settings, &rod_pass)?
        };
        // Read no more: its memory is free again before the run is built from the samples.
        drop(record);
        let mut stats = upstream.stats;
        stats.body = Some(BodyStats {
            path: BodyPath::Downstream,
            steps: body.stats.steps,
            rejected_steps: body.stats.rejected_steps,
            rhs_evaluations: body.stats.rhs_evaluations,
            jacobian_evaluations: body.stats.jacobian_evaluations,
            wall_s: body.stats.wall_s,
        });
        stats.wall_s = started.elapsed().as_secs_f64();
        Ok(Downstream {
            drive: Samples { stats, ..upstream },
            rod: body,
        })
    }
}
