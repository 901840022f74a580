//! # undulate-fit
//!
//! `undulate fit`: estimates model parameters from measurements. A fit spec ([`spec`]) names
//! the model, the free keys with their bounds, the targets (metrics of `analyze`, of the
//! breadboard scope setup of `circuit compare` or of `circuit experiment`, each with a value
//! and an uncertainty, or a measured trace against a model channel) and the optimiser's budget and seed; [`run`] searches
//! the bounded box for the smallest chi-square ([`eval`]) and writes, atomically, `fit.json`
//! (the best parameters with uncertainties, the objective, the targets against the fit, the
//! provenance), `model.toml` (the fitted model) and `fit.png` (data against fit, drawn by
//! [`undulate_render::fit`]). docs/fit.md is the user's reference.
//!
//! **The optimiser is CMA-ES from the `cmaes` crate.** Of the maintained derivative-free crates,
//! `cmaes` (a complete CMA-ES with the standard termination criteria) and `argmin` (particle
//! swarm, Nelder-Mead) were the candidates. The objectives here are smooth but badly scaled and
//! correlated (a neuron's period depends on the product `R4 C2`; couplings and excitabilities
//! trade off), which is what CMA-ES is made for: it learns the covariance of the search, is
//! invariant to rotations and scalings of the parameters, and needs no gradient. Nelder-Mead is
//! local, and particle swarm converges slowly on such valleys. `cmaes` is also reproducible from
//! a seed (its sampler is a seeded ChaCha generator, the population is drawn sequentially).
//!
//! **A generation in ensembles.** Candidates are evaluated a generation at a time through
//! [`eval::evaluate_many`]: the ensemble integrator, eight candidates to an ensemble, the
//! ensembles in parallel (its module docs say which models it takes and which integrator the
//! others use; `fit.json`'s `optimizer.integrator` names it). `cmaes` has no ask-and-tell
//! interface (it calls the objective once per candidate), so each generation is found by
//! replay: a fresh search from the seed is run with every objective known so far taken from
//! the cache; the first generation that asks for unknown candidates is stopped there (its
//! candidates are recorded, not evaluated), the candidates are evaluated together, and the
//! search is replayed again. The search is deterministic, so a replay asks for the same
//! candidates in the same order and reaches the same state bit for bit; replaying costs only
//! the optimiser's own arithmetic, a small fraction of one simulation per generation.
//!
//! **Bounds.** The search runs in bound-scaled coordinates: each parameter's range is `[0, 1]`,
//! and a candidate outside is reflected back in (a triangle wave), so every candidate the
//! optimiser draws is a valid one and the map is the identity inside the box.
//!
//! **Resume.** Every finished generation updates `fit.checkpoint.json` in the output folder
//! (atomically): the spec's fingerprint and every evaluated candidate with its objective, bit
//! for bit. `--resume` fills the cache the replay reads from the checkpoint, so a resumed fit
//! asks for the same candidates and ends exactly where an uninterrupted one does.
//!
//! **Polish.** The search's best point is polished by Levenberg-Marquardt on the normalised
//! residuals (chi-square is a sum of squares): CMA-ES finds the basin, least squares its floor.
//!
//! **Uncertainty.** At the optimum, the curvature of chi-square in the scaled coordinates is
//! taken by central finite differences, with a step per parameter shortened until chi-square
//! rises by about [`CURVATURE_RISE`] along it. The uncertainties come from the Gauss-Newton
//! curvature `2 J^T J` (`J` the residuals' Jacobian at those steps): its inverse, scaled back to
//! each key's units, is the covariance of the estimate for Gaussian errors (the inverse Fisher
//! information, as SciPy's `curve_fit` reports). The full finite-difference Hessian `H` is
//! recorded beside it (`covariance_hessian`, `2 H^-1`): it adds the residuals' own curvature,
//! which for a relaxation oscillator's sharp spikes makes it noisy where parameters are strongly
//! correlated (on the four-parameter synthetic test its uncertainties came out up to ten times
//! narrower than the Gauss-Newton ones and put two true values three of them away, while the
//! Gauss-Newton ones covered every true value within one). A curvature that is not
//! positive definite (a parameter the targets do not determine) gives no uncertainty, and
//! `fit.json` says so.
//!
//! ```no_run
//! use undulate_fit::{Options, run, spec::FitSpec};
//! let spec = FitSpec::load("fits/synthetic.toml".as_ref()).unwrap();
//! if let undulate_fit::Summary::Done { record, .. } = run(&spec, &Options::new("out".into())).unwrap() {
//!     println!("chi2 = {}", record.objective);
//! }
//! ```

pub mod eval;
pub mod spec;

use crate::eval::{Outcome, Prediction, evaluate};
use crate::spec::{FitSpec, TargetKind};
use cmaes::{CMAESOptions, DVector};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use undulate_core::output::{OutputSet, Provenance, write_atomic, write_json};
use undulate_core::progress::{Phase, Progress};
use undulate_render::fit::{FitMetric, FitPanel, FitSeries, write_fit_png};

/// The objective of a candidate that cannot be evaluated (the solve failed, a metric is
/// undefined): far above any chi-square of a candidate that can, so the search leaves it.
pub const FAILED_OBJECTIVE: f64 = 1e30;

/// The rise of chi-square the curvature's finite-difference steps aim at (two standard
/// uncertainties): see [`run`].
pub const CURVATURE_RISE: f64 = 4.0;

/// The checkpoint's file name in the output folder.
pub const CHECKPOINT: &str = "fit.checkpoint.json";

/// Every file a fit writes into its folder, the descriptor (`fit.json`) first: the order in which
/// `--force` removes another spec's fit.
pub const FIT_FILES: [&str; 4] = ["fit.json", "model.toml", "fit.png", CHECKPOINT];

/// The head of a checkpoint file: `{"fnv1a":"HASH","checkpoint":BODY}` where HASH is
/// [`undulate_core::fingerprint::fnv1a_hex`] of BODY's exact bytes, so that any change to the
/// file (a truncation, an edited objective) is found before its numbers are used.
const CHECKSUM_HEAD: &str = "{\"fnv1a\":\"";
const CHECKSUM_SEP: &str = "\",\"checkpoint\":";

