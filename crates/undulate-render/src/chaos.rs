//! The figure of `undulate chaos --plot`: four panels of one [`ChaosReport`] — the divergence
//! curves (Rosenstein and Kantz, scaling regions shaded), the local slopes of the correlation
//! sum against the radius (the scaling region and the dimension marked), the surrogates'
//! statistics against the data's, and the recurrence plot. PNG or SVG.

use crate::{RenderError, draw_err, font};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use undulate_analysis::chaos::ChaosReport;
use undulate_core::output::write_atomic;

/// Pixel size of the figure.
pub const SIZE: (u32, u32) = (1600, 1200);

const ROSENSTEIN: RGBColor = RGBColor(31, 119, 180);
const KANTZ: RGBColor = RGBColor(214, 39, 40);
const GREY: RGBColor = RGBColor(150, 150, 150);

fn finite_points(y: &[f64], dt: f64) -> Vec<(f64, f64)> {
    y.iter()
        .enumerate()
        .take_while(|(_, v)| v.is_finite())
        .map(|(k, &v)| (k as f64 * dt, v))
        .collect()
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        a = a.min(x);
        b = b.max(x);
    }
    if !(b > a) {
        let c = if a.is_finite() { a } else { 0.0 };
        return (c - 1.0, c + 1.0);
    }
    let pad = 0.05 * (b - a);
    (a - pad, b + pad)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &ChaosReport,
    title: &str,
) -> Result<(), RenderError> {
    font::ensure();
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("chaos");
    root.fill(&WHITE).map_err(&e)?;
    let root = root.titled(title, (font::FAMILY, 26)).map_err(&e)?;
    let panels = root.split_evenly((2, 2));
    divergence_panel(&panels[0], r)?;
    dimension_panel(&panels[1], r)?;
    surrogate_panel(&panels[2], r)?;
    recurrence_panel(&panels[3], r)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// The divergence curves of Rosenstein and Kantz, their scaling regions shaded.
fn divergence_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: &ChaosReport,
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("chaos");
    let dt = r.dt;
    let ros = finite_points(&r.largest.divergence, dt);
    let kan = finite_points(&r.largest.kantz.divergence, dt);
    let (y0, y1) = range(ros.iter().chain(&kan).map(|p| p.1));
    let x1 = ros.last().map_or(dt, |p| p.0.max(dt));
    let mut c = ChartBuilder::on(area)
        .caption(
            format!("divergence of neighbours ({})", r.largest.verdict),
            (font::FAMILY, 20),
        )
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..x1, y0..y1)
        .map_err(&e)?;
    c.configure_mesh()
        .x_desc("time since the neighbours were chosen")
        .y_desc("mean log distance")
        .label_style((font::FAMILY, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(&e)?;
    for (reg, col) in [
        (r.largest.scaling_region.as_ref(), ROSENSTEIN),
        (r.largest.kantz.scaling_region.as_ref(), KANTZ),
    ] {
        if let Some(reg) = reg {
            c.draw_series(std::iter::once(Rectangle::new(
                [(reg.start as f64 * dt, y0), (reg.end as f64 * dt, y1)],
                col.mix(0.12).filled(),
            )))
            .map_err(&e)?;
        }
    }
    c.draw_series(LineSeries::new(ros, ROSENSTEIN.stroke_width(2)))
        .map_err(&e)?
        .label(format!(
            "Rosenstein: {:.4} per time unit",
            r.largest.lyapunov_max
        ))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], ROSENSTEIN));
    if kan.len() >= 2 {
        c.draw_series(LineSeries::new(kan, KANTZ.stroke_width(2)))
            .map_err(&e)?
            .label(format!("Kantz: {:.4}", r.largest.kantz.lyapunov_max))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], KANTZ));
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font((font::FAMILY, 15))
        .background_style(WHITE.mix(0.85))
        .draw()
        .map_err(&e)?;

    Ok(())
}

