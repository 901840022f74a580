//! The runner: runs a spec's runs in parallel, in batches that survive any interruption.
//!
//! The flow of one invocation ([`run`]): [`crate::schedule`] says which runs of which batches are
//! still to do (shard, batches, resume state); a pool of workers integrates them (below) and
//! [`crate::rows`] turns each into a row of the spec's [`RowSchema`]; [`crate::store`] writes
//! each finished batch, and at the end joins the batches into the output. [`crate::merge`] joins
//! the outputs of several shards.
//!
//! * **Parallelism**: one worker per thread of rayon's pool (`RAYON_NUM_THREADS`), all pulling
//!   runs from one shared queue of every batch still to do. Each worker keeps an
//!   [`EnsembleSolver`] running ([`LANES`] runs at a time): a lane that finishes a run takes the
//!   next from the queue at once, so no lane waits for the end of a chunk or a batch, and the
//!   main thread writes each batch the moment its last row arrives while the workers go on.
//!   Runs of another network structure or solver settings are put aside and integrated by their
//!   own ensemble next; noisy runs, `engine = "single"` and closed-loop runs
//!   (`body.mechanics = "elastic"`: neurons, muscles and body in one system, which the lanes do
//!   not carry) go one at a time.
//! * **Metrics** ([`MetricsPath`]): an ensemble run's firings are found online, in its accepted
//!   steps ([`undulate_analysis::online::LaneFirings`], fed by the ensemble's step observer),
//!   and only its membrane potentials are sampled, for the bending metrics; both go to
//!   [`WaveMetrics::from_firings_on`] straight from the ensemble's column buffer (no copy), which
//!   then goes back to the lane. Noisy and single runs are measured from their samples
//!   ([`WaveMetrics::from_run`], as `analyze`).

use crate::ensemble::{EnsembleSolver, LANES, Layout, Member};
use crate::lesion::Lesioned;
use crate::rows::{Measured, Row, RowSchema};
use crate::schedule::Plan;
use crate::spec::{Engine, RunPoint, Spec};
use crate::store::{
    OutLock, batch_path, finished_here, join, metadata, open_parts, remove_parts, write_batch,
};
use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Instant;
use undulate_analysis::online::LaneFirings;
use undulate_analysis::wave::{Potentials, WaveMetrics};
use undulate_body::simulate::{Noise, Simulation, fits_lanes};
use undulate_core::isa::Isa;
use undulate_core::model::Model;
use undulate_core::network::Network;
use undulate_core::progress::{Phase, Progress, Silent};
use undulate_core::solver::SolveError;
use undulate_core::solver::ensemble::StepLanes;
use undulate_core::trajectory::Trajectory;

/// Where a sweep's ensemble runs get their wave metrics from.
///
/// * `Online` (what sweeps use): firings found in the integrator's own steps
///   ([`undulate_analysis::online`]), only the membrane potentials sampled on the metrics grid
///   (for the bending metrics), nothing else stored;
/// * `Sampled`: the whole state on the grid and [`WaveMetrics::from_run`], as `undulate analyze`
///   measures a trajectory: the reference the online path is tested against.
///
/// Noisy runs and `engine = "single"` are measured from their samples either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MetricsPath {
    /// From the steps.
    Online,
    /// From the samples.
    Sampled,
}

pub use crate::error::SweepError;
pub use crate::merge::{MergeSummary, merge, merge_allowing_missing};
pub use crate::schedule::{DEFAULT_MAX_RUNS, Shard};
pub use crate::store::{
    META_KEY, integrator_name, lock_path, parts_dir, remove_held_lock, sidecar,
};
pub use crate::table::Format;

/// The most worker threads a sweep may be given: a thread per run in a batch of every core's
/// ensembles is already far more than any machine runs at once, and each thread holds a stack.
pub const MAX_THREADS: usize = 1024;

/// Checks a requested worker count (the Python `threads=`): 1 to [`MAX_THREADS`].
pub fn check_threads(threads: usize) -> Result<usize, SweepError> {
    if (1..=MAX_THREADS).contains(&threads) {
        Ok(threads)
    } else {
        Err(SweepError::Threads {
            threads,
            max: MAX_THREADS,
        })
    }
}

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct Options {
    /// Output file.
    pub out: PathBuf,
    /// Its format.
    pub format: Format,
    /// Which part of the runs.
    pub shard: Shard,
    /// JSON recorded in the output's metadata (program, version, spec and model provenance).
    pub provenance: serde_json::Value,
    /// Stop after this many batches (for tests of interruption); `None` runs to the end.
    pub max_batches: Option<u64>,
    /// Set from another thread to stop soon, keeping the finished batches (as `max_batches`
    /// does); checked as each run's row arrives. `None`: not cancellable.
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Replace an existing output that is not the finished result of this spec and shard (or
    /// recompute one that is).
    pub force: bool,
    /// Refuse a sweep of more runs than this (see [`DEFAULT_MAX_RUNS`]).
    pub max_runs: u64,
}

/// What a sweep did.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Runs in this shard.
    pub runs: u64,
    /// Runs found finished from an earlier, interrupted invocation.
    pub resumed: u64,
    /// Runs computed now.
    pub computed: u64,
    /// Runs whose row has an `error`.
    pub failed: u64,
    /// Wall time of this invocation.
    pub wall_s: f64,
    /// Whether the output file was written (false when stopped by `max_batches`).
    pub complete: bool,
    /// Whether the output was already the finished result of this spec and shard, so nothing
    /// was computed or written.
    pub already_complete: bool,
}

/// A run ready to integrate.
struct Prepared {
    point: RunPoint,
    model: Model,
    lesioned: Lesioned,
    y0: Vec<f64>,
    noise: f64,
}

type Cache = HashMap<[u64; 5], (f64, f64)>;

fn initial_states(lesioned: &Lesioned, model: &Model, cache: &mut Cache) -> Vec<(f64, f64)> {
    // Resting states cost a root solve each; a sweep has few distinct neuron classes.
    lesioned
        .network
        .neurons
        .iter()
        .enumerate()
        .map(|(i, n)| match model.initial.get(&n.name) {
            Some([v, w]) if !lesioned.at_rest.contains(&i) => (*v, *w),
            _ => {
                let p = &n.params;
                let key = [
                    p.epsilon.to_bits(),
                    p.gamma.to_bits(),
                    p.alpha.to_bits(),
                    n.drive.to_bits(),
                    p.model_key(),
                ];
                *cache.entry(key).or_insert_with(|| {
                    let eq = p
                        .resting_state(n.drive)
                        .expect("gamma > 0 always has a fixed point");
                    (eq.v, eq.w)
                })
            }
        })
        .collect()
}

