//! Arguments and helpers every subcommand shares.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use undulate_core::Model;
use undulate_core::model::{MachineMemory, MemoryEstimate};
use undulate_core::output::Provenance;

/// Which model to run: a file or the embedded default, plus overrides.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ModelArgs {
    /// Model file (TOML). Without it, the embedded default: the paper's 12-pair network.
    #[arg(value_name = "MODEL.toml")]
    pub model: Option<PathBuf>,
    /// Override a model key, e.g. --set coupling.gap=0.1 (repeatable; any key of any section).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Run even when the run's estimated memory (samples x states x 8 bytes, twice, plus the
    /// workspace) exceeds the memory this machine has available (MemAvailable in /proc/meminfo).
    #[arg(long)]
    pub allow_large: bool,
}

/// A loaded model and where it came from.
pub struct Loaded {
    /// The resolved model.
    pub model: Model,
    /// Provenance for outputs.
    pub provenance: Provenance,
}

impl ModelArgs {
    /// Loads and validates the model for a run: a model whose run needs more memory than the
    /// machine has available is refused (unless `--allow-large`).
    pub fn load(&self) -> Result<Loaded> {
        let loaded = self.load_unchecked()?;
        if !self.allow_large {
            check_memory(&loaded)?;
        }
        Ok(loaded)
    }

    /// Loads and validates the model without the memory check, for commands that do not solve
    /// it on its time grid (`model show`, netlists, `.ode` export, single-neuron dynamics).
    pub fn load_unchecked(&self) -> Result<Loaded> {
        let model = Model::load(self.model.as_deref(), &self.set)?;
        let source = self
            .model
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| undulate_core::model::DEFAULT_ORIGIN.into());
        let provenance = Provenance::new(&model, &source, &self.set);
        Ok(Loaded { model, provenance })
    }
}

/// Refuses a model whose run needs more memory than the machine has available (skipped where
/// `/proc/meminfo` does not exist); the error names the source, the estimate and the machine.
pub fn check_memory(loaded: &Loaded) -> Result<MemoryEstimate> {
    loaded
        .model
        .check_memory(MachineMemory::read())
        .map_err(|e| anyhow::anyhow!("{}: {e}", loaded.provenance.model_source))
}

/// Creates an output folder (and its parents).
pub fn ensure_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output folder {}", dir.display()))
}

/// A value for an error message, quoted, and cut to its first characters and its length if long
/// (`undulate_core::model::clip`), so that a 50 MB argument does not become a 50 MB error.
pub fn shorten(value: &str) -> String {
    undulate_core::model::clip(&format!("{value:?}")).into_owned()
}

/// A clap value parser for a float in `[lo, hi]`, with the bounds in its error.
pub fn float_in(lo: f64, hi: f64) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync {
    move |s: &str| {
        let x: f64 = s
            .trim()
            .parse()
            .map_err(|_| format!("{} is not a number", shorten(s)))?;
        if (lo..=hi).contains(&x) {
            Ok(x)
        } else {
            Err(format!("{x} is out of range: must be in [{lo:e}, {hi:e}]"))
        }
    }
}

/// A clap value parser for a finite number > 0 (times, lengths, scales, tolerances), so that a
/// bad flag gets clap's one-line error and exit status 2.
pub fn positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("{v}: must be a positive number")),
        Err(_) => Err(format!("{} is not a number", shorten(s))),
    }
}

/// A clap value parser for a finite number in the open interval `(lo, hi)`.
pub fn float_between(
    lo: f64,
    hi: f64,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync {
    move |s: &str| {
        let x: f64 = s
            .trim()
            .parse()
            .map_err(|_| format!("{} is not a number", shorten(s)))?;
        if x > lo && x < hi {
            Ok(x)
        } else {
            Err(format!("{x}: must be in ({lo}, {hi})"))
        }
    }
}

/// A clap value parser for a count in `lo..=hi` as a `usize` (clap's ranged `u64` parser, so
/// the error is clap's own: `N is not in LO..=HI`).
pub fn count_in(lo: u64, hi: u64) -> impl clap::builder::TypedValueParser<Value = usize> {
    clap::builder::TypedValueParser::map(clap::value_parser!(u64).range(lo..=hi), |v| v as usize)
}

/// Checks a `--frame-step`: positive, finite and at least the sampling interval `dt`
/// (`undulate_render::figures::check_frame_step`).
pub fn check_frame_step(step: f64, dt: f64) -> Result<()> {
    Ok(undulate_render::figures::check_frame_step(step, dt)?)
}

/// Loads the model for a run, checks `--frame-step` against its sampling interval and solves
/// it: the start of every command that makes frames of a run (`render`, `diffraction`,
/// `export wcon`).
pub fn simulate_for_frames(
    model: &ModelArgs,
    frame_step: f64,
) -> Result<(Loaded, undulate_body::Simulated)> {
    let loaded = model.load()?;
    check_frame_step(frame_step, loaded.model.simulation.dt())?;
    let sim = simulate(&loaded)?;
    Ok((loaded, sim))
}

/// Runs a loaded model, whatever its body ([`undulate_body::simulate`], the one owner), with
/// the command line's progress bar on a terminal.
pub fn simulate(loaded: &Loaded) -> Result<undulate_body::Simulated> {
    let bar = super::progress::Bar::new("simulate");
    undulate_body::simulate_observed(&loaded.model, &bar)
        .with_context(|| format!("simulating {}", loaded.provenance.model_source))
}

/// Prints a library's notes for the user (ffmpeg not found, ...) on stderr.
pub fn print_notes(notes: &[String]) {
    for note in notes {
        eprintln!("note: {note}");
    }
}

/// An error chain on one line: `outer: inner: root`.
pub fn one_line(e: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for cause in e.chain() {
        let s = cause.to_string();
        if !parts.iter().any(|p| p.contains(&s)) {
            parts.push(s);
        }
    }
    parts.join(": ").replace('\n', " ")
}
