//! `undulate dynamics`: single-neuron dynamics of a model's neuron class: equilibria, the Hopf
//! point and its type, and the boundary of sustained oscillation in alpha.

use super::common::ModelArgs;
use anyhow::Result;
use serde::Serialize;
use undulate_analysis::dynamics::{DynamicsReport, report};
use undulate_core::neuron::ModelKind;
use undulate_core::output::Provenance;

/// Arguments of `dynamics`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model: a file or the embedded default, with `--set` overrides.
    #[command(flatten)]
    pub model: ModelArgs,
    /// The fast nonlinearity to analyse (default: the class's own).
    #[arg(long = "model", id = "neuron_model", value_name = "fhn|keener", value_parser = parse_kind)]
    pub neuron_model: Option<ModelKind>,
    /// Which neuron class of the model file supplies epsilon, gamma and alpha.
    #[arg(long, value_name = "CLASS", default_value = "body")]
    pub class: String,
    /// Precision of the oscillation boundary in alpha.
    #[arg(long, value_name = "TOL", default_value_t = 1e-6,
          value_parser = super::common::float_between(0.0, 0.1))]
    pub tol: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_kind(s: &str) -> Result<ModelKind, String> {
    ModelKind::ALL
        .into_iter()
        .find(|k| k.nonlinearity().name() == s)
        .ok_or_else(|| format!("{s:?}: expected fhn (the cubic) or keener (piecewise linear)"))
}

#[derive(Serialize)]
struct Record<'a> {
    #[serde(flatten)]
    provenance: &'a Provenance,
    class: &'a str,
    #[serde(flatten)]
    report: &'a DynamicsReport,
    /// Which boundary the paper's alpha_0 ~ 0.467 is.
    note: &'static str,
}

const NOTE: &str = "the paper's alpha_0 ~ 0.467 is the piecewise-linear (Keener) f's boundary 1 - 2 gamma/3, where the rest state crosses the knee at v = -1; the cubic's Hopf point and its oscillation boundary (the fold of the cycle branch past a subcritical Hopf) are lower";

/// Runs `dynamics`.
pub fn run(args: Args) -> Result<()> {
    let loaded = args.model.load_unchecked()?;
    let Some(class) = loaded.model.neurons.get(&args.class) else {
        let known: Vec<&String> = loaded.model.neurons.keys().collect();
        anyhow::bail!(
            "--class {}: no such neuron class (the model has {known:?})",
            args.class
        );
    };
    let mut params = *class;
    if let Some(m) = args.neuron_model {
        params.model = m;
    }
    anyhow::ensure!(
        params.model.fhn().is_some(),
        "--class {}: the dynamics report is about the FitzHugh-Nagumo form's alpha and f; this class is model = \"{}\", which has neither (docs/model.md)",
        args.class,
        params.model
    );
    let r = report(&params, args.tol);
    if args.json {
        let rec = Record {
            provenance: &loaded.provenance,
            class: &args.class,
            report: &r,
            note: NOTE,
        };
        println!("{}", serde_json::to_string_pretty(&rec)?);
        return Ok(());
    }
    let opt = |x: Option<f64>| x.map_or("none".to_string(), |v| format!("{v:.6}"));
    println!(
        "neuron class {:?}: f = {} , epsilon {}, gamma {}, alpha {}",
        args.class, r.model, r.epsilon, r.gamma, r.alpha
    );
    for e in &r.equilibria {
        println!(
            "  equilibrium v = {:.6}, w = {:.6}: {} (eigenvalues {:.4}{:+.4}i, {:.4}{:+.4}i)",
            e.v,
            e.w,
            e.kind,
            e.eigenvalues[0][0],
            e.eigenvalues[0][1],
            e.eigenvalues[1][0],
            e.eigenvalues[1][1]
        );
    }
    println!(
        "hopf_alpha                  {} ({})",
        opt(r.hopf_alpha),
        r.hopf_type.as_deref().unwrap_or("none")
    );
    if let Some(l) = r.first_lyapunov_coefficient {
        println!("first Lyapunov coefficient  {l:.6}");
    }
    println!(
        "oscillation_boundary_alpha  {} (return map)",
        opt(r.oscillation_boundary_alpha)
    );
    println!("knee value 1 - 2 gamma/3    {:.6}", r.knee_alpha);
    if let Some([a, b]) = r.bistable {
        println!(
            "bistable window             {a:.6} < alpha < {b:.6}: rest and oscillation coexist"
        );
    }
    println!(
        "at alpha = {}: {}",
        r.alpha,
        if r.oscillates {
            "oscillates"
        } else {
            "excitable (no sustained oscillation)"
        }
    );
    println!("note: {NOTE}");
    Ok(())
}
