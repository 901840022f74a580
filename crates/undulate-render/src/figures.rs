//! The files of `undulate render` for one run, laid out and written by one function,
//! [`render_run`], that the command line and the Python package (`Run.render`) both call: the
//! dashboard (PNG + SVG), the phase plane (PNG), the moving worm (GIF, and MP4 when ffmpeg is on
//! `PATH`) and `render.json`, which lists them with the provenance.
//!
//! What is decided here, once: the dashboard's window (the last `window` time units), its film
//! strip (`film` postures over one head period, the period from V0's last two upward zero
//! crossings, found by the analysis crate's detector), the phase plane's two alphas and its
//! single-neuron trajectory, the video's frames (every `frame_step` over the whole run), and the
//! provenance that every file carries (PNG `tEXt` chunks, an SVG comment, the JSON fields).

use crate::dashboard::{self, Dashboard};
use crate::nullclines::{self, PhasePlane, oscillation_boundary};
use crate::video::{self, Mp4Pipe, WormView};
use crate::{RenderError, write_png, write_text};
use serde::Serialize;
use std::path::{Path, PathBuf};
use undulate_body::BodyError;
use undulate_body::Simulated;
use undulate_body::muscles::Muscles;
use undulate_body::posture::{Skeleton, frame_indices};
use undulate_core::model::{NeuronSpec, Simulation, Topology};
use undulate_core::network::Side;
use undulate_core::neuron::{ModelKind, NeuronParams};
use undulate_core::output::{Provenance, write_json};
use undulate_core::progress::Progress;
use undulate_core::{Model, Run};

/// How to render a run: the flags of `undulate render`, with its defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Time span of the dashboard's traces and kymograph: the last `window` time units.
    pub window: f64,
    /// Postures in the dashboard's film strip (spread over one head period).
    pub film: usize,
    /// Model time between video frames (at least the model's sampling interval).
    pub frame_step: f64,
    /// Video frames per second, 1 to 120.
    pub fps: u32,
    /// Video frame size in pixels (even, 16 to 4096 each).
    pub size: (u32, u32),
    /// Write the video (GIF, and MP4 when `mp4`).
    pub video: bool,
    /// Write the MP4 too, when an ffmpeg is found.
    pub mp4: bool,
    /// The ffmpeg to use; `None` looks for one on `PATH`.
    pub ffmpeg: Option<PathBuf>,
    /// Draw the moving worm (resistive force theory in the model's `[environment]`, with the
    /// trail of its centre) instead of the body pinned at the head.
    pub track: bool,
    /// With `track` and `video`, also write `track.png`: the whole track and the last posture.
    pub track_figure: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            window: 200.0,
            film: 8,
            frame_step: 2.0,
            fps: 25,
            size: (640, 400),
            video: true,
            mp4: true,
            ffmpeg: None,
            track: true,
            track_figure: false,
        }
    }
}

impl RenderOptions {
    /// Checks the options that do not depend on the model (the frame step against the model's
    /// sampling interval is [`check_frame_step`]'s). Messages name the command line's flags.
    pub fn validate(&self) -> Result<(), RenderError> {
        if !(self.frame_step > 0.0 && self.frame_step.is_finite()) {
            return Err(RenderError::Input(format!(
                "--frame-step {}: must be a positive number of time units",
                self.frame_step
            )));
        }
        if !(self.window > 0.0 && self.window.is_finite()) {
            return Err(RenderError::Input(format!(
                "--window {}: must be a positive number of time units",
                self.window
            )));
        }
        if !(1..=120).contains(&self.fps) {
            return Err(RenderError::Input(format!(
                "--fps {}: must be between 1 and 120",
                self.fps
            )));
        }
        check_size(self.size.0, self.size.1)
    }
}

/// Checks a video frame size: both even and between 16 and 4096 pixels.
pub fn check_size(w: u32, h: u32) -> Result<(), RenderError> {
    if !(16..=4096).contains(&w) || !(16..=4096).contains(&h) || w % 2 == 1 || h % 2 == 1 {
        return Err(RenderError::FrameSize {
            width: w,
            height: h,
        });
    }
    Ok(())
}

