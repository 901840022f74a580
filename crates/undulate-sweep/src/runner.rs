//! The runner: runs a spec's runs in parallel, in batches that survive any interruption.
//!
//! * **Order and seeds**: run `i` is [`Spec::run`]`(i)`; its row depends on nothing else (not the
//!   thread, batch, lane or shard that computed it).
//! * **Shards**: `--shard K/N` takes the runs `i` with `i % N == K - 1` (interleaved, so every
//!   shard gets a fair share of cheap and expensive corners of the grid).
//! * **Batches**: the shard's runs are cut into batches of `batch` runs; each finished batch is
//!   written atomically (temporary file, fsync, rename) into `OUT.parts/batch-NNNNNNNN.parquet`.
//!   A rerun of the same command skips the batches whose file exists, so after Ctrl-C or
//!   `kill -9` nothing finished is lost and nothing is computed twice. When every batch is there
//!   they are joined (streaming, one batch in memory) into `OUT`, atomically, and `OUT.parts`
//!   is removed. `OUT.parts/manifest.json` records the spec's fingerprint: resuming with a
//!   changed spec is refused.
//! * **Parallelism**: one worker per thread of rayon's pool (`RAYON_NUM_THREADS`), all pulling
//!   runs from one shared queue of every batch still to do. Each worker keeps an
//!   [`EnsembleSolver`] running ([`LANES`] runs at a time): a lane that finishes a run takes the
//!   next from the queue at once, so no lane waits for the end of a chunk or a batch, and the
//!   main thread writes each batch the moment its last row arrives while the workers go on.
//!   Runs of another network structure or solver settings are put aside and integrated by their
//!   own ensemble next; noisy runs and `engine = "single"` go one at a time. Each finished run is
//!   measured with `undulate_analysis`'s wave metrics, straight from the ensemble's column
//!   buffer (no copy), which then goes back to the lane.

use crate::ensemble::{EnsembleSolver, LANES, Member};
use crate::lesion::Lesioned;
use crate::spec::{Engine, RunPoint, Spec, Value};
use crate::table::{Cell, Kind, ParquetChunks, ParquetSink, Table, union_schema, write_csv_rows};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::time::Instant;
use undulate_analysis::wave::WaveMetrics;
use undulate_core::model::Model;
use undulate_core::network::Network;
use undulate_core::output::AtomicFile;
use undulate_core::solver::{SolveError, SolverSettings};
use undulate_core::system::NetworkSystem;
use undulate_core::trajectory::Trajectory;

/// A runner error: one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SweepError(pub String);

fn err(m: impl Into<String>) -> SweepError {
    SweepError(m.into())
}

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Apache Parquet (Snappy).
    Parquet,
    /// Comma-separated values with a header.
    Csv,
}

/// `--shard K/N`: the `K`-th (1-based) of `N` interleaved parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1..=n.
    pub k: u64,
    /// Number of shards.
    pub n: u64,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { k: 1, n: 1 }
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {s}: expected K/N with 1 <= K <= N, e.g. 3/8");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (u64, u64) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if n == 0 || k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl Shard {
    /// Runs of a sweep of `total` runs in this shard.
    pub fn len(&self, total: u64) -> u64 {
        if total < self.k {
            0
        } else {
            (total - self.k) / self.n + 1
        }
    }
    /// True when the shard has no runs.
    pub fn is_empty(&self, total: u64) -> bool {
        self.len(total) == 0
    }
    /// The global index of the shard's `j`-th run.
    pub fn global(&self, j: u64) -> u64 {
        j * self.n + (self.k - 1)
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
    /// Show a progress bar (on stderr, only on a terminal).
    pub progress: bool,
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

/// The largest sweep (all shards together) run without `--max-runs`: ten million runs, a few
/// hours of a many-core machine, whose index of runs to do takes a few hundred MB.
pub const DEFAULT_MAX_RUNS: u64 = 10_000_000;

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

/// The folder of finished batches beside `out`.
pub fn parts_dir(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".parts");
    PathBuf::from(s)
}

fn batch_path(parts: &Path, b: u64) -> PathBuf {
    parts.join(format!("batch-{b:08}.parquet"))
}

