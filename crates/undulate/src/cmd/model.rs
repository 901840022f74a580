//! `undulate model show|check|import`.

use super::common::{ModelArgs, check_memory};
use anyhow::Result;

/// Model-file tools.
#[derive(clap::Subcommand, Debug)]
pub enum ModelCommand {
    /// Print the resolved model (the embedded default, or MODEL with --set applied) as commented TOML:
    /// the natural start for a new model file.
    Show(ModelArgs),
    /// Validate a model file: exit 0 and a summary if it is good, else one line naming the key, its
    /// line and value.
    Check(CheckArgs),
    /// Read a NeuroML network written by `export neuroml` (or uncoupled fitzHughNagumo1969Cells)
    /// as a model file: printed as `model show` prints, or written with --out.
    Import(super::neuroml::ImportArgs),
}

/// Arguments of `model check`.
#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// The model file to check.
    #[arg(value_name = "MODEL.toml")]
    pub file: std::path::PathBuf,
    /// Overrides to check along with it.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Accept a model whose run needs more memory than this machine has available.
    #[arg(long)]
    pub allow_large: bool,
}

/// Runs a model subcommand.
pub fn run(cmd: ModelCommand) -> Result<()> {
    match cmd {
        ModelCommand::Show(args) => {
            let loaded = args.load_unchecked()?;
            print!("{}", loaded.model.to_commented_toml());
            Ok(())
        }
        ModelCommand::Import(args) => super::neuroml::import(args),
        ModelCommand::Check(args) => {
            let loaded = ModelArgs {
                model: Some(args.file.clone()),
                set: args.set,
                allow_large: args.allow_large,
            }
            .load_unchecked()?;
            // Before the network is built: a model too large to run may be too large to build.
            let estimate = if args.allow_large {
                loaded.model.memory_estimate()
            } else {
                check_memory(&loaded)?
            };
            let net = undulate_core::Network::from_model(&loaded.model)
                .map_err(|v| anyhow::anyhow!("{v}"))?;
            println!(
                "{}: ok ({} neurons, {} couplings, t {}..{}, {} samples, {} at rtol {:e}; a run needs {})",
                args.file.display(),
                net.neurons.len(),
                net.edges.len(),
                loaded.model.simulation.t_start,
                loaded.model.simulation.t_end,
                loaded.model.simulation.samples,
                loaded.model.solver.method.name(),
                loaded.model.solver.rtol,
                estimate
            );
            Ok(())
        }
    }
}
