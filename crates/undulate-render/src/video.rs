//! The moving worm: frames of a thick body drawn along the spline with the head marked, encoded
//! as an animated GIF (pure Rust, fixed palette) and, when `ffmpeg` is on `PATH`, as an H.264 MP4
//! (raw RGB frames piped to ffmpeg).
//!
//! One [`WormView`] (world window and pixel size) serves every frame of a run, fitted to the
//! bodies of all frames, so the camera does not move and the worm stays inside the picture.

use crate::{RenderError, colors, draw_err, font};
use plotters::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use undulate_body::posture::Skeleton;
use undulate_core::output::AtomicFile;
use undulate_core::progress::{Phase, Progress};

/// Body colour.
pub const BODY: RGBColor = RGBColor(168, 120, 72);
/// Outline and head colour.
pub const EDGE: RGBColor = RGBColor(70, 45, 20);
/// Head marker colour.
pub const HEAD: RGBColor = RGBColor(200, 30, 30);

/// A fixed mapping from world coordinates (body lengths) to pixels, shared by all frames.
#[derive(Debug, Clone, PartialEq)]
pub struct WormView {
    /// World x range.
    pub x: (f64, f64),
    /// World y range.
    pub y: (f64, f64),
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl WormView {
    /// The smallest view with equal scales on both axes that holds every skeleton's outline
    /// (width `body_width`) with a margin of 8 % on each side.
    pub fn fit(skeletons: &[Skeleton], body_width: f64, width: u32, height: u32) -> WormView {
        WormView::fit_points(
            skeletons.iter().flat_map(|s| s.points.iter().copied()),
            body_width,
            width,
            height,
        )
    }

    /// The smallest view with equal scales that holds `points` with a margin of `body_width`
    /// and 8 % on each side (as [`WormView::fit`] does for skeletons).
    pub fn fit_points(
        points: impl IntoIterator<Item = [f64; 2]>,
        body_width: f64,
        width: u32,
        height: u32,
    ) -> WormView {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in points {
            x0 = x0.min(p[0]);
            x1 = x1.max(p[0]);
            y0 = y0.min(p[1]);
            y1 = y1.max(p[1]);
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, -0.5, 0.5);
        }
        let pad = body_width;
        let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        // equal scales: the tighter of the two axes sets the pixels per unit
        let span_x = (x1 - x0).max(1e-9) * 1.16;
        let span_y = (y1 - y0).max(1e-9) * 1.16;
        let aspect = width as f64 / height as f64;
        let (sx, sy) = if span_x / span_y > aspect {
            (span_x, span_x / aspect)
        } else {
            (span_y * aspect, span_y)
        };
        WormView {
            x: (cx - sx / 2.0, cx + sx / 2.0),
            y: (cy - sy / 2.0, cy + sy / 2.0),
            width,
            height,
        }
    }

    /// Pixel position (column, row from the top) of a world point.
    pub fn to_px(&self, p: [f64; 2]) -> (f64, f64) {
        let u = (p[0] - self.x.0) / (self.x.1 - self.x.0) * self.width as f64;
        let v = (self.y.1 - p[1]) / (self.y.1 - self.y.0) * self.height as f64;
        (u, v)
    }

    /// Pixels per world unit.
    pub fn scale(&self) -> f64 {
        self.width as f64 / (self.x.1 - self.x.0)
    }

    /// True when every point of the skeleton's outline maps inside the image.
    pub fn contains(&self, skeleton: &Skeleton, body_width: f64) -> bool {
        skeleton
            .outline(body_width)
            .iter()
            .chain(&skeleton.points)
            .all(|&p| {
                let (u, v) = self.to_px(p);
                u >= 0.0 && v >= 0.0 && u <= self.width as f64 && v <= self.height as f64
            })
    }
}

