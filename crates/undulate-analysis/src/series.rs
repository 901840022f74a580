//! Measured time series from files: one column of a CSV file, or a quantity of a WCON file's
//! first worm (a skeleton coordinate, a tangent angle or an eigenworm amplitude). The input of
//! `undulate lyapunov --series` and of anything else that analyses a recording.
//!
//! It lives here rather than in `undulate-body` because a WCON series may be an eigenworm
//! amplitude, which needs this crate's [`crate::eigenworms`] basis; the WCON file itself is read
//! by the one WCON reader, [`undulate_body::wcon::read_path`] (units to seconds and millimetres,
//! offsets applied, records merged in time order).
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("undulate-series-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let p = dir.join("s.csv");
//! std::fs::write(&p, "\u{feff}t,x\n# a comment\n0,1.5\n0.1,2.5\n").unwrap();
//! let s = undulate_analysis::series::read_series(&p, "x").unwrap();
//! assert_eq!(s.x, vec![1.5, 2.5]);
//! assert_eq!(undulate_analysis::series::uniform_dt(s.t.as_ref().unwrap(), "s.csv").unwrap(), 0.1);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

use crate::eigenworms::{Basis, posture_angles};
use std::io::Read;
use std::path::Path;
use undulate_body::wcon::{WconError, WconFile, read_path};

/// A series and its times, if the file has them.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Values.
    pub x: Vec<f64>,
    /// Times, if given (CSV: the `t` or `time` column; WCON: seconds).
    pub t: Option<Vec<f64>>,
}

/// Why a series could not be read. `Display` is one line naming the file (and line, column).
#[derive(Debug, thiserror::Error)]
pub enum SeriesError {
    /// The WCON file is unreadable or breaks the format.
    #[error(transparent)]
    Wcon(#[from] WconError),
    /// Anything else: the file, where, and what is wrong.
    #[error("{0}")]
    Invalid(String),
}

fn quote(s: &str) -> String {
    undulate_core::model::clip(&format!("{s:?}")).into_owned()
}

/// Whether `path` names a WCON file (`.wcon`, `.json` or a `.zip` archive).
pub fn is_wcon(path: &Path) -> bool {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    matches!(ext.as_str(), "wcon" | "json" | "zip")
}

/// Reads `column` of a series file: WCON when [`is_wcon`], else CSV ([`read_csv_series`]).
pub fn read_series(path: &Path, column: &str) -> Result<Series, SeriesError> {
    let origin = path.display().to_string();
    if is_wcon(path) {
        let w = read_path(path)?;
        return wcon_series(&w, &origin, column);
    }
    // The columns read hold 8 bytes per number of about as many characters of text.
    let file = undulate_core::input::open(path, undulate_core::input::memory_limit(16 << 30, 2))
        .map_err(|e| SeriesError::Invalid(format!("cannot read {origin}: {}", e.reason)))?;
    read_csv_series(std::io::BufReader::new(file), &origin, column)
}

/// Reads column `name` (and `t` or `time`, if present) of CSV text with a header line. A UTF-8
/// byte order mark, blank lines and `#` comment lines are allowed; every row has as many fields
/// as the header, no column name is given twice, and every cell of the two columns must be a
/// finite number. `origin` names the input in errors (with the line).
pub fn read_csv_series<R: Read>(input: R, origin: &str, name: &str) -> Result<Series, SeriesError> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(input);
    let csv_error = |e: csv::Error| {
        let at = e
            .position()
            .map(|p| format!(":{}", p.line()))
            .unwrap_or_default();
        SeriesError::Invalid(format!("{origin}{at}: {e}"))
    };
    let cols: Vec<String> = reader
        .headers()
        .map_err(csv_error)?
        .iter()
        .map(|h| h.trim_start_matches('\u{feff}').to_string())
        .collect();
    if cols.iter().all(|c| c.is_empty()) {
        return Err(SeriesError::Invalid(format!("{origin}: empty file")));
    }
    let header_line = reader
        .headers()
        .ok()
        .and_then(|h| h.position())
        .map_or(1, |p| p.line());
    for (j, h) in cols.iter().enumerate() {
        if let Some(i) = cols[..j].iter().position(|g| g == h) {
            return Err(SeriesError::Invalid(format!(
                "{origin}:{header_line}: column {} is named twice (fields {} and {}): which one is meant cannot be told",
                quote(h),
                i + 1,
                j + 1
            )));
        }
    }
    let Some(c) = cols.iter().position(|h| *h == name) else {
        return Err(SeriesError::Invalid(format!(
            "{origin}: no column {} (columns: {})",
            quote(name),
            quote(&cols.join(", "))
        )));
    };
    let tc = cols.iter().position(|h| *h == "t" || *h == "time");
    let (mut x, mut t) = (Vec::new(), Vec::new());
    let mut record = csv::StringRecord::new();
    while reader.read_record(&mut record).map_err(csv_error)? {
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        if record.len() != cols.len() {
            return Err(SeriesError::Invalid(format!(
                "{origin}:{line}: {} fields, but the header has {} (a stray or missing comma?)",
                record.len(),
                cols.len()
            )));
        }
        let get = |i: usize| -> Result<f64, SeriesError> {
            let s = record.get(i).unwrap_or("");
            let bad = |what: &str| {
                SeriesError::Invalid(format!(
                    "{origin}:{line}: column {:?}: {} is not a {what}",
                    cols[i],
                    quote(s)
                ))
            };
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(bad("finite number")),
                Err(_) => Err(bad("number")),
            }
        };
        x.push(get(c)?);
        if let Some(tc) = tc {
            t.push(get(tc)?);
        }
    }
    Ok(Series {
        x,
        t: tc.map(|_| t),
    })
}

