//! The network integrated block by block along its dependency graph (`solver.path =
//! "cascade"`).
//!
//! [`crate::network::Network::compile`] finds the condensation of the coupling graph: its
//! strongly connected components (*blocks*) in a topological order. Integrated as one system,
//! every step of the whole network is as short as the fastest event anywhere in it; integrated
//! block by block, each block takes its own steps, short only around its own spikes and kinks,
//! and reads its upstream blocks through their dense output.
//!
//! Each block is integrated by the native DOPRI5 (`super::dopri5`: the same stages, controller
//! and modes, kinks landed on) as a [`crate::system::NetworkSystem`] of its own neurons plus a
//! copy of each upstream neuron that couples into it (an *input*). An input's membrane potential
//! is a state of the block whose rate is the derivative of the upstream block's dense output
//! (Hairer's 4th-order interpolant, [`super::dopri5_tableau::dense_rates`]); its gate is held
//! constant (no coupling reads it). Integrating the input rather than reading its value keeps
//! every switching function affine in the block's state, which the modes and the kink
//! prediction need (a rectifier between an input and a block neuron switches where their
//! potentials cross), and puts the input's error under the block's own error control.
//!
//! The result is the same model to the tolerance, not the same bits as the whole-system path
//! (`tests/it/cascade.rs` compares both with the SciPy reference). Every instruction-set path gives
//! the same bits, as the whole-system path does.
//!
//! A network of one block keeps the whole-system path.

use super::record::StepRecord;
use super::{
    OdeRhs, PiecewiseSmooth, Samples, SolveError, SolvePath, SolveStats, SolverSettings, TimeGrid,
};
use crate::isa::Isa;
use crate::model::Method;
use crate::network::{Edge, Network, Neuron};
use crate::simd::Simd;
use crate::system::NetworkSystem;
use std::cell::Cell;
use std::time::Instant;

/// One block: its own neurons, its inputs, and the system of both.
#[derive(Debug, Clone)]
struct Block {
    /// The block's neurons (network indices, ascending); the system's first neurons.
    own: Vec<usize>,
    /// The upstream neurons coupled into the block (network indices, ascending); the system's
    /// neurons after `own`.
    inputs: Vec<usize>,
    /// Per input: the upstream block that owns it and its place among that block's neurons.
    sources: Vec<(usize, usize)>,
    /// Whether a later block reads this one.
    read: bool,
    sys: NetworkSystem,
}

/// A network split into its blocks, ready to be integrated block by block.
///
/// ```
/// use undulate_core::{model::Model, network::Network, solver::cascade::Cascade};
/// let net = Network::from_model(&Model::paper()).unwrap();
/// // The head pair, then each of the 22 body neurons (body inhibition is 0 in the paper).
/// assert_eq!(Cascade::new(&net).blocks(), 23);
/// ```
#[derive(Debug, Clone)]
pub struct Cascade {
    neurons: usize,
    blocks: Vec<Block>,
    /// Each neuron's parameters and drive, for telling blocks apart ([`pays`]).
    params: Vec<(crate::neuron::NeuronParams, u64)>,
}

