//! The paper's analog experiments: a single neuron against its bias, a driven pair against the
//! coupling resistor (the paper's Fig. 6), the head oscillator pair with inhibition, and the
//! comparison with oscilloscope recordings.

use crate::mapping::Mapping;
use crate::network::{CircuitNetwork, Stage, StageKind};
use crate::scope::ScopeTrace;
use crate::signal::{self, PeriodEstimate};
use crate::system::{CircuitSystem, CircuitTrace, solve};
use serde::Serialize;
use std::path::Path;
use undulate_core::coupling::EdgeRole;
use undulate_core::model::{CircuitConfig, CircuitScale};
use undulate_core::solver::{CrateIntegrator, SolveError, TimeGrid};
use undulate_render::chart::{self, Format, Panel, Series, Stacked};

/// Why an experiment failed.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A solve failed.
    #[error("circuit solve failed: {0}")]
    Solve(#[from] SolveError),
    /// A figure could not be written.
    #[error("figure: {0}")]
    Figure(String),
    /// A measured trace has no period.
    #[error("{0}")]
    Signal(String),
}

/// Writes the experiment's panels, stacked, as a PNG of `size` pixels (drawn by undulate-render).
fn write_figure(path: &Path, size: (u32, u32), panels: Vec<Panel>) -> Result<(), ExperimentError> {
    chart::write_as(&Stacked { panels }, size, Format::Png, path)
        .map_err(|e| ExperimentError::Figure(e.to_string()))
}

/// Solves `net` from rest with unit 0 kicked by +0.5 V, over `slow_times` R4 C2.
fn run(
    net: &CircuitNetwork,
    y0: Option<Vec<f64>>,
    t_end: f64,
    samples: usize,
) -> Result<CircuitTrace, SolveError> {
    let sys = CircuitSystem::new(net);
    let y0 = y0.unwrap_or_else(|| {
        let mut y = sys.rest();
        y[0] += 0.5;
        y
    });
    solve(
        net,
        &y0,
        &TimeGrid::new(0.0, t_end, samples),
        &CircuitSystem::settings(),
        &CrateIntegrator,
    )
}

fn tail(tr: &CircuitTrace, k: usize, from: f64) -> (&[f64], &[f64]) {
    let i = tr.t.partition_point(|&t| t < from);
    (&tr.t[i..], &tr.v[k][i..])
}

/// Minimum swing (V) that counts as an oscillation: a fifth of the op-amp swing.
fn min_swing(net: &CircuitNetwork) -> f64 {
    0.2 * net.components.vsat
}

/// One bias of the single-neuron sweep.
#[derive(Debug, Clone, Serialize)]
pub struct BiasPoint {
    /// Bias (V).
    pub vb_v: f64,
    /// Whether it oscillates after the transient.
    pub oscillates: bool,
    /// Period (s), when it oscillates.
    pub period_s: Option<f64>,
    /// Peak-to-peak V after the transient (V).
    pub swing_v: f64,
}

/// The single-neuron experiment for one build.
#[derive(Debug, Clone, Serialize)]
pub struct SingleScale {
    /// "schematic" or "breadboard".
    pub scale: &'static str,
    /// Period at Vb = 0 (s).
    pub period_s: f64,
    /// Peak membrane voltage at Vb = 0 (V).
    pub v_max_v: f64,
    /// Lowest membrane voltage at Vb = 0 (V).
    pub v_min_v: f64,
    /// Lowest bias that oscillates (V), refined by bisection to 1 mV.
    pub vb_min_v: f64,
    /// Highest bias that oscillates (V).
    pub vb_max_v: f64,
    /// The mapping's prediction of the boundary, `+-s alpha_0` (V).
    pub vb_boundary_predicted_v: f64,
    /// Accepted and rejected steps of the Vb = 0 solve.
    pub steps: usize,
    /// Rejected steps of the Vb = 0 solve.
    pub rejected_steps: usize,
    /// Period (s) that the core simulator gives for the mapped `keener` model at Vb = 0, which lacks
    /// the leak `delta` and U2's saturation ([`crate::mapping::core_model`]).
    pub core_model_period_s: f64,
    /// The sweep.
    pub sweep: Vec<BiasPoint>,
    /// The dimensionless parameters.
    pub mapping: Mapping,
}