/// Views for a worm moving through the lab, one per skeleton: each the size and scale of `base`,
/// kept still while the body stays inside it, and moved on when the body would leave: the new
/// view puts the body as far behind the middle (in the direction it travels) as still holds it,
/// so the worm is seen crawling across the frame. A body too large for `base` is centred.
pub fn follow(base: &WormView, skeletons: &[Skeleton], body_width: f64) -> Vec<WormView> {
    let (sx, sy) = (base.x.1 - base.x.0, base.y.1 - base.y.0);
    let middle = |s: &Skeleton| {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &s.points {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])]
    };
    let at = |c: [f64; 2], off: [f64; 2]| WormView {
        x: (c[0] + off[0] - sx / 2.0, c[0] + off[0] + sx / 2.0),
        y: (c[1] + off[1] - sy / 2.0, c[1] + off[1] + sy / 2.0),
        ..base.clone()
    };
    let place = |s: &Skeleton, dir: [f64; 2]| {
        let c = middle(s);
        for k in (1..=8).rev() {
            let f = 0.05 * k as f64;
            let v = at(c, [f * sx * dir[0], f * sy * dir[1]]);
            if v.contains(s, body_width) {
                return v;
            }
        }
        at(c, [0.0, 0.0])
    };
    let mut out: Vec<WormView> = Vec::with_capacity(skeletons.len());
    for (i, s) in skeletons.iter().enumerate() {
        let view = match out.last() {
            None if base.contains(s, body_width) => base.clone(),
            None => place(s, [0.0, 0.0]),
            Some(v) if v.contains(s, body_width) => v.clone(),
            Some(_) => {
                let (a, b) = (middle(&skeletons[i.saturating_sub(1)]), middle(s));
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let l = dx.hypot(dy);
                let dir = if l > 0.0 {
                    [dx / l, dy / l]
                } else {
                    [0.0, 0.0]
                };
                place(s, dir)
            }
        };
        out.push(view);
    }
    out
}

/// Draws one posture into a plotters area in pixel coordinates of `view`.
fn draw_body<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    view: &WormView,
    sk: &Skeleton,
    body_width: f64,
) -> Result<(), RenderError> {
    let px = |p: [f64; 2]| {
        let (u, v) = view.to_px(p);
        (u.round() as i32, v.round() as i32)
    };
    let outline: Vec<(i32, i32)> = sk.outline(body_width).into_iter().map(px).collect();
    area.draw(&Polygon::new(outline.clone(), BODY.filled()))
        .map_err(draw_err("worm"))?;
    let mut closed = outline;
    closed.push(closed[0]);
    area.draw(&PathElement::new(closed, EDGE.stroke_width(1)))
        .map_err(draw_err("worm"))?;
    let r = ((body_width * view.scale()) * 0.42).max(2.0) as i32;
    let head = sk.points.get(2).copied().unwrap_or(sk.head()); // just inside the rounded tip
    area.draw(&Circle::new(px(head), r, HEAD.filled()))
        .map_err(draw_err("worm"))?;
    Ok(())
}

/// One video frame: the body of `sk` in `view`, with `label` (e.g. the time) in the corner.
/// Returns `width * height * 3` RGB bytes, top row first.
pub fn draw_worm_frame(
    view: &WormView,
    sk: &Skeleton,
    body_width: f64,
    label: &str,
) -> Result<Vec<u8>, RenderError> {
    draw_worm_frame_with_trail(view, sk, body_width, label, &[])
}

/// Trail colour: the path of the body's centre.
pub const TRAIL: RGBColor = RGBColor(90, 120, 190);

/// One video frame as [`draw_worm_frame`], with `trail` (world points, e.g. the path of the
/// body's centre so far) drawn under the body; an empty trail draws the same frame as
/// [`draw_worm_frame`].
pub fn draw_worm_frame_with_trail(
    view: &WormView,
    sk: &Skeleton,
    body_width: f64,
    label: &str,
    trail: &[[f64; 2]],
) -> Result<Vec<u8>, RenderError> {
    font::ensure();
    let (w, h) = (view.width, view.height);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&RGBColor(246, 244, 238))
            .map_err(draw_err("frame"))?;
        if trail.len() >= 2 {
            let px: Vec<(i32, i32)> = trail
                .iter()
                .map(|&p| {
                    let (u, v) = view.to_px(p);
                    (u.round() as i32, v.round() as i32)
                })
                .collect();
            root.draw(&PathElement::new(px, TRAIL.stroke_width(2)))
                .map_err(draw_err("trail"))?;
        }
        draw_body(&root, view, sk, body_width)?;
        let size = (h as f64 / 22.0).clamp(11.0, 28.0);
        root.draw(&Text::new(
            label.to_string(),
            (8, 6),
            (font::FAMILY, size).into_font().color(&BLACK),
        ))
        .map_err(draw_err("frame"))?;
        // scale bar: 0.25 body length
        let bar = (0.25 * view.scale()).round() as i32;
        let y = h as i32 - 12;
        root.draw(&PathElement::new(
            vec![(10, y), (10 + bar, y)],
            BLACK.stroke_width(2),
        ))
        .map_err(draw_err("frame"))?;
        root.draw(&Text::new(
            "L/4".to_string(),
            (14 + bar, y - (size as i32) / 2),
            (font::FAMILY, size * 0.8).into_font().color(&BLACK),
        ))
        .map_err(draw_err("frame"))?;
        root.present().map_err(draw_err("frame"))?;
    }
    Ok(buf)
}

