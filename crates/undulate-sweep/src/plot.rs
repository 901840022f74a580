//! Sweep figures: a heat map of a metric over two swept parameters, a line plot over one.
//!
//! Rows that share the plotted parameter values are averaged (booleans such as `all_locked`
//! become the fraction of runs where they hold); rows where the metric is null are left out,
//! and a cell or point without any value is drawn as "no data" (grey). Text uses the embedded
//! DejaVu Sans, so no system fonts are needed. PNG, SVG or JPEG by the output's extension.

use crate::table::{Cell, Table};
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// What to draw.
#[derive(Debug, Clone)]
pub struct PlotSpec {
    /// The metric column (e.g. `all_locked`, `pairs.5.lag`).
    pub metric: String,
    /// The parameter on the x axis.
    pub x: String,
    /// The parameter on the y axis: a heat map when given, a line plot otherwise.
    pub y: Option<String>,
    /// For a line plot, one line per value of this column (e.g. `lesion`).
    pub by: Option<String>,
    /// Width and height in pixels.
    pub size: (u32, u32),
}

fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// `(x bits) -> (sum, count)` style aggregation keyed by the exact parameter value.
type Acc = BTreeMap<(u64, u64), (f64, f64, f64, usize)>;

fn column<'a>(t: &'a Table, name: &str) -> Result<usize, String> {
    t.column(name).ok_or_else(|| {
        format!(
            "no column `{name}` in the results{}",
            undulate_core::suggest::did_you_mean(name, t.columns.iter().map(|c| c.0.as_str()))
        )
    })
}

/// Viridis-like colour for `u` in [0, 1] (five anchor colours, linear between them).
fn colour(u: f64) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let u = if u.is_finite() {
        u.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = u * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn draw_err<E: std::fmt::Debug>(path: &Path) -> impl Fn(E) -> String + '_ {
    move |e| format!("cannot draw {}: {e:?}", path.display())
}

/// The figure formats, by the output's extension (case-insensitive).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Figure {
    Svg,
    Bitmap(image::ImageFormat),
}

fn figure_format(out: &Path) -> Result<Figure, String> {
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("svg") => Ok(Figure::Svg),
        Some("png") => Ok(Figure::Bitmap(image::ImageFormat::Png)),
        Some("jpg" | "jpeg") => Ok(Figure::Bitmap(image::ImageFormat::Jpeg)),
        _ => Err(format!(
            "--out {}: unknown figure format {}; use .png, .svg, .jpg or .jpeg",
            out.display(),
            ext.map_or("(no extension)".to_string(), |e| format!(".{e}"))
        )),
    }
}

/// Checks that `out` names a figure format [`plot`] writes (before any work).
pub fn check_out(out: &Path) -> Result<(), String> {
    figure_format(out).map(|_| ())
}

/// Draws the figure into `out`: PNG, SVG or JPEG by its extension (others are refused). The file
/// appears whole or not at all ([`undulate_core::output::AtomicFile`]).
pub fn plot(t: &Table, spec: &PlotSpec, out: &Path) -> Result<(), String> {
    let format = figure_format(out)?;
    register_fonts();
    let (w, h) = spec.size;
    let bytes = match format {
        Figure::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, spec.size).into_drawing_area();
                draw(t, spec, &root, out)?;
                root.present().map_err(draw_err(out))?;
            }
            text.into_bytes()
        }
        Figure::Bitmap(f) => {
            let mut rgb = vec![0u8; 3 * w as usize * h as usize];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, spec.size).into_drawing_area();
                draw(t, spec, &root, out)?;
                root.present().map_err(draw_err(out))?;
            }
            let mut buf = std::io::Cursor::new(Vec::new());
            image::write_buffer_with_format(&mut buf, &rgb, w, h, image::ColorType::Rgb8, f)
                .map_err(|e| format!("cannot encode {}: {e}", out.display()))?;
            buf.into_inner()
        }
    };
    undulate_core::output::write_atomic(out, |w| w.write_all(&bytes)).map_err(|e| e.to_string())
}

