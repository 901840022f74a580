//! Reading Tektronix TBS1000-series oscilloscope CSV exports.
//!
//! The format (TBS1052B, firmware v4): every row has five comma-separated fields. The first 18 rows
//! carry `name,value` header pairs in fields 1-2 (`Record Length`, `Sample Interval`, `Source`,
//! `Vertical Scale`, `Probe Atten`, ...; some rows leave them empty); every row carries the sample
//! `time_s,volts` in fields 4-5. Samples off the screen are exported at the rail value (-25.6 V at
//! 5 V/div with 10x probe: 5.12 divisions): they are not signal and are excluded.
//!
//! ```
//! use undulate_circuit::scope::parse_tektronix;
//! let text = "Record Length,3.000000e+00,,0.000,-25.60000,\r\n\
//!             Sample Interval,1.000000e-03,,0.001,1.20000,\r\n\
//!             Source,CH1,,0.002,1.40000,\r\n";
//! let tr = parse_tektronix(text, "inline.csv").unwrap();
//! assert_eq!(tr.t, vec![0.001, 0.002]);
//! assert_eq!(tr.clipped, 1);
//! assert_eq!(tr.source, "CH1");
//! ```

use std::path::Path;

/// The header rows of the export.
pub const HEADER_ROWS: usize = 18;
/// The value of off-screen samples (V).
pub const CLIP_VOLTS: f64 = 25.6;

/// One channel of an oscilloscope export, clipped samples removed.
#[derive(Debug, Clone, PartialEq)]
pub struct ScopeTrace {
    /// Where it came from.
    pub origin: String,
    /// `name,value` header pairs in file order.
    pub header: Vec<(String, String)>,
    /// Sample times (s) of the kept samples.
    pub t: Vec<f64>,
    /// Voltages (V) of the kept samples.
    pub v: Vec<f64>,
    /// Rows with a sample in the file (kept + clipped).
    pub rows: usize,
    /// Samples excluded as clipped (|v| >= 25.6 V).
    pub clipped: usize,
    /// `Record Length` of the header, when present.
    pub record_length: Option<usize>,
    /// `Sample Interval` of the header (s), when present.
    pub sample_interval: Option<f64>,
    /// `Source` (channel) of the header, or "".
    pub source: String,
}

/// Why a file could not be read; `Display` is one line naming the file (and the line).
#[derive(Debug, thiserror::Error)]
pub enum ScopeError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A row that does not have the export's shape.
    #[error("{origin}:{line}: {reason}")]
    Format {
        /// The file.
        origin: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

/// Reads a TBS1000-series CSV file.
pub fn read_tektronix(path: &Path) -> Result<ScopeTrace, ScopeError> {
    // A TBS1000 capture is 2500 points (about 100 kB); 256 MiB is far beyond any export.
    let bytes = undulate_core::input::read_bytes(path, 256 << 20).map_err(|e| ScopeError::Io {
        path: e.path.clone(),
        source: e.into_io(),
    })?;
    let text = String::from_utf8_lossy(&bytes);
    parse_tektronix(&text, &path.display().to_string())
}

/// Parses the text of a TBS1000-series CSV export; `origin` names it in errors.
pub fn parse_tektronix(text: &str, origin: &str) -> Result<ScopeTrace, ScopeError> {
    let err = |line: usize, reason: String| ScopeError::Format {
        origin: origin.to_string(),
        line,
        reason,
    };
    let mut tr = ScopeTrace {
        origin: origin.to_string(),
        header: Vec::new(),
        t: Vec::new(),
        v: Vec::new(),
        rows: 0,
        clipped: 0,
        record_length: None,
        sample_interval: None,
        source: String::new(),
    };
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim_end_matches('\r');
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() < 5 {
            return Err(err(
                i + 1,
                format!(
                    "expected at least 5 comma-separated fields (time and volts in fields 4 and 5), found {}",
                    fields.len()
                ),
            ));
        }
        if i < HEADER_ROWS && !fields[0].is_empty() {
            let (name, value) = (fields[0].to_string(), fields[1].to_string());
            match name.as_str() {
                "Record Length" => {
                    tr.record_length = Some(
                        value
                            .parse::<f64>()
                            .ok()
                            .filter(|x| *x >= 0.0 && x.fract() == 0.0)
                            .map(|x| x as usize)
                            .ok_or_else(|| {
                                err(i + 1, format!("Record Length `{value}` is not a count"))
                            })?,
                    )
                }
                "Sample Interval" => {
                    tr.sample_interval = Some(
                        value
                            .parse::<f64>()
                            .ok()
                            .filter(|x| x.is_finite() && *x > 0.0)
                            .ok_or_else(|| {
                                err(
                                    i + 1,
                                    format!("Sample Interval `{value}` is not a positive number"),
                                )
                            })?,
                    )
                }
                "Source" => tr.source = value.clone(),
                _ => {}
            }
            tr.header.push((name, value));
        }
        let t: f64 = fields[3].parse().map_err(|_| {
            err(
                i + 1,
                format!("time `{}` (field 4) is not a number", fields[3]),
            )
        })?;
        let v: f64 = fields[4].parse().map_err(|_| {
            err(
                i + 1,
                format!("volts `{}` (field 5) is not a number", fields[4]),
            )
        })?;
        if !t.is_finite() || !v.is_finite() {
            return Err(err(i + 1, "time and volts must be finite".into()));
        }
        if let Some(&last) = tr.t.last()
            && t <= last
        {
            return Err(err(
                i + 1,
                format!("time {t} does not increase (previous {last})"),
            ));
        }
        tr.rows += 1;
        if v.abs() >= CLIP_VOLTS - 1e-9 {
            tr.clipped += 1;
            continue;
        }
        tr.t.push(t);
        tr.v.push(v);
    }
    if tr.rows == 0 {
        return Err(err(1, "no samples".into()));
    }
    if let Some(n) = tr.record_length
        && n != tr.rows
    {
        return Err(err(
            1,
            format!("Record Length says {n} samples, the file has {}", tr.rows),
        ));
    }
    Ok(tr)
}

impl ScopeTrace {
    /// The median step between kept samples that are neighbours in the file (s).
    pub fn time_step(&self) -> f64 {
        let mut d: Vec<f64> = self.t.windows(2).map(|w| w[1] - w[0]).collect();
        d.sort_by(f64::total_cmp);
        d.get(d.len() / 2).copied().unwrap_or(f64::NAN)
    }
}