/// The series `name` of a WCON file's first worm: `x[i]` or `y[i]` (skeleton point `i`, mm),
/// `angle[i]` (tangent angle `i` of a 49-point skeleton, mean removed) or `a1`..`a6` (N2
/// eigenworm amplitudes); times in seconds. A missing value (`null`) is an error naming the
/// frame.
pub fn wcon_series(w: &WconFile, origin: &str, name: &str) -> Result<Series, SeriesError> {
    let Some(worm) = w.worms.first() else {
        return Err(SeriesError::Invalid(format!("{origin}: no data records")));
    };
    let index = |prefix: &str| -> Option<usize> {
        name.strip_prefix(prefix)?.strip_suffix(']')?.parse().ok()
    };
    let bad = || {
        SeriesError::Invalid(format!(
            "{origin}: --column {}: use x[i], y[i], angle[i] or a1..a6",
            quote(name)
        ))
    };
    let missing = |f: usize, what: &str| {
        SeriesError::Invalid(format!(
            "{origin}: worm {}: frame {f} (t = {} s): {what} is missing (null)",
            quote(&worm.id),
            worm.t[f]
        ))
    };
    let coord =
        |rows: &[Vec<Option<f64>>], i: usize, axis: &str| -> Result<Vec<f64>, SeriesError> {
            rows.iter()
                .enumerate()
                .map(|(f, r)| match r.get(i) {
                    None => Err(bad()),
                    Some(None) => Err(missing(f, &format!("{axis}[{i}]"))),
                    Some(Some(v)) => Ok(*v),
                })
                .collect()
        };
    let amplitude = name
        .strip_prefix('a')
        .and_then(|k| k.parse::<usize>().ok())
        .filter(|k| (1..=6).contains(k));
    let angle = index("angle[");
    let x: Vec<f64> = if let Some(i) = index("x[") {
        coord(&worm.x, i, "x")?
    } else if let Some(i) = index("y[") {
        coord(&worm.y, i, "y")?
    } else if angle.is_some_and(|i| i < 48) || amplitude.is_some() {
        let mut angles: Vec<[f64; 48]> = Vec::with_capacity(worm.t.len());
        for (f, (xs, ys)) in worm.x.iter().zip(&worm.y).enumerate() {
            let mut pts = Vec::with_capacity(xs.len());
            for (k, (a, b)) in xs.iter().zip(ys).enumerate() {
                match (a, b) {
                    (Some(a), Some(b)) => pts.push([*a, *b]),
                    _ => return Err(missing(f, &format!("point {k}"))),
                }
            }
            let ventral_ccw = worm.ventral[f].as_deref() != Some("CW");
            angles.push(
                posture_angles(&pts, ventral_ccw)
                    .map_err(|e| SeriesError::Invalid(format!("{origin}: frame {f}: {e}")))?,
            );
        }
        match (angle, amplitude) {
            (Some(i), _) => angles.iter().map(|a| a[i]).collect(),
            (None, Some(k)) => {
                let b = Basis::n2();
                angles.iter().map(|a| b.project(a)[k - 1]).collect()
            }
            (None, None) => unreachable!("checked above"),
        }
    } else {
        return Err(bad());
    };
    Ok(Series {
        x,
        t: Some(worm.t.clone()),
    })
}