/// Parses a frame size `WIDTHxHEIGHT` (or `WIDTHXHEIGHT`) and checks it ([`check_size`]).
pub fn parse_size(s: &str) -> Result<(u32, u32), RenderError> {
    let not_a_size = || RenderError::NotASize {
        given: s.to_string(),
    };
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(not_a_size)?;
    let p = |v: &str| v.trim().parse::<u32>().map_err(|_| not_a_size());
    let (w, h) = (p(w)?, p(h)?);
    check_size(w, h)?;
    Ok((w, h))
}

/// Checks a frame step: positive, finite and at least the sampling interval `dt` (a smaller
/// step only repeats samples, and a tiny one asks for trillions of frames). Messages name the
/// command line's `--frame-step`.
pub fn check_frame_step(step: f64, dt: f64) -> Result<(), RenderError> {
    if !(step.is_finite() && step > 0.0) {
        return Err(RenderError::Input(format!(
            "--frame-step {step}: must be a positive number of time units"
        )));
    }
    if step < dt * (1.0 - 1e-9) {
        return Err(RenderError::Input(format!(
            "--frame-step {step}: below the model's sampling interval {dt} (frames would repeat \
             samples); use at least {dt} or raise simulation.samples"
        )));
    }
    Ok(())
}

/// What [`render_run`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSummary {
    /// The files written besides `render.json`, in order (names inside the folder), as
    /// `render.json` lists them.
    pub outputs: Vec<String>,
    /// The descriptor, written last: `render.json`.
    pub descriptor: &'static str,
    /// Frames in the video (0 without one).
    pub video_frames: usize,
    /// `worm.mp4`, or why it was skipped, as `render.json` records it.
    pub mp4: String,
    /// Things the caller should tell the user (e.g. that ffmpeg was not found).
    pub notes: Vec<String>,
}

impl RenderSummary {
    /// Every file written, `render.json` last.
    pub fn files(&self) -> Vec<&str> {
        let mut v: Vec<&str> = self.outputs.iter().map(String::as_str).collect();
        v.push(self.descriptor);
        v
    }
}

/// The contents of `render.json`.
#[derive(Serialize)]
struct RenderRecord<'a> {
    #[serde(flatten)]
    provenance: &'a Provenance,
    outputs: Vec<String>,
    video_frames: usize,
    video_frame_step: f64,
    fps: u32,
    mp4: String,
}

/// A run and the model it is of: the body that moved comes from [`Simulated::skeletons`] and
/// [`Simulated::motion`] (the kinematic postures and resistive force theory, or the elastic
/// body's own).
struct Worm<'a> {
    model: &'a Model,
    sim: &'a Simulated,
    run: &'a Run,
    progress: &'a dyn Progress,
}

impl Worm<'_> {
    /// The skeletons at `frames` in the body frame.
    fn skeletons(&self, frames: &[usize]) -> Result<Vec<Skeleton>, RenderError> {
        self.sim
            .skeletons(self.model, frames)
            .map_err(body_err("posture"))
    }
}

fn body_err(what: &'static str) -> impl Fn(BodyError) -> RenderError {
    move |source| RenderError::Body { what, source }
}

