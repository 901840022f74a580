//! `undulate export ode`: the network as an XPPAUT `.ode` file (for phase planes and AUTO).

use super::common::ModelArgs;
use anyhow::{Context, Result};
use std::path::PathBuf;
use undulate_analysis::xpp::{XppOptions, ode_file};
use undulate_core::Network;
use undulate_core::output::write_atomic;

/// Arguments of `export ode`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model: a file or the embedded default, with `--set` overrides.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Output file.
    #[arg(long, short, value_name = "FILE", default_value = "out/model.ode")]
    pub out: PathBuf,
    /// XPPAUT integration method written into the file (cvode, dp83, stiff, rungekutta, ...).
    #[arg(long, value_name = "METH", default_value = "cvode")]
    pub method: String,
    /// Relative tolerance for XPPAUT's adaptive methods.
    #[arg(long, value_name = "TOL", default_value_t = 1e-10, value_parser = super::common::positive)]
    pub tol: f64,
}

/// Runs `export ode`.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(
        !args.method.is_empty() && args.method.chars().all(|c| c.is_ascii_alphanumeric()),
        "--method {:?}: must be an XPPAUT method name such as cvode, dp83, stiff or rungekutta",
        args.method
    );
    let loaded = args.model.load_unchecked()?;
    let model = &loaded.model;
    let net = Network::from_model(model).map_err(|v| anyhow::anyhow!("{v}"))?;
    let mut opts = XppOptions::from_model(model);
    opts.method = args.method.clone();
    opts.tol = args.tol;
    opts.atol = args.tol;
    let p = &loaded.provenance;
    let source = format!(
        "{} (overrides [{}], fingerprint {})",
        p.model_source,
        p.overrides.join(" "),
        p.model_fingerprint
    );
    let text = ode_file(&net, &net.initial_states(model), &opts, &source);
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        super::common::ensure_dir(dir)?;
    }
    write_atomic(&args.out, |w| w.write_all(text.as_bytes()))
        .with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!(
        "wrote {} ({} neurons, {} couplings); run it with: xppaut {} -silent",
        args.out.display(),
        net.neurons.len(),
        net.edges.len(),
        args.out.display()
    );
    Ok(())
}