/// The sampling interval of uniformly spaced times (relative tolerance 1e-6); an error naming
/// `origin` if there are fewer than two or they are not uniform.
pub fn uniform_dt(t: &[f64], origin: &str) -> Result<f64, SeriesError> {
    if t.len() < 2 {
        return Err(SeriesError::Invalid(format!(
            "{origin}: fewer than two times; give --dt"
        )));
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let uniform = t
        .windows(2)
        .all(|w| ((w[1] - w[0]) - dt).abs() <= 1e-6 * dt.abs().max(1e-300));
    if !(dt > 0.0 && dt.is_finite() && uniform) {
        return Err(SeriesError::Invalid(format!(
            "{origin}: the times are not uniformly spaced; give --dt"
        )));
    }
    Ok(dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_columns_and_their_errors() {
        let s = read_csv_series("time,a,b\n0,1,2\n\n1,3,4\n".as_bytes(), "m.csv", "b").unwrap();
        assert_eq!(s.x, vec![2.0, 4.0]);
        assert_eq!(s.t, Some(vec![0.0, 1.0]));
        let s = read_csv_series("a\n1\n2\n".as_bytes(), "m.csv", "a").unwrap();
        assert_eq!(s.t, None);
        let e = read_csv_series("a,b\n1,2\n".as_bytes(), "m.csv", "c").unwrap_err();
        assert_eq!(e.to_string(), "m.csv: no column \"c\" (columns: \"a, b\")");
        let e = read_csv_series("".as_bytes(), "m.csv", "c").unwrap_err();
        assert_eq!(e.to_string(), "m.csv: empty file");
        let e = read_csv_series("t,x\n0,1\n1,zz\n".as_bytes(), "m.csv", "x").unwrap_err();
        assert_eq!(
            e.to_string(),
            "m.csv:3: column \"x\": \"zz\" is not a number"
        );
    }

    #[test]
    fn wcon_series_in_seconds_and_millimetres() {
        let w = undulate_body::wcon::read_str(
            r#"{"units":{"t":"0.5*s","x":"um","y":"mm"},"data":[
                {"id":"7","t":[2,3],"x":[[1000,2000],[3000,null]],"y":[[1,2],[3,4]]},
                {"id":"7","t":[0,1],"x":[[0,0],[500,0]],"y":[[0,0],[0,0]]}]}"#,
            "w.wcon",
        )
        .unwrap();
        let s = wcon_series(&w, "w.wcon", "x[0]").unwrap();
        assert_eq!(s.x, vec![0.0, 0.5, 1.0, 3.0]);
        assert_eq!(s.t, Some(vec![0.0, 0.5, 1.0, 1.5]));
        assert_eq!(uniform_dt(s.t.as_ref().unwrap(), "w").unwrap(), 0.5);
        let e = wcon_series(&w, "w.wcon", "x[1]").unwrap_err().to_string();
        assert_eq!(
            e,
            "w.wcon: worm \"7\": frame 3 (t = 1.5 s): x[1] is missing (null)"
        );
        let e = wcon_series(&w, "w.wcon", "z").unwrap_err().to_string();
        assert!(e.contains("use x[i], y[i], angle[i] or a1..a6"), "{e}");
        assert!(uniform_dt(&[0.0, 1.0, 3.0], "u").is_err());
        assert!(uniform_dt(&[0.0], "u").is_err());
    }
}