/// Why a fit stopped.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The spec's model cannot be evaluated where the search starts (or, for a condition the
    /// fit reports on, at the fitted values).
    #[error("{origin}: the model at the start values cannot be evaluated: {source}")]
    Start {
        /// The spec.
        origin: String,
        /// Why.
        source: eval::EvalError,
    },
    /// The best candidate the search found no longer evaluates.
    #[error(
        "{origin}: the model at the start values cannot be evaluated: the best candidate no \
         longer evaluates: {source}"
    )]
    Best {
        /// The spec.
        origin: String,
        /// Why.
        source: eval::EvalError,
    },
    /// The checkpoint is unreadable or belongs to another spec.
    #[error("{path}: {message}")]
    Checkpoint {
        /// The checkpoint file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The output folder holds the fit of another spec (or one whose spec cannot be told).
    #[error("{path}: {message}; choose another folder with -o, or pass --force to replace it")]
    Folder {
        /// The folder.
        path: String,
        /// Whose fit it holds.
        message: String,
    },
    /// The optimiser refused its options.
    #[error("optimizer: {0}")]
    Optimizer(String),
    /// An output could not be written.
    #[error(transparent)]
    Output(#[from] undulate_core::output::OutputError),
    /// The figure could not be drawn.
    #[error(transparent)]
    Render(#[from] undulate_render::RenderError),
}

/// How to run a fit.
#[derive(Debug, Clone)]
pub struct Options {
    /// The output folder.
    pub out: PathBuf,
    /// Continue from the folder's checkpoint.
    pub resume: bool,
    /// Stop (checkpointed) after this many generations in this invocation, to continue later
    /// with `resume`.
    pub stop_after: Option<usize>,
    /// Replace the fit of another spec found in the folder (its files are removed first).
    pub force: bool,
}

impl Options {
    /// Defaults: no resume, no stop.
    pub fn new(out: PathBuf) -> Self {
        Options {
            out,
            resume: false,
            stop_after: None,
            force: false,
        }
    }
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Checkpoint {
    spec_fingerprint: String,
    /// The spec file, for the message that refuses another spec's folder.
    #[serde(default)]
    spec: String,
    seed: u64,
    generations: usize,
    /// `(scaled candidate, objective)`, sorted by the candidate's bits.
    evaluations: Vec<(Vec<f64>, f64)>,
}

/// A fitted parameter in `fit.json`.
#[derive(Debug, Clone, Serialize)]
pub struct FittedParameter {
    /// The key.
    pub key: String,
    /// Best value.
    pub value: f64,
    /// One standard uncertainty from the curvature (`None` where it is not determined).
    pub uncertainty: Option<f64>,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// Where the search started.
    pub start: f64,
    /// The model's own value.
    pub nominal: f64,
    /// `value / nominal - 1`.
    pub deviation_from_nominal: f64,
    /// Whether the best value lies within 0.1% of the range of a bound.
    pub at_bound: bool,
}

/// A target against the fit in `fit.json`.
#[derive(Debug, Clone, Serialize)]
pub struct TargetRecord {
    /// `metric` or `trace`.
    pub kind: &'static str,
    /// The metric's name, or `column ~ channel`.
    pub name: String,
    /// Measured value (metrics).
    pub value: Option<f64>,
    /// Its uncertainty.
    pub uncertainty: f64,
    /// The model's value at the start (metrics).
    pub start: Option<f64>,
    /// The fitted model's value (metrics).
    pub fitted: Option<f64>,
    /// chi-square contribution at the fit.
    pub chi2: f64,
    /// Samples compared (traces: the trace's length; metrics: 1).
    pub samples: usize,
    /// The condition it is measured under (absent: the spec's model alone).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub condition: Option<String>,
}

/// One condition of a multi-condition fit in `fit.json`: its overrides and the fitted model's
/// predictions under it.
#[derive(Debug, Clone, Serialize)]
pub struct ConditionRecord {
    /// Its name.
    pub name: String,
    /// Its overrides (after the spec's `set`, before the fitted keys).
    pub set: Vec<String>,
    /// The fingerprint of the fitted model under it.
    pub model_fingerprint: String,
    /// chi-square of its targets at the fit.
    pub chi2: f64,
    /// Its metric targets' predictions at the fit (metric name: value).
    pub predictions: serde_json::Map<String, serde_json::Value>,
    /// Its metric targets' predictions at the start.
    pub start: serde_json::Map<String, serde_json::Value>,
}

/// The optimiser's record in `fit.json`.
#[derive(Debug, Clone, Serialize)]
pub struct OptimizerRecord {
    /// The method and crate.
    pub method: &'static str,
    /// The integrator every evaluation of the objective used ([`eval`]'s module docs).
    pub integrator: String,
    /// Seed.
    pub seed: u64,
    /// Candidates per generation.
    pub population: usize,
    /// Generations run.
    pub generations: usize,
    /// Generations allowed.
    pub max_generations: usize,
    /// Objective evaluations of the search (the curvature's excluded).
    pub evaluations: usize,
    /// Why it stopped.
    pub termination: Vec<String>,
    /// Levenberg-Marquardt iterations of the polish after the search.
    pub polish_iterations: usize,
    /// Objective evaluations of the polish.
    pub polish_evaluations: usize,
    /// Objective evaluations of the finite-difference curvature.
    pub curvature_evaluations: usize,
    /// Its steps, as fractions of each parameter's range.
    pub curvature_steps: Vec<f64>,
}

/// Everything `fit.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct FitRecord {
    /// Program, version, model source, overrides (the fixed ones and the fitted keys), fitted
    /// model's fingerprint.
    #[serde(flatten)]
    pub provenance: Provenance,
    /// The spec file.
    pub spec: String,
    /// Its fingerprint.
    pub spec_fingerprint: String,
    /// `model` or `circuit`.
    pub fit: &'static str,
    /// The best chi-square.
    pub objective: f64,
    /// chi-square at the start.
    pub start_objective: f64,
    /// Measured values compared.
    pub data_points: usize,
    /// `data_points - free parameters`.
    pub degrees_of_freedom: i64,
    /// `objective / degrees_of_freedom` (`None` without degrees of freedom).
    pub chi2_per_dof: Option<f64>,
    /// The fitted parameters.
    pub parameters: Vec<FittedParameter>,
    /// Covariance of the parameters (their units), the one the uncertainties are from: the
    /// Gauss-Newton curvature `(J^T J)^-1` (the Fisher information of Gaussian errors), or where
    /// that is singular [`FitRecord::covariance_hessian`]; `None` when neither is positive
    /// definite.
    pub covariance: Option<Vec<Vec<f64>>>,
    /// The covariance `2 H^-1` from the finite-difference Hessian `H` of chi-square (the
    /// observed curvature, including the residuals' own curvature); where it differs much from
    /// `covariance`, chi-square is far from quadratic over the uncertainty.
    pub covariance_hessian: Option<Vec<Vec<f64>>>,
    /// Why there is no uncertainty, when there is none.
    pub uncertainty_note: Option<String>,
    /// Each target against the fit.
    pub targets: Vec<TargetRecord>,
    /// The conditions of a multi-condition fit (absent when the spec has none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub conditions: Vec<ConditionRecord>,
    /// The optimiser.
    pub optimizer: OptimizerRecord,
    /// Files written into the folder.
    pub outputs: Vec<String>,
}

/// What [`run`] did.
#[derive(Debug, Clone)]
pub enum Summary {
    /// Finished: the record written as `fit.json`.
    Done {
        /// The record.
        record: Box<FitRecord>,
        /// Objectives taken from the checkpoint rather than computed.
        reused: usize,
    },
    /// Stopped by [`Options::stop_after`], checkpointed.
    Stopped {
        /// Generations done so far.
        generations: usize,
        /// Best objective so far.
        best: f64,
    },
}

/// The reflection of a scaled coordinate into `[0, 1]` (a triangle wave of period 2).
pub fn reflect(u: f64) -> f64 {
    let r = u.rem_euclid(2.0);
    if r > 1.0 { 2.0 - r } else { r }
}

fn to_x(spec: &FitSpec, r: &[f64]) -> Vec<f64> {
    spec.free
        .iter()
        .zip(r)
        .map(|(f, r)| f.min + (f.max - f.min) * r)
        .collect()
}

fn bits(u: &[f64]) -> Vec<u64> {
    u.iter().map(|x| x.to_bits()).collect()
}

/// The objectives at scaled points `rs` (inside the box), evaluated together.
fn objectives_at(spec: &FitSpec, rs: &[Vec<f64>]) -> Vec<f64> {
    let xs: Vec<Vec<f64>> = rs.iter().map(|r| to_x(spec, r)).collect();
    eval::evaluate_many(spec, &xs)
        .into_iter()
        .map(|o| match o {
            Ok(o) if o.chi2.is_finite() => o.chi2.min(FAILED_OBJECTIVE),
            _ => FAILED_OBJECTIVE,
        })
        .collect()
}

/// The text of a checkpoint file: the checksum, then the body.
fn checkpoint_text(c: &Checkpoint) -> std::io::Result<String> {
    let body = serde_json::to_string(c).map_err(std::io::Error::other)?;
    let hash = undulate_core::fingerprint::fnv1a_hex(body.bytes());
    Ok(format!("{CHECKSUM_HEAD}{hash}{CHECKSUM_SEP}{body}}}\n"))
}

/// Reads a checkpoint file, checks its checksum and its numbers; every error is one line that
/// names the file.
fn read_checkpoint_file(path: &Path) -> Result<Checkpoint, FitError> {
    let bad = |message: String| FitError::Checkpoint {
        path: path.display().to_string(),
        message,
    };
    let text =
        undulate_core::input::read_text(path, undulate_core::input::memory_limit(1 << 30, 8))
            .map_err(|e| bad(format!("cannot read: {}", e.reason)))?;
    let damaged = |why: &str| {
        bad(format!(
            "damaged ({why}): not a checkpoint that undulate fit wrote, or changed since; remove it, or start afresh without --resume"
        ))
    };
    if text.trim().is_empty() {
        return Err(damaged("empty"));
    }
    let rest = text
        .strip_prefix(CHECKSUM_HEAD)
        .ok_or_else(|| damaged("no checksum at its start"))?;
    let (hash, rest) = rest
        .split_once(CHECKSUM_SEP)
        .ok_or_else(|| damaged("no checksum at its start"))?;
    let body = rest
        .strip_suffix('\n')
        .unwrap_or(rest)
        .strip_suffix('}')
        .ok_or_else(|| damaged("truncated"))?;
    if undulate_core::fingerprint::fnv1a_hex(body.bytes()) != hash {
        return Err(damaged("its checksum does not match its contents"));
    }
    let c: Checkpoint = serde_json::from_str(body)
        .map_err(|e| damaged(&format!("not a fit checkpoint: {e}").replace('\n', " ")))?;
    if let Some((u, f)) = c.evaluations.iter().find(|(u, f)| {
        !(f.is_finite() && *f >= 0.0 && *f <= FAILED_OBJECTIVE) || u.iter().any(|x| !x.is_finite())
    }) {
        return Err(damaged(&format!(
            "candidate {u:?} has objective {f:e}: a chi-square is between 0 and {FAILED_OBJECTIVE:e}"
        )));
    }
    Ok(c)
}

fn read_checkpoint(path: &Path, spec: &FitSpec) -> Result<Checkpoint, FitError> {
    let bad = |message: String| FitError::Checkpoint {
        path: path.display().to_string(),
        message,
    };
    let c = read_checkpoint_file(path)?;
    if c.spec_fingerprint != spec.fingerprint() {
        return Err(bad(format!(
            "written for another spec or model (fingerprint {}, this spec's {}): start afresh without --resume",
            c.spec_fingerprint,
            spec.fingerprint()
        )));
    }
    if c.evaluations
        .iter()
        .any(|(u, _)| u.len() != spec.free.len())
    {
        return Err(bad("candidates of another dimension".into()));
    }
    Ok(c)
}

/// Why the spec whose fit a folder holds cannot be told ([`folder_owner`]).
#[derive(Debug, thiserror::Error)]
enum OwnerError {
    /// Its `fit.json` cannot be read.
    #[error("{}: cannot read: {}", .path.display(), .source.reason)]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: undulate_core::input::InputError,
    },
    /// Its `fit.json` is not JSON.
    #[error("{}: not a fit.json: {source}", .path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The JSON parser's error.
        source: serde_json::Error,
    },
    /// Its `fit.json` has no `spec_fingerprint`.
    #[error("{}: names no spec_fingerprint", .path.display())]
    NoFingerprint {
        /// The file.
        path: PathBuf,
    },
    /// Its checkpoint is unreadable.
    #[error(transparent)]
    Checkpoint(Box<FitError>),
}

