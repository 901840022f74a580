//! The phase plane of one neuron (the paper's Fig. 2B): the v-nullcline `w = f(v)` for the cubic
//! and the piecewise-linear (Keener) `f` overlaid, the w-nullcline `w = (v + alpha) / gamma` for
//! an oscillatory and an excitable `alpha`, their equilibria (filled: stable, open: unstable), and
//! a trajectory.

use crate::{RenderError, draw_err, font};
use plotters::coord::Shift;
use plotters::prelude::*;
use undulate_core::neuron::{Cubic, FhnForm, ModelKind, NeuronParams, PiecewiseLinear};

/// What the phase-plane figure shows.
#[derive(Debug, Clone)]
pub struct PhasePlane {
    /// Time-scale ratio of the neurons.
    pub epsilon: f64,
    /// Self-inhibition of the gate.
    pub gamma: f64,
    /// An alpha at which the isolated cubic neuron oscillates.
    pub alpha_oscillatory: f64,
    /// An alpha at which it is excitable (stable rest).
    pub alpha_excitable: f64,
    /// A trajectory `(v, w)` to draw, with its legend label.
    pub trajectory: Vec<(f64, f64)>,
    /// Legend label of the trajectory.
    pub trajectory_label: String,
}

/// Pixel size of the figure.
pub const SIZE: (u32, u32) = (1400, 820);

const OSC: RGBColor = RGBColor(0, 140, 70);
const EXC: RGBColor = RGBColor(220, 110, 0);
const TRAJ: RGBColor = RGBColor(40, 80, 200);

/// One legend entry: how its sample is drawn.
enum Key {
    Line(RGBColor, u32),
    Dashed(RGBColor, u32),
    Dot(bool),
}

/// Points of `w(v)` inside the window, split into runs so that nothing is drawn along the
/// window's edge where the curve leaves it.
fn clipped_runs(vs: &[f64], w: impl Fn(f64) -> f64, lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for &v in vs {
        let y = w(v);
        if y >= lo && y <= hi {
            runs.last_mut().expect("never empty").push((v, y));
        } else if !runs.last().expect("never empty").is_empty() {
            runs.push(Vec::new());
        }
    }
    runs.retain(|r| r.len() > 1);
    runs
}