fn draw<DB: DrawingBackend>(
    t: &Table,
    spec: &PlotSpec,
    root: &DrawingArea<DB, plotters::coord::Shift>,
    out: &Path,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(draw_err(out))?;
    let m = column(t, &spec.metric)?;
    let x = column(t, &spec.x)?;
    let num = |c: &Cell| c.as_f64().filter(|v| v.is_finite());
    match &spec.y {
        Some(yname) => {
            let y = column(t, yname)?;
            let mut acc: Acc = BTreeMap::new();
            for r in &t.rows {
                let (Some(xv), Some(yv)) = (num(&r[x]), num(&r[y])) else {
                    continue;
                };
                let e = acc
                    .entry((xv.to_bits(), yv.to_bits()))
                    .or_insert((xv, yv, 0.0, 0));
                if let Some(v) = num(&r[m]) {
                    e.2 += v;
                    e.3 += 1;
                }
            }
            if acc.is_empty() {
                return Err(format!("no rows with numeric `{}` and `{yname}`", spec.x));
            }
            let mut xs: Vec<f64> = acc.values().map(|v| v.0).collect();
            let mut ys: Vec<f64> = acc.values().map(|v| v.1).collect();
            xs.sort_by(f64::total_cmp);
            xs.dedup();
            ys.sort_by(f64::total_cmp);
            ys.dedup();
            let means: Vec<(f64, f64, Option<f64>)> = acc
                .values()
                .map(|v| (v.0, v.1, (v.3 > 0).then(|| v.2 / v.3 as f64)))
                .collect();
            let vals: Vec<f64> = means.iter().filter_map(|v| v.2).collect();
            let (lo, hi) = vals
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let (lo, hi) = if lo.is_finite() {
                if hi > lo {
                    (lo, hi)
                } else {
                    (lo - 0.5, lo + 0.5)
                }
            } else {
                (0.0, 1.0)
            };
            let half = |v: &[f64]| {
                if v.len() > 1 {
                    (v[1] - v[0]).abs() / 2.0
                } else {
                    0.5
                }
            };
            let (hx, hy) = (half(&xs), half(&ys));
            let (main, bar) = root.split_horizontally(spec.size.0.saturating_sub(110));
            let mut chart = ChartBuilder::on(&main)
                .caption(
                    format!("{} over {} x {}", spec.metric, spec.x, yname),
                    ("sans-serif", 20),
                )
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d(
                    (xs[0] - hx)..(xs[xs.len() - 1] + hx),
                    (ys[0] - hy)..(ys[ys.len() - 1] + hy),
                )
                .map_err(draw_err(out))?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(spec.x.as_str())
                .y_desc(yname.as_str())
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(draw_err(out))?;
            // Each cell spans halfway to its neighbours.
            let edges = |v: &[f64], i: usize, h: f64| {
                let a = if i == 0 {
                    v[0] - h
                } else {
                    (v[i - 1] + v[i]) / 2.0
                };
                let b = if i + 1 == v.len() {
                    v[i] + h
                } else {
                    (v[i] + v[i + 1]) / 2.0
                };
                (a, b)
            };
            chart
                .draw_series(means.iter().map(|&(xv, yv, mv)| {
                    let i = xs.iter().position(|&a| a == xv).unwrap_or(0);
                    let j = ys.iter().position(|&a| a == yv).unwrap_or(0);
                    let (x0, x1) = edges(&xs, i, hx);
                    let (y0, y1) = edges(&ys, j, hy);
                    let c = match mv {
                        Some(v) => colour((v - lo) / (hi - lo)),
                        None => RGBColor(200, 200, 200),
                    };
                    Rectangle::new([(x0, y0), (x1, y1)], c.filled())
                }))
                .map_err(draw_err(out))?;
            // Colour bar.
            let mut cb = ChartBuilder::on(&bar)
                .margin_top(50)
                .margin_bottom(57)
                .margin_right(10)
                .y_label_area_size(55)
                .build_cartesian_2d(0.0..1.0, lo..hi)
                .map_err(draw_err(out))?;
            cb.configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(draw_err(out))?;
            let steps = 100;
            cb.draw_series((0..steps).map(|k| {
                let a = lo + (hi - lo) * k as f64 / steps as f64;
                let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
                Rectangle::new(
                    [(0.0, a), (1.0, b)],
                    colour(k as f64 / (steps - 1) as f64).filled(),
                )
            }))
            .map_err(draw_err(out))?;
        }
        None => {
            let by = spec.by.as_ref().map(|b| column(t, b)).transpose()?;
            let mut series: BTreeMap<String, BTreeMap<u64, (f64, f64, usize)>> = BTreeMap::new();
            for r in &t.rows {
                let Some(xv) = num(&r[x]) else { continue };
                let group = by.map(|b| match &r[b] {
                    Cell::Str(s) => s.clone(),
                    Cell::Null => "(none)".to_string(),
                    c => c
                        .as_f64()
                        .map(undulate_core::output::fmt_float)
                        .unwrap_or_default(),
                });
                let e = series
                    .entry(group.unwrap_or_default())
                    .or_default()
                    .entry(xv.to_bits())
                    .or_insert((xv, 0.0, 0));
                if let Some(v) = num(&r[m]) {
                    e.1 += v;
                    e.2 += 1;
                }
            }
            let pts: Vec<(String, Vec<(f64, f64)>)> = series
                .into_iter()
                .map(|(g, s)| {
                    let mut v: Vec<(f64, f64)> = s
                        .values()
                        .filter(|p| p.2 > 0)
                        .map(|p| (p.0, p.1 / p.2 as f64))
                        .collect();
                    v.sort_by(|a, b| a.0.total_cmp(&b.0));
                    (g, v)
                })
                .collect();
            let all: Vec<(f64, f64)> = pts.iter().flat_map(|p| p.1.iter().copied()).collect();
            if all.is_empty() {
                return Err(format!(
                    "no rows with numeric `{}` and `{}`",
                    spec.x, spec.metric
                ));
            }
            let (x0, x1) = all
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    (a.min(p.0), b.max(p.0))
                });
            let (y0, y1) = all
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    (a.min(p.1), b.max(p.1))
                });
            let pad = |a: f64, b: f64| if b > a { (b - a) * 0.05 } else { 0.5 };
            let (px, py) = (pad(x0, x1), pad(y0, y1));
            let mut chart = ChartBuilder::on(root)
                .caption(
                    format!("{} over {}", spec.metric, spec.x),
                    ("sans-serif", 20),
                )
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))
                .map_err(draw_err(out))?;
            chart
                .configure_mesh()
                .x_desc(spec.x.as_str())
                .y_desc(spec.metric.as_str())
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(draw_err(out))?;
            let n = pts.len().max(2);
            for (k, (g, v)) in pts.iter().enumerate() {
                let c = colour(k as f64 / (n - 1) as f64);
                let s = chart
                    .draw_series(LineSeries::new(v.iter().copied(), c.stroke_width(2)))
                    .map_err(draw_err(out))?;
                if spec.by.is_some() {
                    let c2 = c;
                    s.label(g.clone()).legend(move |(a, b)| {
                        PathElement::new(vec![(a, b), (a + 20, b)], c2.stroke_width(2))
                    });
                }
                chart
                    .draw_series(v.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(draw_err(out))?;
            }
            if spec.by.is_some() {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 13))
                    .draw()
                    .map_err(draw_err(out))?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        let mut t = Table::default();
        for (i, (x, y)) in [(0.1, 1.0), (0.2, 1.0), (0.1, 2.0), (0.2, 2.0)]
            .iter()
            .enumerate()
        {
            t.push_row(vec![
                ("run".into(), Cell::U64(i as u64)),
                ("a".into(), Cell::F64(*x)),
                ("b".into(), Cell::F64(*y)),
                ("m".into(), Cell::F64(i as f64 * 0.5)),
            ]);
        }
        t
    }

    /// The figure plotters itself writes to a path with that extension (the format from the
    /// extension), to compare bytes with.
    fn by_path(t: &Table, spec: &PlotSpec, path: &Path) -> Vec<u8> {
        register_fonts();
        if path.extension().is_some_and(|e| e == "svg") {
            let root = SVGBackend::new(path, spec.size).into_drawing_area();
            draw(t, spec, &root, path).unwrap();
            root.present().unwrap();
        } else {
            let root = BitMapBackend::new(path, spec.size).into_drawing_area();
            draw(t, spec, &root, path).unwrap();
            root.present().unwrap();
        }
        std::fs::read(path).unwrap()
    }

    #[test]
    fn the_format_follows_the_extension_and_unknown_ones_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let t = table();
        let spec = PlotSpec {
            metric: "m".into(),
            x: "a".into(),
            y: Some("b".into()),
            by: None,
            size: (300, 200),
        };
        for (name, magic) in [
            ("map.png", &b"\x89PNG"[..]),
            ("map.svg", &b"<svg"[..]),
            ("map.jpg", &b"\xff\xd8\xff"[..]),
            ("map.JPEG", &b"\xff\xd8\xff"[..]),
        ] {
            let out = dir.path().join(name);
            plot(&t, &spec, &out).unwrap();
            let bytes = std::fs::read(&out).unwrap();
            assert!(bytes.starts_with(magic), "{name}");
            let reference = dir.path().join(format!("ref.{}", name.to_lowercase()));
            assert!(bytes == by_path(&t, &spec, &reference), "{name}");
        }
        for name in ["map.gif", "map", "map.pdf"] {
            let out = dir.path().join(name);
            let e = plot(&t, &spec, &out).unwrap_err();
            assert!(
                e.contains("unknown figure format") && e.contains(name),
                "{e}"
            );
            assert!(check_out(&out).is_err());
            assert!(!out.exists());
        }
        // Nothing but the figures (no temporary files left).
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
            .collect();
        assert!(left.is_empty(), "{left:?}");
    }
}