/// Renders `sim` (a run of `model`, [`undulate_body::simulate()`]'s) into `dir` (created if missing): `dashboard.png`, `dashboard.svg`,
/// `nullclines.png`, with `opts.video` also `worm.gif` (and `worm.mp4` when `opts.mp4` and an
/// ffmpeg is found), and last `render.json`; every file atomically, with `provenance`.
///
/// The options are checked first ([`RenderOptions::validate`], [`check_frame_step`] against
/// the model's sampling interval). The bytes depend only on the model, the run and the options.
pub fn render_run(
    model: &Model,
    provenance: &Provenance,
    sim: &Simulated,
    opts: &RenderOptions,
    dir: &Path,
    progress: &dyn Progress,
) -> Result<RenderSummary, RenderError> {
    opts.validate()?;
    check_frame_step(opts.frame_step, model.simulation.dt())?;
    // A network without dorsal/ventral pairs has no muscles and no body: refuse it up front.
    Muscles::from_trajectory(&sim.run.trajectory, &sim.run.network, &model.muscles)
        .map_err(body_err("muscles"))?;
    let worm = Worm {
        model,
        sim,
        run: &sim.run,
        progress,
    };
    std::fs::create_dir_all(dir).map_err(|e| {
        RenderError::Input(format!(
            "cannot create output folder {}: {e}",
            dir.display()
        ))
    })?;
    let p = provenance;
    let mut outputs = Vec::new();
    let mut notes = Vec::new();

    let dash = dashboard_of(model, &worm, opts.window, opts.film, &p.model_source)?;
    let (w, h) = dashboard::SIZE;
    write_png(
        &dir.join("dashboard.png"),
        &dashboard::dashboard_rgb(&dash)?,
        w,
        h,
        &png_provenance(p),
    )?;
    write_text(
        &dir.join("dashboard.svg"),
        &svg_with_provenance(dashboard::dashboard_svg(&dash)?, p),
    )?;
    outputs.extend(["dashboard.png".to_string(), "dashboard.svg".to_string()]);

    let plane = phase_plane_of(model)?;
    let (w, h) = nullclines::SIZE;
    write_png(
        &dir.join("nullclines.png"),
        &nullclines::phase_plane_rgb(&plane)?,
        w,
        h,
        &png_provenance(p),
    )?;
    outputs.push("nullclines.png".into());

    let body_width = model.body.width * model.body.length;
    let mut frames = 0;
    let mut mp4_note = "skipped (--no-video)".to_string();
    if opts.video {
        let ffmpeg = if !opts.mp4 {
            None
        } else {
            opts.ffmpeg.clone().or_else(video::find_ffmpeg)
        };
        let (n, mp4) = write_worm_video(model, p, dir, &worm, body_width, opts, ffmpeg.as_deref())?;
        frames = n;
        outputs.push("worm.gif".into());
        if opts.track && opts.track_figure {
            outputs.push("track.png".into());
        }
        mp4_note = if let Some(mp4) = mp4 {
            outputs.push(mp4.to_string());
            mp4.to_string()
        } else if !opts.mp4 {
            "skipped (--no-mp4)".into()
        } else {
            notes.push(
                "ffmpeg is not on PATH, so worm.mp4 was not written (install ffmpeg to get it; worm.gif has the same frames)".to_string(),
            );
            "skipped (ffmpeg not on PATH)".into()
        };
    }
    let record = RenderRecord {
        provenance: p,
        outputs: outputs.clone(),
        video_frames: frames,
        video_frame_step: opts.frame_step,
        fps: opts.fps,
        mp4: mp4_note.clone(),
    };
    let descriptor = "render.json";
    write_json(&dir.join(descriptor), &record)?;
    Ok(RenderSummary {
        outputs,
        descriptor,
        video_frames: frames,
        mp4: mp4_note,
        notes,
    })
}

/// PNG text chunks naming the program, version and model.
pub fn png_provenance(p: &Provenance) -> Vec<(&'static str, String)> {
    vec![
        ("Software", format!("{} {}", p.program, p.version)),
        (
            "Source",
            format!(
                "model {} overrides [{}] fingerprint {}",
                p.model_source,
                p.overrides.join(" "),
                p.model_fingerprint
            ),
        ),
    ]
}

/// Inserts a provenance comment after an SVG's XML declaration (its text through
/// [`undulate_core::foreign::xml_comment`], as XML comments cannot hold `--`).
pub fn svg_with_provenance(svg: String, p: &Provenance) -> String {
    let esc = undulate_core::foreign::xml_comment;
    let comment = format!(
        "<!-- {} {} | model {} | overrides [{}] | fingerprint {} -->\n",
        p.program,
        p.version,
        esc(&p.model_source),
        esc(&p.overrides.join(" ")),
        p.model_fingerprint
    );
    match svg.find("?>") {
        Some(i) if svg.starts_with("<?xml") => format!(
            "{}\n{}{}",
            &svg[..i + 2],
            comment,
            svg[i + 2..].trim_start()
        ),
        _ => format!("{comment}{svg}"),
    }
}

