//! Plain charts from plain data: the sweep's heat map and line plot, and the circuit
//! experiments' stacked panels. The crates that compute the data (undulate-sweep aggregates a
//! results table, undulate-circuit runs its experiments) hand over the numbers in the structs
//! below and never draw themselves, so every figure of the project is drawn here with the one
//! bundled font ([`crate::font`]) and written through undulate-core's atomic writer.
//!
//! A chart is anything that implements [`Chart`]; [`encode`] renders it into the bytes of a
//! [`Format`] (SVG, PNG or JPEG) and [`write()`] writes those bytes to a file that appears whole or
//! not at all. Bitmaps are encoded by `image`, the encoder plotters' own bitmap backend uses, so a
//! figure has the same bytes as plotters would write to a path of that extension.
//!
//! ```
//! use undulate_render::chart::{Format, LinePlot, encode};
//! let plot = LinePlot {
//!     title: "m over a".into(),
//!     x_label: "a".into(),
//!     y_label: "m".into(),
//!     series: vec![(String::new(), vec![(0.0, 1.0), (1.0, 0.5)])],
//!     legend: false,
//! };
//! let svg = encode(&plot, (300, 200), Format::Svg).unwrap();
//! assert!(svg.starts_with(b"<svg"));
//! ```

use crate::{RenderError, font};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// What a chart draws on: any plotters backend (SVG or a bitmap).
pub type Area<DB> = DrawingArea<DB, Shift>;

/// A figure that can be drawn on any plotters backend.
pub trait Chart {
    /// Draws the whole figure (background included) on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Result<(), ChartError>
    where
        DB::ErrorType: 'static;
}

/// Why a chart could not be drawn or encoded. `Display` is one line.
#[derive(Debug, thiserror::Error)]
pub enum ChartError {
    /// The chart has nothing to draw: `a heat map needs at least one cell`.
    #[error("{chart} needs at least one {item}")]
    Empty {
        /// The chart, with its article (`a heat map`).
        chart: &'static str,
        /// What it needs one of (`cell`).
        item: &'static str,
    },
    /// The plotters backend failed. The message is the error's `Debug` form, which names the
    /// backend's own error; it is not a `source`, whose text the message does not repeat.
    #[error("{0:?}")]
    Backend(Box<dyn std::error::Error + Send + Sync>),
    /// The bitmap could not be encoded as PNG or JPEG.
    #[error("cannot encode: {0}")]
    Encode(#[source] image::ImageError),
}

/// The file formats a chart is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics (text).
    Svg,
    /// PNG (lossless bitmap).
    Png,
    /// JPEG (lossy bitmap).
    Jpeg,
}

impl Format {
    /// The format named by a path's extension (case-insensitive): `.svg`, `.png`, `.jpg` or
    /// `.jpeg`; any other extension (or none) is refused with a one-line message that names the
    /// path and the formats there are.
    pub fn from_path(out: &Path) -> Result<Format, RenderError> {
        let ext = out
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("svg") => Ok(Format::Svg),
            Some("png") => Ok(Format::Png),
            Some("jpg" | "jpeg") => Ok(Format::Jpeg),
            _ => Err(RenderError::Input(format!(
                "--out {}: unknown figure format {}; use .png, .svg, .jpg or .jpeg",
                out.display(),
                ext.map_or("(no extension)".to_string(), |e| format!(".{e}"))
            ))),
        }
    }
}

fn draw_err<E: std::error::Error + Send + Sync + 'static>(e: E) -> ChartError {
    ChartError::Backend(Box::new(e))
}

/// Renders `chart` at `size` pixels into the bytes of a `format` file.
pub fn encode<C: Chart>(
    chart: &C,
    size: (u32, u32),
    format: Format,
) -> Result<Vec<u8>, ChartError> {
    font::ensure();
    let (w, h) = size;
    let image_format = match format {
        Format::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                chart.draw(&root)?;
                root.present().map_err(draw_err)?;
            }
            return Ok(text.into_bytes());
        }
        Format::Png => image::ImageFormat::Png,
        Format::Jpeg => image::ImageFormat::Jpeg,
    };
    let mut rgb = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        chart.draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    let mut buf = std::io::Cursor::new(Vec::new());
    image::write_buffer_with_format(&mut buf, &rgb, w, h, image::ColorType::Rgb8, image_format)
        .map_err(ChartError::Encode)?;
    Ok(buf.into_inner())
}

