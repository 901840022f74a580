//! `undulate render`: the dashboard (PNG + SVG), the phase-plane figure and the moving worm (GIF,
//! and MP4 when ffmpeg is on PATH), drawn and written by `undulate_render::render_run`.

use super::common::{ModelArgs, count_in, positive};
use anyhow::Result;
use std::path::PathBuf;
use undulate_render::{RenderOptions, render_run};

/// Arguments of `render`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model: a file or the embedded default, with `--set` overrides.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Output folder (created if missing).
    #[arg(long, short, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Time span of the dashboard's traces and kymograph: the last WINDOW time units of the run.
    #[arg(long, value_name = "T", default_value_t = 200.0, value_parser = positive)]
    pub window: f64,
    /// Postures in the dashboard's film strip (spread over one head period).
    #[arg(long, value_name = "N", default_value_t = 8, value_parser = count_in(1, 1000))]
    pub film: usize,
    /// Model time between video frames.
    #[arg(long, value_name = "DT", default_value_t = 2.0, value_parser = positive)]
    pub frame_step: f64,
    /// Video frames per second.
    #[arg(long, default_value_t = 25, value_parser = clap::value_parser!(u32).range(1..=120))]
    pub fps: u32,
    /// Video frame size in pixels, WIDTHxHEIGHT (even numbers).
    #[arg(long, value_name = "WxH", default_value = "640x400", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Skip the video (GIF and MP4).
    #[arg(long)]
    pub no_video: bool,
    /// Skip the MP4 even when ffmpeg is available.
    #[arg(long)]
    pub no_mp4: bool,
    /// Draw the worm pinned at the head (the body's own frame) instead of moving through the
    /// medium of [environment] with its trail (docs/locomotion.md).
    #[arg(long)]
    pub pinned: bool,
    /// Also write track.png: the moving worm's whole track and its last posture.
    #[arg(long)]
    pub track_figure: bool,
}

/// Parses `WIDTHxHEIGHT` (`undulate_render::figures::parse_size`).
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    undulate_render::figures::parse_size(s).map_err(|e| e.to_string())
}

/// Runs `render`: the options go to `undulate_render::render_run`, which lays out and writes
/// every file.
pub fn run(args: Args) -> Result<()> {
    let opts = RenderOptions {
        window: args.window,
        film: args.film,
        frame_step: args.frame_step,
        fps: args.fps,
        size: args.size,
        video: !args.no_video,
        mp4: !args.no_mp4,
        ffmpeg: None,
        track: !args.pinned,
        track_figure: args.track_figure,
    };
    opts.validate()?;
    let (loaded, sim) = super::common::simulate_for_frames(&args.model, args.frame_step)?;
    let bar = super::progress::Bar::new("render");
    let summary = render_run(
        &loaded.model,
        &loaded.provenance,
        &sim,
        &opts,
        &args.out,
        &bar,
    )?;
    drop(bar);
    super::common::print_notes(&summary.notes);
    eprintln!(
        "rendered {} -> {}",
        summary.outputs.join(", "),
        args.out.display()
    );
    Ok(())
}
