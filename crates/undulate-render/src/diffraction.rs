//! Frames of the diffraction video: the silhouette (left) beside the central half of its
//! far-field pattern (`|kx|, |ky| < N/4`, where the light is) on a log scale, enlarged 2x (right),
//! with a caption strip; `scale` screen pixels per silhouette pixel. [`render_diffraction`]
//! makes the whole set of `undulate diffraction` for a run (frames, detector series, video).

use crate::video::{self, Mp4Pipe};
use crate::{RenderError, colors, draw_err, font};
use plotters::prelude::*;
use std::path::Path;
use undulate_body::Simulated;
use undulate_body::diffraction::{Aperture, Diffractometer, Pattern};
use undulate_body::posture::frame_indices;
use undulate_core::Model;
use undulate_core::output::{Provenance, fmt_float, write_atomic, write_json};

/// Height of the caption strip in pixels.
pub const CAPTION: u32 = 28;

/// Pixel size of a frame for an `n x n` grid drawn `scale` times enlarged (even sizes, as MP4
/// needs).
pub fn frame_size(n: usize, scale: u32) -> (u32, u32) {
    let w = 2 * n as u32 * scale;
    let h = n as u32 * scale + CAPTION;
    (w + w % 2, h + h % 2)
}

/// One frame: silhouette and pattern (`decades` of dynamic range below the centre), with
/// `label` in the caption.
pub fn diffraction_frame(
    a: &Aperture,
    p: &Pattern,
    decades: f64,
    scale: u32,
    label: &str,
) -> Result<Vec<u8>, RenderError> {
    font::ensure();
    if a.n != p.n {
        return Err(RenderError::Input(format!(
            "aperture of {} and pattern of {} pixels",
            a.n, p.n
        )));
    }
    let n = a.n;
    let s = scale.max(1) as usize;
    let (w, h) = frame_size(n, scale);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let log = p.log_scaled(decades);
    let put = |buf: &mut [u8], x: usize, y: usize, c: [u8; 3]| {
        let o = (y * w as usize + x) * 3;
        buf[o..o + 3].copy_from_slice(&c);
    };
    for j in 0..n {
        // row 0 of the grid is the bottom of the picture
        let y0 = CAPTION as usize + (n - 1 - j) * s;
        for i in 0..n {
            let v = (a.data[j * n + i].clamp(0.0, 1.0) * 255.0).round() as u8;
            for dy in 0..s {
                for dx in 0..s {
                    put(&mut buf, i * s + dx, y0 + dy, [v, v, v]);
                }
            }
        }
    }
    // pattern: grid pixels n/4 .. 3n/4 in both directions, each drawn 2s x 2s
    let q = n / 4;
    for jj in 0..n / 2 {
        let j = q + jj;
        let y0 = CAPTION as usize + (n / 2 - 1 - jj) * 2 * s;
        for ii in 0..n / 2 {
            let i = q + ii;
            let c = colors::inferno(log[j * n + i]);
            for dy in 0..2 * s {
                for dx in 0..2 * s {
                    put(&mut buf, n * s + ii * 2 * s + dx, y0 + dy, [c.0, c.1, c.2]);
                }
            }
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let e = draw_err::<DrawingAreaErrorKind<<BitMapBackend as DrawingBackend>::ErrorType>>(
            "diffraction frame",
        );
        let style = (font::FAMILY, 16).into_font().color(&BLACK);
        root.draw(&Text::new(
            format!("silhouette   {label}"),
            (6, 6),
            style.clone(),
        ))
        .map_err(&e)?;
        root.draw(&Text::new(
            format!("far field, log I ({decades} decades)"),
            ((n * s) as i32 + 6, 6),
            style,
        ))
        .map_err(&e)?;
        root.present().map_err(&e)?;
    }
    Ok(buf)
}

/// Sub-pixels per axis when rasterising the silhouette (anti-aliased edges).
pub const SUPERSAMPLE: usize = 4;

/// The default detectors: along and across the body axis at two distances, and a diagonal.
pub const DEFAULT_DETECTORS: [(i64, i64); 5] = [(3, 0), (0, 3), (6, 0), (0, 6), (4, 4)];

/// The CSV column of a detector.
pub fn detector_column(kx: i64, ky: i64) -> String {
    format!("I_{kx}_{ky}")
}

/// How to make the diffraction outputs of a run: the flags of `undulate diffraction`.
#[derive(Debug, Clone, PartialEq)]
pub struct DiffractionOptions {
    /// Grid size N (N x N pixels), 8 to 2048.
    pub grid: usize,
    /// Side of the square field of view, in body lengths (centred on the worm's centroid).
    pub field: f64,
    /// Model time between frames.
    pub frame_step: f64,
    /// First time (default 200 before `to`, not before the run's start).
    pub from: Option<f64>,
    /// Last time (default the run's end).
    pub to: Option<f64>,
    /// Detector points (kx, ky), cycles per field from the centre; empty means
    /// [`DEFAULT_DETECTORS`].
    pub detectors: Vec<(i64, i64)>,
    /// Dynamic range of the log-scaled pattern image, in decades.
    pub decades: f64,
    /// Video frames per second, 1 to 120.
    pub fps: u32,
    /// Screen pixels per grid pixel in the video, 1 to 8.
    pub zoom: u32,
    /// Write the video (GIF, and MP4 when `mp4`).
    pub video: bool,
    /// Write the MP4 too, when an ffmpeg is found.
    pub mp4: bool,
    /// The ffmpeg to use; `None` looks for one on `PATH`.
    pub ffmpeg: Option<std::path::PathBuf>,
}

impl Default for DiffractionOptions {
    fn default() -> Self {
        DiffractionOptions {
            grid: 256,
            field: 1.5,
            frame_step: 1.0,
            from: None,
            to: None,
            detectors: Vec::new(),
            decades: 6.0,
            fps: 25,
            zoom: 1,
            video: true,
            mp4: true,
            ffmpeg: None,
        }
    }
}

impl DiffractionOptions {
    /// Checks the options that do not depend on the model; messages name the command's flags.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |m: String| Err(RenderError::Input(m));
        if !(8..=2048).contains(&self.grid) {
            return bad(format!("--grid {}: must be between 8 and 2048", self.grid));
        }
        if !(self.field.is_finite() && self.field > 0.0) {
            return bad(format!(
                "--field {}: must be a positive number of body lengths",
                self.field
            ));
        }
        if !(self.frame_step.is_finite() && self.frame_step > 0.0) {
            return bad(format!(
                "--frame-step {}: must be positive",
                self.frame_step
            ));
        }
        if !(self.decades.is_finite() && self.decades > 0.0) {
            return bad(format!("--decades {}: must be positive", self.decades));
        }
        if !(1..=120).contains(&self.fps) {
            return bad(format!("--fps {}: must be between 1 and 120", self.fps));
        }
        if !(1..=8).contains(&self.zoom) {
            return bad(format!("--zoom {}: must be between 1 and 8", self.zoom));
        }
        let (n, half) = (self.grid, (self.grid / 2) as i64);
        for &(kx, ky) in &self.detectors() {
            if !(kx.abs() < half && ky.abs() < half) {
                return bad(format!(
                    "--detector {kx},{ky}: outside the {n} x {n} pattern (|k| < {half})"
                ));
            }
        }
        Ok(())
    }

    /// The detectors used: the ones given, else [`DEFAULT_DETECTORS`].
    pub fn detectors(&self) -> Vec<(i64, i64)> {
        if self.detectors.is_empty() {
            DEFAULT_DETECTORS.to_vec()
        } else {
            self.detectors.clone()
        }
    }
}