/// Draws the figure: the phase plane, and its legend beside it.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &PhasePlane,
) -> Result<(), RenderError> {
    font::ensure();
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("nullclines");
    root.fill(&WHITE).map_err(&e)?;
    let root = root
        .titled(
            &format!(
                "FitzHugh-Nagumo phase plane (epsilon = {}, gamma = {})",
                p.epsilon, p.gamma
            ),
            (font::FAMILY, 26),
        )
        .map_err(&e)?;
    let (plot, legend) = root.split_horizontally(root.dim_in_pixel().0 - 400);
    let keys = phase_plane_panel(&plot, p)?;
    legend_panel(&legend, &keys)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// The phase-plane chart's coordinates.
type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The neuron of the figure with nonlinearity `model` and this `alpha`.
fn neuron(p: &PhasePlane, model: ModelKind, alpha: f64) -> NeuronParams {
    NeuronParams {
        model,
        epsilon: p.epsilon,
        gamma: p.gamma,
        alpha,
        morris_lecar: None,
    }
}

/// The phase plane: both v-nullclines, both w-nullclines, the trajectory and the equilibria.
/// Returns the legend entries, in drawing order.
fn phase_plane_panel<DB: DrawingBackend>(
    plot: &DrawingArea<DB, Shift>,
    p: &PhasePlane,
) -> Result<Vec<(Key, String)>, RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("nullclines");
    let (v0, v1, w0, w1) = (-2.6, 2.6, -1.2, 1.8);
    let mut chart = ChartBuilder::on(plot)
        .margin(16)
        .x_label_area_size(56)
        .y_label_area_size(70)
        .build_cartesian_2d(v0..v1, w0..w1)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc("membrane potential v")
        .y_desc("slow gate w")
        .axis_desc_style((font::FAMILY, 20))
        .label_style((font::FAMILY, 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(&e)?;
    let vs: Vec<f64> = (0..=1040)
        .map(|i| v0 + (v1 - v0) * i as f64 / 1040.0)
        .collect();
    let mut keys: Vec<(Key, String)> = Vec::new();
    draw_nullclines(&mut chart, p, &vs, (w0, w1), &mut keys)?;
    draw_trajectory(&mut chart, p, &mut keys)?;
    draw_equilibria(&mut chart, p, &mut keys)?;
    Ok(keys)
}

/// The v-nullclines of both `f` (solid: cubic, dashed: piecewise-linear) and the w-nullclines of
/// both alphas, each clipped to `w` in `ws`.
fn draw_nullclines<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    p: &PhasePlane,
    vs: &[f64],
    (w0, w1): (f64, f64),
    keys: &mut Vec<(Key, String)>,
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("nullclines");
    // v-nullclines
    for run in clipped_runs(vs, |v| Cubic.f(v), w0, w1) {
        chart
            .draw_series(LineSeries::new(run, BLACK.stroke_width(3)))
            .map_err(&e)?;
    }
    keys.push((
        Key::Line(BLACK, 3),
        "v-nullcline, cubic f(v) = v - v\u{b3}/3".into(),
    ));
    for run in clipped_runs(vs, |v| PiecewiseLinear.f(v), w0, w1) {
        chart
            .draw_series(DashedLineSeries::new(run, 10, 6, BLACK.stroke_width(2)))
            .map_err(&e)?;
    }
    keys.push((
        Key::Dashed(BLACK, 2),
        "v-nullcline, piecewise-linear f (Keener)".into(),
    ));
    // w-nullclines
    for (alpha, color, what) in [
        (p.alpha_oscillatory, OSC, "oscillatory"),
        (p.alpha_excitable, EXC, "excitable"),
    ] {
        for run in clipped_runs(vs, |v| (v + alpha) / p.gamma, w0, w1) {
            chart
                .draw_series(LineSeries::new(run, color.stroke_width(3)))
                .map_err(&e)?;
        }
        keys.push((
            Key::Line(color, 3),
            format!("w-nullcline, alpha = {alpha} ({what})"),
        ));
    }
    Ok(())
}

/// The trajectory (if any), a triangle at its start.
fn draw_trajectory<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    p: &PhasePlane,
    keys: &mut Vec<(Key, String)>,
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("nullclines");
    if !p.trajectory.is_empty() {
        chart
            .draw_series(LineSeries::new(
                p.trajectory.iter().copied(),
                TRAJ.stroke_width(2),
            ))
            .map_err(&e)?;
        if let Some(&start) = p.trajectory.first() {
            chart
                .draw_series(std::iter::once(TriangleMarker::new(
                    start,
                    8,
                    TRAJ.filled(),
                )))
                .map_err(&e)?;
        }
        keys.push((Key::Line(TRAJ, 2), p.trajectory_label.clone()));
    }
    Ok(())
}

/// The equilibria of every (f, alpha) combination: filled where stable, open where unstable.
fn draw_equilibria<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    p: &PhasePlane,
    keys: &mut Vec<(Key, String)>,
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("nullclines");
    let (mut any_stable, mut any_unstable) = (false, false);
    for model in [ModelKind::Fhn, ModelKind::Keener] {
        for (alpha, color) in [(p.alpha_oscillatory, OSC), (p.alpha_excitable, EXC)] {
            for eq in neuron(p, model, alpha).equilibria(0.0) {
                let style = if eq.is_stable() {
                    any_stable = true;
                    color.filled()
                } else {
                    any_unstable = true;
                    color.stroke_width(3)
                };
                chart
                    .draw_series(std::iter::once(Circle::new((eq.v, eq.w), 7, style)))
                    .map_err(&e)?;
            }
        }
    }
    if any_stable {
        keys.push((Key::Dot(true), "equilibrium, stable".into()));
    }
    if any_unstable {
        keys.push((Key::Dot(false), "equilibrium, unstable".into()));
    }
    Ok(())
}