/// The metadata key under which undulate stores its JSON in Parquet files (and the sidecar
/// `OUT.json` holds the same).
pub const META_KEY: &str = "undulate.sweep";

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
                    p.model as u64,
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
        Err(e) => return Err((point, e)),
    };
    let net = match Network::from_model(&model) {
        Ok(n) => n,
        Err(v) => return Err((point, format!("{}: {}: {}", v.key, v.value, v.reason))),
    };
    let lesioned = match point.lesion {
        None => Lesioned {
            network: net,
            at_rest: Vec::new(),
        },
        Some(i) => match spec.lesions[i].apply(&net) {
            Ok(l) => l,
            Err(e) => return Err((point, e)),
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

fn solver_key(m: &Model) -> [u64; 7] {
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

/// Integrates one prepared run that does not go into an ensemble: a noisy run with the
/// stochastic scheme, or any run with the model's own integrator (`engine = "single"`). Ensemble
/// runs are integrated by [`stream_rows`]'s workers.
fn integrate_one(spec: &Spec, r: &Prepared) -> Result<Trajectory, SolveError> {
    let grid = undulate_core::grid_of(&r.model);
    let sys = NetworkSystem::new(&r.lesioned.network);
    let samples = if r.noise > 0.0 {
        let neurons = spec
            .noise
            .neurons
            .iter()
            .filter_map(|n| r.lesioned.network.index_of(n))
            .collect();
        let settings = crate::noise::NoiseSettings {
            strength: r.noise,
            dt: spec.noise.dt,
            neurons,
        };
        crate::noise::solve_noisy(&sys, &r.y0, &grid, &settings, r.point.seed)
    } else {
        let settings = SolverSettings::from(&r.model.solver);
        undulate_core::integrator_of(&r.model).solve(&sys, &r.y0, &grid, &settings)
    };
    samples.map(|s| Trajectory::from_samples(&r.lesioned.network, &s))
}

fn value_cell(v: &Value) -> Cell {
    match v {
        Value::Float(x) => Cell::F64(*x),
        Value::Int(i) => Cell::I64(*i),
        Value::Bool(b) => Cell::Bool(*b),
        Value::Str(s) => Cell::Str(s.clone()),
    }
}

fn identity_cells(spec: &Spec, p: &RunPoint) -> Vec<(String, Cell)> {
    let mut cells = vec![
        ("run".to_string(), Cell::U64(p.index)),
        ("seed".to_string(), Cell::U64(p.seed)),
    ];
    cells.extend(p.params.iter().map(|(k, v)| (k.clone(), value_cell(v))));
    if !spec.lesions.is_empty() {
        cells.push(("lesion".into(), Cell::Str(spec.lesion_name(p))));
    }
    if spec.noise.replicates > 1 {
        cells.push(("replicate".into(), Cell::U64(p.replicate)));
    }
    cells
}

/// The row of one integrated run: its identity, its solver statistics and its metrics.
fn row_of(spec: &Spec, p: &Prepared, res: &Result<Trajectory, SolveError>) -> Vec<(String, Cell)> {
    let mut cells = identity_cells(spec, &p.point);
    match res {
        Err(e) => cells.push(("error".into(), Cell::Str(e.to_string()))),
        Ok(traj) => {
            cells.push(("error".into(), Cell::Null));
            cells.push(("steps".into(), Cell::U64(traj.stats.steps as u64)));
            cells.push((
                "rejected_steps".into(),
                Cell::U64(traj.stats.rejected_steps as u64),
            ));
            let mut m = WaveMetrics::from_run(
                traj,
                &p.lesioned.network,
                &p.model.muscles,
                &spec.metrics.wave,
            );
            if spec.metrics.lyapunov {
                let sys = NetworkSystem::new(&p.lesioned.network);
                let opts = undulate_analysis::lyapunov::BenettinOptions::default();
                match undulate_analysis::lyapunov::benettin(
                    &sys,
                    &p.y0,
                    &opts,
                    undulate_core::integrator_of(&p.model),
                ) {
                    Ok(s) => {
                        m.lyapunov_max = s.exponents.first().copied();
                        cells.push((
                            "lyapunov_std_error".into(),
                            s.std_error.first().map_or(Cell::Null, |x| Cell::F64(*x)),
                        ));
                    }
                    Err(e) => cells.push(("lyapunov_error".into(), Cell::Str(e.to_string()))),
                }
            }
            cells.extend(crate::metrics::cells(&m));
        }
    }
    cells
}

/// The rows of runs `indices` (global indices), in order.
pub fn compute_rows(spec: &Spec, indices: &[u64]) -> Vec<Vec<(String, Cell)>> {
    let mut rows: Vec<Option<Vec<(String, Cell)>>> = vec![None; indices.len()];
    stream_rows(
        spec,
        indices,
        rayon::current_num_threads(),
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
    if p.noise > 0.0 || spec.engine != Engine::Ensemble {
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
    on_row: &mut dyn FnMut(usize, Vec<(String, Cell)>) -> Result<bool, SweepError>,
) -> Result<(), SweepError> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    // Bounded: when the writer falls behind (a busy machine), the workers wait instead of queueing
    // rows without limit, so memory stays flat however many runs there are.
    let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Vec<(String, Cell)>)>(ROWS_IN_FLIGHT);
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, indices.len().max(1)) {
            let tx = tx.clone();
            let (next, stop) = (&next, &stop);
            scope.spawn(move || {
                let send = |j: usize, row: Vec<(String, Cell)>| {
                    // A closed channel means the caller stopped: just drop the row.
                    let _ = tx.send((j, row));
                };
                let mut cache = Cache::new();
                // The next run from the queue, prepared; runs that cannot be prepared become
                // error rows on the way.
                let pull = |cache: &mut Cache| -> Option<(usize, Prepared)> {
                    loop {
                        if stop.load(Ordering::Relaxed) {
                            return None;
                        }
                        let j = next.fetch_add(1, Ordering::Relaxed);
                        let &i = indices.get(j)?;
                        match prepare(spec, spec.run(i), cache) {
                            Ok(p) => return Some((j, p)),
                            Err((point, e)) => {
                                let mut cells = identity_cells(spec, &point);
                                cells.push(("error".into(), Cell::Str(e)));
                                send(j, cells);
                            }
                        }
                    }
                };
                let mut aside: std::collections::VecDeque<(usize, Prepared)> = Default::default();
                loop {
                    let Some((j, p)) = aside.pop_front().or_else(|| pull(&mut cache)) else {
                        break;
                    };
                    let Some((member, key)) = ensemble_kind(spec, &p) else {
                        send(j, row_of(spec, &p, &integrate_one(spec, &p)));
                        continue;
                    };
                    let m = &p.model;
                    let grid = undulate_core::grid_of(m);
                    let mut solver = EnsembleSolver::new(
                        member.structure.clone(),
                        grid,
                        m.solver.rtol,
                        m.solver.atol,
                    );
                    solver.max_step = m.solver.max_step;
                    solver.max_steps = m.solver.max_steps;
                    let same = |q: &Prepared| {
                        ensemble_kind(spec, q)
                            .is_some_and(|(mq, kq)| mq.structure == member.structure && kq == key)
                    };
                    // The runs in flight, by position, for their rows.
                    let live = std::cell::RefCell::new(HashMap::new());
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
                                let (j, q) = pull(&mut cache)?;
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
                    let mut times = grid.times();
                    solver.solve_stream_columns(&mut source, |j, res| {
                        let p = live.borrow_mut().remove(&j).expect("a run in flight");
                        let names = p
                            .lesioned
                            .network
                            .neurons
                            .iter()
                            .map(|x| x.name.clone())
                            .collect();
                        match res {
                            Ok(c) => {
                                let t = std::mem::take(&mut times);
                                let traj = Ok(Trajectory::from_columns(t, names, c.y, c.stats));
                                send(j, row_of(spec, &p, &traj));
                                let (t, columns) = traj.expect("ok").into_parts();
                                times = t;
                                Some(columns)
                            }
                            Err(e) => {
                                send(j, row_of(spec, &p, &Err(e)));
                                None
                            }
                        }
                    });
                }
            });
        }
        drop(tx);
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
    })
}