/// Draws `chart` into `out` in `format`; the file appears whole or not at all
/// ([`undulate_core::output::write_atomic`]).
pub fn write_as<C: Chart>(
    chart: &C,
    size: (u32, u32),
    format: Format,
    out: &Path,
) -> Result<(), RenderError> {
    let bytes = encode(chart, size, format).map_err(|source| RenderError::Figure {
        path: out.display().to_string(),
        source,
    })?;
    undulate_core::output::write_atomic(out, |w| w.write_all(&bytes))?;
    Ok(())
}

/// Draws `chart` into `out` in the format of its extension ([`Format::from_path`]).
pub fn write<C: Chart>(chart: &C, size: (u32, u32), out: &Path) -> Result<(), RenderError> {
    write_as(chart, size, Format::from_path(out)?, out)
}

/// Viridis-like colour for `u` in [0, 1] (five anchor colours, linear between them; values
/// outside are clamped, NaN is the lowest colour).
pub fn viridis(u: f64) -> RGBColor {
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

/// A heat map of one value over a grid of two parameters, with a colour bar. Each cell spans
/// halfway to its neighbours; a cell without a value is drawn grey ("no data").
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    /// Caption above the map.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// `(x, y, value)` of every cell, in drawing order (at least one; finite coordinates).
    pub cells: Vec<(f64, f64, Option<f64>)>,
}

/// Lines with dots over one parameter, one line per series, optionally with a legend.
#[derive(Debug, Clone, PartialEq)]
pub struct LinePlot {
    /// Caption above the plot.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// `(label, points sorted by x)` of every line (at least one point in all).
    pub series: Vec<(String, Vec<(f64, f64)>)>,
    /// Draw a legend of the series' labels.
    pub legend: bool,
}

impl Chart for HeatMap {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Result<(), ChartError>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(draw_err)?;
        if self.cells.is_empty() {
            return Err(ChartError::Empty {
                chart: "a heat map",
                item: "cell",
            });
        }
        let mut xs: Vec<f64> = self.cells.iter().map(|v| v.0).collect();
        let mut ys: Vec<f64> = self.cells.iter().map(|v| v.1).collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        ys.sort_by(f64::total_cmp);
        ys.dedup();
        let (lo, hi) = self
            .cells
            .iter()
            .filter_map(|v| v.2)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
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
        let (main, bar) = root.split_horizontally(root.dim_in_pixel().0.saturating_sub(110));
        let mut chart = ChartBuilder::on(&main)
            .caption(self.title.as_str(), (font::FAMILY, 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (xs[0] - hx)..(xs[xs.len() - 1] + hx),
                (ys[0] - hy)..(ys[ys.len() - 1] + hy),
            )
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style((font::FAMILY, 13))
            .draw()
            .map_err(draw_err)?;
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
            .draw_series(self.cells.iter().map(|&(xv, yv, mv)| {
                let i = xs.iter().position(|&a| a == xv).unwrap_or(0);
                let j = ys.iter().position(|&a| a == yv).unwrap_or(0);
                let (x0, x1) = edges(&xs, i, hx);
                let (y0, y1) = edges(&ys, j, hy);
                let c = match mv {
                    Some(v) => viridis((v - lo) / (hi - lo)),
                    None => RGBColor(200, 200, 200),
                };
                Rectangle::new([(x0, y0), (x1, y1)], c.filled())
            }))
            .map_err(draw_err)?;
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(50)
            .margin_bottom(57)
            .margin_right(10)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(draw_err)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .label_style((font::FAMILY, 12))
            .draw()
            .map_err(draw_err)?;
        let steps = 100;
        cb.draw_series((0..steps).map(|k| {
            let a = lo + (hi - lo) * k as f64 / steps as f64;
            let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                viridis(k as f64 / (steps - 1) as f64).filled(),
            )
        }))
        .map_err(draw_err)?;
        Ok(())
    }
}

