//! # undulate-render
//!
//! Figures and videos of undulate simulations, drawn with `plotters` (text with the bundled
//! DejaVu Sans through `ab_glyph`, so no system fonts are needed) and encoded in pure Rust
//! (`png`, `gif`); MP4 through an `ffmpeg` pipe when ffmpeg is on `PATH`.
//!
//! * [`dashboard`]: the paper's Fig. 5 "dashboard": (a) ventral membrane potentials head to tail as
//!   stacked traces and a kymograph, (b) a film strip of successive postures. PNG and SVG.
//! * [`nullclines`]: the phase plane (the paper's Fig. 2B): v- and w-nullclines for an oscillatory
//!   and an excitable alpha, cubic and piecewise-linear f overlaid, and a trajectory.
//! * [`video`]: the moving worm, a thick body along the spline with the head marked, as GIF and
//!   MP4; [`video::WormView`] fixes one frame of reference for a whole run.
//! * [`divergence`]: the divergence curves of `undulate lyapunov --plot`, scaling regions marked.
//! * [`diffraction`]: frames of the silhouette beside its log-scaled diffraction pattern.
//! * [`chart`]: plain charts from plain data: the sweep's heat map and line plot
//!   ([`chart::HeatMap`], [`chart::LinePlot`]) and the circuit experiments' stacked panels
//!   ([`chart::Stacked`]), as SVG, PNG or JPEG.
//! * [`fit`]: the figure of `undulate fit`, measured data against the fitted model.
//! * [`figures`]: the whole set of `undulate render` for a run ([`render_run`] with
//!   [`RenderOptions`]), which the command line and the Python package's `Run.render` call.
//!
//! ```
//! use undulate_body::posture::Body;
//! use undulate_core::model::BodyConfig;
//! use undulate_render::video::{WormView, draw_worm_frame};
//! let body = Body::new(&BodyConfig::default(), 12).unwrap();
//! let sk = body.posture(&[0.2; 12]).unwrap().skeleton();
//! let view = WormView::fit(std::slice::from_ref(&sk), 0.08, 200, 160);
//! let rgb = draw_worm_frame(&view, &sk, 0.08, "t = 0").unwrap();
//! assert_eq!(rgb.len(), 200 * 160 * 3);
//! assert!(rgb.iter().any(|&c| c < 128)); // something was drawn
//! ```

pub mod chaos;
pub mod chart;
pub mod colors;
pub mod dashboard;
pub mod diffraction;
pub mod divergence;
pub mod figures;
pub mod fit;
pub mod font;
pub mod nullclines;
pub mod video;

use std::path::Path;

pub use figures::{RenderOptions, RenderSummary, render_run};

/// Why a figure or video could not be made. `Display` is one line.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Drawing failed.
    #[error("drawing {what}: {message}")]
    Draw {
        /// The figure.
        what: &'static str,
        /// The backend's message.
        message: String,
    },
    /// Drawing a figure into a file failed.
    #[error("cannot draw {path}: {source}")]
    Figure {
        /// The file.
        path: String,
        /// Why the chart could not be drawn or encoded.
        source: chart::ChartError,
    },
    /// A frame size that is not `WIDTHxHEIGHT`.
    #[error("expected WIDTHxHEIGHT, got {given:?}")]
    NotASize {
        /// The text given.
        given: String,
    },
    /// A video frame size that is odd or outside 16 to 4096 pixels.
    #[error("{width}x{height}: sizes must be even and between 16 and 4096")]
    FrameSize {
        /// The width.
        width: u32,
        /// The height.
        height: u32,
    },
    /// Nothing to draw, or inconsistent inputs.
    #[error("{0}")]
    Input(String),
    /// Encoding or writing a file failed.
    #[error(transparent)]
    Output(#[from] undulate_core::output::OutputError),
    /// An external encoder failed.
    #[error("{0}")]
    Encoder(String),
    /// A body stage (muscles, body) could not be built for the run.
    #[error("{what}: {source}")]
    Body {
        /// The stage.
        what: &'static str,
        /// Why.
        source: undulate_body::BodyError,
    },
    /// Postures could not be computed.
    #[error(transparent)]
    Posture(#[from] undulate_body::BodyError),
}

pub(crate) fn draw_err<E: std::fmt::Display>(what: &'static str) -> impl Fn(E) -> RenderError {
    move |e| RenderError::Draw {
        what,
        message: e.to_string(),
    }
}

/// Encodes an RGB buffer (`w * h * 3` bytes, top row first) as PNG bytes.
pub fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, RenderError> {
    encode_png_with_text(rgb, w, h, &[])
}

/// Encodes an RGB buffer as PNG with `tEXt` chunks (keyword, text), e.g. the provenance.
pub fn encode_png_with_text(
    rgb: &[u8],
    w: u32,
    h: u32,
    text: &[(&str, String)],
) -> Result<Vec<u8>, RenderError> {
    if rgb.len() != (w as usize) * (h as usize) * 3 {
        return Err(RenderError::Input(format!(
            "{} bytes for a {w}x{h} RGB image",
            rgb.len()
        )));
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        for (k, v) in text {
            enc.add_text_chunk(k.to_string(), v.clone())
                .map_err(|e| RenderError::Encoder(format!("PNG text: {e}")))?;
        }
        let mut writer = enc
            .write_header()
            .map_err(|e| RenderError::Encoder(format!("PNG: {e}")))?;
        writer
            .write_image_data(rgb)
            .map_err(|e| RenderError::Encoder(format!("PNG: {e}")))?;
    }
    Ok(out)
}

/// Writes an RGB buffer as a PNG file, atomically, with `tEXt` chunks.
pub fn write_png(
    path: &Path,
    rgb: &[u8],
    w: u32,
    h: u32,
    text: &[(&str, String)],
) -> Result<(), RenderError> {
    let bytes = encode_png_with_text(rgb, w, h, text)?;
    undulate_core::output::write_atomic(path, |out| out.write_all(&bytes))?;
    Ok(())
}

/// Writes text (an SVG) atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), RenderError> {
    undulate_core::output::write_atomic(path, |out| out.write_all(text.as_bytes()))?;
    Ok(())
}
