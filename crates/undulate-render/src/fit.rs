//! The figure of `undulate fit`: data against fit, one panel per measured trace (the data as
//! dots, the fitted model as a line) and one panel for the metric targets (each target's
//! deviation in units of its uncertainty, at the start and at the fit, with the +-1 band).

use crate::{RenderError, draw_err, font};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One series of a trace panel.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSeries {
    /// Legend label.
    pub label: String,
    /// `(t, value)` points.
    pub points: Vec<(f64, f64)>,
    /// Dots (measurements) or a line (model).
    pub dots: bool,
}

/// One metric target of the metrics panel.
#[derive(Debug, Clone, PartialEq)]
pub struct FitMetric {
    /// The metric's name.
    pub label: String,
    /// Measured value.
    pub value: f64,
    /// Its uncertainty (one standard deviation).
    pub uncertainty: f64,
    /// The model's value where the search started (`None` where it could not be measured).
    pub start: Option<f64>,
    /// The fitted model's value.
    pub fitted: f64,
}

/// A panel of the figure.
#[derive(Debug, Clone, PartialEq)]
pub enum FitPanel {
    /// Traces over time.
    Traces {
        /// Title above the panel.
        title: String,
        /// Horizontal axis label.
        x_label: String,
        /// Vertical axis label.
        y_label: String,
        /// The series.
        series: Vec<FitSeries>,
    },
    /// Metric targets.
    Metrics(Vec<FitMetric>),
}

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// Panel height in pixels; the figure is `WIDTH` wide and one panel high per panel.
const PANEL_HEIGHT: u32 = 360;
const WIDTH: u32 = 1000;

/// Draws the figure: one panel per entry of `panels`, top to bottom.
fn draw(root: &DrawingArea<BitMapBackend, Shift>, panels: &[FitPanel]) -> Result<(), RenderError> {
    let e = draw_err("fit figure");
    root.fill(&WHITE).map_err(&e)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        match panel {
            FitPanel::Traces {
                title,
                x_label,
                y_label,
                series,
            } => traces_panel(area, title, x_label, y_label, series)?,
            FitPanel::Metrics(rows) => metrics_panel(area, rows)?,
        }
    }
    root.present().map_err(&e)?;
    Ok(())
}