fn manifest(spec: &Spec, shard: Shard) -> serde_json::Value {
    serde_json::json!({
        "fingerprint": spec.fingerprint(),
        "shard": shard.to_string(),
        "runs": shard.len(spec.total_runs()),
        "batch": spec.batch,
    })
}

/// The integrator name recorded in outputs.
pub fn integrator_name(spec: &Spec) -> String {
    match spec.engine {
        Engine::Ensemble => {
            format!("undulate ensemble dopri5 x{LANES} (stochastic Heun for noisy runs)")
        }
        Engine::Single => "the model's [solver] (stochastic Heun for noisy runs)".to_string(),
    }
}

fn metadata(
    spec: &Spec,
    opts: &Options,
    shard: Option<Shard>,
    runs_in_file: u64,
) -> serde_json::Value {
    serde_json::json!({
        "provenance": opts.provenance,
        "spec_fingerprint": spec.fingerprint(),
        "spec": spec.text,
        "total_runs": spec.total_runs(),
        "shard": shard.map(|s| s.to_string()),
        "runs_in_file": runs_in_file,
        "parameters": spec.parameter_keys(),
        "integrator": integrator_name(spec),
    })
}

/// The lock file beside an output (`OUT.lock`).
pub fn lock_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".lock");
    PathBuf::from(s)
}

/// The lock file this process holds, for [`remove_held_lock`].
fn held() -> &'static std::sync::Mutex<Option<PathBuf>> {
    static HELD: std::sync::OnceLock<std::sync::Mutex<Option<PathBuf>>> =
        std::sync::OnceLock::new();
    HELD.get_or_init(Default::default)
}

/// Removes the lock file this process holds, if any (for a signal handler about to end the
/// process; the lock itself ends with the process).
pub fn remove_held_lock() {
    let h = held().lock().unwrap_or_else(|e| e.into_inner());
    if let Some(p) = h.as_ref() {
        let _ = std::fs::remove_file(p);
    }
}

/// An advisory lock (`flock`) on `OUT.lock`, held while a sweep writes `OUT`, its batches and
/// its sidecar: a second sweep on the same output fails at once instead of racing. The kernel
/// releases it when the process ends, however it ends; the file itself is removed on drop and
/// the text in it (the holder's process id and command line) is only for the error message.
struct OutLock {
    path: PathBuf,
    _file: std::fs::File,
    since: std::time::SystemTime,
}