/// Whose fit `out` holds: the spec fingerprint and file of its `fit.json`, else of its
/// checkpoint; `None` for a folder without either. A file that cannot be read answers
/// `Err(why)`, since the folder's owner cannot then be told.
fn folder_owner(out: &Path) -> Result<Option<(String, String)>, OwnerError> {
    let json = out.join("fit.json");
    if json.exists() {
        let text =
            undulate_core::input::read_text(&json, undulate_core::input::memory_limit(1 << 30, 8))
                .map_err(|source| OwnerError::Read {
                    path: json.clone(),
                    source,
                })?;
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|source| OwnerError::Json {
                path: json.clone(),
                source,
            })?;
        let fp = v["spec_fingerprint"].as_str();
        let spec = v["spec"].as_str().unwrap_or("?");
        return match fp {
            Some(fp) => Ok(Some((fp.to_string(), spec.to_string()))),
            None => Err(OwnerError::NoFingerprint { path: json }),
        };
    }
    let ck = out.join(CHECKPOINT);
    if ck.exists() {
        let c = read_checkpoint_file(&ck).map_err(|e| OwnerError::Checkpoint(Box::new(e)))?;
        let spec = if c.spec.is_empty() {
            "?".into()
        } else {
            c.spec
        };
        return Ok(Some((c.spec_fingerprint, spec)));
    }
    Ok(None)
}