impl Cascade {
    /// Splits `net` along its condensation ([`crate::network::Compiled::blocks`]).
    pub fn new(net: &Network) -> Self {
        let blocks = net.compile().blocks;
        let n = net.neurons.len();
        // Every neuron's block and place in it.
        let mut owner = vec![(0usize, 0usize); n];
        for (b, own) in blocks.iter().enumerate() {
            for (l, &g) in own.iter().enumerate() {
                owner[g] = (b, l);
            }
        }
        let coupled = |e: &&Edge| e.strength != 0.0;
        let mut read = vec![false; blocks.len()];
        let mut out: Vec<Block> = Vec::with_capacity(blocks.len());
        for (b, own) in blocks.iter().enumerate() {
            let mut inputs: Vec<usize> = net
                .edges
                .iter()
                .filter(coupled)
                .filter(|e| owner[e.to].0 == b && owner[e.from].0 != b)
                .map(|e| e.from)
                .collect();
            inputs.sort_unstable();
            inputs.dedup();
            let sources: Vec<(usize, usize)> = inputs.iter().map(|&g| owner[g]).collect();
            for &(u, _) in &sources {
                read[u] = true;
            }
            // Local indices: own neurons first, then inputs.
            let mut local = vec![usize::MAX; n];
            for (l, &g) in own.iter().chain(&inputs).enumerate() {
                local[g] = l;
            }
            // An input takes the parameters of the block's first neuron, so that a block of one
            // kind of neuron stays one run of one nonlinearity; its own dynamics are replaced
            // by the upstream's rate anyway.
            let first = &net.neurons[own[0]];
            let neurons: Vec<Neuron> = own
                .iter()
                .map(|&g| net.neurons[g].clone())
                .chain(inputs.iter().map(|&g| Neuron {
                    params: first.params,
                    drive: 0.0,
                    ..net.neurons[g].clone()
                }))
                .collect();
            let edges: Vec<Edge> = net
                .edges
                .iter()
                .filter(coupled)
                .filter(|e| owner[e.to].0 == b)
                .map(|e| Edge {
                    from: local[e.from],
                    to: local[e.to],
                    ..*e
                })
                .collect();
            let sys = NetworkSystem::new(&Network { neurons, edges });
            out.push(Block {
                own: own.clone(),
                inputs,
                sources,
                read: false,
                sys,
            });
        }
        for (block, r) in out.iter_mut().zip(read) {
            block.read = r;
        }
        Cascade {
            neurons: n,
            blocks: out,
            params: net
                .neurons
                .iter()
                .map(|x| (x.params, x.drive.to_bits()))
                .collect(),
        }
    }

    /// Whether blocks `i` and `j` have the same neurons (parameters and drives, in order).
    fn alike(&self, i: usize, j: usize) -> bool {
        let (a, b) = (&self.blocks[i].own, &self.blocks[j].own);
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(&x, &y)| self.params[x] == self.params[y])
    }

    /// The integrator's name as outputs record it.
    pub fn name(&self) -> String {
        format!(
            "undulate native dopri5 cascade of {} blocks",
            self.blocks.len()
        )
    }

    /// Number of blocks.
    pub fn blocks(&self) -> usize {
        self.blocks.len()
    }

    /// The neurons of each block (network indices), in integration order.
    pub fn block_neurons(&self) -> impl Iterator<Item = &[usize]> {
        self.blocks.iter().map(|b| b.own.as_slice())
    }

    /// The same cascade evaluated on instruction-set path `isa`, or `None` where this CPU lacks
    /// it (for tests and benchmarks; see [`NetworkSystem::with_isa`]).
    pub fn with_isa(mut self, isa: Isa) -> Option<Self> {
        for b in &mut self.blocks {
            b.sys = b.sys.clone().with_isa(isa)?;
        }
        Some(self)
    }

    /// Integrates the network from `y0` (packed as [`NetworkSystem::pack`] packs it) on `grid`
    /// with the native DOPRI5 on the widest instruction-set path this CPU has.
    pub fn solve(
        &self,
        y0: &[f64],
        grid: &TimeGrid,
        settings: &SolverSettings,
    ) -> Result<Samples, SolveError> {
        self.solve_observed(y0, grid, settings, &crate::progress::Silent)
    }

    /// [`Cascade::solve`], reporting each block's model time to `progress` (every 64 steps),
    /// which may stop the solve.
    pub fn solve_observed(
        &self,
        y0: &[f64],
        grid: &TimeGrid,
        settings: &SolverSettings,
        progress: &dyn crate::progress::Progress,
    ) -> Result<Samples, SolveError> {
        self.solve_with_observed(Isa::detect(), y0, grid, settings, progress)
    }

    /// [`Cascade::solve`] on a chosen instruction-set path.
    pub fn solve_with(
        &self,
        isa: Isa,
        y0: &[f64],
        grid: &TimeGrid,
        settings: &SolverSettings,
    ) -> Result<Samples, SolveError> {
        self.solve_with_observed(isa, y0, grid, settings, &crate::progress::Silent)
    }

    fn solve_with_observed(
        &self,
        isa: Isa,
        y0: &[f64],
        grid: &TimeGrid,
        settings: &SolverSettings,
        progress: &dyn crate::progress::Progress,
    ) -> Result<Samples, SolveError> {
        if !Isa::available().contains(&isa) {
            return Err(SolveError::BadInput(format!(
                "this CPU has no {} instructions",
                isa.name()
            )));
        }
        if settings.method != Method::Dopri5 {
            return Err(SolveError::BadInput(format!(
                "the cascade integrates with dopri5, not {} (set solver.method = \"dopri5\" or \
                 solver.path = \"whole\")",
                settings.method.name()
            )));
        }
        if y0.len() != 2 * self.neurons {
            return Err(SolveError::BadInput(format!(
                "initial state has {} components, the network {}",
                y0.len(),
                2 * self.neurons
            )));
        }
        let cascade = self;
        crate::dispatch!(
            isa,
            solve_impl(
                cascade: &Cascade,
                y0: &[f64],
                grid: &TimeGrid,
                settings: &SolverSettings,
                progress: &dyn crate::progress::Progress
            ) -> Result<Samples, SolveError>
        )
    }
}