/// The dashboard of the last `window` time units.
fn dashboard_of(
    model: &Model,
    worm: &Worm<'_>,
    window: f64,
    film: usize,
    source: &str,
) -> Result<Dashboard, RenderError> {
    let traj = &worm.run.trajectory;
    let net = &worm.run.network;
    let t_end = traj.t[traj.len() - 1];
    let from = (t_end - window.max(0.0)).max(traj.t[0]);
    let idx = frame_indices(&traj.t, from, t_end, 0.0);
    let (i0, i1) = (idx[0], idx[idx.len() - 1]);
    let mut ventral = Vec::new();
    for k in 0..net.pairs() {
        if let Some(i) = net.find(k, Side::Ventral) {
            ventral.push(traj.v(i)[i0..=i1].to_vec());
        }
    }
    if ventral.is_empty() {
        return Err(RenderError::Input(
            "the network has no ventral neurons to show".into(),
        ));
    }
    // The film strip spans one head period, measured from V0's last two upward zero crossings
    // (no hysteresis, linearly interpolated between samples).
    let t = &traj.t[i0..=i1];
    let crossings = undulate_analysis::wave::upward_zero_crossings(t, &ventral[0]);
    let period = match crossings.as_slice() {
        [.., a, b] => b - a,
        _ => (t_end - from).min(40.0),
    };
    let film = film.max(1);
    let step = period / film as f64;
    let start = (t_end - step * (film - 1) as f64).max(traj.t[0]);
    let frames = frame_indices(&traj.t, start, t_end, step);
    let sk = worm.skeletons(&frames)?;
    let film: Vec<(f64, Skeleton)> = frames.iter().map(|&i| traj.t[i]).zip(sk).collect();
    Ok(Dashboard {
        t: t.to_vec(),
        ventral,
        film,
        body_width: model.body.width * model.body.length,
        title: format!(
            "undulate: {} ({} pairs, kappa = {}, sigma = {})",
            source,
            net.pairs(),
            model.body.kappa,
            model.muscles.sigma
        ),
    })
}

/// The phase-plane figure for the model's body class (or its first class).
pub fn phase_plane_of(model: &Model) -> Result<PhasePlane, RenderError> {
    let class = model
        .neurons
        .get("body")
        .or_else(|| model.neurons.values().next())
        .ok_or_else(|| RenderError::Input("the model has no neuron classes".into()))?;
    let (eps, gamma) = (class.epsilon, class.gamma);
    let cubic = oscillation_boundary(ModelKind::Fhn, eps, gamma);
    let pwl = oscillation_boundary(ModelKind::Keener, eps, gamma);
    let lower = match (cubic, pwl) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => {
            return Err(RenderError::Input(format!(
                "for epsilon = {eps}, gamma = {gamma} no alpha in [0, 2] makes the neuron oscillate"
            )));
        }
    };
    let upper = cubic.unwrap_or(lower).max(pwl.unwrap_or(lower));
    // Oscillatory: 0.1 below the lower boundary; excitable: the body class's alpha when it is
    // excitable for both f, else 0.05 above the upper boundary. Rounded to 2 decimals for legends.
    let alpha_osc = ((lower - 0.1) * 100.0).floor() / 100.0;
    let alpha_exc = if class.alpha > upper {
        class.alpha
    } else {
        ((upper + 0.05) * 100.0).ceil() / 100.0
    };
    // The trajectory: an isolated cubic neuron at the oscillatory alpha, from (v, w) = (-1, -0.2)
    // onto its limit cycle, solved by the project's own integrator.
    let mut one = Model::paper();
    one.simulation = Simulation {
        t_start: 0.0,
        t_end: 120.0,
        samples: 2401,
    };
    one.network.topology = Topology::Custom;
    one.network.neurons = vec![NeuronSpec {
        name: "N".into(),
        class: "body".into(),
        drive: 0.0,
        pair: None,
        side: None,
    }];
    one.network.edges.clear();
    one.neurons.insert(
        "body".into(),
        NeuronParams {
            model: ModelKind::Fhn,
            epsilon: eps,
            gamma,
            alpha: alpha_osc,
            morris_lecar: None,
        },
    );
    one.initial = [("N".to_string(), [-1.0, -0.2])].into_iter().collect();
    one.validate().map_err(|v| {
        RenderError::Input(format!(
            "single-neuron model: {} = {}: {}",
            v.key, v.value, v.reason
        ))
    })?;
    let run = undulate_core::simulate(&one)
        .map_err(|e| RenderError::Input(format!("simulating the single neuron: {e}")))?;
    let k = run
        .trajectory
        .index_of("N")
        .ok_or_else(|| RenderError::Input("neuron N".into()))?;
    let (v, w) = (run.trajectory.v(k), run.trajectory.w(k));
    Ok(PhasePlane {
        epsilon: eps,
        gamma,
        alpha_oscillatory: alpha_osc,
        alpha_excitable: alpha_exc,
        trajectory: v.iter().copied().zip(w.iter().copied()).collect(),
        trajectory_label: format!("trajectory, cubic f, alpha = {alpha_osc}"),
    })
}

