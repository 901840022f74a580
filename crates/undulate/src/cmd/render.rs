//! `undulate render`: the dashboard (PNG + SVG), the phase-plane figure and the moving worm (GIF,
//! and MP4 when ffmpeg is on PATH).

use super::common::{Loaded, ModelArgs, ensure_dir};
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use undulate_body::muscles::Muscles;
use undulate_body::posture::{Body, Skeleton, frame_indices, skeletons};
use undulate_core::model::{NeuronSpec, Simulation, Topology};
use undulate_core::network::Side;
use undulate_core::neuron::{ModelKind, NeuronParams};
use undulate_core::output::{Provenance, write_json};
use undulate_core::{Model, Run};
use undulate_render::dashboard::{self, Dashboard};
use undulate_render::nullclines::{self, PhasePlane, oscillation_boundary};
use undulate_render::video::{self, Mp4Pipe, WormView};

/// Arguments of `render`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Output folder (created if missing).
    #[arg(long, short, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Time span of the dashboard's traces and kymograph: the last WINDOW time units of the run.
    #[arg(long, value_name = "T", default_value_t = 200.0)]
    pub window: f64,
    /// Postures in the dashboard's film strip (spread over one head period).
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub film: usize,
    /// Model time between video frames.
    #[arg(long, value_name = "DT", default_value_t = 2.0)]
    pub frame_step: f64,
    /// Video frames per second.
    #[arg(long, default_value_t = 25)]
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
}

/// Parses `WIDTHxHEIGHT`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, got {s:?}"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("expected WIDTHxHEIGHT, got {s:?}"))
    };
    let (w, h) = (p(w)?, p(h)?);
    if !(16..=4096).contains(&w) || !(16..=4096).contains(&h) || w % 2 == 1 || h % 2 == 1 {
        return Err(format!(
            "{w}x{h}: sizes must be even and between 16 and 4096"
        ));
    }
    Ok((w, h))
}

/// A simulated worm: the run, its muscle drive and body.
pub(crate) struct Worm {
    pub run: Run,
    pub muscles: Muscles,
    pub body: Body,
}

/// Simulates the model and drives the body with it.
pub(crate) fn simulate_worm(loaded: &Loaded) -> Result<Worm> {
    let model = &loaded.model;
    let run = undulate_core::simulate(model)
        .with_context(|| format!("simulating {}", loaded.provenance.model_source))?;
    let muscles = Muscles::from_trajectory(&run.trajectory, &run.network, &model.muscles)
        .context("muscles")?;
    let body = Body::new(&model.body, muscles.pairs()).context("body")?;
    Ok(Worm { run, muscles, body })
}