impl OutLock {
    fn acquire(out: &Path) -> Result<OutLock, SweepError> {
        use std::io::Write;
        let path = lock_path(out);
        let io = |e: std::io::Error| err(format!("cannot lock {}: {e}", path.display()));
        loop {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let holder = std::fs::read_to_string(&path).unwrap_or_default();
                    let holder = holder.trim();
                    return Err(err(format!(
                        "{} is being written by another sweep ({}, holding {}); wait for it to finish or use another --out",
                        out.display(),
                        if holder.is_empty() {
                            "a process that has not yet said who it is"
                        } else {
                            holder
                        },
                        path.display()
                    )));
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
            }
            // The holder before us removes the file as it finishes: if it did so after we opened
            // it, we hold a lock on a removed file, and must lock the one now at `path`.
            #[cfg(unix)]
            {
                use std::os::unix::fs::MetadataExt;
                let mine = file.metadata().map_err(io)?;
                match std::fs::metadata(&path) {
                    Ok(now) if now.ino() == mine.ino() && now.dev() == mine.dev() => {}
                    _ => continue,
                }
            }
            let since = std::time::SystemTime::now();
            let who = format!(
                "process {}: {}",
                std::process::id(),
                std::env::args().collect::<Vec<_>>().join(" ")
            );
            file.set_len(0).map_err(io)?;
            file.write_all(who.as_bytes()).map_err(io)?;
            *held().lock().unwrap_or_else(|e| e.into_inner()) = Some(path.clone());
            return Ok(OutLock {
                path,
                _file: file,
                since,
            });
        }
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        // Removed while still locked; the file is closed (and unlocked) right after.
        let _ = std::fs::remove_file(&self.path);
        *held().lock().unwrap_or_else(|e| e.into_inner()) = None;
    }
}

/// Whether `out` holds the finished result of `spec`'s `shard`: `Ok(true)` when it does,
/// `Ok(false)` when `out` does not exist, an error naming what it holds otherwise.
fn finished_here(spec: &Spec, shard: Shard, out: &Path) -> Result<bool, SweepError> {
    match std::fs::metadata(out) {
        Err(_) => return Ok(false),
        Ok(m) if m.is_dir() => {
            return Err(err(format!(
                "--out {}: is a folder; name a results file (e.g. {})",
                out.display(),
                out.join("results.parquet").display()
            )));
        }
        Ok(_) => {}
    }
    let hint = "use --force to replace it, or another --out";
    let meta = input_meta(out).map_err(|e| {
        err(format!(
            "{} exists and is not a sweep's results ({e}); {hint}",
            out.display()
        ))
    })?;
    let fp = spec.fingerprint();
    let same_spec = meta["spec_fingerprint"].as_str() == Some(fp.as_str());
    let same_shard = meta["shard"].as_str() == Some(shard.to_string().as_str());
    if same_spec && same_shard {
        return Ok(true);
    }
    Err(err(format!(
        "{} holds the finished results of {} (spec fingerprint {}, shard {}), not of this one (spec fingerprint {fp}, shard {shard}); {hint}",
        out.display(),
        if same_spec {
            "another shard of this sweep"
        } else {
            "another sweep"
        },
        meta["spec_fingerprint"],
        meta["shard"],
    )))
}