fn prepare(
    spec: &Spec,
    point: RunPoint,
    cache: &mut Cache,
) -> Result<Prepared, (RunPoint, String)> {
    let model = match spec.run_model(&point) {
        Ok(m) => m,
        Err(e) => return Err((point, e.to_string())),
    };
    let net = match Network::from_model(&model) {
        Ok(n) => n,
        Err(v) => return Err((point, v.to_string())),
    };
    let lesioned = match point.lesion {
        None => Lesioned {
            network: net,
            at_rest: Vec::new(),
        },
        Some(i) => match spec.lesions[i].apply(&net) {
            Ok(l) => l,
            Err(e) => return Err((point, e.to_string())),
        },
    };
    let states = initial_states(&lesioned, &model, cache);
    let n = states.len();
    let mut y0 = vec![0.0; 2 * n];
    for (i, (v, w)) in states.iter().enumerate() {
        y0[i] = *v;
        y0[n + i] = *w;
    }
    let noise = point.noise_strength(spec);
    Ok(Prepared {
        point,
        model,
        lesioned,
        y0,
        noise,
    })
}

/// What the runs of one ensemble must share besides their network structure: the output grid and
/// the solver settings, bit for bit. The sweep and `undulate fit` group runs by it.
pub fn solver_key(m: &Model) -> [u64; 7] {
    let s = &m.simulation;
    let v = &m.solver;
    [
        s.t_start.to_bits(),
        s.t_end.to_bits(),
        s.samples as u64,
        v.rtol.to_bits(),
        v.atol.to_bits(),
        v.max_step.to_bits(),
        v.max_steps as u64,
    ]
}

/// One prepared run that does not go into an ensemble, as [`undulate_body::Simulation`] (the
/// one owner that runs any model: the network alone or the elastic body's closed loop, with the
/// model's integrator or, for a noisy run, the stochastic scheme with the noise on the chosen
/// neurons' potentials).
fn simulation<'a>(spec: &Spec, r: &'a Prepared) -> Simulation<'a> {
    let net = &r.lesioned.network;
    let n = net.neurons.len();
    let states = (0..n).map(|k| (r.y0[k], r.y0[n + k])).collect();
    // None found among the names means every neuron (Noise's empty list).
    let neurons = spec
        .noise
        .neurons
        .iter()
        .filter_map(|x| net.index_of(x))
        .collect();
    Simulation::of(&r.model)
        .network(net.clone(), states)
        .noise(Noise {
            strength: r.noise,
            dt: spec.noise.dt,
            neurons,
            seed: r.point.seed,
        })
}

/// The row of one prepared run that does not go into an ensemble.
fn single_row(spec: &Spec, schema: &RowSchema, r: &Prepared) -> Row {
    let result = simulation(spec, r).run(&Silent);
    schema.simulated(&r.point, &r.model, &r.y0, result.as_ref())
}

/// The row of one integrated run.
fn row_of(schema: &RowSchema, p: &Prepared, result: &Result<Trajectory, SolveError>) -> Row {
    schema.measured(&Measured {
        point: &p.point,
        model: &p.model,
        network: &p.lesioned.network,
        y0: &p.y0,
        result,
    })
}

fn neuron_names(p: &Prepared) -> Vec<String> {
    p.lesioned
        .network
        .neurons
        .iter()
        .map(|x| x.name.clone())
        .collect()
}

/// The rows of runs `indices` (global indices), in order.
pub fn compute_rows(spec: &Spec, indices: &[u64]) -> Vec<Row> {
    compute_rows_on(spec, indices, MetricsPath::Online)
}

/// [`compute_rows`] with the metrics from `path`: [`MetricsPath::Sampled`] gives the reference
/// rows the online path is tested against (and measured against, in `docs/perf/`).
pub fn compute_rows_on(spec: &Spec, indices: &[u64], path: MetricsPath) -> Vec<Row> {
    let mut rows: Vec<Option<Row>> = vec![None; indices.len()];
    stream_rows(
        spec,
        indices,
        rayon::current_num_threads(),
        path,
        &mut |j, row| {
            rows[j] = Some(row);
            Ok(true)
        },
    )
    .expect("the row sink never fails");
    rows.into_iter()
        .map(|r| r.expect("every run has a row"))
        .collect()
}

/// Whether a prepared run goes into an ensemble, and which: its member and solver settings.
fn ensemble_kind(spec: &Spec, p: &Prepared) -> Option<(Member, [u64; 7])> {
    if spec.engine != Engine::Ensemble || !fits_lanes(&p.model, p.noise) {
        return None;
    }
    let n = p.y0.len() / 2;
    let member = Member::new(
        &p.lesioned.network,
        &(0..n).map(|k| (p.y0[k], p.y0[n + k])).collect::<Vec<_>>(),
    );
    Some((member, solver_key(&p.model)))
}

/// Rows finished but not yet taken by the writer, at most.
const ROWS_IN_FLIGHT: usize = 256;

/// Computes the rows of the runs `indices` (global indices) on `threads` workers that share one
/// queue, and hands each to `on_row` (position in `indices`, row) on the calling thread as soon
/// as it is done, in completion order. `on_row` answers whether to go on: `Ok(false)` or an error
/// stops the workers (the runs in flight finish, nothing more starts) and is returned.
///
/// Each worker keeps one ensemble integrator fed from the queue: a lane that finishes a run
/// takes the next at once, so lanes idle only when the queue runs dry, not at the end of every
/// chunk of runs, and the caller writes finished batches while the workers go on. A run of
/// another kind (another network structure, other solver settings, noise) is put aside; once
/// `8 * LANES` are, the ensemble takes no more runs from the queue, and the worker goes on with
/// those put aside. Every run's row depends on that run alone (the ensemble's results do not
/// depend on lanes or neighbours), so the rows are the same however the runs are spread.
fn stream_rows(
    spec: &Spec,
    indices: &[u64],
    threads: usize,
    path: MetricsPath,
    on_row: &mut dyn FnMut(usize, Row) -> Result<bool, SweepError>,
) -> Result<(), SweepError> {
    let schema = RowSchema::of(spec);
    let schema = &schema;
    use std::sync::atomic::{AtomicBool, AtomicUsize};
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    // Bounded: when the writer falls behind (a busy machine), the workers wait instead of queueing
    // rows without limit, so memory stays flat however many runs there are.
    let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Row)>(ROWS_IN_FLIGHT);
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, indices.len().max(1)) {
            let worker = Worker {
                spec,
                schema,
                indices,
                path,
                next: &next,
                stop: &stop,
                tx: tx.clone(),
            };
            scope.spawn(move || worker.run());
        }
        drop(tx);
        hand_rows(rx, &stop, on_row)
    })
}

