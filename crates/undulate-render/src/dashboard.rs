//! The dashboard (the paper's Fig. 5): (a) the ventral membrane potentials numbered head to tail,
//! as stacked traces and as a kymograph, showing the travelling wave; (b) successive postures of
//! the worm as a film strip.

use crate::video::{WormView, draw_bodies};
use crate::{RenderError, colors, draw_err, font};
use plotters::coord::Shift;
use plotters::prelude::*;
use undulate_body::posture::Skeleton;

/// What the dashboard shows.
#[derive(Debug, Clone)]
pub struct Dashboard {
    /// Sample times of the traces (the window to show).
    pub t: Vec<f64>,
    /// Ventral membrane potentials `v_Vk` on `t`, head (k = 0) first.
    pub ventral: Vec<Vec<f64>>,
    /// Film-strip frames: time and skeleton, in order.
    pub film: Vec<(f64, Skeleton)>,
    /// Widest body width (body-length units).
    pub body_width: f64,
    /// Title line (model and run).
    pub title: String,
}

/// Pixel size of the dashboard.
pub const SIZE: (u32, u32) = (1600, 1100);

/// The stacked-trace spacing: neighbours are offset by this many units of v.
const TRACE_OFFSET: f64 = 3.0;

/// Draws the dashboard: the title, panels (a) and (a') side by side above, (b) below.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    d: &Dashboard,
) -> Result<(), RenderError> {
    font::ensure();
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("dashboard");
    root.fill(&WHITE).map_err(&e)?;
    if d.t.len() < 2 || d.ventral.is_empty() {
        return Err(RenderError::Input(
            "the dashboard needs at least two samples and one ventral neuron".into(),
        ));
    }
    let root = root.titled(&d.title, (font::FAMILY, 26)).map_err(&e)?;
    let (h_total, _) = (root.dim_in_pixel().1, ());
    let (top, bottom) = root.split_vertically((h_total as f64 * 0.66) as u32);
    let (left, right) = top.split_horizontally((top.dim_in_pixel().0 as f64 * 0.5) as u32);
    traces_panel(&left, d)?;
    kymograph_panel(&right, d)?;
    film_strip_panel(&bottom, d)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// Panel (a): the ventral potentials as stacked traces, head at the top.
fn traces_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    d: &Dashboard,
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("dashboard");
    let (t0, t1) = (d.t[0], d.t[d.t.len() - 1]);
    let n = d.ventral.len();
    // y in units of neurons: trace k sits at height n-1-k, its v scaled by 1/TRACE_OFFSET
    let mut chart = ChartBuilder::on(area)
        .caption(
            "(a) ventral membrane potentials, head (V0) to tail",
            (font::FAMILY, 22),
        )
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(60)
        .build_cartesian_2d(t0..t1, -0.85..(n as f64 - 1.0) + 0.85)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .x_desc("time (model units)")
        .y_desc(format!(
            "v of each neuron (1 row = {TRACE_OFFSET} units of v)"
        ))
        .axis_desc_style((font::FAMILY, 18))
        .label_style((font::FAMILY, 15))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_labels(n + 1)
        .y_label_formatter(&|y| {
            let j = y.round();
            if (y - j).abs() < 1e-6 && j >= 0.0 && (j as usize) < n {
                format!("V{}", n - 1 - j as usize)
            } else {
                String::new()
            }
        })
        .draw()
        .map_err(&e)?;
    for (k, v) in d.ventral.iter().enumerate() {
        let off = (n - 1 - k) as f64;
        let c = Palette99::pick(k).to_rgba();
        // zero line of each trace, faint
        chart
            .draw_series(LineSeries::new(
                [(t0, off), (t1, off)],
                RGBColor(210, 210, 210).stroke_width(1),
            ))
            .map_err(&e)?;
        chart
            .draw_series(LineSeries::new(
                d.t.iter()
                    .zip(v)
                    .map(|(&t, &x)| (t, off + x / TRACE_OFFSET)),
                c.stroke_width(2),
            ))
            .map_err(&e)?;
    }
    Ok(())
}