/// Draws postures into an existing plotters area (for film strips): each skeleton translated by
/// its offset, in the given view.
pub(crate) fn draw_bodies<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    view: &WormView,
    bodies: &[(Skeleton, [f64; 2])],
    body_width: f64,
) -> Result<(), RenderError> {
    for (sk, off) in bodies {
        let moved = Skeleton {
            points: sk
                .points
                .iter()
                .map(|p| [p[0] + off[0], p[1] + off[1]])
                .collect(),
            length: sk.length,
        };
        draw_body(area, view, &moved, body_width)?;
    }
    Ok(())
}

/// Where `ffmpeg` is on `PATH`, if it is.
pub fn find_ffmpeg() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join("ffmpeg"))
        .find(|p| p.is_file())
}

/// A running ffmpeg that encodes piped RGB frames into the temporary file of an
/// [`AtomicFile`], committed by [`Mp4Pipe::finish`] only when ffmpeg succeeds.
pub struct Mp4Pipe {
    child: Option<Child>,
    file: Option<AtomicFile>,
}

impl Mp4Pipe {
    /// Starts `ffmpeg` for `width x height` RGB frames at `fps` (both sizes must be even for
    /// H.264's 4:2:0 sampling).
    pub fn start(
        ffmpeg: &Path,
        dest: &Path,
        width: u32,
        height: u32,
        fps: u32,
    ) -> Result<Mp4Pipe, RenderError> {
        if width % 2 == 1 || height % 2 == 1 {
            return Err(RenderError::Input(format!(
                "MP4 frames must have even sizes, not {width}x{height}"
            )));
        }
        let file = AtomicFile::create(dest)?;
        let child = Command::new(ffmpeg)
            .args([
                "-y",
                "-loglevel",
                "error",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "rgb24",
                "-s",
            ])
            .arg(format!("{width}x{height}"))
            .args([
                "-r",
                &fps.to_string(),
                "-i",
                "-",
                "-an",
                "-c:v",
                "libx264",
                "-pix_fmt",
                "yuv420p",
                "-crf",
                "20",
                "-movflags",
                "+faststart",
            ])
            // bit-identical outputs for identical inputs
            .args([
                "-threads",
                "1",
                "-fflags",
                "+bitexact",
                "-flags:v",
                "+bitexact",
                "-map_metadata",
                "-1",
            ])
            // The temporary file's name does not end in .mp4: name the muxer.
            .args(["-f", "mp4"])
            .arg(file.temp_path())
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| RenderError::Encoder(format!("cannot start {}: {e}", ffmpeg.display())))?;
        Ok(Mp4Pipe {
            child: Some(child),
            file: Some(file),
        })
    }

    /// Sends one frame.
    pub fn push(&mut self, rgb: &[u8]) -> Result<(), RenderError> {
        let stdin = self
            .child
            .as_mut()
            .and_then(|c| c.stdin.as_mut())
            .ok_or_else(|| RenderError::Encoder("ffmpeg's input is closed".into()))?;
        stdin
            .write_all(rgb)
            .map_err(|e| RenderError::Encoder(format!("ffmpeg stopped reading frames: {e}")))
    }

    /// Closes the pipe, waits for ffmpeg and moves the file into place.
    pub fn finish(mut self) -> Result<(), RenderError> {
        let Some(mut child) = self.child.take() else {
            return Err(RenderError::Encoder("ffmpeg already finished".into()));
        };
        drop(child.stdin.take());
        let out = child
            .wait_with_output()
            .map_err(|e| RenderError::Encoder(format!("waiting for ffmpeg: {e}")))?;
        if !out.status.success() {
            let msg = String::from_utf8_lossy(&out.stderr);
            return Err(RenderError::Encoder(format!(
                "ffmpeg failed ({}): {}",
                out.status,
                msg.lines().last().unwrap_or("").trim()
            )));
        }
        let file = self.file.take().expect("an unfinished pipe has its file");
        file.commit()?;
        Ok(())
    }
}

impl Drop for Mp4Pipe {
    fn drop(&mut self) {
        // An unfinished pipe (an error upstream) leaves no partial file behind.
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
        // Dropping the AtomicFile (still in `self.file`) removes the temporary file.
    }
}

