//! `undulate circuit ...`: the analog (Keener op-amp) implementation: ngspice netlists, the paper's
//! experiments and the comparison with oscilloscope recordings. See docs/circuit.md.

use super::common::{ModelArgs, ensure_dir};
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::PathBuf;
use undulate_circuit::experiments;
use undulate_circuit::netlist::{model_transient, netlist};
use undulate_circuit::network::CircuitNetwork;
use undulate_circuit::scope::read_tektronix;
use undulate_core::output::{Provenance, write_atomic, write_json};

/// The analog implementation.
#[derive(clap::Subcommand, Debug)]
pub enum CircuitCommand {
    /// Write an ngspice netlist of a model's network (to stdout, or --out FILE).
    Netlist(NetlistArgs),
    /// Run one of the paper's analog experiments; writes circuit_<name>.json and .png.
    Experiment(ExperimentArgs),
    /// Compare oscilloscope recordings (Tektronix CSV) with the simulated breadboard setup.
    Compare(CompareArgs),
}

/// Arguments of `circuit netlist`.
#[derive(clap::Args, Debug)]
pub struct NetlistArgs {
    /// The model: a file or the embedded default, with `--set` overrides.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Netlist file (written atomically); stdout without it.
    #[arg(long, short, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// File that ngspice's wrdata writes the node voltages to (letters, digits and `._/+-:~,@%=`:
    /// it is a word of ngspice's command language).
    #[arg(long, value_name = "FILE", default_value = "undulate_circuit.data", value_parser = data_file)]
    pub data: String,
}

/// `--data`: a word that ngspice reads as one file name.
fn data_file(s: &str) -> Result<String, String> {
    undulate_circuit::netlist::check_data_file(s)
        .map(|()| s.to_string())
        .map_err(|e| e.to_string())
}

/// Which experiment.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    /// One neuron: period and waveform vs bias Vb, schematic and breadboard values.
    Single,
    /// Head neuron driving an excitable neuron: delay vs coupling resistor, failure point.
    Pair,
    /// Head oscillator: two neurons with mutual inhibitory coupling (antiphase).
    Head,
}

/// Arguments of `circuit experiment`.
#[derive(clap::Args, Debug)]
pub struct ExperimentArgs {
    /// single, pair or head.
    #[arg(value_enum)]
    pub which: Experiment,
    /// The model: a file or the embedded default, with `--set` overrides.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print the results as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Output folder for circuit_<name>.json and circuit_<name>.png.
    #[arg(long, short, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
}

/// Arguments of `circuit compare`.
#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// CSV export of the driving neuron's channel.
    #[arg(value_name = "CH1.CSV")]
    pub ch1: PathBuf,
    /// CSV export of the driven neuron's channel.
    #[arg(value_name = "CH2.CSV")]
    pub ch2: Option<PathBuf>,
    /// Model file whose [circuit] section describes the neurons (default: the embedded model).
    #[arg(long, value_name = "MODEL.toml")]
    pub model: Option<PathBuf>,
    /// Override a model key, e.g. --set circuit.vb_head=0.5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Coupling resistor of the recorded setup (ohm).
    /// From 1 kOhm (below, the diode's conductance makes the circuit stiff) to 1 GOhm.
    #[arg(long = "r-c", value_name = "OHM", default_value_t = 10e6,
          value_parser = super::common::float_in(1e3, 1e9))]
    pub r_c: f64,
    /// Print the results as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Output folder for circuit_compare.json and circuit_compare.png.
    #[arg(long, short, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
}

#[derive(Serialize)]
struct Record<'a, T: Serialize> {
    #[serde(flatten)]
    provenance: &'a Provenance,
    experiment: &'static str,
    #[serde(flatten)]
    result: &'a T,
    outputs: Vec<String>,
}

fn emit<T: Serialize>(
    prov: &Provenance,
    name: &'static str,
    result: &T,
    out: &std::path::Path,
    json: bool,
    summary: impl FnOnce() -> String,
) -> Result<()> {
    let json_path = out.join(format!("circuit_{name}.json"));
    let png = out.join(format!("circuit_{name}.png"));
    let rec = Record {
        provenance: prov,
        experiment: name,
        result,
        outputs: vec![json_path.display().to_string(), png.display().to_string()],
    };
    write_json(&json_path, &rec)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&rec)?);
    } else {
        print!("{}", summary());
        println!("wrote {} and {}", json_path.display(), png.display());
    }
    Ok(())
}

fn ms(x: f64) -> String {
    format!("{:.4} ms", x * 1e3)
}