/// What [`render_diffraction`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct DiffractionSummary {
    /// The files written besides the descriptor, in order, as `diffraction.json` lists them.
    pub outputs: Vec<String>,
    /// The descriptor, written last: `diffraction.json`.
    pub descriptor: &'static str,
    /// Frames analysed.
    pub frames: usize,
    /// Frames in which the body reaches the edge of the field (the field should be larger).
    pub frames_touching_edge: usize,
    /// Things the caller should tell the user (e.g. that ffmpeg was not found).
    pub notes: Vec<String>,
}

impl DiffractionSummary {
    /// Every file written, the descriptor last.
    pub fn files(&self) -> Vec<&str> {
        let mut v: Vec<&str> = self.outputs.iter().map(String::as_str).collect();
        v.push(self.descriptor);
        v
    }
}

#[derive(serde::Serialize)]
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

/// The laser-diffraction outputs of `run` in `dir` (created if missing), as `undulate
/// diffraction` writes them: `detectors.csv` (the intensity at each detector point, relative to
/// the centre, one row per frame), with `opts.video` `diffraction.gif` (and `diffraction.mp4`
/// when an ffmpeg is found), and last `diffraction.json`. Frames every `frame_step` from
/// `from` to `to`; lengths in body lengths, so that the field scales with the body.
pub fn render_diffraction(
    model: &Model,
    provenance: &Provenance,
    sim: &Simulated,
    opts: &DiffractionOptions,
    dir: &Path,
    progress: &dyn undulate_core::progress::Progress,
) -> Result<DiffractionSummary, RenderError> {
    let run = &sim.run;
    opts.validate()?;
    crate::figures::check_frame_step(opts.frame_step, model.simulation.dt())?;
    let detectors = opts.detectors();
    let body_err = |what: &'static str| move |source| RenderError::Body { what, source };
    let length = model.body.length;
    let t = &run.trajectory.t;
    let frames = frame_span(opts, t)?;
    // The body that moved (for an elastic body, its own postures in the world's orientation;
    // a pattern's intensity does not depend on where the body is).
    let sk = sim.skeletons(model, &frames).map_err(body_err("posture"))?;
    std::fs::create_dir_all(dir).map_err(|e| {
        RenderError::Input(format!(
            "cannot create output folder {}: {e}",
            dir.display()
        ))
    })?;
    let n = opts.grid;
    let field = opts.field * length;
    let width = model.body.width * length;
    let mut dm = Diffractometer::new(n);
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(sk.len());
    let mut touching = 0usize;
    let mut outputs = vec!["detectors.csv".to_string()];
    let mut notes = Vec::new();
    let mut frame = |i: usize, dm: &mut Diffractometer| {
        let a = Aperture::worm_supersampled(&sk[i], width, n, field, SUPERSAMPLE);
        let pat = dm.pattern(&a);
        touching += usize::from(!a.clear_of_edges());
        rows.push(
            detectors
                .iter()
                .map(|&(kx, ky)| pat.relative(kx, ky))
                .collect(),
        );
        (a, pat)
    };
    if !opts.video {
        for i in 0..sk.len() {
            frame(i, &mut dm);
        }
    } else {
        let (w, h) = frame_size(n, opts.zoom);
        let ffmpeg = if opts.mp4 {
            opts.ffmpeg.clone().or_else(video::find_ffmpeg)
        } else {
            None
        };
        let mut mp4 = match &ffmpeg {
            Some(f) => Some(Mp4Pipe::start(
                f,
                &dir.join("diffraction.mp4"),
                w,
                h,
                opts.fps,
            )?),
            None => None,
        };
        video::write_video(
            &dir.join("diffraction.gif"),
            w,
            h,
            opts.fps,
            sk.len(),
            mp4.as_mut(),
            progress,
            |i| {
                let (a, pat) = frame(i, &mut dm);
                diffraction_frame(
                    &a,
                    &pat,
                    opts.decades,
                    opts.zoom,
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
            None if opts.mp4 => notes.push(
                "ffmpeg is not on PATH, so diffraction.mp4 was not written (diffraction.gif has the same frames)".to_string(),
            ),
            None => {}
        }
    }
    let p = provenance;
    write_detectors_csv(&dir.join("detectors.csv"), p, &detectors, t, &frames, &rows)?;
    let record = DiffractionRecord {
        provenance: p,
        grid: n,
        field_body_lengths: opts.field,
        pixel_body_lengths: opts.field / n as f64,
        frequency_step_cycles_per_body_length: 1.0 / opts.field,
        body_width: model.body.width,
        frames: sk.len(),
        frame_step: opts.frame_step,
        detectors: detectors.iter().map(|&(a, b)| [a, b]).collect(),
        frames_touching_edge: touching,
        outputs: outputs.clone(),
    };
    let descriptor = "diffraction.json";
    write_json(&dir.join(descriptor), &record)?;
    Ok(DiffractionSummary {
        outputs,
        descriptor,
        frames: sk.len(),
        frames_touching_edge: touching,
        notes,
    })
}

/// The frames of `t` that `opts` asks for: every `frame_step` from `from` (default: 200 before
/// `to`, or the run's start) to `to` (default: the run's end); none is an error.
fn frame_span(opts: &DiffractionOptions, t: &[f64]) -> Result<Vec<usize>, RenderError> {
    let (t0, t1) = (t[0], t[t.len() - 1]);
    let to = opts.to.unwrap_or(t1);
    let from = opts.from.unwrap_or((to - 200.0).max(t0));
    let frames = frame_indices(t, from, to, opts.frame_step);
    if frames.is_empty() {
        return Err(RenderError::Input(format!(
            "--from {from} --to {to}: no samples of the run (t = {t0} .. {t1}) in that span"
        )));
    }
    Ok(frames)
}

/// Writes `detectors.csv` at `path`: a provenance comment, then one row per frame (time, frame
/// number, the intensity at each detector relative to the centre).
fn write_detectors_csv(
    path: &Path,
    p: &Provenance,
    detectors: &[(i64, i64)],
    t: &[f64],
    frames: &[usize],
    rows: &[Vec<f64>],
) -> Result<(), RenderError> {
    write_atomic(path, |w| {
        writeln!(
            w,
            "# {} {} model {} overrides [{}] fingerprint {}; intensity relative to the centre (zero frequency)",
            p.program,
            p.version,
            undulate_core::foreign::comment_line(&p.model_source),
            undulate_core::foreign::comment_line(&p.overrides.join(" ")),
            p.model_fingerprint
        )?;
        let head: Vec<String> = ["t".to_string(), "frame".to_string()]
            .into_iter()
            .chain(detectors.iter().map(|&(a, b)| detector_column(a, b)))
            .collect();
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
    })?;
    Ok(())
}