/// Makes `opts.out` this spec's folder: one holding no fit, or this spec's, is taken as it is;
/// one holding another spec's fit (or a fit whose spec cannot be told) is refused unless
/// `opts.force`, which removes that fit's files first, so that no result of the old spec is
/// left beside the new one's checkpoint.
fn claim_folder(spec: &FitSpec, opts: &Options) -> Result<(), FitError> {
    let owner = folder_owner(&opts.out);
    let message = match owner {
        Ok(None) => return Ok(()),
        Ok(Some((fp, _))) if fp == spec.fingerprint() => return Ok(()),
        Ok(Some((fp, other))) => format!(
            "holds the fit of another spec ({other}, fingerprint {fp}; this spec {} is {})",
            spec.origin,
            spec.fingerprint()
        ),
        Err(why) => format!("holds a fit whose spec cannot be told ({why})"),
    };
    if !opts.force {
        return Err(FitError::Folder {
            path: opts.out.display().to_string(),
            message,
        });
    }
    for f in FIT_FILES {
        let p = opts.out.join(f);
        match std::fs::remove_file(&p) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => {
                return Err(FitError::Output(undulate_core::output::OutputError {
                    path: p,
                    source,
                }));
            }
        }
    }
    Ok(())
}

/// Runs the fit described by `spec` into `opts.out`.
pub fn run(spec: &FitSpec, opts: &Options) -> Result<Summary, FitError> {
    run_observed(spec, opts, &undulate_core::progress::Silent)
}

/// [`run`], reporting the generations done ([`Phase::Generations`]) to `progress` after each;
/// a [`std::ops::ControlFlow::Break`] stops the fit after that generation, checkpointed, as
/// [`Options::stop_after`] does.
pub fn run_observed(
    spec: &FitSpec,
    opts: &Options,
    progress: &dyn Progress,
) -> Result<Summary, FitError> {
    let n = spec.free.len();
    let ck_path = opts.out.join(CHECKPOINT);
    claim_folder(spec, opts)?;
    let (cache, from_checkpoint) = known_objectives(spec, opts, &ck_path)?;
    let r0: Vec<f64> = spec
        .free
        .iter()
        .map(|f| (f.start - f.min) / (f.max - f.min))
        .collect();
    let x0 = to_x(spec, &r0);
    let start = evaluate(spec, &x0).map_err(|source| FitError::Start {
        origin: spec.origin.clone(),
        source,
    })?;
    std::fs::create_dir_all(&opts.out).map_err(|source| undulate_core::output::OutputError {
        path: opts.out.clone(),
        source,
    })?;
    let found = match cma_search(spec, opts, progress, &cache, &r0)? {
        Searched::Stopped { generations, best } => {
            return Ok(Summary::Stopped { generations, best });
        }
        Searched::Done(found) => found,
    };
    let reused = {
        let m = cache.lock().expect("cache");
        m.keys().filter(|k| from_checkpoint.contains(*k)).count()
    };
    let (u_best, _) = found
        .best
        .ok_or_else(|| FitError::Optimizer("no candidate evaluated".into()))?;
    let r_cma: Vec<f64> = u_best.iter().map(|&v| reflect(v)).collect();
    let (r_best, polish_iterations, polish_evaluations) = polish(spec, r_cma);
    let x_best = to_x(spec, &r_best);
    let fitted = evaluate(spec, &x_best).map_err(|source| FitError::Best {
        origin: spec.origin.clone(),
        source,
    })?;
    let unc = uncertainties(spec, &r_best, fitted.chi2);
    let parameters = fitted_parameters(spec, &x_best, &r_best, unc.covariance.as_ref());
    let targets = target_records(spec, &start, &fitted);
    let data_points = eval::data_points(spec);
    let dof = data_points as i64 - n as i64;

    let fitted_model = eval::model_at(spec, &x_best).map_err(|e| FitError::Start {
        origin: spec.origin.clone(),
        source: e.into(),
    })?;
    let overrides: Vec<String> = spec
        .fixed
        .iter()
        .cloned()
        .chain(eval::sets_of(spec, &x_best))
        .collect();
    let provenance = Provenance::new(&fitted_model, &spec.model.origin(), &overrides);
    let files = ["model.toml", "fit.png", "fit.json"];
    let b = spec.budget;
    let record = FitRecord {
        provenance,
        spec: spec.origin.clone(),
        spec_fingerprint: spec.fingerprint(),
        fit: if spec.circuit.is_some() {
            "circuit"
        } else {
            "model"
        },
        objective: fitted.chi2,
        start_objective: start.chi2,
        data_points,
        degrees_of_freedom: dof,
        chi2_per_dof: (dof > 0).then(|| fitted.chi2 / dof as f64),
        parameters,
        covariance: unc.covariance,
        covariance_hessian: unc.hessian_cov,
        uncertainty_note: unc.note,
        targets,
        conditions: condition_records(spec, &x_best, &start, &fitted)?,
        optimizer: OptimizerRecord {
            method: "CMA-ES (cmaes crate 0.2)",
            integrator: eval::integrator_of(spec, &fitted_model),
            seed: spec.seed,
            population: b.population,
            generations: found.generations,
            max_generations: b.generations,
            evaluations: found.evaluations,
            termination: found
                .termination
                .reasons
                .iter()
                .map(|r| format!("{r:?}"))
                .collect(),
            polish_iterations,
            polish_evaluations,
            curvature_evaluations: unc.evaluations,
            curvature_steps: unc.steps,
        },
        outputs: files.iter().map(|s| s.to_string()).collect(),
    };
    write_fit_outputs(spec, opts, &fitted_model, &start, &fitted, &record)?;
    Ok(Summary::Done {
        record: Box::new(record),
        reused,
    })
}

/// Every objective known, by the bits of its (unreflected) candidate.
type Known = Mutex<HashMap<Vec<u64>, f64>>;

/// The objectives known before the search: with `opts.resume`, those of the checkpoint at
/// `ck_path` (also returned as the set of their candidates' bits), else none.
#[allow(
    clippy::type_complexity,
    reason = "the objectives and the candidates they came from"
)]
fn known_objectives(
    spec: &FitSpec,
    opts: &Options,
    ck_path: &Path,
) -> Result<(Known, std::collections::HashSet<Vec<u64>>), FitError> {
    let cache: Known = Mutex::new(HashMap::new());
    let mut from_checkpoint = std::collections::HashSet::new();
    if opts.resume && ck_path.exists() {
        let c = read_checkpoint(ck_path, spec)?;
        let mut m = cache.lock().expect("cache");
        for (u, f) in c.evaluations {
            from_checkpoint.insert(bits(&u));
            m.insert(bits(&u), f);
        }
    }
    Ok((cache, from_checkpoint))
}

/// What the search found.
struct Found {
    /// Generations run.
    generations: usize,
    /// Objective evaluations.
    evaluations: usize,
    /// The best candidate (unreflected) and its objective.
    best: Option<(Vec<f64>, f64)>,
    /// Why it stopped.
    termination: cmaes::TerminationData,
}

/// How the search ended.
enum Searched {
    /// Stopped (by [`Options::stop_after`] or `progress`) after `generations`, checkpointed.
    Stopped { generations: usize, best: f64 },
    /// Finished.
    Done(Found),
}