/// Runs a circuit subcommand.
pub fn run(cmd: CircuitCommand) -> Result<()> {
    match cmd {
        CircuitCommand::Netlist(a) => {
            let loaded = a.model.load_unchecked()?;
            let net =
                CircuitNetwork::from_model(&loaded.model).map_err(|v| anyhow::anyhow!("{v}"))?;
            let tr = model_transient(&net, &loaded.model, &a.data);
            let title = format!(
                "undulate {} circuit netlist of {} (model {})",
                loaded.provenance.version,
                loaded.provenance.model_source,
                loaded.provenance.model_fingerprint
            );
            let text = netlist(&net, &tr, &title)?;
            match a.out {
                Some(p) => write_atomic(&p, |w| w.write_all(text.as_bytes()))?,
                None => print!("{text}"),
            }
            Ok(())
        }
        CircuitCommand::Experiment(a) => {
            let loaded = a.model.load_unchecked()?;
            let cfg = &loaded.model.circuit;
            ensure_dir(&a.out)?;
            let name = match a.which {
                Experiment::Single => "single",
                Experiment::Pair => "pair",
                Experiment::Head => "head",
            };
            let png = a.out.join(format!("circuit_{name}.png"));
            match a.which {
                Experiment::Single => {
                    let r =
                        experiments::single(cfg, Some(&png)).context("single-neuron experiment")?;
                    emit(&loaded.provenance, name, &r, &a.out, a.json, || {
                        let mut s = String::new();
                        for x in [&r.schematic, &r.breadboard] {
                            s += &format!(
                                "{}: period at Vb = 0: {} (core keener model of the mapped parameters: {}); oscillates for {:.3} V <= Vb <= {:.3} V (mapping predicts +-{:.3} V); V swings {:.2} .. {:.2} V\n",
                                x.scale,
                                ms(x.period_s),
                                ms(x.core_model_period_s),
                                x.vb_min_v,
                                x.vb_max_v,
                                x.vb_boundary_predicted_v,
                                x.v_min_v,
                                x.v_max_v
                            );
                        }
                        s
                    })
                }
                Experiment::Pair => {
                    let r = experiments::pair(cfg, Some(&png)).context("driven-pair experiment")?;
                    emit(&loaded.provenance, name, &r, &a.out, a.json, || {
                        let mut s = format!(
                            "driver period {}; R_c (MOhm), D, delay, response fraction:\n",
                            ms(r.period_s)
                        );
                        for p in &r.sweep {
                            s += &format!(
                                "  {:6.2}  {:.4}  {}  {:.2}\n",
                                p.r_c_ohm / 1e6,
                                p.d,
                                p.delay_s.map(ms).unwrap_or("fails".into()),
                                p.response_fraction
                            );
                        }
                        s += &format!(
                            "fires on every cycle up to R_c = {}\n",
                            r.r_c_max_firing_ohm
                                .map(|x| format!("{:.3} MOhm", x / 1e6))
                                .unwrap_or("(none)".into())
                        );
                        s
                    })
                }
                Experiment::Head => {
                    let r =
                        experiments::head(cfg, loaded.model.coupling.head_inhibition, Some(&png))
                            .context("head-oscillator experiment")?;
                    emit(&loaded.provenance, name, &r, &a.out, a.json, || {
                        format!(
                            "head pair ({}), R_c = {:.1} kOhm (D = {:.3}): period {} (uncoupled {}), D0 lags V0 by {} = {:.3} of a period{}\n",
                            r.scale,
                            r.r_c_ohm / 1e3,
                            r.d,
                            ms(r.period_s),
                            ms(r.uncoupled_period_s),
                            ms(r.lag_s),
                            r.phase,
                            if r.antiphase { " (antiphase)" } else { "" }
                        )
                    })
                }
            }
        }
        CircuitCommand::Compare(a) => {
            let margs = ModelArgs {
                model: a.model.clone(),
                set: a.set.clone(),
                allow_large: false,
            };
            let loaded = margs.load_unchecked()?;
            let ch1 = read_tektronix(&a.ch1)?;
            let ch2 = a.ch2.as_ref().map(|p| read_tektronix(p)).transpose()?;
            ensure_dir(&a.out)?;
            let png = a.out.join("circuit_compare.png");
            let r =
                experiments::compare(&loaded.model.circuit, &ch1, ch2.as_ref(), a.r_c, Some(&png))
                    .context("comparing with the recording")?;
            emit(&loaded.provenance, "compare", &r, &a.out, a.json, || {
                format!(
                    "measured period {:.4} s{}; simulated {:.4} s{} ({:+.1}%)\n",
                    r.measured.period_s,
                    r.measured
                        .lag_s
                        .map(|l| format!(", lag {:.4} s", l))
                        .unwrap_or_default(),
                    r.simulated.period_s,
                    r.simulated
                        .lag_s
                        .map(|l| format!(", lag {:.4} s", l))
                        .unwrap_or_default(),
                    100.0 * r.period_rel_diff
                )
            })
        }
    }
}
