//! `undulate sweep`: parameter sweeps, lesions and noise ensembles (see docs/sweep.md).
//!
//! * `undulate sweep SPEC.toml --out results.parquet [--format csv] [--shard K/N]`
//! * `undulate sweep merge results-*.parquet --out results.parquet`
//! * `undulate sweep plot results.parquet --metric all_locked --x coupling.gap --y coupling.head_inhibition --out map.png`

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use undulate_sweep::plot::{PlotSpec, plot};
use undulate_sweep::runner::{self, Format, Options, Shard};
use undulate_sweep::spec::Spec;
use undulate_sweep::table::Table;

/// Output table format.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum FormatArg {
    /// Apache Parquet (pandas, polars, arrow).
    Parquet,
    /// CSV with a header row.
    Csv,
}

/// Arguments of `sweep`: run a spec, or one of the subcommands.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    /// A subcommand of `sweep` (`merge`, `plot`, ...), or none to run a spec.
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    /// The run of a spec, without a subcommand.
    #[command(flatten)]
    pub run: RunArgs,
}

/// Running a spec.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Sweep specification (TOML; see docs/sweep.md).
    #[arg(value_name = "SPEC.toml")]
    pub spec: Option<PathBuf>,
    /// Results file (one row per run). Rerunning the same command resumes an interrupted sweep.
    #[arg(long, short, value_name = "FILE", default_value = "results.parquet")]
    pub out: PathBuf,
    /// Table format (default: from the extension of --out, Parquet otherwise).
    #[arg(long, value_enum)]
    pub format: Option<FormatArg>,
    /// Run only the K-th of N interleaved parts of the runs (for cluster job arrays; join the
    /// parts with `undulate sweep merge`).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Replace --out even when it holds another sweep's (or shard's) finished results, and
    /// recompute it when it holds this one's.
    #[arg(long)]
    pub force: bool,
    /// Refuse sweeps of more runs than this (all shards together).
    #[arg(long, value_name = "N", default_value_t = runner::DEFAULT_MAX_RUNS,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub max_runs: u64,
}

/// `sweep` subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum SweepCommand {
    /// Join the results of the shards of one sweep into one file, rows in run order.
    Merge(MergeArgs),
    /// Heat map of a metric over two parameters, or a line plot over one.
    Plot(PlotArgs),
    /// Gait adaptation (docs/gait.md): frequency, wavelength and speed over
    /// `environment.medium` for several sweeps of elastic models, with the published ranges
    /// drawn; prints the table (medium x variant) as Markdown.
    Gait(GaitArgs),
}

/// Arguments of `sweep gait`.
#[derive(clap::Args, Debug)]
pub struct GaitArgs {
    /// Results of sweeps over environment.medium (Parquet or CSV), one per variant; each is
    /// labelled by its file name without the extension.
    #[arg(required = true, value_name = "RESULTS")]
    pub results: Vec<PathBuf>,
    /// Figure: .png, .svg, .jpg or .jpeg (the format follows the extension; others are refused).
    #[arg(long, short, value_name = "FILE", default_value = "gait.png")]
    pub out: PathBuf,
}

/// Arguments of `sweep merge`.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Shard results (Parquet or CSV).
    #[arg(required = true, value_name = "SHARD")]
    pub inputs: Vec<PathBuf>,
    /// The joined file.
    #[arg(long, short, value_name = "FILE")]
    pub out: PathBuf,
    /// Table format (default: from the extension of --out).
    #[arg(long, value_enum)]
    pub format: Option<FormatArg>,
    /// Merge even when shards or runs of the sweep are missing (they are counted, not an error).
    #[arg(long)]
    pub allow_missing: bool,
}

/// Arguments of `sweep plot`.
#[derive(clap::Args, Debug)]
pub struct PlotArgs {
    /// Results (Parquet or CSV).
    #[arg(value_name = "RESULTS")]
    pub results: PathBuf,
    /// Metric column (e.g. all_locked, period, pairs.5.lag).
    #[arg(long, default_value = "all_locked")]
    pub metric: String,
    /// Parameter on the x axis (default: the first swept parameter).
    #[arg(long)]
    pub x: Option<String>,
    /// Parameter on the y axis: draws a heat map (default: the second swept parameter, if any).
    #[arg(long)]
    pub y: Option<String>,
    /// Line plot even when there are two parameters.
    #[arg(long, conflicts_with = "y")]
    pub line: bool,
    /// For a line plot, one line per value of this column (e.g. lesion).
    #[arg(long)]
    pub by: Option<String>,
    /// Figure: .png, .svg, .jpg or .jpeg (the format follows the extension; others are refused).
    #[arg(long, short, value_name = "FILE", default_value = "sweep.png")]
    pub out: PathBuf,
}

fn format_of(arg: Option<FormatArg>, out: &Path) -> Format {
    match arg {
        Some(FormatArg::Csv) => Format::Csv,
        Some(FormatArg::Parquet) => Format::Parquet,
        None if out
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv")) =>
        {
            Format::Csv
        }
        None => Format::Parquet,
    }
}

/// Runs `sweep`.
pub fn run(args: Args) -> Result<()> {
    match args.command {
        Some(SweepCommand::Merge(m)) => merge(m),
        Some(SweepCommand::Plot(p)) => plot_cmd(p),
        Some(SweepCommand::Gait(g)) => gait_cmd(g),
        None => run_spec(args.run),
    }
}

