//! The paper's CPG with additive membrane noise (the sweep's `noise.strength`, which has no model
//! key) through the pipeline of docs/chaos.md's table: the diffraction detector series
//! (`undulate diffraction`'s 64 grid, frames every 0.5 units = 0.025 s) and the posture as WCON
//! (`undulate export wcon`, 0.05 s per unit), both from one run of 4200 units, the first 200
//! dropped. Writes `OUT/detectors.csv` and `OUT/worm.wcon` for `undulate chaos`:
//!
//! ```text
//! cargo run --release -p undulate --features examples --example chaos_cpg_noise -- SIGMA SEED OUT
//! undulate chaos --series OUT/detectors.csv --column I_3_0 --dt 0.025
//! undulate chaos --recording OUT/worm.wcon --column a2
//! undulate chaos --recording OUT/worm.wcon
//! ```

use anyhow::{Context, Result, bail};
use std::path::PathBuf;
use undulate_body::wcon::{WconExport, WconScale, export_run};
use undulate_body::{Noise, Simulation};
use undulate_core::model::Model;
use undulate_core::output::{Provenance, write_atomic};
use undulate_core::progress::Silent;
use undulate_render::diffraction::{DiffractionOptions, render_diffraction};

fn main() -> Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 4 {
        bail!("usage: chaos_cpg_noise SIGMA SEED OUT");
    }
    let strength: f64 = a[1].parse().context("SIGMA")?;
    let seed: u64 = a[2].parse().context("SEED")?;
    let out = PathBuf::from(&a[3]);
    std::fs::create_dir_all(&out)?;
    let set: Vec<String> = vec![
        "simulation.t_end=4200".into(),
        "simulation.samples=42001".into(),
    ];
    let model = Model::load(None, &set)?;
    let provenance = Provenance::new(&model, undulate_core::model::DEFAULT_ORIGIN, &set);
    let sim = Simulation::of(&model)
        .noise(Noise {
            strength,
            dt: 0.01,
            neurons: Vec::new(),
            seed,
        })
        .run(&Silent)?;
    let opts = DiffractionOptions {
        grid: 64,
        frame_step: 0.5,
        from: Some(200.0),
        video: false,
        mp4: false,
        ..Default::default()
    };
    render_diffraction(&model, &provenance, &sim, &opts, &out, &Silent)?;
    let doc = export_run(
        &model,
        &provenance,
        &sim,
        &WconExport {
            scale: WconScale {
                seconds_per_time_unit: 0.05,
                ..Default::default()
            },
            frame_step: 0.5,
            from: Some(200.0),
            to: None,
            track: false,
        },
    )?;
    let text = doc.to_json_string();
    write_atomic(&out.join("worm.wcon"), |w| w.write_all(text.as_bytes()))?;
    println!(
        "wrote {} and {}",
        out.join("detectors.csv").display(),
        out.join("worm.wcon").display()
    );
    Ok(())
}