/// Writes `worm.gif` (and `worm.mp4` through `ffmpeg`) for frames every `frame_step` over the
/// whole run. Returns the frame count and the MP4's name when one was written.
/// Places the skeletons `sk` (at samples `frames`) in the world on the body's track
/// ([`Simulated::motion`] at every sample of the span: resistive force theory for the kinematic
/// body, the elastic body's own position), and returns the path of the body's centre at every
/// sample.
fn moving_worm(
    worm: &Worm<'_>,
    frames: &[usize],
    sk: &mut [Skeleton],
) -> Result<Vec<[f64; 2]>, RenderError> {
    let all: Vec<usize> = (frames[0]..=frames[frames.len() - 1]).collect();
    if all.len() < 2 {
        return Ok(sk.iter().map(|s| s.points[s.points.len() / 2]).collect());
    }
    let (track, _) = worm
        .sim
        .motion(worm.model, &all)
        .map_err(body_err("locomotion"))?;
    for (s, &i) in sk.iter_mut().zip(frames) {
        s.points = track.place(i - frames[0], &s.points);
    }
    Ok(track.centres)
}

fn write_worm_video(
    model: &Model,
    provenance: &Provenance,
    dir: &Path,
    worm: &Worm<'_>,
    body_width: f64,
    opts: &RenderOptions,
    ffmpeg: Option<&Path>,
) -> Result<(usize, Option<&'static str>), RenderError> {
    let traj = &worm.run.trajectory;
    let frames = frame_indices(&traj.t, traj.t[0], traj.t[traj.len() - 1], opts.frame_step);
    let mut sk = worm.skeletons(&frames)?;
    let (w, h) = opts.size;
    // The view is fitted to the body's own frame, so a moving worm is drawn at the same scale.
    let view = WormView::fit(&sk, body_width, w, h);
    let mut views = vec![view.clone(); sk.len()];
    let mut trails: Vec<Vec<[f64; 2]>> = vec![Vec::new(); sk.len()];
    if opts.track {
        let moving = moving_worm(worm, &frames, &mut sk)?;
        // A view that holds the body in any orientation, at the body's scale.
        let l = 0.6 * model.body.length;
        let base = WormView::fit_points([[-l, -l], [l, l]], body_width, w, h);
        views = video::follow(&base, &sk, body_width);
        for (i, trail) in trails.iter_mut().enumerate() {
            *trail = frames[..=i]
                .iter()
                .map(|&f| moving[f - frames[0]])
                .collect();
        }
    }
    if opts.track && opts.track_figure {
        let moving = trails[trails.len() - 1].clone();
        let last = sk.len() - 1;
        let whole = WormView::fit_points(
            moving
                .iter()
                .copied()
                .chain(sk[last].points.iter().copied()),
            body_width,
            w,
            h,
        );
        let png = video::draw_worm_frame_with_trail(
            &whole,
            &sk[last],
            body_width,
            &format!(
                "track, t = {:.0} .. {:.0}",
                traj.t[frames[0]], traj.t[frames[last]]
            ),
            &moving,
        )?;
        write_png(
            &dir.join("track.png"),
            &png,
            w,
            h,
            &png_provenance(provenance),
        )?;
    }
    let mut mp4 = match ffmpeg {
        Some(f) => Some(Mp4Pipe::start(f, &dir.join("worm.mp4"), w, h, opts.fps)?),
        None => None,
    };
    let n = video::write_video(
        &dir.join("worm.gif"),
        w,
        h,
        opts.fps,
        sk.len(),
        mp4.as_mut(),
        worm.progress,
        |i| {
            video::draw_worm_frame_with_trail(
                &views[i],
                &sk[i],
                body_width,
                &format!("t = {:.0}", traj.t[frames[i]]),
                &trails[i],
            )
        },
    )?;
    let written = match mp4 {
        Some(p) => {
            p.finish()?;
            Some("worm.mp4")
        }
        None => None,
    };
    Ok((n, written))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_are_checked_with_the_flags_named() {
        let bad = |f: fn(&mut RenderOptions)| {
            let mut o = RenderOptions::default();
            f(&mut o);
            o.validate().unwrap_err().to_string()
        };
        assert!(RenderOptions::default().validate().is_ok());
        assert!(bad(|o| o.frame_step = 0.0).starts_with("--frame-step 0:"));
        assert!(bad(|o| o.window = f64::NAN).starts_with("--window NaN:"));
        assert!(bad(|o| o.fps = 0).starts_with("--fps 0:"));
        assert!(bad(|o| o.size = (641, 400)).starts_with("641x400: sizes must be even"));
        assert_eq!(parse_size("640X400").unwrap(), (640, 400));
        for bad in ["640", "640xwide", "x400"] {
            let e = parse_size(bad).unwrap_err();
            assert!(
                matches!(&e, RenderError::NotASize { given } if given == bad),
                "{e:?}"
            );
            assert_eq!(e.to_string(), format!("expected WIDTHxHEIGHT, got {bad:?}"));
        }
        let e = parse_size("641x400").unwrap_err();
        assert!(
            matches!(
                e,
                RenderError::FrameSize {
                    width: 641,
                    height: 400
                }
            ),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "641x400: sizes must be even and between 16 and 4096"
        );
        assert!(
            check_frame_step(0.1, 0.5)
                .unwrap_err()
                .to_string()
                .contains("below the model's sampling interval 0.5")
        );
    }

    #[test]
    fn svg_provenance_follows_the_declaration() {
        let p = Provenance::new(&Model::paper(), "a--b.toml", &[]);
        let s = svg_with_provenance("<?xml version=\"1.0\"?>\n<svg/>".into(), &p);
        assert!(s.starts_with("<?xml version=\"1.0\"?>\n<!-- undulate "));
        assert!(s.contains("model a- -b.toml"));
        assert!(s.ends_with("-->\n<svg/>"));
    }

    #[test]
    fn a_short_run_renders_every_file_without_video() {
        let mut model = Model::paper();
        model.simulation.t_end = 200.0;
        model.simulation.samples = 401;
        let run = undulate_body::simulate(&model).unwrap();
        let p = Provenance::new(&model, "<default model>", &[]);
        let dir = tempfile::tempdir().unwrap();
        let opts = RenderOptions {
            video: false,
            ..RenderOptions::default()
        };
        let s = render_run(
            &model,
            &p,
            &run,
            &opts,
            dir.path(),
            &undulate_core::progress::Silent,
        )
        .unwrap();
        assert_eq!(
            s.files(),
            [
                "dashboard.png",
                "dashboard.svg",
                "nullclines.png",
                "render.json"
            ]
        );
        assert_eq!(s.mp4, "skipped (--no-video)");
        for f in s.files() {
            assert!(dir.path().join(f).metadata().unwrap().len() > 100, "{f}");
        }
    }
}
