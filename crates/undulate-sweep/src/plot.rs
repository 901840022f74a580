//! Sweep figures: a heat map of a metric over two swept parameters, a line plot over one.
//!
//! Rows that share the plotted parameter values are averaged (booleans such as `all_locked`
//! become the fraction of runs where they hold); rows where the metric is null are left out,
//! and a cell or point without any value is drawn as "no data" (grey). This module only
//! aggregates the table; the figure is drawn by undulate-render ([`undulate_render::chart`]),
//! PNG, SVG or JPEG by the output's extension.

use crate::table::{Cell, Table};
use std::collections::BTreeMap;
use std::path::Path;
use undulate_render::chart::{self, Format, HeatMap, LinePlot};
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

/// `(x bits, y bits) -> (x, y, sum, count)`: aggregation keyed by the exact parameter values.
type Acc = BTreeMap<(u64, u64), (f64, f64, f64, usize)>;

/// Why a figure of a results table could not be made. `Display` is one line, naming the column
/// or the file at fault.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The table has no column of that name.
    #[error(
        "no column `{name}` in the results{}",
        suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default()
    )]
    NoColumn {
        /// The name asked for.
        name: String,
        /// The closest column name, if one is close ([`undulate_core::suggest::closest`]).
        suggestion: Option<String>,
    },
    /// A column of words where numbers are plotted.
    #[error(
        "{role} `{name}` is a column of words, not numbers, so it cannot be plotted (numeric columns: {})",
        numeric.join(", ")
    )]
    NotNumeric {
        /// What it was asked for: `metric`, `x` or `y`.
        role: &'static str,
        /// The column.
        name: String,
        /// The table's numeric columns.
        numeric: Vec<String>,
    },
    /// No row has numbers in both plotted columns.
    #[error("no rows with numeric `{x}` and `{other}`")]
    NoRows {
        /// The x column.
        x: String,
        /// The y column (heat map) or the metric (line plot).
        other: String,
    },
    /// One table of several (a gait figure's variants) could not be plotted.
    #[error("{label}: {source}")]
    Variant {
        /// The table's label.
        label: String,
        /// Why.
        source: Box<PlotError>,
    },
    /// The output's format, or writing the figure into it.
    #[error(transparent)]
    Render(#[from] undulate_render::RenderError),
    /// Drawing or encoding the figure in memory.
    #[error(transparent)]
    Chart(#[from] chart::ChartError),
}

fn column(t: &Table, name: &str) -> Result<usize, PlotError> {
    t.column(name).ok_or_else(|| PlotError::NoColumn {
        name: name.to_string(),
        suggestion: undulate_core::suggest::closest(name, t.columns.iter().map(|c| c.0.as_str()))
            .map(str::to_string),
    })
}

/// The column `name`, which must hold numbers (or booleans, plotted as fractions): a column of
/// words (`wave_direction`, `lesion`) cannot be averaged onto an axis or a colour.
fn numeric_column(t: &Table, name: &str, role: &'static str) -> Result<usize, PlotError> {
    let j = column(t, name)?;
    if t.columns[j].1 == crate::table::Kind::Str {
        return Err(PlotError::NotNumeric {
            role,
            name: name.to_string(),
            numeric: t
                .columns
                .iter()
                .filter(|c| c.1 != crate::table::Kind::Str)
                .map(|c| c.0.clone())
                .collect(),
        });
    }
    Ok(j)
}

/// Checks that `out` names a figure format [`plot`] writes (before any work).
pub fn check_out(out: &Path) -> Result<(), PlotError> {
    Format::from_path(out)?;
    Ok(())
}

/// The figure of `spec`: the table's rows averaged per cell (heat map) or per point and group
/// (line plot).
pub enum Figure {
    /// Two parameters.
    Map(HeatMap),
    /// One parameter.
    Lines(LinePlot),
}

/// Aggregates the table into the chart `spec` asks for. Errors name the missing column (with a
/// did-you-mean) or say that no row has the plotted values.
pub fn figure(t: &Table, spec: &PlotSpec) -> Result<Figure, PlotError> {
    let m = numeric_column(t, &spec.metric, "metric")?;
    let x = numeric_column(t, &spec.x, "x")?;
    let num = |c: &Cell| c.as_f64().filter(|v| v.is_finite());
    match &spec.y {
        Some(yname) => {
            let y = numeric_column(t, yname, "y")?;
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
                return Err(PlotError::NoRows {
                    x: spec.x.clone(),
                    other: yname.clone(),
                });
            }
            Ok(Figure::Map(HeatMap {
                title: format!("{} over {} x {}", spec.metric, spec.x, yname),
                x_label: spec.x.clone(),
                y_label: yname.clone(),
                cells: acc
                    .values()
                    .map(|v| (v.0, v.1, (v.3 > 0).then(|| v.2 / v.3 as f64)))
                    .collect(),
            }))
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
            if pts.iter().all(|p| p.1.is_empty()) {
                return Err(PlotError::NoRows {
                    x: spec.x.clone(),
                    other: spec.metric.clone(),
                });
            }
            Ok(Figure::Lines(LinePlot {
                title: format!("{} over {}", spec.metric, spec.x),
                x_label: spec.x.clone(),
                y_label: spec.metric.clone(),
                series: pts,
                legend: spec.by.is_some(),
            }))
        }
    }
}

