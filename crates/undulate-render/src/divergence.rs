//! The divergence figure of `undulate lyapunov --plot`: Rosenstein's mean log divergence and
//! Kantz's `S(k)` against time, each with its scaling region shaded and its fitted line drawn, so
//! that the reader can see which part of the curve the exponent comes from. PNG or SVG.

use crate::{RenderError, draw_err, font};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use undulate_analysis::lyapunov::{ScalingRegion, SeriesEstimate};
use undulate_core::output::write_atomic;

/// Pixel size of the figure.
pub const SIZE: (u32, u32) = (1200, 760);

const ROSENSTEIN: RGBColor = RGBColor(31, 119, 180);
const KANTZ: RGBColor = RGBColor(214, 39, 40);

fn finite_points(y: &[f64], dt: f64) -> Vec<(f64, f64)> {
    y.iter()
        .enumerate()
        .take_while(|(_, v)| v.is_finite())
        .map(|(k, &v)| (k as f64 * dt, v))
        .collect()
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &SeriesEstimate,
    dt: f64,
    title: &str,
) -> Result<(), RenderError> {
    font::ensure();
    let e = draw_err::<DrawingAreaErrorKind<DB::ErrorType>>("divergence");
    root.fill(&WHITE).map_err(&e)?;
    let root = root.titled(title, (font::FAMILY, 24)).map_err(&e)?;
    let ros = finite_points(&r.divergence, dt);
    let kan = finite_points(&r.kantz.divergence, dt);
    if ros.len() < 2 {
        return Err(RenderError::Input(
            "the divergence curve has fewer than two finite points: nothing to draw".into(),
        ));
    }
    let all = ros.iter().chain(&kan);
    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in all {
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    let pad = 0.05 * (y1 - y0).max(1e-9);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let x1 = ros.last().unwrap().0.max(dt);
    let mut chart = ChartBuilder::on(&root)
        .margin(20)
        .x_label_area_size(56)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..x1, y0..y1)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc("time since the neighbours were chosen")
        .y_desc("mean log distance")
        .axis_desc_style((font::FAMILY, 20))
        .label_style((font::FAMILY, 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(&e)?;
    let shade = |reg: &ScalingRegion, c: RGBColor| {
        Rectangle::new(
            [(reg.start as f64 * dt, y0), (reg.end as f64 * dt, y1)],
            c.mix(0.12).filled(),
        )
    };
    let fit = |reg: &ScalingRegion| {
        let line = |k: f64| reg.intercept + reg.slope * k;
        let (a, b) = (reg.start as f64, reg.end as f64);
        vec![(a * dt, line(a)), (b * dt, line(b))]
    };
    if let Some(reg) = &r.scaling_region {
        chart
            .draw_series(std::iter::once(shade(reg, ROSENSTEIN)))
            .map_err(&e)?;
    }
    if let Some(reg) = &r.kantz.scaling_region {
        chart
            .draw_series(std::iter::once(shade(reg, KANTZ)))
            .map_err(&e)?;
    }
    chart
        .draw_series(LineSeries::new(ros, ROSENSTEIN.stroke_width(2)))
        .map_err(&e)?
        .label(format!(
            "Rosenstein: {:.4} \u{b1} {:.4} per time unit",
            r.lyapunov_max, r.std_error
        ))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], ROSENSTEIN.stroke_width(3)));
    if kan.len() >= 2 {
        chart
            .draw_series(LineSeries::new(kan, KANTZ.stroke_width(2)))
            .map_err(&e)?
            .label(format!(
                "Kantz (epsilon {:.3}): {:.4} \u{b1} {:.4}",
                r.kantz.epsilon, r.kantz.lyapunov_max, r.kantz.std_error
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], KANTZ.stroke_width(3)));
    }
    for (reg, c) in [
        (r.scaling_region.as_ref(), ROSENSTEIN),
        (r.kantz.scaling_region.as_ref(), KANTZ),
    ] {
        if let Some(reg) = reg {
            chart
                .draw_series(DashedLineSeries::new(fit(reg), 8, 5, c.stroke_width(2)))
                .map_err(&e)?;
        }
    }
    chart
        .draw_series(std::iter::once(PathElement::new(
            Vec::<(f64, f64)>::new(),
            BLACK,
        )))
        .map_err(&e)?
        .label(format!(
            "verdict: {} (shaded: scaling regions; dashed: fitted lines)",
            r.verdict
        ))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font((font::FAMILY, 18))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .draw()
        .map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// The figure as PNG bytes.
pub fn divergence_png(r: &SeriesEstimate, dt: f64, title: &str) -> Result<Vec<u8>, RenderError> {
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root, r, dt, title)?;
    }
    crate::encode_png(&buf, w, h)
}

/// The figure as SVG.
pub fn divergence_svg(r: &SeriesEstimate, dt: f64, title: &str) -> Result<String, RenderError> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
        draw(&root, r, dt, title)?;
    }
    Ok(s)
}

/// Writes the figure to `path` (atomically): SVG when it ends in `.svg`, else PNG.
pub fn write_divergence(
    path: &Path,
    r: &SeriesEstimate,
    dt: f64,
    title: &str,
) -> Result<(), RenderError> {
    let svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    let bytes = if svg {
        divergence_svg(r, dt, title)?.into_bytes()
    } else {
        divergence_png(r, dt, title)?
    };
    write_atomic(path, |w| w.write_all(&bytes))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use undulate_analysis::lyapunov::{SeriesOptions, estimate_series};

    #[test]
    fn the_figure_of_the_logistic_map_is_drawn() {
        let mut x = vec![0.1234];
        for _ in 0..3000 {
            let v = *x.last().unwrap();
            x.push(4.0 * v * (1.0 - v));
        }
        let r = estimate_series(&x, 1.0, &SeriesOptions::default()).unwrap();
        let png = divergence_png(&r, 1.0, "logistic map").unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = divergence_svg(&r, 1.0, "logistic map").unwrap();
        assert!(svg.contains("Rosenstein") && svg.contains("verdict: chaotic"));
    }
}
