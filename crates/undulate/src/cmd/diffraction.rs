//! `undulate diffraction`: laser-diffraction patterns of the moving worm (a video of silhouette
//! and far field) and the intensity time series at chosen detector points (CSV).

use super::common::{ModelArgs, ensure_dir};
use super::render::simulate_worm;
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::PathBuf;
use undulate_body::diffraction::{Aperture, Diffractometer};
use undulate_body::posture::{frame_indices, skeletons};
use undulate_core::output::{Provenance, fmt_float, write_atomic, write_json};
use undulate_render::diffraction::{diffraction_frame, frame_size};
use undulate_render::video::{self, Mp4Pipe};

/// Arguments of `diffraction`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Output folder (created if missing).
    #[arg(long, short, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Grid size N (N x N pixels; a power of two is fastest).
    #[arg(long, value_name = "N", default_value_t = 256)]
    pub grid: usize,
    /// Side of the square field of view, in body lengths (centred on the worm's centroid).
    #[arg(long, value_name = "L", default_value_t = 1.5)]
    pub field: f64,
    /// Model time between frames.
    #[arg(long, value_name = "DT", default_value_t = 1.0)]
    pub frame_step: f64,
    /// First time (model units; default 200 before the run's end).
    #[arg(long, value_name = "T")]
    pub from: Option<f64>,
    /// Last time (default the run's end).
    #[arg(long, value_name = "T")]
    pub to: Option<f64>,
    /// Detector point KX,KY: spatial frequency in cycles per field from the centre (repeatable).
    #[arg(long = "detector", value_name = "KX,KY", value_parser = parse_detector, allow_hyphen_values = true)]
    pub detectors: Vec<(i64, i64)>,
    /// Dynamic range of the log-scaled pattern image, in decades.
    #[arg(long, default_value_t = 6.0)]
    pub decades: f64,
    /// Video frames per second.
    #[arg(long, default_value_t = 25)]
    pub fps: u32,
    /// Screen pixels per grid pixel in the video.
    #[arg(long, default_value_t = 1)]
    pub zoom: u32,
    /// Skip the video (GIF and MP4); write only the CSV.
    #[arg(long)]
    pub no_video: bool,
    /// Skip the MP4 even when ffmpeg is available.
    #[arg(long)]
    pub no_mp4: bool,
}

/// Sub-pixels per axis when rasterising the silhouette (anti-aliased edges).
pub const SUPERSAMPLE: usize = 4;

/// The default detectors: along and across the body axis at two distances, and a diagonal.
pub const DEFAULT_DETECTORS: [(i64, i64); 5] = [(3, 0), (0, 3), (6, 0), (0, 6), (4, 4)];

fn parse_detector(s: &str) -> Result<(i64, i64), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("expected KX,KY (integers), got {s:?}"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<i64>()
            .map_err(|_| format!("expected KX,KY (integers), got {s:?}"))
    };
    Ok((p(a)?, p(b)?))
}

/// The CSV column of a detector.
pub fn detector_column(kx: i64, ky: i64) -> String {
    format!("I_{kx}_{ky}")
}

#[derive(Serialize)]
struct DiffractionRecord<'a> {
    #[serde(flatten)]
    provenance: &'a Provenance,
    grid: usize,
    field_body_lengths: f64,
    pixel_body_lengths: f64,
    frequency_step_cycles_per_body_length: f64,
    body_width: f64,
    frames: usize,
    frame_step: f64,
    detectors: Vec<[i64; 2]>,
    frames_touching_edge: usize,
    outputs: Vec<String>,
}

