//! `undulate export wcon`: the moving worm as WCON (Worm tracker Commons Object Notation).

use super::common::ModelArgs;
use super::render::simulate_worm;
use anyhow::{Context, Result};
use serde_json::json;
use std::path::PathBuf;
use undulate_body::posture::{frame_indices, skeletons};
use undulate_body::wcon::{Wcon, WconScale};
use undulate_core::output::write_atomic;

/// Arguments of `export wcon`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Output file.
    #[arg(long, short, value_name = "FILE", default_value = "out/worm.wcon")]
    pub out: PathBuf,
    /// Seconds per model time unit (default: the head period of 37.7 units becomes 1.9 s).
    #[arg(long, value_name = "S", default_value_t = WconScale::default().seconds_per_time_unit)]
    pub seconds_per_unit: f64,
    /// Millimetres per body length.
    #[arg(long, value_name = "MM", default_value_t = WconScale::default().mm_per_body_length)]
    pub mm_per_length: f64,
    /// Model time between exported frames.
    #[arg(long, value_name = "DT", default_value_t = 1.0)]
    pub frame_step: f64,
    /// First exported time (model units; default the run's start).
    #[arg(long, value_name = "T")]
    pub from: Option<f64>,
    /// Last exported time (default the run's end).
    #[arg(long, value_name = "T")]
    pub to: Option<f64>,
}

/// Runs `export wcon`.
pub fn run(args: Args) -> Result<()> {
    for (flag, v) in [
        ("--seconds-per-unit", args.seconds_per_unit),
        ("--mm-per-length", args.mm_per_length),
        ("--frame-step", args.frame_step),
    ] {
        anyhow::ensure!(
            v.is_finite() && v > 0.0,
            "{flag} {v}: must be a positive number"
        );
    }
    let loaded = args.model.load()?;
    super::common::check_frame_step(args.frame_step, loaded.model.simulation.dt())?;
    let model = &loaded.model;
    let worm = simulate_worm(&loaded)?;
    let t = &worm.run.trajectory.t;
    let from = args.from.unwrap_or(t[0]);
    let to = args.to.unwrap_or(t[t.len() - 1]);
    let frames = frame_indices(t, from, to, args.frame_step);
    anyhow::ensure!(
        !frames.is_empty(),
        "--from {from} --to {to}: no samples of the run (t = {} .. {}) in that span",
        t[0],
        t[t.len() - 1]
    );
    let sk = skeletons(&worm.muscles, &worm.body, &frames)?;
    let times: Vec<f64> = frames.iter().map(|&i| t[i]).collect();
    let scale = WconScale {
        seconds_per_time_unit: args.seconds_per_unit,
        mm_per_body_length: args.mm_per_length,
    };
    let p = &loaded.provenance;
    let metadata = json!({
        "software": {
            "name": "undulate",
            "version": p.version,
            "featureID": "@undulate",
            "settings": {"model_source": p.model_source, "overrides": p.overrides, "model_fingerprint": p.model_fingerprint},
        },
        "protocol": [
            format!("simulated by undulate {}: the minimal reaction-diffusion CPG model of C. elegans undulation (Singhvi, Hastings, Magnes, Zhang)", p.version),
            format!("model {} with overrides [{}]; head fixed at the origin; 49 skeleton points equally spaced in arc length, head first", p.model_source, p.overrides.join(" ")),
        ],
    });
    let custom = json!({
        "program": p.program,
        "version": p.version,
        "model_source": p.model_source,
        "overrides": p.overrides,
        "model_fingerprint": p.model_fingerprint,
        "model_toml": model.to_toml(),
        "seconds_per_time_unit": scale.seconds_per_time_unit,
        "mm_per_body_length": scale.mm_per_body_length,
        "frame_step_time_units": args.frame_step,
        "skeleton_points": undulate_body::posture::SKELETON_POINTS,
    });
    let doc = Wcon::from_skeletons(&times, &sk, worm.body.length, &scale, metadata, custom)?;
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
        sk.len(),
        times[0] * scale.seconds_per_time_unit,
        times[times.len() - 1] * scale.seconds_per_time_unit,
        scale.mm_per_body_length,
        args.out.display()
    );
    Ok(())
}