/// Results of `experiment single`.
#[derive(Debug, Clone, Serialize)]
pub struct SingleResult {
    /// Schematic values.
    pub schematic: SingleScale,
    /// Breadboard values.
    pub breadboard: SingleScale,
}

fn single_net(cfg: &CircuitConfig, scale: CircuitScale, vb: f64) -> CircuitNetwork {
    let mut c = cfg.clone();
    c.scale = scale;
    let mut net = CircuitNetwork::empty(&c);
    net.add_unit("N", vb);
    net
}

fn bias_point(
    cfg: &CircuitConfig,
    scale: CircuitScale,
    vb: f64,
) -> Result<(BiasPoint, CircuitTrace), SolveError> {
    let net = single_net(cfg, scale, vb);
    let slow = net.components.slow_time();
    let tr = run(&net, None, 24.0 * slow, 12001)?;
    let (t, v) = tail(&tr, 0, 12.0 * slow);
    let swing =
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min);
    let osc = signal::oscillates(t, v, min_swing(&net));
    let period_s = if osc {
        signal::period(t, v).ok().map(|p| p.period_s)
    } else {
        None
    };
    Ok((
        BiasPoint {
            vb_v: vb,
            oscillates: osc && period_s.is_some(),
            period_s,
            swing_v: swing,
        },
        tr,
    ))
}

fn refine(
    cfg: &CircuitConfig,
    scale: CircuitScale,
    mut inside: f64,
    mut outside: f64,
) -> Result<f64, SolveError> {
    while (inside - outside).abs() > 1e-3 {
        let mid = 0.5 * (inside + outside);
        if bias_point(cfg, scale, mid)?.0.oscillates {
            inside = mid;
        } else {
            outside = mid;
        }
    }
    Ok(inside)
}

fn single_scale(
    cfg: &CircuitConfig,
    scale: CircuitScale,
) -> Result<(SingleScale, CircuitTrace), SolveError> {
    let (p0, tr0) = bias_point(cfg, scale, 0.0)?;
    let sweep: Vec<BiasPoint> = (-40..=40)
        .map(|k| bias_point(cfg, scale, k as f64 * 0.1).map(|r| r.0))
        .collect::<Result<_, _>>()?;
    let first = sweep.iter().position(|p| p.oscillates);
    let last = sweep.iter().rposition(|p| p.oscillates);
    let (vb_min, vb_max) = match (first, last) {
        (Some(a), Some(b)) => {
            let lo = if a > 0 {
                refine(cfg, scale, sweep[a].vb_v, sweep[a - 1].vb_v)?
            } else {
                sweep[a].vb_v
            };
            let hi = if b + 1 < sweep.len() {
                refine(cfg, scale, sweep[b].vb_v, sweep[b + 1].vb_v)?
            } else {
                sweep[b].vb_v
            };
            (lo, hi)
        }
        _ => (f64::NAN, f64::NAN),
    };
    let net = single_net(cfg, scale, 0.0);
    let map = Mapping::new(&net.components);
    let slow = net.components.slow_time();
    let core_period = core_model_period(&net)?;
    let (_, v) = tail(&tr0, 0, 12.0 * slow);
    Ok((
        SingleScale {
            scale: match scale {
                CircuitScale::Schematic => "schematic",
                CircuitScale::Breadboard => "breadboard",
            },
            period_s: p0.period_s.unwrap_or(f64::NAN),
            v_max_v: v.iter().cloned().fold(f64::MIN, f64::max),
            v_min_v: v.iter().cloned().fold(f64::MAX, f64::min),
            vb_min_v: vb_min,
            vb_max_v: vb_max,
            vb_boundary_predicted_v: map.s * map.alpha_0(),
            steps: tr0.stats.steps,
            rejected_steps: tr0.stats.rejected_steps,
            core_model_period_s: core_period,
            sweep,
            mapping: map,
        },
        tr0,
    ))
}

