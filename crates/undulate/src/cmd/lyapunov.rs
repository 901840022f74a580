//! `undulate lyapunov`: the largest Lyapunov exponent of a measured time series (Rosenstein).

use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::path::PathBuf;
use undulate_analysis::lyapunov::{Rosenstein, RosensteinOptions, rosenstein};
use undulate_analysis::series::{read_series, uniform_dt};

/// Arguments of `lyapunov`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The series: a CSV file with a header line, or a WCON file (.wcon, .json or .wcon.zip,
    /// read by the WCON reader: times in seconds, lengths in millimetres).
    #[arg(long, value_name = "FILE")]
    pub series: PathBuf,
    /// Column to analyse. CSV: a header name. WCON: x[i] or y[i] (skeleton point i), angle[i]
    /// (tangent angle i, mean removed), or a1..a6 (eigenworm amplitudes).
    #[arg(long, value_name = "NAME")]
    pub column: String,
    /// Sampling interval (default: from the file's `t` column or WCON times, which must be uniform).
    #[arg(long, value_name = "DT", value_parser = super::common::positive)]
    pub dt: Option<f64>,
    /// Embedding dimension (default: false nearest neighbours).
    #[arg(long, value_name = "M")]
    pub emb_dim: Option<usize>,
    /// Embedding delay in samples (default: autocorrelation below 1 - 1/e).
    #[arg(long, value_name = "L")]
    pub lag: Option<usize>,
    /// Smallest separation in samples of a point and its neighbour (default: the mean period).
    #[arg(long, value_name = "N")]
    pub min_tsep: Option<usize>,
    /// Steps the neighbours are followed (at least 2: the exponent is a slope).
    #[arg(long, value_name = "N", default_value_t = 20,
          value_parser = clap::builder::TypedValueParser::map(
              clap::value_parser!(u64).range(2..=1_000_000), |v| v as usize))]
    pub trajectory_len: usize,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Record<'a> {
    program: &'static str,
    version: &'static str,
    /// No model: the input series.
    model: Option<String>,
    series: String,
    column: &'a str,
    samples: usize,
    dt: f64,
    method: &'static str,
    #[serde(flatten)]
    result: &'a Rosenstein,
}

/// Runs `lyapunov`.
pub fn run(args: Args) -> Result<()> {
    let path = &args.series;
    let series = read_series(path, &args.column)?;
    let dt = match (args.dt, &series.t) {
        (Some(dt), _) => {
            anyhow::ensure!(
                dt.is_finite() && dt > 0.0,
                "--dt {dt}: must be a positive number"
            );
            dt
        }
        (None, Some(t)) => uniform_dt(t, &path.display().to_string())?,
        (None, None) => bail!("{}: no `t` column; give --dt", path.display()),
    };
    let opts = RosensteinOptions {
        emb_dim: args.emb_dim,
        lag: args.lag,
        min_tsep: args.min_tsep,
        trajectory_len: args.trajectory_len,
        fit_offset: 0,
    };
    let r = rosenstein(&series.x, dt, &opts)
        .with_context(|| format!("{} column {}", path.display(), args.column))?;
    if args.json {
        let rec = Record {
            program: "undulate",
            version: undulate_core::VERSION,
            model: None,
            series: path.display().to_string(),
            column: &args.column,
            samples: series.x.len(),
            dt,
            method: "rosenstein",
            result: &r,
        };
        println!("{}", serde_json::to_string_pretty(&rec)?);
    } else {
        println!(
            "series          {} column {} ({} samples, dt {})",
            path.display(),
            args.column,
            series.x.len(),
            dt
        );
        println!("method          Rosenstein (as nolds.lyap_r, fit: least squares)");
        println!(
            "embedding       dimension {} ({}), delay {} samples ({})",
            r.emb_dim, r.emb_dim_from, r.lag, r.lag_from
        );
        println!(
            "min_tsep        {} samples; trajectory_len {}; {} trajectories",
            r.min_tsep, r.trajectory_len, r.trajectories
        );
        println!(
            "lyapunov_max    {} per time unit ({} per sample)",
            r.lyapunov_max, r.per_sample
        );
    }
    Ok(())
}