/// Frames at `fps` as an infinitely looping GIF, written atomically; each frame comes from
/// `frame(i)` and, when `mp4` is given, goes to ffmpeg too. Returns the number of frames.
#[allow(
    clippy::too_many_arguments,
    reason = "the two outputs and the frames' size, count and rate"
)]
pub fn write_video(
    gif_path: &Path,
    width: u32,
    height: u32,
    fps: u32,
    count: usize,
    mut mp4: Option<&mut Mp4Pipe>,
    progress: &dyn Progress,
    mut frame: impl FnMut(usize) -> Result<Vec<u8>, RenderError>,
) -> Result<usize, RenderError> {
    if count == 0 {
        return Err(RenderError::Input("no frames to write".into()));
    }
    if width > u16::MAX as u32 || height > u16::MAX as u32 {
        return Err(RenderError::Input(format!(
            "GIF frames are at most 65535 pixels wide, not {width}x{height}"
        )));
    }
    let palette = colors::gif_palette();
    let delay = (100.0 / fps.max(1) as f64).round().max(2.0) as u16; // centiseconds; browsers clamp < 2
    let mut failure: Option<RenderError> = None;
    let res = undulate_core::output::write_atomic(gif_path, |w| {
        let mut enc = gif::Encoder::new(w, width as u16, height as u16, &palette)
            .map_err(std::io::Error::other)?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(std::io::Error::other)?;
        for i in 0..count {
            let rgb = match frame(i) {
                Ok(f) => f,
                Err(e) => {
                    failure = Some(e);
                    return Err(std::io::Error::other("frame failed"));
                }
            };
            if let Some(p) = mp4.as_deref_mut()
                && let Err(e) = p.push(&rgb)
            {
                failure = Some(e);
                return Err(std::io::Error::other("ffmpeg failed"));
            }
            let indices = colors::quantize(&rgb);
            let f = gif::Frame {
                width: width as u16,
                height: height as u16,
                delay,
                buffer: std::borrow::Cow::Owned(indices),
                ..Default::default()
            };
            enc.write_frame(&f).map_err(std::io::Error::other)?;
            if progress
                .update(Phase::Frames, (i + 1) as f64, count as f64)
                .is_break()
            {
                failure = Some(RenderError::Input("stopped".into()));
                return Err(std::io::Error::other("stopped"));
            }
        }
        Ok(())
    });
    if let Some(e) = failure {
        return Err(e);
    }
    res?;
    Ok(count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use undulate_body::posture::Body;

    #[test]
    fn follow_keeps_a_moving_worm_in_the_picture() {
        let body = Body::new(&undulate_core::model::BodyConfig::default(), 12).unwrap();
        let still = body.posture(&[0.3; 12]).unwrap().skeleton();
        let base = WormView::fit_points([[-0.6, -0.6], [0.6, 0.6]], 0.08, 320, 200);
        // The body slides 5 body lengths along -x and 2 along +y over 200 frames.
        let moving: Vec<Skeleton> = (0..200)
            .map(|i| {
                let (dx, dy) = (-5.0 * i as f64 / 199.0, 2.0 * i as f64 / 199.0);
                let mut s = still.clone();
                for p in &mut s.points {
                    *p = [p[0] + dx, p[1] + dy];
                }
                s
            })
            .collect();
        let views = follow(&base, &moving, 0.08);
        assert_eq!(views.len(), moving.len());
        let mut moves = 0;
        for (i, (v, s)) in views.iter().zip(&moving).enumerate() {
            assert!(v.contains(s, 0.08), "frame {i} leaves the picture");
            assert!((v.scale() - base.scale()).abs() < 1e-9 * base.scale());
            if i > 0 && *v != views[i - 1] {
                moves += 1;
            }
        }
        // The view stays still most of the time: the worm crosses it.
        assert!(moves > 0 && moves < 20, "{moves} view moves");
    }
    use undulate_core::model::BodyConfig;

    #[test]
    fn view_holds_every_body() {
        let body = Body::new(&BodyConfig::default(), 12).unwrap();
        let sks: Vec<Skeleton> = [0.0, 0.3, -0.4]
            .iter()
            .map(|&b| body.posture(&[b; 12]).unwrap().skeleton())
            .collect();
        let v = WormView::fit(&sks, 0.08, 320, 240);
        for s in &sks {
            assert!(v.contains(s, 0.08));
        }
        // equal scales
        let sx = v.width as f64 / (v.x.1 - v.x.0);
        let sy = v.height as f64 / (v.y.1 - v.y.0);
        assert!((sx - sy).abs() < 1e-9 * sx);
    }
}
