//! `undulate simulate`: solve a model, write the trajectory and run.json.

use super::common::ModelArgs;
use anyhow::Result;
use std::path::PathBuf;
use undulate_core::output::{OutputSet, RunRecord, write_csv, write_json, write_npz};

/// Trajectory file format.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// trajectory.csv: header t,V0_v,V0_w,D0_v,D0_w,..., one row per sample.
    Csv,
    /// trajectory.npz: arrays t, states (samples x 2n) and columns, for numpy.load.
    Npz,
}

/// Arguments of `simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model: a file or the embedded default, with `--set` overrides.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Output folder (created if missing).
    #[arg(long, short, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Trajectory format.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
}

/// Runs `simulate`.
pub fn run(args: Args) -> Result<()> {
    let loaded = args.model.load()?;
    let model = &loaded.model;
    let sim = super::common::simulate(&loaded)?;
    let run = &sim.run;
    // The trajectory and run.json are committed together: run.json, when there is one, always
    // describes the trajectory beside it (output::OutputSet).
    let outputs = OutputSet::begin(&args.out)?;
    let file = match args.format {
        Format::Csv => "trajectory.csv",
        Format::Npz => "trajectory.npz",
    };
    match args.format {
        Format::Csv => write_csv(&outputs.path(file), &run.trajectory)?,
        Format::Npz => write_npz(&outputs.path(file), &run.trajectory)?,
    }
    let mut files = vec![file];
    if let Some(m) = &sim.body {
        write_body_csv(&outputs.path(BODY_CSV), m)?;
        files.push(BODY_CSV);
    }
    let stats = run.trajectory.stats;
    let record = RunRecord::new(
        &loaded.provenance,
        model,
        run,
        files.iter().map(|f| f.to_string()).collect(),
    );
    write_json(&outputs.path("run.json"), &record)?;
    let path = outputs.destination(file);
    outputs.commit(&files, "run.json")?;
    eprintln!(
        "simulated {} neurons, t {}..{}, {} samples in {:.1} ms ({} steps, {} rejected, {} rhs evaluations) -> {}",
        run.network.neurons.len(),
        model.simulation.t_start,
        model.simulation.t_end,
        model.simulation.samples,
        stats.wall_s * 1e3,
        stats.steps,
        stats.rejected_steps,
        stats.rhs_evaluations,
        path.display()
    );
    Ok(())
}

/// The elastic body's state beside the trajectory.
const BODY_CSV: &str = "body.csv";

/// Writes `body.csv` of an elastic-body run: header `t,a0..,X,Y,theta0..` (muscle activations,
/// head position in body.length units, segment angles in the lab in radians), one row per sample,
/// round-trip floats.
fn write_body_csv(
    path: &std::path::Path,
    m: &undulate_body::mechanics::MechanicalRun,
) -> Result<()> {
    use undulate_core::output::{push_float, write_atomic};
    write_atomic(path, |w| {
        let mut head = vec!["t".to_string()];
        head.extend((0..m.pairs).map(|k| format!("a{k}")));
        head.extend(["X".to_string(), "Y".to_string()]);
        head.extend((0..m.segments).map(|j| format!("theta{j}")));
        writeln!(w, "{}", head.join(","))?;
        let mut line = String::new();
        for (i, t) in m.times().iter().enumerate() {
            line.clear();
            push_float(&mut line, *t);
            let h = m.head(i);
            for x in m.activations(i).iter().chain(&h).chain(m.angles(i)) {
                line.push(',');
                push_float(&mut line, *x);
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    })?;
    Ok(())
}
