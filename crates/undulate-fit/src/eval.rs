//! One evaluation of the objective: the model (or the breadboard scope setup) with the free
//! parameters at given values, run and measured by the same code as `analyze` and
//! `circuit compare`, against every target.
//!
//! The objective is chi-square, `sum ((predicted - measured) / uncertainty)^2`, over metric
//! targets and over every sample of trace targets.

use crate::spec::{FitSpec, TIME_SCALE_KEY, TargetKind, unit_component};
use undulate_analysis::report::{ReportOptions, analyze};
use undulate_circuit::components::Components;
use undulate_circuit::experiments::{ScopeSimulation, scope_setup, simulate_scope};
use undulate_circuit::signal::interpolate;
use undulate_core::Model;
use undulate_core::model::CircuitScale;
use undulate_core::output::{Provenance, fmt_float};

/// What the model predicts for one target.
#[derive(Debug, Clone, PartialEq)]
pub enum Prediction {
    /// A metric's value.
    Metric(f64),
    /// A trace's values at the measured sample times.
    Trace(Vec<f64>),
}

/// The outcome of one evaluation.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// One prediction per target, in the spec's order.
    pub predictions: Vec<Prediction>,
    /// chi-square against the targets.
    pub chi2: f64,
    /// The simulated scope setup (circuit fits), for the figure.
    pub scope: Option<ScopeSimulation>,
}

/// The `--set` overrides that put the free model keys at `x` (unit components excluded).
pub fn sets_of(spec: &FitSpec, x: &[f64]) -> Vec<String> {
    spec.free
        .iter()
        .zip(x)
        .filter(|(f, _)| unit_component(&f.key).is_none() && f.key != TIME_SCALE_KEY)
        .map(|(f, v)| format!("{}={}", f.key, toml_float(*v)))
        .collect()
}

/// A float as a TOML float that reads back to the same bits (`2` as `2.0`, so that a float key
/// never receives an integer).
pub fn toml_float(x: f64) -> String {
    let s = fmt_float(x);
    if s.contains(['.', 'e', 'E', 'n', 'i']) {
        s
    } else {
        format!("{s}.0")
    }
}

/// The resolved model at `x` (the unit components of a circuit fit are not model keys).
pub fn model_at(spec: &FitSpec, x: &[f64]) -> Result<Model, String> {
    spec.model_with(&sets_of(spec, x))
}

/// Runs and measures the model at parameter values `x` (in the spec's order of `free`).
pub fn evaluate(spec: &FitSpec, x: &[f64]) -> Result<Outcome, String> {
    let model = model_at(spec, x)?;
    let (predictions, scope) = match &spec.circuit {
        Some(setup) => {
            let mut net = scope_setup(&model.circuit, setup.r_c);
            let shared = Components::with_scale(&model.circuit, CircuitScale::Breadboard);
            for (f, v) in spec.free.iter().zip(x) {
                if let Some((u, comp)) = unit_component(&f.key) {
                    let c = net.units[u].components.get_or_insert(shared);
                    match comp {
                        "c1" => c.c1 = *v,
                        "c2" => c.c2 = *v,
                        "r1" => c.r1 = *v,
                        "r3" => c.r3 = *v,
                        _ => c.r4 = *v,
                    }
                }
            }
            let sim = simulate_scope(&net, setup.window).map_err(|e| e.to_string())?;
            let p = spec
                .targets
                .iter()
                .map(|t| match &t.kind {
                    TargetKind::Metric { name, .. } => Prediction::Metric(match name.as_str() {
                        "period_s" => sim.ch1_period.period_s,
                        "ch2_period_s" => sim.ch2_period.period_s,
                        _ => sim.lag_s,
                    }),
                    TargetKind::Trace { .. } => unreachable!("refused by the spec"),
                })
                .collect();
            (p, Some(sim))
        }
        None => {
            let run = undulate_core::simulate(&model).map_err(|e| e.to_string())?;
            let metrics = if spec
                .targets
                .iter()
                .any(|t| matches!(t.kind, TargetKind::Metric { .. }))
            {
                let seconds_per_unit = spec
                    .free
                    .iter()
                    .zip(x)
                    .find(|(f, _)| f.key == TIME_SCALE_KEY)
                    .map_or(spec.seconds_per_unit, |(_, v)| *v);
                let opts = ReportOptions {
                    t_min: spec.t_min,
                    lyapunov_time: spec.lyapunov_time,
                    seconds_per_unit,
                    ..Default::default()
                };
                let prov = Provenance::new(&model, &spec.model_source(), &[]);
                let report = analyze(&model, prov, &run, &opts).map_err(|e| e.to_string())?;
                let json = serde_json::to_value(&report).map_err(|e| e.to_string())?;
                let mut cells = Vec::new();
                undulate_sweep::metrics::flatten("", &json, &mut cells);
                cells
            } else {
                Vec::new()
            };
            let mut p = Vec::with_capacity(spec.targets.len());
            for t in &spec.targets {
                p.push(match &t.kind {
                    TargetKind::Metric { name, .. } => {
                        let cell = metrics.iter().find(|(k, _)| k == name).ok_or_else(|| {
                            format!(
                                "metric {name:?}: not a key of analyze's report{}",
                                undulate_core::suggest::did_you_mean(
                                    name,
                                    metrics.iter().map(|(k, _)| k.as_str())
                                )
                            )
                        })?;
                        Prediction::Metric(
                            cell.1
                                .as_f64()
                                .filter(|v| v.is_finite())
                                .ok_or_else(|| format!("metric {name:?} is undefined here"))?,
                        )
                    }
                    TargetKind::Trace { channel, t: ts, .. } => {
                        let traj = &run.trajectory;
                        let col = traj
                            .column(channel)
                            .ok_or_else(|| format!("channel {channel:?}: no such column"))?;
                        Prediction::Trace(
                            ts.iter().map(|&s| interpolate(&traj.t, col, s)).collect(),
                        )
                    }
                });
            }
            (p, None)
        }
    };
    let chi2 = chi2_of(spec, &predictions);
    Ok(Outcome {
        predictions,
        chi2,
        scope,
    })
}

/// The normalised residuals `(predicted - measured) / uncertainty`, targets in order, every
/// sample of a trace.
pub fn residuals_of(spec: &FitSpec, predictions: &[Prediction]) -> Vec<f64> {
    let mut out = Vec::new();
    for (t, p) in spec.targets.iter().zip(predictions) {
        match (&t.kind, p) {
            (TargetKind::Metric { value, .. }, Prediction::Metric(v)) => {
                out.push((v - value) / t.uncertainty);
            }
            (TargetKind::Trace { x, .. }, Prediction::Trace(y)) => {
                out.extend(x.iter().zip(y).map(|(a, b)| (b - a) / t.uncertainty));
            }
            _ => {}
        }
    }
    out
}

/// chi-square of predictions against the spec's targets.
pub fn chi2_of(spec: &FitSpec, predictions: &[Prediction]) -> f64 {
    residuals_of(spec, predictions).iter().map(|r| r * r).sum()
}

/// Number of measured values (metrics, plus every sample of each trace).
pub fn data_points(spec: &FitSpec) -> usize {
    spec.targets
        .iter()
        .map(|t| match &t.kind {
            TargetKind::Metric { .. } => 1,
            TargetKind::Trace { x, .. } => x.len(),
        })
        .sum()
}
