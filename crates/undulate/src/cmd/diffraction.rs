//! `undulate diffraction`: laser-diffraction patterns of the moving worm (a video of silhouette
//! and far field) and the intensity time series at chosen detector points (CSV).

use super::common::{ModelArgs, count_in, positive};
use anyhow::Result;
use std::path::PathBuf;
use undulate_render::diffraction::{DiffractionOptions, render_diffraction};

/// Arguments of `diffraction`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model: a file or the embedded default, with `--set` overrides.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Output folder (created if missing).
    #[arg(long, short, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Grid size N (N x N pixels; a power of two is fastest).
    #[arg(long, value_name = "N", default_value_t = 256, value_parser = count_in(8, 2048))]
    pub grid: usize,
    /// Side of the square field of view, in body lengths (centred on the worm's centroid).
    #[arg(long, value_name = "L", default_value_t = 1.5, value_parser = positive)]
    pub field: f64,
    /// Model time between frames.
    #[arg(long, value_name = "DT", default_value_t = 1.0, value_parser = positive)]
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
    #[arg(long, default_value_t = 6.0, value_parser = positive)]
    pub decades: f64,
    /// Video frames per second.
    #[arg(long, default_value_t = 25, value_parser = clap::value_parser!(u32).range(1..=120))]
    pub fps: u32,
    /// Screen pixels per grid pixel in the video.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub zoom: u32,
    /// Skip the video (GIF and MP4); write only the CSV.
    #[arg(long)]
    pub no_video: bool,
    /// Skip the MP4 even when ffmpeg is available.
    #[arg(long)]
    pub no_mp4: bool,
}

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

/// Runs `diffraction`: the options go to `undulate_render::diffraction::render_diffraction`,
/// which computes the frames and writes every file.
pub fn run(args: Args) -> Result<()> {
    let opts = DiffractionOptions {
        grid: args.grid,
        field: args.field,
        frame_step: args.frame_step,
        from: args.from,
        to: args.to,
        detectors: args.detectors.clone(),
        decades: args.decades,
        fps: args.fps,
        zoom: args.zoom,
        video: !args.no_video,
        mp4: !args.no_mp4,
        ffmpeg: None,
    };
    opts.validate()?;
    let (loaded, sim) = super::common::simulate_for_frames(&args.model, args.frame_step)?;
    let bar = super::progress::Bar::new("diffraction");
    let s = render_diffraction(
        &loaded.model,
        &loaded.provenance,
        &sim,
        &opts,
        &args.out,
        &bar,
    )?;
    drop(bar);
    super::common::print_notes(&s.notes);
    if s.frames_touching_edge > 0 {
        eprintln!(
            "warning: in {} of {} frames the body reaches the edge of the {}-body-length field; enlarge --field",
            s.frames_touching_edge, s.frames, args.field
        );
    }
    let n = args.grid;
    eprintln!(
        "diffraction of {} frames on a {n} x {n} grid -> {} in {}",
        s.frames,
        s.files().join(", "),
        args.out.display()
    );
    Ok(())
}