/// Panel (a'): the kymograph (time across, neuron down, colour = v) with its colour bar.
fn kymograph_panel<DB: DrawingBackend>(
    right: &DrawingArea<DB, Shift>,
    d: &Dashboard,
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("dashboard");
    let (t0, t1) = (d.t[0], d.t[d.t.len() - 1]);
    let n = d.ventral.len();
    let (plot, bar) = right.split_horizontally(right.dim_in_pixel().0 - 110);
    let mut chart = ChartBuilder::on(&plot)
        .caption(
            "(a) the travelling wave as a kymograph of v",
            (font::FAMILY, 22),
        )
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(60)
        .build_cartesian_2d(t0..t1, (n as f64 - 0.5)..-0.5)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("time (model units)")
        .y_desc("ventral neuron (head at top)")
        .axis_desc_style((font::FAMILY, 18))
        .label_style((font::FAMILY, 15))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_labels(n + 1)
        .y_label_formatter(&|y| {
            let k = y.round();
            if (y - k).abs() < 1e-6 && k >= 0.0 {
                format!("V{k}")
            } else {
                String::new()
            }
        })
        .draw()
        .map_err(&e)?;
    // one column per ~2 pixels
    let cols = (plot.dim_in_pixel().0 as usize / 2).clamp(1, d.t.len() - 1);
    let (vmin, vmax) = (-2.2, 2.2);
    let mut rects = Vec::with_capacity(cols * n);
    for c in 0..cols {
        let a = t0 + (t1 - t0) * c as f64 / cols as f64;
        let b = t0 + (t1 - t0) * (c + 1) as f64 / cols as f64;
        let i = (((0.5 * (a + b) - t0) / (t1 - t0)) * (d.t.len() - 1) as f64).round() as usize;
        for (k, v) in d.ventral.iter().enumerate() {
            let x = (v[i.min(v.len() - 1)] - vmin) / (vmax - vmin);
            rects.push(Rectangle::new(
                [(a, k as f64 - 0.5), (b, k as f64 + 0.5)],
                colors::diverging(x).filled(),
            ));
        }
    }
    chart.draw_series(rects).map_err(&e)?;
    colour_bar(&bar, vmin, vmax)
}

/// The kymograph's colour bar, from `vmin` to `vmax`.
fn colour_bar<DB: DrawingBackend>(
    bar: &DrawingArea<DB, Shift>,
    vmin: f64,
    vmax: f64,
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("dashboard");
    let mut cb = ChartBuilder::on(bar)
        .margin_top(52)
        .margin_bottom(60)
        .margin_right(50)
        .y_label_area_size(0)
        .right_y_label_area_size(40)
        .build_cartesian_2d(0.0..1.0, vmin..vmax)
        .map_err(&e)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc("v")
        .axis_desc_style((font::FAMILY, 16))
        .label_style((font::FAMILY, 14))
        .draw()
        .map_err(&e)?;
    let steps = 100;
    cb.draw_series((0..steps).map(|s| {
        let a = vmin + (vmax - vmin) * s as f64 / steps as f64;
        let b = vmin + (vmax - vmin) * (s + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            colors::diverging((s as f64 + 0.5) / steps as f64).filled(),
        )
    }))
    .map_err(&e)?;
    Ok(())
}

/// Panel (b): the film strip of successive postures, each frame's time below it.
fn film_strip_panel<DB: DrawingBackend>(
    bottom: &DrawingArea<DB, Shift>,
    d: &Dashboard,
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("dashboard");
    let area = bottom.margin(6, 10, 20, 20);
    let area = area
        .titled(
            "(b) successive postures (head at the red dot, fixed at the origin of each frame)",
            (font::FAMILY, 22),
        )
        .map_err(&e)?;
    let (strip, labels) = area.split_vertically(area.dim_in_pixel().1.saturating_sub(34));
    // Each frame gets a cell 1.15 body lengths wide; bodies start at their cell's left.
    let cell = d
        .film
        .iter()
        .map(|(_, s)| s.points.iter().map(|p| p[0]).fold(0.0f64, f64::max))
        .fold(1.0f64, f64::max)
        * 1.15;
    let bodies: Vec<(Skeleton, [f64; 2])> = d
        .film
        .iter()
        .enumerate()
        .map(|(k, (_, s))| (s.clone(), [k as f64 * cell, 0.0]))
        .collect();
    let all: Vec<Skeleton> = bodies
        .iter()
        .map(|(s, o)| Skeleton {
            points: s
                .points
                .iter()
                .map(|p| [p[0] + o[0], p[1] + o[1]])
                .collect(),
            length: s.length,
        })
        .collect();
    let (w, h) = strip.dim_in_pixel();
    let view = WormView::fit(&all, d.body_width, w, h);
    strip.fill(&RGBColor(246, 244, 238)).map_err(&e)?;
    draw_bodies(&strip, &view, &bodies, d.body_width)?;
    let lw = labels.dim_in_pixel().0 as f64;
    for (k, (t, _)) in d.film.iter().enumerate() {
        let (u, _) = view.to_px([k as f64 * cell + 0.45 * cell, 0.0]);
        let u = u.clamp(0.0, lw - 60.0);
        labels
            .draw(&Text::new(
                format!("t = {t:.1}"),
                (u as i32 - 30, 6),
                (font::FAMILY, 17).into_font().color(&BLACK),
            ))
            .map_err(&e)?;
    }
    Ok(())
}

/// The dashboard as PNG bytes ([`SIZE`] pixels).
pub fn dashboard_png(d: &Dashboard) -> Result<Vec<u8>, RenderError> {
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root, d)?;
    }
    crate::encode_png(&buf, w, h)
}

/// The dashboard as raw RGB ([`SIZE`] pixels, top row first), for tests and further processing.
pub fn dashboard_rgb(d: &Dashboard) -> Result<Vec<u8>, RenderError> {
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root, d)?;
    }
    Ok(buf)
}

/// The dashboard as an SVG document.
pub fn dashboard_svg(d: &Dashboard) -> Result<String, RenderError> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
        draw(&root, d)?;
    }
    Ok(s)
}