/// The CMA-ES search from the scaled start `r0`, its objectives from `cache`. Each generation
/// whose candidates are not all known is discarded and its candidates evaluated together (and
/// checkpointed); the search then starts again from its seed and replays every known
/// generation, so that a resumed fit takes the same path as one never stopped.
fn cma_search(
    spec: &FitSpec,
    opts: &Options,
    progress: &dyn Progress,
    cache: &Known,
    r0: &[f64],
) -> Result<Searched, FitError> {
    let ck_path = opts.out.join(CHECKPOINT);
    // The candidates of the generation being replayed that are not known yet.
    let pending: Mutex<Vec<Vec<f64>>> = Mutex::new(Vec::new());
    // A known candidate's objective, or a placeholder while the candidate is recorded: a
    // generation with any placeholder is discarded and replayed once its candidates are known.
    let objective = |u: &DVector<f64>| -> f64 {
        let u: Vec<f64> = u.iter().copied().collect();
        if let Some(f) = cache.lock().expect("cache").get(&bits(&u)) {
            return *f;
        }
        pending.lock().expect("pending").push(u);
        FAILED_OBJECTIVE
    };
    let b = spec.budget;
    let search = || {
        CMAESOptions::new(r0.to_vec(), b.step)
            .population_size(b.population)
            .max_generations(b.generations)
            .seed(spec.seed)
            .tol_fun(1e-6)
            .tol_x(1e-6)
            .build(&objective)
            .map_err(|e| FitError::Optimizer(format!("{e:?}")))
    };
    let mut this_run = 0usize;
    let (cma, termination) = loop {
        let mut cma = search()?;
        // Replay the known generations; stop at the first with unknown candidates.
        let finished = loop {
            pending.lock().expect("pending").clear();
            let t = cma.next();
            if !pending.lock().expect("pending").is_empty() {
                break None;
            }
            if let Some(t) = t {
                break Some(t);
            }
        };
        if let Some(t) = finished {
            break (cma, t);
        }
        let g = cma.generation();
        let asked = std::mem::take(&mut *pending.lock().expect("pending"));
        let best = evaluate_candidates(spec, cache, asked);
        this_run += 1;
        write_checkpoint(spec, &ck_path, cache, g)?;
        let told_to_stop = progress
            .update(Phase::Generations, g as f64, b.generations as f64)
            .is_break();
        if told_to_stop || opts.stop_after.is_some_and(|s| this_run >= s) {
            return Ok(Searched::Stopped {
                generations: g,
                best,
            });
        }
    };
    write_checkpoint(spec, &ck_path, cache, cma.generation())?;
    let generations = cma.generation();
    let evaluations = cma.function_evals();
    let best = termination
        .overall_best
        .as_ref()
        .or(cma.overall_best_individual())
        .map(|i| (i.point.iter().copied().collect::<Vec<f64>>(), i.value));
    drop(cma);
    Ok(Searched::Done(Found {
        generations,
        evaluations,
        best,
        termination,
    }))
}

/// Evaluates the candidates `asked` (each once, reflected into the box) together and records
/// their objectives in `cache`; returns the best objective known.
fn evaluate_candidates(spec: &FitSpec, cache: &Known, mut asked: Vec<Vec<f64>>) -> f64 {
    asked.sort_by_key(|u| bits(u));
    asked.dedup_by(|a, b| bits(a) == bits(b));
    let inside: Vec<Vec<f64>> = asked
        .iter()
        .map(|u| u.iter().map(|&v| reflect(v)).collect())
        .collect();
    let values = objectives_at(spec, &inside);
    let mut m = cache.lock().expect("cache");
    for (u, f) in asked.iter().zip(values) {
        m.insert(bits(u), f);
    }
    m.values().copied().fold(f64::INFINITY, f64::min)
}

/// Writes the checkpoint at `ck_path`: every objective known (in the order of its candidate's
/// bits) after `generations`.
fn write_checkpoint(
    spec: &FitSpec,
    ck_path: &Path,
    cache: &Known,
    generations: usize,
) -> Result<(), FitError> {
    let mut all: Vec<(Vec<f64>, f64)> = cache
        .lock()
        .expect("cache")
        .iter()
        .map(|(k, f)| (k.iter().map(|b| f64::from_bits(*b)).collect(), *f))
        .collect();
    all.sort_by_key(|a| bits(&a.0));
    let ck = Checkpoint {
        spec_fingerprint: spec.fingerprint(),
        spec: spec.origin.clone(),
        seed: spec.seed,
        generations,
        evaluations: all,
    };
    write_atomic(ck_path, |w| w.write_all(checkpoint_text(&ck)?.as_bytes()))?;
    Ok(())
}

/// `r` with each `(i, s)` of `d` added to coordinate `i`.
fn shifted(r: &[f64], d: &[(usize, f64)]) -> Vec<f64> {
    let mut r = r.to_vec();
    for &(i, s) in d {
        r[i] += s;
    }
    r
}

/// The finite-difference Hessian of chi-square at the scaled optimum.
struct Curvature {
    /// The Hessian (scaled coordinates).
    hess: nalgebra::DMatrix<f64>,
    /// The step per parameter.
    steps: Vec<f64>,
    /// Objective evaluations it took.
    evaluations: usize,
    /// Whether the model could not be evaluated at some point of it.
    failed: bool,
}

/// Curvature of chi-square (`f0` at `r_best`) in the scaled coordinates, by central
/// differences with a step per parameter chosen so that chi-square rises by about
/// CURVATURE_RISE along it: large enough to stand above the solver's noise, small enough to
/// stay in the quadratic bowl.
fn chi2_curvature(spec: &FitSpec, r_best: &[f64], f0: f64) -> Curvature {
    let n = spec.free.len();
    let eval_all = |points: &[Vec<f64>]| -> Vec<f64> { objectives_at(spec, points) };
    let mut steps = vec![spec.budget.hessian_step; n];
    let mut diag = vec![0.0; n];
    let mut curvature_evaluations = 0;
    let mut failed = false;
    for _ in 0..12 {
        let points: Vec<Vec<f64>> = (0..n)
            .flat_map(|i| {
                [
                    shifted(r_best, &[(i, steps[i])]),
                    shifted(r_best, &[(i, -steps[i])]),
                ]
            })
            .collect();
        let v = eval_all(&points);
        curvature_evaluations += points.len();
        let mut settled = true;
        for i in 0..n {
            let (fp, fm) = (v[2 * i], v[2 * i + 1]);
            failed |= fp >= FAILED_OBJECTIVE || fm >= FAILED_OBJECTIVE;
            let rise = 0.5 * (fp + fm) - f0;
            diag[i] = 2.0 * rise / (steps[i] * steps[i]);
            if rise > 4.0 * CURVATURE_RISE && steps[i] > 1e-9 {
                steps[i] *= (CURVATURE_RISE / rise).sqrt().max(1e-3);
                settled = false;
            }
        }
        if settled || failed {
            break;
        }
    }
    let mut hess = nalgebra::DMatrix::<f64>::zeros(n, n);
    let mut pairs = Vec::new();
    for i in 0..n {
        hess[(i, i)] = diag[i];
        for j in 0..i {
            pairs.push((i, j));
        }
    }
    let points: Vec<Vec<f64>> = pairs
        .iter()
        .flat_map(|&(i, j)| {
            let (hi, hj) = (steps[i], steps[j]);
            [
                shifted(r_best, &[(i, hi), (j, hj)]),
                shifted(r_best, &[(i, hi), (j, -hj)]),
                shifted(r_best, &[(i, -hi), (j, hj)]),
                shifted(r_best, &[(i, -hi), (j, -hj)]),
            ]
        })
        .collect();
    let values = eval_all(&points);
    curvature_evaluations += points.len();
    for (k, &(i, j)) in pairs.iter().enumerate() {
        let q = &values[4 * k..4 * k + 4];
        failed |= q.iter().any(|&v| v >= FAILED_OBJECTIVE);
        let v = (q[0] - q[1] - q[2] + q[3]) / (4.0 * steps[i] * steps[j]);
        hess[(i, j)] = v;
        hess[(j, i)] = v;
    }
    Curvature {
        hess,
        steps,
        evaluations: curvature_evaluations,
        failed,
    }
}