/// The cascade a model's `solver.path` asks for on `network`, or `None` for the whole-system
/// path: `whole`; `auto` on a network where the cascade does not pay ([`pays`]) or for another
/// method than the native dopri5; a network of one block, whatever the key says. (The model's
/// validation refuses `cascade` with another method.)
pub fn of_model(model: &crate::Model, network: &Network) -> Option<Cascade> {
    use crate::model::{Backend, SolverPath};
    let s = &model.solver;
    if s.path == SolverPath::Whole || (s.backend, s.method) != (Backend::Native, Method::Dopri5) {
        return None;
    }
    let cascade = Cascade::new(network);
    let chosen = match s.path {
        SolverPath::Cascade => true,
        _ => pays(&cascade),
    };
    (cascade.blocks() > 1 && chosen).then_some(cascade)
}

/// Whether the cascade is expected to be faster than the whole-system path on this network
/// (what `solver.path = "auto"` asks): at least [`MIN_BLOCKS`] blocks of at least
/// [`MIN_BLOCK_NEURONS`] neurons each, no two of them alike (the same neurons' parameters and
/// drives, in order).
///
/// The cascade pays only where its blocks keep their own schedules, so that each takes a small
/// share of the whole system's steps, and are large enough that a block's step costs a small
/// share of a whole step: on chains of rings of oscillators with their own time scales it pays
/// from [`MIN_BLOCKS`] rings of [`MIN_BLOCK_NEURONS`], and on the paper's chain, whose blocks all
/// follow the head's rhythm, it does not (the crossover and its measurements:
/// `docs/perf/2026-12-24-cascade.md`, rerun with `examples/cascade_crossover.rs`). A network's steps are not known before it is solved; blocks of
/// identical neurons are the structural sign of a shared rhythm (a chain driven by one
/// oscillator), distinct ones of the independent schedules the cascade needs.
pub fn pays(cascade: &Cascade) -> bool {
    let b = &cascade.blocks;
    b.len() >= MIN_BLOCKS
        && b.iter().all(|x| x.own.len() >= MIN_BLOCK_NEURONS)
        && (0..b.len()).all(|i| (0..i).all(|j| !cascade.alike(i, j)))
}

/// The fewest blocks for which `solver.path = "auto"` takes the cascade ([`pays`]).
pub const MIN_BLOCKS: usize = 8;

/// The fewest neurons in every block for which `solver.path = "auto"` takes the cascade
/// ([`pays`]).
pub const MIN_BLOCK_NEURONS: usize = 64;

/// The time over which an input's copy is drawn back to the upstream's dense output: its
/// rate is `u'(t) + (u(t) - copy) / INPUT_RELAXATION`, so the copy's own integration errors
/// decay instead of accumulating over the run (a phase-locked chain turns an input's drift into
/// a phase error downstream), while on the exact copy the term is 0. Slow next to the steps, so
/// it adds no stiffness.
const INPUT_RELAXATION: f64 = 1.0;

/// One block's right-hand side: its system's, with each input's potential moving at the rate
/// of its upstream block's dense output.
struct BlockRhs<'a> {
    block: &'a Block,
    /// Per input: the upstream record, the component and the step last looked at.
    upstream: Vec<(&'a StepRecord, usize, Cell<usize>)>,
}