/// The legend panel beside the plot: `keys` and a note on the markers.
fn legend_panel<DB: DrawingBackend>(
    legend: &DrawingArea<DB, Shift>,
    keys: &[(Key, String)],
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("nullclines");
    let text = (font::FAMILY, 16).into_font().color(&BLACK);
    legend
        .draw(&Text::new(
            "Legend",
            (10, 24),
            (font::FAMILY, 19).into_font().color(&BLACK),
        ))
        .map_err(&e)?;
    for (k, (key, label)) in keys.iter().enumerate() {
        let y = 64 + 34 * k as i32;
        match key {
            Key::Line(c, w) => legend
                .draw(&PathElement::new(
                    vec![(10, y), (48, y)],
                    c.stroke_width(*w),
                ))
                .map_err(&e)?,
            Key::Dashed(c, w) => {
                for x in [10, 26, 42] {
                    legend
                        .draw(&PathElement::new(
                            vec![(x, y), (x + 9, y)],
                            c.stroke_width(*w),
                        ))
                        .map_err(&e)?;
                }
            }
            Key::Dot(filled) => {
                let style = if *filled {
                    BLACK.filled()
                } else {
                    BLACK.stroke_width(3)
                };
                legend.draw(&Circle::new((29, y), 7, style)).map_err(&e)?
            }
        }
        legend
            .draw(&Text::new(label.clone(), (58, y - 9), text.clone()))
            .map_err(&e)?;
    }
    let note = [
        "Filled/open circles: equilibria of",
        "each f with each alpha, coloured",
        "by alpha. The triangle marks the",
        "trajectory's start.",
    ];
    for (k, line) in note.iter().enumerate() {
        let y = 80 + 34 * keys.len() as i32 + 22 * k as i32;
        legend
            .draw(&Text::new(
                line.to_string(),
                (10, y),
                (font::FAMILY, 15).into_font().color(&RGBColor(80, 80, 80)),
            ))
            .map_err(&e)?;
    }
    Ok(())
}

/// The figure as raw RGB ([`SIZE`], top row first).
pub fn phase_plane_rgb(p: &PhasePlane) -> Result<Vec<u8>, RenderError> {
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root, p)?;
    }
    Ok(buf)
}

/// The figure as PNG bytes.
pub fn phase_plane_png(p: &PhasePlane) -> Result<Vec<u8>, RenderError> {
    crate::encode_png(&phase_plane_rgb(p)?, SIZE.0, SIZE.1)
}

/// The figure as SVG.
pub fn phase_plane_svg(p: &PhasePlane) -> Result<String, RenderError> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
        draw(&root, p)?;
    }
    Ok(s)
}

/// The largest alpha (to 1e-10) at which the isolated neuron's rest is unstable, for `model`:
/// the oscillatory/excitable boundary (the Hopf point for the cubic; the knee crossing
/// `1 - 2 gamma / 3` for the piecewise-linear f). Found by bisection on the computed stability.
pub fn oscillation_boundary(model: ModelKind, epsilon: f64, gamma: f64) -> Option<f64> {
    let unstable = |alpha: f64| {
        let p = NeuronParams {
            model,
            epsilon,
            gamma,
            alpha,
            morris_lecar: None,
        };
        p.equilibria(0.0).iter().any(|e| !e.is_stable())
    };
    let (mut lo, mut hi) = (0.0, 2.0);
    if !unstable(lo) || unstable(hi) {
        return None;
    }
    while hi - lo > 1e-10 {
        let mid = 0.5 * (lo + hi);
        if unstable(mid) { lo = mid } else { hi = mid }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundaries_match_theory() {
        // cubic: trace zero at v* = -sqrt(1 - eps gamma); alpha_H = -v* + gamma f(v*)... checked
        // against the reference README's 0.434975
        let h = oscillation_boundary(ModelKind::Fhn, 0.08, 0.8).unwrap();
        assert!((h - 0.434975).abs() < 1e-6, "{h}");
        let k = oscillation_boundary(ModelKind::Keener, 0.08, 0.8).unwrap();
        assert!((k - (1.0 - 2.0 * 0.8 / 3.0)).abs() < 1e-6, "{k}");
    }
}
