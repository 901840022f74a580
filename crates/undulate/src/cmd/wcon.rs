//! `undulate export wcon` (also `undulate wcon export`): the moving worm as WCON (Worm tracker
//! Commons Object Notation), written by the library's [`export_run`]; and `undulate wcon read`:
//! any WCON file through the library's reader, [`undulate_body::wcon::read_path`].

use super::common::ModelArgs;
use anyhow::{Context, Result};
use std::path::PathBuf;
use undulate_body::wcon::{WconExport, WconScale, export_run, read_path};
use undulate_core::output::write_atomic;

/// `undulate wcon` subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum WconCommand {
    /// Read a WCON file (.wcon, .json or .wcon.zip): units normalised to seconds and
    /// millimetres, origins applied, each worm's records merged in time order.
    Read(ReadArgs),
    /// Same as `undulate export wcon`.
    Export(Args),
}

/// Arguments of `wcon read`.
#[derive(clap::Args, Debug)]
pub struct ReadArgs {
    /// The WCON file.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Print `{"worms": [{"id", "t", "x", "y"}]}` (seconds, millimetres, missing values as
    /// null) instead of a summary.
    #[arg(long)]
    pub json: bool,
}

/// Runs a `wcon` subcommand.
pub fn run_command(cmd: WconCommand) -> Result<()> {
    match cmd {
        WconCommand::Read(a) => read(a),
        WconCommand::Export(a) => run(a),
    }
}

/// Runs `wcon read`.
pub fn read(args: ReadArgs) -> Result<()> {
    let w = read_path(&args.file)?;
    for note in &w.notes {
        eprintln!("note: {note}");
    }
    if args.json {
        println!("{}", serde_json::to_string(&w.to_json())?);
        return Ok(());
    }
    println!(
        "{}: {} worm{}, {} records{}",
        args.file.display(),
        w.worms.len(),
        if w.worms.len() == 1 { "" } else { "s" },
        w.records(),
        if w.files.len() > 1 {
            format!(" from {} linked files", w.files.len())
        } else {
            String::new()
        }
    );
    for worm in &w.worms {
        let (lo, hi) = worm
            .x
            .iter()
            .map(Vec::len)
            .fold((usize::MAX, 0), |(lo, hi), n| (lo.min(n), hi.max(n)));
        let points = if lo == hi {
            format!("{lo}")
        } else {
            format!("{lo}..{hi}")
        };
        println!(
            "worm {:?}: {} records, t = {} .. {} s, {points} points per skeleton",
            worm.id,
            worm.t.len(),
            worm.t[0],
            worm.t[worm.t.len() - 1]
        );
    }
    Ok(())
}

/// Arguments of `export wcon`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model: a file or the embedded default, with `--set` overrides.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Output file.
    #[arg(long, short, value_name = "FILE", default_value = "out/worm.wcon")]
    pub out: PathBuf,
    /// Seconds per model time unit (default: the head period of 37.7 units becomes 1.9 s).
    #[arg(long, value_name = "S", default_value_t = WconScale::default().seconds_per_time_unit,
          value_parser = super::common::positive)]
    pub seconds_per_unit: f64,
    /// Millimetres per body length.
    #[arg(long, value_name = "MM", default_value_t = WconScale::default().mm_per_body_length,
          value_parser = super::common::positive)]
    pub mm_per_length: f64,
    /// Model time between exported frames.
    #[arg(long, value_name = "DT", default_value_t = 1.0, value_parser = super::common::positive)]
    pub frame_step: f64,
    /// First exported time (model units; default the run's start).
    #[arg(long, value_name = "T")]
    pub from: Option<f64>,
    /// Last exported time (default the run's end).
    #[arg(long, value_name = "T")]
    pub to: Option<f64>,
    /// Export the moving worm (resistive force theory in the model's [environment]; see
    /// docs/locomotion.md) instead of the head fixed at the origin.
    #[arg(long)]
    pub track: bool,
}

/// Runs `export wcon`.
pub fn run(args: Args) -> Result<()> {
    let (loaded, sim) = super::common::simulate_for_frames(&args.model, args.frame_step)?;
    let model = &loaded.model;
    let scale = WconScale {
        seconds_per_time_unit: args.seconds_per_unit,
        mm_per_body_length: args.mm_per_length,
    };
    let opts = WconExport {
        scale: scale.clone(),
        frame_step: args.frame_step,
        from: args.from,
        to: args.to,
        track: args.track,
    };
    let doc = export_run(model, &loaded.provenance, &sim, &opts)?;
    let times = &doc.data[0].t;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        super::common::ensure_dir(dir)?;
    }
    let text = doc.to_json_string();
    write_atomic(&args.out, |w| {
        w.write_all(text.as_bytes())?;
        w.write_all(b"\n")
    })
    .with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!(
        "wrote {} frames of 49-point skeletons (t {} .. {} s, 1 body length = {} mm) -> {}",
        times.len(),
        times[0],
        times[times.len() - 1],
        scale.mm_per_body_length,
        args.out.display()
    );
    Ok(())
}