/// The parameters' covariance (their units, `ranges` per scaled unit) from the Gauss-Newton
/// curvature 2 J^T J of the same `steps` (central differences of the residuals), a second
/// estimate that needs no second derivatives; `None` where it is singular or the model cannot
/// be evaluated.
fn gauss_newton_covariance(
    spec: &FitSpec,
    r_best: &[f64],
    steps: &[f64],
    ranges: &[f64],
) -> Option<Vec<Vec<f64>>> {
    let n = spec.free.len();
    let points: Vec<Vec<f64>> = (0..n)
        .flat_map(|j| {
            [
                shifted(r_best, &[(j, steps[j])]),
                shifted(r_best, &[(j, -steps[j])]),
            ]
        })
        .collect();
    let res = residuals_many(spec, &points);
    let cols: Vec<Option<Vec<f64>>> = (0..n)
        .map(|j| {
            let (p, m) = (res[2 * j].as_ref()?, res[2 * j + 1].as_ref()?);
            Some(
                p.iter()
                    .zip(m)
                    .map(|(a, b)| (a - b) / (2.0 * steps[j]))
                    .collect(),
            )
        })
        .collect();
    cols.into_iter()
        .collect::<Option<Vec<Vec<f64>>>>()
        .and_then(|cols| {
            let m = cols[0].len();
            let jac = nalgebra::DMatrix::from_fn(m, n, |i, j| cols[j][i]);
            (jac.transpose() * &jac).cholesky()
        })
        .map(|c| {
            let inv = c.inverse();
            (0..n)
                .map(|i| {
                    (0..n)
                        .map(|j| inv[(i, j)] * ranges[i] * ranges[j])
                        .collect()
                })
                .collect::<Vec<Vec<f64>>>()
        })
}

/// The covariance `2 H^-1` from the Hessian (their units, `ranges` per scaled unit), or why
/// there is none.
fn hessian_covariance(c: &Curvature, ranges: &[f64]) -> (Option<Vec<Vec<f64>>>, Option<String>) {
    let n = c.steps.len();
    if c.failed {
        (
            None,
            Some(
                "the model cannot be evaluated around the optimum (a bound of the model's own)"
                    .to_string(),
            ),
        )
    } else {
        match c.hess.clone().cholesky() {
            Some(ch) => {
                let inv = ch.inverse() * 2.0;
                let cov: Vec<Vec<f64>> = (0..n)
                    .map(|i| (0..n).map(|j| inv[(i, j)] * ranges[i] * ranges[j]).collect())
                    .collect();
                (Some(cov), None)
            }
            None => (
                None,
                Some(
                    "the curvature of chi-square at the optimum is not positive definite: the targets do not determine every free parameter (fix some, or add targets)"
                        .to_string(),
                ),
            ),
        }
    }
}

/// The uncertainties of the fit.
struct Uncertainties {
    /// The covariance the uncertainties are from (see [`FitRecord::covariance`]).
    covariance: Option<Vec<Vec<f64>>>,
    /// The Hessian's covariance.
    hessian_cov: Option<Vec<Vec<f64>>>,
    /// Why there is no uncertainty, when there is none.
    note: Option<String>,
    /// The curvature's steps.
    steps: Vec<f64>,
    /// Objective evaluations of the curvature.
    evaluations: usize,
}

/// The uncertainties at the scaled optimum `r_best` (chi-square `f0`): the Gauss-Newton
/// covariance where it exists, else the Hessian's.
fn uncertainties(spec: &FitSpec, r_best: &[f64], f0: f64) -> Uncertainties {
    let n = spec.free.len();
    let c = chi2_curvature(spec, r_best, f0);
    let ranges: Vec<f64> = spec.free.iter().map(|f| f.max - f.min).collect();
    let gauss_newton = gauss_newton_covariance(spec, r_best, &c.steps, &ranges);
    let evaluations = c.evaluations + 2 * n;
    let (hessian_cov, mut note) = hessian_covariance(&c, &ranges);
    let covariance = match (&gauss_newton, &hessian_cov) {
        (Some(g), _) => {
            note = None;
            Some(g.clone())
        }
        (None, h) => h.clone(),
    };
    Uncertainties {
        covariance,
        hessian_cov,
        note,
        steps: c.steps,
        evaluations,
    }
}

/// The fitted parameters at `x_best` (scaled `r_best`), with their uncertainties from
/// `covariance`.
fn fitted_parameters(
    spec: &FitSpec,
    x_best: &[f64],
    r_best: &[f64],
    covariance: Option<&Vec<Vec<f64>>>,
) -> Vec<FittedParameter> {
    spec.free
        .iter()
        .enumerate()
        .map(|(i, f)| FittedParameter {
            key: f.key.clone(),
            value: x_best[i],
            uncertainty: covariance.map(|c| c[i][i].sqrt()),
            min: f.min,
            max: f.max,
            start: f.start,
            nominal: f.nominal,
            deviation_from_nominal: x_best[i] / f.nominal - 1.0,
            at_bound: r_best[i] < 1e-3 || r_best[i] > 1.0 - 1e-3,
        })
        .collect()
}