/// The period (s) of the core simulator's run of [`crate::mapping::core_model`] for a single unit,
/// started at the circuit's kicked rest state mapped to `(v, w)`.
fn core_model_period(net: &CircuitNetwork) -> Result<f64, SolveError> {
    let map = Mapping::new(&net.components);
    let mut model = crate::mapping::core_model(net);
    let slow = net.components.slow_time() / map.t;
    let (v, u) = CircuitSystem::new(net).rest_state(0);
    model
        .initial
        .insert(net.units[0].name.clone(), [(v + 0.5) / map.s, u / map.m]);
    model.simulation.t_end = 24.0 * slow;
    model.simulation.samples = 12001;
    model.solver.rtol = 1e-9;
    model.solver.atol = 1e-12;
    let run = undulate_core::simulate(&model).map_err(|e| match e {
        undulate_core::SimulateError::Solve(s) => s,
        other => SolveError::BadInput(other.to_string()),
    })?;
    let i0 = run.trajectory.t.partition_point(|&t| t < 12.0 * slow);
    Ok(
        signal::period(&run.trajectory.t[i0..], &run.trajectory.v(0)[i0..])
            .map(|p| p.period_s * map.t)
            .unwrap_or(f64::NAN),
    )
}

/// Runs the single-neuron experiment for both builds and writes `figure`.
pub fn single(cfg: &CircuitConfig, figure: Option<&Path>) -> Result<SingleResult, ExperimentError> {
    let (schematic, trs) = single_scale(cfg, CircuitScale::Schematic)?;
    let (breadboard, _) = single_scale(cfg, CircuitScale::Breadboard)?;
    if let Some(path) = figure {
        let p = schematic.period_s;
        let i0 = trs.t.partition_point(|&t| {
            t < 12.0
                * single_net(cfg, CircuitScale::Schematic, 0.0)
                    .components
                    .slow_time()
        });
        let wave: Vec<(f64, f64)> = trs.t[i0..]
            .iter()
            .zip(&trs.v[0][i0..])
            .filter(|(t, _)| **t - trs.t[i0] <= 3.0 * p)
            .map(|(t, v)| ((t - trs.t[i0]) * 1e3, *v))
            .collect();
        let sweep = |s: &SingleScale, unit: f64| -> Vec<(f64, f64)> {
            s.sweep
                .iter()
                .filter_map(|b| b.period_s.map(|p| (b.vb_v, p * unit)))
                .collect()
        };
        let panels = vec![
            Panel {
                title: format!(
                    "Single Keener neuron, schematic values, Vb = 0: period {:.3} ms",
                    p * 1e3
                ),
                x_label: "t (ms)".into(),
                y_label: "V (V)".into(),
                series: vec![Series {
                    label: "V".into(),
                    points: wave,
                    markers: false,
                }],
            },
            Panel {
                title: format!(
                    "Period vs bias (oscillates for {:.3} V <= Vb <= {:.3} V)",
                    schematic.vb_min_v, schematic.vb_max_v
                ),
                x_label: "Vb (V)".into(),
                y_label: "period (ms; breadboard s x 10)".into(),
                series: vec![
                    Series {
                        label: "schematic (ms)".into(),
                        points: sweep(&schematic, 1e3),
                        markers: true,
                    },
                    Series {
                        label: "breadboard (s x 10)".into(),
                        points: sweep(&breadboard, 10.0),
                        markers: false,
                    },
                ],
            },
        ];
        write_figure(path, (900, 800), panels)?;
    }
    Ok(SingleResult {
        schematic,
        breadboard,
    })
}

/// One coupling resistor of the driven-pair experiment.
#[derive(Debug, Clone, Serialize)]
pub struct DelayPoint {
    /// Coupling resistor (ohm).
    pub r_c_ohm: f64,
    /// The dimensionless D = T / (C1 R_c).
    pub d: f64,
    /// Whether the driven neuron fires on (nearly) every driver cycle.
    pub fires: bool,
    /// Median delay from the driver's upward 0 V crossing to the driven neuron's (s).
    pub delay_s: Option<f64>,
    /// Fraction of driver cycles answered by a driven spike.
    pub response_fraction: f64,
}