/// The runs in flight in one ensemble, by position, for their rows.
type Live = std::cell::RefCell<HashMap<usize, Prepared>>;

/// One worker of [`stream_rows`]: the queue it shares with the others and its end of the row
/// channel.
struct Worker<'a> {
    spec: &'a Spec,
    schema: &'a RowSchema,
    indices: &'a [u64],
    path: MetricsPath,
    /// The queue: the position in `indices` of the next run to take.
    next: &'a std::sync::atomic::AtomicUsize,
    /// Set when the caller stops: take no more runs.
    stop: &'a std::sync::atomic::AtomicBool,
    tx: std::sync::mpsc::SyncSender<(usize, Row)>,
}

impl Worker<'_> {
    /// Hands a finished row to the caller's thread.
    fn send(&self, j: usize, row: Row) {
        // A closed channel means the caller stopped: just drop the row.
        let _ = self.tx.send((j, row));
    }

    /// The next run from the queue, prepared; runs that cannot be prepared become error rows on
    /// the way.
    fn pull(&self, cache: &mut Cache) -> Option<(usize, Prepared)> {
        use std::sync::atomic::Ordering;
        loop {
            if self.stop.load(Ordering::Relaxed) {
                return None;
            }
            let j = self.next.fetch_add(1, Ordering::Relaxed);
            let &i = self.indices.get(j)?;
            match prepare(self.spec, self.spec.run(i), cache) {
                Ok(p) => return Some((j, p)),
                Err((point, e)) => self.send(j, self.schema.failed(&point, e)),
            }
        }
    }

    /// Takes runs until the queue runs dry: each run that fits an ensemble starts one that is fed
    /// with the runs of its kind (from those put aside, then from the queue, putting the others
    /// aside); any other run is solved alone.
    fn run(self) {
        let spec = self.spec;
        let mut cache = Cache::new();
        let mut aside: std::collections::VecDeque<(usize, Prepared)> = Default::default();
        while let Some((j, p)) = aside.pop_front().or_else(|| self.pull(&mut cache)) {
            let Some((member, key)) = ensemble_kind(spec, &p) else {
                self.send(j, single_row(spec, self.schema, &p));
                continue;
            };
            let m = &p.model;
            let grid = undulate_core::grid_of(m);
            let mut solver =
                EnsembleSolver::new(member.structure.clone(), grid, m.solver.rtol, m.solver.atol);
            solver.max_step = m.solver.max_step;
            solver.max_steps = m.solver.max_steps;
            let same = |q: &Prepared| {
                ensemble_kind(spec, q)
                    .is_some_and(|(mq, kq)| mq.structure == member.structure && kq == key)
            };
            let live = Live::new(HashMap::new());
            let mut first = Some((j, member.clone()));
            live.borrow_mut().insert(j, p);
            let mut source = || -> Option<(usize, Member)> {
                if let Some(f) = first.take() {
                    return Some(f);
                }
                let found = if let Some(k) = aside.iter().position(|(_, q)| same(q)) {
                    aside.remove(k)
                } else {
                    loop {
                        if aside.len() >= 8 * LANES {
                            break None;
                        }
                        let (j, q) = self.pull(&mut cache)?;
                        if same(&q) {
                            break Some((j, q));
                        }
                        aside.push_back((j, q));
                    }
                };
                let (j, q) = found?;
                let (mq, _) = ensemble_kind(spec, &q).expect("an ensemble run");
                live.borrow_mut().insert(j, q);
                Some((j, mq))
            };
            let times = grid.times();
            if self.path == MetricsPath::Sampled {
                self.solve_sampled(&solver, &mut source, &live, member.structure.neurons, times);
                continue;
            }
            self.solve_online(
                &mut solver,
                &mut source,
                &live,
                member.structure.neurons,
                times,
            );
        }
    }

    /// The sampled path: each run's trajectory on the grid, its row from that (the columns go
    /// back to the solver for the next run).
    fn solve_sampled(
        &self,
        solver: &EnsembleSolver,
        source: &mut dyn FnMut() -> Option<(usize, Member)>,
        live: &Live,
        neurons: usize,
        times: Vec<f64>,
    ) {
        let schema = self.schema;
        let mut times = times;
        let layout = Layout::Columns { width: 2 * neurons };
        solver.solve_stream(source, layout, None, |j, res| {
            let p = live.borrow_mut().remove(&j).expect("a run in flight");
            let names = neuron_names(&p);
            match res {
                Ok(c) => {
                    let t = std::mem::take(&mut times);
                    let traj = Ok(Trajectory::from_columns(t, names, c.y, c.stats));
                    self.send(j, row_of(schema, &p, &traj));
                    #[allow(
                        clippy::unnecessary_literal_unwrap,
                        reason = "`row_of` takes the solve's result, here a success"
                    )]
                    let (t, columns) = traj.expect("ok").into_parts();
                    times = t;
                    Some(columns)
                }
                Err(e) => {
                    self.send(j, row_of(schema, &p, &Err(e)));
                    None
                }
            }
        });
    }

    /// The online path: firings from every accepted step of each lane, only the potentials (half
    /// the state, the first `n` columns) on the grid, for the bending metrics.
    fn solve_online(
        &self,
        solver: &mut EnsembleSolver,
        source: &mut dyn FnMut() -> Option<(usize, Member)>,
        live: &Live,
        n: usize,
        times: Vec<f64>,
    ) {
        let (spec, schema) = (self.spec, self.schema);
        let opts = &spec.metrics.wave;
        let window = match (times.first(), times.last()) {
            (Some(&a), Some(&b)) => [opts.window_start(a, b), b],
            _ => [opts.window_start(0.0, 0.0), 0.0],
        };
        let isa = Isa::detect();
        let detectors = std::cell::RefCell::new(LaneFirings::new(isa, n, opts, window[0]));
        let mut observe = |s: &StepLanes<'_>| detectors.borrow_mut().observe(s);
        solver.isa = isa;
        let layout = Layout::Columns { width: n };
        solver.solve_stream(source, layout, Some(&mut observe), |j, res| {
            let p = live.borrow_mut().remove(&j).expect("a run in flight");
            let (model, net) = (&p.model, &p.lesioned.network);
            match res {
                Ok(c) => {
                    let names = neuron_names(&p);
                    let samples = times.len();
                    let potentials = Potentials {
                        t: &times,
                        v: c.y.chunks_exact(samples.max(1)).take(n).collect(),
                    };
                    let mut d = detectors.borrow_mut();
                    let m = WaveMetrics::from_firings_on(
                        isa,
                        &names,
                        d.firings_of(j).unwrap_or(&[]),
                        window,
                        &potentials,
                        net,
                        &model.muscles,
                        opts,
                    );
                    d.release(j);
                    let outcome = Ok((c.stats, m));
                    self.send(j, schema.with_metrics(&p.point, model, net, &p.y0, outcome));
                    Some(c.y)
                }
                Err(e) => {
                    self.send(j, row_of(schema, &p, &Err(e)));
                    None
                }
            }
        });
    }
}

