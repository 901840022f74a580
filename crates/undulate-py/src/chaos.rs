//! `undulate.chaos(series, dt)`: the report of `undulate chaos --json` without the file fields
//! ([`undulate_analysis::chaos::analyze`]), as JSON text for the pure-Python side to parse.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use serde::Serialize;

/// Every marker of chaos of a series sampled every `dt` (JSON text; GIL released).
#[pyfunction]
#[pyo3(signature = (series, dt, surrogates = 19, seed = 29))]
pub fn _chaos(
    py: Python<'_>,
    series: Vec<f64>,
    dt: f64,
    surrogates: usize,
    seed: u64,
) -> PyResult<String> {
    use undulate_analysis::chaos::{ChaosOptions, ChaosReport, analyze};
    if !(dt.is_finite() && dt > 0.0) {
        return Err(PyValueError::new_err(format!(
            "dt {dt}: must be a positive number"
        )));
    }
    let opts = ChaosOptions {
        surrogates,
        seed,
        ..Default::default()
    };
    let r = py
        .detach(|| analyze(&series, dt, &opts))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    #[derive(Serialize)]
    struct Record<'a> {
        program: &'static str,
        version: &'static str,
        #[serde(flatten)]
        report: &'a ChaosReport,
    }
    serde_json::to_string(&Record {
        program: "undulate",
        version: undulate_core::VERSION,
        report: &r,
    })
    .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}
