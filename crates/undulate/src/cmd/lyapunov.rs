//! `undulate lyapunov`: the largest Lyapunov exponent of a measured time series (Rosenstein).

use super::analyze::outln;
use super::common::shorten;
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::path::{Path, PathBuf};
use undulate_analysis::eigenworms::{Basis, posture_angles};
use undulate_analysis::lyapunov::{Rosenstein, RosensteinOptions, rosenstein};

/// Arguments of `lyapunov`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The series: a CSV file with a header line, or a WCON file (.wcon or .json).
    #[arg(long, value_name = "FILE")]
    pub series: PathBuf,
    /// Column to analyse. CSV: a header name. WCON: x[i] or y[i] (skeleton point i), angle[i]
    /// (tangent angle i, mean removed), or a1..a6 (eigenworm amplitudes).
    #[arg(long, value_name = "NAME")]
    pub column: String,
    /// Sampling interval (default: from the file's `t` column or WCON times, which must be uniform).
    #[arg(long, value_name = "DT")]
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

/// A named series and its times, if the file has them.
pub struct Series {
    /// Values.
    pub x: Vec<f64>,
    /// Times, if given.
    pub t: Option<Vec<f64>>,
}

/// Reads column `name` (and `t`, if present) of a CSV file with a header line (a UTF-8 byte
/// order mark, blank lines and `#` comment lines are allowed).
pub fn read_csv(path: &Path, name: &str) -> Result<Series> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(std::io::BufReader::new(file));
    let csv_error = |e: csv::Error| {
        let at = e
            .position()
            .map(|p| format!(":{}", p.line()))
            .unwrap_or_default();
        anyhow::anyhow!("{}{at}: {e}", path.display())
    };
    let cols: Vec<String> = reader
        .headers()
        .map_err(csv_error)?
        .iter()
        .map(|h| h.trim_start_matches('\u{feff}').to_string())
        .collect();
    if cols.iter().all(|c| c.is_empty()) {
        bail!("{}: empty file", path.display())
    }
    let Some(c) = cols.iter().position(|h| *h == name) else {
        bail!(
            "{}: no column {} (columns: {})",
            path.display(),
            shorten(name),
            shorten(&cols.join(", "))
        )
    };
    let tc = cols.iter().position(|h| *h == "t" || *h == "time");
    let (mut x, mut t) = (Vec::new(), Vec::new());
    let mut record = csv::StringRecord::new();
    while reader.read_record(&mut record).map_err(csv_error)? {
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        let get = |i: usize| -> Result<f64> {
            let s = record.get(i).unwrap_or("");
            s.parse::<f64>().map_err(|_| {
                anyhow::anyhow!(
                    "{}:{line}: column {:?}: {} is not a number",
                    path.display(),
                    cols[i],
                    shorten(s)
                )
            })
        };
        x.push(get(c)?);
        if let Some(tc) = tc {
            t.push(get(tc)?);
        }
    }
    Ok(Series {
        x,
        t: tc.map(|_| t),
    })
}

/// Reads a WCON file's first worm: a skeleton coordinate, tangent angle or eigenworm amplitude.
pub fn read_wcon(path: &Path, name: &str) -> Result<Series> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let w =
        undulate_body::wcon::Wcon::parse(&text).with_context(|| format!("{}", path.display()))?;
    let Some(rec) = w.data.first() else {
        bail!("{}: no data records", path.display())
    };
    let ventral_ccw = rec.ventral.as_deref() != Some("CW");
    let index = |prefix: &str| -> Option<usize> {
        name.strip_prefix(prefix)?.strip_suffix(']')?.parse().ok()
    };
    let bad = || {
        anyhow::anyhow!(
            "{}: --column {name:?}: use x[i], y[i], angle[i] or a1..a6",
            path.display()
        )
    };
    let x: Vec<f64> = if let Some(i) = index("x[") {
        rec.x
            .iter()
            .map(|r| r.get(i).copied().ok_or_else(bad))
            .collect::<Result<_>>()?
    } else if let Some(i) = index("y[") {
        rec.y
            .iter()
            .map(|r| r.get(i).copied().ok_or_else(bad))
            .collect::<Result<_>>()?
    } else {
        let angles: Vec<[f64; 48]> = rec
            .x
            .iter()
            .zip(&rec.y)
            .enumerate()
            .map(|(f, (xs, ys))| {
                let pts: Vec<[f64; 2]> = xs.iter().zip(ys).map(|(a, b)| [*a, *b]).collect();
                posture_angles(&pts, ventral_ccw)
                    .map_err(|e| anyhow::anyhow!("{}: frame {f}: {e}", path.display()))
            })
            .collect::<Result<_>>()?;
        if let Some(i) = index("angle[") {
            angles
                .iter()
                .map(|a| a.get(i).copied().ok_or_else(bad))
                .collect::<Result<_>>()?
        } else if let Some(k) = name
            .strip_prefix('a')
            .and_then(|k| k.parse::<usize>().ok())
            .filter(|k| (1..=6).contains(k))
        {
            let b = Basis::n2();
            angles.iter().map(|a| b.project(a)[k - 1]).collect()
        } else {
            return Err(bad());
        }
    };
    Ok(Series {
        x,
        t: Some(rec.t.clone()),
    })
}

/// A uniform sampling interval from times.
fn uniform_dt(t: &[f64], path: &Path) -> Result<f64> {
    anyhow::ensure!(
        t.len() >= 2,
        "{}: fewer than two times; give --dt",
        path.display()
    );
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let uniform = t
        .windows(2)
        .all(|w| ((w[1] - w[0]) - dt).abs() <= 1e-6 * dt.abs().max(1e-300));
    anyhow::ensure!(
        dt > 0.0 && uniform,
        "{}: the times are not uniformly spaced; give --dt",
        path.display()
    );
    Ok(dt)
}

/// Runs `lyapunov`.
pub fn run(args: Args) -> Result<()> {
    let path = &args.series;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let series = if ext == "wcon" || ext == "json" {
        read_wcon(path, &args.column)?
    } else {
        read_csv(path, &args.column)?
    };
    let dt = match (args.dt, &series.t) {
        (Some(dt), _) => {
            anyhow::ensure!(
                dt.is_finite() && dt > 0.0,
                "--dt {dt}: must be a positive number"
            );
            dt
        }
        (None, Some(t)) => uniform_dt(t, path)?,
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
        outln!("{}", serde_json::to_string_pretty(&rec)?);
    } else {
        outln!(
            "series          {} column {} ({} samples, dt {})",
            path.display(),
            args.column,
            series.x.len(),
            dt
        );
        outln!("method          Rosenstein (as nolds.lyap_r, fit: least squares)");
        outln!(
            "embedding       dimension {} ({}), delay {} samples ({})",
            r.emb_dim,
            r.emb_dim_from,
            r.lag,
            r.lag_from
        );
        outln!(
            "min_tsep        {} samples; trajectory_len {}; {} trajectories",
            r.min_tsep,
            r.trajectory_len,
            r.trajectories
        );
        outln!(
            "lyapunov_max    {} per time unit ({} per sample)",
            r.lyapunov_max,
            r.per_sample
        );
    }
    Ok(())
}