/// A trace panel: each series over time (measurements as dots, the model as a line), with a
/// legend; the axes span every point.
fn traces_panel(
    area: &DrawingArea<BitMapBackend, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[FitSeries],
) -> Result<(), RenderError> {
    let e = draw_err("fit figure");
    let all = series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return Err(RenderError::Input(format!("{title}: no points to draw")));
    }
    if x1 - x0 <= 0.0 {
        x1 = x0 + 1.0;
    }
    let pad = 0.08 * (y1 - y0).max(1e-12);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (font::FAMILY, 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .axis_desc_style((font::FAMILY, 16))
        .label_style((font::FAMILY, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(&e)?;
    for (k, s) in series.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        if s.dots {
            chart
                .draw_series(
                    s.points
                        .iter()
                        .map(|&p| Circle::new(p, 2, c.mix(0.6).filled())),
                )
                .map_err(&e)?
                .label(s.label.clone())
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
        } else {
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(2)))
                .map_err(&e)?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((font::FAMILY, 14))
        .draw()
        .map_err(&e)?;
    Ok(())
}

/// The metrics panel: each target's deviation from its measured value in units of its
/// uncertainty, at the start and at the fit, over the band of one uncertainty.
fn metrics_panel(
    area: &DrawingArea<BitMapBackend, Shift>,
    rows: &[FitMetric],
) -> Result<(), RenderError> {
    let e = draw_err("fit figure");
    let z = |v: f64, m: &FitMetric| (v - m.value) / m.uncertainty;
    let mut lim: f64 = 3.0;
    for m in rows {
        lim = lim.max(z(m.fitted, m).abs());
        if let Some(s) = m.start {
            lim = lim.max(z(s, m).abs());
        }
    }
    let lim = (lim * 1.1).min(1e6);
    let n = rows.len().max(1) as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(
            "Metric targets: (model - measured) / uncertainty",
            (font::FAMILY, 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(200)
        .build_cartesian_2d(-lim..lim, -0.5..(n - 0.5))
        .map_err(&e)?;
    let labels: Vec<String> = rows.iter().map(|m| m.label.clone()).collect();
    chart
        .configure_mesh()
        .x_desc("deviation in standard uncertainties")
        .y_labels(rows.len().max(1))
        .y_label_formatter(&|y: &f64| {
            let k = y.round();
            if (y - k).abs() < 1e-6 && k >= 0.0 {
                labels.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .axis_desc_style((font::FAMILY, 16))
        .label_style((font::FAMILY, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(&e)?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(-1.0, -0.5), (1.0, n - 0.5)],
            RGBColor(44, 160, 44).mix(0.15).filled(),
        )))
        .map_err(&e)?
        .label("within one uncertainty")
        .legend(|(x, y)| {
            Rectangle::new(
                [(x, y - 5), (x + 20, y + 5)],
                RGBColor(44, 160, 44).mix(0.3).filled(),
            )
        });
    let starts: Vec<(f64, f64)> = rows
        .iter()
        .enumerate()
        .filter_map(|(k, m)| m.start.map(|s| (z(s, m).clamp(-lim, lim), k as f64)))
        .collect();
    chart
        .draw_series(
            starts
                .iter()
                .map(|&p| Circle::new(p, 6, COLORS[0].stroke_width(2))),
        )
        .map_err(&e)?
        .label("start")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, COLORS[0].stroke_width(2)));
    chart
        .draw_series(rows.iter().enumerate().map(|(k, m)| {
            Circle::new(
                (z(m.fitted, m).clamp(-lim, lim), k as f64),
                6,
                COLORS[1].filled(),
            )
        }))
        .map_err(&e)?
        .label("fit")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, COLORS[1].filled()));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((font::FAMILY, 14))
        .draw()
        .map_err(&e)?;
    Ok(())
}

/// The figure as raw RGB (`1000 x 360 * panels`, top row first) and its size.
pub fn fit_rgb(panels: &[FitPanel]) -> Result<(Vec<u8>, u32, u32), RenderError> {
    if panels.is_empty() {
        return Err(RenderError::Input("a fit figure needs a panel".into()));
    }
    font::ensure();
    let (w, h) = (WIDTH, PANEL_HEIGHT * panels.len() as u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root, panels)?;
    }
    Ok((buf, w, h))
}

/// Writes the figure as a PNG file, atomically, with `tEXt` chunks (e.g. the provenance).
pub fn write_fit_png(
    path: &Path,
    panels: &[FitPanel],
    text: &[(&str, String)],
) -> Result<(), RenderError> {
    let (rgb, w, h) = fit_rgb(panels)?;
    crate::write_png(path, &rgb, w, h, text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_kinds_of_panel_draw_something() {
        let panels = vec![
            FitPanel::Traces {
                title: "trace".into(),
                x_label: "t".into(),
                y_label: "v".into(),
                series: vec![
                    FitSeries {
                        label: "data".into(),
                        points: (0..50)
                            .map(|i| (i as f64, (i as f64 * 0.2).sin()))
                            .collect(),
                        dots: true,
                    },
                    FitSeries {
                        label: "fit".into(),
                        points: (0..50)
                            .map(|i| (i as f64, (i as f64 * 0.2).sin()))
                            .collect(),
                        dots: false,
                    },
                ],
            },
            FitPanel::Metrics(vec![FitMetric {
                label: "period".into(),
                value: 1.0,
                uncertainty: 0.1,
                start: Some(1.5),
                fitted: 1.02,
            }]),
        ];
        let (rgb, w, h) = fit_rgb(&panels).unwrap();
        assert_eq!((w, h), (1000, 720));
        assert!(rgb.iter().filter(|&&c| c < 100).count() > 1000);
        assert!(fit_rgb(&[]).is_err());
    }
}