/// The local slopes of the correlation sum against ln r, the scaling region and the dimension marked.
fn dimension_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: &ChaosReport,
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("chaos");
    let pts: Vec<(f64, f64)> = r
        .dimension
        .as_ref()
        .map(|d| {
            d.ln_r
                .iter()
                .zip(&d.local_slopes)
                .filter(|(_, s)| s.is_finite())
                .map(|(&a, &b)| (a, b))
                .collect()
        })
        .unwrap_or_default();
    let (x0, x1) = range(pts.iter().map(|p| p.0));
    let (_, y1) = range(pts.iter().map(|p| p.1));
    let mut c = ChartBuilder::on(area)
        .caption(
            match r.correlation_dimension {
                Some(d) => format!("correlation sum: local slopes (D2 = {d:.3})"),
                None => "correlation sum: local slopes (no scaling region)".into(),
            },
            (font::FAMILY, 20),
        )
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, 0.0..y1.max(1.0))
        .map_err(&e)?;
    c.configure_mesh()
        .x_desc("ln r")
        .y_desc("d ln C / d ln r")
        .label_style((font::FAMILY, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(&e)?;
    if let Some([a, b]) = r.dimension.as_ref().and_then(|d| d.region) {
        c.draw_series(std::iter::once(Rectangle::new(
            [(a.ln(), 0.0), (b.ln(), y1.max(1.0))],
            ROSENSTEIN.mix(0.12).filled(),
        )))
        .map_err(&e)?;
    }
    c.draw_series(LineSeries::new(pts, ROSENSTEIN.stroke_width(2)))
        .map_err(&e)?;
    if let Some(d) = r.correlation_dimension {
        c.draw_series(DashedLineSeries::new(
            vec![(x0, d), (x1, d)],
            8,
            5,
            KANTZ.stroke_width(2),
        ))
        .map_err(&e)?;
    }

    Ok(())
}

/// The surrogates' statistics as a histogram, the data's as a line.
fn surrogate_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: &ChaosReport,
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("chaos");
    let s = &r.surrogates;
    let (x0, x1) = range(
        s.surrogate_statistics
            .iter()
            .copied()
            .chain(std::iter::once(s.statistic)),
    );
    let bins = 20usize;
    let w = (x1 - x0) / bins as f64;
    let mut counts = vec![0u32; bins];
    for v in s.surrogate_statistics.iter().filter(|v| v.is_finite()) {
        counts[(((v - x0) / w) as usize).min(bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.15;
    let mut c = ChartBuilder::on(area)
        .caption(
            format!(
                "{} IAAFT surrogates: p = {:.3}{}",
                s.count,
                s.p_value,
                if s.rejected { " (rejected)" } else { "" }
            ),
            (font::FAMILY, 20),
        )
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, 0.0..top)
        .map_err(&e)?;
    c.configure_mesh()
        .x_desc("normalised prediction error")
        .y_desc("surrogates")
        .label_style((font::FAMILY, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(&e)?;
    c.draw_series(counts.iter().enumerate().map(|(k, &n)| {
        let a = x0 + k as f64 * w;
        Rectangle::new([(a, 0.0), (a + w, n as f64)], GREY.filled())
    }))
    .map_err(&e)?;
    c.draw_series(std::iter::once(PathElement::new(
        vec![(s.statistic, 0.0), (s.statistic, top)],
        KANTZ.stroke_width(3),
    )))
    .map_err(&e)?
    .label(format!("data: {:.3}", s.statistic))
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], KANTZ));
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((font::FAMILY, 15))
        .background_style(WHITE.mix(0.85))
        .draw()
        .map_err(&e)?;

    Ok(())
}

/// The recurrence plot, at most 500 x 500 cells.
fn recurrence_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: &ChaosReport,
) -> Result<(), RenderError> {
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("chaos");
    let dt = r.dt;
    let rec = &r.recurrence;
    let n = rec.points;
    let span = (n * rec.stride) as f64 * dt;
    let mut c = ChartBuilder::on(area)
        .caption(
            format!(
                "recurrence plot: RR {:.3}, DET {:.3}, LAM {:.3}",
                rec.rate, rec.determinism, rec.laminarity
            ),
            (font::FAMILY, 20),
        )
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..span, 0.0..span)
        .map_err(&e)?;
    c.configure_mesh()
        .x_desc("time")
        .y_desc("time")
        .label_style((font::FAMILY, 14))
        .disable_mesh()
        .draw()
        .map_err(&e)?;
    // At most 500 x 500 cells: every `per`-th point of the matrix.
    let per = n.div_ceil(500).max(1);
    let cells = n / per;
    let h = (per * rec.stride) as f64 * dt;
    let mut dots = Vec::new();
    for a in 0..cells {
        for b in 0..cells {
            if rec.matrix[a * per * n + b * per] {
                let (x, y) = (a as f64 * h, b as f64 * h);
                dots.push(Rectangle::new([(x, y), (x + h, y + h)], BLACK.filled()));
            }
        }
    }
    c.draw_series(dots).map_err(&e)?;

    Ok(())
}

/// The figure as PNG bytes.
pub fn chaos_png(r: &ChaosReport, title: &str) -> Result<Vec<u8>, RenderError> {
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root, r, title)?;
    }
    crate::encode_png(&buf, w, h)
}

/// The figure as SVG.
pub fn chaos_svg(r: &ChaosReport, title: &str) -> Result<String, RenderError> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
        draw(&root, r, title)?;
    }
    Ok(s)
}

/// Writes the figure to `path` (atomically): SVG when it ends in `.svg`, else PNG.
pub fn write_chaos(path: &Path, r: &ChaosReport, title: &str) -> Result<(), RenderError> {
    let svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    let bytes = if svg {
        chaos_svg(r, title)?.into_bytes()
    } else {
        chaos_png(r, title)?
    };
    write_atomic(path, |w| w.write_all(&bytes))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use undulate_analysis::chaos::{ChaosOptions, analyze};

    #[test]
    fn the_figure_of_the_henon_map_is_drawn() {
        let (mut a, mut b) = (0.1f64, 0.1f64);
        let mut x = Vec::new();
        for i in 0..3100 {
            let na = 1.0 - 1.4 * a * a + b;
            b = 0.3 * a;
            a = na;
            if i >= 100 {
                x.push(a);
            }
        }
        let opts = ChaosOptions {
            surrogates: 9,
            alpha: 0.1,
            ..Default::default()
        };
        let r = analyze(&x, 1.0, &opts).unwrap();
        let png = chaos_png(&r, "Hénon map").unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = chaos_svg(&r, "Hénon map").unwrap();
        assert!(svg.contains("IAAFT surrogates") && svg.contains("recurrence plot"));
    }
}
