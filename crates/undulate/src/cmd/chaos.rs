//! `undulate chaos`: every marker of chaos of a measured series on one embedding, with one
//! verdict ([`undulate_analysis::chaos::analyze`]): the largest Lyapunov exponent, the spectrum
//! and its Kaplan-Yorke dimension, the correlation dimension, the surrogate test, the 0-1 test
//! and recurrence quantification. `--plot` draws the four-panel figure
//! ([`undulate_render::chaos`]).

use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::path::{Path, PathBuf};
use undulate_analysis::chaos::{ChaosOptions, ChaosReport, JointReport, analyze, analyze_joint};
use undulate_analysis::series::{Series, read_series, uniform_dt, wcon_series};

/// Arguments of `chaos`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The series: a CSV file with a header line, or a WCON file (.wcon, .json or .wcon.zip).
    #[arg(
        long,
        value_name = "FILE",
        conflicts_with = "recording",
        required_unless_present = "recording"
    )]
    pub series: Option<PathBuf>,
    /// A tracked worm's WCON file: its eigenworm amplitudes a1..a(--modes) of --worm embedded
    /// jointly (each with its delays), or with --column that one quantity.
    #[arg(long, value_name = "FILE.wcon")]
    pub recording: Option<PathBuf>,
    /// With --recording and no --column: the eigenworm amplitudes a1..aK embedded jointly.
    #[arg(long, value_name = "K", default_value_t = 4, requires = "recording",
          value_parser = clap::builder::TypedValueParser::map(
              clap::value_parser!(u64).range(1..=6), |v| v as usize))]
    pub modes: usize,
    /// With --recording: the id of the worm (default: the first in the file).
    #[arg(long, value_name = "ID", requires = "recording")]
    pub worm: Option<String>,
    /// Column to analyse. CSV: a header name. WCON: x[i], y[i], angle[i] or a1..a6.
    #[arg(long, value_name = "NAME", required_unless_present = "recording")]
    pub column: Option<String>,
    /// Sampling interval (default: from the file's `t` column or WCON times, which must be
    /// uniform).
    #[arg(long, value_name = "DT", value_parser = super::common::positive)]
    pub dt: Option<f64>,
    /// Surrogates of the surrogate test.
    #[arg(long, value_name = "N", default_value_t = ChaosOptions::default().surrogates,
          value_parser = clap::builder::TypedValueParser::map(
              clap::value_parser!(u64).range(1..=10_000), |v| v as usize))]
    pub surrogates: usize,
    /// Seed of the surrogates and the 0-1 test.
    #[arg(long, value_name = "SEED", default_value_t = ChaosOptions::default().seed)]
    pub seed: u64,
    /// Draw the four-panel figure (divergence, correlation slopes, surrogates, recurrence plot)
    /// to this file (.png or .svg).
    #[arg(long, value_name = "FIG.png")]
    pub plot: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The JSON record: the input, then the report's fields.
#[derive(Serialize)]
struct Record<'a> {
    program: &'static str,
    version: &'static str,
    /// No model: the input series.
    model: Option<String>,
    series: String,
    column: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    worm: Option<&'a str>,
    #[serde(flatten)]
    report: &'a ChaosReport,
}

/// The series of worm `id` (the first when `None`) of a WCON file.
fn recording_series(path: &Path, id: Option<&str>, column: &str) -> Result<Series> {
    let mut w = undulate_body::wcon::read_path(path)?;
    if let Some(id) = id {
        let Some(k) = w.worms.iter().position(|r| r.id == id) else {
            let ids: Vec<&str> = w.worms.iter().map(|r| r.id.as_str()).collect();
            bail!(
                "{}: no worm {id:?} (worms: {})",
                path.display(),
                ids.join(", ")
            );
        };
        w.worms.swap(0, k);
    }
    Ok(wcon_series(&w, &path.display().to_string(), column)?)
}

/// The JSON record of the joint embedding: the input, then the report's fields.
#[derive(Serialize)]
struct JointRecord<'a> {
    program: &'static str,
    version: &'static str,
    /// No model: the input recording.
    model: Option<String>,
    recording: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    worm: Option<&'a str>,
    #[serde(flatten)]
    report: &'a JointReport,
}