/// Draws the figure into `out`: PNG, SVG or JPEG by its extension (others are refused). The file
/// appears whole or not at all ([`undulate_core::output::AtomicFile`]).
pub fn plot(t: &Table, spec: &PlotSpec, out: &Path) -> Result<(), PlotError> {
    let format = Format::from_path(out)?;
    match figure(t, spec)? {
        Figure::Map(f) => chart::write_as(&f, spec.size, format, out)?,
        Figure::Lines(f) => chart::write_as(&f, spec.size, format, out)?,
    }
    Ok(())
}

/// The figure as the bytes of a `format` file, for callers that send it rather than store it.
pub fn plot_bytes(t: &Table, spec: &PlotSpec, format: Format) -> Result<Vec<u8>, PlotError> {
    Ok(match figure(t, spec)? {
        Figure::Map(f) => chart::encode(&f, spec.size, format)?,
        Figure::Lines(f) => chart::encode(&f, spec.size, format)?,
    })
}

/// A published range drawn on the gait figure: `(medium, low, high, label)`; `low == high` is an
/// approximate value ("about 1.5").
type Range = (f64, f64, f64, &'static str);

/// The gait figure's panels: `(metric column, panel title, y label, published ranges)`. The
/// ranges are Fang-Yen et al. 2010 (PNAS 107:20323) for swimming in buffer (medium 0) and
/// crawling on agar (medium 1); the crawling speed is the range of real crawlers.
pub const GAIT_PANELS: [(&str, &str, &str, &[Range]); 3] = [
    (
        "body_wave.frequency_hz",
        "undulation frequency",
        "Hz",
        &[
            (0.0, 1.7, 2.0, "Fang-Yen 2010, buffer"),
            (1.0, 0.3, 0.5, "Fang-Yen 2010, agar"),
        ],
    ),
    (
        "body_wave.wavelength_body_lengths",
        "wavelength of the body's curvature",
        "body lengths",
        &[
            (0.0, 1.5, 1.5, "Fang-Yen 2010, buffer"),
            (1.0, 0.65, 0.65, "Fang-Yen 2010, agar"),
        ],
    ),
    (
        "locomotion.speed_mm_per_s",
        "speed (head first > 0)",
        "mm/s",
        &[(1.0, 0.1, 0.3, "real crawlers, agar")],
    ),
];

/// The gait-adaptation figure (docs/gait.md): for each `(label, table)` of a sweep over
/// `environment.medium`, frequency, wavelength and speed against the medium (runs of one
/// medium averaged), one panel each, with the published ranges of [`GAIT_PANELS`] drawn as
/// markers at their medium (low, middle and high end).
pub fn gait_figure(tables: &[(String, &Table)]) -> Result<chart::Stacked, PlotError> {
    let x = "environment.medium";
    let mut panels = Vec::new();
    for (metric, title, unit, ranges) in GAIT_PANELS {
        let mut series = Vec::new();
        for (label, t) in tables {
            let spec = PlotSpec {
                metric: metric.into(),
                x: x.into(),
                y: None,
                by: None,
                size: (0, 0),
            };
            let pts = match figure(t, &spec).map_err(|e| PlotError::Variant {
                label: label.clone(),
                source: Box::new(e),
            })? {
                Figure::Lines(l) => l.series.into_iter().flat_map(|s| s.1).collect(),
                Figure::Map(_) => Vec::new(),
            };
            series.push(chart::Series {
                label: label.clone(),
                points: pts,
                markers: false,
            });
        }
        for &(m, lo, hi, label) in ranges {
            series.push(chart::Series {
                label: if lo == hi {
                    format!("{label} ~{lo}")
                } else {
                    format!("{label} {lo}-{hi}")
                },
                points: vec![(m, lo), (m, 0.5 * (lo + hi)), (m, hi)],
                markers: true,
            });
        }
        panels.push(chart::Panel {
            title: format!("{title} over the medium (0 water, 1 agar)"),
            x_label: x.into(),
            y_label: unit.into(),
            series,
        });
    }
    Ok(chart::Stacked { panels })
}

/// The gait table (docs/gait.md) in Markdown: one row per medium and variant, with the mean
/// frequency (Hz), wavelength (body lengths) and speed (mm/s) of its runs ("-" where no run has
/// a value).
pub fn gait_table(tables: &[(String, &Table)]) -> Result<String, PlotError> {
    let x = "environment.medium";
    let mut out = String::from(
        "| medium | variant | frequency (Hz) | wavelength (body lengths) | speed (mm/s) |\n|---|---|---|---|---|\n",
    );
    let mut rows: Vec<(f64, usize, String)> = Vec::new();
    for (v, (label, t)) in tables.iter().enumerate() {
        let xc = column(t, x)?;
        let cols: Vec<Option<usize>> = GAIT_PANELS.iter().map(|p| t.column(p.0)).collect();
        let mut acc: BTreeMap<u64, (f64, [(f64, usize); 3])> = BTreeMap::new();
        for r in &t.rows {
            let Some(m) = r[xc].as_f64() else { continue };
            let e = acc.entry(m.to_bits()).or_insert((m, [(0.0, 0); 3]));
            for (k, c) in cols.iter().enumerate() {
                if let Some(val) = c.and_then(|c| r[c].as_f64()).filter(|v| v.is_finite()) {
                    e.1[k].0 += val;
                    e.1[k].1 += 1;
                }
            }
        }
        for (m, s) in acc.into_values() {
            let cell = |(sum, n): (f64, usize), digits: usize| {
                if n == 0 {
                    "-".to_string()
                } else {
                    format!("{:.*}", digits, sum / n as f64)
                }
            };
            rows.push((
                m,
                v,
                format!(
                    "| {m} | {label} | {} | {} | {} |\n",
                    cell(s[0], 2),
                    cell(s[1], 2),
                    cell(s[2], 3)
                ),
            ));
        }
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for r in rows {
        out.push_str(&r.2);
    }
    Ok(out)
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

    fn spec(y: Option<&str>) -> PlotSpec {
        PlotSpec {
            metric: "m".into(),
            x: "a".into(),
            y: y.map(str::to_string),
            by: None,
            size: (300, 200),
        }
    }

    #[test]
    fn the_format_follows_the_extension_and_unknown_ones_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let t = table();
        let spec = spec(Some("b"));
        for (name, magic, format) in [
            ("map.png", &b"\x89PNG"[..], Format::Png),
            ("map.svg", &b"<svg"[..], Format::Svg),
            ("map.jpg", &b"\xff\xd8\xff"[..], Format::Jpeg),
            ("map.JPEG", &b"\xff\xd8\xff"[..], Format::Jpeg),
        ] {
            let out = dir.path().join(name);
            plot(&t, &spec, &out).unwrap();
            let bytes = std::fs::read(&out).unwrap();
            assert!(bytes.starts_with(magic), "{name}");
            assert!(bytes == plot_bytes(&t, &spec, format).unwrap(), "{name}");
        }
        for name in ["map.gif", "map", "map.pdf"] {
            let out = dir.path().join(name);
            let e = plot(&t, &spec, &out).unwrap_err().to_string();
            assert!(
                e.contains("unknown figure format") && e.contains(name),
                "{e}"
            );
            assert!(check_out(&out).is_err());
            assert!(!out.exists());
        }
        // The writing itself (atomic, no temporary files left) is undulate_render::chart's,
        // tested there.
    }

    #[test]
    fn cells_and_points_are_the_means_of_their_rows() {
        let mut t = table();
        // A second run at (0.1, 1.0) with m = 1.0: the cell's mean is 0.5; a run with a null
        // metric at a new point gives a cell without a value.
        t.push_row(vec![
            ("run".into(), Cell::U64(4)),
            ("a".into(), Cell::F64(0.1)),
            ("b".into(), Cell::F64(1.0)),
            ("m".into(), Cell::F64(1.0)),
        ]);
        t.push_row(vec![
            ("run".into(), Cell::U64(5)),
            ("a".into(), Cell::F64(0.3)),
            ("b".into(), Cell::F64(1.0)),
            ("m".into(), Cell::Null),
        ]);
        let Figure::Map(map) = figure(&t, &spec(Some("b"))).unwrap() else {
            panic!("two parameters make a heat map")
        };
        assert_eq!(map.title, "m over a x b");
        let cell = |x: f64, y: f64| map.cells.iter().find(|c| c.0 == x && c.1 == y).unwrap().2;
        assert_eq!(cell(0.1, 1.0), Some(0.5));
        assert_eq!(cell(0.2, 2.0), Some(1.5));
        assert_eq!(cell(0.3, 1.0), None);
        let Figure::Lines(lines) = figure(&t, &spec(None)).unwrap() else {
            panic!("one parameter makes a line plot")
        };
        // x = 0.1: m = 0, 1, 1 (rows 0, 2, 4); x = 0.2: 0.5, 1.5; x = 0.3: no value.
        assert_eq!(lines.series.len(), 1);
        assert_eq!(lines.series[0].1, vec![(0.1, 2.0 / 3.0), (0.2, 1.0)]);
        assert!(!lines.legend);
        let e = figure(
            &t,
            &PlotSpec {
                metric: "mm".into(),
                ..spec(None)
            },
        )
        .err()
        .unwrap();
        assert!(
            matches!(&e, PlotError::NoColumn { name, suggestion: Some(s) } if name == "mm" && s == "m"),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "no column `mm` in the results (did you mean `m`?)"
        );
    }

    #[test]
    fn words_empty_figures_and_gait_variants_are_refused_naming_the_column() {
        let mut t = table();
        t.push_row(vec![
            ("run".into(), Cell::U64(9)),
            ("w".into(), Cell::Str("forward".into())),
        ]);
        let e = figure(
            &t,
            &PlotSpec {
                metric: "w".into(),
                ..spec(None)
            },
        )
        .err()
        .unwrap();
        assert!(
            matches!(&e, PlotError::NotNumeric { role: "metric", name, numeric } if name == "w" && numeric.len() == 4),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "metric `w` is a column of words, not numbers, so it cannot be plotted (numeric columns: run, a, b, m)"
        );

        let mut empty = Table::default();
        empty.push_row(vec![
            ("a".into(), Cell::Null),
            ("b".into(), Cell::Null),
            ("m".into(), Cell::F64(1.0)),
        ]);
        let e = figure(&empty, &spec(Some("b"))).err().unwrap();
        assert!(matches!(&e, PlotError::NoRows { x, other } if x == "a" && other == "b"));
        assert_eq!(e.to_string(), "no rows with numeric `a` and `b`");
        let e = plot_bytes(&empty, &spec(None), Format::Svg).unwrap_err();
        assert_eq!(e.to_string(), "no rows with numeric `a` and `m`");

        let t = table();
        let e = gait_figure(&[("intact".into(), &t)]).unwrap_err();
        let PlotError::Variant { label, source } = &e else {
            panic!("{e:?}")
        };
        assert_eq!(label, "intact");
        assert!(matches!(**source, PlotError::NoColumn { .. }), "{source:?}");
        assert!(
            e.to_string()
                .starts_with("intact: no column `body_wave.frequency_hz` in the results"),
            "{e}"
        );
        let e = gait_table(&[("intact".into(), &t)]).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("no column `environment.medium` in the results"),
            "{e}"
        );
    }
}
