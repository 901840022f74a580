//! `undulate analyze`: measure the wave of a model: periods, 1:1 locking, phase lags, antiphase,
//! wavelength, amplitude profile, sinusoidality, the largest Lyapunov exponent, eigenworms, and the
//! comparison with real worms.

use super::common::ModelArgs;
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::PathBuf;
use undulate_analysis::compare::{ComparisonRow, DEFAULT_SECONDS_PER_TIME_UNIT, compare, table};
use undulate_analysis::eigenworms::{Basis, EigenwormSummary};
use undulate_analysis::lyapunov::{BenettinOptions, Spectrum, benettin};
use undulate_analysis::wave::{WaveMetrics, WaveOptions};
use undulate_core::output::{Provenance, write_json};
use undulate_core::system::NetworkSystem;

/// `println!` that stops quietly when stdout is closed (e.g. piped into `head`).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut out = std::io::stdout().lock();
        if let Err(e) = writeln!(out, $($arg)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
        }
    }};
}
pub(crate) use outln;

/// Arguments of `analyze`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print JSON instead of the readable table.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON to this file (atomically).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Start of the analysis window (default: a quarter into the run).
    #[arg(long, value_name = "T")]
    pub t_min: Option<f64>,
    /// Model time over which the Lyapunov exponents are measured (0 skips them).
    #[arg(long, value_name = "T", default_value_t = 1000.0)]
    pub lyapunov_time: f64,
    /// Number of Lyapunov exponents (the leading spectrum).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub exponents: usize,
    /// Seconds per model time unit, for the comparison with real worms.
    #[arg(long, value_name = "S", default_value_t = DEFAULT_SECONDS_PER_TIME_UNIT)]
    pub seconds_per_unit: f64,
    /// Model time between the postures projected onto eigenworms.
    #[arg(long, value_name = "DT", default_value_t = 0.5)]
    pub frame_step: f64,
}

/// Eigenworm statistics without the per-frame series.
#[derive(Serialize)]
struct EigenwormRecord {
    frames: usize,
    cumulative_variance: Vec<f64>,
    amplitude_std: Vec<f64>,
    /// Cycles per time unit of the phase atan2(a3, a2) of modes 2-3, the travelling-wave pair.
    phase_frequency: Option<f64>,
}

#[derive(Serialize)]
struct LyapunovRecord {
    method: &'static str,
    interval: f64,
    transient: f64,
    #[serde(flatten)]
    spectrum: Spectrum,
}

#[derive(Serialize)]
struct Record<'a> {
    #[serde(flatten)]
    provenance: &'a Provenance,
    #[serde(flatten)]
    metrics: &'a WaveMetrics,
    lyapunov: Option<LyapunovRecord>,
    eigenworms: Option<EigenwormRecord>,
    seconds_per_time_unit: f64,
    comparison: Vec<ComparisonRow>,
}

/// Runs `analyze`.
pub fn run(args: Args) -> Result<()> {
    for (flag, v) in [
        ("--seconds-per-unit", args.seconds_per_unit),
        ("--frame-step", args.frame_step),
    ] {
        anyhow::ensure!(
            v.is_finite() && v > 0.0,
            "{flag} {v}: must be a positive number"
        );
    }
    anyhow::ensure!(
        args.lyapunov_time.is_finite() && args.lyapunov_time >= 0.0,
        "--lyapunov-time {}: must be >= 0",
        args.lyapunov_time
    );
    let loaded = args.model.load()?;
    let model = &loaded.model;
    let run = undulate_core::simulate(model)
        .with_context(|| format!("simulating {}", loaded.provenance.model_source))?;
    let traj = &run.trajectory;
    let opts = WaveOptions {
        t_min: args.t_min,
        ..WaveOptions::default()
    };
    let mut metrics = WaveMetrics::from_run(traj, &run.network, &model.muscles, &opts);
    let t_min = metrics.window[0];
    let start = traj
        .t
        .partition_point(|&t| t < t_min)
        .min(traj.len().saturating_sub(1));

    // Lyapunov exponents from the state at the start of the window (past the transient).
    let lyapunov = if args.lyapunov_time > 0.0 {
        let sys = NetworkSystem::new(&run.network);
        let n = traj.neurons();
        let x0: Vec<f64> = (0..n)
            .map(|k| traj.v(k)[start])
            .chain((0..n).map(|k| traj.w(k)[start]))
            .collect();
        let interval = 1.0;
        let bo = BenettinOptions {
            exponents: args.exponents,
            interval,
            transient: 50.0,
            time: args.lyapunov_time,
            settings: undulate_core::solver::SolverSettings {
                rtol: 1e-9,
                atol: 1e-11,
                ..undulate_core::solver::SolverSettings::tight()
            },
            ..BenettinOptions::default()
        };
        let s = benettin(&sys, &x0, &bo, undulate_core::integrator_of(model))
            .context("Lyapunov exponents (Benettin)")?;
        metrics.lyapunov_max = s.exponents.first().copied();
        Some(LyapunovRecord {
            method: "benettin",
            interval,
            transient: bo.transient,
            spectrum: s,
        })
    } else {
        None
    };

    // Eigenworms of the postures in the window.
    let frames = undulate_body::posture::frame_indices(
        &traj.t,
        t_min,
        traj.t[traj.len() - 1],
        args.frame_step,
    );
    let eigenworms = if frames.len() >= 3 {
        match undulate_body::skeletons_of_run(model, &run.network, traj, &frames) {
            Ok((_, _, sk)) => {
                let points: Vec<Vec<[f64; 2]>> = sk.into_iter().map(|s| s.points).collect();
                let times: Vec<f64> = frames.iter().map(|&i| traj.t[i]).collect();
                // undulate's ventral side is counter-clockwise (undulate_body::posture).
                let e = EigenwormSummary::from_skeletons(&Basis::n2(), &points, &times, true)?;
                metrics.eigenworm_variance_4 =
                    Some(e.eigenworm_variance_4).filter(|v| v.is_finite());
                Some(EigenwormRecord {
                    frames: e.frames,
                    cumulative_variance: e.cumulative_variance,
                    amplitude_std: e.amplitude_std,
                    phase_frequency: e.phase_frequency,
                })
            }
            // A network without muscles (no dorsal/ventral pairs) has no posture: say so, go on.
            Err(e) => {
                eprintln!("note: no eigenworm analysis: {e}");
                None
            }
        }
    } else {
        None
    };

    let comparison = compare(
        &metrics,
        args.seconds_per_unit,
        metrics.eigenworm_variance_4,
    );
    let record = Record {
        provenance: &loaded.provenance,
        metrics: &metrics,
        lyapunov,
        eigenworms,
        seconds_per_time_unit: args.seconds_per_unit,
        comparison,
    };
    if let Some(path) = &args.out {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            super::common::ensure_dir(dir)?;
        }
        write_json(path, &record)?;
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&record)?);
    } else {
        print_table(&record);
    }
    Ok(())
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("-".to_string(), |v| format!("{v:.digits$}"))
}