/// Writes the fit's files into `opts.out` as one set: `model.toml` (the fitted model, under a
/// header naming the fit), `fit.png` (data against fit) and last `fit.json` (`record`).
fn write_fit_outputs(
    spec: &FitSpec,
    opts: &Options,
    fitted_model: &undulate_core::model::Model,
    start: &Outcome,
    fitted: &Outcome,
    record: &FitRecord,
) -> Result<(), FitError> {
    let set = OutputSet::begin(&opts.out)?;
    let mut toml = format!(
        "# Fitted by undulate fit {} from {} (chi2 {}).\n",
        undulate_core::VERSION,
        undulate_core::foreign::comment_line(&spec.origin),
        undulate_core::output::fmt_float(fitted.chi2)
    );
    if spec.circuit.is_some() {
        toml += "# The per-unit component values of the circuit fit are in fit.json (they are not model keys).\n";
    }
    toml += &fitted_model.to_toml();
    write_atomic(&set.path("model.toml"), |w| w.write_all(toml.as_bytes()))?;
    let panels = figure_panels(spec, start, fitted);
    write_fit_png(
        &set.path("fit.png"),
        &panels,
        &[("Software", format!("undulate {}", undulate_core::VERSION))],
    )?;
    write_json(&set.path("fit.json"), record)?;
    set.commit(&["model.toml", "fit.png"], "fit.json")?;
    Ok(())
}

/// The residuals at scaled point `r` (`None` where the model cannot be evaluated).
fn residuals_at(spec: &FitSpec, r: &[f64]) -> Option<Vec<f64>> {
    residuals_many(spec, &[r.to_vec()])
        .pop()
        .expect("one per point")
}

/// The residuals at every scaled point of `rs`, evaluated together.
fn residuals_many(spec: &FitSpec, rs: &[Vec<f64>]) -> Vec<Option<Vec<f64>>> {
    let xs: Vec<Vec<f64>> = rs.iter().map(|r| to_x(spec, r)).collect();
    eval::evaluate_many(spec, &xs)
        .into_iter()
        .map(|o| {
            let res = eval::residuals_of(spec, &o.ok()?.predictions);
            res.iter().all(|v| v.is_finite()).then_some(res)
        })
        .collect()
}

/// Polishes the search's best point by Levenberg-Marquardt on the normalised residuals, in the
/// scaled coordinates, inside the box; the Jacobian by forward differences, its columns in
/// parallel. CMA-ES finds the basin; in a narrow, curved valley of chi-square (a relaxation
/// oscillator's timing makes them) its steps shrink before it reaches the floor, which the
/// quadratic model of least squares reaches in a few iterations. Returns the point, the
/// iterations and the evaluations.
fn polish(spec: &FitSpec, mut r: Vec<f64>) -> (Vec<f64>, usize, usize) {
    // The forward-difference step (scaled coordinates): large against the integrator's own
    // error, which jumps as the step-size sequence changes with the parameters (the ensemble's
    // DOPRI5 and its 4th-order dense output at rtol 1e-6: with 1e-6 the Jacobian was ruled by
    // those jumps and the polish stopped short of the floor), small against the width of the
    // valley (a few 1e-3 on the synthetic traces).
    const H: f64 = 3e-5;
    let n = r.len();
    let Some(mut res) = residuals_at(spec, &r) else {
        return (r, 0, 1);
    };
    let mut chi2: f64 = res.iter().map(|v| v * v).sum();
    let (mut lambda, mut evaluations, mut iterations) = (1e-3, 1, 0);
    for _ in 0..60 {
        iterations += 1;
        // Step inward at the upper bound.
        let hs: Vec<f64> = (0..n)
            .map(|j| if r[j] + H > 1.0 { -H } else { H })
            .collect();
        let points: Vec<Vec<f64>> = (0..n)
            .map(|j| {
                let mut q = r.clone();
                q[j] += hs[j];
                q
            })
            .collect();
        let cols: Vec<Option<Vec<f64>>> = residuals_many(spec, &points)
            .into_iter()
            .zip(&hs)
            .map(|(rq, h)| Some(rq?.iter().zip(&res).map(|(a, b)| (a - b) / h).collect()))
            .collect();
        evaluations += n;
        let Some(cols) = cols.into_iter().collect::<Option<Vec<Vec<f64>>>>() else {
            break;
        };
        let m = res.len();
        let jac = nalgebra::DMatrix::from_fn(m, n, |i, j| cols[j][i]);
        let jtj = jac.transpose() * &jac;
        let g = jac.transpose() * nalgebra::DVector::from_column_slice(&res);
        let mut improved = false;
        while lambda < 1e12 {
            let mut a = jtj.clone();
            for k in 0..n {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = (0..n).map(|k| (r[k] + step[k]).clamp(0.0, 1.0)).collect();
            evaluations += 1;
            match residuals_at(spec, &trial) {
                Some(rt) => {
                    let c: f64 = rt.iter().map(|v| v * v).sum();
                    if c < chi2 {
                        let gain = chi2 - c;
                        r = trial;
                        res = rt;
                        chi2 = c;
                        lambda = (lambda / 3.0).max(1e-9);
                        improved = gain > 1e-9 * chi2.max(1.0);
                        break;
                    }
                    lambda *= 4.0;
                }
                None => lambda *= 4.0,
            }
        }
        if !improved {
            break;
        }
    }
    (r, iterations, evaluations)
}

fn target_records(spec: &FitSpec, start: &Outcome, fitted: &Outcome) -> Vec<TargetRecord> {
    spec.targets
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let one = |o: &Outcome| -> f64 {
                eval::chi2_of(
                    &FitSpec {
                        targets: vec![t.clone()],
                        ..spec.clone()
                    },
                    std::slice::from_ref(&o.predictions[i]),
                )
            };
            let metric = |o: &Outcome| match &o.predictions[i] {
                Prediction::Metric(v) => Some(*v),
                Prediction::Trace(_) => None,
            };
            match &t.kind {
                TargetKind::Metric { name, value } => TargetRecord {
                    kind: "metric",
                    name: name.clone(),
                    value: Some(*value),
                    uncertainty: t.uncertainty,
                    start: metric(start),
                    fitted: metric(fitted),
                    chi2: one(fitted),
                    samples: 1,
                    condition: t.condition.map(|c| spec.conditions[c].name.clone()),
                },
                TargetKind::Trace { x, .. } => TargetRecord {
                    kind: "trace",
                    name: t.label(),
                    value: None,
                    uncertainty: t.uncertainty,
                    start: None,
                    fitted: None,
                    chi2: one(fitted),
                    samples: x.len(),
                    condition: t.condition.map(|c| spec.conditions[c].name.clone()),
                },
            }
        })
        .collect()
}