/// Hands the workers' rows to `on_row` on the calling thread as they come, until they run out
/// or `on_row` stops (then `stop` tells the workers to start no more runs).
fn hand_rows(
    rx: std::sync::mpsc::Receiver<(usize, Row)>,
    stop: &std::sync::atomic::AtomicBool,
    on_row: &mut dyn FnMut(usize, Row) -> Result<bool, SweepError>,
) -> Result<(), SweepError> {
    use std::sync::atomic::Ordering;
    let mut result = Ok(());
    for (j, row) in rx.iter() {
        match on_row(j, row) {
            Ok(true) => {}
            Ok(false) => {
                stop.store(true, Ordering::Relaxed);
                break;
            }
            Err(e) => {
                stop.store(true, Ordering::Relaxed);
                result = Err(e);
                break;
            }
        }
    }
    // Dropping the receiver lets the workers' last sends fail quietly while they finish.
    drop(rx);
    result
}

/// Checks what can be checked of a sweep before any work: its size against `max_runs`, and that
/// `out` names a file. [`run`] checks this too; the CLI calls it before saying what it will do.
pub fn check(spec: &Spec, opts: &Options) -> Result<(), SweepError> {
    let total = spec.total_runs();
    if total > opts.max_runs {
        return Err(SweepError::TooManyRuns {
            origin: spec.origin.clone(),
            total,
            max: opts.max_runs,
        });
    }
    if opts.out.is_dir() || opts.out.as_os_str().to_string_lossy().ends_with('/') {
        return Err(SweepError::OutIsFolder {
            out: opts.out.clone(),
        });
    }
    Ok(())
}

/// Runs (or resumes) a sweep.
///
/// It takes `OUT.lock` first (a second sweep on the same output fails at once), removes the
/// temporary files that killed writers of `OUT` left, and then: with no batches of an
/// interrupted run in `OUT.parts`, an `OUT` that is already this spec's and shard's finished
/// result is reported complete and left alone, and an `OUT` of anything else is refused, both
/// unless [`Options::force`].
pub fn run(spec: &Spec, opts: &Options) -> Result<Summary, SweepError> {
    run_observed(spec, opts, &Silent)
}

