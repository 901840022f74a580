//! The data the page draws, taken from a run by the library: the worm's outline at each frame
//! ([`undulate_body::skeletons_of_run`] and [`undulate_body::posture::Skeleton::outline`], the
//! body `undulate render` draws) and the ventral membrane potentials at the same times (the
//! dashboard's traces and kymograph). Numbers go as `f32`: they are pixels to be, and half the
//! bytes of `f64`.

use serde::{Deserialize, Serialize};
use undulate_body::posture::frame_indices;
use undulate_core::network::Side;

/// What to draw of a run: the last `window` time units, a frame every `frame_step`, and the
/// model time of the Lyapunov measurement of the metrics (`analyze --lyapunov-time`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct View {
    /// Model time between frames.
    pub frame_step: f64,
    /// Model time drawn, ending at the run's end.
    pub window: f64,
    /// Model time over which the largest Lyapunov exponent is measured (0 skips it).
    pub lyapunov_time: f64,
}

impl Default for View {
    fn default() -> Self {
        View {
            frame_step: 0.5,
            window: 200.0,
            lyapunov_time: undulate_analysis::report::ReportOptions::default().lyapunov_time,
        }
    }
}

/// The ventral membrane potentials, head first, at the frame times.
#[derive(Debug, Clone, Serialize)]
pub struct Ventral {
    /// Neuron names (`V0`, `V1`, ...).
    pub names: Vec<String>,
    /// `v` of each, at [`Drawing::t`].
    pub v: Vec<Vec<f32>>,
}

/// The frames of the worm and the traces beside them.
#[derive(Debug, Clone, Serialize)]
pub struct Drawing {
    /// Frame times.
    pub t: Vec<f32>,
    /// Each frame's body outline as a closed polygon, `[x0, y0, x1, y1, ...]` (body lengths).
    pub outlines: Vec<Vec<f32>>,
    /// Each frame's head (the third midline point, just inside the rounded tip, as the GIF marks
    /// it).
    pub heads: Vec<[f32; 2]>,
    /// `[x_min, x_max, y_min, y_max]` over every outline: one view for the whole animation.
    pub bounds: [f32; 4],
    /// Widest body width (body lengths).
    pub body_width: f64,
    /// The ventral traces.
    pub ventral: Ventral,
    /// Whether the outlines are in the world frame (the elastic body crawling across the
    /// canvas) rather than the body's own frame (head at the origin).
    pub world: bool,
    /// The body's centre at each frame in the world frame (`[x, y]`, body lengths): the track it
    /// leaves; empty for the body's own frame.
    pub track: Vec<[f32; 2]>,
}

/// A coordinate for the page: body lengths to 1e-4 (a tenth of a pixel on a 1000-pixel worm),
/// which keeps the numbers short.
fn px(x: f64) -> f32 {
    ((x * 1e4).round() * 1e-4) as f32
}

/// The frame indices of `view` in a run with sample times `t`.
pub fn frames_of(t: &[f64], view: &View) -> Vec<usize> {
    if t.is_empty() {
        return Vec::new();
    }
    let end = t[t.len() - 1];
    frame_indices(t, (end - view.window).max(t[0]), end, view.frame_step)
}

/// Widest body width of `model`, as `undulate render` draws it.
pub fn body_width(model: &undulate_core::Model) -> f64 {
    model.body.width * model.body.length
}

/// The skeletons the page and its GIF draw at `frames`, and the track of the body's centre
/// (empty where the body is drawn in its own frame): the kinematic body with its head at the
/// origin, the elastic body where it crawled.
pub fn skeletons_as_drawn(
    model: &undulate_core::Model,
    sim: &undulate_body::Simulated,
    frames: &[usize],
) -> Result<(Vec<undulate_body::posture::Skeleton>, Vec<[f64; 2]>), undulate_body::BodyError> {
    if sim.body.is_none() {
        let sk = sim.skeletons(model, frames)?;
        return Ok((sk, Vec::new()));
    }
    let (track, sk) = sim.motion(model, frames)?;
    let placed = sk
        .into_iter()
        .enumerate()
        .map(|(f, s)| undulate_body::posture::Skeleton {
            points: track.place(f, &s.points),
            length: s.length,
        })
        .collect();
    Ok((placed, track.centres))
}

/// What the page draws of a run: the kinematic body in its own frame (head at the origin), the
/// elastic body where it crawled, with its track ([`undulate_body::Simulated::motion`]).
pub fn drawing(
    model: &undulate_core::Model,
    sim: &undulate_body::Simulated,
    view: &View,
) -> Result<Drawing, undulate_body::BodyError> {
    let run = &sim.run;
    let traj = &run.trajectory;
    let frames = frames_of(&traj.t, view);
    let world = sim.body.is_some();
    let (sk, track) = skeletons_as_drawn(model, sim, &frames)?;
    let track = track.iter().map(|c| [px(c[0]), px(c[1])]).collect();
    let width = body_width(model);
    let mut bounds = [
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
    ];
    let mut outlines = Vec::with_capacity(sk.len());
    let mut heads = Vec::with_capacity(sk.len());
    for s in &sk {
        let o = s.outline(width);
        let mut flat = Vec::with_capacity(2 * o.len());
        for p in &o {
            let (x, y) = (px(p[0]), px(p[1]));
            bounds = [
                bounds[0].min(x),
                bounds[1].max(x),
                bounds[2].min(y),
                bounds[3].max(y),
            ];
            flat.push(x);
            flat.push(y);
        }
        outlines.push(flat);
        let h = s.points.get(2).copied().unwrap_or(s.head());
        heads.push([px(h[0]), px(h[1])]);
    }
    let net = &run.network;
    let mut ventral = Ventral {
        names: Vec::new(),
        v: Vec::new(),
    };
    for k in 0..net.pairs() {
        if let Some(i) = net.find(k, Side::Ventral) {
            ventral.names.push(net.neurons[i].name.clone());
            let v = traj.v(i);
            ventral
                .v
                .push(frames.iter().map(|&j| v[j] as f32).collect());
        }
    }
    Ok(Drawing {
        t: frames.iter().map(|&j| traj.t[j] as f32).collect(),
        outlines,
        heads,
        bounds,
        body_width: width,
        ventral,
        world,
        track,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_cover_the_window_and_the_traces_match() {
        let mut model = undulate_core::Model::paper();
        model.simulation.t_end = 300.0;
        model.simulation.samples = 3001;
        let run = undulate_body::simulate(&model).unwrap();
        let view = View {
            frame_step: 0.5,
            window: 100.0,
            lyapunov_time: 0.0,
        };
        let d = drawing(&model, &run, &view).unwrap();
        assert_eq!(d.t.len(), 201);
        assert_eq!(d.t[0], 200.0);
        assert_eq!(*d.t.last().unwrap(), 300.0);
        assert_eq!(d.outlines.len(), 201);
        assert_eq!(
            d.outlines[0].len(),
            2 * 2 * undulate_body::posture::SKELETON_POINTS
        );
        assert_eq!(d.ventral.names.len(), 12);
        assert_eq!(d.ventral.names[0], "V0");
        assert!(d.ventral.v.iter().all(|v| v.len() == 201));
        assert!(d.bounds[0] < d.bounds[1] && d.bounds[2] < d.bounds[3]);
    }
}