fn print_table(r: &Record) {
    let m = r.metrics;
    outln!(
        "model {} (fingerprint {}), window t = {} .. {}",
        r.provenance.model_source,
        r.provenance.model_fingerprint,
        m.window[0],
        m.window[1]
    );
    outln!(
        "head period        {}   (frequency {})",
        opt(m.period, 5),
        opt(m.frequency, 6)
    );
    outln!("head antiphase     {} of a cycle", opt(m.head_antiphase, 4));
    outln!();
    outln!(
        "{:>4} {:>8} {:>7} {:>7} {:>9} {:>9} {:>9} {:>10} {:>10} {:>9}",
        "pair",
        "position",
        "ratio",
        "locked",
        "lag",
        "lag/T",
        "D-V",
        "seg. lag",
        "amplitude",
        "sinusoid."
    );
    for p in &m.pairs {
        outln!(
            "{:>4} {:>8.4} {:>7} {:>7} {:>9} {:>9} {:>9} {:>10} {:>10} {:>9}",
            p.pair,
            p.position,
            opt(p.firing_ratio, 4),
            if p.locked { "yes" } else { "NO" },
            opt(p.lag, 3),
            opt(p.lag_fraction, 4),
            opt(p.antiphase, 4),
            opt(p.segment_lag, 3),
            opt(p.bending_amplitude, 4),
            opt(p.sinusoidality, 4)
        );
    }
    if m.pairs.is_empty() {
        for n in &m.neurons {
            outln!(
                "{:>8}: {} firings, period {}, jitter {}",
                n.name,
                n.firings,
                opt(n.period, 5),
                opt(n.jitter, 4)
            );
        }
    }
    outln!();
    outln!(
        "all pairs locked 1:1   {}",
        if m.all_locked {
            "yes"
        } else {
            "NO (wave metrics that need a single travelling wave are undefined)"
        }
    );
    outln!("wave direction         {:?}", m.wave_direction);
    outln!(
        "wave speed             {} body lengths per time unit",
        opt(m.wave_speed, 5)
    );
    outln!(
        "wavelength             {} body lengths (bending), {} (neural lags)",
        opt(m.wavelength_body_lengths, 4),
        opt(m.neural_wavelength_body_lengths, 4)
    );
    outln!("sinusoidality          {}", opt(m.sinusoidality, 4));
    if let Some(l) = &r.lyapunov {
        let s = &l.spectrum;
        let parts: Vec<String> = s
            .exponents
            .iter()
            .zip(&s.std_error)
            .map(|(e, se)| format!("{e:.5} +- {se:.5}"))
            .collect();
        outln!(
            "Lyapunov (Benettin)    {} per time unit over {} time units",
            parts.join(", "),
            s.time
        );
    }
    if let Some(e) = &r.eigenworms {
        outln!(
            "eigenworms             modes 1-4 explain {} of posture variance ({} frames); modes 2-3 phase {} cycles per time unit",
            opt(m.eigenworm_variance_4, 4),
            e.frames,
            opt(e.phase_frequency, 5)
        );
    }
    outln!();
    outln!(
        "real worms (time scale {} s per unit):",
        r.seconds_per_time_unit
    );
    outln!("{}", table(&r.comparison).trim_end());
}