/// Runs `diffraction`.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(
        (8..=2048).contains(&args.grid),
        "--grid {}: must be between 8 and 2048",
        args.grid
    );
    anyhow::ensure!(
        args.field.is_finite() && args.field > 0.0,
        "--field {}: must be a positive number of body lengths",
        args.field
    );
    anyhow::ensure!(
        args.frame_step.is_finite() && args.frame_step > 0.0,
        "--frame-step {}: must be positive",
        args.frame_step
    );
    anyhow::ensure!(
        args.decades.is_finite() && args.decades > 0.0,
        "--decades {}: must be positive",
        args.decades
    );
    anyhow::ensure!(
        (1..=120).contains(&args.fps),
        "--fps {}: must be between 1 and 120",
        args.fps
    );
    anyhow::ensure!(
        (1..=8).contains(&args.zoom),
        "--zoom {}: must be between 1 and 8",
        args.zoom
    );
    let n = args.grid;
    let detectors: Vec<(i64, i64)> = if args.detectors.is_empty() {
        DEFAULT_DETECTORS.to_vec()
    } else {
        args.detectors.clone()
    };
    let half = (n / 2) as i64;
    for &(kx, ky) in &detectors {
        anyhow::ensure!(
            kx.abs() < half && ky.abs() < half,
            "--detector {kx},{ky}: outside the {n} x {n} pattern (|k| < {half})"
        );
    }
    let loaded = args.model.load()?;
    super::common::check_frame_step(args.frame_step, loaded.model.simulation.dt())?;
    let model = &loaded.model;
    let p = &loaded.provenance;
    let worm = simulate_worm(&loaded)?;
    let t = &worm.run.trajectory.t;
    let (t0, t1) = (t[0], t[t.len() - 1]);
    let to = args.to.unwrap_or(t1);
    let from = args.from.unwrap_or((to - 200.0).max(t0));
    let frames = frame_indices(t, from, to, args.frame_step);
    anyhow::ensure!(
        !frames.is_empty(),
        "--from {from} --to {to}: no samples of the run (t = {t0} .. {t1}) in that span"
    );
    let sk = skeletons(&worm.muscles, &worm.body, &frames)?;
    ensure_dir(&args.out)?;
    // Lengths in body lengths, like the posture: the field scales with the body.
    let field = args.field * worm.body.length;
    let width = model.body.width * worm.body.length;
    let mut dm = Diffractometer::new(n);
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(sk.len());
    let mut touching = 0usize;
    let mut outputs = vec!["detectors.csv".to_string()];
    let compute = |i: usize, dm: &mut Diffractometer| {
        let a = Aperture::worm_supersampled(&sk[i], width, n, field, SUPERSAMPLE);
        let pat = dm.pattern(&a);
        (a, pat)
    };
    if args.no_video {
        for i in 0..sk.len() {
            let (a, pat) = compute(i, &mut dm);
            touching += usize::from(!a.clear_of_edges());
            rows.push(
                detectors
                    .iter()
                    .map(|&(kx, ky)| pat.relative(kx, ky))
                    .collect(),
            );
        }
    } else {
        let (w, h) = frame_size(n, args.zoom);
        let ffmpeg = if args.no_mp4 {
            None
        } else {
            video::find_ffmpeg()
        };
        let mut mp4 = match &ffmpeg {
            Some(f) => Some(Mp4Pipe::start(
                f,
                &args.out.join("diffraction.mp4"),
                w,
                h,
                args.fps,
            )?),
            None => None,
        };
        video::write_video(
            &args.out.join("diffraction.gif"),
            w,
            h,
            args.fps,
            sk.len(),
            mp4.as_mut(),
            "diffraction",
            |i| {
                let (a, pat) = compute(i, &mut dm);
                touching += usize::from(!a.clear_of_edges());
                rows.push(
                    detectors
                        .iter()
                        .map(|&(kx, ky)| pat.relative(kx, ky))
                        .collect(),
                );
                diffraction_frame(
                    &a,
                    &pat,
                    args.decades,
                    args.zoom,
                    &format!("t = {:.0}", t[frames[i]]),
                )
            },
        )?;
        outputs.push("diffraction.gif".into());
        match mp4 {
            Some(m) => {
                m.finish()?;
                outputs.push("diffraction.mp4".into());
            }
            None if !args.no_mp4 => eprintln!(
                "note: ffmpeg is not on PATH, so diffraction.mp4 was not written (diffraction.gif has the same frames)"
            ),
            None => {}
        }
    }
    if touching > 0 {
        eprintln!(
            "warning: in {touching} of {} frames the body reaches the edge of the {}-body-length field; enlarge --field",
            sk.len(),
            args.field
        );
    }
    let csv = args.out.join("detectors.csv");
    write_atomic(&csv, |w| {
        writeln!(w, "# {} {} model {} overrides [{}] fingerprint {}; intensity relative to the centre (zero frequency)", p.program, p.version, p.model_source, p.overrides.join(" "), p.model_fingerprint)?;
        let head: Vec<String> = ["t".to_string(), "frame".to_string()].into_iter().chain(detectors.iter().map(|&(a, b)| detector_column(a, b))).collect();
        writeln!(w, "{}", head.join(","))?;
        for (k, row) in rows.iter().enumerate() {
            let mut line = format!("{},{}", fmt_float(t[frames[k]]), k);
            for v in row {
                line.push(',');
                line.push_str(&fmt_float(*v));
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    })
    .with_context(|| format!("writing {}", csv.display()))?;
    let record = DiffractionRecord {
        provenance: p,
        grid: n,
        field_body_lengths: args.field,
        pixel_body_lengths: args.field / n as f64,
        frequency_step_cycles_per_body_length: 1.0 / args.field,
        body_width: model.body.width,
        frames: sk.len(),
        frame_step: args.frame_step,
        detectors: detectors.iter().map(|&(a, b)| [a, b]).collect(),
        frames_touching_edge: touching,
        outputs: outputs.clone(),
    };
    write_json(&args.out.join("diffraction.json"), &record)?;
    outputs.push("diffraction.json".into());
    eprintln!(
        "diffraction of {} frames on a {n} x {n} grid -> {} in {}",
        sk.len(),
        outputs.join(", "),
        args.out.display()
    );
    Ok(())
}