/// Results of `experiment pair`.
#[derive(Debug, Clone, Serialize)]
pub struct PairResult {
    /// Always "breadboard": the resistor range of the paper (MOhm) is the breadboard's.
    pub scale: &'static str,
    /// Bias of the driving (oscillatory) neuron (V).
    pub vb_driver_v: f64,
    /// Bias of the driven (excitable) neuron (V).
    pub vb_driven_v: f64,
    /// Period of the driver (s).
    pub period_s: f64,
    /// Delay vs R_c.
    pub sweep: Vec<DelayPoint>,
    /// Largest R_c at which the driven neuron still fires (ohm), by bisection to 0.5%.
    pub r_c_max_firing_ohm: Option<f64>,
    /// The smallest R_c of the sweep at which it fails to fire (ohm).
    pub r_c_first_failure_ohm: Option<f64>,
}

/// The driven pair with coupling resistor `r_c` (diode stage) on the breadboard.
pub fn pair_net(cfg: &CircuitConfig, r_c: f64) -> CircuitNetwork {
    let mut c = cfg.clone();
    c.scale = CircuitScale::Breadboard;
    let mut net = CircuitNetwork::empty(&c);
    net.add_unit("V0", cfg.vb_head);
    net.add_unit("V1", cfg.vb_body);
    net.stages.push(Stage {
        from: 0,
        to: 1,
        kind: StageKind::Excitatory,
        r_c,
        diode: true,
        role: EdgeRole::GapJunction,
    });
    net
}

fn delay_point(
    cfg: &CircuitConfig,
    r_c: f64,
) -> Result<(DelayPoint, CircuitTrace, f64), SolveError> {
    let net = pair_net(cfg, r_c);
    let slow = net.components.slow_time();
    let tr = run(&net, None, 30.0 * slow, 30001)?;
    let from = 6.0 * slow;
    let (t, v0) = tail(&tr, 0, from);
    let (_, v1) = tail(&tr, 1, from);
    let p = signal::period(t, v0)
        .map(|p| p.period_s)
        .unwrap_or(f64::NAN);
    let level = 0.0;
    let arm = -0.2 * net.components.vsat;
    let e0: Vec<f64> = signal::crossings_at(t, v0, level, arm)
        .into_iter()
        .flatten()
        .collect();
    let e1: Vec<f64> = signal::crossings_at(t, v1, level, arm)
        .into_iter()
        .flatten()
        .collect();
    let mut delays = Vec::new();
    // Each driver event except the last (whose answer may fall past the end).
    for w in e0.windows(2) {
        if let Some(&r) = e1.iter().find(|&&e| e >= w[0] && e < w[1]) {
            delays.push(r - w[0]);
        }
    }
    let cycles = e0.len().saturating_sub(1).max(1);
    let frac = delays.len() as f64 / cycles as f64;
    let fires = frac >= 0.9;
    delays.sort_by(f64::total_cmp);
    let delay = if fires && !delays.is_empty() {
        Some(delays[delays.len() / 2])
    } else {
        None
    };
    let d = Mapping::new(&net.components).d_for_r_c(r_c);
    Ok((
        DelayPoint {
            r_c_ohm: r_c,
            d,
            fires,
            delay_s: delay,
            response_fraction: frac,
        },
        tr,
        p,
    ))
}

/// The coupling resistors of the sweep: 0.5 to 10 MOhm.
pub const PAIR_R_C: [f64; 14] = [
    0.5e6, 0.75e6, 1e6, 1.5e6, 2e6, 2.5e6, 3e6, 4e6, 5e6, 6e6, 7e6, 8e6, 9e6, 10e6,
];