/// PNG text chunks naming the program, version and model.
pub(crate) fn png_provenance(p: &Provenance) -> Vec<(&'static str, String)> {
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

/// Inserts a provenance comment after an SVG's XML declaration.
fn svg_with_provenance(svg: String, p: &Provenance) -> String {
    let esc = |s: &str| s.replace("--", "- -");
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

/// Upward zero crossings of a series (linear interpolation).
fn upward_crossings(t: &[f64], v: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for i in 1..v.len() {
        if v[i - 1] < 0.0 && v[i] >= 0.0 {
            let f = -v[i - 1] / (v[i] - v[i - 1]);
            out.push(t[i - 1] + f * (t[i] - t[i - 1]));
        }
    }
    out
}

/// The dashboard of the last `window` time units.
pub(crate) fn dashboard_of(
    model: &Model,
    worm: &Worm,
    window: f64,
    film: usize,
    source: &str,
) -> Result<Dashboard> {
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
    anyhow::ensure!(
        !ventral.is_empty(),
        "the network has no ventral neurons to show"
    );
    // The film strip spans one head period, measured from V0's last two upward zero crossings.
    let t = &traj.t[i0..=i1];
    let crossings = upward_crossings(t, &ventral[0]);
    let period = match crossings.as_slice() {
        [.., a, b] => b - a,
        _ => (t_end - from).min(40.0),
    };
    let film = film.max(1);
    let step = period / film as f64;
    let start = (t_end - step * (film - 1) as f64).max(traj.t[0]);
    let frames = frame_indices(&traj.t, start, t_end, step);
    let sk = skeletons(&worm.muscles, &worm.body, &frames)?;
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

/// The phase-plane figure for the model's body class.
pub(crate) fn phase_plane_of(model: &Model) -> Result<PhasePlane> {
    let class = model
        .neurons
        .get("body")
        .or_else(|| model.neurons.values().next())
        .context("the model has no neuron classes")?;
    let (eps, gamma) = (class.epsilon, class.gamma);
    let cubic = oscillation_boundary(ModelKind::Fhn, eps, gamma);
    let pwl = oscillation_boundary(ModelKind::Keener, eps, gamma);
    let lower = match (cubic, pwl) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => anyhow::bail!(
            "for epsilon = {eps}, gamma = {gamma} no alpha in [0, 2] makes the neuron oscillate"
        ),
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
        },
    );
    one.initial = [("N".to_string(), [-1.0, -0.2])].into_iter().collect();
    one.validate().map_err(|v| {
        anyhow::anyhow!("single-neuron model: {} = {}: {}", v.key, v.value, v.reason)
    })?;
    let run = undulate_core::simulate(&one).context("simulating the single neuron")?;
    let k = run.trajectory.index_of("N").context("neuron N")?;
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

/// Writes `worm.gif` (and `worm.mp4` through `mp4`) for frames every `step` over the whole run.
/// Returns the frame count.
fn write_worm_video(
    dir: &Path,
    worm: &Worm,
    body_width: f64,
    args: &Args,
    ffmpeg: Option<&Path>,
) -> Result<(usize, String)> {
    let traj = &worm.run.trajectory;
    let frames = frame_indices(&traj.t, traj.t[0], traj.t[traj.len() - 1], args.frame_step);
    let sk = skeletons(&worm.muscles, &worm.body, &frames)?;
    let (w, h) = args.size;
    let view = WormView::fit(&sk, body_width, w, h);
    let mut mp4 = match ffmpeg {
        Some(f) => Some(Mp4Pipe::start(f, &dir.join("worm.mp4"), w, h, args.fps)?),
        None => None,
    };
    let n = video::write_video(
        &dir.join("worm.gif"),
        w,
        h,
        args.fps,
        sk.len(),
        mp4.as_mut(),
        "worm",
        |i| {
            video::draw_worm_frame(
                &view,
                &sk[i],
                body_width,
                &format!("t = {:.0}", traj.t[frames[i]]),
            )
        },
    )?;
    let note = match mp4 {
        Some(p) => {
            p.finish()?;
            "worm.mp4".to_string()
        }
        None => String::new(),
    };
    Ok((n, note))
}

/// Runs `render`.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(
        args.frame_step > 0.0 && args.frame_step.is_finite(),
        "--frame-step {}: must be a positive number of time units",
        args.frame_step
    );
    anyhow::ensure!(
        args.window > 0.0 && args.window.is_finite(),
        "--window {}: must be a positive number of time units",
        args.window
    );
    anyhow::ensure!(
        (1..=120).contains(&args.fps),
        "--fps {}: must be between 1 and 120",
        args.fps
    );
    let loaded = args.model.load()?;
    super::common::check_frame_step(args.frame_step, loaded.model.simulation.dt())?;
    let model = &loaded.model;
    let p = &loaded.provenance;
    let worm = simulate_worm(&loaded)?;
    ensure_dir(&args.out)?;
    let mut outputs = Vec::new();

    let dash = dashboard_of(model, &worm, args.window, args.film, &p.model_source)?;
    let (w, h) = dashboard::SIZE;
    undulate_render::write_png(
        &args.out.join("dashboard.png"),
        &dashboard::dashboard_rgb(&dash)?,
        w,
        h,
        &png_provenance(p),
    )?;
    undulate_render::write_text(
        &args.out.join("dashboard.svg"),
        &svg_with_provenance(dashboard::dashboard_svg(&dash)?, p),
    )?;
    outputs.extend(["dashboard.png".to_string(), "dashboard.svg".to_string()]);

    let plane = phase_plane_of(model)?;
    let (w, h) = nullclines::SIZE;
    undulate_render::write_png(
        &args.out.join("nullclines.png"),
        &nullclines::phase_plane_rgb(&plane)?,
        w,
        h,
        &png_provenance(p),
    )?;
    outputs.push("nullclines.png".into());

    let body_width = model.body.width * model.body.length;
    let mut frames = 0;
    let mut mp4_note = "skipped (--no-video)".to_string();
    if !args.no_video {
        let ffmpeg = if args.no_mp4 {
            None
        } else {
            video::find_ffmpeg()
        };
        let (n, mp4) = write_worm_video(&args.out, &worm, body_width, &args, ffmpeg.as_deref())?;
        frames = n;
        outputs.push("worm.gif".into());
        mp4_note = if !mp4.is_empty() {
            outputs.push(mp4.clone());
            mp4
        } else if args.no_mp4 {
            "skipped (--no-mp4)".into()
        } else {
            eprintln!(
                "note: ffmpeg is not on PATH, so worm.mp4 was not written (install ffmpeg to get it; worm.gif has the same frames)"
            );
            "skipped (ffmpeg not on PATH)".into()
        };
    }
    let record = RenderRecord {
        provenance: p,
        outputs: outputs.clone(),
        video_frames: frames,
        video_frame_step: args.frame_step,
        fps: args.fps,
        mp4: mp4_note,
    };
    write_json(&args.out.join("render.json"), &record)?;
    eprintln!("rendered {} -> {}", outputs.join(", "), args.out.display());
    Ok(())
}
