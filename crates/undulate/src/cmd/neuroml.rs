//! `undulate export neuroml` and `undulate model import`: the network as NeuroML2/LEMS and back
//! (docs/neuroml.md).

use super::common::ModelArgs;
use anyhow::{Context, Result};
use std::path::PathBuf;
use undulate_core::output::write_atomic;
use undulate_neuroml::{ExportOptions, default_name, export as export_model, import_path};

/// Arguments of `export neuroml`.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// The model: a file or the embedded default, with `--set` overrides.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Output folder: DIR/NAME.net.nml, DIR/undulate_types.xml and DIR/LEMS_NAME.xml.
    #[arg(long, short, value_name = "DIR")]
    pub out: PathBuf,
    /// NAME of the files and of the NeuroML document (default: the model file's name, `paper`
    /// for the embedded default).
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// The engines' fixed time step in model time units, written as ms (default: the model's
    /// output grid spacing, (t_end - t_start) / (samples - 1)).
    #[arg(long, value_name = "DT", value_parser = super::common::positive)]
    pub step: Option<f64>,
}

/// Runs `export neuroml`.
pub fn export(args: ExportArgs) -> Result<()> {
    let loaded = args.model.load_unchecked()?;
    let p = &loaded.provenance;
    let source = if p.overrides.is_empty() {
        p.model_source.clone()
    } else {
        format!(
            "{} with --set {}",
            p.model_source,
            p.overrides.join(" --set ")
        )
    };
    let options = ExportOptions {
        name: args
            .name
            .unwrap_or_else(|| default_name(args.model.model.as_deref())),
        step: args.step,
        source,
    };
    // Every refusal comes before the first file is written.
    let files = export_model(&loaded.model, &options)?;
    let written = files.write(&args.out)?;
    let lems = files.file_names()[2].clone();
    eprintln!(
        "wrote {}; run it in {} with: jnml {lems} -nogui (jLEMS), pynml {lems} -neuron -run -nogui (NEURON)",
        written
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        args.out.display(),
    );
    Ok(())
}

/// Arguments of `model import`.
#[derive(clap::Args, Debug)]
pub struct ImportArgs {
    /// The NeuroML network (NAME.net.nml; the components of undulate's types are read from the
    /// LEMS_NAME.xml beside it).
    #[arg(value_name = "FILE.net.nml")]
    pub file: PathBuf,
    /// Write the model file here instead of printing it.
    #[arg(long, short, value_name = "MODEL.toml")]
    pub out: Option<PathBuf>,
}

/// Runs `model import`.
pub fn import(args: ImportArgs) -> Result<()> {
    let model = import_path(&args.file)?;
    let text = model.to_commented_toml();
    match args.out {
        None => print!("{text}"),
        Some(out) => {
            if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
                super::common::ensure_dir(dir)?;
            }
            write_atomic(&out, |w| w.write_all(text.as_bytes()))
                .with_context(|| format!("writing {}", out.display()))?;
            eprintln!("wrote {}", out.display());
        }
    }
    Ok(())
}