/// Runs the driven-pair experiment and writes `figure`.
pub fn pair(cfg: &CircuitConfig, figure: Option<&Path>) -> Result<PairResult, ExperimentError> {
    let mut sweep = Vec::new();
    let mut example = None;
    let mut period = f64::NAN;
    for &r in &PAIR_R_C {
        let (pt, tr, p) = delay_point(cfg, r)?;
        if r == 2e6 {
            example = Some(tr);
        }
        period = p;
        sweep.push(pt);
    }
    let first_fail = sweep.iter().position(|p| !p.fires);
    let mut r_max = None;
    let search = |mut lo: f64, mut hi: f64| -> Result<f64, SolveError> {
        while hi / lo > 1.005 {
            let mid = (lo * hi).sqrt();
            if delay_point(cfg, mid)?.0.fires {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(lo)
    };
    match first_fail {
        Some(0) => {}
        Some(i) => r_max = Some(search(sweep[i - 1].r_c_ohm, sweep[i].r_c_ohm)?),
        None => {
            // Fires over the whole range: look further out for the failure point.
            let mut hi = 2.0 * PAIR_R_C[PAIR_R_C.len() - 1];
            while hi < 1e10 && delay_point(cfg, hi)?.0.fires {
                hi *= 2.0;
            }
            if hi < 1e10 {
                r_max = Some(search(hi / 2.0, hi)?);
            }
        }
    }
    if let (Some(path), Some(tr)) = (figure, example.as_ref()) {
        let slow = pair_net(cfg, 2e6).components.slow_time();
        let i0 = tr.t.partition_point(|&t| t < 20.0 * slow);
        let pts = |k: usize| {
            tr.t[i0..]
                .iter()
                .zip(&tr.v[k][i0..])
                .filter(|(t, _)| **t - tr.t[i0] <= 3.0 * period)
                .map(|(t, v)| (t - tr.t[i0], *v))
                .collect::<Vec<_>>()
        };
        let delays: Vec<(f64, f64)> = sweep
            .iter()
            .filter_map(|p| p.delay_s.map(|d| (p.r_c_ohm / 1e6, d * 1e3)))
            .collect();
        let panels = vec![
            Panel {
                title: "Driven pair (breadboard), R_c = 2 MOhm: head neuron V0 drives excitable V1"
                    .into(),
                x_label: "t (s)".into(),
                y_label: "V (V)".into(),
                series: vec![
                    Series {
                        label: "V0 (driver)".into(),
                        points: pts(0),
                        markers: false,
                    },
                    Series {
                        label: "V1 (driven)".into(),
                        points: pts(1),
                        markers: false,
                    },
                ],
            },
            Panel {
                title: format!(
                    "Delay of the driven spike vs R_c (fires up to {} MOhm)",
                    r_max
                        .map(|r| format!("{:.2}", r / 1e6))
                        .unwrap_or("?".into())
                ),
                x_label: "R_c (MOhm)".into(),
                y_label: "delay (ms)".into(),
                series: vec![Series {
                    label: "delay".into(),
                    points: delays,
                    markers: true,
                }],
            },
        ];
        write_figure(path, (900, 800), panels)?;
    }
    Ok(PairResult {
        scale: "breadboard",
        vb_driver_v: cfg.vb_head,
        vb_driven_v: cfg.vb_body,
        period_s: period,
        r_c_first_failure_ohm: first_fail.map(|i| sweep[i].r_c_ohm),
        sweep,
        r_c_max_firing_ohm: r_max,
    })
}

/// Results of `experiment head`.
#[derive(Debug, Clone, Serialize)]
pub struct HeadResult {
    /// "schematic" or "breadboard" (`circuit.scale`).
    pub scale: &'static str,
    /// Coupling resistor of both inhibitory stages (ohm).
    pub r_c_ohm: f64,
    /// The dimensionless D (negative: inhibition).
    pub d: f64,
    /// Period of V0 (s).
    pub period_s: f64,
    /// Period of D0 (s).
    pub period_d0_s: f64,
    /// Time from V0's upward crossing to D0's (s).
    pub lag_s: f64,
    /// lag / period (0.5 = antiphase).
    pub phase: f64,
    /// Whether |phase - 0.5| < 0.1.
    pub antiphase: bool,
    /// Period of an uncoupled neuron with the same bias (s).
    pub uncoupled_period_s: f64,
}

/// Runs the head oscillator: two oscillatory units (bias `vb_head`) with mutual inhibitory stages of
/// R_c = T / (C1 |D_head|) (`coupling.head_inhibition` of the model), starting nearly in phase.
pub fn head(
    cfg: &CircuitConfig,
    d_head: f64,
    figure: Option<&Path>,
) -> Result<HeadResult, ExperimentError> {
    let mut net = CircuitNetwork::empty(cfg);
    let map = Mapping::new(&net.components);
    let r_c = if cfg.coupling == undulate_core::model::CouplingMode::Fixed {
        cfg.r_head
    } else {
        map.r_c_for_d(d_head)
    };
    net.add_unit("V0", cfg.vb_head);
    net.add_unit("D0", cfg.vb_head);
    for (a, b) in [(1, 0), (0, 1)] {
        net.stages.push(Stage {
            from: a,
            to: b,
            kind: StageKind::Inhibitory,
            r_c,
            diode: true,
            role: EdgeRole::HeadInhibition,
        });
    }
    let sys = CircuitSystem::new(&net);
    let mut y0 = sys.rest();
    y0[0] += 0.5;
    y0[1] += 0.4;
    let slow = net.components.slow_time();
    let tr = run(&net, Some(y0), 40.0 * slow, 40001)?;
    let (t, v0) = tail(&tr, 0, 20.0 * slow);
    let (_, d0) = tail(&tr, 1, 20.0 * slow);
    let p0 = signal::period(t, v0).map_err(|e| ExperimentError::Signal(format!("V0: {e}")))?;
    let p1 = signal::period(t, d0).map_err(|e| ExperimentError::Signal(format!("D0: {e}")))?;
    let e0: Vec<f64> = signal::crossings(t, v0)
        .map_err(|e| ExperimentError::Signal(e.to_string()))?
        .0
        .into_iter()
        .flatten()
        .collect();
    let e1: Vec<f64> = signal::crossings(t, d0)
        .map_err(|e| ExperimentError::Signal(e.to_string()))?
        .0
        .into_iter()
        .flatten()
        .collect();
    let ph = signal::phase(&e0, &e1, p0.period_s).unwrap_or(f64::NAN);
    let (single, _) = bias_point(cfg, cfg.scale, cfg.vb_head)?;
    if let Some(path) = figure {
        let i0 = tr.t.partition_point(|&x| x < 20.0 * slow);
        let pts = |k: usize| {
            tr.t[i0..]
                .iter()
                .zip(&tr.v[k][i0..])
                .filter(|(x, _)| **x - tr.t[i0] <= 3.0 * p0.period_s)
                .map(|(x, v)| ((x - tr.t[i0]) * 1e3, *v))
                .collect::<Vec<_>>()
        };
        let start =
            tr.t.iter()
                .zip(&tr.v[0])
                .zip(&tr.v[1])
                .filter(|((x, _), _)| **x <= 3.0 * p0.period_s);
        #[allow(clippy::type_complexity, reason = "two channels' (time, volts) points")]
        let (s0, s1): (Vec<(f64, f64)>, Vec<(f64, f64)>) = start
            .map(|((x, a), b)| ((x * 1e3, *a), (x * 1e3, *b)))
            .unzip();
        let panels = vec![
            Panel {
                title: format!(
                    "Head oscillator, inhibitory coupling R_c = {:.3} kOhm: start (nearly in phase)",
                    r_c / 1e3
                ),
                x_label: "t (ms)".into(),
                y_label: "V (V)".into(),
                series: vec![
                    Series {
                        label: "V0".into(),
                        points: s0,
                        markers: false,
                    },
                    Series {
                        label: "D0".into(),
                        points: s1,
                        markers: false,
                    },
                ],
            },
            Panel {
                title: format!(
                    "After the transient: phase {:.3} of a period (0.5 = antiphase)",
                    ph
                ),
                x_label: "t (ms)".into(),
                y_label: "V (V)".into(),
                series: vec![
                    Series {
                        label: "V0".into(),
                        points: pts(0),
                        markers: false,
                    },
                    Series {
                        label: "D0".into(),
                        points: pts(1),
                        markers: false,
                    },
                ],
            },
        ];
        write_figure(path, (900, 800), panels)?;
    }
    Ok(HeadResult {
        scale: match cfg.scale {
            CircuitScale::Schematic => "schematic",
            CircuitScale::Breadboard => "breadboard",
        },
        r_c_ohm: r_c,
        d: -map.d_for_r_c(r_c),
        period_s: p0.period_s,
        period_d0_s: p1.period_s,
        lag_s: ph * p0.period_s,
        phase: ph,
        antiphase: (ph - 0.5).abs() < 0.1,
        uncoupled_period_s: single.period_s.unwrap_or(f64::NAN),
    })
}

/// Period and lag of a pair of traces.
#[derive(Debug, Clone, Serialize)]
pub struct TraceNumbers {
    /// Period of CH1 (s).
    pub period_s: f64,
    /// Full estimate for CH1.
    pub ch1: PeriodEstimate,
    /// Full estimate for CH2, when given.
    pub ch2: Option<PeriodEstimate>,
    /// Lag of CH2 behind CH1 (s), when CH2 is given.
    pub lag_s: Option<f64>,
}

/// Results of `compare`.
#[derive(Debug, Clone, Serialize)]
pub struct CompareResult {
    /// From the oscilloscope files.
    pub measured: TraceNumbers,
    /// From the circuit simulation of the same setup.
    pub simulated: TraceNumbers,
    /// simulated / measured period - 1.
    pub period_rel_diff: f64,
    /// Samples read per channel (file rows), kept samples, clipped samples.
    pub samples: Vec<(usize, usize, usize)>,
    /// The simulated setup in words.
    pub setup: String,
}

/// The README's setup: two identical breadboard neurons (bias `vb_head`), one-way coupling from
/// CH1's neuron through a follower and a bare `r_c` resistor into CH2's.
pub fn scope_setup(cfg: &CircuitConfig, r_c: f64) -> CircuitNetwork {
    let mut c = cfg.clone();
    c.scale = CircuitScale::Breadboard;
    let mut net = CircuitNetwork::empty(&c);
    net.add_unit("CH1", cfg.vb_head);
    net.add_unit("CH2", cfg.vb_head);
    net.stages.push(Stage {
        from: 0,
        to: 1,
        kind: StageKind::Excitatory,
        r_c,
        diode: false,
        role: EdgeRole::GapJunction,
    });
    net
}

/// The simulated scope setup after its transient: both channels, their periods and the lag.
#[derive(Debug, Clone)]
pub struct ScopeSimulation {
    /// Sample times (s), 1 ms apart, from 20 slow times `R4 C2` on.
    pub t: Vec<f64>,
    /// Membrane voltage of unit 0, the driving neuron (V).
    pub ch1: Vec<f64>,
    /// Membrane voltage of unit 1, the driven neuron (V).
    pub ch2: Vec<f64>,
    /// Period of `ch1`.
    pub ch1_period: PeriodEstimate,
    /// Period of `ch2`.
    pub ch2_period: PeriodEstimate,
    /// Lag of `ch2` behind `ch1` (s), as [`signal::lag`] measures it on recordings.
    pub lag_s: f64,
}

/// Solves a two-unit scope setup (such as [`scope_setup`], or one whose units carry their own
/// component values) from rest, the driving unit kicked up and the driven one down, long enough
/// to cover a recorded `window_s` after a transient of 20 slow times, and measures what
/// [`compare`] measures on the recording.
pub fn simulate_scope(
    net: &CircuitNetwork,
    window_s: f64,
) -> Result<ScopeSimulation, ExperimentError> {
    let sig = |e: signal::SignalError, what: &str| ExperimentError::Signal(format!("{what}: {e}"));
    let slow = net.components.slow_time();
    // Room for the alignment shift (up to a period) on both sides of the recorded window.
    let t_end = 20.0 * slow + window_s.max(4.0 * slow) + 4.0 * slow;
    let mut y0 = CircuitSystem::new(net).rest();
    y0[0] += 0.5;
    y0[1] -= 0.5;
    let tr = run(
        net,
        Some(y0),
        t_end,
        ((t_end / 1e-3).round() as usize + 1).max(1001),
    )?;
    let (t, s1) = tail(&tr, 0, 20.0 * slow);
    let (_, s2) = tail(&tr, 1, 20.0 * slow);
    let p1 = signal::period(t, s1).map_err(|e| sig(e, "simulated CH1"))?;
    let p2 = signal::period(t, s2).map_err(|e| sig(e, "simulated CH2"))?;
    let s_lag = signal::lag(t, s1, t, s2, p1.period_s)
        .map_err(|e| sig(e, "simulated lag"))?
        .0;
    Ok(ScopeSimulation {
        t: t.to_vec(),
        ch1: s1.to_vec(),
        ch2: s2.to_vec(),
        ch1_period: p1,
        ch2_period: p2,
        lag_s: s_lag,
    })
}

/// Compares recorded traces with the simulated breadboard setup and writes the figure (simulation
/// above, measurement below).
pub fn compare(
    cfg: &CircuitConfig,
    ch1: &ScopeTrace,
    ch2: Option<&ScopeTrace>,
    r_c: f64,
    figure: Option<&Path>,
) -> Result<CompareResult, ExperimentError> {
    let sig = |e: signal::SignalError, what: &str| ExperimentError::Signal(format!("{what}: {e}"));
    let m1 = signal::period(&ch1.t, &ch1.v).map_err(|e| sig(e, &ch1.origin))?;
    let m2 = ch2
        .map(|c| signal::period(&c.t, &c.v).map_err(|e| sig(e, &c.origin)))
        .transpose()?;
    let m_lag = match ch2 {
        Some(c) => Some(
            signal::lag(&ch1.t, &ch1.v, &c.t, &c.v, m1.period_s)
                .map_err(|e| sig(e, "lag"))?
                .0,
        ),
        None => None,
    };
    let net = scope_setup(cfg, r_c);
    let window = ch1.t.last().copied().unwrap_or(0.0) - ch1.t.first().copied().unwrap_or(0.0);
    let sim = simulate_scope(&net, window)?;
    let (t, s1, s2) = (&sim.t[..], &sim.ch1[..], &sim.ch2[..]);
    let (p1, p2, s_lag) = (sim.ch1_period, sim.ch2_period, sim.lag_s);
    if let Some(path) = figure {
        // Align the simulation's first CH1 event with the measurement's.
        let me = signal::crossings(&ch1.t, &ch1.v)
            .ok()
            .and_then(|c| c.0.into_iter().flatten().next())
            .unwrap_or(ch1.t[0]);
        let se = signal::crossings(t, s1)
            .ok()
            .and_then(|c| c.0.into_iter().flatten().next())
            .unwrap_or(t[0]);
        let shift = se - me;
        let (lo, hi) = (ch1.t[0], *ch1.t.last().unwrap_or(&ch1.t[0]));
        let sim = |x: &[f64]| {
            t.iter()
                .zip(x)
                .map(|(tt, v)| (tt - shift, *v))
                .filter(|(tt, _)| *tt >= lo && *tt <= hi)
                .collect::<Vec<_>>()
        };
        let mut sim_series = vec![Series {
            label: "CH1 (driving)".into(),
            points: sim(s1),
            markers: false,
        }];
        let mut meas = vec![Series {
            label: "CH1".into(),
            points: ch1.t.iter().copied().zip(ch1.v.iter().copied()).collect(),
            markers: false,
        }];
        if let Some(c) = ch2 {
            sim_series.push(Series {
                label: "CH2 (driven)".into(),
                points: sim(s2),
                markers: false,
            });
            meas.push(Series {
                label: "CH2".into(),
                points: c.t.iter().copied().zip(c.v.iter().copied()).collect(),
                markers: false,
            });
        }
        let panels = vec![
            Panel {
                title: format!(
                    "Simulation (breadboard values, R_c = {:.1} MOhm): period {:.4} s, lag {:.4} s",
                    r_c / 1e6,
                    p1.period_s,
                    s_lag
                ),
                x_label: "t (s)".into(),
                y_label: "V (V)".into(),
                series: sim_series,
            },
            Panel {
                title: format!(
                    "Measurement: period {:.4} s{}",
                    m1.period_s,
                    m_lag.map(|l| format!(", lag {l:.4} s")).unwrap_or_default()
                ),
                x_label: "t (s)".into(),
                y_label: "V (V)".into(),
                series: meas,
            },
        ];
        write_figure(path, (1000, 800), panels)?;
    }
    let mut samples = vec![(ch1.rows, ch1.t.len(), ch1.clipped)];
    if let Some(c) = ch2 {
        samples.push((c.rows, c.t.len(), c.clipped));
    }
    Ok(CompareResult {
        period_rel_diff: p1.period_s / m1.period_s - 1.0,
        measured: TraceNumbers {
            period_s: m1.period_s,
            ch1: m1,
            ch2: m2,
            lag_s: m_lag,
        },
        simulated: TraceNumbers {
            period_s: p1.period_s,
            ch1: p1,
            ch2: Some(p2),
            lag_s: ch2.map(|_| s_lag),
        },
        samples,
        setup: format!(
            "two breadboard neurons (Vb = {} V), CH1 -> follower -> {} ohm -> CH2 (no diode, as the README's setup)",
            cfg.vb_head, r_c
        ),
    })
}