fn condition_records(
    spec: &FitSpec,
    x_best: &[f64],
    start: &Outcome,
    fitted: &Outcome,
) -> Result<Vec<ConditionRecord>, FitError> {
    let residuals = eval::residuals_of(spec, &fitted.predictions);
    // Each target's first residual's index (a trace has one per sample).
    let mut offsets = Vec::with_capacity(spec.targets.len());
    let mut at = 0;
    for t in &spec.targets {
        offsets.push(at);
        at += match &t.kind {
            TargetKind::Metric { .. } => 1,
            TargetKind::Trace { x, .. } => x.len(),
        };
    }
    spec.conditions
        .iter()
        .enumerate()
        .map(|(c, cond)| {
            let model = eval::model_under(spec, Some(c), x_best).map_err(|e| FitError::Start {
                origin: spec.origin.clone(),
                source: eval::EvalError::Condition {
                    name: cond.name.clone(),
                    source: Box::new(e.into()),
                },
            })?;
            let mut chi2 = 0.0;
            let mut predictions = serde_json::Map::new();
            let mut starts = serde_json::Map::new();
            for (i, t) in spec.targets.iter().enumerate() {
                if t.condition != Some(c) {
                    continue;
                }
                let n = match &t.kind {
                    TargetKind::Metric { .. } => 1,
                    TargetKind::Trace { x, .. } => x.len(),
                };
                chi2 += residuals[offsets[i]..offsets[i] + n]
                    .iter()
                    .map(|r| r * r)
                    .sum::<f64>();
                if let (TargetKind::Metric { name, .. }, Prediction::Metric(v)) =
                    (&t.kind, &fitted.predictions[i])
                {
                    predictions.insert(name.clone(), serde_json::json!(v));
                    if let Prediction::Metric(s) = &start.predictions[i] {
                        starts.insert(name.clone(), serde_json::json!(s));
                    }
                }
            }
            Ok(ConditionRecord {
                name: cond.name.clone(),
                set: cond.set.clone(),
                model_fingerprint: model.fingerprint(),
                chi2,
                predictions,
                start: starts,
            })
        })
        .collect()
}

fn figure_panels(spec: &FitSpec, start: &Outcome, fitted: &Outcome) -> Vec<FitPanel> {
    let mut panels = Vec::new();
    let mut metrics = Vec::new();
    for (i, t) in spec.targets.iter().enumerate() {
        match (&t.kind, &fitted.predictions[i]) {
            (TargetKind::Metric { name, value }, Prediction::Metric(v)) => {
                metrics.push(FitMetric {
                    label: match t.condition {
                        Some(c) => format!("{}: {name}", spec.conditions[c].name),
                        None => name.clone(),
                    },
                    value: *value,
                    uncertainty: t.uncertainty,
                    start: match start.predictions[i] {
                        Prediction::Metric(s) => Some(s),
                        _ => None,
                    },
                    fitted: *v,
                })
            }
            (
                TargetKind::Trace {
                    column,
                    channel,
                    t: ts,
                    x,
                    path,
                },
                Prediction::Trace(y),
            ) => panels.push(FitPanel::Traces {
                title: format!(
                    "{} column {column} against the fitted model's {channel}",
                    path.file_name()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default()
                ),
                x_label: "t (model time units)".into(),
                y_label: channel.clone(),
                series: vec![
                    FitSeries {
                        label: format!("measured {column}"),
                        points: ts.iter().copied().zip(x.iter().copied()).collect(),
                        dots: true,
                    },
                    FitSeries {
                        label: format!("fit: {channel}"),
                        points: ts.iter().copied().zip(y.iter().copied()).collect(),
                        dots: false,
                    },
                ],
            }),
            _ => {}
        }
    }
    if let (Some(setup), Some(sim)) = (&spec.circuit, &fitted.scope) {
        let mut series = Vec::new();
        let recs: Vec<_> = setup
            .recordings
            .iter()
            .filter_map(|p| undulate_circuit::scope::read_tektronix(p).ok())
            .collect();
        // Align the simulation's first CH1 event with the first recording's, as circuit compare does.
        let shift = match recs.first() {
            Some(r) => {
                let first = |t: &[f64], v: &[f64]| {
                    undulate_circuit::signal::crossings(t, v)
                        .ok()
                        .and_then(|c| c.0.into_iter().flatten().next())
                };
                match (first(&sim.t, &sim.ch1), first(&r.t, &r.v)) {
                    (Some(a), Some(b)) => a - b,
                    _ => 0.0,
                }
            }
            None => sim.t[0],
        };
        let (lo, hi) = match recs.first() {
            Some(r) => (r.t[0], *r.t.last().unwrap_or(&r.t[0])),
            None => (0.0, setup.window),
        };
        for (k, r) in recs.iter().enumerate() {
            series.push(FitSeries {
                label: format!("measured CH{}", k + 1),
                points: r.t.iter().copied().zip(r.v.iter().copied()).collect(),
                dots: true,
            });
        }
        for (label, v) in [
            ("fit: CH1 (driving)", &sim.ch1),
            ("fit: CH2 (driven)", &sim.ch2),
        ] {
            series.push(FitSeries {
                label: label.into(),
                points: sim
                    .t
                    .iter()
                    .zip(v)
                    .map(|(t, v)| (t - shift, *v))
                    .filter(|(t, _)| *t >= lo && *t <= hi)
                    .collect(),
                dots: false,
            });
        }
        panels.push(FitPanel::Traces {
            title: format!(
                "Scope setup: fitted period {:.4} s, lag {:.4} s",
                sim.ch1_period.period_s, sim.lag_s
            ),
            x_label: "t (s)".into(),
            y_label: "V (V)".into(),
            series,
        });
    }
    if !metrics.is_empty() {
        panels.push(FitPanel::Metrics(metrics));
    }
    panels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_whose_owner_cannot_be_told_says_why() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path();
        assert!(matches!(folder_owner(out), Ok(None)));
        let json = out.join("fit.json");

        std::fs::create_dir(&json).unwrap();
        let e = folder_owner(out).unwrap_err();
        assert!(
            matches!(&e, OwnerError::Read { path, .. } if *path == json),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .starts_with(&format!("{}: cannot read: ", json.display())),
            "{e}"
        );
        std::fs::remove_dir(&json).unwrap();

        std::fs::write(&json, "{").unwrap();
        let e = folder_owner(out).unwrap_err();
        assert!(
            matches!(&e, OwnerError::Json { path, .. } if *path == json),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .starts_with(&format!("{}: not a fit.json: ", json.display())),
            "{e}"
        );

        std::fs::write(&json, "{\"spec\": \"s.toml\"}").unwrap();
        let e = folder_owner(out).unwrap_err();
        assert!(
            matches!(&e, OwnerError::NoFingerprint { path } if *path == json),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            format!("{}: names no spec_fingerprint", json.display())
        );

        std::fs::write(
            &json,
            "{\"spec\": \"s.toml\", \"spec_fingerprint\": \"ab\"}",
        )
        .unwrap();
        assert_eq!(
            folder_owner(out).unwrap(),
            Some(("ab".to_string(), "s.toml".to_string()))
        );
        std::fs::remove_file(&json).unwrap();

        let ck = out.join(CHECKPOINT);
        std::fs::write(&ck, "").unwrap();
        let e = folder_owner(out).unwrap_err();
        assert!(
            matches!(&e, OwnerError::Checkpoint(f) if matches!(**f, FitError::Checkpoint { .. })),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .starts_with(&format!("{}: damaged (empty)", ck.display())),
            "{e}"
        );
    }
}