impl BlockRhs<'_> {
    #[inline]
    fn inputs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        let m = self.block.own.len();
        let nn = m + self.block.inputs.len();
        for (q, (record, c, cursor)) in self.upstream.iter().enumerate() {
            let (u, rate) = record.value_and_rate(t, *c, cursor);
            dy[m + q] = rate + (u - y[m + q]) * (1.0 / INPUT_RELAXATION);
            dy[nn + m + q] = 0.0;
        }
    }
}

impl OdeRhs for BlockRhs<'_> {
    fn dim(&self) -> usize {
        self.block.sys.dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.block.sys.rhs(t, y, dy);
        self.inputs(t, y, dy);
    }
    fn component_name(&self, i: usize) -> String {
        self.block.sys.component_name(i)
    }
    fn piecewise(&self) -> Option<&dyn PiecewiseSmooth> {
        Some(self)
    }
}

impl PiecewiseSmooth for BlockRhs<'_> {
    fn switching_count(&self) -> usize {
        self.block.sys.switching_count()
    }
    fn switching(&self, y: &[f64], g: &mut [f64]) {
        self.block.sys.switching(y, g)
    }
    fn mode_len(&self) -> usize {
        self.block.sys.mode_len()
    }
    fn mode_coefficients(&self, positive: &[bool], coef: &mut [f64]) {
        self.block.sys.mode_coefficients(positive, coef)
    }
    fn rhs_mode(&self, t: f64, y: &[f64], coef: &[f64], dy: &mut [f64]) {
        self.block.sys.rhs_mode(t, y, coef, dy);
        self.inputs(t, y, dy);
    }
    fn kink_sizes(&self, size: &mut [f64], component: &mut [usize]) {
        self.block.sys.kink_sizes(size, component)
    }
}

/// Integrates the blocks in order, each fed by the records of the blocks before it, and
/// gathers their own neurons' samples into the network's rows.
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[inline(always)]
unsafe fn solve_impl<V: Simd>(
    cascade: &Cascade,
    y0: &[f64],
    grid: &TimeGrid,
    settings: &SolverSettings,
    progress: &dyn crate::progress::Progress,
) -> Result<Samples, SolveError> {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
        let start = Instant::now();
        let n = cascade.neurons;
        let dim = 2 * n;
        let mut out = super::output_buffer(dim * grid.samples);
        out.resize(dim * grid.samples, 0.0);
        let mut records: Vec<StepRecord> = Vec::with_capacity(cascade.blocks.len());
        let mut stats = SolveStats {
            path: SolvePath::Cascade,
            ..SolveStats::default()
        };
        for block in &cascade.blocks {
            let m = block.own.len();
            let nn = m + block.inputs.len();
            let rhs = BlockRhs {
                block,
                upstream: block
                    .sources
                    .iter()
                    .map(|&(b, l)| (&records[b], l, Cell::new(0)))
                    .collect(),
            };
            let mut by0 = vec![0.0; 2 * nn];
            for (l, &g) in block.own.iter().chain(&block.inputs).enumerate() {
                by0[l] = y0[g];
                by0[nn + l] = y0[n + g];
            }
            super::check_input(&rhs, &by0, grid)?;
            let mut record = block.read.then(|| StepRecord::new(0..m));
            let s = super::dopri5::solve_recording::<V>(
                &rhs,
                &by0,
                grid,
                settings,
                progress,
                record.as_mut(),
            )?;
            for i in 0..grid.samples {
                let (row, src) = (&mut out[i * dim..(i + 1) * dim], s.state(i));
                for (l, &g) in block.own.iter().enumerate() {
                    row[g] = src[l];
                    row[n + g] = src[nn + l];
                }
            }
            stats.steps += s.stats.steps;
            stats.rejected_steps += s.stats.rejected_steps;
            stats.rhs_evaluations += s.stats.rhs_evaluations;
            stats.jacobian_evaluations += s.stats.jacobian_evaluations;
            records.push(record.unwrap_or_default());
        }
        stats.wall_s = start.elapsed().as_secs_f64();
        Samples::complete(grid, dim, out, stats)
    }
}