/// [`run`], reporting the runs done ([`Phase::Runs`], the resumed ones included) to `progress`
/// after each run; a [`std::ops::ControlFlow::Break`] stops the sweep as `opts.cancel` does,
/// keeping the finished batches.
pub fn run_observed(
    spec: &Spec,
    opts: &Options,
    progress: &dyn Progress,
) -> Result<Summary, SweepError> {
    let start = Instant::now();
    check(spec, opts)?;
    let total = spec.total_runs();
    let shard = opts.shard;
    let count = shard.len(total);
    let parts = parts_dir(&opts.out);
    let lock = OutLock::acquire(&opts.out)?;
    for dest in [opts.out.clone(), sidecar(&opts.out)] {
        undulate_core::output::remove_stale_temporaries(&dest, lock.since);
    }
    // Batches in OUT.parts mean that this spec's sweep was started (and allowed to replace OUT);
    // without them, what OUT holds decides.
    if !parts.exists() {
        match finished_here(spec, shard, &opts.out) {
            Ok(true) if !opts.force => {
                return Ok(Summary {
                    runs: count,
                    resumed: count,
                    computed: 0,
                    failed: 0,
                    wall_s: start.elapsed().as_secs_f64(),
                    complete: true,
                    already_complete: true,
                });
            }
            Err(e) if !opts.force => return Err(e),
            _ => {}
        }
    }
    open_parts(spec, shard, &parts)?;
    let plan = Plan::new(spec, shard, |b| batch_path(&parts, b).exists());
    let resumed = plan.resumed();
    let mut done = resumed;
    let _ = progress.update(Phase::Runs, done as f64, count as f64);
    let mut computed = 0;
    let mut failed = 0;
    let mut written = 0;
    // Every run of the batches still to do, in order, streamed through one pool of workers;
    // each batch is written as soon as its last row arrives, while the workers go on.
    let todo = plan.todo();
    let positions = plan.positions(); // (batch, shard-local run)
    let indices: Vec<u64> = positions.iter().map(|&(_, j)| shard.global(j)).collect();
    let schema = RowSchema::of(spec);
    let mut pending: HashMap<u64, Vec<Option<Row>>> = HashMap::new();
    let mut stopped = false;
    if opts.max_batches.is_some_and(|m| m == 0) && !todo.is_empty() {
        stopped = true;
    } else {
        stream_rows(
            spec,
            &indices,
            rayon::current_num_threads(),
            MetricsPath::Online,
            &mut |k, row| {
                let (b, j) = positions[k];
                let runs = plan.runs_of(b);
                let size = (runs.end - runs.start) as usize;
                let slots = pending.entry(b).or_insert_with(|| vec![None; size]);
                slots[(j - runs.start) as usize] = Some(row);
                done += 1;
                let told_to_stop = progress
                    .update(Phase::Runs, done as f64, count as f64)
                    .is_break();
                if told_to_stop
                    || opts
                        .cancel
                        .as_ref()
                        .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
                {
                    stopped = true;
                    return Ok(false);
                }
                if slots.iter().any(|r| r.is_none()) {
                    return Ok(true);
                }
                let rows = pending.remove(&b).expect("a complete batch");
                failed += write_batch(&parts, b, &schema, rows.into_iter().flatten().collect())?;
                computed += size as u64;
                written += 1;
                if opts.max_batches.is_some_and(|m| written >= m) && written < todo.len() as u64 {
                    stopped = true;
                    return Ok(false);
                }
                Ok(true)
            },
        )?;
    }
    if stopped {
        return Ok(Summary {
            runs: count,
            resumed,
            computed,
            failed,
            wall_s: start.elapsed().as_secs_f64(),
            complete: false,
            already_complete: false,
        });
    }
    // Every batch is there: join them into the output.
    let files: Vec<PathBuf> = (0..plan.batches()).map(|b| batch_path(&parts, b)).collect();
    let meta = metadata(spec, &opts.provenance, Some(shard), count);
    failed = join(&files, &opts.out, opts.format, &schema, &meta)?;
    remove_parts(&parts)?;
    drop(lock);
    Ok(Summary {
        runs: count,
        resumed,
        computed,
        failed,
        wall_s: start.elapsed().as_secs_f64(),
        complete: true,
        already_complete: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::{input_meta, recorded_columns};
    use crate::table::{Cell, Kind, Table};
    use std::path::Path;

    const SPEC: &str = "set = [\"simulation.t_end=300\", \"simulation.samples=601\"]\nbatch = 5\n[parameters]\n\"coupling.gap\" = { from = 0.03, to = 0.07, step = 0.01 }\n\"coupling.head_inhibition\" = [-0.15, -0.25]\n";

    fn opts(out: &Path, shard: Shard) -> Options {
        Options {
            out: out.to_path_buf(),
            format: Format::Parquet,
            shard,
            provenance: serde_json::json!({}),
            max_batches: None,
            cancel: None,
            force: false,
            max_runs: DEFAULT_MAX_RUNS,
        }
    }

    #[test]
    fn worker_counts_outside_one_to_the_maximum_are_refused() {
        assert_eq!(check_threads(1).unwrap(), 1);
        assert_eq!(check_threads(MAX_THREADS).unwrap(), MAX_THREADS);
        for bad in [0, MAX_THREADS + 1] {
            let e = check_threads(bad).unwrap_err();
            assert!(
                matches!(e, SweepError::Threads { threads, max: MAX_THREADS } if threads == bad),
                "{e:?}"
            );
            assert_eq!(
                e.to_string(),
                format!("threads {bad}: must be between 1 and 1024")
            );
        }
    }

    /// The shared-queue workers give the same rows with any number of threads, with runs of
    /// several network structures and solver settings interleaved (lesions, max_steps) and runs
    /// that fail, and a row sink that stops early stops the workers.
    #[test]
    fn every_worker_count_gives_the_same_rows() {
        let text = "set = [\"simulation.t_end=200\", \"simulation.samples=401\"]\n\
            [parameters]\n\"coupling.gap\" = [0.03, 0.05, 0.07, 0.09, 0.11, 0.13, 0.15]\n\
            \"solver.max_steps\" = [100000, 30]\n\
            \"neurons.body.epsilon\" = [0.08, 0.1]\n\
            [[lesions]]\nname = \"cut\"\nremove_gap_below = 4\n\
            [[lesions]]\nname = \"old\"\nscale_gap_below = { pair = 8, factor = 0.5 }\n";
        let spec = Spec::parse(text, "s.toml", None).unwrap();
        let n = spec.total_runs();
        assert_eq!(n, 3 * 7 * 2 * 2);
        let indices: Vec<u64> = (0..n).rev().collect();
        let rows_with = |threads: usize| {
            let mut rows = vec![None; indices.len()];
            stream_rows(
                &spec,
                &indices,
                threads,
                MetricsPath::Online,
                &mut |j, row| {
                    assert!(rows[j].is_none(), "row {j} twice");
                    rows[j] = Some(row);
                    Ok(true)
                },
            )
            .unwrap();
            rows.into_iter().map(|r| r.unwrap()).collect::<Vec<_>>()
        };
        let one = rows_with(1);
        let error = |r: &[(String, Cell)]| r.iter().find(|c| c.0 == "error").unwrap().1.clone();
        let errors = one.iter().filter(|r| error(r) != Cell::Null).count();
        // max_steps = 30 gives up: half of the runs.
        assert_eq!(errors, one.len() / 2);
        for threads in [2, 3, 8] {
            assert_eq!(rows_with(threads), one, "{threads} threads");
        }
        // Stopping after the first row: it is the only one handed out.
        let mut seen = 0;
        stream_rows(&spec, &indices, 2, MetricsPath::Online, &mut |_, _| {
            seen += 1;
            Ok(false)
        })
        .unwrap();
        assert_eq!(seen, 1);
    }

    #[test]
    fn resumes_without_losing_or_repeating_runs_and_shards_merge_to_the_same_rows() {
        let dir = tempfile::tempdir().unwrap();
        let spec = Spec::parse(SPEC, "s.toml", None).unwrap();
        assert_eq!(spec.total_runs(), 10);
        let whole = dir.path().join("whole.parquet");
        let s = run(&spec, &opts(&whole, Shard::default())).unwrap();
        assert_eq!(
            (s.runs, s.computed, s.failed, s.complete),
            (10, 10, 0, true)
        );
        assert!(!parts_dir(&whole).exists());
        let (reference, _) = Table::read(&whole).unwrap();
        let runs: Vec<Cell> = reference.rows.iter().map(|r| r[0].clone()).collect();
        assert_eq!(runs, (0..10).map(Cell::U64).collect::<Vec<_>>());

        // Interrupted after one batch, then resumed: the same rows, each once.
        let cut = dir.path().join("cut.parquet");
        let mut o = opts(&cut, Shard::default());
        o.max_batches = Some(1);
        let s = run(&spec, &o).unwrap();
        assert_eq!((s.computed, s.complete), (5, false));
        // Batches are written in the order they finish, so either may be the one on disk.
        let written: Vec<bool> = (0..2)
            .map(|b| batch_path(&parts_dir(&cut), b).exists())
            .collect();
        assert!(
            !cut.exists() && written.iter().filter(|&&w| w).count() == 1,
            "{written:?}"
        );
        // A half-written temporary file of the interrupted batch is cleaned up.
        std::fs::write(
            parts_dir(&cut).join(".batch-00000001.parquet.x.tmp"),
            b"partial",
        )
        .unwrap();
        o.max_batches = None;
        let s = run(&spec, &o).unwrap();
        assert_eq!((s.resumed, s.computed, s.complete), (5, 5, true));
        assert_eq!(Table::read(&cut).unwrap().0, reference);

        // Another spec cannot resume these batches.
        let other = Spec::parse(&SPEC.replace("-0.25", "-0.3"), "s.toml", None).unwrap();
        let mut o2 = opts(&dir.path().join("cut2.parquet"), Shard::default());
        o2.max_batches = Some(1);
        run(&spec, &o2).unwrap();
        let e = run(&other, &o2).unwrap_err().to_string();
        assert!(e.contains("another sweep") && !e.contains('\n'), "{e}");

        // Three shards, merged: identical rows.
        let files: Vec<PathBuf> = (1..=3)
            .map(|k| dir.path().join(format!("s{k}.parquet")))
            .collect();
        for (k, f) in files.iter().enumerate() {
            run(
                &spec,
                &opts(
                    f,
                    Shard {
                        k: k as u64 + 1,
                        n: 3,
                    },
                ),
            )
            .unwrap();
        }
        let merged = dir.path().join("merged.parquet");
        let m = merge(&files, &merged, Format::Parquet).unwrap();
        assert_eq!((m.rows, m.missing), (10, 0));
        assert_eq!(Table::read(&merged).unwrap().0, reference);
        // A missing shard is reported, a duplicated one refused.
        assert_eq!(
            merge_allowing_missing(&files[..2], &merged, Format::Parquet)
                .unwrap()
                .missing,
            3
        );
        let e = merge(&files[..2], &merged, Format::Parquet)
            .unwrap_err()
            .to_string();
        assert!(e.contains("shard 3/3 of the sweep is missing"), "{e}");
        let dup = vec![files[0].clone(), files[0].clone()];
        assert!(
            merge(&dup, &merged, Format::Parquet)
                .unwrap_err()
                .to_string()
                .contains("is in both")
        );
    }

    /// A finished output is this sweep's (a rerun says so and computes nothing) or another's (a
    /// rerun is refused unless forced); a second writer of one output fails at once on the
    /// lock; stale temporary files of a killed writer go; the size and `--out` are checked
    /// before any work.
    #[test]
    fn finished_outputs_locks_and_limits() {
        let dir = tempfile::tempdir().unwrap();
        let spec = Spec::parse(SPEC, "s.toml", None).unwrap();
        let out = dir.path().join("r.parquet");
        // A killed writer's temporary files (old), and a file of another name (kept).
        let stale = dir.path().join(".r.parquet.Ab12Cd.tmp");
        let stale_json = dir.path().join(".r.parquet.json.Ab12Cd.tmp");
        let other = dir.path().join(".notes.Ab12Cd.tmp");
        for f in [&stale, &stale_json, &other] {
            std::fs::write(f, b"partial").unwrap();
        }
        let s = run(&spec, &opts(&out, Shard::default())).unwrap();
        assert_eq!((s.computed, s.already_complete), (10, false));
        assert!(!stale.exists() && !stale_json.exists() && other.exists());
        assert!(!lock_path(&out).exists());
        let before = std::fs::read(&out).unwrap();
        let mtime = std::fs::metadata(&out).unwrap().modified().unwrap();

        // The same spec again: complete, nothing computed or written.
        let s = run(&spec, &opts(&out, Shard::default())).unwrap();
        assert_eq!(
            (s.computed, s.resumed, s.complete, s.already_complete),
            (0, 10, true, true)
        );
        assert_eq!(std::fs::metadata(&out).unwrap().modified().unwrap(), mtime);
        // Another shard of it, or another spec: refused, the file untouched.
        let half = Shard { k: 1, n: 2 };
        let e = run(&spec, &opts(&out, half)).unwrap_err().to_string();
        assert!(
            e.contains("another shard of this sweep") && e.contains("--force"),
            "{e}"
        );
        let b = Spec::parse(&SPEC.replace("-0.25", "-0.3"), "b.toml", None).unwrap();
        let e = run(&b, &opts(&out, Shard::default()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("another sweep") && e.contains("r.parquet") && !e.contains('\n'),
            "{e}"
        );
        assert_eq!(std::fs::read(&out).unwrap(), before);
        // Not a sweep's file at all: refused too.
        let junk = dir.path().join("junk.parquet");
        std::fs::write(&junk, b"not parquet").unwrap();
        let e = run(&spec, &opts(&junk, Shard::default()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("junk.parquet") && e.contains("--force"), "{e}");
        // Forced: replaced by b's rows.
        let mut o = opts(&out, Shard::default());
        o.force = true;
        let s = run(&b, &o).unwrap();
        assert_eq!(s.computed, 10);
        let meta = input_meta(&out).unwrap();
        assert_eq!(
            meta["spec_fingerprint"].as_str(),
            Some(b.fingerprint().as_str())
        );

        // A second writer while the first holds the lock: refused at once, naming the holder.
        let held = OutLock::acquire(&out).unwrap();
        let e = run(&b, &opts(&out, Shard::default()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("being written by another sweep")
                && e.contains(&format!("process {}", std::process::id()))
                && e.contains("r.parquet.lock"),
            "{e}"
        );
        drop(held);
        assert!(
            run(&b, &opts(&out, Shard::default()))
                .unwrap()
                .already_complete
        );

        // Too many runs, or a folder as --out: refused before any work.
        let mut o = opts(&dir.path().join("big.parquet"), Shard::default());
        o.max_runs = 9;
        let e = run(&spec, &o).unwrap_err().to_string();
        assert!(
            e.contains("10 runs is more than the 9") && e.contains("--max-runs"),
            "{e}"
        );
        assert!(!parts_dir(&o.out).exists() && !lock_path(&o.out).exists());
        let e = run(&spec, &opts(dir.path(), Shard::default()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a folder"), "{e}");
    }

    /// Errors are typed: each variant carries the file and values at fault, and prints as the
    /// one line the CLI shows.
    #[test]
    fn errors_are_typed_and_carry_what_is_at_fault() {
        let dir = tempfile::tempdir().unwrap();
        let spec = Spec::parse(SPEC, "s.toml", None).unwrap();
        let mut o = opts(&dir.path().join("big.parquet"), Shard::default());
        o.max_runs = 9;
        match check(&spec, &o) {
            Err(SweepError::TooManyRuns { origin, total, max }) => {
                assert_eq!((origin.as_str(), total, max), ("s.toml", 10, 9))
            }
            other => panic!("{other:?}"),
        }
        match check(&spec, &opts(dir.path(), Shard::default())) {
            Err(SweepError::OutIsFolder { out }) => assert_eq!(out, dir.path()),
            other => panic!("{other:?}"),
        }
        let junk = dir.path().join("junk.parquet");
        std::fs::write(&junk, b"not parquet").unwrap();
        match run(&spec, &opts(&junk, Shard::default())) {
            Err(e @ SweepError::NotResults { .. }) => {
                let SweepError::NotResults { out, reason } = &e else {
                    unreachable!()
                };
                assert_eq!(out, &junk);
                assert!(matches!(**reason, SweepError::Table(_)), "{reason:?}");
                assert!(!e.to_string().contains('\n'), "{e}");
            }
            other => panic!("{other:?}"),
        }
        let m = dir.path().join("m.parquet");
        assert!(matches!(
            merge(&[], &m, Format::Parquet),
            Err(SweepError::NoInputs)
        ));
        match merge(std::slice::from_ref(&junk), &m, Format::Parquet) {
            Err(SweepError::Table(t)) => assert!(t.to_string().contains("junk.parquet"), "{t}"),
            other => panic!("{other:?}"),
        }
    }

    /// Issue 21, item 10: CSV shards keep their types (floats that print as integers, an
    /// `error` column without errors); a word in a numeric cell, a truncated shard and a missing
    /// one are errors naming the file, and no output is written.
    #[test]
    fn merges_are_strict_about_types_truncation_and_missing_shards() {
        let dir = tempfile::tempdir().unwrap();
        let text = "set = [\"simulation.t_end=100\", \"simulation.samples=201\"]\nbatch = 2\n[parameters]\n\"coupling.drive\" = [0.0, 1.0]\n\"coupling.gap\" = [0.05, 0.06]\n";
        let spec = Spec::parse(text, "s.toml", None).unwrap();
        let mut csvs = Vec::new();
        let mut parquets = Vec::new();
        for k in 1..=2 {
            let shard = Shard { k, n: 2 };
            let c = dir.path().join(format!("s{k}.csv"));
            let mut o = opts(&c, shard);
            o.format = Format::Csv;
            run(&spec, &o).unwrap();
            csvs.push(c);
            let p = dir.path().join(format!("s{k}.parquet"));
            run(&spec, &opts(&p, shard)).unwrap();
            parquets.push(p);
        }
        let whole = dir.path().join("whole.parquet");
        run(&spec, &opts(&whole, Shard::default())).unwrap();
        let (reference, _) = Table::read(&whole).unwrap();
        let kind = |t: &Table, c: &str| t.columns[t.column(c).unwrap()].1;
        assert_eq!(kind(&reference, "coupling.drive"), Kind::F64);
        assert_eq!(kind(&reference, "error"), Kind::Str);

        let merged = dir.path().join("m.parquet");
        merge(&csvs, &merged, Format::Parquet).unwrap();
        let (t, _) = Table::read(&merged).unwrap();
        assert_eq!(kind(&t, "coupling.drive"), Kind::F64);
        assert_eq!(kind(&t, "error"), Kind::Str);
        assert_eq!(t, reference);
        // CSV to CSV, read back through its sidecar's types.
        let merged_csv = dir.path().join("m.csv");
        merge(&csvs, &merged_csv, Format::Csv).unwrap();
        let meta = input_meta(&merged_csv).unwrap();
        let cols = recorded_columns(&meta).unwrap();
        assert_eq!(
            Table::read_csv(&merged_csv, Some(&cols)).unwrap(),
            reference
        );

        let fails = |inputs: &[PathBuf], out: &Path| -> String {
            let e = merge(inputs, out, Format::Parquet).unwrap_err().to_string();
            assert!(!out.exists(), "{e}");
            assert!(!e.contains('\n'), "{e}");
            e
        };
        let out = dir.path().join("bad.parquet");
        // A word in a numeric column of a CSV shard.
        let text1 = std::fs::read_to_string(&csvs[1]).unwrap();
        let header: Vec<&str> = text1.lines().next().unwrap().split(',').collect();
        let col = header.iter().position(|h| *h == "period").unwrap();
        let mut lines: Vec<String> = text1.lines().map(str::to_string).collect();
        let mut cells: Vec<String> = lines[2].split(',').map(str::to_string).collect();
        cells[col] = "abc".into();
        lines[2] = cells.join(",");
        let bad = dir.path().join("bad1.csv");
        std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
        std::fs::copy(sidecar(&csvs[1]), sidecar(&bad)).unwrap();
        let e = fails(&[csvs[0].clone(), bad.clone()], &out);
        assert!(
            e.contains("bad1.csv")
                && e.contains("line 3")
                && e.contains("period")
                && e.contains("abc"),
            "{e}"
        );
        // The same without the sidecar's types.
        std::fs::write(sidecar(&bad), {
            let mut m = input_meta(&csvs[1]).unwrap();
            m.as_object_mut().unwrap().remove("columns");
            m.to_string()
        })
        .unwrap();
        let e = fails(&[csvs[0].clone(), bad.clone()], &out);
        assert!(
            // Its one value is a word: the column reads as strings, which the merge refuses.
            e.contains("bad1.csv")
                && e.contains("period")
                && e.contains("float64 in")
                && e.contains("but string in"),
            "{e}"
        );
        // Truncated: in the middle of a line, or at a line's end.
        let cut = dir.path().join("cut1.csv");
        std::fs::write(&cut, &text1[..text1.len() - 7]).unwrap();
        std::fs::copy(sidecar(&csvs[1]), sidecar(&cut)).unwrap();
        let e = fails(&[csvs[0].clone(), cut.clone()], &out);
        assert!(e.contains("cut1.csv") && e.contains("truncated"), "{e}");
        let lines: Vec<&str> = text1.lines().collect();
        std::fs::write(&cut, lines[..lines.len() - 1].join("\n") + "\n").unwrap();
        let e = fails(&[csvs[0].clone(), cut.clone()], &out);
        assert!(
            e.contains("cut1.csv") && e.contains("holds 1 rows, but its metadata says 2"),
            "{e}"
        );
        let pq = dir.path().join("cut1.parquet");
        let bytes = std::fs::read(&parquets[1]).unwrap();
        std::fs::write(&pq, &bytes[..bytes.len() / 2]).unwrap();
        let e = fails(&[parquets[0].clone(), pq.clone()], &out);
        assert!(e.starts_with(&pq.display().to_string()), "{e}");
        // A shard missing.
        let e = fails(&parquets[..1], &out);
        assert!(
            e.contains("shard 2/2 of the sweep is missing") && e.contains("--allow-missing"),
            "{e}"
        );
        let m = merge_allowing_missing(&parquets[..1], &out, Format::Parquet).unwrap();
        assert_eq!((m.rows, m.missing), (2, 2));
        // A column that is a number in one input and a word in another.
        let mut t = Table::read(&parquets[1]).unwrap().0;
        let j = t.column("period").unwrap();
        t.columns[j].1 = Kind::Str;
        for r in &mut t.rows {
            r[j] = Cell::Str("x".into());
        }
        let meta = Table::read_schema(&parquets[1]).unwrap().1;
        let odd = dir.path().join("odd.parquet");
        t.write_parquet(&odd, &meta.into_iter().collect::<Vec<_>>())
            .unwrap();
        let e = fails(
            &[parquets[0].clone(), odd],
            &dir.path().join("bad2.parquet"),
        );
        assert!(
            e.contains("column period is float64") && e.contains("odd.parquet"),
            "{e}"
        );
    }

    #[test]
    fn the_ensemble_and_single_engines_give_the_same_metrics() {
        let dir = tempfile::tempdir().unwrap();
        let a = Spec::parse(SPEC, "s.toml", None).unwrap();
        let b = Spec::parse(&format!("engine = \"single\"\n{SPEC}"), "s.toml", None).unwrap();
        let (pa, pb) = (dir.path().join("a.parquet"), dir.path().join("b.parquet"));
        run(&a, &opts(&pa, Shard::default())).unwrap();
        run(&b, &opts(&pb, Shard::default())).unwrap();
        let (ta, tb) = (Table::read(&pa).unwrap().0, Table::read(&pb).unwrap().0);
        let col = |t: &Table, c: &str| -> Vec<Cell> {
            let j = t.column(c).unwrap();
            t.rows.iter().map(|r| r[j].clone()).collect()
        };
        assert_eq!(col(&ta, "all_locked"), col(&tb, "all_locked"));
        for (x, y) in col(&ta, "period").iter().zip(col(&tb, "period")) {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() < 1e-3 * y, "period {x} vs {y}");
        }
    }

    #[test]
    fn noisy_runs_are_reproducible_from_their_seed() {
        let text = "seed = 11\nset = [\"simulation.t_end=100\", \"simulation.samples=201\"]\n[noise]\nstrength = 0.05\nreplicates = 3\n[parameters]\n\"coupling.gap\" = [0.05, 0.06]\n";
        let spec = Spec::parse(text, "s.toml", None).unwrap();
        assert_eq!(spec.total_runs(), 6);
        let all = compute_rows(&spec, &(0..6).collect::<Vec<_>>());
        let again = compute_rows(&Spec::parse(text, "s.toml", None).unwrap(), &[4]);
        assert_eq!(all[4], again[0]);
        let get = |r: &[(String, Cell)], k: &str| r.iter().find(|c| c.0 == k).unwrap().1.clone();
        // Replicates of one point differ (their seeds do); the integrated state is recorded only
        // through the metrics, so compare the run's samples directly too.
        assert_ne!(get(&all[0], "seed"), get(&all[1], "seed"));
        let p = prepare(&spec, spec.run(1), &mut Cache::new()).ok().unwrap();
        let q = prepare(&spec, spec.run(1), &mut Cache::new()).ok().unwrap();
        let r = prepare(&spec, spec.run(2), &mut Cache::new()).ok().unwrap();
        let samples = |x: Prepared| {
            let traj = simulation(&spec, &x).run(&Silent).unwrap().run.trajectory;
            (0..traj.neurons())
                .flat_map(|k| traj.v(k).iter().chain(traj.w(k)))
                .copied()
                .collect::<Vec<f64>>()
        };
        let (a, b, c) = (samples(p), samples(q), samples(r));
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(get(&all[1], "replicate"), Cell::U64(1));
    }

    #[test]
    fn a_bad_run_is_a_row_with_an_error_not_a_failed_sweep() {
        let text = "set = [\"simulation.t_end=50\", \"simulation.samples=101\", \"solver.max_steps=20\"]\n[parameters]\n\"coupling.gap\" = [0.05]\n";
        let spec = Spec::parse(text, "s.toml", None).unwrap();
        let rows = compute_rows(&spec, &[0]);
        let e = rows[0].iter().find(|c| c.0 == "error").unwrap();
        assert!(
            matches!(&e.1, Cell::Str(s) if s.contains("step count budget of 20 steps")),
            "{e:?}"
        );
    }

    /// The metrics on the default metrics grid (every 0.5) agree with those on the model's own
    /// 0.1 grid: the reduced trajectory is a faithful input of the wave analysis.
    #[test]
    fn metrics_on_the_reduced_grid_agree_with_the_full_grid() {
        let body = "[parameters]\n\"coupling.gap\" = [0.03, 0.08]\n";
        let fine = Spec::parse(&format!("[metrics]\ndt = 0\n{body}"), "s.toml", None).unwrap();
        let coarse = Spec::parse(body, "s.toml", None).unwrap();
        assert_eq!(
            coarse.run_model(&coarse.run(0)).unwrap().simulation.samples,
            4001
        );
        assert_eq!(
            fine.run_model(&fine.run(0)).unwrap().simulation.samples,
            20001
        );
        let (a, b) = (compute_rows(&fine, &[0, 1]), compute_rows(&coarse, &[0, 1]));
        for (ra, rb) in a.iter().zip(&b) {
            let get = |r: &[(String, Cell)], k: &str| {
                r.iter()
                    .find(|c| c.0 == k)
                    .map(|c| c.1.clone())
                    .unwrap_or(Cell::Null)
            };
            let mut compared = 0;
            for (k, ca) in ra {
                let cb = get(rb, k);
                let tol = if k == "steps"
                    || k == "rejected_steps"
                    || k == "seed"
                    || k == "run"
                    || k.starts_with("window")
                {
                    continue;
                } else if k.starts_with("amplitude_profile") || k.contains("bending_amplitude") {
                    2e-2 // amplitudes: the muscle filter on a coarser grid (0.9% on an unlocked pair)
                } else if k.contains("sinusoidality") || k.contains("bending_phase") {
                    1e-3
                } else {
                    1e-4 // periods, phases, lags, ratios, wavelengths
                };
                match (ca.as_f64(), cb.as_f64()) {
                    (Some(x), Some(y)) => {
                        assert!(
                            (x - y).abs() <= tol * x.abs().max(1.0),
                            "{k}: {x} (0.1 grid) vs {y} (0.5 grid)"
                        );
                        compared += 1;
                    }
                    _ => assert_eq!(*ca, cb, "{k}"),
                }
            }
            assert!(compared > 100);
        }
    }
}