fn run_spec(a: RunArgs) -> Result<()> {
    let Some(path) = a.spec else {
        bail!(
            "give a sweep spec (undulate sweep SPEC.toml --out results.parquet), or a subcommand: merge, plot"
        )
    };
    let spec = Spec::load(&path)?;
    let shard: Shard = match &a.shard {
        Some(s) => s.parse()?,
        None => Shard::default(),
    };
    let format = format_of(a.format, &a.out);
    let provenance = serde_json::json!({
        "program": "undulate",
        "version": undulate_core::VERSION,
        "spec_source": path.display().to_string(),
        "model_source": spec.model.origin(),
        "fixed_overrides": spec.fixed,
    });
    let opts = Options {
        out: a.out.clone(),
        format,
        shard,
        provenance,
        max_batches: None,
        force: a.force,
        max_runs: a.max_runs,
        cancel: None,
    };
    runner::check(&spec, &opts)?;
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        super::common::ensure_dir(dir)?;
    }
    remove_temporaries_on_signals();
    let total = spec.total_runs();
    eprintln!(
        "sweep {}: {} runs{} -> {}",
        path.display(),
        total,
        if shard.n > 1 {
            format!(", shard {shard}: {} of them", shard.len(total))
        } else {
            String::new()
        },
        a.out.display()
    );
    let bar = super::progress::Bar::new("sweep");
    let silent = undulate_core::progress::Silent;
    let progress: &dyn undulate_core::progress::Progress = if a.quiet { &silent } else { &bar };
    let s = runner::run_observed(&spec, &opts, progress)
        .with_context(|| format!("sweep {}", path.display()))?;
    drop(bar);
    if s.already_complete {
        eprintln!(
            "{} already holds the finished results of this sweep ({} runs); nothing to do (--force recomputes it)",
            a.out.display(),
            s.runs
        );
        return Ok(());
    }
    eprintln!(
        "{} runs ({} resumed, {} computed, {} with an error) in {:.1} s{} -> {}",
        s.runs,
        s.resumed,
        s.computed,
        s.failed,
        s.wall_s,
        if s.computed > 0 && s.wall_s > 0.0 {
            format!(" ({:.0} runs/s)", s.computed as f64 / s.wall_s)
        } else {
            String::new()
        },
        a.out.display()
    );
    Ok(())
}

/// On SIGINT or SIGTERM: removes the temporary files of outputs being written and the sweep's
/// lock file, then ends the process with the shell's status for the signal (128 + its number).
/// Finished batches stay, so rerunning the command resumes.
fn remove_temporaries_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            undulate_core::output::remove_live_temporaries();
            runner::remove_held_lock();
            std::process::exit(128 + sig);
        }
    });
}

fn merge(m: MergeArgs) -> Result<()> {
    let format = format_of(m.format, &m.out);
    let s = if m.allow_missing {
        runner::merge_allowing_missing(&m.inputs, &m.out, format)?
    } else {
        runner::merge(&m.inputs, &m.out, format)?
    };
    if s.missing > 0 {
        eprintln!(
            "warning: {} runs of the sweep are in none of the inputs (a shard missing or unfinished?)",
            s.missing
        );
    }
    eprintln!(
        "merged {} rows from {} files -> {}",
        s.rows,
        m.inputs.len(),
        m.out.display()
    );
    Ok(())
}

fn plot_cmd(p: PlotArgs) -> Result<()> {
    undulate_sweep::plot::check_out(&p.out)?;
    let (table, meta) = Table::read(&p.results)?;
    let meta_json = meta
        .get(runner::META_KEY)
        .cloned()
        .or_else(|| std::fs::read_to_string(runner::sidecar(&p.results)).ok());
    let params: Vec<String> = meta_json
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| {
            v["parameters"].as_array().map(|a| {
                a.iter()
                    .filter_map(|x| x.as_str().map(str::to_string))
                    .collect()
            })
        })
        .unwrap_or_default();
    let x = match p.x.clone().or_else(|| params.first().cloned()) {
        Some(x) => x,
        None => bail!(
            "{}: no swept parameters recorded; name one with --x",
            p.results.display()
        ),
    };
    let y = if p.line {
        None
    } else {
        p.y.clone()
            .or_else(|| params.iter().find(|k| **k != x).cloned())
    };
    let spec = PlotSpec {
        metric: p.metric.clone(),
        x,
        y,
        by: p.by.clone(),
        size: (900, 650),
    };
    plot(&table, &spec, &p.out).with_context(|| format!("plotting {}", p.results.display()))?;
    eprintln!(
        "{} -> {}",
        if spec.y.is_some() {
            "heat map"
        } else {
            "line plot"
        },
        p.out.display()
    );
    Ok(())
}

fn gait_cmd(g: GaitArgs) -> Result<()> {
    undulate_sweep::plot::check_out(&g.out)?;
    let mut tables = Vec::new();
    for p in &g.results {
        let (t, _) = Table::read(p)?;
        let label = p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| p.display().to_string());
        tables.push((label, t));
    }
    let refs: Vec<(String, &Table)> = tables.iter().map(|(l, t)| (l.clone(), t)).collect();
    let fig = undulate_sweep::plot::gait_figure(&refs)?;
    let table = undulate_sweep::plot::gait_table(&refs)?;
    undulate_render::chart::write(&fig, (900, 1200), &g.out)?;
    print!("{table}");
    eprintln!("gait figure -> {}", g.out.display());
    Ok(())
}