/// Checks what can be checked of a sweep before any work: its size against `max_runs`, and that
/// `out` names a file. [`run`] checks this too; the CLI calls it before saying what it will do.
pub fn check(spec: &Spec, opts: &Options) -> Result<(), SweepError> {
    let total = spec.total_runs();
    if total > opts.max_runs {
        return Err(err(format!(
            "{}: {total} runs is more than the {} runs a sweep may have (--max-runs; the default is {DEFAULT_MAX_RUNS}); shrink the grid or raise --max-runs",
            spec.origin, opts.max_runs
        )));
    }
    if opts.out.is_dir() || opts.out.as_os_str().to_string_lossy().ends_with('/') {
        return Err(err(format!(
            "--out {}: is a folder; name a results file (e.g. {})",
            opts.out.display(),
            opts.out.join("results.parquet").display()
        )));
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
    let want = manifest(spec, shard);
    let manifest_path = parts.join("manifest.json");
    if parts.exists() {
        let have: serde_json::Value = std::fs::read_to_string(&manifest_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or_else(|| {
                err(format!(
                    "{} exists but has no readable manifest.json; remove it to start over",
                    parts.display()
                ))
            })?;
        if have != want {
            return Err(err(format!(
                "{} holds batches of another sweep or shard ({}), not of this one ({}); use the same spec and --shard to resume, or remove it to start over",
                parts.display(),
                have,
                want
            )));
        }
        // Leftovers of writes that were interrupted (never renamed into place).
        for e in std::fs::read_dir(&parts)
            .map_err(|e| err(format!("{}: {e}", parts.display())))?
            .flatten()
        {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with('.') && name.ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    } else {
        std::fs::create_dir_all(&parts)
            .map_err(|e| err(format!("cannot create {}: {e}", parts.display())))?;
        undulate_core::output::write_json(&manifest_path, &want).map_err(|e| err(e.to_string()))?;
    }
    let batches = count.div_ceil(spec.batch);
    let done: Vec<bool> = (0..batches)
        .map(|b| batch_path(&parts, b).exists())
        .collect();
    let resumed: u64 = (0..batches)
        .filter(|&b| done[b as usize])
        .map(|b| (count - b * spec.batch).min(spec.batch))
        .sum();
    let bar = if opts.progress {
        indicatif::ProgressBar::new(count)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} runs  {per_sec}  ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_position(resumed);
    bar.tick();
    let mut computed = 0;
    let mut failed = 0;
    let mut written = 0;
    // Every run of the batches still to do, in order, streamed through one pool of workers;
    // each batch is written as soon as its last row arrives, while the workers go on.
    let todo: Vec<u64> = (0..batches).filter(|&b| !done[b as usize]).collect();
    let mut positions: Vec<(u64, u64)> = Vec::new(); // (batch, shard-local run)
    for &b in &todo {
        let lo = b * spec.batch;
        let hi = (lo + spec.batch).min(count);
        positions.extend((lo..hi).map(|j| (b, j)));
    }
    let indices: Vec<u64> = positions.iter().map(|&(_, j)| shard.global(j)).collect();
    let mut pending: HashMap<u64, Vec<Option<Vec<(String, Cell)>>>> = HashMap::new();
    let mut stopped = false;
    if opts.max_batches.is_some_and(|m| m == 0) && !todo.is_empty() {
        stopped = true;
    } else {
        stream_rows(
            spec,
            &indices,
            rayon::current_num_threads(),
            &mut |k, row| {
                let (b, j) = positions[k];
                let lo = b * spec.batch;
                let size = ((lo + spec.batch).min(count) - lo) as usize;
                let slots = pending.entry(b).or_insert_with(|| vec![None; size]);
                slots[(j - lo) as usize] = Some(row);
                bar.inc(1);
                if opts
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
                let mut table = Table::default();
                for r in rows.into_iter().flatten() {
                    if r.iter().any(|(k, c)| k == "error" && *c != Cell::Null) {
                        failed += 1;
                    }
                    table.push_row(r);
                }
                table.sort_columns(&spec.parameter_keys());
                computed += size as u64;
                table
                    .write_parquet(&batch_path(&parts, b), &[])
                    .map_err(|e| err(e.to_string()))?;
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
        bar.abandon();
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
    bar.finish_and_clear();
    // Every batch is there: join them into the output.
    let files: Vec<PathBuf> = (0..batches).map(|b| batch_path(&parts, b)).collect();
    let meta = metadata(spec, opts, Some(shard), count);
    failed = join(
        &files,
        &opts.out,
        opts.format,
        &spec.parameter_keys(),
        &meta,
    )?;
    std::fs::remove_dir_all(&parts)
        .map_err(|e| err(format!("cannot remove {}: {e}", parts.display())))?;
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

/// The sidecar JSON beside an output (`OUT.json`): the same metadata as inside the Parquet file.
pub fn sidecar(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".json");
    PathBuf::from(s)
}

/// Joins Parquet batch files (already in run order, disjoint) into `out`; returns the number of
/// rows with an error.
fn join(
    files: &[PathBuf],
    out: &Path,
    format: Format,
    params: &[String],
    meta: &serde_json::Value,
) -> Result<u64, SweepError> {
    let schemas: Vec<Vec<(String, Kind)>> = files
        .iter()
        .map(|f| Table::read_schema(f).map(|s| s.0))
        .collect::<Result<_, _>>()
        .map_err(|e| err(e.to_string()))?;
    let schema = union_schema(schemas.iter().map(|s| s.as_slice()), params);
    let meta_text = serde_json::to_string(meta).unwrap_or_default();
    let mut sink = Sink::create(out, format, &schema, &meta_text)?;
    let mut failed = 0;
    for f in files {
        let mut m = BTreeMap::new();
        for chunk in ParquetChunks::open(f, &mut m).map_err(|e| err(e.to_string()))? {
            let chunk = chunk.map_err(|e| err(e.to_string()))?;
            if let Some(j) = chunk.column("error") {
                failed += chunk.rows.iter().filter(|r| r[j] != Cell::Null).count() as u64;
            }
            sink.write(&chunk)?;
        }
    }
    sink.finish()?;
    undulate_core::output::write_json(&sidecar(out), &with_columns(meta, format, &schema))
        .map_err(|e| err(e.to_string()))?;
    Ok(failed)
}

/// A Parquet or CSV output being written, renamed into place when finished.
enum Sink {
    Parquet(ParquetSink),
    Csv {
        file: AtomicFile,
        schema: Vec<(String, Kind)>,
    },
}

impl Sink {
    fn create(
        out: &Path,
        format: Format,
        schema: &[(String, Kind)],
        meta: &str,
    ) -> Result<Sink, SweepError> {
        match format {
            Format::Parquet => Ok(Sink::Parquet(
                ParquetSink::create(out, schema, &[(META_KEY.to_string(), meta.to_string())])
                    .map_err(|e| err(e.to_string()))?,
            )),
            Format::Csv => {
                let mut file = AtomicFile::create(out).map_err(|e| err(e.to_string()))?;
                let header = Table {
                    columns: schema.to_vec(),
                    rows: vec![],
                };
                write_csv_rows(&mut file, &header, true)
                    .map_err(|e| err(format!("{}: {e}", out.display())))?;
                Ok(Sink::Csv {
                    file,
                    schema: schema.to_vec(),
                })
            }
        }
    }
    fn write(&mut self, t: &Table) -> Result<(), SweepError> {
        match self {
            Sink::Parquet(p) => p.write(t).map_err(|e| err(e.to_string())),
            Sink::Csv { file, schema } => {
                let mut t = t.clone();
                t.conform(schema);
                write_csv_rows(file, &t, false)
                    .map_err(|e| err(format!("{}: {e}", file.dest().display())))
            }
        }
    }
    fn finish(self) -> Result<(), SweepError> {
        match self {
            Sink::Parquet(p) => p.finish().map_err(|e| err(e.to_string())),
            Sink::Csv { file, .. } => file.commit().map_err(|e| err(e.to_string())),
        }
    }
}

/// What a merge did.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeSummary {
    /// Rows written.
    pub rows: u64,
    /// Runs of the sweep that no input holds.
    pub missing: u64,
}

/// The sweep metadata of a results file: inside a Parquet file (an unreadable one is an error
/// about that file), else in its sidecar `OUT.json`.
fn input_meta(path: &Path) -> Result<serde_json::Value, SweepError> {
    let inside = if crate::table::is_csv(path) {
        None
    } else {
        let (_, m) = Table::read_schema(path).map_err(|e| err(e.to_string()))?;
        m.get(META_KEY).cloned()
    };
    let text = match inside {
        Some(t) => t,
        None => std::fs::read_to_string(sidecar(path)).map_err(|e| {
            err(format!(
                "{}: no sweep metadata (and {}: {e})",
                path.display(),
                sidecar(path).display()
            ))
        })?,
    };
    serde_json::from_str(&text).map_err(|e| {
        err(format!(
            "{}: unreadable sweep metadata: {e}",
            path.display()
        ))
    })
}

/// The column types a CSV's sidecar records (`columns`), if it does.
fn recorded_columns(meta: &serde_json::Value) -> Option<Vec<(String, Kind)>> {
    meta["columns"]
        .as_array()?
        .iter()
        .map(|c| {
            let name = c.get(0)?.as_str()?;
            Some((name.to_string(), Kind::from_name(c.get(1)?.as_str()?)?))
        })
        .collect()
}

/// The metadata of an output (sidecar and Parquet alike), with the column types for a CSV
/// output's sidecar.
fn with_columns(
    meta: &serde_json::Value,
    format: Format,
    schema: &[(String, Kind)],
) -> serde_json::Value {
    let mut m = meta.clone();
    if format == Format::Csv {
        m["columns"] = schema
            .iter()
            .map(|(n, k)| serde_json::json!([n, k.name()]))
            .collect();
    }
    m
}

/// Joins the outputs of the shards of one sweep into `out` (rows in run order). Inputs must come
/// from the same spec and together hold every run of it; a run found in two inputs, a shard or
/// run missing, a truncated input and a cell of the wrong type are errors naming the file, and
/// no output is written.
pub fn merge(inputs: &[PathBuf], out: &Path, format: Format) -> Result<MergeSummary, SweepError> {
    merge_inputs(inputs, out, format, false)
}

/// [`merge`], but runs of the sweep in no input are only counted in [`MergeSummary::missing`]
/// (`sweep merge --allow-missing`).
pub fn merge_allowing_missing(
    inputs: &[PathBuf],
    out: &Path,
    format: Format,
) -> Result<MergeSummary, SweepError> {
    merge_inputs(inputs, out, format, true)
}

fn merge_inputs(
    inputs: &[PathBuf],
    out: &Path,
    format: Format,
    allow_missing: bool,
) -> Result<MergeSummary, SweepError> {
    if inputs.is_empty() {
        return Err(err("merge: no input files"));
    }
    let metas: Vec<serde_json::Value> = inputs
        .iter()
        .map(|p| input_meta(p))
        .collect::<Result<_, _>>()?;
    let fp = &metas[0]["spec_fingerprint"];
    for (p, m) in inputs.iter().zip(&metas) {
        if &m["spec_fingerprint"] != fp {
            return Err(err(format!(
                "{}: from another sweep (spec fingerprint {} vs {} of {})",
                p.display(),
                m["spec_fingerprint"],
                fp,
                inputs[0].display()
            )));
        }
    }
    let params: Vec<String> = metas[0]["parameters"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    let total = metas[0]["total_runs"].as_u64().unwrap_or(0);
    // Shards of one sweep: every one of them must be there.
    let shards: Vec<Option<Shard>> = metas
        .iter()
        .map(|m| m["shard"].as_str().and_then(|s| s.parse().ok()))
        .collect();
    for (i, s) in shards.iter().enumerate() {
        if let Some(s) = s
            && let Some(j) = shards[..i].iter().position(|t| t == &Some(*s))
        {
            return Err(err(format!(
                "shard {s} is in both {} and {} (duplicated shard?)",
                inputs[j].display(),
                inputs[i].display()
            )));
        }
    }
    if !allow_missing
        && let Some(Some(first)) = shards.first()
        && shards.iter().all(|s| s.is_some_and(|s| s.n == first.n))
    {
        let missing: Vec<String> = (1..=first.n)
            .filter(|k| !shards.iter().any(|s| s.is_some_and(|s| s.k == *k)))
            .take(20)
            .map(|k| format!("{k}/{}", first.n))
            .collect();
        if !missing.is_empty() {
            return Err(err(format!(
                "merge: shard{} {} of the sweep {} missing (the inputs are shards {}); add {}, or use --allow-missing to merge what is there",
                if missing.len() > 1 { "s" } else { "" },
                missing.join(", "),
                if missing.len() > 1 { "are" } else { "is" },
                shards
                    .iter()
                    .flatten()
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                if missing.len() > 1 { "them" } else { "it" },
            )));
        }
    }
    // CSV inputs: the whole table (read once, with the types their sidecar records), checked to
    // end with a newline (every line undulate writes does: a file that does not was cut short).
    let mut csv_tables: Vec<Option<Table>> = Vec::with_capacity(inputs.len());
    for (p, m) in inputs.iter().zip(&metas) {
        if !crate::table::is_csv(p) {
            csv_tables.push(None);
            continue;
        }
        let cols = recorded_columns(m);
        let t = Table::read_csv(p, cols.as_deref()).map_err(|e| err(e.to_string()))?;
        let bytes = std::fs::read(p).map_err(|e| err(format!("{}: {e}", p.display())))?;
        if bytes.last().is_some_and(|&b| b != b'\n') {
            return Err(err(format!(
                "{}: the last line does not end with a newline (a truncated file?)",
                p.display()
            )));
        }
        csv_tables.push(Some(t));
    }
    // Every input's columns, and those whose type it tells: in a CSV without recorded types, a
    // column without any value says nothing of its type.
    let mut all_columns: Vec<(String, Kind)> = Vec::new();
    let mut schemas: Vec<Vec<(String, Kind)>> = Vec::with_capacity(inputs.len());
    for ((p, t), m) in inputs.iter().zip(&csv_tables).zip(&metas) {
        let s = match t {
            Some(t) => {
                all_columns.extend(t.columns.iter().cloned());
                let recorded = recorded_columns(m).is_some();
                t.columns
                    .iter()
                    .enumerate()
                    .filter(|(j, c)| {
                        recorded
                            || crate::table::fixed_kind(&c.0).is_some()
                            || t.rows.iter().any(|r| r[*j] != Cell::Null)
                    })
                    .map(|(_, c)| c.clone())
                    .collect()
            }
            None => Table::read_schema(p)
                .map(|s| s.0)
                .map_err(|e| err(e.to_string()))?,
        };
        schemas.push(s);
    }
    // A column's type is the same in every input (integers widen to floats): a column that is
    // a number in one input and a word in another is an error.
    for (i, s) in schemas.iter().enumerate() {
        for (name, kind) in s {
            for (j, other) in schemas[..i].iter().enumerate() {
                if let Some((_, k)) = other.iter().find(|c| &c.0 == name)
                    && k != kind
                    && (*k == Kind::Str
                        || *kind == Kind::Str
                        || *k == Kind::Bool
                        || *kind == Kind::Bool)
                {
                    return Err(err(format!(
                        "column {name} is {} in {} but {} in {}",
                        k.name(),
                        inputs[j].display(),
                        kind.name(),
                        inputs[i].display()
                    )));
                }
            }
        }
    }
    let untyped: Vec<(String, Kind)> = all_columns
        .into_iter()
        .filter(|c| !schemas.iter().flatten().any(|d| d.0 == c.0))
        .collect();
    let schema = union_schema(
        schemas
            .iter()
            .map(|s| s.as_slice())
            .chain(std::iter::once(untyped.as_slice())),
        &params,
    );
    let run_col = schema
        .iter()
        .position(|c| c.0 == "run")
        .ok_or_else(|| err("merge: the inputs have no `run` column"))?;

    // A k-way merge on `run`: every input is in run order; memory holds one chunk per input.
    struct Cursor {
        chunks: Box<dyn Iterator<Item = Result<Table, crate::table::TableError>>>,
        rows: std::collections::VecDeque<Vec<Cell>>,
    }
    let mut cursors: Vec<Cursor> = Vec::new();
    for (p, t) in inputs.iter().zip(csv_tables) {
        let chunks: Box<dyn Iterator<Item = _>> = if let Some(t) = t {
            Box::new(std::iter::once(Ok(t)))
        } else {
            let mut m = BTreeMap::new();
            Box::new(ParquetChunks::open(p, &mut m).map_err(|e| err(e.to_string()))?)
        };
        cursors.push(Cursor {
            chunks,
            rows: Default::default(),
        });
    }
    let run_of = |r: &Vec<Cell>| match r[run_col] {
        Cell::U64(x) => Some(x),
        Cell::I64(x) if x >= 0 => Some(x as u64),
        _ => None,
    };
    let meta = serde_json::json!({
        "provenance": metas[0]["provenance"],
        "spec_fingerprint": fp,
        "spec": metas[0]["spec"],
        "total_runs": total,
        "shard": null,
        "merged_from": inputs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "parameters": params,
        "integrator": metas[0]["integrator"],
    });
    let mut sink = Sink::create(
        out,
        format,
        &schema,
        &serde_json::to_string(&meta).unwrap_or_default(),
    )?;
    let mut per_input = vec![0u64; inputs.len()];
    let mut pending = Table {
        columns: schema.clone(),
        rows: Vec::new(),
    };
    let mut rows = 0u64;
    let mut last: Option<(u64, usize)> = None;
    loop {
        for (ci, c) in cursors.iter_mut().enumerate() {
            while c.rows.is_empty() {
                match c.chunks.next() {
                    None => break,
                    Some(t) => {
                        let mut t = t.map_err(|e| err(e.to_string()))?;
                        t.conform(&schema);
                        c.rows.extend(t.rows);
                    }
                }
            }
            if let Some(r) = c.rows.front()
                && run_of(r).is_none()
            {
                return Err(err(format!(
                    "{}: a row without a run index",
                    inputs[ci].display()
                )));
            }
        }
        let best = cursors
            .iter()
            .enumerate()
            .filter_map(|(i, c)| c.rows.front().and_then(run_of).map(|r| (r, i)))
            .min();
        let Some((run, i)) = best else { break };
        if let Some((prev, pi)) = last
            && prev == run
        {
            return Err(err(format!(
                "run {run} is in both {} and {} (duplicated shard?)",
                inputs[pi].display(),
                inputs[i].display()
            )));
        }
        last = Some((run, i));
        per_input[i] += 1;
        pending
            .rows
            .push(cursors[i].rows.pop_front().expect("front exists"));
        rows += 1;
        if pending.rows.len() >= 4096 {
            sink.write(&pending)?;
            pending.rows.clear();
        }
    }
    sink.write(&pending)?;
    for ((p, m), n) in inputs.iter().zip(&metas).zip(&per_input) {
        if let Some(want) = m["runs_in_file"].as_u64()
            && *n != want
        {
            return Err(err(format!(
                "{}: holds {n} rows, but its metadata says {want} (a truncated file?)",
                p.display()
            )));
        }
    }
    if !allow_missing && rows < total {
        return Err(err(format!(
            "merge: the inputs hold {rows} of the sweep's {total} runs ({} missing: a shard missing or unfinished?); add it, or use --allow-missing to merge what is there",
            total - rows
        )));
    }
    sink.finish()?;
    undulate_core::output::write_json(&sidecar(out), &with_columns(&meta, format, &schema))
        .map_err(|e| err(e.to_string()))?;
    Ok(MergeSummary {
        rows,
        missing: total.saturating_sub(rows),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: &str = "set = [\"simulation.t_end=300\", \"simulation.samples=601\"]\nbatch = 5\n[parameters]\n\"coupling.gap\" = { from = 0.03, to = 0.07, step = 0.01 }\n\"coupling.head_inhibition\" = [-0.15, -0.25]\n";

    fn opts(out: &Path, shard: Shard) -> Options {
        Options {
            out: out.to_path_buf(),
            format: Format::Parquet,
            shard,
            progress: false,
            provenance: serde_json::json!({}),
            max_batches: None,
            cancel: None,
            force: false,
            max_runs: DEFAULT_MAX_RUNS,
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
            stream_rows(&spec, &indices, threads, &mut |j, row| {
                assert!(rows[j].is_none(), "row {j} twice");
                rows[j] = Some(row);
                Ok(true)
            })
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
        stream_rows(&spec, &indices, 2, &mut |_, _| {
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
            let traj = integrate_one(&spec, &x).unwrap();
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
            matches!(&e.1, Cell::Str(s) if s.contains("gave up")),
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