impl Chart for LinePlot {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Result<(), ChartError>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(draw_err)?;
        let all: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|p| p.1.iter().copied())
            .collect();
        if all.is_empty() {
            return Err(ChartError::Empty {
                chart: "a line plot",
                item: "point",
            });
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
            .caption(self.title.as_str(), (font::FAMILY, 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style((font::FAMILY, 13))
            .draw()
            .map_err(draw_err)?;
        let n = self.series.len().max(2);
        for (k, (g, v)) in self.series.iter().enumerate() {
            let c = viridis(k as f64 / (n - 1) as f64);
            let s = chart
                .draw_series(LineSeries::new(v.iter().copied(), c.stroke_width(2)))
                .map_err(draw_err)?;
            if self.legend {
                s.label(g.clone()).legend(move |(a, b)| {
                    PathElement::new(vec![(a, b), (a + 20, b)], c.stroke_width(2))
                });
            }
            chart
                .draw_series(v.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(draw_err)?;
        }
        if self.legend {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font((font::FAMILY, 13))
                .draw()
                .map_err(draw_err)?;
        }
        Ok(())
    }
}

/// A line (or dotted series) on a [`Panel`].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Draw markers instead of a line (for sweeps).
    pub markers: bool,
}

/// One panel of a [`Stacked`] figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption above the panel.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
}

/// Panels stacked vertically, each with its own axes and legend (the circuit experiments'
/// figures: traces over time, periods over a swept value).
#[derive(Debug, Clone, PartialEq)]
pub struct Stacked {
    /// The panels, top first.
    pub panels: Vec<Panel>,
}

const PANEL_COLORS: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

/// The axis ranges of a panel: its finite points' extent, y padded by 8%.
fn bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let pts = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let pad = 0.08 * (y1 - y0).max(1e-12);
    ((x0, x1), (y0 - pad, y1 + pad))
}

