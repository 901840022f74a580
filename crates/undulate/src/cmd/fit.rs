//! `undulate fit SPEC.toml [-o DIR] [--resume]`: estimates model parameters from measurements
//! (see docs/fit.md and the `undulate-fit` crate).

use anyhow::Result;
use std::path::PathBuf;
use undulate_fit::spec::FitSpec;
use undulate_fit::{Options, Summary};

/// Arguments of `fit`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Fit specification (TOML; see docs/fit.md): the model, the free keys with bounds, the
    /// targets with uncertainties, the optimiser's budget and seed.
    #[arg(value_name = "SPEC.toml")]
    pub spec: PathBuf,
    /// Output folder: fit.json, model.toml, fit.png and the checkpoint fit.checkpoint.json.
    #[arg(long, short, value_name = "DIR", default_value = "fit")]
    pub out: PathBuf,
    /// Continue from the checkpoint in DIR (the result is the same as an uninterrupted fit's).
    #[arg(long)]
    pub resume: bool,
    /// Stop after this many generations in this invocation (checkpointed; continue with --resume).
    #[arg(long, value_name = "N")]
    pub stop_after: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Print fit.json on stdout.
    #[arg(long)]
    pub json: bool,
    /// Replace the fit of another spec in DIR (its fit.json, model.toml, fit.png and checkpoint
    /// are removed first); without it such a folder is refused.
    #[arg(long)]
    pub force: bool,
}

/// Runs `fit`.
pub fn run(a: Args) -> Result<()> {
    let spec = FitSpec::load(&a.spec)?;
    let opts = Options {
        out: a.out.clone(),
        resume: a.resume,
        stop_after: a.stop_after,
        force: a.force,
    };
    let bar = super::progress::Bar::new("fit");
    let silent = undulate_core::progress::Silent;
    let progress: &dyn undulate_core::progress::Progress =
        if a.quiet || a.json { &silent } else { &bar };
    let t0 = std::time::Instant::now();
    let summary = undulate_fit::run_observed(&spec, &opts, progress)?;
    drop(bar);
    match summary {
        Summary::Stopped { generations, best } => {
            println!(
                "stopped after generation {generations} (best chi2 {best:.6}); continue with --resume"
            );
        }
        Summary::Done { record, reused } => {
            if a.json {
                println!("{}", serde_json::to_string_pretty(&record)?);
                return Ok(());
            }
            println!(
                "chi2 {:.6} (start {:.6}) over {} data points, {} generations, {} evaluations{} in {:.1} s",
                record.objective,
                record.start_objective,
                record.data_points,
                record.optimizer.generations,
                record.optimizer.evaluations,
                if reused > 0 {
                    format!(" ({reused} from the checkpoint)")
                } else {
                    String::new()
                },
                t0.elapsed().as_secs_f64()
            );
            for p in &record.parameters {
                println!(
                    "  {} = {:.6e} +- {} (nominal {:.6e}, {:+.2}%){}",
                    p.key,
                    p.value,
                    p.uncertainty
                        .map(|u| format!("{u:.2e}"))
                        .unwrap_or_else(|| "?".into()),
                    p.nominal,
                    100.0 * p.deviation_from_nominal,
                    if p.at_bound { " at a bound" } else { "" }
                );
            }
            for t in &record.targets {
                let under = t
                    .condition
                    .as_ref()
                    .map_or(String::new(), |c| format!(" ({c})"));
                if let (Some(v), Some(f)) = (t.value, t.fitted) {
                    println!(
                        "  target {}{under}: measured {:.6} +- {:.3e}, fit {:.6}",
                        t.name, v, t.uncertainty, f
                    );
                } else {
                    println!(
                        "  target {}{under}: chi2 {:.4} over {} samples",
                        t.name, t.chi2, t.samples
                    );
                }
            }
            if let Some(n) = &record.uncertainty_note {
                println!("  note: {n}");
            }
            println!("wrote {}/fit.json, model.toml and fit.png", a.out.display());
        }
    }
    Ok(())
}