/// `--recording` without `--column`: eigenworm amplitudes a1..aK embedded jointly.
fn run_joint(args: &Args, path: &Path) -> Result<()> {
    if let Some(plot) = &args.plot {
        bail!(
            "--plot {}: the figure is of one series; give --column (e.g. a2) with --recording",
            plot.display()
        );
    }
    let mut channels = Vec::new();
    let mut times: Option<Vec<f64>> = None;
    for k in 1..=args.modes {
        let name = format!("a{k}");
        let s = recording_series(path, args.worm.as_deref(), &name)?;
        if times.is_none() {
            times = s.t.clone();
        }
        channels.push((name, s.x));
    }
    let dt = match (args.dt, &times) {
        (Some(dt), _) => dt,
        (None, Some(t)) => uniform_dt(t, &path.display().to_string())?,
        (None, None) => bail!("{}: no frame times; give --dt", path.display()),
    };
    let r = analyze_joint(
        &channels,
        dt,
        &ChaosOptions::default().series,
        ChaosOptions::default().dimension_tolerance,
    )
    .with_context(|| format!("{} amplitudes a1..a{}", path.display(), args.modes))?;
    if args.json {
        let rec = JointRecord {
            program: "undulate",
            version: undulate_core::VERSION,
            model: None,
            recording: path.display().to_string(),
            worm: args.worm.as_deref(),
            report: &r,
        };
        println!("{}", serde_json::to_string_pretty(&rec)?);
    } else {
        println!(
            "{}: {} embedded jointly ({} delays each, lags {:?} frames, {} coordinates), {} \
             frames every {} s",
            path.display(),
            r.channels.join(", "),
            r.delays_per_channel,
            r.lags,
            r.emb_dim,
            r.samples,
            r.dt
        );
        println!("verdict: {} ({})", r.verdict, r.reason);
        println!("lyapunov_max: {:.4} per time unit", r.lyapunov_max);
        println!("correlation_dimension: {}", opt(r.correlation_dimension));
    }
    Ok(())
}

/// Runs `chaos`.
pub fn run(args: Args) -> Result<()> {
    let (path, column) = match (&args.series, &args.recording) {
        (Some(p), _) => (p.clone(), args.column.clone().unwrap_or_default()),
        (None, Some(p)) => match &args.column {
            Some(c) => (p.clone(), c.clone()),
            None => return run_joint(&args, p),
        },
        (None, None) => bail!("give --series FILE --column NAME or --recording FILE.wcon"),
    };
    let series = match &args.recording {
        Some(p) => recording_series(p, args.worm.as_deref(), &column)?,
        None => read_series(&path, &column)?,
    };
    let dt = match (args.dt, &series.t) {
        (Some(dt), _) => dt,
        (None, Some(t)) => uniform_dt(t, &path.display().to_string())?,
        (None, None) => bail!("{}: no `t` column; give --dt", path.display()),
    };
    let opts = ChaosOptions {
        surrogates: args.surrogates,
        seed: args.seed,
        ..Default::default()
    };
    let r = analyze(&series.x, dt, &opts)
        .with_context(|| format!("{} column {column}", path.display()))?;
    if let Some(plot) = &args.plot {
        if let Some(dir) = plot.parent().filter(|d| !d.as_os_str().is_empty()) {
            super::common::ensure_dir(dir)?;
        }
        let title = format!("{} column {column}: markers of chaos", path.display());
        undulate_render::chaos::write_chaos(plot, &r, &title)
            .with_context(|| format!("--plot {}", plot.display()))?;
    }
    if args.json {
        let rec = Record {
            program: "undulate",
            version: undulate_core::VERSION,
            model: None,
            series: path.display().to_string(),
            column: &column,
            worm: args.worm.as_deref(),
            report: &r,
        };
        println!("{}", serde_json::to_string_pretty(&rec)?);
    } else {
        print_report(&path.display().to_string(), &column, &r);
    }
    Ok(())
}

fn opt(v: Option<f64>) -> String {
    v.map_or("none".into(), |v| format!("{v:.4}"))
}

/// The readable report.
fn print_report(origin: &str, column: &str, r: &ChaosReport) {
    let l = &r.largest;
    println!(
        "series                 {origin} column {column} ({} samples, dt {})",
        r.samples, r.dt
    );
    println!(
        "embedding              dimension {} ({}), delay {} samples ({}), Theiler window {}",
        l.emb_dim, l.emb_dim_from, l.lag, l.lag_from, l.min_tsep
    );
    println!("noise                  {}", r.noise.reason);
    println!(
        "lyapunov_max           {:.4} per time unit (from {}; Rosenstein {:.4}, Kantz {:.4})",
        r.lyapunov_max, r.lyapunov_max_from, l.lyapunov_max, l.kantz.lyapunov_max
    );
    let spec: Vec<String> = r
        .lyapunov_spectrum
        .iter()
        .map(|v| format!("{v:.4}"))
        .collect();
    println!("lyapunov_spectrum      {}", spec.join(", "));
    println!("kaplan_yorke_dimension {:.3}", r.kaplan_yorke_dimension);
    println!("correlation_dimension  {}", opt(r.correlation_dimension));
    println!(
        "surrogates             statistic {:.4}, p_value {:.3} ({} IAAFT surrogates{})",
        r.surrogates.statistic,
        r.surrogates.p_value,
        r.surrogates.count,
        if r.surrogates.rejected {
            ", linear noise rejected"
        } else {
            ""
        }
    );
    println!("zero_one               K {:.3}", r.zero_one.k);
    println!(
        "recurrence             rate {:.4}, determinism {:.3}, laminarity {:.3}",
        r.recurrence.rate, r.recurrence.determinism, r.recurrence.laminarity
    );
    println!("verdict                {}", r.verdict);
    println!("reason                 {}", r.reason);
}