impl Chart for Stacked {
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> Result<(), ChartError>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(draw_err)?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        for (area, panel) in areas.iter().zip(&self.panels) {
            let ((x0, x1), (y0, y1)) = bounds(panel);
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, (font::FAMILY, 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(draw_err)?;
            chart
                .configure_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .label_style((font::FAMILY, 13))
                .draw()
                .map_err(draw_err)?;
            for (k, s) in panel.series.iter().enumerate() {
                let color = PANEL_COLORS[k % PANEL_COLORS.len()];
                let style = ShapeStyle::from(&color).stroke_width(2);
                if s.markers {
                    chart
                        .draw_series(
                            s.points
                                .iter()
                                .map(|&(x, y)| Circle::new((x, y), 4, style.filled())),
                        )
                        .map_err(draw_err)?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
                } else {
                    chart
                        .draw_series(LineSeries::new(s.points.iter().copied(), style))
                        .map_err(draw_err)?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                        });
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font((font::FAMILY, 13))
                .draw()
                .map_err(draw_err)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn heat_map() -> HeatMap {
        HeatMap {
            title: "m over a x b".into(),
            x_label: "a".into(),
            y_label: "b".into(),
            cells: vec![
                (0.1, 1.0, Some(0.0)),
                (0.1, 2.0, Some(1.0)),
                (0.2, 1.0, Some(0.5)),
                (0.2, 2.0, None),
            ],
        }
    }

    fn panels() -> Stacked {
        Stacked {
            panels: vec![Panel {
                title: "t".into(),
                x_label: "x".into(),
                y_label: "y".into(),
                series: vec![Series {
                    label: "s".into(),
                    points: vec![(0.0, 0.0), (1.0, 1.0), (2.0, 0.5)],
                    markers: false,
                }],
            }],
        }
    }

    /// The figure plotters itself writes to a path with that extension, to compare bytes with.
    fn by_path<C: Chart>(chart: &C, size: (u32, u32), path: &Path) -> Vec<u8> {
        font::ensure();
        if path.extension().is_some_and(|e| e == "svg") {
            let root = SVGBackend::new(path, size).into_drawing_area();
            chart.draw(&root).unwrap();
            root.present().unwrap();
        } else {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            chart.draw(&root).unwrap();
            root.present().unwrap();
        }
        std::fs::read(path).unwrap()
    }

    #[test]
    fn the_format_follows_the_extension_and_unknown_ones_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let map = heat_map();
        for (name, magic) in [
            ("map.png", &b"\x89PNG"[..]),
            ("map.svg", &b"<svg"[..]),
            ("map.jpg", &b"\xff\xd8\xff"[..]),
            ("map.JPEG", &b"\xff\xd8\xff"[..]),
        ] {
            let out = dir.path().join(name);
            write(&map, (300, 200), &out).unwrap();
            let bytes = std::fs::read(&out).unwrap();
            assert!(bytes.starts_with(magic), "{name}");
            let reference = dir.path().join(format!("ref.{}", name.to_lowercase()));
            assert!(bytes == by_path(&map, (300, 200), &reference), "{name}");
        }
        for name in ["map.gif", "map", "map.pdf"] {
            let out = dir.path().join(name);
            let e = write(&map, (300, 200), &out).unwrap_err().to_string();
            assert!(
                e.contains("unknown figure format") && e.contains(name),
                "{e}"
            );
            assert!(!out.exists());
        }
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
            .collect();
        assert!(left.is_empty(), "{left:?}");
    }

    #[test]
    fn stacked_panels_have_the_bytes_plotters_writes_itself() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("f.png");
        write_as(&panels(), (320, 240), Format::Png, &out).unwrap();
        let new = std::fs::read(&out).unwrap();
        assert!(new.starts_with(b"\x89PNG"));
        assert!(new == by_path(&panels(), (320, 240), &dir.path().join("ref.png")));
    }

    #[test]
    fn heat_map_cells_take_the_colour_of_their_value() {
        // 1x2 grid: the low cell dark purple, the high one yellow, the missing one grey.
        let map = HeatMap {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            cells: vec![
                (0.0, 0.0, Some(0.0)),
                (1.0, 0.0, Some(1.0)),
                (2.0, 0.0, None),
            ],
        };
        let (w, h) = (410u32, 200u32);
        let bytes = encode(&map, (w, h), Format::Png).unwrap();
        let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
        // The plotting area spans x in about [82, 288] (70 px labels + 12 margin, 110 bar).
        let px = |x: u32| img.get_pixel(x, h / 2).0;
        let third = (w - 110 - 12 - 70 - 12) / 3;
        let at = |k: u32| px(82 + third * k + third / 2);
        assert_eq!(at(0), [68, 1, 84]);
        assert_eq!(at(1), [253, 231, 37]);
        assert_eq!(at(2), [200, 200, 200]);
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(viridis(2.0), viridis(1.0));
    }

    #[test]
    fn empty_charts_are_an_error_not_a_panic() {
        let map = HeatMap {
            cells: vec![],
            ..heat_map()
        };
        let e = encode(&map, (200, 100), Format::Png).unwrap_err();
        assert!(
            matches!(
                e,
                ChartError::Empty {
                    chart: "a heat map",
                    item: "cell"
                }
            ),
            "{e:?}"
        );
        assert_eq!(e.to_string(), "a heat map needs at least one cell");
        let plot = LinePlot {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            series: vec![("a".into(), vec![])],
            legend: true,
        };
        let e = encode(&plot, (200, 100), Format::Svg).unwrap_err();
        assert_eq!(e.to_string(), "a line plot needs at least one point");
        // Written to a file, the message names the file and keeps the chart's reason.
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("empty.png");
        let e = write(&plot, (200, 100), &out).unwrap_err();
        assert!(matches!(e, RenderError::Figure { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            format!(
                "cannot draw {}: a line plot needs at least one point",
                out.display()
            )
        );
        assert!(!out.exists());
    }
}
